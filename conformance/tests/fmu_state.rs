//! FMU state, through FMI 2.0 and FMI 3.0: get/set/serialize round trips across instances are
//! bit-identical; truncated, corrupted and foreign buffers give an error; a buffer with a valid
//! envelope but a broken payload is refused or restored consistently, never undefined
//! behaviour. The serialized bytes are the same in both versions (one core writes them), so a
//! state serialized through one version restores through the other; in-memory handles of one
//! version are refused by the other.

mod common;

use common::*;
use fmi_import::{ERROR, OK};

/// Parameters that make the internal state rich: the motor's nonlinear model with a load, the
/// modulator's motor-aware FIR NTF with dither (its random generator is state too).
fn configure(kind: Kind, inst: &dyn Slave, variant: u32) {
    match kind.name() {
        MOTOR => {
            use fmu_motor::md::vr;
            if variant % 2 == 1 {
                assert_eq!(inst.set_integer(&[vr::MODEL], &[2]), OK);
                assert_eq!(inst.set_real(&[vr::SLIP], &[0.05]), OK);
            }
        }
        MODULATOR => {
            use fmu_modulator::md::{ntfdesign, vr};
            let design = if variant % 2 == 1 {
                ntfdesign::MOTOR_FIR
            } else {
                ntfdesign::DELSIG
            };
            assert_eq!(
                inst.set_integer(
                    &[vr::NTF_DESIGN, vr::QUANTIZER_LEVELS, vr::SEED],
                    &[design, 3, 7]
                ),
                OK
            );
            assert_eq!(inst.set_real(&[vr::DITHER], &[0.05]), OK);
        }
        VECTOR if variant % 2 == 1 => {
            // an order-3 loop with penalty, look-ahead and dither: every part of its state
            let vr = |name| kind.vr(name);
            assert_eq!(
                inst.set_integer(&[vr("order"), vr("lookahead")], &[3, 2]),
                OK
            );
            assert_eq!(
                inst.set_real(
                    &[vr("h_inf"), vr("switching_penalty"), vr("dither")],
                    &[1.5, 0.02, 0.05]
                ),
                OK
            );
        }
        _ => {}
    }
}

fn run(kind: Kind, inst: &dyn Slave, k0: u64, n: u64) -> Vec<u64> {
    let mut out = Vec::new();
    run_steps(kind, inst, k0, n, 1.0, &mut out);
    out
}

/// Each FMU through each version.
fn all() -> impl Iterator<Item = (Kind, FmiVersion, AnyLibrary)> {
    kinds()
        .into_iter()
        .flat_map(|k| VERSIONS.into_iter().map(move |v| (k, v, k.load_as(v))))
}

#[test]
fn round_trips_across_instances_are_bit_identical() {
    for (kind, v, lib) in all() {
        for variant in 0..2 {
            let (a, _) = lib.instantiate("a", kind.guid(), false);
            let a = &*a.unwrap();
            configure(kind, a, variant);
            a.initialize();
            run(kind, a, 0, 200);
            let saved = a.get_state().unwrap();
            let bytes = a.serialize(&saved).unwrap();
            let continued = run(kind, a, 200, 300);

            // Rewind a itself.
            assert_eq!(a.set_state(&saved), OK);
            assert_eq!(
                run(kind, a, 200, 300),
                continued,
                "{v:?} {kind:?} {variant}: rewound instance"
            );

            // The in-memory state into an instance in each state, with other parameters.
            for s in STATES {
                let (b, _) = lib.instantiate("b", kind.guid(), false);
                let b = &*b.unwrap();
                configure(kind, b, variant + 1);
                drive(kind, b, s);
                // An in-memory state is the instance's own (a per-instance registry of live
                // states): another instance refuses the handle and takes its bytes.
                assert_eq!(
                    b.set_state(&saved),
                    ERROR,
                    "{v:?} {kind:?}: a's handle into b"
                );
                let moved = b.deserialize(&bytes).unwrap();
                assert_eq!(b.set_state(&moved), OK, "{v:?} {kind:?}: into {s:?}");
                assert_eq!(b.free_state(moved), OK);
                assert_eq!(
                    run(kind, b, 200, 300),
                    continued,
                    "{v:?} {kind:?} {variant}: state set into an instance in {s:?}"
                );
            }
            // The serialized bytes, deserialized by a fresh instance, of either version.
            for other in VERSIONS {
                let lib_c = kind.load_as(other);
                let (c, _) = lib_c.instantiate("c", kind.guid(), false);
                let c = &*c.unwrap();
                let restored = c.deserialize(&bytes).unwrap();
                assert_eq!(
                    c.serialize(&restored).unwrap(),
                    bytes,
                    "serialization is stable"
                );
                assert_eq!(c.set_state(&restored), OK);
                assert_eq!(
                    run(kind, c, 200, 300),
                    continued,
                    "{v:?} {kind:?} {variant}: deserialized through {other:?}"
                );
                assert_eq!(c.free_state(restored), OK);
            }
            let (c, _) = lib.instantiate("c", kind.guid(), false);
            let c = &*c.unwrap();
            let restored = c.deserialize(&bytes).unwrap();
            // fmi*GetFMUState into an existing state overwrites it.
            let mut reused = c.get_state().unwrap();
            // SAFETY: live instance and a state of this FMU.
            let status = unsafe {
                match &lib {
                    AnyLibrary::Fmi2(l) => (l.f.get_fmu_state)(c.raw(), &mut reused.0),
                    AnyLibrary::Fmi3(l) => (l.f.get_fmu_state)(c.raw(), &mut reused.0),
                }
            };
            assert_eq!(status, OK);
            assert_eq!(c.free_state(reused), OK);
            assert_eq!(c.free_state(restored), OK);
            assert_eq!(a.free_state(saved), OK);
        }
    }
}

