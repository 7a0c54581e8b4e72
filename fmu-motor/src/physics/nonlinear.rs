//! Eq. (1): stationary-frame dq induction motor, states [i_sd, i_sq, i_rd, i_rq, w_m].

use super::{clarke, inverse_clarke, MotorParams, StepOutput};

/// Largest internal RK4 sub-step [s]. At 10 µs the global error on the currents is ~1e-9
/// of the peak (see tests), far inside the 1e-6 requirement, and an FMU step of 10 µs costs
/// exactly one RK4 step.
pub const MAX_SUBSTEP: f64 = 10e-6;

/// Coefficients of eq. (1) with Δ·Ls, Δ·Lr and J divided out; "w" ones multiply w_m.
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    s_rs: f64,     // −Rs/(ΔLs)
    s_w_lm2: f64,  // (P/2)·Lm²/Lr/(ΔLs)
    s_rr: f64,     // Rr·Lm/Lr/(ΔLs)
    s_w_lm: f64,   // (P/2)·Lm/(ΔLs)
    s_v: f64,      // 1/(ΔLs)
    r_rs: f64,     // Rs·Lm/Ls/(ΔLr)
    r_w_lm: f64,   // (P/2)·Lm/(ΔLr)
    r_rr: f64,     // −Rr/(ΔLr)
    r_w_lr: f64,   // (P/2)·Lr/(ΔLr) = (P/2)/Δ
    r_v: f64,      // −Lm/Ls/(ΔLr)
    m_t: f64,      // (3/4)·P·Lm/J
    m_b: f64,      // −B/J
    m_l: f64,      // −1/J
    torque_k: f64, // (3/4)·P·Lm
}

impl Coeffs {
    fn new(p: &MotorParams) -> Self {
        let e = &p.elec;
        let d = e.leakage();
        let half_p = 0.5 * p.poles as f64;
        let dls = d * e.ls;
        let dlr = d * e.lr;
        let torque_k = 0.75 * p.poles as f64 * e.lm;
        Coeffs {
            s_rs: -e.rs / dls,
            s_w_lm2: half_p * e.lm * e.lm / e.lr / dls,
            s_rr: e.rr * e.lm / e.lr / dls,
            s_w_lm: half_p * e.lm / dls,
            s_v: 1.0 / dls,
            r_rs: e.rs * e.lm / e.ls / dlr,
            r_w_lm: half_p * e.lm / dlr,
            r_rr: -e.rr / dlr,
            r_w_lr: half_p * e.lr / dlr,
            r_v: -e.lm / e.ls / dlr,
            m_t: torque_k / p.j,
            m_b: -p.b / p.j,
            m_l: -1.0 / p.j,
            torque_k,
        }
    }

    /// Right-hand side of eq. (1); `u` holds the input terms, constant over the step.
    #[inline(always)]
    fn rhs(&self, x: &[f64; 5], u: &[f64; 5]) -> [f64; 5] {
        let [sd, sq, rd, rq, w] = *x;
        [
            self.s_rs * sd + w * (self.s_w_lm2 * sq + self.s_w_lm * rq) + self.s_rr * rd + u[0],
            self.s_rs * sq - w * (self.s_w_lm2 * sd + self.s_w_lm * rd) + self.s_rr * rq + u[1],
            self.r_rs * sd - w * (self.r_w_lm * sq + self.r_w_lr * rq) + self.r_rr * rd + u[2],
            self.r_rs * sq + w * (self.r_w_lm * sd + self.r_w_lr * rd) + self.r_rr * rq + u[3],
            self.m_t * (sq * rd - sd * rq) + self.m_b * w + u[4],
        ]
    }
}

/// Number of RK4 sub-steps for a communication step `h` (tolerant to t += h round-off).
#[inline]
fn substeps(h: f64) -> usize {
    ((h / MAX_SUBSTEP) * (1.0 - 1e-9)).ceil().max(1.0) as usize
}

#[inline(always)]
fn axpy(x: &[f64; 5], a: f64, k: &[f64; 5]) -> [f64; 5] {
    [
        x[0] + a * k[0],
        x[1] + a * k[1],
        x[2] + a * k[2],
        x[3] + a * k[3],
        x[4] + a * k[4],
    ]
}

