//! Parameters a user can get wrong: malformed ntf_custom, NTF designs that cannot be solved,
//! orders and enumerations beyond their range. fmi2ExitInitializationMode must refuse each with
//! fmi2Error and a log naming the parameter, within a bounded time, and the instance must then
//! be in the Error state (fmi2Reset recovers it).

use fmi_export::{Causality, VarType, Variable};
use fmi_import::{
    logged, messages, time_scale, under_valgrind, Instance, Library, ERROR, OK, WARNING,
};
use fmu_modulator::md::{ntfdesign, vr, GUID, VARIABLES};
use std::time::{Duration, Instant};

/// How long refusing a design may take: 5 s on the machine itself, scaled by
/// `CONFORMANCE_TIME_SCALE` where the FMU runs emulated (scripts/test-platforms sets it for
/// qemu-user, which runs the aarch64 code several times slower; the bound measures the machine,
/// the checks beside it do not change).
fn bound() -> Duration {
    Duration::from_secs(5) * time_scale()
}

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_modulator")).unwrap()
}

/// Every Real output and calculated parameter (what an accepted design must leave finite).
fn real_outputs() -> impl Iterator<Item = u32> {
    use Causality::{CalculatedParameter, Output};
    let computed = |v: &&Variable| matches!(v.causality, Output | CalculatedParameter);
    let real = |v: &&Variable| v.ty == VarType::Real;
    VARIABLES.iter().filter(computed).filter(real).map(|v| v.vr)
}

/// Held by the tests that time designs, so that they do not share the cores (and the time
/// bound) with each other.
static TIMED: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[derive(Clone)]
enum P {
    I(u32, i32),
    R(u32, f64),
    S(u32, String),
}

fn set(inst: &Instance, params: &[P]) {
    for p in params {
        let s = match p {
            P::I(r, x) => inst.set_integer(&[*r], &[*x]),
            P::R(r, x) => inst.set_real(&[*r], &[*x]),
            P::S(r, x) => inst.set_string(&[*r], &[x.as_str()]),
        };
        assert_eq!(s, OK);
    }
}

/// Initializes with `params`; returns the exit status, the time it took and the instance.
fn exit_init<'a>(
    lib: &'a Library,
    guid: &str,
    params: &[P],
) -> (i32, Duration, Instance<'a>, fmi_import::Log) {
    let (inst, log) = lib.instantiate("bad", guid, false);
    let inst = inst.unwrap();
    set(&inst, params);
    assert_eq!(inst.setup(0.0), OK);
    assert_eq!(inst.enter_init(), OK);
    let t0 = Instant::now();
    let s = inst.exit_init();
    (s, t0.elapsed(), inst, log)
}

/// Refused, in time, with an error naming `name`, then in the Error state; reset recovers.
fn assert_refused(lib: &Library, what: &str, name: &str, params: &[P]) -> String {
    let (s, dt, inst, log) = exit_init(lib, GUID, params);
    assert_eq!(
        s,
        ERROR,
        "{what}: must be refused; log {:?}",
        messages(&log)
    );
    assert!(dt < bound(), "{what}: refused only after {dt:?}");
    let prefix = format!("fmi2ExitInitializationMode: {name}:");
    let msg = log
        .lock()
        .unwrap()
        .iter()
        .find(|e| e.status == ERROR && e.message.starts_with(&prefix))
        .map(|e| e.message.clone());
    let msg =
        msg.unwrap_or_else(|| panic!("{what}: no error starting {prefix:?}: {:?}", messages(&log)));
    assert_eq!(
        inst.do_step(0.0, 1e-5),
        ERROR,
        "{what}: a failed initialization leaves the Error state"
    );
    assert!(logged(
        &log,
        ERROR,
        "fmi2DoStep: not allowed in state Error"
    ));
    assert_eq!(inst.reset(), OK);
    inst.initialize();
    assert_eq!(
        inst.do_step(0.0, 1e-5),
        OK,
        "{what}: reset must recover the instance"
    );
    println!("{what:<48} {dt:>10.3?}  {msg}");
    msg
}

