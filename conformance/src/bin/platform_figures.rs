//! The figures that must not depend on the platform, computed through the FMI 2.0 C ABI of the
//! release libraries in `FMU_LIBRARY_DIR` (the native ones by default), one per line:
//! a Table II FIR cell and the DELSIG cell (SNR, dB), both designed NTFs (the `ntf` JSON), a
//! three-phase run of the nonlinear motor and the co-simulation cross-check scenarios replayed
//! against `dist/cross-check`'s `_ref.csv` (linux64's references). Each value is written as
//! its bits and its shortest decimal, so that two platforms compare bit for bit.
//!
//! `platform_figures [--out FILE] [--against FILE]`: `--out` also writes the lines to FILE;
//! `--against` compares them with another platform's FILE, prints each figure's difference and
//! exits 1 if any differs.

use fmi_export::VarType;
use fmi_import::{Instance, Library, OK};
use fmu_modulator::md as dsm;
use fmu_motor::md as motor;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const H: f64 = 1e-5;

/// One figure: a number (compared by its bits) or a text.
enum Figure {
    Number(f64),
    Text(String),
}

impl Figure {
    fn line(&self, name: &str) -> String {
        match self {
            Figure::Number(x) => format!("{name} {:016x} {x:?}", x.to_bits()),
            Figure::Text(s) => format!("{name} text {s}"),
        }
    }
}

fn load(crate_name: &str) -> Library {
    Library::load(&fmi_import::release_library(crate_name)).unwrap_or_else(|e| panic!("{e}"))
}

fn linearized_motor<'a>(lib: &'a Library, slip: f64) -> Instance<'a> {
    let m = lib.instantiate("motor", motor::GUID, false).0.unwrap();
    assert_eq!(
        m.set_integer(&[motor::vr::MODEL], &[motor::motormodel::LINEARIZED]),
        OK
    );
    assert_eq!(m.set_real(&[motor::vr::SLIP], &[slip]), OK);
    m.initialize();
    m
}

fn modulator(lib: &Library, design: i32, design_slip: f64) -> Instance<'_> {
    let d = lib.instantiate("dsm", dsm::GUID, false).0.unwrap();
    assert_eq!(d.set_integer(&[dsm::vr::NTF_DESIGN], &[design]), OK);
    assert_eq!(d.set_real(&[dsm::vr::DESIGN_SLIP], &[design_slip]), OK);
    d.initialize();
    d
}

/// A Table II cell as the paper's study computes it (h = 10 µs, 1.2 s, the SNR of `i_a_avg`
/// over [0.2, 1.2) s against the ideal drive), and the cell's designed NTF.
fn table2_cell(dsm_lib: &Library, motor_lib: &Library, design: i32, slip: f64) -> (f64, String) {
    const N: usize = 120_000;
    const K_START: usize = 20_000;
    let v_ref = |k: usize| 190.0 * (2.0 * PI * 50.0 * k as f64 * H).sin();
    let (ideal, fed) = (
        linearized_motor(motor_lib, slip),
        linearized_motor(motor_lib, slip),
    );
    let d = modulator(dsm_lib, design, slip);
    let ntf = d.get_string(&[dsm::vr::NTF]).unwrap().remove(0);
    let (mut signal, mut noise) = (0.0, 0.0);
    for k in 0..N {
        let t = k as f64 * H;
        assert_eq!(ideal.set_real(&[motor::vr::V_A], &[v_ref(k)]), OK);
        assert_eq!(ideal.do_step(t, H), OK);
        assert_eq!(d.set_real(&[dsm::vr::V_REF], &[v_ref(k)]), OK);
        assert_eq!(d.do_step(t, H), OK);
        assert_eq!(
            fed.set_real(&[motor::vr::V_A], &[d.real(dsm::vr::V_OUT)]),
            OK
        );
        assert_eq!(fed.do_step(t, H), OK);
        if k >= K_START {
            let (r, i) = (ideal.real(motor::vr::I_A_AVG), fed.real(motor::vr::I_A_AVG));
            signal += r * r;
            noise += (i - r) * (i - r);
        }
    }
    (10.0 * (signal / noise).log10(), ntf)
}

