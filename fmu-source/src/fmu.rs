//! The ThreePhaseSource as an FMI co-simulation model: the variables of
//! `modelDescription/ThreePhaseSource.xml` mapped onto [`crate::waveform`].
//!
//! Output timing follows FMI: after initialization the outputs are the values at t_start,
//! after `fmi2DoStep(t, h)` the values at t + h, and in Model Exchange the values at the
//! time of the last `fmi2SetTime`/`fmi3SetTime`. They are evaluated from the communication
//! point the master passes, never from a time accumulated here, so a master's rounding of
//! `t += h` cannot make the source drift from the time the other FMUs are told.

use crate::waveform::Waveform;
use crate::zero_sequence::{self as zs, ZeroSequence};
use fmi_export::{BlockPorts, CoSimModel, Context, StateReader, StateWriter};

use crate::md::{self, vr};

pub struct ThreePhaseSource {
    waveform: Waveform,
    /// `zero_sequence` as set (checked by `calculate`) and `v_full_scale`, the rail of DPWM1.
    zero_sequence: i32,
    v_full_scale: f64,
    /// The injection in force (from `zero_sequence` at initialization).
    injection: ZeroSequence,
    /// [v_a, v_b, v_c] at the current communication point; `v_ref` is `v_abc[0]`.
    v_abc: [f64; 3],
    /// τ = t − t_start of `v_abc`, for their time derivatives.
    tau: f64,
    /// FMI 3.0: h/N of the first step, and the block ports (N = samples_per_step elements):
    /// the voltages at the N sample times of the next step, `v_a_block` … `v_c_block`, and
    /// `v_ref_block` equal to `v_a_block`.
    sample_period: f64,
    blocks: BlockPorts,
}

impl ThreePhaseSource {
    /// Sets the outputs to their values at τ = t − t_start. Fails, leaving them as they
    /// were, if a value is not finite: validated parameters keep A(τ) finite, but f·τ
    /// overflows for absurd times (t + h near f64::MAX) and the cosine is then NaN.
    fn evaluate(&mut self, tau: f64) -> Result<(), String> {
        let v = self.phases(tau);
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "the voltages at t - t_start = {tau} s are not finite (frequency * time overflows)"
            ));
        }
        self.v_abc = v;
        self.tau = tau;
        Ok(())
    }

    /// The three phases at τ with the zero sequence in force added.
    fn phases(&self, tau: f64) -> [f64; 3] {
        injected_phases(&self.waveform, self.injection, self.v_full_scale, tau)
    }

    /// The blocks: the voltages at τ0 + j·dt, j = 0 … N−1 (element 0 is the scalars' value).
    fn evaluate_blocks(&mut self, tau0: f64, dt: f64) -> Result<(), String> {
        let n = self.blocks.samples();
        let (w, kind, rail) = (self.waveform, self.injection, self.v_full_scale);
        let [a, b, c, r] = self.blocks.disjoint_mut([
            vr::V_A_BLOCK,
            vr::V_B_BLOCK,
            vr::V_C_BLOCK,
            vr::V_REF_BLOCK,
        ]);
        let mut phases = [a, b, c];
        for (k, x) in self.v_abc.iter().enumerate() {
            phases[k][0] = *x;
        }
        r[0] = phases[0][0];
        for j in 1..n {
            let tau = tau0 + j as f64 * dt;
            let v = injected_phases(&w, kind, rail, tau);
            if v.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "the voltages at t - t_start = {tau} s are not finite (frequency * time overflows)"
                ));
            }
            for (b, x) in phases.iter_mut().zip(v) {
                b[j] = x;
            }
            r[j] = phases[0][j];
        }
        Ok(())
    }
}

/// The three phases of `w` at τ with the zero sequence `kind` (rail `rail`) added.
fn injected_phases(w: &Waveform, kind: ZeroSequence, rail: f64, tau: f64) -> [f64; 3] {
    let v = w.voltages(tau);
    if kind == ZeroSequence::None {
        return v; // not even + 0.0, which would turn a −0 into +0
    }
    zs::inject(v, zs::offset(kind, w, tau, v, rail))
}

impl CoSimModel for ThreePhaseSource {
    fmi_export::model_description!(md);

