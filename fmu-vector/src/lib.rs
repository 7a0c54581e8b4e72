//! VectorDeltaSigmaModulator FMU: the FMI binding of `deltasigma::vector` (the three legs of a
//! two-level inverter as one quantizer of 8 switching states). The model is [`fmu`], the
//! variable table [`md`]; the NTF design parameters are bound by the per-leg FMU's
//! `deltasigma_fmi::design` at the same value references; the C ABI comes from `fmi-export`,
//! with the feature `fmi-exports`.
pub mod fmu;
pub mod md;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::VectorDeltaSigmaModulator);
