//! A minimal FMI 2.0 and FMI 3.0 co-simulation importer: loads an FMU's shared object with
//! `dlopen`, resolves every `fmi2*` (here) or `fmi3*` ([`fmi3`]) function, and wraps an
//! instance in a small safe API. [`Slave`] is that API for either version, so that a test runs
//! against both ([`AnyLibrary`] loads either). Used by the integration tests (C-ABI behaviour,
//! co-simulation) and the benchmarks; log messages are collected so tests can assert on them.

use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_int, c_uint, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

pub const OK: i32 = 0;
pub const WARNING: i32 = 1;
pub const DISCARD: i32 = 2;
pub const ERROR: i32 = 3;
pub const FATAL: i32 = 4;

/// The logger as an FMU calls it, `logger(env, name, status, category, "%s", message)`.
/// Stable Rust cannot define a variadic function; a callee declared with the one `%s` argument
/// explicitly receives it on each platform the FMUs ship for, because there a variadic call
/// passes integer and pointer arguments as a plain call does: in the first six registers on
/// x86-64 System V, in x0–x7 on aarch64 Linux (AAPCS64; Apple's arm64 would differ), and on
/// Windows x64 in rcx, rdx, r8, r9 and then on the stack at the same slots. Our FMUs always
/// log with exactly "%s"; the conformance suite runs through this callee on all three.
type LoggerFn = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const c_char,
);

#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

/// One logged message: status, category, text.
#[derive(Clone, Debug)]
pub struct LogEntry {
    pub status: i32,
    pub category: String,
    pub message: String,
}

pub type Log = Arc<Mutex<Vec<LogEntry>>>;

/// True if some logged message contains `needle` with the given status.
pub fn logged(log: &Log, status: i32, needle: &str) -> bool {
    log.lock()
        .unwrap()
        .iter()
        .any(|e| e.status == status && e.message.contains(needle))
}

/// Every logged message as "[status category] message", for an assertion's text.
pub fn messages(log: &Log) -> Vec<String> {
    log.lock()
        .unwrap()
        .iter()
        .map(|e| format!("[{} {}] {}", e.status, e.category, e.message))
        .collect()
}

unsafe extern "C" fn collect_log(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    category: *const c_char,
    fmt: *const c_char,
    arg: *const c_char,
) {
    // SAFETY: env is the Mutex<Vec<LogEntry>> we passed as componentEnvironment; strings are
    // NUL-terminated per the FMI contract; with fmt == "%s" the message is `arg`.
    unsafe {
        let log = &*(env as *const Mutex<Vec<LogEntry>>);
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        let message = if text(fmt) == "%s" {
            text(arg)
        } else {
            format!("(format {:?})", text(fmt))
        };
        if let Ok(mut l) = log.lock() {
            l.push(LogEntry {
                status,
                category: text(category),
                message,
            });
        }
    }
}

unsafe extern "C" fn alloc_memory(n: usize, size: usize) -> *mut c_void {
    // SAFETY: plain calloc, as the FMI standard's sample importer does.
    unsafe { libc::calloc(n, size) }
}
unsafe extern "C" fn free_memory(p: *mut c_void) {
    // SAFETY: p came from alloc_memory (calloc) or is NULL.
    unsafe { libc::free(p) }
}

macro_rules! fmi_functions {
    ($($field:ident : $sym:literal : fn($($arg:ty),*) -> $ret:ty;)*) => {
        /// Every FMI 2.0 common and co-simulation function of the loaded library.
        #[allow(non_snake_case)]
        pub struct Functions { $(pub $field: unsafe extern "C" fn($($arg),*) -> $ret,)* }
        impl Functions {
            /// # Safety
            /// `lib` is an FMI 2.0 library.
            unsafe fn resolve(lib: &SharedLibrary) -> Result<Self, String> {
                Ok(Functions { $($field: {
                    let p = lib.symbol($sym);
                    if p.is_null() { return Err(format!("symbol {} missing (a library built without its feature fmi-exports? scripts/build-fmus builds it with)", $sym)); }
                    // SAFETY: function pointer of the declared FMI signature.
                    unsafe { std::mem::transmute::<*mut c_void, unsafe extern "C" fn($($arg),*) -> $ret>(p) }
                },)* })
            }
        }
    };
}

