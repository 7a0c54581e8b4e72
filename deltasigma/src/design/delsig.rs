//! DELSIG's synthesizeNTF(order, osr, opt, h_inf, 0) ([`crate::delsig`]).

use super::DesignContext;
use crate::ntf::Ntf;

/// The parameters `order`, `osr` and `opt` (and the shared `h_inf`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Delsig {
    pub order: i32,
    pub osr: f64,
    pub opt: i32,
}

impl Delsig {
    pub fn summary(&self) -> String {
        format!(
            "delsig: order {}, osr {}, opt {}",
            self.order, self.osr, self.opt
        )
    }

    /// The order's sign here (it becomes an unsigned order); the rest in synthesizeNTF.
    pub fn validate(&self, _ctx: &DesignContext) -> Result<(), String> {
        if self.order < 1 {
            return Err(format!("order: must be >= 1, got {}", self.order));
        }
        Ok(())
    }

    pub fn design(&self, ctx: &DesignContext) -> Result<Ntf, String> {
        let zpk =
            crate::delsig::synthesize_ntf(self.order as usize, self.osr, self.opt, ctx.h_inf, 0.0)?;
        Ok(Ntf::from_zpk(&zpk))
    }
}
