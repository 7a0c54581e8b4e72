//! Model Exchange at the C ABI, for either FMI version: the ME functions of the release
//! library (FMI 2.0's resolved here, FMI 3.0's are the importer's), an ME instance (the calls
//! common to both interfaces through [`Slave`]), the ME states an instance can be driven into
//! and a deterministic continuation from each (explicit Euler steps as a solver would take
//! them), to compare an instance with a fresh one.

use super::{Kind, STEPS_BEFORE};
use fmi_import::{AnyLibrary, FmiVersion, Log, SharedLibrary, Slave, ERROR, OK};
use std::os::raw::{c_int, c_void};

/// `fmi2EventInfo`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventInfo2 {
    pub new_discrete_states_needed: c_int,
    pub terminate_simulation: c_int,
    pub nominals_of_continuous_states_changed: c_int,
    pub values_of_continuous_states_changed: c_int,
    pub next_event_time_defined: c_int,
    pub next_event_time: f64,
}

type C = *mut c_void;

/// Declares the FMI 2.0 Model Exchange functions and their resolution from one list.
macro_rules! fmi2_me_functions {
    ($($field:ident : $sym:literal : fn($($arg:ty),*) -> $ret:ty;)*) => {
        /// The FMI 2.0 Model Exchange functions (the importer resolves the Co-Simulation ones).
        pub struct Fmi2Me {
            $(pub $field: unsafe extern "C" fn($($arg),*) -> $ret,)*
            // Dropped after the functions, which point into it.
            _lib: SharedLibrary,
        }
        impl Fmi2Me {
            fn load(kind: Kind) -> Fmi2Me {
                let path = fmi_import::release_library(kind.crate_name());
                // SAFETY: the FMU library (already loaded by the importer: a reference more).
                let lib = unsafe { SharedLibrary::open(&path) }.unwrap();
                Fmi2Me {
                    $($field: {
                        let f = lib.symbol($sym);
                        assert!(!f.is_null(), "{kind:?}: {} is not exported", $sym);
                        // SAFETY: the symbol has the FMI 2.0 signature declared here.
                        unsafe {
                            std::mem::transmute::<*mut c_void, unsafe extern "C" fn($($arg),*) -> $ret>(f)
                        }
                    },)*
                    _lib: lib,
                }
            }
        }
    };
}

fmi2_me_functions! {
    enter_event_mode: "fmi2EnterEventMode": fn(C) -> c_int;
    new_discrete_states: "fmi2NewDiscreteStates": fn(C, *mut EventInfo2) -> c_int;
    enter_continuous_time_mode: "fmi2EnterContinuousTimeMode": fn(C) -> c_int;
    completed_integrator_step: "fmi2CompletedIntegratorStep": fn(C, c_int, *mut c_int, *mut c_int) -> c_int;
    set_time: "fmi2SetTime": fn(C, f64) -> c_int;
    set_continuous_states: "fmi2SetContinuousStates": fn(C, *const f64, usize) -> c_int;
    get_derivatives: "fmi2GetDerivatives": fn(C, *mut f64, usize) -> c_int;
    get_event_indicators: "fmi2GetEventIndicators": fn(C, *mut f64, usize) -> c_int;
    get_continuous_states: "fmi2GetContinuousStates": fn(C, *mut f64, usize) -> c_int;
    get_nominals_of_continuous_states: "fmi2GetNominalsOfContinuousStates": fn(C, *mut f64, usize) -> c_int;
}

/// The release library of an FMU, with its Model Exchange functions, in one FMI version.
pub struct MeLibrary {
    pub kind: Kind,
    pub lib: AnyLibrary,
    fmi2: Option<Fmi2Me>,
}

// SAFETY: function pointers and a dlopen handle, immutable after loading (as the importer's).
unsafe impl Send for MeLibrary {}
// SAFETY: as above.
unsafe impl Sync for MeLibrary {}

/// The arrays of the state vector's length (and the event indicators').
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Array {
    States,
    Derivatives,
    Nominals,
    EventIndicators,
}

