//! The FMI binding of the NTF design: the selector `ntf_design`, the parameters the methods
//! share and those of every method (a master may set those of methods it has not selected),
//! each reached by its value reference through one table ([`FIELDS`]); [`Design::inputs`]
//! turns them into the [`DesignInputs`] of the method in force, which `deltasigma` designs.
//! The FMU-state form of [`DesignInputs`] and of a designed [`Ntf`] is here too
//! ([`write_inputs`], [`read_inputs`], [`write_ntf`], [`read_ntf`]), and the check of a step
//! against the clock the design runs at ([`check_tick_step`]). The vector modulator binds
//! its design through this module too, at the same value references.

use crate::md::{ntfdesign, vr};
use deltasigma::clock::{TickClock, TICK_TOLERANCE};
use deltasigma::design::{Custom, Delsig, DesignContext, DesignInputs, Method, MotorFir};
use deltasigma::tf::C64;
use deltasigma::Ntf;
use fmi_export::{num, StateReader, StateWriter};

/// All parameters of the NTF design.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The selector `ntf_design`: the [`method_id`] of the method in force.
    pub ntf_design: i32,
    pub ctx: DesignContext,
    pub delsig: Delsig,
    pub motor_fir: MotorFir,
    pub custom: Custom,
}

impl Default for Design {
    fn default() -> Self {
        Design {
            ntf_design: ntfdesign::DELSIG,
            ctx: DesignContext::default(),
            delsig: Delsig::default(),
            motor_fir: MotorFir::default(),
            custom: Custom::default(),
        }
    }
}

/// How a design variable is read and written.
#[derive(Clone, Copy)]
pub enum Field {
    Real(fn(&Design) -> f64, fn(&mut Design, f64)),
    Integer(fn(&Design) -> i32, fn(&mut Design, i32)),
    Boolean(fn(&Design) -> bool, fn(&mut Design, bool)),
    String(fn(&Design) -> &str, fn(&mut Design, &str)),
}

/// Every design variable by value reference (a test checks it against the model description:
/// each variable of the design has one row, and set is get).
pub const FIELDS: &[(u32, Field)] = &[
    (
        vr::NTF_DESIGN,
        Field::Integer(|d| d.ntf_design, |d, x| d.ntf_design = x),
    ),
    (vr::FS, Field::Real(|d| d.ctx.fs, |d, x| d.ctx.fs = x)),
    (
        vr::H_INF,
        Field::Real(|d| d.ctx.h_inf, |d, x| d.ctx.h_inf = x),
    ),
    (
        vr::MOTOR_RS,
        Field::Real(|d| d.ctx.motor[0], |d, x| d.ctx.motor[0] = x),
    ),
    (
        vr::MOTOR_RR,
        Field::Real(|d| d.ctx.motor[1], |d, x| d.ctx.motor[1] = x),
    ),
    (
        vr::MOTOR_LS,
        Field::Real(|d| d.ctx.motor[2], |d, x| d.ctx.motor[2] = x),
    ),
    (
        vr::MOTOR_LR,
        Field::Real(|d| d.ctx.motor[3], |d, x| d.ctx.motor[3] = x),
    ),
    (
        vr::MOTOR_LM,
        Field::Real(|d| d.ctx.motor[4], |d, x| d.ctx.motor[4] = x),
    ),
    (
        vr::EVAL_FREQUENCY,
        Field::Real(|d| d.ctx.eval_frequency, |d, x| d.ctx.eval_frequency = x),
    ),
    (
        vr::ORDER,
        Field::Integer(|d| d.delsig.order, |d, x| d.delsig.order = x),
    ),
    (
        vr::OSR,
        Field::Real(|d| d.delsig.osr, |d, x| d.delsig.osr = x),
    ),
    (
        vr::OPT,
        Field::Integer(|d| d.delsig.opt, |d, x| d.delsig.opt = x),
    ),
    (
        vr::FIR_ORDER,
        Field::Integer(|d| d.motor_fir.fir_order, |d, x| d.motor_fir.fir_order = x),
    ),
    (
        vr::DESIGN_SLIP,
        Field::Real(
            |d| d.motor_fir.design_slip,
            |d, x| d.motor_fir.design_slip = x,
        ),
    ),
    (
        vr::FIR_BAND_ZERO,
        Field::Boolean(
            |d| d.motor_fir.fir_band_zero,
            |d, x| d.motor_fir.fir_band_zero = x,
        ),
    ),
    (
        vr::NTF_CUSTOM,
        Field::String(
            |d| &d.custom.ntf_custom,
            |d, x| d.custom.ntf_custom = x.to_owned(),
        ),
    ),
];

