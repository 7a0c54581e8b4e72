//! The DeltaSigmaModulator through its C ABI (release `.so`, dlopen): tick semantics,
//! parameter errors, the designed NTF.

use deltasigma::modulator::Modulator;
use deltasigma::Ntf;
use fmi_import::{Instance, Library, ERROR, OK};
use fmu_modulator::md::{ntfdesign, vr, GUID};

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_modulator")).unwrap()
}

fn initialized(lib: &Library) -> Instance<'_> {
    let (m, _) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    m.initialize();
    m
}

/// The modulator the FMU runs, rebuilt from its reported NTF.
fn reference(m: &Instance) -> Modulator {
    let ntf = Ntf::parse_custom(&m.get_string(&[vr::NTF]).unwrap()[0]).unwrap();
    Modulator::new(&ntf.b, &ntf.a, 2, 0.0, 1).unwrap()
}

fn v_ref(k: u64) -> f64 {
    190.0 * (2.0 * std::f64::consts::PI * 50.0 * k as f64 * 1e-5).sin()
}

#[test]
fn a_step_of_k_periods_runs_exactly_k_ticks() {
    let lib = library();
    for k in [1u64, 2, 7, 100] {
        let m = initialized(&lib);
        let mut reference = reference(&m);
        let h = k as f64 / 1e5;
        let mut tick = 0u64;
        for step in 0..(2000 / k) {
            let v = v_ref(tick);
            m.set_real(&[vr::V_REF], &[v]);
            assert_eq!(m.do_step(step as f64 * h, h), OK);
            let levels: Vec<f64> = (0..k)
                .map(|_| reference.tick(v / 320.0).0 * 320.0)
                .collect();
            tick += k;
            let avg = levels.iter().sum::<f64>() / k as f64;
            assert_eq!(
                m.real(vr::V_OUT),
                *levels.last().unwrap(),
                "k = {k}, step {step}"
            );
            assert!(
                (m.real(vr::V_OUT_AVG) - avg).abs() < 1e-9,
                "k = {k}, step {step}"
            );
        }
    }
}

#[test]
fn a_million_accumulated_steps_miss_or_repeat_no_tick() {
    let lib = library();
    let m = initialized(&lib);
    let mut reference = reference(&m);
    let h = 1e-5;
    let mut t = 0.0;
    for k in 0..1_000_000u64 {
        let v = v_ref(k);
        m.set_real(&[vr::V_REF], &[v]);
        assert_eq!(m.do_step(t, h), OK);
        t += h;
        let expected = reference.tick(v / 320.0).0 * 320.0;
        assert_eq!(m.real(vr::V_OUT_AVG), expected, "tick {k} at t = {t}");
    }
}

#[test]
fn a_step_that_is_not_a_multiple_of_the_clock_period_runs_the_ticks_inside_it() {
    let lib = library();
    let m = initialized(&lib);
    let mut reference = reference(&m);
    let h = 2.5e-5; // 2.5 clock periods: steps hold 3, 2, 3, 2, … ticks
    let mut next_tick = 0u64;
    let mut level = 0.0;
    for step in 0..4000u64 {
        let t = step as f64 * h;
        let v = v_ref(step);
        m.set_real(&[vr::V_REF], &[v]);
        assert_eq!(m.do_step(t, h), OK);
        let end = ((t + h) * 1e5 - 1e-6).ceil() as u64;
        let levels: Vec<f64> = (next_tick..end)
            .map(|_| reference.tick(v / 320.0).0 * 320.0)
            .collect();
        assert_eq!(levels.len(), if step % 2 == 0 { 3 } else { 2 });
        // Time average: even steps [5j, 5j+2.5) hold ticks 5j, 5j+1, 5j+2 (the last for half a
        // period); odd steps start half a period before their first tick, under the level in
        // force, then hold two ticks for a period each.
        let avg = if step % 2 == 0 {
            (levels[0] + levels[1] + 0.5 * levels[2]) / 2.5
        } else {
            (0.5 * level + levels[0] + levels[1]) / 2.5
        };
        next_tick = end;
        level = *levels.last().unwrap();
        assert!((m.real(vr::V_OUT_AVG) - avg).abs() < 1e-9, "step {step}");
        assert_eq!(m.real(vr::V_OUT), level, "step {step}");
    }
    // A step shorter than a clock period may hold no tick: the level is held.
    let m = initialized(&lib);
    m.set_real(&[vr::V_REF], &[100.0]);
    assert_eq!(m.do_step(0.0, 0.3e-5), OK); // tick 0
    let held = m.real(vr::V_OUT);
    assert_eq!(m.do_step(0.3e-5, 0.3e-5), OK); // no tick in [3 µs, 6 µs)
    assert_eq!(m.real(vr::V_OUT), held);
    assert_eq!(m.real(vr::V_OUT_AVG), held);
}