type C = *mut c_void;
type Str = *const c_char;
type Vr = *const c_uint;

fmi_functions! {
    get_types_platform: "fmi2GetTypesPlatform": fn() -> Str;
    get_version: "fmi2GetVersion": fn() -> Str;
    set_debug_logging: "fmi2SetDebugLogging": fn(C, c_int, usize, *const Str) -> c_int;
    instantiate: "fmi2Instantiate": fn(Str, c_int, Str, Str, *const CallbackFunctions, c_int, c_int) -> C;
    free_instance: "fmi2FreeInstance": fn(C) -> ();
    setup_experiment: "fmi2SetupExperiment": fn(C, c_int, f64, f64, c_int, f64) -> c_int;
    enter_initialization_mode: "fmi2EnterInitializationMode": fn(C) -> c_int;
    exit_initialization_mode: "fmi2ExitInitializationMode": fn(C) -> c_int;
    terminate: "fmi2Terminate": fn(C) -> c_int;
    reset: "fmi2Reset": fn(C) -> c_int;
    get_real: "fmi2GetReal": fn(C, Vr, usize, *mut f64) -> c_int;
    get_integer: "fmi2GetInteger": fn(C, Vr, usize, *mut c_int) -> c_int;
    get_boolean: "fmi2GetBoolean": fn(C, Vr, usize, *mut c_int) -> c_int;
    get_string: "fmi2GetString": fn(C, Vr, usize, *mut Str) -> c_int;
    set_real: "fmi2SetReal": fn(C, Vr, usize, *const f64) -> c_int;
    set_integer: "fmi2SetInteger": fn(C, Vr, usize, *const c_int) -> c_int;
    set_boolean: "fmi2SetBoolean": fn(C, Vr, usize, *const c_int) -> c_int;
    set_string: "fmi2SetString": fn(C, Vr, usize, *const Str) -> c_int;
    get_fmu_state: "fmi2GetFMUstate": fn(C, *mut C) -> c_int;
    set_fmu_state: "fmi2SetFMUstate": fn(C, C) -> c_int;
    free_fmu_state: "fmi2FreeFMUstate": fn(C, *mut C) -> c_int;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize": fn(C, C, *mut usize) -> c_int;
    serialize_fmu_state: "fmi2SerializeFMUstate": fn(C, C, *mut c_char, usize) -> c_int;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate": fn(C, *const c_char, usize, *mut C) -> c_int;
    get_directional_derivative: "fmi2GetDirectionalDerivative": fn(C, Vr, usize, Vr, usize, *const f64, *mut f64) -> c_int;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives": fn(C, Vr, usize, *const c_int, *const f64) -> c_int;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives": fn(C, Vr, usize, *const c_int, *mut f64) -> c_int;
    do_step: "fmi2DoStep": fn(C, f64, f64, c_int) -> c_int;
    cancel_step: "fmi2CancelStep": fn(C) -> c_int;
    get_status: "fmi2GetStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_real_status: "fmi2GetRealStatus": fn(C, c_int, *mut f64) -> c_int;
    get_integer_status: "fmi2GetIntegerStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_boolean_status: "fmi2GetBooleanStatus": fn(C, c_int, *mut c_int) -> c_int;
    get_string_status: "fmi2GetStringStatus": fn(C, c_int, *mut Str) -> c_int;
}

/// A loaded FMU shared object.
pub struct Library {
    pub f: Functions,
    // Dropped after `f`, whose pointers point into it.
    _lib: SharedLibrary,
}

impl Library {
    pub fn load(path: &Path) -> Result<Library, String> {
        // SAFETY: loading an FMU library runs its initializers.
        let lib = unsafe { SharedLibrary::open(path)? };
        // SAFETY: an FMI library; the functions live as long as `lib`, which Library owns.
        let f = unsafe { Functions::resolve(&lib)? };
        Ok(Library { f, _lib: lib })
    }

