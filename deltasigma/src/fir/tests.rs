//! The design end to end: the paper's Table I, unusual and bad inputs, optimality against
//! an independent SOCP lower bound (a dense grid plus refined maxima, epigraph form), the
//! certificate over a sweep, the exchange fallback, timings.

use super::relaxation::{run_clarabel, ConicProblem, Relaxation, Solved};
use super::*;
use crate::noise::{noise_gain, predicted_snr_db};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, SolverStatus, SupportedConeT};
use std::f64::consts::PI;
use std::time::Instant;

const FS: f64 = 1e5;

fn yhat(slip: f64) -> Rational {
    fir_weight(&ElectricalParams::default(), slip, FS)
}

/// |Y(j2πf)| of the continuous-time admittance.
fn y_abs_ct(slip: f64, f: f64) -> f64 {
    let ct = admittance(&ElectricalParams::default(), slip);
    let w = 2.0 * PI * f;
    let eval = |c: &[f64]| {
        let (mut re, mut im) = (0.0f64, 0.0f64);
        for &x in c {
            let (nr, ni) = (-im * w, re * w);
            re = nr + x;
            im = ni;
        }
        (re * re + im * im).sqrt()
    };
    eval(&ct.num) / eval(&ct.den)
}

fn objective(b: &[f64], q: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..b.len() {
        for j in 0..b.len() {
            s += b[i] * b[j] * q[i.abs_diff(j)];
        }
    }
    s
}

#[test]
fn table_one_rows_2_to_4() {
    let slips = [0.043, 0.2, 0.6];
    let paper = [
        [29.60, 33.98, 39.39],
        [29.50, 34.11, 39.64],
        [29.45, 34.09, 39.67],
    ];
    let mut worst: f64 = 0.0;
    for (r, &ds) in slips.iter().enumerate() {
        let b = synthesize_motor_fir(&yhat(ds), 8, 1.5).unwrap();
        for (c, &es) in slips.iter().enumerate() {
            let g = noise_gain(&b, &[1.0], &yhat(es));
            let snr = predicted_snr_db(190.0, y_abs_ct(es, 50.0), 640.0, g) + 10.0 * 2f64.log10();
            let d = snr - paper[r][c];
            println!(
                "design σ={ds:<5} eval σ={es:<5}: {snr:.3} dB (paper {:.2}, diff {d:+.3})",
                paper[r][c]
            );
            worst = worst.max(d.abs());
        }
    }
    assert!(worst <= 0.05, "worst Table I deviation {worst} dB");
}

/// Odd but legal inputs: each must give a valid NTF (no error, no panic).
#[test]
fn robustness_on_unusual_inputs() {
    for &(slip, m, h) in &[
        (0.2, 1usize, 1.5),
        (0.2, 2, 1.01),
        (0.2, 8, 1.0001),
        (0.2, 8, 4.0),
        (0.2, 8, 1e3),
        (1e-4, 8, 1.5),
        (1.0, 8, 1.5),
        (5.0, 8, 1.5),
    ] {
        let b = synthesize_motor_fir(&yhat(slip), m, h)
            .unwrap_or_else(|e| panic!("σ={slip} m={m} h_inf={h}: a legal design failed: {e}"));
        assert_eq!(b.len(), m + 1);
        assert_eq!(b[0], 1.0);
        let pk = peak_gain(&b, &[1.0]).0;
        assert!(pk <= h + 1e-6, "σ={slip} m={m} h={h}: peak {pk}");
        println!("σ={slip} m={m} h_inf={h}: ok, peak {pk:.9}");
    }
}

