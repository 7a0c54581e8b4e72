//! The PwmModulator through its C ABI, loaded from the release `.so` with dlopen, against the
//! closed forms of its documentation, written out here independently of `pwm`: the carrier
//! in seconds (a peak at t_start + φ/(2π·f_c) + m/f_c), the leg high from the peak plus
//! (1 − u)/(4·f_c) to the next valley plus (1 + u)/(4·f_c), integrated interval by interval.

use fmi_import::{Instance, Library, ERROR, OK, WARNING};
use fmu_pwm::md::{sampling, vr, GUID, INSTANTIATION_TOKEN};
use std::f64::consts::PI;

const V: f64 = 320.0;
const FC: f64 = 5000.0;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_pwm")).unwrap()
}

/// An initialized instance: `sampling`, `phase`, start time.
fn pwm<'a>(lib: &'a Library, mode: i32, phase: f64, t_start: f64, v_ref: f64) -> Instance<'a> {
    let (inst, _) = lib.instantiate("pwm", GUID, false);
    let inst = inst.unwrap();
    assert_eq!(inst.set_integer(&[vr::SAMPLING], &[mode]), OK);
    assert_eq!(
        inst.set_real(&[vr::CARRIER_PHASE, vr::V_REF], &[phase, v_ref]),
        OK
    );
    assert_eq!(inst.setup(t_start), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK);
    inst
}

/// The independent reference: for each half-period the normalized reference in force
/// (`u_of(m, rising)`, m the carrier period counted from the first peak at or after
/// t_start − 1/f_c), the volt-second average of the comparator over [a, b).
fn reference_average(
    a: f64,
    b: f64,
    t_start: f64,
    phase: f64,
    u_of: &dyn Fn(i64, bool) -> f64,
) -> f64 {
    let t_peak0 = t_start + phase / (2.0 * PI * FC);
    let period = 1.0 / FC;
    let m0 = ((a - t_peak0) / period).floor() as i64 - 1;
    let m1 = ((b - t_peak0) / period).ceil() as i64 + 1;
    let mut high = 0.0;
    for m in m0..=m1 {
        let peak = t_peak0 + m as f64 * period;
        let valley = peak + period / 2.0;
        // falling half: high from the crossing to the valley; rising: from the valley on
        let rise = peak + (1.0 - u_of(m, false)) * period / 4.0;
        let fall = valley + (1.0 + u_of(m, true)) * period / 4.0;
        high += (valley.min(b) - rise.max(a)).max(0.0);
        high += (fall.min(b) - valley.max(a)).max(0.0);
    }
    (2.0 * high / (b - a) - 1.0) * V
}

#[test]
fn dc_input_gives_duty_one_plus_u_over_two() {
    let lib = library();
    let mut worst: f64 = 0.0;
    for mode in [
        sampling::NATURAL,
        sampling::REGULAR_SYMMETRIC,
        sampling::REGULAR_ASYMMETRIC,
    ] {
        for u in [-0.97, -0.5, 0.0, 0.123, 0.6, 0.999] {
            // one step per carrier period
            let inst = pwm(&lib, mode, 0.0, 0.0, u * V);
            for k in 0..200 {
                assert_eq!(inst.do_step(k as f64 / FC, 1.0 / FC), OK);
                let e = (inst.real(vr::V_OUT_AVG) - u * V).abs();
                worst = worst.max(e / V);
                assert!(e <= 1e-12 * V, "mode {mode}, u {u}, period {k}: {e}");
            }
            assert_eq!(inst.get_integer(&[vr::SWITCH_COUNT]).unwrap(), [400]);
            assert!((inst.real(vr::SWITCHING_RATE) - 2.0 * FC).abs() <= 1e-9 * FC);
            // 100 steps per carrier period, averaged over whole periods
            let inst = pwm(&lib, mode, 0.0, 0.0, u * V);
            let h = 1.0 / (100.0 * FC);
            let mut sum = 0.0;
            for k in 0..10_000 {
                assert_eq!(inst.do_step(k as f64 * h, h), OK);
                sum += inst.real(vr::V_OUT_AVG);
            }
            let e = (sum / 10_000.0 - u * V).abs();
            worst = worst.max(e / V);
            assert!(e <= 1e-12 * V, "mode {mode}, u {u}: {e}");
        }
    }
    eprintln!("DC duty: worst |v_out_avg - u V| / V = {worst:.2e}");
}

