//! Which shared library a C-ABI test loads for an FMU crate.

use crate::{library_dir, library_file_name};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The library of an FMU crate as built by `scripts/build-fmus`
/// ([`library_dir`]/[`library_file_name`]: `target/release/lib<crate>.so` natively): one library
/// per FMU, exporting both the FMI 2.0 and the FMI 3.0 functions with the package's feature
/// `fmi-exports` (a plain `cargo build` of the package writes a library without them there).
///
/// With `FMU_LIBRARY_FROM_TEST_BUILD=<profile>` (scripts/mutants sets `mutation`), the library
/// that the test build itself just linked is preferred where there is one: `cargo test
/// --profile <profile> -p <crate> --features <crate>/fmi-exports` writes the crate's cdylib, with
/// the exports, to `target/<profile>/deps/` (it does not copy it up), so a C-ABI test then loads
/// the code under test — a mutant's — not the library build-fmus left in `target/release/`.
pub fn release_library(crate_name: &str) -> PathBuf {
    let p = choose(
        crate_name,
        std::env::var_os("FMU_LIBRARY_FROM_TEST_BUILD").as_deref(),
        &target_dir(),
        &library_dir(),
    );
    assert!(
        p.exists(),
        "{} not found: run scripts/build-fmus first",
        p.display()
    );
    p
}

fn target_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("target")
}

/// `target/<profile>/deps/<library>` if `profile` is set (not empty) and that file exists,
/// else `<release_dir>/<library>`.
fn choose(crate_name: &str, profile: Option<&OsStr>, target: &Path, release_dir: &Path) -> PathBuf {
    let file = library_file_name(crate_name);
    if let Some(profile) = profile.filter(|p| !p.is_empty()) {
        let fresh = target.join(profile).join("deps").join(&file);
        if fresh.exists() {
            return fresh;
        }
    }
    release_dir.join(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_test_builds_library_is_preferred_where_it_exists() {
        let target = std::env::temp_dir().join(format!("fmi-import-choice-{}", std::process::id()));
        let release = target.join("release");
        let deps = target.join("mutation").join("deps");
        std::fs::create_dir_all(&deps).unwrap();
        let file = library_file_name("fmu_x");
        let fresh = deps.join(&file);
        std::fs::write(&fresh, b"").unwrap();
        let profile = Some(OsStr::new("mutation"));
        assert_eq!(choose("fmu_x", profile, &target, &release), fresh);
        // unset, empty, or a profile without that library: the release directory's
        assert_eq!(
            choose("fmu_x", None, &target, &release),
            release.join(&file)
        );
        assert_eq!(
            choose("fmu_x", Some(OsStr::new("")), &target, &release),
            release.join(&file)
        );
        assert_eq!(
            choose("fmu_y", profile, &target, &release),
            release.join(library_file_name("fmu_y"))
        );
        std::fs::remove_dir_all(&target).unwrap();
    }

    #[test]
    fn the_library_is_the_built_one_of_the_workspace() {
        // the workspace's target/ (beside its Cargo.toml), and an FMU's library that is there
        // after scripts/build-fmus (which every C-ABI test needs)
        assert!(target_dir().ends_with("target"));
        assert!(target_dir().parent().unwrap().join("Cargo.toml").is_file());
        let p = release_library("fmu_pwm");
        assert!(
            p.is_file() && p.ends_with(library_file_name("fmu_pwm")),
            "{}",
            p.display()
        );
    }
}
