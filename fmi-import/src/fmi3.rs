//! A minimal FMI 3.0 Co-Simulation importer: resolves every `fmi3*` function (as fmpy does, so
//! a missing export fails the load) and wraps an instance in the same small safe API as the
//! FMI 2.0 one ([`crate::Slave`]). `fmi3Boolean` is passed as a byte.

use crate::{FmuState, Log, LogEntry};
use std::ffi::{CStr, CString};
use std::os::raw::{c_char, c_int, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

pub use crate::{DISCARD, ERROR, FATAL, OK, WARNING};

/// `fmi3LogMessageCallback`.
pub type LogMessageFn = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);
/// `fmi3IntermediateUpdateCallback`.
pub type IntermediateUpdateFn =
    unsafe extern "C" fn(*mut c_void, f64, u8, u8, u8, u8, *mut u8, *mut f64);

unsafe extern "C" fn collect_log(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: env is the Mutex<Vec<LogEntry>> we passed as instanceEnvironment; strings are
    // NUL-terminated per the FMI contract.
    unsafe {
        let log = &*(env as *const Mutex<Vec<LogEntry>>);
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        if let Ok(mut l) = log.lock() {
            l.push(LogEntry {
                status,
                category: text(category),
                message: text(message),
            });
        }
    }
}

macro_rules! fmi3_functions {
    ($($field:ident : $sym:literal : fn($($arg:ty),*) -> $ret:ty;)*) => {
        /// Every FMI 3.0 function of the loaded library.
        #[allow(non_snake_case)]
        pub struct Functions { $(pub $field: unsafe extern "C" fn($($arg),*) -> $ret,)* }
        impl Functions {
            /// The exported names, in the order of the struct.
            pub const NAMES: &'static [&'static str] = &[$($sym),*];
            /// # Safety
            /// `lib` is an FMI 3.0 library.
            unsafe fn resolve(lib: &crate::SharedLibrary) -> Result<Self, String> {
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

type I = *mut c_void;
type Str = *const c_char;
type Vr = *const u32;
type B = u8;

fmi3_functions! {
    get_version: "fmi3GetVersion": fn() -> Str;
    set_debug_logging: "fmi3SetDebugLogging": fn(I, B, usize, *const Str) -> c_int;
    instantiate_model_exchange: "fmi3InstantiateModelExchange": fn(Str, Str, Str, B, B, *mut c_void, Option<LogMessageFn>) -> I;
    instantiate_co_simulation: "fmi3InstantiateCoSimulation": fn(Str, Str, Str, B, B, B, B, Vr, usize, *mut c_void, Option<LogMessageFn>, Option<IntermediateUpdateFn>) -> I;
    instantiate_scheduled_execution: "fmi3InstantiateScheduledExecution": fn(Str, Str, Str, B, B, *mut c_void, Option<LogMessageFn>, Option<unsafe extern "C" fn(*mut c_void)>, Option<unsafe extern "C" fn()>, Option<unsafe extern "C" fn()>) -> I;
    free_instance: "fmi3FreeInstance": fn(I) -> ();
    enter_initialization_mode: "fmi3EnterInitializationMode": fn(I, B, f64, f64, B, f64) -> c_int;
    exit_initialization_mode: "fmi3ExitInitializationMode": fn(I) -> c_int;
    enter_event_mode: "fmi3EnterEventMode": fn(I) -> c_int;
    terminate: "fmi3Terminate": fn(I) -> c_int;
    reset: "fmi3Reset": fn(I) -> c_int;
    get_float32: "fmi3GetFloat32": fn(I, Vr, usize, *mut f32, usize) -> c_int;
    get_float64: "fmi3GetFloat64": fn(I, Vr, usize, *mut f64, usize) -> c_int;
    get_int8: "fmi3GetInt8": fn(I, Vr, usize, *mut i8, usize) -> c_int;
    get_uint8: "fmi3GetUInt8": fn(I, Vr, usize, *mut u8, usize) -> c_int;
    get_int16: "fmi3GetInt16": fn(I, Vr, usize, *mut i16, usize) -> c_int;
    get_uint16: "fmi3GetUInt16": fn(I, Vr, usize, *mut u16, usize) -> c_int;
    get_int32: "fmi3GetInt32": fn(I, Vr, usize, *mut i32, usize) -> c_int;
    get_uint32: "fmi3GetUInt32": fn(I, Vr, usize, *mut u32, usize) -> c_int;
    get_int64: "fmi3GetInt64": fn(I, Vr, usize, *mut i64, usize) -> c_int;
    get_uint64: "fmi3GetUInt64": fn(I, Vr, usize, *mut u64, usize) -> c_int;
    get_boolean: "fmi3GetBoolean": fn(I, Vr, usize, *mut B, usize) -> c_int;
    get_string: "fmi3GetString": fn(I, Vr, usize, *mut Str, usize) -> c_int;
    get_binary: "fmi3GetBinary": fn(I, Vr, usize, *mut usize, *mut *const u8, usize) -> c_int;
    get_clock: "fmi3GetClock": fn(I, Vr, usize, *mut B) -> c_int;
    set_float32: "fmi3SetFloat32": fn(I, Vr, usize, *const f32, usize) -> c_int;
    set_float64: "fmi3SetFloat64": fn(I, Vr, usize, *const f64, usize) -> c_int;
    set_int8: "fmi3SetInt8": fn(I, Vr, usize, *const i8, usize) -> c_int;
    set_uint8: "fmi3SetUInt8": fn(I, Vr, usize, *const u8, usize) -> c_int;
    set_int16: "fmi3SetInt16": fn(I, Vr, usize, *const i16, usize) -> c_int;
    set_uint16: "fmi3SetUInt16": fn(I, Vr, usize, *const u16, usize) -> c_int;
    set_int32: "fmi3SetInt32": fn(I, Vr, usize, *const i32, usize) -> c_int;
    set_uint32: "fmi3SetUInt32": fn(I, Vr, usize, *const u32, usize) -> c_int;
    set_int64: "fmi3SetInt64": fn(I, Vr, usize, *const i64, usize) -> c_int;
    set_uint64: "fmi3SetUInt64": fn(I, Vr, usize, *const u64, usize) -> c_int;
    set_boolean: "fmi3SetBoolean": fn(I, Vr, usize, *const B, usize) -> c_int;
    set_string: "fmi3SetString": fn(I, Vr, usize, *const Str, usize) -> c_int;
    set_binary: "fmi3SetBinary": fn(I, Vr, usize, *const usize, *const *const u8, usize) -> c_int;
    set_clock: "fmi3SetClock": fn(I, Vr, usize, *const B) -> c_int;
    get_number_of_variable_dependencies: "fmi3GetNumberOfVariableDependencies": fn(I, u32, *mut usize) -> c_int;
    get_variable_dependencies: "fmi3GetVariableDependencies": fn(I, u32, *mut usize, *mut u32, *mut usize, *mut c_int, usize) -> c_int;
    get_fmu_state: "fmi3GetFMUState": fn(I, *mut I) -> c_int;
    set_fmu_state: "fmi3SetFMUState": fn(I, I) -> c_int;
    free_fmu_state: "fmi3FreeFMUState": fn(I, *mut I) -> c_int;
    serialized_fmu_state_size: "fmi3SerializedFMUStateSize": fn(I, I, *mut usize) -> c_int;
    serialize_fmu_state: "fmi3SerializeFMUState": fn(I, I, *mut u8, usize) -> c_int;
    deserialize_fmu_state: "fmi3DeserializeFMUState": fn(I, *const u8, usize, *mut I) -> c_int;
    get_directional_derivative: "fmi3GetDirectionalDerivative": fn(I, Vr, usize, Vr, usize, *const f64, usize, *mut f64, usize) -> c_int;
    get_adjoint_derivative: "fmi3GetAdjointDerivative": fn(I, Vr, usize, Vr, usize, *const f64, usize, *mut f64, usize) -> c_int;
    enter_configuration_mode: "fmi3EnterConfigurationMode": fn(I) -> c_int;
    exit_configuration_mode: "fmi3ExitConfigurationMode": fn(I) -> c_int;
    get_interval_decimal: "fmi3GetIntervalDecimal": fn(I, Vr, usize, *mut f64, *mut c_int) -> c_int;
    get_interval_fraction: "fmi3GetIntervalFraction": fn(I, Vr, usize, *mut u64, *mut u64, *mut c_int) -> c_int;
    get_shift_decimal: "fmi3GetShiftDecimal": fn(I, Vr, usize, *mut f64) -> c_int;
    get_shift_fraction: "fmi3GetShiftFraction": fn(I, Vr, usize, *mut u64, *mut u64) -> c_int;
    set_interval_decimal: "fmi3SetIntervalDecimal": fn(I, Vr, usize, *const f64) -> c_int;
    set_interval_fraction: "fmi3SetIntervalFraction": fn(I, Vr, usize, *const u64, *const u64) -> c_int;
    set_shift_decimal: "fmi3SetShiftDecimal": fn(I, Vr, usize, *const f64) -> c_int;
    set_shift_fraction: "fmi3SetShiftFraction": fn(I, Vr, usize, *const u64, *const u64) -> c_int;
    evaluate_discrete_states: "fmi3EvaluateDiscreteStates": fn(I) -> c_int;
    update_discrete_states: "fmi3UpdateDiscreteStates": fn(I, *mut B, *mut B, *mut B, *mut B, *mut B, *mut f64) -> c_int;
    enter_continuous_time_mode: "fmi3EnterContinuousTimeMode": fn(I) -> c_int;
    completed_integrator_step: "fmi3CompletedIntegratorStep": fn(I, B, *mut B, *mut B) -> c_int;
    set_time: "fmi3SetTime": fn(I, f64) -> c_int;
    set_continuous_states: "fmi3SetContinuousStates": fn(I, *const f64, usize) -> c_int;
    get_continuous_state_derivatives: "fmi3GetContinuousStateDerivatives": fn(I, *mut f64, usize) -> c_int;
    get_event_indicators: "fmi3GetEventIndicators": fn(I, *mut f64, usize) -> c_int;
    get_continuous_states: "fmi3GetContinuousStates": fn(I, *mut f64, usize) -> c_int;
    get_nominals_of_continuous_states: "fmi3GetNominalsOfContinuousStates": fn(I, *mut f64, usize) -> c_int;
    get_number_of_event_indicators: "fmi3GetNumberOfEventIndicators": fn(I, *mut usize) -> c_int;
    get_number_of_continuous_states: "fmi3GetNumberOfContinuousStates": fn(I, *mut usize) -> c_int;
    enter_step_mode: "fmi3EnterStepMode": fn(I) -> c_int;
    get_output_derivatives: "fmi3GetOutputDerivatives": fn(I, Vr, usize, *const i32, *mut f64, usize) -> c_int;
    do_step: "fmi3DoStep": fn(I, f64, f64, B, *mut B, *mut B, *mut B, *mut f64) -> c_int;
    activate_model_partition: "fmi3ActivateModelPartition": fn(I, u32, f64) -> c_int;
}

/// A loaded FMI 3.0 shared object.
pub struct Library {
    pub f: Functions,
    // Dropped after `f`, whose pointers point into it.
    _lib: crate::SharedLibrary,
}

impl Library {
    pub fn load(path: &Path) -> Result<Library, String> {
        // SAFETY: loading an FMU library runs its initializers.
        let lib = unsafe { crate::SharedLibrary::open(path)? };
        // SAFETY: an FMI 3.0 library; the functions live as long as `lib`, which Library owns.
        let f = unsafe { Functions::resolve(&lib)? };
        Ok(Library { f, _lib: lib })
    }

    /// fmi3InstantiateCoSimulation (no event mode, no early return, no intermediate
    /// variables); `None` if the FMU refused (see the log).
    pub fn instantiate(
        &self,
        name: &str,
        token: &str,
        logging_on: bool,
    ) -> (Option<Instance<'_>>, Log) {
        self.new_instance(name, token, |n, g, res, env| {
            // SAFETY: valid strings; the log behind `env` outlives the instance.
            unsafe {
                (self.f.instantiate_co_simulation)(
                    n,
                    g,
                    res,
                    0,
                    logging_on as u8,
                    0,
                    0,
                    std::ptr::null(),
                    0,
                    env,
                    Some(collect_log),
                    None,
                )
            }
        })
    }

    /// fmi3InstantiateModelExchange; `None` if the FMU refused (see the log). The instance
    /// offers the same calls; the Model Exchange ones are through [`Instance::f`].
    pub fn instantiate_model_exchange(
        &self,
        name: &str,
        token: &str,
        logging_on: bool,
    ) -> (Option<Instance<'_>>, Log) {
        self.new_instance(name, token, |n, g, res, env| {
            // SAFETY: as in `instantiate`.
            unsafe {
                (self.f.instantiate_model_exchange)(
                    n,
                    g,
                    res,
                    0,
                    logging_on as u8,
                    env,
                    Some(collect_log),
                )
            }
        })
    }

    /// An instance from `call(instanceName, instantiationToken, resourcePath, log environment)`,
    /// one of the instantiate functions; the log is kept with the instance.
    fn new_instance(
        &self,
        name: &str,
        token: &str,
        call: impl FnOnce(Str, Str, Str, *mut c_void) -> *mut c_void,
    ) -> (Option<Instance<'_>>, Log) {
        let log: Log = Arc::new(Mutex::new(Vec::new()));
        let (n, g) = (CString::new(name).unwrap(), CString::new(token).unwrap());
        let res = CString::new("/nonexistent/resources/").unwrap();
        let c = call(
            n.as_ptr(),
            g.as_ptr(),
            res.as_ptr(),
            Arc::as_ptr(&log) as *mut c_void,
        );
        let inst = (!c.is_null()).then(|| Instance {
            lib: self,
            c,
            start: std::cell::Cell::new(0.0),
            _log: log.clone(),
        });
        (inst, log)
    }
}

/// A live FMI 3.0 instance; freed on drop.
pub struct Instance<'a> {
    lib: &'a Library,
    pub c: *mut c_void,
    /// The start time for fmi3EnterInitializationMode (see [`Instance::setup`]).
    start: std::cell::Cell<f64>,
    _log: Log,
}

// SAFETY: an instance is used by one thread at a time (FMI rule); the FMUs keep no global state.
unsafe impl Send for Instance<'_> {}

impl Instance<'_> {
    pub fn f(&self) -> &Functions {
        &self.lib.f
    }
    /// FMI 3.0 has no fmi3SetupExperiment: the start time is remembered for
    /// [`Instance::enter_init`], which passes it to fmi3EnterInitializationMode.
    pub fn setup(&self, start: f64) -> i32 {
        self.start.set(start);
        OK
    }
    pub fn enter_init(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.enter_initialization_mode)(self.c, 0, 0.0, self.start.get(), 0, 0.0) }
    }
    pub fn exit_init(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.exit_initialization_mode)(self.c) }
    }
    /// fmi3DoStep; the last successful time is checked against the end of the step.
    pub fn do_step(&self, t: f64, h: f64) -> i32 {
        let (mut event, mut terminate, mut early, mut last) = (7u8, 7u8, 7u8, f64::NAN);
        // SAFETY: live instance, valid output pointers.
        let s = unsafe {
            (self.lib.f.do_step)(
                self.c,
                t,
                h,
                1,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        assert_eq!(
            (event, terminate, early),
            (0, 0, 0),
            "fmi3DoStep: no event, no termination, no early return"
        );
        if s <= WARNING {
            assert_eq!(last, t + h, "fmi3DoStep: lastSuccessfulTime");
        }
        s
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
        unsafe { (self.lib.f.set_float64)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    /// fmi3SetFloat64 with arrays among the variables: `v` holds all their values (nValues
    /// = `v.len()`, checked by the FMU).
    pub fn set_float64s(&self, vr: &[u32], v: &[f64]) -> i32 {
        // SAFETY: arrays of the given lengths.
        unsafe { (self.lib.f.set_float64)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    /// fmi3GetFloat64 of `n_values` values (arrays among the variables).
    pub fn get_float64s(&self, vr: &[u32], n_values: usize) -> Result<Vec<f64>, i32> {
        let mut v = vec![0.0; n_values];
        // SAFETY: arrays of the given lengths.
        let s = unsafe {
            (self.lib.f.get_float64)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len())
        };
        if s <= WARNING {
            Ok(v)
        } else {
            Err(s)
        }
    }
    pub fn set_uint64(&self, vr: &[u32], v: &[u64]) -> i32 {
        // SAFETY: arrays of the given lengths.
        unsafe { (self.lib.f.set_uint64)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    pub fn enter_configuration_mode(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.enter_configuration_mode)(self.c) }
    }
    pub fn exit_configuration_mode(&self) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.lib.f.exit_configuration_mode)(self.c) }
    }
    pub fn get_real(&self, vr: &[u32]) -> Result<Vec<f64>, i32> {
        let mut v = vec![0.0; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe {
            (self.lib.f.get_float64)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len())
        };
        if s == OK {
            Ok(v)
        } else {
            Err(s)
        }
    }
    pub fn set_integer(&self, vr: &[u32], v: &[i32]) -> i32 {
        assert_eq!(vr.len(), v.len());
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_int32)(self.c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) }
    }
    pub fn get_integer(&self, vr: &[u32]) -> Result<Vec<i32>, i32> {
        let mut v = vec![0; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe {
            (self.lib.f.get_int32)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len())
        };
        if s == OK {
            Ok(v)
        } else {
            Err(s)
        }
    }
    pub fn set_boolean(&self, vr: &[u32], v: &[bool]) -> i32 {
        let b: Vec<u8> = v.iter().map(|x| *x as u8).collect();
        // SAFETY: arrays of equal length.
        unsafe { (self.lib.f.set_boolean)(self.c, vr.as_ptr(), vr.len(), b.as_ptr(), b.len()) }
    }
    pub fn get_boolean(&self, vr: &[u32]) -> Result<Vec<bool>, i32> {
        let mut v = vec![0u8; vr.len()];
        // SAFETY: arrays of equal length.
        let s = unsafe {
            (self.lib.f.get_boolean)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len())
        };
        if s == OK {
            assert!(v.iter().all(|b| *b <= 1), "fmi3Boolean values are 0 or 1");
            Ok(v.into_iter().map(|x| x != 0).collect())
        } else {
            Err(s)
        }
    }
    pub fn set_string(&self, vr: &[u32], v: &[&str]) -> i32 {
        let owned: Vec<CString> = v.iter().map(|s| CString::new(*s).unwrap()).collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: arrays of equal length, strings alive for the call.
        unsafe { (self.lib.f.set_string)(self.c, vr.as_ptr(), vr.len(), ptrs.as_ptr(), ptrs.len()) }
    }
    pub fn get_string(&self, vr: &[u32]) -> Result<Vec<String>, i32> {
        let mut v: Vec<*const c_char> = vec![std::ptr::null(); vr.len()];
        // SAFETY: arrays of equal length; the returned strings are copied before the next call.
        let s = unsafe {
            (self.lib.f.get_string)(self.c, vr.as_ptr(), vr.len(), v.as_mut_ptr(), v.len())
        };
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
        let p = if ptrs.is_empty() {
            std::ptr::null()
        } else {
            ptrs.as_ptr()
        };
        // SAFETY: array of n NUL-terminated strings (NULL for n = 0, as FMI 3.0 asks).
        unsafe { (self.lib.f.set_debug_logging)(self.c, on as u8, ptrs.len(), p) }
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
        let st = unsafe { (self.lib.f.serialize_fmu_state)(self.c, s.0, buf.as_mut_ptr(), n) };
        if st == OK {
            Ok(buf)
        } else {
            Err(st)
        }
    }
    /// fmi3DeserializeFMUState: the status and the state pointer it produced (NULL if none).
    pub fn deserialize_raw(&self, bytes: &[u8]) -> (i32, *mut c_void) {
        let mut s: *mut c_void = std::ptr::null_mut();
        // SAFETY: buffer of bytes.len() bytes, out pointer.
        let st = unsafe {
            (self.lib.f.deserialize_fmu_state)(self.c, bytes.as_ptr(), bytes.len(), &mut s)
        };
        (st, s)
    }
    pub fn deserialize(&self, bytes: &[u8]) -> Result<FmuState, i32> {
        match self.deserialize_raw(bytes) {
            (OK, s) => Ok(FmuState(s)),
            (st, _) => Err(st),
        }
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: live instance, freed once.
        unsafe { (self.lib.f.free_instance)(self.c) };
    }
}
