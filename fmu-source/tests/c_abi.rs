//! The ThreePhaseSource through its C ABI, loaded from the release `.so` with dlopen, against
//! the closed form of its documentation (written out here independently of `waveform`).

use fmi_import::{Instance, Library, ERROR, OK};
use fmu_source::md::{vr, GUID};
use std::f64::consts::PI;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_source")).unwrap()
}

const OUTPUTS: [u32; 4] = [vr::V_A, vr::V_B, vr::V_C, vr::V_REF];

/// [v_a, v_b, v_c, v_ref] at τ = t − t_start, from the documented equations.
fn closed_form(amplitude: f64, frequency: f64, phase: f64, ramp_time: f64, tau: f64) -> [f64; 4] {
    let (a, theta) = if ramp_time > 0.0 && tau < ramp_time {
        (
            amplitude * tau / ramp_time,
            2.0 * PI * frequency * tau * tau / (2.0 * ramp_time),
        )
    } else {
        (amplitude, 2.0 * PI * frequency * (tau - ramp_time / 2.0))
    };
    let v = |k: f64| a * (theta + phase - k * 2.0 * PI / 3.0).cos();
    [v(0.0), v(1.0), v(2.0), v(0.0)]
}

/// Agreement to 1e-12 relative to the amplitude: pointwise relative error is meaningless at
/// the zero crossings, and the angle's rounding (~1e-14 rad here) scales with the amplitude.
fn assert_outputs(inst: &Instance, expected: [f64; 4], amplitude: f64, what: &str) {
    let got = inst.get_real(&OUTPUTS).unwrap();
    for (k, (g, e)) in got.iter().zip(expected).enumerate() {
        assert!(
            (g - e).abs() <= 1e-12 * amplitude,
            "{what}, output {k}: {g} vs {e}"
        );
    }
    assert_eq!(got[0].to_bits(), got[3].to_bits(), "v_ref is v_a");
}

fn with_parameters<'a>(lib: &'a Library, p: [f64; 4], t_start: f64) -> Instance<'a> {
    let (inst, _) = lib.instantiate("src", GUID, false);
    let inst = inst.unwrap();
    assert_eq!(
        inst.set_real(
            &[vr::AMPLITUDE, vr::FREQUENCY, vr::PHASE, vr::RAMP_TIME],
            &p
        ),
        OK
    );
    assert_eq!(inst.setup(t_start), OK);
    assert_eq!(inst.enter_init(), OK);
    inst
}

#[test]
fn defaults_give_192_v_at_50_hz() {
    let lib = library();
    let (inst, _) = lib.instantiate("src", GUID, false);
    let inst = inst.unwrap();
    let p = inst
        .get_real(&[vr::AMPLITUDE, vr::FREQUENCY, vr::PHASE, vr::RAMP_TIME])
        .unwrap_err();
    assert_eq!(p, ERROR, "no fmi2GetReal before initialization mode");
    inst.initialize();
    assert_eq!(
        inst.get_real(&[vr::AMPLITUDE, vr::FREQUENCY, vr::PHASE, vr::RAMP_TIME])
            .unwrap(),
        [192.0, 50.0, 0.0, 0.0]
    );
    assert_outputs(
        &inst,
        closed_form(192.0, 50.0, 0.0, 0.0, 0.0),
        192.0,
        "t_start",
    );
    assert_eq!(inst.real(vr::V_A), 192.0);
}

#[test]
fn outputs_are_the_values_at_t_start_then_at_the_end_of_each_step() {
    let lib = library();
    let (amplitude, frequency, phase) = (320.0, 60.0, 0.7);
    for t_start in [0.0, 0.25, -3.0, 1e3] {
        let inst = with_parameters(&lib, [amplitude, frequency, phase, 0.0], t_start);
        // in initialization mode the outputs are computed on demand, already at t_start
        assert_outputs(
            &inst,
            closed_form(amplitude, frequency, phase, 0.0, 0.0),
            amplitude,
            "init mode",
        );
        assert_eq!(inst.exit_init(), OK);
        assert_outputs(
            &inst,
            closed_form(amplitude, frequency, phase, 0.0, 0.0),
            amplitude,
            "t_start",
        );
        // Steps of varying size, the communication point accumulated as masters do. They
        // span about 2 s (θ ≈ 730 rad): beyond that the reference's own rounding of θ and
        // of θ + phase − 2π/3 (a few ulps of θ) exceeds 1e-12 rad.
        let steps = [
            1e-4,
            3.7e-5,
            2e-3,
            1e-6,
            1.23e-3,
            5e-5,
            1.0 / 300.0,
            7.77e-4,
        ];
        let mut t = t_start;
        for i in 0..2000 {
            let h = steps[i % steps.len()] * (1.0 + (i % 7) as f64 * 0.01);
            assert_eq!(inst.do_step(t, h), OK);
            let tau = (t + h) - t_start;
            assert_outputs(
                &inst,
                closed_form(amplitude, frequency, phase, 0.0, tau),
                amplitude,
                &format!("t_start {t_start}, step {i}"),
            );
            t += h;
        }
    }
}

