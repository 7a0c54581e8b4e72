//! The DeltaSigmaModulator as an FMI co-simulation model: the NTF is designed in
//! `calculate` (at initialization) by the method `ntf_design` selects ([`deltasigma_fmi::design`]
//! binds every design parameter, `deltasigma::design` designs), the modulator runs the ticks
//! of each communication step ([`TickClock`] finds them), its [`Leg`] keeps the statistics.

use deltasigma::clock::TickClock;
use deltasigma::design::{check_slip, DesignInputs};
use deltasigma::leg::{Leg, OverloadWatch, RecentChanges};
use deltasigma::modulator::{quantize, Modulator};
use deltasigma::run::{ChangedAt, Held, TickIo, Totals, RUN_TICKS};
use deltasigma::{impulse_l1_norm, noise, Ntf};
use deltasigma_fmi::design::{
    check_tick_step, read_inputs, read_ntf, write_inputs, write_ntf, Design,
};
use drive_math::{admittance, bilinear};
use fmi_export::{num, BlockPorts, CoSimModel, Context, StateReader, StateWriter};

use crate::md::{self, vr};

/// Largest number of quantizer levels (beyond it a ΔΣ modulator is pointless).
const MAX_LEVELS: i32 = 1 << 20;
/// Largest clock: far beyond any drive's modulator, small enough that the prediction's
/// bilinear transform stays finite (fs = 1e300 gave NaN) and that a step's tick count fits.
const MAX_FS: f64 = 1e10;
pub struct DeltaSigmaModulator {
    // parameters (fs, the motor and eval_frequency live in `design`: designs depend on them)
    v_full_scale: f64,
    levels: i32,
    design: Design,
    dither: f64,
    seed: i32,
    eval_slip: f64,
    eval_amplitude: f64,
    // calculated parameters
    ntf_json: String,
    ntf_peak_gain: f64,
    noise_gain: f64,
    predicted_snr_db: f64,
    // input and outputs
    v_ref: f64,
    v_out_avg: f64,
    // internal
    /// The NTF in force and the inputs it was designed from.
    ntf: Option<(DesignInputs, Ntf)>,
    modulator: Option<Modulator>,
    /// quantizer_levels, dither and seed the modulator was built with.
    modulator_params: (u32, f64, i32),
    /// The loop filter's bound, peak and overload (`y_peak`, `stability_margin`, `overload`).
    watch: OverloadWatch,
    /// The first clock tick not yet run.
    next_tick: u64,
    /// The normalized level in force (the last tick's; before the first tick the quantizer's
    /// for the initial input; `v_out` is it in volts), the level changes since the start (the
    /// Integer output saturates) and those within `recent_window()` ticks
    /// (`switching_rate_recent`).
    leg: Leg,
    /// Simulated time since the start, to the end of the last step.
    elapsed: f64,
    /// FMI 3.0 block ports (N = samples_per_step elements): `v_ref_block`, the reference at
    /// each tick of a step, and `v_out_block`, the level of each tick (with N = 1: v_ref and
    /// the step average v_out_avg).
    blocks: BlockPorts,
    /// The design parameters when the NTF in force was designed: a tunable one set since,
    /// that the design does not use, is reported as having no effect.
    applied: Design,
    /// Where a step's runs write the ticks of level changes (kept: no allocation per step).
    scratch: Box<ChangedAt>,
    /// `recent_window()` for (fs, eval_frequency): computed when they change, not per step.
    window: ((f64, f64), u64),
}

impl DeltaSigmaModulator {
    /// The level in force at the end of the last step, in volts.
    fn v_out(&self) -> f64 {
        self.leg.level * self.v_full_scale / (self.levels - 1) as f64
    }

    /// The clock at `fs`, at its next tick.
    fn clock(&self) -> TickClock {
        TickClock {
            fs: self.design.ctx.fs,
            next_tick: self.next_tick,
        }
    }

    /// The window of `switching_rate_recent` in ticks: one fundamental period,
    /// round(fs/eval_frequency) (at least 1); all ticks if eval_frequency is 0.
    fn recent_window(&self) -> u64 {
        let d = &self.design.ctx;
        RecentChanges::window(d.fs, d.eval_frequency)
    }

    /// Level changes per second over the last `recent_window()` ticks (all ticks while fewer
    /// have run).
    fn switching_rate_recent(&self) -> f64 {
        self.leg
            .recent
            .rate(self.design.ctx.fs, self.recent_window(), self.next_tick)
    }

