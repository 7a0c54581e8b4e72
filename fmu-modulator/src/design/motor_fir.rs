//! `ntf_design = motor_fir`: the motor-aware FIR NTF ([`crate::fir`]) of order `fir_order`,
//! weighted by the motor admittance at `design_slip`, optionally with a zero pair at the
//! signal frequency (`fir_band_zero`).

use super::{check_slip, DesignContext, Ntf, NtfMethod};
use crate::fir;
use crate::md::{ntfdesign, vr};
use fmi_export::{StateReader, StateWriter};

/// The parameters `fir_order`, `design_slip` (tunable: a change between steps re-designs)
/// and `fir_band_zero` (and the shared `h_inf`, motor and, for the band zero,
/// `eval_frequency`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotorFir {
    pub fir_order: i32,
    pub design_slip: f64,
    /// Constrain NTF(e^{jω₀}) = 0, ω₀ = 2π·eval_frequency/fs.
    pub fir_band_zero: bool,
}

impl NtfMethod for MotorFir {
    fn id(&self) -> i32 {
        ntfdesign::MOTOR_FIR
    }

    fn name(&self) -> &'static str {
        "motor_fir"
    }

    fn summary(&self) -> String {
        format!(
            "motor_fir: fir_order {}, design_slip {}, fir_band_zero {}",
            self.fir_order, self.design_slip, self.fir_band_zero
        )
    }

    fn get_real(&self, r: u32) -> Option<f64> {
        (r == vr::DESIGN_SLIP).then_some(self.design_slip)
    }

    fn set_real(&mut self, r: u32, x: f64) -> bool {
        match r {
            vr::DESIGN_SLIP => self.design_slip = x,
            _ => return false,
        }
        true
    }

    fn get_integer(&self, r: u32) -> Option<i32> {
        (r == vr::FIR_ORDER).then_some(self.fir_order)
    }

    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match r {
            vr::FIR_ORDER => self.fir_order = x,
            _ => return false,
        }
        true
    }

    fn get_boolean(&self, r: u32) -> Option<bool> {
        (r == vr::FIR_BAND_ZERO).then_some(self.fir_band_zero)
    }

    fn set_boolean(&mut self, r: u32, x: bool) -> bool {
        match r {
            vr::FIR_BAND_ZERO => self.fir_band_zero = x,
            _ => return false,
        }
        true
    }

    /// The order's sign, the slip and the motor here; the order's upper bound, h_inf and the
    /// band zero's frequency in the design.
    fn validate(&self, ctx: &DesignContext) -> Result<(), String> {
        if self.fir_order < 1 {
            return Err(format!("fir_order: must be >= 1, got {}", self.fir_order));
        }
        check_slip("design_slip", self.design_slip)?;
        ctx.motor().map(|_| ())
    }

    fn design(&self, ctx: &DesignContext) -> Result<Ntf, String> {
        let weight = fir::fir_weight(&ctx.motor()?, self.design_slip, ctx.fs);
        let order = self.fir_order as usize;
        let b = if self.fir_band_zero {
            let w0 = 2.0 * std::f64::consts::PI * ctx.eval_frequency / ctx.fs;
            fir::synthesize_motor_fir_with_zero(&weight, order, ctx.h_inf, w0)?
        } else {
            fir::synthesize_motor_fir(&weight, order, ctx.h_inf)?
        };
        Ok(Ntf::from_fir(b))
    }

    fn write(&self, w: &mut StateWriter) {
        w.i32(self.fir_order);
        w.f64(self.design_slip);
        w.bool(self.fir_band_zero);
    }

    fn read(&mut self, r: &mut StateReader) -> Result<(), String> {
        (self.fir_order, self.design_slip, self.fir_band_zero) = (r.i32()?, r.f64()?, r.bool()?);
        Ok(())
    }
}