#[test]
fn bad_input_is_an_error_naming_the_parameter() {
    let y = yhat(0.2);
    for h in [1.0, 0.5, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            synthesize_motor_fir(&y, 8, h)
                .unwrap_err()
                .starts_with("h_inf:"),
            "{h}"
        );
    }
    for o in [0, 65, 1000] {
        assert!(synthesize_motor_fir(&y, o, 1.5)
            .unwrap_err()
            .starts_with("fir_order:"));
    }
    let w0 = 2.0 * PI * 50.0 / FS;
    for o in [0, 2, 65] {
        let e = synthesize_motor_fir_with_zero(&y, o, 1.5, w0).unwrap_err();
        assert!(e.starts_with("fir_order:"), "{o}: {e}");
    }
    synthesize_motor_fir_with_zero(&y, MAX_FIR_ORDER, 1.5, w0)
        .unwrap_or_else(|e| panic!("order {MAX_FIR_ORDER} with the band zero: {e}"));
    let bad = Rational {
        num: vec![1.0],
        den: vec![1.0, -1.2],
    };
    assert!(synthesize_motor_fir(&bad, 8, 1.5)
        .unwrap_err()
        .starts_with("design_slip:"));
    let nan = Rational {
        num: vec![f64::NAN],
        den: vec![1.0],
    };
    assert!(synthesize_motor_fir(&nan, 8, 1.5).is_err());
    // Barely above 1 is feasible (b ≈ [1, 0, …]) and must not fail or panic.
    let b =
        synthesize_motor_fir(&y, 8, 1.0 + 1e-6).unwrap_or_else(|e| panic!("h_inf = 1 + 1e-6: {e}"));
    assert!(peak_gain(&b, &[1.0]).0 <= 1.0 + 2e-6);
}

/// |B(e^{jω})| of an FIR b.
fn fir_abs(b: &[f64], w: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (k, &c) in b.iter().enumerate() {
        re += c * (k as f64 * w).cos();
        im -= c * (k as f64 * w).sin();
    }
    f64::hypot(re, im)
}

/// All local maxima of |B| on [0, π] above `floor`, found independently of the production
/// code's Newton refinement (grid + golden section).
fn reference_local_maxima(b: &[f64], floor: f64) -> Vec<(f64, f64)> {
    let n = 1 << 14;
    let h = PI / n as f64;
    let v: Vec<f64> = (0..=n).map(|i| fir_abs(b, i as f64 * h)).collect();
    let mut out = Vec::new();
    for i in 0..=n {
        let l = if i == 0 { -1.0 } else { v[i - 1] };
        let r = if i == n { -1.0 } else { v[i + 1] };
        if v[i] >= l && v[i] >= r && v[i] > floor {
            let (mut lo, mut hi) = ((i.max(1) - 1) as f64 * h, ((i + 1).min(n)) as f64 * h);
            for _ in 0..100 {
                let m1 = lo + (hi - lo) * 0.381966;
                let m2 = hi - (hi - lo) * 0.381966;
                if fir_abs(b, m1) >= fir_abs(b, m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            let mut w = 0.5 * (lo + hi);
            for e in [0.0, PI] {
                if fir_abs(b, e) >= fir_abs(b, w) && (e - w).abs() <= 2.0 * h {
                    w = e;
                }
            }
            out.push((fir_abs(b, w), w));
        }
    }
    out
}

/// Clarabel settings of the independent SOCP lower bound (tightened further where used).
fn lower_bound_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 100,
        time_limit: 300.0,
        presolve_enable: false,
        ..DefaultSettings::default()
    }
}

