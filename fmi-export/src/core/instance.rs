//! One FMU instance, in safe Rust and for either FMI version: the calling sequence (checked
//! against [`machine::allowed`](super::machine::allowed)), the variable rules (value
//! references, types, causality and variability), start values, `calculate`/`tune`/`do_step`
//! of the model, and FMU state as bytes. The adapters only convert C arguments to slices and
//! results to status codes; every message names the adapter's function.

use super::logger::Logger;
use super::machine::{self, FmiVersion, Interface, Op, Phase};
use super::state::{self, StateWriter};
use crate::{Blocks, Causality, CoSimModel, Context, Start, VarType, Variability, Variable};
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

/// `index` entry of the structural parameter `samples_per_step` (FMI 3.0 only).
const SPS_INDEX: u16 = u16::MAX - 1;
/// `index` entries of the block ports (FMI 3.0 only): `PORT_BASE + k` is port k.
const PORT_BASE: u16 = 0xF000;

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
    /// vr → index into `M::VARIABLES` ([`TIME_INDEX`]: the independent variable).
    index: Vec<Option<u16>>,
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

/// A state read by `read_state`, not yet applied.
struct RestoredState<M> {
    model: M,
    samples_per_step: u64,
    dirty: bool,
    phase: Phase,
    time: f64,
    start_time: f64,
}

