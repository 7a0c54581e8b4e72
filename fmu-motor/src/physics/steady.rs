//! Sinusoidal steady states, so that a run can start settled: the balanced supply
//! v_a = V·cos(ωτ), v_b = V·cos(ωτ − 2π/3), v_c = V·cos(ωτ + 2π/3), τ = t − t_start.
//!
//! Nonlinear model (eq. 1): in the stationary frame the balanced supply is the space vector
//! v_sd + j·v_sq = √(3/2)·V·e^{jωτ} (power-invariant Clarke), the currents are space-vector
//! phasors I·e^{jωτ} and w_m is constant. Eq. (1) written with space vectors is the equivalent
//! circuit (stator Ls·di_s/dt + Lm·di_r/dt = v − Rs·i_s; rotor Lm·di_s/dt + Lr·di_r/dt =
//! −Rr·i_r + j·ω_e·ψ_r, ω_e = (P/2)·w_m), so at a slip σ = 1 − ω_e/ω
//!   I_r = −jσωLm·I_s/(Rr + jσωLr),   I_s = √(3/2)·V / (Rs + jωLs + σω²Lm²/(Rr + jσωLr)),
//! and eq. (1)'s torque (3/4)·P·Lm·(i_sq·i_rd − i_sd·i_rq) = (3/4)·P·Lm·Im(I_s·conj I_r) is
//! constant: T(σ) = K·σ/D(σ) with K = (3/4)·P·Lm²·ω·Rr·(3/2)·V² and
//! D(σ) = (Rs·Rr − σω²(Ls·Lr − Lm²))² + ω²(Ls·Rr + σ·Rs·Lr)², a quadratic α + βσ + γσ².
//! The speed solves the torque balance g(σ) := T(σ) − B·w_m(σ) = Λ on the stable branch,
//! the interval around σ = 0 where g increases with σ (d(T − B·w_m − Λ)/dw_m < 0): from the
//! generating pull-out to the motoring limit, clipped to −1 ≤ σ ≤ 1 (rotor neither beyond
//! twice synchronous speed nor turned backward). The breakdown torque is max T, at
//! σ_b = √(α/γ); with friction the branch can reach past σ_b (B·w_m falls as the rotor slows),
//! and for the paper's motor it reaches standstill at 192 V and 320 V.

use super::MotorParams;
use nalgebra::{Complex, SMatrix};
use std::f64::consts::PI;

type C = Complex<f64>;

/// Err("start_voltage: …") or Err("start_frequency: …") for values that cannot define a
/// start supply: start_voltage must be finite and ≥ 0 (0 = start from rest), start_frequency
/// finite and > 0.
pub fn validate_start(start_voltage: f64, start_frequency: f64) -> Result<(), String> {
    if !start_voltage.is_finite() {
        return Err(format!(
            "start_voltage: must be finite, got {start_voltage}"
        ));
    }
    if start_voltage < 0.0 {
        return Err(format!(
            "start_voltage: must be >= 0 (phase peak voltage; 0 = start from rest), got {start_voltage}"
        ));
    }
    if !start_frequency.is_finite() {
        return Err(format!(
            "start_frequency: must be finite, got {start_frequency}"
        ));
    }
    if start_frequency <= 0.0 {
        return Err(format!(
            "start_frequency: must be > 0, got {start_frequency}"
        ));
    }
    Ok(())
}

/// Steady-state torque–slip characteristic of eq. (1) on a balanced supply of phase peak
/// `voltage` at `frequency`, in closed form.
#[derive(Clone, Copy, Debug)]
pub struct TorqueCurve {
    p: MotorParams,
    /// Supply angular frequency ω [rad/s].
    pub omega: f64,
    /// √(3/2)·V: the supply space-vector amplitude.
    v_sv: f64,
    k: f64,
    alpha: f64,
    beta: f64,
    gamma: f64,
}

