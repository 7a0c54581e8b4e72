//! Shared by the conformance tests: the FMUs of `fmus.txt`, each described for a test from its
//! model description (GUID, variables, inputs, outputs, a parameter value that makes
//! initialization fail), driving an instance of either FMI version into each state of the
//! co-simulation state machine, a deterministic legal continuation to compare instances by, a
//! seeded PRNG, a C-formatting logger and stderr capture.
#![allow(dead_code)]

use fmi_export::{Causality, VarType, Variable};
#[allow(unused_imports)]
pub use fmi_import::{
    logged, messages, time_scale, under_qemu, under_valgrind, AnyLibrary, FmiVersion, Slave,
    VERSIONS,
};
use fmi_import::{Library, ERROR, OK};
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_int, c_void};
use std::sync::{Mutex, OnceLock};

pub mod me;

pub use fmi_import::CallbackFunctions;

/// The model names of the FMUs that some tests configure beyond what every FMU gets.
pub const MOTOR: &str = "InductionMotor";
pub const MODULATOR: &str = "DeltaSigmaModulator";
pub const PWM: &str = "PwmModulator";
pub const VECTOR: &str = "VectorDeltaSigmaModulator";

/// One FMU of `fmus.txt`, read from its model description.
#[derive(Debug)]
pub struct Fmu {
    model: String,
    crate_name: String,
    guid: String,
    variables: Vec<Variable>,
    /// How many variables only the FMI 3.0 description has (samples_per_step, block ports, …).
    fmi3_only: usize,
    /// The names and value references of the FMI-3.0-only variables.
    fmi3_vrs: Vec<(String, u32)>,
    /// The description has `<ModelExchange>`.
    model_exchange: bool,
    /// The number of continuous states (ModelStructure/Derivatives).
    states: usize,
    /// `providesDirectionalDerivative` and `maxOutputDerivativeOrder`.
    directional_derivative: bool,
    output_derivative_order: u32,
    /// `canInterpolateInputs` (FMI 2.0).
    interpolates_inputs: bool,
}

static FMUS: OnceLock<Vec<Fmu>> = OnceLock::new();

fn fmus() -> &'static [Fmu] {
    FMUS.get_or_init(|| {
        fmi_build::fmus()
            .into_iter()
            .map(|e| {
                let xml = fmi_build::source_xml(&e.model);
                let md = fmi_build::parse(&xml).unwrap_or_else(|err| panic!("{}: {err}", e.model));
                Fmu {
                    guid: fmi_build::fmi2_guid(&xml),
                    variables: md.variables.iter().map(fmi_build::layer_variable).collect(),
                    fmi3_only: md.fmi3_variables.len(),
                    fmi3_vrs: md
                        .fmi3_variables
                        .iter()
                        .map(|v| (v.name.clone(), v.value_reference))
                        .collect(),
                    model_exchange: md.model_exchange,
                    states: md.derivatives.len(),
                    directional_derivative: md.provides_directional_derivative,
                    output_derivative_order: md.max_output_derivative_order,
                    interpolates_inputs: md.can_interpolate_inputs,
                    crate_name: e.crate_name(),
                    model: e.model,
                }
            })
            .collect()
    })
}

/// An FMU under test (cheap to copy; compared by model name).
#[derive(Clone, Copy)]
pub struct Kind(&'static Fmu);

impl PartialEq for Kind {
    fn eq(&self, other: &Kind) -> bool {
        self.0.model == other.0.model
    }
}

impl Eq for Kind {}

impl std::fmt::Debug for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.model)
    }
}

/// Every FMU of `fmus.txt`, in its order.
pub fn kinds() -> Vec<Kind> {
    fmus().iter().map(Kind).collect()
}

/// The FMUs of `fmus.txt` whose description has `<ModelExchange>`.
pub fn me_kinds() -> Vec<Kind> {
    kinds().into_iter().filter(|k| k.model_exchange()).collect()
}

