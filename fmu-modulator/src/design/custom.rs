//! `ntf_design = custom`: the user's coefficients or zeros and poles, `ntf_custom`
//! ([`Ntf::parse_custom`]).

use super::{DesignContext, Ntf, NtfMethod};
use crate::md::{ntfdesign, vr};
use fmi_export::{StateReader, StateWriter};

/// The parameter `ntf_custom`, JSON.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Custom {
    pub ntf_custom: String,
}

impl NtfMethod for Custom {
    fn id(&self) -> i32 {
        ntfdesign::CUSTOM
    }

    fn name(&self) -> &'static str {
        "custom"
    }

    fn summary(&self) -> String {
        format!("custom: ntf_custom {}", self.ntf_custom)
    }

    fn get_string(&self, r: u32) -> Option<String> {
        (r == vr::NTF_CUSTOM).then(|| self.ntf_custom.clone())
    }

    fn set_string(&mut self, r: u32, x: &str) -> bool {
        match r {
            vr::NTF_CUSTOM => self.ntf_custom = x.to_owned(),
            _ => return false,
        }
        true
    }

    /// Nothing to check ahead: parsing the JSON is the design, and validates it.
    fn validate(&self, _ctx: &DesignContext) -> Result<(), String> {
        Ok(())
    }

    fn design(&self, _ctx: &DesignContext) -> Result<Ntf, String> {
        Ntf::parse_custom(&self.ntf_custom).map_err(|e| format!("ntf_custom: {e}"))
    }

    fn write(&self, w: &mut StateWriter) {
        w.str(&self.ntf_custom);
    }

    fn read(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.ntf_custom = r.str()?;
        Ok(())
    }
}
