//! Pure physics of the InductionMotor FMU (no FMI, no FFI, no `unsafe`):
//! the nonlinear dq model of eq. (1) and the linearized per-phase admittance of eq. (2) of
//! Callegari & Bizzarri, ICECS 2012, both driven by phase voltages held over each step (ZOH).

// Fixed-size per-phase/per-state loops read clearer indexed.
#![allow(clippy::needless_range_loop)]

mod jacobian;
mod linearized;
mod nonlinear;
mod state_vector;
mod steady;

pub use jacobian::{clarke_matrix, linearized_jacobian, nonlinear_jacobian, Jacobian, INPUTS};
pub use linearized::{validate_slip, zoh_discretize, LinearizedMotor, Zoh};
pub use nonlinear::{NonlinearMotor, MAX_SUBSTEP};
pub use state_vector::{from_state_vector, state_vector, STATES};
pub use steady::{
    linearized_steady_state, max_growth_rate, nonlinear_steady_state, validate_start,
    OperatingPoint, TorqueCurve,
};

use drive_math::ElectricalParams;

/// FMI variable names of the electrical parameters, in `ElectricalParams` order.
pub const ELEC_NAMES: [&str; 5] = ["Rs", "Rr", "Ls", "Lr", "Lm"];

/// Motor parameters (the paper's Table of motor parameters is the `Default`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorParams {
    pub elec: ElectricalParams,
    /// Number of poles P (not pole pairs).
    pub poles: i32,
    /// Viscous friction B [N·m·s].
    pub b: f64,
    /// Inertia J [kg·m²].
    pub j: f64,
}

impl Default for MotorParams {
    fn default() -> Self {
        MotorParams {
            elec: ElectricalParams::default(),
            poles: 4,
            b: 0.025,
            j: 0.025,
        }
    }
}

impl MotorParams {
    /// Err("<FMI variable name>: <reason>") naming one of P, B, J, Rs, Rr, Ls, Lr, Lm.
    pub fn validate(&self) -> Result<(), String> {
        if self.poles < 2 || self.poles % 2 != 0 {
            return Err(format!(
                "P: number of poles must be even and >= 2, got {}",
                self.poles
            ));
        }
        if !self.b.is_finite() {
            return Err(format!("B: must be finite, got {}", self.b));
        }
        if self.b < 0.0 {
            return Err(format!("B: must be >= 0, got {}", self.b));
        }
        if !self.j.is_finite() {
            return Err(format!("J: must be finite, got {}", self.j));
        }
        if self.j <= 0.0 {
            return Err(format!("J: must be > 0, got {}", self.j));
        }
        self.elec.validate(ELEC_NAMES)
    }
}

/// Slip σ = 1 − (P/2)·w_m/(2π·f_supply).
pub fn slip(poles: i32, w_m: f64, f_supply: f64) -> f64 {
    1.0 - 0.5 * poles as f64 * w_m / (2.0 * std::f64::consts::PI * f_supply)
}

/// Mechanical speed at slip σ, the inverse of [`slip`]: w_m = (1 − σ)·2π·f_supply/(P/2).
pub fn speed_at_slip(poles: i32, slip: f64, f_supply: f64) -> f64 {
    (1.0 - slip) * 2.0 * std::f64::consts::PI * f_supply * 2.0 / poles as f64
}

/// Electromagnetic torque of eq. (1) from the stationary-frame dq currents:
/// (3/4)·P·Lm·(i_sq·i_rd − i_sd·i_rq).
pub fn electromagnetic_torque(poles: i32, lm: f64, i_s: [f64; 2], i_r: [f64; 2]) -> f64 {
    0.75 * poles as f64 * lm * (i_s[1] * i_r[0] - i_s[0] * i_r[1])
}

const SQRT_2_3: f64 = 0.816_496_580_927_726_1; // √(2/3)
const INV_SQRT_6: f64 = 0.408_248_290_463_863_1; // 1/√6
const INV_SQRT_2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Power-invariant Clarke transform; the zero sequence (floating neutral) is dropped.
#[inline(always)]
pub fn clarke(abc: [f64; 3]) -> [f64; 2] {
    let [a, b, c] = abc;
    [SQRT_2_3 * (a - 0.5 * b - 0.5 * c), INV_SQRT_2 * (b - c)]
}

