//! Port of DELSIG's `synthesizeNTF` (R. Schreier's Delta-Sigma Toolbox), low-pass only, the
//! optimizer path (`synthesizeNTF1`): zeros from `ds_optzeros` (optionally optimized for
//! minimum in-band RMS gain), poles from the secant iteration on the Butterworth-like pole
//! parameter `x` that makes NTF(−1) = H_inf (Lee's rule). Table I depends on the
//! poles, so the pole iteration follows DELSIG step for step (start value, first step, update,
//! tolerances, iteration limit).

use crate::tf::{Zpk, C64};
use std::f64::consts::PI;

/// Highest order supported (the `ds_optzeros` tables are used up to here).
pub const MAX_ORDER: usize = 8;

/// DELSIG's secant iteration limit (`Hinf_itn_limit`).
const HINF_ITN_LIMIT: usize = 100;
/// DELSIG's convergence tolerance on NTF(−1) − H_inf (`ftol`).
const FTOL: f64 = 1e-10;
/// DELSIG's cap on alternating pole-fitting / zero-optimizing rounds (`opt_iteration`).
const OPT_ROUNDS: usize = 5;
/// Frequency points of DELSIG's `rmsGain` (default N).
const RMS_POINTS: usize = 100;

/// `ds_optzeros(n, opt)`: zero frequencies minimizing in-band noise, normalized to the band
/// edge (multiply by π/OSR for radians), replicated as ±pairs, the lone zero (odd n) first.
///
/// opt = 1: Gauss–Legendre nodes (DELSIG's tables, including their 8-digit values for n ≥ 6);
/// opt = 2: the variant with zeros at band centre (double DC zero for even n); opt = 0: all at
/// DC. Returns `None` outside n = 1..=MAX_ORDER or opt = 0..=2.
pub fn ds_optzeros(n: usize, opt: i32) -> Option<Vec<f64>> {
    let half: Vec<f64> = match (n, opt) {
        (1..=MAX_ORDER, 0) => vec![0.0; n.div_ceil(2)],
        (1, 1 | 2) => vec![0.0],
        (2, 1) => vec![(1.0f64 / 3.0).sqrt()],
        (2, 2) => vec![0.0],
        (3, 1 | 2) => vec![(3.0f64 / 5.0).sqrt(), 0.0],
        (4, 1) => {
            let d = (9.0f64 / 49.0 - 3.0 / 35.0).sqrt();
            vec![(3.0 / 7.0 + d).sqrt(), (3.0 / 7.0 - d).sqrt()]
        }
        (4, 2) => vec![0.0, (5.0f64 / 7.0).sqrt()],
        (5, 1 | 2) => {
            let d = (25.0f64 / 81.0 - 5.0 / 21.0).sqrt();
            vec![(5.0 / 9.0 + d).sqrt(), (5.0 / 9.0 - d).sqrt(), 0.0]
        }
        (6, 1) => vec![0.23862059, 0.66120988, 0.9324696],
        (6, 2) => {
            let d = 56.0f64.sqrt() / 33.0;
            vec![0.0, (7.0 / 11.0 + d).sqrt(), (7.0 / 11.0 - d).sqrt()]
        }
        (7, 1 | 2) => vec![0.0, 0.40584371, 0.74153078, 0.94910785],
        (8, 1) => vec![0.18343709, 0.52553345, 0.79666684, 0.96028993],
        (8, 2) => vec![0.0, 0.50563161, 0.79017286, 0.95914731],
        _ => return None,
    };
    let mut z = half;
    z.sort_by(f64::total_cmp);
    let mut out = Vec::with_capacity(n);
    let mut rest = &z[..];
    if n % 2 == 1 {
        out.push(z[0]);
        rest = &z[1..];
    }
    for &v in rest {
        out.push(v);
        out.push(-v);
    }
    Some(out)
}

/// DELSIG's `rmsGain(H, f1, f2, N)`: RMS of |H(e^{j2πf})| over N linearly spaced frequencies,
/// both ends included.
pub fn rms_gain(h: &Zpk, f1: f64, f2: f64, n: usize) -> f64 {
    let n = n.max(1);
    let s: f64 = (0..n)
        .map(|i| {
            let f = if n == 1 {
                f1
            } else {
                f1 + (f2 - f1) * i as f64 / (n - 1) as f64
            };
            h.eval(C64::from_polar(1.0, 2.0 * PI * f)).norm_sqr()
        })
        .sum();
    (s / n as f64).sqrt()
}