#[test]
fn the_soft_start_ramps_amplitude_and_frequency() {
    let lib = library();
    let (amplitude, frequency, phase, ramp) = (100.0, 50.0, -0.4, 0.1);
    let inst = with_parameters(&lib, [amplitude, frequency, phase, ramp], 0.5);
    assert_eq!(inst.exit_init(), OK);
    assert_eq!(inst.get_real(&OUTPUTS).unwrap(), [0.0; 4], "off at t_start");
    let h = 1e-4;
    let mut peak_first_half: f64 = 0.0;
    for k in 0..3000 {
        let t = 0.5 + k as f64 * h;
        assert_eq!(inst.do_step(t, h), OK);
        let tau = (t + h) - 0.5;
        assert_outputs(
            &inst,
            closed_form(amplitude, frequency, phase, ramp, tau),
            amplitude,
            &format!("step {k}"),
        );
        let v = inst.get_real(&OUTPUTS).unwrap();
        assert!((v[0] + v[1] + v[2]).abs() <= 1e-12 * amplitude);
        let size = v[..3].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if tau <= ramp / 2.0 {
            peak_first_half = peak_first_half.max(size);
        }
        // after the ramp the three phases span the full amplitude: max |v_k| ≥ A·cos(π/6)
        if tau >= ramp {
            assert!(size >= amplitude * (PI / 6.0).cos() - 1e-9 && size <= amplitude + 1e-9);
        }
    }
    assert!(peak_first_half <= amplitude / 2.0 + 1e-9);
}

#[test]
fn bad_parameters_are_refused_naming_the_parameter() {
    let lib = library();
    let cases: [(&str, u32, f64); 5] = [
        ("amplitude", vr::AMPLITUDE, -1.0),
        ("frequency", vr::FREQUENCY, -50.0),
        ("ramp_time", vr::RAMP_TIME, -0.1),
        ("amplitude", vr::AMPLITUDE, -1e-300),
        ("ramp_time", vr::RAMP_TIME, -f64::MIN_POSITIVE),
    ];
    for (name, r, value) in cases {
        let (inst, log) = lib.instantiate("src", GUID, false);
        let inst = inst.unwrap();
        assert_eq!(inst.set_real(&[r], &[value]), OK);
        assert_eq!(inst.setup(0.0), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), ERROR, "{name} = {value} must be refused");
        let log = log.lock().unwrap();
        assert!(
            log.iter()
                .any(|e| e.status == ERROR && e.message.contains(&format!("{name}: must be >= 0"))),
            "{name}: {log:?}"
        );
    }
    // Non-finite values are refused when set, by the layer, also naming the parameter.
    for (name, r) in [
        ("amplitude", vr::AMPLITUDE),
        ("frequency", vr::FREQUENCY),
        ("phase", vr::PHASE),
        ("ramp_time", vr::RAMP_TIME),
    ] {
        for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (inst, log) = lib.instantiate("src", GUID, false);
            let inst = inst.unwrap();
            assert_eq!(inst.set_real(&[r], &[value]), ERROR);
            assert!(log.lock().unwrap().iter().any(
                |e| e.status == ERROR && e.message.contains(&format!("{name}: must be finite"))
            ));
        }
    }
    // The refused instance reports the error in initialization mode too, before exiting it.
    let (inst, log) = lib.instantiate("src", GUID, false);
    let inst = inst.unwrap();
    inst.set_real(&[vr::FREQUENCY], &[-1.0]);
    inst.enter_init();
    assert_eq!(inst.get_real(&[vr::V_A]), Err(ERROR));
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.message.contains("frequency:")));
}

