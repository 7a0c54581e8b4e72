//! Step 1 of the design: the relaxation of the semi-infinite program on a finite frequency
//! set Ω, a second-order cone program solved by Clarabel. On Ω the constraint |B(e^{jω})| ≤ γ
//! is one cone (γ, Re B, Im B) ∈ SOC₃ per frequency; the objective bᵀQ̃b is Clarabel's
//! quadratic cost (dense upper triangle of P, (m+1)²/2 entries), so the KKT system is small
//! (m+1 variables, 3|Ω| cone rows, each dense in b). The optimum is a lower bound of the
//! design's optimum for any Ω.

use super::basis::Basis;
use super::TIME_LIMIT_S;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

/// The objective handed to Clarabel is OBJECTIVE_SCALE·bᵀQb/q₀ (bᵀQb/q₀ ≤ 1, the value of
/// the feasible b = [1, 0, …]). Clarabel's relative gap is gap/max(1, |cost|): with the
/// optimum of bᵀQb/q₀ typically 1e-2…1e-1, the scale keeps the cost ≥ 1 so that the gap
/// tolerance is relative to the design objective.
pub(super) const OBJECTIVE_SCALE: f64 = 1e3;

/// A conic program in Clarabel's form: minimize ½xᵀPx + qᵀx s.t. b − Ax ∈ cones.
pub(crate) struct ConicProblem {
    pub p: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
}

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
    prob: &ConicProblem,
    settings: DefaultSettings<f64>,
) -> Result<Solved, String> {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut solver =
            DefaultSolver::new(&prob.p, &prob.q, &prob.a, &prob.b, &prob.cones, settings)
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

/// Clarabel settings of the relaxations. The relaxation only seeds the polish, whose result
/// is certified independently, so 1e-8 suffices: Clarabel reports Solved in 11–16
/// iterations for orders 8…64 (at 1e-10 some end AlmostSolved, at 1e-12 most end
/// AlmostSolved or InsufficientProgress: Q̃ is ill-conditioned). In the fallback the 1e-8
/// gap bounds the suboptimality. (Clarabel's chordal decomposition, off by default, exists
/// only with its `sdp` feature, which the FMU does not build.)
pub(crate) fn socp_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 200,
        time_limit: TIME_LIMIT_S,
        tol_gap_abs: 1e-8,
        tol_gap_rel: 1e-8,
        tol_feas: 1e-8,
        presolve_enable: false,
        ..DefaultSettings::default()
    }
}

/// The relaxation on the frequency set ws: minimize bᵀQ̃b (qs = OBJECTIVE_SCALE·qn) s.t.
/// b₀ = 1 and ‖(Re B(e^{jω_i}), Im B(e^{jω_i}))‖ ≤ γ, over b = T·c (`basis`). Variables x =
/// c; rows: one zero cone (c₀ = 1; c₀ stays a variable so that Clarabel's cost is the whole
/// objective and its relative gap is relative to it), then (γ, Re B, Im B) per frequency.
pub(super) fn build_relaxation(qs: &[f64], basis: &Basis, gamma: f64, ws: &[f64]) -> ConicProblem {
    let nv = basis.vars(qs.len() - 1);
    let q_c = basis.reduce_sym(DMatrix::from_fn(qs.len(), qs.len(), |i, j| {
        qs[i.abs_diff(j)]
    }));
    // P: dense upper triangle, 2·(TᵀQ̃T) scaled (½xᵀPx = S·bᵀQ̃b).
    let mut pc = Vec::with_capacity(nv + 1);
    let mut pr = Vec::with_capacity(nv * (nv + 1) / 2);
    let mut pv = Vec::with_capacity(nv * (nv + 1) / 2);
    pc.push(0);
    for j in 0..nv {
        for i in 0..=j {
            pr.push(i);
            pv.push(2.0 * q_c[(i, j)]);
        }
        pc.push(pr.len());
    }
    let p = CscMatrix::new(nv, nv, pc, pr, pv);
    let nrows = 1 + 3 * ws.len();
    let mut ac = Vec::with_capacity(nv + 1);
    let mut ar = Vec::with_capacity(1 + 2 * nv * ws.len());
    let mut av = Vec::with_capacity(1 + 2 * nv * ws.len());
    ac.push(0);
    for k in 0..nv {
        if k == 0 {
            ar.push(0);
            av.push(1.0);
        }
        for (i, &w) in ws.iter().enumerate() {
            // (Re, Im) of c_k's coefficient in B(e^{jω}); s = h − Ax.
            let (re, im) = basis.coefficient(k, w);
            ar.push(1 + 3 * i + 1);
            av.push(-re);
            // Im B vanishes exactly at ω ∈ {0, π} (and for b₀): no structural entry.
            if basis.has_imaginary(k, w) {
                ar.push(1 + 3 * i + 2);
                av.push(-im);
            }
        }
        ac.push(ar.len());
    }
    let a = CscMatrix::new(nrows, nv, ac, ar, av);
    let mut h = vec![0.0; nrows];
    h[0] = 1.0;
    for i in 0..ws.len() {
        h[1 + 3 * i] = gamma;
    }
    let mut cones = Vec::with_capacity(1 + ws.len());
    cones.push(SupportedConeT::ZeroConeT(1));
    cones.extend(std::iter::repeat_n(
        SupportedConeT::SecondOrderConeT(3),
        ws.len(),
    ));
    ConicProblem {
        p,
        q: vec![0.0; nv],
        a,
        b: h,
        cones,
    }
}

