//! Benchmarks of the FMUs through their C ABI, loaded from `target/release/*.so` with
//! `fmi-import` exactly as a master would. Prints a table (figure, median, target,
//! MET/MISSED) and one JSON line. Run it with `scripts/bench`, which builds and packages the
//! FMUs first and adds the fmpy timing of the Table II study. The three-phase study (Table III
//! and the load step, `three_phase.rs`) runs the same cells as `scripts/three_phase.py`.
//!
//! Every figure is the median of repeated runs (the spread, min…max, is printed next to it).
//! Times are wall-clock (`Instant`), so a loaded machine makes them worse, never better.
//!
//! Options: `--quick` (fewer repeats, order-64 design once), `--fmpy-table2-s S[,S…]` and
//! `--fmpy-processes N` (the fmpy figure measured by scripts/bench), `--dist DIR` (the .fmu files),
//! `--only KEY,...` (only the figures whose key starts with one of these, for profiling),
//! `--modulator-so PATH`, `--motor-so PATH` (benchmark other builds of the libraries).

mod three_phase;

use fmi_import::{fmi3, Instance, Library, OK};
use fmu_modulator::md as dsm;
use fmu_motor::md as motor;
use std::f64::consts::PI;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

const FS: f64 = 100_000.0;
const H: f64 = 1.0 / FS;

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Runs `f` (returning seconds per unit) `reps` times after one warm-up; the samples.
fn sample(reps: usize, mut f: impl FnMut() -> f64) -> Vec<f64> {
    black_box(f());
    (0..reps).map(|_| f()).collect()
}

struct Figure {
    key: &'static str,
    label: String,
    samples: Vec<f64>,
    unit: &'static str,
    /// Upper bound the median must meet.
    target: Option<f64>,
}

impl Figure {
    fn value(&self) -> f64 {
        median(&self.samples)
    }
    fn met(&self) -> Option<bool> {
        self.target.map(|t| self.value() <= t)
    }
}

fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() >= 100.0 {
        format!("{x:.0}")
    } else if x.abs() >= 10.0 {
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

// ---------------------------------------------------------------------------------------------
// FMU set-up
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq)]
enum Design {
    Delsig,
    Fir { order: i32, slip: f64 },
}

/// A modulator instance with the given design, initialized at t = 0.
fn modulator(lib: &Library, design: Design) -> Instance<'_> {
    let (inst, log) = lib.instantiate("dsm", dsm::GUID, false);
    let inst = inst.unwrap_or_else(|| panic!("modulator instance: {:?}", log.lock().unwrap()));
    configure(&inst, design);
    inst.initialize();
    inst
}

fn configure(inst: &Instance, design: Design) {
    configure_with(
        |vr, x| inst.set_integer(vr, x),
        |vr, x| inst.set_real(vr, x),
        design,
    )
}

/// Sets the design's parameters through either FMI version's setters.
fn configure_with(
    set_integer: impl Fn(&[u32], &[i32]) -> i32,
    set_real: impl Fn(&[u32], &[f64]) -> i32,
    design: Design,
) {
    match design {
        Design::Delsig => assert_eq!(
            set_integer(&[dsm::vr::NTF_DESIGN], &[dsm::ntfdesign::DELSIG]),
            OK
        ),
        Design::Fir { order, slip } => {
            assert_eq!(
                set_integer(
                    &[dsm::vr::NTF_DESIGN, dsm::vr::FIR_ORDER],
                    &[dsm::ntfdesign::MOTOR_FIR, order]
                ),
                OK
            );
            assert_eq!(set_real(&[dsm::vr::DESIGN_SLIP], &[slip]), OK);
        }
    }
}

fn motor_instance(lib: &Library, model: i32, slip: f64) -> Instance<'_> {
    let (inst, log) = lib.instantiate("motor", motor::GUID, false);
    let inst = inst.unwrap_or_else(|| panic!("motor instance: {:?}", log.lock().unwrap()));
    assert_eq!(inst.set_integer(&[motor::vr::MODEL], &[model]), OK);
    if model == motor::motormodel::LINEARIZED {
        assert_eq!(inst.set_real(&[motor::vr::SLIP], &[slip]), OK);
    }
    inst.initialize();
    inst
}

/// Raw scalar C-ABI calls without the importer's Vec allocations, as a master's inner loop.
struct Port<'a> {
    inst: &'a Instance<'a>,
}

