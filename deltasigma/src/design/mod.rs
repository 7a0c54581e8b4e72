//! The design methods of an NTF, over typed inputs: [`DesignInputs`] is a method with its
//! parameters ([`Method`]) and the parameters the methods share ([`DesignContext`]); a design
//! is a pure function of them ([`DesignInputs::design`]), checked against the request
//! ([`DesignInputs::check`]). Errors read `"<parameter>: <reason>"`, the parameter named as
//! the FMU names it.
//!
//! A new method is a module here with its parameter type and a variant of [`Method`] (its
//! arms in the `match`es of `impl Method`).

mod custom;
mod delsig;
mod motor_fir;

pub use custom::Custom;
pub use delsig::Delsig;
pub use motor_fir::MotorFir;

use crate::ntf::Ntf;
use drive_math::ElectricalParams;

/// `Err("<name>: must be in (0, 1], got s")` unless 0 < s ≤ 1 (a motor slip).
pub fn check_slip(name: &str, s: f64) -> Result<(), String> {
    if s > 0.0 && s <= 1.0 {
        Ok(())
    } else {
        Err(format!("{name}: must be in (0, 1], got {s}"))
    }
}

/// The names of [`DesignContext::motor`]'s entries, in order.
pub const MOTOR_NAMES: [&str; 5] = ["motor_Rs", "motor_Rr", "motor_Ls", "motor_Lr", "motor_Lm"];

/// The design parameters that several methods, or the SNR prediction, read: the clock, the
/// bound on the NTF gain, the motor and the signal frequency.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DesignContext {
    /// Modulator clock (Hz).
    pub fs: f64,
    /// Largest NTF gain (Lee criterion).
    pub h_inf: f64,
    /// motor_Rs, motor_Rr, motor_Ls, motor_Lr, motor_Lm ([`MOTOR_NAMES`]).
    pub motor: [f64; 5],
    /// Signal frequency (Hz).
    pub eval_frequency: f64,
}

impl DesignContext {
    /// The motor's electrical parameters, validated (errors name the `motor_*` variable).
    pub fn motor(&self) -> Result<ElectricalParams, String> {
        let m = &self.motor;
        let motor = ElectricalParams {
            rs: m[0],
            rr: m[1],
            ls: m[2],
            lr: m[3],
            lm: m[4],
        };
        motor.validate(MOTOR_NAMES)?;
        Ok(motor)
    }
}

/// A design method with its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    Delsig(Delsig),
    MotorFir(MotorFir),
    Custom(Custom),
}

impl Method {
    /// Its name, as the FMU's selector `ntf_design` names it.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Delsig(_) => "delsig",
            Method::MotorFir(_) => "motor_fir",
            Method::Custom(_) => "custom",
        }
    }

    /// Its name and parameters in words, for a log.
    pub fn summary(&self) -> String {
        match self {
            Method::Delsig(m) => m.summary(),
            Method::MotorFir(m) => m.summary(),
            Method::Custom(m) => m.summary(),
        }
    }

    /// Checks its parameters (a custom NTF is checked by parsing it, in [`Method::design`]).
    pub fn validate(&self, ctx: &DesignContext) -> Result<(), String> {
        match self {
            Method::Delsig(m) => m.validate(ctx),
            Method::MotorFir(m) => m.validate(ctx),
            Method::Custom(_) => Ok(()),
        }
    }

    /// The design, after a successful [`Method::validate`].
    pub fn design(&self, ctx: &DesignContext) -> Result<Ntf, String> {
        match self {
            Method::Delsig(m) => m.design(ctx),
            Method::MotorFir(m) => m.design(ctx),
            Method::Custom(m) => m.design(),
        }
    }
}

/// The inputs of one design: equal inputs give the same NTF (a design is a pure function of
/// them), so a caller may redesign only when they change.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignInputs {
    pub ctx: DesignContext,
    pub method: Method,
}

/// Relative tolerance of the check of a delivered NTF's peak gain against `h_inf`.
pub const H_INF_TOLERANCE: f64 = 1e-5;

