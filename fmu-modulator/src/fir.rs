//! The paper's motor-aware FIR NTF (SPEC §5): minimize bᵀQb over b = [1, b₁ … b_m] subject
//! to ‖B‖∞ ≤ h_inf, with Q Toeplitz from q_k = (1/π)∫₀^π |Ŷ|² cos(kω) dω, the H∞ bound being
//! imposed exactly through the discrete bounded-real lemma (KYP LMI), solved with Clarabel's
//! PSD cone.
//!
//! Bounded-real lemma for the shift-register realization of B(z) = Σ b_i z⁻ⁱ (x_i[k] =
//! u[k−1−i], i = 0..m−1; y = bᵀξ with ξ = (u, x₀, …, x_{m−1})): ‖B‖∞ ≤ γ iff there is a
//! symmetric X (m×m) with, for all ξ, V(x⁺) − V(x) ≤ γ²u² − y², V(x) = xᵀXx. Since x⁺ is
//! the first m entries of ξ and x its last m, this reads
//!   S(X) − b bᵀ ⪰ 0,   S(X) = [[γ², 0], [0, X]] − [[X, 0], [0, 0]]   (size m+1),
//! and by a Schur complement, linearly in (X, b):
//!   [[S(X), b], [bᵀ, 1]] ⪰ 0                                           (size m+2).
//! (This is [[X − AᵀXA, −AᵀXB, Cᵀ], [−BᵀXA, γ² − BᵀXB, D], [C, D, 1]] ⪰ 0 reordered.)
//! X ⪰ 0 is implied: the trailing m×m block of S gives X − J X Jᵀ ⪰ 0 with J the nilpotent
//! shift, so X = Σ_{k<m} J^k (X − JXJᵀ)(Jᵀ)^k ⪰ 0; it is therefore not imposed separately.
//!
//! Clarabel form: minimize ½xᵀPx + qᵀx s.t. s = h − Gx ∈ K. Variables x = (b₀, b₁…b_m,
//! X_pq for p ≤ q in column-major upper-triangular order); b₀ is a variable fixed to 1 by a
//! zero cone so that the whole objective bᵀQ̃b (no dropped constant) is Clarabel's cost and
//! its relative duality gap is relative to the design objective. K = {0} × PSD(m+2), the PSD
//! slack in Clarabel's scaled upper-triangular vectorization: column by column, rows
//! 0..=col, off-diagonal entries multiplied by √2.

use crate::noise::{peak_gain, weighted_autocorrelation};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use drive_math::{admittance, bilinear, ElectricalParams, Rational};

/// The objective handed to Clarabel is OBJECTIVE_SCALE·bᵀQb/q₀ (bᵀQb/q₀ ≤ 1, the value of
/// the feasible b = [1, 0, …]). Clarabel's relative gap is gap/max(1, |cost|): with the
/// optimum of bᵀQb/q₀ typically 1e-2…1e-1, the scale keeps the cost ≥ 1 so that the gap
/// tolerance is relative to the design objective.
const OBJECTIVE_SCALE: f64 = 1e3;

/// Largest FIR order accepted by [`synthesize_motor_fir`].
pub const MAX_FIR_ORDER: usize = 64;

/// Ŷ(z): the motor admittance of eq. (2) at `slip`, bilinear-discretized at `fs` (SPEC §5).
pub fn fir_weight(p: &ElectricalParams, slip: f64, fs: f64) -> Rational {
    bilinear(&admittance(p, slip), fs)
}

/// Index of entry (i, j), i ≤ j, in the column-major upper-triangular vectorization.
#[inline]
fn svec_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// The conic program of the design, built directly in CSC form.
pub(crate) struct KypProblem {
    pub p: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
}