/// What a get or set of Float64 value references involves.
struct Request {
    time: bool,
    tuning: bool,
    /// A block port among them.
    ports: bool,
    /// The number of values (N per block port).
    values: usize,
    /// Warning if computing the calculated values warned.
    status: Status,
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
            M::VARIABLES.len() + blocks.fmi3_variables.len() < PORT_BASE as usize
                && blocks.ports.len() < 256,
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
        let mut index = vec![None; max_vr as usize + 1];
        for (i, v) in M::VARIABLES.iter().chain(blocks.fmi3_variables).enumerate() {
            index[v.vr as usize] = Some(i as u16);
        }
        for (k, p) in blocks.ports.iter().enumerate() {
            index[p.var.vr as usize] = Some(PORT_BASE + k as u16);
        }
        if let Some(p) = blocks.samples_per_step {
            index[p.vr as usize] = Some(SPS_INDEX);
        }
        if let Some(t) = time_variable {
            index[t.vr as usize] = Some(TIME_INDEX);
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
            index,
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

    /// The start of `samples_per_step` (1 without block ports).
    fn default_samples_per_step() -> u64 {
        M::BLOCKS.samples_per_step.map_or(1, |p| p.start.max(1))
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
        self.resize_blocks(Self::default_samples_per_step());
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
    fn variable_of(&self, vr: u32) -> Option<&Variable> {
        match self.index.get(vr as usize).copied().flatten() {
            Some(TIME_INDEX) => self.time_variable.as_ref(),
            Some(SPS_INDEX) => None,
            Some(i) if i >= PORT_BASE => self
                .blocks
                .ports
                .get((i - PORT_BASE) as usize)
                .map(|p| &p.var),
            Some(i) => M::VARIABLES.get(i as usize).or_else(|| {
                self.blocks
                    .fmi3_variables
                    .get(i as usize - M::VARIABLES.len())
            }),
            None => None,
        }
    }

    /// The block port of `vr`, if it is one.
    #[inline]
    fn port_of(&self, vr: u32) -> Option<&crate::BlockPort> {
        match self.index.get(vr as usize).copied().flatten() {
            Some(i) if (PORT_BASE..SPS_INDEX).contains(&i) => {
                self.blocks.ports.get((i - PORT_BASE) as usize)
            }
            _ => None,
        }
    }

    fn is_samples_per_step(&self, vr: u32) -> bool {
        self.index.get(vr as usize).copied().flatten() == Some(SPS_INDEX)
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

    /// Resolves and checks value references for a get; computes calculated values if needed.
    /// Says whether `time` is among them (its value is the layer's) and how many values they
    /// have.
    fn prepare_get(&mut self, vrs: &[u32], ty: VarType) -> Result<Request, Status> {
        let op = Op::Get(ty);
        self.require(op)?;
        let (mut needs_calculation, mut time, mut ports) = (false, false, false);
        let mut values = vrs.len();
        for &vr in vrs {
            if self.port_of(vr).is_some() {
                ports = true;
                values += self.samples_per_step as usize - 1;
            }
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
        Ok(Request {
            time,
            tuning: false,
            ports,
            values,
            status,
        })
    }

    /// nValues is not the number of values of the value references (N per block port).
    #[cold]
    #[inline(never)]
    fn count_error(&self, op: Op, vrs: &[u32], n_values: usize, needed: usize) -> Status {
        let n = self.samples_per_step;
        let arrays: Vec<String> = vrs
            .iter()
            .filter_map(|&vr| self.port_of(vr))
            .map(|p| p.var.name.to_string())
            .collect();
        let sps = self
            .blocks
            .samples_per_step
            .map_or("samples_per_step", |p| p.name);
        let why = if arrays.is_empty() {
            "all scalar variables".to_string()
        } else {
            format!(
                "{} of {n} element{} each ({sps} = {n}), the others scalars",
                capped_list(&arrays),
                if n == 1 { "" } else { "s" }
            )
        };
        self.error(&format!(
            "{}: nValues = {n_values}, but the {} value references ({why}) need {needed}",
            self.fname(op),
            vrs.len()
        ))
    }

    /// Checks that each variable may be set now (FMI 2.0 §4.2.4, FMI 3.0 §2.3 and §4.2.1).
    /// Returns whether a tunable parameter is set between steps (to be applied by `tune`).
    fn prepare_set(&mut self, vrs: &[u32], ty: VarType) -> Result<Request, Status> {
        let op = Op::Set(ty);
        self.require(op)?;
        let (mut tuning, mut ports) = (false, false);
        let mut values = vrs.len();
        for &vr in vrs {
            if self.port_of(vr).is_some() {
                ports = true;
                values += self.samples_per_step as usize - 1;
            }
            if self.samples_per_step > 1 {
                if let Some(k) = self.replaced_by.get(vr as usize).copied().flatten() {
                    return Err(self.replaced_error(op, vr, k));
                }
            }
            let v = self.lookup(op, vr, ty)?;
            let (name, causality, variability) = (v.name, v.causality, v.variability);
            let settable = match causality {
                Causality::Input => true,
                Causality::Parameter => match variability {
                    Variability::Tunable => self.phase != Phase::ContinuousTimeMode,
                    Variability::Fixed => !self.running(),
                    _ => false,
                },
                _ => false,
            };
            if !settable {
                let why = if self.phase == Phase::ContinuousTimeMode {
                    format!(
                        "in ContinuousTimeMode only inputs can be set (tunable parameters in EventMode, after {})",
                        self.fname(Op::EnterEventMode)
                    )
                } else if causality == Causality::Parameter {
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
            if !self.running() {
                self.dirty = true;
            } else if causality == Causality::Parameter {
                tuning = true;
            }
        }
        Ok(Request {
            time: false,
            tuning,
            ports,
            values,
            status: Status::Ok,
        })
    }

    /// A scalar input set while its block replaces it (samples_per_step > 1).
    #[cold]
    #[inline(never)]
    fn replaced_error(&self, op: Op, vr: u32, port: u8) -> Status {
        let name = self.variable_of(vr).map_or("?", |v| v.name);
        let block = M::BLOCKS.ports[port as usize].var.name;
        let sps = M::BLOCKS
            .samples_per_step
            .map_or("samples_per_step", |p| p.name);
        self.error(&format!(
            "{}: {name} cannot be set with {sps} = {}: {block} replaces it (set {block}, {} values, one per sub-interval)",
            self.fname(op),
            self.samples_per_step,
            self.samples_per_step
        ))
    }

    /// `out` holds the values in order, N for each block port.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        let req = match self.prepare_get(vrs, VarType::Real) {
            Ok(r) => r,
            Err(s) => return s,
        };
        if out.len() != req.values {
            return self.count_error(Op::Get(VarType::Real), vrs, out.len(), req.values);
        }
        let time = req.time;
        if !req.ports {
            for (o, &vr) in out.iter_mut().zip(vrs) {
                *o = if time && Some(vr) == self.time_variable.map(|t| t.vr) {
                    self.time
                } else {
                    self.model.get_real(vr)
                };
            }
            return req.status;
        }
        let n = self.samples_per_step as usize;
        let mut pos = 0;
        for &vr in vrs {
            if self.port_of(vr).is_some() {
                out[pos..pos + n].copy_from_slice(&self.model.block(vr)[..n]);
                pos += n;
            } else {
                out[pos] = if time && Some(vr) == self.time_variable.map(|t| t.vr) {
                    self.time
                } else {
                    self.model.get_real(vr)
                };
                pos += 1;
            }
        }
        req.status
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status {
        let status = match self.prepare_get(vrs, VarType::Integer) {
            Ok(r) => r.status,
            Err(s) => return s,
        };
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.model.get_integer(vr);
        }
        status
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Status {
        let status = match self.prepare_get(vrs, VarType::Boolean) {
            Ok(r) => r.status,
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
            Ok(r) => r.status,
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
        let req = match self.prepare_set(vrs, VarType::Real) {
            Ok(r) => r,
            Err(s) => return s,
        };
        if values.len() != req.values {
            return self.count_error(op, vrs, values.len(), req.values);
        }
        if req.ports {
            return self.set_real_with_blocks(vrs, values);
        }
        let tuning = req.tuning;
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
            self.sync_block(vr, x);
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

    /// With N = 1 a scalar input and its one-element block are one value.
    #[inline]
    fn sync_block(&mut self, vr: u32, x: f64) {
        if let Some(k) = self.replaced_by.get(vr as usize).copied().flatten() {
            let port = M::BLOCKS.ports[k as usize].var.vr;
            if let Some(b) = self.model.block_mut(port).first_mut() {
                *b = x;
            }
        }
    }

    /// A set of Float64 values that includes block ports (checked by `prepare_set`): all or
    /// nothing. Tunable parameters among them are applied by `tune` as in `set_real`.
    #[cold]
    fn set_real_with_blocks(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        let op = Op::Set(VarType::Real);
        let n = self.samples_per_step as usize;
        let sizes: Vec<usize> = vrs
            .iter()
            .map(|&vr| if self.port_of(vr).is_some() { n } else { 1 })
            .collect();
        let mut pos = 0;
        for (&vr, &size) in vrs.iter().zip(&sizes) {
            if let Some(j) = values[pos..pos + size].iter().position(|x| !x.is_finite()) {
                let name = self.variable_of(vr).map_or("?", |v| v.name);
                let at = if self.port_of(vr).is_some() {
                    format!("[{j}]")
                } else {
                    String::new()
                };
                return self.error(&format!(
                    "{}: {name}{at}: must be finite, got {}",
                    self.fname(op),
                    values[pos + j]
                ));
            }
            pos += size;
        }
        let scalars: Vec<(u32, f64)> = {
            let mut pos = 0;
            let mut v = Vec::new();
            for (&vr, &size) in vrs.iter().zip(&sizes) {
                if self.port_of(vr).is_none() {
                    v.push((vr, values[pos]));
                }
                pos += size;
            }
            v
        };
        // Tunable parameters in the same call go through `set_real` (and `tune`) first.
        if !scalars.is_empty() {
            let (svrs, svals): (Vec<u32>, Vec<f64>) = scalars.into_iter().unzip();
            let s = self.set_real(&svrs, &svals);
            if s != Status::Ok {
                return s;
            }
        }
        let mut pos = 0;
        for (&vr, &size) in vrs.iter().zip(&sizes) {
            if let Some(p) = self.port_of(vr).copied() {
                self.model.block_mut(vr)[..n].copy_from_slice(&values[pos..pos + n]);
                if let (Some(s), 1) = (p.scalar, n) {
                    self.model.set_real(s, values[pos]);
                }
            }
            pos += size;
        }
        Status::Ok
    }

    /// `fmi3GetUInt64`: the structural parameter `samples_per_step`.
    pub fn get_uint64(&mut self, vrs: &[u32], out: &mut [u64]) -> Status {
        let op = Op::GetUInt64;
        if let Err(s) = self.require(op) {
            return s;
        }
        if let Some(&vr) = vrs.iter().find(|&&vr| !self.is_samples_per_step(vr)) {
            return self.uint64_error(op, vr);
        }
        out.iter_mut().for_each(|o| *o = self.samples_per_step);
        Status::Ok
    }

    /// `fmi3SetUInt64`: `samples_per_step`, in Instantiated or Configuration Mode; the block
    /// ports are resized at once (never during steps).
    pub fn set_uint64(&mut self, vrs: &[u32], values: &[u64]) -> Status {
        let op = Op::SetUInt64;
        if !machine::allowed(self.version, self.interface, op).contains(self.phase) {
            if let (Some(p), true) = (
                self.blocks.samples_per_step,
                vrs.iter().any(|&vr| self.is_samples_per_step(vr)),
            ) {
                // The one UInt64 variable: say which it is and when it can be set.
                return self.error(&format!(
                    "{}: not allowed in state {}: {} is a structural parameter, which can be set only in {} or in {} (fmi3EnterConfigurationMode)",
                    self.fname(op),
                    self.phase.name(self.version),
                    p.name,
                    Phase::Instantiated.name(self.version),
                    Phase::ConfigurationMode.name(self.version)
                ));
            }
            return self.state_error(op);
        }
        if let Some(&vr) = vrs.iter().find(|&&vr| !self.is_samples_per_step(vr)) {
            return self.uint64_error(op, vr);
        }
        let Some(p) = self.blocks.samples_per_step else {
            return self.uint64_error(op, vrs.first().copied().unwrap_or(0));
        };
        if let Some(n) = values
            .iter()
            .find(|&&n| n != 1 && self.interface == Interface::ModelExchange)
        {
            return self.error(&format!(
                "{}: {}: Model Exchange has no steps to divide, so the block ports keep one element (samples_per_step = 1), got {n}",
                self.fname(op),
                p.name
            ));
        }
        for &n in values {
            if n < p.min.max(1) || n > p.max {
                return self.error(&format!(
                    "{}: {}: must be in [{}, {}], got {n}",
                    self.fname(op),
                    p.name,
                    p.min.max(1),
                    p.max
                ));
            }
        }
        if let Some(&n) = values.last() {
            if n != self.samples_per_step {
                self.resize_blocks(n);
            }
            self.dirty = true;
        }
        Status::Ok
    }

    #[cold]
    #[inline(never)]
    fn uint64_error(&self, op: Op, vr: u32) -> Status {
        let f = self.fname(op);
        match self.variable_of(vr) {
            Some(v) => self.error(&format!(
                "{f}: value reference {vr} is {} of type {}, not UInt64",
                v.name,
                machine::type_name(self.version, v.ty)
            )),
            None => self.error(&format!("{f}: unknown value reference {vr}")),
        }
    }

    /// `fmi3EnterConfigurationMode` (from Instantiated; only with a structural parameter).
    pub fn enter_configuration_mode(&mut self) -> Status {
        let op = Op::EnterConfigurationMode;
        if let Err(s) = self.require(op) {
            return s;
        }
        if self.blocks.samples_per_step.is_none() {
            return self.unsupported(self.fname(op), "this FMU has no structural parameters");
        }
        self.phase = Phase::ConfigurationMode;
        Status::Ok
    }

    /// `fmi3ExitConfigurationMode`: back to Instantiated with the block size in force.
    pub fn exit_configuration_mode(&mut self) -> Status {
        if let Err(s) = self.require(Op::ExitConfigurationMode) {
            return s;
        }
        self.phase = Phase::Instantiated;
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
                "FMU state corrupt: time {time} s, start time {start_time} s (both must be finite)"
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

    /// Shared access for tests and tools that drive a model without the C ABI.
    pub fn model(&self) -> &M {
        &self.model
    }
}
