//! The FMI 2.0 Model Exchange functions (the Model Exchange rows of [`export_fmi2!`](crate::export_fmi2)): thin
//! shells around [`crate::core::model_exchange`], sharing the Co-Simulation adapter's
//! conversions. An instance made with `fmuType = fmi2ModelExchange` uses them; the functions
//! common to both interfaces (get/set, FMU state, initialization) are the adapter's.

use crate::abi::{self, slice};
use crate::c_types::*;
use crate::core::{Instance, Op, Status};
use crate::fmi2::with;
use crate::CoSimModel;

/// # Safety
/// FMI 2.0 calling convention.
pub unsafe fn enter_event_mode<M: CoSimModel>(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe { with::<M>(c, "fmi2EnterEventMode", Instance::enter_event_mode) }
}

/// # Safety
/// FMI 2.0 calling convention; `info` NULL or valid.
pub unsafe fn new_discrete_states<M: CoSimModel>(
    c: Fmi2Component,
    info: *mut Fmi2EventInfo,
) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi2NewDiscreteStates", |inst| {
            let e = match inst.new_discrete_states() {
                Ok(e) => e,
                Err(s) => return s,
            };
            if info.is_null() {
                return inst.error("fmi2NewDiscreteStates: eventInfo is NULL");
            }
            // SAFETY: checked non-NULL; the master's fmi2EventInfo.
            let info = &mut *info;
            info.new_discrete_states_needed = e.discrete_states_need_update as Fmi2Boolean;
            info.terminate_simulation = e.terminate_simulation as Fmi2Boolean;
            info.nominals_of_continuous_states_changed = e.nominals_changed as Fmi2Boolean;
            info.values_of_continuous_states_changed = e.values_changed as Fmi2Boolean;
            info.next_event_time_defined = e.next_event_time.is_some() as Fmi2Boolean;
            info.next_event_time = e.next_event_time.unwrap_or(0.0);
            Status::Ok
        })
    }
}

/// # Safety
/// FMI 2.0 calling convention.
pub unsafe fn enter_continuous_time_mode<M: CoSimModel>(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(
            c,
            "fmi2EnterContinuousTimeMode",
            Instance::enter_continuous_time_mode,
        )
    }
}

/// # Safety
/// FMI 2.0 calling convention; the flags NULL or valid.
pub unsafe fn completed_integrator_step<M: CoSimModel>(
    c: Fmi2Component,
    _no_set_prior: Fmi2Boolean,
    enter_event_mode: *mut Fmi2Boolean,
    terminate: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi2CompletedIntegratorStep", |inst| {
            let (event, stop) = match inst.completed_integrator_step() {
                Ok(x) => x,
                Err(s) => return s,
            };
            if enter_event_mode.is_null() || terminate.is_null() {
                return inst.error(
                    "fmi2CompletedIntegratorStep: enterEventMode or terminateSimulation is NULL",
                );
            }
            // SAFETY: checked non-NULL.
            *enter_event_mode = event as Fmi2Boolean;
            *terminate = stop as Fmi2Boolean;
            Status::Ok
        })
    }
}

/// # Safety
/// FMI 2.0 calling convention.
pub unsafe fn set_time<M: CoSimModel>(c: Fmi2Component, t: Fmi2Real) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi2SetTime", |inst| {
            inst.log_call(|| format!("fmi2SetTime: {t}"));
            inst.set_time(t)
        })
    }
}

/// # Safety
/// FMI 2.0 calling convention: `x` holds `nx` values.
pub unsafe fn set_continuous_states<M: CoSimModel>(
    c: Fmi2Component,
    x: *const Fmi2Real,
    nx: usize,
) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi2SetContinuousStates", |inst| match slice(x, nx) {
            Some(x) => inst.set_continuous_states(x),
            None => abi::null_argument(inst, Op::SetContinuousStates, "x"),
        })
    }
}

abi::state_array_calls! { Fmi2Component, Fmi2Real, Fmi2Status;
    get_derivatives: "fmi2GetDerivatives", GetDerivatives, "derivatives";
    get_continuous_states: "fmi2GetContinuousStates", GetContinuousStates, "x";
    get_nominals: "fmi2GetNominalsOfContinuousStates", GetNominals, "x_nominal";
}

/// # Safety
/// FMI 2.0 calling convention.
pub unsafe fn get_event_indicators<M: CoSimModel>(
    c: Fmi2Component,
    _v: *mut Fmi2Real,
    n: usize,
) -> Fmi2Status {
    // SAFETY: FMI calling convention.
    unsafe {
        with::<M>(c, "fmi2GetEventIndicators", |inst| {
            inst.get_event_indicators(n)
        })
    }
}