impl Port<'_> {
    #[inline(always)]
    fn set(&self, vr: u32, v: f64) {
        // SAFETY: live instance, arrays of length 1.
        let s = unsafe { (self.inst.f().set_real)(self.inst.c, &vr, 1, &v) };
        debug_assert_eq!(s, OK);
        black_box(s);
    }
    #[inline(always)]
    fn set3(&self, vr: &[u32; 3], v: &[f64; 3]) {
        // SAFETY: live instance, arrays of length 3.
        let s = unsafe { (self.inst.f().set_real)(self.inst.c, vr.as_ptr(), 3, v.as_ptr()) };
        black_box(s);
    }
    #[inline(always)]
    fn get(&self, vr: u32) -> f64 {
        let mut v = 0.0;
        // SAFETY: live instance, arrays of length 1.
        let s = unsafe { (self.inst.f().get_real)(self.inst.c, &vr, 1, &mut v) };
        black_box(s);
        v
    }
    #[inline(always)]
    fn step(&self, t: f64, h: f64) -> i32 {
        // SAFETY: live instance.
        unsafe { (self.inst.f().do_step)(self.inst.c, t, h, 1) }
    }
}

// ---------------------------------------------------------------------------------------------
// Measurements
// ---------------------------------------------------------------------------------------------

/// ns per tick inside one fmi2DoStep of `ticks` ticks (v_ref held at 100 V).
fn modulator_ticks_in_one_step(lib: &Library, design: Design, ticks: u64, reps: usize) -> Vec<f64> {
    let inst = modulator(lib, design);
    let p = Port { inst: &inst };
    p.set(dsm::vr::V_REF, 100.0);
    let h = ticks as f64 / FS;
    let mut k = 0u64;
    let s = sample(reps, || {
        let t = k as f64 * h;
        let t0 = Instant::now();
        assert_eq!(p.step(t, h), OK);
        let dt = t0.elapsed().as_secs_f64();
        k += 1;
        dt * 1e9 / ticks as f64
    });
    black_box(p.get(dsm::vr::V_OUT_AVG));
    s
}

/// An FMI 3.0 instance with `samples_per_step` (value reference `sps`) = n, in Instantiated.
fn block_instance<'a>(
    lib: &'a fmi3::Library,
    token: &str,
    sps: u32,
    n: usize,
) -> fmi3::Instance<'a> {
    let (inst, log) = lib.instantiate("blocks", token, false);
    let inst = inst.unwrap_or_else(|| panic!("instance: {:?}", log.lock().unwrap()));
    assert_eq!(inst.enter_configuration_mode(), OK);
    assert_eq!(inst.set_uint64(&[sps], &[n as u64]), OK);
    assert_eq!(inst.exit_configuration_mode(), OK);
    inst
}

