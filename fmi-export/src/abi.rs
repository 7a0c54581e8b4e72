//! The C glue both adapters share: instance and FMU-state handles (tagged per FMI version, so
//! that a NULL, foreign, freed or other-version pointer is refused instead of being used, as
//! far as reading one word of it allows), arrays and strings from C, `catch_unwind` so that no
//! panic crosses `extern "C"`, and the FMU-state functions, which are the same in FMI 2.0 and
//! FMI 3.0 up to names and pointer types. Together with the adapters and the logger sinks this
//! is the only `unsafe` of the workspace's FMUs.

use crate::core::{FmiVersion, Instance, Op, Phase, Sink, Status};
use crate::CoSimModel;
use std::cell::Cell;
use std::ffi::CStr;
use std::os::raw::{c_char, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

const FMI2_INSTANCE: u64 = 0x464d_4932_494e_5354;
const FMI3_INSTANCE: u64 = 0x464d_4933_494e_5354;
const FMI2_STATE: u64 = 0x464d_4932_5354_4154;
const FMI3_STATE: u64 = 0x464d_4933_5354_4154;

fn instance_magic(v: FmiVersion) -> u64 {
    match v {
        FmiVersion::Fmi2 => FMI2_INSTANCE,
        FmiVersion::Fmi3 => FMI3_INSTANCE,
    }
}

fn state_magic(v: FmiVersion) -> u64 {
    match v {
        FmiVersion::Fmi2 => FMI2_STATE,
        FmiVersion::Fmi3 => FMI3_STATE,
    }
}

struct Handle<M: CoSimModel> {
    magic: u64,
    /// The function running on this instance, if one is: a call that arrives while it is set
    /// comes from inside one of that call's callbacks (the logger) and is refused.
    in_call: Cell<Option<&'static str>>,
    /// The instance's log sink, to report such a refusal without touching the instance, which
    /// the call in progress holds.
    sink: Option<Sink>,
    inst: Instance<M>,
}

struct SavedState {
    magic: u64,
    bytes: Vec<u8>,
}

/// Where the last panic inside this library happened, for the message of the call that caught
/// it (taken there at once: nothing is left behind when the library is unloaded).
static PANIC_LOCATION: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Installs, once per loaded library, a panic hook that records the panic's location instead
/// of printing to the host's standard error: every panic inside the library is caught at its C
/// boundary and reported through the master's logger ("…: internal error: <message> (at
/// <file:line:column>)"), not as lines (and, with RUST_BACKTRACE set, a backtrace) in the
/// system simulator's console. The exported instantiate functions call it, so it runs only in
/// an FMU library (each has its own standard library and hook), never in a program that links
/// the model crates as rlibs (a test harness keeps its own hook).
pub fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            let at = info
                .location()
                .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
            if let Ok(mut slot) = PANIC_LOCATION.lock() {
                *slot = at;
            }
        }))
    });
}

/// The message of a caught panic, with where it happened if the hook recorded it.
pub fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    let text = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    let at = PANIC_LOCATION.lock().ok().and_then(|mut slot| slot.take());
    match at {
        Some(at) => format!("{text} (at {at})"),
        None => text,
    }
}

/// Runs `f` and turns a panic into `None` (for the functions that have no instance yet).
pub fn guard<T>(f: impl FnOnce() -> T) -> Option<T> {
    catch_unwind(AssertUnwindSafe(f))
        .map_err(|p| drop(panic_message(p))) // clears the recorded location
        .ok()
}

/// A new instance handle for the master.
pub fn into_handle<M: CoSimModel>(inst: Instance<M>) -> *mut c_void {
    let magic = instance_magic(inst.version());
    let sink = inst.logger.sink();
    let in_call = Cell::new(None);
    Box::into_raw(Box::new(Handle {
        magic,
        in_call,
        sink,
        inst,
    })) as *mut c_void
}

/// Refuses `function` on an instance that `outer` is running on: the master called it from
/// inside a callback of `outer` (its logger). The instance is left to `outer`, untouched.
fn refuse_reentry(sink: &Option<Sink>, function: &str, outer: &str) -> Status {
    let message = format!(
        "{function}: called from inside a callback of {outer} on the same instance (the logger \
         must not call back into the FMU); refused, the instance is unchanged: call {function} \
         after {outer} has returned"
    );
    match sink {
        Some(sink) => sink(Status::Error, crate::core::logger::ERROR, &message),
        None => eprintln!("{message}"),
    }
    Status::Error
}

