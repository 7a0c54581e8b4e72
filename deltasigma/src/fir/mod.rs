//! The paper's motor-aware FIR NTF: minimize bᵀQb over b = [1, b₁ … b_m] subject to
//! ‖B‖∞ ≤ h_inf, with Q Toeplitz from q_k = (1/π)∫₀^π |Ŷ|² cos(kω) dω (exact, by a
//! Lyapunov equation: [`weighted_autocorrelation`]). The H∞ bound is imposed exactly, not on
//! a grid: the design is the optimum of the semi-infinite convex program
//!   minimize f(b) = bᵀQ̃b  s.t.  g(b, ω) = |B(e^{jω})|² − γ² ≤ 0 for all ω ∈ [0, π]
//! (Q̃ = Q/q₀, γ = h_inf), the program that the KYP (bounded-real) LMI of size m+2 also
//! solves exactly. That LMI costs Clarabel a dense (m+2)(m+3)/2-square PSD block in every
//! KKT factorization (0.5–1.2 s at order 32, 50–100 s at 64), so it is solved only by the
//! tests of `fir-sdp-crosscheck/`, which compare it with this design; the same optimum is
//! computed here in three steps, ~1 ms at order 8, ~6 ms at 32, ~35 ms at 64:
//!
//! 1. Relaxation (exchange, cutting planes; `relaxation`): on a finite frequency set Ω
//!    the constraint is one second-order cone per frequency, a small SOCP for Clarabel. Ω
//!    starts as the uniform grid of 2m+3 points. Each relaxation's optimum is a lower bound
//!    of the design's; the violating local maxima of |B| (`maxima`) are added to Ω for the
//!    next round.
//! 2. Polish (local reduction; `kkt`): at the optimum the constraint is active at finitely
//!    many local maxima ω_j of |B| with multipliers λ_j ≥ 0 (KKT conditions of the
//!    semi-infinite program), a square system in (b₁…b_m, λ_j, ω_j): 2Q̃b + Σ_j λ_j
//!    ∇_b g(b, ω_j) = 0 (rows 1..m), g(b, ω_j) = 0, ∂g/∂ω(b, ω_j) = 0. Newton's method from
//!    a relaxation's b and its near-active maxima converges quadratically (5–6 steps to
//!    rounding); it is globalized (ω trust region, backtracking on ‖F‖) for nearly
//!    degenerate designs. Maxima with λ_j < 0 are dropped; if the Newton point violates
//!    other maxima (or an ω_j is not a maximum), the active set is rebuilt from the maxima
//!    touching γ and Newton rerun.
//! 3. Certificate (`certificate`): accepted only with all λ_j ≥ 0 (to rounding), each ω_j
//!    a local maximum, exact peak gain ([`peak_gain`]) ≤ γ(1 + 1e-12), and a duality gap ≤
//!    1e-9: for λ ≥ 0 the Lagrangian dual d(λ) = min_{b₀=1} bᵀ(Q̃ + Σλ_j C(ω_j))b − γ²Σλ_j
//!    (C(ω)_kl = cos((k−l)ω), so that bᵀC(ω)b = |B(e^{jω})|²) is a lower bound of the
//!    optimum (weak duality), so f(b) − d(λ) bounds the suboptimality of b. Observed over
//!    5000 designs (orders 1–64, slips 1e-4–10, h_inf 1.001–5): gap ≤ 3e-14 relative,
//!    |peak − h_inf| ≤ 2e-15.
//!
//! The polish is tried after every relaxation whose violation is ≤ `NEWTON_START`; the
//! first one (2m+3 frequencies) suffices for the paper's designs. If it cannot be
//! certified, the exchange continues until the violation is ≤ `EXCHANGE_TOL` (fallback,
//! linear convergence); that b is made feasible by the convex combination
//! (1 − t)b + t·[1, 0, …] (|B| ≤ (1−t)·peak + t ≤ γ), and its suboptimality is bounded by
//! Clarabel's gap (~1e-8). Violations are measured relative to h_inf − 1 (|B| ≡ 1 for
//! b = [1, 0, …]). Deterministic; bounded by `MAX_ROUNDS` relaxations, Clarabel's
//! iteration limit, 80 Newton steps and [`TIME_LIMIT_S`]. Known limit: for h_inf − 1
//! ≲ 1e-5 at orders ≳ 20 (no noise shaping left) the relaxations are not accurate enough
//! relative to h_inf − 1 and the design may end in an `h_inf:` error.
//!
//! A signal-band zero (NTF(e^{±jω₀}) = 0) is a change of variables b = T·c (`basis`); the
//! three steps run over c unchanged.