#[test]
fn a_natural_sine_has_the_commanded_fundamental_and_no_baseband_harmonics() {
    let lib = library();
    let (a, f0) = (190.0, 50.0);
    let h = 1.0 / (100.0 * FC);
    let n = 20_000; // two periods of 50 Hz, 200 carrier periods
    let inst = pwm(&lib, sampling::NATURAL, 0.0, 0.0, 0.0);
    let mut x = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * h;
        // the reference at the middle of the step, held over it
        let v = a * (2.0 * PI * f0 * (t + h / 2.0)).sin();
        assert_eq!(inst.set_real(&[vr::V_REF], &[v]), OK);
        assert_eq!(inst.do_step(t, h), OK);
        x.push(inst.real(vr::V_OUT_AVG));
    }
    // Fourier coefficients of the averages over the two whole periods (the average of a
    // step is the sample of the PWM filtered by the step, which at 50 Hz n is 1 − O(1e-9))
    let coefficient = |harmonic: usize| {
        let (mut re, mut im) = (0.0, 0.0);
        for (k, xk) in x.iter().enumerate() {
            let w = 2.0 * PI * (harmonic * 2) as f64 * (k as f64 + 0.5) / n as f64;
            re += xk * w.cos();
            im += xk * w.sin();
        }
        (2.0 * re / n as f64, 2.0 * im / n as f64)
    };
    let (c, s) = coefficient(1);
    let e1 = ((s - a).powi(2) + c.powi(2)).sqrt() / a;
    let mut worst: f64 = 0.0;
    for harmonic in 2..=20 {
        let (c, s) = coefficient(harmonic);
        worst = worst.max((c * c + s * s).sqrt() / a);
    }
    eprintln!("sine, natural: fundamental error {e1:.2e} relative, largest harmonic 2..20 {worst:.2e} of the fundamental");
    assert!(e1 < 1e-3, "{e1}");
    assert!(worst < 1e-3, "{worst}");
    assert_eq!(inst.get_integer(&[vr::SWITCH_COUNT]).unwrap(), [400]);
    assert!((inst.real(vr::SWITCHING_RATE) - 2.0 * FC).abs() <= 1e-6);
}

/// Steps of 0.37, 1.3 and 7.9 carrier periods and a variable cycle, from a start time and a
/// carrier phase that put no edge or sampling instant on a step boundary.
const STEP_PATTERNS: [&[f64]; 4] = [
    &[0.37],
    &[1.3],
    &[7.9],
    &[0.37, 1.3, 0.01, 7.9, 2.0, 0.5, 0.013, 1.0],
];

#[test]
fn v_out_avg_is_exact_at_fractional_variable_and_long_steps() {
    let lib = library();
    let (t_start, phase) = (0.25, 0.9);
    let mut worst: f64 = 0.0;
    for pattern in STEP_PATTERNS {
        // DC reference, every sampling: the comparator's average
        for mode in [
            sampling::NATURAL,
            sampling::REGULAR_SYMMETRIC,
            sampling::REGULAR_ASYMMETRIC,
        ] {
            for u in [-0.4, 0.05, 0.77] {
                let inst = pwm(&lib, mode, phase, t_start, u * V);
                let mut t = t_start;
                for i in 0..120 {
                    let h = pattern[i % pattern.len()] / FC;
                    assert_eq!(inst.do_step(t, h), OK);
                    let want = reference_average(t, t + h, t_start, phase, &|_, _| u);
                    let e = (inst.real(vr::V_OUT_AVG) - want).abs();
                    worst = worst.max(e / V);
                    assert!(
                        e <= 1e-10 * V,
                        "{pattern:?} mode {mode} u {u} step {i}: {e}"
                    );
                    t += h;
                }
            }
        }
    }
    eprintln!("fractional/variable/long steps, DC: worst error {worst:.2e} of v_full_scale");
}

