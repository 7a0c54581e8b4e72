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

/// What a re-entering logger does when it gets its first message of a call.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Reentry {
    Reset,
    Free,
}

/// The environment of a logger that calls back into the instance that is logging.
struct ReentrantEnv {
    fmi2: Option<*const fmi_import::Functions>,
    fmi3: Option<*const fmi_import::fmi3::Functions>,
    instance: std::cell::Cell<*mut std::ffi::c_void>,
    action: Reentry,
    /// The status of the call the logger made, once it made it.
    reentered: std::cell::Cell<Option<i32>>,
    messages: std::cell::RefCell<Vec<String>>,
}

impl ReentrantEnv {
    /// Records `message`; on the first one while armed, calls back into the instance.
    fn receive(&self, message: String) {
        self.messages.borrow_mut().push(message);
        let c = self.instance.get();
        if c.is_null() || self.reentered.get().is_some() {
            return;
        }
        self.reentered.set(Some(-1));
        // SAFETY: the functions of the loaded library and the instance that is logging; the
        // point is to call back into it from inside its own call.
        let status = unsafe {
            match (self.fmi2, self.fmi3, self.action) {
                (Some(f), _, Reentry::Reset) => ((*f).reset)(c),
                (Some(f), _, Reentry::Free) => {
                    ((*f).free_instance)(c);
                    -2
                }
                (_, Some(f), Reentry::Reset) => ((*f).reset)(c),
                (_, Some(f), Reentry::Free) => {
                    ((*f).free_instance)(c);
                    -2
                }
                _ => unreachable!(),
            }
        };
        self.reentered.set(Some(status));
    }
}

unsafe extern "C" fn reentrant_logger2(
    env: *mut std::ffi::c_void,
    _name: *const c_char,
    _status: std::os::raw::c_int,
    _category: *const c_char,
    _fmt: *const c_char,
    arg: *const c_char,
) {
    // SAFETY: env is the ReentrantEnv of the test; the message is the "%s" argument.
    unsafe { (*(env as *const ReentrantEnv)).receive(c_string(arg)) }
}

unsafe extern "C" fn reentrant_logger3(
    env: *mut std::ffi::c_void,
    _status: std::os::raw::c_int,
    _category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: env is the ReentrantEnv of the test.
    unsafe { (*(env as *const ReentrantEnv)).receive(c_string(message)) }
}

/// A logger that calls fmi*Reset or fmi*FreeInstance on the instance while it receives the
/// source's initialization message: the inner call is refused with an error naming both calls,
/// the outer call completes as if nothing had happened (the instance in Step Mode, stepping
/// right), and the instance is freed normally afterwards.
#[test]
fn a_logger_calling_back_into_its_instance_is_refused_and_the_call_completes() {
    let kind = Kind::named("ThreePhaseSource");
    let v_a = kind.vr("v_a");
    for action in [Reentry::Reset, Reentry::Free] {
        for version in VERSIONS {
            let lib = kind.load_as(version);
            let env = ReentrantEnv {
                fmi2: lib.fmi2().map(|l| &l.f as *const _),
                fmi3: lib.fmi3().map(|l| &l.f as *const _),
                instance: std::cell::Cell::new(std::ptr::null_mut()),
                action,
                reentered: std::cell::Cell::new(None),
                messages: Default::default(),
            };
            let env_ptr = &env as *const ReentrantEnv as *mut std::ffi::c_void;
            let (name, guid) = (c"reentry", std::ffi::CString::new(kind.guid()).unwrap());
            let callbacks = fmi_import::CallbackFunctions {
                logger: Some(reentrant_logger2),
                allocate_memory: None,
                free_memory: None,
                step_finished: None,
                component_environment: env_ptr,
            };
            // SAFETY: valid strings and callbacks that outlive the instance.
            let c = unsafe {
                match (lib.fmi2(), lib.fmi3()) {
                    (Some(l), _) => (l.f.instantiate)(
                        name.as_ptr(),
                        1,
                        guid.as_ptr(),
                        c"file:///x".as_ptr(),
                        &callbacks,
                        0,
                        1,
                    ),
                    (_, Some(l)) => (l.f.instantiate_co_simulation)(
                        name.as_ptr(),
                        guid.as_ptr(),
                        c"file:///x".as_ptr(),
                        0,
                        1,
                        0,
                        0,
                        null(),
                        0,
                        env_ptr,
                        Some(reentrant_logger3),
                        None,
                    ),
                    _ => unreachable!(),
                }
            };
            assert!(!c.is_null());
            env.instance.set(c);
            let what = format!("{version:?} {action:?}");
            // SAFETY: a live instance; the calls of an initialization and a step.
            let (init, step, values) = unsafe {
                match (lib.fmi2(), lib.fmi3()) {
                    (Some(l), _) => {
                        assert_eq!((l.f.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0), OK);
                        assert_eq!((l.f.enter_initialization_mode)(c), OK);
                        let init = (l.f.exit_initialization_mode)(c);
                        let step = (l.f.do_step)(c, 0.0, 1e-3, 1);
                        let mut v = [0.0];
                        assert_eq!((l.f.get_real)(c, &v_a, 1, v.as_mut_ptr()), OK);
                        env.instance.set(std::ptr::null_mut());
                        (l.f.free_instance)(c);
                        (init, step, v[0])
                    }
                    (_, Some(l)) => {
                        assert_eq!((l.f.enter_initialization_mode)(c, 0, 0.0, 0.0, 0, 0.0), OK);
                        let init = (l.f.exit_initialization_mode)(c);
                        let (mut a, mut b, mut e, mut last) = (0u8, 0u8, 0u8, 0.0);
                        let step =
                            (l.f.do_step)(c, 0.0, 1e-3, 1, &mut a, &mut b, &mut e, &mut last);
                        let mut v = [0.0];
                        assert_eq!((l.f.get_float64)(c, &v_a, 1, v.as_mut_ptr(), 1), OK);
                        env.instance.set(std::ptr::null_mut());
                        (l.f.free_instance)(c);
                        (init, step, v[0])
                    }
                    _ => unreachable!(),
                }
            };
            let messages = env.messages.borrow();
            assert_eq!((init, step), (OK, OK), "{what}: {messages:?}");
            // 192 V cos(2π 50 Hz · 1 ms): the step ran on the initialized, un-reset model.
            assert!(
                (values - 192.0 * (2.0 * std::f64::consts::PI * 0.05).cos()).abs() < 1e-9,
                "{what}: v_a = {values}"
            );
            let inner = match (version, action) {
                (FmiVersion::Fmi2, Reentry::Reset) => "fmi2Reset",
                (FmiVersion::Fmi2, Reentry::Free) => "fmi2FreeInstance",
                (FmiVersion::Fmi3, Reentry::Reset) => "fmi3Reset",
                (FmiVersion::Fmi3, Reentry::Free) => "fmi3FreeInstance",
            };
            let outer = if version == FmiVersion::Fmi2 {
                "fmi2ExitInitializationMode"
            } else {
                "fmi3ExitInitializationMode"
            };
            if action == Reentry::Reset {
                assert_eq!(env.reentered.get(), Some(ERROR), "{what}");
            }
            assert!(
                messages.iter().any(|m| m.starts_with(&format!(
                    "{inner}: called from inside a callback of {outer} on the same instance"
                ))),
                "{what}: {messages:?}"
            );
        }
    }
}
