//! The designed NTF as the FMU reports it: coefficients and roots, from a zero-pole-gain
//! design, an FIR design or user coefficients, and its JSON. Plain data, no FMI.

use crate::tf::{self, Zpk, C64};
use serde_json::Value;

/// An NTF in both forms: b, a in ascending powers of z⁻¹ with b[0] = a[0] = 1, and its zeros
/// and poles.
#[derive(Clone, Debug, PartialEq)]
pub struct Ntf {
    pub b: Vec<f64>,
    pub a: Vec<f64>,
    pub zeros: Vec<C64>,
    pub poles: Vec<C64>,
}

/// Largest NTF order the modulator runs.
pub const MAX_NTF_ORDER: usize = crate::modulator::MAX_ORDER;

impl Ntf {
    pub fn from_zpk(zpk: &Zpk) -> Ntf {
        let (b, a) = zpk.to_ba();
        Ntf {
            b,
            a,
            zeros: zpk.zeros.clone(),
            poles: zpk.poles.clone(),
        }
    }

    /// FIR NTF b (all poles at z = 0).
    pub fn from_fir(b: Vec<f64>) -> Ntf {
        let n = b.len() - 1;
        Ntf {
            zeros: tf::roots(&b),
            poles: vec![C64::new(0.0, 0.0); n],
            a: vec![1.0],
            b,
        }
    }

    /// Validates and normalizes user coefficients; errors read "<what>: <reason>".
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a pole of NaN magnitude is unstable
    pub fn from_ba(b: &[f64], a: &[f64]) -> Result<Ntf, String> {
        if b.is_empty() || a.is_empty() {
            return Err("b and a must be non-empty".into());
        }
        if b.iter().chain(a).any(|x| !x.is_finite()) {
            return Err("coefficients must be finite".into());
        }
        if b.len().max(a.len()) - 1 > MAX_NTF_ORDER {
            return Err(format!(
                "order {} exceeds the maximum {MAX_NTF_ORDER}",
                b.len().max(a.len()) - 1
            ));
        }
        if a[0] == 0.0 || (b[0] - a[0]).abs() > 1e-12 * a[0].abs() {
            return Err(format!(
                "b[0] must equal a[0] != 0 (NTF(inf) = 1, realizable), got b[0] = {}, a[0] = {}",
                b[0], a[0]
            ));
        }
        let norm = |c: &[f64]| -> Vec<f64> {
            tf::trim_trailing_zeros(c)
                .iter()
                .map(|x| x / a[0])
                .collect()
        };
        let (b, a) = (norm(b), norm(a));
        let poles = tf::roots(&a);
        if let Some(p) = poles.iter().find(|p| !(p.norm() < 1.0)) {
            return Err(format!(
                "unstable: pole {} {:+}j has magnitude {} >= 1",
                p.re,
                p.im,
                p.norm()
            ));
        }
        // Poles at z = 0 of an FIR NTF (trailing zeros of a removed): pad to the order.
        let n = b.len().max(a.len()) - 1;
        let mut poles = poles;
        poles.resize(n, C64::new(0.0, 0.0));
        let mut zeros = tf::roots(&b);
        zeros.resize(n, C64::new(0.0, 0.0));
        Ok(Ntf { b, a, zeros, poles })
    }

