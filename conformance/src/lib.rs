//! Test-only crate. Everything is in `tests/`: integration tests that load the release
//! libraries of the FMUs with `dlopen` and call their `fmi2*` and `fmi3*` functions, as a
//! master would (and as a misbehaving one would). misuse (every function in every state),
//! fmu_state and logging run against both versions; `scripts/valgrind` runs a subset under
//! memcheck. One program, `src/bin/platform_figures.rs`: the figures (Table II cells, designed
//! NTFs, a three-phase run, the cross-check replays) that `scripts/test-platforms` compares
//! across the platforms the FMUs ship for.