/// Nonlinear motor of eq. (1), classical RK4 with sub-steps ≤ [`MAX_SUBSTEP`].
#[derive(Clone, Debug)]
pub struct NonlinearMotor {
    c: Coeffs,
    x: [f64; 5],
}

impl NonlinearMotor {
    /// `p` should have passed [`MotorParams::validate`]. Currents start at zero.
    pub fn new(p: &MotorParams, w_m_start: f64) -> Self {
        NonlinearMotor {
            c: Coeffs::new(p),
            x: [0.0, 0.0, 0.0, 0.0, w_m_start],
        }
    }

    /// Advances by `h` with `v_abc` and `load_torque` held. The average is ∫i_sd, ∫i_sq
    /// integrated by the same RK4 (two quadrature states), hence exact for the integrator.
    /// `h ≤ 0` or NaN leaves the state unchanged and reports the present currents.
    pub fn step(&mut self, v_abc: [f64; 3], load_torque: f64, h: f64) -> StepOutput {
        let u = self.input_terms(v_abc, load_torque);
        self.advance::<false>(u, [0.0; 5], h)
    }

    /// As [`NonlinearMotor::step`] with the inputs ramping over the step:
    /// v_abc + dv_abc·τ and load_torque + d_load·τ, τ ∈ [0, h), each RK4 stage at its time.
    pub fn step_ramp(
        &mut self,
        v_abc: [f64; 3],
        dv_abc: [f64; 3],
        load_torque: f64,
        d_load: f64,
        h: f64,
    ) -> StepOutput {
        let u = self.input_terms(v_abc, load_torque);
        let rate = self.input_terms(dv_abc, d_load);
        self.advance::<true>(u, rate, h)
    }

    /// The terms by which the inputs enter eq. (1) (linear in them).
    fn input_terms(&self, v_abc: [f64; 3], load_torque: f64) -> [f64; 5] {
        let c = &self.c;
        let [vsd, vsq] = clarke(v_abc);
        [
            c.s_v * vsd,
            c.s_v * vsq,
            c.r_v * vsd,
            c.r_v * vsq,
            c.m_l * load_torque,
        ]
    }

    /// RK4 over h with the input terms `u` + `rate`·τ (`RAMP`; held `u` without, the same
    /// arithmetic as before ramps existed).
    #[inline(always)]
    fn advance<const RAMP: bool>(&mut self, u: [f64; 5], rate: [f64; 5], h: f64) -> StepOutput {
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(h > 0.0) {
            let i = inverse_clarke([self.x[0], self.x[1]]);
            return StepOutput {
                i_abc: i,
                i_abc_avg: i,
            };
        }
        let c = &self.c;
        let n = substeps(h);
        let dt = h / n as f64;
        let (dt2, dt6) = (0.5 * dt, dt / 6.0);
        let at = |tau: f64| if RAMP { axpy(&u, tau, &rate) } else { u };
        let mut x = self.x;
        let (mut qd, mut qq) = (0.0, 0.0);
        for j in 0..n {
            let tau = j as f64 * dt;
            let (u1, u2, u4) = (at(tau), at(tau + dt2), at(tau + dt));
            let k1 = c.rhs(&x, &u1);
            let x2 = axpy(&x, dt2, &k1);
            let k2 = c.rhs(&x2, &u2);
            let x3 = axpy(&x, dt2, &k2);
            let k3 = c.rhs(&x3, &u2);
            let x4 = axpy(&x, dt, &k3);
            let k4 = c.rhs(&x4, &u4);
            // Quadrature states: their stage derivatives are the stage values of i_sd, i_sq.
            qd += dt6 * (x[0] + 2.0 * (x2[0] + x3[0]) + x4[0]);
            qq += dt6 * (x[1] + 2.0 * (x2[1] + x3[1]) + x4[1]);
            for k in 0..5 {
                x[k] += dt6 * (k1[k] + 2.0 * (k2[k] + k3[k]) + k4[k]);
            }
        }
        self.x = x;
        let inv_h = 1.0 / h;
        StepOutput {
            i_abc: inverse_clarke([x[0], x[1]]),
            i_abc_avg: inverse_clarke([qd * inv_h, qq * inv_h]),
        }
    }

