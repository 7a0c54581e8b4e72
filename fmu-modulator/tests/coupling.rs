//! Coupling at any communication step, through the C ABI: `v_out_avg` is the exact time
//! average of the leg voltage over the step, and the switching counters agree with the
//! bitstream of a run at one tick per step. A DC input makes the bitstream independent of
//! the step size, so any step sequence can be compared with that one run.

use fmi_import::{Instance, Library, OK};
use fmu_modulator::md::{ntfdesign, vr, GUID};

const FS: f64 = 1e5;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_modulator")).unwrap()
}

fn initialized(lib: &Library, design: i32) -> Instance<'_> {
    let (m, _) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    assert_eq!(m.set_integer(&[vr::NTF_DESIGN], &[design]), OK);
    m.initialize();
    assert_eq!(m.set_real(&[vr::V_REF], &[117.0]), OK);
    m
}

/// The levels of ticks 0..n at one tick per step (V).
fn bitstream(lib: &Library, design: i32, n: usize) -> Vec<f64> {
    let m = initialized(lib, design);
    (0..n)
        .map(|k| {
            assert_eq!(m.do_step(k as f64 / FS, 1.0 / FS), OK);
            m.real(vr::V_OUT)
        })
        .collect()
}

/// ∫ of the piecewise-constant leg voltage over [x0, x1) (clock periods), divided by the
/// length: tick k's level holds on [k, k+1).
fn time_average(levels: &[f64], x0: f64, x1: f64) -> f64 {
    let mut integral = 0.0;
    for (k, v) in levels.iter().enumerate() {
        let overlap = (x1.min(k as f64 + 1.0) - x0.max(k as f64)).max(0.0);
        integral += v * overlap;
    }
    integral / (x1 - x0)
}

fn changes(levels: &[f64]) -> i32 {
    levels.windows(2).filter(|w| w[0] != w[1]).count() as i32
}

/// Runs steps of the given sizes (clock periods, cycled) and checks every step's average,
/// the level at its end and the switching counters against the one-tick bitstream.
fn check_steps(lib: &Library, design: i32, ticks_per_step: &[f64], steps: usize) {
    let levels = bitstream(lib, design, 4000);
    let m = initialized(lib, design);
    // Step boundaries in clock periods, each computed afresh (not accumulated), so that they
    // are the intended points to an ulp.
    let cycle: f64 = ticks_per_step.iter().sum();
    let boundary = |i: usize| {
        let (c, r) = (i / ticks_per_step.len(), i % ticks_per_step.len());
        c as f64 * cycle + ticks_per_step[..r].iter().sum::<f64>()
    };
    for i in 0..steps {
        let (x0, x1) = (boundary(i), boundary(i + 1));
        let (t, h) = (x0 / FS, (x1 - x0) / FS);
        assert_eq!(m.do_step(t, h), OK, "step {i}");
        let t = t + h;
        let avg = m.real(vr::V_OUT_AVG);
        let expected = time_average(&levels, x0, x1);
        assert!(
            (avg - expected).abs() < 1e-9,
            "steps of {ticks_per_step:?}: step {i} [{x0}, {x1}): v_out_avg {avg} != {expected}"
        );
        let ticked = (x1 - 1e-6).ceil() as usize; // ticks 0..ticked have run
        assert_eq!(
            m.real(vr::V_OUT),
            levels[ticked - 1],
            "step {i}: v_out is the level in force at t + h"
        );
        let count = m.get_integer(&[vr::SWITCH_COUNT]).unwrap()[0];
        assert_eq!(count, changes(&levels[..ticked]), "step {i}");
        let rate = m.real(vr::SWITCHING_RATE);
        assert!(
            (rate - count as f64 / t).abs() <= 1e-9 * rate.max(1.0),
            "step {i}: rate {rate}"
        );
    }
}

#[test]
fn v_out_avg_is_the_time_average_over_fractional_steps() {
    let lib = library();
    for design in [ntfdesign::DELSIG, ntfdesign::MOTOR_FIR] {
        // 2000 periods: t itself resolves ~ulp(2000) = 2e-13 periods there, which at a 0.4-period
        // step is 4e-10 V of the ±320 V swing; the resolution of t bounds the agreement.
        for k in [2.5, 0.4, 1.5, 7.0, 3.3] {
            check_steps(&lib, design, &[k], (2000.0 / k) as usize);
        }
    }
}

#[test]
fn v_out_avg_is_the_time_average_over_variable_steps() {
    let lib = library();
    check_steps(&lib, ntfdesign::MOTOR_FIR, &[1.0, 2.5, 10.0, 3.3, 0.4], 200);
}

#[test]
fn the_switching_rate_of_a_binary_modulator_is_below_the_clock() {
    let lib = library();
    let m = initialized(&lib, ntfdesign::DELSIG);
    assert_eq!(m.get_integer(&[vr::SWITCH_COUNT]).unwrap()[0], 0);
    assert_eq!(m.real(vr::SWITCHING_RATE), 0.0);
    assert_eq!(m.do_step(0.0, 0.1), OK);
    let rate = m.real(vr::SWITCHING_RATE);
    // A level change needs two ticks: the rate is at most fs (every tick) and, at a DC input
    // of 117/320, well above zero.
    assert!(rate > 0.05 * FS && rate <= FS, "switching rate {rate} Hz");
}