#[test]
fn regular_sampling_takes_the_reference_of_the_step_holding_each_peak_or_valley() {
    let lib = library();
    let (t_start, phase) = (0.0, 0.9);
    let t_peak0 = t_start + phase / (2.0 * PI * FC);
    let v_of_step = |i: usize| 250.0 * (0.37 * i as f64).sin();
    let mut worst: f64 = 0.0;
    for pattern in STEP_PATTERNS {
        // the steps, as the master will take them
        let mut times = vec![t_start];
        for i in 0..150 {
            let t = *times.last().unwrap();
            times.push(t + pattern[i % pattern.len()] / FC);
        }
        // the step holding time s (the reference before the first step: that of step 0)
        let step_at = |s: f64| times.partition_point(|t| *t <= s).saturating_sub(1);
        for mode in [sampling::REGULAR_SYMMETRIC, sampling::REGULAR_ASYMMETRIC] {
            let u_of = |m: i64, rising: bool| {
                let peak = t_peak0 + m as f64 / FC;
                let instant = if rising && mode == sampling::REGULAR_ASYMMETRIC {
                    peak + 0.5 / FC
                } else {
                    peak
                };
                v_of_step(step_at(instant).min(149)) / V
            };
            let inst = pwm(&lib, mode, phase, t_start, v_of_step(0));
            for i in 0..150 {
                let (t, h) = (times[i], times[i + 1] - times[i]);
                assert_eq!(inst.set_real(&[vr::V_REF], &[v_of_step(i)]), OK);
                assert_eq!(inst.do_step(t, h), OK);
                let want = reference_average(t, t + h, t_start, phase, &u_of);
                let e = (inst.real(vr::V_OUT_AVG) - want).abs();
                worst = worst.max(e / V);
                assert!(e <= 1e-10 * V, "{pattern:?} mode {mode} step {i}: {e}");
            }
        }
    }
    eprintln!(
        "regular sampling instants, varying reference: worst error {worst:.2e} of v_full_scale"
    );
}

#[test]
fn overmodulation_saturates_and_warns_once() {
    let lib = library();
    let (inst, log) = lib.instantiate("pwm", GUID, true);
    let inst = inst.unwrap();
    inst.initialize();
    let h = 1.0 / (20.0 * FC);
    let warnings = || {
        log.lock()
            .unwrap()
            .iter()
            .filter(|e| e.status == WARNING)
            .count()
    };
    for k in 0..100 {
        assert_eq!(inst.set_real(&[vr::V_REF], &[100.0]), OK);
        assert_eq!(inst.do_step(k as f64 * h, h), OK);
    }
    assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [false]);
    let mut k = 100;
    for (v, level) in [(400.0, V), (-1e4, -V), (321.0, V)] {
        assert_eq!(inst.set_real(&[vr::V_REF], &[v]), OK);
        let status = inst.do_step(k as f64 * h, h);
        assert_eq!(status, if v == 400.0 { WARNING } else { OK });
        k += 1;
        // within a carrier period the leg reaches the clamped level (the next peak or
        // valley at the latest), then stays there without switching
        for _ in 0..20 {
            assert_eq!(inst.do_step(k as f64 * h, h), OK);
            k += 1;
        }
        let switches = inst.get_integer(&[vr::SWITCH_COUNT]).unwrap();
        for _ in 0..100 {
            assert_eq!(inst.do_step(k as f64 * h, h), OK);
            assert_eq!(inst.real(vr::V_OUT_AVG), level, "saturated at {level}");
            assert_eq!(inst.real(vr::V_OUT), level);
            k += 1;
        }
        assert_eq!(inst.get_integer(&[vr::SWITCH_COUNT]).unwrap(), switches);
    }
    assert_eq!(warnings(), 1);
    assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [true]);
    let message = log
        .lock()
        .unwrap()
        .iter()
        .find(|e| e.status == WARNING)
        .map(|e| e.message.clone())
        .unwrap();
    assert!(
        message.contains("overmodulation") && message.contains("v_full_scale"),
        "{message}"
    );
}