/// Inverse of [`clarke`] with zero zero-sequence component (phase currents sum to 0).
#[inline(always)]
pub fn inverse_clarke(dq: [f64; 2]) -> [f64; 3] {
    let [d, q] = dq;
    [
        SQRT_2_3 * d,
        -INV_SQRT_6 * d + INV_SQRT_2 * q,
        -INV_SQRT_6 * d - INV_SQRT_2 * q,
    ]
}

const INV_SQRT_3: f64 = 0.577_350_269_189_625_8; // 1/√3

/// The zero-sequence component (a + b + c)/√3 that [`clarke`] drops (same scaling, so that
/// [`clarke`] and it together are an orthogonal transform).
#[inline(always)]
pub fn zero_sequence(abc: [f64; 3]) -> f64 {
    INV_SQRT_3 * (abc[0] + abc[1] + abc[2])
}

/// Inverse of [`clarke`] and [`zero_sequence`] together.
#[inline(always)]
pub fn inverse_clarke0(dq: [f64; 2], zero: f64) -> [f64; 3] {
    inverse_clarke(dq).map(|x| x + INV_SQRT_3 * zero)
}

/// Phase currents at the end of a step and their mean over the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput {
    pub i_abc: [f64; 3],
    pub i_abc_avg: [f64; 3],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clarke_roundtrip_and_power_invariance() {
        let dq = [1.3, -0.7];
        let abc = inverse_clarke(dq);
        assert!((abc.iter().sum::<f64>()).abs() < 1e-15);
        let back = clarke(abc);
        assert!((back[0] - dq[0]).abs() < 1e-15 && (back[1] - dq[1]).abs() < 1e-15);
        // Zero sequence is removed: inverse(clarke(x)) = x − mean(x).
        let x = [3.0, -1.0, 5.0];
        let m = (x[0] + x[1] + x[2]) / 3.0;
        let y = inverse_clarke(clarke(x));
        for k in 0..3 {
            assert!((y[k] - (x[k] - m)).abs() < 1e-14);
        }
        // Power invariance for zero-sum currents: Σ v·i = v_dq·i_dq (any v).
        let v = [2.0, 7.0, -4.0];
        let p_abc: f64 = v.iter().zip(abc.iter()).map(|(a, b)| a * b).sum();
        let vdq = clarke(v);
        assert!((p_abc - (vdq[0] * dq[0] + vdq[1] * dq[1])).abs() < 1e-13);
        // Balanced 320 V positive sequence → |v_dq| = √(3/2)·320, rotating d → q.
        let w: f64 = 0.3;
        let tau = 2.0 * std::f64::consts::PI / 3.0;
        let v = [
            320.0 * w.cos(),
            320.0 * (w - tau).cos(),
            320.0 * (w + tau).cos(),
        ];
        let vdq = clarke(v);
        let r = 320.0 * 1.5f64.sqrt();
        assert!((vdq[0] - r * w.cos()).abs() < 1e-12 && (vdq[1] - r * w.sin()).abs() < 1e-12);
    }

    #[test]
    fn clarke_with_zero_sequence_is_orthogonal() {
        let x = [3.0, -1.0, 5.0];
        let (dq, z) = (clarke(x), zero_sequence(x));
        let y = inverse_clarke0(dq, z);
        for k in 0..3 {
            assert!((y[k] - x[k]).abs() < 1e-14);
        }
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>();
        assert!((norm(&x) - norm(&[dq[0], dq[1], z])).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_parameter() {
        let ok = MotorParams::default();
        assert!(ok.validate().is_ok());
        let first = |p: MotorParams| {
            p.validate()
                .unwrap_err()
                .split(':')
                .next()
                .unwrap()
                .to_string()
        };
        assert_eq!(first(MotorParams { poles: 3, ..ok }), "P");
        assert_eq!(first(MotorParams { poles: 0, ..ok }), "P");
        assert_eq!(first(MotorParams { poles: -4, ..ok }), "P");
        assert_eq!(first(MotorParams { b: -1e-9, ..ok }), "B");
        assert_eq!(first(MotorParams { b: f64::NAN, ..ok }), "B");
        assert!(MotorParams { b: 0.0, ..ok }.validate().is_ok());
        assert_eq!(first(MotorParams { j: 0.0, ..ok }), "J");
        assert_eq!(
            first(MotorParams {
                j: f64::INFINITY,
                ..ok
            }),
            "J"
        );
        let e = |f: fn(&mut ElectricalParams)| {
            let mut p = ok;
            f(&mut p.elec);
            first(p)
        };
        assert_eq!(e(|p| p.rs = 0.0), "Rs");
        assert_eq!(e(|p| p.rr = -1.0), "Rr");
        assert_eq!(e(|p| p.ls = f64::NAN), "Ls");
        assert_eq!(e(|p| p.lr = 0.0), "Lr");
        assert_eq!(e(|p| p.lm = f64::NEG_INFINITY), "Lm");
        assert_eq!(e(|p| p.lm = 0.46), "Lm"); // Lm² ≥ Ls·Lr
    }

    /// speed_at_slip is slip's inverse, and at slip 0.2 on 50 Hz a 4-pole machine turns at
    /// 0.8 of its synchronous 50π rad/s.
    #[test]
    fn speed_at_slip_inverts_slip() {
        let pi = std::f64::consts::PI;
        assert!((speed_at_slip(4, 0.2, 50.0) - 40.0 * pi).abs() < 1e-12);
        assert!((speed_at_slip(2, 0.0, 50.0) - 100.0 * pi).abs() < 1e-12);
        assert!((speed_at_slip(6, 1.0, 50.0)).abs() < 1e-12);
        for poles in [2, 4, 6] {
            for sigma in [-0.3, 0.0, 0.043, 0.2, 1.0, 1.7] {
                for f in [17.0, 50.0] {
                    let w = speed_at_slip(poles, sigma, f);
                    assert!(
                        (slip(poles, w, f) - sigma).abs() < 1e-14,
                        "{poles} {sigma} {f}"
                    );
                }
            }
        }
    }

    /// Eq. (1)'s torque of the steady currents, at any instant, is the torque of the steady
    /// operating point (the equivalent circuit's closed form: load + B·w_m), motoring and
    /// generating.
    #[test]
    fn electromagnetic_torque_of_the_steady_currents_is_the_operating_points() {
        let p = MotorParams::default();
        let w = 2.0 * std::f64::consts::PI * 50.0;
        for load in [0.0, 1.366, 5.08, -30.0] {
            let op = steady::nonlinear_steady_state(&p, 192.0, 50.0, load).unwrap();
            let curve = steady::TorqueCurve::new(&p, 192.0, 50.0).torque(op.slip);
            assert!((curve - (load + p.b * op.w_m)).abs() < 1e-9 * curve.abs().max(1.0));
            for tau in [0.0, 1.234e-3, 7.5e-3] {
                let x = op.state_at(tau, w);
                let t = electromagnetic_torque(p.poles, p.elec.lm, [x[0], x[1]], [x[2], x[3]]);
                assert!(
                    (t - curve).abs() < 1e-9 * curve.abs().max(1.0),
                    "load {load} τ {tau}: {t} vs {curve}"
                );
            }
        }
    }

    /// P = 2 is the smallest machine; 0 and odd counts are not machines.
    #[test]
    fn two_poles_is_the_smallest_valid_machine() {
        let with = |poles| {
            MotorParams {
                poles,
                ..MotorParams::default()
            }
            .validate()
        };
        assert_eq!(with(2), Ok(()));
        for poles in [0, 1, 3, -2] {
            assert!(with(poles).unwrap_err().starts_with("P: "), "{poles}");
        }
    }

    #[test]
    fn slip_formula() {
        assert!((slip(4, 50.0 * std::f64::consts::PI, 50.0)).abs() < 1e-15);
        assert!((slip(4, 0.0, 50.0) - 1.0).abs() < 1e-15);
    }
}