/// A solved relaxation: its variables c (c₀ = 1), b = T·c, whether Clarabel solved it to
/// its tolerances, the lower bound it gives, and Clarabel's status and iterations.
pub(super) struct Relaxation {
    pub c: Vec<f64>,
    pub b: Vec<f64>,
    pub accurate: bool,
    /// min(primal, dual objective) in units of bᵀQb/q₀: a lower bound of the design's optimum.
    pub bound: f64,
    pub status: SolverStatus,
    pub iterations: u32,
}

/// Builds and solves the relaxation on `ws` within `time_limit` seconds. Errors (message
/// starts with the parameter name) for a solver failure, an infeasible relaxation (then the
/// design is infeasible too), the time limit, and a non-finite solution.
pub(super) fn solve(
    qs: &[f64],
    basis: &Basis,
    h_inf: f64,
    ws: &[f64],
    time_limit: f64,
) -> Result<Relaxation, String> {
    let nv = basis.vars(qs.len() - 1);
    let prob = build_relaxation(qs, basis, h_inf, ws);
    let settings = DefaultSettings {
        time_limit,
        ..socp_settings()
    };
    let sol = run_clarabel(&prob, settings)
        .map_err(|e| format!("h_inf: motor FIR design failed ({e})"))?;
    let accurate = match sol.status {
        SolverStatus::Solved => true,
        SolverStatus::AlmostSolved => (sol.obj - sol.obj_dual).abs() <= 1e-7 * sol.obj.abs(),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(format!(
                "h_inf: motor FIR design infeasible for h_inf = {h_inf}"
            ));
        }
        SolverStatus::MaxTime => return Err(super::timeout_error(qs.len() - 1, h_inf)),
        _ => false,
    };
    let mut c: Vec<f64> = sol.x.get(..nv).map(|s| s.to_vec()).unwrap_or_default();
    if c.len() != nv || c.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "h_inf: motor FIR design failed (solver status {:?} after {} iterations, non-finite solution)",
            sol.status, sol.iterations
        ));
    }
    c[0] = 1.0;
    let b = basis.expand(&c);
    let bound = sol.obj_dual.min(sol.obj) / OBJECTIVE_SCALE;
    Ok(Relaxation {
        c,
        b,
        accurate,
        bound,
        status: sol.status,
        iterations: sol.iterations,
    })
}

/// The optimum of the relaxation on n + 1 uniform frequencies over `basis`: a lower bound of
/// the design's objective bᵀQb/q₀ (a test cross-check, without the polish).
#[cfg(test)]
pub(crate) fn dense_relaxation_bound(
    y: &drive_math::Rational,
    order: usize,
    h_inf: f64,
    basis: &Basis,
    n: usize,
) -> f64 {
    let q = crate::noise::weighted_autocorrelation(y, order);
    let qs: Vec<f64> = q.iter().map(|v| OBJECTIVE_SCALE * v / q[0]).collect();
    let ws: Vec<f64> = (0..=n)
        .map(|i| std::f64::consts::PI * i as f64 / n as f64)
        .collect();
    let prob = build_relaxation(&qs, basis, h_inf, &ws);
    let sol = run_clarabel(&prob, socp_settings()).unwrap();
    sol.obj_dual.min(sol.obj) / OBJECTIVE_SCALE
}