#[test]
fn a_step_whose_end_overflows_fails_instead_of_returning_nan() {
    let lib = library();
    let (inst, log) = lib.instantiate("src", GUID, false);
    let inst = inst.unwrap();
    inst.initialize();
    let before = inst.get_real(&OUTPUTS).unwrap();
    assert_eq!(inst.do_step(0.0, f64::MAX), ERROR);
    assert!(log
        .lock()
        .unwrap()
        .iter()
        .any(|e| e.status == ERROR && e.message.contains("not finite")));
    assert_eq!(
        inst.get_real(&OUTPUTS).unwrap(),
        before,
        "outputs keep their last values"
    );
}

#[test]
fn fmu_state_round_trip_in_memory_and_serialized() {
    let lib = library();
    let p = [230.0, 50.0, 0.2, 0.05];
    let a = with_parameters(&lib, p, 0.1);
    assert_eq!(a.exit_init(), OK);
    let h = 2.5e-4;
    let mut t = 0.1;
    for _ in 0..100 {
        assert_eq!(a.do_step(t, h), OK);
        t += h;
    }
    let saved_t = t;
    let saved_outputs = a.get_real(&OUTPUTS).unwrap();
    let s = a.get_state().unwrap();
    let bytes = a.serialize(&s).unwrap();

    // continue, then rewind to the state and replay: bit-identical
    let mut first = Vec::new();
    for _ in 0..300 {
        assert_eq!(a.do_step(t, h), OK);
        t += h;
        first.push(a.get_real(&OUTPUTS).unwrap());
    }
    assert_eq!(a.set_state(&s), OK);
    assert_eq!(a.get_real(&OUTPUTS).unwrap(), saved_outputs);
    // the restored instance continues from the saved communication point, not from where it was
    assert_eq!(a.do_step(t, h), ERROR);
    assert_eq!(a.set_state(&s), OK);
    a.free_state(s);
    let mut t = saved_t;
    for (k, expected) in first.iter().enumerate() {
        assert_eq!(a.do_step(t, h), OK);
        t += h;
        let got = a.get_real(&OUTPUTS).unwrap();
        assert!(
            got.iter()
                .zip(expected)
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "step {k}"
        );
    }

    // the serialized state restores parameters, time and outputs into a fresh instance
    let (b, _) = lib.instantiate("other", GUID, false);
    let b = b.unwrap();
    let restored = b.deserialize(&bytes).unwrap();
    assert_eq!(b.set_state(&restored), OK);
    b.free_state(restored);
    assert_eq!(
        b.get_real(&[vr::AMPLITUDE, vr::FREQUENCY, vr::PHASE, vr::RAMP_TIME])
            .unwrap(),
        p
    );
    assert_eq!(b.get_real(&OUTPUTS).unwrap(), saved_outputs);
    let mut t = saved_t;
    for expected in &first {
        assert_eq!(b.do_step(t, h), OK);
        t += h;
        assert_eq!(&b.get_real(&OUTPUTS).unwrap(), expected);
    }
}

/// zero_sequence through the C ABI against the documented v₀, written out here: min–max
/// centres the phases, the third harmonic is −A·cos(3θₐ)/6, DPWM1 puts the largest phase on its
/// rail; the phase-to-phase voltages are the balanced ones.
#[test]
fn zero_sequence_adds_the_documented_v0() {
    let lib = library();
    let (amplitude, frequency, phase, rail) = (350.0, 50.0, 0.3, 320.0);
    for code in 0..4 {
        let inst = with_parameters(&lib, [amplitude, frequency, phase, 0.0], 0.0);
        assert_eq!(inst.set_integer(&[vr::ZERO_SEQUENCE], &[code]), OK);
        assert_eq!(inst.set_real(&[vr::V_FULL_SCALE], &[rail]), OK);
        assert_eq!(inst.exit_init(), OK);
        let h = 7.3e-5;
        for k in 0..300 {
            assert_eq!(inst.do_step(k as f64 * h, h), OK);
            let tau = (k + 1) as f64 * h;
            let v = closed_form(amplitude, frequency, phase, 0.0, tau);
            let p = [v[0], v[1], v[2]];
            let (hi, lo) = (
                p.iter().cloned().fold(f64::MIN, f64::max),
                p.iter().cloned().fold(f64::MAX, f64::min),
            );
            let big = if hi.abs() >= lo.abs() { hi } else { lo };
            let theta = 2.0 * PI * frequency * tau + phase;
            let v0 = match code {
                0 => 0.0,
                1 => -(hi + lo) / 2.0,
                2 => -amplitude * (3.0 * theta).cos() / 6.0,
                _ => rail.copysign(big) - big,
            };
            let expected = [p[0] + v0, p[1] + v0, p[2] + v0, p[0] + v0];
            assert_outputs(
                &inst,
                expected,
                amplitude,
                &format!("zero_sequence {code}, step {k}"),
            );
            if code >= 1 {
                // 350 V is past the rail but within 2/√3 of it: the injected phases are not
                let got = inst.get_real(&[vr::V_A, vr::V_B, vr::V_C]).unwrap();
                assert!(
                    got.iter().all(|x| x.abs() <= rail * (1.0 + 1e-12)),
                    "{code}: {got:?}"
                );
            }
        }
    }
}