/// `synthesizeNTF(order, osr, opt, H_inf, f0)` for low-pass designs (f0 = 0).
///
/// opt: 0 zeros at z = 1; 1 optimal zeros (`ds_optzeros`); 2 optimal with zeros at band centre;
/// 3 optimal zeros further optimized for minimum in-band RMS gain together with the poles
/// (DELSIG's fmincon loop, here a bounded Nelder–Mead). Zeros and poles come out in `cplxpair`
/// order (conjugate pairs by increasing real part, negative imaginary part first, then real).
///
/// As DELSIG: if H_inf ≥ 2^order (unreachable) all poles are set to 0, the FIR NTF
/// (z − zᵢ)/zⁿ, whose peak gain ≤ 2^order ≤ H_inf. A pole iteration that diverges or fails to
/// converge is an error here (DELSIG only warns, and on divergence returns poles at 0, which
/// would exceed H_inf).
pub fn synthesize_ntf(
    order: usize,
    osr: f64,
    opt: i32,
    h_inf: f64,
    f0: f64,
) -> Result<Zpk, String> {
    if !(1..=MAX_ORDER).contains(&order) {
        return Err(format!(
            "order: must be between 1 and {MAX_ORDER}, got {order}"
        ));
    }
    if !osr.is_finite() || osr <= 0.0 {
        return Err(format!("osr: must be a finite number > 0, got {osr}"));
    }
    if !(0..=3).contains(&opt) {
        return Err(format!("opt: must be 0, 1, 2 or 3, got {opt}"));
    }
    if !h_inf.is_finite() || h_inf <= 1.0 {
        return Err(format!("h_inf: must be a finite number > 1, got {h_inf}"));
    }
    if f0 != 0.0 {
        return Err(format!(
            "f0: only low-pass designs (f0 = 0) are supported, got {f0}"
        ));
    }

    let zeros = initial_zeros(order, osr, opt)?;
    let x0 = band_edge_units(&zeros, osr);
    let (zeros, poles) = if opt < 3 || x0.is_empty() {
        let poles = hinf_poles(order, &zeros, h_inf)?;
        (zeros, poles)
    } else {
        let fit = fit_poles_and_zeros(order, osr, h_inf, zeros, x0, OPT_ROUNDS)?;
        (fit.ntf.zeros, fit.ntf.poles)
    };
    Ok(Zpk {
        zeros: cplxpair(zeros),
        poles: cplxpair(poles),
    })
}

/// The zeros the design starts from: DELSIG's z = e^{±j·dw·ds_optzeros(order, 1 + rem(opt − 1,
/// 2))}, dw = π/OSR, or all at z = 1 for opt = 0.
fn initial_zeros(order: usize, osr: f64, opt: i32) -> Result<Vec<C64>, String> {
    if opt == 0 {
        return Ok(vec![C64::new(1.0, 0.0); order]);
    }
    let tbl = ds_optzeros(order, 1 + (opt - 1) % 2)
        .ok_or_else(|| format!("order: no optimal zeros for order {order}"))?;
    let dw = PI / osr;
    Ok(tbl.iter().map(|v| C64::from_polar(1.0, v * dw)).collect())
}

/// The optimization variables of the zeros: the positive-frequency ones in units of the band
/// edge π/OSR.
fn band_edge_units(zeros: &[C64], osr: f64) -> Vec<f64> {
    zeros
        .iter()
        .filter(|z| z.arg() > 0.0)
        .map(|z| z.arg() * osr / PI)
        .collect()
}

/// The outcome of DELSIG's opt = 3 alternation: the last zeros with the poles fitted to the
/// zeros before them, and how many zero optimizations it ran.
struct Alternation {
    ntf: Zpk,
    #[cfg_attr(
        not(test),
        allow(dead_code, reason = "read by the tests of the stopping rule")
    )]
    rounds: usize,
}

/// DELSIG's opt = 3 alternation: fit the poles to the zeros (NTF(−1) = H_inf), optimize the
/// zeros for minimum in-band gain under those poles, and again, until the new zeros with the
/// old poles still meet H_inf to FTOL or `max_rounds` optimizations have run.
fn fit_poles_and_zeros(
    order: usize,
    osr: f64,
    h_inf: f64,
    mut zeros: Vec<C64>,
    mut x0: Vec<f64>,
    max_rounds: usize,
) -> Result<Alternation, String> {
    let mut rounds = 0;
    loop {
        let poles = hinf_poles(order, &zeros, h_inf)?;
        let obj = InBandObjective::new(&poles, osr, order);
        let x = crate::nelder_mead::nelder_mead_box(|x| obj.db(x), &x0, 0.0, 1.0);
        zeros = zeros_from_x(&x, osr, order);
        x0 = x;
        rounds += 1;
        let ntf = Zpk {
            zeros: zeros.clone(),
            poles,
        };
        if meets_h_inf(&ntf, h_inf) || rounds == max_rounds {
            return Ok(Alternation { ntf, rounds });
        }
    }
}

/// Whether Re NTF(−1) is H_inf to DELSIG's tolerance.
fn meets_h_inf(ntf: &Zpk, h_inf: f64) -> bool {
    (ntf.eval(C64::new(-1.0, 0.0)).re - h_inf).abs() < FTOL
}