impl MeLibrary {
    pub fn load(kind: Kind, version: FmiVersion) -> MeLibrary {
        MeLibrary {
            kind,
            lib: kind.load_as(version),
            fmi2: (version == FmiVersion::Fmi2).then(|| Fmi2Me::load(kind)),
        }
    }
    pub fn version(&self) -> FmiVersion {
        self.lib.version()
    }
    pub fn fmi2(&self) -> &Fmi2Me {
        self.fmi2.as_ref().expect("an FMI 2.0 library")
    }
    /// A Model Exchange instance (panics if the FMU refuses).
    pub fn instantiate(&self, name: &str) -> MeInstance<'_> {
        let (inst, log) = self
            .lib
            .instantiate_model_exchange(name, self.kind.guid(), false);
        let inst = inst.unwrap_or_else(|| {
            panic!(
                "{:?} {:?}: ME instantiation refused: {:?}",
                self.version(),
                self.kind,
                super::messages(&log)
            )
        });
        MeInstance {
            lib: self,
            inst,
            log,
        }
    }
    /// A Co-Simulation instance of the same library.
    pub fn instantiate_cs(&self, name: &str) -> (Box<dyn Slave + '_>, Log) {
        let (inst, log) = self.lib.instantiate(name, self.kind.guid(), false);
        (inst.expect("CS instantiation"), log)
    }
}

/// A Model Exchange instance: [`Slave`] for the calls both interfaces have, and the ME calls.
pub struct MeInstance<'a> {
    pub lib: &'a MeLibrary,
    pub inst: Box<dyn Slave + 'a>,
    pub log: Log,
}

impl<'a> std::ops::Deref for MeInstance<'a> {
    type Target = dyn Slave + 'a;
    fn deref(&self) -> &(dyn Slave + 'a) {
        &*self.inst
    }
}

