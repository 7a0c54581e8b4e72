//! Zero-sequence injection: the same v₀(τ) added to the three phase voltages. A star-connected
//! motor sees only the phase-to-phase voltages, which v₀ leaves unchanged; three carrier PWM
//! legs fed the injected references make space-vector PWM (min–max) or discontinuous PWM
//! (DPWM1), and the linear range of a two-level inverter grows from the rail to 2/√3 of it.

use crate::waveform::Waveform;

/// Which v₀, by the code of the FMU's `zero_sequence` parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ZeroSequence {
    /// v₀ = 0: the balanced cosines.
    None,
    /// v₀ = −(max + min)/2 of the three phases: SVPWM's centred zero vectors.
    MinMax,
    /// v₀ = −A(τ)·cos(3θₐ)/6: the one-sixth third harmonic (θₐ phase a's angle).
    ThirdHarmonic,
    /// The phase of largest magnitude clamped to the rail of its sign for the 60° around its
    /// peak: v₀ = ±rail − v_k.
    Dpwm1,
}

impl ZeroSequence {
    /// The FMU's code (0…3) or an error naming `zero_sequence`.
    pub fn from_code(code: i32) -> Result<ZeroSequence, String> {
        match code {
            0 => Ok(ZeroSequence::None),
            1 => Ok(ZeroSequence::MinMax),
            2 => Ok(ZeroSequence::ThirdHarmonic),
            3 => Ok(ZeroSequence::Dpwm1),
            _ => Err(format!(
                "zero_sequence: must be 0 (none), 1 (min_max, SVPWM), 2 (third_harmonic) or 3 (dpwm1), got {code}"
            )),
        }
    }

    pub fn code(self) -> i32 {
        self as i32
    }
}

/// v₀ for the phase voltages `v` of `w` at τ, the rail `rail` (used by DPWM1).
pub fn offset(kind: ZeroSequence, w: &Waveform, tau: f64, v: [f64; 3], rail: f64) -> f64 {
    match kind {
        ZeroSequence::None => 0.0,
        ZeroSequence::MinMax => -(v[argmax(v)] + v[argmin(v)]) / 2.0,
        ZeroSequence::ThirdHarmonic => -w.envelope(tau) * (3.0 * w.phase_a_angle(tau)).cos() / 6.0,
        ZeroSequence::Dpwm1 => clamped_phase(v).map_or(0.0, |k| rail.copysign(v[k]) - v[k]),
    }
}

/// dv₀/dτ, given the phases `v` and their derivatives `dv` at τ (after τ where v₀ has a kink:
/// the phases that are the largest, smallest or clamped one then).
pub fn offset_derivative(
    kind: ZeroSequence,
    w: &Waveform,
    tau: f64,
    v: [f64; 3],
    dv: [f64; 3],
) -> f64 {
    match kind {
        ZeroSequence::None => 0.0,
        ZeroSequence::MinMax => -(dv[top(v, dv)] + dv[bottom(v, dv)]) / 2.0,
        ZeroSequence::ThirdHarmonic => {
            let (a, slope) = (w.envelope(tau), w.envelope_slope(tau));
            let x = 3.0 * w.phase_a_angle(tau);
            let dx = 3.0 * 2.0 * std::f64::consts::PI * w.instantaneous_frequency(tau);
            -(slope * x.cos() - a * dx * x.sin()) / 6.0
        }
        ZeroSequence::Dpwm1 => {
            // of two phases of equal magnitude, the one whose magnitude grows is clamped next
            let k = top(
                v.map(f64::abs),
                std::array::from_fn(|k| dv[k] * v[k].signum()),
            );
            if v[k] != 0.0 {
                -dv[k]
            } else {
                0.0
            }
        }
    }
}

/// The phases with v₀ added.
pub fn inject(v: [f64; 3], v0: f64) -> [f64; 3] {
    v.map(|x| x + v0)
}

/// DPWM1's clamped phase: the one of largest magnitude (of equal ones the first), none while
/// all are 0 (no voltage yet, nothing to clamp).
fn clamped_phase(v: [f64; 3]) -> Option<usize> {
    let k = argmax(v.map(f64::abs));
    (v[k] != 0.0).then_some(k)
}