/// The relaxation of the design with |B(e^{jω})| ≤ γ imposed only at the frequencies
/// `ws` (an SOCP: 3-dimensional cones on (γ, Re B, Im B)). Its optimum is a lower bound
/// of the exact (semi-infinite) problem for any set ws. For conditioning, the objective
/// is written as an epigraph, minimize t with ‖Lᵀb‖ ≤ t, Q̃ = LLᵀ (Cholesky), rather than
/// through P; b₀ is fixed to 1 by a zero cone. Returns (b, report with obj = t²·…).
fn socp_relaxation(qn: &[f64], gamma: f64, ws: &[f64]) -> (Vec<f64>, Solved) {
    let m = qn.len() - 1;
    let nb = m + 1;
    let nvar = nb + 1; // b, t
    let qm = nalgebra::DMatrix::from_fn(nb, nb, |i, j| qn[i.abs_diff(j)]);
    let l = qm.cholesky().expect("Q̃ positive definite").l();
    let tscale = 100.0; // Clarabel's relative gap needs |cost| ≥ 1
    let p = CscMatrix::zeros((nvar, nvar));
    let mut qv = vec![0.0; nvar];
    qv[nb] = tscale;
    // Rows: 0 zero cone; 1..=nb+1 SOC (t, Lᵀb); then 3 per frequency.
    let r0 = 1 + nb + 1;
    let nrows = r0 + 3 * ws.len();
    let mut ac = vec![0];
    let (mut ar, mut av) = (vec![], vec![]);
    for k in 0..nb {
        if k == 0 {
            ar.push(0);
            av.push(1.0);
        }
        // (Lᵀb)_i = Σ_k L[k, i] b_k, i ≤ k.
        for i in 0..=k {
            ar.push(2 + i);
            av.push(-l[(k, i)]);
        }
        for (i, &w) in ws.iter().enumerate() {
            ar.push(r0 + 3 * i + 1);
            av.push(-(k as f64 * w).cos());
            if k > 0 {
                ar.push(r0 + 3 * i + 2);
                av.push((k as f64 * w).sin());
            }
        }
        ac.push(ar.len());
    }
    ar.push(1);
    av.push(-1.0);
    ac.push(ar.len());
    let a = CscMatrix::new(nrows, nvar, ac, ar, av);
    let mut h = vec![0.0; nrows];
    h[0] = 1.0;
    for i in 0..ws.len() {
        h[r0 + 3 * i] = gamma;
    }
    let mut cones = vec![
        SupportedConeT::ZeroConeT(1),
        SupportedConeT::SecondOrderConeT(nb + 1),
    ];
    cones.extend(std::iter::repeat_n(
        SupportedConeT::SecondOrderConeT(3),
        ws.len(),
    ));
    let st = DefaultSettings {
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        ..lower_bound_settings()
    };
    let mut sol = run_clarabel(
        &ConicProblem {
            p,
            q: qv,
            a,
            b: h,
            cones,
        },
        st,
    )
    .unwrap();
    // Report the objective in units of bᵀQ̃b.
    sol.obj = (sol.obj / tscale).powi(2);
    sol.obj_dual = (sol.obj_dual.max(0.0) / tscale).powi(2);
    let mut b = sol.x[..nb].to_vec();
    b[0] = 1.0;
    (b, sol)
}

/// Lower bound by the relaxation on a uniform 2049-point grid plus the near-active local
/// maxima of the previous relaxed solution (a Remez-like exchange; earlier maxima are
/// dropped so that no near-duplicate constraints accumulate). Every round is a valid
/// relaxation; the bound of a round is min(relaxed primal value, Clarabel's dual
/// objective), and the best over 3 rounds is returned with the last relaxed b and its
/// peak. (Clarabel solves these SOCPs to ~1e-8 relative only, Q being very
/// ill-conditioned, so the bound is good to ~1e-8.)
fn lower_bound(qn: &[f64], gamma: f64) -> (f64, Vec<f64>, f64) {
    let k0 = 2048;
    let grid: Vec<f64> = (0..=k0).map(|i| PI * i as f64 / k0 as f64).collect();
    let mut ws = grid.clone();
    let mut best = f64::NEG_INFINITY;
    let mut last = (vec![], 0.0);
    for _round in 0..3 {
        let (b, sol) = socp_relaxation(qn, gamma, &ws);
        assert!(
            matches!(
                sol.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            ),
            "SOCP status {:?}",
            sol.status
        );
        println!(
            "    round {_round}: K = {}, {:?}, primal {:.12e}, dual {:.12e}",
            ws.len(),
            sol.status,
            objective(&b, qn),
            sol.obj_dual
        );
        best = best.max(objective(&b, qn).min(sol.obj_dual));
        let maxima = reference_local_maxima(&b, gamma * (1.0 - 1e-2));
        let peak = maxima.iter().map(|x| x.0).fold(0.0, f64::max);
        ws = grid.clone();
        ws.extend(maxima.iter().map(|x| x.1));
        last = (b, peak);
    }
    (best, last.0, last.1)
}