impl MeInstance<'_> {
    pub fn c(&self) -> *mut c_void {
        self.inst.raw()
    }
    fn v(&self) -> FmiVersion {
        self.lib.version()
    }
    fn f3(&self) -> &fmi_import::fmi3::Functions {
        &self.lib.lib.fmi3().expect("FMI 3.0").f
    }
    /// The messages logged since entry `from`.
    pub fn logs_since(&self, from: usize) -> Vec<String> {
        self.log.lock().unwrap()[from..]
            .iter()
            .map(|e| e.message.clone())
            .collect()
    }
    pub fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    pub fn enter_event_mode(&self) -> i32 {
        // SAFETY: live instance.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => (self.lib.fmi2().enter_event_mode)(self.c()),
                FmiVersion::Fmi3 => (self.f3().enter_event_mode)(self.c()),
            }
        }
    }
    /// fmi2NewDiscreteStates / fmi3UpdateDiscreteStates: the status and (discrete states need
    /// an update, terminate, nominals changed, values changed, next event time defined).
    pub fn new_discrete_states(&self) -> (i32, [bool; 5]) {
        // SAFETY: live instance, valid output pointers.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => {
                    let mut e = EventInfo2 {
                        new_discrete_states_needed: 7,
                        terminate_simulation: 7,
                        nominals_of_continuous_states_changed: 7,
                        values_of_continuous_states_changed: 7,
                        next_event_time_defined: 7,
                        next_event_time: f64::NAN,
                    };
                    let s = (self.lib.fmi2().new_discrete_states)(self.c(), &mut e);
                    (
                        s,
                        [
                            e.new_discrete_states_needed != 0,
                            e.terminate_simulation != 0,
                            e.nominals_of_continuous_states_changed != 0,
                            e.values_of_continuous_states_changed != 0,
                            e.next_event_time_defined != 0,
                        ],
                    )
                }
                FmiVersion::Fmi3 => {
                    let mut b = [7u8; 5];
                    let mut t = f64::NAN;
                    let [b0, b1, b2, b3, b4] = &mut b;
                    let s =
                        (self.f3().update_discrete_states)(self.c(), b0, b1, b2, b3, b4, &mut t);
                    (s, b.map(|x| x != 0))
                }
            }
        }
    }
    /// fmi2NewDiscreteStates with a NULL eventInfo (FMI 3.0: all flags NULL, which is legal).
    pub fn new_discrete_states_null(&self) -> i32 {
        use std::ptr::null_mut as n;
        // SAFETY: live instance; NULL pointers are the point.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => (self.lib.fmi2().new_discrete_states)(self.c(), n()),
                FmiVersion::Fmi3 => {
                    (self.f3().update_discrete_states)(self.c(), n(), n(), n(), n(), n(), n())
                }
            }
        }
    }
    pub fn enter_continuous_time_mode(&self) -> i32 {
        // SAFETY: live instance.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => (self.lib.fmi2().enter_continuous_time_mode)(self.c()),
                FmiVersion::Fmi3 => (self.f3().enter_continuous_time_mode)(self.c()),
            }
        }
    }
    /// The status and (enter event mode, terminate simulation).
    pub fn completed_integrator_step(&self) -> (i32, bool, bool) {
        // SAFETY: live instance, valid output pointers.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => {
                    let (mut e, mut t) = (7, 7);
                    let s =
                        (self.lib.fmi2().completed_integrator_step)(self.c(), 1, &mut e, &mut t);
                    (s, e != 0, t != 0)
                }
                FmiVersion::Fmi3 => {
                    let (mut e, mut t) = (7u8, 7u8);
                    let s = (self.f3().completed_integrator_step)(self.c(), 1, &mut e, &mut t);
                    (s, e != 0, t != 0)
                }
            }
        }
    }
    /// fmi2CompletedIntegratorStep with NULL flags.
    pub fn completed_integrator_step_null(&self) -> i32 {
        use std::ptr::null_mut as n;
        // SAFETY: live instance; NULL pointers are the point.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => {
                    (self.lib.fmi2().completed_integrator_step)(self.c(), 1, n(), n())
                }
                FmiVersion::Fmi3 => (self.f3().completed_integrator_step)(self.c(), 1, n(), n()),
            }
        }
    }
    pub fn set_time(&self, t: f64) -> i32 {
        // SAFETY: live instance.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => (self.lib.fmi2().set_time)(self.c(), t),
                FmiVersion::Fmi3 => (self.f3().set_time)(self.c(), t),
            }
        }
    }
    /// fmi*SetContinuousStates with a raw array.
    ///
    /// # Safety
    /// `x` NULL or valid for `n` values.
    pub unsafe fn set_states_raw(&self, x: *const f64, n: usize) -> i32 {
        // SAFETY: as documented.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => (self.lib.fmi2().set_continuous_states)(self.c(), x, n),
                FmiVersion::Fmi3 => (self.f3().set_continuous_states)(self.c(), x, n),
            }
        }
    }
    pub fn set_states(&self, x: &[f64]) -> i32 {
        // SAFETY: a valid slice.
        unsafe { self.set_states_raw(x.as_ptr(), x.len()) }
    }
    /// One of the getters of an array, raw.
    ///
    /// # Safety
    /// `v` NULL or valid for `n` values.
    pub unsafe fn get_raw(&self, a: Array, v: *mut f64, n: usize) -> i32 {
        // SAFETY: as documented.
        unsafe {
            match self.v() {
                FmiVersion::Fmi2 => {
                    let f = self.lib.fmi2();
                    match a {
                        Array::States => (f.get_continuous_states)(self.c(), v, n),
                        Array::Derivatives => (f.get_derivatives)(self.c(), v, n),
                        Array::Nominals => (f.get_nominals_of_continuous_states)(self.c(), v, n),
                        Array::EventIndicators => (f.get_event_indicators)(self.c(), v, n),
                    }
                }
                FmiVersion::Fmi3 => {
                    let f = self.f3();
                    match a {
                        Array::States => (f.get_continuous_states)(self.c(), v, n),
                        Array::Derivatives => (f.get_continuous_state_derivatives)(self.c(), v, n),
                        Array::Nominals => (f.get_nominals_of_continuous_states)(self.c(), v, n),
                        Array::EventIndicators => (f.get_event_indicators)(self.c(), v, n),
                    }
                }
            }
        }
    }
    /// An array of `n` values (NaN where the FMU wrote nothing).
    pub fn get(&self, a: Array, n: usize) -> (i32, Vec<f64>) {
        let mut v = vec![f64::NAN; n];
        // SAFETY: room for n values.
        let s = unsafe { self.get_raw(a, v.as_mut_ptr(), n) };
        (s, v)
    }
    pub fn states(&self) -> Vec<f64> {
        let (s, x) = self.get(Array::States, self.lib.kind.states());
        assert_eq!(s, OK, "{}", self.fname("fmi2GetContinuousStates"));
        x
    }
    pub fn derivatives(&self) -> Vec<f64> {
        let (s, x) = self.get(Array::Derivatives, self.lib.kind.states());
        assert_eq!(s, OK, "{}", self.fname("fmi2GetDerivatives"));
        x
    }
    /// FMI 3.0 fmi3GetNumberOfContinuousStates / …EventIndicators.
    pub fn number_of(&self, states: bool) -> (i32, usize) {
        let f = self.f3();
        let mut n = usize::MAX;
        // SAFETY: live instance, valid output pointer.
        let s = unsafe {
            if states {
                (f.get_number_of_continuous_states)(self.c(), &mut n)
            } else {
                (f.get_number_of_event_indicators)(self.c(), &mut n)
            }
        };
        (s, n)
    }
    /// The name of an ME function in this instance's version (FMI 2.0 name given).
    pub fn me_name(&self, fmi2: &str) -> String {
        me_function_name(self.v(), fmi2)
    }
}

