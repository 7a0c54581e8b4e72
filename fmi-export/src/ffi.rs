//! The C side of every `fmi2*` function: pointer checks, conversion to slices, and
//! `catch_unwind` so that no panic crosses `extern "C"`. The only `unsafe` of the workspace's
//! FMUs lives here (and in the logger call).

use crate::instance::{Instance, Phase, Status};
use crate::logger::{Logger, LoggerFn};
use crate::CoSimModel;
use std::ffi::CStr;
use std::os::raw::{c_char, c_int, c_uint, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    pub logger: Option<LoggerFn>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    pub component_environment: *mut c_void,
}

const ERROR: c_int = Status::Error as c_int;
/// Tags live handles, so that a NULL, foreign or already freed pointer is refused instead of
/// being used (as far as reading one word of it allows).
const INSTANCE_MAGIC: u64 = 0x464d_4932_494e_5354;
const STATE_MAGIC: u64 = 0x464d_4932_5354_4154;

struct Handle<M: CoSimModel> {
    magic: u64,
    inst: Instance<M>,
}

struct SavedState {
    magic: u64,
    bytes: Vec<u8>,
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `f` on a live instance; a panic inside puts the instance into the Error state.
unsafe fn with_instance<M: CoSimModel>(c: *mut c_void, function: &str, f: impl FnOnce(&mut Instance<M>) -> Status) -> c_int {
    if c.is_null() {
        eprintln!("{}: {function} called with a NULL instance", M::MODEL_IDENTIFIER);
        return ERROR;
    }
    // SAFETY: non-NULL instance pointers are, by the FMI contract, values returned by our
    // fmi2Instantiate (a Box<Handle<M>>) and not yet freed; the magic word catches some
    // violations of that contract.
    let handle = unsafe { &mut *(c as *mut Handle<M>) };
    if handle.magic != INSTANCE_MAGIC {
        eprintln!("{}: {function} called with an invalid or freed instance", M::MODEL_IDENTIFIER);
        return ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut handle.inst))) {
        Ok(s) => s as c_int,
        Err(p) => {
            handle.inst.phase = Phase::Error;
            handle.inst.error(&format!("{function}: internal error: {}", panic_message(p)));
            ERROR
        }
    }
}

/// A slice from a C array; `None` if `n > 0` and the pointer is NULL.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: the master passes arrays of n elements (FMI calling convention).
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: as `slice`, for an output array of n elements owned by the master.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: FMI strings are NUL-terminated and valid for the duration of the call.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

