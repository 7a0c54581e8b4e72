//! ThreePhaseSource FMU: the waveform math in [`waveform`], the injected zero sequence in
//! [`zero_sequence`], the FMI model in [`fmu`], its
//! variable table in [`md`]; the C ABI comes from `fmi-export`, with the feature `fmi-exports`.

pub mod fmu;
pub mod md;
pub mod waveform;
pub mod zero_sequence;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::ThreePhaseSource);