    fn quantizer_step(&self) -> f64 {
        2.0 * self.v_full_scale / (self.levels - 1) as f64
    }

    /// `design_slip` in its domain (0, 1] whatever `ntf_design` (the description can state
    /// only the upper bound; a slip ≤ 0 is no motor's, even where the design does not read it).
    fn check_design_slip(&self) -> Result<(), String> {
        check_slip(
            "design_slip",
            self.design.get_real(vr::DESIGN_SLIP).unwrap_or(f64::NAN),
        )
    }

    /// Linear-model prediction of the motor current SNR: (noise_gain, predicted_snr_db) of
    /// `ntf` at the evaluation point.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated tests also refuse NaN
    fn prediction(&self, ntf: &Ntf) -> Result<(f64, f64), String> {
        check_slip("eval_slip", self.eval_slip)?;
        if !(self.eval_amplitude > 0.0) {
            // 0 would predict an SNR of -inf dB; a negative amplitude is a typo.
            return Err(format!(
                "eval_amplitude: must be > 0, got {}",
                self.eval_amplitude
            ));
        }
        let d = &self.design.ctx;
        if !(d.eval_frequency >= 0.0 && d.eval_frequency < d.fs / 2.0) {
            return Err(format!(
                "eval_frequency: must be in [0, fs/2), got {}",
                d.eval_frequency
            ));
        }
        let motor = d.motor()?;
        let y = admittance(&motor, self.eval_slip);
        let g = noise::noise_gain(&ntf.b, &ntf.a, &bilinear(&y, d.fs));
        Ok((g, self.predicted_snr(g)?))
    }

    /// predicted_snr_db for the noise gain `g` at the present quantizer step (the parameters
    /// of the prediction checked by `prediction`).
    fn predicted_snr(&self, g: f64) -> Result<f64, String> {
        let d = &self.design.ctx;
        let y = admittance(&d.motor()?, self.eval_slip);
        let w = 2.0 * std::f64::consts::PI * d.eval_frequency;
        let y_abs = drive_math::eval_s(&y, w).norm();
        Ok(noise::predicted_snr_db(
            self.eval_amplitude,
            y_abs,
            self.quantizer_step(),
            g,
        ))
    }

    /// `v_full_scale` in its domain (> 0), at initialization and between steps.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated test also refuses NaN
    fn check_v_full_scale(&self) -> Result<(), String> {
        if !(self.v_full_scale > 0.0) {
            return Err(format!(
                "v_full_scale: must be > 0, got {}",
                self.v_full_scale
            ));
        }
        Ok(())
    }

    /// The calculated parameters that describe `ntf` and the overload bound, given its
    /// `prediction` (computed first, so that a failure changes nothing).
    fn describe(&mut self, ntf: &Ntf, peak: f64, (g, snr): (f64, f64)) {
        self.noise_gain = g;
        self.predicted_snr_db = snr;
        self.ntf_peak_gain = peak;
        self.ntf_json = ntf.to_json();
        // If every quantization error stayed within ±1 (no overload), |y| ≤ |u| + ‖h‖₁ − 1
        // with |u| ≤ L − 1; beyond (L − 1) + ‖h‖₁ the loop has left its stable regime.
        self.watch.bound = (self.levels - 1) as f64 + impulse_l1_norm(&ntf.b, &ntf.a);
    }
}

impl CoSimModel for DeltaSigmaModulator {
    fmi_export::model_description!(md);