/// DELSIG's zero vector from the optimization variables: pairs e^{±jπx/OSR}, padded with
/// zeros at z = 1 up to the order.
fn zeros_from_x(x: &[f64], osr: f64, order: usize) -> Vec<C64> {
    let mut z = Vec::with_capacity(order);
    for &xi in x {
        let zi = C64::from_polar(1.0, PI * xi / osr);
        z.push(zi);
        z.push(zi.conj());
    }
    while z.len() < order {
        z.push(C64::new(1.0, 0.0));
    }
    z
}

/// Poles from DELSIG's secant iteration on x so that Re NTF(−1) = H_inf.
///
/// For a given x the poles are the Butterworth-like set p = m − √(m² − 1),
/// m = 1 − ½x^{2/n} e^{jω_k}, ω_k = (2k − 1)π/n, reflected into the unit circle. Start
/// x = 0.3^{n−1}, first step −f/100, then secant steps; a step to x ≤ 0 divides x by 10 instead;
/// stop when |f| < 1e-10 or |Δx| < 1e-10; x > 1e6 means H_inf is unreachable.
fn hinf_poles(order: usize, zeros: &[C64], h_inf: f64) -> Result<Vec<C64>, String> {
    let n = order as f64;
    if h_inf >= 2f64.powi(order as i32) {
        return Ok(vec![C64::new(0.0, 0.0); order]);
    }
    let zinf = C64::new(-1.0, 0.0);
    let num = zeros
        .iter()
        .fold(C64::new(1.0, 0.0), |acc, &z| acc * (zinf - z));
    let mut x = 0.3f64.powi(order as i32 - 1);
    let mut delta_x = 0.0;
    let mut fprev = 0.0;
    let mut p = vec![C64::new(0.0, 0.0); order];
    let mut last_f = f64::NAN;
    for itn in 1..=HINF_ITN_LIMIT {
        let me2 = -0.5 * x.powf(2.0 / n);
        for (k, pk) in p.iter_mut().enumerate() {
            let w = (2.0 * (k + 1) as f64 - 1.0) * PI / n;
            let mb2 = C64::new(1.0, 0.0) + C64::from_polar(me2, w);
            let mut q = mb2 - (mb2 * mb2 - 1.0).sqrt();
            if q.norm() > 1.0 {
                q = q.inv();
            }
            *pk = q;
        }
        let den = p
            .iter()
            .fold(C64::new(1.0, 0.0), |acc, &q| acc * (zinf - q));
        let f = (num / den).re - h_inf;
        last_f = f;
        delta_x = if itn == 1 {
            -f / 100.0
        } else {
            -f * delta_x / (f - fprev)
        };
        let xplus = x + delta_x;
        x = if xplus > 0.0 { xplus } else { x * 0.1 };
        fprev = f;
        if f.abs() < FTOL || delta_x.abs() < 1e-10 {
            return Ok(p);
        }
        if x > 1e6 {
            // DELSIG sets the poles to 0 here with a warning; that FIR NTF has
            // |NTF(−1)| = 2^n > H_inf, so it would silently break the bound.
            return Err(unreachable(order, zeros, h_inf).unwrap_or_else(|| {
                format!("h_inf: unable to achieve H_inf = {h_inf} (pole parameter diverged)")
            }));
        }
        if !x.is_finite() {
            break;
        }
    }
    if last_f.abs() < 1e-6 * h_inf {
        // DELSIG warns "iteration limit exceeded" and keeps the poles; so do we when the
        // residual is negligible.
        return Ok(p);
    }
    Err(unreachable(order, zeros, h_inf).unwrap_or_else(|| format!(
        "h_inf: pole iteration for H_inf = {h_inf} did not converge in {HINF_ITN_LIMIT} steps (residual {last_f:e})"
    )))
}

/// Why no poles can reach NTF(−1) = H_inf, if the zeros are the cause: the largest
/// |NTF(−1)| any poles inside the unit circle give is that of poles at 0, ∏|1 + zᵢ|, which
/// zeros spread up towards z = −1 (a low OSR: the band [0, π/OSR] is most of [0, π]) bring
/// below H_inf. The error names `osr`, the parameter that spread them.
fn unreachable(order: usize, zeros: &[C64], h_inf: f64) -> Option<String> {
    let reach: f64 = zeros
        .iter()
        .map(|z| (C64::new(1.0, 0.0) + z).norm())
        .product();
    (reach < h_inf).then(|| {
        format!(
            "osr: too low for order {order}: its zeros, spread over the signal band [0, pi/osr], leave |NTF(-1)| at most {reach:.4} whatever the poles, below h_inf = {h_inf}; raise osr (or use opt 0, zeros at DC)"
        )
    })
}

/// DELSIG's `ds_synNTFobj1` for f0 = 0: 20·log10 rmsGain(NTF, 0, 0.5/OSR) as a function of the
/// optimized zero positions x (band-edge units), poles fixed.
///
/// The pole factor 1/|A(e^{jω})|² is precomputed on the 100-point grid; each zero pair at
/// angle θ contributes |e^{jω} − e^{jθ}|²|e^{jω} − e^{−jθ}|² = 16 sin²((ω+θ)/2) sin²((ω−θ)/2),
/// the cancellation-free form of 4(cos ω − cos θ)² (ω, θ ~ 1e-3 here).
struct InBandObjective {
    w: Vec<f64>,
    base: Vec<f64>,
    osr: f64,
}

