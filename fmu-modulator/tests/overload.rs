//! A modulator driven past its stable range: `overload` rises (and stays), one warning is
//! logged and the step where it rises returns fmi2Warning (the others fmi2OK),
//! `stability_margin` falls to 0 or below, the output stays a valid level and never NaN, and, as documented
//! (modelDescription/DeltaSigmaModulator.html), the loop filter restarts from rest on each
//! overload, after which the modulator carries on normally.

use deltasigma::modulator::Modulator;
use deltasigma::{impulse_l1_norm, Ntf};
use fmi_import::{Instance, Library, OK, WARNING};
use fmu_modulator::md::{ntfdesign, vr, GUID};

const V_FS: f64 = 320.0;

struct Reference {
    m: Modulator,
    bound: f64,
    resets: u64,
}

impl Reference {
    /// The documented behaviour, rebuilt from the FMU's reported NTF: each tick quantizes;
    /// |y| beyond (L − 1) + ‖h‖₁ restarts the loop filter from rest.
    fn new(inst: &Instance) -> Reference {
        let ntf = Ntf::parse_custom(&inst.get_string(&[vr::NTF]).unwrap()[0]).unwrap();
        let bound = 1.0 + impulse_l1_norm(&ntf.b, &ntf.a);
        Reference {
            m: Modulator::new(&ntf.b, &ntf.a, 2, 0.0, 1).unwrap(),
            bound,
            resets: 0,
        }
    }
    fn tick(&mut self, v_ref: f64) -> (f64, f64) {
        let (q, y) = self.m.tick(v_ref / V_FS);
        if y.abs() > self.bound {
            self.m.reset();
            self.resets += 1;
        }
        (q * V_FS, y.abs())
    }
}

fn overloaded(design: i32, order: i32) {
    let lib = Library::load(&fmi_import::release_library("fmu_modulator")).unwrap();
    let (inst, log) = lib.instantiate("overload", GUID, false);
    let inst = inst.unwrap();
    assert_eq!(
        inst.set_integer(
            &[vr::NTF_DESIGN, vr::FIR_ORDER, vr::ORDER],
            &[design, order, order]
        ),
        OK
    );
    inst.initialize();
    let mut reference = Reference::new(&inst);
    let h = 1e-5;
    let mut peak = 0.0f64;
    let mut first_overload = None;
    let mut warning_steps = Vec::new();
    assert_eq!(
        inst.real(vr::STABILITY_MARGIN),
        1.0,
        "at rest y_peak = 0: the full margin"
    );
    // 20 ms at 1.2·v_full_scale, then 20 ms of a 50 Hz sine well inside the range.
    for k in 0..4000u64 {
        let t = k as f64 * h;
        let v_ref = if k < 2000 {
            1.2 * V_FS
        } else {
            0.5 * V_FS * (2.0 * std::f64::consts::PI * 50.0 * t).sin()
        };
        assert_eq!(inst.set_real(&[vr::V_REF], &[v_ref]), OK);
        match inst.do_step(t, h) {
            OK => {}
            WARNING => warning_steps.push(k),
            s => panic!("step {k}: status {s}"),
        }
        let out = inst
            .get_real(&[vr::V_OUT, vr::V_OUT_AVG, vr::Y_PEAK, vr::STABILITY_MARGIN])
            .unwrap();
        let (level, y) = reference.tick(v_ref);
        peak = peak.max(y);
        assert!(
            out[0] == V_FS || out[0] == -V_FS,
            "step {k}: v_out = {} is not a level",
            out[0]
        );
        assert_eq!(
            out[0], level,
            "step {k}: the FMU departs from the documented overload recovery"
        );
        assert_eq!(
            out[1], out[0],
            "one tick per step: the average is the level"
        );
        assert!(out[2].is_finite(), "step {k}: y_peak = {}", out[2]);
        assert_eq!(out[2], peak, "step {k}: y_peak is the largest |y| so far");
        let margin = (reference.bound - peak) / reference.bound;
        assert!(
            (out[3] - margin).abs() < 1e-12,
            "step {k}: stability_margin {} != {margin}",
            out[3]
        );
        let overload = inst.get_boolean(&[vr::OVERLOAD]).unwrap()[0];
        assert_eq!(
            overload,
            reference.resets > 0,
            "step {k}: overload must rise with the first reset and stay"
        );
        if overload && first_overload.is_none() {
            first_overload = Some(k);
        }
    }
    let first = first_overload
        .unwrap_or_else(|| panic!("design {design} order {order}: 1.2·v_full_scale must overload"));
    assert!(first < 2000);
    assert_eq!(
        warning_steps,
        [first],
        "exactly the step where overload first rises returns fmi2Warning"
    );
    assert!(
        inst.real(vr::STABILITY_MARGIN) <= 0.0,
        "an overloaded modulator has no margin left"
    );
    let l = log.lock().unwrap();
    let warnings: Vec<_> = l
        .iter()
        .filter(|e| e.message.contains("overload"))
        .collect();
    assert_eq!(
        warnings.len(),
        1,
        "logged once, whatever the number of overloads ({}): {warnings:?}",
        reference.resets
    );
    assert_eq!(warnings[0].status, WARNING);
    assert!(
        warnings[0].message.contains("exceeds the stability bound"),
        "{}",
        warnings[0].message
    );
    // The loop recovered: over the last 10 ms (the sine, 2000 ticks after the last overload
    // phase) no tick reset the filter, and the output follows the reference on average.
    let resets_during_overload = reference.resets;
    let (mut sum_out, mut sum_ref) = (0.0, 0.0);
    for k in 4000..6000u64 {
        let t = k as f64 * h;
        let v_ref = 0.5 * V_FS * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
        inst.set_real(&[vr::V_REF], &[v_ref]);
        assert_eq!(inst.do_step(t, h), OK);
        let v = inst.real(vr::V_OUT);
        assert_eq!(v, reference.tick(v_ref).0);
        sum_out += v * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
        sum_ref += v_ref * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
    }
    assert_eq!(
        reference.resets, resets_during_overload,
        "no overload inside the stable range"
    );
    let gain = sum_out / sum_ref;
    println!("design {design} order {order}: first overload at tick {first}, {resets_during_overload} restarts, 50 Hz gain after recovery {gain:.4}");
    assert!(
        (gain - 1.0).abs() < 0.02,
        "the 50 Hz component of v_out must follow v_ref after recovery: gain {gain}"
    );
}

#[test]
fn motor_fir_order_8_overloads_at_1_2_full_scale_and_recovers() {
    overloaded(ntfdesign::MOTOR_FIR, 8);
}

#[test]
fn delsig_order_4_overloads_at_1_2_full_scale_and_recovers() {
    overloaded(ntfdesign::DELSIG, 4);
}
