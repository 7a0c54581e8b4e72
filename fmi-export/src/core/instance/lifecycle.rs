//! The calling sequence of an instance: logging categories, the experiment, initialization,
//! steps (checked, then the model's), terminate and reset.

use super::*;

impl<M: CoSimModel> Instance<M> {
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
        match self.start_experiment(Op::SetupExperiment, tolerance, start, stop) {
            Ok(()) => Status::Ok,
            Err(s) => s,
        }
    }

    /// The experiment's times, if `op` is allowed now and they are valid (all or nothing).
    fn start_experiment(
        &mut self,
        op: Op,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Result<(), Status> {
        self.require(op)
            .and_then(|()| self.check_experiment(op, tolerance, start, stop))?;
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        Ok(())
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
        if let Err(s) = self.start_experiment(Op::EnterInitializationMode, tolerance, start, stop) {
            return s;
        }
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
        self.phase = match self.interface {
            Interface::CoSimulation => Phase::StepComplete,
            Interface::ModelExchange => Phase::EventMode,
        };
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
        // t and h are finite, but their sum may overflow: the time stays finite (a state
        // with an infinite time is corrupt, and every point would "continue" an infinite one).
        if t + h == f64::INFINITY {
            return self.error(&format!(
                "{}: the step [{}, {}] s ends beyond the largest finite time; the instance is unchanged",
                self.fname(Op::DoStep),
                crate::num(t),
                crate::num(t + h)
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

    /// The Model Exchange calls (`fmi*SetTime`, the state vector, the mode changes) live in
    /// `model_exchange.rs`; these two are what they need of the instance's time.
    pub(crate) fn set_time_value(&mut self, t: f64) {
        self.time = t;
    }
    pub(crate) fn start_time(&self) -> f64 {
        self.start_time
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
}
