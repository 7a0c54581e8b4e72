//! The linearized per-phase stator admittance Y(s) of eq. (2) and its discretization.

/// Electrical parameters of the induction motor (Table of motor parameters in the paper).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElectricalParams {
    pub rs: f64,
    pub rr: f64,
    pub ls: f64,
    pub lr: f64,
    pub lm: f64,
}

impl Default for ElectricalParams {
    fn default() -> Self {
        ElectricalParams {
            rs: 17.7,
            rr: 13.8,
            ls: 0.4592,
            lr: 0.4570,
            lm: 0.4425,
        }
    }
}

impl ElectricalParams {
    /// Leakage coefficient Δ = 1 − Lm²/(Ls·Lr).
    pub fn leakage(&self) -> f64 {
        1.0 - self.lm * self.lm / (self.ls * self.lr)
    }

    /// Checks that the parameters describe a physical motor. `names` gives the variable
    /// names (Rs, Rr, Ls, Lr, Lm) used in the error, which reads "<name>: <reason>".
    pub fn validate(&self, names: [&str; 5]) -> Result<(), String> {
        let values = [self.rs, self.rr, self.ls, self.lr, self.lm];
        for (v, n) in values.iter().zip(names.iter()) {
            if !v.is_finite() {
                return Err(format!("{n}: must be finite, got {v}"));
            }
            if *v <= 0.0 {
                return Err(format!("{n}: must be > 0, got {v}"));
            }
        }
        if self.lm * self.lm >= self.ls * self.lr {
            return Err(format!(
                "{}: Lm² = {} must be < Ls·Lr = {} (leakage must be positive)",
                names[4],
                self.lm * self.lm,
                self.ls * self.lr
            ));
        }
        Ok(())
    }
}

/// A rational transfer function; `num` and `den` in descending powers of the variable
/// (s for continuous time) or in ascending powers of z⁻¹ for discrete time.
#[derive(Clone, Debug, PartialEq)]
pub struct Rational {
    pub num: Vec<f64>,
    pub den: Vec<f64>,
}

/// Y(s) of eq. (2) at slip `slip`, descending powers of s:
/// (σ/Ls·s + Rr/(Ls·Lr)) / (σΔ·s² + (Rr/Lr + σRs/Ls)·s + Rr·Rs/(Lr·Ls)).
pub fn admittance(p: &ElectricalParams, slip: f64) -> Rational {
    let delta = p.leakage();
    Rational {
        num: vec![slip / p.ls, p.rr / (p.ls * p.lr)],
        den: vec![
            slip * delta,
            p.rr / p.lr + slip * p.rs / p.ls,
            p.rr * p.rs / (p.lr * p.ls),
        ],
    }
}

/// Bilinear transform (no prewarp) s = 2·fs·(1 − z⁻¹)/(1 + z⁻¹) of a continuous-time
/// rational function with deg(num) ≤ deg(den). Returns coefficients in ascending powers of
/// z⁻¹, normalized so that den[0] = 1.
pub fn bilinear(ct: &Rational, fs: f64) -> Rational {
    let n = ct.den.len() - 1;
    assert!(
        ct.num.len() <= ct.den.len(),
        "bilinear: improper transfer function"
    );
    let k = 2.0 * fs;
    // Σ_i c_i s^(n-i) · (1+z⁻¹)^n  =  Σ_i c_i k^(n-i) (1−z⁻¹)^(n-i) (1+z⁻¹)^i
    let expand = |coeffs: &[f64]| -> Vec<f64> {
        let pad = n + 1 - coeffs.len();
        let mut out = vec![0.0; n + 1];
        for (j, &c) in coeffs.iter().enumerate() {
            let power = n - (j + pad); // power of s
            let mut poly = vec![c * k.powi(power as i32)];
            for _ in 0..power {
                poly = poly_mul(&poly, &[1.0, -1.0]);
            }
            for _ in 0..(n - power) {
                poly = poly_mul(&poly, &[1.0, 1.0]);
            }
            for (o, p) in out.iter_mut().zip(poly.iter()) {
                *o += p;
            }
        }
        out
    };
    let mut num = expand(&ct.num);
    let mut den = expand(&ct.den);
    let d0 = den[0];
    num.iter_mut().for_each(|c| *c /= d0);
    den.iter_mut().for_each(|c| *c /= d0);
    Rational { num, den }
}

/// Frequency response of a continuous-time rational function (descending powers of s) at s = jω.
pub fn eval_s(r: &Rational, w: f64) -> nalgebra::Complex<f64> {
    let s = nalgebra::Complex::new(0.0, w);
    let horner = |c: &[f64]| {
        c.iter()
            .fold(nalgebra::Complex::new(0.0, 0.0), |acc, &x| acc * s + x)
    };
    horner(&r.num) / horner(&r.den)
}