#[test]
fn malformed_ntf_custom_is_refused_with_the_reason() {
    let lib = library();
    let deep = "[".repeat(100_000);
    let long_numbers = format!("{{\"b\":[1{}],\"a\":[1]}}", ",0.5".repeat(100_000));
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", String::new(), "not valid JSON"),
        ("bad JSON", "{\"b\":[1,2".into(), "not valid JSON"),
        ("percent signs", "%s%n%d".into(), "not valid JSON"),
        (
            "NaN literal",
            "{\"b\":[1,NaN],\"a\":[1]}".into(),
            "not valid JSON",
        ),
        (
            "number out of range",
            "{\"b\":[1,1e999],\"a\":[1]}".into(),
            "not valid JSON",
        ),
        ("deep nesting", deep, "not valid JSON"),
        ("not an object", "[1,2,3]".into(), "must be a JSON object"),
        ("neither form", "{}".into(), "needs either"),
        (
            "an unknown key only",
            "{\"num\":[1]}".into(),
            "unknown key \"num\"",
        ),
        (
            "b without a",
            "{\"b\":[1,-1]}".into(),
            "\"a\" must be an array of numbers",
        ),
        (
            "strings in b",
            "{\"b\":[1,\"x\"],\"a\":[1]}".into(),
            "\"b\" must contain only numbers",
        ),
        (
            "empty b",
            "{\"b\":[],\"a\":[1]}".into(),
            "b and a must be non-empty",
        ),
        (
            "b[0] != a[0]",
            "{\"b\":[2,1],\"a\":[1]}".into(),
            "b[0] must equal a[0]",
        ),
        (
            "a[0] = 0",
            "{\"b\":[0,1],\"a\":[0,1]}".into(),
            "b[0] must equal a[0] != 0",
        ),
        (
            "unstable pole",
            "{\"b\":[1,0],\"a\":[1,-1.01]}".into(),
            "unstable: pole",
        ),
        (
            "pole on the unit circle",
            "{\"zeros\":[[1,0]],\"poles\":[[-1,0]]}".into(),
            "unstable: pole",
        ),
        (
            "unstable complex poles",
            "{\"zeros\":[[1,0],[1,0]],\"poles\":[[0,1.2],[0,-1.2]]}".into(),
            "unstable: pole",
        ),
        (
            "zeros/poles count",
            "{\"zeros\":[[1,0]],\"poles\":[]}".into(),
            "1 zeros and 0 poles",
        ),
        (
            "missing conjugate",
            "{\"zeros\":[[1,0.5]],\"poles\":[[0.5,0]]}".into(),
            "has no conjugate",
        ),
        (
            "malformed pair",
            "{\"zeros\":[[1]],\"poles\":[[0.5,0]]}".into(),
            "must be an array of [re, im] pairs",
        ),
        (
            "unknown key",
            "{\"b\":[1],\"a\":[1],\"c\":1}".into(),
            "unknown key \"c\"",
        ),
        (
            "both forms",
            "{\"b\":[1,-1],\"a\":[1],\"zeros\":[[0.5,0]],\"poles\":[[0,0]]}".into(),
            "different NTFs",
        ),
        (
            "a boolean in b",
            "{\"b\":[1,true],\"a\":[1]}".into(),
            "\"b\" must contain only numbers",
        ),
        (
            "order beyond the maximum",
            long_numbers,
            "exceeds the maximum",
        ),
    ];
    for (what, json, reason) in cases {
        let msg = assert_refused(
            &lib,
            what,
            "ntf_custom",
            &[
                P::I(vr::NTF_DESIGN, ntfdesign::CUSTOM),
                P::S(vr::NTF_CUSTOM, json),
            ],
        );
        assert!(
            msg.contains(reason),
            "{what}: {msg:?} should say {reason:?}"
        );
    }
}

