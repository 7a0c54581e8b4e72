//! FMU state: the instance as bytes and back, every field of a state checked as the setters
//! check it before anything changes.

use super::*;

/// A state read by `read_state`, not yet applied.
struct RestoredState<M> {
    model: M,
    samples_per_step: u64,
    dirty: bool,
    phase: Phase,
    time: f64,
    start_time: f64,
}

impl<M: CoSimModel> Instance<M> {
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
        // The block ports and the FMI-3-only variables (in both versions: the bytes do not
        // depend on the version).
        w.u64(self.samples_per_step);
        for p in M::BLOCKS.ports {
            w.f64s(self.model.block(p.var.vr));
        }
        for v in M::BLOCKS.fmi3_variables {
            w.f64(self.model.get_real(v.vr));
        }
        state::seal(M::GUID, w)
    }

    /// Restores a state saved by `save_state` of any instance of this FMU; all or nothing.
    pub fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let restored = self.read_state(bytes)?;
        self.model = restored.model;
        self.samples_per_step = restored.samples_per_step;
        self.dirty = restored.dirty;
        self.phase = restored.phase;
        self.time = restored.time;
        self.start_time = restored.start_time;
        Ok(())
    }

    /// Whether `load_state(bytes)` would succeed, the instance untouched (fmi*DeserializeFMUState
    /// refuses what fmi*SetFMUState would).
    pub fn check_state(&self, bytes: &[u8]) -> Result<(), String> {
        self.read_state(bytes).map(|_| ())
    }

    /// Reads and checks a state for this instance, as every setter would check its contents.
    fn read_state(&self, bytes: &[u8]) -> Result<RestoredState<M>, String> {
        let mut r = state::open(M::GUID, bytes)?;
        let dirty = r.bool()?;
        let code = r.i32()?;
        let phase = u8::try_from(code)
            .ok()
            .and_then(Phase::from_code)
            .ok_or_else(|| format!("FMU state corrupt: phase code {code}"))?;
        let me_phase = matches!(phase, Phase::EventMode | Phase::ContinuousTimeMode);
        let cs_phase = matches!(phase, Phase::StepComplete | Phase::StepFailed);
        if (me_phase && self.interface == Interface::CoSimulation)
            || (cs_phase && self.interface == Interface::ModelExchange)
        {
            return Err(format!(
                "the FMU state was saved in {} by an instance of the other interface (Model Exchange and Co-Simulation states do not mix)",
                phase.name(self.version)
            ));
        }
        let (time, start_time) = (r.f64()?, r.f64()?);
        if !(time.is_finite() && start_time.is_finite()) {
            return Err(format!(
                "FMU state corrupt: time {} s, start time {} s (both must be finite)",
                crate::num(time),
                crate::num(start_time)
            ));
        }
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
        let n = r.u64()?;
        let max = M::BLOCKS.samples_per_step.map_or(1, |p| p.max);
        if n == 0 || n > max {
            return Err(format!("FMU state corrupt: samples_per_step {n}"));
        }
        // The rules of fmi3SetUInt64: only an FMI 3.0 Co-Simulation instance has block ports.
        if n != 1 && self.blocks.samples_per_step.is_none() {
            return Err(format!(
                "the FMU state was saved with samples_per_step = {n} (block ports of {n} elements) by an FMI 3.0 Co-Simulation instance; this {} instance has no block ports, so it takes only states with samples_per_step = 1",
                match self.version {
                    FmiVersion::Fmi2 => "FMI 2.0",
                    FmiVersion::Fmi3 => "FMI 3.0",
                }
            ));
        }
        if n != 1 && self.interface == Interface::ModelExchange {
            return Err(format!(
                "the FMU state was saved with samples_per_step = {n} by a Co-Simulation instance; Model Exchange has no steps to divide (samples_per_step = 1)"
            ));
        }
        model.resize_blocks(n as usize);
        for p in M::BLOCKS.ports {
            let b = r.f64s()?;
            if b.len() != n as usize {
                return Err(format!(
                    "FMU state corrupt: {} has {} elements",
                    p.var.name,
                    b.len()
                ));
            }
            model.block_mut(p.var.vr).copy_from_slice(&b);
        }
        for v in M::BLOCKS.fmi3_variables {
            model.set_real(v.vr, r.f64()?);
        }
        if !r.is_at_end() {
            return Err("FMU state corrupt: trailing bytes".into());
        }
        Self::check_restored(&model, phase)?;
        Ok(RestoredState {
            model,
            samples_per_step: n,
            dirty,
            phase,
            time,
            start_time,
        })
    }

    /// What the setters and initialization would refuse, refused in a restored state too: a
    /// parameter or an input that is not finite, an input block with a non-finite element, and
    /// in a phase that only a successful initialization leads to (Step Mode, Event and
    /// Continuous-Time Mode), a parameter outside its `min`/`max`. Elsewhere (before
    /// initialization, Error, Terminated) a value outside its domain may be what the master set
    /// and initialization refused or will refuse, as in the instance the state was saved from.
    fn check_restored(model: &M, phase: Phase) -> Result<(), String> {
        let settable = |c: Causality| matches!(c, Causality::Parameter | Causality::Input);
        let initialized = matches!(
            phase,
            Phase::StepComplete | Phase::StepFailed | Phase::EventMode | Phase::ContinuousTimeMode
        );
        for v in M::VARIABLES
            .iter()
            .chain(M::BLOCKS.fmi3_variables)
            .filter(|v| settable(v.causality))
        {
            let x = match v.ty {
                VarType::Real => model.get_real(v.vr),
                VarType::Integer => model.get_integer(v.vr) as f64,
                _ => continue,
            };
            let (lo, hi) = match initialized && v.causality == Causality::Parameter {
                true => (
                    v.min.unwrap_or(f64::NEG_INFINITY),
                    v.max.unwrap_or(f64::INFINITY),
                ),
                false => (f64::NEG_INFINITY, f64::INFINITY),
            };
            if !(x.is_finite() && x >= lo && x <= hi) {
                return Err(format!(
                    "FMU state corrupt: {} = {} (must be finite{})",
                    v.name,
                    crate::num(x),
                    match lo > f64::NEG_INFINITY || hi < f64::INFINITY {
                        true => format!(
                            " and in [{}, {}] once initialized",
                            crate::num(lo),
                            crate::num(hi)
                        ),
                        false => String::new(),
                    }
                ));
            }
        }
        for p in M::BLOCKS.ports.iter().filter(|p| settable(p.var.causality)) {
            if let Some(j) = model.block(p.var.vr).iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "FMU state corrupt: {}[{j}] = {} (must be finite)",
                    p.var.name,
                    model.block(p.var.vr)[j]
                ));
            }
        }
        Ok(())
    }
}