fn saved_bytes(kind: Kind, inst: &dyn Slave) -> Vec<u8> {
    configure(kind, inst, 1);
    inst.initialize();
    run(kind, inst, 0, 20);
    let s = inst.get_state().unwrap();
    let b = inst.serialize(&s).unwrap();
    assert_eq!(inst.free_state(s), OK);
    b
}

/// DeSerialize must refuse `bytes`; the instance must go on unchanged.
fn assert_refused(inst: &dyn Slave, bytes: &[u8], log: &fmi_import::Log, what: &str) {
    let before = log.lock().unwrap().len();
    let (st, s) = inst.deserialize_raw(bytes);
    assert_eq!(st, ERROR, "{what}");
    assert!(s.is_null(), "{what}: no state is created");
    let l = log.lock().unwrap();
    let prefix = format!("{}: ", inst.fname("fmi2DeSerializeFMUstate"));
    assert!(
        l[before..]
            .iter()
            .any(|e| e.status == ERROR && e.message.starts_with(&prefix)),
        "{what}: {:?}",
        &l[before..]
    );
}

#[test]
fn truncated_corrupted_and_foreign_buffers_are_refused() {
    for (kind, v, lib) in all() {
        let (inst, log) = lib.instantiate("s", kind.guid(), false);
        let inst = &*inst.unwrap();
        let bytes = saved_bytes(kind, inst);
        let expected = run(kind, inst, 20, 50);
        let restore_point = inst.deserialize(&bytes).unwrap();
        assert_eq!(inst.set_state(&restore_point), OK);
        for n in 0..bytes.len() {
            assert_refused(
                inst,
                &bytes[..n],
                &log,
                &format!("{v:?} {kind:?} truncated to {n} of {}", bytes.len()),
            );
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert_refused(inst, &longer, &log, "one byte appended");
        for i in 0..bytes.len() {
            for flip in [0xffu8, 0x01, 0x80] {
                let mut b = bytes.clone();
                b[i] ^= flip;
                assert_refused(
                    inst,
                    &b,
                    &log,
                    &format!("{v:?} {kind:?} byte {i} ^ {flip:#x}"),
                );
            }
        }
        // A buffer of the other FMU, and an in-memory state of the other FMU.
        let other = kind.other().load_as(v);
        let (o, _) = other.instantiate("o", kind.other().guid(), false);
        let o = &*o.unwrap();
        let foreign = saved_bytes(kind.other(), o);
        assert_refused(inst, &foreign, &log, "foreign buffer");
        assert!(
            logged(&log, ERROR, "FMU state belongs to another FMU"),
            "{:?}",
            messages(&log)
        );
        let foreign_state = o.get_state().unwrap();
        assert_eq!(inst.set_state(&foreign_state), ERROR);
        assert!(logged(
            &log,
            ERROR,
            &format!(
                "{}: FMUstate is NULL or not a live state of this instance",
                v.name("fmi2SetFMUstate")
            )
        ));
        assert_eq!(o.free_state(foreign_state), OK);
        // An in-memory state of this FMU taken through the other version: a handle of the
        // other interface, refused (its serialized bytes would be accepted).
        let other_version = if v == FmiVersion::Fmi2 {
            FmiVersion::Fmi3
        } else {
            FmiVersion::Fmi2
        };
        let lib_ov = kind.load_as(other_version);
        let (w, _) = lib_ov.instantiate("w", kind.guid(), false);
        let w = &*w.unwrap();
        let handle = w.get_state().unwrap();
        assert_eq!(inst.set_state(&handle), ERROR);
        assert!(logged(
            &log,
            ERROR,
            &format!(
                "{}: FMUstate is NULL or not a live state of this instance",
                v.name("fmi2SetFMUstate")
            )
        ));
        assert_eq!(w.free_state(handle), OK);
        // None of this touched the instance.
        assert_eq!(run(kind, inst, 20, 50), expected, "{v:?} {kind:?}");
        assert_eq!(inst.free_state(restore_point), OK);
    }
}

/// FNV-1a 64, as fmi-export seals states (its format is the contract under test here).
fn fnv1a64(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100000001b3)
    })
}