    fn new() -> Self {
        DeltaSigmaModulator {
            v_full_scale: 0.0,
            levels: 2,
            design: Design::default(),
            dither: 0.0,
            seed: 0,
            eval_slip: 0.0,
            eval_amplitude: 0.0,
            ntf_json: String::new(),
            ntf_peak_gain: 0.0,
            noise_gain: 0.0,
            predicted_snr_db: 0.0,
            v_ref: 0.0,
            v_out_avg: 0.0,
            ntf: None,
            modulator: None,
            modulator_params: (2, 0.0, 0),
            watch: OverloadWatch::default(),
            next_tick: 0,
            leg: Leg::new(0.0),
            elapsed: 0.0,
            blocks: BlockPorts::new(md::BLOCKS.ports),
            applied: Design::default(),
            scratch: Box::new([0; RUN_TICKS]),
            window: ((f64::NAN, f64::NAN), 0),
        }
    }

    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }

    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }

    // The modulator's own variables first (v_ref and the outputs pass every step), then the
    // design's: the selector, the shared parameters and each method's own.

    fn get_real(&self, r: u32) -> f64 {
        match r {
            vr::V_FULL_SCALE => self.v_full_scale,
            vr::DITHER => self.dither,
            vr::EVAL_SLIP => self.eval_slip,
            vr::EVAL_AMPLITUDE => self.eval_amplitude,
            vr::NTF_PEAK_GAIN => self.ntf_peak_gain,
            vr::NOISE_GAIN => self.noise_gain,
            vr::PREDICTED_SNR_DB => self.predicted_snr_db,
            vr::PREDICTED_SNR_PAPER_DB => self.predicted_snr_db + 10.0 * 2f64.log10(),
            vr::V_REF => self.v_ref,
            vr::V_OUT => self.v_out(),
            vr::V_OUT_AVG => self.v_out_avg,
            vr::Y_PEAK => self.watch.peak,
            vr::STABILITY_MARGIN => self.watch.margin(),
            vr::SWITCHING_RATE => self.leg.switching_rate(self.elapsed),
            vr::SWITCHING_RATE_RECENT => self.switching_rate_recent(),
            _ => self.design.get_real(r).unwrap_or(f64::NAN),
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        match r {
            vr::V_FULL_SCALE => self.v_full_scale = x,
            vr::DITHER => self.dither = x,
            vr::EVAL_SLIP => self.eval_slip = x,
            vr::EVAL_AMPLITUDE => self.eval_amplitude = x,
            vr::NTF_PEAK_GAIN => self.ntf_peak_gain = x,
            vr::NOISE_GAIN => self.noise_gain = x,
            vr::PREDICTED_SNR_DB => self.predicted_snr_db = x,
            vr::V_REF => self.v_ref = x,
            vr::V_OUT_AVG => self.v_out_avg = x,
            vr::Y_PEAK => self.watch.peak = x,
            // v_out, predicted_snr_paper_db, stability_margin and the switching rates are derived
            _ => {
                self.design.set_real(r, x);
            }
        }
    }

    fn get_integer(&self, r: u32) -> i32 {
        match r {
            vr::QUANTIZER_LEVELS => self.levels,
            vr::SEED => self.seed,
            vr::SWITCH_COUNT => i32::try_from(self.leg.switch_count).unwrap_or(i32::MAX),
            _ => self.design.get_integer(r).unwrap_or(0),
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) {
        match r {
            vr::QUANTIZER_LEVELS => self.levels = x,
            vr::SEED => self.seed = x,
            // switch_count is restored from the internal state (it may exceed i32)
            _ => {
                self.design.set_integer(r, x);
            }
        }
    }

    fn get_boolean(&self, r: u32) -> bool {
        match r {
            vr::OVERLOAD => self.watch.overloaded,
            _ => self.design.get_boolean(r).unwrap_or(false),
        }
    }

    fn set_boolean(&mut self, r: u32, x: bool) {
        match r {
            vr::OVERLOAD => self.watch.overloaded = x,
            _ => {
                self.design.set_boolean(r, x);
            }
        }
    }

    fn get_string(&self, r: u32) -> String {
        match r {
            vr::NTF => self.ntf_json.clone(),
            _ => self.design.get_string(r).unwrap_or_default(),
        }
    }

    fn set_string(&mut self, r: u32, x: &str) {
        match r {
            vr::NTF => self.ntf_json = x.to_owned(),
            _ => {
                self.design.set_string(r, x);
            }
        }
    }

    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated tests also refuse NaN
    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        let fs = self.design.ctx.fs;
        if !(fs > 0.0 && fs <= MAX_FS) {
            return Err(format!("fs: must be in (0, {MAX_FS:e}] Hz, got {fs}"));
        }
        self.check_v_full_scale()?;
        if !(2..=MAX_LEVELS).contains(&self.levels) {
            return Err(format!(
                "quantizer_levels: must be in 2..={MAX_LEVELS}, got {}",
                self.levels
            ));
        }
        self.check_design_slip()?;
        // The design is the expensive part: redo it only when its inputs changed.
        let inputs = self.design.inputs()?;
        let (ntf, peak) = match &self.ntf {
            Some((cached, ntf)) if *cached == inputs => (ntf.clone(), self.ntf_peak_gain),
            _ => {
                let ntf = inputs.design()?;
                let peak = noise::peak_gain(&ntf.b, &ntf.a).0;
                if let Some(w) = inputs.check(&ntf, peak)? {
                    ctx.warning(&w);
                }
                self.ntf = Some((inputs, ntf.clone()));
                (ntf, peak)
            }
        };
        let prediction = self.prediction(&ntf)?;
        let levels = self.levels as u32;
        self.modulator = Some(Modulator::new(
            &ntf.b,
            &ntf.a,
            levels,
            self.dither,
            self.seed,
        )?);
        self.modulator_params = (levels, self.dither, self.seed);
        self.describe(&ntf, peak, prediction);
        self.v_out_avg = 0.0;
        self.watch.peak = 0.0;
        self.watch.overloaded = false;
        self.next_tick = 0;
        // Before the first tick v_out is a level: the quantizer's for the initial input.
        self.leg = Leg::new(quantize(
            self.v_ref / self.v_full_scale * (levels - 1) as f64,
            levels,
        ));
        self.elapsed = 0.0;
        self.blocks.get_mut(vr::V_OUT_BLOCK).fill(0.0);
        self.applied = self.design.clone();
        ctx.info(&format!(
            "NTF {}: peak gain {:.6}, noise gain {:.6e}, predicted SNR {:.3} dB",
            self.ntf_json, self.ntf_peak_gain, self.noise_gain, self.predicted_snr_db
        ));
        Ok(())
    }

    /// Tunable parameters set between steps. `v_full_scale` (DC-link sag): the loop runs in
    /// normalized units (u = v_ref/v_full_scale·(L−1), levels q, error memory, y_peak and the
    /// overload bound), so the new scale takes effect at the next tick with the memory kept;
    /// v_out (the level in force, in volts) follows at once, predicted_snr_db follows.
    /// `design_slip`: if the design in force depends on it (the motor-aware FIR NTF), the NTF
    /// is re-designed and takes over from the next tick with the error memory of the old one.
    /// Nothing changes unless the new design succeeds.
    fn tune(&mut self, ctx: &Context) -> Result<(), String> {
        self.check_v_full_scale()?;
        self.check_design_slip()?;
        let Some((designed, _)) = &self.ntf else {
            return Err("not initialized".into());
        };
        let inputs = self.design.inputs()?;
        if *designed == inputs {
            // The quantizer step may have changed (v_full_scale); the noise gain has not.
            self.predicted_snr_db = self.predicted_snr(self.noise_gain)?;
            if self.design != self.applied {
                ctx.warning(&format!(
                    "design_slip: set to {} between steps, but ntf_design = {} does not use it: no effect, the NTF in force stays",
                    num(self.design.get_real(vr::DESIGN_SLIP).unwrap_or(f64::NAN)),
                    inputs.method.name()
                ));
                self.applied = self.design.clone();
            }
            return Ok(());
        }
        let t0 = std::time::Instant::now();
        let ntf = inputs.design()?;
        let peak = noise::peak_gain(&ntf.b, &ntf.a).0;
        let warning = inputs.check(&ntf, peak)?;
        let prediction = self.prediction(&ntf)?;
        let Some(m) = self.modulator.as_mut() else {
            return Err("not initialized".into());
        };
        m.retarget(&ntf.b)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        self.describe(&ntf, peak, prediction);
        if let Some(w) = warning {
            ctx.warning(&w);
        }
        ctx.info(&format!(
            "NTF re-designed ({}) in {ms:.2} ms, in force from tick {}: peak gain {:.6}, predicted SNR {:.3} dB",
            inputs.method.summary(),
            self.next_tick,
            self.ntf_peak_gain,
            self.predicted_snr_db
        ));
        self.ntf = Some((inputs, ntf));
        self.applied = self.design.clone();
        Ok(())
    }

    /// Refused before it starts (the instance stays usable): a step of more than
    /// `MAX_TICKS_PER_STEP` ticks (the work bound), and with N = samples_per_step > 1 a step
    /// that is not exactly N ticks from a tick (h = N/fs).
    fn check_step(&self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        check_tick_step(
            self.clock(),
            (t - ctx.start_time, h),
            t,
            self.blocks.samples() as u64,
        )
    }

    fn do_step(&mut self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        // check_step ran just before (the layer calls it first).
        let d = &self.design.ctx;
        if self.window.0 != (d.fs, d.eval_frequency) {
            self.window = ((d.fs, d.eval_frequency), self.recent_window());
        }
        let window = self.window.1;
        let Some(m) = self.modulator.as_mut() else {
            return Err("not initialized".into());
        };
        // Ticks k in [x0, x1) (the step's ends in clock periods since t_start), identified
        // with a tolerance.
        let fs = self.design.ctx.fs;
        let step = TickClock {
            fs,
            next_tick: self.next_tick,
        }
        .step(t - ctx.start_time, t + h - ctx.start_time);
        let first = self.next_tick;
        let count = step.count() as usize;
        let (v_full_scale, scale) = (self.v_full_scale, (self.levels - 1) as f64);
        let level_before = self.leg.level;
        let mut totals = Totals {
            // The first tick ever has no predecessor: NaN compares unequal, discounted below.
            last: if first == 0 { f64::NAN } else { level_before },
            sum: 0.0,
            changes: 0,
            y_peak: self.watch.peak,
        };
        let mut span = Span {
            modulator: m,
            first,
            // Only the changes of the last `window` ticks can count for switching_rate_recent.
            record_from: step.end.saturating_sub(window).saturating_sub(first) as usize,
            bound: self.watch.bound,
            scratch: &mut self.scratch,
            recent: &mut self.leg.recent,
        };
        // With N > 1 (check_step: exactly N ticks) tick j of the step takes v_ref_block[j].
        let block = self.blocks.samples() > 1;
        let [v_ref_block, v_out_block] =
            self.blocks.disjoint_mut([vr::V_REF_BLOCK, vr::V_OUT_BLOCK]);
        let overload = if block {
            let (v_ref, v_out) = (&v_ref_block[..count], &mut v_out_block[..count]);
            let units = (v_full_scale, scale);
            if scale == 1.0 {
                BlockIo::<true>::run(v_ref, v_out, units, &mut span, &mut totals)
            } else {
                BlockIo::<false>::run(v_ref, v_out, units, &mut span, &mut totals)
            }
        } else {
            span.run(
                count,
                &mut Held(self.v_ref / v_full_scale * scale),
                &mut totals,
            )
        };
        self.next_tick = first + count as u64;
        if let Some((j, ya)) = overload {
            if !self.watch.overloaded {
                self.watch.overloaded = true;
                ctx.warning(&format!(
                    "overload at t = {} s: |y| = {} exceeds the stability bound {:.3} (v_ref = {} V); the loop filter is reset on each overload",
                    num(ctx.start_time + (first + j as u64) as f64 / fs),
                    num(ya),
                    self.watch.bound,
                    num(if block { v_ref_block[j] } else { self.v_ref })
                ));
            }
        }
        self.leg.recent.trim(self.next_tick, window);
        self.watch.peak = totals.y_peak;
        self.elapsed = t + h - ctx.start_time;
        if count == 0 {
            // No tick in the step: the level in force holds throughout.
            self.v_out_avg = self.leg.level * v_full_scale / scale;
            v_out_block[0] = self.v_out_avg;
            return Ok(());
        }
        let switches = totals.changes - (first == 0) as u64;
        self.leg.switch_count += switches;
        self.leg.level = totals.last;
        self.v_out_avg = step.average(level_before, totals.sum, totals.last, count as u64)
            * v_full_scale
            / scale;
        if !block {
            v_out_block[0] = self.v_out_avg;
        }
        Ok(())
    }

    fn save_state(&self, w: &mut StateWriter) {
        w.u64(self.next_tick);
        w.f64(self.watch.bound);
        w.f64(self.leg.level);
        w.u64(self.leg.switch_count);
        w.f64(self.elapsed);
        w.u64(self.leg.recent.len() as u64);
        self.leg.recent.iter().for_each(|&k| w.u64(k));
        match (&self.ntf, &self.modulator) {
            (Some((inputs, ntf)), Some(m)) => {
                // What `calculate` built, with the parameters it built it from: in
                // initialization mode the parameters may have changed since (the next
                // calculation then compares them with these).
                w.bool(true);
                write_inputs(inputs, w);
                let (levels, dither, seed) = self.modulator_params;
                w.i32(levels as i32);
                w.f64(dither);
                w.i32(seed);
                write_ntf(ntf, w);
                w.f64s(&m.state());
            }
            _ => w.bool(false),
        }
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.next_tick = r.u64()?;
        self.watch.bound = r.f64()?;
        self.leg.level = r.f64()?;
        self.leg.switch_count = r.u64()?;
        self.elapsed = r.f64()?;
        let n = r.u64()?;
        let mut recent = Vec::new();
        for _ in 0..n {
            recent.push(r.u64()?);
        }
        self.leg.recent = RecentChanges::from_ticks(recent);
        if r.bool()? {
            // The design is not redone: the saved coefficients are the design.
            let corrupt = |e: String| format!("FMU state corrupt: {e}");
            let inputs = read_inputs(r)?;
            let (levels, dither, seed) = (r.i32()?, r.f64()?, r.i32()?);
            let ntf = read_ntf(r)?;
            let levels =
                u32::try_from(levels).map_err(|_| corrupt(format!("quantizer_levels {levels}")))?;
            let mut m = Modulator::new(&ntf.b, &ntf.a, levels, dither, seed).map_err(corrupt)?;
            m.set_state(&r.f64s()?)?;
            self.ntf = Some((inputs, ntf));
            self.modulator = Some(m);
            self.modulator_params = (levels, dither, seed);
        }
        self.applied = self.design.clone();
        Ok(())
    }
}

