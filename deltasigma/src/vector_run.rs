//! A run of consecutive ticks of a [`VectorModulator`] with the statistics of its three legs
//! gathered in the same loop: the sums of the leg levels (the step's exact averages follow),
//! each leg's transitions, the largest |y| and the overloads, after each of which the loop
//! filter is reset (the recovery: the loop restarts from rest, so its state never diverges).

use crate::tf::C64;
use crate::vector::{legs, VectorModulator};

/// Where the ticks of a run take their reference and leave their state: tick `j` of a step
/// (0-based) reads `input(j)` (αβ, units of the rail) and `output(j, s)` receives its state.
pub trait VectorIo {
    fn input(&self, j: usize) -> C64;
    fn output(&mut self, j: usize, s: u8);
}

/// The same reference on every tick, states not kept (one value per step).
pub struct HeldVector(pub C64);

impl VectorIo for HeldVector {
    #[inline(always)]
    fn input(&self, _: usize) -> C64 {
        self.0
    }
    #[inline(always)]
    fn output(&mut self, _: usize, _: u8) {}
}

/// What the ticks of a run add up to, carried from run to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VectorTotals {
    /// The last tick's state; `None` before the first tick ever (which then changes nothing).
    pub last: Option<u8>,
    /// Per leg, the sum of its levels (±1).
    pub sums: [f64; 3],
    /// Per leg, the ticks at which it changed.
    pub changes: [u64; 3],
    /// Largest |y| seen.
    pub y_peak: f64,
}

impl VectorTotals {
    /// Totals of no tick yet, after the state `last` (None: no tick ever) and a peak so far.
    pub fn new(last: Option<u8>, y_peak: f64) -> VectorTotals {
        VectorTotals {
            last,
            sums: [0.0; 3],
            changes: [0; 3],
            y_peak,
        }
    }
}

impl VectorModulator {
    /// Runs ticks `from..to` through `io`, adding them to `totals`; `changed(j, legs)` is
    /// called for every tick that has a predecessor, `legs` a bit per leg that changed (0 for
    /// none: the caller records without a branch on it, which no predictor guesses). After a
    /// tick whose |y| exceeds `bound` the loop filter is reset; the first such tick and its |y|
    /// are returned.
    pub fn run<T: VectorIo>(
        &mut self,
        from: usize,
        to: usize,
        io: &mut T,
        totals: &mut VectorTotals,
        bound: f64,
        mut changed: impl FnMut(usize, u8),
    ) -> Option<(usize, f64)> {
        let mut overload = None;
        let (bound2, mut peak2) = (bound * bound, totals.y_peak * totals.y_peak);
        for j in from..to {
            let t = self.tick(io.input(j));
            io.output(j, t.state);
            let level = legs(t.state);
            for (sum, x) in totals.sums.iter_mut().zip(level) {
                *sum += x;
            }
            if let Some(prev) = totals.last {
                let m = prev ^ t.state;
                for (k, c) in totals.changes.iter_mut().enumerate() {
                    *c += (m >> k & 1) as u64;
                }
                changed(j, m);
            }
            totals.last = Some(t.state);
            // |y|² compared, the square root taken only for a new peak or an overload
            let y2 = t.y.norm_sqr();
            if y2 > peak2 {
                peak2 = y2;
                totals.y_peak = y2.sqrt();
            }
            if y2 > bound2 {
                self.reset();
                overload.get_or_insert((j, y2.sqrt()));
            }
        }
        overload
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delsig::synthesize_ntf;
    use crate::vector::{state_vector, transitions};

    struct Block<'a> {
        u: &'a [C64],
        states: Vec<u8>,
    }

    impl VectorIo for Block<'_> {
        fn input(&self, j: usize) -> C64 {
            self.u[j]
        }
        fn output(&mut self, j: usize, s: u8) {
            self.states[j] = s;
        }
    }

    /// A run is its ticks one by one, in one run or split in two: the states, the legs' sums
    /// and transitions, the changed ticks and the peak.
    #[test]
    fn a_run_is_its_ticks() {
        let (b, a) = synthesize_ntf(3, 32.0, 0, 1.5, 0.0).unwrap().to_ba();
        let u: Vec<C64> = (0..3000)
            .map(|k| C64::from_polar(0.8, 2.0 * std::f64::consts::PI * k as f64 / 700.0))
            .collect();
        let model = VectorModulator::new(&b, &a, 0.02, 1).unwrap();
        let mut one = model.clone();
        let (mut prev, mut sums, mut changes, mut peak) = (None::<u8>, [0.0; 3], [0u64; 3], 0.0);
        let mut states = Vec::new();
        for &x in &u {
            let t = one.tick(x);
            for k in 0..3 {
                sums[k] += crate::vector::legs(t.state)[k];
                if let Some(p) = prev {
                    changes[k] += ((p ^ t.state) >> k & 1) as u64;
                }
            }
            peak = f64::max(peak, t.y.norm());
            prev = Some(t.state);
            states.push(t.state);
        }
        for split in [3000, 1234] {
            let mut m = model.clone();
            let mut io = Block {
                u: &u,
                states: vec![9; u.len()],
            };
            let mut totals = VectorTotals::new(None, 0.0);
            let mut seen = Vec::new();
            let mut note = |j: usize, legs: u8| {
                if legs != 0 {
                    seen.push((j, legs))
                }
            };
            assert_eq!(m.run(0, split, &mut io, &mut totals, 1e9, &mut note), None);
            assert_eq!(
                m.run(split, u.len(), &mut io, &mut totals, 1e9, &mut note),
                None
            );
            assert_eq!(io.states, states);
            assert_eq!((totals.sums, totals.changes), (sums, changes));
            assert!((totals.y_peak - peak).abs() <= 1e-15 * peak);
            assert_eq!(m, one);
            let expected: Vec<(usize, u8)> = (1..states.len())
                .filter(|&j| states[j] != states[j - 1])
                .map(|j| (j, states[j] ^ states[j - 1]))
                .collect();
            assert_eq!(seen, expected);
            let total: u32 = expected
                .iter()
                .map(|&(j, _)| transitions(states[j - 1], states[j]))
                .sum();
            assert_eq!(changes.iter().sum::<u64>(), total as u64);
        }
    }

    /// Beyond the bound the loop is reset after the tick and the first overload reported.
    #[test]
    fn an_overload_resets_the_loop_and_is_reported_once() {
        let mut m = VectorModulator::new(&[1.0, -1.0], &[1.0], 0.0, 0).unwrap();
        // far outside the hexagon the integrator grows by |u| − 4/3 per tick
        let mut io = HeldVector(C64::new(3.0, 0.0));
        let mut totals = VectorTotals::new(Some(0), 0.0);
        let first = m.run(0, 50, &mut io, &mut totals, 10.0, |_, _| {});
        let (j, y) = first.unwrap();
        assert!(y > 10.0 && j > 3, "{j} {y}");
        assert!(totals.y_peak < 10.0 + 3.0, "{}", totals.y_peak);
        // every tick chose the active vector along +α (state 001): no transition after the first
        assert_eq!(m.state(), 1);
        assert_eq!(state_vector(1).im, 0.0);
        assert_eq!(totals.changes, [1, 0, 0]);
    }
}