fn reseal(body: &mut [u8]) {
    let n = body.len() - 8;
    let sum = fnv1a64(&body[..n]);
    body[n..].copy_from_slice(&sum.to_le_bytes());
}

#[test]
fn a_forged_payload_with_a_valid_checksum_is_refused_or_restored_consistently() {
    // Not corruption (the checksum catches that) but a buffer built to pass the envelope
    // checks: each payload byte changed, checksum recomputed. The FMU must answer every one
    // with OK or fmi2Error and stay usable.
    for (kind, v, lib) in all() {
        let (inst, log) = lib.instantiate("forge", kind.guid(), false);
        let inst = &*inst.unwrap();
        let bytes = saved_bytes(kind, inst);
        let header = 8 + 4 + 8 + kind.guid().len() + 8;
        // The envelope's format version, changed and resealed: refused by version.
        let mut other_version = bytes.clone();
        other_version[8..12].copy_from_slice(&2u32.to_le_bytes());
        reseal(&mut other_version);
        assert_refused(inst, &other_version, &log, "format version 2");
        assert!(
            logged(
                &log,
                ERROR,
                &format!(
                    "{}: FMU state format version 2, expected 1",
                    v.name("fmi2DeSerializeFMUstate")
                )
            ),
            "{:?}",
            messages(&log)
        );
        let (mut accepted, mut refused) = (0, 0);
        for i in header..bytes.len() - 8 {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            reseal(&mut b);
            // DeSerialize checks the contents as SetFMUstate would: it may refuse already.
            let before = log.lock().unwrap().len();
            let st = match inst.deserialize(&b) {
                Ok(st) => st,
                Err(s) => {
                    assert_eq!(s, ERROR, "{kind:?} byte {i}");
                    let prefix = format!("{}: ", v.name("fmi2DeSerializeFMUstate"));
                    assert!(
                        log.lock().unwrap()[before..]
                            .iter()
                            .any(|e| e.status == ERROR && e.message.starts_with(&prefix)),
                        "{v:?} {kind:?} byte {i}: {:?}",
                        messages(&log)
                    );
                    refused += 1;
                    assert_eq!(inst.reset(), OK);
                    continue;
                }
            };
            match inst.set_state(&st) {
                OK => {
                    accepted += 1;
                    // Whatever was restored, reading every variable must not crash (the
                    // restored phase decides whether a read is allowed).
                    for v in kind.variables() {
                        let _ = match v.ty {
                            fmi_export::VarType::Real => inst.get_real(&[v.vr]).err(),
                            fmi_export::VarType::Integer => inst.get_integer(&[v.vr]).err(),
                            fmi_export::VarType::Boolean => inst.get_boolean(&[v.vr]).err(),
                            fmi_export::VarType::String => inst.get_string(&[v.vr]).err(),
                        };
                    }
                }
                s => {
                    assert_eq!(s, ERROR, "{kind:?} byte {i}");
                    let prefix = format!("{}: ", v.name("fmi2SetFMUstate"));
                    assert!(
                        log.lock().unwrap()[before..]
                            .iter()
                            .any(|e| e.status == ERROR && e.message.starts_with(&prefix)),
                        "{v:?} {kind:?} byte {i}: {:?}",
                        messages(&log)
                    );
                    refused += 1;
                }
            }
            assert_eq!(inst.free_state(st), OK);
            assert_eq!(inst.reset(), OK);
            // Validation, not a panic caught at the C boundary, must refuse a bad payload.
            if let Some(e) = log
                .lock()
                .unwrap()
                .iter()
                .find(|e| e.message.contains("internal error"))
            {
                panic!(
                    "{kind:?} byte {i}: the FMU panicked restoring a forged state: {}",
                    e.message
                );
            }
        }
        println!("{v:?} {kind:?}: forged payload bytes: {accepted} restored, {refused} refused");
        // Still a working instance.
        inst.initialize();
        assert_eq!(inst.do_step(0.0, 1e-5), OK);
    }
}