#[test]
fn bad_zero_sequence_and_rail_are_refused_naming_them() {
    let lib = library();
    for code in [-1, 4, 99] {
        let (inst, log) = lib.instantiate("src", GUID, false);
        let inst = inst.unwrap();
        let set = inst.set_integer(&[vr::ZERO_SEQUENCE], &[code]);
        let refused = set == ERROR || {
            inst.setup(0.0);
            inst.enter_init();
            inst.exit_init() == ERROR
        };
        assert!(refused, "zero_sequence = {code} accepted");
        let log = log.lock().unwrap();
        assert!(
            log.iter()
                .any(|e| e.status == ERROR && e.message.contains("zero_sequence")),
            "{code}: {log:?}"
        );
    }
    for rail in [0.0, -320.0] {
        let (inst, log) = lib.instantiate("src", GUID, false);
        let inst = inst.unwrap();
        assert_eq!(inst.set_real(&[vr::V_FULL_SCALE], &[rail]), OK);
        assert_eq!((inst.setup(0.0), inst.enter_init()), (OK, OK));
        assert_eq!(inst.exit_init(), ERROR, "v_full_scale = {rail} accepted");
        assert!(log.lock().unwrap().iter().any(
            |e| e.status == ERROR && e.message.contains("v_full_scale: must be finite and > 0")
        ));
    }
}

