//! The PwmModulator as an FMI co-simulation model: the variables of
//! `modelDescription/PwmModulator.xml` mapped onto [`crate::pwm`].
//!
//! A step [t, t+h) (with FMI 3.0 block ports: each of its N equal sub-intervals) is one
//! interval of the leg with the reference held over it; positions on the carrier are computed
//! from the communication point the master passes (τ = t − t_start), so the carrier never
//! drifts from the master's time.

use crate::md::{self, sampling, vr};
use crate::pwm::{Carrier, Leg, Sampling};
use fmi_export::{BlockPorts, CoSimModel, Context, StateReader, StateWriter};

/// Bound on the carrier half-periods one fmi2DoStep may run (about a second of work), so that
/// an absurd step size fails instead of hanging.
const MAX_HALF_PERIODS_PER_STEP: f64 = (1u64 << 28) as f64;
/// A step spanning more carrier half-periods than this (about 25 ms of work) is warned about
/// once: a carrier that fast against the step is seldom what the master meant.
const SLOW_STEP_HALF_PERIODS: f64 = 1e6;
/// Positions beyond this many half-periods lose the fraction within a half-period.
const MAX_POSITION: f64 = (1u64 << 50) as f64;

pub struct PwmModulator {
    // parameters
    carrier_frequency: f64,
    /// The carrier in force: of the parameters at initialization, retuned when
    /// carrier_frequency is set between steps. `carrier.phase` is carrier_phase.
    carrier: Carrier,
    sampling: i32,
    v_full_scale: f64,
    // input and outputs
    v_ref: f64,
    v_out_avg: f64,
    overmodulation: bool,
    // internal
    leg: Leg,
    /// The warning about a step spanning more than SLOW_STEP_HALF_PERIODS was given.
    slow_step_warned: bool,
    /// Simulated time since the start, to the end of the last step.
    elapsed: f64,
    /// FMI 3.0 block ports (N = samples_per_step elements): `v_ref_block`, the reference held
    /// over each sub-interval, and `v_out_block`, the exact average over each (with N = 1:
    /// v_ref and v_out_avg).
    blocks: BlockPorts,
}

impl PwmModulator {
    /// The sampling the parameter's selector code names (an error for any other code).
    fn sampling(&self) -> Result<Sampling, String> {
        match self.sampling {
            sampling::NATURAL => Ok(Sampling::Natural),
            sampling::REGULAR_SYMMETRIC => Ok(Sampling::RegularSymmetric),
            sampling::REGULAR_ASYMMETRIC => Ok(Sampling::RegularAsymmetric),
            other => Err(format!(
                "sampling: must be 1 (natural), 2 (regular_symmetric) or 3 (regular_asymmetric), got {other}"
            )),
        }
    }

    fn v_out(&self) -> f64 {
        self.leg.level() * self.v_full_scale
    }

    fn switching_rate(&self) -> f64 {
        if self.elapsed > 0.0 {
            self.leg.switches as f64 / self.elapsed
        } else {
            0.0
        }
    }

    /// The normalized reference: v_ref/v_full_scale clamped to [−1, 1].
    fn normalized(&self, v: f64) -> f64 {
        (v / self.v_full_scale).clamp(-1.0, 1.0)
    }
}

impl CoSimModel for PwmModulator {
    fmi_export::model_description!(md);