#[test]
fn designs_that_cannot_be_solved_fail_clearly_and_in_time() {
    let lib = library();
    let fir = |order: i32, h_inf: f64| {
        vec![
            P::I(vr::NTF_DESIGN, ntfdesign::MOTOR_FIR),
            P::I(vr::FIR_ORDER, order),
            P::R(vr::H_INF, h_inf),
        ]
    };
    // h_inf at or below 1 is impossible for b[0] = 1 (mean |NTF|² = Σb² ≥ 1).
    for (what, params) in [
        ("motor_fir h_inf = 1", fir(8, 1.0)),
        ("motor_fir h_inf = 0.5", fir(8, 0.5)),
        ("motor_fir h_inf = 1 order 64", fir(64, 1.0)),
        ("delsig h_inf = 1", vec![P::R(vr::H_INF, 1.0)]),
        ("delsig h_inf = -3", vec![P::R(vr::H_INF, -3.0)]),
    ] {
        assert_refused(&lib, what, "h_inf", &params);
    }
    // Barely feasible or numerically hard designs, each with its recorded outcome: a design that
    // meets its contract, or a clear error naming the parameter, within the bound. A change of
    // outcome in either direction fails: it is a decision (update the expectation), not noise.
    use Outcome::{Design, Refused};
    let hard: Vec<(&str, Vec<P>, Outcome)> = vec![
        ("motor_fir h_inf = 1.0001 order 8", fir(8, 1.0001), Design),
        // No room left (h_inf − 1 = 1e-9): the exchange stalls — the violated maxima, refined
        // to rounding, are frequencies it already has — and names h_inf, the FIR module's
        // documented limit for h_inf − 1 ≲ 1e-5 (before the maxima's Newton refinement was
        // fixed to stop bisecting at every step, the exchange ended naming fir_order).
        (
            "motor_fir h_inf = 1 + 1e-9 order 8",
            fir(8, 1.0 + 1e-9),
            Refused("h_inf"),
        ),
        ("motor_fir h_inf = 1.0001 order 32", fir(32, 1.0001), Design),
        ("motor_fir h_inf = 1e6 order 8", fir(8, 1e6), Design),
        ("motor_fir h_inf = 1.5 order 32", fir(32, 1.5), Design),
        (
            "motor_fir design_slip = 1e-9",
            [fir(8, 1.5), vec![P::R(vr::DESIGN_SLIP, 1e-9)]].concat(),
            Design,
        ),
        (
            "motor_fir Lm^2 = Ls*Lr (1 - 1e-12)",
            [
                fir(8, 1.5),
                vec![P::R(
                    vr::MOTOR_LM,
                    (0.4592f64 * 0.457 * (1.0 - 1e-12)).sqrt(),
                )],
            ]
            .concat(),
            Design,
        ),
        (
            "motor_fir fs = 1 Hz",
            [
                fir(8, 1.5),
                vec![P::R(vr::FS, 1.0), P::R(vr::EVAL_FREQUENCY, 0.1)],
            ]
            .concat(),
            Design,
        ),
        (
            "delsig h_inf = 1.0001 order 8",
            vec![P::R(vr::H_INF, 1.0001), P::I(vr::ORDER, 8)],
            Refused("h_inf"),
        ),
        (
            "delsig h_inf = 1 + 1e-12 order 1",
            vec![P::R(vr::H_INF, 1.0 + 1e-12), P::I(vr::ORDER, 1)],
            Design,
        ),
        (
            "delsig h_inf = 1e6 order 8",
            vec![P::R(vr::H_INF, 1e6), P::I(vr::ORDER, 8)],
            Design,
        ),
        (
            "delsig osr = 1e-3",
            vec![P::R(vr::OSR, 1e-3)],
            Refused("osr"),
        ),
        // The cases: osr = 0.5 delivered a peak gain of 1.79 for h_inf 1.5; osr = 1
        // was refused naming h_inf.
        ("delsig osr = 0.5", vec![P::R(vr::OSR, 0.5)], Refused("osr")),
        ("delsig osr = 1", vec![P::R(vr::OSR, 1.0)], Refused("osr")),
        (
            "delsig osr = 1.1 order 8",
            vec![P::R(vr::OSR, 1.1), P::I(vr::ORDER, 8)],
            Refused("osr"),
        ),
        (
            "delsig fs = 1e10 (the largest)",
            vec![P::R(vr::FS, 1e10)],
            Design,
        ),
        (
            "motor_fir fs = 1e10 (the largest)",
            [fir(8, 1.5), vec![P::R(vr::FS, 1e10)]].concat(),
            Design,
        ),
        (
            "delsig osr = 1e12 order 8",
            vec![P::R(vr::OSR, 1e12), P::I(vr::ORDER, 8)],
            Design,
        ),
    ];
    check_hard_designs(&lib, hard);
}

