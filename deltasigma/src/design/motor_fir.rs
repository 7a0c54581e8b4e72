//! The motor-aware FIR NTF ([`crate::fir`]) of order `fir_order`, weighted by the motor
//! admittance at `design_slip`, optionally with a zero pair at the signal frequency
//! (`fir_band_zero`).

use super::{check_slip, DesignContext};
use crate::fir;
use crate::ntf::Ntf;

/// The parameters `fir_order`, `design_slip` and `fir_band_zero` (and the shared `h_inf`,
/// motor and, for the band zero, `eval_frequency`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotorFir {
    pub fir_order: i32,
    pub design_slip: f64,
    /// Constrain NTF(e^{jω₀}) = 0, ω₀ = 2π·eval_frequency/fs.
    pub fir_band_zero: bool,
}

impl MotorFir {
    pub fn summary(&self) -> String {
        format!(
            "motor_fir: fir_order {}, design_slip {}, fir_band_zero {}",
            self.fir_order, self.design_slip, self.fir_band_zero
        )
    }

    /// The order's sign, the slip and the motor here; the order's upper bound, h_inf and the
    /// band zero's frequency in the design.
    pub fn validate(&self, ctx: &DesignContext) -> Result<(), String> {
        if self.fir_order < 1 {
            return Err(format!("fir_order: must be >= 1, got {}", self.fir_order));
        }
        check_slip("design_slip", self.design_slip)?;
        ctx.motor().map(|_| ())
    }

    pub fn design(&self, ctx: &DesignContext) -> Result<Ntf, String> {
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
}