/// Parameter changes an instance in initialization mode can receive after `calculate` ran
/// (a read of an output calculates): one the FMU accepts, one it refuses.
fn changes(kind: Kind) -> Vec<(&'static str, u32, i32)> {
    match kind.name() {
        MOTOR => {
            use fmu_motor::md::vr;
            vec![("valid", vr::P, 2), ("invalid", vr::P, 3)]
        }
        MODULATOR => {
            use fmu_modulator::md::vr;
            vec![("valid", vr::ORDER, 2), ("invalid", vr::ORDER, 9)]
        }
        // An FMU without Integer parameters has no such change.
        _ => vec![],
    }
}

#[test]
fn a_state_saved_in_initialization_mode_after_a_parameter_change_restores_that_change() {
    // The restored instance must recalculate from the restored parameters, exactly as the
    // instance the state was taken from, not reuse what was calculated before the change.
    for (kind, v, lib) in all() {
        for (what, vr, value) in changes(kind) {
            let (a, _) = lib.instantiate("a", kind.guid(), false);
            let a = &*a.unwrap();
            drive(kind, a, State::InitializationMode);
            assert!(a.get_real(&kind.real_outputs()).is_ok(), "calculates");
            assert_eq!(a.set_integer(&[vr], &[value]), OK);
            let saved = a.get_state().unwrap();
            let bytes = a.serialize(&saved).unwrap();
            let (b, _) = lib.instantiate("b", kind.guid(), false);
            let b = &*b.unwrap();
            assert_eq!(a.free_state(saved), OK);
            let saved = b.deserialize(&bytes).unwrap();
            assert_eq!(b.set_state(&saved), OK);
            let expected = if what == "valid" { OK } else { ERROR };
            assert_eq!(
                a.exit_init(),
                expected,
                "{v:?} {kind:?}, {what} change: the original instance"
            );
            assert_eq!(
                b.exit_init(),
                expected,
                "{v:?} {kind:?}, {what} change: the restored instance must recalculate"
            );
            if expected == OK {
                assert_eq!(run(kind, b, 0, 50), run(kind, a, 0, 50), "{v:?} {kind:?}");
                assert_eq!(
                    b.get_string(&string_vars(kind)),
                    a.get_string(&string_vars(kind))
                );
            }
            assert_eq!(b.free_state(saved), OK);
        }
    }
}

fn string_vars(kind: Kind) -> Vec<u32> {
    kind.variables()
        .iter()
        .filter(|v| v.ty == fmi_export::VarType::String)
        .map(|v| v.vr)
        .collect()
}

/// A state saved by an FMI 3.0 Co-Simulation instance with block ports (samples_per_step =
/// 10, in Instantiated) is refused, at fmi*DeSerializeFMUState already and naming why, by an instance that has
/// no block ports: FMI 2.0 (Co-Simulation and Model Exchange) and FMI 3.0 Model Exchange. It
/// would leave them with scalar inputs replaced by blocks they cannot set. Another FMI 3.0
/// Co-Simulation instance takes it.
#[test]
fn a_state_with_block_ports_is_refused_where_there_are_none() {
    use fmu_motor::md::vr;
    let kind = Kind::motor();
    let path = fmi_import::release_library(kind.crate_name());
    let lib3 = fmi_import::fmi3::Library::load(&path).unwrap();
    let (cs, _) = lib3.instantiate("blocks", kind.guid(), false);
    let cs = cs.unwrap();
    assert_eq!(cs.enter_configuration_mode(), OK);
    assert_eq!(cs.set_uint64(&[vr::SAMPLES_PER_STEP], &[10]), OK);
    assert_eq!(cs.exit_configuration_mode(), OK);
    // Saved in Instantiated: a state any interface's instance could otherwise take.
    let s = cs.get_state().unwrap();
    let bytes = cs.serialize(&s).unwrap();
    assert_eq!(cs.free_state(s), OK);
    let (other, _) = lib3.instantiate("other", kind.guid(), false);
    assert_eq!(
        other.unwrap().deserialize(&bytes).map(|_| ()).err(),
        None,
        "FMI 3.0 CS takes it"
    );
    let lib2 = fmi_import::Library::load(&path).unwrap();
    let me3 = lib3.instantiate_model_exchange("me3", kind.guid(), false);
    let cases: Vec<(Box<dyn Slave>, fmi_import::Log, &str)> = vec![
        {
            let (i, log) = lib2.instantiate("cs2", kind.guid(), false);
            (
                Box::new(i.unwrap()),
                log,
                "this FMI 2.0 instance has no block ports",
            )
        },
        {
            let (i, log) = lib2.instantiate_raw("me2", 0, kind.guid(), false);
            (
                Box::new(i.unwrap()),
                log,
                "this FMI 2.0 instance has no block ports",
            )
        },
        (
            Box::new(me3.0.unwrap()),
            me3.1,
            "Model Exchange has no steps to divide",
        ),
    ];
    for (inst, log, why) in cases {
        let (st, p) = inst.deserialize_raw(&bytes);
        let last = last_message(&log);
        assert_eq!((st, p.is_null()), (ERROR, true), "{last}");
        assert!(
            last.starts_with(&inst.fname("fmi2DeSerializeFMUstate"))
                && last.contains("samples_per_step = 10")
                && last.contains(why),
            "{last}"
        );
        // Still usable: its scalar inputs are its own.
        inst.initialize();
        assert_eq!(
            inst.set_real(&[vr::V_A], &[10.0]),
            OK,
            "{:?}",
            messages(&log)
        );
    }
}

