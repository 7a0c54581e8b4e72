//! What the test programs that load FMU libraries learn from their environment, set by the
//! scripts that run them elsewhere than natively (beside [`crate::library_dir`]'s
//! `FMU_LIBRARY_DIR`): bounds that measure the machine scale or step aside, work that only
//! exists to run long shrinks. Never the checks themselves.

/// `CONFORMANCE_TIME_SCALE` (1 if unset): scripts/test-platforms sets 30 under qemu-user, which
/// runs the aarch64 design searches about 22 times slower; a time bound is multiplied by it.
pub fn time_scale() -> u32 {
    std::env::var("CONFORMANCE_TIME_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

/// True when running under qemu-user (scripts/test-platforms sets CONFORMANCE_EMULATED for the
/// aarch64 run): the process's resident set is then mostly the emulator's translated code,
/// which grows with every library loaded anew, so a bound on it measures qemu, not the FMU.
pub fn under_qemu() -> bool {
    std::env::var_os("CONFORMANCE_EMULATED").is_some_and(|v| v == "qemu")
}

/// True when running under valgrind (scripts/valgrind sets CONFORMANCE_VALGRIND): tests that
/// exist only to bound time or to run long then shrink their work, never their checks.
pub fn under_valgrind() -> bool {
    std::env::var_os("CONFORMANCE_VALGRIND").is_some()
}
