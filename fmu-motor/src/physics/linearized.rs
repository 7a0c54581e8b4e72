//! Eq. (2): the per-phase admittance Y(s) at a fixed slip, realized physically per phase as
//!   Ls·di_s/dt + Lm·di_r/dt = v − Rs·i_s,   Lm·di_s/dt + Lr·di_r/dt = −(Rr/σ)·i_r
//! (the slip-scaled rotor branch of the equivalent circuit), discretized exactly for a
//! zero-order-held input with the matrix exponential.

use super::{MotorParams, StepOutput};
use nalgebra::SMatrix;

/// Err("slip: <reason>") unless 0 < slip ≤ 1.
pub fn validate_slip(slip: f64) -> Result<(), String> {
    if !slip.is_finite() {
        return Err(format!("slip: must be finite, got {slip}"));
    }
    if !(slip > 0.0 && slip <= 1.0) {
        return Err(format!("slip: must be in (0, 1], got {slip}"));
    }
    Ok(())
}

/// Exact ZOH discretization of ẋ = A·x + b·u over h, with the step integrals:
/// x(h) = phi·x0 + gam·u, ∫₀ʰ x dt = phi_int·x0 + gam_int·u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zoh {
    pub h: f64,
    pub phi: [[f64; 2]; 2],
    pub gam: [f64; 2],
    pub phi_int: [[f64; 2]; 2],
    pub gam_int: [f64; 2],
}

/// One 5×5 exponential of [[A, 0, b], [I, 0, 0], [0, 0, 0]]·h (states x, ∫x, held u) gives
/// all four blocks at once; nalgebra's `exp` is scaling-and-squaring Padé (Higham 2005).
pub fn zoh_discretize(a: [[f64; 2]; 2], b: [f64; 2], h: f64) -> Zoh {
    let mut f = SMatrix::<f64, 5, 5>::zeros();
    for i in 0..2 {
        for j in 0..2 {
            f[(i, j)] = a[i][j] * h;
        }
        f[(i, 4)] = b[i] * h;
        f[(2 + i, i)] = h;
    }
    let e = f.exp();
    Zoh {
        h,
        phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]],
        gam: [e[(0, 4)], e[(1, 4)]],
        phi_int: [[e[(2, 0)], e[(2, 1)]], [e[(3, 0)], e[(3, 1)]]],
        gam_int: [e[(2, 4)], e[(3, 4)]],
    }
}

/// The response to a ramping input over h: x(h) gains gam1·r and ∫₀ʰ x dt gains gam1_int·r
/// for u(τ) = u₀ + r·τ (added to [`Zoh`]'s terms for u₀).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    pub h: f64,
    pub gam1: [f64; 2],
    pub gam1_int: [f64; 2],
}

/// One 6×6 exponential of [[A, 0, b, 0], [I, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]]·h
/// (states x, ∫x, u, r with u̇ = r): its last column holds both ramp blocks.
pub fn ramp_discretize(a: [[f64; 2]; 2], b: [f64; 2], h: f64) -> Ramp {
    let mut f = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..2 {
        for j in 0..2 {
            f[(i, j)] = a[i][j] * h;
        }
        f[(i, 4)] = b[i] * h;
        f[(2 + i, i)] = h;
    }
    f[(4, 5)] = h;
    let e = f.exp();
    Ramp {
        h,
        gam1: [e[(0, 5)], e[(1, 5)]],
        gam1_int: [e[(2, 5)], e[(3, 5)]],
    }
}

/// One ZOH step of the three phases' states `x` with voltages `v`, `inv_h` = 1/h.
#[inline(always)]
fn advance(z: &Zoh, inv_h: f64, x: &mut [[f64; 2]; 3], v: [f64; 3]) -> StepOutput {
    let mut out = StepOutput {
        i_abc: [0.0; 3],
        i_abc_avg: [0.0; 3],
    };
    for ph in 0..3 {
        let [is, ir] = x[ph];
        let v = v[ph];
        out.i_abc_avg[ph] =
            (z.phi_int[0][0] * is + z.phi_int[0][1] * ir + z.gam_int[0] * v) * inv_h;
        let n_is = z.phi[0][0] * is + z.phi[0][1] * ir + z.gam[0] * v;
        let n_ir = z.phi[1][0] * is + z.phi[1][1] * ir + z.gam[1] * v;
        x[ph] = [n_is, n_ir];
        out.i_abc[ph] = n_is;
    }
    out
}