#[test]
fn the_largest_fir_orders_design_in_time() {
    let lib = library();
    let fir = |order: i32, h_inf: f64| {
        vec![
            P::I(vr::NTF_DESIGN, ntfdesign::MOTOR_FIR),
            P::I(vr::FIR_ORDER, order),
            P::R(vr::H_INF, h_inf),
        ]
    };
    // Legal designs (orders within 1..=64, h_inf > 1 with room for shaping): they must succeed.
    check_hard_designs(
        &lib,
        vec![
            (
                "motor_fir h_inf = 1.5 order 64",
                fir(64, 1.5),
                Outcome::Design,
            ),
            (
                "motor_fir h_inf = 1.0001 order 64",
                fir(64, 1.0001),
                Outcome::Design,
            ),
            (
                "motor_fir h_inf = 1.5 order 48",
                fir(48, 1.5),
                Outcome::Design,
            ),
        ],
    );
}

/// What a hard design must give.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Outcome {
    /// A design that meets its contract (peak gain ≤ h_inf, finite calculated values, runs).
    Design,
    /// fmi2Error with a log "fmi2ExitInitializationMode: <parameter>: …".
    Refused(&'static str),
}

/// Each design gives its expected outcome, within the bound.
fn check_hard_designs(lib: &Library, hard: Vec<(&str, Vec<P>, Outcome)>) {
    let _serial = TIMED.lock().unwrap_or_else(|e| e.into_inner());
    for (what, params, expected) in hard {
        let (s, dt, inst, log) = exit_init(lib, GUID, &params);
        assert!(dt < bound(), "{what}: took {dt:?}");
        if expected == Outcome::Design {
            assert_eq!(s, OK, "{what}: must design; log {:?}", messages(&log));
        } else {
            assert_eq!(
                s, ERROR,
                "{what}: must be refused ({expected:?}), but designed"
            );
        }
        if s == OK {
            let h_inf = inst.real(vr::H_INF);
            let peak = inst.real(vr::NTF_PEAK_GAIN);
            assert!(
                peak.is_finite() && peak <= h_inf + 1e-6,
                "{what}: accepted design has peak gain {peak} > h_inf {h_inf}"
            );
            for r in real_outputs() {
                assert!(
                    inst.real(r).is_finite(),
                    "{what}: calculated value {r} = {}",
                    inst.real(r)
                );
            }
            // It must also run.
            inst.set_real(&[vr::V_REF], &[100.0]);
            // fmi2Warning exactly when the loop overloads (some extreme designs do at once).
            let status = inst.do_step(0.0, 1e-4);
            let overload = inst.get_boolean(&[vr::OVERLOAD]).unwrap()[0];
            assert_eq!(
                status,
                if overload { WARNING } else { OK },
                "{what}: overload {overload}"
            );
            assert!(inst.real(vr::V_OUT_AVG).is_finite());
            println!("{what:<48} {dt:>10.3?}  ok, peak gain {peak}");
        } else {
            assert_eq!(s, ERROR);
            let l = log.lock().unwrap();
            let e = l
                .iter()
                .find(|e| {
                    e.status == ERROR && e.message.starts_with("fmi2ExitInitializationMode: ")
                })
                .unwrap_or_else(|| panic!("{what}: {l:?}"));
            // "<parameter>: <reason>"
            let rest = &e.message["fmi2ExitInitializationMode: ".len()..];
            let param = rest.split(':').next().unwrap();
            assert!(
                VARIABLES.iter().any(|v| v.name == param),
                "{what}: the error must name a parameter: {:?}",
                e.message
            );
            assert!(
                matches!(expected, Outcome::Refused(p) if p == param),
                "{what}: expected {expected:?}: {:?}",
                e.message
            );
            println!("{what:<48} {dt:>10.3?}  {}", e.message);
        }
    }
}

