//! A model with ThreePhaseSource's variables and GUID whose every step panics, exported through
//! the same layer as the real FMUs (`fmi_export::export_fmi!`), so that the conformance suite
//! (tests/panics.rs) can check the layer's `catch_unwind` inside a real shared library on each
//! platform: the panic unwinds to the layer's guard inside the library and comes out as an
//! error status and a log message. Never packaged.

use fmi_export::{CoSimModel, Context, StateReader, StateWriter};
use fmu_source::md;

pub struct PanickingModel;

impl CoSimModel for PanickingModel {
    const MODEL_IDENTIFIER: &'static str = "PanickingModel";
    const GUID: &'static str = md::GUID;
    const VARIABLES: &'static [fmi_export::Variable] = md::VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] = md::LOG_CATEGORIES;

    fn new() -> Self {
        PanickingModel
    }

    fn calculate(&mut self, _ctx: &Context) -> Result<(), String> {
        Ok(())
    }

    /// A panic with a formatted message (a `String` payload) at each step.
    fn do_step(&mut self, _ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        panic!("deliberate panic in the step from t = {t} over {h} s");
    }

    fn save_state(&self, _w: &mut StateWriter) {}

    fn load_state(&mut self, _r: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

fmi_export::export_fmi!(PanickingModel);
