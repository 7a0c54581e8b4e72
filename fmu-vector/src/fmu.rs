//! The VectorDeltaSigmaModulator as an FMI co-simulation model: the NTF is designed in
//! `calculate` by the method `ntf_design` selects (bound by `deltasigma_fmi::design`, designed
//! by `deltasigma::design`), the hexagonal loop (`deltasigma::vector`) runs the ticks of each
//! communication step ([`TickClock`] finds them), one [`Leg`] per phase keeps its statistics.

use deltasigma::clock::TickClock;
use deltasigma::design::{check_slip, DesignInputs};
use deltasigma::leg::{Leg, OverloadWatch, RecentChanges};
use deltasigma::run::RUN_TICKS;
use deltasigma::tf::C64;
use deltasigma::vector::{clarke, legs, nearest_vector, VectorModulator, ACTIVE_LENGTH};
use deltasigma::vector_run::{HeldVector, VectorIo, VectorTotals};
use deltasigma::{impulse_l1_norm, noise, Ntf};
use deltasigma_fmi::design::{
    check_tick_step, read_inputs, read_ntf, write_inputs, write_ntf, Design,
};
use fmi_export::{num, BlockPorts, CoSimModel, Context, StateReader, StateWriter};

use crate::md::{self, vr};

/// Largest clock (as the per-leg modulator's).
const MAX_FS: f64 = 1e10;

/// The leg voltages' value references, a to c: levels, step averages, reference inputs,
/// switch counts, block inputs, block outputs.
const LEVELS: [u32; 3] = [vr::V_A, vr::V_B, vr::V_C];
const AVERAGES: [u32; 3] = [vr::V_A_AVG, vr::V_B_AVG, vr::V_C_AVG];
const REFERENCES: [u32; 3] = [vr::V_A_REF, vr::V_B_REF, vr::V_C_REF];
const SWITCH_COUNTS: [u32; 3] = [vr::SWITCH_COUNT_A, vr::SWITCH_COUNT_B, vr::SWITCH_COUNT_C];
const REFERENCE_BLOCKS: [u32; 3] = [vr::V_A_REF_BLOCK, vr::V_B_REF_BLOCK, vr::V_C_REF_BLOCK];
const LEVEL_BLOCKS: [u32; 3] = [vr::V_A_BLOCK, vr::V_B_BLOCK, vr::V_C_BLOCK];

pub struct VectorDeltaSigmaModulator {
    // parameters (fs, the motor and eval_frequency live in `design`: designs depend on them)
    v_full_scale: f64,
    design: Design,
    dither: f64,
    seed: i32,
    switching_penalty: f64,
    lookahead: i32,
    // calculated parameters
    ntf_json: String,
    ntf_peak_gain: f64,
    // inputs and outputs
    v_ref: [f64; 3],
    v_avg: [f64; 3],
    // internal
    /// The NTF in force and the inputs it was designed from.
    ntf: Option<(DesignInputs, Ntf)>,
    modulator: Option<VectorModulator>,
    /// dither, seed and lookahead the modulator was built with.
    modulator_params: (f64, i32, i32),
    /// The loop filter's bound, peak and overload (`y_peak`, `stability_margin`, `overload`).
    watch: OverloadWatch,
    /// The first clock tick not yet run.
    next_tick: u64,
    /// The switching state in force (the last tick's; before the first tick the nearest
    /// vector to the initial references).
    state: u8,
    /// Per leg: its level (±1, the state's), its transitions since the start and those
    /// within `window` ticks (`switching_rate_recent`).
    legs: [Leg; 3],
    /// Simulated time since the start, to the end of the last step.
    elapsed: f64,
    /// FMI 3.0 block ports (N = samples_per_step elements): the references at each tick of a
    /// step and each tick's leg voltages (with N = 1: the references and the step averages).
    blocks: BlockPorts,
    /// The design parameters when the NTF in force was designed (a tunable one set since,
    /// that the design does not use, is reported as having no effect).
    applied: Design,
    /// The window of `switching_rate_recent` for (fs, eval_frequency), computed when they
    /// change, not per step.
    window: ((f64, f64), u64),
    /// Where a step's runs write the legs' changes (kept: no allocation per step).
    scratch: Box<ChangedTicks>,
}