/// FMI 3.0's name for an FMI 2.0 Model Exchange function.
pub fn me_function_name(v: FmiVersion, fmi2: &str) -> String {
    match (v, fmi2) {
        (FmiVersion::Fmi2, _) => fmi2.to_string(),
        (_, "fmi2NewDiscreteStates") => "fmi3UpdateDiscreteStates".into(),
        (_, "fmi2GetDerivatives") => "fmi3GetContinuousStateDerivatives".into(),
        (_, f) => f.replacen("fmi2", "fmi3", 1),
    }
}

/// The states of the Model Exchange state machine an instance can be driven into (FMI 2.0
/// §3.2.3, FMI 3.0 §3.2; FMI 3.0 names Error "Terminated", as the Co-Simulation tests do).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeState {
    Instantiated,
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
    Error,
}

pub const ME_STATES: [MeState; 6] = [
    MeState::Instantiated,
    MeState::InitializationMode,
    MeState::EventMode,
    MeState::ContinuousTimeMode,
    MeState::Terminated,
    MeState::Error,
];

impl MeState {
    /// The name the FMUs' messages use in `v`.
    pub fn name(self, v: FmiVersion) -> &'static str {
        match (self, v) {
            (MeState::Error, FmiVersion::Fmi3) => "Terminated",
            (MeState::Instantiated, _) => "Instantiated",
            (MeState::InitializationMode, _) => "InitializationMode",
            (MeState::EventMode, _) => "EventMode",
            (MeState::ContinuousTimeMode, _) => "ContinuousTimeMode",
            (MeState::Terminated, _) => "Terminated",
            (MeState::Error, _) => "Error",
        }
    }
}

/// The solver's step of the continuations.
pub const H: f64 = 1e-5;

/// Inputs at time t (as [`Kind::inputs_at`], by time).
pub fn inputs_at_time(kind: Kind, t: f64) -> Vec<f64> {
    kind.inputs_at((t / kind.step_size()).round() as u64, 1.0)
}

/// `n` explicit-Euler steps from time `t0` in Continuous-Time Mode, as statuses and bits of
/// the states, derivatives and outputs (the ME outputs: every Real output that is not a
/// per-step average).
pub fn euler_steps(inst: &MeInstance, t0: f64, n: usize, out: &mut Vec<u64>) {
    let kind = inst.lib.kind;
    let nx = kind.states();
    let outputs = kind.real_outputs();
    for k in 0..n {
        let t = t0 + k as f64 * H;
        out.push(inst.set_real(&kind.inputs(), &inputs_at_time(kind, t)) as u64);
        out.push(inst.set_time(t) as u64);
        let (s, x) = inst.get(Array::States, nx);
        out.push(s as u64);
        let (s, dx) = inst.get(Array::Derivatives, nx);
        out.push(s as u64);
        let x1: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + H * d).collect();
        out.extend(x1.iter().map(|v| v.to_bits()));
        out.push(inst.set_time(t + H) as u64);
        out.push(inst.set_states(&x1) as u64);
        let (s, e, stop) = inst.completed_integrator_step();
        out.extend([s as u64, e as u64, stop as u64]);
        match inst.get_real(&outputs) {
            Ok(v) => out.extend(v.iter().map(|x| x.to_bits())),
            Err(s) => out.push(1000 + s as u64),
        }
    }
}

