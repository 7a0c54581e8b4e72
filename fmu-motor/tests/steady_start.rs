//! The steady start (`start_voltage`, `start_frequency`) through the C ABI of the release `.so`.

use fmi_import::{Instance, Library, ERROR, OK, WARNING};
use fmu_motor::md::{vr, GUID};
use std::f64::consts::PI;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_motor")).unwrap()
}

const PHASES: [u32; 3] = [vr::V_A, vr::V_B, vr::V_C];
const OUT: [u32; 7] = [
    vr::SLIP_ACTUAL,
    vr::I_SD,
    vr::I_SQ,
    vr::I_A,
    vr::I_B,
    vr::I_C,
    vr::W_M,
];

/// Balanced supply V·cos(ωτ − k·2π/3) at τ.
fn balanced(v: f64, f: f64, tau: f64) -> [f64; 3] {
    let th = 2.0 * PI * f * tau;
    [
        v * th.cos(),
        v * (th - 2.0 * PI / 3.0).cos(),
        v * (th + 2.0 * PI / 3.0).cos(),
    ]
}

/// Where in the step [t, t + h) the master samples the supply it holds over the step.
#[derive(Clone, Copy, Debug)]
enum Sample {
    /// t + h/2: the held signal's fundamental is in phase with the supply.
    Mid,
    /// t: a Jacobi master, or a source whose output at t is fed over [t, t + h).
    Start,
}

struct Run {
    slip0: f64,
    amp0: f64,
    /// Largest relative deviations of slip_actual and |i_sdq| from their values at t_start.
    d_slip: f64,
    d_amp: f64,
    /// Largest |i_a + i_b + i_c| relative to |i_sdq|.
    sum: f64,
}

/// Sets the Real parameters/inputs `set`, initializes at `t0`, and runs `seconds` at step `h`
/// on the ideal supply of phase peak `v` at `f`, `(v, f)` = `supply`, `(t0, h, seconds)` =
/// `timing`.
fn run(
    inst: &Instance,
    model: i32,
    set: &[(u32, f64)],
    supply: (f64, f64),
    timing: (f64, f64, f64),
    sample: Sample,
) -> Run {
    let ((v, f), (t0, h, seconds)) = (supply, timing);
    assert_eq!(inst.set_integer(&[vr::MODEL], &[model]), OK);
    for &(r, x) in set {
        assert_eq!(inst.set_real(&[r], &[x]), OK);
    }
    assert_eq!(inst.setup(t0), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK);
    let y = inst.get_real(&OUT).unwrap();
    let amp = |y: &[f64]| (y[1] * y[1] + y[2] * y[2]).sqrt();
    let (slip0, amp0) = (y[0], amp(&y));
    let mut r = Run {
        slip0,
        amp0,
        d_slip: 0.0,
        d_amp: 0.0,
        sum: 0.0,
    };
    let n = (seconds / h).round() as usize;
    let mut t = t0;
    for k in 0..n {
        let tau = k as f64 * h
            + match sample {
                Sample::Mid => 0.5 * h,
                Sample::Start => 0.0,
            };
        assert_eq!(inst.set_real(&PHASES, &balanced(v, f, tau)), OK);
        assert_eq!(inst.do_step(t, h), OK);
        t = t0 + (k + 1) as f64 * h;
        let y = inst.get_real(&OUT).unwrap();
        r.d_slip = r.d_slip.max((y[0] - slip0).abs() / slip0.abs());
        r.d_amp = r.d_amp.max((amp(&y) - amp0).abs() / amp0);
        r.sum = r.sum.max((y[3] + y[4] + y[5]).abs() / amp0);
    }
    r
}