/// Runs `f` on a live instance of `version`; a panic inside puts the instance into the Error
/// state.
///
/// # Safety
/// `c` is NULL or a pointer the master got from this library's instantiate function.
#[inline]
pub unsafe fn with_instance<M: CoSimModel>(
    version: FmiVersion,
    c: *mut c_void,
    function: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Status {
    if c.is_null() {
        eprintln!(
            "{}: {function} called with a NULL instance",
            M::MODEL_IDENTIFIER
        );
        return Status::Error;
    }
    let handle = c as *mut Handle<M>;
    // SAFETY: non-NULL instance pointers are, by the FMI contract, values returned by our
    // instantiate function (a Box<Handle<M>>) and not yet freed; the magic word catches some
    // violations of that contract (a freed handle, one of the other FMI version). Only fields
    // are borrowed, never the whole handle: a call in progress on this instance (the one whose
    // callback re-enters) holds its `inst` mutably, and the re-entering call reads `magic`,
    // `in_call` and `sink` only.
    if unsafe { (*handle).magic } != instance_magic(version) {
        eprintln!(
            "{}: {function} called with an invalid or freed instance",
            M::MODEL_IDENTIFIER
        );
        return Status::Error;
    }
    // SAFETY: as above, a shared borrow of the field `in_call` (a Cell).
    let in_call = unsafe { &(*handle).in_call };
    if let Some(outer) = in_call.get() {
        // SAFETY: as above, a shared borrow of the field `sink`, which no call mutates.
        return refuse_reentry(unsafe { &(*handle).sink }, function, outer);
    }
    in_call.set(Some(function));
    // SAFETY: as above; no other borrow of `inst` is live (in_call was unset).
    let inst = unsafe { &mut (*handle).inst };
    let status = match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(s) => s,
        Err(p) => {
            inst.phase = Phase::Error;
            inst.error(&format!("{function}: internal error: {}", panic_message(p)));
            Status::Error
        }
    };
    in_call.set(None);
    status
}

/// Frees an instance handle of `version`; NULL is a no-op.
///
/// # Safety
/// As [`with_instance`]; `c` is not used afterwards.
pub unsafe fn free_instance<M: CoSimModel>(version: FmiVersion, c: *mut c_void) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let function = crate::core::machine::function_name(version, Op::FreeInstance);
        let handle = c as *mut Handle<M>;
        // SAFETY: see with_instance (fields only, until the instance is known to be idle).
        if unsafe { (*handle).magic } != instance_magic(version) {
            eprintln!(
                "{}: {function} called with an invalid or freed instance",
                M::MODEL_IDENTIFIER
            );
            return;
        }
        // SAFETY: as above.
        if let Some(outer) = unsafe { (*handle).in_call.get() } {
            // Freeing it would pull the instance from under the call in progress: the
            // instance stays alive, for the master to free after that call has returned.
            // SAFETY: as above.
            refuse_reentry(unsafe { &(*handle).sink }, function, outer);
            return;
        }
        // SAFETY: idle (checked above), so nothing else borrows the handle; after the magic
        // check we take back the Box we created.
        let handle = unsafe { &mut *handle };
        handle.inst.log_call(|| function.into());
        handle.magic = 0;
        free_states(&mut handle.inst);
        // SAFETY: created by Box::into_raw in into_handle, freed once (magic cleared above).
        drop(unsafe { Box::from_raw(c as *mut Handle<M>) });
    }));
}

/// A slice from a C array; `None` if `n > 0` and the pointer is NULL.
///
/// # Safety
/// `p` is NULL or points to `n` elements valid for the call.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: the master passes arrays of n elements (FMI calling convention).
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// # Safety
/// As [`slice`], for an output array of `n` elements owned by the master.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: as `slice`, for an output array of n elements owned by the master.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A UTF-8 string from C; `None` for NULL or invalid UTF-8.
///
/// # Safety
/// `p` is NULL or NUL-terminated and valid for the call.
pub unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: FMI strings are NUL-terminated and valid for the duration of the call.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

/// The strings of a C array of `n` strings; `Err(None)` if the array is NULL, else
/// `Err(Some((index, "NULL" or "not UTF-8")))` for the first bad string.
///
/// # Safety
/// As [`slice`] and [`c_str`].
pub unsafe fn c_strs<'a>(
    p: *const *const c_char,
    n: usize,
) -> Result<Vec<&'a str>, Option<(usize, &'static str)>> {
    // SAFETY: as documented.
    let ptrs = unsafe { slice(p, n) }.ok_or(None)?;
    ptrs.iter()
        .enumerate()
        .map(|(i, p)| {
            let why = if p.is_null() { "NULL" } else { "not UTF-8" };
            // SAFETY: as documented.
            unsafe { c_str(*p) }.ok_or(Some((i, why)))
        })
        .collect()
}

