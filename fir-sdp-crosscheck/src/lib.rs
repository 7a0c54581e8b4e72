//! The KYP SDP of the motor-aware FIR NTF: an independent formulation of the design that
//! `deltasigma::fir` computes by exchange, polish and duality certificate, solved here
//! with Clarabel's PSD cone (and so with BLAS and LAPACK, which the FMU does not link).
//!
//! Bounded-real lemma for the shift-register realization of B(z) = Σ b_i z⁻ⁱ (x_i[k] =
//! u[k−1−i], i = 0..m−1; y = bᵀξ with ξ = (u, x₀, …, x_{m−1})): ‖B‖∞ ≤ γ iff there is a
//! symmetric X (m×m) with, for all ξ, V(x⁺) − V(x) ≤ γ²u² − y², V(x) = xᵀXx. Since x⁺ is
//! the first m entries of ξ and x its last m, this reads
//!   S(X) − b bᵀ ⪰ 0,   S(X) = [[γ², 0], [0, X]] − [[X, 0], [0, 0]]   (size m+1),
//! and by a Schur complement, linearly in (X, b):
//!   [[S(X), b], [bᵀ, 1]] ⪰ 0                                           (size m+2).
//! X ⪰ 0 is implied (the trailing m×m block of S gives X − J X Jᵀ ⪰ 0, J the nilpotent
//! shift). Clarabel form: variables x = (b₀, b₁…b_m, X_pq for p ≤ q, column-major upper
//! triangle), b₀ fixed to 1 by a zero cone; K = {0} × PSD(m+2) in Clarabel's scaled
//! upper-triangular vectorization (off-diagonal entries ×√2).
//!
//! The design minimizes bᵀQb subject to this LMI, Q Toeplitz from the weighted
//! autocorrelation of the motor admittance Ŷ (`deltasigma::noise::weighted_autocorrelation`).
//! The LMI costs Clarabel a dense (m+2)(m+3)/2-square PSD block in every KKT factorization:
//! 2 ms at order 8, 0.8–1.2 s at 32, 50–100 s at 64.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use deltasigma::fir::MAX_FIR_ORDER;
use deltasigma::noise::{peak_gain, weighted_autocorrelation};
use drive_math::Rational;

// Links the static BLAS and LAPACK that Clarabel's PSD cone calls (see lapack-static/build.rs).
use lapack_static as _;

/// The objective handed to Clarabel is OBJECTIVE_SCALE·bᵀQb/q₀, as in the FMU's
/// relaxations: Clarabel's relative gap is gap/max(1, |cost|), and bᵀQb/q₀ is typically
/// 1e-2…1e-1.
pub const OBJECTIVE_SCALE: f64 = 1e3;

/// A conic program in Clarabel's form: minimize ½xᵀPx + qᵀx s.t. b − Ax ∈ cones.
pub struct ConicProblem {
    pub p: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
}

/// The SDP's design: b (b₀ = 1), Clarabel's status, primal and dual cost, iterations.
pub struct KypSolution {
    pub b: Vec<f64>,
    pub status: SolverStatus,
    pub obj: f64,
    pub obj_dual: f64,
    pub iterations: u32,
}

/// Index of entry (i, j), i ≤ j, in the column-major upper-triangular vectorization.
fn svec_index(i: usize, j: usize) -> usize {
    debug_assert!(i <= j);
    j * (j + 1) / 2 + i
}

/// Builds the KYP SDP for order m, bound γ and normalized Toeplitz weights qn[0..=m]
/// (objective ½xᵀPx = Σ b_i b_j qn_|i−j|).
pub fn build_kyp(m: usize, gamma: f64, qn: &[f64]) -> ConicProblem {
    let nb = m + 1;
    let nx = m * (m + 1) / 2;
    let nvar = nb + nx;
    let dim = m + 2;
    let npsd = dim * (dim + 1) / 2;
    let nrows = 1 + npsd;
    let sqrt2 = std::f64::consts::SQRT_2;
    let row = |i: usize, j: usize| 1 + svec_index(i, j);
    let mut p_colptr = vec![0];
    let (mut p_rowval, mut p_nzval) = (vec![], vec![]);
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
    let mut colptr = vec![0];
    let (mut rowval, mut nzval) = (vec![], vec![]);
    for i in 0..nb {
        if i == 0 {
            rowval.push(0);
            nzval.push(1.0);
        }
        rowval.push(row(i, m + 1));
        nzval.push(-sqrt2);
        colptr.push(rowval.len());
    }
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
    h[0] = 1.0;
    h[row(0, 0)] = gamma * gamma;
    h[row(m + 1, m + 1)] = 1.0;
    ConicProblem {
        p,
        q: vec![0.0; nvar],
        a,
        b: h,
        cones: vec![
            SupportedConeT::ZeroConeT(1),
            SupportedConeT::PSDTriangleConeT(dim),
        ],
    }
}

/// Clarabel settings of the KYP SDP. 1e-9 gives a gap ≲ 1e-9 relative in 10–16 iterations
/// for orders 4…32.
pub fn solver_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 100,
        time_limit: 300.0,
        tol_gap_abs: 1e-9,
        tol_gap_rel: 1e-9,
        tol_feas: 1e-9,
        presolve_enable: false,
        chordal_decomposition_enable: false,
        ..DefaultSettings::default()
    }
}

/// The design by the KYP SDP, with the FMU design's input validation and a 1e-6 peak check;
/// `scale` multiplies the objective handed to Clarabel ([`OBJECTIVE_SCALE`]).
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN peak gain is refused
pub fn design_kyp(
    y: &Rational,
    order: usize,
    h_inf: f64,
    settings: DefaultSettings<f64>,
    scale: f64,
) -> Result<KypSolution, String> {
    if order == 0 || order > MAX_FIR_ORDER || !h_inf.is_finite() || h_inf <= 1.0 {
        return Err("fir_order/h_inf: out of range".to_string());
    }
    let q = weighted_autocorrelation(y, order);
    if q.iter().any(|v| !v.is_finite()) || q[0] <= 0.0 {
        return Err("design_slip: invalid weight".to_string());
    }
    let qn: Vec<f64> = q.iter().map(|v| scale * v / q[0]).collect();
    let prob = build_kyp(order, h_inf, &qn);
    let mut solver = DefaultSolver::new(&prob.p, &prob.q, &prob.a, &prob.b, &prob.cones, settings)
        .map_err(|e| format!("solver setup failed: {e}"))?;
    solver.solve();
    let s = &solver.solution;
    if !matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Err(format!("h_inf: KYP SDP status {:?}", s.status));
    }
    let mut b: Vec<f64> = s.x[..=order].to_vec();
    b[0] = 1.0;
    let (peak, _) = peak_gain(&b, &[1.0]);
    if !(peak <= h_inf + 1e-6) {
        return Err(format!("h_inf: KYP SDP peak {peak}"));
    }
    Ok(KypSolution {
        b,
        status: s.status,
        obj: s.obj_val,
        obj_dual: s.obj_val_dual,
        iterations: s.iterations,
    })
}
