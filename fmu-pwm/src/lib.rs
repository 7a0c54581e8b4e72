//! PwmModulator FMU: the carrier PWM of one leg in [`pwm`] (no FMI), the FMI model in [`fmu`],
//! its variable table in [`md`]; the C ABI comes from `fmi-export`, with the feature
//! `fmi-exports`.

pub mod fmu;
pub mod md;
pub mod pwm;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::PwmModulator);
