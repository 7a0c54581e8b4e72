//! DeltaSigmaModulator FMU: the FMI binding of the `deltasigma` library. The model is [`fmu`]
//! (the error-feedback loop, its clock and its statistics over communication steps), the
//! design parameters by value reference [`design`], the variable table [`md`]; the C ABI comes
//! from `fmi-export`, with the feature `fmi-exports`.
pub mod design;
pub mod fmu;
pub mod md;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::DeltaSigmaModulator);