/// The ticks of one step as the modulator runs them: from the step's first tick, the level
/// changes recorded from `record_from` on (for `switching_rate_recent`), the loop filter reset
/// on every overload (the documented recovery, as ΔΣ hardware restarts from rest, so the state
/// never diverges).
struct Span<'a> {
    modulator: &'a mut Modulator,
    first: u64,
    record_from: usize,
    bound: f64,
    scratch: &'a mut ChangedAt,
    recent: &'a mut RecentChanges,
}

impl Span<'_> {
    /// Runs `count` ticks through `io`; the first overload (tick offset, |y|) if any.
    fn run<T: TickIo>(
        &mut self,
        count: usize,
        io: &mut T,
        totals: &mut Totals,
    ) -> Option<(usize, f64)> {
        let mut overload = None;
        let mut j = 0;
        while j < count {
            let end = (j + RUN_TICKS).min(count);
            let ran = self
                .modulator
                .run(j, end, io, totals, self.bound, self.scratch);
            // Tick 0 has no predecessor: not a change (its offset is 0 in the step from 0).
            let skip = (self.first == 0 && ran.recorded > 0 && self.scratch[0] == 0) as usize;
            let from = self.record_from as u64;
            self.recent
                .extend(self.first, &self.scratch[skip..ran.recorded], from);
            if let Some(ya) = ran.overload {
                self.modulator.reset();
                overload.get_or_insert((ran.next - 1, ya));
            }
            j = ran.next;
        }
        overload
    }
}

