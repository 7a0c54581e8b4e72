//! A run of consecutive ticks of a [`Modulator`] with its statistics gathered in the same
//! loop: the sum of the levels, the level changes (and, optionally, at which ticks), the
//! largest |y| and the first tick beyond an overload bound. The loop is monomorphized per NTF
//! order and per input/output shape, so a tick costs its filter update and little else: no
//! order dispatch, no branch on the block shape, no queue push per change.

use crate::modulator::Modulator;

/// What the ticks of a run add up to, carried from run to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Totals {
    /// The last tick's level (NaN before the first tick ever: that tick counts as a change).
    pub last: f64,
    /// Sum of the levels.
    pub sum: f64,
    /// Ticks whose level differs from the one before.
    pub changes: u64,
    /// Largest |y| seen.
    pub y_peak: f64,
}

/// Where the ticks of a run take their normalized input and leave their level: tick `j` of a
/// step (0-based) reads `input(j)` and `output(j, q)` receives its level.
pub trait TickIo {
    /// How many ticks it holds (j < ticks()).
    fn ticks(&self) -> usize;
    fn input(&self, j: usize) -> f64;
    fn output(&mut self, j: usize, q: f64);
}

/// The most ticks one run takes: the length of the buffer of change offsets, a power of two
/// so that indexing it needs no bounds check.
pub const RUN_TICKS: usize = 4096;

/// The offsets of a run's level changes.
pub type ChangedAt = [u64; RUN_TICKS];

/// The same input on every tick, levels not kept (one value per step).
pub struct Held(pub f64);

impl TickIo for Held {
    fn ticks(&self) -> usize {
        usize::MAX
    }
    #[inline(always)]
    fn input(&self, _: usize) -> f64 {
        self.0
    }
    #[inline(always)]
    fn output(&mut self, _: usize, _: f64) {}
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunEnd {
    /// The index after the last tick run.
    pub next: usize,
    /// How many change offsets were written.
    pub recorded: usize,
    /// |y| of the last tick run if it exceeded the bound (the run stopped there).
    pub overload: Option<f64>,
}

impl Modulator {
    /// Runs ticks `from..to` (at most [`RUN_TICKS`], within `io`) of a step through `io`,
    /// adding them to `totals`, and writes the offsets j of the ticks whose level changed to
    /// `changed_at`, in order. Stops after the first tick whose |y| exceeds `bound` (that tick
    /// has run and is counted): the caller decides the recovery.
    pub fn run<T: TickIo>(
        &mut self,
        from: usize,
        to: usize,
        io: &mut T,
        totals: &mut Totals,
        bound: f64,
        changed_at: &mut ChangedAt,
    ) -> RunEnd {
        assert!(
            to.saturating_sub(from) <= RUN_TICKS && to <= io.ticks(),
            "run of ticks out of range"
        );
        let binary = self.is_binary_undithered();
        let fir = binary && self.is_fir();
        macro_rules! dispatch {
            ($($k:literal)*) => {
                match (self.order(), binary, fir) {
                    $(($k, false, _) => self.run_kernel::<$k, false, false, T>(from, to, io, totals, bound, changed_at),)*
                    $(($k, true, false) => self.run_kernel::<$k, false, true, T>(from, to, io, totals, bound, changed_at),)*
                    $(($k, true, true) => self.run_kernel::<$k, true, true, T>(from, to, io, totals, bound, changed_at),)*
                    _ => run_loop(from, to, io, totals, bound, changed_at, |u| self.step_any_order(u)),
                }
            };
        }
        dispatch!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    }