#[test]
fn bad_parameters_are_refused_naming_the_parameter() {
    let lib = library();
    let fir = ntfdesign::MOTOR_FIR;
    let custom = ntfdesign::CUSTOM;
    // (parameter named in the error, Integer and Real values set, ntf_custom)
    type Case<'a> = (&'a str, Vec<(u32, i32)>, Vec<(u32, f64)>, Option<&'a str>);
    let cases: Vec<Case> = vec![
        ("order", vec![(vr::ORDER, 0)], vec![], None),
        ("order", vec![(vr::ORDER, 9)], vec![], None),
        ("osr", vec![], vec![(vr::OSR, 0.0)], None),
        ("h_inf", vec![], vec![(vr::H_INF, 1.0)], None),
        (
            "h_inf",
            vec![(vr::NTF_DESIGN, fir)],
            vec![(vr::H_INF, 0.9)],
            None,
        ),
        ("opt", vec![(vr::OPT, 7)], vec![], None),
        (
            "fir_order",
            vec![(vr::NTF_DESIGN, fir), (vr::FIR_ORDER, 0)],
            vec![],
            None,
        ),
        (
            "fir_order",
            vec![(vr::NTF_DESIGN, fir), (vr::FIR_ORDER, 65)],
            vec![],
            None,
        ),
        (
            "design_slip",
            vec![(vr::NTF_DESIGN, fir)],
            vec![(vr::DESIGN_SLIP, 0.0)],
            None,
        ),
        (
            "motor_Lm",
            vec![(vr::NTF_DESIGN, fir)],
            vec![(vr::MOTOR_LM, 0.5)],
            None,
        ),
        ("fs", vec![], vec![(vr::FS, 0.0)], None),
        ("v_full_scale", vec![], vec![(vr::V_FULL_SCALE, -1.0)], None),
        (
            "quantizer_levels",
            vec![(vr::QUANTIZER_LEVELS, 1)],
            vec![],
            None,
        ),
        ("ntf_design", vec![(vr::NTF_DESIGN, 4)], vec![], None),
        ("dither", vec![], vec![(vr::DITHER, -0.1)], None),
        ("eval_slip", vec![], vec![(vr::EVAL_SLIP, 1.5)], None),
        (
            "ntf_custom",
            vec![(vr::NTF_DESIGN, custom)],
            vec![],
            Some("{\"b\":[1,2"),
        ),
        (
            "ntf_custom",
            vec![(vr::NTF_DESIGN, custom)],
            vec![],
            Some("{\"b\":[2,1],\"a\":[1]}"),
        ),
        (
            "ntf_custom",
            vec![(vr::NTF_DESIGN, custom)],
            vec![],
            Some("{\"b\":[1,0],\"a\":[1,-1.01]}"),
        ),
        (
            "ntf_custom",
            vec![(vr::NTF_DESIGN, custom)],
            vec![],
            Some(""),
        ),
    ];
    for (name, ints, reals, custom_json) in cases {
        let (m, log) = lib.instantiate("dsm", GUID, false);
        let m = m.unwrap();
        for (r, x) in ints {
            assert_eq!(m.set_integer(&[r], &[x]), OK);
        }
        for (r, x) in reals {
            assert_eq!(m.set_real(&[r], &[x]), OK);
        }
        if let Some(j) = custom_json {
            assert_eq!(m.set_string(&[vr::NTF_CUSTOM], &[j]), OK);
        }
        m.setup(0.0);
        m.enter_init();
        let t0 = std::time::Instant::now();
        assert_eq!(m.exit_init(), ERROR, "{name} must be refused");
        assert!(
            t0.elapsed().as_secs_f64() < 5.0,
            "{name}: refused only after {:?}",
            t0.elapsed()
        );
        let log = log.lock().unwrap();
        assert!(
            log.iter()
                .any(|e| e.status == ERROR && e.message.contains(&format!("{name}:"))),
            "{name}: {log:?}"
        );
    }
    let (m, log) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    assert_eq!(m.set_real(&[vr::H_INF], &[f64::INFINITY]), ERROR);
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.message.contains("h_inf: must be finite")));
}

#[test]
fn custom_ntf_is_used_as_given_and_reported() {
    let lib = library();
    let (m, _) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    m.set_integer(&[vr::NTF_DESIGN], &[ntfdesign::CUSTOM]);
    m.set_string(
        &[vr::NTF_CUSTOM],
        &["{\"zeros\":[[1,0],[1,0]],\"poles\":[[0.5,0],[0.5,0]]}"],
    );
    m.initialize();
    let ntf = Ntf::parse_custom(&m.get_string(&[vr::NTF]).unwrap()[0]).unwrap();
    assert_eq!(ntf.b, vec![1.0, -2.0, 1.0]);
    assert_eq!(ntf.a, vec![1.0, -1.0, 0.25]);
    // (1 − z⁻¹)²/(1 − 0.5z⁻¹)² peaks at z = −1: 4/2.25.
    assert!((m.real(vr::NTF_PEAK_GAIN) - 4.0 / 2.25).abs() < 1e-9);
}

#[test]
fn an_absurd_step_size_fails_instead_of_hanging() {
    let lib = library();
    let (m, log) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    m.initialize();
    let t0 = std::time::Instant::now();
    assert_eq!(m.do_step(0.0, 1e300), ERROR);
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.message.contains("communicationStepSize")));
}