/// Three independent phases of the linearized admittance, states [i_s, i_r] per phase.
#[derive(Clone, Debug)]
pub struct LinearizedMotor {
    a: [[f64; 2]; 2],
    b: [f64; 2],
    x: [[f64; 2]; 3],
    zoh: Option<Zoh>,
    ramp: Option<Ramp>,
}

impl LinearizedMotor {
    /// Panics unless 0 < slip ≤ 1 (check with [`validate_slip`] first); `p` should have
    /// passed [`MotorParams::validate`]. Currents start at zero.
    pub fn new(p: &MotorParams, slip: f64) -> Self {
        if let Err(e) = validate_slip(slip) {
            panic!("LinearizedMotor::new: {e}");
        }
        let (a, b) = Self::realization(p, slip);
        LinearizedMotor {
            a,
            b,
            x: [[0.0; 2]; 3],
            zoh: None,
            ramp: None,
        }
    }

    /// (A, b) of the per-phase circuit: M·ẋ = diag(−Rs, −Rr/σ)·x + [1, 0]ᵀ·v, M = [[Ls, Lm], [Lm, Lr]].
    pub fn realization(p: &MotorParams, slip: f64) -> ([[f64; 2]; 2], [f64; 2]) {
        let e = &p.elec;
        let det = e.ls * e.lr - e.lm * e.lm;
        let rr = e.rr / slip;
        (
            [
                [-e.rs * e.lr / det, e.lm * rr / det],
                [e.rs * e.lm / det, -e.ls * rr / det],
            ],
            [e.lr / det, -e.lm / det],
        )
    }

    /// Advances each phase by `h` with its voltage held. The exponential is recomputed only
    /// when h differs from the previous step's. `h ≤ 0` or NaN is a no-op.
    pub fn step(&mut self, v_abc: [f64; 3], h: f64) -> StepOutput {
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(h > 0.0) {
            let i = self.stator_currents();
            return StepOutput {
                i_abc: i,
                i_abc_avg: i,
            };
        }
        let z = self.zoh_for(h);
        advance(&z, 1.0 / h, &mut self.x, v_abc)
    }

    /// `n` steps of `h` > 0 as [`LinearizedMotor::step`], step j with the voltages `v(j)`;
    /// `each(j, output, state)` sees each step's output and the states [i_s, i_r] per phase
    /// after it. The states stay in registers from step to step (each step's states are the
    /// next one's inputs: a trip through memory would sit on that chain).
    pub fn step_each(
        &mut self,
        n: usize,
        h: f64,
        v: impl Fn(usize) -> [f64; 3],
        mut each: impl FnMut(usize, StepOutput, &[[f64; 2]; 3]),
    ) {
        let z = self.zoh_for(h);
        let inv_h = 1.0 / h;
        let mut x = self.x;
        for j in 0..n {
            let out = advance(&z, inv_h, &mut x, v(j));
            each(j, out, &x);
        }
        self.x = x;
    }

    /// The ZOH discretization for step `h`, cached per h.
    fn zoh_for(&mut self, h: f64) -> Zoh {
        match self.zoh {
            Some(z) if z.h == h => z,
            _ => {
                let z = zoh_discretize(self.a, self.b, h);
                self.zoh = Some(z);
                z
            }
        }
    }

    /// As [`LinearizedMotor::step`] with each phase voltage ramping over the step,
    /// v + dv·τ, τ ∈ [0, h): exact (the ramp's exponential is cached per h as the ZOH one).
    pub fn step_ramp(&mut self, v_abc: [f64; 3], dv_abc: [f64; 3], h: f64) -> StepOutput {
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(h > 0.0) {
            return self.step(v_abc, h);
        }
        let r = match self.ramp {
            Some(r) if r.h == h => r,
            _ => {
                let r = ramp_discretize(self.a, self.b, h);
                self.ramp = Some(r);
                r
            }
        };
        let mut out = self.step(v_abc, h);
        let inv_h = 1.0 / h;
        for ph in 0..3 {
            let d = dv_abc[ph];
            self.x[ph][0] += r.gam1[0] * d;
            self.x[ph][1] += r.gam1[1] * d;
            out.i_abc[ph] = self.x[ph][0];
            out.i_abc_avg[ph] += r.gam1_int[0] * d * inv_h;
        }
        out
    }

