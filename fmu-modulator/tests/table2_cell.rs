//! One cell of the paper's Table II by co-simulating the two release libraries through the C
//! ABI (Gauss-Seidel, h = 10 µs, 1.2 s, SNR of i_a_avg over [0.2, 1.2) s; SPEC §5).

use fmi_import::{Instance, Library, OK};
use fmu_modulator::fmu as modulator;
use fmu_motor::fmu as motor;

fn linearized_motor<'a>(lib: &'a Library, name: &str, slip: f64) -> Instance<'a> {
    let (m, _) = lib.instantiate(name, motor::GUID, false);
    let m = m.expect("motor instance");
    assert_eq!(m.set_integer(&[motor::vr::MODEL], &[motor::motormodel::LINEARIZED]), OK);
    assert_eq!(m.set_real(&[motor::vr::SLIP], &[slip]), OK);
    m.initialize();
    m
}

/// SNR in dB of the motor current with the modulator against the ideal drive.
fn table2_cell(modulator_lib: &Library, motor_lib: &Library, design: i32, design_slip: f64, slip: f64) -> f64 {
    let (dsm, _) = modulator_lib.instantiate("dsm", modulator::GUID, false);
    let dsm = dsm.expect("modulator instance");
    assert_eq!(dsm.set_integer(&[modulator::vr::NTF_DESIGN], &[design]), OK);
    assert_eq!(dsm.set_real(&[modulator::vr::DESIGN_SLIP], &[design_slip]), OK);
    dsm.initialize();
    let fed = linearized_motor(motor_lib, "fed", slip);
    let ideal = linearized_motor(motor_lib, "ideal", slip);
    let h = 1e-5;
    let n = 120_000;
    let (mut signal, mut noise) = (0.0, 0.0);
    for k in 0..n {
        let t = k as f64 * h;
        let v_ref = 190.0 * (2.0 * std::f64::consts::PI * 50.0 * t).sin();
        dsm.set_real(&[modulator::vr::V_REF], &[v_ref]);
        assert_eq!(dsm.do_step(t, h), OK);
        let v = dsm.real(modulator::vr::V_OUT);
        fed.set_real(&[motor::vr::V_A], &[v]);
        ideal.set_real(&[motor::vr::V_A], &[v_ref]);
        assert_eq!(fed.do_step(t, h), OK);
        assert_eq!(ideal.do_step(t, h), OK);
        if k >= 20_000 {
            let (i, i_ref) = (fed.real(motor::vr::I_A_AVG), ideal.real(motor::vr::I_A_AVG));
            signal += i_ref * i_ref;
            noise += (i - i_ref) * (i - i_ref);
        }
    }
    10.0 * (signal / noise).log10()
}

#[test]
fn table2_cells_through_the_c_abi() {
    let modulator_lib = Library::load(&fmi_import::release_library("fmu_modulator")).unwrap();
    let motor_lib = Library::load(&fmi_import::release_library("fmu_motor")).unwrap();
    // (design, design_slip, slip, paper's Table II value)
    let cells = [(1, 0.2, 0.043, 25.87), (2, 0.6, 0.2, 33.01)];
    // Recorded for tests/test_study.py, which checks the fmpy co-simulation agrees (0.05 dB).
    let record = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/table2_cells_rust_importer.csv");
    let mut lines = String::from("ntf_design,design_slip,slip,snr_db\n");
    for (design, design_slip, slip, paper) in cells {
        let t0 = std::time::Instant::now();
        let snr = table2_cell(&modulator_lib, &motor_lib, design, design_slip, slip);
        println!("design {design} (σ_d {design_slip}) at σ {slip}: {snr:.3} dB (paper {paper}), {:?}", t0.elapsed());
        assert!((snr - paper).abs() < 0.6, "{snr} vs {paper}");
        lines.push_str(&format!("{design},{design_slip},{slip},{snr:.9}\n"));
    }
    std::fs::write(&record, lines).unwrap();
}