    #[inline(never)]
    fn run_kernel<const N: usize, const FIR: bool, const BINARY: bool, T: TickIo>(
        &mut self,
        from: usize,
        to: usize,
        io: &mut T,
        totals: &mut Totals,
        bound: f64,
        changed_at: &mut ChangedAt,
    ) -> RunEnd {
        self.with_kernel::<N, FIR, BINARY, _>(|k| {
            run_loop(from, to, io, totals, bound, changed_at, |u| k.tick(u))
        })
    }
}

/// The loop of [`Modulator::run`] around one tick `tick(u) -> (q, y)`; the totals live in
/// registers and are written back once.
#[inline(always)]
fn run_loop<T: TickIo>(
    from: usize,
    to: usize,
    io: &mut T,
    totals: &mut Totals,
    bound: f64,
    changed_at: &mut ChangedAt,
    mut tick: impl FnMut(f64) -> (f64, f64),
) -> RunEnd {
    let Totals {
        mut last,
        mut sum,
        mut changes,
        mut y_peak,
    } = *totals;
    let mut recorded = 0usize;
    let mut end = RunEnd {
        next: to.max(from),
        recorded: 0,
        overload: None,
    };
    for j in from..to {
        let (q, y) = tick(io.input(j));
        io.output(j, q);
        let changed = q != last;
        // Written every tick, kept only where the level changed: no branch on the bitstream,
        // which is noise to a branch predictor. (recorded < RUN_TICKS: the modulo is a mask.)
        changed_at[recorded % RUN_TICKS] = j as u64;
        recorded += changed as usize;
        changes += changed as u64;
        last = q;
        sum += q;
        let ya = y.abs();
        y_peak = if ya > y_peak { ya } else { y_peak };
        if ya > bound {
            end.next = j + 1;
            end.overload = Some(ya);
            break;
        }
    }
    *totals = Totals {
        last,
        sum,
        changes,
        y_peak,
    };
    end.recorded = recorded;
    end
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delsig::synthesize_ntf;

    /// A block of inputs and the levels written back.
    struct Block<'a> {
        u: &'a [f64],
        q: Vec<f64>,
    }

    impl TickIo for Block<'_> {
        fn ticks(&self) -> usize {
            self.u.len()
        }
        fn input(&self, j: usize) -> f64 {
            self.u[j]
        }
        fn output(&mut self, j: usize, q: f64) {
            self.q[j] = q;
        }
    }

    fn designs() -> Vec<(Vec<f64>, Vec<f64>, u32, f64)> {
        let (b, a) = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap().to_ba();
        let mut long = vec![0.0; 19];
        long[0] = 1.0;
        long[18] = -0.5;
        vec![
            (b.clone(), a.clone(), 2, 0.0),
            (b.clone(), a.clone(), 5, 0.0),
            (b, a, 2, 0.05),
            (vec![1.0, -1.0], vec![1.0], 2, 0.0),
            (long, vec![1.0], 3, 0.0),
        ]
    }

    #[test]
    fn a_run_equals_its_ticks_one_by_one() {
        for (b, a, levels, dither) in designs() {
            let u: Vec<f64> = (0..1234 + RUN_TICKS)
                .map(|k| 0.6 * (levels - 1) as f64 * (k as f64 * 0.003).sin())
                .collect();
            let mut one = Modulator::new(&b, &a, levels, dither, 7).unwrap();
            let mut run = one.clone();
            let (mut last, mut sum, mut changes, mut peak) = (f64::NAN, 0.0, 0u64, 0.0f64);
            let mut at = Vec::new();
            let mut qs = Vec::new();
            for (j, &x) in u.iter().enumerate() {
                let (q, y) = one.tick(x);
                if q != last {
                    changes += 1;
                    at.push(j as u64);
                }
                last = q;
                sum += q;
                peak = peak.max(y.abs());
                qs.push(q);
            }
            let mut io = Block {
                u: &u,
                q: vec![0.0; u.len()],
            };
            let mut totals = Totals {
                last: f64::NAN,
                sum: 0.0,
                changes: 0,
                y_peak: 0.0,
            };
            let mut buf = [0u64; RUN_TICKS];
            let mut recorded = Vec::new();
            // in two runs, as a step split by an overload would be
            let e1 = run.run(0, 1234, &mut io, &mut totals, f64::INFINITY, &mut buf);
            recorded.extend_from_slice(&buf[..e1.recorded]);
            let e2 = run.run(1234, u.len(), &mut io, &mut totals, f64::INFINITY, &mut buf);
            recorded.extend_from_slice(&buf[..e2.recorded]);
            assert_eq!(
                (e1.next, e2.next, e1.overload, e2.overload),
                (1234, u.len(), None, None)
            );
            assert_eq!(io.q, qs, "order {}", b.len());
            assert_eq!(recorded, at);
            assert_eq!(
                (totals.sum, totals.changes, totals.y_peak),
                (sum, changes, peak)
            );
            assert_eq!(totals.last.to_bits(), last.to_bits());
            assert_eq!(run.state(), one.state());
        }
    }

    #[test]
    fn a_run_stops_after_the_first_tick_beyond_the_bound() {
        let (b, a) = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap().to_ba();
        let mut m = Modulator::new(&b, &a, 2, 0.0, 1).unwrap();
        let mut reference = m.clone();
        let bound = 1.5;
        let first_beyond = (0..RUN_TICKS)
            .position(|_| reference.tick(0.9).1.abs() > bound)
            .expect("the loop goes beyond the bound within one run");
        let mut totals = Totals {
            last: 1.0,
            sum: 0.0,
            changes: 0,
            y_peak: 0.0,
        };
        let end = m.run(
            0,
            RUN_TICKS,
            &mut Held(0.9),
            &mut totals,
            bound,
            &mut [0; RUN_TICKS],
        );
        assert_eq!(end.next, first_beyond + 1);
        assert!(end.overload.unwrap() > bound && end.overload == Some(totals.y_peak));
        assert_eq!(m.state(), reference.state());
    }
}

