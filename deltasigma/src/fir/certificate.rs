//! Step 3 of the design: the polish (Newton on the KKT system with active-set corrections)
//! and the certificate that accepts its result: all λ_j ≥ 0 (to rounding), each ω_j a local
//! maximum of |B|, the exact peak gain ≤ γ(1 + [`PEAK_TOL`]), and a duality gap ≤
//! [`GAP_TOL`] against the Lagrangian dual bound d(λ) (weak duality: d(λ) is below the
//! optimum for any λ ≥ 0, so f(b) − d(λ) bounds the suboptimality of b).

use super::kkt::{
    dot, lagrangian_lags, objective_of, toeplitz_mul, trig_products, KktPoint, KktProblem,
};
use super::maxima::{is_local_maximum, local_maxima};
use crate::noise::peak_gain;
use nalgebra::{DMatrix, DVector};

/// Accepted relative excess of the exact peak gain over h_inf (rounding of |B| itself).
pub(super) const PEAK_TOL: f64 = 1e-12;

/// Multipliers ≥ −LAMBDA_TOL·f/γ² (f/γ² is the scale of Σλ_j) count as nonnegative.
const LAMBDA_TOL: f64 = 1e-9;

/// Maxima of a Newton point above γ − TOUCH_TOL·(γ − 1) are taken as touching γ when the
/// active set is rebuilt (the active ones are at γ to rounding).
const TOUCH_TOL: f64 = 1e-9;

/// Accepted relative duality gap (f − d(λ))/f of the polished design.
pub(super) const GAP_TOL: f64 = 1e-9;

/// Largest number of Newton steps of one polish, over all its active sets (typically 5–6
/// with one active set; a step costs one LU of size m + 2p, p active maxima, < 1 ms at
/// order 64).
pub(super) const MAX_NEWTON_STEPS: usize = 80;

/// Largest number of active-set changes (drops and additions) in one polish.
const MAX_ACTIVE_SET_CHANGES: usize = 16;

/// Lagrangian dual bound: for λ ≥ 0 and any ω_j,
///   d(λ) = min over b (b₀ = 1) of L(b) = bᵀMb − γ²Σλ_j,  M = Q̃ + Σ λ_j C(ω_j),
/// is ≤ the optimum of the relaxation on {ω_j} and hence of the design (weak duality). L is
/// quadratic, so from any b̂: d = L(b̂) − rᵀM_ββ⁻¹r with r = (Mb̂)_β, β = 1..m (Cholesky).
/// At a KKT point b̂ both L(b̂) − f(b̂) = Σλ_j g(b̂, ω_j) and r (the stationarity residual)
/// are tiny, so f(b̂) − d is obtained without the cancellation of M₀₀ − M₀ᵦM_ββ⁻¹Mᵦ₀
/// (Q̃ has a condition number up to ~1e12 at small slips). λ_j < 0 are replaced by 0.
/// Over b = T·c (`basis`) the minimum is over c (c₀ = 1): r = (TᵀMb̂)_β, M_ββ of TᵀMT.
pub(super) fn dual_bound(pr: &KktProblem, w: &[f64], lambda: &[f64], b: &[f64]) -> Option<f64> {
    let (qn, basis, gamma) = (pr.qn, pr.basis, pr.gamma);
    let m = basis.vars(qn.len() - 1) - 1;
    let lp: Vec<f64> = lambda.iter().map(|l| l.max(0.0)).collect();
    let t = lagrangian_lags(qn, w, &lp, b.len());
    let g_sum: f64 = w
        .iter()
        .zip(&lp)
        .map(|(&wj, &lj)| lj * (dot(b, &trig_products(b, wj).0) - gamma * gamma))
        .sum();
    let l_hat = objective_of(b, qn) + g_sum;
    if m == 0 {
        return Some(l_hat);
    }
    let mb = basis.reduce(&toeplitz_mul(&t, b));
    let r = DVector::from_fn(m, |k, _| mb[k + 1]);
    let full = basis.reduce_sym(DMatrix::from_fn(b.len(), b.len(), |k, l| t[k.abs_diff(l)]));
    let mbb = DMatrix::from_fn(m, m, |k, l| full[(k + 1, l + 1)]);
    let x = mbb.cholesky()?.solve(&r);
    let d = l_hat - r.dot(&x);
    d.is_finite().then_some(d)
}

