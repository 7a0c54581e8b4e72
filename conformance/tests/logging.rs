//! Logging, through FMI 2.0 and FMI 3.0: messages with `%` reach the master verbatim (FMI 2.0:
//! the FMU passes them as the argument of a "%s" format to the variadic logger, never as the
//! format, checked with a C-formatting logger; FMI 3.0: the non-variadic logMessage gets the
//! message as it is), and the categories of fmi*SetDebugLogging are honoured.

mod common;

use common::*;
use fmi_import::{Log, ERROR, OK, WARNING};
use std::os::raw::c_char;
use std::ptr::null;

const PERCENT: &str = "%s%n%d%x%p%%";

#[test]
fn messages_with_percent_signs_reach_a_c_formatting_logger_verbatim() {
    for kind in kinds() {
        let lib = kind.load();
        // Refused at fmi2Instantiate: the GUID is quoted in the error.
        let log = CLog::default();
        let cb = c_callbacks(&log);
        let bad_guid = format!("{{{PERCENT}}}");
        assert!(instantiate_raw(&lib, Some("%d%s"), 1, Some(&bad_guid), &cb).is_null());
        {
            let log = log.lock().unwrap();
            let expected = format!(
                "fmi2Instantiate: GUID \"{bad_guid}\" does not match this FMU's {}",
                kind.guid()
            );
            assert!(
                log.iter().any(|(s, m)| *s == ERROR && *m == expected),
                "{kind:?}: {log:?}\nexpected {expected:?}"
            );
        }
        // A live instance: an unknown log category is quoted in the error.
        let c = instantiate_raw(&lib, Some("%n%n%n"), 1, Some(kind.guid()), &cb);
        assert!(!c.is_null());
        let cat = std::ffi::CString::new(PERCENT).unwrap();
        let cats = [cat.as_ptr()];
        // SAFETY: live instance; one NUL-terminated category.
        let s = unsafe { (lib.f.set_debug_logging)(c, 1, 1, cats.as_ptr()) };
        assert_eq!(s, ERROR);
        {
            let log = log.lock().unwrap();
            let expected = format!("fmi2SetDebugLogging: unknown log category \"{PERCENT}\"; known: logStatusWarning, logStatusError, logInfo, logCalls");
            assert!(
                log.iter().any(|(s, m)| *s == ERROR && *m == expected),
                "{kind:?}: {log:?}"
            );
        }
        if kind == Kind::modulator() {
            // ntf_custom text in an error: the JSON parser's reason, formatted verbatim too.
            use fmu_modulator::md::{ntfdesign, vr};
            let custom =
                std::ffi::CString::new(format!("{{\"b\":[1,0],\"a\":[1,-2]}}{PERCENT}")).unwrap();
            let (r, i) = (vr::NTF_CUSTOM, vr::NTF_DESIGN);
            // SAFETY: live instance; arrays of one element.
            unsafe {
                assert_eq!((lib.f.set_integer)(c, &i, 1, &ntfdesign::CUSTOM), OK);
                assert_eq!((lib.f.set_string)(c, &r, 1, &custom.as_ptr()), OK);
                assert_eq!((lib.f.enter_initialization_mode)(c), OK);
                assert_eq!((lib.f.exit_initialization_mode)(c), ERROR);
            }
            let log = log.lock().unwrap();
            assert!(log.iter().any(|(s, m)| *s == ERROR && m.starts_with("fmi2ExitInitializationMode: ntf_custom: not valid JSON (trailing characters")), "{log:?}");
        }
        // SAFETY: live instance, freed once.
        unsafe { (lib.f.free_instance)(c) };
    }
}