mod basis;
mod certificate;
mod kkt;
mod maxima;
mod relaxation;
#[cfg(test)]
mod tests;

use crate::noise::{peak_gain, weighted_autocorrelation};
use basis::Basis;
use certificate::{polish_kkt, Certified};
use drive_math::{admittance, bilinear, ElectricalParams, Rational};
use kkt::{objective_of, KktProblem};
use maxima::local_maxima;
use relaxation::{Relaxation, OBJECTIVE_SCALE};
use std::f64::consts::PI;
use std::time::Instant;

/// Largest FIR order accepted by [`synthesize_motor_fir`].
pub const MAX_FIR_ORDER: usize = 64;

/// Wall-clock bound on one design (order 64 takes ~35 ms on the 2-core reference machine,
/// the slowest design seen 0.6 s).
pub const TIME_LIMIT_S: f64 = 30.0;

/// Relaxation violation (max|B| − h_inf)/(h_inf − 1) up to which the polish is tried (the
/// first relaxation, on 2m+3 frequencies, gives ~1e-3 at h_inf = 1.5).
const NEWTON_START: f64 = 0.5;

/// Local maxima of a relaxation's |B| above h_inf − ACTIVE_TOL·(h_inf − 1) are the initial
/// active set of the polish.
const ACTIVE_TOL: f64 = 1e-3;

/// Violation (relative to h_inf − 1) at which the exchange alone stops (fallback when no
/// polish is certified); the remaining excess is removed by the convex combination with
/// [1, 0, …].
const EXCHANGE_TOL: f64 = 1e-9;

/// Largest number of relaxations (SOCPs) of one design (one or two for h_inf ≥ 1.001).
const MAX_ROUNDS: usize = 40;

/// Ŷ(z): the motor admittance of eq. (2) at `slip`, bilinear-discretized at `fs`.
pub fn fir_weight(p: &ElectricalParams, slip: f64, fs: f64) -> Rational {
    bilinear(&admittance(p, slip), fs)
}

/// Report of one design (diagnostics).
#[derive(Clone, Debug)]
pub struct DesignReport {
    /// bᵀQb/q₀ of the returned b.
    pub objective: f64,
    /// A lower bound of the exact optimum of bᵀQb/q₀: the dual bound d(λ) of the polish, or
    /// the last relaxation's dual objective (fallback).
    pub lower_bound: f64,
    /// Exact peak gain of the returned b ([`peak_gain`]).
    pub peak: f64,
    /// Relaxations solved.
    pub rounds: usize,
    /// Clarabel iterations summed over the relaxations.
    pub solver_iterations: u32,
    /// Newton steps of the polish (0 in the fallback).
    pub newton_iterations: usize,
    /// Frequencies of the last relaxation.
    pub frequencies: usize,
    /// Active frequencies ω_j of the polished design, multipliers λ_j (empty in the
    /// fallback).
    pub active: Vec<(f64, f64)>,
    /// Whether the design was certified by the polish (else: exchange fallback).
    pub polished: bool,
}

/// The motor-aware FIR NTF of the paper: b = [1, b₁ … b_order] minimizing bᵀQb (the noise
/// gain through Ŷ, see [`crate::noise::noise_gain`]) subject to ‖B‖∞ ≤ h_inf, exactly (see
/// the module documentation).
///
/// Errors (message starts with the parameter name): `fir_order: …` if order is 0 or >
/// [`MAX_FIR_ORDER`], or if the design does not converge within `MAX_ROUNDS` relaxations
/// or [`TIME_LIMIT_S`]; `h_inf: …` if h_inf is not finite or ≤ 1 (b₀ = 1 forces ‖B‖∞ ≥ 1),
/// if the solver fails, or if the returned NTF's exact peak gain exceeds h_inf + 1e-9;
/// `design_slip: …` if Ŷ is not a finite stable transfer function.
pub fn synthesize_motor_fir(y: &Rational, order: usize, h_inf: f64) -> Result<Vec<f64>, String> {
    design_motor_fir(y, order, h_inf, true).map(|(b, _)| b)
}

/// [`synthesize_motor_fir`] with the report of the design: its objective, the lower bound
/// that certifies it, the active maxima and the work done.
pub fn synthesize_motor_fir_with_report(
    y: &Rational,
    order: usize,
    h_inf: f64,
) -> Result<(Vec<f64>, DesignReport), String> {
    design_motor_fir(y, order, h_inf, true)
}

