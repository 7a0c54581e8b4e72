//! Which ticks of a clock a communication step holds. Tick k is at t_start + k/fs; a step
//! [t, t+h) holds the ticks from the first not yet run up to [`tick_end`] of its end, each
//! end identified with a tick when within [`TICK_TOLERANCE`] of a clock period of it, so that
//! a master's accumulated time (`t += h`) finds the same ticks as exact time. The step's
//! average of a level held between ticks is [`step_average`].

/// A tick at t_start + k/fs belongs to a step [t, t+h) when it is before t + h by more than
/// this fraction of a clock period: masters accumulate `t += h`, and after 10⁶ steps of
/// 10 µs the sum is off by ~1e-5 of a period (seen in the C-ABI test), growing with t.
pub const TICK_TOLERANCE: f64 = 1e-3;

/// A clock of frequency `fs` and the index of its next tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickClock {
    pub fs: f64,
    /// The first tick not yet run.
    pub next_tick: u64,
}

/// The ticks of one step: `first..end`, and the step's ends in clock periods since t_start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepTicks {
    pub x0: f64,
    pub x1: f64,
    pub first: u64,
    pub end: u64,
}

impl TickClock {
    pub fn new(fs: f64) -> TickClock {
        TickClock { fs, next_tick: 0 }
    }

    /// The ticks of the step from `t0` to `t1` (seconds since t_start).
    #[inline]
    pub fn step(&self, t0: f64, t1: f64) -> StepTicks {
        let x1 = t1 * self.fs;
        StepTicks {
            x0: t0 * self.fs,
            x1,
            first: self.next_tick,
            end: tick_end(x1),
        }
    }

    /// The time of tick `k`, in seconds since t_start.
    pub fn time_of(&self, k: u64) -> f64 {
        k as f64 / self.fs
    }
}

impl StepTicks {
    /// How many ticks the step holds.
    #[inline]
    pub fn count(&self) -> u64 {
        self.end.saturating_sub(self.first)
    }

    /// Whether the step starts on its first tick (within [`TICK_TOLERANCE`]).
    pub fn starts_on_tick(&self) -> bool {
        (self.x0 - self.first as f64).abs() < TICK_TOLERANCE
    }

    /// The step's average of a level: `level_before` until the first tick, then the ticks'
    /// levels (`sum` of them, `last` the last), over `ticks` ≥ 1 ticks run ([`step_average`]).
    pub fn average(&self, level_before: f64, sum: f64, last: f64, ticks: u64) -> f64 {
        step_average(
            level_before,
            sum,
            last,
            ticks,
            self.first as f64 - self.x0,
            self.x1 - self.end as f64,
        )
    }
}

/// Index of the first tick at or after the end of a step, `x` = (t + h − t_start)·fs: x
/// rounded to the nearest integer if within `TICK_TOLERANCE` of it, else ⌈x⌉; 0 for x ≤ 0.
///
/// Same values as `x.round()` / `x.ceil()`, without their libm calls (baseline x86-64 has no
/// SSE4.1 `roundsd`): this runs on every fmi2DoStep, and with one tick per step those calls
/// were ~10 % of the call (callgrind). For 0 < x < 9·10¹⁵ (2800 years at 100 kHz)
/// `x as i64` truncates, which is floor for x > 0; where `x + 0.5` rounds up across
/// an integer (x within an ulp below k + ½) both candidates are ½ away from x, so the
/// tolerance test fails for either and ⌈x⌉ is returned, as with `round()`.
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // x = NaN gives tick 0
pub fn tick_end(x: f64) -> u64 {
    if !(x > 0.0) {
        return 0;
    }
    if x >= 9.0e15 {
        // beyond 2⁵³ every f64 is an integer (and i64 would overflow at 2⁶³)
        return x as u64;
    }
    // i64, not u64: one instruction each way on x86-64
    let nearest = (x + 0.5) as i64;
    if (x - nearest as f64).abs() < TICK_TOLERANCE {
        return nearest as u64;
    }
    let floor = x as i64;
    (if (floor as f64) < x { floor + 1 } else { floor }) as u64
}

/// Time average of the level over one step that holds `ticks` ≥ 1 ticks, in clock periods:
/// `level_before` holds for `lead` (from the step start to its first tick), each tick's level
/// for one period up to the next tick, except the last tick's, which holds to the step end,
/// `tail` (≤ 0) short of a full period. `sum` is the sum of the tick levels, `last` the last
/// one. Offsets within `TICK_TOLERANCE` of a tick count as on it, as the tick
/// identification does, so whole-tick steps give the plain mean of their ticks.
pub fn step_average(
    level_before: f64,
    sum: f64,
    last: f64,
    ticks: u64,
    lead: f64,
    tail: f64,
) -> f64 {
    let snap = |d: f64| if d.abs() < TICK_TOLERANCE { 0.0 } else { d };
    let (lead, tail) = (snap(lead).max(0.0), snap(tail).min(0.0));
    if lead == 0.0 && tail == 0.0 {
        return sum / ticks as f64;
    }
    (level_before * lead + sum + last * tail) / (lead + ticks as f64 + tail)
}

#[cfg(test)]
mod tests {
    use super::{tick_end, TICK_TOLERANCE};

    /// The definition `tick_end` replaces.
    fn reference(x: f64) -> u64 {
        let nearest = x.round();
        let end = if (x - nearest).abs() < TICK_TOLERANCE {
            nearest
        } else {
            x.ceil()
        };
        end.max(0.0) as u64
    }

    #[test]
    fn tick_end_matches_round_and_ceil() {
        let mut xs = vec![
            0.0,
            -0.0,
            -1e-12,
            1e-12,
            -0.4,
            0.4,
            0.5,
            0.49999999999999994,
            f64::NAN,
            -1.0,
            1e15 + 0.3,
            8.99e15 + 0.5,
            9.0e15,
            9.0e15 + 2.0,
            1e17,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for k in [0u64, 1, 2, 7, 99_999, 100_000, 1 << 20, 123_456_789_012] {
            let kf = k as f64;
            for d in [
                0.0, 0.5, -0.5, 0.25, -0.25, 0.999, -0.999, 0.9991, 0.0009, -0.0009, 0.001, -0.001,
                1e-9, -1e-9,
            ] {
                xs.push(kf + d);
                xs.push(f64::from_bits((kf + d).to_bits().wrapping_add(1)));
                xs.push(f64::from_bits((kf + d).to_bits().wrapping_sub(1)));
            }
        }
        // accumulated communication points, as masters produce them
        let (mut t, h) = (0.0f64, 1e-5);
        for _ in 0..200_000 {
            t += h;
            xs.push(t * 100_000.0);
        }
        for x in xs {
            assert_eq!(tick_end(x), reference(x), "x = {x:e}");
        }
    }
}