/// "values[i] (name, value reference vr) is NULL": which string of a set of strings is bad.
pub fn bad_string<M: CoSimModel>(
    inst: &Instance<M>,
    vrs: &[u32],
    (i, why): (usize, &str),
) -> String {
    let vr = vrs.get(i).copied();
    let name = vr
        .and_then(|vr| inst.variables().find(|v| v.vr == vr))
        .map_or("an unknown variable", |v| v.name);
    match vr {
        Some(vr) => format!("values[{i}] (for {name}, value reference {vr}) is {why}"),
        None => format!("values[{i}] is {why}"),
    }
}

/// "valueReferences is NULL" / "values is NULL": which array of a get or set is missing.
pub fn null_array(vr_missing: bool) -> &'static str {
    if vr_missing {
        "valueReferences is NULL"
    } else {
        "values is NULL"
    }
}

/// "<function>: <what> is NULL": an array argument of a Model Exchange call is missing.
pub fn null_argument<M: CoSimModel>(inst: &Instance<M>, op: Op, what: &str) -> Status {
    inst.error(&format!("{}: {what} is NULL", inst.fname(op)))
}

/// The adapter functions of the Model Exchange calls that fill an array of `n` values (the
/// states, their derivatives, their nominals), for either version: its instance, Float64 and
/// status types, then per function its name, its C name, its [`Op`] and the array's C name.
/// The instance's method of the same name does the work; the adapter's `with` runs it.
macro_rules! state_array_calls {
    ($inst:ty, $real:ty, $status:ty; $($fn:ident: $name:literal, $op:ident, $what:literal;)*) => {
        $(
            /// # Safety
            /// FMI calling convention: the array has room for `n` values.
            pub unsafe fn $fn<M: CoSimModel>(c: $inst, v: *mut $real, n: usize) -> $status {
                // SAFETY: FMI calling convention.
                unsafe {
                    with::<M>(c, $name, |inst| match $crate::abi::slice_mut(v, n) {
                        Some(v) => inst.$fn(v),
                        None => $crate::abi::null_argument(inst, Op::$op, $what),
                    })
                }
            }
        )*
    };
}
pub(crate) use state_array_calls;

/// The state behind `s` if it is a live state of `inst` (made by its `fmi*GetFMUState` or
/// `fmi*DeserializeFMUState` and not freed); anything else, a made-up, freed or foreign
/// pointer, is refused without being read.
fn saved_state<'a, M: CoSimModel>(
    inst: &Instance<M>,
    s: *mut c_void,
) -> Option<&'a mut SavedState> {
    if s.is_null() || !inst.live_states.contains(&(s as usize)) {
        return None;
    }
    // SAFETY: `s` is in the instance's registry: a Box<SavedState> made by `store` below and
    // not freed since (free_fmu_state removes it from the registry before freeing it).
    let st = unsafe { &mut *(s as *mut SavedState) };
    (st.magic == state_magic(inst.version())).then_some(st)
}

/// Frees the states an instance still holds (with the instance).
pub(crate) fn free_states<M: CoSimModel>(inst: &mut Instance<M>) {
    for s in inst.live_states.drain() {
        // SAFETY: registry entries are Box<SavedState> made by `store` and not yet freed.
        drop(unsafe { Box::from_raw(s as *mut SavedState) });
    }
}

/// Puts `bytes` into `*s`: a new handle if `*s` is NULL, else the existing one (which must be
/// a live state of this instance: a state of another instance, or of another FMU, is not
/// overwritten).
///
/// # Safety
/// `s` is a valid pointer.
unsafe fn store<M: CoSimModel>(
    inst: &mut Instance<M>,
    op: Op,
    s: *mut *mut c_void,
    bytes: Vec<u8>,
) -> Status {
    let version = inst.version();
    // SAFETY: as documented.
    unsafe {
        if (*s).is_null() {
            let new = Box::into_raw(Box::new(SavedState {
                magic: state_magic(version),
                bytes,
            })) as *mut c_void;
            inst.live_states.insert(new as usize);
            *s = new;
        } else {
            match saved_state(inst, *s) {
                Some(st) => st.bytes = bytes,
                None => {
                    return inst.error(&format!(
                        "{}: *FMUstate is not NULL and not a live state of this instance (a state of another instance or FMU, or a freed one, is not overwritten); pass NULL for a new state",
                        inst.fname(op)
                    ))
                }
            }
        }
    }
    Status::Ok
}