#[test]
fn a_steady_start_stays_settled() {
    let lib = library();
    let h = 10e-6;
    // Nonlinear: the three loads of the three-phase study at 192 V, 50 Hz, and a generator load.
    for (load, expect) in [(0.0, 0.131), (1.366, 0.20), (5.08, 0.60), (-20.0, -0.2404)] {
        let (inst, _) = lib.instantiate("m", GUID, false);
        let inst = inst.unwrap();
        let set = [
            (vr::START_VOLTAGE, 192.0),
            (vr::START_FREQUENCY, 50.0),
            (vr::LOAD_TORQUE, load),
        ];
        let r = run(&inst, 1, &set, (192.0, 50.0), (0.0, h, 0.2), Sample::Mid);
        println!(
            "nonlinear, load {load} N.m: slip {:.6}, |i_sdq| {:.6} A; over 0.2 s: max rel. dev. \
             slip {:.2e}, amplitude {:.2e}; |i_a+i_b+i_c| {:.1e}",
            r.slip0, r.amp0, r.d_slip, r.d_amp, r.sum
        );
        assert!((r.slip0 - expect).abs() < 5e-3, "slip {}", r.slip0);
        assert!(
            r.d_slip < 1e-3 && r.d_amp < 1e-3,
            "{load}: {} {}",
            r.d_slip,
            r.d_amp
        );
        assert!(r.sum < 1e-12, "phase currents must sum to 0: {}", r.sum);
    }
    // Linearized at its parameter slip, with a supply other than the defaults.
    for (slip, v, f) in [(0.2, 192.0, 50.0), (0.043, 320.0, 50.0), (0.6, 100.0, 20.0)] {
        let (inst, _) = lib.instantiate("m", GUID, false);
        let inst = inst.unwrap();
        let set = [
            (vr::SLIP, slip),
            (vr::START_VOLTAGE, v),
            (vr::START_FREQUENCY, f),
        ];
        let r = run(&inst, 2, &set, (v, f), (0.0, h, 0.2), Sample::Mid);
        println!(
            "linearized σ = {slip}, {v} V {f} Hz: |i_sdq| {:.6} A; over 0.2 s: max rel. dev. amplitude {:.2e}",
            r.amp0, r.d_amp
        );
        assert!(r.amp0 > 0.1 && r.d_amp < 1e-3, "{}", r.d_amp);
    }
}

#[test]
fn the_start_supply_is_referred_to_t_start_at_any_step() {
    // The phase origin is t_start (as ThreePhaseSource's): a run started at t = 3.7 s with
    // the supply cos(ω(t − t_start)) is settled; a 0.1 ms step (10 sub-steps) too.
    let lib = library();
    for (t0, h) in [(3.7, 10e-6), (0.0, 1e-4)] {
        let (inst, _) = lib.instantiate("m", GUID, false);
        let inst = inst.unwrap();
        let set = [(vr::START_VOLTAGE, 192.0), (vr::LOAD_TORQUE, 1.366)];
        let r = run(&inst, 1, &set, (192.0, 50.0), (t0, h, 0.2), Sample::Mid);
        println!(
            "t_start {t0} s, h {h:e} s: max rel. dev. slip {:.2e}, amplitude {:.2e}",
            r.d_slip, r.d_amp
        );
        assert!(r.d_slip < 1e-3 && r.d_amp < 5e-3);
    }
}

#[test]
fn a_supply_sampled_at_the_step_start_lags_half_a_step() {
    // Fed V·cos(ωt_k) over [t_k, t_k + h) (a Jacobi master, or a source whose value at t_k is
    // held), the motor sees the supply delayed by h/2, a phase offset of ωh/2 = 1.6e-3 rad at
    // 10 µs: a transient of that relative size in the current amplitude (2.3e-3 at no load),
    // 1e-4 in slip. Not the start's doing: the master's coupling shifts the supply.
    let lib = library();
    for load in [0.0, 1.366, 5.08] {
        let (inst, _) = lib.instantiate("m", GUID, false);
        let inst = inst.unwrap();
        let set = [(vr::START_VOLTAGE, 192.0), (vr::LOAD_TORQUE, load)];
        let r = run(
            &inst,
            1,
            &set,
            (192.0, 50.0),
            (0.0, 10e-6, 0.2),
            Sample::Start,
        );
        println!(
            "start-of-step samples, {load} N.m: max rel. dev. slip {:.2e}, amplitude {:.2e}",
            r.d_slip, r.d_amp
        );
        assert!(r.d_slip < 1e-3 && r.d_amp < 5e-3);
    }
}

