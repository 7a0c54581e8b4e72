//! The NTF the modulator runs ([`Ntf`]) and the methods that design it. Each method is a
//! type implementing [`NtfMethod`], in a module of its own: the parameters it owns (by value
//! reference), their validation, the design, and their serialization in FMU states.
//! [`Design`] holds the selector `ntf_design`, the parameters the methods share
//! ([`DesignContext`]) and one of each method; the FMU model dispatches to it and lists no
//! method's parameters itself.
//!
//! A new method is a module here with its type, a variant of [`Method`] (and its arms in the
//! three `match`es of `impl Method`), and its rows in the model description: its variables
//! and its item of the NtfDesign selector.

mod custom;
mod delsig;
mod motor_fir;
mod ntf;

pub use custom::Custom;
pub use delsig::Delsig;
pub use motor_fir::MotorFir;
pub use ntf::{impulse_l1_norm, Ntf, MAX_NTF_ORDER};

use crate::md::{ntfdesign, vr};
use drive_math::ElectricalParams;
use fmi_export::{StateReader, StateWriter};

/// One way to design the NTF. The get/set hooks answer for the variables the method owns
/// (`None` / `false` for any other value reference); `validate` checks its parameters and
/// errs with `"<variable>: <reason>"`; `design` runs after a successful `validate`. Its Debug
/// form (its parameters) is what the log shows of it.
pub trait NtfMethod: std::fmt::Debug {
    /// Its value of the selector `ntf_design`.
    fn id(&self) -> i32;
    /// Its name in the selector's items.
    fn name(&self) -> &'static str;
    /// Its name and parameters in words, for the log.
    fn summary(&self) -> String;

    fn get_real(&self, _vr: u32) -> Option<f64> {
        None
    }
    fn set_real(&mut self, _vr: u32, _x: f64) -> bool {
        false
    }
    fn get_integer(&self, _vr: u32) -> Option<i32> {
        None
    }
    fn set_integer(&mut self, _vr: u32, _x: i32) -> bool {
        false
    }
    fn get_boolean(&self, _vr: u32) -> Option<bool> {
        None
    }
    fn set_boolean(&mut self, _vr: u32, _x: bool) -> bool {
        false
    }
    fn get_string(&self, _vr: u32) -> Option<String> {
        None
    }
    fn set_string(&mut self, _vr: u32, _x: &str) -> bool {
        false
    }

    fn validate(&self, ctx: &DesignContext) -> Result<(), String>;
    fn design(&self, ctx: &DesignContext) -> Result<Ntf, String>;

    /// Its parameters, for an FMU state (`read` reads what `write` wrote).
    fn write(&self, w: &mut StateWriter);
    fn read(&mut self, r: &mut StateReader) -> Result<(), String>;
}

/// `Err("<name>: must be in (0, 1], got s")` unless 0 < s ≤ 1 (a motor slip).
pub(crate) fn check_slip(name: &str, s: f64) -> Result<(), String> {
    if s > 0.0 && s <= 1.0 {
        Ok(())
    } else {
        Err(format!("{name}: must be in (0, 1], got {s}"))
    }
}

const MOTOR_NAMES: [&str; 5] = ["motor_Rs", "motor_Rr", "motor_Ls", "motor_Lr", "motor_Lm"];
const MOTOR_VRS: [u32; 5] = [
    vr::MOTOR_RS,
    vr::MOTOR_RR,
    vr::MOTOR_LS,
    vr::MOTOR_LR,
    vr::MOTOR_LM,
];

/// The design parameters that several methods, or the SNR prediction, read: the clock, the
/// bound on the NTF gain, the motor and the signal frequency.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DesignContext {
    /// Modulator clock (Hz).
    pub fs: f64,
    /// Largest NTF gain (Lee criterion).
    pub h_inf: f64,
    /// motor_Rs, motor_Rr, motor_Ls, motor_Lr, motor_Lm.
    pub motor: [f64; 5],
    /// Signal frequency (Hz).
    pub eval_frequency: f64,
}

