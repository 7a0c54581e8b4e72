//! Delta-sigma modulation as pure functions and plain types, with no FMI and no value
//! references: [`tf`] (transfer-function helpers), [`delsig`] (DELSIG's synthesizeNTF),
//! [`fir`] (the motor-aware FIR NTF: SOCP exchange + Newton polish, certified), [`noise`]
//! (exact noise gain, peak gain, SNR prediction), [`ntf`] (a designed NTF and its JSON),
//! [`design`] (the design methods over typed [`design::DesignInputs`]), [`modulator`] (the
//! error-feedback loop), [`run`] (a run of ticks with its statistics), [`vector`] (the three-phase
//! hexagonal loop: one quantizer of 8 switching states; [`vector_run`] its runs of ticks), [`clock`] (which clock ticks a communication step holds) and
//! [`leg`] (one switching leg's level, switch counts, recent rate and overload watch).
pub mod clock;
pub mod delsig;
pub mod design;
pub mod fir;
mod gauss;
pub mod leg;
pub mod modulator;
mod nelder_mead;
pub mod noise;
pub mod ntf;
pub mod run;
pub mod tf;
pub mod vector;
pub mod vector_run;

pub use design::{DesignContext, DesignInputs, Method};
pub use ntf::{impulse_l1_norm, Ntf, MAX_NTF_ORDER};