#[test]
fn settling_from_rest_versus_the_steady_start() {
    // 192 V, 50 Hz, 5.08 N.m (slip 0.600): the slip error after t seconds, from rest and from
    // the steady start, at h = 10 µs.
    let lib = library();
    let h = 10e-6;
    let marks = [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0];
    let mut errs = Vec::new();
    let mut target = f64::NAN;
    for start in [192.0, 0.0] {
        let (inst, _) = lib.instantiate("m", GUID, false);
        let inst = inst.unwrap();
        inst.set_real(&[vr::START_VOLTAGE, vr::LOAD_TORQUE], &[start, 5.08]);
        inst.initialize();
        if start > 0.0 {
            target = inst.real(vr::SLIP_ACTUAL);
        }
        let mut row = Vec::new();
        let mut k = 0usize;
        for t_mark in marks {
            while (k as f64) * h < t_mark - 0.5 * h {
                inst.set_real(&PHASES, &balanced(192.0, 50.0, (k as f64 + 0.5) * h));
                assert_eq!(inst.do_step(k as f64 * h, h), OK);
                k += 1;
            }
            row.push((t_mark, (inst.real(vr::SLIP_ACTUAL) - target).abs()));
        }
        println!(
            "{}: |slip - {target:.6}| after {}",
            if start == 0.0 {
                "from rest   "
            } else {
                "steady start"
            },
            row.iter()
                .map(|(t, e)| format!("{t} s: {e:.1e}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        errs.push(row);
    }
    // The steady start is settled from the first step; from rest it takes seconds.
    assert!(errs[0].iter().all(|&(_, e)| e < 1e-5), "{:?}", errs[0]);
    assert!(errs[1][0].1 > 0.1 && errs[1][6].1 < 1e-3, "{:?}", errs[1]);
}

#[test]
fn start_voltage_zero_keeps_w_m_start() {
    let lib = library();
    let (inst, _) = lib.instantiate("m", GUID, false);
    let inst = inst.unwrap();
    assert_eq!(inst.set_real(&[vr::W_M_START], &[100.0]), OK);
    inst.initialize();
    assert_eq!(inst.real(vr::W_M), 100.0);
    assert_eq!(inst.real(vr::I_A), 0.0);
    assert_eq!(inst.real(vr::START_VOLTAGE), 0.0);
    assert_eq!(inst.real(vr::START_FREQUENCY), 50.0);
}

#[test]
fn bad_start_values_are_refused_naming_the_variable() {
    let lib = library();
    // Values refused at fmi2ExitInitializationMode (both models).
    type Case<'a> = (&'a str, &'a [(u32, f64)], &'a str);
    let cases: [Case; 5] = [
        (
            "start_voltage < 0",
            &[(vr::START_VOLTAGE, -1.0)],
            "start_voltage:",
        ),
        (
            "start_frequency = 0",
            &[(vr::START_VOLTAGE, 192.0), (vr::START_FREQUENCY, 0.0)],
            "start_frequency:",
        ),
        (
            "start_frequency < 0",
            &[(vr::START_FREQUENCY, -50.0)],
            "start_frequency:",
        ),
        (
            "load past standstill torque",
            &[(vr::START_VOLTAGE, 192.0), (vr::LOAD_TORQUE, 6.5)],
            "load_torque:",
        ),
        (
            "generator past pull-out",
            &[(vr::START_VOLTAGE, 192.0), (vr::LOAD_TORQUE, -80.0)],
            "load_torque:",
        ),
    ];
    for (what, set, name) in cases {
        for model in [1, 2] {
            if name == "load_torque:" && model == 2 {
                continue; // the linearized model has no mechanics: load_torque is not used
            }
            let (inst, log) = lib.instantiate("m", GUID, false);
            let inst = inst.unwrap();
            inst.set_integer(&[vr::MODEL], &[model]);
            for &(r, x) in set {
                assert_eq!(inst.set_real(&[r], &[x]), OK);
            }
            assert_eq!(inst.setup(0.0), OK);
            assert_eq!(inst.enter_init(), OK);
            assert_eq!(
                inst.exit_init(),
                ERROR,
                "{what} (model {model}) must be refused"
            );
            let log = log.lock().unwrap();
            let msg = log
                .iter()
                .find(|e| e.status == ERROR && e.message.contains(name))
                .unwrap_or_else(|| panic!("{what}: {log:?}"));
            if name == "load_torque:" {
                assert!(msg.message.contains("breakdown torque"), "{}", msg.message);
            }
            println!("{what}: {}", msg.message);
        }
    }
    // Reading an output in initialization mode runs the same checks.
    let (inst, log) = lib.instantiate("m", GUID, false);
    let inst = inst.unwrap();
    inst.set_real(&[vr::START_VOLTAGE], &[192.0]);
    inst.set_real(&[vr::LOAD_TORQUE], &[7.0]);
    inst.enter_init();
    assert_eq!(inst.get_real(&[vr::I_A]).unwrap_err(), ERROR);
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.message.contains("load_torque:")));
    // Non-finite values are refused by fmi2SetReal, naming the variable.
    for (r, name) in [
        (vr::START_VOLTAGE, "start_voltage"),
        (vr::START_FREQUENCY, "start_frequency"),
    ] {
        for x in [f64::NAN, f64::INFINITY] {
            let (inst, log) = lib.instantiate("m", GUID, false);
            let inst = inst.unwrap();
            assert_eq!(inst.set_real(&[r], &[x]), ERROR);
            assert!(log.lock().unwrap().iter().any(
                |e| e.status == ERROR && e.message.contains(&format!("{name}: must be finite"))
            ));
        }
    }
}

