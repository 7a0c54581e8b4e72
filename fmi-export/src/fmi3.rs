//! The FMI 3.0 adapter: every `fmi3*` function (see [`export_fmi3!`](crate::export_fmi3)) of
//! an FMI 3.0 Co-Simulation FMU without Event Mode, as a thin shell around the version-neutral
//! core. It checks the instantiationToken (the GUID), maps the core's status to `fmi3Status`,
//! and logs through the non-variadic `fmi3LogMessageCallback`. Booleans are C99 `bool`
//! ([`Fmi3Boolean`](crate::c_types::Fmi3Boolean)); arrays of them are read as bytes (any
//! non-zero byte is true) so that a master's stray value cannot be undefined behaviour here.
//!
//! The variable types the FMU has are Float64, Int32, Boolean and String, and UInt64 for the
//! structural parameter `samples_per_step` of FMUs with block ports (Float64 arrays of that
//! size, set in Instantiated or Configuration Mode); a get or set of any other type (Float32,
//! Int8 … Int64, Binary, Clock) is an error with a log, as are the functions of interfaces and
//! capabilities it does not have (Model Exchange, Scheduled Execution, Event Mode, clocks,
//! derivatives, dependencies).

use crate::abi::{self, c_str, c_strs, slice, slice_mut};
use crate::c_types::*;
use crate::core::{FmiVersion, Instance, Interface, Logger, Op, Sink, Status};
use crate::{CoSimModel, VarType};
use std::ffi::CString;
use std::os::raw::c_char;

const V: FmiVersion = FmiVersion::Fmi3;

/// `fmi3LogMessageCallback(instanceEnvironment, status, category, message)` (the function
/// inside the header's `Option`, [`Fmi3LogMessageCallback`]).
pub type LogMessageFn =
    unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String);

/// The `fmi3Status` code of a core status (the same numbers).
pub fn status(s: Status) -> Fmi3Status {
    s as Fmi3Status
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).expect("NULs replaced")
}

/// The core's log sink for an `fmi3LogMessageCallback`.
fn sink(callback: LogMessageFn, env: Fmi3InstanceEnvironment) -> Sink {
    std::rc::Rc::new(move |s: Status, category: &str, message: &str| {
        let (cat, msg) = (c_string(category), c_string(message));
        // SAFETY: the master gave this callback and environment at instantiation for the
        // lifetime of the instance; both strings are NUL-terminated and outlive the call.
        unsafe { callback(env, status(s), cat.as_ptr(), msg.as_ptr()) }
    })
}

/// Runs `f` on a live FMI 3.0 instance and returns the status code.
///
/// # Safety
/// FMI 3.0 calling convention for `c`.
#[inline]
pub(crate) unsafe fn with<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    status(unsafe { abi::with_instance::<M>(V, c, function, f) })
}

pub fn version() -> *const c_char {
    c"3.0".as_ptr()
}

/// Logs through a callback the master passed to an instantiate function that fails before an
/// instance exists.
fn refuse(
    log_message: Fmi3LogMessageCallback,
    env: Fmi3InstanceEnvironment,
    function: &str,
    msg: &str,
) -> Fmi3Instance {
    match log_message {
        Some(cb) => sink(cb, env)(
            Status::Error,
            "logStatusError",
            &format!("{function}: {msg}"),
        ),
        None => eprintln!("{function}: {msg}"),
    }
    std::ptr::null_mut()
}

