//! Pure math of the PwmModulator FMU (no FMI, no FFI, no `unsafe`): two-level carrier PWM of
//! one leg with a symmetric triangle carrier, the edges of each interval computed exactly.
//!
//! Time is measured in carrier half-periods from the first peak, y = 2·f_c·τ − φ/π
//! (τ = t − t_start, φ = `carrier_phase`): peaks (carrier +1) at even y, valleys (−1) at odd
//! y. Half-period k = ⌊y⌋ is falling for even k, rising for odd k; at the local position
//! s = y − k ∈ [0, 1) the carrier is 1 − 2s (falling) or −1 + 2s (rising).
//!
//! With the normalized reference u ∈ [−1, 1] the leg is high while u > carrier: in a falling
//! half it rises at s = (1 − u)/2, in a rising half it falls at s = (1 + u)/2, so a constant
//! u gives the duty cycle (1 + u)/2 and exactly two edges per carrier period for |u| < 1.
//! Each half-period starts from the comparator's level at its start (low at a peak unless
//! u = 1, high at a valley unless u = −1) and then allows at most one edge, in the direction
//! of the carrier's slope (as a PWM comparator latched by the carrier's peak and valley): a
//! reference held step by step, whose small jumps would otherwise make the comparator chatter
//! near a crossing, still gives one edge per half-period. For a reference constant over each
//! half-period (a DC reference, regular sampling) this is exactly the comparator u > carrier.

/// How the reference enters the comparison (the `sampling` selector).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// The reference as held over each interval (step or sub-interval) is compared with the
    /// carrier.
    Natural,
    /// The reference is sampled at each carrier peak and held for the period.
    RegularSymmetric,
    /// The reference is sampled at each peak and valley and held for the half-period.
    RegularAsymmetric,
}

impl Sampling {
    /// Whether the reference is sampled at the start of half-period `k`.
    fn samples_at(self, k: i64) -> bool {
        match self {
            Sampling::Natural => false,
            Sampling::RegularSymmetric => k.rem_euclid(2) == 0,
            Sampling::RegularAsymmetric => true,
        }
    }
}

/// How close, relative to the position, a position must be to a whole number of half-periods
/// to be taken as that peak or valley: the relative tolerance the FMUs apply to a master's
/// communication points (1e-9), so that a time the FMU takes as a step boundary is a peak if
/// the boundary is one. An edge of natural sampling moves by at most that much.
pub const PEAK_TOLERANCE: f64 = 1e-9;

/// The fastest carrier: the ΔΣ modulator's bound on its clock. Beyond it a step of
/// microseconds holds tens of thousands of edges, which no drive has.
pub const MAX_FREQUENCY: f64 = 1e10;

/// The triangle carrier, named as the FMI parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Carrier {
    /// f_c [Hz], finite and > 0.
    pub frequency: f64,
    /// φ [rad]: a peak at τ = φ/(2π·f_c) (until the first change of frequency).
    pub phase: f64,
    /// (τ₀, y₀) after the frequency changed at τ₀, where the carrier was at position y₀:
    /// it runs on from there, y(τ) = y₀ + 2·f_c·(τ − τ₀).
    pub anchor: Option<(f64, f64)>,
}

impl Carrier {
    /// The carrier of the parameters, never retuned.
    pub fn new(frequency: f64, phase: f64) -> Carrier {
        Carrier {
            frequency,
            phase,
            anchor: None,
        }
    }

    /// The frequency becomes `frequency` at τ₀ = `tau`, the position there kept (the
    /// carrier's value and the direction of its slope are continuous, as a VCO's; the
    /// half-period in progress finishes at the new rate).
    pub fn retune(&mut self, tau: f64, frequency: f64) {
        let y = self.position(tau);
        self.frequency = frequency;
        self.anchor = Some((tau, y));
    }

