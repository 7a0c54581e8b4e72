//! The InductionMotor as an FMI co-simulation model: its variables mapped onto
//! [`crate::physics`].

use crate::physics::{
    self, clarke, clarke_matrix, from_state_vector, linearized_jacobian, nonlinear_jacobian,
    state_vector, validate_slip, validate_start, zero_sequence, Jacobian, LinearizedMotor,
    MotorParams, NonlinearMotor, StepOutput, INPUTS, STATES,
};
use fmi_export::{BlockPorts, CoSimModel, Context, StateReader, StateWriter};

use crate::md::{self, motormodel, vr};

/// Bound on the work of one fmi2DoStep of the nonlinear model, so that an absurd step size
/// fails instead of hanging.
const MAX_SUBSTEPS_PER_STEP: f64 = 1e8;

enum Sim {
    Nonlinear(NonlinearMotor),
    Linearized(LinearizedMotor),
}

pub struct InductionMotor {
    model: i32,
    params: MotorParams,
    f_supply: f64,
    slip: f64,
    w_m_start: f64,
    /// Phase peak voltage and frequency of the supply whose steady state the run starts in
    /// (0 V: from rest).
    start_voltage: f64,
    start_frequency: f64,
    /// The start supply's phase at t_start: v_a = start_voltage·cos(2π·f·τ + start_phase).
    start_phase: f64,
    v_abc: [f64; 3],
    load_torque: f64,
    /// d/dt of [v_a, v_b, v_c, load_torque] over the next step (fmi2SetRealInputDerivatives),
    /// back to zero (inputs held) after it.
    input_rates: [f64; INPUTS],
    i_abc: [f64; 3],
    i_abc_avg: [f64; 3],
    i_s: [f64; 2],
    i_r: [f64; 2],
    /// The nonlinear model's zero-sequence states [i_s0, i_r0] (Model Exchange): no circuit
    /// carries them, so they keep what the importer set (0 from the start). The linearized
    /// model's are those of its per-phase currents ([`InductionMotor::zero_sequence_currents`]).
    zero_seq: [f64; 2],
    w_m: f64,
    torque: f64,
    sim: Option<Sim>,
    /// FMI 3.0 block ports (N = samples_per_step elements): the phase voltages held over each
    /// sub-interval of a step ([`V_BLOCKS`]), the phase currents averaged over each
    /// ([`I_BLOCKS`]), and the speed, torque and slip at the end of each ([`MECH_BLOCKS`]).
    blocks: BlockPorts,
}

const V_BLOCKS: [u32; 3] = [vr::V_A_BLOCK, vr::V_B_BLOCK, vr::V_C_BLOCK];
const I_BLOCKS: [u32; 3] = [vr::I_A_BLOCK, vr::I_B_BLOCK, vr::I_C_BLOCK];
const MECH_BLOCKS: [u32; 3] = [vr::W_M_BLOCK, vr::TORQUE_BLOCK, vr::SLIP_BLOCK];
/// The inputs in the order of [`Jacobian::inputs`]' columns.
const INPUT_VRS: [u32; INPUTS] = [vr::V_A, vr::V_B, vr::V_C, vr::LOAD_TORQUE];

impl InductionMotor {
    /// The parameter checks of `calculate`: what the simulators' constructors require.
    fn validate(&self) -> Result<(), String> {
        self.params.validate()?;
        if self.f_supply.is_nan() || self.f_supply <= 0.0 {
            return Err(format!("f_supply: must be > 0, got {}", self.f_supply));
        }
        validate_start(self.start_voltage, self.start_frequency)?;
        match self.model {
            motormodel::NONLINEAR => Ok(()),
            motormodel::LINEARIZED => validate_slip(self.slip),
            m => Err(format!(
                "model: must be 1 (nonlinear) or 2 (linearized), got {m}"
            )),
        }
    }

    fn slip_actual(&self) -> f64 {
        physics::slip(self.params.poles, self.w_m, self.f_supply)
    }