impl DesignContext {
    fn get_real(&self, r: u32) -> Option<f64> {
        match r {
            vr::FS => Some(self.fs),
            vr::H_INF => Some(self.h_inf),
            vr::EVAL_FREQUENCY => Some(self.eval_frequency),
            _ => MOTOR_VRS
                .iter()
                .position(|&m| m == r)
                .map(|i| self.motor[i]),
        }
    }

    fn set_real(&mut self, r: u32, x: f64) -> bool {
        match r {
            vr::FS => self.fs = x,
            vr::H_INF => self.h_inf = x,
            vr::EVAL_FREQUENCY => self.eval_frequency = x,
            _ => match MOTOR_VRS.iter().position(|&m| m == r) {
                Some(i) => self.motor[i] = x,
                None => return false,
            },
        }
        true
    }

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

    fn write(&self, w: &mut StateWriter) {
        w.f64(self.fs);
        w.f64(self.h_inf);
        w.f64s(&self.motor);
        w.f64(self.eval_frequency);
    }

    fn read(r: &mut StateReader) -> Result<DesignContext, String> {
        Ok(DesignContext {
            fs: r.f64()?,
            h_inf: r.f64()?,
            motor: r
                .f64s()?
                .try_into()
                .map_err(|_| "FMU state corrupt: motor parameters".to_string())?,
            eval_frequency: r.f64()?,
        })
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
    /// Every method, with its parameters at their defaults (the start values replace them).
    fn all() -> Vec<Method> {
        vec![
            Method::Delsig(Delsig::default()),
            Method::MotorFir(MotorFir::default()),
            Method::Custom(Custom::default()),
        ]
    }

    pub fn get(&self) -> &dyn NtfMethod {
        match self {
            Method::Delsig(m) => m,
            Method::MotorFir(m) => m,
            Method::Custom(m) => m,
        }
    }

    fn get_mut(&mut self) -> &mut dyn NtfMethod {
        match self {
            Method::Delsig(m) => m,
            Method::MotorFir(m) => m,
            Method::Custom(m) => m,
        }
    }
}

/// All parameters of the NTF design: the selector, the shared parameters, and the
/// parameters of every method (a master may set those of methods it has not selected).
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The selector `ntf_design`: the [`NtfMethod::id`] of the method in force.
    pub ntf_design: i32,
    pub ctx: DesignContext,
    methods: Vec<Method>,
}

impl Default for Design {
    fn default() -> Self {
        Design {
            ntf_design: ntfdesign::DELSIG,
            ctx: DesignContext::default(),
            methods: Method::all(),
        }
    }
}

impl Design {
    pub fn get_real(&self, r: u32) -> Option<f64> {
        self.ctx
            .get_real(r)
            .or_else(|| self.methods.iter().find_map(|m| m.get().get_real(r)))
    }

    pub fn set_real(&mut self, r: u32, x: f64) -> bool {
        self.ctx.set_real(r, x) || self.methods.iter_mut().any(|m| m.get_mut().set_real(r, x))
    }

    pub fn get_integer(&self, r: u32) -> Option<i32> {
        if r == vr::NTF_DESIGN {
            return Some(self.ntf_design);
        }
        self.methods.iter().find_map(|m| m.get().get_integer(r))
    }

    pub fn set_integer(&mut self, r: u32, x: i32) -> bool {
        if r == vr::NTF_DESIGN {
            self.ntf_design = x;
            return true;
        }
        self.methods
            .iter_mut()
            .any(|m| m.get_mut().set_integer(r, x))
    }

    pub fn get_boolean(&self, r: u32) -> Option<bool> {
        self.methods.iter().find_map(|m| m.get().get_boolean(r))
    }

