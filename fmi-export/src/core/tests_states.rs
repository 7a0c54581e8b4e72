//! Unit tests of FMU states restored only as the setters and initialization would take their
//! values, and of `samples_per_step` in Model Exchange, on a model of both interfaces with a
//! bounded Real and a bounded Integer parameter and an input block: states are written here
//! field by field (the layout checked against `save_state` first), then one field at a time
//! made what the setters refuse, and `fmi*DeserializeFMUState`'s check (`check_state`) refuses
//! what `fmi*SetFMUState` (`load_state`) refuses, with the same reason.

use super::machine::VERSIONS;
use super::state;
use super::test_support::{enter_initialization, recorded, variable, Log};
use super::*;
use crate::{
    BlockPort, BlockPorts, Blocks, Causality, CoSimModel, Context, Start, StateReader, StateWriter,
    StructuralParameter, VarType, Variability, Variable,
};

const U: u32 = 0;
/// A Real parameter in [0, 10].
const K: u32 = 1;
/// An Integer parameter in [1, 5].
const M: u32 = 2;
const Y: u32 = 3;
// FMI 3.0 only (4 is `time`'s)
const SPS: u32 = 5;
const U_BLOCK: u32 = 6;
/// The largest `samples_per_step`.
const N_MAX: u64 = 8;

const fn var(
    name: &'static str,
    vr: u32,
    ty: VarType,
    causality: Causality,
    start: Option<Start>,
    bounds: Option<(f64, f64)>,
) -> Variable {
    let variability = match causality {
        Causality::Parameter => Variability::Fixed,
        _ => Variability::Continuous,
    };
    let mut v = variable(name, vr, ty, causality, variability, start);
    if let Some((lo, hi)) = bounds {
        v.min = Some(lo);
        v.max = Some(hi);
    }
    v
}

const VARIABLES: &[Variable] = &[
    var(
        "u",
        U,
        VarType::Real,
        Causality::Input,
        Some(Start::Real(0.0)),
        None,
    ),
    var(
        "k",
        K,
        VarType::Real,
        Causality::Parameter,
        Some(Start::Real(1.0)),
        Some((0.0, 10.0)),
    ),
    var(
        "m",
        M,
        VarType::Integer,
        Causality::Parameter,
        Some(Start::Integer(2)),
        Some((1.0, 5.0)),
    ),
    var("y", Y, VarType::Real, Causality::Output, None, None),
];

const BLOCKS: Blocks = Blocks {
    samples_per_step: Some(StructuralParameter {
        name: "samples_per_step",
        vr: SPS,
        start: 1,
        min: 1,
        max: N_MAX,
    }),
    ports: &[BlockPort {
        var: var(
            "u_block",
            U_BLOCK,
            VarType::Real,
            Causality::Input,
            Some(Start::Real(0.0)),
            None,
        ),
        scalar: Some(U),
    }],
    fmi3_variables: &[],
};

/// y = k·m·u (the mean of the input block after a step); Model Exchange too, with no states.
struct Keeper {
    u: f64,
    k: f64,
    m: i32,
    y: f64,
    blocks: BlockPorts,
}

impl CoSimModel for Keeper {
    const MODEL_IDENTIFIER: &'static str = "Keeper";
    const GUID: &'static str = "{keeper}";
    const VARIABLES: &'static [Variable] = VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] = &["logStatusError"];
    const BLOCKS: Blocks = BLOCKS;
    const MODEL_EXCHANGE: bool = true;