impl VectorDeltaSigmaModulator {
    fn clock(&self) -> TickClock {
        TickClock {
            fs: self.design.ctx.fs,
            next_tick: self.next_tick,
        }
    }

    /// The references in units of the rail, as the loop's αβ input.
    fn reference(&self) -> C64 {
        let v = self.v_full_scale;
        clarke(self.v_ref.map(|x| x / v))
    }

    fn recent_window(&self) -> u64 {
        let d = &self.design.ctx;
        RecentChanges::window(d.fs, d.eval_frequency)
    }

    /// Transitions per leg and second: the three legs' changes / 3.
    fn switching_rate(&self) -> f64 {
        let total: u64 = self.legs.iter().map(|l| l.switch_count).sum();
        if self.elapsed > 0.0 {
            total as f64 / 3.0 / self.elapsed
        } else {
            0.0
        }
    }

    fn switching_rate_recent(&self) -> f64 {
        let fs = self.design.ctx.fs;
        let window = self.recent_window();
        let sum: f64 = self
            .legs
            .iter()
            .map(|l| l.recent.rate(fs, window, self.next_tick))
            .sum();
        sum / 3.0
    }

    /// The domains checked at initialization and between steps.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated tests also refuse NaN
    fn check_tunables(&self) -> Result<(), String> {
        if !(self.v_full_scale > 0.0) {
            return Err(format!(
                "v_full_scale: must be > 0, got {}",
                self.v_full_scale
            ));
        }
        if !(self.switching_penalty >= 0.0 && self.switching_penalty.is_finite()) {
            return Err(format!(
                "switching_penalty: must be a finite number >= 0, got {}",
                self.switching_penalty
            ));
        }
        check_slip(
            "design_slip",
            self.design.get_real(vr::DESIGN_SLIP).unwrap_or(f64::NAN),
        )
    }

    /// The parameters only initialization reads, in their domains.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // the negated tests also refuse NaN
    fn check_fixed(&self) -> Result<usize, String> {
        let d = &self.design.ctx;
        if !(d.fs > 0.0 && d.fs <= MAX_FS) {
            return Err(format!("fs: must be in (0, {MAX_FS:e}] Hz, got {}", d.fs));
        }
        if !(d.eval_frequency >= 0.0 && d.eval_frequency < d.fs / 2.0) {
            return Err(format!(
                "eval_frequency: must be in [0, fs/2), got {}",
                d.eval_frequency
            ));
        }
        let max = deltasigma::vector::MAX_LOOKAHEAD;
        usize::try_from(self.lookahead)
            .ok()
            .filter(|&d| d <= max)
            .ok_or_else(|| format!("lookahead: must be in 0..={max}, got {}", self.lookahead))
    }

    /// The calculated parameters that describe `ntf`, and the overload bound: with |u|
    /// within the hexagon (≤ 4/3) and every error within an active vector's length 4/3,
    /// |y| ≤ (4/3)·‖h‖₁; beyond it the loop has left its stable regime.
    fn describe(&mut self, ntf: &Ntf, peak: f64) {
        self.ntf_peak_gain = peak;
        self.ntf_json = ntf.to_json();
        self.watch.bound = ACTIVE_LENGTH * impulse_l1_norm(&ntf.b, &ntf.a);
    }

    /// Leg k's voltage in the state in force.
    fn level(&self, k: usize) -> f64 {
        self.legs[k].level * self.v_full_scale
    }
}

impl CoSimModel for VectorDeltaSigmaModulator {
    fmi_export::model_description!(md);

