//! Pure math of the ThreePhaseSource FMU (no FMI, no FFI, no `unsafe`): a balanced
//! three-phase voltage whose amplitude and frequency optionally ramp up linearly from zero, the
//! soft start of a V/f drive (a motor started at full voltage and frequency draws several
//! times its rated current).
//!
//! Everything is a function of τ = t − t_start alone, so the FMU needs no integrator and no
//! state: the value at a communication point does not depend on the steps that led there.

use std::f64::consts::PI;

/// Displacement of phases b and c behind phase a.
const TWO_PI_OVER_3: f64 = 2.0 * PI / 3.0;

/// The source's parameters, named as the FMI variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waveform {
    /// Peak phase voltage once the ramp is over [V].
    pub amplitude: f64,
    /// Electrical frequency once the ramp is over [Hz].
    pub frequency: f64,
    /// Angle of phase a at the start [rad].
    pub phase: f64,
    /// Duration T of the soft start [s]; 0 means none.
    pub ramp_time: f64,
}

impl Waveform {
    /// The checks of the FMU's `calculate`: `Err("<FMI variable name>: <reason>")`.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            ("amplitude", self.amplitude),
            ("frequency", self.frequency),
            ("phase", self.phase),
            ("ramp_time", self.ramp_time),
        ];
        for (name, x) in all {
            if !x.is_finite() {
                return Err(format!("{name}: must be finite, got {x}"));
            }
        }
        // A negative amplitude or frequency is only a phase shift or a reversed sequence,
        // better expressed by `phase` or by swapping two phases: reject it as a likely typo.
        for (name, x) in [all[0], all[1], all[3]] {
            if x < 0.0 {
                return Err(format!("{name}: must be >= 0, got {x}"));
            }
        }
        Ok(())
    }

    /// Fraction of the final amplitude and frequency reached at τ: min(τ/T, 1) with a ramp
    /// (0 before the start: a soft-started source is off until then), 1 without.
    pub fn ramp(&self, tau: f64) -> f64 {
        if self.ramp_time > 0.0 {
            (tau / self.ramp_time).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Instantaneous amplitude A(τ) [V].
    pub fn envelope(&self, tau: f64) -> f64 {
        self.amplitude * self.ramp(tau)
    }

    /// Instantaneous frequency f(τ) [Hz].
    pub fn instantaneous_frequency(&self, tau: f64) -> f64 {
        self.frequency * self.ramp(tau)
    }

    /// θ(τ)/2π, the electrical angle in revolutions: the integral of f(τ) from 0, so the
    /// angle stays continuous (and smooth) through the end of the ramp,
    /// f·τ²/(2T) for τ < T and f·(τ − T/2) after.
    pub fn revolutions(&self, tau: f64) -> f64 {
        let t_r = self.ramp_time;
        if t_r > 0.0 && tau < t_r {
            let tau = tau.max(0.0);
            self.frequency * tau * (tau / (2.0 * t_r))
        } else {
            // without a ramp t_r = 0 and this is exactly f·τ
            self.frequency * (tau - t_r / 2.0)
        }
    }

    /// θ(τ) [rad], not reduced to a period.
    pub fn angle(&self, tau: f64) -> f64 {
        2.0 * PI * self.revolutions(tau)
    }

    /// Phase a's angle θ(τ) + phase, whole revolutions removed. Dropping them before scaling
    /// by 2π (n − round(n) is exact) leaves only the rounding of n itself in the angle: phase
    /// and the ±2π/3 offsets are added to a number in [−π, π] rather than to θ, which after
    /// 10⁴ s at 50 Hz is about 3·10⁶ rad.
    pub fn phase_a_angle(&self, tau: f64) -> f64 {
        let n = self.revolutions(tau);
        2.0 * PI * (n - n.round()) + self.phase
    }

    /// [v_a, v_b, v_c] = A(τ)·cos(θ(τ) + phase − k·2π/3), k = 0, 1, 2.
    pub fn voltages(&self, tau: f64) -> [f64; 3] {
        let base = self.phase_a_angle(tau);
        let a = self.envelope(tau);
        [0.0, 1.0, 2.0].map(|k| a * (base - k * TWO_PI_OVER_3).cos())
    }

    /// dA/dτ: amplitude/T on the ramp [0, T), 0 from T on and before the start (after τ at
    /// the kinks, what holds over a step that starts there).
    pub fn envelope_slope(&self, tau: f64) -> f64 {
        let t_r = self.ramp_time;
        if t_r > 0.0 && (0.0..t_r).contains(&tau) {
            self.amplitude / t_r
        } else {
            0.0
        }
    }
}

impl Waveform {
    /// d/dτ of [`Waveform::voltages`]: A′·cos(·) − A·θ′·sin(·), θ′ = 2π·f(τ). At the ramp's
    /// ends, where A and f have kinks, the derivative after τ (what holds over a step that
    /// starts there): A′ = amplitude/T on [0, T), 0 from T on and before the start.
    pub fn voltage_derivatives(&self, tau: f64) -> [f64; 3] {
        let slope = self.envelope_slope(tau);
        let base = self.phase_a_angle(tau);
        let (a, w) = (
            self.envelope(tau),
            2.0 * PI * self.instantaneous_frequency(tau),
        );
        [0.0, 1.0, 2.0].map(|k| {
            let x = base - k * TWO_PI_OVER_3;
            slope * x.cos() - a * w * x.sin()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Far from the start the angle keeps its precision: at 1 Hz and τ = 12 345 678.25 s
    /// (n = f·τ exact, a quarter revolution past a whole one) phase a is at π/2 to the last
    /// bits, the others at π/2 ∓ 2π/3 — not within the 3e-8 rad of an angle of 7.8e7 rad.
    #[test]
    fn whole_revolutions_are_dropped_before_the_angle_is_scaled() {
        let w = Waveform {
            amplitude: 300.0,
            frequency: 1.0,
            phase: 0.0,
            ramp_time: 0.0,
        };
        let v = w.voltages(12_345_678.25);
        let pi = std::f64::consts::PI;
        let expected = [
            0.0,
            300.0 * (pi / 2.0 - 2.0 * pi / 3.0).cos(),
            300.0 * (pi / 2.0 - 4.0 * pi / 3.0).cos(),
        ];
        for k in 0..3 {
            assert!(
                (v[k] - expected[k]).abs() < 1e-12 * 300.0,
                "phase {k}: {} vs {}",
                v[k],
                expected[k]
            );
        }
    }

    #[test]
    fn voltage_derivatives_equal_differences_of_the_voltages() {
        // within the ramp, after it, and from the ramp's end on (one-sided there)
        let w = source(0.2);
        for tau in [0.013, 0.1, 0.2, 0.35, 1.7] {
            let d = w.voltage_derivatives(tau);
            let dt = 1e-7;
            let ahead = |k: f64| w.voltages(tau + k * dt);
            let (v0, v1, v2) = (ahead(0.0), ahead(1.0), ahead(2.0));
            for p in 0..3 {
                let fd = (-3.0 * v0[p] + 4.0 * v1[p] - v2[p]) / (2.0 * dt);
                let scale = w.amplitude * 2.0 * PI * w.frequency;
                assert!(
                    (d[p] - fd).abs() < 1e-6 * scale,
                    "tau {tau}, phase {p}: {} against {fd}",
                    d[p]
                );
            }
        }
        assert_eq!(w.voltage_derivatives(-0.1), [0.0; 3]);
    }

    fn source(ramp_time: f64) -> Waveform {
        Waveform {
            amplitude: 192.0,
            frequency: 50.0,
            phase: 0.3,
            ramp_time,
        }
    }

    fn close(x: f64, y: f64, tol: f64) -> bool {
        (x - y).abs() <= tol
    }

    #[test]
    fn without_a_ramp_it_is_the_plain_balanced_cosine() {
        let w = source(0.0);
        // τ up to 1.2 s: θ < 400 rad, so the naive reference is itself good to ~1e-13 rad
        for i in 0..10_000 {
            let tau = i as f64 * 1.234_567e-4;
            let v = w.voltages(tau);
            for (k, vk) in v.iter().enumerate() {
                let x = 2.0 * PI * 50.0 * tau + 0.3 - k as f64 * 2.0 * PI / 3.0;
                assert!(
                    close(*vk, 192.0 * x.cos(), 1e-12 * 192.0),
                    "tau = {tau}, k = {k}"
                );
            }
        }
        assert_eq!(w.voltages(0.0)[0], 192.0 * 0.3f64.cos());
    }

    #[test]
    fn the_ramp_follows_its_closed_form() {
        let w = source(0.2);
        for tau in [0.0, 0.01, 0.05, 0.1, 0.15, 0.199] {
            assert!(close(w.envelope(tau), 192.0 * tau / 0.2, 1e-12));
            let theta = 2.0 * PI * 50.0 * tau * tau / (2.0 * 0.2);
            assert!(close(w.angle(tau), theta, 1e-12 * theta.max(1.0)));
        }
        for tau in [0.2, 0.3, 1.0, 10.0] {
            assert_eq!(w.envelope(tau), 192.0);
            let theta = 2.0 * PI * 50.0 * (tau - 0.1);
            assert!(close(w.angle(tau), theta, 1e-12 * theta));
        }
        // a soft-started source is off before and at its start
        assert_eq!(w.voltages(0.0), [0.0; 3]);
        assert_eq!(w.voltages(-1.0), [0.0; 3]);
    }

    #[test]
    fn amplitude_angle_and_voltages_are_continuous_at_the_end_of_the_ramp() {
        for t_r in [1e-3, 0.2, 3.0] {
            let w = source(t_r);
            // both branches give f·T/2 revolutions and the full amplitude at τ = T
            assert!(close(
                w.revolutions(t_r),
                50.0 * t_r / 2.0,
                1e-15 * 50.0 * t_r
            ));
            let ramp_branch = w.frequency * t_r * (t_r / (2.0 * t_r));
            assert!(close(ramp_branch, w.revolutions(t_r), 1e-15 * 50.0 * t_r));
            assert_eq!(w.envelope(t_r), 192.0);
            // approaching T from both sides the values change at most by slope × distance
            let d = t_r * 1e-12;
            let (before, after) = (t_r - d, t_r + d);
            let slope_v = 192.0 * (2.0 * PI * 50.0 + 1.0 / t_r); // |dv/dτ| ≤ A·θ' + A'
            assert!(close(
                w.revolutions(before),
                w.revolutions(after),
                50.0 * 2.0 * d + 1e-15 * 50.0 * t_r
            ));
            assert!(close(
                w.envelope(before),
                w.envelope(after),
                192.0 / t_r * 2.0 * d + 1e-13
            ));
            for (a, b) in w.voltages(before).iter().zip(w.voltages(after)) {
                assert!(
                    close(*a, b, slope_v * 2.0 * d + 1e-12 * 192.0),
                    "T = {t_r}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn the_angle_derivative_is_two_pi_times_the_instantaneous_frequency() {
        let t_r = 0.2;
        let w = source(t_r);
        let d = 1e-6;
        for i in 0..=400 {
            let tau = i as f64 * 0.001; // through 0, the ramp, its end (i = 200) and beyond
            let numeric =
                (w.angle(tau + d) - w.angle((tau - d).max(0.0))) / (tau + d - (tau - d).max(0.0));
            let exact = 2.0 * PI * w.instantaneous_frequency(tau);
            // central differences are exact for the quadratic and linear pieces; the
            // one-sided difference at τ = 0 is off by π·f·d/T
            assert!(
                close(
                    numeric,
                    exact,
                    1e-6 * 2.0 * PI * 50.0 + 2.0 * PI * 50.0 * d / t_r
                ),
                "tau = {tau}: {numeric} vs {exact}"
            );
        }
        assert_eq!(w.instantaneous_frequency(0.1), 25.0);
        assert_eq!(w.instantaneous_frequency(0.5), 50.0);
    }

    #[test]
    fn the_phases_are_balanced() {
        for t_r in [0.0, 0.05] {
            let w = Waveform {
                amplitude: 320.0,
                frequency: 60.0,
                phase: -1.1,
                ramp_time: t_r,
            };
            for i in 0..5000 {
                let v = w.voltages(i as f64 * 7.3e-5);
                assert!((v[0] + v[1] + v[2]).abs() <= 1e-12 * 320.0);
            }
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let w = source(0.1);
        let cases = [
            (
                "amplitude",
                Waveform {
                    amplitude: -1.0,
                    ..w
                },
            ),
            (
                "amplitude",
                Waveform {
                    amplitude: f64::INFINITY,
                    ..w
                },
            ),
            (
                "amplitude",
                Waveform {
                    amplitude: -1e-300,
                    ..w
                },
            ),
            (
                "frequency",
                Waveform {
                    frequency: -50.0,
                    ..w
                },
            ),
            (
                "frequency",
                Waveform {
                    frequency: f64::NAN,
                    ..w
                },
            ),
            (
                "phase",
                Waveform {
                    phase: f64::NEG_INFINITY,
                    ..w
                },
            ),
            (
                "ramp_time",
                Waveform {
                    ramp_time: -0.1,
                    ..w
                },
            ),
            (
                "ramp_time",
                Waveform {
                    ramp_time: f64::NAN,
                    ..w
                },
            ),
        ];
        for (name, bad) in cases {
            let e = bad.validate().unwrap_err();
            assert!(e.starts_with(&format!("{name}: ")), "{e}");
        }
        let zero = Waveform {
            amplitude: 0.0,
            frequency: 0.0,
            phase: -7.0,
            ramp_time: 0.0,
        };
        assert_eq!(zero.validate(), Ok(()));
        assert_eq!(zero.voltages(1.0), [0.0; 3]);
    }
}
