//! Test-only crate. Everything is in `tests/`: integration tests that load the release
//! libraries of both FMUs with `dlopen` and call their `fmi2*` functions, as a master would
//! (and as a misbehaving one would). `scripts/valgrind` runs a subset under memcheck.