    /// The sinusoidal steady state per phase at τ = 0 for phase voltages
    /// `voltage`·cos(2π·`frequency`·τ + `phase` − k·2π/3), k = 0, 1, 2, from this
    /// realization's (jωI − A)⁻¹·b (see [`super::linearized_steady_state`]).
    pub fn sinusoidal_steady_state(
        &self,
        voltage: f64,
        frequency: f64,
        phase: f64,
    ) -> [[f64; 2]; 3] {
        super::linearized_steady_state(self.a, self.b, voltage, frequency, phase)
    }

    /// Per phase d/dt [i_s, i_r] = A·x + b·v at the present state for phase voltages `v_abc`.
    pub fn derivative(&self, v_abc: [f64; 3]) -> [[f64; 2]; 3] {
        let (a, b) = (&self.a, &self.b);
        std::array::from_fn(|ph| {
            let [is, ir] = self.x[ph];
            [
                a[0][0] * is + a[0][1] * ir + b[0] * v_abc[ph],
                a[1][0] * is + a[1][1] * ir + b[1] * v_abc[ph],
            ]
        })
    }

    /// (A, b) of [`LinearizedMotor::realization`] at this model's slip.
    pub fn matrices(&self) -> ([[f64; 2]; 2], [f64; 2]) {
        (self.a, self.b)
    }

    /// Per phase [i_s, i_r].
    pub fn state(&self) -> [[f64; 2]; 3] {
        self.x
    }

    pub fn set_state(&mut self, s: [[f64; 2]; 3]) {
        self.x = s;
    }

    /// Per-phase stator currents i_s.
    pub fn stator_currents(&self) -> [f64; 3] {
        [self.x[0][0], self.x[1][0], self.x[2][0]]
    }

    /// Per-phase rotor-branch currents i_r (stator-referred), e.g. for i_rd/i_rq via Clarke.
    pub fn rotor_currents(&self) -> [f64; 3] {
        [self.x[0][1], self.x[1][1], self.x[2][1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drive_math::admittance;
    use nalgebra::Complex;
    use std::f64::consts::PI;

    const SLIPS: [f64; 4] = [0.043, 0.2, 0.6, 1.0];
    type C = Complex<f64>;

    /// Poles p_k and residues r_k of eq. (2) (from drive-math's coefficients, not from A).
    fn poles_residues(slip: f64) -> [(f64, f64); 2] {
        let y = admittance(&MotorParams::default().elec, slip);
        let (d0, d1, d2) = (y.den[0], y.den[1], y.den[2]);
        let disc = d1 * d1 - 4.0 * d0 * d2;
        assert!(disc > 0.0);
        let q = -0.5 * (d1 + d1.signum() * disc.sqrt());
        let ps = [q / d0, d2 / q];
        ps.map(|p| (p, (y.num[0] * p + y.num[1]) / (2.0 * d0 * p + d1)))
    }

    /// Eigen-projectors of a 2×2 A with real distinct eigenvalues: A = Σ λ_k P_k.
    fn modal(a: [[f64; 2]; 2]) -> [(f64, [[f64; 2]; 2]); 2] {
        let tr = a[0][0] + a[1][1];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let disc = (tr * tr - 4.0 * det).sqrt();
        let q = -0.5 * (-tr + (-tr).signum() * disc);
        let l = [q, det / q];
        let proj = |k: usize| {
            let (lk, lj) = (l[k], l[1 - k]);
            let s = 1.0 / (lk - lj);
            [
                [(a[0][0] - lj) * s, a[0][1] * s],
                [a[1][0] * s, (a[1][1] - lj) * s],
            ]
        };
        [(l[0], proj(0)), (l[1], proj(1))]
    }

    /// (e^x − 1 − x)/x² without cancellation.
    fn phi2(x: f64) -> f64 {
        if x.abs() < 0.5 {
            let (mut t, mut s) = (0.5, 0.0);
            for k in 0..30 {
                s += t;
                t *= x / (k as f64 + 3.0);
            }
            s
        } else {
            (x.exp_m1() - x) / (x * x)
        }
    }

    fn mat_vec(m: &[[f64; 2]; 2], v: &[f64; 2]) -> [f64; 2] {
        [
            m[0][0] * v[0] + m[0][1] * v[1],
            m[1][0] * v[0] + m[1][1] * v[1],
        ]
    }

    #[test]
    fn realization_transfer_function_equals_eq2() {
        let p = MotorParams::default();
        for &s in &SLIPS {
            let (a, b) = LinearizedMotor::realization(&p, s);
            // [1 0]·(sI − A)⁻¹·b = (b0·s + a01·b1 − a11·b0) / (s² − tr·s + det).
            let num = [b[0], a[0][1] * b[1] - a[1][1] * b[0]];
            let den = [
                1.0,
                -(a[0][0] + a[1][1]),
                a[0][0] * a[1][1] - a[0][1] * a[1][0],
            ];
            let y = admittance(&p.elec, s);
            let d0 = y.den[0];
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            for k in 0..2 {
                assert!(rel(num[k], y.num[k] / d0) < 1e-13, "σ={s} num[{k}]");
            }
            for k in 0..3 {
                assert!(rel(den[k], y.den[k] / d0) < 1e-13, "σ={s} den[{k}]");
            }
        }
    }

    #[test]
    fn matrix_exponential_known_cases() {
        // Rotation generator, nilpotent, and exp(F)·exp(−F) = I for a dense 5×5.
        let th: f64 = 2.3;
        let r = nalgebra::Matrix2::new(0.0, th, -th, 0.0).exp();
        let er = (r - nalgebra::Matrix2::new(th.cos(), th.sin(), -th.sin(), th.cos()))
            .abs()
            .max();
        assert!(er < 1e-14, "{er}");
        let n = nalgebra::Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0).exp();
        let en = (n - nalgebra::Matrix3::new(1.0, 1.0, 0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0))
            .abs()
            .max();
        assert!(en < 1e-15, "{en}");
        let f = SMatrix::<f64, 5, 5>::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 * 0.4 - 0.9 + if i == j { 0.3 } else { 0.0 }
        });
        let id = f.exp() * (-f).exp();
        let ei = (id - SMatrix::<f64, 5, 5>::identity()).abs().max();
        assert!(ei < 1e-12, "{ei}");
    }

