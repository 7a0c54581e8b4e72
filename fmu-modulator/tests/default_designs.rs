//! The default designs stay bit-identical: DELSIG order 4, OSR 1000, h_inf 1.5 and the FIR
//! design of order 8 at design_slip 0.043, 0.2 and 0.6, with and without `fir_band_zero`,
//! give the `ntf` JSON string and the `predicted_snr_db` (to the bit) recorded in
//! `tests/default_designs.txt`. That file was written by the build of the commit before the
//! design check against h_inf (issue 21) with `DEFAULT_DESIGNS_WRITE=1`, and rewritten when the
//! refinement of |B|'s maxima became an exact Newton iteration (two band-zero designs moved by
//! one ulp: |Δb| ≤ 2.2e-16, one prediction by one ulp); a change that moves a default design,
//! or the prediction the pinned cells rest on, fails here.

use fmi_import::{Library, OK};
use fmu_modulator::md::{ntfdesign, vr, GUID};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/default_designs.txt");

/// (name, FIR design slip and band zero; None: DELSIG at its defaults).
const CASES: [(&str, Option<(f64, bool)>); 7] = [
    ("delsig", None),
    ("fir 0.043", Some((0.043, false))),
    ("fir 0.2", Some((0.2, false))),
    ("fir 0.6", Some((0.6, false))),
    ("fir 0.043 band zero", Some((0.043, true))),
    ("fir 0.2 band zero", Some((0.2, true))),
    ("fir 0.6 band zero", Some((0.6, true))),
];

/// One line per case: `name<TAB>predicted_snr_db as hex bits<TAB>ntf`.
fn lines(lib: &Library) -> Vec<String> {
    CASES
        .iter()
        .map(|&(name, fir)| {
            let (m, _) = lib.instantiate("dsm", GUID, false);
            let m = m.unwrap();
            if let Some((slip, band_zero)) = fir {
                assert_eq!(
                    m.set_integer(&[vr::NTF_DESIGN], &[ntfdesign::MOTOR_FIR]),
                    OK
                );
                assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[slip]), OK);
                assert_eq!(m.set_boolean(&[vr::FIR_BAND_ZERO], &[band_zero]), OK);
            }
            assert_eq!(m.setup(0.0), OK);
            assert_eq!(m.enter_init(), OK);
            assert_eq!(
                m.exit_init(),
                OK,
                "{name}: a default design is delivered as is"
            );
            let ntf = m.get_string(&[vr::NTF]).unwrap().remove(0);
            let snr = m.get_real(&[vr::PREDICTED_SNR_DB]).unwrap()[0];
            format!("{name}\t{:016x}\t{ntf}", snr.to_bits())
        })
        .collect()
}

#[test]
fn the_default_designs_are_bit_identical_to_the_recorded_ones() {
    let path = std::env::var("DEFAULT_DESIGNS_LIB")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| fmi_import::release_library("fmu_modulator"));
    let lib = Library::load(&path).unwrap();
    let got = lines(&lib);
    if std::env::var_os("DEFAULT_DESIGNS_WRITE").is_some() {
        std::fs::write(GOLDEN, got.join("\n") + "\n").unwrap();
        return;
    }
    let want = std::fs::read_to_string(GOLDEN).unwrap();
    let want: Vec<&str> = want.lines().collect();
    assert_eq!(want.len(), CASES.len());
    for (g, w) in got.iter().zip(want) {
        assert_eq!(g, w, "a default design moved");
    }
}
