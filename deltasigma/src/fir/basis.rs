//! The coefficient space of the motor-aware FIR design. Unconstrained, the variables are b
//! itself. With a signal-band zero the NTF must vanish at e^{±jω₀}: two linear equalities on
//! b, which are a change of variables instead: B(z) = P(z)·C(z) with
//! P(z) = 1 − 2cos ω₀·z⁻¹ + z⁻², so b = T·c (T the convolution matrix of p) for any c with
//! c₀ = 1 spans exactly the FIR NTFs of order m with b₀ = 1 and that zero pair. The design
//! then optimizes over c; objective, constraints and certificate are unchanged in b, their
//! gradients map back by Tᵀ.

use nalgebra::DMatrix;

/// b = T·c over the design's variables c (c₀ = 1 fixed).
#[derive(Clone, Debug)]
pub(crate) enum Basis {
    /// c = b.
    Identity,
    /// b = p ∗ c with p = [1, −2cos ω₀, 1]: B(e^{±jω₀}) = 0.
    BandZero { p: [f64; 3] },
}

impl Basis {
    /// The basis of order-`order` FIR NTFs with a zero pair at ±ω₀ (radians per sample).
    pub(crate) fn band_zero(order: usize, w0: f64) -> Result<Basis, String> {
        if order < 3 {
            return Err(format!("fir_order: must be >= 3 with fir_band_zero (the zero pair takes two coefficients), got {order}"));
        }
        if !(0.0..std::f64::consts::PI).contains(&w0) {
            return Err(format!(
                "eval_frequency: the band zero must lie in [0, fs/2), got ω₀ = {w0} rad/sample"
            ));
        }
        Ok(Basis::BandZero {
            p: [1.0, -2.0 * w0.cos(), 1.0],
        })
    }

    /// Number of variables (c₀ included) for an NTF of order m.
    pub(crate) fn vars(&self, m: usize) -> usize {
        match self {
            Basis::Identity => m + 1,
            Basis::BandZero { .. } => m - 1,
        }
    }

    /// b = T·c.
    pub(crate) fn expand(&self, c: &[f64]) -> Vec<f64> {
        match self {
            Basis::Identity => c.to_vec(),
            Basis::BandZero { p } => {
                let mut b = vec![0.0; c.len() + 2];
                for (k, &ck) in c.iter().enumerate() {
                    for (i, &pi) in p.iter().enumerate() {
                        b[k + i] += pi * ck;
                    }
                }
                b
            }
        }
    }

    /// Tᵀ·g for a gradient g with respect to b.
    pub(crate) fn reduce(&self, g: &[f64]) -> Vec<f64> {
        match self {
            Basis::Identity => g.to_vec(),
            Basis::BandZero { p } => (0..g.len() - 2)
                .map(|k| p[0] * g[k] + p[1] * g[k + 1] + p[2] * g[k + 2])
                .collect(),
        }
    }

    /// Tᵀ·H·T for a symmetric matrix H with respect to b.
    pub(crate) fn reduce_sym(&self, h: DMatrix<f64>) -> DMatrix<f64> {
        match self {
            Basis::Identity => h,
            Basis::BandZero { .. } => {
                let n = h.nrows();
                let t = self.matrix(n - 1);
                t.transpose() * h * t
            }
        }
    }

    /// T for an NTF of order m, (m+1) × vars(m).
    fn matrix(&self, m: usize) -> DMatrix<f64> {
        let nv = self.vars(m);
        DMatrix::from_fn(m + 1, nv, |i, k| {
            let e = vec_unit(nv, k);
            self.expand(&e)[i]
        })
    }

    /// The coefficient of c_k in B(e^{jω}) = Σ_i b_i e^{−jiω}: (Re, Im) of Σ_i T_ik e^{−jiω}.
    pub(crate) fn coefficient(&self, k: usize, w: f64) -> (f64, f64) {
        match self {
            Basis::Identity => {
                let (s, c) = (k as f64 * w).sin_cos();
                (c, -s)
            }
            Basis::BandZero { p } => p.iter().enumerate().fold((0.0, 0.0), |(re, im), (i, &pi)| {
                let (s, c) = ((k + i) as f64 * w).sin_cos();
                (re + pi * c, im - pi * s)
            }),
        }
    }

    /// Whether that coefficient's imaginary part can be nonzero: Im B vanishes at ω ∈ {0, π},
    /// and b₀ = c₀ enters B as a real constant when c = b.
    pub(crate) fn has_imaginary(&self, k: usize, w: f64) -> bool {
        let edge = w == 0.0 || w == std::f64::consts::PI;
        match self {
            Basis::Identity => k > 0 && !edge,
            Basis::BandZero { .. } => !edge,
        }
    }
}