/// `fmi*GetFMUState`.
///
/// # Safety
/// FMI calling convention; `*s` NULL or a state of this FMU.
pub unsafe fn get_fmu_state<M: CoSimModel>(inst: &mut Instance<M>, s: *mut *mut c_void) -> Status {
    let op = Op::GetFmuState;
    if s.is_null() {
        return inst.error(&format!("{}: FMUstate pointer is NULL", inst.fname(op)));
    }
    let bytes = inst.save_state();
    // SAFETY: checked non-NULL; FMI calling convention.
    unsafe { store(inst, op, s, bytes) }
}

/// `fmi*SetFMUState`.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn set_fmu_state<M: CoSimModel>(inst: &mut Instance<M>, s: *mut c_void) -> Status {
    let f = inst.fname(Op::SetFmuState);
    match saved_state(inst, s) {
        None => inst.error(&format!(
            "{f}: FMUstate is NULL or not a live state of this instance (move a state between instances by serializing it)"
        )),
        Some(st) => match inst.load_state(&st.bytes) {
            Ok(()) => Status::Ok,
            Err(msg) => inst.error(&format!("{f}: {msg}")),
        },
    }
}

/// `fmi*FreeFMUState`: NULL (or a pointer to NULL) is a no-op.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn free_fmu_state<M: CoSimModel>(inst: &mut Instance<M>, s: *mut *mut c_void) -> Status {
    // SAFETY: FMI calling convention.
    unsafe {
        if s.is_null() || (*s).is_null() {
            return Status::Ok;
        }
        match saved_state(inst, *s) {
            None => inst.error(&format!(
                "{}: not a live state of this instance (freed already, or made by another instance or FMU)",
                inst.fname(Op::FreeFmuState)
            )),
            Some(st) => {
                st.magic = 0;
                inst.live_states.remove(&(*s as usize));
                // SAFETY: made by Box::into_raw in `store`, freed once (removed from the
                // registry above).
                drop(Box::from_raw(*s as *mut SavedState));
                *s = std::ptr::null_mut();
                Status::Ok
            }
        }
    }
}

/// `fmi*SerializedFMUStateSize`.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn serialized_fmu_state_size<M: CoSimModel>(
    inst: &mut Instance<M>,
    s: *mut c_void,
    size: *mut usize,
) -> Status {
    // SAFETY: FMI calling convention.
    unsafe {
        match (saved_state(inst, s), size.is_null()) {
            (Some(st), false) => {
                *size = st.bytes.len();
                Status::Ok
            }
            _ => inst.error(&format!(
                "{}: invalid FMUstate or NULL size",
                inst.fname(Op::SerializedFmuStateSize)
            )),
        }
    }
}

/// `fmi*SerializeFMUState`.
///
/// # Safety
/// FMI calling convention: `bytes` has room for `size` bytes.
pub unsafe fn serialize_fmu_state<M: CoSimModel>(
    inst: &mut Instance<M>,
    s: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Status {
    let f = inst.fname(Op::SerializeFmuState);
    let Some(st) = saved_state(inst, s) else {
        return inst.error(&format!("{f}: invalid FMUstate"));
    };
    if size < st.bytes.len() {
        return inst.error(&format!(
            "{f}: buffer of {size} bytes, need {}",
            st.bytes.len()
        ));
    }
    // SAFETY: the buffer holds at least st.bytes.len() bytes (checked above).
    match unsafe { slice_mut(bytes, st.bytes.len()) } {
        Some(out) => {
            out.copy_from_slice(&st.bytes);
            Status::Ok
        }
        None => inst.error(&format!("{f}: NULL buffer")),
    }
}

/// `fmi*DeserializeFMUState`: foreign and corrupt buffers, and states this instance could not
/// take (`Instance::check_state`), are refused here rather than at `fmi*SetFMUState`.
///
/// # Safety
/// FMI calling convention: `bytes` holds `size` bytes.
pub unsafe fn deserialize_fmu_state<M: CoSimModel>(
    inst: &mut Instance<M>,
    bytes: *const u8,
    size: usize,
    s: *mut *mut c_void,
) -> Status {
    let op = Op::DeserializeFmuState;
    // SAFETY: FMI calling convention.
    let (Some(data), false) = (unsafe { slice(bytes, size) }, s.is_null()) else {
        return inst.error(&format!(
            "{}: NULL buffer or FMUstate pointer",
            inst.fname(op)
        ));
    };
    if let Err(msg) = inst.check_state(data) {
        return inst.error(&format!("{}: {msg}", inst.fname(op)));
    }
    // SAFETY: checked non-NULL; FMI calling convention.
    unsafe { store(inst, op, s, data.to_vec()) }
}
