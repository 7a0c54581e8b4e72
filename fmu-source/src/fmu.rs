//! The ThreePhaseSource as an FMI co-simulation model: the variables of
//! `modelDescription/ThreePhaseSource.xml` mapped onto [`crate::waveform`].
//!
//! Output timing follows FMI: after initialization the outputs are the values at t_start,
//! after `fmi2DoStep(t, h)` the values at t + h. They are evaluated from the communication
//! point the master passes, never from a time accumulated here, so a master's rounding of
//! `t += h` cannot make the source drift from the time the other FMUs are told.

use crate::waveform::Waveform;
use fmi_export::{CoSimModel, Context, StateReader, StateWriter};

use crate::md::{self, vr};

pub struct ThreePhaseSource {
    waveform: Waveform,
    /// [v_a, v_b, v_c] at the current communication point; `v_ref` is `v_abc[0]`.
    v_abc: [f64; 3],
}

impl ThreePhaseSource {
    /// Sets the outputs to their values at τ = t − t_start. Fails, leaving them as they
    /// were, if a value is not finite: validated parameters keep A(τ) finite, but f·τ
    /// overflows for absurd times (t + h near f64::MAX) and the cosine is then NaN.
    fn evaluate(&mut self, tau: f64) -> Result<(), String> {
        let v = self.waveform.voltages(tau);
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "the voltages at t - t_start = {tau} s are not finite (frequency * time overflows)"
            ));
        }
        self.v_abc = v;
        Ok(())
    }
}

impl CoSimModel for ThreePhaseSource {
    const MODEL_IDENTIFIER: &'static str = md::MODEL_IDENTIFIER;
    const GUID: &'static str = md::GUID;
    const VARIABLES: &'static [fmi_export::Variable] = md::VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] = md::LOG_CATEGORIES;

    /// Zeros: the layer applies the XML's start values right after, so they are written once.
    fn new() -> Self {
        ThreePhaseSource {
            waveform: Waveform {
                amplitude: 0.0,
                frequency: 0.0,
                phase: 0.0,
                ramp_time: 0.0,
            },
            v_abc: [0.0; 3],
        }
    }

    fn get_real(&self, r: u32) -> f64 {
        let w = &self.waveform;
        match r {
            vr::AMPLITUDE => w.amplitude,
            vr::FREQUENCY => w.frequency,
            vr::PHASE => w.phase,
            vr::RAMP_TIME => w.ramp_time,
            vr::V_A | vr::V_REF => self.v_abc[0],
            vr::V_B => self.v_abc[1],
            vr::V_C => self.v_abc[2],
            _ => f64::NAN,
        }
    }

    fn set_real(&mut self, r: u32, x: f64) {
        let w = &mut self.waveform;
        match r {
            vr::AMPLITUDE => w.amplitude = x,
            vr::FREQUENCY => w.frequency = x,
            vr::PHASE => w.phase = x,
            vr::RAMP_TIME => w.ramp_time = x,
            vr::V_A => self.v_abc[0] = x,
            vr::V_B => self.v_abc[1] = x,
            vr::V_C => self.v_abc[2] = x,
            _ => {} // v_ref is v_a
        }
    }

    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        self.waveform.validate()?;
        // the values at t_start: τ = 0
        self.evaluate(0.0)?;
        let w = &self.waveform;
        ctx.info(&format!(
            "{} V, {} Hz, phase {} rad, {}",
            w.amplitude,
            w.frequency,
            w.phase,
            if w.ramp_time > 0.0 {
                format!("linear soft start over {} s", w.ramp_time)
            } else {
                "no soft start".to_string()
            }
        ));
        Ok(())
    }

    fn do_step(&mut self, ctx: &Context, t: f64, h: f64) -> Result<(), String> {
        self.evaluate((t + h) - ctx.start_time)
    }

    /// Nothing to write: the outputs are a function of the parameters and of the last
    /// communication point, and the layer saves both (every variable's value, and its time).
    fn save_state(&self, _w: &mut StateWriter) {}

    fn load_state(&mut self, _r: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}