impl TorqueCurve {
    /// `p` should have passed [`MotorParams::validate`], the supply [`validate_start`] with
    /// voltage > 0.
    pub fn new(p: &MotorParams, voltage: f64, frequency: f64) -> Self {
        let e = &p.elec;
        let w = 2.0 * PI * frequency;
        let v_sv = 1.5f64.sqrt() * voltage;
        let sigma_l2 = e.ls * e.lr - e.lm * e.lm;
        TorqueCurve {
            p: *p,
            omega: w,
            v_sv,
            k: 0.75 * p.poles as f64 * e.lm * e.lm * w * e.rr * v_sv * v_sv,
            alpha: (e.rs * e.rr).powi(2) + (w * e.ls * e.rr).powi(2),
            beta: 2.0 * w * w * e.rs * e.rr * e.lm * e.lm,
            gamma: (w * w * sigma_l2).powi(2) + (w * e.rs * e.lr).powi(2),
        }
    }

    fn d(&self, s: f64) -> f64 {
        self.alpha + s * (self.beta + s * self.gamma)
    }

    /// Electromagnetic torque T(σ) of eq. (1).
    pub fn torque(&self, s: f64) -> f64 {
        self.k * s / self.d(s)
    }

    /// dT/dσ.
    pub fn torque_slope(&self, s: f64) -> f64 {
        let d = self.d(s);
        self.k * (self.alpha - self.gamma * s * s) / (d * d)
    }

    /// Mechanical speed w_m = (1 − σ)·ω·2/P.
    pub fn w_m(&self, s: f64) -> f64 {
        (1.0 - s) * self.omega * 2.0 / self.p.poles as f64
    }

    /// Net shaft torque g(σ) = T(σ) − B·w_m(σ): the load torque Λ that holds slip σ.
    pub fn load_at(&self, s: f64) -> f64 {
        self.torque(s) - self.p.b * self.w_m(s)
    }

    /// dg/dσ = dT/dσ + B·2ω/P; > 0 on the stable branch.
    pub fn load_slope(&self, s: f64) -> f64 {
        self.torque_slope(s) + self.p.b * self.omega * 2.0 / self.p.poles as f64
    }

    /// Breakdown (maximum electromagnetic) torque and its slip σ_b = √(α/γ).
    pub fn breakdown(&self) -> (f64, f64) {
        let s = (self.alpha / self.gamma).sqrt();
        (s, self.torque(s))
    }

    /// Ends of the stable branch: the first zeros of dg/dσ on either side of σ = 0, clipped
    /// to [−1, 1]. `true` flags an end set by the clip rather than by dg/dσ = 0.
    pub fn stable_branch(&self) -> ((f64, bool), (f64, bool)) {
        let end = |dir: f64| {
            const N: usize = 4096;
            let mut lo = 0.0;
            for k in 1..=N {
                let s = dir * k as f64 / N as f64;
                if self.load_slope(s) <= 0.0 {
                    let mut hi = s;
                    for _ in 0..100 {
                        let m = 0.5 * (lo + hi);
                        if self.load_slope(m) > 0.0 {
                            lo = m;
                        } else {
                            hi = m;
                        }
                    }
                    return (lo, false);
                }
                lo = s;
            }
            (dir, true)
        };
        (end(-1.0), end(1.0))
    }

    /// Space-vector phasors (I_s, I_r) at slip σ, referred to τ = 0 (phase a at its peak).
    pub fn currents(&self, s: f64) -> (C, C) {
        let e = &self.p.elec;
        let w = self.omega;
        let zr = C::new(e.rr, s * w * e.lr);
        let z = C::new(e.rs, w * e.ls) + s * w * w * e.lm * e.lm / zr;
        let i_s = C::new(self.v_sv, 0.0) / z;
        let i_r = C::new(0.0, -s * w * e.lm) * i_s / zr;
        (i_s, i_r)
    }
}

