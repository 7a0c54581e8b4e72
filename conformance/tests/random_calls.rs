//! Seeded random call sequences: four instances (two of each FMU) receive random fmi2* calls
//! with random arguments (good and bad value references, NaN, NULL arrays, bad step times,
//! FMU states moved between instances and FMUs, corrupted buffers, resets, re-instantiation).
//! A model of the co-simulation state machine kept here predicts every status; the FMUs must
//! agree, log every error, never log an internal error (a caught panic), and never crash.
//!
//! CONFORMANCE_CALLS (default 200000) sets the number of calls, CONFORMANCE_SEED the seed.

mod common;

use common::*;
use fmi_export::{Causality, VarType, Variability, Variable};
use fmi_import::{Instance, Library, Log, DISCARD, ERROR, OK, WARNING};
use std::collections::VecDeque;
use std::ffi::CString;
use std::os::raw::{c_char, c_int, c_uint, c_void};
use std::ptr::{null, null_mut};

/// What the test knows about an instance.
#[derive(Clone, Copy, Debug)]
struct Model {
    state: State,
    time: f64,
    start: f64,
    /// The stopTime declared at fmi2SetupExperiment, if any: no step may end after it. Not
    /// part of an FMU state (fmi2SetFMUstate keeps the instance's).
    stop: Option<f64>,
    /// The result of `calculate` for the current parameter values, once observed.
    calculation_ok: Option<bool>,
    /// Whether logStatusError is enabled (errors must then be logged).
    errors_logged: bool,
}

impl Model {
    fn fresh() -> Model {
        Model {
            state: State::Instantiated,
            time: 0.0,
            start: 0.0,
            stop: None,
            calculation_ok: None,
            errors_logged: true,
        }
    }
}

/// An FMU state handle held by the test, the slot whose instance made it (a state belongs to
/// that instance: others refuse it, and it is freed with it), and the model of the instance
/// it was taken from.
struct Saved {
    kind: Kind,
    owner: usize,
    ptr: *mut c_void,
    model: Model,
}

struct Slot<'a> {
    kind: Kind,
    lib: &'a Library,
    inst: Option<(Instance<'a>, Log)>,
    model: Model,
}

const CATEGORIES: [&str; 4] = ["logStatusWarning", "logStatusError", "logInfo", "logCalls"];

/// FMI 2.0 §4.2.4 (see misuse.rs): the states a function may be called in.
fn get_allowed(s: State) -> bool {
    s != State::Instantiated
}
fn set_allowed(s: State) -> bool {
    matches!(
        s,
        State::Instantiated | State::InitializationMode | State::StepComplete
    )
}
fn status_allowed(s: State) -> bool {
    matches!(s, State::StepComplete | State::Terminated)
}

/// Whether setting `v` is legal in `s` (FMI 2.0 §4.2.4 and the variable's causality and
/// variability).
fn settable(v: &Variable, s: State) -> bool {
    match v.causality {
        Causality::Input => true,
        Causality::Parameter => match v.variability {
            Variability::Tunable => true,
            Variability::Fixed => s != State::StepComplete,
            _ => false,
        },
        _ => false,
    }
}

fn needs_calculation(v: &Variable) -> bool {
    matches!(
        v.causality,
        Causality::CalculatedParameter | Causality::Output | Causality::Local
    )
}