/// A certified polish: the KKT point (multipliers clamped at 0), its exact peak gain, its
/// dual bound, Newton steps.
pub(super) struct Certified {
    pub point: KktPoint,
    pub peak: f64,
    pub dual_bound: f64,
    pub newton_iterations: usize,
}

/// What the certificate makes of a Newton point.
enum Verdict {
    /// Optimal: the exact peak gain and the dual bound.
    Certified { peak: f64, dual_bound: f64 },
    /// Wrong active set: rerun Newton from the point with these frequencies.
    Retry(Vec<f64>),
    /// Not certifiable: the peak gain exceeds γ beyond rounding, or the gap is too large.
    Rejected,
}

/// The certificate of a Newton point. A multiplier negative beyond rounding means that its
/// maximum is not active (at a weakly active maximum λ_j ≈ 0 to rounding either way; the
/// dual bound uses max(λ_j, 0)): it is dropped. A violated maximum, or an ω_j that is not a
/// local maximum (Newton also converges to stationary points where |B| touches γ from below
/// between violated maxima), rebuilds the active set from the maxima touching or above γ.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN peak gain is rejected
fn judge(pr: &KktProblem, pt: &KktPoint) -> Verdict {
    let gamma = pr.gamma;
    let (jmin, lmin) =
        pt.lambda.iter().enumerate().fold(
            (0, f64::INFINITY),
            |acc, (j, &l)| if l < acc.1 { (j, l) } else { acc },
        );
    let f = objective_of(&pt.b, pr.qn);
    if lmin < -LAMBDA_TOL * f / (gamma * gamma) {
        let mut act = pt.w.clone();
        act.remove(jmin);
        return Verdict::Retry(act);
    }
    let violated = local_maxima(&pt.b, gamma * (1.0 + PEAK_TOL));
    let not_max = pt.w.iter().any(|&wj| !is_local_maximum(&pt.b, wj));
    if !violated.is_empty() || not_max {
        // New active set: the maxima touching or above γ, at their exact positions.
        let touch = (TOUCH_TOL * (gamma - 1.0)).max(1e-14 * gamma);
        return Verdict::Retry(
            local_maxima(&pt.b, gamma - touch)
                .into_iter()
                .map(|x| x.1)
                .collect(),
        );
    }
    let (peak, _) = peak_gain(&pt.b, &[1.0]);
    if !(peak <= gamma * (1.0 + PEAK_TOL)) {
        return Verdict::Rejected;
    }
    match dual_bound(pr, &pt.w, &pt.lambda, &pt.b) {
        Some(lb) if f - lb <= GAP_TOL * f => Verdict::Certified {
            peak,
            dual_bound: lb,
        },
        _ => Verdict::Rejected,
    }
}