#[test]
fn optimality_against_socp_lower_bound_and_active_constraint() {
    for &(slip, m, h) in &[
        (0.043, 8usize, 1.5),
        (0.2, 8, 1.5),
        (0.6, 8, 1.5),
        (0.2, 4, 1.3),
        (0.2, 8, 2.0),
        (0.2, 16, 1.5),
        (0.6, 24, 1.5),
    ] {
        let y = yhat(slip);
        let q = weighted_autocorrelation(&y, m);
        let qn: Vec<f64> = q.iter().map(|v| v / q[0]).collect();
        let t = Instant::now();
        let b = synthesize_motor_fir(&y, m, h).unwrap();
        let dt = t.elapsed().as_secs_f64() * 1e3;
        let f = objective(&b, &qn);
        let (f_lb, _, lb_peak) = lower_bound(&qn, h);
        let gap = (f - f_lb) / f_lb;
        let peak = peak_gain(&b, &[1.0]).0;
        println!(
            "σ={slip} m={m} h_inf={h}: bᵀQb/q0 = {f:.12e} ({dt:.1} ms), SOCP bound \
             {f_lb:.12e} (its peak−h_inf {:+.1e}), rel gap {gap:+.2e}, peak−h_inf {:+.2e}",
            lb_peak - h,
            peak - h
        );
        assert!(gap <= 1e-6, "optimality gap {gap:e}");
        assert!(gap >= -1e-7, "design below a relaxation bound: {gap:e}");
        assert!((peak - h).abs() <= 1e-6, "peak {peak}");
    }
}

/// Median of `n` runs of `f`, in ms.
fn median_ms(n: usize, mut f: impl FnMut()) -> f64 {
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[n / 2]
}

/// Informal timing, no assertion: `cargo test … design_times -- --nocapture`. The whole
/// design (q_k by Lyapunov, relaxation, polish, certificate), median of 9 runs (the KYP SDP
/// for comparison: `fir-sdp-crosscheck`).
#[test]
fn design_times() {
    let y = yhat(0.2);
    for m in [8usize, 16, 32, 64] {
        let dt = median_ms(9, || {
            synthesize_motor_fir(&y, m, 1.5).unwrap();
        });
        let (_, r) = design_motor_fir(&y, m, 1.5, true).unwrap();
        println!(
            "exchange+Newton order {m:2}: {dt:8.3} ms (median of 9; {} relaxation(s), {} \
             Clarabel iterations, {} frequencies, {} Newton steps, {} active maxima), \
             gap {:+.1e}, peak−1.5 = {:+.1e}",
            r.rounds,
            r.solver_iterations,
            r.frequencies,
            r.newton_iterations,
            r.active.len(),
            (r.objective - r.lower_bound) / r.lower_bound,
            r.peak - 1.5
        );
    }
}

/// Orders 32 and 64 against the independent SOCP lower bound of the optimality test.
#[test]
fn high_order_optimality_against_socp_lower_bound() {
    for &(slip, m, h) in &[(0.2, 32usize, 1.5), (0.043, 64, 1.5)] {
        let y = yhat(slip);
        let q = weighted_autocorrelation(&y, m);
        let qn: Vec<f64> = q.iter().map(|v| v / q[0]).collect();
        let b = synthesize_motor_fir(&y, m, h).unwrap();
        let f = objective(&b, &qn);
        let (f_lb, _, lb_peak) = lower_bound(&qn, h);
        let gap = (f - f_lb) / f_lb;
        let peak = peak_gain(&b, &[1.0]).0;
        println!(
            "σ={slip} m={m} h_inf={h}: bᵀQb/q0 = {f:.12e}, SOCP bound {f_lb:.12e} (its \
             peak−h_inf {:+.1e}), rel gap {gap:+.2e}, peak−h_inf {:+.2e}",
            lb_peak - h,
            peak - h
        );
        assert!(gap <= 1e-6, "optimality gap {gap:e}");
        assert!(gap >= -1e-7, "design below a relaxation bound: {gap:e}");
        assert!((peak - h).abs() <= 1e-6, "peak {peak}");
    }
}