/// A new instance for `interface`, after the checks every instantiate function makes (a
/// name, the instantiationToken) and the interface's own (`refusal`: why its arguments
/// cannot be served); NULL with a log otherwise.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
#[allow(clippy::too_many_arguments)] // the C function's arguments, and which interface
pub(crate) unsafe fn new_instance<M: CoSimModel>(
    function: &'static str,
    interface: Interface,
    name: Fmi3String,
    token: Fmi3String,
    logging_on: Fmi3Boolean,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
    refusal: Option<String>,
) -> Fmi3Instance {
    let result = abi::guard(|| {
        // SAFETY: strings from the master, NUL-terminated or NULL.
        let instance_name = unsafe { c_str(name) }.unwrap_or("");
        let logger = Logger::new(
            log_message.map(|cb| sink(cb, env)),
            M::LOG_CATEGORIES,
            logging_on,
        );
        let fail = |msg: String| {
            logger.log(
                Status::Error,
                "logStatusError",
                &format!("{function}: {msg}"),
            );
            std::ptr::null_mut()
        };
        if instance_name.trim().is_empty() {
            return fail("instanceName must be a non-empty string".into());
        }
        // SAFETY: as above.
        match unsafe { c_str(token) } {
            Some(g) if g == M::INSTANTIATION_TOKEN => {}
            g => {
                return fail(format!(
                    "instantiationToken {:?} does not match this FMU's {}",
                    g.unwrap_or("NULL"),
                    M::INSTANTIATION_TOKEN
                ))
            }
        }
        if let Some(why) = refusal {
            return fail(why);
        }
        let inst = Instance::<M>::new(V, interface, logger);
        inst.log_call(|| format!("{function}: {instance_name}"));
        abi::into_handle(inst)
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi3InstantiateCoSimulation`.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL, arrays of the given lengths.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: CoSimModel>(
    name: Fmi3String,
    token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    n_required_intermediate_variables: usize,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
    _intermediate_update: Fmi3IntermediateUpdateCallback,
) -> Fmi3Instance {
    let refusal = if event_mode_used {
        Some(
            "eventModeUsed = true requested; this FMU has no Event Mode (hasEventMode = false)"
                .into(),
        )
    } else if n_required_intermediate_variables != 0 {
        Some(format!(
            "{n_required_intermediate_variables} required intermediate variables requested; this FMU provides no intermediate update (providesIntermediateUpdate = false)"
        ))
    } else {
        None
    };
    // The models read no resources (resourcePath is not used).
    let _ = resource_path;
    // SAFETY: as documented.
    unsafe {
        new_instance::<M>(
            "fmi3InstantiateCoSimulation",
            Interface::CoSimulation,
            name,
            token,
            logging_on,
            env,
            log_message,
            refusal,
        )
    }
}

/// `fmi3InstantiateModelExchange` of a Co-Simulation-only FMU, and
/// `fmi3InstantiateScheduledExecution`: refused, naming the interfaces the FMU has.
pub fn instantiate_other<M: CoSimModel>(
    function: &str,
    log_message: Fmi3LogMessageCallback,
    env: Fmi3InstanceEnvironment,
) -> Fmi3Instance {
    let why = if M::MODEL_EXCHANGE {
        "this FMU supports Co-Simulation and Model Exchange (fmi3InstantiateCoSimulation, fmi3InstantiateModelExchange), not Scheduled Execution"
    } else {
        "this FMU supports only Co-Simulation (fmi3InstantiateCoSimulation)"
    };
    abi::guard(|| refuse(log_message, env, function, why)).unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` is NULL or an instance of this FMU that is not used afterwards.
pub unsafe fn free_instance<M: CoSimModel>(c: Fmi3Instance) {
    // SAFETY: as documented.
    unsafe { abi::free_instance::<M>(V, c) }
}

/// # Safety
/// FMI 3.0 calling convention for all functions below.
pub unsafe fn set_debug_logging<M: CoSimModel>(
    c: Fmi3Instance,
    on: Fmi3Boolean,
    n: usize,
    cats: *const Fmi3String,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetDebugLogging", |inst| match c_strs(cats, n) {
            Ok(names) => inst.set_debug_logging(on, &names),
            Err(None) => inst.error("fmi3SetDebugLogging: categories is NULL"),
            Err(Some((i, why))) => {
                inst.error(&format!("fmi3SetDebugLogging: categories[{i}] is {why}"))
            }
        })
    }
}

/// `fmi3EnterInitializationMode`: FMI 2.0's setup of the experiment and the transition.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn enter_initialization_mode<M: CoSimModel>(
    c: Fmi3Instance,
    tol_defined: Fmi3Boolean,
    tol: Fmi3Float64,
    start: Fmi3Float64,
    stop_defined: Fmi3Boolean,
    stop: Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3EnterInitializationMode", |inst| {
            inst.log_call(|| {
                format!("fmi3EnterInitializationMode: start {start}, stop {stop} ({stop_defined})")
            });
            inst.enter_initialization_mode_with(
                tol_defined.then_some(tol),
                start,
                stop_defined.then_some(stop),
            )
        })
    }
}

macro_rules! simple_call {
    ($fn:ident, $name:literal, $method:ident) => {
        /// # Safety
        /// FMI calling convention.
        pub unsafe fn $fn<M: CoSimModel>(c: Fmi3Instance) -> Fmi3Status {
            // SAFETY: FMI calling convention.
            unsafe {
                with::<M>(c, $name, |inst| {
                    inst.log_call(|| $name.into());
                    inst.$method()
                })
            }
        }
    };
}

simple_call!(
    exit_initialization_mode,
    "fmi3ExitInitializationMode",
    exit_initialization_mode
);
simple_call!(terminate, "fmi3Terminate", terminate);
simple_call!(
    enter_configuration_mode,
    "fmi3EnterConfigurationMode",
    enter_configuration_mode
);
simple_call!(
    exit_configuration_mode,
    "fmi3ExitConfigurationMode",
    exit_configuration_mode
);
simple_call!(reset, "fmi3Reset", reset);