/// The polish: Newton from (c, act), then active-set corrections (drop the most negative
/// multiplier; add the maxima the Newton point violates) until certified, or None.
pub(super) fn polish_kkt(pr: &KktProblem, c: &[f64], mut act: Vec<f64>) -> Option<Certified> {
    let mut c = c.to_vec();
    let mut newton_iterations = 0;
    for _ in 0..=MAX_ACTIVE_SET_CHANGES {
        let pt = pr.newton(&c, &act, MAX_NEWTON_STEPS.saturating_sub(newton_iterations))?;
        newton_iterations += pt.iterations;
        if newton_iterations >= MAX_NEWTON_STEPS {
            return None;
        }
        match judge(pr, &pt) {
            Verdict::Retry(next) => {
                act = next;
                c = pt.c;
            }
            Verdict::Rejected => return None,
            Verdict::Certified { peak, dual_bound } => {
                let mut point = pt;
                point.lambda.iter_mut().for_each(|l| *l = l.max(0.0));
                return Some(Certified {
                    point,
                    peak,
                    dual_bound,
                    newton_iterations,
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::super::basis::Basis;
    use super::*;
    use std::f64::consts::PI;

    /// Order 1, Q̃ lags (1, ρ), one multiplier λ at ω: the Lagrangian's lags are
    /// t = (1 + λ, ρ + λ cos ω) and its minimum over b₁ (b₀ = 1) is t₀ − t₁²/t₀ − γ²λ,
    /// whatever point b̂ it is computed from.
    #[test]
    fn the_dual_bound_of_order_one_is_its_closed_form() {
        let (rho, gamma) = (0.5, 1.5);
        let qn = [1.0, rho];
        let pr = KktProblem {
            qn: &qn,
            basis: &Basis::Identity,
            gamma,
        };
        for &(w, lambda) in &[(0.0, 0.3), (1.0, 0.7), (3.0, 0.0)] {
            let (t0, t1) = (1.0 + lambda, rho + lambda * f64::cos(w));
            let exact = t0 - t1 * t1 / t0 - gamma * gamma * lambda;
            for b in [[1.0, -0.2], [1.0, 0.9]] {
                let d = dual_bound(&pr, &[w], &[lambda], &b).unwrap();
                assert!(
                    (d - exact).abs() <= 1e-14,
                    "ω={w} λ={lambda} b={b:?}: {d} vs {exact}"
                );
            }
        }
        // No multiplier: the unconstrained minimum 1 − ρ²; a negative one counts as 0.
        let d = dual_bound(&pr, &[], &[], &[1.0, 0.0]).unwrap();
        assert!((d - (1.0 - rho * rho)).abs() <= 1e-15, "{d}");
        let d = dual_bound(&pr, &[0.4], &[-0.2], &[1.0, 0.3]).unwrap();
        assert!((d - (1.0 - rho * rho)).abs() <= 1e-15, "{d}");
    }

    /// Order 0 (b = [1]): nothing to minimize, d = L(b) = 1 + Σλ_j(1 − γ²).
    #[test]
    fn the_dual_bound_of_order_zero_is_the_lagrangian_at_b() {
        let qn = [1.0];
        let pr = KktProblem {
            qn: &qn,
            basis: &Basis::Identity,
            gamma: 2.0,
        };
        let d = dual_bound(&pr, &[0.5, 2.0], &[0.25, 0.5], &[1.0]).unwrap();
        assert!((d - (1.0 + 0.75 * (1.0 - 4.0))).abs() <= 1e-15, "{d}");
    }

    /// A Lagrangian that is not positive definite in b₁…b_m has no minimum: no bound.
    #[test]
    fn no_dual_bound_without_a_minimum() {
        let qn = [1.0, 1.0];
        let pr = KktProblem {
            qn: &qn,
            basis: &Basis::Identity,
            gamma: 1.5,
        };
        assert!(dual_bound(&pr, &[], &[], &[1.0, 0.0]).is_some());
        let qn = [-1.0, 0.0];
        let pr = KktProblem { qn: &qn, ..pr };
        assert!(dual_bound(&pr, &[], &[], &[1.0, 0.0]).is_none());
    }

    /// Order 1 with Q̃ lags (1, −0.8) and γ = 1.5: the unconstrained minimum b₁ = 0.8 peaks
    /// at 1.8 (ω = 0), so the optimum is b = [1, 0.5] on the bound at ω = 0, with λ = 0.2
    /// (stationarity 2(ρ + b₁) + 2λ(1 + b₁) = 0) and f = 1 + 0.25 − 0.8 = 0.45 = d(λ).
    const QN: [f64; 2] = [1.0, -0.8];
    const F_OPT: f64 = 0.45;

    fn point(b1: f64, w: &[f64], lambda: &[f64]) -> KktPoint {
        KktPoint {
            c: vec![1.0, b1],
            b: vec![1.0, b1],
            w: w.to_vec(),
            lambda: lambda.to_vec(),
            iterations: 1,
        }
    }

    fn verdict(b1: f64, w: &[f64], lambda: &[f64]) -> Verdict {
        let pr = KktProblem {
            qn: &QN,
            basis: &Basis::Identity,
            gamma: 1.5,
        };
        judge(&pr, &point(b1, w, lambda))
    }

    #[test]
    fn the_optimum_is_certified_with_its_peak_and_dual_bound() {
        match verdict(0.5, &[0.0], &[0.2]) {
            Verdict::Certified { peak, dual_bound } => {
                assert!((peak - 1.5).abs() <= 1e-15, "{peak}");
                assert!((dual_bound - F_OPT).abs() <= 1e-15, "{dual_bound}");
            }
            _ => panic!("the optimum was not certified"),
        }
        // A multiplier off the optimum's: a dual bound 0.40 of 0.45, a gap far above 1e-9.
        assert!(matches!(verdict(0.5, &[0.0], &[0.05]), Verdict::Rejected));
    }

    /// The most negative multiplier beyond −LAMBDA_TOL·f/γ² is dropped from the active set;
    /// one within it counts as 0 (then the bound without it, 1 − 0.64, is far below f).
    #[test]
    fn a_negative_multiplier_beyond_rounding_leaves_the_active_set() {
        let scale = LAMBDA_TOL * F_OPT / (1.5 * 1.5);
        match verdict(0.5, &[0.0, 0.0], &[0.2, -3.0 * scale]) {
            Verdict::Retry(act) => assert_eq!(act, vec![0.0]),
            _ => panic!("λ = −3·tolerance was kept"),
        }
        match verdict(0.5, &[0.0, PI], &[-3.0 * scale, 0.2]) {
            Verdict::Retry(act) => assert_eq!(act, vec![PI]),
            _ => panic!("λ = −3·tolerance was kept"),
        }
        assert!(matches!(
            verdict(0.5, &[0.0], &[-0.3 * scale]),
            Verdict::Rejected
        ));
    }

    /// A violated maximum, or an active frequency that is no maximum (π is |B|'s minimum),
    /// rebuilds the active set from the maxima touching γ.
    #[test]
    fn a_violated_bound_or_a_minimum_rebuilds_the_active_set_from_the_maxima() {
        match verdict(0.6, &[0.0], &[0.2]) {
            Verdict::Retry(act) => assert_eq!(act, vec![0.0]),
            _ => panic!("|B(1)| = 1.6 > 1.5 was not retried"),
        }
        match verdict(0.5, &[PI], &[0.2]) {
            Verdict::Retry(act) => assert_eq!(act, vec![0.0]),
            _ => panic!("a minimum was kept as active"),
        }
        // 1.5e-10 below γ (within TOUCH_TOL·(γ − 1) = 5e-10): touching; 1e-9 below: not.
        match verdict(0.5 - 1.5e-10, &[PI], &[0.2]) {
            Verdict::Retry(act) => assert_eq!(act, vec![0.0]),
            _ => panic!("a minimum was kept as active"),
        }
        match verdict(0.5 - 1e-9, &[PI], &[0.2]) {
            Verdict::Retry(act) => assert!(act.is_empty(), "{act:?}"),
            _ => panic!("a minimum was kept as active"),
        }
    }

    /// The multiplier tolerance is LAMBDA_TOL·f/γ² itself: a multiplier at −1.5 and at −1 of
    /// it (exactly, f computed as the certificate does) is dropped, one at −0.9 of it is not
    /// (the single-bound point is then rejected on its gap); of two equally negative ones the
    /// first (in the order Newton was given them) is dropped.
    #[test]
    fn the_multiplier_tolerance_is_lambda_tol_times_f_over_gamma_squared() {
        let scale = LAMBDA_TOL * objective_of(&[1.0, 0.5], &QN) / (1.5 * 1.5);
        for (factor, dropped) in [(1.5, true), (1.0 + 1e-15, true), (1.0, false), (0.9, false)] {
            match verdict(0.5, &[0.0], &[-factor * scale]) {
                Verdict::Retry(act) if dropped => assert!(act.is_empty(), "{act:?}"),
                Verdict::Rejected if !dropped => {}
                _ => panic!("λ = −{factor}·tolerance: dropped should be {dropped}"),
            }
        }
        match verdict(0.5, &[0.0, PI], &[-3.0 * scale, -3.0 * scale]) {
            Verdict::Retry(act) => assert_eq!(act, vec![PI]),
            _ => panic!("neither of two negative multipliers was dropped"),
        }
    }

    /// The duality gap is accepted up to GAP_TOL·f: d(0.2 + δ) = f − 1.875δ² + O(δ³) near the
    /// optimal multiplier, so a multiplier off by δ = √(g/1.875) leaves a gap g; a gap of
    /// 1e-10 (below 1e-9·0.45) is certified, one of 1e-9 is not.
    #[test]
    fn the_duality_gap_is_accepted_up_to_gap_tol_times_f() {
        for (gap, certified) in [(1e-10, true), (1e-9, false)] {
            let lambda = 0.2 + (gap / 1.875f64).sqrt();
            let v = verdict(0.5, &[0.0], &[lambda]);
            assert_eq!(
                matches!(v, Verdict::Certified { .. }),
                certified,
                "gap {gap}"
            );
        }
    }
}