/// Product of two polynomials given by their coefficient vectors (same ordering convention;
/// the convolution of the vectors). An empty factor gives an empty product.
pub fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn admittance_matches_eq2_at_a_frequency() {
        let p = ElectricalParams::default();
        let slip = 0.2;
        let w = 2.0 * std::f64::consts::PI * 50.0;
        let y = eval_s(&admittance(&p, slip), w);
        let (re, im) = (y.re, y.im);
        // Eq. (2) written out directly.
        let d = p.leakage();
        let num = (p.rr / (p.ls * p.lr), slip / p.ls * w);
        let den = (
            p.rr * p.rs / (p.lr * p.ls) - slip * d * w * w,
            (p.rr / p.lr + slip * p.rs / p.ls) * w,
        );
        let dd = den.0 * den.0 + den.1 * den.1;
        let expect = (
            (num.0 * den.0 + num.1 * den.1) / dd,
            (num.1 * den.0 - num.0 * den.1) / dd,
        );
        assert!((re - expect.0).abs() < 1e-12 && (im - expect.1).abs() < 1e-12);
    }

    #[test]
    fn bilinear_preserves_dc_gain_and_maps_nyquist() {
        let p = ElectricalParams::default();
        let ct = admittance(&p, 0.6);
        let dt = bilinear(&ct, 1e5);
        let dc_ct = ct.num.last().unwrap() / ct.den.last().unwrap();
        let dc_dt = dt.num.iter().sum::<f64>() / dt.den.iter().sum::<f64>();
        // Summing coefficients of size (2·fs)²·σΔ that cancel at z = 1 loses ~1e-10.
        assert!((dc_ct - dc_dt).abs() < 1e-9 * dc_ct.abs());
        assert_eq!(dt.den[0], 1.0);
        // s → ∞ maps to z = −1: a strictly proper Y gives zero gain at Nyquist.
        let alt = |c: &[f64]| {
            c.iter()
                .enumerate()
                .map(|(i, x)| if i % 2 == 0 { *x } else { -*x })
                .sum::<f64>()
        };
        assert!(alt(&dt.num).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_offending_parameter() {
        let names = ["Rs", "Rr", "Ls", "Lr", "Lm"];
        let mut p = ElectricalParams::default();
        assert!(p.validate(names).is_ok());
        p.lm = 0.5;
        assert!(p.validate(names).unwrap_err().starts_with("Lm:"));
        p = ElectricalParams {
            rr: -1.0,
            ..Default::default()
        };
        assert!(p.validate(names).unwrap_err().starts_with("Rr:"));
        p = ElectricalParams {
            ls: f64::NAN,
            ..Default::default()
        };
        assert!(p.validate(names).unwrap_err().starts_with("Ls:"));
    }

    /// Δ = 1 − Lm²/(Ls·Lr) on numbers where it is exact: Ls = 2, Lr = 8, Lm = 2 gives 3/4.
    #[test]
    fn leakage_is_one_minus_the_coupling_squared() {
        let p = ElectricalParams {
            ls: 2.0,
            lr: 8.0,
            lm: 2.0,
            ..Default::default()
        };
        assert_eq!(p.leakage(), 0.75);
    }

    /// The bilinear transform at 2·fs = 1 of Y = 1/(s² + 3s + 2) and of (s + 5)/(s² + 3s + 2),
    /// expanded by hand: den (1 − z⁻¹)² + 3(1 − z⁻²) + 2(1 + z⁻¹)² = 6 + 2z⁻¹ + 0z⁻², num
    /// (1 + z⁻¹)² and (1 − z⁻²) + 5(1 + z⁻¹)² = 6 + 10z⁻¹ + 4z⁻², all over 6.
    #[test]
    fn bilinear_of_second_order_functions_by_hand() {
        let den = vec![1.0, 3.0, 2.0];
        let dt = bilinear(
            &Rational {
                num: vec![1.0],
                den: den.clone(),
            },
            0.5,
        );
        let close = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15)
        };
        assert!(close(&dt.den, &[1.0, 1.0 / 3.0, 0.0]), "{:?}", dt.den);
        assert!(
            close(&dt.num, &[1.0 / 6.0, 2.0 / 6.0, 1.0 / 6.0]),
            "{:?}",
            dt.num
        );
        let dt = bilinear(
            &Rational {
                num: vec![1.0, 5.0],
                den,
            },
            0.5,
        );
        assert!(
            close(&dt.num, &[1.0, 10.0 / 6.0, 4.0 / 6.0]),
            "{:?}",
            dt.num
        );
        // first order at fs = 1e3: 1/(R + L s) -> (1 + z⁻¹)/((R + Lk) + (R − Lk) z⁻¹), k = 2 fs
        let (r, l, k) = (3.0, 0.01, 2e3);
        let dt = bilinear(
            &Rational {
                num: vec![1.0],
                den: vec![l, r],
            },
            1e3,
        );
        assert!(
            close(&dt.den, &[1.0, (r - l * k) / (r + l * k)]),
            "{:?}",
            dt.den
        );
        assert!(
            close(&dt.num, &[1.0 / (r + l * k), 1.0 / (r + l * k)]),
            "{:?}",
            dt.num
        );
    }

    /// (s + 1)/(s² + 2s + 5) at ω = 2: (1 + 2j)/(1 + 4j) = (9 − 2j)/17.
    #[test]
    fn eval_s_is_the_ratio_of_the_polynomials_at_j_omega() {
        let y = eval_s(
            &Rational {
                num: vec![1.0, 1.0],
                den: vec![1.0, 2.0, 5.0],
            },
            2.0,
        );
        assert!(
            (y.re - 9.0 / 17.0).abs() < 1e-15 && (y.im + 2.0 / 17.0).abs() < 1e-15,
            "{y}"
        );
    }

    #[test]
    fn poly_mul_is_the_convolution() {
        assert_eq!(poly_mul(&[1.0, 2.0], &[3.0, 1.0]), [3.0, 7.0, 2.0]);
        assert_eq!(poly_mul(&[2.0], &[1.0, -1.0, 4.0]), [2.0, -2.0, 8.0]);
        assert!(poly_mul(&[1.0, 2.0], &[]).is_empty());
        assert!(poly_mul(&[], &[1.0]).is_empty());
    }
}