    fn new() -> Self {
        VectorDeltaSigmaModulator {
            v_full_scale: 0.0,
            design: Design::default(),
            dither: 0.0,
            seed: 0,
            switching_penalty: 0.0,
            lookahead: 0,
            ntf_json: String::new(),
            ntf_peak_gain: 0.0,
            v_ref: [0.0; 3],
            v_avg: [0.0; 3],
            ntf: None,
            modulator: None,
            modulator_params: (0.0, 0, 0),
            watch: OverloadWatch::default(),
            next_tick: 0,
            state: 0,
            legs: std::array::from_fn(|_| Leg::new(-1.0)),
            elapsed: 0.0,
            blocks: BlockPorts::new(md::BLOCKS.ports),
            applied: Design::default(),
            window: ((f64::NAN, f64::NAN), 0),
            scratch: Box::new([[0; RUN_TICKS]; 3]),
        }
    }

    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }

    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }

    fn get_real(&self, r: u32) -> f64 {
        if let Some(k) = REFERENCES.iter().position(|&v| v == r) {
            return self.v_ref[k];
        }
        if let Some(k) = LEVELS.iter().position(|&v| v == r) {
            return self.level(k);
        }
        if let Some(k) = AVERAGES.iter().position(|&v| v == r) {
            return self.v_avg[k];
        }
        match r {
            vr::V_FULL_SCALE => self.v_full_scale,
            vr::DITHER => self.dither,
            vr::SWITCHING_PENALTY => self.switching_penalty,
            vr::NTF_PEAK_GAIN => self.ntf_peak_gain,
            vr::V_CM_AVG => self.v_avg.iter().sum::<f64>() / 3.0,
            vr::Y_PEAK => self.watch.peak,
            vr::STABILITY_MARGIN => self.watch.margin(),
            vr::SWITCHING_RATE => self.switching_rate(),
            vr::SWITCHING_RATE_RECENT => self.switching_rate_recent(),
            _ => self.design.get_real(r).unwrap_or(f64::NAN),
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        if let Some(k) = REFERENCES.iter().position(|&v| v == r) {
            self.v_ref[k] = x;
        } else if let Some(k) = AVERAGES.iter().position(|&v| v == r) {
            self.v_avg[k] = x;
        } else {
            match r {
                vr::V_FULL_SCALE => self.v_full_scale = x,
                vr::DITHER => self.dither = x,
                vr::SWITCHING_PENALTY => self.switching_penalty = x,
                vr::NTF_PEAK_GAIN => self.ntf_peak_gain = x,
                vr::Y_PEAK => self.watch.peak = x,
                // the levels, v_cm_avg, stability_margin and the rates are derived
                _ => {
                    self.design.set_real(r, x);
                }
            }
        }
    }

    fn get_integer(&self, r: u32) -> i32 {
        let saturated = |n: u64| i32::try_from(n).unwrap_or(i32::MAX);
        if let Some(k) = SWITCH_COUNTS.iter().position(|&v| v == r) {
            return saturated(self.legs[k].switch_count);
        }
        match r {
            vr::SEED => self.seed,
            vr::LOOKAHEAD => self.lookahead,
            vr::STATE => self.state as i32,
            vr::SWITCH_COUNT => saturated(self.legs.iter().map(|l| l.switch_count).sum()),
            _ => self.design.get_integer(r).unwrap_or(0),
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) {
        match r {
            vr::SEED => self.seed = x,
            vr::LOOKAHEAD => self.lookahead = x,
            // state and the switch counts are restored from the internal state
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

    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        let lookahead = self.check_fixed()?;
        self.check_tunables()?;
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
        let mut m = VectorModulator::new(&ntf.b, &ntf.a, self.switching_penalty, lookahead)
            .map_err(|e| e.replace("ntf: ", "ntf_design: the NTF: "))?
            .with_dither(self.dither, self.seed)?;
        // Before the first tick the legs show the nearest vector to the initial references.
        self.state = nearest_vector(self.reference(), 0);
        m.start_at(self.state);
        self.modulator = Some(m);
        self.modulator_params = (self.dither, self.seed, self.lookahead);
        self.describe(&ntf, peak);
        self.v_avg = [0.0; 3];
        self.watch.peak = 0.0;
        self.watch.overloaded = false;
        self.next_tick = 0;
        self.legs = legs(self.state).map(Leg::new);
        self.elapsed = 0.0;
        for r in LEVEL_BLOCKS {
            self.blocks.get_mut(r).fill(0.0);
        }
        self.applied = self.design.clone();
        ctx.info(&format!(
            "NTF {}: peak gain {:.6}, overload bound |y| <= {:.4} (units of v_full_scale)",
            self.ntf_json, self.ntf_peak_gain, self.watch.bound
        ));
        Ok(())
    }

    /// Tunable parameters set between steps: `v_full_scale` (the loop runs in units of the
    /// rail: the new scale takes effect at the next tick with the memory kept; the levels in
    /// force follow at once), `switching_penalty` (from the next tick), `design_slip` (if the
    /// design in force is the motor-aware FIR, re-designed and in force from the next tick
    /// with the error memory of the old one). Nothing changes unless all succeed.
    fn tune(&mut self, ctx: &Context) -> Result<(), String> {
        self.check_tunables()?;
        let Some((designed, _)) = &self.ntf else {
            return Err("not initialized".into());
        };
        let inputs = self.design.inputs()?;
        let redesign = if *designed == inputs {
            if self.design != self.applied {
                ctx.warning(&format!(
                    "design_slip: set to {} between steps, but ntf_design = {} does not use it: no effect, the NTF in force stays",
                    num(self.design.get_real(vr::DESIGN_SLIP).unwrap_or(f64::NAN)),
                    inputs.method.name()
                ));
            }
            None
        } else {
            let t0 = std::time::Instant::now();
            let ntf = inputs.design()?;
            let peak = noise::peak_gain(&ntf.b, &ntf.a).0;
            let warning = inputs.check(&ntf, peak)?;
            Some((ntf, peak, warning, t0))
        };
        let lambda = self.switching_penalty;
        let Some(m) = self.modulator.as_mut() else {
            return Err("not initialized".into());
        };
        if let Some((ntf, peak, warning, t0)) = redesign {
            m.retarget(&ntf.b)?;
            m.set_switching_penalty(lambda)?;
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            self.describe(&ntf, peak);
            if let Some(w) = warning {
                ctx.warning(&w);
            }
            ctx.info(&format!(
                "NTF re-designed ({}) in {ms:.2} ms, in force from tick {}: peak gain {:.6}",
                inputs.method.summary(),
                self.next_tick,
                self.ntf_peak_gain
            ));
            self.ntf = Some((inputs, ntf));
        } else {
            m.set_switching_penalty(lambda)?;
        }
        self.applied = self.design.clone();
        Ok(())
    }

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
        let u_held = self.reference();
        let fs = self.design.ctx.fs;
        let step = self
            .clock()
            .step(t - ctx.start_time, t + h - ctx.start_time);
        let Some(m) = self.modulator.as_mut() else {
            return Err("not initialized".into());
        };
        let first = self.next_tick;
        let count = step.count() as usize;
        let v_full_scale = self.v_full_scale;
        let levels_before = self.legs.each_ref().map(|l| l.level);
        let mut totals = VectorTotals::new((first > 0).then_some(self.state), self.watch.peak);
        // Only the changes of the last `window` ticks can count for switching_rate_recent.
        let record_from = step.end.saturating_sub(window).saturating_sub(first) as usize;
        let block = self.blocks.samples() > 1;
        let [ra, rb, rc, la, lb, lc] = self.blocks.disjoint_mut([
            REFERENCE_BLOCKS[0],
            REFERENCE_BLOCKS[1],
            REFERENCE_BLOCKS[2],
            LEVEL_BLOCKS[0],
            LEVEL_BLOCKS[1],
            LEVEL_BLOCKS[2],
        ]);
        let mut span = Span {
            modulator: m,
            first,
            record_from,
            bound: self.watch.bound,
            scratch: &mut self.scratch,
            recent: self.legs.each_mut().map(|l| &mut l.recent),
        };
        let overload = if block {
            let levels = [&mut *la, &mut *lb, &mut *lc];
            let mut io = BlockIo::new([ra, rb, rc], levels, count, v_full_scale);
            span.run(count, &mut io, &mut totals)
        } else {
            span.run(count, &mut HeldVector(u_held), &mut totals)
        };
        self.next_tick = first + count as u64;
        if let Some((j, ya)) = overload {
            if !self.watch.overloaded {
                self.watch.overloaded = true;
                let v = if block {
                    [ra[j], rb[j], rc[j]]
                } else {
                    self.v_ref
                };
                ctx.warning(&format!(
                    "overload at t = {} s: |y| = {} exceeds the stability bound {:.3} (v_a_ref, v_b_ref, v_c_ref = {}, {}, {} V); the loop filter is reset on each overload",
                    num(ctx.start_time + (first + j as u64) as f64 / fs),
                    num(ya),
                    self.watch.bound,
                    num(v[0]),
                    num(v[1]),
                    num(v[2])
                ));
            }
        }
        for l in &mut self.legs {
            l.recent.trim(self.next_tick, window);
        }
        self.watch.peak = totals.y_peak;
        self.elapsed = t + h - ctx.start_time;
        let outputs = [la, lb, lc];
        if count == 0 {
            // No tick in the step: the state in force holds throughout.
            for k in 0..3 {
                self.v_avg[k] = levels_before[k] * v_full_scale;
                outputs[k][0] = self.v_avg[k];
            }
            return Ok(());
        }
        let state = totals.last.unwrap_or(self.state);
        self.state = state;
        let after = legs(state);
        for k in 0..3 {
            let leg = &mut self.legs[k];
            leg.switch_count += totals.changes[k];
            leg.level = after[k];
            self.v_avg[k] = step.average(levels_before[k], totals.sums[k], after[k], count as u64)
                * v_full_scale;
            if !block {
                outputs[k][0] = self.v_avg[k];
            }
        }
        Ok(())
    }

    fn save_state(&self, w: &mut StateWriter) {
        w.u64(self.next_tick);
        w.f64(self.watch.bound);
        w.i32(self.state as i32);
        w.f64(self.elapsed);
        for l in &self.legs {
            w.u64(l.switch_count);
            w.u64(l.recent.len() as u64);
            l.recent.iter().for_each(|&k| w.u64(k));
        }
        match (&self.ntf, &self.modulator) {
            (Some((inputs, ntf)), Some(m)) => {
                // What `calculate` built, with the parameters it built it from.
                w.bool(true);
                write_inputs(inputs, w);
                let (dither, seed, lookahead) = self.modulator_params;
                w.f64(dither);
                w.i32(seed);
                w.i32(lookahead);
                write_ntf(ntf, w);
                w.f64s(&m.dynamic_state());
            }
            _ => w.bool(false),
        }
    }

    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        let corrupt = |e: String| format!("FMU state corrupt: {e}");
        let next_tick = r.u64()?;
        let bound = r.f64()?;
        let state = r.i32()?;
        let state = u8::try_from(state)
            .ok()
            .filter(|&s| s < 8)
            .ok_or_else(|| corrupt(format!("state {state}")))?;
        let elapsed = r.f64()?;
        let mut counts: [(u64, RecentChanges); 3] = Default::default();
        for c in &mut counts {
            c.0 = r.u64()?;
            let n = r.u64()?;
            let mut ticks = Vec::new();
            for _ in 0..n {
                ticks.push(r.u64()?);
            }
            c.1 = RecentChanges::from_ticks(ticks);
        }
        let built = if r.bool()? {
            // The design is not redone: the saved coefficients are the design.
            let inputs = read_inputs(r)?;
            let (dither, seed, lookahead) = (r.f64()?, r.i32()?, r.i32()?);
            let ntf = read_ntf(r)?;
            let d = usize::try_from(lookahead)
                .map_err(|_| corrupt(format!("lookahead {lookahead}")))?;
            let mut m = VectorModulator::new(&ntf.b, &ntf.a, self.switching_penalty, d)
                .and_then(|m| m.with_dither(dither, seed))
                .map_err(corrupt)?;
            m.set_dynamic_state(&r.f64s()?).map_err(corrupt)?;
            Some((inputs, ntf, m, (dither, seed, lookahead)))
        } else {
            None
        };
        self.next_tick = next_tick;
        self.watch.bound = bound;
        self.state = state;
        self.elapsed = elapsed;
        let levels = legs(state);
        for (k, (count, recent)) in counts.into_iter().enumerate() {
            self.legs[k] = Leg {
                level: levels[k],
                switch_count: count,
                recent,
            };
        }
        if let Some((inputs, ntf, m, params)) = built {
            self.ntf = Some((inputs, ntf));
            self.modulator = Some(m);
            self.modulator_params = params;
        }
        self.applied = self.design.clone();
        Ok(())
    }
}

