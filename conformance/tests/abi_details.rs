//! FMI ABI details a hostile importer found (issue 21), through FMI 2.0 and FMI 3.0 on every
//! FMU: a state handle is checked against the instance's registry of live states before it is
//! read (made-up, freed, foreign handles refused, never overwritten), a declared stopTime is
//! enforced, a step refused before any work leaves the instance usable, and messages name the
//! array, the variable and the numbers in words.

mod common;

use common::*;
use fmi_import::{AnyLibrary, Slave, ERROR, OK};
use std::os::raw::c_void;

/// Each FMU through each version.
fn all() -> impl Iterator<Item = (Kind, FmiVersion, AnyLibrary)> {
    kinds()
        .into_iter()
        .flat_map(|k| VERSIONS.into_iter().map(move |v| (k, v, k.load_as(v))))
}

/// fmi*GetFMUState with `*s` = `target`.
fn get_into(lib: &AnyLibrary, inst: &dyn Slave, target: &mut *mut c_void) -> i32 {
    // SAFETY: live instance; `target` points to a handle (valid or not: that is the test).
    unsafe {
        match lib {
            AnyLibrary::Fmi2(l) => (l.f.get_fmu_state)(inst.raw(), target),
            AnyLibrary::Fmi3(l) => (l.f.get_fmu_state)(inst.raw(), target),
        }
    }
}

#[test]
fn state_handles_are_checked_against_the_instances_live_states() {
    for (kind, v, lib) in all() {
        let (a, log_a) = lib.instantiate("a", kind.guid(), false);
        let (b, log_b) = lib.instantiate("b", kind.guid(), false);
        let (a, b) = (&*a.unwrap(), &*b.unwrap());
        a.initialize();
        b.initialize();
        let sa = a.get_state().unwrap();
        let bytes_before = a.serialize(&sa).unwrap();
        assert_eq!(b.do_step(0.0, 1e-5), OK);
        // b's GetFMUState into a's state: refused, a's state untouched.
        let mut target = sa.0;
        assert_eq!(get_into(&lib, b, &mut target), ERROR, "{v:?} {kind:?}");
        assert_eq!(target, sa.0);
        assert!(
            logged(&log_b, ERROR, "not a live state of this instance"),
            "{v:?} {kind:?}: {:?}",
            messages(&log_b)
        );
        assert_eq!(a.serialize(&sa).unwrap(), bytes_before, "{v:?} {kind:?}");
        // A made-up handle and a freed one are refused, not read (valgrind checks the
        // "not read" part; here it must not crash).
        let mut junk = Box::new([0u64; 8]);
        let fake = fmi_import::FmuState(junk.as_mut_ptr() as *mut c_void);
        assert_eq!(a.set_state(&fake), ERROR);
        let mut fake_target = fake.0;
        assert_eq!(get_into(&lib, a, &mut fake_target), ERROR);
        let sa2 = a.get_state().unwrap();
        let dangling = fmi_import::FmuState(sa2.0);
        assert_eq!(a.free_state(sa2), OK);
        assert_eq!(a.set_state(&dangling), ERROR, "{v:?} {kind:?}: freed state");
        assert_eq!(a.free_state(dangling), ERROR, "{v:?} {kind:?}: double free");
        assert!(logged(&log_a, ERROR, "not a live state of this instance"));
        // What the made-up handle pointed into, alive until here.
        drop(junk);
        // A state still held is freed with its instance (valgrind: no leak).
        let _held = a.get_state().unwrap();
        assert_eq!(a.free_state(sa), OK);
    }
}

#[test]
fn a_step_past_the_declared_stop_time_is_refused_and_the_instance_goes_on() {
    for (kind, v, lib) in all() {
        let (inst, log) = lib.instantiate("stop", kind.guid(), false);
        let inst = &*inst.unwrap();
        // SAFETY: live instance; start 0, stop 1e-4 declared.
        let s = unsafe {
            match &lib {
                AnyLibrary::Fmi2(l) => {
                    assert_eq!((l.f.setup_experiment)(inst.raw(), 0, 0.0, 0.0, 1, 1e-4), OK);
                    (l.f.enter_initialization_mode)(inst.raw())
                }
                AnyLibrary::Fmi3(l) => {
                    (l.f.enter_initialization_mode)(inst.raw(), 0, 0.0, 0.0, 1, 1e-4)
                }
            }
        };
        assert_eq!(s, OK);
        assert_eq!(inst.exit_init(), OK);
        assert_eq!(inst.do_step(0.0, 5e-5), OK);
        assert_eq!(inst.do_step(5e-5, 1e-4), ERROR, "{v:?} {kind:?}");
        assert!(
            logged(&log, ERROR, "ends after the stopTime 0.0001 s"),
            "{v:?} {kind:?}: {:?}",
            messages(&log)
        );
        // The instance is unchanged and usable: the step up to stopTime works.
        assert_eq!(inst.do_step(5e-5, 5e-5), OK, "{v:?} {kind:?}");
    }
}