    pub fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        self.methods
            .iter_mut()
            .any(|m| m.get_mut().set_boolean(r, x))
    }

    pub fn get_string(&self, r: u32) -> Option<String> {
        self.methods.iter().find_map(|m| m.get().get_string(r))
    }

    pub fn set_string(&mut self, r: u32, x: &str) -> bool {
        self.methods
            .iter_mut()
            .any(|m| m.get_mut().set_string(r, x))
    }

    /// What the design in force depends on: the selected method and the shared parameters.
    /// Errs naming `ntf_design` if it selects no method.
    pub fn inputs(&self) -> Result<DesignInputs, String> {
        match self
            .methods
            .iter()
            .find(|m| m.get().id() == self.ntf_design)
        {
            Some(m) => Ok(DesignInputs {
                ctx: self.ctx.clone(),
                method: m.clone(),
            }),
            None => {
                let items: Vec<String> = self
                    .methods
                    .iter()
                    .map(|m| format!("{} ({})", m.get().id(), m.get().name()))
                    .collect();
                let (last, rest) = items.split_last().expect("at least one method");
                Err(format!(
                    "ntf_design: must be {} or {last}, got {}",
                    rest.join(", "),
                    self.ntf_design
                ))
            }
        }
    }
}

/// The inputs of one design: equal inputs give the same NTF (a design is a pure function of
/// them), so the FMU redesigns only when they change.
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
        let m = self.method.get();
        m.validate(&self.ctx)?;
        m.design(&self.ctx)
    }

    /// For an FMU state: the method's id, the shared parameters, the method's parameters.
    pub fn write(&self, w: &mut StateWriter) {
        w.i32(self.method.get().id());
        self.ctx.write(w);
        self.method.get().write(w);
    }

    pub fn read(r: &mut StateReader) -> Result<DesignInputs, String> {
        let id = r.i32()?;
        let ctx = DesignContext::read(r)?;
        let mut method = Method::all()
            .into_iter()
            .find(|m| m.get().id() == id)
            .ok_or_else(|| format!("FMU state corrupt: ntf_design {id}"))?;
        method.get_mut().read(r)?;
        Ok(DesignInputs { ctx, method })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every design variable is owned by exactly one of the context and the methods, and a
    /// value set is the value got.
    #[test]
    fn each_variable_has_one_owner_and_set_is_get() {
        use fmi_export::VarType;
        let mut d = Design::default();
        for (k, v) in crate::md::VARIABLES.iter().enumerate() {
            let x = 0.25 + k as f64;
            let owned = match v.ty {
                VarType::Real => d.set_real(v.vr, x) && d.get_real(v.vr) == Some(x),
                VarType::Integer => {
                    d.set_integer(v.vr, k as i32) && d.get_integer(v.vr) == Some(k as i32)
                }
                VarType::Boolean => d.set_boolean(v.vr, true) && d.get_boolean(v.vr) == Some(true),
                VarType::String => {
                    d.set_string(v.vr, v.name) && d.get_string(v.vr).as_deref() == Some(v.name)
                }
            };
            let owners = usize::from(d.ctx.get_real(v.vr).is_some())
                + usize::from(v.vr == vr::NTF_DESIGN)
                + d.methods
                    .iter()
                    .filter(|m| {
                        let m = m.get();
                        m.get_real(v.vr).is_some()
                            || m.get_integer(v.vr).is_some()
                            || m.get_boolean(v.vr).is_some()
                            || m.get_string(v.vr).is_some()
                    })
                    .count();
            assert!(owners <= 1, "{}: {owners} owners", v.name);
            assert_eq!(owned, owners == 1, "{}", v.name);
        }
    }

    /// The inputs name the selected method; a selector without a method is an error that
    /// lists the methods.
    #[test]
    fn inputs_are_those_of_the_selected_method() {
        let mut d = Design::default();
        assert!(d.set_integer(vr::FIR_ORDER, 16) && d.set_real(vr::H_INF, 1.3));
        for id in [ntfdesign::DELSIG, ntfdesign::MOTOR_FIR, ntfdesign::CUSTOM] {
            d.ntf_design = id;
            let inputs = d.inputs().unwrap();
            assert_eq!((inputs.method.get().id(), inputs.ctx.h_inf), (id, 1.3));
        }
        d.ntf_design = 7;
        assert_eq!(
            d.inputs().unwrap_err(),
            "ntf_design: must be 1 (delsig), 2 (motor_fir) or 3 (custom), got 7"
        );
    }
}