/// FMI 3.0 block ports: after initialization the blocks hold the first step's samples at
/// t_start + j·sample_period, after each step [t, t + h) the next step's at t + h + j·h/N
/// (element 0 the scalars'), all on the closed form with the zero sequence in force; the
/// first step must be N·sample_period long — wherever t_start lies, within the master's
/// rounding of it — and later steps may be any length. zero_sequence reads back as set.
#[test]
fn block_ports_hold_the_closed_form_at_each_sample_instant() {
    use fmi_import::fmi3::Library as Library3;
    use fmu_source::md::{zerosequence, INSTANTIATION_TOKEN};
    let lib = Library3::load(&fmi_import::release_library("fmu_source")).unwrap();
    let (amplitude, frequency, phase, rail) = (350.0, 50.0, 0.3, 320.0);
    let (n, period, t0) = (4usize, 1e-4, 1000.0);
    for code in [zerosequence::NONE, zerosequence::MIN_MAX] {
        let start = || {
            let (inst, log) = lib.instantiate("src", INSTANTIATION_TOKEN, true);
            let inst = inst.unwrap();
            assert_eq!(inst.enter_configuration_mode(), OK);
            assert_eq!(inst.set_uint64(&[vr::SAMPLES_PER_STEP], &[n as u64]), OK);
            assert_eq!(inst.exit_configuration_mode(), OK);
            assert_eq!(
                inst.set_real(
                    &[
                        vr::AMPLITUDE,
                        vr::FREQUENCY,
                        vr::PHASE,
                        vr::SAMPLE_PERIOD,
                        vr::V_FULL_SCALE
                    ],
                    &[amplitude, frequency, phase, period, rail]
                ),
                OK
            );
            assert_eq!(inst.set_integer(&[vr::ZERO_SEQUENCE], &[code]), OK);
            assert_eq!(inst.setup(t0), OK);
            assert_eq!(inst.enter_init(), OK);
            assert_eq!(inst.exit_init(), OK);
            assert_eq!(inst.get_integer(&[vr::ZERO_SEQUENCE]).unwrap(), [code]);
            (inst, log)
        };
        let expected = |tau: f64| {
            let v = closed_form(amplitude, frequency, phase, 0.0, tau);
            let p = [v[0], v[1], v[2]];
            let hi = p.iter().cloned().fold(f64::MIN, f64::max);
            let lo = p.iter().cloned().fold(f64::MAX, f64::min);
            let v0 = if code == zerosequence::MIN_MAX {
                -(hi + lo) / 2.0
            } else {
                0.0
            };
            [p[0] + v0, p[1] + v0, p[2] + v0]
        };
        let check = |inst: &fmi_import::fmi3::Instance, tau0: f64, dt: f64, what: &str| {
            let blocks = [vr::V_A_BLOCK, vr::V_B_BLOCK, vr::V_C_BLOCK];
            let got: Vec<Vec<f64>> = blocks
                .iter()
                .map(|b| inst.get_float64s(&[*b], n).unwrap())
                .collect();
            let reference = inst.get_float64s(&[vr::V_REF_BLOCK], n).unwrap();
            for j in 0..n {
                let e = expected(tau0 + j as f64 * dt);
                for k in 0..3 {
                    assert!(
                        (got[k][j] - e[k]).abs() <= 1e-9 * amplitude,
                        "{what}, zero_sequence {code}, phase {k}, sample {j}: {} vs {}",
                        got[k][j],
                        e[k]
                    );
                }
                assert_eq!(
                    reference[j].to_bits(),
                    got[0][j].to_bits(),
                    "v_ref_block is v_a's"
                );
            }
        };
        let (inst, _) = start();
        check(&inst, 0.0, period, "after initialization");
        // the master's t_start + rounding: still the first step
        let t = t0 + 1e-7;
        assert_eq!(inst.do_step(t, n as f64 * period), OK);
        // (the voltages follow the master's clock: τ = t + h − t_start)
        check(
            &inst,
            t - t0 + n as f64 * period,
            period,
            "after the first step",
        );
        let h = 8e-4;
        assert_eq!(
            inst.do_step(t + n as f64 * period, h),
            OK,
            "a later step of any length"
        );
        check(
            &inst,
            t - t0 + n as f64 * period + h,
            h / n as f64,
            "after the second step",
        );
        // a first step of another length is refused, naming both — also one off by a
        // millionth (the tolerance is 1e-9 of a sample period); one off by a rounding is not
        for (h, status) in [
            (5e-4, ERROR),
            (n as f64 * period * (1.0 + 1e-6), ERROR),
            (n as f64 * period * (1.0 + 1e-12), OK),
        ] {
            let (inst, log) = start();
            assert_eq!(inst.do_step(t0 + 1e-7, h), status, "first step {h} s");
            assert_eq!(
                log.lock().unwrap().iter().any(|e| e.status == ERROR
                    && e.message
                        .contains("the first step must be samples_per_step * sample_period")),
                status == ERROR
            );
        }
    }
}

/// dv/dt of each phase (v_ref's is v_a's) at the last communication point, from any start
/// time: −A·2πf·sin(2πfτ + φ − k·2π/3) on the plain supply; with the min-max zero sequence
/// the derivative of v + v0, v0 = −(max + min)/2 (the phases at the top and the bottom then).
#[test]
fn output_derivatives_are_the_closed_form_slopes() {
    use fmu_source::md::zerosequence;
    let lib = library();
    let (amplitude, frequency, phase, t0) = (300.0, 50.0, 0.3, 0.25);
    let out = [vr::V_A, vr::V_B, vr::V_C, vr::V_REF];
    for code in [zerosequence::NONE, zerosequence::MIN_MAX] {
        let inst = with_parameters(&lib, [amplitude, frequency, phase, 0.0], t0);
        assert_eq!(inst.set_integer(&[vr::ZERO_SEQUENCE], &[code]), OK);
        assert_eq!(inst.exit_init(), OK);
        let h = 1.37e-3;
        for k in 0..10 {
            assert_eq!(inst.do_step(t0 + k as f64 * h, h), OK);
            let tau = (k + 1) as f64 * h;
            let w = 2.0 * PI * frequency;
            let angle = |p: f64| w * tau + phase - p * 2.0 * PI / 3.0;
            let v: Vec<f64> = (0..3).map(|p| amplitude * angle(p as f64).cos()).collect();
            let mut d: Vec<f64> = (0..3)
                .map(|p| -amplitude * w * angle(p as f64).sin())
                .collect();
            if code == zerosequence::MIN_MAX {
                let top = (0..3).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
                let bottom = (0..3).min_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
                let d0 = -(d[top] + d[bottom]) / 2.0;
                d.iter_mut().for_each(|x| *x += d0);
            }
            let mut got = [0.0; 4];
            let f = inst.f();
            // SAFETY: four value references, orders and results.
            let status = unsafe {
                (f.get_real_output_derivatives)(
                    inst.c,
                    out.as_ptr(),
                    4,
                    [1; 4].as_ptr(),
                    got.as_mut_ptr(),
                )
            };
            assert_eq!(status, OK);
            for p in 0..4 {
                let e = d[p % 3];
                assert!(
                    (got[p] - e).abs() <= 1e-9 * amplitude * w,
                    "zero_sequence {code}, step {k}, output {p}: {} vs {e}",
                    got[p]
                );
            }
        }
    }
}