/// Builds the KYP SDP for order m, bound γ and normalized Toeplitz weights qn[0..=m]
/// (objective ½xᵀPx = Σ b_i b_j qn_|i−j|).
pub(crate) fn build_kyp(m: usize, gamma: f64, qn: &[f64]) -> KypProblem {
    let nb = m + 1; // b₀ … b_m
    let nx = m * (m + 1) / 2; // X_pq, p ≤ q
    let nvar = nb + nx;
    let dim = m + 2; // LMI size
    let npsd = dim * (dim + 1) / 2;
    let nrows = 1 + npsd;
    let sqrt2 = std::f64::consts::SQRT_2;
    let row = |i: usize, j: usize| 1 + svec_index(i, j);

    // P: upper triangle of the b block, 2·qn_|i−j| (½xᵀPx = bᵀQ̃b); X columns empty.
    let mut p_colptr = Vec::with_capacity(nvar + 1);
    let mut p_rowval = Vec::with_capacity(nb * (nb + 1) / 2);
    let mut p_nzval = Vec::with_capacity(nb * (nb + 1) / 2);
    p_colptr.push(0);
    for j in 0..nvar {
        if j < nb {
            for i in 0..=j {
                p_rowval.push(i);
                p_nzval.push(2.0 * qn[j - i]);
            }
        }
        p_colptr.push(p_rowval.len());
    }
    let p = CscMatrix::new(nvar, nvar, p_colptr, p_rowval, p_nzval);

    // G (Clarabel's A): s = h − Gx.
    let mut colptr = Vec::with_capacity(nvar + 1);
    let mut rowval = Vec::with_capacity(nb + 1 + 2 * nx);
    let mut nzval = Vec::with_capacity(nb + 1 + 2 * nx);
    colptr.push(0);
    // b_i enters L[i, m+1] (off-diagonal: √2 in svec); b₀ also the zero-cone row 0.
    for i in 0..nb {
        if i == 0 {
            rowval.push(0);
            nzval.push(1.0);
        }
        rowval.push(row(i, m + 1));
        nzval.push(-sqrt2);
        colptr.push(rowval.len());
    }
    // X_pq enters S at (p+1, q+1) with +1 and at (p, q) with −1.
    for qq in 0..m {
        for pp in 0..=qq {
            let s = if pp == qq { 1.0 } else { sqrt2 };
            rowval.push(row(pp, qq));
            nzval.push(s);
            rowval.push(row(pp + 1, qq + 1));
            nzval.push(-s);
            colptr.push(rowval.len());
        }
    }
    let a = CscMatrix::new(nrows, nvar, colptr, rowval, nzval);

    let mut h = vec![0.0; nrows];
    h[0] = 1.0; // b₀ = 1
    h[row(0, 0)] = gamma * gamma;
    h[row(m + 1, m + 1)] = 1.0;

    KypProblem {
        p,
        q: vec![0.0; nvar],
        a,
        b: h,
        cones: vec![SupportedConeT::ZeroConeT(1), SupportedConeT::PSDTriangleConeT(dim)],
    }
}

/// Clarabel settings of the design. With the objective scaled (see [`OBJECTIVE_SCALE`]),
/// 1e-9 gives a primal-dual gap ≲ 1e-9 relative in 10–16 iterations for orders 4…32
/// (measured; the optimality test checks the result against an independent bound).
pub(crate) fn solver_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 100,
        time_limit: TIME_LIMIT_S,
        tol_gap_abs: 1e-9,
        tol_gap_rel: 1e-9,
        tol_feas: 1e-9,
        presolve_enable: false,
        chordal_decomposition_enable: false, // the LMI is dense: nothing to decompose
        ..DefaultSettings::default()
    }
}

/// Wall-clock bound on one design (order 64 takes ~80 s on the 2-core reference machine).
pub const TIME_LIMIT_S: f64 = 300.0;

/// Solution of a conic program: x, status, primal and dual cost, iterations.
pub(crate) struct Solved {
    pub x: Vec<f64>,
    pub status: SolverStatus,
    pub obj: f64,
    pub obj_dual: f64,
    pub iterations: u32,
}

/// Runs Clarabel; never panics (a panic inside the solver becomes an Err).
pub(crate) fn run_clarabel(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    settings: DefaultSettings<f64>,
) -> Result<Solved, String> {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut solver = DefaultSolver::new(p, q, a, b, cones, settings)
            .map_err(|e| format!("solver setup failed: {e}"))?;
        solver.solve();
        let s = &solver.solution;
        Ok(Solved {
            x: s.x.clone(),
            status: s.status,
            obj: s.obj_val,
            obj_dual: s.obj_val_dual,
            iterations: s.iterations,
        })
    }));
    match result {
        Ok(r) => r,
        Err(_) => Err("solver panicked".to_string()),
    }
}

/// The motor-aware FIR NTF of the paper: b = [1, b₁ … b_order] minimizing bᵀQb (the noise
/// gain through Ŷ, see [`crate::noise::noise_gain`]) subject to ‖B‖∞ ≤ h_inf, exactly (KYP
/// LMI of size order+2 solved with Clarabel).
///
/// Errors (message starts with the parameter name): `fir_order: …` if order is 0 or >
/// [`MAX_FIR_ORDER`]; `h_inf: …` if h_inf is not finite or ≤ 1 (b₀ = 1 forces ‖B‖∞ ≥ 1), if
/// the solver reports infeasibility or fails, or if the returned NTF's exact peak gain
/// exceeds h_inf + 1e-6; `design_slip: …` if Ŷ is not a finite stable transfer function.
pub fn synthesize_motor_fir(y: &Rational, order: usize, h_inf: f64) -> Result<Vec<f64>, String> {
    design_kyp(y, order, h_inf, solver_settings(), OBJECTIVE_SCALE).map(|(b, _)| b)
}