impl DesignInputs {
    /// The check of every delivered NTF (of peak gain `peak`) against the request: stable (every pole inside the
    /// unit circle), and a peak gain within `h_inf`·(1 + [`H_INF_TOLERANCE`]) for the methods
    /// that design to `h_inf`. `Err` names the parameter; `Ok(Some(warning))` where DELSIG's
    /// own algorithm returns a design above `h_inf` (it pins |NTF(−1)| = h_inf and bounds the
    /// gain nowhere else; parity with the toolbox keeps its design, the warning names h_inf
    /// and the peak reached). A custom NTF is the request itself: only its stability is
    /// checked (when parsed), its peak gain is reported in `ntf_peak_gain`.
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN fails the checks
    pub fn check(&self, ntf: &Ntf, peak: f64) -> Result<Option<String>, String> {
        let r = ntf.poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let h = self.ctx.h_inf;
        let (param, method) = match &self.method {
            Method::Custom(_) => ("ntf_custom", "custom"),
            Method::Delsig(_) => ("h_inf", "delsig"),
            Method::MotorFir(_) => ("h_inf", "motor_fir"),
        };
        if !(r < 1.0) || !peak.is_finite() {
            return Err(format!(
                "{param}: the {method} design is unstable (largest pole magnitude {r}, peak gain {peak})"
            ));
        }
        if matches!(self.method, Method::Custom(_)) || peak <= h * (1.0 + H_INF_TOLERANCE) {
            return Ok(None);
        }
        match &self.method {
            Method::Delsig(d) => Ok(Some(format!(
                "h_inf: DELSIG's synthesizeNTF(order {}, osr {}, opt {}) returns an NTF of peak gain {peak:.6} above h_inf = {h} (it sets |NTF(-1)| = h_inf; at low osr, high order or opt 2 the gain peaks elsewhere); delivered as DELSIG designs it. For an NTF within h_inf raise osr, lower order or use opt 0 or 1",
                d.order, d.osr, d.opt
            ))),
            _ => Err(format!(
                "h_inf: the {method} design reached a peak gain {peak:.6} above h_inf = {h}; try a higher fir_order or a larger h_inf"
            )),
        }
    }