/// Plausible and implausible values for a Real variable; the FMU decides at initialization.
fn real_value(rng: &mut Rng, kind: Kind, v: &Variable) -> f64 {
    if rng.chance(0.03) {
        return *rng.pick(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
    }
    if v.causality == Causality::Input {
        return match v.name {
            "load_torque" => (rng.unit() - 0.5) * 10.0,
            _ => (rng.unit() - 0.5) * 900.0,
        };
    }
    let start = match v.start {
        Some(fmi_export::Start::Real(x)) => x,
        _ => 0.0,
    };
    if rng.chance(0.6) {
        return start;
    }
    match (kind.name(), v.name) {
        (MODULATOR | VECTOR, "fs") => *rng.pick(&[1e5, 1e5, 5e4, 2e5, 0.0, -1.0]),
        (MODULATOR | VECTOR, "eval_frequency") => *rng.pick(&[50.0, 1e3, 0.0, 1e6, -1.0]),
        (MODULATOR | VECTOR, "h_inf") => *rng.pick(&[1.5, 1.5, 2.0, 1.2, 1.0, 0.0]),
        (MODULATOR | VECTOR, "osr") => *rng.pick(&[1000.0, 64.0, 16.0, 0.0]),
        _ => *rng.pick(&[
            start,
            start,
            start * 0.5,
            start * 2.0,
            start * 1.01,
            0.0,
            -start,
            1e-3,
        ]),
    }
}

fn integer_value(rng: &mut Rng, kind: Kind, v: &Variable) -> i32 {
    if rng.chance(0.03) {
        return *rng.pick(&[i32::MIN, i32::MAX, -1]);
    }
    if let (true, Some(fmi_export::Start::Integer(x))) = (rng.chance(0.5), v.start) {
        return x;
    }
    match (kind.name(), v.name) {
        (MOTOR, "model") => *rng.pick(&[1, 1, 2, 2, 0, 3]),
        (MOTOR, "P") => *rng.pick(&[4, 2, 6, 3, 0]),
        // The SDP of motor_fir costs milliseconds at order ≤ 8: keep it rarer and small.
        (MODULATOR | VECTOR, "ntf_design") => *rng.pick(&[1, 1, 1, 3, 3, 2, 0, 4]),
        (MODULATOR | VECTOR, "fir_order") => *rng.pick(&[8, 4, 2, 1, 0, 65]),
        (MODULATOR, "order") => *rng.pick(&[4, 1, 2, 5, 8, 0, 9]),
        (VECTOR, "order") => *rng.pick(&[1, 1, 2, 3, 4, 0, 9]),
        (VECTOR, "lookahead") => *rng.pick(&[0, 0, 1, 2, 4, 5, -1]),
        (MODULATOR | VECTOR, "opt") => *rng.pick(&[3, 0, 1, 2, 4]),
        (MODULATOR, "quantizer_levels") => *rng.pick(&[2, 2, 3, 5, 17, 1, 0]),
        (MODULATOR | VECTOR, "seed") => rng.below(1000) as i32,
        _ => rng.below(10) as i32 - 2,
    }
}

const CUSTOM_NTFS: [&str; 8] = [
    "{\"b\":[1,-1],\"a\":[1,-0.5]}",
    "{\"zeros\":[[1,0],[1,0]],\"poles\":[[0.5,0],[0.5,0]]}",
    "{\"b\":[1,-2,1],\"a\":[1]}",
    "{\"b\":[2,1],\"a\":[1]}",
    "{\"b\":[1,0],\"a\":[1,-1.01]}",
    "not json %s%n",
    "",
    "{\"zeros\":[[1,0.5]],\"poles\":[[0.5,0]]}",
];

/// A value reference for type `ty`: mostly one of that type, sometimes of another type or
/// unknown.
fn pick_vr(rng: &mut Rng, kind: Kind, ty: VarType, only_inputs: bool) -> u32 {
    let vars = kind.variables();
    let r = rng.unit();
    if r < 0.04 {
        return *rng.pick(&[9999, u32::MAX, vars.len() as u32 + 3]);
    }
    if r < 0.08 {
        return rng.pick(vars).vr;
    }
    let inputs = kind.inputs();
    if only_inputs && ty == VarType::Real && !inputs.is_empty() && rng.chance(0.7) {
        return *rng.pick(&inputs);
    }
    let of_type: Vec<&Variable> = vars.iter().filter(|v| v.ty == ty).collect();
    if of_type.is_empty() {
        return rng.pick(vars).vr; // the motor has no Boolean or String variables
    }
    rng.pick(&of_type).vr
}

/// The tunable parameter (other than the modulator's design_slip) whose last value in a set
/// between steps is outside the domain the model checks: the motor's Rs, Rr, f_supply and the
/// modulators' v_full_scale > 0, the PWM's carrier_frequency in (0, 1e10].
fn out_of_domain(kind: Kind, vrs: &[u32], values: &[f64]) -> Option<&'static str> {
    let bounds: &[(&str, f64)] = match kind.name() {
        MOTOR => &[("Rs", f64::MAX), ("Rr", f64::MAX), ("f_supply", f64::MAX)],
        MODULATOR | VECTOR => &[("v_full_scale", f64::MAX)],
        PWM => &[("carrier_frequency", 1e10)],
        _ => &[],
    };
    bounds.iter().find_map(|&(p, hi)| {
        let r = kind.vr(p);
        let last = vrs.iter().zip(values).rev().find(|(&v, _)| v == r)?.1;
        (!(*last > 0.0 && *last <= hi)).then_some(p)
    })
}

fn lookup(kind: Kind, vr: u32, ty: VarType) -> Option<&'static Variable> {
    kind.variable(vr, ty)
}

struct Fuzzer<'a> {
    rng: Rng,
    slots: Vec<Slot<'a>>,
    saved: Vec<Saved>,
    /// Serialized states, and the model they restore.
    buffers: Vec<(Kind, Vec<u8>, Model)>,
    /// The last calls, of all slots and of each slot.
    history: VecDeque<String>,
    slot_history: Vec<VecDeque<String>>,
    failing_slot: usize,
    calls: u64,
    counts: std::collections::BTreeMap<String, [u64; 5]>,
    model_failures: u64,
}

impl<'a> Fuzzer<'a> {
    fn fail(&self, msg: String) -> ! {
        let all: Vec<&str> = self.history.iter().map(|s| s.as_str()).collect();
        let own: Vec<&str> = self.slot_history[self.failing_slot]
            .iter()
            .map(|s| s.as_str())
            .collect();
        panic!(
            "call {}: {msg}\nlast calls, oldest first:\n{}\nlast calls of this instance:\n{}",
            self.calls,
            all.join("\n"),
            own.join("\n")
        );
    }

    fn record(&mut self, i: usize, line: String) {
        self.failing_slot = i;
        self.history.push_back(line.clone());
        if self.history.len() > 20 {
            self.history.pop_front();
        }
        let h = &mut self.slot_history[i];
        h.push_back(line);
        if h.len() > 60 {
            h.pop_front();
        }
    }

    /// Runs one random call on slot `i` and checks its status against the model.
    fn step(&mut self, i: usize) {
        let kind = self.slots[i].kind;
        if self.slots[i].inst.is_none() {
            self.instantiate(i);
            return;
        }
        let m = self.slots[i].model;
        // Half of the calls are drawn uniformly; the other half move the instance along the
        // state machine, so that every state is visited often (and left for the next).
        let r = if self.rng.chance(0.5) {
            self.rng.below(1000)
        } else {
            self.progress(m.state)
        };
        let (name, status, expected, next): (String, i32, Vec<i32>, Option<Model>) = match r {
            0..=199 => self.set_real(i),
            200..=239 => self.set_other(i),
            240..=359 => self.get(i),
            360..=599 => self.do_step(i),
            600..=629 => self.setup(i),
            630..=659 => {
                let s = self.inst(i).enter_init();
                let ok = m.state == State::Instantiated;
                (
                    "fmi2EnterInitializationMode".into(),
                    s,
                    vec![if ok { OK } else { ERROR }],
                    ok.then_some(Model {
                        state: State::InitializationMode,
                        ..m
                    }),
                )
            }
            660..=699 => self.exit_init(i),
            700..=719 => {
                let s = self.inst(i).terminate();
                let ok = m.state == State::StepComplete;
                (
                    "fmi2Terminate".into(),
                    s,
                    vec![if ok { OK } else { ERROR }],
                    ok.then_some(Model {
                        state: State::Terminated,
                        ..m
                    }),
                )
            }
            720..=744 => {
                let s = self.inst(i).reset();
                (
                    "fmi2Reset".into(),
                    s,
                    vec![OK],
                    Some(Model {
                        errors_logged: m.errors_logged,
                        ..Model::fresh()
                    }),
                )
            }
            745..=769 => self.debug_logging(i),
            770..=899 => self.fmu_state(i),
            900..=959 => self.status(i),
            960..=979 => self.unsupported(i),
            980..=989 => {
                // Free the instance (and re-instantiate at its next turn).
                self.record(i, format!("{kind:?}[{i}] fmi2FreeInstance"));
                self.slots[i].inst = None;
                // Its states are freed with it.
                self.saved.retain(|s| s.owner != i);
                return;
            }
            _ => self.bad_instantiate(i),
        };
        self.check(i, &name, status, &expected, next);
    }