    /// Outputs from the simulator's state after a step (or at initialization).
    fn update_outputs(&mut self, out: Option<StepOutput>) {
        if let Some(sim) = &self.sim {
            let o = sim_outputs(sim, &self.params, self.slip, self.f_supply);
            (self.i_abc, self.i_s, self.i_r, self.w_m, self.torque) =
                (o.i_abc, o.i_s, o.i_r, o.w_m, o.torque);
        }
        self.i_abc_avg = out.map(|o| o.i_abc_avg).unwrap_or(self.i_abc);
    }

    /// [i_s0, i_r0]: the linearized model's zero sequence of its per-phase currents, the
    /// nonlinear model's held states.
    fn zero_sequence_currents(&self) -> [f64; 2] {
        match &self.sim {
            Some(Sim::Linearized(m)) => [
                zero_sequence(m.stator_currents()),
                zero_sequence(m.rotor_currents()),
            ],
            _ => self.zero_seq,
        }
    }

    /// The time derivative of the state vector at the present state and inputs (zero before
    /// the simulator exists).
    fn state_derivatives(&self) -> [f64; STATES] {
        match &self.sim {
            Some(Sim::Nonlinear(m)) => {
                let d = m.derivative(self.v_abc, self.load_torque);
                [d[0], d[1], d[2], d[3], d[4], 0.0, 0.0]
            }
            Some(Sim::Linearized(m)) => state_vector(m.derivative(self.v_abc), 0.0),
            None => [0.0; STATES],
        }
    }

    /// ∂ẋ/∂x and ∂ẋ/∂u at the present state (zero before the simulator exists).
    fn jacobian(&self) -> Jacobian {
        match &self.sim {
            Some(Sim::Nonlinear(m)) => nonlinear_jacobian(m),
            Some(Sim::Linearized(m)) => linearized_jacobian(m),
            None => Jacobian {
                states: [[0.0; STATES]; STATES],
                inputs: [[0.0; INPUTS]; STATES],
            },
        }
    }

    /// ∂y/∂x of the Real output `r` in the state vector (`None` for any other variable).
    /// No output depends on the inputs directly: the currents, speed and torque are states
    /// or functions of them, and the step averages were formed over the last step.
    fn output_gradient(&self, r: u32) -> Option<[f64; STATES]> {
        let nonlinear = matches!(self.sim, Some(Sim::Nonlinear(_)));
        let unit = |k: usize| std::array::from_fn(|i| f64::from(u8::from(i == k)));
        let mut g = [0.0; STATES];
        match r {
            vr::I_A | vr::I_B | vr::I_C | vr::I_A_AVG | vr::I_B_AVG | vr::I_C_AVG => {
                // the inverse of the orthogonal Clarke transform is its transpose; the
                // nonlinear model's currents have no zero sequence
                let phase = [
                    vr::I_A,
                    vr::I_B,
                    vr::I_C,
                    vr::I_A_AVG,
                    vr::I_B_AVG,
                    vr::I_C_AVG,
                ]
                .iter()
                .position(|&p| p == r)
                .expect("matched")
                    % 3;
                let k = clarke_matrix();
                g[0] = k[0][phase];
                g[1] = k[1][phase];
                if !nonlinear {
                    g[5] = k[2][phase];
                }
            }
            vr::I_SD => g = unit(0),
            vr::I_SQ => g = unit(1),
            vr::I_RD => g = unit(2),
            vr::I_RQ => g = unit(3),
            // the linearized model's speed is fixed by its slip
            vr::W_M if nonlinear => g = unit(4),
            vr::TORQUE => {
                let k = 0.75 * self.params.poles as f64 * self.params.elec.lm;
                let (i_s, i_r) = (self.i_s, self.i_r);
                g[..4].copy_from_slice(&[-k * i_r[1], k * i_r[0], k * i_s[1], -k * i_s[0]]);
            }
            vr::SLIP_ACTUAL if nonlinear => {
                g[4] = physics::slip(self.params.poles, 1.0, self.f_supply) - 1.0;
            }
            vr::W_M | vr::SLIP_ACTUAL => {}
            _ => return None,
        }
        Some(g)
    }