/// The ticks of one step in runs of at most [`RUN_TICKS`]: each run writes the offsets of
/// each leg's changes (from `record_from` on, for `switching_rate_recent`) into `scratch`
/// without a branch, appended to the legs' recent windows after it.
struct Span<'a> {
    modulator: &'a mut VectorModulator,
    first: u64,
    record_from: usize,
    bound: f64,
    scratch: &'a mut ChangedTicks,
    recent: [&'a mut RecentChanges; 3],
}

/// Per leg, the offsets of a run's changes.
type ChangedTicks = [[u64; RUN_TICKS]; 3];

impl Span<'_> {
    /// Runs `count` ticks through `io`; the first overload (tick offset, |y|) if any.
    fn run<T: VectorIo>(
        &mut self,
        count: usize,
        io: &mut T,
        totals: &mut VectorTotals,
    ) -> Option<(usize, f64)> {
        let mut overload = None;
        let mut j = 0;
        while j < count {
            let end = (j + RUN_TICKS).min(count);
            let mut n = [0usize; 3];
            let (scratch, record_from) = (&mut *self.scratch, self.record_from);
            let note = |jj: usize, changed: u8| {
                let counted = usize::from(jj >= record_from);
                for (k, (at, n)) in scratch.iter_mut().zip(&mut n).enumerate() {
                    // n ≤ the run's ticks before jj < RUN_TICKS: the mask elides the check
                    at[*n & (RUN_TICKS - 1)] = jj as u64;
                    *n += usize::from(changed >> k & 1) & counted;
                }
            };
            let ran = self.modulator.run(j, end, io, totals, self.bound, note);
            overload = overload.or(ran);
            for (r, (at, &n)) in self.recent.iter_mut().zip(self.scratch.iter().zip(&n)) {
                r.extend(self.first, &at[..n], 0);
            }
            j = end;
        }
        overload
    }
}

