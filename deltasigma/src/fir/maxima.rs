//! |B(e^{jω})|² of an FIR b and its ω-derivatives, on a grid and at its local maxima: the
//! exchange adds the violating maxima to the frequency set, the polish takes the near-active
//! ones as its active set, and the certificate checks that each active ω_j is one.

use std::f64::consts::PI;

/// f(ω) = |B(e^{jω})|², f′ and f″, by direct summation (cos kω, sin kω each from sin_cos).
pub(super) fn mag2_derivs(b: &[f64], w: f64) -> (f64, f64, f64) {
    // B = Σ b_k e^{−jkω}: B′ = Σ −jk b_k e^{−jkω}, B″ = Σ −k² b_k e^{−jkω}.
    let (mut br, mut bi, mut dr, mut di, mut er, mut ei) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (k, &c) in b.iter().enumerate() {
        let kf = k as f64;
        let (s, co) = (kf * w).sin_cos();
        let (re, im) = (c * co, -c * s);
        br += re;
        bi += im;
        dr += kf * im;
        di -= kf * re;
        er -= kf * kf * re;
        ei -= kf * kf * im;
    }
    let f = br * br + bi * bi;
    let f1 = 2.0 * (dr * br + di * bi);
    let f2 = 2.0 * (dr * dr + di * di + er * br + ei * bi);
    (f, f1, f2)
}

/// |B(e^{jω})|² on the uniform grid ω_i = iπ/n, i = 0..=n (Horner in e^{−jω}).
fn mag2_grid(b: &[f64], n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| {
            let (sw, cw) = (PI * i as f64 / n as f64).sin_cos();
            let (re, im) = crate::tf::eval_unit_circle(b, cw, sw);
            re * re + im * im
        })
        .collect()
}

/// Steps of one maximum's refinement at most (bisection alone halves a bracket of two grid
/// steps to rounding in about 45).
const MAX_REFINE_STEPS: usize = 60;

/// The local maxima (|B|, ω) of |B(e^{jω})| on [0, π] with |B| > floor: every local maximum
/// of a uniform grid as dense as [`peak_gain`](crate::noise::peak_gain)'s (64 points per degree, ≥ 4096) is refined
/// by a safeguarded Newton iteration on f′ = 0 inside its grid bracket (ω to rounding);
/// 0 and π are stationary points of f and candidates of their brackets.
pub(super) fn local_maxima(b: &[f64], floor: f64) -> Vec<(f64, f64)> {
    let n = 4096usize.max(64 * (b.len() + 1));
    let v = mag2_grid(b, n);
    let floor2 = floor * floor;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for i in 0..=n {
        let l = if i == 0 { f64::NEG_INFINITY } else { v[i - 1] };
        let r = if i == n { f64::NEG_INFINITY } else { v[i + 1] };
        // ≥ on the left, > on the right: a plateau yields one maximum.
        if !(v[i] >= l && v[i] > r) || v[i] <= floor2 * (1.0 - 1e-3) {
            continue;
        }
        let (best_f, best_w, _) = refine_maximum(b, i, n);
        let dup = out.last().is_some_and(|x| (x.1 - best_w).abs() <= 1e-12);
        if best_f > floor2 && best_f.is_finite() && !dup {
            out.push((best_f.sqrt(), best_w));
        }
    }
    out
}

/// The maximum (f, ω) of f = |B|² in the bracket of grid point i of the grid iπ/n, and the
/// steps taken: safeguarded Newton on f′ = 0 (bisection when a step leaves the bracket), the
/// best point seen, and an endpoint 0 or π within one grid step if it is at least as high.
fn refine_maximum(b: &[f64], i: usize, n: usize) -> (f64, f64, usize) {
    let h = PI / n as f64;
    let (mut lo, mut hi) = (i.saturating_sub(1) as f64 * h, (i + 1).min(n) as f64 * h);
    let mut w = i as f64 * h;
    let (mut best_f, mut best_w) = (f64::NEG_INFINITY, w);
    let mut steps = MAX_REFINE_STEPS;
    for k in 0..MAX_REFINE_STEPS {
        let (f, f1, f2) = mag2_derivs(b, w);
        if f > best_f {
            best_f = f;
            best_w = w;
        }
        // Keep the bracket around the root of f′ (f′ > 0 left of a maximum).
        if f1 > 0.0 {
            lo = lo.max(w);
        } else if f1 < 0.0 {
            hi = hi.min(w);
        }
        // The bracket is closed: a Newton step to rounding lands on w, which may be its end.
        let mut next = if f2 < 0.0 { w - f1 / f2 } else { f64::NAN };
        if !(next >= lo && next <= hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - w).abs() <= 4.0 * f64::EPSILON * (1.0 + w) {
            steps = k;
            break;
        }
        w = next;
    }
    for e in [0.0, PI] {
        if (e - best_w).abs() <= h {
            let fe = mag2_derivs(b, e).0;
            if fe >= best_f {
                best_f = fe;
                best_w = e;
            }
        }
    }
    (best_f, best_w, steps)
}