pub fn types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn version() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
/// FMI 2.0 `fmi2Instantiate` contract: strings NUL-terminated or NULL, `functions` NULL or valid.
pub unsafe fn instantiate<M: CoSimModel>(
    name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resources: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            eprintln!("{}: fmi2Instantiate: functions (callbacks) is NULL", M::MODEL_IDENTIFIER);
            return std::ptr::null_mut();
        }
        // SAFETY: checked non-NULL; points to the master's fmi2CallbackFunctions.
        let f = unsafe { &*functions };
        // SAFETY: strings from the master, NUL-terminated or NULL.
        let instance_name = unsafe { c_str(name) }.unwrap_or("");
        let logger = Logger::new(f.logger, f.component_environment, instance_name, M::LOG_CATEGORIES, logging_on != 0);
        let fail = |msg: String| {
            logger.error(&format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        if name.is_null() || instance_name.is_empty() {
            return fail("instanceName must be a non-empty string".into());
        }
        if fmu_type != 1 {
            return fail(format!("fmuType {fmu_type} requested; this FMU supports only co-simulation (fmi2CoSimulation = 1)"));
        }
        // SAFETY: as above.
        match unsafe { c_str(guid) } {
            Some(g) if g == M::GUID => {}
            g => return fail(format!("GUID {:?} does not match this FMU's {}", g.unwrap_or("NULL"), M::GUID)),
        }
        // SAFETY: as above.
        let resources = unsafe { c_str(resources) }.map(str::to_owned);
        let inst = Instance::<M>::new(logger, resources);
        inst.logger.call(|| format!("fmi2Instantiate: {instance_name}"));
        Box::into_raw(Box::new(Handle { magic: INSTANCE_MAGIC, inst })) as *mut c_void
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` is NULL or an instance of this FMU that is not used afterwards.
pub unsafe fn free_instance<M: CoSimModel>(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: see with_instance; after the magic check we take back the Box we created.
        let handle = unsafe { &mut *(c as *mut Handle<M>) };
        if handle.magic != INSTANCE_MAGIC {
            eprintln!("{}: fmi2FreeInstance called with an invalid or freed instance", M::MODEL_IDENTIFIER);
            return;
        }
        handle.inst.logger.call(|| "fmi2FreeInstance".into());
        handle.magic = 0;
        // SAFETY: created by Box::into_raw in instantiate, freed once (magic cleared above).
        drop(unsafe { Box::from_raw(c as *mut Handle<M>) });
    }));
}

/// # Safety
/// FMI 2.0 calling convention for all functions below.
pub unsafe fn set_debug_logging<M: CoSimModel>(c: *mut c_void, on: c_int, n: usize, cats: *const *const c_char) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2SetDebugLogging", |inst| {
            let Some(ptrs) = slice(cats, n) else {
                return inst.error("fmi2SetDebugLogging: categories is NULL");
            };
            let mut names = Vec::with_capacity(n);
            for p in ptrs {
                match c_str(*p) {
                    Some(s) => names.push(s),
                    None => return inst.error("fmi2SetDebugLogging: a category is NULL or not UTF-8"),
                }
            }
            inst.set_debug_logging(on != 0, &names)
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn setup_experiment<M: CoSimModel>(c: *mut c_void, tol_defined: c_int, tol: f64, start: f64, stop_defined: c_int, stop: f64) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2SetupExperiment", |inst| {
            inst.logger.call(|| format!("fmi2SetupExperiment: start {start}, stop {stop} ({stop_defined})"));
            inst.setup_experiment((tol_defined != 0).then_some(tol), start, (stop_defined != 0).then_some(stop))
        })
    }
}

macro_rules! simple_call {
    ($fn:ident, $name:literal, $method:ident) => {
        /// # Safety
        /// FMI calling convention.
        pub unsafe fn $fn<M: CoSimModel>(c: *mut c_void) -> c_int {
            // SAFETY: FMI calling convention.
            unsafe {
                with_instance::<M>(c, $name, |inst| {
                    inst.logger.call(|| $name.into());
                    inst.$method()
                })
            }
        }
    };
}

simple_call!(enter_initialization_mode, "fmi2EnterInitializationMode", enter_initialization_mode);
simple_call!(exit_initialization_mode, "fmi2ExitInitializationMode", exit_initialization_mode);
simple_call!(terminate, "fmi2Terminate", terminate);
simple_call!(reset, "fmi2Reset", reset);

/// # Safety
/// FMI calling convention.
pub unsafe fn get_real<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *mut f64) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2GetReal", |inst| match (slice(vr, n), slice_mut(v, n)) {
            (Some(vr), Some(v)) => inst.get_real(vr, v),
            _ => inst.error("fmi2GetReal: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn get_integer<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *mut c_int) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2GetInteger", |inst| match (slice(vr, n), slice_mut(v, n)) {
            (Some(vr), Some(v)) => inst.get_integer(vr, v),
            _ => inst.error("fmi2GetInteger: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn get_boolean<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *mut c_int) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2GetBoolean", |inst| match (slice(vr, n), slice_mut(v, n)) {
            (Some(vr), Some(v)) => {
                let mut b = vec![false; n];
                let s = inst.get_boolean(vr, &mut b);
                if s == Status::Ok {
                    v.iter_mut().zip(b).for_each(|(o, x)| *o = x as c_int);
                }
                s
            }
            _ => inst.error("fmi2GetBoolean: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention; the returned strings live until the next fmi2GetString call.
pub unsafe fn get_string<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *mut *const c_char) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2GetString", |inst| match (slice(vr, n), slice_mut(v, n)) {
            (Some(vr), Some(v)) => {
                let s = inst.get_string(vr);
                if s == Status::Ok {
                    v.iter_mut().zip(&inst.string_buffer).for_each(|(o, x)| *o = x.as_ptr());
                }
                s
            }
            _ => inst.error("fmi2GetString: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_real<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *const f64) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2SetReal", |inst| match (slice(vr, n), slice(v, n)) {
            (Some(vr), Some(v)) => inst.set_real(vr, v),
            _ => inst.error("fmi2SetReal: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_integer<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *const c_int) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2SetInteger", |inst| match (slice(vr, n), slice(v, n)) {
            (Some(vr), Some(v)) => inst.set_integer(vr, v),
            _ => inst.error("fmi2SetInteger: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_boolean<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *const c_int) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements.
    unsafe {
        with_instance::<M>(c, "fmi2SetBoolean", |inst| match (slice(vr, n), slice(v, n)) {
            (Some(vr), Some(v)) => {
                let b: Vec<bool> = v.iter().map(|x| *x != 0).collect();
                inst.set_boolean(vr, &b)
            }
            _ => inst.error("fmi2SetBoolean: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_string<M: CoSimModel>(c: *mut c_void, vr: *const c_uint, n: usize, v: *const *const c_char) -> c_int {
    // SAFETY: FMI calling convention: arrays of n elements, NUL-terminated strings.
    unsafe {
        with_instance::<M>(c, "fmi2SetString", |inst| match (slice(vr, n), slice(v, n)) {
            (Some(vr), Some(v)) => {
                let mut values = Vec::with_capacity(n);
                for p in v {
                    match c_str(*p) {
                        Some(s) => values.push(s),
                        None => return inst.error("fmi2SetString: a value is NULL or not UTF-8"),
                    }
                }
                inst.set_string(vr, &values)
            }
            _ => inst.error("fmi2SetString: NULL array"),
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn do_step<M: CoSimModel>(c: *mut c_void, t: f64, h: f64, _no_set_prior: c_int) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2DoStep", |inst| {
            inst.logger.call(|| format!("fmi2DoStep: t = {t}, h = {h}"));
            inst.do_step(t, h)
        })
    }
}

/// # Safety
/// `s` NULL or an FMU state created by this FMU and not freed.
unsafe fn saved_state<'a>(s: *mut c_void) -> Option<&'a mut SavedState> {
    if s.is_null() {
        return None;
    }
    // SAFETY: FMU state pointers are Box<SavedState> made by get/deserialize below.
    let st = unsafe { &mut *(s as *mut SavedState) };
    (st.magic == STATE_MAGIC).then_some(st)
}

/// # Safety
/// FMI calling convention; `*s` NULL or a state of this FMU.
pub unsafe fn get_fmu_state<M: CoSimModel>(c: *mut c_void, s: *mut *mut c_void) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2GetFMUstate", |inst| {
            if s.is_null() {
                return inst.error("fmi2GetFMUstate: FMUstate pointer is NULL");
            }
            let bytes = inst.save_state();
            if (*s).is_null() {
                *s = Box::into_raw(Box::new(SavedState { magic: STATE_MAGIC, bytes })) as *mut c_void;
            } else {
                match saved_state(*s) {
                    Some(st) => st.bytes = bytes,
                    None => return inst.error("fmi2GetFMUstate: *FMUstate is not a state of this FMU"),
                }
            }
            Status::Ok
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_fmu_state<M: CoSimModel>(c: *mut c_void, s: *mut c_void) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2SetFMUstate", |inst| match saved_state(s) {
            None => inst.error("fmi2SetFMUstate: FMUstate is NULL or not a state of this FMU"),
            Some(st) => match inst.load_state(&st.bytes) {
                Ok(()) => Status::Ok,
                Err(msg) => inst.error(&format!("fmi2SetFMUstate: {msg}")),
            },
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn free_fmu_state<M: CoSimModel>(c: *mut c_void, s: *mut *mut c_void) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2FreeFMUstate", |inst| {
            if s.is_null() || (*s).is_null() {
                return Status::Ok;
            }
            match saved_state(*s) {
                None => inst.error("fmi2FreeFMUstate: not a state of this FMU"),
                Some(st) => {
                    st.magic = 0;
                    // SAFETY: made by Box::into_raw, freed once (magic cleared).
                    drop(Box::from_raw(*s as *mut SavedState));
                    *s = std::ptr::null_mut();
                    Status::Ok
                }
            }
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn serialized_fmu_state_size<M: CoSimModel>(c: *mut c_void, s: *mut c_void, size: *mut usize) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2SerializedFMUstateSize", |inst| match (saved_state(s), size.is_null()) {
            (Some(st), false) => {
                *size = st.bytes.len();
                Status::Ok
            }
            _ => inst.error("fmi2SerializedFMUstateSize: invalid FMUstate or NULL size"),
        })
    }
}

/// # Safety
/// FMI calling convention: `bytes` has room for `size` bytes.
pub unsafe fn serialize_fmu_state<M: CoSimModel>(c: *mut c_void, s: *mut c_void, bytes: *mut c_char, size: usize) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2SerializeFMUstate", |inst| {
            let Some(st) = saved_state(s) else {
                return inst.error("fmi2SerializeFMUstate: invalid FMUstate");
            };
            if size < st.bytes.len() {
                return inst.error(&format!("fmi2SerializeFMUstate: buffer of {size} bytes, need {}", st.bytes.len()));
            }
            match slice_mut(bytes as *mut u8, st.bytes.len()) {
                Some(out) => {
                    out.copy_from_slice(&st.bytes);
                    Status::Ok
                }
                None => inst.error("fmi2SerializeFMUstate: NULL buffer"),
            }
        })
    }
}

/// # Safety
/// FMI calling convention: `bytes` holds `size` bytes.
pub unsafe fn deserialize_fmu_state<M: CoSimModel>(c: *mut c_void, bytes: *const c_char, size: usize, s: *mut *mut c_void) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2DeSerializeFMUstate", |inst| {
            let (Some(data), false) = (slice(bytes as *const u8, size), s.is_null()) else {
                return inst.error("fmi2DeSerializeFMUstate: NULL buffer or FMUstate pointer");
            };
            // Reject foreign and corrupt buffers here rather than at fmi2SetFMUstate.
            if let Err(msg) = crate::state::open(M::GUID, data) {
                return inst.error(&format!("fmi2DeSerializeFMUstate: {msg}"));
            }
            let bytes = data.to_vec();
            if (*s).is_null() {
                *s = Box::into_raw(Box::new(SavedState { magic: STATE_MAGIC, bytes })) as *mut c_void;
            } else {
                match saved_state(*s) {
                    Some(st) => st.bytes = bytes,
                    None => return inst.error("fmi2DeSerializeFMUstate: *FMUstate is not a state of this FMU"),
                }
            }
            Status::Ok
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn unsupported<M: CoSimModel>(c: *mut c_void, function: &str, why: &str) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe { with_instance::<M>(c, function, |inst| inst.error(&format!("{function}: not supported ({why})"))) }
}

/// FMI 2.0 §4.2.4: the status functions may be called in stepComplete, stepInProgress,
/// stepFailed and terminated (not in error, where the master may only inspect variables,
/// restore a state, reset or free).
const STATUS_PHASES: [Phase; 3] = [Phase::StepComplete, Phase::StepFailed, Phase::Terminated];

fn status_allowed<M: CoSimModel>(inst: &Instance<M>, function: &str) -> Result<(), Status> {
    if STATUS_PHASES.contains(&inst.phase) {
        Ok(())
    } else {
        Err(inst.error(&format!("{function}: not allowed in state {:?}", inst.phase)))
    }
}

/// fmi2GetStatus, fmi2GetIntegerStatus, fmi2GetStringStatus: nothing to report for a
/// synchronous slave.
///
/// # Safety
/// FMI calling convention.
unsafe fn status_not_available<M: CoSimModel>(c: *mut c_void, function: &str, kind: c_int) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, function, |inst| {
            if let Err(s) = status_allowed(inst, function) {
                return s;
            }
            inst.logger.log(Status::Discard, "logStatusWarning", &format!("{function}: status kind {kind} not available (no asynchronous step)"));
            Status::Discard
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn get_status<M: CoSimModel>(c: *mut c_void, kind: c_int, _v: *mut c_int) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe { status_not_available::<M>(c, "fmi2GetStatus", kind) }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn get_integer_status<M: CoSimModel>(c: *mut c_void, kind: c_int, _v: *mut c_int) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe { status_not_available::<M>(c, "fmi2GetIntegerStatus", kind) }
}

/// fmi2GetRealStatus(fmi2LastSuccessfulTime).
///
/// # Safety
/// FMI calling convention.
pub unsafe fn get_real_status<M: CoSimModel>(c: *mut c_void, kind: c_int, v: *mut f64) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2GetRealStatus", |inst| {
            if let Err(s) = status_allowed(inst, "fmi2GetRealStatus") {
                return s;
            }
            match (kind, v.is_null()) {
                (2, false) => {
                    *v = inst.time;
                    Status::Ok
                }
                _ => inst.error(&format!("fmi2GetRealStatus: status kind {kind} not available (only fmi2LastSuccessfulTime = 2)")),
            }
        })
    }
}

/// fmi2GetBooleanStatus(fmi2Terminated): the slave never asks to terminate.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn get_boolean_status<M: CoSimModel>(c: *mut c_void, kind: c_int, v: *mut c_int) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe {
        with_instance::<M>(c, "fmi2GetBooleanStatus", |inst| {
            if let Err(s) = status_allowed(inst, "fmi2GetBooleanStatus") {
                return s;
            }
            match (kind, v.is_null()) {
                (3, false) => {
                    *v = 0;
                    Status::Ok
                }
                _ => inst.error(&format!("fmi2GetBooleanStatus: status kind {kind} not available (only fmi2Terminated = 3)")),
            }
        })
    }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn get_string_status<M: CoSimModel>(c: *mut c_void, kind: c_int, _v: *mut *const c_char) -> c_int {
    // SAFETY: FMI calling convention.
    unsafe { status_not_available::<M>(c, "fmi2GetStringStatus", kind) }
}
