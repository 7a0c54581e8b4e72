//! `ntf_design = delsig`: DELSIG's synthesizeNTF(order, osr, opt, h_inf, 0) ([`crate::delsig`]).

use super::{DesignContext, Ntf, NtfMethod};
use crate::md::{ntfdesign, vr};
use fmi_export::{StateReader, StateWriter};

/// The parameters `order`, `osr` and `opt` (and the shared `h_inf`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Delsig {
    pub order: i32,
    pub osr: f64,
    pub opt: i32,
}

impl NtfMethod for Delsig {
    fn id(&self) -> i32 {
        ntfdesign::DELSIG
    }

    fn name(&self) -> &'static str {
        "delsig"
    }

    fn summary(&self) -> String {
        format!(
            "delsig: order {}, osr {}, opt {}",
            self.order, self.osr, self.opt
        )
    }

    fn get_real(&self, r: u32) -> Option<f64> {
        (r == vr::OSR).then_some(self.osr)
    }

    fn set_real(&mut self, r: u32, x: f64) -> bool {
        match r {
            vr::OSR => self.osr = x,
            _ => return false,
        }
        true
    }

    fn get_integer(&self, r: u32) -> Option<i32> {
        match r {
            vr::ORDER => Some(self.order),
            vr::OPT => Some(self.opt),
            _ => None,
        }
    }

    fn set_integer(&mut self, r: u32, x: i32) -> bool {
        match r {
            vr::ORDER => self.order = x,
            vr::OPT => self.opt = x,
            _ => return false,
        }
        true
    }

    /// The order's sign here (it becomes an unsigned order); the rest in synthesizeNTF.
    fn validate(&self, _ctx: &DesignContext) -> Result<(), String> {
        if self.order < 1 {
            return Err(format!("order: must be >= 1, got {}", self.order));
        }
        Ok(())
    }

    fn design(&self, ctx: &DesignContext) -> Result<Ntf, String> {
        let zpk =
            crate::delsig::synthesize_ntf(self.order as usize, self.osr, self.opt, ctx.h_inf, 0.0)?;
        Ok(Ntf::from_zpk(&zpk))
    }

    fn write(&self, w: &mut StateWriter) {
        w.i32(self.order);
        w.f64(self.osr);
        w.i32(self.opt);
    }

    fn read(&mut self, r: &mut StateReader) -> Result<(), String> {
        (self.order, self.osr, self.opt) = (r.i32()?, r.f64()?, r.i32()?);
        Ok(())
    }
}