/// Time of an instance driven into Event or Continuous-Time Mode: after [`STEPS_BEFORE`]
/// solver steps.
pub fn driven_time() -> f64 {
    STEPS_BEFORE as f64 * H
}

/// Drives a fresh ME instance into `state` by the shortest legal sequence (Event and
/// Continuous-Time Mode after a few solver steps and an event iteration).
pub fn drive_me(inst: &MeInstance, state: MeState) {
    let kind = inst.lib.kind;
    match state {
        MeState::Instantiated => {}
        MeState::InitializationMode => {
            assert_eq!(inst.setup(0.0), OK);
            assert_eq!(inst.enter_init(), OK);
        }
        MeState::EventMode | MeState::ContinuousTimeMode | MeState::Terminated => {
            inst.initialize();
            assert_eq!(inst.new_discrete_states().0, OK);
            assert_eq!(inst.enter_continuous_time_mode(), OK);
            let mut sink = Vec::new();
            euler_steps(inst, 0.0, STEPS_BEFORE as usize, &mut sink);
            assert!(
                sink.iter().all(|&s| s != ERROR as u64),
                "{:?} {kind:?}: the driving steps failed: {:?}",
                inst.v(),
                super::messages(&inst.log)
            );
            match state {
                MeState::EventMode => {
                    assert_eq!(inst.enter_event_mode(), OK);
                    assert_eq!(inst.new_discrete_states().0, OK);
                }
                MeState::Terminated => assert_eq!(inst.terminate(), OK),
                _ => {}
            }
        }
        MeState::Error => {
            kind.break_parameters(&*inst.inst);
            assert_eq!(inst.setup(0.0), OK);
            assert_eq!(inst.enter_init(), OK);
            assert_eq!(inst.exit_init(), ERROR);
        }
    }
}

/// A legal sequence from `state` on: what an ME instance in `state` produces from here. Two
/// instances in the same state give identical sequences.
pub fn me_continuation(inst: &MeInstance, state: MeState) -> Vec<u64> {
    let kind = inst.lib.kind;
    let mut out = Vec::new();
    let observe = |out: &mut Vec<u64>| match inst.get_real(&kind.real_outputs()) {
        Ok(v) => out.extend(v.iter().map(|x| x.to_bits())),
        Err(s) => out.push(1000 + s as u64),
    };
    let from_event_mode = |out: &mut Vec<u64>, t0: f64| {
        let (s, flags) = inst.new_discrete_states();
        out.push(s as u64);
        out.extend(flags.map(|b| b as u64));
        out.push(inst.enter_continuous_time_mode() as u64);
        euler_steps(inst, t0, 6, out);
    };
    let full = |out: &mut Vec<u64>| {
        out.push(inst.setup(0.0) as u64);
        out.push(inst.enter_init() as u64);
        out.push(inst.exit_init() as u64);
        from_event_mode(out, 0.0);
    };
    match state {
        MeState::Instantiated => full(&mut out),
        MeState::InitializationMode => {
            observe(&mut out);
            out.push(inst.exit_init() as u64);
            from_event_mode(&mut out, 0.0);
        }
        MeState::EventMode => {
            observe(&mut out);
            from_event_mode(&mut out, driven_time());
        }
        MeState::ContinuousTimeMode => {
            observe(&mut out);
            euler_steps(inst, driven_time(), 6, &mut out);
        }
        MeState::Terminated | MeState::Error => {
            observe(&mut out);
            out.push(inst.reset() as u64);
            full(&mut out);
        }
    }
    out
}
