//! Transfer-function helpers on plain coefficient vectors.
//!
//! Convention: a polynomial in z⁻¹ is stored in ascending powers, `c[0] + c[1] z⁻¹ + …`, which
//! is also the descending-power polynomial in z `c[0] zⁿ + c[1] zⁿ⁻¹ + …` (multiply by zⁿ). So
//! `roots(b)` are the zeros of `B(z⁻¹)`, and `poly_from_roots` inverts it.

use drive_math::poly_mul;
use nalgebra::DMatrix;

/// Complex number used throughout (nalgebra re-exports num_complex).
pub type C64 = nalgebra::Complex<f64>;

/// Coefficients of Π(1 − rᵢ z⁻¹), ascending powers of z⁻¹ (monic: c[0] = 1).
///
/// Roots are assumed to come in conjugate pairs, so only the real parts are kept; conjugate
/// pairs are multiplied as real quadratics to avoid the imaginary round-off of complex products.
pub fn poly_from_roots(roots: &[C64]) -> Vec<f64> {
    let mut c = vec![1.0];
    let mut used = vec![false; roots.len()];
    for i in 0..roots.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let r = roots[i];
        let tol = 1e-12 * r.norm().max(1.0);
        // Look for the conjugate partner of a complex root.
        let partner = if r.im.abs() > tol {
            (i + 1..roots.len())
                .filter(|&j| !used[j])
                .min_by(|&j, &k| {
                    let dj = (roots[j] - r.conj()).norm();
                    let dk = (roots[k] - r.conj()).norm();
                    dj.total_cmp(&dk)
                })
                .filter(|&j| (roots[j] - r.conj()).norm() <= 1e-6 * r.norm().max(1.0))
        } else {
            None
        };
        let factor: Vec<f64> = match partner {
            Some(j) => {
                used[j] = true;
                // (1 − r z⁻¹)(1 − r̄ z⁻¹) = 1 − 2 Re r z⁻¹ + |r|² z⁻²
                vec![1.0, -2.0 * r.re, r.norm_sqr()]
            }
            None => vec![1.0, -r.re],
        };
        c = poly_mul(&c, &factor);
    }
    c
}

/// `c` without its trailing zero coefficients (highest powers of z⁻¹), keeping at least one.
pub fn trim_trailing_zeros(c: &[f64]) -> &[f64] {
    let mut len = c.len();
    while len > 1 && c[len - 1] == 0.0 {
        len -= 1;
    }
    &c[..len]
}

/// C(e^{jω}) = Σ c_k e^{−jkω} as (Re, Im), by Horner in e^{−jω} = cw − j·sw (cw = cos ω,
/// sw = sin ω given, so that grids can share them).
#[inline]
pub fn eval_unit_circle(c: &[f64], cw: f64, sw: f64) -> (f64, f64) {
    let (mut re, mut im) = (0.0f64, 0.0f64);
    for &x in c.iter().rev() {
        // (re + j im)·(cw − j sw) + x
        let nre = re * cw + im * sw + x;
        let nim = im * cw - re * sw;
        re = nre;
        im = nim;
    }
    (re, im)
}

/// Σ c_k x^{n−k} by Horner (c[0] is the leading coefficient), with its derivative.
fn horner(c: &[f64], x: C64) -> (C64, C64) {
    let mut p = C64::new(0.0, 0.0);
    let mut dp = C64::new(0.0, 0.0);
    for &ck in c {
        dp = dp * x + p;
        p = p * x + ck;
    }
    (p, dp)
}