fn field(r: u32) -> Option<Field> {
    FIELDS.iter().find(|(v, _)| *v == r).map(|&(_, f)| f)
}

/// The selector's value of a method.
pub fn method_id(m: &Method) -> i32 {
    match m {
        Method::Delsig(_) => ntfdesign::DELSIG,
        Method::MotorFir(_) => ntfdesign::MOTOR_FIR,
        Method::Custom(_) => ntfdesign::CUSTOM,
    }
}

impl Design {
    /// Every method with the parameters set, in the selector's order.
    fn methods(&self) -> [Method; 3] {
        [
            Method::Delsig(self.delsig.clone()),
            Method::MotorFir(self.motor_fir.clone()),
            Method::Custom(self.custom.clone()),
        ]
    }

    pub fn get_real(&self, r: u32) -> Option<f64> {
        match field(r)? {
            Field::Real(get, _) => Some(get(self)),
            _ => None,
        }
    }

    pub fn set_real(&mut self, r: u32, x: f64) -> bool {
        match field(r) {
            Some(Field::Real(_, set)) => set(self, x),
            _ => return false,
        }
        true
    }

    pub fn get_integer(&self, r: u32) -> Option<i32> {
        match field(r)? {
            Field::Integer(get, _) => Some(get(self)),
            _ => None,
        }
    }