/// The text of the last message logged.
fn last_message(log: &fmi_import::Log) -> String {
    log.lock()
        .unwrap()
        .last()
        .map(|e| e.message.clone())
        .unwrap_or_default()
}

/// Where in the payload the header fields are: dirty (1 byte), phase (i32), time, start time.
fn payload_start(kind: Kind) -> usize {
    8 + 4 + 8 + kind.guid().len() + 8
}

/// States forged with a recomputed checksum in fields that the setters and initialization
/// validate: a non-finite time or start time, a phase code beyond a byte (258 would read as
/// 2 if truncated), a parameter set to NaN, a parameter outside its domain once initialized.
/// Each is refused at fmi*DeSerializeFMUState naming the field; the instance is unchanged.
#[test]
fn forged_states_are_validated_field_by_field() {
    for (kind, v, lib) in all() {
        let (inst, log) = lib.instantiate("forged", kind.guid(), false);
        let inst = &*inst.unwrap();
        let bytes = saved_bytes(kind, inst); // in Step Mode
        let p = payload_start(kind);
        let first_parameter = kind
            .variables()
            .iter()
            .take_while(|x| x.ty == fmi_export::VarType::Real)
            .position(|x| x.causality == fmi_export::Causality::Parameter && x.min.is_some());
        let mut forgeries: Vec<(String, Vec<u8>, String)> = Vec::new();
        for (what, at, value) in [
            ("time NaN", p + 5, f64::NAN),
            ("time inf", p + 5, f64::INFINITY),
            ("start time -inf", p + 13, f64::NEG_INFINITY),
        ] {
            let mut b = bytes.clone();
            b[at..at + 8].copy_from_slice(&value.to_le_bytes());
            forgeries.push((what.into(), b, "(both must be finite)".into()));
        }
        let mut b = bytes.clone();
        b[p + 1..p + 5].copy_from_slice(&258i32.to_le_bytes());
        forgeries.push(("phase 258".into(), b, "phase code 258".into()));
        // The leading Real variables are 8 bytes each from p + 21 on.
        if let Some(k) = first_parameter {
            let var = &kind.variables()[k];
            for (what, value, expect) in [
                (
                    "NaN",
                    f64::NAN,
                    format!("{} = NaN (must be finite", var.name),
                ),
                (
                    "below its min",
                    var.min.unwrap() - 1.0,
                    format!("{} = ", var.name),
                ),
            ] {
                let mut b = bytes.clone();
                let at = p + 21 + 8 * k;
                b[at..at + 8].copy_from_slice(&value.to_le_bytes());
                forgeries.push((format!("{} {what}", var.name), b, expect));
            }
        }
        for (what, mut b, expect) in forgeries {
            reseal(&mut b);
            let (st, s) = inst.deserialize_raw(&b);
            let last = last_message(&log);
            assert_eq!(
                (st, s.is_null()),
                (ERROR, true),
                "{v:?} {kind:?} {what}: {last}"
            );
            assert!(
                last.starts_with(&v.name("fmi2DeSerializeFMUstate")) && last.contains(&expect),
                "{v:?} {kind:?} {what}: expected {expect:?} in {last:?}"
            );
        }
        // The genuine state still restores, and the instance steps on.
        let s = inst.deserialize(&bytes).unwrap();
        assert_eq!(inst.set_state(&s), OK);
        assert_eq!(inst.free_state(s), OK);
    }
}
