//! DeltaSigmaModulator FMU.