/// A step that spans more than 1e6 carrier half-periods (1e9 Hz at h = 1 ms: 2e6) still
/// runs, with one warning saying why it is slow; the next such step is not warned about again.
#[test]
fn a_step_spanning_a_million_half_periods_is_warned_about_once() {
    let lib = library();
    let (inst, log) = lib.instantiate("pwm", GUID, true);
    let inst = inst.unwrap();
    assert_eq!(inst.set_real(&[vr::CARRIER_FREQUENCY], &[1e9]), OK);
    inst.initialize();
    assert_eq!(inst.do_step(0.0, 1e-5), OK, "2e4 half-periods: no warning");
    assert_eq!(inst.do_step(1e-5, 1e-3), WARNING);
    assert_eq!(inst.do_step(1e-5 + 1e-3, 1e-3), OK);
    let warnings: Vec<String> = log
        .lock()
        .unwrap()
        .iter()
        .filter(|e| e.status == WARNING)
        .map(|e| e.message.clone())
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0]
            .contains("spans 2000000 carrier half-periods at carrier_frequency = 1000000000 Hz"),
        "{warnings:?}"
    );
}

#[test]
fn bad_parameters_are_errors_naming_them() {
    let lib = library();
    let cases: [(&str, u32, f64); 6] = [
        ("carrier_frequency", vr::CARRIER_FREQUENCY, 0.0),
        ("carrier_frequency", vr::CARRIER_FREQUENCY, 1e12),
        ("carrier_frequency", vr::CARRIER_FREQUENCY, -5000.0),
        ("carrier_frequency", vr::CARRIER_FREQUENCY, -1e-300),
        ("v_full_scale", vr::V_FULL_SCALE, 0.0),
        ("v_full_scale", vr::V_FULL_SCALE, -320.0),
    ];
    for (name, r, x) in cases {
        let (inst, log) = lib.instantiate("pwm", GUID, true);
        let inst = inst.unwrap();
        assert_eq!(inst.set_real(&[r], &[x]), OK);
        assert_eq!(inst.setup(0.0), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), ERROR, "{name} = {x}");
        assert!(
            log.lock()
                .unwrap()
                .iter()
                .any(|e| e.status == ERROR && e.message.contains(&format!("{name}: "))),
            "{name} = {x}"
        );
    }
    // non-finite values are refused when set
    for (name, r) in [
        ("carrier_frequency", vr::CARRIER_FREQUENCY),
        ("carrier_phase", vr::CARRIER_PHASE),
        ("v_full_scale", vr::V_FULL_SCALE),
        ("v_ref", vr::V_REF),
    ] {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (inst, log) = lib.instantiate("pwm", GUID, true);
            let inst = inst.unwrap();
            assert_eq!(inst.set_real(&[r], &[x]), ERROR, "{name} = {x}");
            assert!(
                log.lock()
                    .unwrap()
                    .iter()
                    .any(|e| e.status == ERROR && e.message.contains(name)),
                "{name} = {x}"
            );
        }
    }
    for s in [0, 4, -1, i32::MAX] {
        let (inst, log) = lib.instantiate("pwm", GUID, true);
        let inst = inst.unwrap();
        assert_eq!(inst.set_integer(&[vr::SAMPLING], &[s]), OK);
        assert_eq!(inst.setup(0.0), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), ERROR, "sampling = {s}");
        assert!(log
            .lock()
            .unwrap()
            .iter()
            .any(|e| e.status == ERROR && e.message.contains("sampling: ")));
    }
}

