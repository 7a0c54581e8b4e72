//! FMU states of every design method (through the C ABI): serialized after some steps and
//! restored into an instance of another design, they reproduce the NTF, the calculated
//! parameters and the bitstream, and serialize again to the same bytes; saved in
//! initialization mode after a change of the method's own parameter, they carry the change.

use fmi_export::VarType;
use fmi_import::{Instance, Library, ERROR, OK};
use fmu_modulator::md::{ntfdesign, vr, GUID, VARIABLES};

const H: f64 = 1e-5;

fn library() -> Library {
    Library::load(&fmi_import::release_library("fmu_modulator")).unwrap()
}

/// The designs: each method, the FIR one also with its band zero.
#[derive(Clone, Copy, Debug)]
enum Config {
    Delsig,
    MotorFir,
    BandZero,
    Custom,
}

const CONFIGS: [Config; 4] = [
    Config::Delsig,
    Config::MotorFir,
    Config::BandZero,
    Config::Custom,
];

fn configure(m: &Instance, c: Config) {
    let set = |r: u32, x: i32| assert_eq!(m.set_integer(&[r], &[x]), OK);
    match c {
        Config::Delsig => {
            set(vr::NTF_DESIGN, ntfdesign::DELSIG);
            set(vr::ORDER, 5);
        }
        Config::MotorFir | Config::BandZero => {
            set(vr::NTF_DESIGN, ntfdesign::MOTOR_FIR);
            set(vr::FIR_ORDER, 12);
            assert_eq!(m.set_real(&[vr::DESIGN_SLIP], &[0.043]), OK);
            assert_eq!(
                m.set_boolean(&[vr::FIR_BAND_ZERO], &[matches!(c, Config::BandZero)]),
                OK
            );
        }
        Config::Custom => {
            set(vr::NTF_DESIGN, ntfdesign::CUSTOM);
            assert_eq!(
                m.set_string(&[vr::NTF_CUSTOM], &[r#"{"b":[1,-2,1],"a":[1,-1,0.5]}"#]),
                OK
            );
        }
    }
}

fn instance(lib: &Library, c: Config) -> Instance<'_> {
    let (m, _) = lib.instantiate("dsm", GUID, false);
    let m = m.unwrap();
    configure(&m, c);
    m.initialize();
    m
}

/// Ticks `from..to`, one per step: the levels.
fn run(m: &Instance, from: u64, to: u64) -> Vec<f64> {
    (from..to)
        .map(|k| {
            let v = 190.0 * (2.0 * std::f64::consts::PI * 50.0 * k as f64 * H).sin();
            assert_eq!(m.set_real(&[vr::V_REF], &[v]), OK);
            assert_eq!(m.do_step(k as f64 * H, H), OK, "tick {k}");
            m.real(vr::V_OUT)
        })
        .collect()
}

/// Every variable's value, as text (NaN-safe comparison).
fn values(m: &Instance) -> Vec<String> {
    VARIABLES
        .iter()
        .map(|v| match v.ty {
            VarType::Real => format!("{:?}", m.real(v.vr)),
            VarType::Integer => format!("{:?}", m.get_integer(&[v.vr]).unwrap()),
            VarType::Boolean => format!("{:?}", m.get_boolean(&[v.vr]).unwrap()),
            VarType::String => format!("{:?}", m.get_string(&[v.vr]).unwrap()),
        })
        .collect()
}

#[test]
fn states_of_every_method_round_trip_exactly() {
    let lib = library();
    for (i, &c) in CONFIGS.iter().enumerate() {
        let a = instance(&lib, c);
        run(&a, 0, 1000);
        let saved = a.get_state().unwrap();
        let bytes = a.serialize(&saved).unwrap();
        let at_save = values(&a);
        let expected = run(&a, 1000, 3000);
        // Into an instance of another design.
        let b = instance(&lib, CONFIGS[(i + 1) % CONFIGS.len()]);
        let restored = b.deserialize(&bytes).unwrap();
        assert_eq!(b.set_state(&restored), OK, "{c:?}");
        assert_eq!(values(&b), at_save, "{c:?}: variables");
        let again = b.get_state().unwrap();
        assert_eq!(
            b.serialize(&again).unwrap(),
            bytes,
            "{c:?}: the restored state serializes to the same bytes"
        );
        assert_eq!(run(&b, 1000, 3000), expected, "{c:?}: bitstream");
        assert_eq!(
            (
                a.free_state(saved),
                b.free_state(restored),
                b.free_state(again)
            ),
            (OK, OK, OK)
        );
    }
}

#[test]
fn a_state_saved_in_initialization_mode_carries_a_change_of_the_methods_parameter() {
    let lib = library();
    type Change = (Config, fn(&Instance));
    let changes: [Change; 3] = [
        (Config::Delsig, |m| {
            assert_eq!(m.set_integer(&[vr::ORDER], &[3]), OK)
        }),
        (Config::MotorFir, |m| {
            assert_eq!(m.set_integer(&[vr::FIR_ORDER], &[6]), OK)
        }),
        (Config::Custom, |m| {
            assert_eq!(
                m.set_string(&[vr::NTF_CUSTOM], &[r#"{"b":[1,-1],"a":[1]}"#]),
                OK
            )
        }),
    ];
    for (c, change) in changes {
        let (a, _) = lib.instantiate("a", GUID, false);
        let a = a.unwrap();
        configure(&a, c);
        assert_eq!(a.setup(0.0), OK);
        assert_eq!(a.enter_init(), OK);
        let before = a.get_string(&[vr::NTF]).unwrap();
        change(&a);
        let saved = a.get_state().unwrap();
        let (b, _) = lib.instantiate("b", GUID, false);
        let b = b.unwrap();
        // An in-memory state belongs to the instance that made it: another instance refuses
        // it, and takes it through the serialized bytes.
        assert_eq!(
            b.set_state(&saved),
            ERROR,
            "{c:?}: a state of another instance"
        );
        let moved = b.deserialize(&a.serialize(&saved).unwrap()).unwrap();
        assert_eq!(b.set_state(&moved), OK);
        assert_eq!(b.free_state(moved), OK);
        assert_eq!((a.exit_init(), b.exit_init()), (OK, OK), "{c:?}");
        let ntf = a.get_string(&[vr::NTF]).unwrap();
        assert_ne!(ntf, before, "{c:?}: the change re-designs");
        assert_eq!(b.get_string(&[vr::NTF]).unwrap(), ntf, "{c:?}");
        assert_eq!(run(&b, 0, 500), run(&a, 0, 500), "{c:?}");
        assert_eq!(a.free_state(saved), OK);
    }
}
