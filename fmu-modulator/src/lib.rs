//! DeltaSigmaModulator FMU. Pure DSP: [`tf`] (transfer-function helpers), [`delsig`]
//! (DELSIG's synthesizeNTF), [`fir`] (the motor-aware FIR NTF: SOCP exchange + Newton polish,
//! certified; the KYP SDP only in the tests of `fir-sdp-crosscheck/`), [`noise`] (exact noise
//! gain, peak gain, SNR prediction), [`design`] (the NTF the FMU reports, and the design
//! methods `ntf_design` selects), [`modulator`] (the error-feedback loop). The FMI model is
//! [`fmu`], its variable table [`md`]; the C ABI comes from `fmi-export`, with the feature `fmi-exports`.
pub mod delsig;
pub mod design;
pub mod fir;
pub mod fmu;
pub mod md;
pub mod modulator;
pub mod noise;
pub mod tf;

#[cfg(feature = "fmi-exports")]
fmi_export::export_fmi!(crate::fmu::DeltaSigmaModulator);