#[test]
fn fmu_state_restores_the_leg_exactly() {
    let lib = library();
    for mode in [sampling::NATURAL, sampling::REGULAR_SYMMETRIC] {
        let inst = pwm(&lib, mode, 0.3, 0.0, 0.0);
        let h = 0.37 / FC;
        let v = |k: usize| 300.0 * (0.05 * k as f64).sin();
        let run = |k0: usize| -> Vec<u64> {
            (k0..k0 + 50)
                .flat_map(|k| {
                    inst.set_real(&[vr::V_REF], &[v(k)]);
                    assert_eq!(inst.do_step(k as f64 * h, h), OK);
                    let mut o = inst
                        .get_real(&[vr::V_OUT, vr::V_OUT_AVG, vr::SWITCHING_RATE])
                        .unwrap()
                        .iter()
                        .map(|x| x.to_bits())
                        .collect::<Vec<_>>();
                    o.push(inst.get_integer(&[vr::SWITCH_COUNT]).unwrap()[0] as u64);
                    o
                })
                .collect()
        };
        run(0);
        let s = inst.get_state().unwrap();
        let bytes = inst.serialize(&s).unwrap();
        let first = run(50);
        assert_eq!(inst.set_state(&s), OK);
        assert_eq!(run(50), first);
        let d = inst.deserialize(&bytes).unwrap();
        assert_eq!(inst.set_state(&d), OK);
        assert_eq!(run(50), first);
        inst.free_state(s);
        inst.free_state(d);
    }
}

/// FMI 3.0 block steps of N sub-intervals against steps of h/N taken by a master at
/// t + j·(h/N): the same per-sub-interval averages, bit for bit.
#[test]
fn block_steps_equal_steps_of_h_over_n_bit_for_bit() {
    use fmi_import::fmi3::Library as Library3;
    let lib = Library3::load(&fmi_import::release_library("fmu_pwm")).unwrap();
    let v = |t: f64| 300.0 * (2.0 * PI * 50.0 * t).sin() + 15.0 * (2.0 * PI * 1234.5 * t).cos();
    for mode in [
        sampling::NATURAL,
        sampling::REGULAR_SYMMETRIC,
        sampling::REGULAR_ASYMMETRIC,
    ] {
        for (n, h) in [(1usize, 3.3e-5), (10, 2.9e-5), (1000, 1.234e-3)] {
            let start = |blocks: Option<u64>| {
                let (inst, _) = lib.instantiate("pwm", INSTANTIATION_TOKEN, false);
                let inst = inst.unwrap();
                if let Some(n) = blocks {
                    assert_eq!(inst.enter_configuration_mode(), OK);
                    assert_eq!(inst.set_uint64(&[vr::SAMPLES_PER_STEP], &[n]), OK);
                    assert_eq!(inst.exit_configuration_mode(), OK);
                }
                assert_eq!(inst.set_integer(&[vr::SAMPLING], &[mode]), OK);
                assert_eq!(inst.set_real(&[vr::CARRIER_PHASE], &[0.4]), OK);
                assert_eq!(inst.setup(0.0), OK);
                assert_eq!(inst.enter_init(), OK);
                assert_eq!(inst.exit_init(), OK);
                inst
            };
            let block = start(Some(n as u64));
            let fine = start(None);
            let dt = h / n as f64;
            let steps = (40_000 / n).max(20);
            for i in 0..steps {
                let t = i as f64 * h;
                let refs: Vec<f64> = (0..n).map(|j| v(t + j as f64 * dt)).collect();
                assert_eq!(block.set_float64s(&[vr::V_REF_BLOCK], &refs), OK);
                assert_eq!(block.do_step(t, h), OK);
                let got = block.get_float64s(&[vr::V_OUT_BLOCK], n).unwrap();
                let avg = block.get_real(&[vr::V_OUT_AVG]).unwrap()[0];
                let mut want = Vec::with_capacity(n);
                for (j, r) in refs.iter().enumerate() {
                    assert_eq!(fine.set_real(&[vr::V_REF], &[*r]), OK);
                    assert_eq!(fine.do_step(t + j as f64 * dt, dt), OK);
                    want.push(fine.get_real(&[vr::V_OUT_AVG]).unwrap()[0]);
                }
                for j in 0..n {
                    assert_eq!(
                        got[j].to_bits(),
                        want[j].to_bits(),
                        "mode {mode}, N {n}, step {i}, sub-interval {j}: {} vs {}",
                        got[j],
                        want[j]
                    );
                }
                let mean = want.iter().sum::<f64>() / n as f64;
                assert!((avg - mean).abs() <= 1e-12 * V, "N {n}: {avg} vs {mean}");
                assert_eq!(
                    block.get_integer(&[vr::SWITCH_COUNT]).unwrap(),
                    fine.get_integer(&[vr::SWITCH_COUNT]).unwrap()
                );
            }
        }
    }
}