/// [`synthesize_motor_fir`] constrained to NTF(e^{±jω₀}) = 0 (a zero pair on the unit
/// circle at ω₀ radians per sample, in the signal band): still the minimum of bᵀQb under
/// that constraint and ‖B‖∞ ≤ h_inf, certified the same way (see the `basis` module).
/// Needs order ≥ 3 (the basis refuses fewer, the design more than [`MAX_FIR_ORDER`]).
pub fn synthesize_motor_fir_with_zero(
    y: &Rational,
    order: usize,
    h_inf: f64,
    w0: f64,
) -> Result<Vec<f64>, String> {
    let basis = Basis::band_zero(order, w0)?;
    design_in(y, order, h_inf, true, &basis).map(|(b, _)| b)
}

/// [`synthesize_motor_fir`] with its report; `polish = false` forces the exchange fallback
/// (tests).
pub(crate) fn design_motor_fir(
    y: &Rational,
    order: usize,
    h_inf: f64,
    polish: bool,
) -> Result<(Vec<f64>, DesignReport), String> {
    design_in(y, order, h_inf, polish, &Basis::Identity)
}

/// The design over the coefficient space `basis`.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN peak gain is refused
pub(crate) fn design_in(
    y: &Rational,
    order: usize,
    h_inf: f64,
    polish: bool,
    basis: &Basis,
) -> Result<(Vec<f64>, DesignReport), String> {
    if order == 0 || order > MAX_FIR_ORDER {
        return Err(format!(
            "fir_order: must be in [1, {MAX_FIR_ORDER}], got {order}"
        ));
    }
    if !h_inf.is_finite() || h_inf <= 1.0 {
        return Err(format!(
            "h_inf: must be a finite number > 1 (b[0] = 1 forces max|NTF| ≥ 1), got {h_inf}"
        ));
    }
    let q = weighted_autocorrelation(y, order);
    if q.iter().any(|v| !v.is_finite()) || q[0] <= 0.0 {
        return Err(
            "design_slip: the motor weight Ŷ(z) is not a finite, stable, nonzero transfer function"
                .to_string(),
        );
    }
    let qn: Vec<f64> = q.iter().map(|v| v / q[0]).collect();
    let (b, report) = design_exchange(&qn, basis, h_inf, polish)?;
    if b.len() != order + 1 || b[0] != 1.0 || b.iter().any(|v| !v.is_finite()) {
        return Err("h_inf: motor FIR design returned invalid coefficients".to_string());
    }
    if !(report.peak <= h_inf + 1e-9) {
        return Err(format!(
            "h_inf: designed FIR NTF has max|NTF| = {} > h_inf = {h_inf} (+1e-9)",
            report.peak
        ));
    }
    Ok((b, report))
}

/// The error of a design that ran out of [`TIME_LIMIT_S`].
fn timeout_error(m: usize, h_inf: f64) -> String {
    format!("fir_order: motor FIR design of order {m} (h_inf = {h_inf}) did not finish within {TIME_LIMIT_S} s")
}

/// The work of the exchange so far, for the report.
#[derive(Clone, Copy)]
struct Progress {
    rounds: usize,
    solver_iterations: u32,
    frequencies: usize,
}

