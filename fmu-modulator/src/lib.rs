//! DeltaSigmaModulator FMU: the FMI binding of the `deltasigma` library. The model is [`fmu`]
//! (the error-feedback loop, its clock and its statistics over communication steps), the
//! variable table [`md`]; the design parameters are bound by value reference in
//! `deltasigma_fmi::design` (shared with the vector modulator); the C ABI comes from
//! `fmi-export`, with the feature `fmi-exports`.
pub mod fmu;
pub mod md;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::DeltaSigmaModulator);