/// Three DELSIG legs driving the nonlinear motor from rest (192 V, 50 Hz, 2 N·m load), 0.3 s.
fn three_phase(dsm_lib: &Library, motor_lib: &Library, out: &mut BTreeMap<String, Figure>) {
    const N: usize = 30_000;
    let legs: Vec<Instance> = (0..3)
        .map(|_| modulator(dsm_lib, dsm::ntfdesign::DELSIG, 0.2))
        .collect();
    let m = motor_lib
        .instantiate("motor", motor::GUID, false)
        .0
        .unwrap();
    assert_eq!(
        m.set_integer(&[motor::vr::MODEL], &[motor::motormodel::NONLINEAR]),
        OK
    );
    assert_eq!(m.set_real(&[motor::vr::LOAD_TORQUE], &[2.0]), OK);
    m.initialize();
    let mut i_a_squares = 0.0;
    for k in 0..N {
        let (t, wt) = (k as f64 * H, 2.0 * PI * 50.0 * k as f64 * H);
        let mut v = [0.0; 3];
        for (j, leg) in legs.iter().enumerate() {
            let u = 192.0 * (wt - j as f64 * 2.0 * PI / 3.0).cos();
            assert_eq!(leg.set_real(&[dsm::vr::V_REF], &[u]), OK);
            assert_eq!(leg.do_step(t, H), OK);
            v[j] = leg.real(dsm::vr::V_OUT);
        }
        assert_eq!(
            m.set_real(&[motor::vr::V_A, motor::vr::V_B, motor::vr::V_C], &v),
            OK
        );
        assert_eq!(m.do_step(t, H), OK);
        i_a_squares += m.real(motor::vr::I_A_AVG).powi(2);
    }
    for (name, vr) in [
        ("w_m", motor::vr::W_M),
        ("i_a", motor::vr::I_A),
        ("torque", motor::vr::TORQUE),
    ] {
        out.insert(format!("three_phase.{name}"), Figure::Number(m.real(vr)));
    }
    out.insert(
        "three_phase.sum_i_a_avg_squared".into(),
        Figure::Number(i_a_squares),
    );
}

/// A cross-check CSV: the quoted header names and the rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim_matches('"').to_string());
    let rows = lines
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
        .collect();
    (header.collect(), rows)
}

/// The FMI 2.0 co-simulation reference directory of `model` under `dist/cross-check`.
fn cross_check_dir(model: &str) -> Option<PathBuf> {
    // linux64's references: the ones every platform replays
    let native = fmi_build::platform::Platform::X86_64Linux.dir(fmi_export::FmiVersion::Fmi2);
    let tool = fmi_build::workspace_root()
        .join("dist/cross-check/fmus/2.0/cs")
        .join(native)
        .join("deltasigma-drive");
    let version = std::fs::read_dir(&tool).ok()?.next()?.ok()?.path();
    Some(version.join(model))
}