#[test]
fn fmi3_messages_with_percent_signs_reach_the_log_message_callback_verbatim() {
    for kind in kinds() {
        let any = kind.load_as(FmiVersion::Fmi3);
        let lib = any.fmi3().unwrap();
        let log = CLog::default();
        let bad_token = format!("{{{PERCENT}}}");
        assert!(instantiate3_raw(lib, Some("%d%s"), Some(&bad_token), 0, 0, Some(&log)).is_null());
        {
            let log = log.lock().unwrap();
            let expected = format!("fmi3InstantiateCoSimulation: instantiationToken \"{bad_token}\" does not match this FMU's {}", kind.guid());
            assert!(
                log.iter().any(|(s, m)| *s == ERROR && *m == expected),
                "{kind:?}: {log:?}\nexpected {expected:?}"
            );
        }
        let c = instantiate3_raw(lib, Some("%n%n%n"), Some(kind.guid()), 0, 0, Some(&log));
        assert!(!c.is_null());
        let cat = std::ffi::CString::new(PERCENT).unwrap();
        let cats = [cat.as_ptr()];
        // SAFETY: live instance; one NUL-terminated category.
        assert_eq!(
            unsafe { (lib.f.set_debug_logging)(c, 1, 1, cats.as_ptr()) },
            ERROR
        );
        {
            let log = log.lock().unwrap();
            let expected = format!("fmi3SetDebugLogging: unknown log category \"{PERCENT}\"; known: logStatusWarning, logStatusError, logInfo, logCalls");
            assert!(
                log.iter().any(|(s, m)| *s == ERROR && *m == expected),
                "{kind:?}: {log:?}"
            );
        }
        if kind == Kind::modulator() {
            use fmu_modulator::md::{ntfdesign, vr};
            let custom =
                std::ffi::CString::new(format!("{{\"b\":[1,0],\"a\":[1,-2]}}{PERCENT}")).unwrap();
            let (r, i) = (vr::NTF_CUSTOM, vr::NTF_DESIGN);
            // SAFETY: live instance; arrays of one element.
            unsafe {
                assert_eq!((lib.f.set_int32)(c, &i, 1, &ntfdesign::CUSTOM, 1), OK);
                assert_eq!((lib.f.set_string)(c, &r, 1, &custom.as_ptr(), 1), OK);
                assert_eq!(
                    (lib.f.enter_initialization_mode)(c, 0, 0.0, 0.0, 0, 0.0),
                    OK
                );
                assert_eq!((lib.f.exit_initialization_mode)(c), ERROR);
            }
            let log = log.lock().unwrap();
            assert!(log.iter().any(|(s, m)| *s == ERROR && m.starts_with("fmi3ExitInitializationMode: ntf_custom: not valid JSON (trailing characters")), "{log:?}");
        }
        // SAFETY: live instance, freed once.
        unsafe { (lib.f.free_instance)(c) };
    }
}

fn count(log: &Log, category: &str) -> usize {
    log.lock()
        .unwrap()
        .iter()
        .filter(|e| e.category == category)
        .count()
}

