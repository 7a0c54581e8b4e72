//! The FMI binding of the `deltasigma` library's NTF design, shared by both ΔΣ FMUs (the
//! per-leg `DeltaSigmaModulator` and the `VectorDeltaSigmaModulator`): [`design`] binds every
//! design parameter by value reference and gives the FMU-state form of a design and the
//! step check; [`md`] holds the value references, those of the per-leg FMU's description.
pub mod design;
pub mod md;