/// Every design of a sweep is certified by the polish: multipliers ≥ 0, exact peak
/// ≤ h_inf(1 + 1e-12) and equal to it when the bound is active, duality gap ≤ 1e-12.
#[test]
fn certified_over_a_sweep() {
    let (mut worst_gap, mut worst_peak, mut worst_ms, mut rounds) = (0.0f64, 0.0f64, 0.0f64, 0);
    for &slip in &[1e-3, 0.043, 0.2, 0.6, 2.0] {
        let y = yhat(slip);
        for &m in &[1usize, 2, 3, 5, 8, 11, 16, 24, 32, 40, 48, 64] {
            for &h in &[1.01, 1.2, 1.5, 2.0, 3.0] {
                let t = Instant::now();
                let (b, r) = design_motor_fir(&y, m, h, true)
                    .unwrap_or_else(|e| panic!("σ={slip} m={m} h={h}: {e}"));
                worst_ms = worst_ms.max(t.elapsed().as_secs_f64() * 1e3);
                let ctx = format!("σ={slip} m={m} h={h}: {r:?}");
                assert!(r.polished, "{ctx}");
                assert!(r.active.iter().all(|a| a.1 >= 0.0), "{ctx}");
                let peak = peak_gain(&b, &[1.0]).0;
                assert_eq!(peak, r.peak);
                assert!(peak <= h * (1.0 + 1e-12), "{ctx}");
                if !r.active.is_empty() {
                    assert!((peak - h).abs() <= 1e-12 * h, "{ctx}");
                    worst_peak = worst_peak.max((peak - h).abs() / h);
                }
                let gap = (r.objective - r.lower_bound) / r.objective;
                assert!(gap.abs() <= 1e-12, "{ctx}");
                worst_gap = worst_gap.max(gap.abs());
                rounds = rounds.max(r.rounds);
            }
        }
    }
    println!(
        "300 designs: max |duality gap| {worst_gap:.1e}, max |peak − h_inf|/h_inf {worst_peak:.1e}, \
         max relaxations {rounds}, slowest {worst_ms:.1} ms"
    );
}

/// The fallback (exchange alone, no polish) also yields a feasible, near-optimal NTF.
#[test]
fn fallback_exchange_without_polish() {
    for &(slip, m, h) in &[(0.2, 8usize, 1.5), (0.043, 16, 1.5), (0.6, 32, 2.0)] {
        let y = yhat(slip);
        let t = Instant::now();
        let (b, r) = design_motor_fir(&y, m, h, false).unwrap();
        let dt = t.elapsed().as_secs_f64() * 1e3;
        let (_, rp) = design_motor_fir(&y, m, h, true).unwrap();
        let peak = peak_gain(&b, &[1.0]).0;
        let d = (r.objective - rp.objective) / rp.objective;
        println!(
            "σ={slip} m={m} h_inf={h}: fallback {dt:.1} ms, {} relaxations ({} iterations, \
             {} frequencies), objective − optimum {d:+.2e} relative, bound gap {:+.2e}, \
             peak−h_inf {:+.1e}",
            r.rounds,
            r.solver_iterations,
            r.frequencies,
            (r.objective - r.lower_bound) / r.lower_bound,
            peak - h
        );
        assert!(!r.polished);
        assert!(peak <= h * (1.0 + 1e-12));
        // Clarabel solves each relaxation to a relative gap of 1e-8 (measured 4e-9 to 7e-9)
        assert!((-1e-12..=2e-8).contains(&d), "{d:e}");
        assert!(r.lower_bound <= rp.objective * (1.0 + 1e-12));
    }
}

/// The work the module documentation promises for the paper's designs (and the speed rests
/// on): one relaxation, on the initial grid of 2m+3 frequencies, then a polish converging
/// quadratically (5–6 Newton steps) and certified; Clarabel solves that SOCP in 11–16
/// interior-point iterations (measured; bounded here by 5..=40).
#[test]
fn the_paper_designs_need_one_relaxation_on_the_initial_grid_and_a_few_newton_steps() {
    for &(slip, m) in &[(0.043, 8usize), (0.2, 8), (0.6, 8), (0.2, 16), (0.2, 32)] {
        let (_, r) = design_motor_fir(&yhat(slip), m, 1.5, true).unwrap();
        let ctx = format!("σ={slip} m={m}: {r:?}");
        assert!(r.polished, "{ctx}");
        assert_eq!((r.rounds, r.frequencies), (1, 2 * m + 3), "{ctx}");
        assert!((3..=8).contains(&r.newton_iterations), "{ctx}");
        assert!((5..=40).contains(&r.solver_iterations), "{ctx}");
        assert!(!r.active.is_empty(), "{ctx}");
    }
}