    /// [i_sd, i_sq, i_rd, i_rq, w_m].
    pub fn state(&self) -> [f64; 5] {
        self.x
    }

    pub fn set_state(&mut self, s: [f64; 5]) {
        self.x = s;
    }

    /// Electromagnetic torque (3/4)·P·Lm·(i_sq·i_rd − i_sd·i_rq), the factor of eq. (1).
    pub fn torque(&self) -> f64 {
        let [sd, sq, rd, rq, _] = self.x;
        self.c.torque_k * (sq * rd - sd * rq)
    }

    /// Present phase currents (inverse Clarke of i_sd, i_sq).
    pub fn i_abc(&self) -> [f64; 3] {
        inverse_clarke([self.x[0], self.x[1]])
    }

    /// Jacobian ∂ẋ/∂x of eq. (1) at the present state (the inputs enter additively).
    pub fn jacobian(&self) -> [[f64; 5]; 5] {
        let c = &self.c;
        let [sd, sq, rd, rq, w] = self.x;
        [
            [
                c.s_rs,
                w * c.s_w_lm2,
                c.s_rr,
                w * c.s_w_lm,
                c.s_w_lm2 * sq + c.s_w_lm * rq,
            ],
            [
                -w * c.s_w_lm2,
                c.s_rs,
                -w * c.s_w_lm,
                c.s_rr,
                -(c.s_w_lm2 * sd + c.s_w_lm * rd),
            ],
            [
                c.r_rs,
                -w * c.r_w_lm,
                c.r_rr,
                -w * c.r_w_lr,
                -(c.r_w_lm * sq + c.r_w_lr * rq),
            ],
            [
                w * c.r_w_lm,
                c.r_rs,
                w * c.r_w_lr,
                c.r_rr,
                c.r_w_lm * sd + c.r_w_lr * rd,
            ],
            [-c.m_t * rq, c.m_t * rd, c.m_t * sq, -c.m_t * sd, c.m_b],
        ]
    }

    /// The factors by which the inputs enter ẋ: the stator-voltage component into the
    /// stator-current derivative (1/(Δ·Ls)) and into the rotor one (−Lm/(Ls·Δ·Lr)), the load
    /// torque into the speed derivative (−1/J).
    pub fn input_gains(&self) -> [f64; 3] {
        [self.c.s_v, self.c.r_v, self.c.m_l]
    }

    /// Time derivative ẋ of eq. (1) at the present state for held `v_abc`, `load_torque`.
    pub fn derivative(&self, v_abc: [f64; 3], load_torque: f64) -> [f64; 5] {
        self.c.rhs(&self.x, &self.input_terms(v_abc, load_torque))
    }
}

#[cfg(test)]
mod tests {
    use super::super::{slip, LinearizedMotor};
    use super::*;
    use nalgebra::Complex;
    use std::f64::consts::PI;

    const W50: f64 = 2.0 * PI * 50.0;
    const TAU: f64 = 2.0 * PI / 3.0;

    /// Balanced supply sampled at the step midpoint (no ZOH phase lag; the held signal's
    /// fundamental is still attenuated by sinc(ωh/2)).
    fn supply(v: f64, k: usize, h: f64) -> [f64; 3] {
        let th = W50 * (k as f64 + 0.5) * h;
        [v * th.cos(), v * (th - TAU).cos(), v * (th + TAU).cos()]
    }

    /// Independent reference: eq. (1) typed in literally from the paper, RK4 with fixed `dt`
    /// and RK4 quadrature of i_sd, i_sq.
    struct Reference {
        p: MotorParams,
        x: [f64; 7],
    }