/// [`synthesize_motor_fir`] with given solver settings, also returning the solver's report.
pub(crate) fn design_kyp(
    y: &Rational,
    order: usize,
    h_inf: f64,
    settings: DefaultSettings<f64>,
    scale: f64,
) -> Result<(Vec<f64>, Solved), String> {
    if order == 0 || order > MAX_FIR_ORDER {
        return Err(format!("fir_order: must be in 1..={MAX_FIR_ORDER}, got {order}"));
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
    let qn: Vec<f64> = q.iter().map(|v| scale * v / q[0]).collect();
    let prob = build_kyp(order, h_inf, &qn);
    let sol = run_clarabel(&prob.p, &prob.q, &prob.a, &prob.b, &prob.cones, settings)
        .map_err(|e| format!("h_inf: motor FIR design failed ({e})"))?;
    match sol.status {
        SolverStatus::Solved => {}
        // Reduced accuracy: accept only with a small primal-dual gap (the peak gain is
        // checked exactly below in any case).
        SolverStatus::AlmostSolved if (sol.obj - sol.obj_dual).abs() <= 1e-6 * sol.obj.abs() => {}
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(format!("h_inf: motor FIR design infeasible for h_inf = {h_inf}"));
        }
        SolverStatus::MaxTime => {
            return Err(format!(
                "fir_order: motor FIR design of order {order} did not finish within {TIME_LIMIT_S} s"
            ));
        }
        other => {
            return Err(format!(
                "h_inf: motor FIR design failed (solver status {other:?} after {} iterations)",
                sol.iterations
            ));
        }
    }
    let mut b: Vec<f64> = sol.x[..=order].to_vec();
    b[0] = 1.0;
    if b.iter().any(|v| !v.is_finite()) {
        return Err("h_inf: motor FIR design returned non-finite coefficients".to_string());
    }
    let (peak, _) = peak_gain(&b, &[1.0]);
    if peak.is_nan() || peak > h_inf + 1e-6 {
        return Err(format!(
            "h_inf: designed FIR NTF has max|NTF| = {peak} > h_inf = {h_inf} (+1e-6)"
        ));
    }
    Ok((b, sol))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::{noise_gain, predicted_snr_db};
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
        let paper = [[29.60, 33.98, 39.39], [29.50, 34.11, 39.64], [29.45, 34.09, 39.67]];
        let mut worst: f64 = 0.0;
        for (r, &ds) in slips.iter().enumerate() {
            let b = synthesize_motor_fir(&yhat(ds), 8, 1.5).unwrap();
            for (c, &es) in slips.iter().enumerate() {
                let g = noise_gain(&b, &[1.0], &yhat(es));
                let snr = predicted_snr_db(190.0, y_abs_ct(es, 50.0), 640.0, g)
                    + 10.0 * 2f64.log10();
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

    /// Odd but legal inputs: never a panic; either a valid NTF or an error naming h_inf.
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
            match synthesize_motor_fir(&yhat(slip), m, h) {
                Ok(b) => {
                    assert_eq!(b.len(), m + 1);
                    assert_eq!(b[0], 1.0);
                    let pk = peak_gain(&b, &[1.0]).0;
                    assert!(pk <= h + 1e-6, "σ={slip} m={m} h={h}: peak {pk}");
                    println!("σ={slip} m={m} h_inf={h}: ok, peak {pk:.9}");
                }
                Err(e) => {
                    println!("σ={slip} m={m} h_inf={h}: {e}");
                    assert!(e.starts_with("h_inf:"), "{e}");
                }
            }
        }
    }

    #[test]
    fn bad_input_is_an_error_naming_the_parameter() {
        let y = yhat(0.2);
        for h in [1.0, 0.5, -1.0, f64::NAN, f64::INFINITY] {
            assert!(synthesize_motor_fir(&y, 8, h).unwrap_err().starts_with("h_inf:"), "{h}");
        }
        for o in [0, 65, 1000] {
            assert!(synthesize_motor_fir(&y, o, 1.5).unwrap_err().starts_with("fir_order:"));
        }
        let bad = Rational { num: vec![1.0], den: vec![1.0, -1.2] };
        assert!(synthesize_motor_fir(&bad, 8, 1.5).unwrap_err().starts_with("design_slip:"));
        let nan = Rational { num: vec![f64::NAN], den: vec![1.0] };
        assert!(synthesize_motor_fir(&nan, 8, 1.5).is_err());
        // Barely above 1 is feasible (b ≈ [1, 0, …]) and must not fail or panic.
        let b = synthesize_motor_fir(&y, 8, 1.0 + 1e-6);
        if let Ok(b) = b {
            assert!(peak_gain(&b, &[1.0]).0 <= 1.0 + 2e-6);
        }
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

    /// All local maxima of |B| on [0, π] above `floor` (grid + golden refinement).
    fn local_maxima(b: &[f64], floor: f64) -> Vec<(f64, f64)> {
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
        let mut cones = vec![SupportedConeT::ZeroConeT(1), SupportedConeT::SecondOrderConeT(nb + 1)];
        cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), ws.len()));
        let st = DefaultSettings { tol_gap_abs: 1e-10, tol_gap_rel: 1e-10, tol_feas: 1e-10, ..solver_settings() };
        let mut sol = run_clarabel(&p, &qv, &a, &h, &cones, st).unwrap();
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
                matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
                "SOCP status {:?}",
                sol.status
            );
            println!(
                "    round {_round}: K = {}, {:?}, primal {:.12e}, dual {:.12e}",
                ws.len(), sol.status, objective(&b, qn), sol.obj_dual
            );
            best = best.max(objective(&b, qn).min(sol.obj_dual));
            let maxima = local_maxima(&b, gamma * (1.0 - 1e-2));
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
            let f_sdp = objective(&b, &qn);
            let (f_lb, _, lb_peak) = lower_bound(&qn, h);
            let gap = (f_sdp - f_lb) / f_lb;
            let peak = peak_gain(&b, &[1.0]).0;
            println!(
                "σ={slip} m={m} h_inf={h}: bᵀQb/q0 = {f_sdp:.12e} ({dt:.1} ms), SOCP bound \
                 {f_lb:.12e} (its peak−h_inf {:+.1e}), rel gap {gap:+.2e}, peak−h_inf {:+.2e}",
                lb_peak - h,
                peak - h
            );
            assert!(gap <= 1e-6, "optimality gap {gap:e}");
            assert!(gap >= -1e-7, "SDP below a relaxation bound: {gap:e}");
            assert!((peak - h).abs() <= 1e-6, "peak {peak}");
        }
    }

    fn time_design(m: usize) {
        let y = yhat(0.2);
        let t = Instant::now();
        let r = design_kyp(&y, m, 1.5, solver_settings(), OBJECTIVE_SCALE);
        let dt = t.elapsed();
        match r {
            Ok((b, s)) => println!(
                "KYP SDP order {m:2}: {:10.3} ms ({} iterations, {:?}), peak−1.5 = {:+.1e}",
                dt.as_secs_f64() * 1e3,
                s.iterations,
                s.status,
                peak_gain(&b, &[1.0]).0 - 1.5
            ),
            Err(e) => println!("KYP SDP order {m:2}: {:10.3} ms, error {e}", dt.as_secs_f64() * 1e3),
        }
    }

    /// Informal timing, no assertion: `cargo test … design_times -- --nocapture`.
    #[test]
    fn design_times() {
        for m in [8usize, 16, 32] {
            time_design(m);
        }
        // For comparison: one 2049-frequency SOCP relaxation (what an exchange method would
        // solve a few times), orders 32 and 64.
        for m in [32usize, 64] {
            let q = weighted_autocorrelation(&yhat(0.2), m);
            let qn: Vec<f64> = q.iter().map(|v| v / q[0]).collect();
            let ws: Vec<f64> = (0..=2048).map(|i| PI * i as f64 / 2048.0).collect();
            let t = Instant::now();
            let (b, s) = socp_relaxation(&qn, 1.5, &ws);
            println!(
                "grid SOCP order {m:2}: {:10.3} ms ({} iterations, {:?}), objective {:.9e}",
                t.elapsed().as_secs_f64() * 1e3,
                s.iterations,
                s.status,
                objective(&b, &qn)
            );
        }
    }

    /// Order 64 takes ~80 s (Clarabel factors the dense (66·67/2)² PSD block of the KKT
    /// system with QDLDL every iteration): run with `-- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn design_time_order_64() {
        time_design(64);
    }
}