fn vec_unit(n: usize, k: usize) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[k] = 1.0;
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(b: &[f64], w: f64) -> (f64, f64) {
        b.iter().enumerate().fold((0.0, 0.0), |(re, im), (i, &x)| {
            (re + x * (i as f64 * w).cos(), im - x * (i as f64 * w).sin())
        })
    }

    #[test]
    fn band_zero_coefficients_vanish_at_the_zero_and_keep_b0() {
        let w0 = 2.0 * std::f64::consts::PI * 50.0 / 1e5;
        let basis = Basis::band_zero(8, w0).unwrap();
        assert_eq!(basis.vars(8), 7);
        let c = [1.0, -0.3, 0.2, 0.05, -0.1, 0.4, 0.01];
        let b = basis.expand(&c);
        assert_eq!((b.len(), b[0]), (9, 1.0));
        let (re, im) = at(&b, w0);
        assert!(re.hypot(im) < 1e-15, "|B(e^jw0)| = {}", re.hypot(im));
    }

    #[test]
    fn coefficients_and_reductions_are_the_transposed_map() {
        let basis = Basis::band_zero(6, 0.7).unwrap();
        let t = basis.matrix(6);
        let g = [0.3, -1.0, 2.0, 0.5, 0.25, -0.75, 1.5];
        let tg = t.transpose() * nalgebra::DVector::from_column_slice(&g);
        for (k, v) in basis.reduce(&g).iter().enumerate() {
            assert!((v - tg[k]).abs() < 1e-15);
        }
        for k in 0..basis.vars(6) {
            let col: Vec<f64> = (0..7).map(|i| t[(i, k)]).collect();
            let (re, im) = at(&col, 1.1);
            let (cr, ci) = basis.coefficient(k, 1.1);
            assert!((re - cr).abs() < 1e-14 && (im - ci).abs() < 1e-14);
        }
    }

    fn paper_weight(slip: f64) -> drive_math::Rational {
        let motor = drive_math::ElectricalParams {
            rs: 17.7,
            rr: 13.8,
            ls: 0.4592,
            lr: 0.4570,
            lm: 0.4425,
        };
        crate::fir::fir_weight(&motor, slip, 1e5)
    }

    /// The band-zero design at the paper's motor: the zero is exact, the peak at h_inf, the
    /// design certified (duality gap), never better than the unconstrained optimum, and not
    /// worse than the optimum of a dense-grid relaxation (a lower bound computed without the
    /// polish or its certificate).
    #[test]
    fn band_zero_designs_are_exact_certified_and_optimal() {
        let w0 = 2.0 * std::f64::consts::PI * 50.0 / 1e5;
        for (slip, order, h_inf) in [
            (0.043, 8, 1.5),
            (0.2, 8, 1.5),
            (0.6, 8, 1.5),
            (0.2, 16, 1.5),
            (0.2, 16, 1.3),
            (0.6, 32, 1.5),
        ] {
            let y = paper_weight(slip);
            let basis = Basis::band_zero(order, w0).unwrap();
            let (b, r) = crate::fir::design_in(&y, order, h_inf, true, &basis).unwrap();
            let (re, im) = at(&b, w0);
            assert!(re.hypot(im) < 1e-9, "|NTF(e^jw0)| = {:e}", re.hypot(im));
            let (peak, _) = crate::noise::peak_gain(&b, &[1.0]);
            assert!(peak <= h_inf * (1.0 + 1e-12), "peak {peak}");
            assert!(
                r.polished && r.objective - r.lower_bound <= 1e-9 * r.objective,
                "{r:?}"
            );
            let (_, free) = crate::fir::design_motor_fir(&y, order, h_inf, true).unwrap();
            assert!(
                r.objective >= free.objective,
                "the constraint cannot lower the optimum"
            );
            let dense =
                crate::fir::relaxation::dense_relaxation_bound(&y, order, h_inf, &basis, 4000);
            assert!(
                r.objective >= dense * (1.0 - 1e-9) && r.objective <= dense * (1.0 + 1e-4),
                "{} vs dense bound {dense}",
                r.objective
            );
        }
    }

    /// Infeasible is a finding, not a failure: the relaxation on the first grid has no
    /// point, so neither has the design (it constrains b more).
    #[test]
    fn an_order_8_band_zero_ntf_cannot_stay_below_1_3() {
        let w0 = 2.0 * std::f64::consts::PI * 50.0 / 1e5;
        let e =
            crate::fir::synthesize_motor_fir_with_zero(&paper_weight(0.2), 8, 1.3, w0).unwrap_err();
        assert!(e.starts_with("h_inf: motor FIR design infeasible"), "{e}");
    }

    #[test]
    fn band_zero_needs_order_3_and_a_frequency_below_nyquist() {
        assert!(Basis::band_zero(2, 0.1)
            .unwrap_err()
            .starts_with("fir_order"));
        assert!(Basis::band_zero(8, 4.0)
            .unwrap_err()
            .starts_with("eval_frequency"));
        assert!(Basis::band_zero(8, f64::NAN).is_err());
    }
}