#[test]
fn steady_start_state_roundtrips() {
    // get/set FMU state right after a steady initialization continues bit-identically.
    let lib = library();
    let (a, _) = lib.instantiate("a", GUID, false);
    let (b, _) = lib.instantiate("b", GUID, false);
    let (a, b) = (a.unwrap(), b.unwrap());
    for m in [&a, &b] {
        m.set_real(&[vr::START_VOLTAGE, vr::LOAD_TORQUE], &[192.0, 1.366]);
    }
    a.initialize();
    let s = a.get_state().unwrap();
    let bytes = a.serialize(&s).unwrap();
    a.free_state(s);
    b.initialize();
    let restored = b.deserialize(&bytes).unwrap();
    assert_eq!(b.set_state(&restored), OK);
    b.free_state(restored);
    let h = 1e-5;
    for k in 0..1000 {
        let v = balanced(192.0, 50.0, (k as f64 + 0.5) * h);
        for m in [&a, &b] {
            m.set_real(&PHASES, &v);
            assert_eq!(m.do_step(k as f64 * h, h), OK);
        }
    }
    let (ya, yb) = (a.get_real(&OUT).unwrap(), b.get_real(&OUT).unwrap());
    for (x, y) in ya.iter().zip(&yb) {
        assert_eq!(x.to_bits(), y.to_bits());
    }
}

#[test]
fn an_unstable_steady_state_is_started_with_a_warning() {
    // A light, low-resistance motor: the steady state exists but oscillates away; the FMU
    // starts in it and logs a warning (not an error: the state is the exact equilibrium).
    let lib = library();
    let (inst, log) = lib.instantiate("m", GUID, false);
    let inst = inst.unwrap();
    let p = [
        (vr::B, 0.0),
        (vr::J, 1e-4),
        (vr::RS, 17.7 * 0.05),
        (vr::RR, 13.8 * 0.05),
        (vr::START_VOLTAGE, 50.0),
        (vr::LOAD_TORQUE, 0.1),
    ];
    for (r, x) in p {
        assert_eq!(inst.set_real(&[r], &[x]), OK);
    }
    assert_eq!(inst.setup(0.0), OK);
    assert_eq!(inst.enter_init(), OK);
    // The warning reaches the master as the status of fmi2ExitInitializationMode.
    assert_eq!(inst.exit_init(), WARNING);
    let log = log.lock().unwrap();
    assert!(
        log.iter()
            .any(|e| e.status == WARNING && e.message.contains("not asymptotically stable")),
        "{log:?}"
    );
    // The default motor's steady starts log no warning.
    let (inst, log) = lib.instantiate("m", GUID, false);
    let inst = inst.unwrap();
    inst.set_real(&[vr::START_VOLTAGE, vr::LOAD_TORQUE], &[192.0, 5.08]);
    inst.initialize();
    assert!(!log.lock().unwrap().iter().any(|e| e.status == WARNING));
}