    /// Parses `ntf_custom`: `{"b":[…],"a":[…]}` or `{"zeros":[[re,im],…],"poles":[[re,im],…]}`.
    pub fn parse_custom(json: &str) -> Result<Ntf, String> {
        let v: Value = serde_json::from_str(json).map_err(|e| format!("not valid JSON ({e})"))?;
        let obj = v.as_object().ok_or("must be a JSON object")?;
        if let Some(k) = obj
            .keys()
            .find(|k| !["b", "a", "zeros", "poles"].contains(&k.as_str()))
        {
            return Err(format!(
                "unknown key \"{k}\" (the keys are \"b\" and \"a\", or \"zeros\" and \"poles\")"
            ));
        }
        let ba = obj.contains_key("b") || obj.contains_key("a");
        if ba && (obj.contains_key("zeros") || obj.contains_key("poles")) {
            // Both forms, as the `ntf` output gives them: accepted only if they are one NTF.
            let only = |keep: [&str; 2]| {
                let mut o = obj.clone();
                o.retain(|k, _| keep.contains(&k.as_str()));
                Ntf::parse_custom(&Value::Object(o).to_string())
            };
            let (from_ba, from_zp) = (only(["b", "a"])?, only(["zeros", "poles"])?);
            let same = |x: &[f64], y: &[f64]| {
                x.len() == y.len()
                    && x.iter()
                        .zip(y)
                        .all(|(p, q)| (p - q).abs() <= 1e-9 * (1.0 + p.abs()))
            };
            if !(same(&from_ba.b, &from_zp.b) && same(&from_ba.a, &from_zp.a)) {
                return Err("gives both b/a and zeros/poles, and they are different NTFs: give one form (or the ntf output unchanged)".into());
            }
            return Ok(from_ba);
        }
        let numbers = |key: &str| -> Result<Vec<f64>, String> {
            let arr = obj
                .get(key)
                .and_then(Value::as_array)
                .ok_or_else(|| format!("\"{key}\" must be an array of numbers"))?;
            arr.iter()
                .map(|x| {
                    x.as_f64()
                        .ok_or_else(|| format!("\"{key}\" must contain only numbers"))
                })
                .collect()
        };
        let complex = |key: &str| -> Result<Vec<C64>, String> {
            let arr = obj
                .get(key)
                .and_then(Value::as_array)
                .ok_or_else(|| format!("\"{key}\" must be an array of [re, im] pairs"))?;
            arr.iter()
                .map(|x| {
                    match x
                        .as_array()
                        .map(|p| p.iter().map(Value::as_f64).collect::<Vec<_>>())
                    {
                        Some(p) if p.len() == 2 && p.iter().all(Option::is_some) => {
                            Ok(C64::new(p[0].unwrap(), p[1].unwrap()))
                        }
                        _ => Err(format!("\"{key}\" must be an array of [re, im] pairs")),
                    }
                })
                .collect()
        };
        if ba {
            return Ntf::from_ba(&numbers("b")?, &numbers("a")?);
        }
        if obj.contains_key("zeros") || obj.contains_key("poles") {
            let (zeros, poles) = (complex("zeros")?, complex("poles")?);
            if zeros.len() != poles.len() {
                return Err(format!(
                    "{} zeros and {} poles: an NTF needs as many of each",
                    zeros.len(),
                    poles.len()
                ));
            }
            for (name, set) in [("zeros", &zeros), ("poles", &poles)] {
                if set.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
                    return Err(format!("\"{name}\" must be finite"));
                }
                // Real coefficients need every complex root's conjugate.
                for z in set.iter().filter(|z| z.im != 0.0) {
                    if !set
                        .iter()
                        .any(|w| (w - z.conj()).norm() <= 1e-9 * (1.0 + z.norm()))
                    {
                        return Err(format!("\"{name}\": {} {:+}j has no conjugate", z.re, z.im));
                    }
                }
            }
            let zpk = Zpk { zeros, poles };
            let (b, a) = zpk.to_ba();
            return Ntf::from_ba(&b, &a);
        }
        Err("needs either \"b\" and \"a\" or \"zeros\" and \"poles\"".into())
    }

    /// The JSON of the `ntf` variable.
    pub fn to_json(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        let pairs = |v: &[C64]| {
            v.iter()
                .map(|z| format!("[{:?},{:?}]", z.re, z.im))
                .collect::<Vec<_>>()
                .join(",")
        };
        format!(
            "{{\"b\":[{}],\"a\":[{}],\"zeros\":[{}],\"poles\":[{}]}}",
            list(&self.b),
            list(&self.a),
            pairs(&self.zeros),
            pairs(&self.poles)
        )
    }
}

