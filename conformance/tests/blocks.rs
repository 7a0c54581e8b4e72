//! FMI 3.0 block ports at the C ABI (the release libraries through fmi-import): fed the same
//! per-tick inputs, a Gauss-Seidel run modulator(s) → motor with blocks of N ticks gives the
//! one-tick run's per-tick levels and currents bit for bit; FMU state across block steps is
//! exact; misuse (a step that is not N ticks, N = 0, a scalar input with N > 1, an array of
//! the wrong length) is fmi3Error naming the variable.

use fmi_import::fmi3::{Instance, Library};
use fmi_import::{ERROR, OK};
use fmu_modulator::md::vr as dvr;
use fmu_motor::md::vr as mvr;

const DT: f64 = 1e-5;

/// The run's length in ticks: a multiple of every N tested (84,000). Under valgrind
/// (scripts/valgrind sets CONFORMANCE_VALGRIND; ~50x slower) 12,000, which the N that do not
/// divide it (7) skip: memcheck looks at the C ABI's memory, the same for every N.
fn ticks() -> usize {
    if std::env::var_os("CONFORMANCE_VALGRIND").is_some() {
        12_000
    } else {
        84_000
    }
}

fn libs() -> (Library, Library) {
    let l = |c: &str| Library::load(&fmi_import::release_library(c)).unwrap();
    (l("fmu_modulator"), l("fmu_motor"))
}

fn reference(k: usize, phase: usize) -> f64 {
    let t = k as f64 * DT;
    150.0
        * (2.0 * std::f64::consts::PI * 50.0 * t - phase as f64 * 2.0 * std::f64::consts::PI / 3.0)
            .sin()
}

fn start<'a>(i: &Instance<'a>, n: u64, sps: u32) {
    assert_eq!(i.enter_configuration_mode(), OK);
    assert_eq!(i.set_uint64(&[sps], &[n]), OK);
    assert_eq!(i.exit_configuration_mode(), OK);
}

/// Per-tick levels of each phase and currents of phase a..c, stepping N ticks at a time.
/// Initialized modulators (one per phase) and motor; `n`: samples_per_step, set in
/// Configuration Mode (None: never set, the one-tick run).
fn instances<'a>(
    (ml, mol): &'a (Library, Library),
    n: Option<u64>,
    design: i32,
    model: i32,
    phases: usize,
) -> (Vec<Instance<'a>>, Instance<'a>) {
    let init = |i: &Instance, sps: u32, vr: u32, x: i32| {
        if let Some(n) = n {
            start(i, n, sps);
        }
        assert_eq!(i.set_integer(&[vr], &[x]), OK);
        i.setup(0.0);
        assert_eq!(i.enter_init(), OK);
        assert_eq!(i.exit_init(), OK);
    };
    let mods = (0..phases)
        .map(|p| {
            let name = format!("m{p}");
            let m = ml.instantiate(&name, fmu_modulator::md::INSTANTIATION_TOKEN, false);
            let m = m.0.unwrap();
            init(&m, dvr::SAMPLES_PER_STEP, dvr::NTF_DESIGN, design);
            m
        })
        .collect();
    let motor = mol.instantiate("motor", fmu_motor::md::INSTANTIATION_TOKEN, false);
    let motor = motor.0.unwrap();
    init(&motor, mvr::SAMPLES_PER_STEP, mvr::MODEL, model);
    (mods, motor)
}

/// Per-tick levels of each phase and currents of phase a..c, stepping N ticks at a time.
fn run(n: usize, design: i32, model: i32, phases: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let libs = libs();
    let (mods, motor) = instances(&libs, Some(n as u64), design, model, phases);
    let vin = [mvr::V_A_BLOCK, mvr::V_B_BLOCK, mvr::V_C_BLOCK];
    let iout = [mvr::I_A_BLOCK, mvr::I_B_BLOCK, mvr::I_C_BLOCK];
    let (mut levels, mut currents) = (vec![Vec::new(); phases], vec![Vec::new(); 3]);
    let h = n as f64 * DT;
    let mut v = vec![0.0; 3 * n];
    for s in 0..ticks() / n {
        let t = s as f64 * h;
        for (p, m) in mods.iter().enumerate() {
            let r: Vec<f64> = (0..n).map(|j| reference(s * n + j, p)).collect();
            assert_eq!(m.set_float64s(&[dvr::V_REF_BLOCK], &r), OK);
            assert_eq!(m.do_step(t, h), OK);
            let q = m.get_float64s(&[dvr::V_OUT_BLOCK], n).unwrap();
            v[p * n..(p + 1) * n].copy_from_slice(&q);
            levels[p].extend_from_slice(&q);
        }
        assert_eq!(motor.set_float64s(&vin, &v), OK);
        assert_eq!(motor.do_step(t, h), OK);
        let i = motor.get_float64s(&iout, 3 * n).unwrap();
        for k in 0..3 {
            currents[k].extend_from_slice(&i[k * n..(k + 1) * n]);
        }
    }
    (levels, currents)
}