/// No time has passed before the first step: switching_rate is 0 there, not 0/0.
#[test]
fn switching_rate_is_zero_before_the_first_step() {
    let lib = library();
    let inst = pwm(&lib, sampling::NATURAL, 0.0, 0.0, 100.0);
    assert_eq!(inst.real(vr::SWITCHING_RATE), 0.0);
    assert_eq!(inst.get_integer(&[vr::SWITCH_COUNT]).unwrap(), [0]);
}

/// With a start time of 1 s, the rate is the switch count over the time since the start
/// (N·h), not over the master's clock.
#[test]
fn switching_rate_counts_time_from_the_start_time() {
    let lib = library();
    let t0 = 1.0;
    let inst = pwm(&lib, sampling::NATURAL, 0.0, t0, 100.0);
    let h = 0.37 / FC;
    for k in 0..100 {
        assert_eq!(inst.do_step(t0 + k as f64 * h, h), OK);
    }
    let switches = inst.get_integer(&[vr::SWITCH_COUNT]).unwrap()[0] as f64;
    // 37 carrier periods, two switches each (within one of the count)
    assert!((switches - 74.0).abs() <= 1.0, "{switches}");
    let rate = inst.real(vr::SWITCHING_RATE);
    assert!(
        (rate - switches / (100.0 * h)).abs() <= 1e-9 * rate,
        "{rate} vs {}",
        switches / (100.0 * h)
    );
}

/// The carrier's position y = 2·f_c·τ − φ/π (half-periods since its first peak) is resolved
/// up to 2^50: a step that starts or ends at |y| ≥ 2^50 is refused, naming t − t_start; one
/// that stays below runs, wherever the start time lies (φ = −π·y₀ puts the carrier at y₀ at
/// t_start; a step of 1 ms spans 10 half-periods at 5 kHz).
#[test]
fn positions_from_two_to_the_fifty_half_periods_on_are_refused() {
    let lib = library();
    let max = (1u64 << 50) as f64;
    let h = 1e-3;
    let cases = [
        (0.0, max - 10.0, ERROR, "ends at 2^50"),
        (0.0, -max, ERROR, "starts at -2^50"),
        (0.0, max - 11.0, OK, "ends at 2^50 - 1"),
        (0.0, max - 1e7, OK, "2^50 - 1e7"),
        (1000.0, max - 1e7, OK, "2^50 - 1e7, 1000 s after t = 0"),
        (
            0.0,
            2.0f64.powi(29),
            OK,
            "2^29 half-periods from the first peak",
        ),
    ];
    for (t_start, y0, status, what) in cases {
        let (inst, log) = lib.instantiate("pwm", GUID, true);
        let inst = inst.unwrap();
        assert_eq!(inst.set_real(&[vr::CARRIER_PHASE], &[-PI * y0]), OK);
        assert_eq!(inst.setup(t_start), OK);
        assert_eq!(inst.enter_init(), OK);
        assert_eq!(inst.exit_init(), OK);
        assert_eq!(inst.do_step(t_start, h), status, "{what}");
        if status == ERROR {
            assert!(
                log.lock().unwrap().iter().any(|e| e.status == ERROR
                    && e.message.contains("t - t_start = 0.001 s is beyond the")),
                "{what}"
            );
        }
    }
}

/// A step may run at most 2^28 carrier half-periods (about a second of work): one of 2^28 + 2
/// half-periods (f_c = 1e10 Hz) is refused before any work, naming communicationStepSize.
#[test]
fn a_step_of_more_than_two_to_the_twenty_eight_half_periods_is_refused() {
    let lib = library();
    let (inst, log) = lib.instantiate("pwm", GUID, true);
    let inst = inst.unwrap();
    let f = 1e10;
    assert_eq!(inst.set_real(&[vr::CARRIER_FREQUENCY], &[f]), OK);
    assert_eq!(inst.setup(0.25), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK);
    let h = (2.0f64.powi(28) + 2.0) / (2.0 * f);
    assert_eq!(inst.do_step(0.25, h), ERROR);
    assert!(log.lock().unwrap().iter().any(|e| e.status == ERROR
        && e.message.contains("spans 268435458 carrier half-periods")
        && e.message.contains("communicationStepSize")));
}