/// ℓ1 norm of the NTF impulse response (the no-overload bound uses it); IIR tails are summed
/// until they are negligible.
pub fn impulse_l1_norm(b: &[f64], a: &[f64]) -> f64 {
    let mut h: Vec<f64> = Vec::new();
    let (mut sum, mut quiet) = (0.0, 0);
    for k in 0..1_000_000usize {
        let mut y = b.get(k).copied().unwrap_or(0.0);
        for i in 1..a.len().min(k + 1) {
            y -= a[i] * h[k - i];
        }
        h.push(y);
        sum += y.abs();
        quiet = if y.abs() <= 1e-16 * sum { quiet + 1 } else { 0 };
        if k >= b.len() && quiet > a.len() {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_ba_round_trips_through_json() {
        let ntf = Ntf::parse_custom(r#"{"b":[1,-2,1],"a":[1,-1,0.5]}"#).unwrap();
        assert_eq!(ntf.b, vec![1.0, -2.0, 1.0]);
        // The ntf output carries both forms, which agree.
        let again = Ntf::parse_custom(&ntf.to_json()).unwrap();
        assert_eq!(again.b, ntf.b);
        assert_eq!(again.a, ntf.a);
        assert!((ntf.zeros[0] - C64::new(1.0, 0.0)).norm() < 1e-6);
    }

    #[test]
    fn custom_zpk_gives_real_coefficients() {
        let ntf =
            Ntf::parse_custom(r#"{"zeros":[[1,0],[1,0]],"poles":[[0.5,0.2],[0.5,-0.2]]}"#).unwrap();
        assert_eq!(ntf.b, vec![1.0, -2.0, 1.0]);
        assert!((ntf.a[1] + 1.0).abs() < 1e-12 && (ntf.a[2] - 0.29).abs() < 1e-12);
    }

    #[test]
    fn malformed_custom_ntfs_are_refused_with_a_reason() {
        for (json, reason) in [
            ("{", "not valid JSON"),
            ("[1,2]", "object"),
            (r#"{"b":[2,1],"a":[1]}"#, "b[0] must equal a[0]"),
            (r#"{"b":[1,1],"a":[1,-1.5]}"#, "unstable"),
            (r#"{"b":[1,"x"],"a":[1]}"#, "only numbers"),
            (r#"{"zeros":[[1,0.1]],"poles":[[0,0]]}"#, "no conjugate"),
            (r#"{"zeros":[[1,0]],"poles":[]}"#, "as many"),
            (r#"{"c":1}"#, "unknown key \"c\""),
            (r#"{}"#, "needs either"),
            (r#"{"b":[1],"a":[1],"c":[]}"#, "unknown key \"c\""),
            (
                r#"{"b":[1,-1],"a":[1],"zeros":[[0.5,0]],"poles":[[0,0]]}"#,
                "different NTFs",
            ),
            (
                r#"{"b":[1,-1],"a":[1],"poles":[[0,0]]}"#,
                "\"zeros\" must be an array",
            ),
            (r#"{"b":[1,true],"a":[1]}"#, "only numbers"),
            (r#"{"zeros":[[1,"0"]],"poles":[[0,0]]}"#, "[re, im] pairs"),
        ] {
            let err = Ntf::parse_custom(json).unwrap_err();
            assert!(err.contains(reason), "{json}: {err}");
        }
    }

    #[test]
    fn l1_norm_of_fir_and_first_order_iir() {
        assert!((impulse_l1_norm(&[1.0, -2.0, 1.0], &[1.0]) - 4.0).abs() < 1e-12);
        // (1 − z⁻¹)/(1 − 0.5z⁻¹): h = 1, −0.5, −0.25, … → 1 + 1 = 2.
        assert!((impulse_l1_norm(&[1.0, -1.0], &[1.0, -0.5]) - 2.0).abs() < 1e-9);
    }
}