/// The one-tick run through the scalars (FMI 3.0, samples_per_step = 1).
fn one_tick(design: i32, model: i32, phases: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let libs = libs();
    let (mods, motor) = instances(&libs, None, design, model, phases);
    let (mut levels, mut currents) = (vec![Vec::new(); phases], vec![Vec::new(); 3]);
    let vin = [mvr::V_A, mvr::V_B, mvr::V_C];
    for k in 0..ticks() {
        let t = k as f64 * DT;
        let mut v = [0.0; 3];
        for (p, m) in mods.iter().enumerate() {
            assert_eq!(m.set_real(&[dvr::V_REF], &[reference(k, p)]), OK);
            assert_eq!(m.do_step(t, DT), OK);
            v[p] = m.get_real(&[dvr::V_OUT]).unwrap()[0];
            levels[p].push(v[p]);
        }
        assert_eq!(motor.set_real(&vin, &v), OK);
        assert_eq!(motor.do_step(t, DT), OK);
        let i = motor
            .get_real(&[mvr::I_A_AVG, mvr::I_B_AVG, mvr::I_C_AVG])
            .unwrap();
        for p in 0..3 {
            currents[p].push(i[p]);
        }
    }
    (levels, currents)
}

fn bits(v: &[Vec<f64>]) -> Vec<Vec<u64>> {
    v.iter()
        .map(|x| x.iter().map(|y| y.to_bits()).collect())
        .collect()
}

fn check(design: i32, model: i32, phases: usize, ns: &[usize]) {
    let (l1, i1) = one_tick(design, model, phases);
    assert!(l1[0].iter().any(|x| *x != 0.0) && i1[0].iter().any(|x| *x != 0.0));
    for &n in ns.iter().filter(|&&n| ticks().is_multiple_of(n)) {
        let (l, i) = run(n, design, model, phases);
        assert_eq!(
            bits(&l),
            bits(&l1),
            "levels: N = {n}, design {design}, model {model}"
        );
        assert_eq!(
            bits(&i),
            bits(&i1),
            "currents: N = {n}, design {design}, model {model}"
        );
    }
}

const NS: [usize; 5] = [1, 7, 100, 1000, 12000];

#[test]
fn blocks_equal_one_tick_delsig_linearized() {
    check(1, 2, 1, &NS);
}
#[test]
fn blocks_equal_one_tick_delsig_nonlinear() {
    check(1, 1, 1, &NS);
}
#[test]
fn blocks_equal_one_tick_fir_linearized() {
    check(2, 2, 1, &NS);
}
#[test]
fn blocks_equal_one_tick_fir_nonlinear() {
    check(2, 1, 1, &NS);
}
#[test]
fn blocks_equal_one_tick_three_phase() {
    check(1, 1, 3, &[7, 1000]);
    check(2, 2, 3, &[100, 12000]);
}

fn last_error(log: &fmi_import::Log) -> String {
    log.lock()
        .unwrap()
        .iter()
        .rev()
        .find(|e| e.status == ERROR)
        .map(|e| e.message.clone())
        .unwrap_or_default()
}

#[test]
fn misuse_is_an_error_naming_the_variable() {
    let (ml, mol) = libs();
    let (m, log) = ml.instantiate("m", fmu_modulator::md::INSTANTIATION_TOKEN, true);
    let m = m.unwrap();
    assert_eq!(m.set_uint64(&[dvr::SAMPLES_PER_STEP], &[0]), ERROR);
    assert!(
        last_error(&log).contains("samples_per_step: must be in [1, "),
        "{}",
        last_error(&log)
    );
    start(&m, 100, dvr::SAMPLES_PER_STEP);
    assert_eq!(m.set_real(&[dvr::V_REF], &[1.0]), ERROR);
    let e = last_error(&log);
    assert!(
        e.contains("v_ref cannot be set") && e.contains("v_ref_block replaces it"),
        "{e}"
    );
    assert_eq!(m.set_float64s(&[dvr::V_REF_BLOCK], &[1.0; 99]), ERROR);
    let e = last_error(&log);
    assert!(
        e.contains("nValues = 99") && e.contains("v_ref_block") && e.contains("need 100"),
        "{e}"
    );
    m.setup(0.0);
    assert_eq!(m.enter_init(), OK);
    assert_eq!(m.exit_init(), OK);
    assert_eq!(
        m.get_float64s(&[dvr::V_OUT_BLOCK, dvr::V_OUT], 100)
            .unwrap_err(),
        ERROR
    );
    assert!(last_error(&log).contains("need 101"));
    assert_eq!(m.do_step(0.0, 99.0 * DT), ERROR);
    let e = last_error(&log);
    assert!(
        e.contains("samples_per_step = 100") && e.contains("communicationStepSize"),
        "{e}"
    );
    // the instance is still usable: the right step works
    assert_eq!(m.do_step(0.0, 100.0 * DT), OK);
    assert_eq!(m.do_step(100.0 * DT + 0.5 * DT, 100.0 * DT), ERROR);
    let (mo, log) = mol.instantiate("motor", fmu_motor::md::INSTANTIATION_TOKEN, true);
    let mo = mo.unwrap();
    assert_eq!(mo.set_uint64(&[mvr::SAMPLES_PER_STEP], &[10]), OK);
    assert_eq!(mo.set_real(&[mvr::V_B], &[1.0]), ERROR);
    assert!(last_error(&log).contains("v_b cannot be set with samples_per_step = 10: v_b_block"));
    assert_eq!(
        mo.set_float64s(&[mvr::V_A_BLOCK, mvr::V_B_BLOCK], &[0.0; 19]),
        ERROR
    );
    assert!(last_error(&log).contains("v_a_block, v_b_block of 10 elements"));
}