    #[test]
    fn zoh_blocks_match_modal_closed_form() {
        // Φ = Σ e^{λh}P, Φ_int = Σ (e^{λh}−1)/λ·P, Γ = Φ_int·b, Γ_int = Σ h²·φ₂(λh)·P·b.
        let p = MotorParams::default();
        let mut worst = 0.0f64;
        for &s in &SLIPS {
            let (a, b) = LinearizedMotor::realization(&p, s);
            let md = modal(a);
            for &h in &[1e-7, 1e-6, 1e-5, 3.7e-4, 1e-3, 0.1, 1.0] {
                let z = zoh_discretize(a, b, h);
                let mut phi = [[0.0; 2]; 2];
                let mut phi_int = [[0.0; 2]; 2];
                let mut gam_int = [0.0; 2];
                for &(l, pk) in &md {
                    let pb = mat_vec(&pk, &b);
                    for i in 0..2 {
                        for j in 0..2 {
                            phi[i][j] += (l * h).exp() * pk[i][j];
                            phi_int[i][j] += (l * h).exp_m1() / l * pk[i][j];
                        }
                        gam_int[i] += h * h * phi2(l * h) * pb[i];
                    }
                }
                let gam = mat_vec(&phi_int, &b);
                let err = |x: &[f64], y: &[f64]| {
                    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    x.iter()
                        .zip(y)
                        .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()))
                        / scale
                };
                let e = [
                    err(z.phi.as_flattened(), phi.as_flattened()),
                    err(z.phi_int.as_flattened(), phi_int.as_flattened()),
                    err(&z.gam, &gam),
                    err(&z.gam_int, &gam_int),
                ];
                let e = e.iter().fold(0.0f64, |m, v| m.max(*v));
                worst = worst.max(e);
                assert!(e < 1e-11, "σ={s} h={h}: {e}");
            }
        }
        println!("ZOH blocks vs modal closed form: max rel err {worst:.2e}");
    }

    #[test]
    fn step_response_equals_closed_form() {
        // From rest, held phase voltages: i_s(t) = V·(Y(0) + Σ r_k e^{p_k t}/p_k),
        // ∫₀ᵗ i_s = V·(Y(0)·t + Σ r_k (e^{p_k t} − 1)/p_k²), residues from eq. (2) itself.
        let p = MotorParams::default();
        let v = [100.0, -30.0, 0.0];
        let scale = 100.0 / p.elec.rs;
        let mut worst = (0.0f64, 0.0f64);
        for &s in &SLIPS {
            let pr = poles_residues(s);
            let y0 = 1.0 / p.elec.rs;
            let i_at = |t: f64| {
                y0 + pr
                    .iter()
                    .map(|(pk, rk)| rk * (pk * t).exp() / pk)
                    .sum::<f64>()
            };
            let int_at = |t: f64| {
                y0 * t
                    + pr.iter()
                        .map(|(pk, rk)| rk * (pk * t).exp_m1() / (pk * pk))
                        .sum::<f64>()
            };
            for &h in &[1e-6, 10e-6, 0.37e-3, 1e-3] {
                let mut m = LinearizedMotor::new(&p, s);
                let n = ((0.5 / h) as usize).min(100_000);
                for k in 0..n {
                    let o = m.step(v, h);
                    let (t0, t1) = (k as f64 * h, (k + 1) as f64 * h);
                    let (ie, ia) = (i_at(t1), (int_at(t1) - int_at(t0)) / h);
                    for ph in 0..3 {
                        let ee = (o.i_abc[ph] - v[ph] * ie).abs() / scale;
                        let ea = (o.i_abc_avg[ph] - v[ph] * ia).abs() / scale;
                        worst = (worst.0.max(ee), worst.1.max(ea));
                        assert!(ee < 1e-9 && ea < 1e-9, "σ={s} h={h} k={k}: {ee} {ea}");
                    }
                }
            }
        }
        println!(
            "step response vs closed form: max rel err end {:.2e}, avg {:.2e}",
            worst.0, worst.1
        );
    }

    #[test]
    fn step_average_equals_quadrature_of_exact_trajectory() {
        // Non-zero initial state, one long held step; trajectory by eigen-decomposition,
        // integrated with 400 panels of 5-point Gauss–Legendre.
        let p = MotorParams::default();
        let gl = [
            (0.0, 128.0 / 225.0),
            (-0.538_469_310_105_683, 0.478_628_670_499_366_5),
            (0.538_469_310_105_683, 0.478_628_670_499_366_5),
            (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
            (0.906_179_845_938_664, 0.236_926_885_056_189_1),
        ];
        for &s in &SLIPS {
            let (a, b) = LinearizedMotor::realization(&p, s);
            let md = modal(a);
            let (x0, u) = ([2.0, -1.5], 50.0);
            // x(t) = x_ss + Σ e^{λt}·P·(x0 − x_ss), x_ss = −A⁻¹·b·u.
            let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            let xss = [
                -(a[1][1] * b[0] - a[0][1] * b[1]) / det * u,
                -(-a[1][0] * b[0] + a[0][0] * b[1]) / det * u,
            ];
            let traj = |t: f64| {
                let d = [x0[0] - xss[0], x0[1] - xss[1]];
                let mut x = xss;
                for &(l, pk) in &md {
                    let pd = mat_vec(&pk, &d);
                    x[0] += (l * t).exp() * pd[0];
                    x[1] += (l * t).exp() * pd[1];
                }
                x
            };
            for &h in &[2e-4, 2e-3, 5e-2] {
                let mut m = LinearizedMotor::new(&p, s);
                m.set_state([x0, [0.0, 0.0], [0.0, 0.0]]);
                let o = m.step([u, 0.0, 0.0], h);
                let panels = 400;
                let w = h / panels as f64;
                let mut q = 0.0;
                for k in 0..panels {
                    let c = (k as f64 + 0.5) * w;
                    for &(xi, wi) in &gl {
                        q += 0.5 * w * wi * traj(c + 0.5 * w * xi)[0];
                    }
                }
                let end = traj(h);
                let sc = x0[0].abs().max(xss[0].abs());
                assert!(
                    (o.i_abc_avg[0] - q / h).abs() < 1e-12 * sc,
                    "σ={s} h={h}: {} vs {}",
                    o.i_abc_avg[0],
                    q / h
                );
                assert!((o.i_abc[0] - end[0]).abs() < 1e-12 * sc);
                assert!((m.rotor_currents()[0] - end[1]).abs() < 1e-12 * sc);
                // Untouched phases stay at rest.
                assert_eq!(o.i_abc[1], 0.0);
            }
        }
    }

    /// Simulates v_a = V·cos(ωt_k) sampled at each step start and held; returns the largest
    /// deviation, relative to |Y(jω)|·V, of the end-of-step and step-average currents over the
    /// last period from the given phasors (end sample at t_{k+1}, average referred to t_k).
    fn sinusoid_dev(s: f64, h: f64, hd_end: C, hd_avg: C) -> (f64, f64) {
        let p = MotorParams::default();
        let w = 2.0 * PI * 50.0;
        let amp = 100.0;
        let mut m = LinearizedMotor::new(&p, s);
        let n = (2.0 / h).round() as usize;
        let last = (0.02 / h).round() as usize;
        let y = yjw(s, w);
        let (mut de, mut da) = (0.0f64, 0.0f64);
        for k in 0..n {
            let t0 = k as f64 * h;
            let o = m.step([amp * (w * t0).cos(), 0.0, 0.0], h);
            if k >= n - last {
                let pe = (hd_end * amp * C::from_polar(1.0, w * (t0 + h))).re;
                let pa = (hd_avg * amp * C::from_polar(1.0, w * t0)).re;
                de = de.max((o.i_abc[0] - pe).abs());
                da = da.max((o.i_abc_avg[0] - pa).abs());
            }
        }
        let sc = y.norm() * amp;
        (de / sc, da / sc)
    }

    fn yjw(s: f64, w: f64) -> C {
        let y = admittance(&MotorParams::default().elec, s);
        let jw = C::new(0.0, w);
        (jw * y.num[0] + y.num[1]) / (jw * jw * y.den[0] + jw * y.den[1] + y.den[2])
    }

    #[test]
    fn sinusoid_matches_exact_zoh_equivalent() {
        // Exact discrete responses to a sampled-and-held input, from eq. (2)'s partial fractions:
        //   samples  H(z) = Σ (r_k/p_k)(a_k − 1)/(z − a_k),
        //   averages A(z) = Y(0) + (1/h)·Σ (r_k/p_k²)(a_k − 1)(z − 1)/(z − a_k), a_k = e^{p_k h}.
        let w = 2.0 * PI * 50.0;
        let y0 = 1.0 / MotorParams::default().elec.rs;
        for &s in &SLIPS {
            for &h in &[10e-6, 1e-3] {
                let z = C::from_polar(1.0, w * h);
                let pr = poles_residues(s);
                let mut hd = C::new(0.0, 0.0);
                let mut ad = C::new(y0, 0.0);
                for &(pk, rk) in &pr {
                    let ak = (pk * h).exp();
                    hd += (ak - 1.0) * rk / pk / (z - ak);
                    ad += (ak - 1.0) * rk / (pk * pk * h) * (z - 1.0) / (z - ak);
                }
                let (de, da) = sinusoid_dev(s, h, hd, ad);
                println!("σ={s} h={h:e}: vs exact ZOH equivalent: end {de:.2e}, avg {da:.2e}");
                assert!(de < 1e-9 && da < 1e-9);
            }
        }
    }

    #[test]
    fn sinusoid_matches_y_jw_with_zoh_factors() {
        // The held input's fundamental is V·sinc(ωh/2)·e^{−jωh/2}: samples follow
        // Y(jω)·V·sinc·e^{−jωh/2}; step averages add sinc·e^{+jωh/2}, i.e. Y(jω)·V·sinc², no lag.
        // The rest is aliasing of the hold's images, O((ωh)²) on samples, O((ωh)³) on averages.
        let w = 2.0 * PI * 50.0;
        for &s in &SLIPS {
            for &h in &[10e-6, 100e-6] {
                let x = w * h / 2.0;
                let sinc = x.sin() / x;
                let y = yjw(s, w);
                let (de, da) =
                    sinusoid_dev(s, h, y * sinc * C::from_polar(1.0, -x), y * sinc * sinc);
                println!("σ={s} h={h:e}: |Y(j2π50)| = {:.5} S, vs Y(jω) with ZOH factors: end {de:.2e}, avg {da:.2e}", y.norm());
                assert!(da < 1e-4, "avg {da}");
                if h <= 10e-6 {
                    assert!(de < 1e-4, "end {de}");
                }
            }
        }
    }

    /// A step of another length than the last uses its own exponential (ZOH and ramp): the
    /// same state as a fresh motor taking that step from the same currents.
    #[test]
    fn each_step_uses_the_exponential_of_its_own_length() {
        let p = MotorParams::default();
        let (v, dv) = ([10.0, 20.0, -30.0], [3e4, -1e5, 7e4]);
        let start = [[0.5, -0.2], [1.0, 0.3], [-1.5, 0.1]];
        for ramp in [false, true] {
            let step = |m: &mut LinearizedMotor, h: f64| {
                if ramp {
                    m.step_ramp(v, dv, h)
                } else {
                    m.step(v, h)
                }
            };
            let mut a = LinearizedMotor::new(&p, 0.2);
            a.set_state(start);
            step(&mut a, 1e-5);
            let s = a.state();
            let oa = step(&mut a, 2e-5);
            let mut b = LinearizedMotor::new(&p, 0.2);
            b.set_state(s);
            assert_eq!(step(&mut b, 2e-5), oa, "ramp {ramp}");
            assert_eq!(a.state(), b.state(), "ramp {ramp}");
        }
    }

    /// A step of no length (0, negative, NaN) changes nothing and reports the currents as
    /// they are, as the step's average too.
    #[test]
    fn a_step_of_no_length_changes_nothing() {
        let p = MotorParams::default();
        let mut m = LinearizedMotor::new(&p, 0.2);
        m.set_state([[0.5, -0.2], [1.0, 0.3], [-1.5, 0.1]]);
        let (s, i) = (m.state(), m.stator_currents());
        for h in [0.0, -1e-5, f64::NAN] {
            let plain = m.step([10.0, 20.0, -30.0], h);
            let ramp = m.step_ramp([10.0, 20.0, -30.0], [1e4, 0.0, -1e4], h);
            for o in [plain, ramp] {
                assert_eq!((o.i_abc, o.i_abc_avg), (i, i), "h {h}");
            }
            assert_eq!(m.state(), s);
        }
    }

    /// step_each is n steps of step, bit for bit: each step's output and the states after it.
    #[test]
    fn step_each_is_n_single_steps() {
        let p = MotorParams::default();
        let v = |j: usize| {
            let t = j as f64 * 1e-4;
            [
                300.0 * (314.0 * t).cos(),
                -150.0 + 0.1 * j as f64,
                20.0 * (j % 3) as f64,
            ]
        };
        let mut a = LinearizedMotor::new(&p, 0.2);
        let mut seen = Vec::new();
        a.step_each(50, 1e-4, v, |j, o, x| seen.push((j, o, *x)));
        assert_eq!(seen.len(), 50);
        let mut b = LinearizedMotor::new(&p, 0.2);
        for (k, (j, o, x)) in seen.into_iter().enumerate() {
            assert_eq!(j, k);
            assert_eq!(b.step(v(j), 1e-4), o, "step {j}");
            assert_eq!(b.state(), x, "step {j}");
        }
        assert_eq!(a.state(), b.state());
        assert_ne!(a.state(), [[0.0; 2]; 3]);
    }

    /// The ramp's rotor currents too are the limit of midpoint-held sub-steps.
    #[test]
    fn a_ramp_moves_the_rotor_currents_as_sub_steps_do() {
        let p = MotorParams::default();
        let (v, dv, h) = ([120.0, -40.0, -80.0], [3e4, -1e5, 7e4], 1e-3);
        let start = [[0.5, -0.2], [1.0, 0.3], [-1.5, 0.1]];
        let mut exact = LinearizedMotor::new(&p, 0.2);
        exact.set_state(start);
        exact.step_ramp(v, dv, h);
        let mut m = LinearizedMotor::new(&p, 0.2);
        m.set_state(start);
        let n = 2000;
        let dt = h / n as f64;
        for j in 0..n {
            let tau = (j as f64 + 0.5) * dt;
            m.step(std::array::from_fn(|k| v[k] + dv[k] * tau), dt);
        }
        for (ph, (e, s)) in exact.state().iter().zip(m.state()).enumerate() {
            for k in 0..2 {
                assert!(
                    (e[k] - s[k]).abs() < 1e-6 * e[k].abs().max(1.0),
                    "phase {ph}, state {k}: {} vs {}",
                    e[k],
                    s[k]
                );
            }
        }
    }

    #[test]
    fn cache_follows_h_and_state_roundtrips() {
        let p = MotorParams::default();
        let mut a = LinearizedMotor::new(&p, 0.2);
        let v = [10.0, 20.0, -30.0];
        a.step(v, 1e-5);
        a.step(v, 2e-5);
        let s = a.state();
        let o1 = a.step(v, 1e-5);
        let mut b = LinearizedMotor::new(&p, 0.2);
        b.set_state(s);
        let o2 = b.step(v, 1e-5);
        assert_eq!(o1, o2);
        assert_eq!(a.zoh.unwrap(), zoh_discretize(a.a, a.b, 1e-5));
        let s = a.state();
        assert_eq!(a.step(v, 0.0).i_abc, a.stator_currents());
        assert_eq!(a.state(), s);
    }

    /// The ramp against the same step cut into N sub-steps, each held at its midpoint value:
    /// that converges as 1/N² to the ramp's exact answer.
    #[test]
    fn a_ramp_is_the_limit_of_midpoint_held_sub_steps() {
        let p = MotorParams::default();
        let (v, dv, h) = ([120.0, -40.0, -80.0], [3e4, -1e5, 7e4], 1e-3);
        let start = [[0.5, -0.2], [1.0, 0.3], [-1.5, 0.1]];
        let mut exact = LinearizedMotor::new(&p, 0.2);
        exact.set_state(start);
        let e = exact.step_ramp(v, dv, h);
        let error = |n: usize| {
            let mut m = LinearizedMotor::new(&p, 0.2);
            m.set_state(start);
            let dt = h / n as f64;
            let mut avg = [0.0; 3];
            for j in 0..n {
                let tau = (j as f64 + 0.5) * dt;
                let o = m.step(std::array::from_fn(|k| v[k] + dv[k] * tau), dt);
                for k in 0..3 {
                    avg[k] += o.i_abc_avg[k] / n as f64;
                }
            }
            let scale = e.i_abc.iter().fold(0.0f64, |s, x| s.max(x.abs()));
            (0..3).fold(0.0f64, |s, k| {
                s.max((m.stator_currents()[k] - e.i_abc[k]).abs() / scale)
                    .max((avg[k] - e.i_abc_avg[k]).abs() / scale)
            })
        };
        // measured: 1.3e-3, 1.3e-5, 1.3e-7 (linearized), 1.7e-3, 1.7e-5, 1.7e-7 (nonlinear)
        let (e10, e100, e1000) = (error(10), error(100), error(1000));
        assert!(e1000 < 1e-6, "{e1000:e}");
        for (coarse, fine) in [(e10, e100), (e100, e1000)] {
            assert!(
                (coarse / fine - 100.0).abs() < 5.0,
                "second order: {coarse:e} / {fine:e}"
            );
        }
        assert_eq!(exact.state()[0][0], e.i_abc[0]);
    }

    #[test]
    fn slip_is_validated() {
        assert!(validate_slip(0.2).is_ok() && validate_slip(1.0).is_ok());
        for s in [0.0, -0.1, 1.0001, f64::NAN] {
            assert!(validate_slip(s).unwrap_err().starts_with("slip:"));
        }
        assert!(
            std::panic::catch_unwind(|| LinearizedMotor::new(&MotorParams::default(), 0.0))
                .is_err()
        );
    }

    #[test]
    fn linearized_step_timing() {
        let mut m = LinearizedMotor::new(&MotorParams::default(), 0.2);
        let n = 1_000_000;
        let t0 = std::time::Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            acc += std::hint::black_box(m.step(std::hint::black_box([100.0, -40.0, -60.0]), 10e-6))
                .i_abc_avg[0];
        }
        let ns = t0.elapsed().as_nanos() as f64 / n as f64;
        println!("LinearizedMotor::step(h = 10 µs): {ns:.1} ns/step ({acc:e})");
        assert!(ns < 2000.0);
    }
}