#[test]
fn orders_and_enumerations_beyond_their_range_are_refused() {
    let lib = library();
    let fir = ntfdesign::MOTOR_FIR;
    let cases: Vec<(&str, Vec<P>)> = vec![
        ("order", vec![P::I(vr::ORDER, 0)]),
        ("order", vec![P::I(vr::ORDER, 9)]),
        ("order", vec![P::I(vr::ORDER, -1)]),
        ("order", vec![P::I(vr::ORDER, i32::MAX)]),
        ("order", vec![P::I(vr::ORDER, i32::MIN)]),
        (
            "fir_order",
            vec![P::I(vr::NTF_DESIGN, fir), P::I(vr::FIR_ORDER, 0)],
        ),
        (
            "fir_order",
            vec![P::I(vr::NTF_DESIGN, fir), P::I(vr::FIR_ORDER, 65)],
        ),
        (
            "fir_order",
            vec![P::I(vr::NTF_DESIGN, fir), P::I(vr::FIR_ORDER, -7)],
        ),
        (
            "fir_order",
            vec![P::I(vr::NTF_DESIGN, fir), P::I(vr::FIR_ORDER, i32::MAX)],
        ),
        ("opt", vec![P::I(vr::OPT, 4)]),
        ("opt", vec![P::I(vr::OPT, -1)]),
        ("quantizer_levels", vec![P::I(vr::QUANTIZER_LEVELS, 1)]),
        ("quantizer_levels", vec![P::I(vr::QUANTIZER_LEVELS, 0)]),
        (
            "quantizer_levels",
            vec![P::I(vr::QUANTIZER_LEVELS, i32::MIN)],
        ),
        (
            "quantizer_levels",
            vec![P::I(vr::QUANTIZER_LEVELS, i32::MAX)],
        ),
        ("ntf_design", vec![P::I(vr::NTF_DESIGN, 0)]),
        ("ntf_design", vec![P::I(vr::NTF_DESIGN, 4)]),
        ("ntf_design", vec![P::I(vr::NTF_DESIGN, -1)]),
        ("osr", vec![P::R(vr::OSR, 0.0)]),
        ("osr", vec![P::R(vr::OSR, -1.0)]),
        ("fs", vec![P::R(vr::FS, -1e5)]),
        ("fs", vec![P::R(vr::FS, 1e300)]),
        ("fs", vec![P::R(vr::FS, 2e10)]),
        ("eval_frequency", vec![P::R(vr::EVAL_FREQUENCY, 50_000.0)]),
        ("eval_frequency", vec![P::R(vr::EVAL_FREQUENCY, -1.0)]),
        ("eval_slip", vec![P::R(vr::EVAL_SLIP, 0.0)]),
        ("eval_amplitude", vec![P::R(vr::EVAL_AMPLITUDE, 0.0)]),
        ("eval_amplitude", vec![P::R(vr::EVAL_AMPLITUDE, -190.0)]),
        (
            "design_slip",
            vec![P::I(vr::NTF_DESIGN, fir), P::R(vr::DESIGN_SLIP, 1.5)],
        ),
        ("motor_Lm", vec![P::R(vr::MOTOR_LM, 0.46)]),
        ("motor_Rs", vec![P::R(vr::MOTOR_RS, 0.0)]),
        ("dither", vec![P::R(vr::DITHER, -1.0)]),
    ];
    for (name, params) in cases {
        let what = format!(
            "{name} {}",
            params
                .iter()
                .map(|p| match p {
                    P::I(_, x) => x.to_string(),
                    P::R(_, x) => x.to_string(),
                    P::S(_, x) => x.clone(),
                })
                .collect::<Vec<_>>()
                .join(" ")
        );
        assert_refused(&lib, &what, name, &params);
    }
}

/// A small deterministic generator (xorshift64*), so that a failing vector can be replayed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[(self.next() % v.len() as u64) as usize]
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Inside the domain [lo, hi] (log-uniform) nine times in ten, else just outside it.
    fn around(&mut self, lo: f64, hi: f64, outside: &[f64]) -> f64 {
        if self.next().is_multiple_of(10) {
            self.pick(outside)
        } else {
            self.uniform(lo.ln(), hi.ln()).exp()
        }
    }
}

/// The poles of the `ntf` JSON, as magnitudes.
fn pole_magnitudes(ntf: &str) -> Vec<f64> {
    let poles = &ntf[ntf.find("\"poles\":").expect("poles") + 8..];
    let nums: Vec<f64> = poles
        .split(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().expect("number"))
        .collect();
    nums.chunks(2).map(|p| p[0].hypot(p[1])).collect()
}