/// Steps 1–3 of the module documentation for normalized weights qn (qn[0] = 1).
fn design_exchange(
    qn: &[f64],
    basis: &Basis,
    h_inf: f64,
    polish: bool,
) -> Result<(Vec<f64>, DesignReport), String> {
    let start = Instant::now();
    let m = qn.len() - 1;
    let qs: Vec<f64> = qn.iter().map(|v| OBJECTIVE_SCALE * v).collect();
    let n0 = 2 * (m + 1);
    let mut ws: Vec<f64> = (0..=n0).map(|i| PI * i as f64 / n0 as f64).collect();
    let mut iterations = 0;
    let room = h_inf - 1.0;
    for round in 1..=MAX_ROUNDS {
        let remaining = TIME_LIMIT_S - start.elapsed().as_secs_f64();
        if remaining <= 0.0 {
            return Err(timeout_error(m, h_inf));
        }
        let relaxed = relaxation::solve(&qs, basis, h_inf, &ws, remaining)?;
        iterations += relaxed.iterations;
        let progress = Progress {
            rounds: round,
            solver_iterations: iterations,
            frequencies: ws.len(),
        };
        // Violations are measured relative to the room h_inf − 1 (|B| ≡ 1 for b = [1, 0, …]).
        let near = local_maxima(&relaxed.b, h_inf - ACTIVE_TOL * room);
        let viol = near
            .iter()
            .map(|x| (x.0 - h_inf) / room)
            .fold(0.0, f64::max);
        // Step 2: polish (also from an inaccurate relaxation: the result is certified).
        if polish && viol <= NEWTON_START {
            let act: Vec<f64> = near.iter().map(|x| x.1).collect();
            let problem = KktProblem {
                qn,
                basis,
                gamma: h_inf,
            };
            if let Some(c) = polish_kkt(&problem, &relaxed.c, act) {
                return Ok(polished(qn, c, progress));
            }
        }
        // Fallback exit: an accurate relaxation feasible to EXCHANGE_TOL.
        if relaxed.accurate && viol <= EXCHANGE_TOL {
            return fallback(qn, basis, h_inf, relaxed, progress);
        }
        // Step 1: add the violating maxima (cuts, also from an inaccurate relaxation).
        if add_cuts(&mut ws, &near, h_inf + EXCHANGE_TOL * room) == 0 {
            return Err(format!(
                "h_inf: motor FIR design failed (solver status {:?} after {} iterations, exchange round {round}, order {m}; h_inf − 1 = {room:.1e} may be too small for this order)",
                relaxed.status, relaxed.iterations
            ));
        }
    }
    Err(format!("fir_order: motor FIR design of order {m} (h_inf = {h_inf}) did not converge in {MAX_ROUNDS} exchange rounds"))
}

/// The certified design and its report.
fn polished(qn: &[f64], c: Certified, progress: Progress) -> (Vec<f64>, DesignReport) {
    let objective = objective_of(&c.point.b, qn);
    let report = DesignReport {
        objective,
        lower_bound: c.dual_bound,
        peak: c.peak,
        rounds: progress.rounds,
        solver_iterations: progress.solver_iterations,
        newton_iterations: c.newton_iterations,
        frequencies: progress.frequencies,
        active: c
            .point
            .w
            .iter()
            .copied()
            .zip(c.point.lambda.iter().copied())
            .collect(),
        polished: true,
    };
    (c.point.b, report)
}

/// The exchange's own design from an accurate relaxation feasible to EXCHANGE_TOL: its b,
/// pulled towards [1, 0, …] until the exact peak gain is h_inf; its lower bound is the
/// relaxation's.
fn fallback(
    qn: &[f64],
    basis: &Basis,
    h_inf: f64,
    relaxed: Relaxation,
    progress: Progress,
) -> Result<(Vec<f64>, DesignReport), String> {
    let mut b = relaxed.b;
    let (mut peak, _) = peak_gain(&b, &[1.0]);
    if peak > h_inf && !matches!(basis, Basis::Identity) {
        // b = [1, 0, …], the interior point below, is not in the band-zero space.
        return Err(format!(
            "h_inf: motor FIR design with the band zero could not be certified (peak {peak} > h_inf {h_inf} after {} relaxations)",
            progress.rounds
        ));
    }
    if peak > h_inf {
        let t = (peak - h_inf) / (peak - 1.0);
        for (k, v) in b.iter_mut().enumerate() {
            *v = if k == 0 { 1.0 } else { (1.0 - t) * *v };
        }
        peak = peak_gain(&b, &[1.0]).0;
    }
    let objective = objective_of(&b, qn);
    let report = DesignReport {
        objective,
        lower_bound: relaxed.bound,
        peak,
        rounds: progress.rounds,
        solver_iterations: progress.solver_iterations,
        newton_iterations: 0,
        frequencies: progress.frequencies,
        active: Vec::new(),
        polished: false,
    };
    Ok((b, report))
}

/// Inserts into the sorted frequency set `ws` the maxima (|B|, ω) of `near` above
/// `threshold` that it does not hold yet (to 1e-14); returns how many.
fn add_cuts(ws: &mut Vec<f64>, near: &[(f64, f64)], threshold: f64) -> usize {
    let mut added = 0;
    for &(v, w) in near {
        if v > threshold {
            let pos = ws.partition_point(|&x| x < w);
            let dup = [pos.wrapping_sub(1), pos]
                .iter()
                .any(|&j| j < ws.len() && (ws[j] - w).abs() <= 1e-14);
            if !dup {
                ws.insert(pos, w);
                added += 1;
            }
        }
    }
    added
}
