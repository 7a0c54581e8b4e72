//! Exact noise-shaping quantities of a ΔΣ modulator feeding a linear load.
//!
//! Conventions: an NTF is given by `b`, `a`, coefficients in ascending powers of z⁻¹ with
//! b[0] = a[0] = 1; the load Ŷ(z) is a [`Rational`] in ascending powers of z⁻¹ (den[0] ≠ 0),
//! as returned by [`drive_math::bilinear`].
//!
//! Everything here is exact up to rounding: integrals of rational spectra over the unit circle
//! are obtained from a state-space realization and a discrete Lyapunov (Stein) equation,
//! never by quadrature or by truncating an impulse response.
//!
//! Derivation. Let H(z) = D + C (zI − A)⁻¹ B (A stable), so h₀ = D and h_k = C A^{k−1} B
//! (k ≥ 1). Since |H(e^{jω})|² is even in ω, ∫₀^π = ½∫_{−π}^{π}, hence (Parseval)
//!   (1/π)∫₀^π |H|² cos(kω) dω = (1/2π)∫_{−π}^{π} |H|² e^{jkω} dω = r_k = Σ_n h_n h_{n+k},
//! the autocorrelation of the impulse response (no factor 2: the one-sided integral over
//! [0, π] is normalized by π, not 2π). With P = Σ_{n≥0} A^n B Bᵀ (Aᵀ)^n, the solution of
//! the Stein equation P = A P Aᵀ + B Bᵀ,
//!   r₀ = D² + C P Cᵀ,   r_k = D·h_k + C A^k P Cᵀ  (k ≥ 1),
//! since Σ_{n≥1} h_{n+k} h_n = Σ_{n≥1} C A^k A^{n−1} B Bᵀ (A^{n−1})ᵀ Cᵀ = C A^k P Cᵀ.
//! So q_k = r_k and g = r₀ of the cascade = Σ h_k².
//!
//! Numerics. Realizations are controllable canonical forms taken to backward-difference
//! (delta-operator) state coordinates ([`to_differences`]); the cascade NTF·Ŷ is the series
//! connection of the two realizations, not one canonical form of the product (whose
//! Lyapunov solution loses ~4 digits to the cancellation between the NTF's zeros and Ŷ's
//! poles near z = 1). The Stein equation is solved directly (Kronecker form, LU) up to 20
//! states, by the squared Smith iteration with refinement beyond. Agreement with a
//! converged periodic trapezoidal rule: ≤ 2e-13 relative (tests).

use drive_math::Rational;
use nalgebra::{DMatrix, DVector};

/// Largest state dimension for which the Stein equation is solved directly (Kronecker form on
/// the n(n+1)/2 unknowns of the symmetric solution, LU). Larger systems (an IIR NTF of
/// order 19 or more with Ŷ) use the doubling (squared Smith) iteration, run until the
/// remaining tail is below rounding, plus refinement.
const KRONECKER_MAX_DIM: usize = 20;

/// A single-input single-output discrete-time state-space realization.
#[derive(Clone, Debug)]
pub(crate) struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: DVector<f64>,
    pub d: f64,
}