/// Replays `model`'s cross-check scenario as its `_ref.opt` and `_in.csv` state and counts the
/// recorded values that differ from `_ref.csv` in any bit.
fn replay(model: &str, crate_name: &str, out: &mut BTreeMap<String, Figure>) {
    let Some(dir) = cross_check_dir(model) else {
        panic!("dist/cross-check: no FMI 2.0 co-simulation directory (run scripts/build-fmus)");
    };
    let md = fmi_build::parse(&fmi_build::source_xml(model)).unwrap();
    let var = |name: &str| {
        md.variables
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("{model}: no variable {name}"))
    };
    let opt = std::fs::read_to_string(dir.join(format!("{model}_ref.opt"))).unwrap();
    let option = |key: &str| -> f64 {
        opt.lines()
            .find_map(|l| l.strip_prefix(key)?.strip_prefix(',')?.trim().parse().ok())
            .unwrap_or_else(|| panic!("{model}_ref.opt: no {key}"))
    };
    let (start, stop, step, tol) = (
        option("StartTime"),
        option("StopTime"),
        option("StepSize"),
        option("RelTol"),
    );
    let (ref_names, reference) = read_csv(&dir.join(format!("{model}_ref.csv")));
    let inputs = dir.join(format!("{model}_in.csv"));
    let (in_names, in_rows) = if inputs.exists() {
        read_csv(&inputs)
    } else {
        (vec!["time".into()], Vec::new())
    };
    let in_vrs: Vec<u32> = in_names[1..]
        .iter()
        .map(|n| var(n).value_reference)
        .collect();
    // The inputs at t: the last row at that time (the value after a discontinuity).
    let input_at = |t: f64| -> Vec<f64> {
        let row = in_rows.iter().rev().find(|r| r[0] == t);
        row.unwrap_or_else(|| panic!("{model}_in.csv: no row at t = {t}"))[1..].to_vec()
    };
    let lib = load(crate_name);
    let inst = lib
        .instantiate(
            "replay",
            &fmi_build::fmi2_guid(&fmi_build::source_xml(model)),
            false,
        )
        .0
        .unwrap();
    // SAFETY: a live instance; the arguments of fmi2SetupExperiment.
    let s = unsafe { (inst.f().setup_experiment)(inst.c, 1, tol, start, 1, stop) };
    assert_eq!(s, OK);
    assert_eq!(inst.enter_init(), OK);
    if !in_vrs.is_empty() {
        assert_eq!(inst.set_real(&in_vrs, &input_at(start)), OK);
    }
    assert_eq!(inst.exit_init(), OK);
    let record = |inst: &Instance| -> Vec<f64> {
        ref_names[1..]
            .iter()
            .map(|n| {
                let v = var(n);
                match v.var_type {
                    VarType::Real => inst.real(v.value_reference),
                    VarType::Integer => inst.get_integer(&[v.value_reference]).unwrap()[0] as f64,
                    VarType::Boolean => {
                        inst.get_boolean(&[v.value_reference]).unwrap()[0] as u8 as f64
                    }
                    VarType::String => panic!("{model}: string output {n}"),
                }
            })
            .collect()
    };
    let n = ((stop - start) / step).round() as usize;
    let mut rows = vec![record(&inst)];
    for k in 0..n {
        let (t0, t1) = (start + k as f64 * step, start + (k + 1) as f64 * step);
        if !in_vrs.is_empty() {
            assert_eq!(inst.set_real(&in_vrs, &input_at(t0)), OK);
        }
        assert_eq!(inst.do_step(t0, t1 - t0), OK);
        rows.push(record(&inst));
    }
    assert_eq!(rows.len(), reference.len(), "{model}: rows");
    let (mut values, mut differing, mut max_abs) = (0usize, 0usize, 0.0f64);
    for (got, want) in rows.iter().zip(&reference) {
        for ((g, w), column) in got.iter().zip(&want[1..]).zip(&ref_names[1..]) {
            values += 1;
            if g.to_bits() != w.to_bits() {
                differing += 1;
                max_abs = max_abs.max((g - w).abs());
                // On standard error, so that a difference can be traced to its values.
                eprintln!(
                    "platform_figures: {model} {column} at t = {}: {g:?} here, {w:?} in _ref.csv",
                    want[0]
                );
            }
        }
    }
    out.insert(
        format!("cross_check.{model}.values"),
        Figure::Number(values as f64),
    );
    out.insert(
        format!("cross_check.{model}.differing_from_ref_csv"),
        Figure::Number(differing as f64),
    );
    out.insert(
        format!("cross_check.{model}.max_abs_difference"),
        Figure::Number(max_abs),
    );
}

/// A difference from linux64 that a platform is known to have: the cross-check replay of
/// `model` may differ from `_ref.csv` by at most `bound` in any value, for `cause`.
struct KnownDifference {
    windows: bool,
    model: &'static str,
    bound: f64,
    cause: &'static str,
}

const KNOWN_DIFFERENCES: &[KnownDifference] = &[KnownDifference {
    windows: true,
    model: "ThreePhaseSource",
    // One unit in the last place of the 192 V amplitude (2^-45 V).
    bound: 2.842170943040401e-14,
    cause: "f64::cos is the C runtime's cos (msvcrt.dll; under Wine, Wine's own), not glibc's: \
            the source's 192·cos(θ) rounds differently in a few values",
}];