    /// Instantiates a co-simulation slave; `None` if the FMU refused (see the log).
    pub fn instantiate(
        &self,
        name: &str,
        guid: &str,
        logging_on: bool,
    ) -> (Option<Instance<'_>>, Log) {
        self.instantiate_raw(name, 1, guid, logging_on)
    }

    pub fn instantiate_raw(
        &self,
        name: &str,
        fmu_type: i32,
        guid: &str,
        logging_on: bool,
    ) -> (Option<Instance<'_>>, Log) {
        let log: Log = Arc::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(collect_log),
            allocate_memory: Some(alloc_memory),
            free_memory: Some(free_memory),
            step_finished: None,
            component_environment: Arc::as_ptr(&log) as *mut c_void,
        });
        let (n, g) = (CString::new(name).unwrap(), CString::new(guid).unwrap());
        let res = CString::new("file:///nonexistent/resources").unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance (kept in Instance).
        let c = unsafe {
            (self.f.instantiate)(
                n.as_ptr(),
                fmu_type,
                g.as_ptr(),
                res.as_ptr(),
                &*callbacks,
                0,
                logging_on as c_int,
            )
        };
        let inst = (!c.is_null()).then(|| Instance {
            lib: self,
            c,
            _callbacks: callbacks,
            _log: log.clone(),
        });
        (inst, log)
    }
}

/// A live FMU instance; freed on drop.
pub struct Instance<'a> {
    lib: &'a Library,
    pub c: *mut c_void,
    _callbacks: Box<CallbackFunctions>,
    _log: Log,
}

// SAFETY: an instance is used by one thread at a time (FMI rule); the FMUs keep no global state.
unsafe impl Send for Instance<'_> {}

/// An FMU state handle owned by the importer.
pub struct FmuState(pub *mut c_void);