/// One block step through the raw C ABI (no allocation): fmi3SetFloat64(`vin`, `values`),
/// fmi3DoStep(t, h), fmi3GetFloat64(`vout`, `out`); the statuses or'ed and the seconds of the
/// three calls, or of the fmi3DoStep alone (`do_step_only`: the ticks inside the step).
#[allow(clippy::too_many_arguments)]
fn block_step(
    inst: &fmi3::Instance,
    (vin, values): (&[u32], &[f64]),
    t: f64,
    h: f64,
    (vout, out): (&[u32], &mut [f64]),
    do_step_only: bool,
) -> (i32, f64) {
    let f = inst.f();
    let (mut event, mut terminate, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
    let t0 = Instant::now();
    // SAFETY: live instance, arrays of the lengths passed.
    let set = unsafe {
        (f.set_float64)(
            inst.c,
            vin.as_ptr(),
            vin.len(),
            values.as_ptr(),
            values.len(),
        )
    };
    let t1 = Instant::now();
    // SAFETY: live instance, valid output pointers.
    let step = unsafe {
        (f.do_step)(
            inst.c,
            t,
            h,
            1,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
    };
    let t2 = Instant::now();
    // SAFETY: live instance, an output array of the length passed.
    let get = unsafe {
        (f.get_float64)(
            inst.c,
            vout.as_ptr(),
            vout.len(),
            out.as_mut_ptr(),
            out.len(),
        )
    };
    let t3 = Instant::now();
    let seconds = if do_step_only { t2 - t1 } else { t3 - t0 };
    (set | step | get, seconds.as_secs_f64())
}

/// ns per tick of `step(k)` (block step k of n ticks, returning the seconds to count) over 10⁵
/// ticks, `reps` samples.
fn time_blocks(reps: usize, n: usize, mut step: impl FnMut(usize) -> f64) -> Vec<f64> {
    let steps = 100_000 / n;
    let mut k = 0usize;
    sample(reps, || {
        let mut seconds = 0.0;
        for _ in 0..steps {
            seconds += step(k);
            k += 1;
        }
        seconds * 1e9 / (steps * n) as f64
    })
}

/// ns per tick in FMI 3.0 block steps of `n` ticks (samples_per_step = n): per step
/// fmi3SetFloat64(v_ref_block) + fmi3DoStep + fmi3GetFloat64(v_out_block), or the fmi3DoStep
/// alone (`do_step_only`), over 10⁵ ticks, the 50 Hz reference precomputed.
fn modulator_ticks_in_blocks(
    lib: &fmi3::Library,
    design: Design,
    n: usize,
    reps: usize,
    do_step_only: bool,
) -> Vec<f64> {
    let inst = block_instance(lib, dsm::INSTANTIATION_TOKEN, dsm::vr::SAMPLES_PER_STEP, n);
    configure_with(
        |vr, x| inst.set_integer(vr, x),
        |vr, x| inst.set_real(vr, x),
        design,
    );
    inst.setup(0.0);
    assert_eq!((inst.enter_init(), inst.exit_init()), (OK, OK));
    let period = 2000;
    let v_ref: Vec<f64> = (0..period + n)
        .map(|k| 190.0 * (2.0 * PI * 50.0 * k as f64 * H).sin())
        .collect();
    let mut v_out = vec![0.0; n];
    let h = n as f64 * H;
    time_blocks(reps, n, |k| {
        let r = &v_ref[(k * n) % period..][..n];
        let (s, seconds) = block_step(
            &inst,
            (&[dsm::vr::V_REF_BLOCK], r),
            k as f64 * h,
            h,
            (&[dsm::vr::V_OUT_BLOCK], &mut v_out),
            do_step_only,
        );
        debug_assert_eq!(s, OK);
        black_box((s, &v_out));
        seconds
    })
}

/// ns per tick of the vector modulator in FMI 3.0 block steps of `n` ticks, the fmi3DoStep
/// timed: DELSIG NTF of `order` (h_inf 2 at order 1: 1 − z⁻¹; 1.5 above), look-ahead
/// `lookahead`, balanced 50 Hz references of 192 V (M = 0.6) precomputed.
fn vector_ticks_in_blocks(
    lib: &fmi3::Library,
    order: i32,
    lookahead: i32,
    n: usize,
    reps: usize,
) -> Vec<f64> {
    use fmu_vector::md as vec_md;
    let vr = vec_md::vr::SAMPLES_PER_STEP;
    let inst = block_instance(lib, vec_md::INSTANTIATION_TOKEN, vr, n);
    let h_inf = if order == 1 { 2.0 } else { 1.5 };
    assert_eq!(
        inst.set_integer(
            &[vec_md::vr::ORDER, vec_md::vr::LOOKAHEAD],
            &[order, lookahead]
        ),
        OK
    );
    assert_eq!(inst.set_real(&[vec_md::vr::H_INF], &[h_inf]), OK);
    inst.setup(0.0);
    assert_eq!((inst.enter_init(), inst.exit_init()), (OK, OK));
    let period = 2000;
    // three blocks of references, a after b after c, for each start offset of the period
    let phase = [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0];
    let refs: Vec<Vec<f64>> = (0..period)
        .step_by(n.min(period))
        .map(|k0| {
            phase
                .iter()
                .flat_map(|p| {
                    (k0..k0 + n).map(move |k| 192.0 * (2.0 * PI * 50.0 * k as f64 * H + p).cos())
                })
                .collect()
        })
        .collect();
    let vin = [
        vec_md::vr::V_A_REF_BLOCK,
        vec_md::vr::V_B_REF_BLOCK,
        vec_md::vr::V_C_REF_BLOCK,
    ];
    let vout = [
        vec_md::vr::V_A_BLOCK,
        vec_md::vr::V_B_BLOCK,
        vec_md::vr::V_C_BLOCK,
    ];
    let mut out = vec![0.0; 3 * n];
    let h = n as f64 * H;
    time_blocks(reps, n, |k| {
        let r = &refs[k % refs.len()];
        let (s, seconds) = block_step(&inst, (&vin, r), k as f64 * h, h, (&vout, &mut out), true);
        debug_assert_eq!(s, OK);
        black_box((s, &out));
        seconds
    })
}

/// One-tick steps: ns per (set v_ref + fmi2DoStep + get v_out), or per fmi2DoStep alone.
fn modulator_one_tick_calls(
    lib: &Library,
    design: Design,
    with_io: bool,
    steps: usize,
    reps: usize,
) -> Vec<f64> {
    let inst = modulator(lib, design);
    let p = Port { inst: &inst };
    // One period of the 50 Hz reference, precomputed so that sin() is not timed.
    let v_ref: Vec<f64> = (0..2000)
        .map(|k| 190.0 * (2.0 * PI * 50.0 * k as f64 * H).sin())
        .collect();
    p.set(dsm::vr::V_REF, 100.0);
    let mut k = 0usize;
    sample(reps, || {
        let t0 = Instant::now();
        let mut acc = 0.0;
        for _ in 0..steps {
            let t = k as f64 * H;
            if with_io {
                p.set(dsm::vr::V_REF, v_ref[k % 2000]);
                let s = p.step(t, H);
                debug_assert_eq!(s, OK);
                acc += p.get(dsm::vr::V_OUT);
            } else {
                black_box(p.step(t, H));
            }
            k += 1;
        }
        black_box(acc);
        t0.elapsed().as_secs_f64() * 1e9 / steps as f64
    })
}

/// Motor: ns per 10 µs step, with the three phase voltages set before each step (one
/// fmi2SetReal of 3 values) or held (fmi2DoStep alone).
fn motor_steps(lib: &Library, model: i32, with_set: bool, steps: usize, reps: usize) -> Vec<f64> {
    let inst = motor_instance(lib, model, 0.043);
    let p = Port { inst: &inst };
    let vrs = [motor::vr::V_A, motor::vr::V_B, motor::vr::V_C];
    let v: Vec<[f64; 3]> = (0..2000)
        .map(|k| {
            let th = 2.0 * PI * 50.0 * k as f64 * H;
            [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0].map(|ph| 190.0 * (th + ph).sin())
        })
        .collect();
    p.set3(&vrs, &v[0]);
    let mut k = 0usize;
    let s = sample(reps, || {
        let t0 = Instant::now();
        for _ in 0..steps {
            if with_set {
                p.set3(&vrs, &v[k % 2000]);
            }
            black_box(p.step(k as f64 * H, H));
            k += 1;
        }
        t0.elapsed().as_secs_f64() * 1e9 / steps as f64
    });
    let i = p.get(motor::vr::I_A);
    assert!(i.is_finite(), "motor current not finite");
    s
}

/// ns per sub-interval of the motor in FMI 3.0 block steps of `n` (v_a..c_block set, doStep,
/// i_a..c_block read), over 10⁵ sub-intervals of 10 µs.
fn motor_block_steps(lib: &fmi3::Library, model: i32, n: usize, reps: usize) -> Vec<f64> {
    let inst = block_instance(
        lib,
        motor::INSTANTIATION_TOKEN,
        motor::vr::SAMPLES_PER_STEP,
        n,
    );
    assert_eq!(inst.set_integer(&[motor::vr::MODEL], &[model]), OK);
    if model == motor::motormodel::LINEARIZED {
        assert_eq!(inst.set_real(&[motor::vr::SLIP], &[0.043]), OK);
    }
    inst.setup(0.0);
    assert_eq!((inst.enter_init(), inst.exit_init()), (OK, OK));
    let period = 2000;
    let v: Vec<f64> = [0.0, -2.0 * PI / 3.0, 2.0 * PI / 3.0]
        .iter()
        .flat_map(|ph| {
            (0..period + n).map(move |k| 190.0 * (2.0 * PI * 50.0 * k as f64 * H + ph).sin())
        })
        .collect();
    let (vin, iout) = (
        [
            motor::vr::V_A_BLOCK,
            motor::vr::V_B_BLOCK,
            motor::vr::V_C_BLOCK,
        ],
        [
            motor::vr::I_A_BLOCK,
            motor::vr::I_B_BLOCK,
            motor::vr::I_C_BLOCK,
        ],
    );
    let mut block = vec![0.0; 3 * n];
    let mut i = vec![0.0; 3 * n];
    let h = n as f64 * H;
    time_blocks(reps, n, |k| {
        let at = (k * n) % period;
        for ph in 0..3 {
            let from = ph * (period + n) + at;
            block[ph * n..(ph + 1) * n].copy_from_slice(&v[from..from + n]);
        }
        let (s, seconds) = block_step(
            &inst,
            (&vin, &block),
            k as f64 * h,
            h,
            (&iout, &mut i),
            false,
        );
        debug_assert_eq!(s, OK);
        black_box((s, &i));
        seconds
    })
}

/// Seconds for fmi2Instantiate + parameters + fmi2SetupExperiment + fmi2EnterInitializationMode
/// + fmi2ExitInitializationMode (the NTF design); fmi2FreeInstance is not timed.
fn design_time(lib: &Library, design: Design) -> f64 {
    let t0 = Instant::now();
    let (inst, log) = lib.instantiate("dsm", dsm::GUID, false);
    let inst = inst.unwrap_or_else(|| panic!("modulator instance: {:?}", log.lock().unwrap()));
    configure(&inst, design);
    assert_eq!(inst.setup(0.0), OK);
    assert_eq!(inst.enter_init(), OK);
    let s = inst.exit_init();
    let dt = t0.elapsed().as_secs_f64();
    assert_eq!(s, OK, "design failed: {:?}", log.lock().unwrap());
    drop(inst);
    dt
}

/// Repeats a design until `budget_s` of samples or `max_reps` (at least `min_reps`).
fn design_samples(
    lib: &Library,
    design: Design,
    min_reps: usize,
    max_reps: usize,
    budget_s: f64,
) -> Vec<f64> {
    let mut s = vec![design_time(lib, design)];
    while s.len() < max_reps && (s.len() < min_reps || s.iter().sum::<f64>() < budget_s) {
        s.push(design_time(lib, design));
    }
    s
}

/// The paper's Table II, read from `paper/tables.csv` (columns `table,design,slip,snr_db`):
/// its slips (the columns, in the file's order) and its rows, each a design and its printed
/// SNRs (dB). `design` is the modulator's `ntf_design` name, `motor_fir_<design slip>` for
/// the FIR NTF of order 8.
struct PaperTable2 {
    slips: Vec<f64>,
    rows: Vec<(Design, Vec<f64>)>,
}

fn paper_table2() -> PaperTable2 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../paper/tables.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut t = PaperTable2 {
        slips: Vec::new(),
        rows: Vec::new(),
    };
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let bad = || {
            panic!(
                "{}: {line:?} is not table,design,slip,snr_db",
                path.display()
            )
        };
        let [table, design, slip, snr] = line.split(',').collect::<Vec<_>>()[..] else {
            bad()
        };
        if table != "II" {
            continue;
        }
        let (slip, snr): (f64, f64) = match (slip.parse(), snr.parse()) {
            (Ok(a), Ok(b)) => (a, b),
            _ => bad(),
        };
        let design = match design.strip_prefix("motor_fir_").map(str::parse) {
            None if design == "delsig" => Design::Delsig,
            Some(Ok(slip)) => Design::Fir { order: 8, slip },
            _ => bad(),
        };
        if !t.slips.contains(&slip) {
            t.slips.push(slip);
        }
        match t.rows.iter_mut().find(|(d, _)| *d == design) {
            Some((_, v)) => v.push(snr),
            None => t.rows.push((design, vec![snr])),
        }
    }
    t
}