    fn new() -> Self {
        Keeper {
            u: 0.0,
            k: 0.0,
            m: 0,
            y: 0.0,
            blocks: BlockPorts::new(BLOCKS.ports),
        }
    }
    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }
    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }
    fn get_real(&self, vr: u32) -> f64 {
        match vr {
            U => self.u,
            K => self.k,
            Y => self.y,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn set_real(&mut self, vr: u32, x: f64) {
        match vr {
            U => self.u = x,
            K => self.k = x,
            Y => self.y = x,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn get_integer(&self, _vr: u32) -> i32 {
        self.m
    }
    fn set_integer(&mut self, _vr: u32, x: i32) {
        self.m = x;
    }
    fn calculate(&mut self, _ctx: &Context) -> Result<(), String> {
        self.y = self.k * self.m as f64 * self.u;
        Ok(())
    }
    fn do_step(&mut self, _ctx: &Context, _t: f64, _h: f64) -> Result<(), String> {
        let b = self.blocks.get(U_BLOCK);
        self.y = self.k * self.m as f64 * b.iter().sum::<f64>() / b.len() as f64;
        Ok(())
    }
    fn save_state(&self, _w: &mut StateWriter) {}
    fn load_state(&mut self, _r: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

fn keeper(version: FmiVersion, interface: Interface) -> (Instance<Keeper>, Log) {
    recorded(version, interface)
}

fn enter(inst: &mut Instance<Keeper>, start: f64) {
    assert_eq!(enter_initialization(inst, start), Status::Ok);
}

/// What `save_state` writes, field by field: the layer's fields, every variable in the
/// order of `VARIABLES` (the model adds nothing), `samples_per_step` and the input block.
#[derive(Clone, Debug)]
struct Saved {
    dirty: bool,
    phase: Phase,
    time: f64,
    start_time: f64,
    u: f64,
    k: f64,
    m: i32,
    y: f64,
    n: u64,
    u_block: Vec<f64>,
}

impl Saved {
    fn sealed(&self, guid: &str) -> Vec<u8> {
        let mut w = StateWriter::default();
        w.bool(self.dirty);
        w.i32(self.phase.code() as i32);
        w.f64(self.time);
        w.f64(self.start_time);
        w.f64(self.u);
        w.f64(self.k);
        w.i32(self.m);
        w.f64(self.y);
        w.u64(self.n);
        w.f64s(&self.u_block);
        state::seal(guid, w)
    }
    fn bytes(&self) -> Vec<u8> {
        self.sealed(Keeper::GUID)
    }
    fn with(&self, change: impl FnOnce(&mut Saved)) -> Saved {
        let mut s = self.clone();
        change(&mut s);
        s
    }
}

/// A Co-Simulation instance after a step [0.5, 0.75] with u = 2, and its state written here.
fn stepped(version: FmiVersion) -> (Instance<Keeper>, Saved) {
    let (mut inst, _) = keeper(version, Interface::CoSimulation);
    enter(&mut inst, 0.5);
    assert_eq!(inst.set_real(&[U], &[2.0]), Status::Ok);
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
    assert_eq!(inst.do_step(0.5, 0.25), Status::Ok);
    let saved = Saved {
        dirty: false,
        phase: Phase::StepComplete,
        time: 0.75,
        start_time: 0.5,
        u: 2.0,
        k: 1.0,
        m: 2,
        y: 4.0,
        n: 1,
        u_block: vec![2.0],
    };
    assert_eq!(
        saved.bytes(),
        inst.save_state(),
        "{version:?}: the layout is save_state's"
    );
    (inst, saved)
}

/// `check_state` and `load_state` both refuse `bytes` with `message`, and the instance is
/// as it was.
fn refused(inst: &mut Instance<Keeper>, bytes: &[u8], message: &str) {
    let before = inst.save_state();
    assert_eq!(
        inst.check_state(bytes),
        Err(message.to_string()),
        "check_state"
    );
    assert_eq!(
        inst.load_state(bytes),
        Err(message.to_string()),
        "load_state"
    );
    assert_eq!(inst.save_state(), before, "{message}: the instance changed");
}

#[test]
fn a_state_is_refused_with_its_reason_where_the_setters_would_refuse_a_value() {
    for version in VERSIONS {
        let (mut inst, good) = stepped(version);
        let corrupt = |field: &str| format!("FMU state corrupt: {field}");
        let bounded = |v: &str, x: &str, lo: u8, hi: u8| {
            corrupt(&format!(
                "{v} = {x} (must be finite and in [{lo}, {hi}] once initialized)"
            ))
        };
        let cases = [
            // another FMU's (the envelope names its GUID)
            (
                good.sealed("{other}"),
                "FMU state belongs to another FMU (GUID {other})".to_string(),
            ),
            // times: both finite
            (
                good.with(|s| s.start_time = f64::INFINITY).bytes(),
                corrupt("time 0.75 s, start time inf s (both must be finite)"),
            ),
            (
                good.with(|s| s.time = f64::NAN).bytes(),
                corrupt("time NaN s, start time 0.5 s (both must be finite)"),
            ),
            // an input: finite (as fmi*SetReal/fmi3SetFloat64 take it), in its block too
            (
                good.with(|s| s.u = f64::NAN).bytes(),
                corrupt("u = NaN (must be finite)"),
            ),
            (
                good.with(|s| s.u = f64::INFINITY).bytes(),
                corrupt("u = inf (must be finite)"),
            ),
            (
                good.with(|s| s.u_block = vec![f64::NEG_INFINITY]).bytes(),
                corrupt("u_block[0] = -inf (must be finite)"),
            ),
            // parameters once initialized: in their min/max, as initialization checked them
            (
                good.with(|s| s.k = 10.5).bytes(),
                bounded("k", "10.5", 0, 10),
            ),
            (
                good.with(|s| s.k = -0.5).bytes(),
                bounded("k", "-0.5", 0, 10),
            ),
            (
                good.with(|s| s.k = f64::INFINITY).bytes(),
                bounded("k", "inf", 0, 10),
            ),
            (good.with(|s| s.m = 6).bytes(), bounded("m", "6", 1, 5)),
            (good.with(|s| s.m = 0).bytes(), bounded("m", "0", 1, 5)),
        ];
        for (bytes, message) in &cases {
            refused(&mut inst, bytes, message);
        }
        // The bounds themselves are in the domain.
        for ok in [
            good.with(|s| (s.k, s.m) = (0.0, 1)),
            good.with(|s| (s.k, s.m) = (10.0, 5)),
            good.clone(),
        ] {
            assert_eq!(inst.check_state(&ok.bytes()), Ok(()), "{ok:?}");
            assert_eq!(inst.load_state(&ok.bytes()), Ok(()), "{ok:?}");
            assert_eq!(inst.save_state(), ok.bytes());
        }
    }
}

/// `samples_per_step` of a state is one its declaration allows, [1, max] (what
/// `fmi3SetUInt64` takes), and its block has that many elements.
#[test]
fn a_states_samples_per_step_is_in_its_declared_range() {
    let (mut inst, good) = stepped(FmiVersion::Fmi3);
    for n in [0, N_MAX + 1] {
        let bad = good.with(|s| (s.n, s.u_block) = (n, vec![2.0; n as usize]));
        refused(
            &mut inst,
            &bad.bytes(),
            &format!("FMU state corrupt: samples_per_step {n}"),
        );
    }
    let most = good.with(|s| (s.n, s.u_block) = (N_MAX, vec![2.0; N_MAX as usize]));
    assert_eq!(inst.check_state(&most.bytes()), Ok(()));
    assert_eq!(inst.load_state(&most.bytes()), Ok(()));
    assert_eq!(inst.samples_per_step(), N_MAX);
    assert_eq!(inst.save_state(), most.bytes());
}

/// Before initialization a parameter may hold what the master set, outside its domain
/// (initialization refuses it): a state saved then is restored so, and its initialization
/// refuses it as the original's would.
#[test]
fn a_state_saved_before_initialization_keeps_a_parameter_outside_its_bounds() {
    for version in VERSIONS {
        for entered in [false, true] {
            let (mut a, _) = keeper(version, Interface::CoSimulation);
            assert_eq!(a.set_real(&[K], &[10.5]), Status::Ok);
            assert_eq!(a.set_integer(&[M], &[6]), Status::Ok);
            if entered {
                enter(&mut a, 0.0);
            }
            let saved = a.save_state();
            let (mut b, log) = keeper(version, Interface::CoSimulation);
            assert_eq!(b.check_state(&saved), Ok(()));
            assert_eq!(b.load_state(&saved), Ok(()));
            if !entered {
                enter(&mut b, 0.0);
            }
            let (mut k, mut m) = ([0.0], [0]);
            assert_eq!(b.get_real(&[K], &mut k), Status::Ok);
            assert_eq!(b.get_integer(&[M], &mut m), Status::Ok);
            assert_eq!((k, m), ([10.5], [6]));
            assert_eq!(b.exit_initialization_mode(), Status::Error);
            assert_eq!(
                log.borrow().last().unwrap().2,
                format!(
                    "{}: k: must be in [0, 10], got 10.5",
                    b.fname(Op::ExitInitializationMode)
                )
            );
        }
        // With k in its bounds, the Integer parameter is the one refused.
        let (mut c, log) = keeper(version, Interface::CoSimulation);
        assert_eq!(c.set_integer(&[M], &[6]), Status::Ok);
        enter(&mut c, 0.0);
        assert_eq!(c.exit_initialization_mode(), Status::Error);
        assert_eq!(
            log.borrow().last().unwrap().2,
            format!(
                "{}: m: must be in [1, 5], got 6",
                c.fname(Op::ExitInitializationMode)
            )
        );
    }
}

/// Model Exchange has no steps to divide: its `samples_per_step` is 1 (the start value, which
/// `fmi3SetUInt64` may set again), never more, while a Co-Simulation instance of the same FMU
/// takes its whole range; nor does an ME instance take a state with more.
#[test]
fn samples_per_step_is_one_in_model_exchange() {
    let (mut me, log) = keeper(FmiVersion::Fmi3, Interface::ModelExchange);
    let mut n = [0];
    assert_eq!(me.get_uint64(&[SPS], &mut n), Status::Ok);
    assert_eq!(n, [1]);
    assert_eq!(me.set_uint64(&[SPS], &[1]), Status::Ok);
    for bad in [2, N_MAX] {
        assert_eq!(me.set_uint64(&[SPS], &[bad]), Status::Error);
        assert_eq!(
            log.borrow().last().unwrap().2,
            format!("fmi3SetUInt64: samples_per_step: Model Exchange has no steps to divide, so the block ports keep one element (samples_per_step = 1), got {bad}")
        );
    }
    assert_eq!(me.samples_per_step(), 1);
    let (mut cs, _) = keeper(FmiVersion::Fmi3, Interface::CoSimulation);
    assert_eq!(cs.set_uint64(&[SPS], &[N_MAX]), Status::Ok);
    let cs_state = cs.save_state();
    assert_eq!(
        me.check_state(&cs_state),
        Err(format!("the FMU state was saved with samples_per_step = {N_MAX} by a Co-Simulation instance; Model Exchange has no steps to divide (samples_per_step = 1)"))
    );
    // Initialized, the ME instance reads and gives the one-element block as the scalar.
    enter(&mut me, 0.0);
    assert_eq!(me.exit_initialization_mode(), Status::Ok);
    assert_eq!(me.set_real(&[U_BLOCK], &[3.0]), Status::Ok);
    let mut u = [0.0];
    assert_eq!(me.get_real(&[U], &mut u), Status::Ok);
    assert_eq!(u, [3.0]);
}