impl InBandObjective {
    fn new(poles: &[C64], osr: f64, order: usize) -> Self {
        let (w, base): (Vec<f64>, Vec<f64>) = (0..RMS_POINTS)
            .map(|i| {
                let w = PI / osr * i as f64 / (RMS_POINTS - 1) as f64;
                let z = C64::from_polar(1.0, w);
                let den = poles.iter().fold(1.0, |acc, &p| acc * (z - p).norm_sqr());
                (w, 1.0 / den)
            })
            .unzip();
        let mut obj = InBandObjective { w, base, osr };
        // Odd order: the lone zero stays at z = 1, |e^{jω} − 1|² = 4 sin²(ω/2).
        if order % 2 == 1 {
            for (b, &w) in obj.base.iter_mut().zip(&obj.w) {
                *b *= 4.0 * (0.5 * w).sin().powi(2);
            }
        }
        obj
    }

    fn db(&self, x: &[f64]) -> f64 {
        let thetas: Vec<f64> = x.iter().map(|&xi| PI * xi / self.osr).collect();
        let s: f64 = self
            .w
            .iter()
            .zip(&self.base)
            .map(|(&w, &b)| {
                thetas.iter().fold(b, |acc, &t| {
                    let s1 = (0.5 * (w + t)).sin();
                    let s2 = (0.5 * (w - t)).sin();
                    acc * 16.0 * (s1 * s2).powi(2)
                })
            })
            .sum();
        10.0 * (s / RMS_POINTS as f64).log10()
    }
}

