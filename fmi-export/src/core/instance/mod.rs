//! One FMU instance, in safe Rust and for either FMI version: the calling sequence (checked
//! against [`machine::allowed`](super::machine::allowed)), the variable rules (value
//! references, types, causality and variability), start values, `calculate`/`tune`/`do_step`
//! of the model, and FMU state as bytes. The adapters only convert C arguments to slices and
//! results to status codes; every message names the adapter's function.

use super::logger::Logger;
use super::machine::{self, FmiVersion, Interface, Op, Phase};
use super::state::{self, StateWriter};
use crate::blocks::ModelBlocks;
use crate::{Blocks, Causality, CoSimModel, Context, Start, VarType, Variability, Variable};
use std::collections::HashSet;
use std::ffi::CString;

mod lifecycle;
mod snapshot;
mod values;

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

/// At most this many items of a list in one message (a call may name millions).
const LISTED: usize = 10;

/// `items` joined by ", ", the first [`LISTED`] of them and "… and N more" after.
fn capped_list(items: &[String]) -> String {
    if items.len() <= LISTED {
        return items.join(", ");
    }
    format!(
        "{}, … and {} more",
        items[..LISTED].join(", "),
        items.len() - LISTED
    )
}

/// What a value reference of this instance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    /// None of this instance's.
    Unknown,
    /// `M::VARIABLES[i]`, then (FMI 3.0) the FMI-3-only variables after them.
    Variable(u16),
    /// The independent variable (FMI 3.0).
    Time,
    /// The structural parameter `samples_per_step` (FMI 3.0 Co-Simulation).
    SamplesPerStep,
    /// Block port k of `M::BLOCKS.ports` (FMI 3.0).
    Port(u8),
}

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
    version: FmiVersion,
    interface: Interface,
    pub(crate) phase: Phase,
    time: f64,
    start_time: f64,
    /// `stopTime` if the experiment declared one: no step may end after it.
    stop_time: Option<f64>,
    /// Parameters changed since the last `calculate`.
    dirty: bool,
    /// vr → what it is.
    slots: Vec<Slot>,
    time_variable: Option<Variable>,
    /// Keeps the strings returned by a get of strings alive until the next call.
    pub(crate) string_buffer: Vec<CString>,
    /// What this version exposes of `M::BLOCKS` (nothing in FMI 2.0).
    blocks: Blocks,
    /// `samples_per_step`: the size of every block port (1 where there are none).
    samples_per_step: u64,
    /// vr → the block port that replaces this scalar input.
    replaced_by: Vec<Option<u8>>,
    /// The addresses of the FMU-state handles this instance made and has not freed: the C
    /// glue checks a handle against them before it reads through it, and frees the rest with
    /// the instance.
    pub(crate) live_states: HashSet<usize>,
}