    /// `Err("<FMI variable name>: <reason>")`.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // refuses NaN too
    pub fn validate(&self) -> Result<(), String> {
        if !(self.frequency > 0.0 && self.frequency <= MAX_FREQUENCY) {
            return Err(format!(
                "carrier_frequency: must be > 0 and at most {MAX_FREQUENCY:e} Hz, got {}",
                self.frequency
            ));
        }
        if !self.phase.is_finite() {
            return Err(format!("carrier_phase: must be finite, got {}", self.phase));
        }
        Ok(())
    }

    /// y(τ) = 2·f_c·τ − φ/π, in half-periods since the first peak; within
    /// [`PEAK_TOLERANCE`] (relative) of a whole number, that number. A step boundary that is a
    /// carrier peak or valley in exact time lands a few ulp to either side of it in floating
    /// point, depending on how the master adds up its time (k·h or t += h); taken as the
    /// peak itself, the regular sample there belongs to the step that starts at it, and the
    /// step that ends at it takes none.
    pub fn position(&self, tau: f64) -> f64 {
        let y = match self.anchor {
            None => 2.0 * self.frequency * tau - self.phase / std::f64::consts::PI,
            Some((tau0, y0)) => y0 + 2.0 * self.frequency * (tau - tau0),
        };
        let whole = y.round();
        if (y - whole).abs() <= PEAK_TOLERANCE * y.abs().max(1.0) {
            whole
        } else {
            y
        }
    }

    /// The carrier at τ, in [−1, 1].
    pub fn value(&self, tau: f64) -> f64 {
        let y = self.position(tau);
        let k = y.floor();
        let s = y - k;
        if k.rem_euclid(2.0) == 0.0 {
            1.0 - 2.0 * s
        } else {
            -1.0 + 2.0 * s
        }
    }
}

/// The leg's state between intervals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// The level at the end of the last interval.
    pub high: bool,
    /// The half-period the last interval ended in.
    pub half: i64,
    /// The reference of the current half-period (regular sampling).
    pub sample: f64,
    /// Level changes since the start.
    pub switches: u64,
    /// No interval run yet: the first one starts the leg afresh from its own reference (the
    /// level at t_start is the one of the reference that holds from t_start), without an edge.
    pub fresh: bool,
}

/// The level at the start of a half-period, the comparator's (ties: high at a peak only for
/// u = 1, low at a valley only for u = −1, the levels of the half-period that follows).
fn reset_level(rising: bool, u: f64) -> bool {
    if rising {
        u > -1.0
    } else {
        u >= 1.0
    }
}

/// Where, in a half-period, the edge the carrier allows falls: the crossing u = carrier.
fn crossing(rising: bool, u: f64) -> f64 {
    if rising {
        (1.0 + u) / 2.0
    } else {
        (1.0 - u) / 2.0
    }
}

impl Leg {
    /// The leg at position `y` under the reference `u` (normalized), as it is just after `y`
    /// when `u` has held since the start of the half-period.
    pub fn new(y: f64, u: f64) -> Leg {
        let k = y.floor();
        let half = k as i64;
        let rising = half.rem_euclid(2) == 1;
        let s = y - k;
        let edge_passed = crossing(rising, u) < s;
        let reset = reset_level(rising, u);
        Leg {
            high: if edge_passed { !reset } else { reset },
            half,
            sample: u,
            switches: 0,
            fresh: true,
        }
    }

    /// The level in volts-free units: +1 high, −1 low.
    pub fn level(&self) -> f64 {
        if self.high {
            1.0
        } else {
            -1.0
        }
    }

