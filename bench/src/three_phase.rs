//! The three-phase study of `scripts/three_phase.py` through the Rust importer: Table III
//! (9 NTF rows × 3 loads, nonlinear motor, 0.7 s each, three reference runs) and the load step
//! (5 strategies, 3 s each, one reference run), one thread. The same cells as the fmpy study,
//! so the two wall times compare the masters, not the work.

use fmi_import::{Instance, Library, OK};
use fmu_modulator::md as dsm;
use fmu_motor::md as motor;
use std::f64::consts::PI;
use std::time::Instant;

const H: f64 = 1e-5;
const V_PEAK: f64 = 192.0;
const LOADS: [f64; 3] = [0.0, 1.366, 5.08];
const TABLE3_STEPS: usize = 70_000;
const STEP_STEPS: usize = 300_000;
const STEP_AT: usize = 100_000;
const PROBE_STEPS: usize = 20_000;

/// A row: design slip (None = DELSIG; NaN = the reference motor's slip) and band zero.
const ROWS: [(Option<f64>, bool); 9] = [
    (None, false),
    (Some(0.043), false),
    (Some(0.2), false),
    (Some(0.6), false),
    (Some(0.043), true),
    (Some(0.2), true),
    (Some(0.6), true),
    (Some(f64::NAN), false),
    (Some(f64::NAN), true),
];

fn legs(lib: &Library, design_slip: Option<f64>, band_zero: bool) -> Vec<Instance<'_>> {
    (0..3)
        .map(|_| {
            let (inst, _) = lib.instantiate("leg", dsm::GUID, false);
            let inst = inst.expect("modulator instance");
            if let Some(s) = design_slip {
                assert_eq!(
                    inst.set_integer(&[dsm::vr::NTF_DESIGN], &[dsm::ntfdesign::MOTOR_FIR]),
                    OK
                );
                assert_eq!(inst.set_real(&[dsm::vr::DESIGN_SLIP], &[s]), OK);
                assert_eq!(
                    inst.set_boolean(&[dsm::vr::FIR_BAND_ZERO], &[band_zero]),
                    OK
                );
            }
            inst.initialize();
            inst
        })
        .collect()
}

fn nonlinear_motor(lib: &Library, load: f64, start_voltage: f64) -> Instance<'_> {
    let (inst, _) = lib.instantiate("motor", motor::GUID, false);
    let inst = inst.expect("motor instance");
    assert_eq!(
        inst.set_integer(&[motor::vr::MODEL], &[motor::motormodel::NONLINEAR]),
        OK
    );
    assert_eq!(
        inst.set_real(
            &[motor::vr::START_VOLTAGE, motor::vr::LOAD_TORQUE],
            &[start_voltage, load]
        ),
        OK
    );
    inst.initialize();
    inst
}

fn commands(k: usize) -> [f64; 3] {
    let wt = 2.0 * PI * 50.0 * k as f64 * H;
    [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0].map(|p| V_PEAK * (wt + p).cos())
}

fn step_legs(legs: &[Instance], k: usize) -> [f64; 3] {
    let u = commands(k);
    let mut v = [0.0; 3];
    for (j, leg) in legs.iter().enumerate() {
        assert_eq!(leg.set_real(&[dsm::vr::V_REF], &[u[j]]), OK);
        assert_eq!(leg.do_step(k as f64 * H, H), OK);
        v[j] = leg.real(dsm::vr::V_OUT);
    }
    v
}

/// The 50 Hz positive-sequence gain of three modulators alone (as the fmpy study probes it).
fn fundamental_gain(lib: &Library, design_slip: Option<f64>, band_zero: bool) -> f64 {
    let l = legs(lib, design_slip, band_zero);
    let (mut num, mut den) = ((0.0, 0.0), (0.0, 0.0));
    for k in 0..PROBE_STEPS {
        let (v, u) = (step_legs(&l, k), commands(k));
        let wt = 2.0 * PI * 50.0 * k as f64 * H;
        for (j, p) in [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0].iter().enumerate() {
            let (c, s) = ((wt + p).cos(), (wt + p).sin());
            num = (num.0 + v[j] * c, num.1 + v[j] * s);
            den = (den.0 + u[j] * c, den.1 + u[j] * s);
        }
    }
    (num.0.hypot(num.1)) / (den.0.hypot(den.1))
}