/// Controllable canonical realization of num(z⁻¹)/den(z⁻¹) (ascending powers of z⁻¹):
/// x₀[k+1] = u[k] − Σ dᵢ x_{i−1}[k], x_i[k+1] = x_{i−1}[k], y = D u + Σ cᵢ x_{i−1},
/// D = n₀, cᵢ = nᵢ − n₀ dᵢ (after normalizing den[0] = 1). The pair (A, B) is always
/// controllable, so the Lyapunov solution is positive definite iff A is stable.
pub(crate) fn realize(num: &[f64], den: &[f64]) -> Option<StateSpace> {
    if num.is_empty() || den.is_empty() {
        return None;
    }
    if num.iter().chain(den.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    let d0 = den[0];
    if d0 == 0.0 {
        return None;
    }
    // Trailing zeros of the denominator only add poles at z = 0 (harmless), but trim the
    // common trailing zeros to keep the state small.
    let len_n = crate::tf::trim_trailing_zeros(num).len();
    let len_d = crate::tf::trim_trailing_zeros(den).len();
    let n = len_n.max(len_d) - 1;
    let nn: Vec<f64> = (0..=n)
        .map(|i| if i < len_n { num[i] / d0 } else { 0.0 })
        .collect();
    let dd: Vec<f64> = (0..=n)
        .map(|i| if i < len_d { den[i] / d0 } else { 0.0 })
        .collect();
    let d = nn[0];
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    let mut c = DVector::<f64>::zeros(n);
    for i in 0..n {
        a[(0, i)] = -dd[i + 1];
        if i + 1 < n {
            a[(i + 1, i)] = 1.0;
        }
        c[i] = nn[i + 1] - d * dd[i + 1];
    }
    if n > 0 {
        b[0] = 1.0;
    }
    Some(StateSpace { a, b, c, d })
}

/// Change of state coordinates x' = T x to backward differences of the controllable-form
/// delay line (ξ_i = ∇^i w[k−1], T_ij = (−1)^j C(i, j); T is an involution, T² = I). For
/// poles near z = 1 (Ŷ: 1 − 2.2e-4 and 0.987 at σ = 0.6) the companion form's Lyapunov
/// solution is ≈ ρ₀·[[1, 1], [1, 1]] and the information sits in ρ₀ − ρ₁, lost to
/// cancellation; in difference coordinates it is solved for directly (delta-operator
/// realization). Only applied to small states (binomial entries stay ≤ C(8, 4) = 70).
pub(crate) fn to_differences(ss: &StateSpace) -> StateSpace {
    let n = ss.a.nrows();
    if !(2..=8).contains(&n) {
        return ss.clone();
    }
    let mut t = DMatrix::<f64>::zeros(n, n);
    for i in 0..n {
        let mut c = 1.0;
        for j in 0..=i {
            t[(i, j)] = if j % 2 == 0 { c } else { -c };
            c = c * (i - j) as f64 / (j + 1) as f64;
        }
    }
    // A' = T A T⁻¹ = T A T, B' = T B, C' = C T⁻¹ = C T (as a column: Tᵀ c).
    StateSpace {
        a: &t * &ss.a * &t,
        b: &t * &ss.b,
        c: t.transpose() * &ss.c,
        d: ss.d,
    }
}

/// Solves the discrete Lyapunov (Stein) equation P = A P Aᵀ + W for symmetric W.
/// Returns None if A is not (numerically) stable or the solve fails.
pub(crate) fn dlyap(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    if n == 0 {
        return Some(DMatrix::zeros(0, 0));
    }
    let p = if n <= KRONECKER_MAX_DIM {
        dlyap_kronecker(a, w)?
    } else {
        dlyap_doubling(a, w)?
    };
    if p.iter().all(|v| v.is_finite()) {
        Some(p)
    } else {
        None
    }
}

/// Direct solve on the n(n+1)/2 unknowns P_ij (i ≤ j):
/// P_ij − Σ_{k,l} A_ik A_jl P_kl = W_ij.
pub(crate) fn dlyap_kronecker(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let ns = n * (n + 1) / 2;
    let idx = |i: usize, j: usize| -> usize {
        let (lo, hi) = if i <= j { (i, j) } else { (j, i) };
        hi * (hi + 1) / 2 + lo
    };
    let mut m = DMatrix::<f64>::zeros(ns, ns);
    let mut rhs = DVector::<f64>::zeros(ns);
    for j in 0..n {
        for i in 0..=j {
            let r = idx(i, j);
            rhs[r] = 0.5 * (w[(i, j)] + w[(j, i)]);
            m[(r, r)] += 1.0;
            for k in 0..n {
                let aik = a[(i, k)];
                if aik == 0.0 {
                    continue;
                }
                for l in 0..n {
                    let ajl = a[(j, l)];
                    if ajl != 0.0 {
                        m[(r, idx(k, l))] -= aik * ajl;
                    }
                }
            }
        }
    }
    let sol = m.lu().solve(&rhs)?;
    let mut p = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            p[(i, j)] = sol[idx(i, j)];
            p[(j, i)] = sol[idx(i, j)];
        }
    }
    Some(p)
}

/// Squared Smith iteration: P_{k+1} = P_k + A_k P_k A_kᵀ, A_{k+1} = A_k², P₀ = W, so that
/// P_k = Σ_{i<2^k} Aⁱ W (Aᵀ)ⁱ; stops when the added term is below rounding relative to P
/// (after at most 64 doublings, i.e. 2⁶⁴ terms; a nilpotent A terminates exactly). Two
/// steps of iterative refinement (the same iteration on the residual) follow, since the
/// repeated squaring accumulates rounding.
pub(crate) fn dlyap_doubling(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let w = (w + w.transpose()) * 0.5;
    let mut p = smith(a, &w)?;
    for _ in 0..2 {
        let r = &w + a * &p * a.transpose() - &p;
        let r = (&r + r.transpose()) * 0.5;
        p += smith(a, &r)?;
    }
    Some(p)
}

fn smith(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut p = w.clone();
    let mut ak = a.clone();
    let w_norm = w.norm();
    if w_norm == 0.0 {
        return Some(p);
    }
    for _ in 0..64 {
        let inc = &ak * &p * ak.transpose();
        let inc_norm = inc.norm();
        p += &inc;
        let p_norm = p.norm();
        if !p_norm.is_finite() || p_norm > 1e300 * w_norm.max(1e-300) {
            return None;
        }
        ak = &ak * &ak;
        if inc_norm <= 1e-18 * p_norm && ak.norm() < 1e-9 {
            return Some((&p + p.transpose()) * 0.5);
        }
    }
    None
}