/// The value references and values of a get or set of scalar variables: `nValues` must equal
/// `nValueReferences`, and neither array may be NULL when it has elements.
fn arrays<'a, T, U, M: CoSimModel>(
    inst: &Instance<M>,
    op: Op,
    vr: Option<&'a [T]>,
    nvr: usize,
    v: Option<U>,
    n_values: usize,
) -> Result<(&'a [T], U), Status> {
    if n_values != nvr {
        return Err(inst.error(&format!(
            "{}: nValues = {n_values}, but the {nvr} value references (all scalar variables) need {nvr}",
            inst.fname(op)
        )));
    }
    float_arrays(inst, op, vr, v)
}

/// The value references and values of a get or set, or the error that one of them is NULL
/// (Float64 variables include arrays: the core checks that `nValues` is the sum of their
/// sizes; `arrays` checks the scalar types' count first).
fn float_arrays<'a, T, U, M: CoSimModel>(
    inst: &Instance<M>,
    op: Op,
    vr: Option<&'a [T]>,
    v: Option<U>,
) -> Result<(&'a [T], U), Status> {
    match (vr, v) {
        (Some(vr), Some(v)) => Ok((vr, v)),
        (vr, _) => Err(inst.error(&format!(
            "{}: {}",
            inst.fname(op),
            abi::null_array(vr.is_none())
        ))),
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn get_uint64<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *mut Fmi3UInt64,
    nv: usize,
) -> Fmi3Status {
    let op = Op::GetUInt64;
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetUInt64", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice_mut(v, nv), nv) {
                Ok((vr, v)) => inst.get_uint64(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn set_uint64<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *const Fmi3UInt64,
    nv: usize,
) -> Fmi3Status {
    let op = Op::SetUInt64;
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetUInt64", |inst| {
            inst.log_call(|| "fmi3SetUInt64".into());
            match arrays(inst, op, slice(vr, nvr), nvr, slice(v, nv), nv) {
                Ok((vr, v)) => inst.set_uint64(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn get_float64<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *mut Fmi3Float64,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Get(VarType::Real);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetFloat64", |inst| {
            match float_arrays(inst, op, slice(vr, nvr), slice_mut(v, nv)) {
                Ok((vr, v)) => inst.get_real(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn get_int32<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *mut Fmi3Int32,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Get(VarType::Integer);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetInt32", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice_mut(v, nv), nv) {
                Ok((vr, v)) => inst.get_integer(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths (`bool` is one byte, written as the
/// byte 0 or 1 through a byte view of the master's array).
pub unsafe fn get_boolean<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *mut Fmi3Boolean,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Get(VarType::Boolean);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetBoolean", |inst| {
            let bytes = slice_mut(v.cast::<u8>(), nv);
            match arrays(inst, op, slice(vr, nvr), nvr, bytes, nv) {
                Ok((vr, v)) => {
                    let mut b = vec![false; vr.len()];
                    let s = inst.get_boolean(vr, &mut b);
                    if s == Status::Ok {
                        v.iter_mut().zip(b).for_each(|(o, x)| *o = x as u8);
                    }
                    s
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention; the returned strings live until the next get of strings.
pub unsafe fn get_string<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *mut Fmi3String,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Get(VarType::String);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetString", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice_mut(v, nv), nv) {
                Ok((vr, v)) => {
                    let s = inst.get_string(vr);
                    if s == Status::Ok {
                        v.iter_mut()
                            .zip(inst.strings())
                            .for_each(|(o, x)| *o = x.as_ptr());
                    }
                    s
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn set_float64<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *const Fmi3Float64,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Set(VarType::Real);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetFloat64", |inst| {
            match float_arrays(inst, op, slice(vr, nvr), slice(v, nv)) {
                Ok((vr, v)) => inst.set_real(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn set_int32<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *const Fmi3Int32,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Set(VarType::Integer);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetInt32", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice(v, nv), nv) {
                Ok((vr, v)) => inst.set_integer(vr, v),
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths (`bool` is one byte, read as a byte:
/// any non-zero byte is true, so that a stray value is no undefined behaviour here).
pub unsafe fn set_boolean<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *const Fmi3Boolean,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Set(VarType::Boolean);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetBoolean", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice(v.cast::<u8>(), nv), nv) {
                Ok((vr, v)) => {
                    let b: Vec<bool> = v.iter().map(|x| *x != 0).collect();
                    inst.set_boolean(vr, &b)
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI calling convention: arrays of the given lengths, NUL-terminated strings.
pub unsafe fn set_string<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    v: *const Fmi3String,
    nv: usize,
) -> Fmi3Status {
    let op = Op::Set(VarType::String);
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetString", |inst| {
            match arrays(inst, op, slice(vr, nvr), nvr, slice(v, nv), nv) {
                Ok((vr, _)) => match c_strs(v, nv) {
                    Ok(values) => inst.set_string(vr, &values),
                    Err(bad) => {
                        let which =
                            bad.map_or("values is NULL".into(), |b| abi::bad_string(inst, vr, b));
                        inst.error(&format!("fmi3SetString: {which}"))
                    }
                },
                Err(s) => s,
            }
        })
    }
}

/// A get or set of a variable type this FMU has none of (Float32, Int8 … UInt64, Binary,
/// Clock): an error that says so, naming what the first value reference is.
///
/// # Safety
/// FMI calling convention: `vr` holds `nvr` value references.
pub unsafe fn no_such_type<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    type_name: &str,
    vr: *const Fmi3ValueReference,
    nvr: usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, function, |inst| {
            let first = slice(vr, nvr).and_then(|v| v.first().copied());
            let what = match first.and_then(|vr| inst.variables().find(|v| v.vr == vr)) {
                Some(v) => format!(
                    "; value reference {} is {} of type {}",
                    v.vr,
                    v.name,
                    crate::core::machine::type_name(V, v.ty)
                ),
                None => first
                    .map(|vr| format!("; value reference {vr} is unknown"))
                    .unwrap_or_default(),
            };
            inst.error(&format!("{function}: this FMU has no variables of type {type_name} (only Float64, Int32, Boolean and String){what}"))
        })
    }
}

/// `fmi3DoStep`: never an event, never early, never a request to terminate; the last
/// successful time is the end of the step (or, if it failed, where the instance stands).
///
/// # Safety
/// FMI calling convention; the output pointers are NULL or valid.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: CoSimModel>(
    c: Fmi3Instance,
    t: Fmi3Float64,
    h: Fmi3Float64,
    _no_set_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3DoStep", |inst| {
            inst.log_call(|| format!("fmi3DoStep: t = {t}, h = {h}"));
            // Written before the step as well, so that a master reads defined values even
            // when the step does not return normally (a panic caught by the layer).
            for flag in [event_handling_needed, terminate_simulation, early_return] {
                if !flag.is_null() {
                    *flag = false;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = inst.time();
            }
            let s = inst.do_step(t, h);
            if !last_successful_time.is_null() {
                *last_successful_time = inst.time();
            }
            s
        })
    }
}

/// # Safety
/// FMI calling convention; `*s` NULL or a state of this FMU.
pub unsafe fn get_fmu_state<M: CoSimModel>(c: Fmi3Instance, s: *mut Fmi3FMUState) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe { with::<M>(c, "fmi3GetFMUState", |inst| abi::get_fmu_state(inst, s)) }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn set_fmu_state<M: CoSimModel>(c: Fmi3Instance, s: Fmi3FMUState) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe { with::<M>(c, "fmi3SetFMUState", |inst| abi::set_fmu_state(inst, s)) }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn free_fmu_state<M: CoSimModel>(c: Fmi3Instance, s: *mut Fmi3FMUState) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe { with::<M>(c, "fmi3FreeFMUState", |inst| abi::free_fmu_state(inst, s)) }
}

/// # Safety
/// FMI calling convention.
pub unsafe fn serialized_fmu_state_size<M: CoSimModel>(
    c: Fmi3Instance,
    s: Fmi3FMUState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SerializedFMUStateSize", |inst| {
            abi::serialized_fmu_state_size(inst, s, size)
        })
    }
}

/// # Safety
/// FMI calling convention: `bytes` has room for `size` bytes.
pub unsafe fn serialize_fmu_state<M: CoSimModel>(
    c: Fmi3Instance,
    s: Fmi3FMUState,
    bytes: *mut Fmi3Byte,
    size: usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SerializeFMUState", |inst| {
            abi::serialize_fmu_state(inst, s, bytes, size)
        })
    }
}