/// A steady operating point of eq. (1) on the start supply.
#[derive(Clone, Copy, Debug)]
pub struct OperatingPoint {
    pub slip: f64,
    pub w_m: f64,
    /// Electromagnetic torque (= load_torque + B·w_m).
    pub torque: f64,
    /// Space-vector phasors of the stator and rotor currents at τ = 0.
    pub i_s: C,
    pub i_r: C,
    /// Breakdown torque and slip of the supply (for reports).
    pub breakdown_torque: f64,
    pub breakdown_slip: f64,
}

impl OperatingPoint {
    /// The state [i_sd, i_sq, i_rd, i_rq, w_m] of eq. (1) at τ = t − t_start.
    pub fn state_at(&self, tau: f64, omega: f64) -> [f64; 5] {
        let r = C::from_polar(1.0, omega * tau);
        let (s, q) = (self.i_s * r, self.i_r * r);
        [s.re, s.im, q.re, q.im, self.w_m]
    }
}

/// Steady state of eq. (1) for the balanced supply of phase peak `voltage` (> 0) at
/// `frequency` and the load torque `load` (negative: the load drives the shaft, generating).
/// Err("load_torque: …") when no steady state on the stable branch holds that load,
/// Err("start_voltage: …") when the result is not finite.
pub fn nonlinear_steady_state(
    p: &MotorParams,
    voltage: f64,
    frequency: f64,
    load: f64,
) -> Result<OperatingPoint, String> {
    let c = TorqueCurve::new(p, voltage, frequency);
    let (sb, tb) = c.breakdown();
    let supply = format!("the start supply ({voltage} V phase peak, {frequency} Hz)");
    let bd = format!("breakdown torque {tb:.6} N.m at slip {sb:.6}");
    let ((lo, lo_clipped), (hi, hi_clipped)) = c.stable_branch();
    let (g_lo, g_hi) = (c.load_at(lo), c.load_at(hi));
    if !(g_lo.is_finite() && g_hi.is_finite() && tb.is_finite()) {
        return Err(format!(
            "start_voltage: the torque-slip curve of {supply} is not finite"
        ));
    }
    if load > g_hi {
        return Err(if hi_clipped {
            format!(
                "load_torque: {load} N.m is more than the motor holds at standstill on {supply}: \
                 at most {g_hi:.6} N.m (electromagnetic torque less B*w_m; {bd}); a larger load \
                 turns the rotor backward, there is no steady state to start in"
            )
        } else {
            format!(
                "load_torque: {load} N.m exceeds the largest load with a stable steady state on \
                 {supply}, {g_hi:.6} N.m at slip {hi:.6} ({bd}, less B*w_m): the motor stalls"
            )
        });
    }
    if load < g_lo {
        return Err(if lo_clipped {
            format!(
                "load_torque: {load} N.m (a load driving the shaft) would spin the rotor past twice \
                 synchronous speed (slip < -1) on {supply}; at least {g_lo:.6} N.m ({bd})"
            )
        } else {
            format!(
                "load_torque: {load} N.m (a load driving the shaft) exceeds the generating pull-out \
                 torque on {supply}: at least {g_lo:.6} N.m, at slip {lo:.6} ({bd}); the rotor \
                 runs away"
            )
        });
    }
    // g increases on [lo, hi]: bisection to the last bit.
    let (mut a, mut b) = (lo, hi);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if c.load_at(m) < load {
            a = m;
        } else {
            b = m;
        }
    }
    let s = if (c.load_at(a) - load).abs() <= (c.load_at(b) - load).abs() {
        a
    } else {
        b
    };
    let (i_s, i_r) = c.currents(s);
    let op = OperatingPoint {
        slip: s,
        w_m: c.w_m(s),
        torque: 0.75 * p.poles as f64 * p.elec.lm * (i_s * i_r.conj()).im,
        i_s,
        i_r,
        breakdown_torque: tb,
        breakdown_slip: sb,
    };
    if !(op.i_s.re.is_finite()
        && op.i_s.im.is_finite()
        && op.i_r.re.is_finite()
        && op.i_r.im.is_finite())
    {
        return Err(format!(
            "start_voltage: the steady state on {supply} is not finite"
        ));
    }
    Ok(op)
}