const N_STEPS: usize = 120_000;
const K_START: usize = 20_000;

/// The 12 cells of Table II as the Python study computes them: the ideal motor once per
/// slip, then for each cell a modulator (designing its NTF at initialization) feeding a
/// linearized motor, Gauss-Seidel at 10 µs over 1.2 s; one thread. Returns (seconds, SNR by
/// row and slip of `paper`).
fn table2(mod_lib: &Library, mot_lib: &Library, paper: &PaperTable2) -> (f64, Vec<Vec<f64>>) {
    let t0 = Instant::now();
    let w = 2.0 * PI * 50.0;
    let v_ref: Vec<f64> = (0..N_STEPS)
        .map(|k| 190.0 * (w * (k as f64 * H)).sin())
        .collect();
    let mut i_ref = vec![vec![0.0; N_STEPS]; paper.slips.len()];
    for (j, &slip) in paper.slips.iter().enumerate() {
        let m = motor_instance(mot_lib, motor::motormodel::LINEARIZED, slip);
        let p = Port { inst: &m };
        for k in 0..N_STEPS {
            p.set(motor::vr::V_A, v_ref[k]);
            assert_eq!(p.step(k as f64 * H, H), OK);
            i_ref[j][k] = p.get(motor::vr::I_A_AVG);
        }
    }
    let mut snr = vec![vec![0.0; paper.slips.len()]; paper.rows.len()];
    for (i, &(design, _)) in paper.rows.iter().enumerate() {
        for (j, &slip) in paper.slips.iter().enumerate() {
            let d = modulator(mod_lib, design);
            let fed = motor_instance(mot_lib, motor::motormodel::LINEARIZED, slip);
            let (pd, pm) = (Port { inst: &d }, Port { inst: &fed });
            let (mut sig, mut noise) = (0.0, 0.0);
            for k in 0..N_STEPS {
                let t = k as f64 * H;
                pd.set(dsm::vr::V_REF, v_ref[k]);
                assert_eq!(pd.step(t, H), OK);
                pm.set(motor::vr::V_A, pd.get(dsm::vr::V_OUT));
                assert_eq!(pm.step(t, H), OK);
                if k >= K_START {
                    let (x, r) = (pm.get(motor::vr::I_A_AVG), i_ref[j][k]);
                    sig += r * r;
                    noise += (x - r) * (x - r);
                }
            }
            snr[i][j] = 10.0 * (sig / noise).log10();
        }
    }
    (t0.elapsed().as_secs_f64(), snr)
}