    /// Runs the interval [ya, yb) (positions, ya ≤ yb) with the normalized reference `u` held
    /// over it; returns the mean level over the interval, in [−1, 1] (the level in force for
    /// an empty interval).
    pub fn run(&mut self, sampling: Sampling, ya: f64, yb: f64, u: f64) -> f64 {
        if self.fresh {
            *self = Leg {
                fresh: false,
                ..Leg::new(ya, u)
            };
        }
        let (mut high_time, mut total) = (0.0, 0.0);
        let mut k = ya.floor();
        while k < yb {
            let half = k as i64;
            let sa = (ya - k).max(0.0);
            let sb = (yb - k).min(1.0);
            k += 1.0;
            let length = sb - sa;
            total += length;
            if half < self.half {
                // An overlap of a rounding with the last interval, which has already entered
                // the next half-period: it continues there.
                if self.high {
                    high_time += length;
                }
                continue;
            }
            let rising = half.rem_euclid(2) == 1;
            if half > self.half {
                self.half = half;
                if sampling.samples_at(half) {
                    self.sample = u;
                }
                let ue = self.reference(sampling, u);
                let reset = reset_level(rising, ue);
                if reset != self.high {
                    // entering or leaving saturation: an edge at the peak or valley
                    self.high = reset;
                    self.switches += 1;
                }
            }
            let ue = self.reference(sampling, u);
            // the one edge of the half-period, rising's fall or falling's rise, if not yet
            let pending = self.high == rising;
            let q = sa.max(crossing(rising, ue));
            if pending && q < sb {
                high_time += if rising { q - sa } else { sb - q };
                self.high = !self.high;
                self.switches += 1;
            } else if self.high {
                high_time += length;
            }
        }
        if total > 0.0 {
            (2.0 * high_time - total) / total
        } else {
            self.level()
        }
    }

