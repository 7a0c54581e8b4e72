//! ThreePhaseSource FMU: the waveform math in [`waveform`], the FMI model in [`fmu`]; the C
//! ABI comes from `fmi-export`.

pub mod fmu;
pub mod md;
pub mod waveform;

fmi_export::export_fmi!(crate::fmu::ThreePhaseSource);