impl Kind {
    /// The FMU of `fmus.txt` with this model name.
    pub fn named(model: &str) -> Kind {
        kinds()
            .into_iter()
            .find(|k| k.name() == model)
            .unwrap_or_else(|| panic!("{model} is not in fmus.txt"))
    }
    pub fn motor() -> Kind {
        Kind::named(MOTOR)
    }
    pub fn modulator() -> Kind {
        Kind::named(MODULATOR)
    }
    pub fn pwm() -> Kind {
        Kind::named(PWM)
    }
    pub fn vector() -> Kind {
        Kind::named(VECTOR)
    }
    /// The per-leg or the vector ΔΣ modulator: the NTF design's parameters (the same value
    /// references in both), design_slip tunable, an overload that warns.
    pub fn designs_an_ntf(self) -> bool {
        self == Kind::modulator() || self == Kind::vector()
    }
    /// The model name (modelIdentifier).
    pub fn name(self) -> &'static str {
        &self.0.model
    }
    /// The description has `<ModelExchange>`: the FMU is a Model Exchange FMU too.
    pub fn model_exchange(self) -> bool {
        self.0.model_exchange
    }
    /// The description's `providesDirectionalDerivative`.
    pub fn directional_derivative(self) -> bool {
        self.0.directional_derivative
    }
    /// The description's `canInterpolateInputs`.
    pub fn interpolates_inputs(self) -> bool {
        self.0.interpolates_inputs
    }
    /// The description's `maxOutputDerivativeOrder`.
    pub fn output_derivative_order(self) -> u32 {
        self.0.output_derivative_order
    }
    /// The number of continuous states of its Model Exchange interface.
    pub fn states(self) -> usize {
        self.0.states
    }
    pub fn crate_name(self) -> &'static str {
        &self.0.crate_name
    }
    pub fn guid(self) -> &'static str {
        &self.0.guid
    }
    /// The next FMU of the list (another one).
    pub fn other(self) -> Kind {
        let all = kinds();
        let i = all.iter().position(|k| *k == self).unwrap();
        all[(i + 1) % all.len()]
    }
    /// The variable table (from the model description XML, as the FMU's is generated).
    pub fn variables(self) -> &'static [Variable] {
        &self.0.variables
    }
    /// How many variables only the FMI 3.0 description declares (samples_per_step, the block
    /// ports, the source's sample period).
    pub fn fmi3_only(self) -> usize {
        self.0.fmi3_only
    }
    /// The largest value reference `version` knows (its variables, FMI 3.0's `time` and its
    /// FMI-3.0-only variables).
    pub fn max_vr(self, version: FmiVersion) -> u32 {
        let table = self.variables_in(version).iter().map(|v| v.vr).max();
        let only3 = match version {
            FmiVersion::Fmi3 => self.0.fmi3_vrs.iter().map(|v| v.1).max(),
            FmiVersion::Fmi2 => None,
        };
        table.max(only3).expect("variables")
    }
    /// The value reference of an FMI-3.0-only variable (samples_per_step, a block port).
    pub fn fmi3_vr(self, name: &str) -> Option<u32> {
        self.0.fmi3_vrs.iter().find(|v| v.0 == name).map(|v| v.1)
    }
    pub fn variable(self, vr: u32, ty: VarType) -> Option<&'static Variable> {
        self.variables().iter().find(|v| v.vr == vr && v.ty == ty)
    }
    /// The value reference of the variable `name`.
    pub fn vr(self, name: &str) -> u32 {
        self.variables()
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("{self:?} has no variable {name}"))
            .vr
    }
    pub fn load(self) -> Library {
        Library::load(&fmi_import::release_library(self.crate_name())).unwrap()
    }
    /// The release library through `version`'s functions (the same `.so` exports both).
    pub fn load_as(self, version: FmiVersion) -> AnyLibrary {
        AnyLibrary::load(version, &fmi_import::release_library(self.crate_name())).unwrap()
    }
    /// The variables `version` exposes: the table, and FMI 3.0's `time`.
    pub fn variables_in(self, version: FmiVersion) -> Vec<Variable> {
        let mut v = self.variables().to_vec();
        if version == FmiVersion::Fmi3 {
            v.push(self.time());
        }
        v
    }
    /// FMI 3.0's independent variable.
    pub fn time(self) -> Variable {
        fmi_export::core::independent_variable(self.variables())
    }
    fn of(self, causality: Causality, ty: VarType) -> impl Iterator<Item = &'static Variable> {
        self.variables()
            .iter()
            .filter(move |v| v.causality == causality && v.ty == ty)
    }
    /// The (Real) inputs, in the table's order.
    pub fn inputs(self) -> Vec<u32> {
        self.of(Causality::Input, VarType::Real)
            .map(|v| v.vr)
            .collect()
    }
    /// A Real variable: the first input, or the first Real variable of an FMU without inputs.
    pub fn some_real(self) -> u32 {
        self.inputs().first().copied().unwrap_or_else(|| {
            self.variables()
                .iter()
                .find(|v| v.ty == VarType::Real)
                .expect("a Real variable")
                .vr
        })
    }
    /// Every Real output and calculated parameter.
    pub fn real_outputs(self) -> Vec<u32> {
        self.variables()
            .iter()
            .filter(|v| {
                v.ty == VarType::Real
                    && matches!(
                        v.causality,
                        Causality::Output | Causality::CalculatedParameter
                    )
            })
            .map(|v| v.vr)
            .collect()
    }
    /// Every Boolean output.
    pub fn boolean_outputs(self) -> Vec<u32> {
        self.of(Causality::Output, VarType::Boolean)
            .map(|v| v.vr)
            .collect()
    }
    pub fn step_size(self) -> f64 {
        1e-5
    }
    /// Deterministic inputs for step k (the motor: a 50 Hz balanced supply and a load; the
    /// vector modulator: balanced references; any other FMU: a 50 Hz sine reference on each
    /// input); `scale` distinguishes instances.
    pub fn inputs_at(self, k: u64, scale: f64) -> Vec<f64> {
        let t = k as f64 * self.step_size();
        let w = 2.0 * std::f64::consts::PI * 50.0;
        match self.name() {
            MOTOR => {
                let tau = 2.0 * std::f64::consts::PI / 3.0;
                let a = 320.0 * scale;
                vec![
                    a * (w * t).cos(),
                    a * (w * t - tau).cos(),
                    a * (w * t + tau).cos(),
                    0.5 * scale,
                ]
            }
            // three leg references: balanced (equal ones are pure common mode, which the
            // vector modulator ignores: it would sit at the zero vector)
            VECTOR => {
                let tau = 2.0 * std::f64::consts::PI / 3.0;
                [0.0, -tau, tau]
                    .map(|p| 190.0 * scale * (w * t + p).sin())
                    .to_vec()
            }
            _ => vec![190.0 * scale * (w * t).sin(); self.inputs().len()],
        }
    }
    /// Sets a parameter value that `fmi2ExitInitializationMode` refuses: the first Real
    /// parameter with a positive start value, negated (a clock, a resistance, an amplitude;
    /// cheaply: the modulator's is fs, refused before any NTF design runs).
    pub fn break_parameters(self, inst: &dyn Slave) {
        let (vr, x) = self
            .of(Causality::Parameter, VarType::Real)
            .find_map(|v| match v.start {
                Some(fmi_export::Start::Real(x)) if x > 0.0 => Some((v.vr, x)),
                _ => None,
            })
            .unwrap_or_else(|| panic!("{self:?} has no positive Real parameter"));
        assert_eq!(inst.set_real(&[vr], &[-x]), OK);
    }
}