/// The exchange's report counts its rounds, their Clarabel iterations and the frequencies
/// of the last relaxation: a fallback design runs more than one relaxation, each adding at
/// least one frequency to the grid of 2m+3.
#[test]
fn the_fallback_reports_the_work_of_every_relaxation() {
    let m = 8;
    let (_, r) = design_motor_fir(&yhat(0.2), m, 1.5, false).unwrap();
    assert!(r.rounds >= 2, "{r:?}");
    assert!(r.frequencies >= 2 * m + 3 + r.rounds - 1, "{r:?}");
    assert!(r.solver_iterations as usize >= 5 * r.rounds, "{r:?}");
    assert!(r.solver_iterations as usize <= 200 * r.rounds, "{r:?}");
}

/// A relaxation as `relaxation::solve` returns it, for the fallback's closed forms.
fn solved_relaxation(b: &[f64]) -> Relaxation {
    Relaxation {
        c: b.to_vec(),
        b: b.to_vec(),
        accurate: true,
        bound: 0.7,
        status: SolverStatus::Solved,
        iterations: 9,
    }
}

const PROGRESS: Progress = Progress {
    rounds: 3,
    solver_iterations: 27,
    frequencies: 21,
};

/// b = [1, 0.8] peaks at 1.8 (ω = 0); pulled towards [1, 0] to h_inf = 1.5 it is
/// (1 − t)·0.8 = 0.5 with t = 0.3/0.8, its objective with qn = [1, 0.3] 1 + 0.25 + 0.3.
#[test]
fn the_fallback_pulls_an_infeasible_relaxation_onto_the_bound() {
    let qn = [1.0, 0.3];
    let (b, r) = fallback(
        &qn,
        &Basis::Identity,
        1.5,
        solved_relaxation(&[1.0, 0.8]),
        PROGRESS,
    )
    .unwrap();
    assert_eq!(b[0], 1.0);
    assert!((b[1] - 0.5).abs() <= 1e-15, "{b:?}");
    assert!((r.peak - 1.5).abs() <= 1e-15, "{r:?}");
    assert!((r.objective - 1.55).abs() <= 1e-14, "{r:?}");
    assert_eq!((r.lower_bound, r.rounds, r.solver_iterations), (0.7, 3, 27));
    assert_eq!(
        (r.frequencies, r.newton_iterations, r.polished),
        (21, 0, false)
    );
    assert!(r.active.is_empty());
}

/// A feasible relaxation is returned as it is.
#[test]
fn the_fallback_keeps_a_feasible_relaxation() {
    let b0 = [1.0, 0.4];
    let (b, r) = fallback(
        &[1.0, 0.3],
        &Basis::Identity,
        1.5,
        solved_relaxation(&b0),
        PROGRESS,
    )
    .unwrap();
    assert_eq!(b, b0);
    assert!((r.peak - 1.4).abs() <= 1e-15, "{r:?}");
}

/// In the band-zero space [1, 0, …] is no interior point: an infeasible relaxation there
/// is an error naming h_inf, a feasible one is kept. B = 1 − 2cos ω₀ z⁻¹ + z⁻² peaks at
/// 2 + 2cos ω₀ (ω = π).
#[test]
fn the_band_zero_fallback_refuses_what_it_cannot_pull_back() {
    let w0 = 0.1;
    let basis = Basis::band_zero(3, w0).unwrap();
    let b0 = [1.0, -2.0 * w0.cos(), 1.0];
    let qn = [1.0, 0.3, 0.1];
    let e = fallback(&qn, &basis, 3.0, solved_relaxation(&b0), PROGRESS).unwrap_err();
    assert!(e.starts_with("h_inf:"), "{e}");
    let (b, r) = fallback(&qn, &basis, 4.5, solved_relaxation(&b0), PROGRESS).unwrap();
    assert_eq!(b, b0);
    assert!((r.peak - (2.0 + 2.0 * w0.cos())).abs() <= 1e-12, "{r:?}");
}

/// The exchange's frequency set stays sorted and free of duplicates: a cut is the position
/// of a maximum above the threshold that the set does not hold yet (to 1e-14).
#[test]
fn cuts_insert_new_maxima_above_the_threshold_in_order() {
    let mut ws = vec![0.0, 1.0, 2.0, 3.0];
    let near = [
        (1.6, 1.5),
        (1.6, 2.0 + 1e-15),
        (1.6, 1.0 - 1e-15),
        (1.2, 2.5),
        (1.7, 0.5),
        (1.8, 3.1),
        (1.5, 2.7),
    ];
    assert_eq!(add_cuts(&mut ws, &near, 1.5), 3);
    assert_eq!(ws, vec![0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 3.1]);
    assert_eq!(add_cuts(&mut ws, &near, 1.5), 0);
}