    /// Validates the parameters, then designs.
    pub fn design(&self) -> Result<Ntf, String> {
        self.method.validate(&self.ctx)?;
        self.method.design(&self.ctx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tf::C64;

    #[test]
    fn a_slip_is_in_the_half_open_unit_interval() {
        for s in [f64::MIN_POSITIVE, 0.2, 1.0] {
            assert_eq!(check_slip("design_slip", s), Ok(()), "{s}");
        }
        for (s, shown) in [
            (0.0, "0"),
            (-0.1, "-0.1"),
            (1.0 + 1e-15, "1.000000000000001"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(
                check_slip("design_slip", s),
                Err(format!("design_slip: must be in (0, 1], got {shown}"))
            );
        }
    }

    #[test]
    fn the_context_gives_the_motor_it_holds_and_refuses_a_bad_one_by_name() {
        let mut ctx = DesignContext {
            motor: [1.0, 0.8, 0.2, 0.21, 0.19],
            ..DesignContext::default()
        };
        let m = ctx.motor().unwrap();
        assert_eq!([m.rs, m.rr, m.ls, m.lr, m.lm], ctx.motor);
        ctx.motor[1] = -0.8;
        assert!(ctx.motor().unwrap_err().starts_with("motor_Rr:"));
    }

    #[test]
    fn methods_are_named_as_the_fmus_selector() {
        let delsig = Method::Delsig(Delsig {
            order: 4,
            osr: 32.0,
            opt: 1,
        });
        let fir = Method::MotorFir(MotorFir {
            fir_order: 8,
            design_slip: 0.2,
            fir_band_zero: false,
        });
        let custom = Method::Custom(Custom {
            ntf_custom: String::new(),
        });
        assert_eq!(
            [delsig.name(), fir.name(), custom.name()],
            ["delsig", "motor_fir", "custom"]
        );
        assert!(delsig.summary().contains("order 4") && fir.summary().contains("fir_order 8"));
        assert!(custom.summary().starts_with("custom: ntf_custom"));
    }

    /// Each method's parameters are checked by name before any design; a custom NTF only
    /// when it is parsed.
    #[test]
    fn validate_names_the_parameter_of_each_method() {
        let ctx = DesignContext {
            motor: [1.0, 0.8, 0.2, 0.21, 0.19],
            ..DesignContext::default()
        };
        let delsig = |order| {
            Method::Delsig(Delsig {
                order,
                osr: 32.0,
                opt: 1,
            })
        };
        assert_eq!(delsig(1).validate(&ctx), Ok(()));
        assert_eq!(delsig(4).validate(&ctx), Ok(()));
        assert_eq!(
            delsig(0).validate(&ctx),
            Err("order: must be >= 1, got 0".to_string())
        );
        let fir = |fir_order, design_slip| {
            Method::MotorFir(MotorFir {
                fir_order,
                design_slip,
                fir_band_zero: false,
            })
        };
        assert_eq!(fir(1, 0.2).validate(&ctx), Ok(()));
        assert_eq!(fir(8, 0.2).validate(&ctx), Ok(()));
        assert!(fir(0, 0.2)
            .validate(&ctx)
            .unwrap_err()
            .starts_with("fir_order:"));
        assert!(fir(8, 0.0)
            .validate(&ctx)
            .unwrap_err()
            .starts_with("design_slip:"));
        let bad_motor = DesignContext {
            motor: [1.0, -0.8, 0.2, 0.21, 0.19],
            ..ctx
        };
        assert!(fir(8, 0.2)
            .validate(&bad_motor)
            .unwrap_err()
            .starts_with("motor_Rr:"));
        let custom = Method::Custom(Custom {
            ntf_custom: "not an NTF".to_string(),
        });
        assert_eq!(custom.validate(&ctx), Ok(()));
        assert!(custom.design(&ctx).is_err());
    }

    /// With fir_band_zero the motor FIR NTF vanishes at the signal frequency (ω₀ =
    /// 2π·eval_frequency/fs), and stays within h_inf.
    #[test]
    fn the_band_zero_design_vanishes_at_the_signal_frequency() {
        let ctx = DesignContext {
            fs: 1e5,
            h_inf: 1.5,
            motor: [1.0, 0.8, 0.2, 0.21, 0.19],
            eval_frequency: 50.0,
        };
        let method = Method::MotorFir(MotorFir {
            fir_order: 8,
            design_slip: 0.2,
            fir_band_zero: true,
        });
        let ntf = method.design(&ctx).unwrap();
        let w0 = 2.0 * std::f64::consts::PI * 50.0 / 1e5;
        let (re, im) = crate::tf::eval_unit_circle(&ntf.b, w0.cos(), w0.sin());
        assert!(re.hypot(im) <= 1e-12, "|NTF(e^jω₀)| = {}", re.hypot(im));
        assert!(crate::noise::peak_gain(&ntf.b, &ntf.a).0 <= 1.5 + 1e-9);
    }

    fn ntf_with_pole(r: f64) -> Ntf {
        Ntf {
            b: vec![1.0, -1.0],
            a: vec![1.0, -r],
            zeros: vec![C64::new(1.0, 0.0)],
            poles: vec![C64::new(r, 0.0)],
        }
    }

    #[test]
    fn a_delivered_ntf_is_checked_against_the_request_by_method() {
        let ctx = DesignContext {
            h_inf: 1.5,
            ..DesignContext::default()
        };
        let inputs = |method| DesignInputs {
            ctx: ctx.clone(),
            method,
        };
        let delsig = inputs(Method::Delsig(Delsig {
            order: 4,
            osr: 32.0,
            opt: 1,
        }));
        let fir = inputs(Method::MotorFir(MotorFir {
            fir_order: 8,
            design_slip: 0.2,
            fir_band_zero: false,
        }));
        let custom = inputs(Method::Custom(Custom {
            ntf_custom: String::new(),
        }));
        let (stable, unstable) = (ntf_with_pole(0.5), ntf_with_pole(1.0));
        // unstable (|p| = 1) or a peak that is not finite: an error naming the method's parameter
        for (d, param) in [(&delsig, "h_inf"), (&fir, "h_inf"), (&custom, "ntf_custom")] {
            let e = d.check(&unstable, 1.2).unwrap_err();
            assert!(
                e.starts_with(&format!(
                    "{param}: the {} design is unstable",
                    d.method.name()
                )),
                "{e}"
            );
            assert!(d.check(&stable, f64::NAN).unwrap_err().starts_with(param));
            assert!(d.check(&stable, f64::INFINITY).is_err());
        }
        // within h_inf·(1 + 1e-5): fine for all; above it: a custom NTF is the request itself,
        // DELSIG's design is delivered with a warning, the FIR design refused
        let edge = 1.5 * (1.0 + H_INF_TOLERANCE);
        for d in [&delsig, &fir, &custom] {
            assert_eq!(d.check(&stable, edge), Ok(None));
        }
        let above = 1.5 * (1.0 + 2.0 * H_INF_TOLERANCE);
        assert_eq!(custom.check(&stable, above), Ok(None));
        let w = delsig.check(&stable, above).unwrap().unwrap();
        assert!(
            w.starts_with(
                "h_inf: DELSIG's synthesizeNTF(order 4, osr 32, opt 1) returns an NTF of peak gain"
            ),
            "{w}"
        );
        assert!(fir
            .check(&stable, above)
            .unwrap_err()
            .starts_with("h_inf: the motor_fir design reached a peak gain"));
    }
}