/// The states of the FMI 2.0 co-simulation state machine an instance of a synchronous slave
/// can be driven into (StepFailed is not reachable: a failing step goes to Error).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
}

pub const STATES: [State; 5] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::Terminated,
    State::Error,
];

impl State {
    /// The state's name in `version`'s standard, as the FMUs' messages use it (FMI 3.0: Step
    /// Mode; its Terminated is also where an error leads).
    pub fn name(self, version: FmiVersion) -> String {
        version.name(&format!("{self:?}"))
    }
}

/// Steps taken before an instance counts as "StepComplete".
pub const STEPS_BEFORE: u64 = 3;

/// Drives a fresh instance into `state` by the shortest legal sequence.
pub fn drive(kind: Kind, inst: &dyn Slave, state: State) {
    match state {
        State::Instantiated => {}
        State::InitializationMode => {
            assert_eq!(inst.setup(0.0), OK);
            assert_eq!(inst.enter_init(), OK);
        }
        State::StepComplete | State::Terminated => {
            inst.initialize();
            for k in 0..STEPS_BEFORE {
                assert_eq!(inst.set_real(&kind.inputs(), &kind.inputs_at(k, 1.0)), OK);
                assert_eq!(
                    inst.do_step(k as f64 * kind.step_size(), kind.step_size()),
                    OK
                );
            }
            if state == State::Terminated {
                assert_eq!(inst.terminate(), OK);
            }
        }
        State::Error => {
            kind.break_parameters(inst);
            assert_eq!(inst.setup(0.0), OK);
            assert_eq!(inst.enter_init(), OK);
            assert_eq!(inst.exit_init(), ERROR);
        }
    }
}