#[test]
fn set_debug_logging_categories_are_honoured() {
    for (kind, v) in kinds().into_iter().flat_map(|k| VERSIONS.map(|v| (k, v))) {
        let lib = kind.load_as(v);
        // loggingOn = false: only errors and warnings.
        let (inst, log) = lib.instantiate("cats", kind.guid(), false);
        let inst = inst.unwrap();
        inst.initialize();
        assert_eq!(inst.do_step(0.0, 1e-5), OK);
        assert_eq!(
            count(&log, "logCalls") + count(&log, "logInfo"),
            0,
            "{:?}",
            messages(&log)
        );
        assert_eq!(inst.do_step(5.0, 1e-5), ERROR);
        assert_eq!(count(&log, "logStatusError"), 1);
        // logCalls on: every call is logged, with status OK.
        assert_eq!(inst.set_debug_logging(true, &["logCalls"]), OK);
        assert_eq!(inst.do_step(1e-5, 1e-5), OK);
        let step_call = format!("{}: t = 0.00001, h = 0.00001", v.name("fmi2DoStep"));
        assert!(
            log.lock()
                .unwrap()
                .iter()
                .any(|e| e.category == "logCalls" && e.status == OK && e.message == step_call),
            "{:?}",
            messages(&log)
        );
        // … and only logCalls: named categories enable exactly those, so the error of a
        // refused call is not reported now (its status still says so).
        let errors = count(&log, "logStatusError");
        assert_eq!(inst.do_step(9.0, 1e-5), ERROR);
        assert_eq!(
            count(&log, "logStatusError"),
            errors,
            "logStatusError is off: {:?}",
            messages(&log)
        );
        let n = count(&log, "logCalls");
        assert_eq!(inst.terminate(), OK);
        assert_eq!(count(&log, "logCalls"), n + 1);
        // … and off again.
        assert_eq!(inst.set_debug_logging(false, &["logCalls"]), OK);
        assert_eq!(inst.reset(), OK);
        inst.initialize();
        assert_eq!(count(&log, "logCalls"), n + 1, "logCalls is off");
        assert_eq!(count(&log, "logInfo"), 0);
        // No categories: all of them.
        assert_eq!(inst.set_debug_logging(true, &[]), OK);
        assert_eq!(inst.reset(), OK);
        inst.initialize();
        assert!(
            count(&log, "logInfo") >= 1,
            "logInfo at initialization: {:?}",
            messages(&log)
        );
        assert!(count(&log, "logCalls") > n + 1);
        assert_eq!(inst.set_debug_logging(false, &[]), OK);
        let total = log.lock().unwrap().len();
        assert_eq!(inst.do_step(7.0, 1e-5), ERROR, "errors are off too now");
        assert_eq!(
            log.lock().unwrap().len(),
            total,
            "all categories off: nothing is logged"
        );
        // Unknown categories are refused, case-sensitively, and change nothing (all or nothing).
        assert_eq!(
            inst.set_debug_logging(true, &["logStatusError", "logcalls"]),
            ERROR
        );
        assert_eq!(
            log.lock().unwrap().len(),
            total,
            "the refused call enabled no category"
        );
        assert_eq!(inst.set_debug_logging(true, &["logStatusError"]), OK);
        assert_eq!(
            inst.set_debug_logging(false, &["logStatusError", "logAll"]),
            ERROR
        );
        assert!(
            logged(
                &log,
                ERROR,
                &format!(
                    "{}: unknown log category \"logAll\"",
                    v.name("fmi2SetDebugLogging")
                )
            ),
            "errors must still be on: {:?}",
            messages(&log)
        );
        // loggingOn = true at instantiation: every category from the start except the
        // per-call trace logCalls, which is on only once fmi2SetDebugLogging names it (or
        // names no category), so that loggingOn does not flood the log with every call.
        let (inst2, log2) = lib.instantiate("verbose", kind.guid(), true);
        let inst2 = inst2.unwrap();
        inst2.initialize();
        assert!(
            count(&log2, "logInfo") >= 1,
            "logInfo is on under loggingOn: {:?}",
            messages(&log2)
        );
        assert_eq!(
            count(&log2, "logCalls"),
            0,
            "loggingOn alone traces no call: {:?}",
            messages(&log2)
        );
        assert_eq!(inst2.set_debug_logging(true, &["logCalls"]), OK);
        assert_eq!(inst2.terminate(), OK);
        let terminate_call = v.name("fmi2Terminate");
        assert!(
            log2.lock()
                .unwrap()
                .iter()
                .any(|e| e.category == "logCalls" && e.status == OK && e.message == terminate_call),
            "logCalls named: the trace is on: {:?}",
            messages(&log2)
        );
        assert_eq!(inst2.reset(), OK);
        assert_eq!(inst2.set_debug_logging(true, &[]), OK);
        inst2.initialize();
        assert!(log2.lock().unwrap().iter().all(|e| e.status != ERROR));
        // Errors are reported with status fmi2Error in category logStatusError.
        assert_eq!(inst2.enter_init(), ERROR);
        let l = log2.lock().unwrap();
        let e = l.last().unwrap();
        assert_eq!((e.status, e.category.as_str()), (ERROR, "logStatusError"));
        drop(l);
        // NULL category array with n = 0 is legal.
        // SAFETY: live instance; n = 0.
        let s = unsafe {
            match &lib {
                AnyLibrary::Fmi2(l) => {
                    (l.f.set_debug_logging)(inst2.raw(), 1, 0, null::<*const c_char>())
                }
                AnyLibrary::Fmi3(l) => {
                    (l.f.set_debug_logging)(inst2.raw(), 1, 0, null::<*const c_char>())
                }
            }
        };
        assert_eq!(s, OK);
    }
}

#[test]
fn warnings_are_logged_as_warnings() {
    for v in VERSIONS {
        warnings_are_logged_as_warnings_in(v);
    }
}

fn warnings_are_logged_as_warnings_in(v: FmiVersion) {
    use fmu_modulator::md::vr;
    let lib = Kind::modulator().load_as(v);
    let (inst, log) = lib.instantiate("warn", Kind::modulator().guid(), false);
    let inst = inst.unwrap();
    inst.initialize();
    inst.set_real(&[vr::V_REF], &[2.0 * 320.0]);
    let mut t = 0.0;
    let mut statuses = Vec::new();
    for _ in 0..1000 {
        statuses.push(inst.do_step(t, 1e-5));
        t += 1e-5;
    }
    // The step that overloads returns fmi2Warning, the others fmi2OK.
    assert_eq!(statuses.iter().filter(|s| **s == WARNING).count(), 1);
    assert!(statuses.iter().all(|s| *s == OK || *s == WARNING));
    let l = log.lock().unwrap();
    let w: Vec<_> = l
        .iter()
        .filter(|e| e.message.contains("overload"))
        .collect();
    assert_eq!(w.len(), 1, "{l:?}");
    assert_eq!(
        (w[0].status, w[0].category.as_str()),
        (WARNING, "logStatusWarning")
    );
}