fn argmax(v: [f64; 3]) -> usize {
    (1..3).fold(0, |k, j| if v[j] > v[k] { j } else { k })
}

fn argmin(v: [f64; 3]) -> usize {
    (1..3).fold(0, |k, j| if v[j] < v[k] { j } else { k })
}

/// The largest phase just after τ: the largest v, of equal ones the one rising fastest.
fn top(v: [f64; 3], dv: [f64; 3]) -> usize {
    (1..3).fold(0, |k, j| if (v[j], dv[j]) > (v[k], dv[k]) { j } else { k })
}

/// The smallest phase just after τ: the smallest v, of equal ones the one falling fastest.
fn bottom(v: [f64; 3], dv: [f64; 3]) -> usize {
    (1..3).fold(0, |k, j| if (v[j], dv[j]) < (v[k], dv[k]) { j } else { k })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source() -> Waveform {
        Waveform {
            amplitude: 300.0,
            frequency: 50.0,
            phase: 0.4,
            ramp_time: 0.0,
        }
    }

    const KINDS: [ZeroSequence; 4] = [
        ZeroSequence::None,
        ZeroSequence::MinMax,
        ZeroSequence::ThirdHarmonic,
        ZeroSequence::Dpwm1,
    ];

    fn injected(kind: ZeroSequence, w: &Waveform, tau: f64, rail: f64) -> [f64; 3] {
        let v = w.voltages(tau);
        inject(v, offset(kind, w, tau, v, rail))
    }

    #[test]
    fn the_phase_to_phase_voltages_do_not_change() {
        let w = source();
        for k in 0..2000 {
            let tau = k as f64 * 1.3e-5;
            let v = w.voltages(tau);
            for kind in KINDS {
                let x = injected(kind, &w, tau, 320.0);
                for (p, q) in [(0, 1), (1, 2), (2, 0)] {
                    let d = (x[p] - x[q]) - (v[p] - v[q]);
                    assert!(d.abs() < 1e-12, "{kind:?} at {tau}: {d:e}");
                }
            }
        }
    }

    #[test]
    fn min_max_centres_the_phases_between_their_extremes() {
        let w = source();
        for k in 0..500 {
            let x = injected(ZeroSequence::MinMax, &w, k as f64 * 4.1e-5, 320.0);
            let (hi, lo) = (
                x.iter().cloned().fold(f64::MIN, f64::max),
                x.iter().cloned().fold(f64::MAX, f64::min),
            );
            assert!((hi + lo).abs() < 1e-12, "max + min = {}", hi + lo);
        }
    }

    /// The linear range: up to 2/√3 of the rail the injected phases stay within the rail (with
    /// min–max and the third harmonic exactly at the limit, the peak is the rail).
    #[test]
    fn the_linear_range_is_two_over_root_three_of_the_rail() {
        let rail = 320.0;
        let w = Waveform {
            amplitude: 2.0 / 3f64.sqrt() * rail,
            ..source()
        };
        for kind in [
            ZeroSequence::MinMax,
            ZeroSequence::ThirdHarmonic,
            ZeroSequence::Dpwm1,
        ] {
            let peak = (0..20_000)
                .map(|k| injected(kind, &w, k as f64 * 1e-6, rail))
                .flat_map(|x| x.map(f64::abs))
                .fold(0.0, f64::max);
            assert!(
                peak <= rail * (1.0 + 1e-9) && peak > rail * 0.999,
                "{kind:?}: peak {peak}"
            );
        }
        // without injection the same amplitude exceeds the rail by 2/√3
        let plain = (0..20_000)
            .map(|k| w.voltages(k as f64 * 1e-6)[0].abs())
            .fold(0.0, f64::max);
        assert!(plain > 1.15 * rail);
    }

    #[test]
    fn dpwm1_clamps_the_largest_phase_to_its_rail() {
        let w = source();
        let rail = 320.0;
        for k in 0..500 {
            let tau = k as f64 * 3.7e-5;
            let v = w.voltages(tau);
            let x = injected(ZeroSequence::Dpwm1, &w, tau, rail);
            let j = argmax(v.map(f64::abs));
            assert_eq!(x[j], rail.copysign(v[j]));
        }
        // no voltage, nothing clamped
        let off = Waveform {
            amplitude: 0.0,
            ..source()
        };
        assert_eq!(injected(ZeroSequence::Dpwm1, &off, 0.01, rail), [0.0; 3]);
    }

    /// Where two phases are equal, v₀'s slope is the one after τ: the phase that goes on to be
    /// the largest (smallest, clamped) is the one rising (falling, growing) faster — in either
    /// order of the phases.
    #[test]
    fn at_a_tie_the_slope_is_that_of_the_phase_that_takes_over() {
        let w = source();
        let d = |kind, v, dv| offset_derivative(kind, &w, 0.0, v, dv);
        let mm = ZeroSequence::MinMax;
        // a and b tied at the top, c the bottom: −(top′ + c′)/2 with top′ = 3
        assert_eq!(d(mm, [1.0, 1.0, -2.0], [3.0, -3.0, 0.0]), -1.5);
        assert_eq!(d(mm, [1.0, 1.0, -2.0], [-3.0, 3.0, 0.0]), -1.5);
        // b and c tied at the bottom, a the top: bottom′ = −4
        assert_eq!(d(mm, [2.0, -1.0, -1.0], [1.0, 4.0, -4.0]), 1.5);
        assert_eq!(d(mm, [2.0, -1.0, -1.0], [1.0, -4.0, 4.0]), 1.5);
        // DPWM1: |a| = |b|, the one growing in magnitude is clamped: −its slope
        let dp = ZeroSequence::Dpwm1;
        assert_eq!(d(dp, [1.5, -1.5, 0.0], [2.0, 5.0, -7.0]), -2.0);
        assert_eq!(d(dp, [1.5, -1.5, 0.0], [-2.0, -5.0, 7.0]), 5.0);
        assert_eq!(d(dp, [0.0; 3], [1.0, -1.0, 0.0]), 0.0);
        // and the clamped phase itself, of equal magnitudes, is the first
        assert_eq!(clamped_phase([1.5, -1.5, 0.0]), Some(0));
        assert_eq!(clamped_phase([-0.5, 1.5, -1.5]), Some(1));
    }

    #[test]
    fn the_third_harmonic_is_a_sixth_of_the_amplitude() {
        let w = source();
        for k in 0..300 {
            let tau = k as f64 * 6.1e-5;
            let v = w.voltages(tau);
            let v0 = offset(ZeroSequence::ThirdHarmonic, &w, tau, v, 320.0);
            let theta = 2.0 * std::f64::consts::PI * 50.0 * tau + 0.4;
            assert!((v0 + 300.0 * (3.0 * theta).cos() / 6.0).abs() < 1e-9);
        }
    }

    #[test]
    fn derivatives_equal_differences() {
        let ramped = Waveform {
            ramp_time: 0.05,
            ..source()
        };
        for w in [source(), ramped] {
            for kind in KINDS {
                for k in 1..400 {
                    let tau = k as f64 * 1.7e-4;
                    let dt = 1e-7;
                    let at = |tau: f64| offset(kind, &w, tau, w.voltages(tau), 320.0);
                    let v = w.voltages(tau);
                    let d = offset_derivative(kind, &w, tau, v, w.voltage_derivatives(tau));
                    let fd = (at(tau + dt) - at(tau - dt)) / (2.0 * dt);
                    // away from the kinks of min-max and DPWM1 (where the order changes)
                    if (fd - d).abs() > 1e-3 * (1.0 + d.abs()) {
                        let v1 = w.voltages(tau + dt);
                        let same = argmax(v) == argmax(v1)
                            && argmin(v) == argmin(v1)
                            && argmax(v.map(f64::abs)) == argmax(v1.map(f64::abs));
                        assert!(!same, "{kind:?} at {tau}: {d} against {fd}");
                    }
                }
            }
        }
    }

    #[test]
    fn codes_round_trip_and_bad_codes_are_named() {
        for kind in KINDS {
            assert_eq!(ZeroSequence::from_code(kind.code()), Ok(kind));
        }
        for bad in [-1, 4, i32::MAX] {
            let e = ZeroSequence::from_code(bad).unwrap_err();
            assert!(
                e.starts_with("zero_sequence:") && e.contains(&bad.to_string()),
                "{e}"
            );
        }
    }
}
