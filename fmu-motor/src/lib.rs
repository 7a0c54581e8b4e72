//! InductionMotor FMU: the physics in [`physics`], the FMI model in [`fmu`]; the C ABI comes
//! from `fmi-export`.

pub mod fmu;
pub mod md;
pub mod physics;

fmi_export::export_fmi!(crate::fmu::InductionMotor);