    /// Zeros: the layer applies the XML's start values right after, so they are written once.
    fn new() -> Self {
        ThreePhaseSource {
            waveform: Waveform {
                amplitude: 0.0,
                frequency: 0.0,
                phase: 0.0,
                ramp_time: 0.0,
            },
            zero_sequence: 0,
            v_full_scale: 0.0,
            injection: ZeroSequence::None,
            v_abc: [0.0; 3],
            tau: 0.0,
            sample_period: 0.0,
            blocks: BlockPorts::new(md::BLOCKS.ports),
        }
    }

    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }

    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }

    /// The blocks after initialization hold the first step's samples at t_start + j
    /// sample_period: with N > 1 the first step must be N sample periods.
    fn check_step(&self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        let n = self.blocks.samples();
        let first = (t - ctx.start_time).abs() <= 1e-9 * ctx.start_time.abs().max(1.0);
        if n > 1 && first && (h / n as f64 - self.sample_period).abs() > 1e-9 * self.sample_period {
            return Err(format!(
                "samples_per_step = {n} and sample_period = {} s: the first step must be samples_per_step * sample_period = {} s (the blocks after initialization hold its samples), got communicationStepSize {h} s",
                self.sample_period,
                n as f64 * self.sample_period
            ));
        }
        Ok(())
    }

    fn get_real(&self, r: u32) -> f64 {
        let w = &self.waveform;
        match r {
            vr::AMPLITUDE => w.amplitude,
            vr::FREQUENCY => w.frequency,
            vr::PHASE => w.phase,
            vr::RAMP_TIME => w.ramp_time,
            vr::V_A | vr::V_REF => self.v_abc[0],
            vr::V_B => self.v_abc[1],
            vr::V_C => self.v_abc[2],
            vr::SAMPLE_PERIOD => self.sample_period,
            vr::V_FULL_SCALE => self.v_full_scale,
            _ => f64::NAN,
        }
    }

    fn get_integer(&self, r: u32) -> i32 {
        match r {
            vr::ZERO_SEQUENCE => self.zero_sequence,
            _ => 0,
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) {
        if r == vr::ZERO_SEQUENCE {
            self.zero_sequence = x;
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        let w = &mut self.waveform;
        match r {
            vr::AMPLITUDE => w.amplitude = x,
            vr::FREQUENCY => w.frequency = x,
            vr::PHASE => w.phase = x,
            vr::RAMP_TIME => w.ramp_time = x,
            vr::V_A => self.v_abc[0] = x,
            vr::V_B => self.v_abc[1] = x,
            vr::V_C => self.v_abc[2] = x,
            vr::SAMPLE_PERIOD => self.sample_period = x,
            vr::V_FULL_SCALE => self.v_full_scale = x,
            _ => {} // v_ref is v_a
        }
    }

    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated test refuses NaN too
    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        self.waveform.validate()?;
        self.injection = ZeroSequence::from_code(self.zero_sequence)?;
        if !(self.v_full_scale > 0.0 && self.v_full_scale.is_finite()) {
            return Err(format!(
                "v_full_scale: must be finite and > 0, got {}",
                self.v_full_scale
            ));
        }
        // Used only with block ports of more than one element (N = 1: no sample inside a step).
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // refuses NaN too
        if self.blocks.samples() > 1
            && !(self.sample_period > 0.0 && self.sample_period < f64::INFINITY)
        {
            return Err(format!(
                "sample_period: must be finite and > 0 with samples_per_step = {} > 1, got {}",
                self.blocks.samples(),
                self.sample_period
            ));
        }
        // the values at t_start: τ = 0
        self.evaluate(0.0)?;
        self.evaluate_blocks(0.0, self.sample_period)?;
        let w = &self.waveform;
        ctx.info(&format!(
            "{} V, {} Hz, phase {} rad, {}, zero sequence {:?}",
            w.amplitude,
            w.frequency,
            w.phase,
            if w.ramp_time > 0.0 {
                format!("linear soft start over {} s", w.ramp_time)
            } else {
                "no soft start".to_string()
            },
            self.injection
        ));
        Ok(())
    }

    /// Model Exchange: the voltages at the time the importer's solver is at.
    fn set_time(&mut self, ctx: &Context, t: f64) -> Result<(), String> {
        let tau = t - ctx.start_time;
        self.evaluate(tau)?;
        self.evaluate_blocks(tau, self.sample_period)
    }

    fn do_step(&mut self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        let tau = (t + h) - ctx.start_time;
        self.evaluate(tau)?;
        self.evaluate_blocks(tau, h / self.blocks.samples() as f64)
    }

    /// dv/dt at the last communication point (v_ref's is v_a's).
    fn output_derivative(&self, r: u32, _order: u32) -> f64 {
        let (w, tau) = (&self.waveform, self.tau);
        let d = w.voltage_derivatives(tau);
        let d = if self.injection == ZeroSequence::None {
            d
        } else {
            let d0 = zs::offset_derivative(self.injection, w, tau, w.voltages(tau), d);
            d.map(|x| x + d0)
        };
        match r {
            vr::V_A | vr::V_REF => d[0],
            vr::V_B => d[1],
            vr::V_C => d[2],
            _ => 0.0,
        }
    }

    /// The outputs are a function of the parameters and of τ of the last communication
    /// point: the layer saves the variables, τ is written here.
    fn save_state(&self, w: &mut StateWriter) {
        w.f64(self.tau);
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        let tau = r.f64()?;
        if !tau.is_finite() {
            return Err(format!("FMU state corrupt: source time {tau}"));
        }
        self.tau = tau;
        Ok(())
    }
}