// ---------------------------------------------------------------------------------------------

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().any(|a| a == name);
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let quick = flag("--quick");
    let fmpy_s: Option<Vec<f64>> = value("--fmpy-table2-s").map(|s| {
        s.split(',')
            .map(|x| {
                x.parse()
                    .expect("--fmpy-table2-s: seconds, comma-separated")
            })
            .collect()
    });
    let fmpy_processes = value("--fmpy-processes").unwrap_or_else(|| "?".into());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dist = value("--dist")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("dist"));
    // Many short runs (~1 ms each): on a shared machine a run that another process preempts is
    // an outlier, and the median is taken over the runs that were not.
    let reps = if quick { 21 } else { 101 };
    // `--only a,b`: run only the figures whose key starts with one of the prefixes (profiling).
    let only: Vec<String> = value("--only")
        .map(|s| s.split(',').map(str::to_owned).collect())
        .unwrap_or_default();
    let want = |key: &str| only.is_empty() || only.iter().any(|p| key.starts_with(p.as_str()));

    // `--modulator-so P` / `--motor-so P` / `--vector-so P`: benchmark another build (A/B
    // comparisons).
    let mod_path = value("--modulator-so")
        .map(PathBuf::from)
        .unwrap_or_else(|| fmi_import::release_library("fmu_modulator"));
    let mot_path = value("--motor-so")
        .map(PathBuf::from)
        .unwrap_or_else(|| fmi_import::release_library("fmu_motor"));
    let mod_lib = Library::load(&mod_path).expect("load modulator");
    let mod_lib3 = fmi3::Library::load(&mod_path).expect("load modulator (FMI 3.0)");
    let mot_lib = Library::load(&mot_path).expect("load motor");
    let load_start = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_owned));
    eprintln!(
        "bench: {} and {}; load average {}",
        mod_path.display(),
        mot_path.display(),
        load_start.as_deref().unwrap_or("?")
    );

    let mut figs: Vec<Figure> = Vec::new();
    let fir8 = Design::Fir {
        order: 8,
        slip: 0.2,
    };
    // Each figure's median, by key, for the targets stated relative to another figure.
    let medians = std::cell::RefCell::new(std::collections::HashMap::new());
    let mut push =
        |key: &'static str, label: &str, samples: &dyn Fn() -> Vec<f64>, unit, target| {
            if !want(key) {
                return;
            }
            let f = Figure {
                key,
                label: label.into(),
                samples: samples(),
                unit,
                target,
            };
            eprintln!("  {:<58} {:>9} {}", f.label, fmt_num(f.value()), f.unit);
            medians.borrow_mut().insert(key, f.value());
            figs.push(f);
        };

    eprintln!("modulator");
    push(
        "modulator_delsig4_ns_per_tick",
        "modulator DELSIG 4, ns/tick in one 10⁵-tick doStep",
        &|| modulator_ticks_in_one_step(&mod_lib, Design::Delsig, 100_000, reps),
        "ns",
        Some(5.0),
    );
    push(
        "modulator_fir8_ns_per_tick",
        "modulator FIR 8, ns/tick in one 10⁵-tick doStep",
        &|| modulator_ticks_in_one_step(&mod_lib, fir8, 100_000, reps),
        "ns",
        Some(5.0),
    );
    let block_reps = if quick { 11 } else { 41 };
    // The ticks inside a block step (fmi3DoStep timed, as the long step's figure), and what a
    // master's loop pays per tick with the block's set and get.
    for (key, label, design, do_step_only, target) in [
        (
            "modulator_delsig4_ns_per_block_tick",
            "modulator DELSIG 4, ns/tick in 1000-tick blocks (doStep)",
            Design::Delsig,
            true,
            Some(5.0),
        ),
        (
            "modulator_fir8_ns_per_block_tick",
            "modulator FIR 8, ns/tick in 1000-tick blocks (doStep)",
            fir8,
            true,
            Some(5.0),
        ),
        (
            "modulator_delsig4_ns_per_block_io",
            "modulator DELSIG 4, ns/tick in 1000-tick blocks (set+doStep+get)",
            Design::Delsig,
            false,
            None,
        ),
        (
            "modulator_fir8_ns_per_block_io",
            "modulator FIR 8, ns/tick in 1000-tick blocks (set+doStep+get)",
            fir8,
            false,
            None,
        ),
    ] {
        push(
            key,
            label,
            &|| modulator_ticks_in_blocks(&mod_lib3, design, 1000, block_reps, do_step_only),
            "ns",
            target,
        );
    }
    // The vector modulator's tick (one quantizer for three legs) against three per-leg ticks:
    // the hexagon integrator at D = 0 (target: at most three DELSIG 4 block ticks), and what
    // the look-ahead costs (order 2, where it chooses differently).
    let vector_path = value("--vector-so")
        .map(PathBuf::from)
        .unwrap_or_else(|| fmi_import::release_library("fmu_vector"));
    let vector_lib3 = fmi3::Library::load(&vector_path).expect("load vector modulator (FMI 3.0)");
    for (key, label, order, lookahead) in [
        (
            "vector_order1_d0_ns_per_block_tick",
            "vector ΔΣ order 1, D = 0, ns/tick in 1000-tick blocks (doStep)",
            1,
            0,
        ),
        (
            "vector_order4_d0_ns_per_block_tick",
            "vector ΔΣ DELSIG 4, D = 0, ns/tick in 1000-tick blocks (doStep)",
            4,
            0,
        ),
        (
            "vector_order2_d1_ns_per_block_tick",
            "vector ΔΣ order 2, D = 1, ns/tick in 1000-tick blocks (doStep)",
            2,
            1,
        ),
        (
            "vector_order2_d2_ns_per_block_tick",
            "vector ΔΣ order 2, D = 2, ns/tick in 1000-tick blocks (doStep)",
            2,
            2,
        ),
        (
            "vector_order2_d3_ns_per_block_tick",
            "vector ΔΣ order 2, D = 3, ns/tick in 1000-tick blocks (doStep)",
            2,
            3,
        ),
    ] {
        let target = (order == 1)
            .then(|| {
                let m = medians.borrow();
                m.get("modulator_delsig4_ns_per_block_tick")
                    .map(|x| 3.0 * x)
            })
            .flatten();
        push(
            key,
            label,
            &|| vector_ticks_in_blocks(&vector_lib3, order, lookahead, 1000, block_reps),
            "ns",
            target,
        );
    }
    let calls = 20_000;
    push(
        "modulator_delsig4_ns_per_call",
        "modulator DELSIG 4, set v_ref+doStep(1 tick)+get v_out",
        &|| modulator_one_tick_calls(&mod_lib, Design::Delsig, true, calls, reps),
        "ns",
        Some(100.0),
    );
    push(
        "modulator_fir8_ns_per_call",
        "modulator FIR 8, set v_ref+doStep(1 tick)+get v_out",
        &|| modulator_one_tick_calls(&mod_lib, fir8, true, calls, reps),
        "ns",
        Some(100.0),
    );
    push(
        "modulator_delsig4_ns_per_dostep",
        "modulator DELSIG 4, doStep(1 tick) alone",
        &|| modulator_one_tick_calls(&mod_lib, Design::Delsig, false, calls, reps),
        "ns",
        None,
    );

    eprintln!("motor");
    let steps = 10_000;
    push(
        "motor_nonlinear_ns_per_step",
        "motor nonlinear, set v_abc+doStep(10 µs)",
        &|| motor_steps(&mot_lib, motor::motormodel::NONLINEAR, true, steps, reps),
        "ns",
        Some(150.0),
    );
    push(
        "motor_nonlinear_ns_per_dostep",
        "motor nonlinear, doStep(10 µs) alone",
        &|| motor_steps(&mot_lib, motor::motormodel::NONLINEAR, false, steps, reps),
        "ns",
        None,
    );
    let mot_lib3 = fmi3::Library::load(&mot_path).expect("load motor (FMI 3.0)");
    for (key, label, model) in [
        (
            "motor_linearized_ns_per_block_step",
            "motor linearized, ns/sub-step in 1000-step blocks (set+doStep+get)",
            motor::motormodel::LINEARIZED,
        ),
        (
            "motor_nonlinear_ns_per_block_step",
            "motor nonlinear, ns/sub-step in 1000-step blocks (set+doStep+get)",
            motor::motormodel::NONLINEAR,
        ),
    ] {
        push(
            key,
            label,
            &|| motor_block_steps(&mot_lib3, model, 1000, block_reps),
            "ns",
            None,
        );
    }
    push(
        "motor_linearized_ns_per_step",
        "motor linearized, set v_abc+doStep(10 µs)",
        &|| motor_steps(&mot_lib, motor::motormodel::LINEARIZED, true, steps, reps),
        "ns",
        None,
    );
    push(
        "motor_linearized_ns_per_dostep",
        "motor linearized, doStep(10 µs) alone",
        &|| motor_steps(&mot_lib, motor::motormodel::LINEARIZED, false, steps, reps),
        "ns",
        None,
    );

    eprintln!("NTF design (fmi2Instantiate … fmi2ExitInitializationMode)");
    let ms = |v: Vec<f64>| v.into_iter().map(|x| x * 1e3).collect::<Vec<_>>();
    push(
        "design_delsig4_ms",
        "DELSIG synthesizeNTF(4, 1000, opt 3, 1.5)",
        &|| ms(design_samples(&mod_lib, Design::Delsig, 5, 41, 1.0)),
        "ms",
        None,
    );
    for (key, order, target) in [
        ("design_fir8_ms", 8, 2.0),
        ("design_fir16_ms", 16, f64::NAN),
        ("design_fir32_ms", 32, 100.0),
        ("design_fir64_ms", 64, 2000.0),
    ] {
        // 5 to 41 runs within a 3 s budget (3 runs, 1 s with --quick); a design slower than
        // 20 s is run once.
        let (min_reps, max_reps, budget) = if quick { (3, 41, 1.0) } else { (5, 41, 3.0) };
        let label = format!("FIR order {order} design (σ 0.2)");
        let run = || {
            let d = Design::Fir { order, slip: 0.2 };
            let first = design_time(&mod_lib, d);
            let mut s = vec![first];
            if first < 20.0 {
                s.extend(design_samples(
                    &mod_lib,
                    d,
                    min_reps - 1,
                    max_reps - 1,
                    budget - first,
                ));
            }
            ms(s)
        };
        push(
            key,
            &label,
            &run,
            "ms",
            target.is_finite().then_some(target),
        );
    }

    eprintln!("Table II study via the Rust importer (12 cells + 3 ideal runs, 1 thread)");
    let paper = paper_table2();
    let snr_dev = std::cell::Cell::new(f64::NAN);
    push(
        "table2_rust_s",
        "Table II, 12 cells via the Rust importer (1 thread)",
        &|| {
            (0..if quick { 1 } else { 3 })
                .map(|_| {
                    let (s, snr) = table2(&mod_lib, &mot_lib, &paper);
                    for (row, (_, paper)) in snr.iter().zip(&paper.rows) {
                        for (x, p) in row.iter().zip(paper) {
                            snr_dev.set(snr_dev.get().max((x - p).abs()));
                        }
                    }
                    s
                })
                .collect()
        },
        "s",
        Some(1.0),
    );
    let snr_dev = snr_dev.get();
    if snr_dev.is_finite() {
        eprintln!("  (largest |SNR − paper| over the 12 cells: {snr_dev:.3} dB)");
    }
    eprintln!(
        "Three-phase study via the Rust importer (Table III 27 cells + load step 5 runs, 1 thread)"
    );
    let tp_check = std::cell::Cell::new(f64::NAN);
    push(
        "three_phase_rust_s",
        "Table III + load step via the Rust importer (1 thread)",
        &|| {
            let (s, snr) = three_phase::study(&mod_lib, &mot_lib);
            tp_check.set(snr);
            vec![s]
        },
        "s",
        None,
    );
    eprintln!(
        "  (FIR σd = 0.2 at 5.08 N·m: {:.2} dB; the fmpy study's Table III has the same cell)",
        tp_check.get()
    );
    if let Some(s) = fmpy_s {
        push(
            "table2_fmpy_s",
            &format!("Table II, 12 cells via fmpy ({fmpy_processes} processes)"),
            &|| s.clone(),
            "s",
            Some(60.0),
        );
    }

    for (key, name) in [
        ("fmu_size_modulator_mb", "DeltaSigmaModulator"),
        ("fmu_size_motor_mb", "InductionMotor"),
    ] {
        let p = dist.join(format!("{name}.fmu"));
        match std::fs::metadata(&p) {
            Ok(m) => push(
                key,
                &format!("dist/{name}.fmu size"),
                &|| vec![m.len() as f64 / 1e6],
                "MB",
                Some(5.0),
            ),
            Err(e) => eprintln!("  {}: {e}", p.display()),
        }
    }

    // Table
    println!();
    println!("| figure | median | min…max | runs | target | status |");
    println!("|---|---:|---:|---:|---:|---|");
    for f in &figs {
        let lo = f.samples.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = f.samples.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let target = f
            .target
            .map(|t| format!("≤ {} {}", fmt_num(t), f.unit))
            .unwrap_or_else(|| "—".into());
        let status = match f.met() {
            Some(true) => "MET",
            Some(false) => "MISSED",
            None => "—",
        };
        println!(
            "| {} | {} {} | {}…{} | {} | {} | {} |",
            f.label,
            fmt_num(f.value()),
            f.unit,
            fmt_num(lo),
            fmt_num(hi),
            f.samples.len(),
            target,
            status
        );
    }
    println!();

    // One JSON line (no serde: keys and numbers only).
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:.6e}")
        } else {
            "null".into()
        }
    };
    let mut parts = Vec::new();
    for f in &figs {
        let met = match f.met() {
            Some(b) => b.to_string(),
            None => "null".into(),
        };
        parts.push(format!(
            "\"{}\":{{\"value\":{},\"unit\":\"{}\",\"runs\":{},\"target\":{},\"met\":{}}}",
            f.key,
            num(f.value()),
            f.unit,
            f.samples.len(),
            f.target.map(num).unwrap_or_else(|| "null".into()),
            met
        ));
    }
    let n_met = figs.iter().filter(|f| f.met() == Some(true)).count();
    let n_missed = figs.iter().filter(|f| f.met() == Some(false)).count();
    println!(
        "{{\"bench\":\"fmu\",\"quick\":{quick},\"loadavg_start\":{},\"table2_max_abs_snr_dev_db\":{},\"met\":{n_met},\"missed\":{n_missed},\"figures\":{{{}}}}}",
        load_start.unwrap_or_else(|| "null".into()),
        num(snr_dev),
        parts.join(",")
    );
}