#[test]
fn a_step_refused_before_any_work_keeps_the_instance_usable() {
    // The FMUs with a work bound per step (the source evaluates its waveform at the step's
    // end whatever the step: a 1e15 s step is legal for it).
    for (kind, v, lib) in all().filter(|(k, _, _)| [Kind::motor(), Kind::modulator()].contains(k)) {
        let (inst, log) = lib.instantiate("big", kind.guid(), false);
        let inst = &*inst.unwrap();
        inst.initialize();
        assert_eq!(inst.do_step(0.0, 1e15), ERROR, "{v:?} {kind:?}");
        let m = messages(&log);
        assert!(
            m.iter().any(|m| m.contains("communicationStepSize 1e15 s")
                && m.contains("the instance is unchanged")
                && !m.contains("18446744073709551615")),
            "{v:?} {kind:?}: {m:?}"
        );
        if kind == Kind::modulator() {
            assert!(
                m.iter().any(|m| m.contains("spans about 1e20 clock ticks")),
                "{m:?}"
            );
        }
        assert_eq!(
            inst.do_step(0.0, 1e-5),
            OK,
            "{v:?} {kind:?}: usable after the refusal"
        );
        if kind == Kind::motor() {
            assert_eq!(inst.do_step(1e-5, 5e-324), ERROR);
            assert!(logged(
                &log,
                ERROR,
                "communicationStepSize 5e-324 s is too small"
            ));
            assert!(!logged(&log, ERROR, "non-finite"));
            assert_eq!(
                inst.do_step(1e-5, 1e-5),
                OK,
                "{v:?}: usable after a denormal step"
            );
        }
    }
}

#[test]
fn messages_name_the_array_and_the_variable() {
    for (kind, v, lib) in all() {
        let (inst, log) = lib.instantiate("msg", kind.guid(), false);
        let inst = &*inst.unwrap();
        let out = [0.0f64; 1];
        let vr = [kind.real_outputs()[0]];
        // SAFETY: live instance; NULL arrays on purpose.
        let (s1, s2) = unsafe {
            match &lib {
                AnyLibrary::Fmi2(l) => (
                    (l.f.get_real)(inst.raw(), std::ptr::null(), 1, out.as_ptr() as *mut f64),
                    (l.f.get_real)(inst.raw(), vr.as_ptr(), 1, std::ptr::null_mut()),
                ),
                AnyLibrary::Fmi3(l) => (
                    (l.f.get_float64)(inst.raw(), std::ptr::null(), 1, out.as_ptr() as *mut f64, 1),
                    (l.f.get_float64)(inst.raw(), vr.as_ptr(), 1, std::ptr::null_mut(), 1),
                ),
            }
        };
        assert_eq!((s1, s2), (ERROR, ERROR));
        let get = inst.fname("fmi2GetReal");
        assert!(
            logged(&log, ERROR, &format!("{get}: valueReferences is NULL")),
            "{:?}",
            messages(&log)
        );
        assert!(
            logged(&log, ERROR, &format!("{get}: values is NULL")),
            "{v:?}"
        );
        if kind == Kind::modulator() {
            use fmu_modulator::md::vr;
            let vrs = [vr::NTF_CUSTOM];
            let values = [std::ptr::null::<std::os::raw::c_char>()];
            // SAFETY: live instance; a NULL string on purpose.
            let s = unsafe {
                match &lib {
                    AnyLibrary::Fmi2(l) => {
                        (l.f.set_string)(inst.raw(), vrs.as_ptr(), 1, values.as_ptr())
                    }
                    AnyLibrary::Fmi3(l) => {
                        (l.f.set_string)(inst.raw(), vrs.as_ptr(), 1, values.as_ptr(), 1)
                    }
                }
            };
            assert_eq!(s, ERROR);
            assert!(
                logged(
                    &log,
                    ERROR,
                    &format!(
                        "{}: values[0] (for ntf_custom, value reference {}) is NULL",
                        inst.fname("fmi2SetString"),
                        vr::NTF_CUSTOM
                    )
                ),
                "{:?}",
                messages(&log)
            );
            // A 1e308 input: the overload warning stays short.
            inst.initialize();
            assert_eq!(inst.set_real(&[vr::V_REF], &[1e308]), OK);
            inst.do_step(0.0, 1e-5);
            let w = messages(&log)
                .into_iter()
                .find(|m| m.contains("overload"))
                .unwrap();
            assert!(w.len() < 200 && w.contains("v_ref = 1e308 V"), "{w}");
        }
    }
}