/// Block ports as a run's input and output: the level blocks of legs a and b first hold the
/// αβ references of the step's ticks (in units of the rail, computed for the whole step
/// before the ticks), and tick j replaces element j of all three by its legs' voltages.
struct BlockIo<'a> {
    levels: [&'a mut [f64]; 3],
    v_full_scale: f64,
}

impl<'a> BlockIo<'a> {
    fn new(
        references: [&[f64]; 3],
        levels: [&'a mut [f64]; 3],
        count: usize,
        v_full_scale: f64,
    ) -> BlockIo<'a> {
        let [la, lb, lc] = levels;
        let (la, lb, lc) = (&mut la[..count], &mut lb[..count], &mut lc[..count]);
        for j in 0..count {
            let u = clarke(references.map(|r| r[j] / v_full_scale));
            la[j] = u.re;
            lb[j] = u.im;
        }
        BlockIo {
            levels: [la, lb, lc],
            v_full_scale,
        }
    }
}

impl VectorIo for BlockIo<'_> {
    #[inline(always)]
    fn input(&self, j: usize) -> C64 {
        C64::new(self.levels[0][j], self.levels[1][j])
    }
    #[inline(always)]
    fn output(&mut self, j: usize, s: u8) {
        for (block, x) in self.levels.iter_mut().zip(legs(s)) {
            block[j] = x * self.v_full_scale;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_export::VarType;

    /// The design parameters sit at the per-leg FMU's value references, with its names,
    /// types and selector values: the design binding shared with it reaches the same
    /// variables.
    #[test]
    fn the_design_variables_are_the_per_leg_modulators() {
        use deltasigma_fmi::design::FIELDS;
        for (r, _) in FIELDS {
            let leg = deltasigma_fmi::md::VARIABLES
                .iter()
                .find(|v| v.vr == *r)
                .unwrap();
            let here = md::VARIABLES
                .iter()
                .find(|v| v.vr == *r)
                .unwrap_or_else(|| panic!("{}: not in the vector description", leg.name));
            assert_eq!((here.name, here.ty), (leg.name, leg.ty));
            assert_eq!(here.causality, leg.causality, "{}", leg.name);
            assert_eq!(here.variability, leg.variability, "{}", leg.name);
        }
        assert_eq!(
            [
                md::ntfdesign::DELSIG,
                md::ntfdesign::MOTOR_FIR,
                md::ntfdesign::CUSTOM
            ],
            [
                deltasigma_fmi::md::ntfdesign::DELSIG,
                deltasigma_fmi::md::ntfdesign::MOTOR_FIR,
                deltasigma_fmi::md::ntfdesign::CUSTOM
            ]
        );
        // and nothing else of the vector FMU is a design variable
        let owned = md::VARIABLES
            .iter()
            .filter(|v| FIELDS.iter().any(|(r, _)| *r == v.vr))
            .count();
        assert_eq!(owned, FIELDS.len());
        assert!(md::VARIABLES
            .iter()
            .all(|v| v.ty != VarType::String || [vr::NTF, vr::NTF_CUSTOM].contains(&v.vr)));
    }
}