#[test]
fn fmu_state_across_block_steps_is_exact() {
    let (ml, mol) = libs();
    let n = 1000;
    let m = ml
        .instantiate("m", fmu_modulator::md::INSTANTIATION_TOKEN, false)
        .0
        .unwrap();
    let mo = mol
        .instantiate("mo", fmu_motor::md::INSTANTIATION_TOKEN, false)
        .0
        .unwrap();
    assert_eq!(m.set_uint64(&[dvr::SAMPLES_PER_STEP], &[n as u64]), OK);
    assert_eq!(mo.set_uint64(&[mvr::SAMPLES_PER_STEP], &[n as u64]), OK);
    for i in [&m, &mo] {
        i.setup(0.0);
        assert_eq!(i.enter_init(), OK);
        assert_eq!(i.exit_init(), OK);
    }
    let h = n as f64 * DT;
    let step = |s: usize| -> Vec<u64> {
        let r: Vec<f64> = (0..n).map(|j| reference(s * n + j, 0)).collect();
        assert_eq!(m.set_float64s(&[dvr::V_REF_BLOCK], &r), OK);
        assert_eq!(m.do_step(s as f64 * h, h), OK);
        let q = m.get_float64s(&[dvr::V_OUT_BLOCK], n).unwrap();
        assert_eq!(mo.set_float64s(&[mvr::V_A_BLOCK], &q), OK);
        assert_eq!(mo.do_step(s as f64 * h, h), OK);
        let i = mo.get_float64s(&[mvr::I_A_BLOCK, mvr::I_A], n + 1).unwrap();
        q.iter().chain(&i).map(|x| x.to_bits()).collect()
    };
    for s in 0..5 {
        step(s);
    }
    let (sm, smo) = (m.get_state().unwrap(), mo.get_state().unwrap());
    let (bm, bmo) = (m.serialize(&sm).unwrap(), mo.serialize(&smo).unwrap());
    let first: Vec<Vec<u64>> = (5..10).map(step).collect();
    assert_eq!(m.set_state(&sm), OK);
    assert_eq!(mo.set_state(&smo), OK);
    let again: Vec<Vec<u64>> = (5..10).map(step).collect();
    assert_eq!(first, again, "get/set FMU state");
    let (dm, dmo) = (m.deserialize(&bm).unwrap(), mo.deserialize(&bmo).unwrap());
    assert_eq!(m.set_state(&dm), OK);
    assert_eq!(mo.set_state(&dmo), OK);
    let third: Vec<Vec<u64>> = (5..10).map(step).collect();
    assert_eq!(first, third, "serialized FMU state");
    for (inst, st) in [(&m, sm), (&mo, smo), (&m, dm), (&mo, dmo)] {
        assert_eq!(inst.free_state(st), OK);
    }
}

/// The tick tolerance is a fraction of a clock period (1e-3: 10 ns at 100 kHz), at any time,
/// not a fraction of the step: a block step of 100 ticks ending 5e-4 of a period past its end
/// runs, one ending 2e-3 past it (which would hold the next tick) is refused naming the
/// tolerance, early in the run and at t = 10 s alike (where 2e-3 of a period is 2e-9 of t: a
/// tolerance on t would miss it). A step ending a little early holds its 100 ticks and runs.
#[test]
fn block_steps_are_identified_within_a_thousandth_of_a_tick() {
    let (ml, _) = libs();
    for t0_ticks in [0u64, 1_000_000] {
        for (off, expected) in [(5e-4, OK), (2e-3, ERROR), (-2e-3, OK)] {
            let (m, log) = ml.instantiate("m", fmu_modulator::md::INSTANTIATION_TOKEN, false);
            let m = m.unwrap();
            start(&m, 100, dvr::SAMPLES_PER_STEP);
            let t0 = t0_ticks as f64 * DT;
            m.setup(t0);
            assert_eq!(m.enter_init(), OK);
            assert_eq!(m.exit_init(), OK);
            let status = m.do_step(t0, (100.0 + off) * DT);
            assert_eq!(
                status,
                expected,
                "t0 = {t0} s, {off} of a tick: {}",
                last_error(&log)
            );
            if expected == ERROR {
                let e = last_error(&log);
                assert!(
                    e.contains("each end within 0.001 of a clock period = 1e-8 s of a tick"),
                    "{e}"
                );
            }
        }
    }
}