/// Block ports as a run's input and output: v_out_block first holds the normalized inputs
/// (v_ref_block / v_full_scale · scale, computed for the whole step in one vectorizable loop
/// before the ticks), and tick j replaces element j by its level in volts. UNIT: two levels,
/// scale = 1, where multiplying and dividing by it are exact no-ops (skipped).
struct BlockIo<'a, const UNIT: bool> {
    v_out: &'a mut [f64],
    v_full_scale: f64,
    scale: f64,
}

impl<const UNIT: bool> BlockIo<'_, UNIT> {
    /// The step's ticks through the block ports, (v_full_scale, scale) their units.
    fn run(
        v_ref: &[f64],
        v_out: &mut [f64],
        (v_full_scale, scale): (f64, f64),
        span: &mut Span,
        totals: &mut Totals,
    ) -> Option<(usize, f64)> {
        for (u, &x) in v_out.iter_mut().zip(v_ref) {
            *u = if UNIT {
                x / v_full_scale
            } else {
                x / v_full_scale * scale
            };
        }
        let count = v_ref.len().min(v_out.len());
        let mut io = BlockIo::<UNIT> {
            v_out,
            v_full_scale,
            scale,
        };
        span.run(count, &mut io, totals)
    }
}

impl<const UNIT: bool> TickIo for BlockIo<'_, UNIT> {
    fn ticks(&self) -> usize {
        self.v_out.len()
    }
    #[inline(always)]
    fn input(&self, j: usize) -> f64 {
        self.v_out[j]
    }
    #[inline(always)]
    fn output(&mut self, j: usize, q: f64) {
        self.v_out[j] = if UNIT {
            q * self.v_full_scale
        } else {
            q * self.v_full_scale / self.scale
        };
    }
}