/// # Safety
/// FMI calling convention: `bytes` holds `size` bytes.
pub unsafe fn deserialize_fmu_state<M: CoSimModel>(
    c: Fmi3Instance,
    bytes: *const Fmi3Byte,
    size: usize,
    s: *mut Fmi3FMUState,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3DeserializeFMUState", |inst| {
            abi::deserialize_fmu_state(inst, bytes, size, s)
        })
    }
}

/// A function this FMU does not implement: fmi3Error with a log, in every state.
///
/// # Safety
/// FMI calling convention.
pub unsafe fn unsupported<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    why: &str,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe { with::<M>(c, function, |inst| inst.unsupported(function, why)) }
}

/// A Co-Simulation function this FMU does not implement: in a Model Exchange instance it is
/// refused as the other interface's function (what `why` says is about Co-Simulation).
///
/// # Safety
/// FMI calling convention.
pub unsafe fn unsupported_cs<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    why: &str,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, function, |inst| {
            inst.unsupported_in(Interface::CoSimulation, function, why)
        })
    }
}

/// `fmi3GetDirectionalDerivative` (`adjoint` false: sensitivity = J·seed) and
/// `fmi3GetAdjointDerivative` (`adjoint` true: sensitivity = Jᵀ·seed).
///
/// # Safety
/// FMI calling convention: arrays of the given lengths.
#[allow(clippy::too_many_arguments)]
unsafe fn partial_derivatives<M: CoSimModel>(
    adjoint: bool,
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    let op = match adjoint {
        false => Op::GetDirectionalDerivative,
        true => Op::GetAdjointDerivative,
    };
    // SAFETY: FMI calling convention: arrays of the given lengths.
    unsafe {
        with::<M>(
            c,
            crate::core::machine::function_name(V, op),
            |inst| match (
                slice(unknowns, n_unknowns),
                slice(knowns, n_knowns),
                slice(seed, n_seed),
                slice_mut(sensitivity, n_sensitivity),
            ) {
                (Some(u), Some(k), Some(s), Some(o)) if adjoint => {
                    inst.get_adjoint_derivative(u, k, s, o)
                }
                (Some(u), Some(k), Some(s), Some(o)) => inst.get_directional_derivative(u, k, s, o),
                (None, ..) => inst.partials_null_array(op, "unknowns"),
                (_, None, ..) => inst.partials_null_array(op, "knowns"),
                (_, _, None, _) => inst.partials_null_array(op, "seed"),
                (.., None) => inst.partials_null_array(op, "sensitivity"),
            },
        )
    }
}