impl<M: CoSimModel> Instance<M> {
    pub fn new(version: FmiVersion, interface: Interface, logger: Logger) -> Self {
        assert!(
            interface == Interface::CoSimulation || M::MODEL_EXCHANGE,
            "a Model Exchange instance of a Co-Simulation-only model"
        );
        let blocks = if version == FmiVersion::Fmi3 {
            M::BLOCKS
        } else {
            Blocks::NONE
        };
        assert!(
            M::VARIABLES.len() + blocks.fmi3_variables.len() <= u16::MAX as usize
                && blocks.ports.len() <= u8::MAX as usize,
            "too many variables"
        );
        let time_variable =
            (version == FmiVersion::Fmi3).then(|| independent_variable(M::VARIABLES));
        let max_vr = M::VARIABLES
            .iter()
            .chain(blocks.fmi3_variables)
            .chain(M::BLOCKS.ports.iter().map(|p| &p.var))
            .map(|v| v.vr)
            .chain(time_variable.map(|t| t.vr))
            .chain(blocks.samples_per_step.map(|p| p.vr))
            .max()
            .unwrap_or(0);
        let mut slots = vec![Slot::Unknown; max_vr as usize + 1];
        for (i, v) in M::VARIABLES.iter().chain(blocks.fmi3_variables).enumerate() {
            slots[v.vr as usize] = Slot::Variable(i as u16);
        }
        for (k, p) in blocks.ports.iter().enumerate() {
            slots[p.var.vr as usize] = Slot::Port(k as u8);
        }
        if let Some(p) = blocks.samples_per_step {
            slots[p.vr as usize] = Slot::SamplesPerStep;
        }
        if let Some(t) = time_variable {
            slots[t.vr as usize] = Slot::Time;
        }
        // Both versions keep a scalar and its one-element block equal, so that the model's
        // state does not depend on the version.
        let mut replaced_by = vec![None; max_vr as usize + 1];
        for (k, p) in M::BLOCKS.ports.iter().enumerate() {
            if let Some(s) = p.scalar {
                replaced_by[s as usize] = Some(k as u8);
            }
        }
        let mut inst = Instance {
            model: M::new(),
            logger,
            version,
            interface,
            phase: Phase::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            dirty: true,
            slots,
            time_variable,
            string_buffer: Vec::new(),
            blocks,
            samples_per_step: 1,
            replaced_by,
            live_states: HashSet::new(),
        };
        inst.apply_start_values();
        inst
    }

    /// The start of `samples_per_step`: 1 without block ports (so always in FMI 2.0) and in
    /// Model Exchange, where block ports keep one element.
    fn default_samples_per_step(&self) -> u64 {
        match self.interface {
            Interface::ModelExchange => 1,
            Interface::CoSimulation => self.blocks.samples_per_step.map_or(1, |p| p.start.max(1)),
        }
    }

    /// Gives every block port `n` elements, input blocks filled with their scalars' values
    /// (or their start values).
    fn resize_blocks(&mut self, n: u64) {
        self.samples_per_step = n;
        self.model.resize_blocks(n as usize);
        for p in M::BLOCKS.ports {
            if p.var.causality != Causality::Input {
                continue;
            }
            let x = match (p.scalar, p.var.start) {
                (Some(s), _) => self.model.get_real(s),
                (None, Some(Start::Real(x))) => x,
                _ => 0.0,
            };
            self.model.block_mut(p.var.vr).fill(x);
        }
    }

    fn apply_start_values(&mut self) {
        for v in M::BLOCKS.fmi3_variables {
            if let Some(Start::Real(x)) = v.start {
                self.model.set_real(v.vr, x);
            }
        }
        for v in M::VARIABLES {
            match v.start {
                Some(Start::Real(x)) => self.model.set_real(v.vr, x),
                Some(Start::Integer(x)) => self.model.set_integer(v.vr, x),
                Some(Start::Boolean(x)) => self.model.set_boolean(v.vr, x),
                Some(Start::String(x)) => self.model.set_string(v.vr, x),
                None => {}
            }
        }
        self.resize_blocks(self.default_samples_per_step());
    }

    pub fn version(&self) -> FmiVersion {
        self.version
    }
    pub fn interface(&self) -> Interface {
        self.interface
    }
    /// After initialization and before termination: between steps (Co-Simulation) or in
    /// Event or Continuous-Time Mode (Model Exchange).
    fn running(&self) -> bool {
        matches!(
            self.phase,
            Phase::StepComplete | Phase::EventMode | Phase::ContinuousTimeMode
        )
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
        M::VARIABLES
            .iter()
            .chain(self.blocks.fmi3_variables)
            .chain(self.blocks.ports.iter().map(|p| &p.var))
            .copied()
            .chain(self.time_variable)
    }

