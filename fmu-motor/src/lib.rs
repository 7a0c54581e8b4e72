//! InductionMotor FMU.
