//! Getting and setting values: value references resolved and checked against the rules of
//! the phase, counts (N per block port), scalars replaced by their blocks, the structural
//! parameter `samples_per_step` and Configuration Mode.

use super::*;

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
        let size = |vr: u32| if self.port_of(vr).is_some() { n } else { 1 };
        // One pass without an early exit (it vectorizes: a block is a thousand values); the
        // first bad value is looked for only if there is one.
        if values.iter().fold(false, |bad, x| bad | !x.is_finite()) {
            let mut pos = 0;
            for &vr in vrs {
                let block = &values[pos..pos + size(vr)];
                if let Some(j) = block.iter().position(|x| !x.is_finite()) {
                    let name = self.variable_of(vr).map_or("?", |v| v.name);
                    let at = if self.port_of(vr).is_some() {
                        format!("[{j}]")
                    } else {
                        String::new()
                    };
                    return self.error(&format!(
                        "{}: {name}{at}: must be finite, got {}",
                        self.fname(op),
                        block[j]
                    ));
                }
                pos += block.len();
            }
        }
        // Tunable parameters in the same call go through `set_real` (and `tune`) first.
        if vrs.iter().any(|&vr| self.port_of(vr).is_none()) {
            let (mut svrs, mut svals, mut pos) = (Vec::new(), Vec::new(), 0);
            for &vr in vrs {
                if self.port_of(vr).is_none() {
                    svrs.push(vr);
                    svals.push(values[pos]);
                }
                pos += size(vr);
            }
            let s = self.set_real(&svrs, &svals);
            if s != Status::Ok {
                return s;
            }
        }
        let mut pos = 0;
        for &vr in vrs {
            if let Some(p) = self.port_of(vr).copied() {
                self.model.block_mut(vr)[..n].copy_from_slice(&values[pos..pos + n]);
                if let (Some(s), 1) = (p.scalar, n) {
                    self.model.set_real(s, values[pos]);
                }
            }
            pos += if self.port_of(vr).is_some() { n } else { 1 };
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
}