/// Whether ω is a local maximum of f = |B|² by its curvature: f″ < 0, or f″ ≤ 0 at an
/// endpoint 0 or π (where f′ ≡ 0); false if f is not finite there.
pub(super) fn is_local_maximum(b: &[f64], w: f64) -> bool {
    let (f, _, f2) = mag2_derivs(b, w);
    (f2 < 0.0 || (f2 <= 0.0 && (w == 0.0 || w == PI))) && f.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |B(e^{jω})| of an FIR b, summed directly.
    fn fir_abs(b: &[f64], w: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (k, &c) in b.iter().enumerate() {
            re += c * (k as f64 * w).cos();
            im -= c * (k as f64 * w).sin();
        }
        f64::hypot(re, im)
    }

    /// f, f′, f″ against direct summation and central differences, and the maxima found
    /// against a dense grid: each refined maximum is above every grid point of its bracket.
    #[test]
    fn magnitude_derivatives_and_maxima() {
        let b = [1.0, -1.7, 1.1, -0.3, 0.05, 0.2];
        for &w in &[0.0, 0.3, 1.7, PI] {
            let (f, f1, f2) = mag2_derivs(&b, w);
            assert!((fir_abs(&b, w).powi(2) - f).abs() <= 1e-13 * f.max(1.0));
            let hh = 1e-5;
            let (fp, f1p, _) = mag2_derivs(&b, w + hh);
            let (fm, f1m, _) = mag2_derivs(&b, w - hh);
            assert!(
                ((fp - fm) / (2.0 * hh) - f1).abs() <= 1e-7 * f.max(1.0),
                "{w}"
            );
            assert!(
                ((f1p - f1m) / (2.0 * hh) - f2).abs() <= 1e-6 * f.max(1.0),
                "{w}"
            );
        }
        let maxima = local_maxima(&b, 0.0);
        assert!(!maxima.is_empty());
        let n = 1 << 16;
        let grid_max = (0..=n)
            .map(|i| fir_abs(&b, PI * i as f64 / n as f64))
            .fold(0.0, f64::max);
        let top = maxima.iter().map(|x| x.0).fold(0.0, f64::max);
        assert!(
            top >= grid_max * (1.0 - 1e-14) && top <= grid_max * (1.0 + 1e-9),
            "{top} vs grid {grid_max}"
        );
        for &(v, w) in &maxima {
            assert!((fir_abs(&b, w) - v).abs() <= 1e-14 * v.max(1.0));
            assert!(is_local_maximum(&b, w), "ω = {w}");
        }
    }

    /// B = 1 − a z⁻³: |B|² = 1 + a² − 2a cos 3ω peaks at 1 + a at ω = π/3 (no grid point of
    /// the search) and at the endpoint π, and dips to 1 − a at 0 and 2π/3.
    const A: f64 = 0.6;
    const B3: [f64; 4] = [1.0, 0.0, 0.0, -A];

    #[test]
    fn the_maxima_of_one_minus_a_z3_are_at_a_third_of_pi_and_at_pi() {
        let maxima = local_maxima(&B3, 0.0);
        assert_eq!(maxima.len(), 2, "{maxima:?}");
        let (v1, w1) = maxima[0];
        // |B|² is flat to rounding within ~1e-8 of its peak, where the best point seen is kept
        assert!((w1 - PI / 3.0).abs() <= 1e-7, "{maxima:?}");
        assert_eq!(maxima[1].1, PI, "{maxima:?}");
        for v in [v1, maxima[1].0] {
            assert!((v - (1.0 + A)).abs() <= 1e-15, "{maxima:?}");
        }
    }

    /// Only maxima above the floor are returned, and the grid's pre-selection (1e-3 below
    /// it) keeps those just above.
    #[test]
    fn a_floor_keeps_the_maxima_above_it() {
        assert_eq!(local_maxima(&B3, (1.0 + A) * (1.0 - 1e-4)).len(), 2);
        assert!(local_maxima(&B3, (1.0 + A) * (1.0 + 1e-9)).is_empty());
        // A lower maximum: 1 − a z⁻³ + c z⁻¹ (c small) splits the two heights apart.
        let b = [1.0, 0.05, 0.0, -A];
        let all = local_maxima(&b, 0.0);
        let low = all.iter().map(|x| x.0).fold(f64::INFINITY, f64::min);
        let high = all.iter().map(|x| x.0).fold(0.0, f64::max);
        assert!(high > low * 1.01, "{all:?}");
        let above = local_maxima(&b, 0.5 * (low + high));
        assert_eq!(above.len(), all.len() - 1, "{above:?} of {all:?}");
        assert!(above.iter().all(|x| x.0 > low), "{above:?}");
    }

    /// An endpoint maximum does not absorb the others: 1 + c z⁻¹ + a z⁻³ peaks at ω = 0 at
    /// 1 + c + a and lower near 2π/3; both are returned, each at its own ω.
    #[test]
    fn an_endpoint_maximum_leaves_a_lower_interior_one_in_place() {
        let b = [1.0, 0.05, 0.0, A];
        let maxima = local_maxima(&b, 0.0);
        assert_eq!(maxima.len(), 2, "{maxima:?}");
        assert_eq!(maxima[0].1, 0.0, "{maxima:?}");
        assert!((maxima[0].0 - 1.65).abs() <= 1e-15, "{maxima:?}");
        let (v, w) = maxima[1];
        assert!((w - 2.0 * PI / 3.0).abs() < 0.05 && v < 1.6, "{maxima:?}");
        assert!(is_local_maximum(&b, w) && (fir_abs(&b, w) - v).abs() <= 1e-14);
    }

    /// The grid points local_maxima refines: ≥ the left neighbour, > the right one.
    fn grid_maxima(v: &[f64]) -> Vec<usize> {
        let n = v.len() - 1;
        (0..=n)
            .filter(|&i| (i == 0 || v[i] >= v[i - 1]) && (i == n || v[i] > v[i + 1]))
            .collect()
    }

    /// Newton converges quadratically from a grid point, half a grid step (4e-4) from the
    /// maximum at most: every maximum of these B is refined in at most 3 steps (bisection
    /// alone would take about 45), an endpoint maximum, where f′ = 0 exactly, in none.
    #[test]
    fn a_maximum_is_refined_in_a_few_newton_steps() {
        for b in [
            B3.to_vec(),
            vec![1.0, -1.7, 1.1, -0.3, 0.05, 0.2],
            vec![1.0, 0.05, 0.0, A],
            vec![1.0, 0.05, 0.0, -A],
        ] {
            let n = 4096;
            let v = mag2_grid(&b, n);
            let mut seen = 0;
            for i in grid_maxima(&v) {
                let (f, w, steps) = refine_maximum(&b, i, n);
                let at_end = w == 0.0 || w == PI;
                assert!(
                    steps <= if at_end { 0 } else { 3 },
                    "{b:?} at {w}: {steps} steps"
                );
                assert!(f >= v[i] && is_local_maximum(&b, w), "{b:?} at {w}");
                seen += 1;
            }
            assert!(seen >= 2, "{b:?}");
        }
    }

    /// The safeguard: on a grid far coarser than the maxima (1 + c z⁻³ − 0.6z⁻¹⁵ has a peak
    /// every ~2π/15; grid steps π/8 and π/7) a grid maximum can sit on a convex slope (f″ > 0:
    /// there Newton heads for a minimum; rising for c = −0.4, falling for c = 0.3), and
    /// bisection keeps the search in its bracket: each grid maximum still yields a local
    /// maximum of |B| inside its bracket, at least as high as the grid value.
    #[test]
    fn on_a_coarse_grid_the_safeguard_keeps_the_search_in_its_bracket() {
        for (c, n) in [(0.3, 8), (-0.4, 7)] {
            let mut b = vec![0.0; 16];
            (b[0], b[3], b[15]) = (1.0, c, -A);
            let h = PI / n as f64;
            let v = mag2_grid(&b, n);
            let (mut seen, mut convex_starts) = (0, 0);
            for i in grid_maxima(&v) {
                let (f, w, _) = refine_maximum(&b, i, n);
                let (lo, hi) = (i.saturating_sub(1) as f64 * h, (i + 1).min(n) as f64 * h);
                assert!(
                    (lo..=hi).contains(&w),
                    "c {c}, grid point {i}: ω {w} outside [{lo}, {hi}]"
                );
                assert!(
                    f >= v[i] && is_local_maximum(&b, w),
                    "c {c}, grid point {i}: ω {w}"
                );
                assert!((f - mag2_derivs(&b, w).0).abs() <= 1e-15 * f);
                seen += 1;
                convex_starts += usize::from(mag2_derivs(&b, i as f64 * h).2 > 0.0);
            }
            assert!(
                seen >= 2 && convex_starts >= 1,
                "c {c}: {seen} maxima, {convex_starts} convex"
            );
        }
    }

    /// Curvature decides: maxima at π/3 and π, minima at 0 and 2π/3; a constant |B| is a
    /// maximum at the endpoints only (f″ = 0 there, f′ ≡ 0), and not finite is none.
    #[test]
    fn a_local_maximum_is_told_by_its_curvature() {
        assert!(is_local_maximum(&B3, PI / 3.0));
        assert!(is_local_maximum(&B3, PI));
        assert!(!is_local_maximum(&B3, 0.0));
        assert!(!is_local_maximum(&B3, 2.0 * PI / 3.0));
        assert!(is_local_maximum(&[1.0], 0.0));
        assert!(is_local_maximum(&[1.0], PI));
        assert!(!is_local_maximum(&[1.0], 1.0));
        assert!(!is_local_maximum(&[f64::NAN], 0.0));
        assert!(!is_local_maximum(&[1e300, 1e300], 0.0));
    }
}