/// The property: over random parameter vectors (each parameter inside or just outside its
/// stated domain), every accepted design meets h_inf (relative tolerance 1e-5) and is
/// stable, unless DELSIG's own algorithm returned it above h_inf (then fmi2Warning naming
/// h_inf and the peak); every refused one names a parameter.
#[test]
fn random_parameter_vectors_give_designs_within_h_inf_or_name_a_parameter() {
    let _serial = TIMED.lock().unwrap_or_else(|e| e.into_inner());
    let lib = library();
    let names: Vec<&str> = VARIABLES.iter().map(|v| v.name).collect();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut warned) = (0, 0);
    let mut refused = std::collections::BTreeMap::new();
    // Under valgrind (~50x slower) a few dozen vectors and no FIR designs (one SDP there takes
    // minutes): the memory checks concern the C glue, which the DELSIG cases exercise alike.
    let valgrind = under_valgrind();
    let n: usize = if valgrind { 40 } else { 400 };
    for case in 0..n {
        let design = rng.pick(&[ntfdesign::DELSIG, ntfdesign::MOTOR_FIR]);
        let order = if rng.next().is_multiple_of(5) {
            rng.pick(&[0, 9, -1])
        } else {
            1 + (rng.next() % 8) as i32
        };
        let params = vec![
            P::I(vr::NTF_DESIGN, design),
            P::I(vr::ORDER, order),
            P::R(vr::OSR, rng.around(1.0, 1e4, &[0.5, 0.999, 0.0, -1.0])),
            P::I(vr::OPT, rng.pick(&[0, 1, 2, 3, 3, 3, -1, 4])),
            P::R(
                vr::H_INF,
                rng.around(1.0001, 8.0, &[1.0, 0.99, 1.0 + 1e-9, 1.000001]),
            ),
            P::I(vr::FIR_ORDER, rng.pick(&[1, 2, 4, 8, 8, 12, 16, 0, 65])),
            P::R(vr::DESIGN_SLIP, rng.around(1e-3, 1.0, &[0.0, 1.01, -0.1])),
            P::I(vr::QUANTIZER_LEVELS, rng.pick(&[2, 2, 3, 5, 17, 1, 0])),
            P::R(vr::FS, rng.around(1e3, 1e10, &[0.0, -1.0, 1.01e10])),
            P::R(vr::EVAL_FREQUENCY, rng.around(1.0, 400.0, &[-1.0])),
        ];
        if valgrind && design == ntfdesign::MOTOR_FIR {
            continue;
        }
        let (s, dt, inst, log) = exit_init(&lib, GUID, &params);
        assert!(valgrind || dt < bound(), "case {case}: took {dt:?}");
        let l = log.lock().unwrap().clone();
        match s {
            OK | WARNING => {
                let (h_inf, peak) = (inst.real(vr::H_INF), inst.real(vr::NTF_PEAK_GAIN));
                let ntf = inst.get_string(&[vr::NTF]).unwrap()[0].clone();
                assert!(
                    pole_magnitudes(&ntf).iter().all(|r| *r < 1.0),
                    "case {case}: unstable accepted design {ntf}"
                );
                if s == WARNING {
                    let w = l
                        .iter()
                        .find(|e| e.status == WARNING)
                        .expect("a warning logged");
                    assert!(
                        design == ntfdesign::DELSIG
                            && w.message.starts_with("h_inf: DELSIG's synthesizeNTF")
                            && w.message.contains(&format!("{peak:.6}"))
                            && peak > h_inf,
                        "case {case}: {:?}",
                        w.message
                    );
                    warned += 1;
                } else {
                    assert!(
                        peak <= h_inf * (1.0 + 1e-5),
                        "case {case}: accepted design with peak {peak} > h_inf {h_inf}"
                    );
                    ok += 1;
                }
            }
            _ => {
                let e = l
                    .iter()
                    .find(|e| {
                        e.status == ERROR && e.message.starts_with("fmi2ExitInitializationMode: ")
                    })
                    .unwrap_or_else(|| panic!("case {case}: {l:?}"));
                let rest = &e.message["fmi2ExitInitializationMode: ".len()..];
                let param = rest.split(':').next().unwrap();
                assert!(
                    names.contains(&param),
                    "case {case}: names no parameter: {:?}",
                    e.message
                );
                *refused.entry(param.to_string()).or_insert(0) += 1;
            }
        }
    }
    println!("{n} vectors: {ok} designs within h_inf, {warned} DELSIG designs above h_inf delivered with a warning, refused {refused:?}");
    assert!(
        valgrind || (ok > n / 10 && refused.len() >= 5),
        "the vectors must exercise both outcomes"
    );
}
