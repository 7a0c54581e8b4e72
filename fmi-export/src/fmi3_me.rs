//! The FMI 3.0 Model Exchange functions (the Model Exchange rows of [`export_fmi3!`](crate::export_fmi3)) and
//! Event Mode, which only Model Exchange instances have: thin shells around
//! [`crate::core::model_exchange`]. A Co-Simulation instance refuses them as before
//! (hasEventMode is false), and an FMU without `<ModelExchange>` refuses
//! `fmi3InstantiateModelExchange`.

use crate::abi::{self, slice};
use crate::c_types::*;
use crate::core::{Instance, Interface, Op, Status};
use crate::fmi3::{self, with};
use crate::CoSimModel;

/// `fmi3InstantiateModelExchange`.
///
/// # Safety
/// FMI 3.0 contract: strings NUL-terminated or NULL.
pub unsafe fn instantiate_model_exchange<M: CoSimModel>(
    name: Fmi3String,
    token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    env: Fmi3InstanceEnvironment,
    log_message: Fmi3LogMessageCallback,
) -> Fmi3Instance {
    const F: &str = "fmi3InstantiateModelExchange";
    if !M::MODEL_EXCHANGE {
        return fmi3::instantiate_other::<M>(F, log_message, env);
    }
    // SAFETY: as documented.
    unsafe {
        fmi3::new_instance::<M>(
            F,
            Interface::ModelExchange,
            name,
            token,
            logging_on,
            env,
            log_message,
            None,
        )
    }
}

/// Runs `f` on a Model Exchange instance; a Co-Simulation one answers that it has no Event
/// Mode (the call is one of Event Mode's).
///
/// # Safety
/// FMI 3.0 calling convention for `c`.
unsafe fn with_event_mode<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, function, |inst| match inst.interface() {
            Interface::CoSimulation => inst.unsupported(function, fmi3::NO_EVENT_MODE),
            Interface::ModelExchange => f(inst),
        })
    }
}

/// # Safety
/// FMI 3.0 calling convention.
pub unsafe fn enter_event_mode<M: CoSimModel>(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe { with_event_mode::<M>(c, "fmi3EnterEventMode", Instance::enter_event_mode) }
}

/// Writes `x` through `p` unless it is NULL (FMI 3.0 lets the master pass NULL for a flag it
/// does not read).
///
/// # Safety
/// `p` NULL or valid.
unsafe fn put<T>(p: *mut T, x: T) {
    if !p.is_null() {
        // SAFETY: as documented.
        unsafe { *p = x }
    }
}

/// # Safety
/// FMI 3.0 calling convention; each pointer NULL or valid.
#[allow(clippy::too_many_arguments)]
pub unsafe fn update_discrete_states<M: CoSimModel>(
    c: Fmi3Instance,
    discrete_states_need_update: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    nominals_changed: *mut Fmi3Boolean,
    values_changed: *mut Fmi3Boolean,
    next_event_time_defined: *mut Fmi3Boolean,
    next_event_time: *mut Fmi3Float64,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with_event_mode::<M>(c, "fmi3UpdateDiscreteStates", |inst| {
            match inst.new_discrete_states() {
                Ok(e) => {
                    put(discrete_states_need_update, e.discrete_states_need_update);
                    put(terminate_simulation, e.terminate_simulation);
                    put(nominals_changed, e.nominals_changed);
                    put(values_changed, e.values_changed);
                    put(next_event_time_defined, e.next_event_time.is_some());
                    put(next_event_time, e.next_event_time.unwrap_or(0.0));
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI 3.0 calling convention.
pub unsafe fn enter_continuous_time_mode<M: CoSimModel>(c: Fmi3Instance) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(
            c,
            "fmi3EnterContinuousTimeMode",
            Instance::enter_continuous_time_mode,
        )
    }
}

/// # Safety
/// FMI 3.0 calling convention; the flags NULL or valid.
pub unsafe fn completed_integrator_step<M: CoSimModel>(
    c: Fmi3Instance,
    _no_set_prior: Fmi3Boolean,
    enter_event_mode: *mut Fmi3Boolean,
    terminate: *mut Fmi3Boolean,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3CompletedIntegratorStep", |inst| {
            match inst.completed_integrator_step() {
                Ok((event, stop)) => {
                    put(enter_event_mode, event);
                    put(terminate, stop);
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI 3.0 calling convention.
pub unsafe fn set_time<M: CoSimModel>(c: Fmi3Instance, t: Fmi3Float64) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetTime", |inst| {
            inst.log_call(|| format!("fmi3SetTime: {t}"));
            inst.set_time(t)
        })
    }
}

/// # Safety
/// FMI 3.0 calling convention: `x` holds `n` values.
pub unsafe fn set_continuous_states<M: CoSimModel>(
    c: Fmi3Instance,
    x: *const Fmi3Float64,
    n: usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3SetContinuousStates", |inst| match slice(x, n) {
            Some(x) => inst.set_continuous_states(x),
            None => abi::null_argument(inst, Op::SetContinuousStates, "continuousStates"),
        })
    }
}

abi::state_array_calls! { Fmi3Instance, Fmi3Float64, Fmi3Status;
    get_derivatives: "fmi3GetContinuousStateDerivatives", GetDerivatives, "derivatives";
    get_continuous_states: "fmi3GetContinuousStates", GetContinuousStates, "continuousStates";
    get_nominals: "fmi3GetNominalsOfContinuousStates", GetNominals, "nominals";
}

/// # Safety
/// FMI 3.0 calling convention.
pub unsafe fn get_event_indicators<M: CoSimModel>(
    c: Fmi3Instance,
    _v: *mut Fmi3Float64,
    n: usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi3GetEventIndicators", |inst| {
            inst.get_event_indicators(n)
        })
    }
}

/// `fmi3GetNumberOfContinuousStates` (`states`) and `fmi3GetNumberOfEventIndicators`.
///
/// # Safety
/// FMI 3.0 calling convention.
pub unsafe fn get_number_of<M: CoSimModel>(
    c: Fmi3Instance,
    function: &'static str,
    states: bool,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, function, |inst| match inst.get_number_of(function) {
            Ok(_) if n.is_null() => inst.error(&format!("{function}: the result pointer is NULL")),
            Ok((nx, nz)) => {
                *n = if states { nx } else { nz };
                Status::Ok
            }
            Err(s) => s,
        })
    }
}