    /// The function table of slot i's library (not borrowed from self).
    fn funcs(&self, i: usize) -> &'a fmi_import::Functions {
        let lib: &'a Library = self.slots[i].lib;
        &lib.f
    }

    /// A call (in the numbering of `step`) that a well-behaved master makes in state `s`.
    fn progress(&mut self, s: State) -> usize {
        let u = self.rng.unit();
        match s {
            State::Instantiated if u < 0.3 => 600, // fmi2SetupExperiment
            State::Instantiated if u < 0.5 => 0,   // fmi2SetReal
            State::Instantiated => 630,            // fmi2EnterInitializationMode
            State::InitializationMode if u < 0.6 => 660,
            State::InitializationMode if u < 0.8 => 0,
            State::InitializationMode => 240,      // fmi2Get*
            State::StepComplete if u < 0.6 => 360, // fmi2DoStep
            State::StepComplete if u < 0.85 => 0,
            State::StepComplete if u < 0.95 => 240,
            State::StepComplete => 700,          // fmi2Terminate
            State::Terminated if u < 0.5 => 720, // fmi2Reset
            State::Terminated => 240,
            State::Error if u < 0.7 => 720,
            State::Error => 790, // FMU state functions
        }
    }

    fn inst(&self, i: usize) -> &Instance<'a> {
        &self.slots[i].inst.as_ref().unwrap().0
    }

    fn check(&mut self, i: usize, name: &str, status: i32, expected: &[i32], next: Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        self.calls += 1;
        self.counts
            .entry(format!("{kind:?} {}", name.split(' ').next().unwrap()))
            .or_default()[status.clamp(0, 4) as usize] += 1;
        self.record(
            i,
            format!(
                "{kind:?}[{i}] {:?} {name} -> {status} (expected {expected:?}, calculation {:?})",
                m.state, m.calculation_ok
            ),
        );
        if !expected.contains(&status) {
            let log = self.slots[i]
                .inst
                .as_ref()
                .map(|(_, l)| messages(l))
                .unwrap_or_default();
            let tail: Vec<_> = log.iter().rev().take(3).collect();
            self.fail(format!("{kind:?} in {:?}: {name} returned {status}, expected one of {expected:?}; last log {tail:?}", m.state));
        }
        // Logging: every error logged (if errors are on); no internal error, ever. (A refused
        // fmi2Instantiate logs through its own callbacks, checked where it is called.)
        let own_log = !name.starts_with("fmi2Instantiate");
        if let (Some((_, log)), true) = (&self.slots[i].inst, own_log) {
            let mut l = log.lock().unwrap();
            if let Some(e) = l.iter().find(|e| e.message.contains("internal error")) {
                let msg = e.message.clone();
                drop(l);
                self.fail(format!("a panic was caught inside the FMU: {msg}"));
            }
            if status == ERROR && m.errors_logged && !l.iter().any(|e| e.status == ERROR) {
                drop(l);
                self.fail(format!("{name} returned fmi2Error without logging it"));
            }
            if status != ERROR && l.iter().any(|e| e.status == ERROR) {
                let msgs: Vec<_> = l.iter().map(|e| e.message.clone()).collect();
                drop(l);
                self.fail(format!(
                    "{name} returned {status} but logged an error: {msgs:?}"
                ));
            }
            l.clear();
        }
        if let Some(n) = next {
            self.slots[i].model = n;
        }
    }

    fn instantiate(&mut self, i: usize) {
        let (kind, lib) = (self.slots[i].kind, self.slots[i].lib);
        let logging = self.rng.chance(0.1);
        let (inst, log) = lib.instantiate(&format!("fuzz{i}"), kind.guid(), logging);
        let Some(inst) = inst else {
            self.fail(format!(
                "{kind:?}: instantiation failed: {:?}",
                messages(&log)
            ))
        };
        self.record(
            i,
            format!("{kind:?}[{i}] fmi2Instantiate (loggingOn {logging})"),
        );
        self.slots[i].inst = Some((inst, log));
        self.slots[i].model = Model::fresh();
    }

    fn bad_instantiate(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let (kind, lib) = (self.slots[i].kind, self.slots[i].lib);
        let choice = self.rng.below(5);
        let (name, t, guid): (Option<&str>, i32, Option<&str>) = match choice {
            0 => (Some("x"), 1, Some(kind.other().guid())),
            1 => (None, 1, Some(kind.guid())),
            // Model Exchange: bad for a Co-Simulation-only FMU, an instance of the others.
            2 => (Some("x"), 0, Some(kind.guid())),
            3 => (Some("x"), 7, Some(kind.guid())),
            _ => (Some("x"), 1, None),
        };
        let expected = if choice == 2 && kind.model_exchange() {
            OK
        } else {
            ERROR
        };
        let log = CLog::default();
        let cb = c_callbacks(&log);
        let c = instantiate_raw(lib, name, t, guid, &cb);
        let refused = c.is_null() && log.lock().unwrap().iter().any(|(s, _)| *s == ERROR);
        let made = !c.is_null() && log.lock().unwrap().iter().all(|(s, _)| *s != ERROR);
        if !c.is_null() {
            // SAFETY: an instance of this library, freed once.
            unsafe { (lib.f.free_instance)(c) };
        }
        (
            format!("fmi2Instantiate(bad {choice})"),
            if refused {
                ERROR
            } else if made {
                OK
            } else {
                -1 // neither refused with a log nor made cleanly
            },
            vec![expected],
            None,
        )
    }

    fn set_real(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        let n = 1 + self.rng.below(3);
        let vrs: Vec<u32> = (0..n)
            .map(|_| pick_vr(&mut self.rng, kind, VarType::Real, true))
            .collect();
        let values: Vec<f64> = vrs
            .iter()
            .map(|&r| match lookup(kind, r, VarType::Real) {
                Some(v) => real_value(&mut self.rng, kind, v),
                None => 1.0,
            })
            .collect();
        let null_case = self.rng.below(100);
        // design_slip in force before the call (the modulator's tunable parameter).
        let previous_slip = (kind.designs_an_ntf() && m.state == State::StepComplete)
            .then(|| self.inst(i).get_real(&[kind.vr("design_slip")]))
            .and_then(|x| x.ok())
            .map(|x| x[0]);
        let c = self.inst(i).c;
        let f = self.funcs(i);
        // SAFETY: live instance; arrays of n elements or NULL (which the FMU must refuse).
        let s = unsafe {
            match null_case {
                0 => (f.set_real)(c, null(), n, values.as_ptr()),
                1 => (f.set_real)(c, vrs.as_ptr(), n, null()),
                2 => (f.set_real)(c, null(), 0, null()),
                _ => (f.set_real)(c, vrs.as_ptr(), n, values.as_ptr()),
            }
        };
        let name = format!("fmi2SetReal {vrs:?} = {values:?} (null case {null_case})");
        let expected = if !set_allowed(m.state) || null_case < 2 {
            ERROR
        } else if null_case == 2 {
            OK
        } else {
            let vars: Option<Vec<&Variable>> = vrs
                .iter()
                .map(|&r| lookup(kind, r, VarType::Real))
                .collect();
            match vars {
                None => ERROR,
                Some(vars) if vars.iter().any(|v| !settable(v, m.state)) => ERROR,
                Some(_) if values.iter().any(|x| !x.is_finite()) => ERROR,
                Some(_)
                    if m.state == State::StepComplete
                        && out_of_domain(kind, &vrs, &values).is_some() =>
                {
                    let p = out_of_domain(kind, &vrs, &values).unwrap_or_default();
                    return (format!("{name} ({p} out of domain)"), s, vec![ERROR], None);
                }
                Some(_) if kind.designs_an_ntf() && m.state == State::StepComplete => {
                    return self.tune_modulator(i, name, s, &vrs, &values, previous_slip);
                }
                Some(vars) => {
                    let next = if vars.iter().any(|v| v.causality == Causality::Parameter) {
                        Model {
                            calculation_ok: None,
                            ..m
                        }
                    } else {
                        m
                    };
                    return (name, s, vec![OK], Some(next));
                }
            }
        };
        (name, s, vec![expected], None)
    }

    /// fmi2SetReal of a ΔΣ modulator between steps (inputs and the tunables `design_slip`,
    /// `v_full_scale` and the vector's `switching_penalty`, all finite, `v_full_scale` > 0): `design_slip` outside its domain
    /// (0, 1] is refused; a new value in a design that does not use it (delsig, custom) warns
    /// that it has no effect; the FIR design re-designs (OK, or an error that keeps the
    /// previous values).
    fn tune_modulator(
        &mut self,
        i: usize,
        name: String,
        s: i32,
        vrs: &[u32],
        values: &[f64],
        previous_slip: Option<f64>,
    ) -> (String, i32, Vec<i32>, Option<Model>) {
        // the same selector values in both ΔΣ FMUs (the vector FMU's unit test checks them)
        use fmu_modulator::md::ntfdesign;
        let (kind, m) = (self.slots[i].kind, self.slots[i].model);
        let (slip_vr, design_vr) = (kind.vr("design_slip"), kind.vr("ntf_design"));
        // The last value written to design_slip is the one in force.
        let Some(slip) = vrs
            .iter()
            .zip(values)
            .rev()
            .find(|(&r, _)| r == slip_vr)
            .map(|(_, &x)| x)
        else {
            return (name, s, vec![OK], Some(m));
        };
        if !(slip > 0.0 && slip <= 1.0) {
            let in_force = self.inst(i).get_real(&[slip_vr]);
            assert_ne!(
                in_force,
                Ok(vec![slip]),
                "{name}: a refused value stays out"
            );
            return (
                format!("{name} (design_slip out of domain)"),
                s,
                vec![ERROR],
                None,
            );
        }
        let design = self.inst(i).get_integer(&[design_vr]).unwrap()[0];
        if design == ntfdesign::MOTOR_FIR {
            return (format!("{name} (re-design)"), s, vec![OK, ERROR], None);
        }
        // Only a new value warns; the value in force again is no change.
        let expected = if Some(slip) == previous_slip {
            OK
        } else {
            WARNING
        };
        (
            format!("{name} (design_slip unused)"),
            s,
            vec![expected],
            Some(m),
        )
    }

    fn set_other(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        let ty = *self.rng.pick(&[
            VarType::Integer,
            VarType::Integer,
            VarType::Boolean,
            VarType::String,
        ]);
        let n = 1 + self.rng.below(2);
        let vrs: Vec<u32> = (0..n)
            .map(|_| pick_vr(&mut self.rng, kind, ty, false))
            .collect();
        let c = self.inst(i).c;
        let f = self.funcs(i);
        let null_string = ty == VarType::String && self.rng.chance(0.05);
        let (s, desc) = match ty {
            VarType::Integer => {
                let v: Vec<c_int> = vrs
                    .iter()
                    .map(|&r| {
                        lookup(kind, r, ty).map_or(1, |v| integer_value(&mut self.rng, kind, v))
                    })
                    .collect();
                // SAFETY: arrays of n elements.
                (
                    unsafe { (f.set_integer)(c, vrs.as_ptr(), n, v.as_ptr()) },
                    format!("fmi2SetInteger {vrs:?} = {v:?}"),
                )
            }
            VarType::Boolean => {
                let v: Vec<c_int> = (0..n).map(|_| self.rng.below(3) as c_int).collect();
                // SAFETY: arrays of n elements.
                (
                    unsafe { (f.set_boolean)(c, vrs.as_ptr(), n, v.as_ptr()) },
                    format!("fmi2SetBoolean {vrs:?} = {v:?}"),
                )
            }
            _ => {
                let owned: Vec<CString> = (0..n)
                    .map(|_| CString::new(*self.rng.pick(&CUSTOM_NTFS)).unwrap())
                    .collect();
                let mut ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
                if null_string {
                    ptrs[0] = null();
                }
                // SAFETY: arrays of n elements of NUL-terminated strings or NULL.
                (
                    unsafe { (f.set_string)(c, vrs.as_ptr(), n, ptrs.as_ptr()) },
                    format!("fmi2SetString {vrs:?} = {owned:?} (NULL {null_string})"),
                )
            }
        };
        let vars: Option<Vec<&Variable>> = vrs.iter().map(|&r| lookup(kind, r, ty)).collect();
        match vars {
            Some(vars)
                if set_allowed(m.state)
                    && vars.iter().all(|v| settable(v, m.state))
                    && !null_string =>
            {
                let next = if vars.iter().any(|v| v.causality == Causality::Parameter) {
                    Model {
                        calculation_ok: None,
                        ..m
                    }
                } else {
                    m
                };
                (desc, s, vec![OK], Some(next))
            }
            _ => (desc, s, vec![ERROR], None),
        }
    }

    fn get(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        let ty = *self.rng.pick(&[
            VarType::Real,
            VarType::Real,
            VarType::Real,
            VarType::Integer,
            VarType::Boolean,
            VarType::String,
        ]);
        let n = 1 + self.rng.below(4);
        let vrs: Vec<u32> = (0..n)
            .map(|_| pick_vr(&mut self.rng, kind, ty, false))
            .collect();
        let null_case = self.rng.below(100);
        let c = self.inst(i).c;
        let f = self.funcs(i);
        let mut reals = vec![0.0f64; n];
        let mut ints = vec![0 as c_int; n];
        let mut strs = vec![null::<c_char>(); n];
        let (vp, nn) = match null_case {
            0 => (null(), n),
            1 => (null(), 0),
            _ => (vrs.as_ptr(), n),
        };
        // SAFETY: arrays of n elements (or NULL with n = 0, or NULL which must be refused).
        let s = unsafe {
            match ty {
                VarType::Real => (f.get_real)(c, vp, nn, reals.as_mut_ptr()),
                VarType::Integer => (f.get_integer)(c, vp, nn, ints.as_mut_ptr()),
                VarType::Boolean => (f.get_boolean)(c, vp, nn, ints.as_mut_ptr()),
                VarType::String => (f.get_string)(c, vp, nn, strs.as_mut_ptr()),
            }
        };
        let name = format!("fmi2Get{ty:?} {vrs:?} (null case {null_case})");
        if !get_allowed(m.state) || null_case == 0 {
            return (name, s, vec![ERROR], None);
        }
        if null_case == 1 {
            return (name, s, vec![OK], None);
        }
        let vars: Option<Vec<&Variable>> = vrs.iter().map(|&r| lookup(kind, r, ty)).collect();
        let Some(vars) = vars else {
            return (name, s, vec![ERROR], None);
        };
        if m.state == State::InitializationMode && vars.iter().any(|v| needs_calculation(v)) {
            // The calculation runs (if parameters changed): its result must be reproducible.
            let expected = match m.calculation_ok {
                Some(true) => vec![OK],
                Some(false) => vec![ERROR],
                None => vec![OK, ERROR],
            };
            return (
                name,
                s,
                expected,
                Some(Model {
                    calculation_ok: Some(s == OK),
                    ..m
                }),
            );
        }
        if s == OK
            && ty == VarType::Real
            && matches!(m.state, State::StepComplete | State::Terminated)
        {
            for (v, x) in vars.iter().zip(&reals) {
                if needs_calculation(v) && !x.is_finite() {
                    self.fail(format!(
                        "{kind:?}: {} = {x} after a successful step",
                        v.name
                    ));
                }
            }
        }
        if s == OK && ty == VarType::String {
            for p in &strs {
                if p.is_null() {
                    self.fail("fmi2GetString returned a NULL string".into());
                }
            }
        }
        (name, s, vec![OK], None)
    }

    fn do_step(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        let h = if self.rng.chance(0.92) {
            *self
                .rng
                .pick(&[1e-5, 1e-5, 1e-5, 2.5e-5, 1e-4, 3e-4, 1e-6, 3.7e-6])
        } else {
            *self.rng.pick(&[0.0, -1e-5, f64::NAN, f64::INFINITY, -0.0])
        };
        let t = if self.rng.chance(0.92) {
            m.time
        } else {
            *self
                .rng
                .pick(&[m.time + 1e-5, m.time - 1e-5, m.time + 0.5e-6, f64::NAN, 0.5])
        };
        let s = self.inst(i).do_step(t, h);
        let name = format!("fmi2DoStep t = {t}, h = {h}");
        let t_ok = t.is_finite() && (t - m.time).abs() <= 1e-9 * m.time.abs().max(1.0);
        if m.state != State::StepComplete || !(h > 0.0 && h.is_finite()) || !t_ok {
            return (name, s, vec![ERROR], None);
        }
        if m.stop
            .is_some_and(|stop| t + h > stop + 1e-9 * stop.abs().max(1.0))
        {
            // Past the declared stopTime: refused, the instance unchanged and usable.
            return (format!("{name} (past stopTime)"), s, vec![ERROR], None);
        }
        if s == ERROR && kind == Kind::motor() {
            // A model failure (the motor state became non-finite, e.g. for extreme parameters
            // and inputs): it must say so and go to the Error state.
            let log = &self.slots[i].inst.as_ref().unwrap().1;
            if logged(log, ERROR, "fmi2DoStep at t = ") {
                self.model_failures += 1;
                return (
                    name,
                    s,
                    vec![ERROR],
                    Some(Model {
                        state: State::Error,
                        ..m
                    }),
                );
            }
        }
        if s == WARNING && kind.designs_an_ntf() {
            // The step in which a ΔΣ modulator overloads warns (logged only if warnings are on).
            let vr_overload = kind.vr("overload");
            if self.inst(i).get_boolean(&[vr_overload]) == Ok(vec![true]) {
                return (name, s, vec![WARNING], Some(Model { time: t + h, ..m }));
            }
        }
        if s == WARNING && kind == Kind::pwm() {
            // The step in which the reference first exceeds v_full_scale warns (the random
            // inputs reach 450 V); overmodulation is then set.
            let vr_overmodulation = kind.vr("overmodulation");
            if self.inst(i).get_boolean(&[vr_overmodulation]) == Ok(vec![true]) {
                return (name, s, vec![WARNING], Some(Model { time: t + h, ..m }));
            }
        }
        (name, s, vec![OK], Some(Model { time: t + h, ..m }))
    }

    fn setup(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let m = self.slots[i].model;
        let start = *self.rng.pick(&[0.0, 0.0, 0.5, -2.0, 1e3, f64::NAN]);
        let tol_defined = self.rng.chance(0.5);
        let tol = *self.rng.pick(&[1e-6, 1e-4, 0.0, -1.0]);
        let stop_defined = self.rng.chance(0.5);
        let stop = start + *self.rng.pick(&[1.0, 0.0, -1.0]);
        // SAFETY: live instance.
        let s = unsafe {
            (self.inst(i).f().setup_experiment)(
                self.inst(i).c,
                tol_defined as c_int,
                tol,
                start,
                stop_defined as c_int,
                stop,
            )
        };
        let ok = m.state == State::Instantiated
            && start.is_finite()
            && (!tol_defined || tol > 0.0)
            && (!stop_defined || stop >= start);
        let name = format!(
            "fmi2SetupExperiment start {start} tol {tol_defined}/{tol} stop {stop_defined}/{stop}"
        );
        (
            name,
            s,
            vec![if ok { OK } else { ERROR }],
            ok.then_some(Model {
                start,
                time: start,
                stop: stop_defined.then_some(stop),
                ..m
            }),
        )
    }

    fn exit_init(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let m = self.slots[i].model;
        let s = self.inst(i).exit_init();
        if m.state != State::InitializationMode {
            return ("fmi2ExitInitializationMode".into(), s, vec![ERROR], None);
        }
        let expected = match m.calculation_ok {
            Some(true) => vec![OK],
            Some(false) => vec![ERROR],
            None => vec![OK, ERROR],
        };
        let next = if s == OK {
            Model {
                state: State::StepComplete,
                time: m.start,
                calculation_ok: Some(true),
                ..m
            }
        } else {
            Model {
                state: State::Error,
                calculation_ok: Some(false),
                ..m
            }
        };
        ("fmi2ExitInitializationMode".into(), s, expected, Some(next))
    }

    fn debug_logging(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let m = self.slots[i].model;
        let on = self.rng.chance(0.6);
        let n = self.rng.below(3);
        let names: Vec<&str> = (0..n)
            .map(|_| {
                if self.rng.chance(0.1) {
                    "logBogus"
                } else {
                    *self.rng.pick(&CATEGORIES)
                }
            })
            .collect();
        let owned: Vec<CString> = names.iter().map(|s| CString::new(*s).unwrap()).collect();
        let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
        let null_array = n > 0 && self.rng.chance(0.05);
        // SAFETY: live instance; n NUL-terminated strings, or NULL which must be refused.
        let s = unsafe {
            (self.inst(i).f().set_debug_logging)(
                self.inst(i).c,
                on as c_int,
                n,
                if null_array { null() } else { ptrs.as_ptr() },
            )
        };
        let name = format!("fmi2SetDebugLogging {on} {names:?} (NULL {null_array})");
        if null_array || names.contains(&"logBogus") {
            return (name, s, vec![ERROR], None);
        }
        // No categories: all follow `on`. Named ones: on enables exactly those, off disables them.
        let named = names.contains(&"logStatusError");
        let errors_logged = match (n == 0, on) {
            (true, _) => on,
            (false, true) => named,
            (false, false) => m.errors_logged && !named,
        };
        (name, s, vec![OK], Some(Model { errors_logged, ..m }))
    }

    fn fmu_state(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let kind = self.slots[i].kind;
        let m = self.slots[i].model;
        let c = self.inst(i).c;
        let f = self.funcs(i);
        let mine: Vec<usize> = (0..self.saved.len())
            .filter(|&k| self.saved[k].owner == i)
            .collect();
        match self.rng.below(8) {
            0 | 1 => {
                // fmi2GetFMUstate: a new state, or over one of this instance's.
                let mut p: *mut c_void = null_mut();
                let reuse = !mine.is_empty() && self.rng.chance(0.3);
                let k = if reuse {
                    *self.rng.pick(&mine)
                } else {
                    usize::MAX
                };
                if reuse {
                    p = self.saved[k].ptr;
                }
                // SAFETY: live instance; p NULL or a live state of this instance.
                let s = unsafe { (f.get_fmu_state)(c, &mut p) };
                if s == OK {
                    if reuse {
                        assert_eq!(p, self.saved[k].ptr, "a state is updated in place");
                        self.saved[k].model = m;
                    } else {
                        self.saved.push(Saved {
                            kind,
                            owner: i,
                            ptr: p,
                            model: m,
                        });
                    }
                }
                (
                    format!("fmi2GetFMUstate (reuse {reuse})"),
                    s,
                    vec![OK],
                    None,
                )
            }
            2 | 3 => {
                // fmi2SetFMUstate from any saved state: of this instance, of another instance
                // of this FMU, or of the other FMU (the last two are refused).
                if self.saved.is_empty() {
                    // SAFETY: live instance; NULL state (refused).
                    let s = unsafe { (f.set_fmu_state)(c, null_mut()) };
                    return ("fmi2SetFMUstate NULL".into(), s, vec![ERROR], None);
                }
                let k = self.rng.below(self.saved.len());
                let (sk, so, sp, sm) = (
                    self.saved[k].kind,
                    self.saved[k].owner,
                    self.saved[k].ptr,
                    self.saved[k].model,
                );
                // SAFETY: live instance; a live state (of this instance, or of another one,
                // which is not in this instance's registry and is refused unread).
                let s = unsafe { (f.set_fmu_state)(c, sp) };
                if sk != kind {
                    return (
                        format!("fmi2SetFMUstate (from the {sk:?})"),
                        s,
                        vec![ERROR],
                        None,
                    );
                }
                if so != i {
                    return (
                        "fmi2SetFMUstate (from another instance)".into(),
                        s,
                        vec![ERROR],
                        None,
                    );
                }
                (
                    format!("fmi2SetFMUstate (saved in {:?})", sm.state),
                    s,
                    vec![OK],
                    Some(Model {
                        errors_logged: m.errors_logged,
                        stop: m.stop,
                        ..sm
                    }),
                )
            }
            4 => {
                // fmi2FreeFMUstate of one of this instance's states.
                if mine.is_empty() {
                    let mut p: *mut c_void = null_mut();
                    // SAFETY: live instance; *p NULL (a no-op).
                    let s = unsafe { (f.free_fmu_state)(c, &mut p) };
                    return ("fmi2FreeFMUstate NULL".into(), s, vec![OK], None);
                }
                let k = *self.rng.pick(&mine);
                let mut p = self.saved[k].ptr;
                // SAFETY: live instance; a live state of this instance, freed once.
                let s = unsafe { (f.free_fmu_state)(c, &mut p) };
                if s == OK {
                    assert!(p.is_null());
                    self.saved.swap_remove(k);
                }
                ("fmi2FreeFMUstate".into(), s, vec![OK], None)
            }
            5 => {
                // Serialize one of this instance's states.
                if mine.is_empty() {
                    let mut n = 0usize;
                    // SAFETY: live instance; NULL state (refused).
                    let s = unsafe { (f.serialized_fmu_state_size)(c, null_mut(), &mut n) };
                    return (
                        "fmi2SerializedFMUstateSize NULL".into(),
                        s,
                        vec![ERROR],
                        None,
                    );
                }
                let k = *self.rng.pick(&mine);
                let (p, sm) = (self.saved[k].ptr, self.saved[k].model);
                let mut n = 0usize;
                // SAFETY: live instance; a live state; out pointer.
                let s = unsafe { (f.serialized_fmu_state_size)(c, p, &mut n) };
                if s != OK {
                    return ("fmi2SerializedFMUstateSize".into(), s, vec![OK], None);
                }
                let short = self.rng.chance(0.1);
                let size = if short {
                    n - 1 - self.rng.below(n - 1)
                } else {
                    n
                };
                let mut buf = vec![0u8; n];
                // SAFETY: buffer of at least `size` bytes.
                let s =
                    unsafe { (f.serialize_fmu_state)(c, p, buf.as_mut_ptr() as *mut c_char, size) };
                if s == OK && !short {
                    self.buffers.push((kind, buf, sm));
                    if self.buffers.len() > 16 {
                        self.buffers.remove(0);
                    }
                }
                (
                    format!("fmi2SerializeFMUstate (buffer {size} of {n})"),
                    s,
                    vec![if short { ERROR } else { OK }],
                    None,
                )
            }
            _ => {
                // Deserialize a buffer: intact, corrupted, truncated, or of the other FMU.
                if self.buffers.is_empty() {
                    let mut p: *mut c_void = null_mut();
                    // SAFETY: live instance; NULL buffer (refused).
                    let s = unsafe { (f.deserialize_fmu_state)(c, null(), 8, &mut p) };
                    return ("fmi2DeSerializeFMUstate NULL".into(), s, vec![ERROR], None);
                }
                let k = self.rng.below(self.buffers.len());
                let (bk, mut bytes, bm) = (
                    self.buffers[k].0,
                    self.buffers[k].1.clone(),
                    self.buffers[k].2,
                );
                let damage = self.rng.below(4);
                match damage {
                    1 => {
                        let j = self.rng.below(bytes.len());
                        bytes[j] ^= 1 << self.rng.below(8);
                    }
                    2 => bytes.truncate(self.rng.below(bytes.len())),
                    _ => {}
                }
                let mut p: *mut c_void = null_mut();
                // SAFETY: live instance; a buffer of bytes.len() bytes.
                let s = unsafe {
                    (f.deserialize_fmu_state)(
                        c,
                        bytes.as_ptr() as *const c_char,
                        bytes.len(),
                        &mut p,
                    )
                };
                let ok = bk == kind && (damage == 0 || damage == 3);
                if s == OK {
                    self.saved.push(Saved {
                        kind,
                        owner: i,
                        ptr: p,
                        model: bm,
                    });
                }
                (
                    format!("fmi2DeSerializeFMUstate (from the {bk:?}, damage {damage})"),
                    s,
                    vec![if ok { OK } else { ERROR }],
                    None,
                )
            }
        }
    }

    fn status(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let m = self.slots[i].model;
        let c = self.inst(i).c;
        let f = self.funcs(i);
        let kind_arg = self.rng.below(5) as c_int;
        let which = self.rng.below(5);
        let (mut r, mut iv, mut p) = (f64::NAN, -1 as c_int, null::<c_char>());
        // SAFETY: live instance; out pointers.
        let s = unsafe {
            match which {
                0 => (f.get_status)(c, kind_arg, &mut iv),
                1 => (f.get_real_status)(c, kind_arg, &mut r),
                2 => (f.get_integer_status)(c, kind_arg, &mut iv),
                3 => (f.get_boolean_status)(c, kind_arg, &mut iv),
                _ => (f.get_string_status)(c, kind_arg, &mut p),
            }
        };
        let name = format!(
            "fmi2Get{}Status kind {kind_arg}",
            ["", "Real", "Integer", "Boolean", "String"][which]
        );
        if !status_allowed(m.state) {
            return (name, s, vec![ERROR], None);
        }
        let expected = match (which, kind_arg) {
            (1, 2) => {
                if s == OK && r.to_bits() != m.time.to_bits() {
                    self.fail(format!(
                        "fmi2LastSuccessfulTime = {r}, the model says {}",
                        m.time
                    ));
                }
                OK
            }
            (3, 3) => {
                if s == OK && iv != 0 {
                    self.fail("fmi2Terminated: the slave never asks to terminate".into());
                }
                OK
            }
            (1, _) | (3, _) => ERROR,
            _ => DISCARD,
        };
        (name, s, vec![expected], None)
    }

    fn unsupported(&mut self, i: usize) -> (String, i32, Vec<i32>, Option<Model>) {
        let c = self.inst(i).c;
        let f = self.funcs(i);
        let vr: c_uint = 0;
        let order: c_int = 1;
        let mut x = 0.0;
        let which = self.rng.below(4);
        // SAFETY: live instance; one-element arrays.
        let s = unsafe {
            match which {
                0 => (f.get_directional_derivative)(c, &vr, 1, &vr, 1, &x, &mut x),
                1 => (f.set_real_input_derivatives)(c, &vr, 1, &order, &x),
                2 => (f.get_real_output_derivatives)(c, &vr, 1, &order, &mut x),
                _ => (f.cancel_step)(c),
            }
        };
        (
            format!("unsupported function {which}"),
            s,
            vec![ERROR],
            None,
        )
    }
}