/// Largest real part of the eigenvalues of eq. (1) linearized about a steady state, in the
/// frame rotating at ω (where the steady state is an equilibrium). `jac` is the Jacobian of
/// eq. (1) in the stationary frame at the state of τ = 0 ([`super::NonlinearMotor::jacobian`]).
pub fn max_growth_rate(jac: [[f64; 5]; 5], omega: f64) -> f64 {
    let mut m = SMatrix::<f64, 5, 5>::from_fn(|i, j| jac[i][j]);
    // d/dt (x·e^{−jωt}) = (ẋ − jω·x)·e^{−jωt}: subtract the rotation from each current pair.
    for k in [0, 2] {
        m[(k, k + 1)] += omega;
        m[(k + 1, k)] -= omega;
    }
    m.complex_eigenvalues()
        .iter()
        .fold(f64::NEG_INFINITY, |a, l| a.max(l.re))
}

/// Per-phase steady state [i_s, i_r] of the linearized realization ẋ = A·x + b·v at τ = 0
/// for phase voltages V·cos(ωτ + φ − k·2π/3): x_k = Re((jωI − A)⁻¹·b·V·e^{j(φ − k2π/3)}).
pub fn linearized_steady_state(
    a: [[f64; 2]; 2],
    b: [f64; 2],
    voltage: f64,
    frequency: f64,
    phase: f64,
) -> [[f64; 2]; 3] {
    let w = 2.0 * PI * frequency;
    let m = [
        [C::new(-a[0][0], w), C::new(-a[0][1], 0.0)],
        [C::new(-a[1][0], 0.0), C::new(-a[1][1], w)],
    ];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let x = [
        (m[1][1] * b[0] - m[0][1] * b[1]) / det,
        (m[0][0] * b[1] - m[1][0] * b[0]) / det,
    ];
    let mut out = [[0.0; 2]; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let ph = C::from_polar(voltage, phase - (k as f64) * 2.0 * PI / 3.0);
        *o = [(x[0] * ph).re, (x[1] * ph).re];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::{LinearizedMotor, NonlinearMotor};
    use super::*;
    use drive_math::{admittance, eval_s};

    const TAU3: f64 = 2.0 * PI / 3.0;

    fn motor() -> MotorParams {
        MotorParams::default()
    }

    fn supply(v: f64, w: f64, tau: f64) -> [f64; 3] {
        let th = w * tau;
        [v * th.cos(), v * (th - TAU3).cos(), v * (th + TAU3).cos()]
    }

    #[test]
    fn spec_slips() {
        // The drive's operating points: 192 V (60 % of 320 V), 50 Hz; 320 V no load.
        let p = motor();
        let cases = [
            (192.0, 0.0, 0.131, 5e-4),
            (192.0, 1.366, 0.20, 5e-4),
            (192.0, 5.08, 0.60, 5e-4),
            (320.0, 0.0, 0.0427, 5e-5),
        ];
        for (v, load, expect, tol) in cases {
            let op = nonlinear_steady_state(&p, v, 50.0, load).unwrap();
            println!(
                "{v} V, load {load} N.m: slip {:.6}, w_m {:.4} rad/s, T {:.6} N.m, |I_s| {:.5} A (space vector); \
                 breakdown {:.6} N.m at slip {:.6}",
                op.slip,
                op.w_m,
                op.torque,
                op.i_s.norm(),
                op.breakdown_torque,
                op.breakdown_slip
            );
            assert!(
                (op.slip - expect).abs() <= tol,
                "{v} V {load} N.m: slip {}",
                op.slip
            );
            // Torque balance T = Λ + B·w_m from the phasors themselves.
            assert!((op.torque - load - p.b * op.w_m).abs() < 1e-11 * op.torque.abs().max(1.0));
        }
        let (sb, _) = TorqueCurve::new(&p, 192.0, 50.0).breakdown();
        assert!((sb - 0.69).abs() < 0.005, "breakdown slip {sb}");
    }

    #[test]
    fn closed_form_torque_and_slopes() {
        let p = motor();
        let c = TorqueCurve::new(&p, 192.0, 50.0);
        let (sb, tb) = c.breakdown();
        for k in -40..=40 {
            let s = k as f64 / 20.0;
            let (i_s, i_r) = c.currents(s);
            let t = 0.75 * p.poles as f64 * p.elec.lm * (i_s * i_r.conj()).im;
            assert!((c.torque(s) - t).abs() < 1e-12 * tb, "σ={s}");
            assert!(c.torque(s) <= tb * (1.0 + 1e-15));
            let d = 1e-6;
            let fd = (c.torque(s + d) - c.torque(s - d)) / (2.0 * d);
            assert!((c.torque_slope(s) - fd).abs() < 1e-6 * tb, "σ={s}");
            let fd = (c.load_at(s + d) - c.load_at(s - d)) / (2.0 * d);
            assert!((c.load_slope(s) - fd).abs() < 1e-6 * tb, "σ={s}");
        }
        assert!(c.torque_slope(sb).abs() < 1e-12 * tb);
    }

    #[test]
    fn steady_state_satisfies_eq1() {
        // d/dτ of the phasor solution is jω·x for the currents and 0 for w_m: the eq. (1)
        // derivatives vanish in the frame rotating with the supply, at any τ.
        let p = motor();
        for (v, f, load) in [
            (192.0, 50.0, 0.0),
            (192.0, 50.0, 1.366),
            (192.0, 50.0, 5.08),
            (192.0, 50.0, -30.0),
            (320.0, 50.0, 0.0),
            (60.0, 17.0, 0.3),
        ] {
            let op = nonlinear_steady_state(&p, v, f, load).unwrap();
            let w = 2.0 * PI * f;
            let mut m = NonlinearMotor::new(&p, 0.0);
            let scale = op.i_s.norm() * w;
            for tau in [0.0, 1.234e-3, 0.0173, 7.5] {
                let x = op.state_at(tau, w);
                m.set_state(x);
                let dx = m.derivative(supply(v, w, tau), load);
                let expect = [-w * x[1], w * x[0], -w * x[3], w * x[2], 0.0];
                for k in 0..4 {
                    assert!(
                        (dx[k] - expect[k]).abs() < 1e-12 * scale,
                        "{v} V {f} Hz {load} N.m τ={tau}: d/dt x[{k}] {} vs {}",
                        dx[k],
                        expect[k]
                    );
                }
                assert!(
                    dx[4].abs() < 1e-11 * op.w_m.abs().max(1.0),
                    "dw_m/dt {}",
                    dx[4]
                );
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences_and_points_are_stable() {
        let p = motor();
        for (v, load) in [
            (192.0, 0.0),
            (192.0, 1.366),
            (192.0, 5.08),
            (192.0, 6.0),
            (320.0, 0.0),
            (192.0, -60.0),
        ] {
            let op = nonlinear_steady_state(&p, v, 50.0, load).unwrap();
            let w = 2.0 * PI * 50.0;
            let mut m = NonlinearMotor::new(&p, 0.0);
            let x = op.state_at(0.0, w);
            m.set_state(x);
            let jac = m.jacobian();
            let u = supply(v, w, 0.0);
            for j in 0..5 {
                let d = 1e-6 * x[j].abs().max(1.0);
                let (mut xp, mut xm) = (x, x);
                xp[j] += d;
                xm[j] -= d;
                m.set_state(xp);
                let fp = m.derivative(u, load);
                m.set_state(xm);
                let fm = m.derivative(u, load);
                for i in 0..5 {
                    let fd = (fp[i] - fm[i]) / (2.0 * d);
                    assert!(
                        (jac[i][j] - fd).abs() < 1e-6 * jac[i][j].abs().max(1.0),
                        "J[{i}][{j}]"
                    );
                }
            }
            let g = max_growth_rate(jac, w);
            println!(
                "{v} V, load {load} N.m: slip {:.5}, slowest mode decays at {:.4} 1/s",
                op.slip, -g
            );
            assert!(g < 0.0);
        }
    }

    #[test]
    fn stable_branch_and_refusals() {
        let p = motor();
        let c = TorqueCurve::new(&p, 192.0, 50.0);
        let ((lo, lo_clip), (hi, hi_clip)) = c.stable_branch();
        println!(
            "192 V: stable branch slip {lo:.6} ({:.4} N.m) .. {hi:.6} ({:.4} N.m)",
            c.load_at(lo),
            c.load_at(hi)
        );
        // With this motor's friction (B·2ω/P = 3.9 N.m per unit slip) the net shaft torque keeps
        // rising past the breakdown slip 0.69 up to standstill: the branch ends at σ = 1.
        assert!(hi_clip && hi == 1.0);
        assert!(!lo_clip && lo < -0.5 && c.load_slope(lo).abs() < 1e-9 * c.breakdown().1);
        // Past standstill torque: refused, naming load_torque and the breakdown torque.
        let e = nonlinear_steady_state(&p, 192.0, 50.0, c.load_at(1.0) + 1e-6).unwrap_err();
        assert!(
            e.starts_with("load_torque:") && e.contains("breakdown torque"),
            "{e}"
        );
        assert!(nonlinear_steady_state(&p, 192.0, 50.0, c.load_at(1.0) - 1e-9).is_ok());
        // A supply whose torque overflows (k ∝ V²) is refused as such, not solved.
        for v in [1e155, 1e200, f64::MAX] {
            let e = nonlinear_steady_state(&p, v, 50.0, 1.0).unwrap_err();
            assert!(
                e.starts_with("start_voltage:") && e.contains("not finite"),
                "{e}"
            );
        }
        // the standstill torque itself is held (the branch's end is on it): slip 1
        let op = nonlinear_steady_state(&p, 192.0, 50.0, c.load_at(1.0)).unwrap();
        assert!((op.slip - 1.0).abs() < 1e-9, "{}", op.slip);
        // the generating pull-out torque itself is held, at (about: g is flat there) its slip
        let op = nonlinear_steady_state(&p, 192.0, 50.0, c.load_at(lo)).unwrap();
        assert!((op.slip - lo).abs() < 1e-6, "{} vs {lo}", op.slip);
        let e = nonlinear_steady_state(&p, 192.0, 50.0, c.load_at(lo) - 1e-6).unwrap_err();
        assert!(
            e.starts_with("load_torque:") && e.contains("pull-out"),
            "{e}"
        );
        // Without friction the branch ends at the breakdown slip.
        let q = MotorParams { b: 0.0, ..p };
        let c = TorqueCurve::new(&q, 192.0, 50.0);
        let ((lo, _), (hi, hi_clip)) = c.stable_branch();
        let (sb, tb) = c.breakdown();
        assert!(!hi_clip && (hi - sb).abs() < 1e-9 && (lo + sb).abs() < 1e-9);
        let e = nonlinear_steady_state(&q, 192.0, 50.0, tb * 1.001).unwrap_err();
        assert!(
            e.starts_with("load_torque:") && e.contains("stalls") && e.contains("breakdown"),
            "{e}"
        );
        let op = nonlinear_steady_state(&q, 192.0, 50.0, tb * 0.999).unwrap();
        assert!(op.slip < sb);
        // No load, no friction: synchronous speed, no rotor current.
        let op = nonlinear_steady_state(&q, 192.0, 50.0, 0.0).unwrap();
        assert!(op.slip.abs() < 1e-15 && op.i_r.norm() < 1e-12);
    }

    #[test]
    fn the_branch_ends_at_the_first_zero_even_where_friction_lifts_the_slope_again() {
        // dg/dσ = dT/dσ + B·2ω/P dips below zero past the breakdown slip and, with enough
        // friction, rises above it again before standstill (dT/dσ → 0⁻): the branch ends at
        // the first zero (found here on a grid of 10⁵ slips), not at the clip σ = 1.
        let p = motor();
        let first_zero = |c: &TorqueCurve| {
            (1..=100_000)
                .map(|k| k as f64 * 1e-5)
                .find(|&s| c.load_slope(s) <= 0.0)
        };
        // At 150 Hz the breakdown slip is a third of 50 Hz's and dT/dσ has its minimum before
        // standstill: B·2ω/P halfway between −min dT/dσ and −dT/dσ(1) dips and recovers.
        let f = 150.0;
        let bare = TorqueCurve::new(&MotorParams { b: 0.0, ..p }, 192.0, f);
        let min = (1..=100_000)
            .map(|k| bare.torque_slope(k as f64 * 1e-5))
            .fold(f64::INFINITY, f64::min);
        let at_standstill = bare.torque_slope(1.0);
        assert!(
            min < at_standstill && at_standstill < 0.0,
            "{min} {at_standstill}"
        );
        let lift = -(min + at_standstill) / 2.0;
        let b = lift * p.poles as f64 / (2.0 * 2.0 * PI * f);
        let lifted = TorqueCurve::new(&MotorParams { b, ..p }, 192.0, f);
        assert!(first_zero(&lifted).is_some() && lifted.load_slope(1.0) > 0.0);
        let zero = first_zero(&lifted).unwrap();
        let (_, (hi, hi_clip)) = lifted.stable_branch();
        assert!(!hi_clip && hi <= zero && zero - hi < 1e-5, "{hi} vs {zero}");
    }

    #[test]
    fn generator_load_on_the_stable_branch() {
        let p = motor();
        let op = nonlinear_steady_state(&p, 192.0, 50.0, -20.0).unwrap();
        println!(
            "192 V, load -20 N.m: slip {:.6}, T {:.6} N.m",
            op.slip, op.torque
        );
        assert!(op.slip < 0.0 && op.torque < 0.0);
        assert!((op.torque + 20.0 - p.b * op.w_m).abs() < 1e-10);
    }

    #[test]
    fn validation_names_the_parameter() {
        assert!(validate_start(0.0, 50.0).is_ok() && validate_start(192.0, 1e-3).is_ok());
        for (v, f, name) in [
            (-1.0, 50.0, "start_voltage:"),
            (f64::NAN, 50.0, "start_voltage:"),
            (f64::INFINITY, 50.0, "start_voltage:"),
            (192.0, 0.0, "start_frequency:"),
            (192.0, -50.0, "start_frequency:"),
            (192.0, f64::NAN, "start_frequency:"),
            (0.0, f64::INFINITY, "start_frequency:"),
        ] {
            assert!(
                validate_start(v, f).unwrap_err().starts_with(name),
                "{v} {f}"
            );
        }
        assert!(nonlinear_steady_state(&motor(), 1e300, 50.0, 0.0)
            .unwrap_err()
            .starts_with("start_voltage:"));
    }

    #[test]
    fn linearized_steady_state_is_y_jw() {
        // The stator current is Re(Y(jω)·V·e^{−jk2π/3}) with Y of eq. (2), and the state solves
        // the realization: ẋ = A·x + b·v equals d/dτ Re(X·e^{jωτ}) = −ω·Im X at τ = 0.
        let p = motor();
        for slip in [0.043, 0.2, 0.6, 1.0] {
            let lin = LinearizedMotor::new(&p, slip);
            let (a, b) = LinearizedMotor::realization(&p, slip);
            for f in [50.0, 3.0] {
                let w = 2.0 * PI * f;
                let v = 100.0;
                let x0 = lin.sinusoidal_steady_state(v, f, 0.0);
                assert_eq!(x0, linearized_steady_state(a, b, v, f, 0.0));
                let y = eval_s(&admittance(&p.elec, slip), w);
                let sc = y.norm() * v;
                for k in 0..3 {
                    let is = (y * C::from_polar(v, -(k as f64) * TAU3)).re;
                    assert!(
                        (x0[k][0] - is).abs() < 1e-12 * sc,
                        "σ={slip} f={f} phase {k}"
                    );
                }
                let xa = x0[0];
                let dx = [
                    a[0][0] * xa[0] + a[0][1] * xa[1] + b[0] * v,
                    a[1][0] * xa[0] + a[1][1] * xa[1] + b[1] * v,
                ];
                // Independently of A: I_s = Y(jω)·V and, from the rotor branch
                // jωLm·I_s + (Rr/σ + jωLr)·I_r = 0, I_r.
                let e = &p.elec;
                let i_s = y * v;
                let i_r = -C::new(0.0, w * e.lm) * i_s / C::new(e.rr / slip, w * e.lr);
                let xs = [i_s, i_r];
                for i in 0..2 {
                    assert!(
                        (xs[i].re - xa[i]).abs() < 1e-12 * sc,
                        "σ={slip} f={f} x[{i}]"
                    );
                    assert!(
                        (dx[i] + w * xs[i].im).abs() < 1e-10 * sc * w,
                        "σ={slip} f={f} ẋ[{i}]"
                    );
                }
            }
        }
    }

    #[test]
    fn nonlinear_run_from_the_steady_state_stays_there() {
        // Midpoint-sampled held supply (the held signal's fundamental in phase), 10 µs, 0.2 s.
        let p = motor();
        for load in [0.0, 1.366, 5.08] {
            let op = nonlinear_steady_state(&p, 192.0, 50.0, load).unwrap();
            let w = 2.0 * PI * 50.0;
            let mut m = NonlinearMotor::new(&p, 0.0);
            m.set_state(op.state_at(0.0, w));
            let h = 10e-6;
            let (mut ds, mut da) = (0.0f64, 0.0f64);
            for k in 0..20_000 {
                m.step(supply(192.0, w, (k as f64 + 0.5) * h), load, h);
                let x = m.state();
                let s = super::super::slip(p.poles, x[4], 50.0);
                ds = ds.max((s - op.slip).abs() / op.slip);
                da = da.max(((x[0] * x[0] + x[1] * x[1]).sqrt() / op.i_s.norm() - 1.0).abs());
            }
            println!(
                "load {load} N.m: over 0.2 s max rel. deviation slip {ds:.2e}, |i_s| {da:.2e}"
            );
            assert!(ds < 1e-4 && da < 1e-4);
        }
    }

    #[test]
    fn an_unstable_steady_state_is_detected_and_left() {
        // A light, low-resistance motor (J = 1e-4, Rs, Rr / 20, B = 0) at 50 V, 50 Hz, no load:
        // on the quasi-static stable branch, yet dynamically unstable (speed–flux oscillation).
        let mut p = MotorParams {
            b: 0.0,
            j: 1e-4,
            ..motor()
        };
        p.elec.rs *= 0.05;
        p.elec.rr *= 0.05;
        let (v, f, load) = (50.0, 50.0, 0.1);
        let w = 2.0 * PI * f;
        let op = nonlinear_steady_state(&p, v, f, load).unwrap();
        let mut m = NonlinearMotor::new(&p, 0.0);
        m.set_state(op.state_at(0.0, w));
        let g = max_growth_rate(m.jacobian(), w);
        println!("unstable case: slip {:.6}, growth rate {g:.3} 1/s", op.slip);
        assert!(g > 1.0);
        // The run drifts away from it (seeded by the held supply's 1e-7-level deviations).
        let h = 10e-6;
        let mut dev = 0.0f64;
        for k in 0..200_000 {
            m.step(supply(v, w, (k as f64 + 0.5) * h), load, h);
            dev = dev.max((m.state()[4] - op.w_m).abs() / op.w_m);
        }
        println!("unstable case: max rel. deviation of w_m over 2 s {dev:.2e}");
        assert!(dev > 1e-3);
        // The default motor's operating points are stable (also checked above with the Jacobian).
    }
}