/// The known difference of this platform for the figure `name`, if any.
fn known_difference(name: &str) -> Option<&'static KnownDifference> {
    KNOWN_DIFFERENCES.iter().find(|k| {
        k.windows == cfg!(windows) && name.starts_with(&format!("cross_check.{}.", k.model))
    })
}

/// Whether the replay figures of `k`'s model stay within its bound.
fn within_known(k: &KnownDifference, lines: &[String]) -> bool {
    let key = format!("cross_check.{}.max_abs_difference ", k.model);
    lines.iter().any(|l| {
        l.strip_prefix(&key)
            .and_then(|v| v.split(' ').nth(1)?.parse::<f64>().ok())
            .is_some_and(|d| d <= k.bound)
    })
}

fn figures() -> BTreeMap<String, Figure> {
    let (dsm_lib, motor_lib) = (load("fmu_modulator"), load("fmu_motor"));
    let mut out = BTreeMap::new();
    for (key, design) in [
        ("delsig", dsm::ntfdesign::DELSIG),
        ("motor_fir_0.2", dsm::ntfdesign::MOTOR_FIR),
    ] {
        let (snr, ntf) = table2_cell(&dsm_lib, &motor_lib, design, 0.2);
        out.insert(format!("table2.{key}@0.2.snr_db"), Figure::Number(snr));
        out.insert(format!("ntf.{key}"), Figure::Text(ntf));
    }
    three_phase(&dsm_lib, &motor_lib, &mut out);
    for e in fmi_build::fmus() {
        replay(&e.model, &e.crate_name(), &mut out);
    }
    out
}

/// Compares these lines with another platform's: a line per figure, `false` if any differs.
fn compare(lines: &[String], other: &str) -> (String, bool) {
    let theirs: BTreeMap<&str, &str> = other.lines().filter_map(|l| l.split_once(' ')).collect();
    let (mut report, mut same) = (String::new(), true);
    for line in lines {
        let (name, value) = line.split_once(' ').unwrap();
        let verdict = match theirs.get(name) {
            None => "missing there".to_string(),
            Some(v) if *v == value => "identical".to_string(),
            Some(_) if known_difference(name).is_some_and(|k| within_known(k, lines)) => {
                format!(
                    "known difference: {}",
                    known_difference(name).unwrap().cause
                )
            }
            Some(v) => {
                let parse = |s: &str| s.split(' ').nth(1).and_then(|x| x.parse::<f64>().ok());
                match (parse(value), parse(v)) {
                    (Some(a), Some(b)) if !value.starts_with("text") => {
                        format!("DIFFERS by {:e} ({a:?} here, {b:?} there)", a - b)
                    }
                    _ => format!("DIFFERS (here {value}, there {v})"),
                }
            }
        };
        same &= verdict == "identical" || verdict.starts_with("known difference");
        let _ = writeln!(report, "{name:<50} {verdict}");
    }
    same &= theirs.len() == lines.len();
    (report, same)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |flag: &str| {
        args.iter().position(|a| a == flag).map(|i| {
            args.get(i + 1)
                .cloned()
                .unwrap_or_else(|| panic!("{flag} needs a file"))
        })
    };
    let started = std::time::Instant::now();
    let lines: Vec<String> = figures().iter().map(|(n, f)| f.line(n)).collect();
    let text = lines.join("\n") + "\n";
    print!("{text}");
    eprintln!(
        "platform_figures: {} figures in {:.1?}",
        lines.len(),
        started.elapsed()
    );
    // Every platform replays linux64's references exactly (the FMUs are deterministic).
    let off_reference: Vec<&String> = lines
        .iter()
        .filter(|l| l.contains(".differing_from_ref_csv ") && !l.ends_with(" 0.0"))
        .filter(|l| !known_difference(l).is_some_and(|k| within_known(k, &lines)))
        .collect();
    if let Some(path) = arg("--out") {
        std::fs::write(&path, &text).unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    if let Some(path) = arg("--against") {
        let other = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let (report, same) = compare(&lines, &other);
        println!("against {path}:\n{report}");
        if !same {
            std::process::exit(1);
        }
    }
    if !off_reference.is_empty() {
        eprintln!("platform_figures: cross-check replays off their _ref.csv: {off_reference:?}");
        std::process::exit(1);
    }
}