/// MATLAB `cplxpair` order: complex pairs by increasing real part (negative imaginary part
/// first), then real values increasing; imaginary parts below 100·eps·|z| are zeroed.
fn cplxpair(mut v: Vec<C64>) -> Vec<C64> {
    for z in v.iter_mut() {
        if z.im.abs() <= 100.0 * f64::EPSILON * z.norm() {
            z.im = 0.0;
        }
    }
    let (mut cplx, mut real): (Vec<C64>, Vec<C64>) = v.into_iter().partition(|z| z.im != 0.0);
    real.sort_by(|a, b| a.re.total_cmp(&b.re));
    // Keep only the negative-imaginary member as the sort key, then emit (z̄, z).
    let mut neg: Vec<C64> = cplx.iter().filter(|z| z.im < 0.0).copied().collect();
    neg.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    let mut out = Vec::with_capacity(cplx.len() + real.len());
    for z in neg {
        // The stored partner (closest to z̄) is used so values stay exactly as computed.
        let j = cplx
            .iter()
            .enumerate()
            .filter(|(_, c)| c.im > 0.0)
            .min_by(|(_, a), (_, b)| (**a - z.conj()).norm().total_cmp(&(**b - z.conj()).norm()))
            .map(|(j, _)| j);
        out.push(z);
        match j {
            Some(j) => out.push(cplx.swap_remove(j)),
            None => out.push(z.conj()),
        }
    }
    out.extend(real);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> C64 {
        C64::new(re, im)
    }

    /// Greedy nearest matching; returns the worst distance.
    fn max_match_err(got: &[C64], want: &[C64]) -> f64 {
        assert_eq!(got.len(), want.len());
        let mut left = got.to_vec();
        let mut worst = 0.0f64;
        for w in want {
            let (i, d) = left
                .iter()
                .enumerate()
                .map(|(i, g)| (i, (g - w).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            worst = worst.max(d);
            left.remove(i);
        }
        worst
    }

    fn pairs(v: &[(f64, f64)]) -> Vec<C64> {
        v.iter()
            .flat_map(|&(re, im)| [c(re, -im), c(re, im)])
            .collect()
    }

    #[test]
    fn table1_standard_ntf_matches_delsig() {
        let h = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap();
        let wz = pairs(&[
            (0.999996305692323, 0.002718198246137),
            (0.999999430074709, 0.001067637699045),
        ]);
        let wp = pairs(&[
            (0.746275294194240, 0.088038366105757),
            (0.850959450927981, 0.250880241995508),
        ]);
        let ez = max_match_err(&h.zeros, &wz);
        let ep = max_match_err(&h.poles, &wp);
        eprintln!(
            "zeros {:?}\npoles {:?}\nzero err {ez:e} pole err {ep:e}",
            h.zeros, h.poles
        );
        assert!(ez < 1e-4, "zero error {ez}");
        assert!(ep < 1e-6, "pole error {ep}");
        let g = h.eval(c(-1.0, 0.0)).norm();
        assert!((g - 1.5).abs() < 1e-6, "|NTF(-1)| = {g}");
        // Peak gain is at z = −1 for this design (Lee's rule holds with equality).
        let peak = (0..=2000)
            .map(|i| h.eval(C64::from_polar(1.0, PI * i as f64 / 2000.0)).norm())
            .fold(0.0, f64::max);
        assert!((peak - 1.5).abs() < 1e-6, "peak {peak}");
        // cplxpair order: increasing real part, negative imaginary first.
        assert!(h.zeros[0].im < 0.0 && h.zeros[0].re < h.zeros[2].re);
        assert!(h.poles[0].re < h.poles[2].re);
    }

    #[test]
    fn cplxpair_pairs_each_value_with_its_own_partner_bit_for_bit() {
        // Computed conjugates differ in the last bit (cos and sin of w and 2π − w round apart):
        // each pair keeps its own stored partner, not the exact conjugate of the other.
        let up = |x: f64| f64::from_bits(x.to_bits() + 1);
        // b, emitted first (smaller real part), is the larger of the two in modulus, and the
        // two pairs lie closer than |b| = |b̄|·1: neither modulus nor ratio tells partners.
        let (a, b) = (C64::new(0.5, 0.3), C64::new(-0.3, 0.6));
        let (a_bar, b_bar) = (C64::new(0.5, -up(0.3)), C64::new(up(-0.3), -0.6));
        let r = C64::new(0.25, 0.0);
        for input in [vec![a, b_bar, b, a_bar, r], vec![b, b_bar, a, a_bar, r]] {
            assert_eq!(cplxpair(input), vec![b_bar, b, a_bar, a, r]);
        }
        // Imaginary parts below 100·eps·|z| are rounding (zeroed), above it a pair (kept).
        let tiny = 100.0 * f64::EPSILON * 0.5;
        let out = cplxpair(vec![
            C64::new(0.5, 0.9 * tiny),
            C64::new(0.5, -3.0 * tiny),
            C64::new(0.5, 3.0 * tiny),
        ]);
        assert_eq!(
            out,
            vec![
                C64::new(0.5, -3.0 * tiny),
                C64::new(0.5, 3.0 * tiny),
                C64::new(0.5, 0.0)
            ]
        );
    }

    #[test]
    fn opt3_improves_in_band_gain_over_opt1() {
        let h1 = synthesize_ntf(4, 1000.0, 1, 1.5, 0.0).unwrap();
        let h3 = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap();
        let g1 = rms_gain(&h1, 0.0, 0.5 / 1000.0, RMS_POINTS);
        let g3 = rms_gain(&h3, 0.0, 0.5 / 1000.0, RMS_POINTS);
        assert!(g3 <= g1 * (1.0 + 1e-12), "opt3 {g3} vs opt1 {g1}");
    }

    /// The opt = 3 alternation for order 3 at OSR 32 from the optimal zeros, capped at
    /// `max_rounds` zero optimizations.
    fn alternation(h_inf: f64, max_rounds: usize) -> Alternation {
        let zeros = initial_zeros(3, 32.0, 3).unwrap();
        let x0 = band_edge_units(&zeros, 32.0);
        fit_poles_and_zeros(3, 32.0, h_inf, zeros, x0, max_rounds).unwrap()
    }

    fn meets(a: &Alternation, h_inf: f64) -> bool {
        meets_h_inf(&a.ntf, h_inf)
    }

    #[test]
    fn opt3_alternation_stops_at_the_first_round_meeting_h_inf() {
        // H_inf 1.5: the re-optimized zeros barely move the peak, so the alternation ends early.
        let done = alternation(1.5, OPT_ROUNDS);
        assert!(
            done.rounds > 1 && done.rounds < OPT_ROUNDS,
            "{} rounds",
            done.rounds
        );
        assert!(meets(&done, 1.5));
        let one_fewer = alternation(1.5, done.rounds - 1);
        assert_eq!(one_fewer.rounds, done.rounds - 1);
        assert!(
            !meets(&one_fewer, 1.5),
            "round {} already met H_inf",
            one_fewer.rounds
        );
        // Through synthesize_ntf, the same design (its zeros and poles sorted).
        let ntf = synthesize_ntf(3, 32.0, 3, 1.5, 0.0).unwrap();
        assert_eq!(ntf.zeros, cplxpair(done.ntf.zeros));
        assert_eq!(ntf.poles, cplxpair(done.ntf.poles));
    }

    #[test]
    fn opt3_alternation_stops_at_its_round_cap() {
        // H_inf 1.2: every round moves the peak by more than FTOL; the cap ends it.
        let capped = alternation(1.2, OPT_ROUNDS);
        assert_eq!(capped.rounds, OPT_ROUNDS);
        assert!(!meets(&capped, 1.2));
        assert_eq!(alternation(1.2, 2).rounds, 2);
    }

    // Reference values from PyDSM's delsig tests (order 3, OSR 64, H_inf 1.5), 4 decimals.
    #[test]
    fn opt0_order3_osr64() {
        let h = synthesize_ntf(3, 64.0, 0, 1.5, 0.0).unwrap();
        assert!(h.zeros.iter().all(|z| (z - c(1.0, 0.0)).norm() < 1e-15));
        let wp = vec![c(0.6694, 0.0), c(0.7654, -0.2793), c(0.7654, 0.2793)];
        assert!(max_match_err(&h.poles, &wp) < 1e-4);
        assert!((h.eval(c(-1.0, 0.0)).norm() - 1.5).abs() < 1e-9);
        assert_eq!(
            h.poles[2].im, 0.0,
            "odd order: the real pole is exactly real"
        );
    }

    #[test]
    fn opt1_and_opt3_order3_osr64() {
        let h = synthesize_ntf(3, 64.0, 1, 1.5, 0.0).unwrap();
        let wz = vec![c(1.0, 0.0), c(0.9993, -0.0380), c(0.9993, 0.0380)];
        let wp = vec![c(0.6692, 0.0), c(0.7652, -0.2795), c(0.7652, 0.2795)];
        assert!(max_match_err(&h.zeros, &wz) < 1e-4);
        assert!(max_match_err(&h.poles, &wp) < 1e-4);
        let h = synthesize_ntf(3, 64.0, 3, 1.5, 0.0).unwrap();
        let wz = vec![c(1.0, 0.0), c(0.9993, -0.0382), c(0.9993, 0.0382)];
        assert!(max_match_err(&h.zeros, &wz) < 1e-4);
        assert!(max_match_err(&h.poles, &wp) < 1e-4);
    }

    #[test]
    fn all_orders_and_opts_meet_hinf() {
        for order in 1..=MAX_ORDER {
            for opt in 0..=3 {
                for &osr in &[4.0, 32.0, 1000.0] {
                    let h = synthesize_ntf(order, osr, opt, 1.5, 0.0)
                        .unwrap_or_else(|e| panic!("{order} {opt} {osr}: {e}"));
                    assert_eq!(h.zeros.len(), order);
                    assert_eq!(h.poles.len(), order);
                    assert!(h.poles.iter().all(|p| p.norm() < 1.0));
                    assert!(h.zeros.iter().all(|z| (z.norm() - 1.0).abs() < 1e-12));
                    // opt 3 returns the poles fitted to the previous round's zeros (as DELSIG);
                    // at low OSR the zeros still move in the last round.
                    let g = h.eval(c(-1.0, 0.0)).norm();
                    // Orders 7–8 stop on DELSIG's |Δx| < 1e-10 test before |f| < 1e-10 (x is
                    // small there), leaving up to ~1e-6.
                    let tol = if opt == 3 && osr < 100.0 { 1e-3 } else { 2e-6 };
                    assert!((g - 1.5).abs() < tol, "{order} {opt} {osr}: |H(-1)| = {g}");
                    let (b, a) = h.to_ba();
                    assert_eq!((b[0], a[0]), (1.0, 1.0));
                }
            }
        }
    }

    #[test]
    fn opt2_has_band_centre_zero() {
        for order in 1..=MAX_ORDER {
            let h = synthesize_ntf(order, 64.0, 2, 1.5, 0.0).unwrap();
            assert!(h.zeros.iter().any(|z| *z == c(1.0, 0.0)), "order {order}");
        }
    }

    #[test]
    fn unreachable_hinf_gives_fir() {
        let h = synthesize_ntf(2, 64.0, 0, 4.0, 0.0).unwrap();
        assert!(h.poles.iter().all(|p| p.norm() == 0.0));
    }

    #[test]
    fn invalid_parameters_are_errors_naming_them() {
        let cases: [(usize, f64, i32, f64, f64, &str); 10] = [
            (0, 64.0, 0, 1.5, 0.0, "order"),
            (9, 64.0, 0, 1.5, 0.0, "order"),
            (4, 0.0, 0, 1.5, 0.0, "osr"),
            (4, -1.0, 0, 1.5, 0.0, "osr"),
            (4, f64::NAN, 0, 1.5, 0.0, "osr"),
            (4, 64.0, 4, 1.5, 0.0, "opt"),
            (4, 64.0, 0, 1.0, 0.0, "h_inf"),
            (4, 64.0, 0, f64::INFINITY, 0.0, "h_inf"),
            (4, 64.0, 0, 1.5, 0.1, "f0"),
            (4, 64.0, 0, 1.5, f64::NAN, "f0"),
        ];
        for (order, osr, opt, h, f0, name) in cases {
            let e = synthesize_ntf(order, osr, opt, h, f0).unwrap_err();
            assert!(e.starts_with(name), "{e}");
        }
        assert_eq!(
            synthesize_ntf(9, 1000.0, 3, 1.5, 0.0).unwrap_err(),
            "order: must be between 1 and 8, got 9"
        );
    }

    /// Timing: `cargo test --release --lib -- --ignored --nocapture bench_synthesize`. Every
    /// call must give the same NTF, at its H∞ bound, and take less than pydsm's
    /// synthesizeNTF(4, …), 1.2 ms (pydsm on this machine), in the fastest of 10 batches of 10 (the least
    /// disturbed by other jobs on a shared machine; ~0.6 ms here).
    #[test]
    #[ignore]
    fn bench_synthesize() {
        let reference = synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap().to_ba();
        let peak = crate::noise::peak_gain(&reference.0, &reference.1).0;
        assert!((peak - 1.5).abs() <= 1e-6, "peak gain {peak}");
        let mut batches = Vec::new();
        let mut designs = Vec::new();
        for _ in 0..10 {
            let t0 = std::time::Instant::now();
            for _ in 0..10 {
                designs.push(std::hint::black_box(
                    synthesize_ntf(4, 1000.0, 3, 1.5, 0.0).unwrap(),
                ));
            }
            batches.push(t0.elapsed().as_secs_f64() * 1e3 / 10.0);
        }
        batches.sort_by(f64::total_cmp);
        let ms = batches[0];
        eprintln!(
            "synthesize_ntf(4, 1000, 3, 1.5): {ms:.3} ms (fastest of 10 batches of 10; median {:.3} ms)",
            batches[5]
        );
        assert!(
            designs.iter().all(|d| d.to_ba() == reference),
            "synthesize_ntf is not deterministic"
        );
        assert!(
            ms < 1.2,
            "{ms:.3} ms per design, slower than pydsm's 1.2 ms"
        );
    }

    #[test]
    fn ds_optzeros_layout() {
        let z = ds_optzeros(4, 1).unwrap();
        assert!((z[0] - 0.3399810435848563).abs() < 1e-12 && z[1] == -z[0]);
        assert!((z[2] - 0.8611363115940526).abs() < 1e-12);
        let z = ds_optzeros(3, 1).unwrap();
        assert_eq!(z[0], 0.0);
        assert!(ds_optzeros(9, 1).is_none());
        // opt = 0: all n zeros at DC (a lone one and pairs, as the others).
        for n in 1..=MAX_ORDER {
            assert_eq!(ds_optzeros(n, 0), Some(vec![0.0; n]), "n = {n}");
        }
        assert!(ds_optzeros(0, 0).is_none() && ds_optzeros(3, 3).is_none());
    }

    /// The distance from x to the nearest root of Legendre's P_n, to first order: the Newton
    /// step P_n/P_n', by the recurrence (k+1)·P_{k+1} = (2k+1)·x·P_k − k·P_{k−1} and
    /// (x² − 1)·P_n' = n·(x·P_n − P_{n−1}).
    fn legendre_root_distance(n: usize, x: f64) -> f64 {
        let (mut p0, mut p1) = (1.0, x);
        for k in 1..n {
            let k = k as f64;
            (p0, p1) = (p1, ((2.0 * k + 1.0) * x * p1 - k * p0) / (k + 1.0));
        }
        let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
        (p1 / dp).abs()
    }

    #[test]
    fn optimal_zeros_are_the_gauss_legendre_nodes() {
        // Minimizing ∫₋₁¹ Π(x − zᵢ)² dx puts the zeros at the roots of P_n: every one of the
        // n zeros, exactly for n ≤ 5 (closed forms); DELSIG's 8-digit tables for n ≥ 6, which
        // the port keeps as they are, are within 3·10⁻⁶ (n = 8: 0.18343709 for 0.1834346425).
        for n in 1..=MAX_ORDER {
            let z = ds_optzeros(n, 1).unwrap();
            assert_eq!(z.len(), n);
            let tol = if n >= 6 { 3e-6 } else { 1e-14 };
            for &x in &z {
                let d = legendre_root_distance(n, x);
                assert!(d < tol, "n = {n}: {x} is {d} from a root of P_n");
            }
            // n distinct roots: P_n has no others
            let mut sorted = z.clone();
            sorted.sort_by(f64::total_cmp);
            assert!(
                sorted.windows(2).all(|w| w[1] - w[0] > 0.1),
                "n = {n}: {sorted:?}"
            );
        }
    }

    #[test]
    fn even_orders_with_zeros_at_band_centre_keep_a_double_zero_at_dc() {
        // opt = 2: DELSIG's variant of the optimal zeros with a pair at DC for even n; opt = 1
        // puts none there. Order 4 at OSR 32: z = 1 twice, then e^{±j·√(5/7)·π/32}.
        let at_dc = |h: &Zpk| {
            h.zeros
                .iter()
                .filter(|z| (*z - C64::new(1.0, 0.0)).norm() < 1e-12)
                .count()
        };
        for order in [2, 4, 6, 8] {
            let band_centre = synthesize_ntf(order, 32.0, 2, 1.5, 0.0).unwrap();
            let optimal = synthesize_ntf(order, 32.0, 1, 1.5, 0.0).unwrap();
            assert_eq!(at_dc(&band_centre), 2, "order {order}");
            assert_eq!(at_dc(&optimal), 0, "order {order}");
        }
        let h = synthesize_ntf(4, 32.0, 2, 1.5, 0.0).unwrap();
        let theta = (5.0f64 / 7.0).sqrt() * PI / 32.0;
        assert!(h
            .zeros
            .iter()
            .any(|z| (z.arg() - theta).abs() < 1e-12 && (z.norm() - 1.0).abs() < 1e-12));
    }

    /// DELSIG's poles as pydsm (its Python port) computes them, pydsm.delsig.synthesizeNTF
    /// printed to 15 decimals: (order, OSR, opt, H_inf) → the poles, conjugates by increasing
    /// real part.
    type Design = (usize, f64, i32, f64);
    /// (re, im) of a pole in the upper half plane (its conjugate implied).
    type Poles = &'static [(f64, f64)];
    const DELSIG_POLES: [(Design, Poles); 4] = [
        (
            (5, 32.0, 1, 1.5),
            &[
                (0.777767075773049, 0.0),
                (0.806556961971758, 0.119822708636247),
                (0.898070982508739, 0.219819386607894),
            ],
        ),
        (
            (4, 64.0, 0, 1.5),
            &[
                (0.746276461128257, 0.088038047000539),
                (0.850960373421146, 0.250879119771926),
            ],
        ),
        (
            (3, 16.0, 2, 2.0),
            &[
                (0.507087154927278, 0.0),
                (0.576153167474171, 0.393126631927876),
            ],
        ),
        // H_inf near 2^3: the pole parameter grows past 10, where m − √(m² − 1) leaves the
        // unit circle for two of the poles and is reflected back.
        (
            (3, 8.0, 0, 7.9),
            &[
                (0.071976281308299, 0.0),
                (-0.031676199950055, 0.083748366237176),
            ],
        ),
    ];

    #[test]
    fn the_poles_are_delsigs() {
        // The secant iteration on the Butterworth-like pole parameter follows DELSIG step for
        // step; each pole (with its conjugate) within 1e-12 of pydsm's.
        for ((order, osr, opt, h_inf), expected) in DELSIG_POLES {
            let h = synthesize_ntf(order, osr, opt, h_inf, 0.0).unwrap();
            assert_eq!(h.poles.len(), order);
            for &(re, im) in expected {
                for p in [C64::new(re, im), C64::new(re, -im)] {
                    let d = h
                        .poles
                        .iter()
                        .map(|q| (q - p).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        d < 1e-12,
                        "{order}/{osr}/{opt}: {p} is {d} from the nearest pole"
                    );
                }
            }
        }
    }

    #[test]
    fn a_pole_iteration_that_does_not_converge_is_refused_naming_h_inf() {
        // Order 6 with H_inf barely above 1: the secant iteration is still 0.29 off after its
        // 100 steps (DELSIG warns and keeps those poles, which miss the asked H_inf).
        let e = synthesize_ntf(6, 32.0, 0, 1.01, 0.0).unwrap_err();
        assert!(
            e.starts_with("h_inf: pole iteration for H_inf = 1.01 did not converge in 100 steps"),
            "{e}"
        );
        // Near enough to converge, the same order is designed.
        assert!(synthesize_ntf(6, 32.0, 0, 1.2, 0.0).is_ok());
    }

    #[test]
    fn zeros_spread_past_h_inf_name_the_osr_and_their_reach() {
        // At OSR 1 the band is [0, π]: order 4's optimal zeros e^{±j·0.34π}, e^{±j·0.86π}
        // leave |NTF(−1)| at most ∏|1 + zᵢ| (poles at 0) ≈ 0.55, below H_inf = 1.5.
        let zeros: Vec<C64> = ds_optzeros(4, 1)
            .unwrap()
            .iter()
            .map(|x| C64::from_polar(1.0, x * PI))
            .collect();
        let reach: f64 = zeros.iter().map(|z| (1.0 + z).norm()).product();
        assert!(reach < 1.5);
        let e = synthesize_ntf(4, 1.0, 1, 1.5, 0.0).unwrap_err();
        assert!(e.starts_with("osr: too low for order 4"), "{e}");
        assert!(
            e.contains(&format!("at most {reach:.4} whatever the poles")),
            "{e}"
        );
        // Reachable at OSR 8 with the same order and bound.
        assert!(synthesize_ntf(4, 8.0, 1, 1.5, 0.0).is_ok());
    }

    #[test]
    fn rms_gain_of_a_differentiator_is_the_closed_form() {
        // |1 − e^{−j2πf}|² = 4·sin²(πf): over f = 0.1, 0.175, 0.25 the RMS of those.
        let h = Zpk {
            zeros: vec![C64::new(1.0, 0.0)],
            poles: vec![C64::new(0.0, 0.0)],
        };
        let closed = |fs: &[f64]| {
            let s: f64 = fs.iter().map(|f| 4.0 * (PI * f).sin().powi(2)).sum();
            (s / fs.len() as f64).sqrt()
        };
        let g = rms_gain(&h, 0.1, 0.25, 3);
        assert!((g - closed(&[0.1, 0.175, 0.25])).abs() < 1e-14, "{g}");
        // one point: f1 alone
        assert!((rms_gain(&h, 0.1, 0.25, 1) - closed(&[0.1])).abs() < 1e-14);
    }
}
