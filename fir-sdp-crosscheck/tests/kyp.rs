//! The two exact methods agree: the FMU's certified exchange design of the motor-aware FIR
//! NTF and the KYP SDP, on the paper's motor.

use deltasigma::fir::{fir_weight, synthesize_motor_fir, synthesize_motor_fir_with_report};
use deltasigma::noise::{peak_gain, weighted_autocorrelation};
use drive_math::{ElectricalParams, Rational};
use fir_sdp_crosscheck::{design_kyp, solver_settings, OBJECTIVE_SCALE};
use std::time::Instant;

const FS: f64 = 1e5;

fn yhat(slip: f64) -> Rational {
    fir_weight(&ElectricalParams::default(), slip, FS)
}

/// bᵀQb for Toeplitz Q = (q_|i−j|), by the double sum.
fn objective(b: &[f64], q: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..b.len() {
        for j in 0..b.len() {
            s += b[i] * b[j] * q[i.abs_diff(j)];
        }
    }
    s
}

/// Normalized weights qn = q/q₀ of order m at `y`.
fn normalized_weights(y: &Rational, m: usize) -> Vec<f64> {
    let q = weighted_autocorrelation(y, m);
    q.iter().map(|v| v / q[0]).collect()
}

/// Orders 1…16: the SDP's objective is the design's to the SDP's accuracy (~1e-8), never
/// below it by more than the certificate's gap.
#[test]
fn agrees_with_kyp_sdp() {
    for &(slip, m, h) in &[
        (0.2, 1usize, 1.5),
        (0.2, 2, 1.2),
        (0.043, 4, 1.3),
        (0.6, 6, 3.0),
        (0.043, 8, 1.5),
        (0.2, 8, 1.5),
        (0.6, 8, 1.5),
        (1.0, 8, 1.1),
        (0.043, 12, 2.0),
        (0.2, 16, 1.5),
    ] {
        let y = yhat(slip);
        let qn = normalized_weights(&y, m);
        let (b, r) = synthesize_motor_fir_with_report(&y, m, h).unwrap();
        let bs = design_kyp(&y, m, h, solver_settings(), OBJECTIVE_SCALE)
            .unwrap()
            .b;
        let (f, fs) = (objective(&b, &qn), objective(&bs, &qn));
        let d = (fs - f) / f;
        let db = b
            .iter()
            .zip(&bs)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        println!(
            "σ={slip} m={m} h_inf={h}: exchange {f:.14e}, SDP {fs:.14e} (SDP − exchange \
             {d:+.2e} relative, max|Δb| {db:.1e}), dual gap {:+.1e}",
            (r.objective - r.lower_bound) / r.lower_bound
        );
        assert!((r.objective - f).abs() <= 1e-12 * f);
        // The SDP is solved to ~1e-8; the polished design is optimal to its dual gap.
        assert!((-1e-9..=1e-6).contains(&d), "SDP − exchange = {d:e}");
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

/// Informal timing, no assertion: `cargo test … design_times -- --nocapture`. The design
/// and the KYP SDP (orders 8, 16 and one run at 32), medians.
#[test]
fn design_times() {
    let y = yhat(0.2);
    for (m, runs) in [(8usize, 9usize), (16, 3), (32, 1)] {
        let dt = median_ms(9, || {
            synthesize_motor_fir(&y, m, 1.5).unwrap();
        });
        let mut it = 0;
        let dt_sdp = median_ms(runs, || {
            it = design_kyp(&y, m, 1.5, solver_settings(), OBJECTIVE_SCALE)
                .unwrap()
                .iterations;
        });
        println!(
            "order {m:2}: exchange+Newton {dt:8.3} ms, KYP SDP {dt_sdp:8.3} ms ({it} iterations)"
        );
    }
}

/// The KYP SDP at order 64 takes 50–100 s (Clarabel factors the dense (66·67/2)² PSD
/// block of the KKT system with QDLDL every iteration): `-- --ignored --nocapture`.
/// It must also agree with the design at order 64, as `agrees_with_kyp_sdp` checks ≤ 16.
#[test]
#[ignore]
fn kyp_design_time_order_64() {
    let y = yhat(0.2);
    let t = Instant::now();
    let s = design_kyp(&y, 64, 1.5, solver_settings(), OBJECTIVE_SCALE).unwrap();
    let qn = normalized_weights(&y, 64);
    let (_, r) = synthesize_motor_fir_with_report(&y, 64, 1.5).unwrap();
    let f_sdp = objective(&s.b, &qn);
    let d = (f_sdp - r.objective) / r.objective;
    println!(
        "KYP SDP order 64: {:.1} s ({} iterations), objective {f_sdp:.12e} vs exchange {:.12e} \
         (SDP − exchange {d:+.2e} relative)",
        t.elapsed().as_secs_f64(),
        s.iterations,
        r.objective
    );
    assert!(
        peak_gain(&s.b, &[1.0]).0 <= 1.5 * (1.0 + 1e-6),
        "SDP design violates h_inf"
    );
    // The certified design is optimal to its duality gap; the SDP is solved to ~1e-8.
    assert!((-1e-9..=1e-6).contains(&d), "SDP − exchange = {d:e}");
}