    /// The speed `w_m`, the torque and their slip into element j of the mechanical blocks
    /// (every element with `j` = None).
    fn put_mechanics(&mut self, j: Option<usize>, w_m: f64, torque: f64) {
        let slip = physics::slip(self.params.poles, w_m, self.f_supply);
        for (b, x) in self
            .blocks
            .disjoint_mut(MECH_BLOCKS)
            .into_iter()
            .zip([w_m, torque, slip])
        {
            match j {
                Some(j) => b[j] = x,
                None => b.fill(x),
            }
        }
    }
}

/// The instantaneous outputs of a simulator's state.
struct SimOutputs {
    i_abc: [f64; 3],
    i_s: [f64; 2],
    i_r: [f64; 2],
    w_m: f64,
    torque: f64,
}

fn sim_outputs(sim: &Sim, params: &MotorParams, slip: f64, f_supply: f64) -> SimOutputs {
    match sim {
        Sim::Nonlinear(m) => sim_outputs_nonlinear(m),
        Sim::Linearized(m) => linearized_outputs(
            m.stator_currents(),
            m.rotor_currents(),
            params,
            slip,
            f_supply,
        ),
    }
}

fn sim_outputs_nonlinear(m: &NonlinearMotor) -> SimOutputs {
    let s = m.state();
    SimOutputs {
        i_abc: m.i_abc(),
        i_s: [s[0], s[1]],
        i_r: [s[2], s[3]],
        w_m: s[4],
        torque: m.torque(),
    }
}

/// The outputs of a linearized motor with stator and rotor currents `i_abc`, `i_r_abc`.
#[inline(always)]
fn linearized_outputs(
    i_abc: [f64; 3],
    i_r_abc: [f64; 3],
    params: &MotorParams,
    slip: f64,
    f_supply: f64,
) -> SimOutputs {
    let (i_s, i_r) = (clarke(i_abc), clarke(i_r_abc));
    SimOutputs {
        i_abc,
        i_s,
        i_r,
        // Constant speed at the parameter slip; torque from the dq currents as eq. (1).
        w_m: physics::speed_at_slip(params.poles, slip, f_supply),
        torque: physics::electromagnetic_torque(params.poles, params.elec.lm, i_s, i_r),
    }
}

impl CoSimModel for InductionMotor {
    fmi_export::model_description!(md);

    fn new() -> Self {
        InductionMotor {
            model: motormodel::NONLINEAR,
            params: MotorParams::default(),
            f_supply: 50.0,
            slip: 0.2,
            w_m_start: 0.0,
            start_voltage: 0.0,
            start_frequency: 50.0,
            start_phase: 0.0,
            v_abc: [0.0; 3],
            load_torque: 0.0,
            input_rates: [0.0; INPUTS],
            i_abc: [0.0; 3],
            i_abc_avg: [0.0; 3],
            i_s: [0.0; 2],
            i_r: [0.0; 2],
            zero_seq: [0.0; 2],
            w_m: 0.0,
            torque: 0.0,
            sim: None,
            blocks: BlockPorts::new(md::BLOCKS.ports),
        }
    }

    fn continuous_states(&self, x: &mut [f64]) {
        let v = match &self.sim {
            Some(Sim::Nonlinear(m)) => {
                let s = m.state();
                [
                    s[0],
                    s[1],
                    s[2],
                    s[3],
                    s[4],
                    self.zero_seq[0],
                    self.zero_seq[1],
                ]
            }
            Some(Sim::Linearized(m)) => state_vector(m.state(), self.w_m),
            None => [0.0; STATES],
        };
        x.copy_from_slice(&v);
    }

    /// The linearized model's speed is fixed by its slip: a w_m set here is not kept.
    fn set_continuous_states(&mut self, x: &[f64]) {
        let Ok(v) = <[f64; STATES]>::try_from(x) else {
            return; // the layer passes exactly STATES values
        };
        match &mut self.sim {
            Some(Sim::Nonlinear(m)) => {
                m.set_state([v[0], v[1], v[2], v[3], v[4]]);
                self.zero_seq = [v[5], v[6]];
            }
            Some(Sim::Linearized(m)) => m.set_state(from_state_vector(&v)),
            None => {}
        }
        self.update_outputs(None);
    }

    fn derivatives(&self, dx: &mut [f64]) {
        dx.copy_from_slice(&self.state_derivatives());
    }