/// i_a_avg of a motor driven for `n` steps by `legs` (None: the ideal commands), the load
/// switching from `loads.0` to `loads.1` at step `at`; a tracking master re-designs.
fn drive(
    lib_m: &Library,
    legs: Option<&[Instance]>,
    loads: (f64, f64),
    at: usize,
    n: usize,
    start_voltage: f64,
    tracking: bool,
) -> Vec<f64> {
    let m = nonlinear_motor(lib_m, loads.0, start_voltage);
    let mut i = Vec::with_capacity(n);
    let (mut filtered, mut design) = (m.real(motor::vr::SLIP_ACTUAL), 0.2);
    for k in 0..n {
        if k == at {
            assert_eq!(m.set_real(&[motor::vr::LOAD_TORQUE], &[loads.1]), OK);
        }
        let v = legs.map(|l| step_legs(l, k)).unwrap_or_else(|| commands(k));
        assert_eq!(
            m.set_real(&[motor::vr::V_A, motor::vr::V_B, motor::vr::V_C], &v),
            OK
        );
        assert_eq!(m.do_step(k as f64 * H, H), OK);
        let out = m
            .get_real(&[motor::vr::I_A_AVG, motor::vr::SLIP_ACTUAL])
            .unwrap();
        i.push(out[0]);
        if let (true, Some(l)) = (tracking, legs) {
            filtered += H / 0.02 * (out[1] - filtered);
            if (filtered - design).abs() > 0.02 {
                design = filtered;
                for leg in l {
                    assert_eq!(leg.set_real(&[dsm::vr::DESIGN_SLIP], &[design]), OK);
                }
            }
        }
    }
    i
}

fn snr_db(i: &[f64], r: &[f64], from: usize) -> f64 {
    let (s, e) = i[from..]
        .iter()
        .zip(&r[from..])
        .fold((0.0, 0.0), |(s, e), (x, y)| {
            (s + y * y, e + (x - y) * (x - y))
        });
    10.0 * (s / e).log10()
}

/// Wall seconds of Table III and the load step, and the SNR of the FIR σd = 0.2 cell at
/// 5.08 N·m (a check that the cells are the study's).
pub fn study(mod_lib: &Library, mot_lib: &Library) -> (f64, f64) {
    let t0 = Instant::now();
    let mut check = f64::NAN;
    for &load in &LOADS {
        let reference = nonlinear_motor(mot_lib, load, V_PEAK);
        let sigma_ref = reference.real(motor::vr::SLIP_ACTUAL);
        drop(reference);
        let i_ref = drive(
            mot_lib,
            None,
            (load, load),
            usize::MAX,
            TABLE3_STEPS,
            V_PEAK,
            false,
        );
        for (slip, band_zero) in ROWS {
            let slip = slip.map(|s| if s.is_nan() { sigma_ref } else { s });
            let gain = fundamental_gain(mod_lib, slip, band_zero);
            let l = legs(mod_lib, slip, band_zero);
            let i = drive(
                mot_lib,
                Some(&l),
                (load, load),
                usize::MAX,
                TABLE3_STEPS,
                V_PEAK * gain,
                false,
            );
            let snr = snr_db(&i, &i_ref, 20_000);
            if slip == Some(0.2) && !band_zero && load == 5.08 {
                check = snr;
            }
        }
    }
    let loads = (1.366, 5.08);
    drive(mot_lib, None, loads, STEP_AT, STEP_STEPS, V_PEAK, false);
    for (slip, band_zero, tracking) in [
        (None, false, false),
        (Some(0.2), false, false),
        (Some(0.2), false, true),
        (Some(0.2), true, false),
        (Some(0.2), true, true),
    ] {
        let gain = fundamental_gain(mod_lib, slip, band_zero);
        let l = legs(mod_lib, slip, band_zero);
        drive(
            mot_lib,
            Some(&l),
            loads,
            STEP_AT,
            STEP_STEPS,
            V_PEAK * gain,
            tracking,
        );
    }
    (t0.elapsed().as_secs_f64(), check)
}