/// Statuses and output bits of `n` steps from step `k0`.
pub fn run_steps(kind: Kind, inst: &dyn Slave, k0: u64, n: u64, scale: f64, out: &mut Vec<u64>) {
    let outputs = kind.real_outputs();
    let h = kind.step_size();
    for k in k0..k0 + n {
        out.push(inst.set_real(&kind.inputs(), &kind.inputs_at(k, scale)) as u64);
        out.push(inst.do_step(k as f64 * h, h) as u64);
        match inst.get_real(&outputs) {
            Ok(v) => out.extend(v.iter().map(|x| x.to_bits())),
            Err(s) => out.push(1000 + s as u64),
        }
    }
    for b in kind.boolean_outputs() {
        out.push(match inst.get_boolean(&[b]) {
            Ok(b) => b[0] as u64,
            Err(s) => 1000 + s as u64,
        });
    }
}

/// A legal sequence from `state` to a few steps of simulation: what an instance in `state`
/// produces from here, as statuses and output bits. Two instances in the same state must give
/// identical sequences.
pub fn continuation(kind: Kind, inst: &dyn Slave, state: State) -> Vec<u64> {
    let mut out = Vec::new();
    let full = |out: &mut Vec<u64>| {
        out.push(inst.setup(0.0) as u64);
        out.push(inst.enter_init() as u64);
        out.push(inst.exit_init() as u64);
        run_steps(kind, inst, 0, 10, 1.0, out);
    };
    let observe = |out: &mut Vec<u64>| match inst.get_real(&kind.real_outputs()) {
        Ok(v) => out.extend(v.iter().map(|x| x.to_bits())),
        Err(s) => out.push(1000 + s as u64),
    };
    match state {
        State::Instantiated => full(&mut out),
        State::InitializationMode => {
            observe(&mut out);
            out.push(inst.exit_init() as u64);
            run_steps(kind, inst, 0, 10, 1.0, &mut out);
        }
        State::StepComplete => run_steps(kind, inst, STEPS_BEFORE, 10, 1.0, &mut out),
        State::Terminated | State::Error => {
            observe(&mut out);
            out.push(inst.reset() as u64);
            full(&mut out);
        }
    }
    out
}

/// SplitMix64: small, seeded, good enough to drive a fuzzer.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// True with probability p.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// A logger that formats like a C master (fmpy's logger calls vsnprintf with the format and
/// the arguments it is given): the message is whatever `snprintf(fmt, arg)` produces (glibc's
/// on Linux, msvcrt's on Windows). The FMU's variadic call passes its first argument after the
/// format where this non-variadic callee receives it: a register on x86-64 System V and
/// aarch64 Linux, the sixth argument's stack slot on Windows x64 (`fmi_import::LoggerFn`).
pub unsafe extern "C" fn c_formatting_logger(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    _category: *const c_char,
    fmt: *const c_char,
    arg: *const c_char,
) {
    let mut buf = vec![0u8; 8192];
    // SAFETY: `fmt` is the FMU's NUL-terminated format; the one argument is a NUL-terminated
    // string when the format is "%s" (what the contract requires); `buf` is large enough and
    // snprintf truncates beyond it.
    let n = unsafe { libc::snprintf(buf.as_mut_ptr() as *mut c_char, buf.len(), fmt, arg) };
    buf.truncate(n.max(0) as usize);
    // SAFETY: env is the Mutex<Vec<(i32, String)>> passed as componentEnvironment.
    let log = unsafe { &*(env as *const Mutex<Vec<(i32, String)>>) };
    log.lock()
        .unwrap()
        .push((status, String::from_utf8_lossy(&buf).into_owned()));
}

pub type CLog = Mutex<Vec<(i32, String)>>;

