//! `design_slip` set between steps (through the C ABI): the FIR NTF is re-designed before
//! the next tick, the error memory carries over, calculated parameters follow, a failed
//! re-design leaves everything as it was, and FMU states across a re-design are exact.

use deltasigma::modulator::Modulator;
use deltasigma::Ntf;
use fmi_import::{Instance, Library, ERROR, OK, WARNING};
use fmu_modulator::md::{ntfdesign, vr, GUID};

const H: f64 = 1e-5;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_modulator")).unwrap()
}

fn fir_instance(lib: &Library, design_slip: f64) -> (Instance<'_>, fmi_import::Log) {
    let (m, log) = lib.instantiate("dsm", GUID, true);
    let m = m.unwrap();
    assert_eq!(
        m.set_integer(&[vr::NTF_DESIGN], &[ntfdesign::MOTOR_FIR]),
        OK
    );
    assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[design_slip]), OK);
    m.initialize();
    (m, log)
}

fn v_ref(k: u64) -> f64 {
    190.0 * (2.0 * std::f64::consts::PI * 50.0 * k as f64 * H).sin()
}

/// Runs ticks `from..to`, one per step; returns the levels.
fn run(m: &Instance, from: u64, to: u64) -> Vec<f64> {
    (from..to)
        .map(|k| {
            assert_eq!(m.set_real(&[vr::V_REF], &[v_ref(k)]), OK);
            assert_eq!(m.do_step(k as f64 * H, H), OK, "tick {k}");
            m.real(vr::V_OUT)
        })
        .collect()
}

fn ntf_b(m: &Instance) -> Vec<f64> {
    Ntf::parse_custom(&m.get_string(&[vr::NTF]).unwrap()[0])
        .unwrap()
        .b
}

#[test]
fn a_redesign_between_steps_takes_over_with_the_error_memory() {
    let lib = library();
    let (m, log) = fir_instance(&lib, 0.2);
    let b1 = ntf_b(&m);
    let mut reference = Modulator::new(&b1, &[1.0], 2, 0.0, 1).unwrap();
    let before = run(&m, 0, 5000);
    assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[0.6]), OK);
    // The NTF and the predictions are those of a fresh design at 0.6.
    let (fresh, _) = fir_instance(&lib, 0.6);
    assert_eq!(
        m.get_string(&[vr::NTF]).unwrap(),
        fresh.get_string(&[vr::NTF]).unwrap()
    );
    for r in [vr::NTF_PEAK_GAIN, vr::NOISE_GAIN, vr::PREDICTED_SNR_DB] {
        assert_eq!(m.real(r), fresh.real(r), "calculated parameter {r}");
    }
    assert!(log.lock().unwrap().iter().any(|e| e
        .message
        .starts_with("NTF re-designed (motor_fir: fir_order ")
        && e.message
            .contains(", design_slip 0.6, fir_band_zero false) in ")
        && e.message.contains(" ms, in force from tick 5000")));
    let after = run(&m, 5000, 20_000);
    // The same as the error-feedback loop switched to the new NTF at tick 5000.
    let expected: Vec<f64> = (0..20_000u64)
        .map(|k| {
            if k == 5000 {
                reference.retarget(&ntf_b(&fresh)).unwrap();
            }
            reference.tick(v_ref(k) / 320.0).0 * 320.0
        })
        .collect();
    assert_eq!([before, after].concat(), expected);
    assert!(!m.get_boolean(&[vr::OVERLOAD]).unwrap()[0]);
}

#[test]
fn an_fmu_state_saved_before_a_redesign_replays_it_bit_for_bit() {
    let lib = library();
    let (m, _) = fir_instance(&lib, 0.2);
    run(&m, 0, 3000);
    let saved = m.get_state().unwrap();
    let bytes = m.serialize(&saved).unwrap();
    let go = |m: &Instance| {
        assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[0.043]), OK);
        let v = run(m, 3000, 9000);
        (v, m.get_string(&[vr::NTF]).unwrap(), m.real(vr::Y_PEAK))
    };
    let first = go(&m);
    assert_eq!(m.set_state(&saved), OK);
    assert_eq!(m.real(vr::DESIGN_SLIP), 0.2);
    assert_eq!(go(&m), first);
    // … and in another instance, from the serialized bytes.
    let (other, _) = fir_instance(&lib, 0.6);
    let restored = other.deserialize(&bytes).unwrap();
    assert_eq!(other.set_state(&restored), OK);
    assert_eq!(go(&other), first);
}

#[test]
fn a_failed_redesign_leaves_the_old_ntf_in_force() {
    let lib = library();
    let (m, log) = fir_instance(&lib, 0.2);
    let (twin, _) = fir_instance(&lib, 0.2);
    run(&m, 0, 2000);
    run(&twin, 0, 2000);
    let ntf = m.get_string(&[vr::NTF]).unwrap();
    for bad in [0.0, 1.5, -0.2] {
        assert_eq!(
            m.set_real(&[vr::DESIGN_SLIP], &[bad]),
            ERROR,
            "design_slip = {bad}"
        );
        assert!(log
            .lock()
            .unwrap()
            .iter()
            .any(|e| e.status == ERROR && e.message.contains("design_slip: must be in (0, 1]")));
        assert_eq!(m.real(vr::DESIGN_SLIP), 0.2);
        assert_eq!(m.get_string(&[vr::NTF]).unwrap(), ntf);
    }
    // The instance carries on as if nothing had been set.
    assert_eq!(run(&m, 2000, 6000), run(&twin, 2000, 6000));
}

#[test]
fn design_slip_does_not_touch_a_delsig_ntf() {
    let lib = library();
    let (m, log) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    m.initialize();
    let (twin, _) = lib.instantiate("twin", GUID, false);
    let twin = twin.unwrap();
    twin.initialize();
    let ntf = m.get_string(&[vr::NTF]).unwrap();
    run(&m, 0, 100);
    run(&twin, 0, 100);
    // A new value has no effect on a delsig NTF: fmi2Warning naming design_slip.
    assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[0.6]), WARNING);
    let warnings: Vec<String> = log
        .lock()
        .unwrap()
        .iter()
        .filter(|e| e.status == WARNING)
        .map(|e| e.message.clone())
        .collect();
    assert_eq!(
        warnings,
        ["design_slip: set to 0.6 between steps, but ntf_design = delsig does not use it: no effect, the NTF in force stays"]
    );
    assert_eq!(m.real(vr::DESIGN_SLIP), 0.6, "the value is taken");
    // The same value again is no change: OK, no second warning.
    assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[0.6]), OK);
    assert_eq!(
        log.lock()
            .unwrap()
            .iter()
            .filter(|e| e.status == WARNING)
            .count(),
        1
    );
    // Outside its domain it is refused here too (a slip ≤ 0 is no motor's), the value kept.
    for bad in [0.0, -0.2, 1.5] {
        assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[bad]), ERROR, "{bad}");
        assert_eq!(m.real(vr::DESIGN_SLIP), 0.6);
    }
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.status == ERROR && e.message.contains("design_slip: must be in (0, 1], got 0")));
    assert_eq!(m.get_string(&[vr::NTF]).unwrap(), ntf);
    assert_eq!(run(&m, 100, 200), run(&twin, 100, 200));
}