#[test]
fn a_design_out_of_time_is_an_error_naming_the_order_and_the_limit() {
    let e = timeout_error(8, 1.5);
    assert!(e.starts_with("fir_order:"), "{e}");
    assert!(e.contains(&format!("{TIME_LIMIT_S} s")), "{e}");
}

/// Stress sweep, all orders (~2 min): `-- --ignored --nocapture stress_sweep`. Every design
/// must succeed except inside the module's documented limit (h_inf − 1 ≲ 1e-5 at orders
/// ≳ 20), where an `h_inf:` error is allowed; their number must not grow beyond the 35 of
/// 5120 recorded (all at h_inf = 1 + 1e-6, orders 21–46).
#[test]
#[ignore]
#[allow(clippy::needless_range_loop)] // m is the order, and indexes the per-order maxima
fn stress_sweep() {
    let (mut n, mut fallback, mut errors) = (0, 0, 0);
    let (mut worst_gap, mut worst_fallback_gap) = (0.0f64, 0.0f64);
    let mut unexpected = Vec::new();
    let mut slowest = vec![0.0f64; MAX_FIR_ORDER + 1];
    for &slip in &[1e-4, 3e-3, 0.043, 0.1, 0.2, 0.4, 0.6, 1.0, 2.0, 10.0] {
        let y = yhat(slip);
        for m in 1..=MAX_FIR_ORDER {
            for &h in &[1.0 + 1e-6, 1.001, 1.05, 1.3, 1.5, 1.7, 2.5, 5.0] {
                n += 1;
                let t = Instant::now();
                let r = design_motor_fir(&y, m, h, true);
                let ms = t.elapsed().as_secs_f64() * 1e3;
                slowest[m] = slowest[m].max(ms);
                if ms > 100.0 {
                    let s = r
                        .as_ref()
                        .map(|x| (x.1.rounds, x.1.solver_iterations, x.1.newton_iterations));
                    println!(
                        "slow σ={slip} m={m} h={h}: {ms:.1} ms, (rounds, iterations, Newton) {s:?}"
                    );
                }
                match r {
                    Ok((b, r)) => {
                        let peak = peak_gain(&b, &[1.0]).0;
                        assert!(peak <= h * (1.0 + 1e-12), "σ={slip} m={m} h={h}: {r:?}");
                        if r.polished {
                            worst_gap =
                                worst_gap.max(((r.objective - r.lower_bound) / r.objective).abs());
                        } else {
                            fallback += 1;
                            worst_fallback_gap = worst_fallback_gap
                                .max(((r.objective - r.lower_bound) / r.objective).abs());
                            println!("fallback σ={slip} m={m} h={h}: {r:?}");
                        }
                    }
                    Err(e) => {
                        errors += 1;
                        println!("error σ={slip} m={m} h={h}: {e}");
                        if !(h - 1.0 <= 1e-5 && m >= 20 && e.starts_with("h_inf:")) {
                            unexpected.push(format!("σ={slip} m={m} h={h}: {e}"));
                        }
                    }
                }
            }
        }
    }
    println!("{n} designs: {fallback} fallbacks, {errors} errors, worst polished gap {worst_gap:.1e}, worst fallback gap {worst_fallback_gap:.1e}");
    println!(
        "slowest per order (ms): {:?}",
        slowest
            .iter()
            .map(|x| (x * 10.0).round() / 10.0)
            .collect::<Vec<_>>()
    );
    assert!(
        unexpected.is_empty(),
        "designs outside the documented limit failed:\n{}",
        unexpected.join("\n")
    );
    assert!(
        errors <= 35,
        "{errors} errors within the documented limit (35 recorded)"
    );
    assert!(
        worst_gap <= 1e-9,
        "polished duality gap {worst_gap:e} above the certificate's 1e-9"
    );
    assert!(
        worst_fallback_gap <= 1e-6,
        "fallback gap {worst_fallback_gap:e}"
    );
}