    fn reference(&self, sampling: Sampling, u: f64) -> f64 {
        if sampling == Sampling::Natural {
            u
        } else {
            self.sample
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLINGS: [Sampling; 3] = [
        Sampling::Natural,
        Sampling::RegularSymmetric,
        Sampling::RegularAsymmetric,
    ];

    /// Independent: the comparator u > carrier for u constant per half-period, integrated
    /// over [ya, yb) from its high intervals [2m + (1 − u)/2, 2m + 1 + (1 + u)/2) (the rise in
    /// the falling half of period m, the fall in the rising half that follows).
    fn high_time_dc(u: f64, ya: f64, yb: f64) -> f64 {
        let mut sum = 0.0;
        let m0 = (ya / 2.0).floor() as i64 - 1;
        let m1 = (yb / 2.0).ceil() as i64 + 1;
        for m in m0..=m1 {
            let a = 2.0 * m as f64 + (1.0 - u) / 2.0;
            let b = 2.0 * m as f64 + 1.0 + (1.0 + u) / 2.0;
            sum += (b.min(yb) - a.max(ya)).max(0.0);
        }
        sum
    }

    #[test]
    fn dc_gives_the_duty_cycle_over_whole_periods_and_two_edges_per_period() {
        for sampling in SAMPLINGS {
            for u in [-0.999, -0.73, -0.2, 0.0, 1e-9, 0.3, 0.5, 0.91, 0.999_999] {
                let mut leg = Leg::new(0.0, u);
                // 50 periods in one interval, then 50 more in steps of one period
                let m = leg.run(sampling, 0.0, 100.0, u);
                assert!((m - u).abs() <= 1e-14, "{sampling:?} u = {u}: {m}");
                for p in 50..100 {
                    let y = 2.0 * p as f64;
                    let m = leg.run(sampling, y, y + 2.0, u);
                    assert!((m - u).abs() <= 1e-14, "{sampling:?} u = {u}: {m}");
                }
                assert_eq!(leg.switches, 200, "{sampling:?} u = {u}");
            }
        }
    }

    #[test]
    fn saturated_references_never_switch() {
        for sampling in SAMPLINGS {
            for (u, level) in [(1.0, 1.0), (-1.0, -1.0)] {
                let mut leg = Leg::new(0.0, u);
                for i in 0..1000 {
                    let y = i as f64 * 0.37;
                    assert_eq!(leg.run(sampling, y, y + 0.37, u), level);
                }
                assert_eq!(leg.switches, 0);
            }
        }
    }

    #[test]
    fn fractional_steps_match_the_independent_integral() {
        for sampling in SAMPLINGS {
            for u in [-0.6, 0.0, 0.25, 0.8] {
                for (y0, dy) in [
                    (0.0, 0.37 * 2.0),
                    (-0.3, 1.3 * 2.0),
                    (5.1, 7.9 * 2.0),
                    (0.0, 0.013),
                ] {
                    let mut leg = Leg::new(y0, u);
                    let mut y = y0;
                    for _ in 0..300 {
                        let m = leg.run(sampling, y, y + dy, u);
                        let want = 2.0 * high_time_dc(u, y, y + dy) / dy - 1.0;
                        assert!(
                            (m - want).abs() <= 1e-12,
                            "{sampling:?} u {u} y {y}: {m} vs {want}"
                        );
                        y += dy;
                    }
                }
            }
        }
    }

    #[test]
    fn regular_sampling_takes_the_reference_at_the_peaks_or_also_at_the_valleys() {
        // steps of a quarter half-period, a different reference in each: the sample of a
        // half-period is the reference of the step starting at its peak (or valley)
        let u_of = |i: usize| ((i as f64) * 0.7).sin() * 0.9;
        for sampling in [Sampling::RegularSymmetric, Sampling::RegularAsymmetric] {
            let mut leg = Leg::new(0.0, u_of(0));
            for i in 0..400 {
                let ya = i as f64 * 0.25;
                let m = leg.run(sampling, ya, ya + 0.25, u_of(i));
                let k = (i / 4) as i64;
                let sampled_step = match sampling {
                    Sampling::RegularSymmetric => (k - k.rem_euclid(2)) as usize * 4,
                    _ => k as usize * 4,
                };
                let u = u_of(sampled_step);
                let want = 2.0 * high_time_dc(u, ya, ya + 0.25) / 0.25 - 1.0;
                assert!(
                    (m - want).abs() <= 1e-13,
                    "{sampling:?} step {i}: {m} vs {want}"
                );
            }
        }
    }

    #[test]
    fn a_held_staircase_switches_once_per_half_period() {
        // natural sampling of a slow sine held in steps of 1/50 half-period
        let mut leg = Leg::new(0.0, 0.0);
        let n = 50 * 2 * 100; // 100 periods
        for i in 0..n {
            let y = i as f64 / 50.0;
            let u = 0.9 * (2.0 * std::f64::consts::PI * y / 200.0).sin();
            leg.run(Sampling::Natural, y, y + 1.0 / 50.0, u);
        }
        assert_eq!(leg.switches, 200);
    }

    #[test]
    fn a_retuned_carrier_keeps_its_position_and_runs_at_the_new_frequency() {
        let mut c = Carrier::new(5000.0, 0.4);
        let tau0 = 37.0 * 0.37 / 5000.0;
        let (y0, v0) = (c.position(tau0), c.value(tau0));
        c.retune(tau0, 8000.0);
        assert_eq!((c.position(tau0), c.value(tau0)), (y0, v0));
        for dt in [1e-7, 3e-5, 1e-3] {
            let y = c.position(tau0 + dt);
            assert!((y - (y0 + 2.0 * 8000.0 * dt)).abs() <= 1e-12 * y.abs());
        }
        // A second change continues from the first one's carrier.
        let tau1 = tau0 + 2.5e-4;
        let y1 = c.position(tau1);
        c.retune(tau1, 2000.0);
        assert_eq!(c.position(tau1), y1);
        assert!((c.position(tau1 + 1e-3) - (y1 + 4.0)).abs() <= 1e-12 * y1);
    }

    /// A peak reached by adding up steps (30 000 × 10 µs at 5 kHz: y = 3000 within a few
    /// 1e-9) is the peak itself, the whole number; a point 1e-4 half-periods off a peak (far
    /// beyond the relative tolerance 1e-9) is not moved.
    #[test]
    fn a_boundary_within_rounding_of_a_peak_is_the_peak() {
        let c = Carrier::new(5000.0, 0.0);
        let tau = (0..30_000).fold(0.0, |t: f64, _| t + 1e-5);
        assert_ne!(2.0 * 5000.0 * tau, 3000.0, "the sum is not exact");
        assert_eq!(c.position(tau), 3000.0);
        assert_eq!(c.position(0.3 + 1e-8), 2.0 * 5000.0 * (0.3 + 1e-8));
        assert_eq!(c.position(-1e-300), 0.0);
    }

    /// An interval that starts a rounding before the half-period the leg has entered counts
    /// that overlap at the level in force. u = 0 is high on (4.5, 5.5) (the comparator:
    /// u above the carrier 1 − 2s falling, −1 + 2s rising); [4.9995, 6) after [0, 5.0005):
    /// high for 0.0005 + 0.5 of 1.0005.
    #[test]
    fn an_interval_reaching_back_into_the_last_half_period_counts_the_overlap() {
        let mut leg = Leg::new(0.0, 0.0);
        leg.run(Sampling::Natural, 0.0, 5.0005, 0.0);
        assert!(leg.high);
        let mean = leg.run(Sampling::Natural, 4.9995, 6.0, 0.0);
        let expected = (2.0 * 0.5005 - 1.0005) / 1.0005;
        assert!((mean - expected).abs() < 1e-12, "{mean} vs {expected}");
    }

    /// Entering and leaving saturation is an edge at the peak or valley, counted like any
    /// other. u = 0 switches once per half-period (rising at s = 1/2 of a falling half,
    /// falling at 1/2 of a rising one); u = 1 from y = 10 (a peak, the leg low) goes high there
    /// and stays; u = −1 from the peak at 14 goes low there and stays; u = 0 again from 18
    /// switches in each half-period as before.
    #[test]
    fn saturation_edges_at_peaks_are_counted() {
        let mut leg = Leg::new(0.0, 0.0);
        assert_eq!(leg.run(Sampling::Natural, 0.0, 10.0, 0.0), 0.0);
        assert_eq!((leg.switches, leg.high), (10, false));
        assert_eq!(leg.run(Sampling::Natural, 10.0, 14.0, 1.0), 1.0);
        assert_eq!((leg.switches, leg.high), (11, true));
        assert_eq!(leg.run(Sampling::Natural, 14.0, 18.0, -1.0), -1.0);
        assert_eq!((leg.switches, leg.high), (12, false));
        assert_eq!(leg.run(Sampling::Natural, 18.0, 20.0, 0.0), 0.0);
        assert_eq!(leg.switches, 14);
    }

    /// An empty interval has no mean: it reports the level in force.
    #[test]
    fn an_empty_interval_reports_the_level_in_force() {
        let mut leg = Leg::new(0.0, 0.0);
        leg.run(Sampling::Natural, 0.0, 0.75, 0.0);
        assert!(leg.high);
        assert_eq!(leg.run(Sampling::Natural, 0.75, 0.75, 0.0), 1.0);
        leg.run(Sampling::Natural, 0.75, 1.75, 0.0);
        assert_eq!(leg.run(Sampling::Natural, 1.75, 1.75, 0.0), -1.0);
    }

    #[test]
    fn the_carrier_has_its_peak_where_the_phase_puts_it() {
        let c = Carrier::new(5000.0, 0.9);
        let peak = 0.9 / (2.0 * std::f64::consts::PI * 5000.0);
        assert!((c.value(peak) - 1.0).abs() < 1e-12);
        assert!((c.value(peak + 1e-4) + 1.0).abs() < 1e-9);
        assert!((c.value(peak + 0.5e-4)).abs() < 1e-9);
        // the rising half: from −1 at the valley through 0 a quarter-period later to −1/2
        // an eighth of a period after the valley
        assert!((c.value(peak + 1.5e-4)).abs() < 1e-9);
        assert!((c.value(peak + 1.25e-4) + 0.5).abs() < 1e-9);
        assert!(Carrier::new(0.0, 0.0)
            .validate()
            .unwrap_err()
            .starts_with("carrier_frequency: "));
        assert!(Carrier::new(f64::NAN, 0.0)
            .validate()
            .unwrap_err()
            .starts_with("carrier_frequency: "));
        assert!(Carrier::new(f64::INFINITY, 0.0)
            .validate()
            .unwrap_err()
            .starts_with("carrier_frequency: "));
        assert!(Carrier::new(1.0, f64::NAN)
            .validate()
            .unwrap_err()
            .starts_with("carrier_phase: "));
    }
}