/// With block ports of N > 1 samples the first step's samples need sample_period > 0; with
/// N = 1 it is unused and any value (0 too) is accepted.
#[test]
fn sample_period_must_be_positive_only_with_blocks() {
    use fmi_import::fmi3::Library as Library3;
    use fmu_source::md::INSTANTIATION_TOKEN;
    let lib = Library3::load(&fmi_import::release_library("fmu_source")).unwrap();
    for (n, period, status) in [(4u64, 0.0, ERROR), (4, 1e-4, OK), (1, 0.0, OK)] {
        let (inst, log) = lib.instantiate("src", INSTANTIATION_TOKEN, true);
        let inst = inst.unwrap();
        assert_eq!(inst.enter_configuration_mode(), OK);
        assert_eq!(inst.set_uint64(&[vr::SAMPLES_PER_STEP], &[n]), OK);
        assert_eq!(inst.exit_configuration_mode(), OK);
        assert_eq!(inst.set_real(&[vr::SAMPLE_PERIOD], &[period]), OK);
        assert_eq!(inst.setup(0.0), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), status, "N {n}, sample_period {period}");
        assert_eq!(
            log.lock().unwrap().iter().any(|e| e.status == ERROR
                && e.message.contains(
                    "sample_period: must be finite and > 0 with samples_per_step = 4 > 1"
                )),
            status == ERROR
        );
    }
}

/// Model Exchange: the voltages follow the time the importer's solver sets (τ = t − t_start),
/// without a soft start also before t_start (a solver may look there): the plain sinusoid.
#[test]
fn model_exchange_voltages_follow_the_time_set() {
    use fmi_import::fmi3::Library as Library3;
    use fmu_source::md::INSTANTIATION_TOKEN;
    let lib = Library3::load(&fmi_import::release_library("fmu_source")).unwrap();
    // (t_start not a multiple of half a period: τ must not come out a whole period off)
    let (amplitude, frequency, phase, t0) = (300.0, 50.0, 0.3, 0.2537);
    let (inst, _) = lib.instantiate_model_exchange("src", INSTANTIATION_TOKEN, false);
    let inst = inst.unwrap();
    assert_eq!(
        inst.set_real(
            &[vr::AMPLITUDE, vr::FREQUENCY, vr::PHASE, vr::RAMP_TIME],
            &[amplitude, frequency, phase, 0.0]
        ),
        OK
    );
    assert_eq!(inst.setup(t0), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK);
    let f = inst.f();
    // SAFETY: a live instance in event mode.
    assert_eq!(unsafe { (f.enter_continuous_time_mode)(inst.c) }, OK);
    for tau in [1e-4, 3.3e-3, 0.0123, -2e-3] {
        // SAFETY: a live instance in continuous-time mode.
        assert_eq!(unsafe { (f.set_time)(inst.c, t0 + tau) }, OK);
        let e = closed_form(amplitude, frequency, phase, 0.0, tau);
        let got = inst.get_real(&OUTPUTS).unwrap();
        for k in 0..4 {
            assert!(
                (got[k] - e[k]).abs() <= 1e-9 * amplitude,
                "τ {tau}, output {k}: {} vs {}",
                got[k],
                e[k]
            );
        }
    }
}
