//! A panic inside an FMU library never crosses the C ABI: `panicking-fmu` (the export layer
//! around a model whose every step panics, built for each platform like the FMUs) answers the
//! step with an error status and a log message naming the panic and where it happened, prints
//! nothing to standard error (the system simulator's console), refuses what the Error state
//! refuses, and frees cleanly; the process goes on. scripts/test-platforms runs this under
//! Wine and qemu-user too, where the unwinder is the target's (SEH tables on Windows x64).

mod common;

use common::capture_stderr;
use fmi_import::{AnyLibrary, ERROR, OK, VERSIONS};
use fmu_source::md;

#[test]
fn a_panic_in_the_step_becomes_an_error_status_and_a_log_message() {
    let path = fmi_import::library_dir().join(fmi_import::library_file_name("panicking_fmu"));
    assert!(
        path.exists(),
        "{} not found: cargo build --release -p panicking-fmu (scripts/test does)",
        path.display()
    );
    for version in VERSIONS {
        for round in 0..3 {
            let lib = AnyLibrary::load(version, &path).unwrap();
            let (inst, log) = lib.instantiate("panics", md::GUID, false);
            let inst = inst.expect("instance");
            inst.initialize();
            let (status, stderr) = capture_stderr(|| inst.do_step(0.0, 1e-3));
            assert_eq!(status, ERROR, "{version:?}");
            assert_eq!(
                stderr, "",
                "{version:?}: the panic printed to standard error"
            );
            let messages: Vec<String> = log
                .lock()
                .unwrap()
                .iter()
                .map(|e| e.message.clone())
                .collect();
            let step = inst.fname("fmi2DoStep");
            assert!(
                messages.iter().any(|m| m.contains(&format!(
                    "{step}: internal error: deliberate panic in the step from t = 0 over 0.001 s \
                     (at conformance/panicking-fmu/src/lib.rs:"
                ))),
                "{version:?} round {round}: {messages:?}"
            );
            // The Error state: a further step is refused without running the model again.
            assert_eq!(inst.do_step(1e-3, 1e-3), ERROR);
            assert_eq!(
                log.lock()
                    .unwrap()
                    .iter()
                    .filter(|e| e.message.contains("deliberate panic"))
                    .count(),
                1
            );
            drop(inst); // fmi2FreeInstance / fmi3FreeInstance after the panic
        }
    }
    // Still here, and a real FMU works beside it.
    let source = AnyLibrary::load(VERSIONS[0], &fmi_import::release_library("fmu_source")).unwrap();
    let (inst, _) = source.instantiate("after", md::GUID, false);
    let inst = inst.unwrap();
    inst.initialize();
    assert_eq!(inst.do_step(0.0, 1e-3), OK);
}