    impl Reference {
        fn f(&self, x: &[f64; 7], vsd: f64, vsq: f64, lam: f64) -> [f64; 7] {
            let (rs, rr, ls, lr, lm) = (
                self.p.elec.rs,
                self.p.elec.rr,
                self.p.elec.ls,
                self.p.elec.lr,
                self.p.elec.lm,
            );
            let pp = self.p.poles as f64;
            let d = 1.0 - lm * lm / (ls * lr);
            let [isd, isq, ird, irq, wm, _, _] = *x;
            [
                (-rs * isd
                    + wm * pp * lm * lm / (2.0 * lr) * isq
                    + rr * lm / lr * ird
                    + wm * pp * lm / 2.0 * irq
                    + vsd)
                    / (d * ls),
                (-wm * pp * lm * lm / (2.0 * lr) * isd - rs * isq - wm * pp * lm / 2.0 * ird
                    + rr * lm / lr * irq
                    + vsq)
                    / (d * ls),
                (rs * lm / ls * isd
                    - wm * pp * lm / 2.0 * isq
                    - rr * ird
                    - wm * pp * lr / 2.0 * irq
                    - lm / ls * vsd)
                    / (d * lr),
                (wm * pp * lm / 2.0 * isd + rs * lm / ls * isq + wm * pp * lr / 2.0 * ird
                    - rr * irq
                    - lm / ls * vsq)
                    / (d * lr),
                (0.75 * (isq * ird - isd * irq) * pp * lm - lam - self.p.b * wm) / self.p.j,
                isd,
                isq,
            ]
        }

