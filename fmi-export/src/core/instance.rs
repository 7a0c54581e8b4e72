//! One FMU instance, in safe Rust and for either FMI version: the calling sequence (checked
//! against [`machine::allowed`](super::machine::allowed)), the variable rules (value
//! references, types, causality and variability), start values, `calculate`/`tune`/`do_step`
//! of the model, and FMU state as bytes. The adapters only convert C arguments to slices and
//! results to status codes; every message names the adapter's function.

use super::logger::Logger;
use super::machine::{self, Op, Phase, Version};
use super::state::{self, StateWriter};
use crate::{Causality, CoSimModel, Context, Start, VarType, Variability, Variable};
use std::collections::HashSet;
use std::ffi::CString;

/// The status of a call; FMI 2.0 and FMI 3.0 use the same codes for these five.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Relative tolerance for matching a communication point to the instance's time: masters
/// accumulate `t += h`, which drifts from `k·h` by rounding.
const TIME_TOLERANCE: f64 = 1e-9;

/// `index` entry of the independent variable (FMI 3.0 only).
const TIME_INDEX: u16 = u16::MAX;

/// The value reference of the independent variable `time` that FMI 3.0 requires: one above
/// the model's largest (fmi-build writes the same into the FMI 3.0 model description).
pub fn independent_value_reference(variables: &[Variable]) -> u32 {
    variables
        .iter()
        .map(|v| v.vr)
        .max()
        .map_or(0, |m| m.saturating_add(1))
}

/// The independent variable of FMI 3.0, owned by the layer (its value is the instance's time).
pub fn independent_variable(variables: &[Variable]) -> Variable {
    Variable {
        name: "time",
        vr: independent_value_reference(variables),
        ty: VarType::Real,
        causality: Causality::Independent,
        variability: Variability::Continuous,
        start: None,
        min: None,
        max: None,
    }
}

pub struct Instance<M: CoSimModel> {
    pub(crate) model: M,
    pub(crate) logger: Logger,
    version: Version,
    pub(crate) phase: Phase,
    time: f64,
    start_time: f64,
    /// `stopTime` if the experiment declared one: no step may end after it.
    stop_time: Option<f64>,
    /// Parameters changed since the last `calculate`.
    dirty: bool,
    /// vr → index into `M::VARIABLES` ([`TIME_INDEX`]: the independent variable).
    index: Vec<Option<u16>>,
    time_variable: Option<Variable>,
    /// Keeps the strings returned by a get of strings alive until the next call.
    pub(crate) string_buffer: Vec<CString>,
    /// The addresses of the FMU-state handles this instance made and has not freed: the C
    /// glue checks a handle against them before it reads through it, and frees the rest with
    /// the instance.
    pub(crate) live_states: HashSet<usize>,
}

impl<M: CoSimModel> Instance<M> {
    pub fn new(version: Version, logger: Logger) -> Self {
        assert!(
            M::VARIABLES.len() < TIME_INDEX as usize,
            "too many variables"
        );
        let time_variable = (version == Version::Fmi3).then(|| independent_variable(M::VARIABLES));
        let max_vr = M::VARIABLES
            .iter()
            .map(|v| v.vr)
            .chain(time_variable.map(|t| t.vr))
            .max()
            .unwrap_or(0);
        let mut index = vec![None; max_vr as usize + 1];
        for (i, v) in M::VARIABLES.iter().enumerate() {
            index[v.vr as usize] = Some(i as u16);
        }
        if let Some(t) = time_variable {
            index[t.vr as usize] = Some(TIME_INDEX);
        }
        let mut inst = Instance {
            model: M::new(),
            logger,
            version,
            phase: Phase::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            dirty: true,
            index,
            time_variable,
            string_buffer: Vec::new(),
            live_states: HashSet::new(),
        };
        inst.apply_start_values();
        inst
    }

    fn apply_start_values(&mut self) {
        for v in M::VARIABLES {
            match v.start {
                Some(Start::Real(x)) => self.model.set_real(v.vr, x),
                Some(Start::Integer(x)) => self.model.set_integer(v.vr, x),
                Some(Start::Boolean(x)) => self.model.set_boolean(v.vr, x),
                Some(Start::String(x)) => self.model.set_string(v.vr, x),
                None => {}
            }
        }
    }