/// Impulse-response autocorrelation r_0..=r_n of a realization, exactly.
/// None if unstable (the Lyapunov solution is not positive definite) or not finite.
fn autocorrelation(ss: &StateSpace, n: usize) -> Option<Vec<f64>> {
    let dim = ss.a.nrows();
    if dim == 0 {
        let mut r = vec![0.0; n + 1];
        r[0] = ss.d * ss.d;
        return Some(r);
    }
    let w = &ss.b * ss.b.transpose();
    let p = dlyap(&ss.a, &w)?;
    // (A, B) controllable ⇒ P ≻ 0 ⇔ A stable.
    p.clone().cholesky()?;
    let mut r = Vec::with_capacity(n + 1);
    let mut u = &p * &ss.c; // A^k P Cᵀ
    let mut v = ss.b.clone(); // A^{k−1} B
    r.push(ss.d * ss.d + ss.c.dot(&u));
    for _ in 1..=n {
        u = &ss.a * &u;
        let h = ss.c.dot(&v);
        r.push(ss.d * h + ss.c.dot(&u));
        v = &ss.a * &v;
    }
    if r.iter().all(|x| x.is_finite()) {
        Some(r)
    } else {
        None
    }
}

/// q_k = (1/π)∫₀^π |Ŷ(e^{jω})|² cos(kω) dω for k = 0..=n, exactly: q_k = r_k, the
/// autocorrelation of Ŷ's impulse response, from the Lyapunov equation of its realization.
///
/// Returns n+1 NaNs if Ŷ is not a finite, stable transfer function (den[0] = 0, non-finite
/// coefficients, or a pole on/outside the unit circle).
pub fn weighted_autocorrelation(y: &Rational, n: usize) -> Vec<f64> {
    match realize(&y.num, &y.den).and_then(|ss| autocorrelation(&to_differences(&ss), n)) {
        Some(r) => r,
        None => vec![f64::NAN; n + 1],
    }
}

/// g = (1/π)∫₀^π |NTF(e^{jω})|²·|Ŷ(e^{jω})|² dω, exactly: g = Σ h_k², h the impulse response
/// of the cascade NTF·Ŷ, i.e. D² + C P Cᵀ with P the Lyapunov solution of the cascade.
///
/// For an FIR NTF (a = [a₀], or trailing zeros) the cascade realized as [Ŷ; delay line of
/// Ŷ's output] has a Lyapunov solution whose delay-line block is Toeplitz(r_{|i−j|}) of Ŷ,
/// so g = Σ_ij b_i b_j q_{|i−j|} / a₀² = bᵀ Q b (the design objective of the motor-aware FIR
/// NTF, evaluated with the same q_k). Otherwise the product (b·num)/(a·den) is realized
/// and its Lyapunov equation solved.
///
/// Returns NaN for invalid input (empty or non-finite coefficients, a[0] = 0, unstable NTF
/// or Ŷ).
pub fn noise_gain(b: &[f64], a: &[f64], y: &Rational) -> f64 {
    if b.is_empty() || a.is_empty() || a[0] == 0.0 {
        return f64::NAN;
    }
    if b.iter().chain(a.iter()).any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    let fir = a[1..].iter().all(|&v| v == 0.0);
    if fir {
        let m = b.len() - 1;
        let q = weighted_autocorrelation(y, m);
        if q.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        let a0 = a[0];
        let mut g = 0.0;
        for i in 0..=m {
            let mut row = 0.0;
            for j in 0..=m {
                row += b[j] * q[i.abs_diff(j)];
            }
            g += b[i] * row;
        }
        g / (a0 * a0)
    } else {
        noise_gain_cascade(b, a, y)
    }
}

/// Series connection u → s1 → s2 (s2 driven by the output of s1):
/// A = [[A1, 0], [B2 C1, A2]], B = [B1; B2 D1], C = [D2 C1, C2], D = D2 D1.
pub(crate) fn series(s1: &StateSpace, s2: &StateSpace) -> StateSpace {
    let (n1, n2) = (s1.a.nrows(), s2.a.nrows());
    let n = n1 + n2;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    let mut c = DVector::<f64>::zeros(n);
    a.view_mut((0, 0), (n1, n1)).copy_from(&s1.a);
    a.view_mut((n1, n1), (n2, n2)).copy_from(&s2.a);
    a.view_mut((n1, 0), (n2, n1))
        .copy_from(&(&s2.b * s1.c.transpose()));
    b.rows_mut(0, n1).copy_from(&s1.b);
    b.rows_mut(n1, n2).copy_from(&(&s2.b * s1.d));
    c.rows_mut(0, n1).copy_from(&(&s1.c * s2.d));
    c.rows_mut(n1, n2).copy_from(&s2.c);
    StateSpace {
        a,
        b,
        c,
        d: s1.d * s2.d,
    }
}

