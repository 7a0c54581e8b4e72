//! The model's part of an FMU state, as a hostile importer could hand it over: each field
//! that would leave the leg or the carrier unusable is refused on its own.

use super::PwmModulator;
use fmi_export::{CoSimModel, StateReader, StateWriter};

/// The fields in save_state's order: the leg (high, half-period, sample, switches, fresh),
/// the time since the start, the carrier's frequency and its anchor (τ₀, y₀) if retuned.
fn state(sample: f64, elapsed: f64, frequency: f64, anchor: Option<(f64, f64)>) -> Vec<u8> {
    let mut w = StateWriter::default();
    w.bool(true);
    w.u64(3);
    w.f64(sample);
    w.u64(7);
    w.bool(false);
    w.f64(elapsed);
    w.f64(frequency);
    match anchor {
        None => w.bool(false),
        Some((tau0, y0)) => {
            w.bool(true);
            w.f64(tau0);
            w.f64(y0);
        }
    }
    w.into_bytes()
}

fn load(bytes: &[u8]) -> Result<(), String> {
    PwmModulator::new().load_state(&mut StateReader::new(bytes))
}

#[test]
fn a_sound_state_loads_and_saves_back_to_the_same_bytes() {
    let bytes = state(-0.25, 1e-3, 5000.0, Some((5e-4, 3.5)));
    let mut m = PwmModulator::new();
    m.load_state(&mut StateReader::new(&bytes)).unwrap();
    let mut w = StateWriter::default();
    m.save_state(&mut w);
    assert_eq!(w.into_bytes(), bytes);
    assert_eq!(load(&state(1.0, 0.0, 5000.0, None)), Ok(()));
}

#[test]
fn each_corrupt_field_is_refused_alone() {
    let cases = [
        (state(1.5, 1e-3, 5000.0, None), "the leg's sample or time"),
        (
            state(f64::NAN, 1e-3, 5000.0, None),
            "the leg's sample or time",
        ),
        (
            state(0.0, f64::INFINITY, 5000.0, None),
            "the leg's sample or time",
        ),
        (state(0.0, 1e-3, f64::NAN, None), "the carrier in force"),
        (
            state(0.0, 1e-3, 5000.0, Some((f64::NAN, 1.0))),
            "the carrier in force",
        ),
        (
            state(0.0, 1e-3, 5000.0, Some((0.0, f64::INFINITY))),
            "the carrier in force",
        ),
    ];
    for (bytes, what) in cases {
        let e = load(&bytes).unwrap_err();
        assert!(e.contains("FMU state corrupt") && e.contains(what), "{e}");
    }
}