/// The slow-step warning counts the half-periods of the step itself, from any start time:
/// exactly 1e6 (f_c = 1e9 Hz, h = 0.5 ms) is not warned about, 1e6 + 2 is.
#[test]
fn the_slow_step_warning_starts_above_a_million_half_periods_of_the_step() {
    let lib = library();
    let (inst, log) = lib.instantiate("pwm", GUID, true);
    let inst = inst.unwrap();
    let (f, t0) = (1e9, 0.5);
    assert_eq!(inst.set_real(&[vr::CARRIER_FREQUENCY], &[f]), OK);
    assert_eq!(inst.setup(t0), OK);
    assert_eq!(inst.enter_init(), OK);
    assert_eq!(inst.exit_init(), OK);
    assert_eq!(inst.do_step(t0, 1e-6), OK, "2000 half-periods");
    assert_eq!(
        inst.do_step(t0 + 1e-6, 5e-4),
        OK,
        "exactly 1e6 half-periods"
    );
    let t = t0 + 1e-6 + 5e-4;
    assert_eq!(
        inst.do_step(t, 5e-4 + 1e-9),
        WARNING,
        "1e6 + 2 half-periods"
    );
    assert_eq!(
        log.lock()
            .unwrap()
            .iter()
            .filter(|e| e.status == WARNING)
            .count(),
        1
    );
}

/// |v_ref| = v_full_scale is the full-scale reference (duty 1 or 0), not overmodulation.
#[test]
fn a_reference_at_full_scale_is_not_overmodulation() {
    let lib = library();
    let h = 0.37 / FC;
    for v in [V, -V] {
        let (inst, log) = lib.instantiate("pwm", GUID, true);
        let inst = inst.unwrap();
        assert_eq!(inst.set_real(&[vr::V_REF], &[v]), OK);
        inst.initialize();
        for k in 0..20 {
            assert_eq!(inst.do_step(k as f64 * h, h), OK, "v_ref = {v}");
        }
        assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [false]);
        assert!(log.lock().unwrap().iter().all(|e| e.status != WARNING));
        // past the first carrier period the leg sits at the rail
        assert_eq!(inst.real(vr::V_OUT_AVG), v);
    }
}

/// An FMU state brings back the outputs of its moment before any step: v_out_avg and the
/// sticky overmodulation flag as saved (set and clear), not those of the steps taken since.
#[test]
fn fmu_state_restores_the_outputs_of_its_moment() {
    let lib = library();
    let inst = pwm(&lib, sampling::NATURAL, 0.0, 0.0, 100.0);
    let h = 0.37 / FC;
    assert_eq!(inst.do_step(0.0, h), OK);
    let before = inst.real(vr::V_OUT_AVG);
    let s_before = inst.get_state().unwrap();
    assert_eq!(inst.set_real(&[vr::V_REF], &[400.0]), OK);
    assert_eq!(inst.do_step(h, h), WARNING);
    assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [true]);
    let after = inst.real(vr::V_OUT_AVG);
    assert_ne!(after, before);
    let s_after = inst.get_state().unwrap();
    assert_eq!(inst.set_state(&s_before), OK);
    assert_eq!(inst.real(vr::V_OUT_AVG).to_bits(), before.to_bits());
    assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [false]);
    assert_eq!(inst.set_state(&s_after), OK);
    assert_eq!(inst.real(vr::V_OUT_AVG).to_bits(), after.to_bits());
    assert_eq!(inst.get_boolean(&[vr::OVERMODULATION]).unwrap(), [true]);
    inst.free_state(s_before);
    inst.free_state(s_after);
}
