//! The user's coefficients or zeros and poles, `ntf_custom` ([`Ntf::parse_custom`]).

use crate::ntf::Ntf;

/// The parameter `ntf_custom`, JSON.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Custom {
    pub ntf_custom: String,
}

impl Custom {
    pub fn summary(&self) -> String {
        format!("custom: ntf_custom {}", self.ntf_custom)
    }

    /// Parsing the JSON is the design, and validates it.
    pub fn design(&self) -> Result<Ntf, String> {
        Ntf::parse_custom(&self.ntf_custom).map_err(|e| format!("ntf_custom: {e}"))
    }
}
