//! Step 2 of the design: the KKT conditions of the semi-infinite program, reduced to the
//! active local maxima ω_j of |B| with multipliers λ_j, as a square nonlinear system in
//! (c₁…c_n, λ_j, ω_j) over b = T·c, and Newton's method on it.

use super::basis::Basis;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// A KKT point of the reduced problem: the variables c, b = T·c, active frequencies,
/// multipliers, and the Newton steps that reached it.
#[derive(Clone, Debug)]
pub(super) struct KktPoint {
    pub c: Vec<f64>,
    pub b: Vec<f64>,
    pub w: Vec<f64>,
    pub lambda: Vec<f64>,
    pub iterations: usize,
}

/// c = C(ω)b, d = D(ω)b, e = E(ω)b with C_kl = cos((k−l)ω), D = ∂C/∂ω, E = ∂²C/∂ω² (so that
/// bᵀCb = |B(e^{jω})|², bᵀDb = ∂/∂ω|B|², bᵀEb = ∂²/∂ω²|B|²).
pub(super) fn trig_products(b: &[f64], w: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = b.len();
    let cs: Vec<(f64, f64)> = (0..n).map(|j| (j as f64 * w).sin_cos()).collect();
    let (mut c, mut d, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let (mut ck, mut dk, mut ek) = (0.0, 0.0, 0.0);
        for (l, &bl) in b.iter().enumerate() {
            let lag = k as f64 - l as f64;
            let (s, co) = cs[k.abs_diff(l)];
            // sin(lag·ω) is odd in lag; −lag·sin(lag·ω) even.
            let s = if k < l { -s } else { s };
            ck += bl * co;
            dk -= bl * lag * s;
            ek -= bl * lag * lag * co;
        }
        c[k] = ck;
        d[k] = dk;
        e[k] = ek;
    }
    (c, d, e)
}

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Toeplitz product (q_|k−l|)·b.
pub(super) fn toeplitz_mul(q: &[f64], b: &[f64]) -> Vec<f64> {
    (0..b.len())
        .map(|k| {
            b.iter()
                .enumerate()
                .map(|(l, &bl)| q[k.abs_diff(l)] * bl)
                .sum()
        })
        .collect()
}

/// bᵀQb for Toeplitz Q = (q_|i−j|).
pub(super) fn objective_of(b: &[f64], q: &[f64]) -> f64 {
    dot(b, &toeplitz_mul(q, b))
}

/// The lags t_k = qn_k + Σ_j λ_j cos(kω_j), k = 0..n, of the Toeplitz matrix
/// Q̃ + Σ_j λ_j C(ω_j) (the Hessian of the Lagrangian in b, halved).
pub(super) fn lagrangian_lags(qn: &[f64], w: &[f64], lambda: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|lag| {
            qn[lag]
                + w.iter()
                    .zip(lambda)
                    .map(|(&wj, &lj)| lj * (lag as f64 * wj).cos())
                    .sum::<f64>()
        })
        .collect()
}

/// The reduced problem of the polish: minimize bᵀQ̃b over b = T·c (c₀ = 1) subject to
/// |B(e^{jω_j})|² = γ² at the active frequencies, which are local maxima of |B|.
#[derive(Clone, Copy)]
pub(super) struct KktProblem<'a> {
    /// Normalized weights (qn₀ = 1) of Q̃.
    pub qn: &'a [f64],
    pub basis: &'a Basis,
    /// The bound h_inf on |B|.
    pub gamma: f64,
}

/// An iterate of Newton's method: the variables c (c₀ = 1 stays), multipliers, frequencies.
struct Iterate {
    c: Vec<f64>,
    lambda: Vec<f64>,
    w: Vec<f64>,
}

impl Iterate {
    /// The iterate `alpha` times `step` (ordered as the unknowns of the KKT system) away,
    /// the frequencies reflected into [0, π].
    fn advance(&self, step: &DVector<f64>, alpha: f64) -> Iterate {
        let (m, p) = (self.c.len() - 1, self.w.len());
        Iterate {
            c: (0..=m)
                .map(|k| {
                    if k == 0 {
                        self.c[0]
                    } else {
                        self.c[k] + alpha * step[k - 1]
                    }
                })
                .collect(),
            lambda: (0..p)
                .map(|j| self.lambda[j] + alpha * step[m + j])
                .collect(),
            w: (0..p)
                .map(|j| reflect(self.w[j] + alpha * step[m + p + j]))
                .collect(),
        }
    }

    fn is_finite(&self) -> bool {
        self.c
            .iter()
            .chain(&self.w)
            .chain(&self.lambda)
            .all(|v| v.is_finite())
    }