    /// `samples_per_step`, the size of every block port.
    pub fn samples_per_step(&self) -> u64 {
        self.samples_per_step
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

    /// A function of `interface` the FMU does not implement: [`Instance::unsupported`] in an
    /// instance of that interface, the other interface's function in one of the other.
    pub fn unsupported_in(&self, interface: Interface, function: &str, why: &str) -> Status {
        if interface == self.interface {
            self.unsupported(function, why)
        } else {
            self.other_interface_error(function)
        }
    }

    /// "<function>: a Model Exchange function, and this instance was instantiated for
    /// Co-Simulation" (or the other way round).
    #[cold]
    fn other_interface_error(&self, function: &str) -> Status {
        let (kind, this) = match self.interface {
            Interface::CoSimulation => ("a Model Exchange", "Co-Simulation"),
            Interface::ModelExchange => ("a Co-Simulation", "Model Exchange"),
        };
        self.error(&format!(
            "{function}: {kind} function, and this instance was instantiated for {this}"
        ))
    }

    /// The legal-state check of the table; logs and answers Error otherwise. Inlined with its
    /// constant table lookup into every function (it runs on each get/set/step); the error
    /// path is out of line.
    #[inline]
    pub(crate) fn require(&self, op: Op) -> Result<(), Status> {
        if machine::allowed(self.version, self.interface, op).contains(self.phase) {
            Ok(())
        } else {
            Err(self.state_error(op))
        }
    }

    #[cold]
    #[inline(never)]
    fn state_error(&self, op: Op) -> Status {
        self.state_error_named(op, self.fname(op))
    }

    /// As [`Instance::state_error`], for an operation that is more than one function
    /// (`Op::GetNumberOf`): the message names `function`, the one called.
    #[cold]
    #[inline(never)]
    pub(crate) fn state_error_named(&self, op: Op, function: &str) -> Status {
        use machine::{allowed, Phases};
        let other = match self.interface {
            Interface::CoSimulation => Interface::ModelExchange,
            Interface::ModelExchange => Interface::CoSimulation,
        };
        if allowed(self.version, self.interface, op) == Phases::NONE
            && allowed(self.version, other, op) != Phases::NONE
        {
            return self.other_interface_error(function);
        }
        self.error(&format!(
            "{function}: not allowed in state {}",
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
    fn slot(&self, vr: u32) -> Slot {
        self.slots
            .get(vr as usize)
            .copied()
            .unwrap_or(Slot::Unknown)
    }

    #[inline]
    fn variable_of(&self, vr: u32) -> Option<&Variable> {
        match self.slot(vr) {
            Slot::Time => self.time_variable.as_ref(),
            Slot::Port(k) => self.blocks.ports.get(k as usize).map(|p| &p.var),
            Slot::Variable(i) => M::VARIABLES.get(i as usize).or_else(|| {
                self.blocks
                    .fmi3_variables
                    .get(i as usize - M::VARIABLES.len())
            }),
            Slot::SamplesPerStep | Slot::Unknown => None,
        }
    }

    /// The block port of `vr`, if it is one.
    #[inline]
    fn port_of(&self, vr: u32) -> Option<&crate::BlockPort> {
        match self.slot(vr) {
            Slot::Port(k) => self.blocks.ports.get(k as usize),
            _ => None,
        }
    }

    fn is_samples_per_step(&self, vr: u32) -> bool {
        self.slot(vr) == Slot::SamplesPerStep
    }

    #[cold]
    #[inline(never)]
    fn lookup_error(&self, op: Op, vr: u32, ty: VarType) -> Status {
        let f = self.fname(op);
        if self.is_samples_per_step(vr) {
            let name = self.blocks.samples_per_step.map_or("?", |p| p.name);
            return self.error(&format!(
                "{f}: value reference {vr} is {name} of type UInt64, not {}",
                machine::type_name(self.version, ty)
            ));
        }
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
    pub(crate) fn ensure_calculated(&mut self, op: Op) -> Result<bool, Status> {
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

    /// Shared access for tests and tools that drive a model without the C ABI.
    pub fn model(&self) -> &M {
        &self.model
    }
}