impl Instance<'_> {
    pub fn f(&self) -> &Functions {
        &self.lib.f
    }

    pub fn setup(&self, start: f64) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.setup_experiment)(self.c, 0, 0.0, start, 0, 0.0) }
    }
    pub fn enter_init(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.enter_initialization_mode)(self.c) }
    }
    pub fn exit_init(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.exit_initialization_mode)(self.c) }
    }
    /// setup(0), enter and exit initialization mode; panics with the status if any does not
    /// return OK (a warning too: a test that expects one makes the three calls itself).
    pub fn initialize(&self) {
        assert_eq!(self.setup(0.0), OK);
        assert_eq!(self.enter_init(), OK);
        assert_eq!(self.exit_init(), OK);
    }
    pub fn do_step(&self, t: f64, h: f64) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.do_step)(self.c, t, h, 1) }
    }
    pub fn terminate(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.terminate)(self.c) }
    }
    pub fn reset(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.reset)(self.c) }
    }
    pub fn set_real(&self, vr: &[u32], v: &[f64]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_real)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_real(&self, vr: &[u32]) -> Result<Vec<f64>, i32> {
        let mut v = vec![0.0; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe { (self.lib.f.get_real)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        if s == OK {
            Ok(v)
        } else {
            Err(s)
        }
    }
    pub fn real(&self, vr: u32) -> f64 {
        self.get_real(&[vr]).expect("fmi2GetReal")[0]
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_integer)(self.c, vr.as_ptr(), vr.len(), v.as_ptr()) }
    }
    pub fn get_integer(&self, vr: &[u32]) -> Result<Vec<i32>, i32> {
        let mut v = vec![0; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe { (self.lib.f.get_integer)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        if s == OK {
            Ok(v)
        } else {
            Err(s)
        }
    }
    pub fn set_boolean(&self, vr: &[u32], v: &[bool]) -> i32 {
        let b: Vec<c_int> = v.iter().map(|x| *x as c_int).collect();
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_boolean)(self.c, vr.as_ptr(), vr.len(), b.as_ptr()) }
    }
    pub fn get_boolean(&self, vr: &[u32]) -> Result<Vec<bool>, i32> {
        let mut v = vec![0; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe { (self.lib.f.get_boolean)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        if s == OK {
            Ok(v.into_iter().map(|x| x != 0).collect())
        } else {
            Err(s)
        }
    }
    pub fn set_string(&self, vr: &[u32], v: &[&str]) -> i32 {
        let owned: Vec<CString> = v.iter().map(|s| CString::new(*s).unwrap()).collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: arrays of equal length, strings alive for the call.
        unsafe { (self.lib.f.set_string)(self.c, vr.as_ptr(), vr.len(), ptrs.as_ptr()) }
    }
    pub fn get_string(&self, vr: &[u32]) -> Result<Vec<String>, i32> {
        let mut v: Vec<*const c_char> = vec![std::ptr::null(); vr.len()];
        // SAFETY: arrays of equal length; the returned strings are copied before the next call.
        let s = unsafe { (self.lib.f.get_string)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        if s != OK {
            return Err(s);
        }
        // SAFETY: the FMU returned NUL-terminated strings valid until its next call.
        Ok(v.iter()
            .map(|p| unsafe { CStr::from_ptr(*p) }.to_string_lossy().into_owned())
            .collect())
    }
    pub fn set_debug_logging(&self, on: bool, categories: &[&str]) -> i32 {
        let owned: Vec<CString> = categories
            .iter()
            .map(|s| CString::new(*s).unwrap())
            .collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: array of n NUL-terminated strings.
        unsafe { (self.lib.f.set_debug_logging)(self.c, on as c_int, ptrs.len(), ptrs.as_ptr()) }
    }
    pub fn get_state(&self) -> Result<FmuState, i32> {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: live instance, out pointer.
        let st = unsafe { (self.lib.f.get_fmu_state)(self.c, &mut s) };
        if st == OK {
            Ok(FmuState(s))
        } else {
            Err(st)
        }
    }
    pub fn set_state(&self, s: &FmuState) -> i32 {
        // SAFETY: state from this FMU.
        unsafe { (self.lib.f.set_fmu_state)(self.c, s.0) }
    }
    pub fn free_state(&self, mut s: FmuState) -> i32 {
        // SAFETY: state from this FMU, freed once.
        unsafe { (self.lib.f.free_fmu_state)(self.c, &mut s.0) }
    }
    pub fn serialize(&self, s: &FmuState) -> Result<Vec<u8>, i32> {
        let mut n = 0usize;
        // SAFETY: state from this FMU, out pointer.
        let st = unsafe { (self.lib.f.serialized_fmu_state_size)(self.c, s.0, &mut n) };
        if st != OK {
            return Err(st);
        }
        let mut buf = vec![0u8; n];
        // SAFETY: buffer of n bytes.
        let st = unsafe {
            (self.lib.f.serialize_fmu_state)(self.c, s.0, buf.as_mut_ptr() as *mut c_char, n)
        };
        if st == OK {
            Ok(buf)
        } else {
            Err(st)
        }
    }
    pub fn deserialize(&self, bytes: &[u8]) -> Result<FmuState, i32> {
        match self.deserialize_raw(bytes) {
            (OK, s) => Ok(FmuState(s)),
            (st, _) => Err(st),
        }
    }
    /// fmi2DeSerializeFMUstate: the status and the state pointer it produced (NULL if none).
    pub fn deserialize_raw(&self, bytes: &[u8]) -> (i32, *mut c_void) {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: buffer of bytes.len() bytes, out pointer.
        let st = unsafe {
            (self.lib.f.deserialize_fmu_state)(
                self.c,
                bytes.as_ptr() as *const c_char,
                bytes.len(),
                &mut s,
            )
        };
        (st, s)
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: live instance, freed once.
        unsafe { (self.lib.f.free_instance)(self.c) };
    }
}

pub mod fmi3;
mod release_library;
mod shared_library;
pub use release_library::release_library;
pub use shared_library::{library_dir, library_file_name, SharedLibrary};
mod slave;
pub use slave::{AnyLibrary, FmiVersion, Slave, VERSIONS};
mod test_environment;
pub use test_environment::{time_scale, under_qemu, under_valgrind};