/// The general path of [`noise_gain`]: Ŷ and the NTF realized separately (controllable
/// canonical form each) and connected in series, then the cascade's Lyapunov equation.
/// (A single canonical realization of (b·num)/(a·den) would be badly conditioned: the NTF's
/// zeros near z = 1 cancel the energy of Ŷ's poles near z = 1, losing ~4 digits.)
pub(crate) fn noise_gain_cascade(b: &[f64], a: &[f64], y: &Rational) -> f64 {
    let (Some(sy), Some(sn)) = (realize(&y.num, &y.den), realize(b, a)) else {
        return f64::NAN;
    };
    let (sy, sn) = (to_differences(&sy), to_differences(&sn));
    // Both parts must be stable (the cascade's P ≻ 0 test below only sees the
    // controllable part).
    let stable = |s: &StateSpace| {
        s.a.nrows() == 0
            || dlyap(&s.a, &(&s.b * s.b.transpose()))
                .and_then(|p| p.cholesky())
                .is_some()
    };
    if !stable(&sy) || !stable(&sn) {
        return f64::NAN;
    }
    let ss = series(&sy, &sn);
    if ss.a.nrows() == 0 {
        return ss.d * ss.d;
    }
    match dlyap(&ss.a, &(&ss.b * ss.b.transpose())) {
        Some(p) => {
            let g = ss.d * ss.d + ss.c.dot(&(&p * &ss.c));
            if g.is_finite() {
                g
            } else {
                f64::NAN
            }
        }
        None => f64::NAN,
    }
}

/// Evaluates |b(e^{jω})|² / |a(e^{jω})|² (ascending powers of z⁻¹).
fn mag2(b: &[f64], a: &[f64], w: f64) -> f64 {
    let (cw, sw) = (w.cos(), w.sin());
    let abs2 = |c: &[f64]| {
        let (re, im) = crate::tf::eval_unit_circle(c, cw, sw);
        re * re + im * im
    };
    abs2(b) / abs2(a)
}

/// Maximizes f on [lo, hi] by golden-section search (f unimodal there), returning (f*, x*).
fn golden_max(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> (f64, f64) {
    let invphi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - invphi * (b - a);
    let mut d = a + invphi * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..200 {
        if (b - a) <= 1e-14 * (1.0 + a.abs().max(b.abs())) {
            break;
        }
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - invphi * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + invphi * (b - a);
            fd = f(d);
        }
    }
    let mut best = if fc >= fd { (fc, c) } else { (fd, d) };
    for x in [lo, hi] {
        let fx = f(x);
        if fx > best.0 {
            best = (fx, x);
        }
    }
    best
}