/// Roots in z of Σ c_k z^{n−k} (c[0] leading, as numpy's `roots`).
///
/// Leading zeros are dropped (degree reduction), trailing zeros give roots at z = 0. The rest
/// are the eigenvalues of the companion matrix (bounded Schur iteration; Durand–Kerner as a
/// fallback if it does not converge), each polished by one Newton step that is kept only if it
/// lowers |p|. Non-finite coefficients give NaN roots rather than a hang.
pub fn roots(c: &[f64]) -> Vec<C64> {
    let start = match c.iter().position(|&v| v != 0.0) {
        Some(s) => s,
        None => return Vec::new(),
    };
    let c = &c[start..];
    let p = trim_trailing_zeros(c);
    let n_zero = c.len() - p.len();
    let n = p.len() - 1;
    let mut out = Vec::with_capacity(n + n_zero);
    if p.iter().any(|v| !v.is_finite()) {
        out.extend(std::iter::repeat_n(C64::new(f64::NAN, f64::NAN), n));
    } else if n >= 1 {
        let mut m = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            m[(0, k)] = -p[k + 1] / p[0];
        }
        for k in 1..n {
            m[(k, k - 1)] = 1.0;
        }
        let eig: Vec<C64> = match m.try_schur(f64::EPSILON, 10_000) {
            Some(s) => s.complex_eigenvalues().iter().copied().collect(),
            None => durand_kerner(p),
        };
        for mut r in eig {
            let (v, dv) = horner(p, r);
            if dv.norm() > 0.0 {
                let r2 = r - v / dv;
                if r2.re.is_finite() && r2.im.is_finite() && horner(p, r2).0.norm() < v.norm() {
                    r = r2;
                }
            }
            out.push(r);
        }
    }
    out.extend(std::iter::repeat_n(C64::new(0.0, 0.0), n_zero));
    out
}