    fn into_point(self, basis: &Basis, iterations: usize) -> KktPoint {
        KktPoint {
            b: basis.expand(&self.c),
            c: self.c,
            w: self.w,
            lambda: self.lambda,
            iterations,
        }
    }
}

/// x mirrored at 0 and π into [0, π].
fn reflect(x: f64) -> f64 {
    let x = if x < 0.0 { -x } else { x };
    let x = if x > PI { 2.0 * PI - x } else { x };
    x.clamp(0.0, PI)
}

impl KktProblem<'_> {
    /// The KKT residual F(c, λ, ω) over b = T·c and, if `jac`, its Jacobian with respect to
    /// (c₁…c_n, λ, ω). F = (Tᵀ(2Q̃b + 2Σλ_j C(ω_j)b) rows 1..n; g(b, ω_j) = bᵀC(ω_j)b − γ²;
    /// ∂g/∂ω(b, ω_j) = bᵀD(ω_j)b).
    pub(super) fn residual(
        &self,
        c: &[f64],
        w: &[f64],
        lambda: &[f64],
        jac: bool,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let (qn, basis, gamma) = (self.qn, self.basis, self.gamma);
        let b = basis.expand(c);
        let m = c.len() - 1;
        let p = w.len();
        let n = m + 2 * p;
        let q = basis.reduce(&toeplitz_mul(qn, &b));
        let mut f = DVector::<f64>::zeros(n);
        let mut jm = if jac {
            Some(DMatrix::<f64>::zeros(n, n))
        } else {
            None
        };
        for k in 0..m {
            f[k] = 2.0 * q[k + 1];
        }
        if let Some(jm) = jm.as_mut() {
            // Hessian of the Lagrangian on c₁…c_n: Tᵀ·2·Toeplitz(qn + Σ λ_j cos(· ω_j))·T.
            let t = lagrangian_lags(qn, w, lambda, b.len());
            let h = basis.reduce_sym(DMatrix::from_fn(b.len(), b.len(), |k, l| {
                2.0 * t[k.abs_diff(l)]
            }));
            for k in 0..m {
                for l in 0..m {
                    jm[(k, l)] = h[(k + 1, l + 1)];
                }
            }
        }
        for j in 0..p {
            let (cb, db, eb) = trig_products(&b, w[j]);
            let (cc, dc) = (basis.reduce(&cb), basis.reduce(&db));
            let (rl, rw) = (m + j, m + p + j);
            for k in 0..m {
                f[k] += 2.0 * lambda[j] * cc[k + 1];
            }
            f[rl] = dot(&b, &cb) - gamma * gamma;
            f[rw] = dot(&b, &db);
            if let Some(jm) = jm.as_mut() {
                for k in 0..m {
                    jm[(k, rl)] = 2.0 * cc[k + 1];
                    jm[(k, rw)] = 2.0 * lambda[j] * dc[k + 1];
                    jm[(rl, k)] = 2.0 * cc[k + 1];
                    jm[(rw, k)] = 2.0 * dc[k + 1];
                }
                jm[(rl, rw)] = f[rw];
                jm[(rw, rw)] = dot(&b, &eb);
            }
        }
        (f, jm)
    }

    /// The multipliers that best satisfy the stationarity rows at (c, ω) in the least-squares
    /// sense (empty without active frequencies); None if the SVD fails.
    fn initial_multipliers(&self, c: &[f64], w: &[f64]) -> Option<Vec<f64>> {
        let (m, p) = (c.len() - 1, w.len());
        if p == 0 {
            return Some(Vec::new());
        }
        let full = self.basis.expand(c);
        let q = self.basis.reduce(&toeplitz_mul(self.qn, &full));
        let cols: Vec<Vec<f64>> = w
            .iter()
            .map(|&wj| self.basis.reduce(&trig_products(&full, wj).0))
            .collect();
        let cm = DMatrix::from_fn(m, p, |k, j| cols[j][k + 1]);
        let rhs = DVector::from_fn(m, |k, _| -q[k + 1]);
        let l = cm.svd(true, true).solve(&rhs, 1e-14).ok()?;
        Some(l.iter().copied().collect())
    }

    /// Backtracking from `alpha`: the first of alpha, alpha/2, … (40 tries) whose residual
    /// norm is below (1 − 1e-4·alpha)·`fnorm` (Armijo on ‖F‖: the Newton step is a descent
    /// direction of ½‖F‖²), with the last alpha tried; the first one at once if `done`.
    fn line_search(
        &self,
        x: &Iterate,
        step: &DVector<f64>,
        mut alpha: f64,
        fnorm: f64,
        done: bool,
    ) -> (f64, Option<Iterate>) {
        for _ in 0..40 {
            let t = x.advance(step, alpha);
            if done
                || self.residual(&t.c, &t.w, &t.lambda, false).0.norm()
                    <= (1.0 - 1e-4 * alpha) * fnorm
            {
                return (alpha, Some(t));
            }
            alpha *= 0.5;
        }
        (alpha, None)
    }

    /// Newton's method on the KKT system from c₀ and the candidate active frequencies w₀; the
    /// multipliers start from the least-squares solution of the stationarity rows.
    /// Globalized for flat, nearly degenerate designs (a stop band level to 1e-8, where the
    /// ω-curvature is tiny): the step is scaled so that no ω_j moves by more than π/(2m) and
    /// backtracked until ‖F‖ decreases; full steps near the solution (quadratic convergence).
    /// An endpoint ω_j ∈ {0, π} stays there (∂g/∂ω ≡ 0 at both). None if the Jacobian is
    /// singular or the iteration does not converge.
    pub(super) fn newton(&self, c0: &[f64], w0: &[f64], max_steps: usize) -> Option<KktPoint> {
        let m = c0.len() - 1;
        let p = w0.len();
        let lambda = self.initial_multipliers(c0, w0)?;
        let mut x = Iterate {
            c: c0.to_vec(),
            lambda,
            w: w0.to_vec(),
        };
        let w_trust = PI / (2.0 * (self.qn.len() - 1) as f64);
        let mut damped = 0;
        for it in 1..=max_steps {
            let (f, jac) = self.residual(&x.c, &x.w, &x.lambda, true);
            let fnorm = f.norm();
            let step = jac?.lu().solve(&(-&f))?;
            if step.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let dw_max = (0..p).map(|j| step[m + p + j].abs()).fold(0.0, f64::max);
            let bmax = x.c.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            let db = (0..m).map(|k| step[k].abs()).fold(0.0, f64::max) / bmax;
            // Converged: the Newton step is at the rounding level.
            let done = db <= 1e-13 && dw_max <= 1e-10;
            let alpha = if dw_max > w_trust {
                w_trust / dw_max
            } else {
                1.0
            };
            let (alpha, accepted) = self.line_search(&x, &step, alpha, fnorm, done);
            // Stagnation at a local minimum of ‖F‖ away from a solution (a wrong active set):
            // give up early, the exchange continues.
            let at_rounding = db <= 1e-10 && dw_max <= 1e-8;
            damped = if alpha < 0.05 && !at_rounding {
                damped + 1
            } else {
                0
            };
            if damped >= 3 {
                return None;
            }
            match accepted {
                Some(next) => x = next,
                // No decrease of ‖F‖ along a step at the rounding level of an ill-conditioned
                // system (small slips): converged as far as double precision goes.
                None if at_rounding => return Some(x.into_point(self.basis, it)),
                None => return None,
            }
            if !x.is_finite() {
                return None;
            }
            if done {
                return Some(x.into_point(self.basis, it));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::maxima::mag2_derivs;
    use super::*;

    /// A Newton step of an ω_j past 0 or π lands at its mirror image: |B(e^{jω})| is even in
    /// ω and 2π-periodic, so the mirror is the same constraint.
    #[test]
    fn a_frequency_past_an_end_is_mirrored_into_0_to_pi() {
        for &(x, expected) in &[
            (0.3, 0.3),
            (-0.3, 0.3),
            (PI + 0.2, PI - 0.2),
            (0.0, 0.0),
            (PI, PI),
            (-PI - 0.5, PI - 0.5),
            (7.0, 0.0),
        ] {
            let r = reflect(x);
            assert!(
                (r - expected).abs() <= 4.0 * f64::EPSILON,
                "reflect({x}) = {r}, not {expected}"
            );
        }
        for x in [-1e-300, 1e-300, 2.0 * PI] {
            assert!((0.0..=PI).contains(&reflect(x)), "{x}");
        }
    }

    /// The derivatives of the KKT system: the C, D, E products against f, f′, f″ of |B|²
    /// and against central differences of each other.
    #[test]
    fn trig_derivatives_match_finite_differences() {
        let b = [1.0, -1.7, 1.1, -0.3, 0.05, 0.2];
        for &w in &[0.0, 0.3, 1.7, PI] {
            let (c, d, e) = trig_products(&b, w);
            let (f, f1, f2) = mag2_derivs(&b, w);
            assert!((dot(&b, &c) - f).abs() <= 1e-13 * f.max(1.0));
            assert!((dot(&b, &d) - f1).abs() <= 1e-12 * f.max(1.0));
            assert!((dot(&b, &e) - f2).abs() <= 1e-12 * f.max(1.0));
            let hh = 1e-6;
            let (cp, dp, _) = trig_products(&b, w + hh);
            let (cm, dm, _) = trig_products(&b, w - hh);
            for k in 0..b.len() {
                assert!(
                    ((cp[k] - cm[k]) / (2.0 * hh) - d[k]).abs() <= 1e-7,
                    "{w} {k}"
                );
                assert!(
                    ((dp[k] - dm[k]) / (2.0 * hh) - e[k]).abs() <= 1e-6,
                    "{w} {k}"
                );
            }
        }
    }

    /// An order-6 weight over the band-zero basis (so that the Tᵀ·…·T reductions are
    /// exercised), γ = 1.5.
    const QN6: [f64; 7] = [1.0, 0.8, 0.5, 0.3, 0.15, 0.05, 0.01];

    fn band_zero_problem(basis: &Basis) -> KktProblem<'_> {
        KktProblem {
            qn: &QN6,
            basis,
            gamma: 1.5,
        }
    }

    /// A point of that problem away from its optimum: two active frequencies, small λ.
    fn off_optimum_point() -> Iterate {
        Iterate {
            c: vec![1.0, -0.4, 0.2, 0.1, -0.05],
            lambda: vec![0.03, 0.07],
            w: vec![0.9, 2.4],
        }
    }

    /// The Jacobian of the residual against central differences.
    #[test]
    fn residual_jacobian_matches_finite_differences() {
        let basis = Basis::band_zero(6, 0.3).unwrap();
        let pr = band_zero_problem(&basis);
        let Iterate { c, w, lambda } = off_optimum_point();
        let (_, jac) = pr.residual(&c, &w, &lambda, true);
        let jac = jac.unwrap();
        let (m, p) = (c.len() - 1, w.len());
        let hh = 1e-6;
        for col in 0..m + 2 * p {
            let shifted = |s: f64| {
                let (mut c, mut w, mut l) = (c.to_vec(), w.to_vec(), lambda.to_vec());
                match col {
                    k if k < m => c[k + 1] += s,
                    j if j < m + p => l[j - m] += s,
                    j => w[j - m - p] += s,
                }
                pr.residual(&c, &w, &l, false).0
            };
            let fd = (shifted(hh) - shifted(-hh)) / (2.0 * hh);
            for row in 0..m + 2 * p {
                assert!(
                    (fd[row] - jac[(row, col)]).abs() <= 1e-6,
                    "J[{row}, {col}]: {} vs {}",
                    jac[(row, col)],
                    fd[row]
                );
            }
        }
    }

    /// The backtracking search returns the first of α₀, α₀/2, … whose residual norm is at
    /// most (1 − 1e-4·α)·‖F‖ (Armijo), tried against that definition with ‖F‖ just above and
    /// just below each of the first trial steps' thresholds, from α₀ = 1 and from a damped
    /// α₀ = 0.3; with `done`, α₀ at once.
    #[test]
    fn the_line_search_takes_the_first_step_meeting_armijo() {
        let basis = Basis::band_zero(6, 0.3).unwrap();
        let pr = band_zero_problem(&basis);
        let x = off_optimum_point();
        let (f, jac) = pr.residual(&x.c, &x.w, &x.lambda, true);
        let step = jac.unwrap().lu().solve(&(-&f)).unwrap();
        let norm_at = |alpha: f64| {
            let t = x.advance(&step, alpha);
            pr.residual(&t.c, &t.w, &t.lambda, false).0.norm()
        };
        for alpha0 in [1.0, 0.3] {
            let alphas: Vec<f64> = (0..40).map(|k| alpha0 * 0.5f64.powi(k)).collect();
            let norms: Vec<f64> = alphas.iter().map(|&a| norm_at(a)).collect();
            let first_meeting =
                |fnorm: f64| (0..40).find(|&k| norms[k] <= (1.0 - 1e-4 * alphas[k]) * fnorm);
            for k in 0..6 {
                let threshold = norms[k] / (1.0 - 1e-4 * alphas[k]);
                for fnorm in [threshold * (1.0 + 1e-12), threshold * (1.0 - 1e-12)] {
                    let (alpha, t) = pr.line_search(&x, &step, alpha0, fnorm, false);
                    match first_meeting(fnorm) {
                        Some(j) => {
                            assert_eq!(alpha, alphas[j], "α₀ {alpha0}, ‖F‖ {fnorm}");
                            assert_eq!(t.unwrap().c, x.advance(&step, alphas[j]).c);
                        }
                        None => assert!(t.is_none(), "α₀ {alpha0}, ‖F‖ {fnorm}"),
                    }
                }
            }
            let (alpha, t) = pr.line_search(&x, &step, alpha0, 0.0, true);
            assert_eq!(alpha, alpha0);
            assert_eq!(t.unwrap().w, x.advance(&step, alpha0).w);
        }
    }
}