/// Largest pole radius of 1/a(z⁻¹) ([`crate::tf::roots`]; 0 for a trivial a).
fn max_pole_radius(a: &[f64]) -> f64 {
    crate::tf::roots(a)
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// max over ω ∈ [0, π] of |NTF(e^{jω})| = |b(e^{jω})/a(e^{jω})|, and the maximizing ω.
///
/// A uniform grid (dense enough to separate the local maxima of a trigonometric rational
/// function of this degree and to resolve resonances of the largest pole radius) locates
/// every local maximum, each is refined by golden-section search inside its grid bracket
/// (value accurate to rounding, ω to ~1e-8 or better), and the endpoints 0 and π are
/// included. Returns (NaN, NaN) for empty / non-finite input or a[0] = 0, and (∞, ω) if a
/// vanishes on the unit circle.
pub fn peak_gain(b: &[f64], a: &[f64]) -> (f64, f64) {
    if b.is_empty() || a.is_empty() || a[0] == 0.0 {
        return (f64::NAN, f64::NAN);
    }
    if b.iter().chain(a.iter()).any(|v| !v.is_finite()) {
        return (f64::NAN, f64::NAN);
    }
    let deg = b.len() + a.len();
    let r = max_pole_radius(a);
    let mut n = 4096usize.max(64 * deg);
    if r < 1.0 {
        // A resonance of a pole at radius r has a half-power width ≈ 2(1 − r).
        let need = (64.0 / (1.0 - r)).min(4.0e6);
        n = n.max(need as usize);
    } else {
        n = n.max(1 << 20);
    }
    let f = |w: f64| mag2(b, a, w);
    let h = std::f64::consts::PI / n as f64;
    let vals: Vec<f64> = (0..=n).map(|i| f(i as f64 * h)).collect();
    let mut best = (f64::NEG_INFINITY, 0.0);
    for i in 0..=n {
        let v = vals[i];
        if v.is_nan() {
            continue;
        }
        if v.is_infinite() {
            return (f64::INFINITY, i as f64 * h);
        }
        let left = if i == 0 {
            f64::NEG_INFINITY
        } else {
            vals[i - 1]
        };
        let right = if i == n {
            f64::NEG_INFINITY
        } else {
            vals[i + 1]
        };
        // A plateau (equal neighbours: a gain flat to rounding, as |NTF| ≈ 1 with h_inf → 1)
        // counts once, at its start: `>=` on both sides made every point of it a maximum to
        // refine, millions for a pole at radius 1 − 1e-12.
        if v > left && v >= right {
            // Every grid-local maximum is refined (there are O(degree) of them).
            let lo = if i == 0 { 0.0 } else { (i - 1) as f64 * h };
            let hi = if i == n {
                std::f64::consts::PI
            } else {
                (i + 1) as f64 * h
            };
            let (fv, wv) = golden_max(&f, lo, hi);
            if fv > best.0 {
                best = (fv, wv);
            }
        }
    }
    if !best.0.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    (best.0.sqrt(), best.1)
}

/// 10·log10((A²/2)·|Y(j2πf)|² / ((Δ²/12)·g)): the linear-model SNR, with A the
/// sine amplitude, |Y(j2πf)| the load's gain at the signal frequency, Δ the quantizer step
/// and g the [`noise_gain`]. The paper's Table I convention adds 10·log10(2).
pub fn predicted_snr_db(amplitude: f64, y_abs_at_f: f64, delta: f64, g: f64) -> f64 {
    let signal = 0.5 * amplitude * amplitude * y_abs_at_f * y_abs_at_f;
    let noise = delta * delta / 12.0 * g;
    10.0 * (signal / noise).log10()
}

#[cfg(test)]
mod tests {
    use super::*;
    use drive_math::{admittance, bilinear, ElectricalParams};
    use std::f64::consts::PI;

    fn yhat(slip: f64) -> Rational {
        bilinear(&admittance(&ElectricalParams::default(), slip), 1e5)
    }

    /// |Ŷ(e^{jω})|² by direct complex evaluation.
    fn y_mag2(y: &Rational, w: f64) -> f64 {
        mag2(&y.num, &y.den, w)
    }

    /// Periodic trapezoidal rule with N points on [0, 2π): for an analytic periodic integrand
    /// its error is the aliasing term ≈ Σ_{j≥1} q_{k±jN}, i.e. ~ρ^N (ρ the largest pole
    /// radius). The integrand is even, so the half-range rule with endpoint weights ½ on
    /// [0, π] equals the periodic rule.
    /// Neumaier-compensated sum (the reference quadratures add up 10⁶ terms).
    #[derive(Default, Clone, Copy)]
    struct Acc {
        s: f64,
        c: f64,
    }
    impl Acc {
        fn add(&mut self, x: f64) {
            let t = self.s + x;
            if self.s.abs() >= x.abs() {
                self.c += (self.s - t) + x;
            } else {
                self.c += (x - t) + self.s;
            }
            self.s = t;
        }
        fn get(&self) -> f64 {
            self.s + self.c
        }
    }

    /// (1/π)∫₀^π |B/A|²·|Ŷ|² cos(kω) dω, k = 0..=kmax, by the periodic trapezoidal rule with
    /// npts points on [0, 2π): for an analytic periodic integrand its error is the aliasing
    /// term ~ρ^npts (ρ the largest pole radius), i.e. nil here; what remains is the rounding
    /// of the integrand evaluations (~1e-15 relative, compensated summation).
    fn trapezoid(y: &Rational, b: &[f64], a: &[f64], kmax: usize, npts: usize) -> Vec<f64> {
        let mut q = vec![Acc::default(); kmax + 1];
        let h = 2.0 * PI / npts as f64;
        let half = npts / 2;
        for i in 0..=half {
            let w = i as f64 * h;
            let wt = if i == 0 || i == half { 0.5 } else { 1.0 };
            let f = y_mag2(y, w) * mag2(b, a, w) * wt;
            for (k, qk) in q.iter_mut().enumerate() {
                qk.add(f * (k as f64 * w).cos());
            }
        }
        q.iter().map(|v| v.get() * h / PI).collect()
    }

    fn trapezoid_q(y: &Rational, b: &[f64], kmax: usize, npts: usize) -> Vec<f64> {
        trapezoid(y, b, &[1.0], kmax, npts)
    }

    #[test]
    fn autocorrelation_matches_quadrature() {
        for &slip in &[0.043, 0.2, 0.6, 1.0] {
            let y = yhat(slip);
            let n = 64;
            let q = weighted_autocorrelation(&y, n);
            // Largest pole radius of Ŷ: aliasing error of the N-point rule ~ ρ^N.
            let r = max_pole_radius(&y.den);
            let npts = 1 << 21;
            assert!(
                r.powi(npts as i32 / 2) < 1e-30,
                "rule too coarse for r = {r}"
            );
            let qq = trapezoid_q(&y, &[1.0], n, npts);
            for k in 0..=n {
                let err = (q[k] - qq[k]).abs();
                if k % 16 == 0 {
                    println!("slip {slip} k {k}: rel err {:e}", err / q[0]);
                }
                // Both sides are exact up to rounding (observed ≤ 2e-13 relative to q₀; the
                // companion-form Lyapunov solution alone, without the difference
                // coordinates, was off by up to 6e-9 at σ = 0.6).
                assert!(
                    err <= 2e-12 * q[0],
                    "slip {slip} k {k}: {} vs {} (err {err:e})",
                    q[k],
                    qq[k]
                );
            }
        }
    }

    #[test]
    fn kronecker_and_doubling_agree() {
        // The series realization Ŷ(σ = 0.2) → 4th-order IIR NTF (poles of Ŷ near z = 1).
        let y = yhat(0.2);
        let ss = series(
            &to_differences(&realize(&y.num, &y.den).unwrap()),
            &to_differences(
                &realize(&[1.0, -4.0, 6.0, -4.0, 1.0], &[1.0, -2.6, 2.6, -1.2, 0.22]).unwrap(),
            ),
        );
        let w = &ss.b * ss.b.transpose();
        let p1 = dlyap_kronecker(&ss.a, &w).unwrap();
        let p2 = dlyap_doubling(&ss.a, &w).unwrap();
        let res = |p: &DMatrix<f64>| (p - &ss.a * p * ss.a.transpose() - &w).norm() / p.norm();
        let rel = (&p1 - &p2).norm() / p1.norm();
        println!(
            "kronecker residual {:e}, doubling residual {:e}, rel diff {rel:e}",
            res(&p1),
            res(&p2)
        );
        assert!(res(&p1) < 1e-14 && res(&p2) < 1e-14);
        assert!(rel < 1e-12, "rel diff {rel:e}");
    }

    #[test]
    fn the_doubling_refinement_reduces_the_residual_of_the_squaring() {
        // Ŷ in series with an IIR NTF (σ = 0.2) and with (1 − z⁻¹)² (σ = 0.043): the two
        // refinement steps at least halve the relative residual the squared Smith iteration
        // leaves (measured: by 4.3 and 2.7).
        for (slip, b, a) in [
            (
                0.2,
                vec![1.0, -4.0, 6.0, -4.0, 1.0],
                vec![1.0, -2.6, 2.6, -1.2, 0.22],
            ),
            (0.043, vec![1.0, -2.0, 1.0], vec![1.0]),
        ] {
            let y = yhat(slip);
            let ss = series(
                &to_differences(&realize(&y.num, &y.den).unwrap()),
                &to_differences(&realize(&b, &a).unwrap()),
            );
            let w = &ss.b * ss.b.transpose();
            let res = |p: &DMatrix<f64>| (p - &ss.a * p * ss.a.transpose() - &w).norm() / p.norm();
            let squared = res(&smith(&ss.a, &w).unwrap());
            let refined = res(&dlyap_doubling(&ss.a, &w).unwrap());
            assert!(
                refined <= 0.5 * squared,
                "σ = {slip}: {refined:e} vs {squared:e}"
            );
        }
    }

    #[test]
    fn noise_gain_of_unnormalized_and_first_order_systems_matches_quadrature() {
        // A weight whose direct term is 0.5, not 1, and a first-order NTF-like B/A with
        // b[0] = 2 (the cascade path, one NTF state), and an FIR one given with a[0] = 2
        // (the Toeplitz path's normalization): each against the periodic trapezoidal rule.
        let y = Rational {
            num: vec![0.5, 0.2],
            den: vec![1.0, -0.5],
        };
        let quad = |b: &[f64], a: &[f64]| trapezoid(&y, b, a, 0, 1 << 12)[0];
        let close = |g: f64, q: f64| (g - q).abs() <= 1e-12 * q;
        let (g, q) = (
            noise_gain(&[2.0, 1.0], &[1.0, -0.5], &y),
            quad(&[2.0, 1.0], &[1.0, -0.5]),
        );
        assert!(close(g, q), "cascade: {g} vs {q}");
        let (g, q) = (
            noise_gain(&[2.0, -1.0], &[2.0], &y),
            quad(&[1.0, -0.5], &[1.0]),
        );
        assert!(close(g, q), "FIR with a[0] = 2: {g} vs {q}");
        // Constants: no state anywhere, g = (D₁D₂)², r = [D², 0, …].
        let constant = Rational {
            num: vec![1.5],
            den: vec![1.0],
        };
        assert_eq!(noise_gain_cascade(&[2.0], &[1.0], &constant), 9.0);
        assert_eq!(weighted_autocorrelation(&constant, 2), vec![2.25, 0.0, 0.0]);
        // A zero a[0] alone (an FIR denominator of 0) is invalid input too.
        assert!(noise_gain(&[1.0], &[0.0], &y).is_nan());
    }

    #[test]
    fn noise_gain_matches_quadrature_fir_and_iir() {
        let y = yhat(0.2);
        // FIR NTF: (1 − z⁻¹)² scaled arbitrary taps.
        let b = [1.0, -1.6, 0.9, -0.2, 0.05];
        let g = noise_gain(&b, &[1.0], &y);
        let gq = trapezoid_q(&y, &b, 0, 1 << 21)[0];
        println!(
            "FIR rel err {:e}, cascade {:e}",
            (g - gq).abs() / gq,
            (noise_gain_cascade(&b, &[1.0], &y) - gq).abs() / gq
        );
        // Observed ≤ 4e-14 (FIR and cascade paths, IIR).
        assert!((g - gq).abs() <= 1e-12 * gq, "FIR: {g} vs {gq}");
        // Cascade path for the same FIR agrees with the Toeplitz path.
        let gc = noise_gain_cascade(&b, &[1.0], &y);
        assert!((g - gc).abs() <= 1e-12 * g, "FIR cascade: {g} vs {gc}");
        // A 4th-order IIR NTF (typical DELSIG-like poles).
        let a = [1.0, -2.6, 2.6, -1.2, 0.22];
        let bi = [1.0, -4.0, 6.0, -4.0, 1.0];
        assert!(max_pole_radius(&a) < 1.0);
        let gi = noise_gain(&bi, &a, &y);
        let giq = trapezoid(&y, &bi, &a, 0, 1 << 21)[0];
        println!("IIR rel err {:e}", (gi - giq).abs() / giq);
        assert!((gi - giq).abs() <= 1e-12 * giq, "IIR: {gi} vs {giq}");
    }

    #[test]
    fn noise_gain_high_order_fir_cascade_uses_doubling_and_agrees() {
        let y = yhat(0.043);
        let b: Vec<f64> = (0..=40)
            .map(|k| if k == 0 { 1.0 } else { 0.3 * (-0.8f64).powi(k) })
            .collect();
        let g = noise_gain(&b, &[1.0], &y);
        let gc = noise_gain_cascade(&b, &[1.0], &y);
        let gq = trapezoid_q(&y, &b, 0, 1 << 21)[0];
        println!(
            "order-40 FIR rel err {:e}, cascade {:e}",
            (g - gq).abs() / gq,
            (gc - gq).abs() / gq
        );
        assert!((g - gq).abs() <= 1e-12 * gq, "{g} vs {gq}");
        assert!((gc - gq).abs() <= 1e-12 * gq, "{gc} vs {gq}");
    }

    #[test]
    fn realize_is_the_controllable_form_of_the_normalized_ratio() {
        // Numerator and denominator scaled alike (den[0] = 2) are the same system, of the
        // ratio's order; a constant has no state and D = num/den.
        let ss = realize(&[1.0, -0.5, 0.25], &[1.0, -0.9, 0.2]).unwrap();
        let scaled = realize(&[2.0, -1.0, 0.5], &[2.0, -1.8, 0.4]).unwrap();
        assert_eq!(ss.a.nrows(), 2);
        assert_eq!(
            (&ss.a, &ss.b, &ss.c, ss.d),
            (&scaled.a, &scaled.b, &scaled.c, scaled.d)
        );
        let constant = realize(&[3.0], &[2.0]).unwrap();
        assert_eq!(
            (constant.a.nrows(), constant.b.len(), constant.d),
            (0, 0, 1.5)
        );
        // An empty numerator or denominator is no system.
        assert!(realize(&[], &[1.0]).is_none() && realize(&[1.0], &[]).is_none());
    }

    #[test]
    fn invalid_inputs_give_nan_not_panic() {
        let y = yhat(0.2);
        assert!(noise_gain(&[], &[1.0], &y).is_nan());
        assert!(noise_gain(&[1.0], &[0.0, 1.0], &y).is_nan());
        assert!(noise_gain(&[1.0, f64::NAN], &[1.0], &y).is_nan());
        // Unstable NTF denominator.
        assert!(noise_gain(&[1.0], &[1.0, -2.0], &y).is_nan());
        let bad = Rational {
            num: vec![1.0],
            den: vec![1.0, -1.5],
        };
        assert!(weighted_autocorrelation(&bad, 3).iter().all(|v| v.is_nan()));
        let empty = Rational {
            num: vec![],
            den: vec![],
        };
        assert!(weighted_autocorrelation(&empty, 2)
            .iter()
            .all(|v| v.is_nan()));
        assert!(peak_gain(&[], &[1.0]).0.is_nan());
        assert!(peak_gain(&[1.0], &[0.0]).0.is_nan());
    }

    fn grid_peak(b: &[f64], a: &[f64], n: usize) -> (f64, f64) {
        let mut best = (0.0, 0.0);
        for i in 0..=n {
            let w = PI * i as f64 / n as f64;
            let v = mag2(b, a, w).sqrt();
            if v > best.0 {
                best = (v, w);
            }
        }
        best
    }

    #[test]
    fn peak_gain_matches_dense_grid() {
        let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
            (vec![1.0, -2.0, 1.0], vec![1.0]),            // max 4 at π
            (vec![1.0, 0.5], vec![1.0]),                  // max 1.5 at 0
            (vec![1.0, -1.0, 0.5, 0.3, -0.7], vec![1.0]), // interior
            (
                vec![1.0, -4.0, 6.0, -4.0, 1.0],
                vec![1.0, -2.6, 2.6, -1.2, 0.22],
            ),
            (vec![1.0, 0.0, 0.0], vec![1.0, -1.8 * (0.7f64).cos(), 0.81]), // resonance at ~0.7
            (
                vec![1.0, 0.0, 0.0],
                vec![1.0, -1.998 * (1.3f64).cos(), 0.998001],
            ), // sharp, r = 0.999
        ];
        for (b, a) in cases {
            let (pk, w) = peak_gain(&b, &a);
            // Global grid: no peak missed (the grid max is a lower bound within O(h²)).
            let (gp, gw) = grid_peak(&b, &a, 1 << 22);
            assert!(pk >= gp * (1.0 - 1e-14), "{b:?}/{a:?}: {pk} < grid {gp}");
            assert!(
                pk - gp <= 1e-6 * gp,
                "{b:?}/{a:?}: {pk} vs grid {gp} at {gw}"
            );
            assert!((w - gw).abs() < 1e-5, "ω {w} vs grid {gw}");
            // Local grid of spacing 1e-10 around the grid maximizer: value to ~1e-12.
            let mut loc: f64 = 0.0;
            for i in 0..=200_000 {
                let x = (gw - 1e-5 + i as f64 * 1e-10).clamp(0.0, PI);
                loc = loc.max(mag2(&b, &a, x).sqrt());
            }
            assert!(
                pk >= loc * (1.0 - 1e-14),
                "{b:?}/{a:?}: {pk} < local grid {loc}"
            );
            assert!(
                pk - loc <= 1e-12 * pk,
                "{b:?}/{a:?}: {pk} vs local grid {loc}"
            );
            assert!((mag2(&b, &a, w).sqrt() - pk).abs() <= 1e-14 * pk);
        }
        let (pk, w) = peak_gain(&[1.0, -2.0, 1.0], &[1.0]);
        assert!((pk - 4.0).abs() < 1e-12 && (w - PI).abs() < 1e-12);
        let (pk, w) = peak_gain(&[1.0, 0.5], &[1.0]);
        assert!((pk - 1.5).abs() < 1e-12 && w.abs() < 1e-12);
        // A pole on the unit circle (an integrator, z = 1) is an infinite gain at ω = 0, the
        // grid point where a(e^{jω}) = 1 − 1 vanishes exactly.
        assert_eq!(peak_gain(&[1.0, 0.5], &[1.0, -1.0]), (f64::INFINITY, 0.0));
    }

    /// Two resonances 6e-4 rad apart (pole radii 0.9999 and 0.99995, half-power widths 2e-4
    /// and 1e-4), of a stable a and of its mirror image (poles at 1/r, the same |a| on the
    /// circle): a grid spaced by the degree alone (π/4096 = 7.7e-4) brackets both together,
    /// and the search inside the bracket finds the lower one (5.9e6 instead of 1.16e7); a grid
    /// spaced by the pole radius (64/(1 − r) points, 2²⁰ for |r| ≥ 1) separates them.
    #[test]
    fn peak_gain_separates_two_close_resonances() {
        let resonator = |r: f64, w: f64| [1.0, -2.0 * r * w.cos(), r * r];
        let (a1, a2) = (resonator(0.9999, 1.0), resonator(0.99995, 1.0006));
        let a: Vec<f64> = (0..5)
            .map(|k| {
                (0..3)
                    .filter(|&i| k >= i && k - i < 3)
                    .map(|i| a1[i] * a2[k - i])
                    .sum()
            })
            .collect();
        for (b, a) in [
            (vec![1.0], a.clone()),
            (vec![1.0], a.iter().rev().copied().collect()),
        ] {
            let (pk, w) = peak_gain(&b, &a);
            let (gp, gw) = grid_peak(&b, &a, 1 << 22);
            assert!(pk >= gp * (1.0 - 1e-14), "{pk} < grid {gp} at {gw} (ω {w})");
            assert!((w - gw).abs() < 1e-6, "ω {w} vs grid {gw}");
        }
    }

    #[test]
    fn predicted_snr_formula() {
        // (A²/2)|Y|² / ((Δ²/12) g) = 1000 → 30 dB.
        let a: f64 = 2.0;
        let y = 0.5;
        let delta: f64 = 1.0;
        let g = (a * a / 2.0 * y * y) / (delta * delta / 12.0) / 1000.0;
        assert!((predicted_snr_db(a, y, delta, g) - 30.0).abs() < 1e-12);
    }
}