    /// Unknowns: the state derivatives and the outputs; knowns: the states and the inputs.
    fn partial_derivative(&self, unknown: u32, known: u32) -> f64 {
        let state = md::CONTINUOUS_STATES.iter().position(|s| s.state == known);
        let input = INPUT_VRS.iter().position(|&u| u == known);
        if let Some(k) = md::CONTINUOUS_STATES
            .iter()
            .position(|s| s.derivative == unknown)
        {
            let j = self.jacobian();
            return match (state, input) {
                (Some(c), _) => j.states[k][c],
                (_, Some(c)) => j.inputs[k][c],
                _ => 0.0,
            };
        }
        match (self.output_gradient(unknown), state) {
            (Some(g), Some(c)) => g[c],
            _ => 0.0,
        }
    }

    fn set_input_derivative(&mut self, r: u32, value: f64) {
        if let Some(k) = INPUT_VRS.iter().position(|&u| u == r) {
            self.input_rates[k] = value;
        }
    }

    /// d/dt y = ∂y/∂x·ẋ (no output depends on the inputs directly). A step average's is the
    /// present current's: in Model Exchange it is that current.
    fn output_derivative(&self, r: u32, _order: u32) -> f64 {
        let dx = self.state_derivatives();
        self.output_gradient(r)
            .map_or(0.0, |g| g.iter().zip(dx).map(|(g, d)| g * d).sum())
    }

    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }

    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }

    fn get_real(&self, r: u32) -> f64 {
        let e = &self.params.elec;
        match r {
            vr::B => self.params.b,
            vr::J => self.params.j,
            vr::RS => e.rs,
            vr::RR => e.rr,
            vr::LS => e.ls,
            vr::LR => e.lr,
            vr::LM => e.lm,
            vr::F_SUPPLY => self.f_supply,
            vr::SLIP => self.slip,
            vr::W_M_START => self.w_m_start,
            vr::START_VOLTAGE => self.start_voltage,
            vr::START_FREQUENCY => self.start_frequency,
            vr::START_PHASE => self.start_phase,
            vr::I_S0 => self.zero_sequence_currents()[0],
            vr::I_R0 => self.zero_sequence_currents()[1],
            vr::V_A => self.v_abc[0],
            vr::V_B => self.v_abc[1],
            vr::V_C => self.v_abc[2],
            vr::LOAD_TORQUE => self.load_torque,
            vr::I_A => self.i_abc[0],
            vr::I_B => self.i_abc[1],
            vr::I_C => self.i_abc[2],
            vr::I_A_AVG => self.i_abc_avg[0],
            vr::I_B_AVG => self.i_abc_avg[1],
            vr::I_C_AVG => self.i_abc_avg[2],
            vr::I_SD => self.i_s[0],
            vr::I_SQ => self.i_s[1],
            vr::I_RD => self.i_r[0],
            vr::I_RQ => self.i_r[1],
            vr::W_M => self.w_m,
            vr::TORQUE => self.torque,
            vr::SLIP_ACTUAL => self.slip_actual(),
            // the derivatives, in the state vector's order
            _ => match md::CONTINUOUS_STATES.iter().position(|s| s.derivative == r) {
                Some(k) => self.state_derivatives()[k],
                None => f64::NAN,
            },
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        let e = &mut self.params.elec;
        match r {
            vr::B => self.params.b = x,
            vr::J => self.params.j = x,
            vr::RS => e.rs = x,
            vr::RR => e.rr = x,
            vr::LS => e.ls = x,
            vr::LR => e.lr = x,
            vr::LM => e.lm = x,
            vr::F_SUPPLY => self.f_supply = x,
            vr::SLIP => self.slip = x,
            vr::W_M_START => self.w_m_start = x,
            vr::START_VOLTAGE => self.start_voltage = x,
            vr::START_FREQUENCY => self.start_frequency = x,
            vr::START_PHASE => self.start_phase = x,
            vr::I_S0 => self.zero_seq[0] = x,
            vr::I_R0 => self.zero_seq[1] = x,
            vr::V_A => self.v_abc[0] = x,
            vr::V_B => self.v_abc[1] = x,
            vr::V_C => self.v_abc[2] = x,
            vr::LOAD_TORQUE => self.load_torque = x,
            vr::I_A => self.i_abc[0] = x,
            vr::I_B => self.i_abc[1] = x,
            vr::I_C => self.i_abc[2] = x,
            vr::I_A_AVG => self.i_abc_avg[0] = x,
            vr::I_B_AVG => self.i_abc_avg[1] = x,
            vr::I_C_AVG => self.i_abc_avg[2] = x,
            vr::I_SD => self.i_s[0] = x,
            vr::I_SQ => self.i_s[1] = x,
            vr::I_RD => self.i_r[0] = x,
            vr::I_RQ => self.i_r[1] = x,
            vr::W_M => self.w_m = x,
            vr::TORQUE => self.torque = x,
            _ => {} // slip_actual and the derivatives are derived
        }
    }

    fn get_integer(&self, r: u32) -> i32 {
        match r {
            vr::MODEL => self.model,
            vr::P => self.params.poles,
            _ => 0,
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) {
        match r {
            vr::MODEL => self.model = x,
            vr::P => self.params.poles = x,
            _ => {}
        }
    }

    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        self.validate()?;
        self.sim = None;
        self.zero_seq = [0.0; 2];
        let (v, f) = (self.start_voltage, self.start_frequency);
        let steady = v > 0.0;
        let sim = match self.model {
            motormodel::NONLINEAR => {
                let mut m = NonlinearMotor::new(&self.params, self.w_m_start);
                if steady {
                    let op = physics::nonlinear_steady_state(&self.params, v, f, self.load_torque)?;
                    let w = 2.0 * std::f64::consts::PI * f;
                    m.set_state(op.state_at(self.start_phase / w, w));
                    ctx.info(&format!(
                        "steady start on {v} V, {f} Hz with load_torque {} N.m: slip {:.6} (w_m {:.6} rad/s), \
                         torque {:.6} N.m, |i_s| {:.6} A phase peak; breakdown torque {:.6} N.m at slip {:.6}{}",
                        self.load_torque,
                        op.slip,
                        op.w_m,
                        op.torque,
                        op.i_s.norm() * (2.0f64 / 3.0).sqrt(),
                        op.breakdown_torque,
                        op.breakdown_slip,
                        if self.w_m_start != 0.0 { "; w_m_start is ignored" } else { "" }
                    ));
                    // Eq. (1) linearized about the steady state (an equilibrium in the frame turning
                    // with the supply): the quasi-static branch can still oscillate (light,
                    // low-resistance motors), and its ends are marginal.
                    let w = 2.0 * std::f64::consts::PI * f;
                    let growth = physics::max_growth_rate(m.jacobian(), w);
                    if growth >= -1e-9 * w {
                        ctx.warning(&format!(
                            "the steady state on {v} V, {f} Hz with load_torque {} N.m (slip {:.6}) is not \
                             asymptotically stable (an eigenvalue of eq. (1) linearized about it has real part \
                             {growth:e} 1/s): the run leaves it",
                            self.load_torque, op.slip
                        ));
                    }
                }
                Sim::Nonlinear(m)
            }
            _ => {
                let mut m = LinearizedMotor::new(&self.params, self.slip);
                if steady {
                    m.set_state(m.sinusoidal_steady_state(v, f, self.start_phase));
                    ctx.info(&format!(
                        "steady start on {v} V, {f} Hz at slip {}",
                        self.slip
                    ));
                }
                Sim::Linearized(m)
            }
        };
        self.sim = Some(sim);
        self.update_outputs(None);
        for (b, i) in self
            .blocks
            .disjoint_mut(I_BLOCKS)
            .into_iter()
            .zip(self.i_abc)
        {
            b.fill(i);
        }
        self.put_mechanics(None, self.w_m, self.torque);
        ctx.info(&format!(
            "{} motor ready{}",
            if self.model == motormodel::NONLINEAR {
                "nonlinear"
            } else {
                "linearized"
            },
            if steady {
                ", in the sinusoidal steady state of the start supply"
            } else {
                ", currents at zero"
            }
        ));
        Ok(())
    }

    /// Rs, Rr or f_supply set between steps (Model Exchange: in Event Mode): the simulator is
    /// rebuilt from the parameters in force and the present state, as `load_state` builds it
    /// from a saved state, so the next step equals one from an FMU state with the new values.
    /// f_supply changes only slip_actual and the linearized model's speed, which follow at
    /// once; the step averages stay those of the last step. Nothing changes on Err.
    fn tune(&mut self, _ctx: &Context) -> Result<(), String> {
        self.validate()?;
        let sim = match &self.sim {
            Some(Sim::Nonlinear(m)) => {
                let mut n = NonlinearMotor::new(&self.params, self.w_m_start);
                n.set_state(m.state());
                Sim::Nonlinear(n)
            }
            Some(Sim::Linearized(m)) => {
                let mut n = LinearizedMotor::new(&self.params, self.slip);
                n.set_state(m.state());
                Sim::Linearized(n)
            }
            None => return Err("not initialized".into()),
        };
        if let Sim::Linearized(_) = sim {
            self.w_m = physics::speed_at_slip(self.params.poles, self.slip, self.f_supply);
        }
        self.sim = Some(sim);
        Ok(())
    }

    /// Refused before any work, the instance unchanged: a step whose sub-step count exceeds
    /// the work bound, and a subnormal step (the step averages divide by h, and 1/h
    /// overflows below ~5.6e-309 s).
    fn check_step(&self, _ctx: &Context, _t: f64, h: f64) -> Result<(), String> {
        if !(1.0 / h).is_finite() {
            return Err(format!(
                "communicationStepSize {} s is too small: the step averages divide by it and 1/h overflows (steps must be at least about 5.6e-309 s)",
                fmi_export::num(h),
            ));
        }
        if matches!(self.sim, Some(Sim::Nonlinear(_)))
            && h / physics::MAX_SUBSTEP > MAX_SUBSTEPS_PER_STEP
        {
            return Err(format!(
                "communicationStepSize {} s needs more than {} internal sub-steps of {} s (about 10 s of work); use shorter steps",
                fmi_export::num(h),
                fmi_export::num(MAX_SUBSTEPS_PER_STEP),
                physics::MAX_SUBSTEP
            ));
        }
        Ok(())
    }

    fn do_step(&mut self, _ctx: &Context, _t: f64, h: f64) -> Result<(), String> {
        // check_step ran just before (the layer calls it first).
        let n = self.blocks.samples();
        let out = if n == 1 {
            let [da, db, dc, d_load] = self.input_rates;
            let ramp = self.input_rates != [0.0; INPUTS];
            let out = match &mut self.sim {
                Some(Sim::Nonlinear(m)) if ramp => {
                    m.step_ramp(self.v_abc, [da, db, dc], self.load_torque, d_load, h)
                }
                Some(Sim::Nonlinear(m)) => m.step(self.v_abc, self.load_torque, h),
                Some(Sim::Linearized(m)) if ramp => m.step_ramp(self.v_abc, [da, db, dc], h),
                Some(Sim::Linearized(m)) => m.step(self.v_abc, h),
                None => return Err("not initialized".into()),
            };
            self.input_rates = [0.0; INPUTS];
            for (b, i) in self
                .blocks
                .disjoint_mut(I_BLOCKS)
                .into_iter()
                .zip(out.i_abc_avg)
            {
                b[0] = i;
            }
            out
        } else {
            // N sub-intervals of h/N, each with its voltages held; the step mean is the mean of
            // the sub-interval means (equal lengths). The ports are looked up once per step.
            let sub = h / n as f64;
            let (params, slip, f_supply, load) =
                (&self.params, self.slip, self.f_supply, self.load_torque);
            let Some(sim) = self.sim.as_mut() else {
                return Err("not initialized".into());
            };
            let [va, vb, vc, ia, ib, ic, w_m, torque, slip_block] = self.blocks.disjoint_mut([
                V_BLOCKS[0],
                V_BLOCKS[1],
                V_BLOCKS[2],
                I_BLOCKS[0],
                I_BLOCKS[1],
                I_BLOCKS[2],
                MECH_BLOCKS[0],
                MECH_BLOCKS[1],
                MECH_BLOCKS[2],
            ]);
            let mut sum = [0.0; 3];
            let mut last = [0.0; 3];
            let mut record = |j: usize, o: StepOutput, w: f64, t: f64, sl: f64| {
                for ((b, s), i) in [&mut *ia, &mut *ib, &mut *ic]
                    .into_iter()
                    .zip(&mut sum)
                    .zip(o.i_abc_avg)
                {
                    b[j] = i;
                    *s += i;
                }
                last = o.i_abc;
                // The mechanics of the state now (the scalar outputs are not updated inside).
                w_m[j] = w;
                torque[j] = t;
                slip_block[j] = sl;
            };
            let v = |j: usize| [va[j], vb[j], vc[j]];
            match sim {
                Sim::Nonlinear(m) => {
                    for j in 0..n {
                        let o = m.step(v(j), load, sub);
                        let s = sim_outputs_nonlinear(m);
                        let sl = physics::slip(params.poles, s.w_m, f_supply);
                        record(j, o, s.w_m, s.torque, sl);
                    }
                }
                Sim::Linearized(m) => {
                    // The speed is the parameter slip's: one value for every sub-interval.
                    let w = physics::speed_at_slip(params.poles, slip, f_supply);
                    let sl = physics::slip(params.poles, w, f_supply);
                    m.step_each(n, sub, v, |j, o, x| {
                        let stator = [x[0][0], x[1][0], x[2][0]];
                        let rotor = [x[0][1], x[1][1], x[2][1]];
                        let s = linearized_outputs(stator, rotor, params, slip, f_supply);
                        record(j, o, w, s.torque, sl)
                    })
                }
            }
            StepOutput {
                i_abc: last,
                i_abc_avg: sum.map(|s| s / n as f64),
            }
        };
        self.update_outputs(Some(out));
        if n == 1 {
            self.put_mechanics(Some(0), self.w_m, self.torque);
        }
        if self
            .i_abc
            .iter()
            .chain(&self.i_abc_avg)
            .any(|x| !x.is_finite())
            || !self.w_m.is_finite()
        {
            return Err("the motor state became non-finite".into());
        }
        Ok(())
    }

    fn save_state(&self, w: &mut StateWriter) {
        w.f64s(&self.input_rates);
        match &self.sim {
            None => w.i32(0),
            Some(Sim::Nonlinear(m)) => {
                w.i32(1);
                w.f64s(&m.state());
            }
            Some(Sim::Linearized(m)) => {
                w.i32(2);
                w.f64s(m.state().as_flattened());
            }
        }
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        let rates = r.f64s()?;
        self.input_rates = match <[f64; INPUTS]>::try_from(rates.as_slice()) {
            Ok(x) if x.iter().all(|v| v.is_finite()) => x,
            _ => return Err("FMU state corrupt: motor input derivatives".into()),
        };
        let kind = r.i32()?;
        let s = if kind == 0 { Vec::new() } else { r.f64s()? };
        let buildable = self.validate().is_ok() && (kind != 2 || validate_slip(self.slip).is_ok());
        if kind != 0 && !buildable {
            // Parameters that fail `calculate`'s checks, with a simulator: a state saved in
            // initialization mode after parameters changed (the layer recalculates, and so
            // rebuilds the simulator, before any step), or a forged buffer. The simulators'
            // constructors must not see such parameters; stepping needs a new calculation.
            self.sim = None;
            return Ok(());
        }
        self.sim = match (kind, s.len()) {
            (0, _) => None,
            (1, 5) => {
                let mut m = NonlinearMotor::new(&self.params, self.w_m_start);
                m.set_state(s.try_into().unwrap());
                Some(Sim::Nonlinear(m))
            }
            (2, 6) => {
                let mut m = LinearizedMotor::new(&self.params, self.slip);
                m.set_state([[s[0], s[1]], [s[2], s[3]], [s[4], s[5]]]);
                Some(Sim::Linearized(m))
            }
            _ => return Err("FMU state corrupt: motor state".into()),
        };
        Ok(())
    }
}

#[cfg(test)]
mod structure_tests;