/// Simultaneous root iteration, bounded; used only if the Schur iteration fails.
fn durand_kerner(p: &[f64]) -> Vec<C64> {
    let n = p.len() - 1;
    let lead = p[0];
    let monic: Vec<f64> = p.iter().map(|v| v / lead).collect();
    let radius = 1.0 + monic[1..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut z: Vec<C64> = (0..n)
        .map(|k| {
            C64::from_polar(
                radius,
                0.4 + 2.0 * std::f64::consts::PI * k as f64 / n as f64,
            )
        })
        .collect();
    for _ in 0..2000 {
        let mut delta = 0.0f64;
        for i in 0..n {
            let (v, _) = horner(&monic, z[i]);
            let mut den = C64::new(1.0, 0.0);
            for j in 0..n {
                if j != i {
                    den *= z[i] - z[j];
                }
            }
            if den.norm() == 0.0 {
                continue;
            }
            let step = v / den;
            z[i] -= step;
            delta = delta.max(step.norm());
        }
        if delta < 1e-15 {
            break;
        }
    }
    z
}

/// An NTF in zero/pole form with unit gain (k = 1), as DELSIG's `synthesizeNTF` returns it.
#[derive(Clone, Debug, PartialEq)]
pub struct Zpk {
    pub zeros: Vec<C64>,
    pub poles: Vec<C64>,
}

impl Zpk {
    /// (b, a) in ascending powers of z⁻¹, b[0] = a[0] = 1, trailing zero coefficients removed
    /// (so an all-poles-at-0 FIR NTF gives a == [1]).
    ///
    /// Equals `eval` when there are as many zeros as poles (always so for an NTF); otherwise
    /// b/a is `eval(z)·z^(poles − zeros)`.
    pub fn to_ba(&self) -> (Vec<f64>, Vec<f64>) {
        let trim = |c: Vec<f64>| trim_trailing_zeros(&c).to_vec();
        (
            trim(poly_from_roots(&self.zeros)),
            trim(poly_from_roots(&self.poles)),
        )
    }

    /// H(z) = Π(z − zᵢ) / Π(z − pᵢ), DELSIG's `evalTF` for a zpk with k = 1.
    pub fn eval(&self, z: C64) -> C64 {
        let num = self
            .zeros
            .iter()
            .fold(C64::new(1.0, 0.0), |acc, &r| acc * (z - r));
        let den = self
            .poles
            .iter()
            .fold(C64::new(1.0, 0.0), |acc, &r| acc * (z - r));
        num / den
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> C64 {
        C64::new(re, im)
    }

    #[test]
    fn poly_from_roots_matches_hand_expansion() {
        // (1 − z⁻¹)(1 − 0.5 z⁻¹) = 1 − 1.5 z⁻¹ + 0.5 z⁻²
        let p = poly_from_roots(&[c(1.0, 0.0), c(0.5, 0.0)]);
        assert_eq!(p, vec![1.0, -1.5, 0.5]);
        // Conjugate pair 0.6 ± 0.8j: 1 − 1.2 z⁻¹ + z⁻²
        let p = poly_from_roots(&[c(0.6, 0.8), c(0.6, -0.8)]);
        assert!((p[1] + 1.2).abs() < 1e-15 && (p[2] - 1.0).abs() < 1e-15);
        assert_eq!(poly_from_roots(&[]), vec![1.0]);
    }

    /// The product Π(1 − r z⁻¹) expanded in complex arithmetic.
    fn expanded(roots: &[C64]) -> Vec<C64> {
        let mut p = vec![c(1.0, 0.0)];
        for &r in roots {
            let mut next = p.clone();
            next.push(c(0.0, 0.0));
            for (k, &v) in p.iter().enumerate() {
                next[k + 1] -= r * v;
            }
            p = next;
        }
        p
    }

    /// Two pairs closer to each other than to the origin, in every order the search for a
    /// partner meets them: each root is paired with its own conjugate.
    #[test]
    fn poly_from_roots_pairs_each_root_with_its_conjugate() {
        let (a, b) = (c(0.5, 0.3), c(-0.3, 0.6));
        let orders = [
            [a, b, b.conj(), a.conj()],
            [a, b.conj(), b, a.conj()],
            [b, a, a.conj(), b.conj()],
            [a.conj(), b, a, b.conj()],
        ];
        for roots in orders {
            let want = expanded(&roots);
            let got = poly_from_roots(&roots);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w.re).abs() <= 1e-15 && w.im.abs() <= 1e-15,
                    "{roots:?}: {got:?}"
                );
            }
        }
    }

    /// C(e^{jω}) = 1 + 2e^{−jω} + 0.5e^{−2jω}, summed term by term.
    #[test]
    fn eval_unit_circle_is_the_polynomial_in_e_to_minus_j_omega() {
        let cf = [1.0, 2.0, 0.5];
        for w in [0.0, 0.7, 2.0, std::f64::consts::PI] {
            let want = cf.iter().enumerate().fold(c(0.0, 0.0), |acc, (k, &x)| {
                acc + C64::from_polar(x, -(k as f64) * w)
            });
            let (re, im) = eval_unit_circle(&cf, w.cos(), w.sin());
            assert!(
                (re - want.re).abs() <= 1e-15 && (im - want.im).abs() <= 1e-15,
                "{w}"
            );
        }
    }

    /// p(x) = x² − 3x + 2 at x = 2 + j: p = −1 + j, p′ = 2x − 3 = 1 + 2j.
    #[test]
    fn horner_gives_the_value_and_the_derivative() {
        let (p, dp) = horner(&[1.0, -3.0, 2.0], c(2.0, 1.0));
        assert_eq!((p, dp), (c(-1.0, 1.0), c(1.0, 2.0)));
    }

    /// 2z² − 6z + 4 = 2(z − 1)(z − 2): the leading coefficient divides out, by either
    /// method (Durand–Kerner is the fallback when the Schur iteration fails).
    #[test]
    fn roots_of_a_polynomial_that_is_not_monic() {
        let p = [2.0, -6.0, 4.0];
        for mut r in [roots(&p), durand_kerner(&p)] {
            r.sort_by(|a, b| a.re.total_cmp(&b.re));
            assert_eq!(r.len(), 2);
            assert!(
                (r[0] - c(1.0, 0.0)).norm() < 1e-12 && (r[1] - c(2.0, 0.0)).norm() < 1e-12,
                "{r:?}"
            );
        }
        let mut r = durand_kerner(&[1.0, 0.0, 1.0]);
        r.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!(
            (r[0] - c(0.0, -1.0)).norm() < 1e-12 && (r[1] - c(0.0, 1.0)).norm() < 1e-12,
            "{r:?}"
        );
    }

    /// Clustered roots (an NTF's zeros in a narrow band, or 16 evenly spaced ones) come out
    /// of the companion matrix's eigenvalues 5e-6 and 3e-5 off; the Newton step that polishes
    /// each takes them to 5e-7 and 1e-6.
    #[test]
    fn clustered_roots_are_polished_by_a_newton_step() {
        for (want, tol) in [
            (
                (0..6)
                    .map(|k| c(0.9 + 0.01 * k as f64, 0.0))
                    .collect::<Vec<_>>(),
                2e-6,
            ),
            ((1..=16).map(|k| c(k as f64 / 8.0, 0.0)).collect(), 1e-5),
        ] {
            let got = roots(&poly_from_roots(&want));
            assert_eq!(got.len(), want.len());
            for w in &want {
                let d = got
                    .iter()
                    .map(|g| (g - w).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(d < tol, "root {w}: closest is {d:.1e} away");
            }
        }
    }

    #[test]
    fn roots_round_trip() {
        let r = vec![
            c(0.9, 0.3),
            c(0.9, -0.3),
            c(-0.5, 0.0),
            c(0.2, 0.0),
            c(0.99999, 0.002),
            c(0.99999, -0.002),
        ];
        let p = poly_from_roots(&r);
        let mut got = roots(&p);
        assert_eq!(got.len(), r.len());
        for want in &r {
            let (i, d) = got
                .iter()
                .enumerate()
                .map(|(i, g)| (i, (g - want).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert!(d < 1e-9, "root {want} not found (closest {})", got[i]);
            got.remove(i);
        }
    }

    #[test]
    fn roots_degenerate_inputs() {
        assert!(roots(&[]).is_empty());
        assert!(roots(&[0.0, 0.0]).is_empty());
        assert!(roots(&[2.0]).is_empty());
        // 0·z³ + z² − z = z(z − 1): leading zero dropped, trailing zero gives a root at 0.
        let r = roots(&[0.0, 1.0, -1.0, 0.0]);
        assert_eq!(r.len(), 2);
        assert!((r[0] - c(1.0, 0.0)).norm() < 1e-14);
        assert_eq!(r[1], c(0.0, 0.0));
        // Non-finite input: NaN roots, no hang, no panic.
        assert!(roots(&[1.0, f64::NAN, 1.0]).iter().all(|z| z.re.is_nan()));
    }

    #[test]
    fn unit_circle_evaluation_and_zpk() {
        let freqz = |b: &[f64], a: &[f64], w: f64| {
            let ((br, bi), (ar, ai)) = (
                eval_unit_circle(b, w.cos(), w.sin()),
                eval_unit_circle(a, w.cos(), w.sin()),
            );
            C64::new(br, bi) / C64::new(ar, ai)
        };
        // First-order difference 1 − z⁻¹: |H(e^{jπ})| = 2, H(1) = 0.
        assert!((freqz(&[1.0, -1.0], &[1.0], std::f64::consts::PI) - c(2.0, 0.0)).norm() < 1e-15);
        assert!(freqz(&[1.0, -1.0], &[1.0], 0.0).norm() < 1e-15);
        assert_eq!(trim_trailing_zeros(&[1.0, 0.5, 0.0, 0.0]), &[1.0, 0.5]);
        assert_eq!(trim_trailing_zeros(&[0.0, 0.0]), &[0.0]);
        let h = Zpk {
            zeros: vec![c(1.0, 0.0), c(1.0, 0.0)],
            poles: vec![c(0.5, 0.2), c(0.5, -0.2)],
        };
        let (b, a) = h.to_ba();
        assert_eq!(b, vec![1.0, -2.0, 1.0]);
        assert!((a[1] + 1.0).abs() < 1e-15 && (a[2] - 0.29).abs() < 1e-15);
        for &w in &[0.1, 1.0, 2.5] {
            let z = C64::from_polar(1.0, w);
            assert!((h.eval(z) - freqz(&b, &a, w)).norm() < 1e-13);
        }
        // FIR: poles at 0 give a == [1] after trimming.
        let f = Zpk {
            zeros: vec![c(1.0, 0.0)],
            poles: vec![c(0.0, 0.0)],
        };
        assert_eq!(f.to_ba(), (vec![1.0, -1.0], vec![1.0]));
    }
}
