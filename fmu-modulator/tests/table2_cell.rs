//! The paper's Table II, all 12 cells, by co-simulating the two release libraries through the
//! C ABI (Gauss-Seidel, h = 10 µs, 1.2 s, SNR of i_a_avg over [0.2, 1.2) s). Each cell
//! must equal its recorded value (`tests/pinned_cells.csv`, tolerance from its measured
//! spread); the cells are written to `target/table2_cells_rust_importer.csv` for
//! tests/test_study.py, which requires the fmpy co-simulation to give the same 12 numbers to
//! 1e-9 dB.

use fmi_import::{Instance, Library, OK};
use fmu_modulator::md as modulator;
use fmu_motor::md as motor;
use std::path::Path;

const H: f64 = 1e-5;
const N: usize = 120_000;
const K_START: usize = 20_000;

fn linearized_motor<'a>(lib: &'a Library, name: &str, slip: f64) -> Instance<'a> {
    let (m, _) = lib.instantiate(name, motor::GUID, false);
    let m = m.expect("motor instance");
    assert_eq!(
        m.set_integer(&[motor::vr::MODEL], &[motor::motormodel::LINEARIZED]),
        OK
    );
    assert_eq!(m.set_real(&[motor::vr::SLIP], &[slip]), OK);
    m.initialize();
    m
}

fn v_ref(k: usize) -> f64 {
    let t = k as f64 * H;
    190.0 * (2.0 * std::f64::consts::PI * 50.0 * t).sin()
}

/// i_a_avg of a linearized motor fed v_ref itself (the ideal drive), per step.
fn ideal_current(motor_lib: &Library, slip: f64) -> Vec<f64> {
    let ideal = linearized_motor(motor_lib, "ideal", slip);
    (0..N)
        .map(|k| {
            ideal.set_real(&[motor::vr::V_A], &[v_ref(k)]);
            assert_eq!(ideal.do_step(k as f64 * H, H), OK);
            ideal.real(motor::vr::I_A_AVG)
        })
        .collect()
}

/// SNR in dB of the motor current with the modulator against the ideal drive's `i_ref`.
fn table2_cell(
    modulator_lib: &Library,
    motor_lib: &Library,
    design: i32,
    design_slip: f64,
    slip: f64,
    i_ref: &[f64],
) -> f64 {
    let (dsm, _) = modulator_lib.instantiate("dsm", modulator::GUID, false);
    let dsm = dsm.expect("modulator instance");
    assert_eq!(dsm.set_integer(&[modulator::vr::NTF_DESIGN], &[design]), OK);
    assert_eq!(
        dsm.set_real(&[modulator::vr::DESIGN_SLIP], &[design_slip]),
        OK
    );
    dsm.initialize();
    let fed = linearized_motor(motor_lib, "fed", slip);
    let (mut signal, mut noise) = (0.0, 0.0);
    for (k, &r) in i_ref.iter().enumerate() {
        let t = k as f64 * H;
        dsm.set_real(&[modulator::vr::V_REF], &[v_ref(k)]);
        assert_eq!(dsm.do_step(t, H), OK);
        // Gauss-Seidel: the level of this step drives the motor over the same step.
        fed.set_real(&[motor::vr::V_A], &[dsm.real(modulator::vr::V_OUT)]);
        assert_eq!(fed.do_step(t, H), OK);
        if k >= K_START {
            let i = fed.real(motor::vr::I_A_AVG);
            signal += r * r;
            noise += (i - r) * (i - r);
        }
    }
    10.0 * (signal / noise).log10()
}

/// The Table II rows of a repository CSV whose columns are `table,design,slip,value…`:
/// (design key, slip, the values after the slip).
fn table2_rows(relative: &str, columns: usize) -> Vec<(String, f64, Vec<f64>)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(relative);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), columns, "{}: {line:?}", path.display());
        if f[0] == "II" {
            let values = f[3..].iter().map(|v| v.parse().unwrap()).collect();
            out.push((f[1].to_string(), f[2].parse().unwrap(), values));
        }
    }
    out
}

#[test]
fn table2_cells_through_the_c_abi() {
    let modulator_lib = Library::load(&fmi_import::release_library("fmu_modulator")).unwrap();
    let motor_lib = Library::load(&fmi_import::release_library("fmu_motor")).unwrap();
    let slips = [0.043, 0.2, 0.6];
    // (key, ntf_design, design_slip)
    let rows = [
        ("delsig", modulator::ntfdesign::DELSIG, 0.2),
        ("motor_fir_0.043", modulator::ntfdesign::MOTOR_FIR, 0.043),
        ("motor_fir_0.2", modulator::ntfdesign::MOTOR_FIR, 0.2),
        ("motor_fir_0.6", modulator::ntfdesign::MOTOR_FIR, 0.6),
    ];
    let pins = table2_rows("../tests/pinned_cells.csv", 5);
    let paper = table2_rows("../paper/tables.csv", 4);
    assert_eq!(
        pins.len(),
        12,
        "tests/pinned_cells.csv: 12 Table II cells expected"
    );
    let t0 = std::time::Instant::now();
    let i_refs: Vec<Vec<f64>> = slips
        .iter()
        .map(|&s| ideal_current(&motor_lib, s))
        .collect();
    let record =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/table2_cells_rust_importer.csv");
    let mut lines = String::from("ntf_design,design_slip,slip,snr_db\n");
    let mut failures = Vec::new();
    for (key, design, design_slip) in rows {
        for (j, &slip) in slips.iter().enumerate() {
            let snr = table2_cell(
                &modulator_lib,
                &motor_lib,
                design,
                design_slip,
                slip,
                &i_refs[j],
            );
            let (_, _, pin) = pins
                .iter()
                .find(|p| p.0 == key && p.1 == slip)
                .unwrap_or_else(|| panic!("tests/pinned_cells.csv: no Table II cell {key}@{slip}"));
            let (pinned, tol) = (pin[0], pin[1]);
            let (_, _, printed) = paper
                .iter()
                .find(|p| p.0 == key && p.1 == slip)
                .unwrap_or_else(|| panic!("paper/tables.csv: no Table II cell {key}@{slip}"));
            let paper_db = printed[0];
            println!(
                "{key:>9} at σ {slip:<5}: {snr:.6} dB, pinned {pinned:.6} (Δ {:+.1e}, tol {tol:e}); paper {:.2} (Δ {:+.3})",
                snr - pinned,
                paper_db,
                snr - paper_db
            );
            // NaN is a failure too
            if (snr - pinned).abs().is_nan() || (snr - pinned).abs() > tol {
                failures.push(format!("{key}@{slip}: {snr} dB, pinned {pinned} ± {tol}"));
            }
            // Shortest round-trip representation: the fmpy side compares to 1e-9 dB.
            lines.push_str(&format!("{design},{design_slip},{slip},{snr}\n"));
        }
    }
    std::fs::write(&record, lines).unwrap();
    println!("12 cells + 3 references in {:?}", t0.elapsed());
    assert!(
        failures.is_empty(),
        "cells off their pinned values (tests/pinned_cells.csv):\n{}",
        failures.join("\n")
    );
}
