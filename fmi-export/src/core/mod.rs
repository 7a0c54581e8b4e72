//! The version-neutral core: everything a model sees and everything about the calling
//! sequence, with no C types.
//!
//! - [`machine`]: phases, operations, and the table of the calls allowed in each phase;
//! - [`instance`]: one instance (state machine transitions, variable rules, start values,
//!   calculate/tune/step, FMU state as bytes);
//! - [`model_exchange`]: the Model Exchange calls of an instance (time, states, modes);
//! - [`derivatives`]: directional and adjoint derivatives from the model's Jacobian entries;
//! - [`logger`]: categories and `SetDebugLogging`; the adapter supplies the sink;
//! - [`state`]: the versioned, checksummed FMU state envelope.
//!
//! Its unit tests (`tests.rs`) drive a small model through every operation in every phase of
//! both versions without building a shared library.

pub mod derivatives;
pub mod instance;
pub mod logger;
pub mod machine;
pub mod model_exchange;
pub mod state;

pub use instance::{independent_value_reference, independent_variable, Instance, Status};
pub use logger::{Logger, Sink};
pub use machine::{FmiVersion, Interface, Op, Phase, Phases, StatusFn};
pub use model_exchange::EventInfo;

#[cfg(test)]
mod test_support;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_declarations;
#[cfg(test)]
mod tests_me;
#[cfg(test)]
mod tests_states;