/// `fmi3GetDirectionalDerivative`.
///
/// # Safety
/// FMI calling convention: arrays of the given lengths.
#[allow(clippy::too_many_arguments)]
pub unsafe fn get_directional_derivative<M: CoSimModel>(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: as documented.
    unsafe {
        partial_derivatives::<M>(
            false,
            c,
            unknowns,
            n_unknowns,
            knowns,
            n_knowns,
            seed,
            n_seed,
            sensitivity,
            n_sensitivity,
        )
    }
}

/// `fmi3GetAdjointDerivative`.
///
/// # Safety
/// FMI calling convention: arrays of the given lengths.
#[allow(clippy::too_many_arguments)]
pub unsafe fn get_adjoint_derivative<M: CoSimModel>(
    c: Fmi3Instance,
    unknowns: *const Fmi3ValueReference,
    n_unknowns: usize,
    knowns: *const Fmi3ValueReference,
    n_knowns: usize,
    seed: *const Fmi3Float64,
    n_seed: usize,
    sensitivity: *mut Fmi3Float64,
    n_sensitivity: usize,
) -> Fmi3Status {
    // SAFETY: as documented.
    unsafe {
        partial_derivatives::<M>(
            true,
            c,
            unknowns,
            n_unknowns,
            knowns,
            n_knowns,
            seed,
            n_seed,
            sensitivity,
            n_sensitivity,
        )
    }
}

/// `fmi3GetOutputDerivatives`: `orders[i]`-th derivative of `vr[i]` into `values[i]`.
///
/// # Safety
/// FMI calling convention: arrays of the given lengths.
pub unsafe fn get_output_derivatives<M: CoSimModel>(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    nvr: usize,
    orders: *const Fmi3Int32,
    values: *mut Fmi3Float64,
    nv: usize,
) -> Fmi3Status {
    let op = Op::GetOutputDerivatives;
    // SAFETY: FMI calling convention: arrays of the given lengths.
    unsafe {
        with::<M>(c, "fmi3GetOutputDerivatives", |inst| {
            match (slice(vr, nvr), slice(orders, nvr), slice_mut(values, nv)) {
                (Some(vr), Some(o), Some(v)) => inst.get_output_derivatives(vr, o, v),
                (None, ..) => inst.output_derivatives_null_array(op, "valueReferences"),
                (_, None, _) => inst.output_derivatives_null_array(op, "orders"),
                (.., None) => inst.output_derivatives_null_array(op, "values"),
            }
        })
    }
}

/// Why the functions of other interfaces and capabilities are refused.
pub const NOT_SCHEDULED: &str = "a Scheduled Execution function; this FMU is Co-Simulation only";
pub const NO_EVENT_MODE: &str = "hasEventMode is false";
pub const NO_CLOCKS: &str = "this FMU has no clocks";
pub const NO_STRUCTURAL: &str = "this FMU has no structural parameters";