pub fn c_callbacks(log: &CLog) -> CallbackFunctions {
    CallbackFunctions {
        logger: Some(c_formatting_logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const CLog as *mut c_void,
    }
}

/// The non-variadic FMI 3.0 logger into a CLog.
pub unsafe extern "C" fn c_log3(
    env: *mut c_void,
    status: c_int,
    _category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: env is the CLog passed as instanceEnvironment; the message is NUL-terminated.
    let (log, text) = unsafe {
        (
            &*(env as *const CLog),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    log.lock().unwrap().push((status, text));
}

/// fmi3InstantiateCoSimulation with raw arguments (NULL allowed everywhere), logging into `log`
/// (None: no logMessage callback).
pub fn instantiate3_raw(
    lib: &fmi_import::fmi3::Library,
    name: Option<&str>,
    token: Option<&str>,
    event_mode_used: u8,
    n_required: usize,
    log: Option<&CLog>,
) -> *mut c_void {
    let name = name.map(|s| CString::new(s).unwrap());
    let token = token.map(|s| CString::new(s).unwrap());
    let p = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
    let required = [0u32; 4];
    let env = log.map_or(std::ptr::null_mut(), |l| l as *const CLog as *mut c_void);
    // SAFETY: strings NUL-terminated or NULL; the log outlives the instance (the caller frees
    // the instance before it).
    unsafe {
        (lib.f.instantiate_co_simulation)(
            p(&name),
            p(&token),
            std::ptr::null(),
            0,
            0,
            event_mode_used,
            0,
            required.as_ptr(),
            n_required,
            env,
            log.map(|_| c_log3 as fmi_import::fmi3::LogMessageFn),
            None,
        )
    }
}

/// fmi2Instantiate with raw arguments (NULL allowed everywhere).
pub fn instantiate_raw(
    lib: &Library,
    name: Option<&str>,
    fmu_type: c_int,
    guid: Option<&str>,
    callbacks: *const CallbackFunctions,
) -> *mut c_void {
    let name = name.map(|s| CString::new(s).unwrap());
    let guid = guid.map(|s| CString::new(s).unwrap());
    let p = |s: &Option<CString>| s.as_ref().map_or(std::ptr::null(), |s| s.as_ptr());
    // SAFETY: strings NUL-terminated or NULL; callbacks NULL or pointing to a live struct
    // whose environment outlives the instance (the caller frees the instance before it).
    unsafe {
        (lib.f.instantiate)(
            p(&name),
            fmu_type,
            p(&guid),
            std::ptr::null(),
            callbacks,
            0,
            0,
        )
    }
}

static STDERR_LOCK: Mutex<()> = Mutex::new(());

/// Runs `f` with file descriptor 2 redirected to a temporary file and returns what was written
/// to it (the FMUs write there when they have no logger to use).
pub fn capture_stderr<T>(f: impl FnOnce() -> T) -> (T, String) {
    let _guard = STDERR_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let path = std::env::temp_dir().join(format!(
        "conformance-stderr-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let saved = stderr_redirect::to_file(&path);
    let r = f();
    stderr_redirect::restore(saved);
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let _ = std::fs::remove_file(&path);
    (r, text)
}

/// Where the FMUs' standard error goes: file descriptor 2 on Linux, the process's standard
/// error handle on Windows (what Rust's `eprintln!` writes to, looked up at each write).
#[cfg(unix)]
mod stderr_redirect {
    use std::ffi::CString;
    use std::os::raw::c_int;
    use std::path::Path;

    pub struct Saved {
        saved: c_int,
        file: c_int,
    }

    pub fn to_file(path: &Path) -> Saved {
        let cpath = CString::new(path.to_string_lossy().as_bytes()).unwrap();
        // SAFETY: plain POSIX calls on descriptors this module owns; `restore` puts fd 2 back.
        unsafe {
            let saved = libc::dup(2);
            let file = libc::open(
                cpath.as_ptr(),
                libc::O_CREAT | libc::O_TRUNC | libc::O_WRONLY,
                0o600,
            );
            assert!(saved >= 0 && file >= 0);
            libc::dup2(file, 2);
            Saved { saved, file }
        }
    }

    pub fn restore(s: Saved) {
        // SAFETY: the descriptors of `to_file`, each closed once.
        unsafe {
            libc::dup2(s.saved, 2);
            libc::close(s.saved);
            libc::close(s.file);
        }
    }
}

#[cfg(windows)]
mod stderr_redirect {
    use std::os::raw::c_void;
    use std::os::windows::io::AsRawHandle;
    use std::path::Path;

    const STD_ERROR_HANDLE: u32 = -12i32 as u32;

    #[link(name = "kernel32")]
    extern "system" {
        fn GetStdHandle(which: u32) -> *mut c_void;
        fn SetStdHandle(which: u32, handle: *mut c_void) -> i32;
    }

    pub struct Saved {
        saved: *mut c_void,
        _file: std::fs::File,
    }

    pub fn to_file(path: &Path) -> Saved {
        let file = std::fs::File::create(path).unwrap();
        // SAFETY: swapping the process's standard error handle for an open file's; `restore`
        // puts it back before the file closes.
        unsafe {
            let saved = GetStdHandle(STD_ERROR_HANDLE);
            assert_ne!(SetStdHandle(STD_ERROR_HANDLE, file.as_raw_handle()), 0);
            Saved { saved, _file: file }
        }
    }

    pub fn restore(s: Saved) {
        // SAFETY: the handle `to_file` saved.
        unsafe { SetStdHandle(STD_ERROR_HANDLE, s.saved) };
    }
}

pub fn c_string(p: *const c_char) -> String {
    assert!(!p.is_null());
    // SAFETY: a NUL-terminated string returned by the FMU.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// Environment variable as a number, with a default.
pub fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