#[cfg(test)]
mod bench {
    use super::*;

    struct Scaled<'a> {
        v: &'a [f64],
        out: Vec<f64>,
        vfs: f64,
    }

    impl TickIo for Scaled<'_> {
        fn ticks(&self) -> usize {
            self.v.len().min(self.out.len())
        }
        #[inline(always)]
        fn input(&self, j: usize) -> f64 {
            self.v[j] / self.vfs
        }
        #[inline(always)]
        fn output(&mut self, j: usize, q: f64) {
            self.out[j] = q * self.vfs;
        }
    }
    use crate::delsig::synthesize_ntf;

    /// ns per tick of `run` over 10⁵-tick spans with a held input (the FMU's long doStep).
    #[test]
    #[ignore]
    fn bench_run() {
        let (b, a) = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap().to_ba();
        let mut impulse = [0.0; 9];
        impulse[0] = 1.0;
        let mut fir = vec![0.0; 9];
        // the first 9 impulse-response samples of the DELSIG NTF, as an FIR NTF
        for k in 0..9 {
            let mut acc = impulse[k];
            for i in 1..b.len().min(k + 1) {
                acc += b[i] * impulse[k - i];
            }
            for i in 1..a.len().min(k + 1) {
                acc -= a[i] * fir[k - i];
            }
            fir[k] = acc;
        }
        let mut buf = [0u64; RUN_TICKS];
        for (name, b, a) in [("DELSIG 4", b, a), ("FIR 8", fir, vec![1.0])] {
            let mut m = Modulator::new(&b, &a, 2, 0.0, 1).unwrap();
            let mut totals = Totals {
                last: 1.0,
                sum: 0.0,
                changes: 0,
                y_peak: 0.0,
            };
            let mut best = f64::INFINITY;
            for rep in 0..200 {
                let u = 0.5 * (rep as f64 * 0.1).sin();
                let t0 = std::time::Instant::now();
                for _ in 0..25 {
                    std::hint::black_box(m.run(
                        0,
                        4000,
                        &mut Held(u),
                        &mut totals,
                        100.0,
                        &mut buf,
                    ));
                }
                best = best.min(t0.elapsed().as_secs_f64() * 1e9 / 1e5);
            }
            eprintln!("{name}: {best:.2} ns/tick (best of 200 runs of 10⁵ ticks)");
            let u: Vec<f64> = (0..4000).map(|k| 0.6 * (k as f64 * 0.0314).sin()).collect();
            let mut io = Scaled {
                v: &u,
                out: vec![0.0; 4000],
                vfs: 320.0,
            };
            let mut best = f64::INFINITY;
            for _ in 0..200 {
                let t0 = std::time::Instant::now();
                for _ in 0..25 {
                    std::hint::black_box(m.run(0, 4000, &mut io, &mut totals, 100.0, &mut buf));
                }
                best = best.min(t0.elapsed().as_secs_f64() * 1e9 / 1e5);
            }
            eprintln!("{name}, block input/output: {best:.2} ns/tick");
        }
    }
}