/// Exports the complete FMI 3.0 C ABI for a model type (Co-Simulation; the other interfaces'
/// functions exist and refuse). Invoke once, in the crate that builds the FMU's `cdylib`.
/// Every function has the type of the header's `fmi3…TYPE` (its parameters in the aliases of
/// [`crate::c_types`]); the module is public (hidden) so that the test-only crate `abi-check`
/// can assert that against `fmi-sys`.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        #[doc(hidden)]
        #[allow(clippy::too_many_arguments, clippy::missing_safety_doc)]
        pub mod fmi3_exports {
            #[allow(unused_imports)]
            use super::*;
            use ::std::os::raw::c_char;
            use $crate::c_types::*;
            use $crate::fmi3 as f3;
            use $crate::fmi3_me as me;
            type M = $model;
            type Inst = Fmi3Instance;
            type Vr = *const Fmi3ValueReference;
            type St = Fmi3Status;

            $crate::c_exports! { M;
                fmi3GetVersion() -> *const c_char => f3::version;
                fmi3SetDebugLogging(c: Inst, on: Fmi3Boolean, n: usize, cats: *const Fmi3String) -> St
                    => f3::set_debug_logging;
                fmi3InstantiateCoSimulation(name: Fmi3String, token: Fmi3String, resources: Fmi3String,
                    visible: Fmi3Boolean, logging_on: Fmi3Boolean, event_mode_used: Fmi3Boolean,
                    early_return_allowed: Fmi3Boolean, required: Vr, n_required: usize,
                    env: Fmi3InstanceEnvironment, log_message: Fmi3LogMessageCallback,
                    intermediate_update: Fmi3IntermediateUpdateCallback) -> Inst
                    => instantiate f3::instantiate_co_simulation;
                fmi3InstantiateModelExchange(name: Fmi3String, token: Fmi3String, resources: Fmi3String,
                    visible: Fmi3Boolean, logging_on: Fmi3Boolean, env: Fmi3InstanceEnvironment,
                    log_message: Fmi3LogMessageCallback) -> Inst
                    => instantiate me::instantiate_model_exchange;
                fmi3InstantiateScheduledExecution(_name: Fmi3String, _token: Fmi3String, _resources: Fmi3String,
                    _visible: Fmi3Boolean, _logging_on: Fmi3Boolean, env: Fmi3InstanceEnvironment,
                    log_message: Fmi3LogMessageCallback, _clock_update: Fmi3ClockUpdateCallback,
                    _lock_preemption: Fmi3LockPreemptionCallback, _unlock_preemption: Fmi3UnlockPreemptionCallback)
                    -> Inst => {
                    f3::instantiate_other::<M>("fmi3InstantiateScheduledExecution", log_message, env)
                }
                fmi3FreeInstance(c: Inst) => f3::free_instance;
                fmi3EnterInitializationMode(c: Inst, tol_defined: Fmi3Boolean, tol: f64, start: f64,
                    stop_defined: Fmi3Boolean, stop: f64) -> St => f3::enter_initialization_mode;
                fmi3ExitInitializationMode(c: Inst) -> St => f3::exit_initialization_mode;
                fmi3Terminate(c: Inst) -> St => f3::terminate;
                fmi3Reset(c: Inst) -> St => f3::reset;

                // Getting and setting variable values: the types of the FMU …
                fmi3GetFloat64(c: Inst, vr: Vr, nvr: usize, v: *mut f64, nv: usize) -> St => f3::get_float64;
                fmi3GetInt32(c: Inst, vr: Vr, nvr: usize, v: *mut i32, nv: usize) -> St => f3::get_int32;
                fmi3GetUInt64(c: Inst, vr: Vr, nvr: usize, v: *mut u64, nv: usize) -> St => f3::get_uint64;
                fmi3GetBoolean(c: Inst, vr: Vr, nvr: usize, v: *mut Fmi3Boolean, nv: usize) -> St
                    => f3::get_boolean;
                fmi3GetString(c: Inst, vr: Vr, nvr: usize, v: *mut Fmi3String, nv: usize) -> St => f3::get_string;
                fmi3SetFloat64(c: Inst, vr: Vr, nvr: usize, v: *const f64, nv: usize) -> St => f3::set_float64;
                fmi3SetInt32(c: Inst, vr: Vr, nvr: usize, v: *const i32, nv: usize) -> St => f3::set_int32;
                fmi3SetUInt64(c: Inst, vr: Vr, nvr: usize, v: *const u64, nv: usize) -> St => f3::set_uint64;
                fmi3SetBoolean(c: Inst, vr: Vr, nvr: usize, v: *const Fmi3Boolean, nv: usize) -> St
                    => f3::set_boolean;
                fmi3SetString(c: Inst, vr: Vr, nvr: usize, v: *const Fmi3String, nv: usize) -> St
                    => f3::set_string;

                // … and the types it has no variables of.
                fmi3GetFloat32(c: Inst, vr: Vr, nvr: usize, _v: *mut f32, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Float32", vr, nvr);
                fmi3GetInt8(c: Inst, vr: Vr, nvr: usize, _v: *mut i8, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int8", vr, nvr);
                fmi3GetUInt8(c: Inst, vr: Vr, nvr: usize, _v: *mut u8, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt8", vr, nvr);
                fmi3GetInt16(c: Inst, vr: Vr, nvr: usize, _v: *mut i16, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int16", vr, nvr);
                fmi3GetUInt16(c: Inst, vr: Vr, nvr: usize, _v: *mut u16, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt16", vr, nvr);
                fmi3GetUInt32(c: Inst, vr: Vr, nvr: usize, _v: *mut u32, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt32", vr, nvr);
                fmi3GetInt64(c: Inst, vr: Vr, nvr: usize, _v: *mut i64, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int64", vr, nvr);
                fmi3SetFloat32(c: Inst, vr: Vr, nvr: usize, _v: *const f32, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Float32", vr, nvr);
                fmi3SetInt8(c: Inst, vr: Vr, nvr: usize, _v: *const i8, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int8", vr, nvr);
                fmi3SetUInt8(c: Inst, vr: Vr, nvr: usize, _v: *const u8, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt8", vr, nvr);
                fmi3SetInt16(c: Inst, vr: Vr, nvr: usize, _v: *const i16, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int16", vr, nvr);
                fmi3SetUInt16(c: Inst, vr: Vr, nvr: usize, _v: *const u16, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt16", vr, nvr);
                fmi3SetUInt32(c: Inst, vr: Vr, nvr: usize, _v: *const u32, _nv: usize) -> St
                    => f3::no_such_type(c, name, "UInt32", vr, nvr);
                fmi3SetInt64(c: Inst, vr: Vr, nvr: usize, _v: *const i64, _nv: usize) -> St
                    => f3::no_such_type(c, name, "Int64", vr, nvr);
                fmi3GetBinary(c: Inst, vr: Vr, nvr: usize, _sizes: *mut usize, _v: *mut Fmi3Binary, _nv: usize)
                    -> St => f3::no_such_type(c, name, "Binary", vr, nvr);
                fmi3SetBinary(c: Inst, vr: Vr, nvr: usize, _sizes: *const usize, _v: *const Fmi3Binary,
                    _nv: usize) -> St => f3::no_such_type(c, name, "Binary", vr, nvr);
                fmi3GetClock(c: Inst, vr: Vr, nvr: usize, _v: *mut Fmi3Clock) -> St
                    => f3::no_such_type(c, name, "Clock", vr, nvr);
                fmi3SetClock(c: Inst, vr: Vr, nvr: usize, _v: *const Fmi3Clock) -> St
                    => f3::no_such_type(c, name, "Clock", vr, nvr);

                // Variable dependencies
                fmi3GetNumberOfVariableDependencies(c: Inst, _vr: Fmi3ValueReference, _n: *mut usize) -> St
                    => f3::unsupported(c, name, "providesPerElementDependencies is false; see ModelStructure");
                fmi3GetVariableDependencies(c: Inst, _dependent: Fmi3ValueReference,
                    _element_indices_of_dependent: *mut usize, _independents: *mut Fmi3ValueReference,
                    _element_indices_of_independents: *mut usize, _kinds: *mut Fmi3DependencyKind, _n: usize)
                    -> St => f3::unsupported(c, name, "providesPerElementDependencies is false; see ModelStructure");

                // FMU state
                fmi3GetFMUState(c: Inst, s: *mut Fmi3FMUState) -> St => f3::get_fmu_state;
                fmi3SetFMUState(c: Inst, s: Fmi3FMUState) -> St => f3::set_fmu_state;
                fmi3FreeFMUState(c: Inst, s: *mut Fmi3FMUState) -> St => f3::free_fmu_state;
                fmi3SerializedFMUStateSize(c: Inst, s: Fmi3FMUState, size: *mut usize) -> St
                    => f3::serialized_fmu_state_size;
                fmi3SerializeFMUState(c: Inst, s: Fmi3FMUState, bytes: *mut Fmi3Byte, size: usize) -> St
                    => f3::serialize_fmu_state;
                fmi3DeserializeFMUState(c: Inst, bytes: *const Fmi3Byte, size: usize, s: *mut Fmi3FMUState) -> St
                    => f3::deserialize_fmu_state;

                // Derivatives
                fmi3GetDirectionalDerivative(c: Inst, unknowns: Vr, n_unknowns: usize, knowns: Vr,
                    n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
                    n_sensitivity: usize) -> St => f3::get_directional_derivative;
                fmi3GetAdjointDerivative(c: Inst, unknowns: Vr, n_unknowns: usize, knowns: Vr,
                    n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
                    n_sensitivity: usize) -> St => f3::get_adjoint_derivative;

                // Configuration Mode
                fmi3EnterConfigurationMode(c: Inst) -> St => f3::enter_configuration_mode;
                fmi3ExitConfigurationMode(c: Inst) -> St => f3::exit_configuration_mode;

                // Clocks
                fmi3GetIntervalDecimal(c: Inst, _vr: Vr, _n: usize, _intervals: *mut f64,
                    _qualifiers: *mut Fmi3IntervalQualifier) -> St => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3GetIntervalFraction(c: Inst, _vr: Vr, _n: usize, _counters: *mut u64, _resolutions: *mut u64,
                    _qualifiers: *mut Fmi3IntervalQualifier) -> St => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3GetShiftDecimal(c: Inst, _vr: Vr, _n: usize, _shifts: *mut f64) -> St
                    => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3GetShiftFraction(c: Inst, _vr: Vr, _n: usize, _counters: *mut u64, _resolutions: *mut u64)
                    -> St => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3SetIntervalDecimal(c: Inst, _vr: Vr, _n: usize, _intervals: *const f64) -> St
                    => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3SetIntervalFraction(c: Inst, _vr: Vr, _n: usize, _counters: *const u64,
                    _resolutions: *const u64) -> St => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3SetShiftDecimal(c: Inst, _vr: Vr, _n: usize, _shifts: *const f64) -> St
                    => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3SetShiftFraction(c: Inst, _vr: Vr, _n: usize, _counters: *const u64, _resolutions: *const u64)
                    -> St => f3::unsupported(c, name, f3::NO_CLOCKS);
                fmi3EvaluateDiscreteStates(c: Inst) -> St
                    => f3::unsupported(c, name, "providesEvaluateDiscreteStates is false");

                // Model Exchange (and Event Mode)
                fmi3EnterEventMode(c: Inst) -> St => me::enter_event_mode;
                fmi3UpdateDiscreteStates(c: Inst, discrete_states_need_update: *mut Fmi3Boolean,
                    terminate_simulation: *mut Fmi3Boolean, nominals_changed: *mut Fmi3Boolean,
                    values_changed: *mut Fmi3Boolean, next_event_time_defined: *mut Fmi3Boolean,
                    next_event_time: *mut Fmi3Float64) -> St => me::update_discrete_states;
                fmi3EnterContinuousTimeMode(c: Inst) -> St => me::enter_continuous_time_mode;
                fmi3CompletedIntegratorStep(c: Inst, no_set_prior: Fmi3Boolean, enter_event_mode: *mut Fmi3Boolean,
                    terminate: *mut Fmi3Boolean) -> St => me::completed_integrator_step;
                fmi3SetTime(c: Inst, t: Fmi3Float64) -> St => me::set_time;
                fmi3SetContinuousStates(c: Inst, x: *const Fmi3Float64, n: usize) -> St => me::set_continuous_states;
                fmi3GetContinuousStateDerivatives(c: Inst, dx: *mut Fmi3Float64, n: usize) -> St
                    => me::get_derivatives;
                fmi3GetEventIndicators(c: Inst, z: *mut Fmi3Float64, n: usize) -> St => me::get_event_indicators;
                fmi3GetContinuousStates(c: Inst, x: *mut f64, n: usize) -> St => me::get_continuous_states;
                fmi3GetNominalsOfContinuousStates(c: Inst, nominals: *mut Fmi3Float64, n: usize) -> St
                    => me::get_nominals;
                fmi3GetNumberOfEventIndicators(c: Inst, n: *mut usize) -> St
                    => me::get_number_of(c, name, false, n);
                fmi3GetNumberOfContinuousStates(c: Inst, n: *mut usize) -> St
                    => me::get_number_of(c, name, true, n);

                // Co-Simulation
                fmi3EnterStepMode(c: Inst) -> St => f3::unsupported_cs(c, name,
                    "without Event Mode, fmi3ExitInitializationMode enters Step Mode");
                fmi3GetOutputDerivatives(c: Inst, vr: Vr, nvr: usize, orders: *const i32, values: *mut f64,
                    nv: usize) -> St => f3::get_output_derivatives;
                fmi3DoStep(c: Inst, t: f64, h: f64, no_set_prior: Fmi3Boolean,
                    event_handling_needed: *mut Fmi3Boolean, terminate_simulation: *mut Fmi3Boolean,
                    early_return: *mut Fmi3Boolean, last_successful_time: *mut f64) -> St => f3::do_step;

                // Scheduled Execution
                fmi3ActivateModelPartition(c: Inst, _clock: Fmi3ValueReference, _time: f64) -> St
                    => f3::unsupported(c, name, f3::NOT_SCHEDULED);
            }
        }
    };
}