    /// Zeros: the layer applies the XML's start values right after.
    fn new() -> Self {
        PwmModulator {
            carrier_frequency: 0.0,
            carrier: Carrier::new(0.0, 0.0),
            sampling: sampling::NATURAL,
            v_full_scale: 0.0,
            v_ref: 0.0,
            v_out_avg: 0.0,
            overmodulation: false,
            slow_step_warned: false,
            leg: Leg::new(0.0, 0.0),
            elapsed: 0.0,
            blocks: BlockPorts::new(md::BLOCKS.ports),
        }
    }

    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }

    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }

    /// Any step size works; only one that spans an absurd number of carrier periods, or a
    /// time so far from t_start that positions on the carrier lose their fraction, fails.
    fn check_step(&self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        let ya = self.carrier.position(t - ctx.start_time);
        let yb = self.carrier.position(t + h - ctx.start_time);
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // refuses NaN too
        if !(ya.abs() < MAX_POSITION && yb.abs() < MAX_POSITION) {
            return Err(format!(
                "t - t_start = {} s is beyond the {MAX_POSITION:e} carrier half-periods this model resolves",
                t + h - ctx.start_time
            ));
        }
        if yb.floor() - ya.floor() > MAX_HALF_PERIODS_PER_STEP {
            return Err(format!(
                "communicationStepSize {h} s spans {} carrier half-periods, more than the {MAX_HALF_PERIODS_PER_STEP} one step may run (about a second of work); use shorter steps",
                yb.floor() - ya.floor()
            ));
        }
        Ok(())
    }

    fn get_real(&self, r: u32) -> f64 {
        match r {
            vr::CARRIER_FREQUENCY => self.carrier_frequency,
            vr::CARRIER_PHASE => self.carrier.phase,
            vr::V_FULL_SCALE => self.v_full_scale,
            vr::V_REF => self.v_ref,
            vr::V_OUT => self.v_out(),
            vr::V_OUT_AVG => self.v_out_avg,
            vr::SWITCHING_RATE => self.switching_rate(),
            _ => f64::NAN,
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        match r {
            vr::CARRIER_FREQUENCY => self.carrier_frequency = x,
            vr::CARRIER_PHASE => self.carrier.phase = x,
            vr::V_FULL_SCALE => self.v_full_scale = x,
            vr::V_REF => self.v_ref = x,
            vr::V_OUT_AVG => self.v_out_avg = x,
            // v_out and switching_rate are derived from the internal state
            _ => {}
        }
    }

    fn get_integer(&self, r: u32) -> i32 {
        match r {
            vr::SAMPLING => self.sampling,
            vr::SWITCH_COUNT => i32::try_from(self.leg.switches).unwrap_or(i32::MAX),
            _ => 0,
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) {
        // switch_count is restored from the internal state (it may exceed i32)
        if r == vr::SAMPLING {
            self.sampling = x;
        }
    }

    fn get_boolean(&self, r: u32) -> bool {
        r == vr::OVERMODULATION && self.overmodulation
    }

    fn set_boolean(&mut self, r: u32, x: bool) {
        if r == vr::OVERMODULATION {
            self.overmodulation = x;
        }
    }

    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated tests also refuse NaN
    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        let carrier = Carrier::new(self.carrier_frequency, self.carrier.phase);
        carrier.validate()?;
        self.carrier = carrier;
        let mode = self.sampling()?;
        if !(self.v_full_scale > 0.0 && self.v_full_scale < f64::INFINITY) {
            return Err(format!(
                "v_full_scale: must be finite and > 0, got {}",
                self.v_full_scale
            ));
        }
        if !self.v_ref.is_finite() {
            return Err(format!("v_ref: must be finite, got {}", self.v_ref));
        }
        // The level at t_start of the reference set so far; the first step starts the leg
        // afresh from its own reference.
        self.leg = Leg::new(self.carrier.position(0.0), self.normalized(self.v_ref));
        self.v_out_avg = self.v_out();
        self.blocks.get_mut(vr::V_OUT_BLOCK).fill(self.v_out_avg);
        self.overmodulation = false;
        self.slow_step_warned = false;
        self.elapsed = 0.0;
        ctx.info(&format!(
            "carrier {} Hz, a peak at t_start + {} s, {:?} sampling, +-{} V",
            self.carrier.frequency,
            self.carrier.phase / (2.0 * std::f64::consts::PI * self.carrier.frequency),
            mode,
            self.v_full_scale
        ));
        Ok(())
    }

    /// carrier_frequency set between steps: the carrier keeps its position at the end of the
    /// last step (τ₀ = elapsed, where the next step starts) and runs at the new frequency
    /// from there ([`Carrier::retune`]); the leg (level, half-period, regular sample) carries
    /// over unchanged. The same value again changes nothing.
    fn tune(&mut self, ctx: &Context) -> Result<(), String> {
        let f = self.carrier_frequency;
        if f == self.carrier.frequency {
            return Ok(());
        }
        Carrier::new(f, self.carrier.phase).validate()?;
        let y0 = self.carrier.position(self.elapsed);
        self.carrier.retune(self.elapsed, f);
        ctx.info(&format!(
            "carrier_frequency {} Hz from t = {} s, continuing from the carrier's position there ({} half-periods since its first peak)",
            fmi_export::num(f),
            fmi_export::num(ctx.start_time + self.elapsed),
            fmi_export::num(y0)
        ));
        Ok(())
    }

    fn do_step(&mut self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        let half_periods = (self.carrier.position(t + h - ctx.start_time)
            - self.carrier.position(t - ctx.start_time))
        .abs();
        if half_periods > SLOW_STEP_HALF_PERIODS && !self.slow_step_warned {
            self.slow_step_warned = true;
            ctx.warning(&format!(
                "communicationStepSize {h} s spans {half_periods:.0} carrier half-periods at carrier_frequency = {} Hz, each of which this step solves (about 25 ns apiece): shorter steps or a slower carrier are far cheaper (warned once)",
                self.carrier.frequency
            ));
        }
        let n = self.blocks.samples();
        let block = n > 1;
        // Sub-interval j is [t + j·dt, t + j·dt + dt): what a master stepping h/N passes.
        let dt = if block { h / n as f64 } else { h };
        let sampling = self.sampling()?;
        let inputs: &[f64] = if block {
            self.blocks.get(vr::V_REF_BLOCK)
        } else {
            std::slice::from_ref(&self.v_ref)
        };
        // (the layer refuses non-finite values; a restored state could still hold one)
        if let Some(v) = inputs.iter().find(|v| !v.is_finite()) {
            return Err(format!("v_ref: must be finite, got {v}"));
        }
        let mut sum = 0.0;
        for j in 0..n {
            let ta = t + j as f64 * dt;
            let v = if block {
                self.blocks.get(vr::V_REF_BLOCK)[j]
            } else {
                self.v_ref
            };
            if v.abs() > self.v_full_scale && !self.overmodulation {
                self.overmodulation = true;
                ctx.warning(&format!(
                    "overmodulation at t = {ta}: |v_ref| = {} V exceeds v_full_scale = {} V; the reference is clamped to +-v_full_scale (warned once)",
                    v.abs(),
                    self.v_full_scale
                ));
            }
            let ya = self.carrier.position(ta - ctx.start_time);
            let yb = self.carrier.position(ta + dt - ctx.start_time);
            let m = self.leg.run(sampling, ya, yb, self.normalized(v)) * self.v_full_scale;
            self.blocks.get_mut(vr::V_OUT_BLOCK)[j] = m;
            sum += m;
        }
        self.v_out_avg = if block { sum / n as f64 } else { sum };
        self.elapsed = t + h - ctx.start_time;
        Ok(())
    }

    fn save_state(&self, w: &mut StateWriter) {
        let l = &self.leg;
        w.bool(l.high);
        w.u64(l.half as u64);
        w.f64(l.sample);
        w.u64(l.switches);
        w.bool(l.fresh);
        w.f64(self.elapsed);
        // The carrier in force (carrier_frequency and carrier_phase are variables).
        w.f64(self.carrier.frequency);
        match self.carrier.anchor {
            None => w.bool(false),
            Some((tau0, y0)) => {
                w.bool(true);
                w.f64(tau0);
                w.f64(y0);
            }
        }
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.leg = Leg {
            high: r.bool()?,
            half: r.u64()? as i64,
            sample: r.f64()?,
            switches: r.u64()?,
            fresh: r.bool()?,
        };
        self.elapsed = r.f64()?;
        if !(self.leg.sample.abs() <= 1.0 && self.elapsed.is_finite()) {
            return Err("FMU state corrupt: the leg's sample or time".into());
        }
        self.carrier.frequency = r.f64()?;
        self.carrier.anchor = match r.bool()? {
            false => None,
            true => Some((r.f64()?, r.f64()?)),
        };
        let anchored = self
            .carrier
            .anchor
            .is_none_or(|(tau0, y0)| tau0.is_finite() && y0.is_finite());
        // (an initialization that failed may have left any finite value: it is not stepped)
        if !(anchored && self.carrier.frequency.is_finite()) {
            return Err("FMU state corrupt: the carrier in force".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