    pub fn version(&self) -> Version {
        self.version
    }
    pub fn phase(&self) -> Phase {
        self.phase
    }
    /// The time reached: the start time until the first step, then the end of the last one.
    pub fn time(&self) -> f64 {
        self.time
    }
    /// The variables this version exposes: the model's and, in FMI 3.0, `time`.
    pub fn variables(&self) -> impl Iterator<Item = Variable> + '_ {
        M::VARIABLES.iter().copied().chain(self.time_variable)
    }

    /// The adapter's name of an operation, for messages.
    pub fn fname(&self, op: Op) -> &'static str {
        machine::function_name(self.version, op)
    }

    pub fn error(&self, msg: &str) -> Status {
        self.logger.error(msg);
        Status::Error
    }

    pub fn log_call(&self, message: impl FnOnce() -> String) {
        self.logger.call(message)
    }

    /// A function the FMU does not implement (its capability flag is false): a log and an
    /// error, in every state, changing nothing.
    pub fn unsupported(&self, function: &str, why: &str) -> Status {
        self.error(&format!("{function}: not supported ({why})"))
    }

    /// The legal-state check of the table; logs and answers Error otherwise. Inlined with its
    /// constant table lookup into every function (it runs on each get/set/step); the error
    /// path is out of line.
    #[inline]
    pub(crate) fn require(&self, op: Op) -> Result<(), Status> {
        if machine::allowed(self.version, op).contains(self.phase) {
            Ok(())
        } else {
            Err(self.state_error(op))
        }
    }

    #[cold]
    #[inline(never)]
    fn state_error(&self, op: Op) -> Status {
        self.error(&format!(
            "{}: not allowed in state {}",
            self.fname(op),
            self.phase.name(self.version)
        ))
    }

    /// The variable of a value reference of type `ty`; the hot path is one bounds-checked
    /// index and a type compare, the error path is out of line.
    #[inline]
    fn lookup(&self, op: Op, vr: u32, ty: VarType) -> Result<&Variable, Status> {
        match self.variable_of(vr) {
            Some(v) if v.ty == ty => Ok(v),
            _ => Err(self.lookup_error(op, vr, ty)),
        }
    }

    #[inline]
    fn variable_of(&self, vr: u32) -> Option<&Variable> {
        match self.index.get(vr as usize).copied().flatten() {
            Some(TIME_INDEX) => self.time_variable.as_ref(),
            Some(i) => M::VARIABLES.get(i as usize),
            None => None,
        }
    }

    #[cold]
    #[inline(never)]
    fn lookup_error(&self, op: Op, vr: u32, ty: VarType) -> Status {
        let f = self.fname(op);
        match self.variable_of(vr) {
            Some(v) => self.error(&format!(
                "{f}: value reference {vr} is {} of type {}, not {}",
                v.name,
                machine::type_name(self.version, v.ty),
                machine::type_name(self.version, ty)
            )),
            None => self.error(&format!("{f}: unknown value reference {vr}")),
        }
    }

    /// Runs `calculate` if parameters changed since it last ran, after checking every
    /// parameter against its domain. `Ok(true)` if the calculation warned.
    fn ensure_calculated(&mut self, op: Op) -> Result<bool, Status> {
        if !self.dirty {
            return Ok(false);
        }
        let vrs: Vec<u32> = M::VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
            .map(|v| v.vr)
            .collect();
        self.check_domains(op, &vrs)?;
        let ctx = Context::new(self.start_time, &self.logger);
        let result = self.model.calculate(&ctx);
        match result {
            Ok(()) => {
                self.dirty = false;
                Ok(ctx.warned.get())
            }
            Err(msg) => Err(self.error(&format!("{}: {msg}", self.fname(op)))),
        }
    }

    /// Each Real or Integer variable of `vrs` within the `min`/`max` of its description:
    /// `Err` with "<function>: <name>: must be in [min, max], got x" otherwise.
    fn check_domains(&self, op: Op, vrs: &[u32]) -> Result<(), Status> {
        for &vr in vrs {
            let Some(v) = self.variable_of(vr) else {
                continue;
            };
            if v.min.is_none() && v.max.is_none() {
                continue;
            }
            let (x, shown) = match v.ty {
                VarType::Real => {
                    let x = self.model.get_real(vr);
                    (x, crate::num(x))
                }
                VarType::Integer => {
                    let x = self.model.get_integer(vr);
                    (x as f64, x.to_string())
                }
                _ => continue,
            };
            let (lo, hi) = (
                v.min.unwrap_or(f64::NEG_INFINITY),
                v.max.unwrap_or(f64::INFINITY),
            );
            if !(x >= lo && x <= hi) {
                let bound = match (v.min, v.max) {
                    (Some(lo), Some(hi)) => format!("in [{}, {}]", crate::num(lo), crate::num(hi)),
                    (Some(lo), None) => format!(">= {}", crate::num(lo)),
                    _ => format!("<= {}", crate::num(hi)),
                };
                return Err(self.error(&format!(
                    "{}: {}: must be {bound}, got {shown}",
                    self.fname(op),
                    v.name
                )));
            }
        }
        Ok(())
    }

    /// Resolves and checks value references for a get; computes calculated values if needed.
    /// Returns whether `time` is among them (its value is the layer's).
    fn prepare_get(&mut self, vrs: &[u32], ty: VarType) -> Result<(bool, Status), Status> {
        let op = Op::Get(ty);
        self.require(op)?;
        let (mut needs_calculation, mut time) = (false, false);
        for &vr in vrs {
            let v = self.lookup(op, vr, ty)?;
            if self.phase == Phase::Instantiated
                && v.start.is_none()
                && v.causality != Causality::Independent
            {
                return Err(self.error(&format!(
                    "{}: {} has no start value, so nothing to read in state {}; it is calculated from {} on",
                    self.fname(op),
                    v.name,
                    self.phase.name(self.version),
                    self.fname(Op::EnterInitializationMode)
                )));
            }
            needs_calculation |= matches!(
                v.causality,
                Causality::CalculatedParameter | Causality::Output | Causality::Local
            );
            time |= v.causality == Causality::Independent;
        }
        let mut status = Status::Ok;
        if needs_calculation
            && self.phase == Phase::InitializationMode
            && self.ensure_calculated(op)?
        {
            status = Status::Warning;
        }
        Ok((time, status))
    }

    /// Checks that each variable may be set now (FMI 2.0 §4.2.4, FMI 3.0 §2.3 and §4.2.1).
    /// Returns whether a tunable parameter is set between steps (to be applied by `tune`).
    fn prepare_set(&mut self, vrs: &[u32], ty: VarType) -> Result<bool, Status> {
        let op = Op::Set(ty);
        self.require(op)?;
        let mut tuning = false;
        for &vr in vrs {
            let v = self.lookup(op, vr, ty)?;
            let (name, causality, variability) = (v.name, v.causality, v.variability);
            let settable = match causality {
                Causality::Input => true,
                Causality::Parameter => match variability {
                    Variability::Tunable => true,
                    Variability::Fixed => self.phase != Phase::StepComplete,
                    _ => false,
                },
                _ => false,
            };
            if !settable {
                let why = if causality == Causality::Parameter {
                    format!(
                        "a fixed parameter can only be set before {}",
                        self.fname(Op::ExitInitializationMode)
                    )
                } else {
                    format!("variables of causality {causality:?} cannot be set")
                };
                return Err(self.error(&format!(
                    "{}: {name} cannot be set in state {}: {why}",
                    self.fname(op),
                    self.phase.name(self.version)
                )));
            }
            // Before the first step `calculate` depends on parameters and on the start values
            // of inputs (a motor starts in the steady state of its load); between steps a
            // tunable parameter is applied by `tune`, not by `calculate`.
            if self.phase != Phase::StepComplete {
                self.dirty = true;
            } else if causality == Causality::Parameter {
                tuning = true;
            }
        }
        Ok(tuning)
    }

    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let (time, status) = match self.prepare_get(vrs, VarType::Real) {
            Ok(t) => t,
            Err(s) => return s,
        };
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = if time && Some(vr) == self.time_variable.map(|t| t.vr) {
                self.time
            } else {
                self.model.get_real(vr)
            };
        }
        status
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        let status = match self.prepare_get(vrs, VarType::Integer) {
            Ok((_, s)) => s,
            Err(s) => return s,
        };
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.model.get_integer(vr);
        }
        status
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        let status = match self.prepare_get(vrs, VarType::Boolean) {
            Ok((_, s)) => s,
            Err(s) => return s,
        };
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.model.get_boolean(vr);
        }
        status
    }

    /// Fills `string_buffer` with the values; the adapter hands out pointers into it.
    pub fn get_string(&mut self, vrs: &[u32]) -> Status {
        let status = match self.prepare_get(vrs, VarType::String) {
            Ok((_, s)) => s,
            Err(s) => return s,
        };
        self.string_buffer = vrs
            .iter()
            .map(|&vr| {
                CString::new(self.model.get_string(vr).replace('\0', "")).expect("NULs removed")
            })
            .collect();
        status
    }

    /// The strings of the last successful [`Instance::get_string`].
    pub fn strings(&self) -> &[CString] {
        &self.string_buffer
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let op = Op::Set(VarType::Real);
        let tuning = match self.prepare_set(vrs, VarType::Real) {
            Ok(t) => t,
            Err(s) => return s,
        };
        for (&vr, &x) in vrs.iter().zip(values) {
            if !x.is_finite() {
                let name = self.variable_of(vr).map(|v| v.name).unwrap_or("?");
                return self.error(&format!(
                    "{}: {name}: must be finite, got {x}",
                    self.fname(op)
                ));
            }
        }
        // Tunable parameters set between steps take effect through `tune`; if that fails the
        // previous values stay in force.
        let previous: Vec<f64> = if tuning {
            vrs.iter().map(|&vr| self.model.get_real(vr)).collect()
        } else {
            Vec::new()
        };
        for (&vr, &x) in vrs.iter().zip(values) {
            self.model.set_real(vr, x);
        }
        if tuning {
            let ctx = Context::new(self.start_time, &self.logger);
            // Ok(message) from the model, Err(status) from a domain check (already logged).
            let failure = match self.check_domains(op, vrs) {
                Err(s) => Some(Err(s)),
                Ok(()) => self.model.tune(&ctx).err().map(Ok),
            };
            if let Some(failure) = failure {
                for (&vr, &x) in vrs.iter().zip(&previous) {
                    self.model.set_real(vr, x);
                }
                return match failure {
                    Ok(msg) => self.error(&format!(
                        "{}: {msg}; the previous values stay in force",
                        self.fname(op)
                    )),
                    Err(status) => status,
                };
            }
            if ctx.warned.get() {
                return Status::Warning;
            }
        }
        Status::Ok
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        if let Err(s) = self.prepare_set(vrs, VarType::Integer) {
            return s;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            self.model.set_integer(vr, x);
        }
        Status::Ok
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        if let Err(s) = self.prepare_set(vrs, VarType::Boolean) {
            return s;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            self.model.set_boolean(vr, x);
        }
        Status::Ok
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        if let Err(s) = self.prepare_set(vrs, VarType::String) {
            return s;
        }
        for (&vr, x) in vrs.iter().zip(values) {
            self.model.set_string(vr, x);
        }
        Status::Ok
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        match self.logger.set_categories(on, categories) {
            Ok(()) => Status::Ok,
            Err(msg) => self.error(&format!("{}: {msg}", self.fname(Op::SetDebugLogging))),
        }
    }

    /// The experiment's times, checked; `op` names the function in messages.
    fn check_experiment(
        &self,
        op: Op,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), Status> {
        let f = self.fname(op);
        if !start.is_finite() {
            return Err(self.error(&format!("{f}: startTime must be finite, got {start}")));
        }
        if let Some(t) = tolerance.filter(|t| !(t.is_finite() && *t > 0.0)) {
            return Err(self.error(&format!("{f}: tolerance must be finite and > 0, got {t}")));
        }
        if let Some(stop) = stop.filter(|s| !(s.is_finite() && *s >= start)) {
            return Err(self.error(&format!(
                "{f}: stopTime {stop} must be finite and >= startTime {start}"
            )));
        }
        Ok(())
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        let op = Op::SetupExperiment;
        if let Err(s) = self
            .require(op)
            .and_then(|()| self.check_experiment(op, tolerance, start, stop))
        {
            return s;
        }
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        Status::Ok
    }

    /// `fmi2EnterInitializationMode` (the experiment was set up before).
    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require(Op::EnterInitializationMode) {
            return s;
        }
        self.phase = Phase::InitializationMode;
        Status::Ok
    }

    /// `fmi3EnterInitializationMode`: the experiment and the transition in one call, all or
    /// nothing.
    pub fn enter_initialization_mode_with(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        let op = Op::EnterInitializationMode;
        if let Err(s) = self
            .require(op)
            .and_then(|()| self.check_experiment(op, tolerance, start, stop))
        {
            return s;
        }
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        self.phase = Phase::InitializationMode;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        let op = Op::ExitInitializationMode;
        if let Err(s) = self.require(op) {
            return s;
        }
        let warned = match self.ensure_calculated(op) {
            Ok(w) => w,
            Err(s) => {
                self.phase = Phase::Error;
                return s;
            }
        };
        self.phase = Phase::StepComplete;
        self.time = self.start_time;
        if warned {
            Status::Warning
        } else {
            Status::Ok
        }
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.require(Op::DoStep) {
            return s;
        }
        // Two compares (`h.is_finite()` here compiled to a ~25-instruction classification).
        if !(h > 0.0 && h < f64::INFINITY) {
            return self.error(&format!(
                "{}: communicationStepSize must be finite and > 0, got {}",
                self.fname(Op::DoStep),
                crate::num(h)
            ));
        }
        let t_finite = t.abs() < f64::INFINITY; // false for NaN too
        if !t_finite || (t - self.time).abs() > TIME_TOLERANCE * self.time.abs().max(1.0) {
            return self.error(&format!(
                "{}: currentCommunicationPoint {} does not continue the last step, which ended at {}",
                self.fname(Op::DoStep),
                crate::num(t),
                crate::num(self.time)
            ));
        }
        if let Some(stop) = self
            .stop_time
            .filter(|&stop| t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0))
        {
            return self.error(&format!(
                "{}: the step [{}, {}] s ends after the stopTime {} s declared at {}; the instance is unchanged",
                self.fname(Op::DoStep),
                crate::num(t),
                crate::num(t + h),
                crate::num(stop),
                self.fname(Op::SetupExperiment)
            ));
        }
        let ctx = Context::new(self.start_time, &self.logger);
        // A step the model refuses before doing any work leaves the instance as it was:
        // fmi2Error/fmi3Error, and the master may go on with another step.
        if let Err(msg) = self.model.check_step(&ctx, t, h) {
            return self.error(&format!(
                "{} at t = {}: {msg}; nothing was computed, the instance is unchanged",
                self.fname(Op::DoStep),
                crate::num(t)
            ));
        }
        let result = self.model.do_step(&ctx, t, h);
        let warned = ctx.warned.get();
        match result {
            Ok(()) => {
                self.time = t + h;
                if warned {
                    Status::Warning
                } else {
                    Status::Ok
                }
            }
            Err(msg) => {
                self.phase = Phase::Error;
                self.error(&format!(
                    "{} at t = {}: {msg}",
                    self.fname(Op::DoStep),
                    crate::num(t)
                ))
            }
        }
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.require(Op::Terminate) {
            return s;
        }
        self.phase = Phase::Terminated;
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        self.model = M::new();
        self.apply_start_values();
        self.phase = Phase::Instantiated;
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.dirty = true;
        Status::Ok
    }

    /// The complete state: phase, times, every variable's value, the model's internal state.
    /// The bytes do not depend on the FMI version (the independent variable is the time).
    pub fn save_state(&self) -> Vec<u8> {
        let mut w = StateWriter::default();
        w.bool(self.dirty);
        w.i32(self.phase.code() as i32);
        w.f64(self.time);
        w.f64(self.start_time);
        for v in M::VARIABLES {
            match v.ty {
                VarType::Real => w.f64(self.model.get_real(v.vr)),
                VarType::Integer => w.i32(self.model.get_integer(v.vr)),
                VarType::Boolean => w.bool(self.model.get_boolean(v.vr)),
                VarType::String => w.str(&self.model.get_string(v.vr)),
            }
        }
        self.model.save_state(&mut w);
        state::seal(M::GUID, w)
    }

    /// Restores a state saved by `save_state` of any instance of this FMU; all or nothing.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = state::open(M::GUID, bytes)?;
        let dirty = r.bool()?;
        let phase = Phase::from_code(r.i32()? as u8).ok_or("FMU state corrupt: phase")?;
        let (time, start_time) = (r.f64()?, r.f64()?);
        let mut model = M::new();
        for v in M::VARIABLES {
            match v.ty {
                VarType::Real => model.set_real(v.vr, r.f64()?),
                VarType::Integer => model.set_integer(v.vr, r.i32()?),
                VarType::Boolean => model.set_boolean(v.vr, r.bool()?),
                VarType::String => model.set_string(v.vr, &r.str()?),
            }
        }
        model.load_state(&mut r)?;
        if !r.is_at_end() {
            return Err("FMU state corrupt: trailing bytes".into());
        }
        self.model = model;
        self.dirty = dirty;
        self.phase = phase;
        self.time = time;
        self.start_time = start_time;
        Ok(())
    }

    /// Shared access for tests and tools that drive a model without the C ABI.
    pub fn model(&self) -> &M {
        &self.model
    }
}