        fn step(&mut self, v: [f64; 3], lam: f64, h: f64, dt: f64) -> ([f64; 3], [f64; 3]) {
            let vsd = (2.0f64 / 3.0).sqrt() * (v[0] - v[1] / 2.0 - v[2] / 2.0);
            let vsq = (v[1] - v[2]) / 2.0f64.sqrt();
            let n = (h / dt).round() as usize;
            let dt = h / n as f64;
            self.x[5] = 0.0;
            self.x[6] = 0.0;
            for _ in 0..n {
                let x = self.x;
                let add = |a: &[f64; 7], s: f64, k: &[f64; 7]| {
                    let mut o = *a;
                    for i in 0..7 {
                        o[i] += s * k[i];
                    }
                    o
                };
                let k1 = self.f(&x, vsd, vsq, lam);
                let k2 = self.f(&add(&x, dt / 2.0, &k1), vsd, vsq, lam);
                let k3 = self.f(&add(&x, dt / 2.0, &k2), vsd, vsq, lam);
                let k4 = self.f(&add(&x, dt, &k3), vsd, vsq, lam);
                for i in 0..7 {
                    self.x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            (
                inverse_clarke([self.x[0], self.x[1]]),
                inverse_clarke([self.x[5] / h, self.x[6] / h]),
            )
        }
    }

    struct Errors {
        peak: f64,
        end: f64,
        avg: f64,
        wm: f64,
    }

    /// 320 V 50 Hz from rest for `t_end`, comparing against the reference at `dt_ref`.
    fn compare(h: f64, t_end: f64, dt_ref: f64) -> Errors {
        let p = MotorParams::default();
        let mut m = NonlinearMotor::new(&p, 0.0);
        let mut r = Reference { p, x: [0.0; 7] };
        let n = (t_end / h).round() as usize;
        let (mut peak, mut e_end, mut e_avg, mut e_w, mut w_peak) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 0..n {
            let v = supply(320.0, k, h);
            let o = m.step(v, 0.0, h);
            let (ie, ia) = r.step(v, 0.0, h, dt_ref);
            for ph in 0..3 {
                peak = peak.max(ie[ph].abs());
                e_end = e_end.max((o.i_abc[ph] - ie[ph]).abs());
                e_avg = e_avg.max((o.i_abc_avg[ph] - ia[ph]).abs());
            }
            w_peak = w_peak.max(r.x[4].abs());
            e_w = e_w.max((m.state()[4] - r.x[4]).abs());
        }
        Errors {
            peak,
            end: e_end / peak,
            avg: e_avg / peak,
            wm: e_w / w_peak,
        }
    }

    #[test]
    fn nonlinear_accuracy_vs_tight_reference() {
        for &h in &[10e-6, 1e-3, 37e-6] {
            let e = compare(h, 1.0, 0.5e-6);
            println!(
                "h = {h:e}: peak |i| = {:.3} A, max rel err end = {:.2e}, avg = {:.2e}, w_m = {:.2e}",
                e.peak, e.end, e.avg, e.wm
            );
            assert!(
                e.end <= 1e-6 && e.avg <= 1e-6,
                "h = {h}: {} {}",
                e.end,
                e.avg
            );
        }
    }

    #[test]
    fn reference_is_converged() {
        // The reference at 0.5 µs vs itself at 1 µs: RK4 error ∝ dt⁴, so its own error is
        // ~1/15 of this difference.
        let p = MotorParams::default();
        let mut a = Reference { p, x: [0.0; 7] };
        let mut b = Reference { p, x: [0.0; 7] };
        let h = 1e-3;
        let (mut peak, mut err) = (0.0f64, 0.0f64);
        for k in 0..1000 {
            let v = supply(320.0, k, h);
            let (ia, _) = a.step(v, 0.0, h, 0.5e-6);
            let (ib, _) = b.step(v, 0.0, h, 1e-6);
            for ph in 0..3 {
                peak = peak.max(ia[ph].abs());
                err = err.max((ia[ph] - ib[ph]).abs());
            }
        }
        println!("reference 1 µs vs 0.5 µs: max rel diff {:.2e}", err / peak);
        assert!(err / peak < 1e-9);
    }

    /// A ramp against the same step cut into N held sub-steps at their midpoint values (which
    /// converge as 1/N² to the ramp), and a zero ramp is the held step bit for bit.
    #[test]
    fn a_ramp_is_the_limit_of_midpoint_held_sub_steps() {
        let p = MotorParams::default();
        let (v, dv, load, d_load, h) = ([150.0, -60.0, -90.0], [4e4, -9e4, 5e4], 1.0, 200.0, 1e-3);
        let start = [1.0, -0.5, -0.8, 0.6, 100.0];
        let mut exact = NonlinearMotor::new(&p, 0.0);
        exact.set_state(start);
        let e = exact.step_ramp(v, dv, load, d_load, h);
        let error = |n: usize| {
            let mut m = NonlinearMotor::new(&p, 0.0);
            m.set_state(start);
            let dt = h / n as f64;
            for j in 0..n {
                let tau = (j as f64 + 0.5) * dt;
                m.step(
                    std::array::from_fn(|k| v[k] + dv[k] * tau),
                    load + d_load * tau,
                    dt,
                );
            }
            let s = m.state();
            (0..5).fold(0.0f64, |worst, k| {
                let scale = if k == 4 { 100.0 } else { 1.0 };
                worst.max((s[k] - exact.state()[k]).abs() / scale)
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
        let (mut held, mut zero) = (NonlinearMotor::new(&p, 0.0), NonlinearMotor::new(&p, 0.0));
        held.set_state(start);
        zero.set_state(start);
        assert_eq!(
            held.step(v, load, h),
            zero.step_ramp(v, [0.0; 3], load, 0.0, h)
        );
        assert_eq!(held.state(), zero.state());
        assert!(e.i_abc_avg.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn substep_count() {
        assert_eq!(substeps(10e-6), 1);
        assert_eq!(substeps(10e-6 * (1.0 + 1e-12)), 1);
        assert_eq!(substeps(1e-3), 100);
        assert_eq!(substeps(37e-6), 4);
        assert_eq!(substeps(1e-9), 1);
    }

    #[test]
    fn step_split_is_consistent_and_state_roundtrips() {
        // One 1 ms step = 100 steps of 10 µs with the same held inputs (same sub-steps).
        let p = MotorParams::default();
        let mut a = NonlinearMotor::new(&p, 20.0);
        a.set_state([1.0, -2.0, 0.5, 0.3, 20.0]);
        let mut b = a.clone();
        let v = [300.0, -100.0, -150.0];
        let oa = a.step(v, 1.0, 1e-3);
        let mut avg = [0.0; 3];
        let mut ob = oa;
        for _ in 0..100 {
            ob = b.step(v, 1.0, 1e-5);
            for ph in 0..3 {
                avg[ph] += ob.i_abc_avg[ph] / 100.0;
            }
        }
        for ph in 0..3 {
            assert!((oa.i_abc[ph] - ob.i_abc[ph]).abs() < 1e-12);
            assert!((oa.i_abc_avg[ph] - avg[ph]).abs() < 1e-12);
        }
        // Save, advance, restore, advance again: bit-identical.
        let s = a.state();
        let o1 = a.step(v, 0.0, 2.5e-4);
        a.set_state(s);
        let o2 = a.step(v, 0.0, 2.5e-4);
        assert_eq!(o1, o2);
        // h = 0 is a no-op; the mean over no time is the present value (its limit), not 0/0.
        let s = a.state();
        let o = a.step(v, 0.0, 0.0);
        assert_eq!(a.state(), s);
        assert_eq!(o.i_abc, a.i_abc());
        assert_eq!(o.i_abc_avg, a.i_abc());
    }

    #[test]
    fn locked_rotor_equals_linearized_at_unit_slip() {
        // With w_m ≡ 0 (huge J) each axis of eq. (1) is the per-phase circuit at σ = 1;
        // a balanced supply has no zero sequence, so both models must give the same i_abc.
        let p = MotorParams {
            j: 1e30,
            ..MotorParams::default()
        };
        let mut nl = NonlinearMotor::new(&p, 0.0);
        let mut lin = LinearizedMotor::new(&p, 1.0);
        let h = 10e-6;
        let (mut peak, mut err) = (0.0f64, 0.0f64);
        for k in 0..50_000 {
            let v = supply(320.0, k, h);
            let a = nl.step(v, 0.0, h);
            let b = lin.step(v, h);
            for ph in 0..3 {
                peak = peak.max(b.i_abc[ph].abs());
                err = err
                    .max((a.i_abc[ph] - b.i_abc[ph]).abs())
                    .max((a.i_abc_avg[ph] - b.i_abc_avg[ph]).abs());
            }
        }
        assert!(nl.state()[4].abs() < 1e-20);
        println!(
            "locked rotor: nonlinear vs linearized(σ=1) max rel diff {:.2e}",
            err / peak
        );
        assert!(err / peak < 1e-8);
    }

    /// Steady-state slip of eq. (1) from the phasor equivalent circuit, for a balanced
    /// supply of peak `v`: |v_dq| = √(3/2)·v, T = (3/4)·P·Lm·Im(i_s·conj(i_r)), T = Bω_m + Λ.
    fn analytic_slip(v: f64, load: f64) -> f64 {
        let p = MotorParams::default();
        let e = p.elec;
        let net = |s: f64| {
            let ws = s * W50;
            let a = Complex::new(0.0, -ws * e.lm) / Complex::new(e.rr, ws * e.lr);
            let is = Complex::new(v * 1.5f64.sqrt(), 0.0)
                / (Complex::new(e.rs, 0.0) + Complex::new(0.0, W50) * (e.ls + a * e.lm));
            let ir = a * is;
            0.75 * p.poles as f64 * e.lm * (is * ir.conj()).im
                - p.b * (2.0 / p.poles as f64) * W50 * (1.0 - s)
                - load
        };
        // First sign change from σ = 0 upward: the stable operating point.
        let mut s = 1e-6;
        while net(s + 1e-3) < 0.0 {
            s += 1e-3;
        }
        let (mut lo, mut hi) = (s, s + 1e-3);
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            if net(m) < 0.0 {
                lo = m
            } else {
                hi = m
            }
        }
        0.5 * (lo + hi)
    }

    /// Runs from rest for `t_end`; returns the mean slip over the last 0.2 s and over the
    /// 0.2 s before (to check it has settled).
    fn run_slip(v: f64, load: f64, h: f64, t_end: f64) -> (f64, f64) {
        let p = MotorParams::default();
        let mut m = NonlinearMotor::new(&p, 0.0);
        let n = (t_end / h).round() as usize;
        let win = (0.2 / h).round() as usize;
        let (mut last, mut prev) = (0.0, 0.0);
        for k in 0..n {
            m.step(supply(v, k, h), load, h);
            let s = slip(p.poles, m.state()[4], 50.0);
            if k >= n - win {
                last += s;
            } else if k >= n - 2 * win {
                prev += s;
            }
        }
        (last / win as f64, prev / win as f64)
    }

    fn check_slip(v: f64, load: f64, t_end: f64, target: f64, tol: f64) {
        let sinc = |h: f64| {
            let x = W50 * h / 2.0;
            x.sin() / x
        };
        for &h in &[0.5e-3, 10e-6] {
            let (s, s_prev) = run_slip(v, load, h, t_end);
            // The midpoint-sampled ZOH supply has fundamental amplitude v·sinc(ωh/2).
            let s_an = analytic_slip(v * sinc(h), load);
            println!(
                "{v} V, Λ = {load} N·m, h = {h:e}: slip = {s:.5} (previous 0.2 s {s_prev:.5}), \
                 analytic for the held supply {s_an:.5}, continuous supply {:.5}",
                analytic_slip(v, load)
            );
            assert!((s - s_prev).abs() < 2e-4, "not settled: {s} vs {s_prev}");
            assert!(
                (s - s_an).abs() < 5e-4,
                "simulation {s} vs phasor analysis {s_an}"
            );
            assert!(
                (s - target).abs() <= tol,
                "slip {s}, target {target} ± {tol}"
            );
        }
    }

    #[test]
    fn slip_320v_no_load() {
        check_slip(320.0, 0.0, 6.0, 0.0427, 0.0005);
    }

    #[test]
    fn slip_192v_no_load() {
        check_slip(192.0, 0.0, 6.0, 0.131, 0.005);
    }

    #[test]
    fn slip_192v_load_1_366() {
        check_slip(192.0, 1.366, 6.0, 0.20, 0.005);
    }

    #[test]
    fn slip_192v_load_5_08() {
        // Near breakdown (σ ≈ 0.69) the speed loop is slow (τ ≈ 1 s): run 12 s.
        check_slip(192.0, 5.08, 12.0, 0.60, 0.005);
    }

    #[test]
    fn torque_factor_vs_power_balance() {
        // Electrical power balance of eq. (1) in power-invariant dq: p_in − copper losses −
        // dW_mag/dt = ω_e·Lm·(i_sq i_rd − i_sd i_rq) = (P/2)·Lm·(…)·w_m. Eq. (1)'s torque
        // (3/4)·P·Lm·(…) is 3/2 of that (the amplitude-invariant factor); the documented slip
        // checks need eq. (1) as written, so this pins the factor 1.5 deliberately.
        let p = MotorParams::default();
        let e = p.elec;
        let c = Coeffs::new(&p);
        let x = [1.0, 2.0, -0.5, 0.7, 120.0];
        let (vsd, vsq) = (250.0, -80.0);
        let u = [c.s_v * vsd, c.s_v * vsq, c.r_v * vsd, c.r_v * vsq, 0.0];
        let f = c.rhs(&x, &u);
        let p_in = vsd * x[0] + vsq * x[1];
        let loss = e.rs * (x[0] * x[0] + x[1] * x[1]) + e.rr * (x[2] * x[2] + x[3] * x[3]);
        let dw = x[0] * (e.ls * f[0] + e.lm * f[2])
            + x[1] * (e.ls * f[1] + e.lm * f[3])
            + x[2] * (e.lm * f[0] + e.lr * f[2])
            + x[3] * (e.lm * f[1] + e.lr * f[3]);
        let p_em = p_in - loss - dw;
        let mut m = NonlinearMotor::new(&p, 0.0);
        m.set_state(x);
        let expect = 0.75 * 4.0 * 0.4425 * (2.0 * -0.5 - 1.0 * 0.7);
        assert!((m.torque() - expect).abs() < 1e-14);
        assert!(
            (m.torque() * x[4] - 1.5 * p_em).abs() < 1e-9 * p_in.abs(),
            "{} vs {}",
            m.torque() * x[4],
            p_em
        );
    }

    #[test]
    fn nonlinear_step_timing() {
        let p = MotorParams::default();
        let mut m = NonlinearMotor::new(&p, 0.0);
        let n = 1_000_000;
        let v = [100.0, -40.0, -60.0];
        let t0 = std::time::Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            acc += std::hint::black_box(m.step(std::hint::black_box(v), 0.0, 10e-6)).i_abc_avg[0];
        }
        let ns = t0.elapsed().as_nanos() as f64 / n as f64;
        println!("NonlinearMotor::step(h = 10 µs): {ns:.1} ns/step ({acc:e})");
        assert!(ns < 2000.0);
    }
}