    pub fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match field(r) {
            Some(Field::Integer(_, set)) => set(self, x),
            _ => return false,
        }
        true
    }

    pub fn get_boolean(&self, r: u32) -> Option<bool> {
        match field(r)? {
            Field::Boolean(get, _) => Some(get(self)),
            _ => None,
        }
    }

    pub fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        match field(r) {
            Some(Field::Boolean(_, set)) => set(self, x),
            _ => return false,
        }
        true
    }

    pub fn get_string(&self, r: u32) -> Option<String> {
        match field(r)? {
            Field::String(get, _) => Some(get(self).to_owned()),
            _ => None,
        }
    }

    pub fn set_string(&mut self, r: u32, x: &str) -> bool {
        match field(r) {
            Some(Field::String(_, set)) => set(self, x),
            _ => return false,
        }
        true
    }

    /// What the design in force depends on: the selected method and the shared parameters.
    /// Errs naming `ntf_design` if it selects no method.
    pub fn inputs(&self) -> Result<DesignInputs, String> {
        let methods = self.methods();
        match methods.iter().find(|m| method_id(m) == self.ntf_design) {
            Some(m) => Ok(DesignInputs {
                ctx: self.ctx.clone(),
                method: m.clone(),
            }),
            None => {
                let items: Vec<String> = methods
                    .iter()
                    .map(|m| format!("{} ({})", method_id(m), m.name()))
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

/// For an FMU state: the method's id, the shared parameters, the method's parameters.
pub fn write_inputs(inputs: &DesignInputs, w: &mut StateWriter) {
    w.i32(method_id(&inputs.method));
    let c = &inputs.ctx;
    w.f64(c.fs);
    w.f64(c.h_inf);
    w.f64s(&c.motor);
    w.f64(c.eval_frequency);
    match &inputs.method {
        Method::Delsig(m) => {
            w.i32(m.order);
            w.f64(m.osr);
            w.i32(m.opt);
        }
        Method::MotorFir(m) => {
            w.i32(m.fir_order);
            w.f64(m.design_slip);
            w.bool(m.fir_band_zero);
        }
        Method::Custom(m) => w.str(&m.ntf_custom),
    }
}

/// What [`write_inputs`] wrote.
pub fn read_inputs(r: &mut StateReader) -> Result<DesignInputs, String> {
    let id = r.i32()?;
    let ctx = DesignContext {
        fs: r.f64()?,
        h_inf: r.f64()?,
        motor: r
            .f64s()?
            .try_into()
            .map_err(|_| "FMU state corrupt: motor parameters".to_string())?,
        eval_frequency: r.f64()?,
    };
    let method = match id {
        ntfdesign::DELSIG => Method::Delsig(Delsig {
            order: r.i32()?,
            osr: r.f64()?,
            opt: r.i32()?,
        }),
        ntfdesign::MOTOR_FIR => Method::MotorFir(MotorFir {
            fir_order: r.i32()?,
            design_slip: r.f64()?,
            fir_band_zero: r.bool()?,
        }),
        ntfdesign::CUSTOM => Method::Custom(Custom {
            ntf_custom: r.str()?,
        }),
        _ => return Err(format!("FMU state corrupt: ntf_design {id}")),
    };
    Ok(DesignInputs { ctx, method })
}

/// A designed NTF for an FMU state: b, a, zeros and poles.
pub fn write_ntf(ntf: &Ntf, w: &mut StateWriter) {
    w.f64s(&ntf.b);
    w.f64s(&ntf.a);
    w.f64s(&complex_parts(&ntf.zeros));
    w.f64s(&complex_parts(&ntf.poles));
}

/// What [`write_ntf`] wrote, validated (finite, b[0] = a[0], stable).
pub fn read_ntf(r: &mut StateReader) -> Result<Ntf, String> {
    let (b, a) = (r.f64s()?, r.f64s()?);
    Ntf::from_ba(&b, &a).map_err(|e| format!("FMU state corrupt: {e}"))?;
    let (zeros, poles) = (complex_values(&r.f64s()?)?, complex_values(&r.f64s()?)?);
    Ok(Ntf { b, a, zeros, poles })
}

/// [re, im, re, im, …]
fn complex_parts(z: &[C64]) -> Vec<f64> {
    z.iter().flat_map(|z| [z.re, z.im]).collect()
}

fn complex_values(v: &[f64]) -> Result<Vec<C64>, String> {
    if !v.len().is_multiple_of(2) || v.iter().any(|x| !x.is_finite()) {
        return Err("FMU state corrupt: NTF zeros or poles".into());
    }
    Ok(v.chunks(2).map(|p| C64::new(p[0], p[1])).collect())
}

/// Bound on the work of one doStep, so that an absurd step size fails instead of hanging.
pub const MAX_TICKS_PER_STEP: u64 = 1 << 30;

/// Refuses, before it starts, a step from `t` (`elapsed` = t − t_start, `h` its size) on the
/// modulator's `clock`: more than [`MAX_TICKS_PER_STEP`] ticks (the work bound), and with
/// `samples_per_step` N > 1 a step that is not exactly N ticks from a tick (h = N/fs).
pub fn check_tick_step(
    clock: TickClock,
    (elapsed, h): (f64, f64),
    t: f64,
    samples_per_step: u64,
) -> Result<(), String> {
    let fs = clock.fs;
    let step = clock.step(elapsed, elapsed + h);
    let ticks = step.count();
    if ticks > MAX_TICKS_PER_STEP {
        return Err(format!(
            "communicationStepSize {} s spans about {} clock ticks at fs = {} Hz, more than the {MAX_TICKS_PER_STEP} one step may run (about 10 s of work); use shorter steps",
            num(h),
            num(h * fs),
            num(fs)
        ));
    }
    let n = samples_per_step;
    if n == 1 {
        return Ok(());
    }
    if !step.starts_on_tick() || ticks != n {
        return Err(format!(
            "samples_per_step = {n} needs a step of exactly {n} clock ticks from a tick (communicationStepSize = samples_per_step/fs = {} s, each end within {TICK_TOLERANCE} of a clock period = {} s of a tick), got communicationStepSize {} s from t = {} s ({ticks} ticks from tick {})",
            num(n as f64 / fs),
            num(TICK_TOLERANCE / fs),
            num(h),
            num(t),
            clock.next_tick
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_export::VarType;

    /// Every variable of the model description that the design owns has one row in the table,
    /// a value set is the value got, and a variable outside the design is refused.
    #[test]
    fn each_design_variable_has_one_row_and_set_is_get() {
        let mut d = Design::default();
        for (k, v) in crate::md::VARIABLES.iter().enumerate() {
            let rows = FIELDS.iter().filter(|(r, _)| *r == v.vr).count();
            assert!(rows <= 1, "{}: {rows} rows", v.name);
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
            assert_eq!(owned, rows == 1, "{}", v.name);
        }
        // the shared parameters and each method's are distinct storage
        let names: Vec<&str> = FIELDS
            .iter()
            .map(|(r, _)| {
                crate::md::VARIABLES
                    .iter()
                    .find(|v| v.vr == *r)
                    .unwrap()
                    .name
            })
            .collect();
        assert_eq!(names.len(), 16, "{names:?}");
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
            assert_eq!((method_id(&inputs.method), inputs.ctx.h_inf), (id, 1.3));
        }
        d.ntf_design = 7;
        assert_eq!(
            d.inputs().unwrap_err(),
            "ntf_design: must be 1 (delsig), 2 (motor_fir) or 3 (custom), got 7"
        );
    }

    /// An FMU state's inputs read back equal, for each method.
    #[test]
    fn inputs_round_trip_through_a_state() {
        let mut d = Design::default();
        d.ctx.fs = 1e5;
        d.ctx.motor = [1.0, 2.0, 3.0, 4.0, 5.0];
        d.delsig.order = 4;
        d.motor_fir.design_slip = 0.3;
        d.custom.ntf_custom = "{\"b\": [1, -1]}".into();
        for id in [ntfdesign::DELSIG, ntfdesign::MOTOR_FIR, ntfdesign::CUSTOM] {
            d.ntf_design = id;
            let inputs = d.inputs().unwrap();
            let mut w = StateWriter::default();
            write_inputs(&inputs, &mut w);
            let bytes = w.into_bytes();
            let mut r = StateReader::new(&bytes);
            assert_eq!(read_inputs(&mut r).unwrap(), inputs);
        }
    }

    /// A designed NTF read back is the one written, zeros and poles included; corrupt zeros or
    /// poles (an odd count of parts, a non-finite one) are refused naming them.
    #[test]
    fn an_ntf_round_trips_through_a_state() {
        let ntf = Ntf {
            b: vec![1.0, -1.5, 0.7],
            a: vec![1.0, -0.5],
            zeros: vec![C64::new(0.75, 0.37), C64::new(0.75, -0.37)],
            poles: vec![C64::new(0.5, 0.0)],
        };
        let mut w = StateWriter::default();
        write_ntf(&ntf, &mut w);
        let bytes = w.into_bytes();
        assert_eq!(read_ntf(&mut StateReader::new(&bytes)).unwrap(), ntf);
        for parts in [vec![0.5], vec![0.5, f64::NAN]] {
            let mut w = StateWriter::default();
            w.f64s(&ntf.b);
            w.f64s(&ntf.a);
            w.f64s(&parts);
            w.f64s(&[]);
            let bytes = w.into_bytes();
            let e = read_ntf(&mut StateReader::new(&bytes)).unwrap_err();
            assert!(e.contains("zeros or poles"), "{e}");
        }
    }

    /// A step is refused before it starts only if it runs more than the work bound, or, with
    /// N = samples_per_step > 1, is not exactly N ticks from a tick.
    #[test]
    fn a_step_is_checked_against_the_clock() {
        let clock = |next_tick| TickClock { fs: 1e5, next_tick };
        // one value per step: any step, a tick or not
        assert!(check_tick_step(clock(0), (0.0, 3.3e-5), 0.0, 1).is_ok());
        assert!(check_tick_step(clock(3), (3.3e-5, 1e-6), 3.3e-5, 1).is_ok());
        // blocks of 5: exactly 5 ticks from a tick, with the tolerance at either end
        assert!(check_tick_step(clock(0), (0.0, 5e-5), 0.0, 5).is_ok());
        assert!(check_tick_step(clock(10), (1e-4 + 1e-9, 5e-5), 1e-4, 5).is_ok());
        for (elapsed, h, next) in [(0.0, 4e-5, 0), (0.0, 6e-5, 0), (0.5e-5, 5e-5, 1)] {
            let e = check_tick_step(clock(next), (elapsed, h), elapsed, 5).unwrap_err();
            assert!(
                e.starts_with("samples_per_step = 5 needs a step of exactly 5 clock ticks"),
                "{e}"
            );
        }
        // the work bound: 2^30 ticks may run, more may not
        let bound = MAX_TICKS_PER_STEP as f64 / 1e5;
        assert!(check_tick_step(clock(0), (0.0, bound), 0.0, 1).is_ok());
        let e = check_tick_step(clock(0), (0.0, 2.0 * bound), 0.0, 1).unwrap_err();
        assert!(e.starts_with("communicationStepSize"), "{e}");
        assert_eq!(MAX_TICKS_PER_STEP, 1_073_741_824);
    }

    /// Each accessor reads its own field: a Boolean set false reads false (and true, true).
    #[test]
    fn a_boolean_reads_as_set() {
        let mut d = Design::default();
        for x in [false, true, false] {
            assert!(d.set_boolean(vr::FIR_BAND_ZERO, x));
            assert_eq!(d.get_boolean(vr::FIR_BAND_ZERO), Some(x));
        }
        assert_eq!(d.get_integer(vr::NTF_DESIGN), Some(ntfdesign::DELSIG));
    }
}