#[test]
fn random_call_sequences_agree_with_the_state_machine() {
    let calls = env_usize(
        "CONFORMANCE_CALLS",
        // under valgrind enough calls that each FMU's states are saved and restored a few
        // times (with five FMUs 3000 calls restored one state; 20 000 restore over 20)
        if under_valgrind() { 20_000 } else { 200_000 },
    ) as u64;
    let seed = std::env::var("CONFORMANCE_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed_f00d_u64);
    let libs: Vec<(Kind, Library)> = kinds().into_iter().map(|k| (k, k.load())).collect();
    let mut fz = Fuzzer {
        rng: Rng::new(seed),
        slots: Vec::new(),
        saved: Vec::new(),
        buffers: Vec::new(),
        history: VecDeque::new(),
        slot_history: vec![VecDeque::new(); 2 * libs.len()],
        failing_slot: 0,
        calls: 0,
        counts: Default::default(),
        model_failures: 0,
    };
    for (kind, lib) in &libs {
        for _ in 0..2 {
            fz.slots.push(Slot {
                kind: *kind,
                lib,
                inst: None,
                model: Model::fresh(),
            });
        }
    }
    let t0 = std::time::Instant::now();
    while fz.calls < calls {
        let i = fz.rng.below(fz.slots.len());
        fz.step(i);
    }
    let elapsed = t0.elapsed();
    // Free the remaining states through the instance that made them (a freed instance's
    // states were dropped from `saved` with it).
    for s in std::mem::take(&mut fz.saved) {
        let inst = &fz.slots[s.owner].inst.as_ref().unwrap().0;
        let mut p = s.ptr;
        // SAFETY: a live state of this instance, freed once.
        assert_eq!(unsafe { (inst.f().free_fmu_state)(inst.c, &mut p) }, OK);
    }
    println!(
        "{} calls (seed {seed:#x}) in {elapsed:?}; motor model failures {}",
        fz.calls, fz.model_failures
    );
    for (name, c) in &fz.counts {
        println!(
            "  {name:<40} ok {:>6} warning {:>3} discard {:>5} error {:>6} fatal {}",
            c[0], c[1], c[2], c[3], c[4]
        );
    }
    // The sequence must have explored the state machine, not stayed in a corner of it.
    let ok_steps: u64 = fz
        .counts
        .iter()
        .filter(|(k, _)| k.ends_with("fmi2DoStep"))
        .map(|(_, c)| c[0])
        .sum();
    let ok_exits: u64 = fz
        .counts
        .iter()
        .filter(|(k, _)| k.ends_with("fmi2ExitInitializationMode"))
        .map(|(_, c)| c[0])
        .sum();
    let ok_restores: u64 = fz
        .counts
        .iter()
        .filter(|(k, _)| k.ends_with("fmi2SetFMUstate"))
        .map(|(_, c)| c[0])
        .sum();
    assert!(
        ok_steps > calls / 100 && ok_exits > calls / 1000 && ok_restores > calls / 1000,
        "steps {ok_steps}, initializations {ok_exits}, restores {ok_restores}"
    );
}
