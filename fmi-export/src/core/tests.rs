//! Unit tests of the version-neutral core, on a small model and without a shared library: the
//! state machine table against the standards' tables written out independently here, every
//! operation in every phase of both versions, the transitions, the variable rules with their
//! messages in each version's names, FMI 3.0's independent variable, start values, tuning,
//! warnings, and FMU state (also across versions).

use super::machine::{allowed, OPS, VERSIONS};
use super::test_support::{enter_initialization, recorded, Log};
use super::*;
use crate::{
    BlockPort, BlockPorts, Blocks, Causality, CoSimModel, Context, Start, StateReader, StateWriter,
    StructuralParameter, VarType, Variability, Variable,
};

use super::test_support::variable as var;

use Causality::*;
use VarType::{Boolean, Integer, Real};
use Variability::*;

const P: u32 = 0;
const G: u32 = 1;
const N: u32 = 2;
const FLAG: u32 = 3;
const LABEL: u32 = 4;
const U: u32 = 5;
const Y: u32 = 6;
const C: u32 = 7;
const CNT: u32 = 8;
const ON: u32 = 9;
const TXT: u32 = 10;
// FMI 3.0 only (after `time`, 11)
const SPS: u32 = 20;
const U_BLOCK: u32 = 21;
const Y_BLOCK: u32 = 22;

const BLOCKS: Blocks = Blocks {
    samples_per_step: Some(StructuralParameter {
        name: "samples_per_step",
        vr: SPS,
        start: 1,
        min: 1,
        max: 1000,
    }),
    ports: &[
        BlockPort {
            var: var(
                "u_block",
                U_BLOCK,
                Real,
                Input,
                Continuous,
                Some(Start::Real(0.0)),
            ),
            scalar: Some(U),
        },
        BlockPort {
            var: var("y_block", Y_BLOCK, Real, Output, Continuous, None),
            scalar: None,
        },
    ],
    fmi3_variables: &[],
};

const VARIABLES: &[Variable] = &[
    var("p", P, Real, Parameter, Fixed, Some(Start::Real(1.0))),
    var("g", G, Real, Parameter, Tunable, Some(Start::Real(2.0))),
    var("n", N, Integer, Parameter, Fixed, Some(Start::Integer(3))),
    var(
        "flag",
        FLAG,
        Boolean,
        Parameter,
        Fixed,
        Some(Start::Boolean(false)),
    ),
    var(
        "label",
        LABEL,
        VarType::String,
        Parameter,
        Fixed,
        Some(Start::String("x")),
    ),
    var("u", U, Real, Input, Continuous, Some(Start::Real(0.0))),
    var("y", Y, Real, Output, Continuous, None),
    var("c", C, Real, CalculatedParameter, Fixed, None),
    var("cnt", CNT, Integer, Output, Discrete, None),
    var("on", ON, Boolean, Output, Discrete, None),
    var(
        "txt",
        TXT,
        VarType::String,
        CalculatedParameter,
        Fixed,
        None,
    ),
];

/// y' = g·u, counting steps; `calculate` refuses p < 0, `tune` refuses g < 0, a step with
/// u > 100 fails and one with u > 10 warns.
#[derive(Default)]
struct Model {
    p: f64,
    g: f64,
    n: i32,
    flag: bool,
    label: String,
    u: f64,
    y: f64,
    c: f64,
    cnt: i32,
    on: bool,
    txt: String,
    calculations: u32,
    blocks: BlockPorts,
    /// du/dt over the next step (fmi2SetRealInputDerivatives), then 0.
    du: f64,
}

impl CoSimModel for Model {
    const MODEL_IDENTIFIER: &'static str = "Test";
    const GUID: &'static str = "{test}";
    const VARIABLES: &'static [Variable] = VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] =
        &["logStatusWarning", "logStatusError", "logInfo", "logCalls"];
    const BLOCKS: Blocks = BLOCKS;
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = true;
    const MAX_OUTPUT_DERIVATIVE_ORDER: u32 = 1;
    const CAN_INTERPOLATE_INPUTS: bool = true;

    fn new() -> Self {
        Model {
            blocks: BlockPorts::new(BLOCKS.ports),
            ..Model::default()
        }
    }
    /// y integrates g·u: no direct feedthrough, ∂y/∂u = 0 (the ME model's Jacobian is the
    /// one with entries; here the state table is what is tested).
    fn partial_derivative(&self, _unknown: u32, _known: u32) -> f64 {
        0.0
    }
    /// y' = g·u.
    fn output_derivative(&self, _vr: u32, _order: u32) -> f64 {
        self.g * self.u
    }
    fn set_input_derivative(&mut self, _vr: u32, value: f64) {
        self.du = value;
    }
    fn blocks(&self) -> Option<&BlockPorts> {
        Some(&self.blocks)
    }
    fn blocks_mut(&mut self) -> Option<&mut BlockPorts> {
        Some(&mut self.blocks)
    }
    fn check_step(&self, _ctx: &Context, _t: f64, h: f64) -> Result<(), String> {
        if self.blocks.samples() > 1 && h > 1.0 {
            return Err(format!("samples_per_step: a step of {h} s is too long"));
        }
        Ok(())
    }
    fn get_real(&self, vr: u32) -> f64 {
        match vr {
            P => self.p,
            G => self.g,
            U => self.u,
            Y => self.y,
            C => self.c,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn set_real(&mut self, vr: u32, x: f64) {
        match vr {
            P => self.p = x,
            G => self.g = x,
            U => self.u = x,
            Y => self.y = x,
            C => self.c = x,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn get_integer(&self, vr: u32) -> i32 {
        if vr == N {
            self.n
        } else {
            self.cnt
        }
    }
    fn set_integer(&mut self, vr: u32, x: i32) {
        if vr == N {
            self.n = x
        } else {
            self.cnt = x
        }
    }
    fn get_boolean(&self, vr: u32) -> bool {
        if vr == FLAG {
            self.flag
        } else {
            self.on
        }
    }
    fn set_boolean(&mut self, vr: u32, x: bool) {
        if vr == FLAG {
            self.flag = x
        } else {
            self.on = x
        }
    }
    fn get_string(&self, vr: u32) -> String {
        if vr == LABEL {
            self.label.clone()
        } else {
            self.txt.clone()
        }
    }
    fn set_string(&mut self, vr: u32, x: &str) {
        if vr == LABEL {
            self.label = x.into()
        } else {
            self.txt = x.into()
        }
    }
    fn calculate(&mut self, ctx: &Context) -> Result<(), String> {
        if self.p < 0.0 {
            return Err("p: must be at least 0".into());
        }
        self.calculations += 1;
        self.c = 2.0 * self.p;
        self.y = 0.0;
        self.on = self.flag;
        self.txt = format!("{}:{}", self.label, self.n);
        ctx.info("calculated");
        Ok(())
    }
    fn tune(&mut self, _ctx: &Context) -> Result<(), String> {
        if self.g < 0.0 {
            return Err("g: must be at least 0".into());
        }
        Ok(())
    }
    fn do_step(&mut self, ctx: &Context, _t: f64, h: f64) -> Result<(), String> {
        if self.u > 100.0 {
            return Err("u: too large".into());
        }
        if self.u > 10.0 {
            ctx.warning("u above 10");
        }
        // y after each sub-interval; with N = 1, u_block[0] is u.
        let n = self.blocks.samples();
        let [u, y] = self.blocks.disjoint_mut([U_BLOCK, Y_BLOCK]);
        for j in 0..n {
            self.y += self.g * u[j] * (h / n as f64);
            y[j] = self.y;
        }
        // u + du·τ over the step: y gains g·du·h²/2
        self.y += self.g * self.du * h * h / 2.0;
        self.du = 0.0;
        self.cnt += 1;
        Ok(())
    }
    fn save_state(&self, w: &mut StateWriter) {
        w.u64(self.calculations as u64);
    }
    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.calculations = r.u64()? as u32;
        Ok(())
    }
}

fn instance(version: FmiVersion) -> (Instance<Model>, Log) {
    recorded(version, Interface::CoSimulation)
}

fn errors(log: &Log) -> Vec<String> {
    log.borrow()
        .iter()
        .filter(|e| e.0 == Status::Error)
        .map(|e| e.2.clone())
        .collect()
}

const H: f64 = 0.1;

fn enter(inst: &mut Instance<Model>) -> Status {
    enter_initialization(inst, 0.0)
}

/// The phases a Co-Simulation instance can be in (Event and Continuous-Time Mode are Model
/// Exchange's; `model_exchange` tests them).
const CS_PHASES: [Phase; 7] = [
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::StepFailed,
    Phase::Terminated,
    Phase::Error,
    Phase::ConfigurationMode,
];

/// Drives a fresh instance into `phase` by the shortest legal sequence (StepFailed, which no
/// call reaches, is set directly).
fn drive(inst: &mut Instance<Model>, phase: Phase) {
    match phase {
        Phase::Instantiated => {}
        Phase::InitializationMode => assert_eq!(enter(inst), Status::Ok),
        Phase::StepComplete | Phase::StepFailed | Phase::Terminated => {
            assert_eq!(enter(inst), Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Ok);
            assert_eq!(inst.set_real(&[U], &[1.0]), Status::Ok);
            assert_eq!(inst.do_step(0.0, H), Status::Ok);
            if phase == Phase::StepFailed {
                inst.phase = Phase::StepFailed;
            }
            if phase == Phase::Terminated {
                assert_eq!(inst.terminate(), Status::Ok);
            }
        }
        Phase::Error => {
            assert_eq!(inst.set_real(&[P], &[-1.0]), Status::Ok);
            assert_eq!(enter(inst), Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Error);
        }
        Phase::ConfigurationMode => match inst.version() {
            FmiVersion::Fmi3 => assert_eq!(inst.enter_configuration_mode(), Status::Ok),
            // unreachable through FMI 2.0: set directly, to check the table there too
            FmiVersion::Fmi2 => inst.phase = Phase::ConfigurationMode,
        },
        Phase::EventMode | Phase::ContinuousTimeMode => unreachable!("Model Exchange phases"),
    }
    assert_eq!(inst.phase(), phase);
}

/// The standards' tables, written out here independently of `machine.rs`: FMI 2.0 §4.2.4
/// (co-simulation, synchronous) and FMI 3.0 §2.3 and §4.2 (Co-Simulation, no Event Mode, where
/// Error is Terminated).
fn standard_allows(version: FmiVersion, op: Op, phase: Phase) -> bool {
    use Phase::*;
    let fmi3_phase = match phase {
        Error => Terminated,
        p => p,
    };
    match (version, op) {
        (_, Op::Instantiate | Op::FreeInstance | Op::SetDebugLogging | Op::Reset) => true,
        (
            _,
            Op::GetFmuState
            | Op::SetFmuState
            | Op::FreeFmuState
            | Op::SerializedFmuStateSize
            | Op::SerializeFmuState
            | Op::DeserializeFmuState,
        ) => true,
        (FmiVersion::Fmi2, Op::SetupExperiment) => phase == Instantiated,
        (FmiVersion::Fmi3, Op::SetupExperiment | Op::GetStatus(_)) => false,
        (_, Op::EnterInitializationMode) => phase == Instantiated,
        (_, Op::ExitInitializationMode) => phase == InitializationMode,
        (FmiVersion::Fmi2, Op::Terminate) => matches!(phase, StepComplete | StepFailed),
        (FmiVersion::Fmi3, Op::Terminate) => fmi3_phase == StepComplete || phase == StepFailed,
        (FmiVersion::Fmi2, Op::Get(_)) => !matches!(phase, Instantiated | ConfigurationMode),
        (FmiVersion::Fmi3, Op::Get(_)) => true,
        (_, Op::Set(_)) => matches!(phase, Instantiated | InitializationMode | StepComplete),
        (_, Op::DoStep) => phase == StepComplete,
        (FmiVersion::Fmi2, Op::GetStatus(_)) => {
            matches!(phase, StepComplete | StepFailed | Terminated)
        }
        (
            FmiVersion::Fmi2,
            Op::EnterConfigurationMode | Op::ExitConfigurationMode | Op::GetUInt64 | Op::SetUInt64,
        ) => false,
        (FmiVersion::Fmi3, Op::EnterConfigurationMode) => phase == Instantiated,
        (FmiVersion::Fmi3, Op::ExitConfigurationMode) => phase == ConfigurationMode,
        (FmiVersion::Fmi3, Op::GetUInt64) => true,
        (FmiVersion::Fmi3, Op::SetUInt64) => matches!(phase, Instantiated | ConfigurationMode),
        // FMI 2.0 as fmi2GetReal; FMI 3.0 Initialization Mode, Step Mode, Terminated.
        (FmiVersion::Fmi2, Op::GetDirectionalDerivative) => {
            !matches!(phase, Instantiated | ConfigurationMode)
        }
        (FmiVersion::Fmi2, Op::GetAdjointDerivative) => false,
        (FmiVersion::Fmi3, Op::GetDirectionalDerivative | Op::GetAdjointDerivative) => {
            matches!(fmi3_phase, InitializationMode | StepComplete | Terminated)
        }
        // FMI 2.0 §4.2.4 and FMI 3.0 §4.2: after a step, also a failed one, and Terminated.
        (_, Op::GetOutputDerivatives) => {
            matches!(fmi3_phase, StepComplete | StepFailed | Terminated)
        }
        // FMI 2.0 §4.2.4: as fmi2SetReal; FMI 3.0 has no input derivatives.
        (FmiVersion::Fmi2, Op::SetInputDerivatives) => {
            matches!(phase, Instantiated | InitializationMode | StepComplete)
        }
        (FmiVersion::Fmi3, Op::SetInputDerivatives) => false,
        // Model Exchange only
        (
            _,
            Op::EnterEventMode
            | Op::NewDiscreteStates
            | Op::EnterContinuousTimeMode
            | Op::CompletedIntegratorStep
            | Op::SetTime
            | Op::SetContinuousStates
            | Op::GetDerivatives
            | Op::GetEventIndicators
            | Op::GetContinuousStates
            | Op::GetNominals
            | Op::GetNumberOf,
        ) => false,
    }
}

#[test]
fn the_table_is_the_standards_table() {
    for version in VERSIONS {
        for op in OPS {
            for phase in CS_PHASES {
                assert_eq!(
                    allowed(version, Interface::CoSimulation, op).contains(phase),
                    standard_allows(version, op, phase),
                    "{version:?} {op:?} in {phase:?}"
                );
            }
        }
    }
}

/// Performs `op` with legal arguments; None for operations an adapter performs without the
/// core (instantiate, free).
fn perform(inst: &mut Instance<Model>, op: Op) -> Option<Status> {
    let k = inst.time();
    Some(match op {
        Op::Instantiate | Op::FreeInstance => return None,
        Op::SetDebugLogging => inst.set_debug_logging(true, &["logInfo", "logStatusError"]),
        Op::SetupExperiment => match inst.version() {
            FmiVersion::Fmi2 => inst.setup_experiment(Some(1e-6), 0.0, Some(1.0)),
            FmiVersion::Fmi3 => inst.require(op).err().unwrap_or(Status::Ok),
        },
        Op::EnterInitializationMode => match inst.version() {
            FmiVersion::Fmi2 => inst.enter_initialization_mode(),
            FmiVersion::Fmi3 => inst.enter_initialization_mode_with(Some(1e-6), 0.0, Some(1.0)),
        },
        Op::ExitInitializationMode => inst.exit_initialization_mode(),
        Op::Terminate => inst.terminate(),
        Op::Reset => inst.reset(),
        // Variables with start values, readable in every phase the table allows.
        Op::Get(Real) => inst.get_real(&[P, U], &mut [0.0; 2]),
        Op::Get(Integer) => inst.get_integer(&[N], &mut [0]),
        Op::Get(Boolean) => inst.get_boolean(&[FLAG], &mut [false]),
        Op::Get(VarType::String) => inst.get_string(&[LABEL]),
        // Inputs, settable in every phase the table allows; same value as the continuation.
        Op::Set(Real) => inst.set_real(&[U], &[1.0]),
        Op::Set(Integer) => inst.set_integer(&[], &[]),
        Op::Set(Boolean) => inst.set_boolean(&[], &[]),
        Op::Set(VarType::String) => inst.set_string(&[], &[]),
        Op::GetFmuState | Op::FreeFmuState | Op::SerializedFmuStateSize | Op::SerializeFmuState => {
            let _ = inst.save_state();
            Status::Ok
        }
        Op::SetFmuState | Op::DeserializeFmuState => {
            let s = inst.save_state();
            inst.load_state(&s).map(|()| Status::Ok).unwrap()
        }
        Op::DoStep => inst.do_step(k, H),
        Op::GetStatus(_) => inst.require(op).err().unwrap_or(Status::Ok),
        Op::EnterConfigurationMode => inst.enter_configuration_mode(),
        Op::ExitConfigurationMode => inst.exit_configuration_mode(),
        Op::GetUInt64 => inst.get_uint64(&[SPS], &mut [0]),
        Op::SetUInt64 => inst.set_uint64(&[SPS], &[1]),
        Op::GetDirectionalDerivative => {
            inst.get_directional_derivative(&[Y], &[U], &[1.0], &mut [0.0])
        }
        Op::GetAdjointDerivative => inst.get_adjoint_derivative(&[Y], &[U], &[1.0], &mut [0.0]),
        Op::GetOutputDerivatives => inst.get_output_derivatives(&[Y], &[1], &mut [0.0]),
        Op::SetInputDerivatives => inst.set_input_derivatives(&[U], &[1], &[0.0]),
        // Model Exchange only: refused with their own message (see model_exchange tests)
        Op::EnterEventMode
        | Op::NewDiscreteStates
        | Op::EnterContinuousTimeMode
        | Op::CompletedIntegratorStep
        | Op::SetTime
        | Op::SetContinuousStates
        | Op::GetDerivatives
        | Op::GetEventIndicators
        | Op::GetContinuousStates
        | Op::GetNominals
        | Op::GetNumberOf => return None,
    })
}

/// What an instance does from here on: a legal continuation, as statuses and values.
fn continuation(inst: &mut Instance<Model>) -> Vec<u64> {
    let mut out = vec![inst.phase() as u64, inst.time().to_bits()];
    let mut y = [0.0];
    if inst.phase() == Phase::ConfigurationMode {
        out.push(inst.exit_configuration_mode() as u64);
    }
    if inst.phase() == Phase::Instantiated {
        out.push(enter(inst) as u64);
    }
    if inst.phase() == Phase::InitializationMode {
        out.push(inst.exit_initialization_mode() as u64);
    }
    if matches!(inst.phase(), Phase::Terminated | Phase::Error) {
        out.push(inst.get_real(&[Y], &mut y) as u64);
        out.push(y[0].to_bits());
        out.push(inst.reset() as u64);
        out.push(enter(inst) as u64);
        out.push(inst.exit_initialization_mode() as u64);
    }
    for _ in 0..3 {
        let t = inst.time();
        out.push(inst.set_real(&[U], &[1.0]) as u64);
        out.push(inst.do_step(t, H) as u64);
        out.push(inst.get_real(&[Y], &mut y) as u64);
        out.push(y[0].to_bits());
    }
    out
}

#[test]
fn every_operation_in_every_phase_of_both_versions() {
    for version in VERSIONS {
        for phase in CS_PHASES {
            let mut reference = instance(version).0;
            drive(&mut reference, phase);
            for op in OPS {
                let (mut inst, log) = instance(version);
                drive(&mut inst, phase);
                let before = inst.save_state();
                let n = log.borrow().len();
                let Some(status) = perform(&mut inst, op) else {
                    continue;
                };
                let legal = allowed(version, Interface::CoSimulation, op).contains(phase);
                let new: Vec<String> = log.borrow()[n..].iter().map(|e| e.2.clone()).collect();
                let what = format!("{version:?} {op:?} in {phase:?}");
                if legal {
                    assert_eq!(status, Status::Ok, "{what}: {new:?}");
                } else {
                    assert_eq!(status, Status::Error, "{what}");
                    let expected = format!(
                        "{}: not allowed in state {}",
                        inst.fname(op),
                        phase.name(version)
                    );
                    // samples_per_step's refusal goes on to say when it can be set
                    assert!(
                        new.len() == 1
                            && (new[0] == expected
                                || op == Op::SetUInt64
                                    && new[0].starts_with(&format!("{expected}: "))),
                        "{what}: {new:?}"
                    );
                    assert_eq!(
                        inst.save_state(),
                        before,
                        "{what}: a refused call changed the instance"
                    );
                }
                let changes_phase = matches!(
                    op,
                    Op::EnterInitializationMode
                        | Op::ExitInitializationMode
                        | Op::EnterConfigurationMode
                        | Op::ExitConfigurationMode
                        | Op::Terminate
                        | Op::Reset
                        | Op::DoStep
                );
                if !(legal && changes_phase) {
                    let mut r = instance(version).0;
                    drive(&mut r, phase);
                    assert_eq!(
                        continuation(&mut inst),
                        continuation(&mut r),
                        "{what}: the instance differs from a fresh one"
                    );
                }
            }
        }
    }
}

#[test]
fn transitions() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        assert_eq!(inst.phase(), Phase::Instantiated);
        assert_eq!(enter(&mut inst), Status::Ok);
        assert_eq!(inst.phase(), Phase::InitializationMode);
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(inst.phase(), Phase::StepComplete);
        for k in 0..4 {
            assert_eq!(inst.do_step(k as f64 * H, H), Status::Ok);
        }
        assert!((inst.time() - 0.4).abs() < 1e-15);
        assert_eq!(inst.terminate(), Status::Ok);
        assert_eq!(inst.phase(), Phase::Terminated);
        assert_eq!(inst.reset(), Status::Ok);
        assert_eq!((inst.phase(), inst.time()), (Phase::Instantiated, 0.0));
        // A failing step goes to Error (FMI 3.0: Terminated), naming the time.
        drive(&mut inst, Phase::InitializationMode);
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(inst.set_real(&[U], &[1000.0]), Status::Ok);
        assert_eq!(inst.do_step(0.0, H), Status::Error);
        assert_eq!(inst.phase(), Phase::Error);
        let step = inst.fname(Op::DoStep);
        assert_eq!(
            errors(&log).last().unwrap(),
            &format!("{step} at t = 0: u: too large")
        );
        // So does a failing initialization, naming the function.
        let (mut inst, log) = instance(version);
        drive(&mut inst, Phase::Error);
        assert_eq!(
            errors(&log),
            [format!(
                "{}: p: must be at least 0",
                inst.fname(Op::ExitInitializationMode)
            )]
        );
        // A start time moves the clock.
        let mut inst = instance(version).0;
        match version {
            FmiVersion::Fmi2 => {
                assert_eq!(inst.setup_experiment(None, 2.5, None), Status::Ok);
                assert_eq!(inst.enter_initialization_mode(), Status::Ok);
            }
            FmiVersion::Fmi3 => assert_eq!(
                inst.enter_initialization_mode_with(None, 2.5, None),
                Status::Ok
            ),
        }
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(inst.do_step(0.0, H), Status::Error);
        assert_eq!(inst.do_step(2.5, H), Status::Ok);
    }
}

#[test]
fn experiment_arguments_are_checked_all_or_nothing() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        let mut call = |tol: Option<f64>, start: f64, stop: Option<f64>| match version {
            FmiVersion::Fmi2 => inst.setup_experiment(tol, start, stop),
            FmiVersion::Fmi3 => inst.enter_initialization_mode_with(tol, start, stop),
        };
        assert_eq!(call(None, f64::NAN, None), Status::Error);
        assert_eq!(call(Some(-1.0), 0.0, None), Status::Error);
        assert_eq!(call(None, 1.0, Some(0.5)), Status::Error);
        let f = match version {
            FmiVersion::Fmi2 => "fmi2SetupExperiment",
            FmiVersion::Fmi3 => "fmi3EnterInitializationMode",
        };
        assert_eq!(
            errors(&log),
            [
                format!("{f}: startTime must be finite, got NaN"),
                format!("{f}: tolerance must be finite and > 0, got -1"),
                format!("{f}: stopTime 0.5 must be finite and >= startTime 1"),
            ]
        );
        assert_eq!(
            inst.phase(),
            Phase::Instantiated,
            "a refused fmi3EnterInitializationMode does not enter"
        );
        // A tolerance of 0 is none (refused); the smallest positive one is one.
        let zero = match version {
            FmiVersion::Fmi2 => inst.setup_experiment(Some(0.0), 0.0, None),
            FmiVersion::Fmi3 => inst.enter_initialization_mode_with(Some(0.0), 0.0, None),
        };
        assert_eq!(zero, Status::Error);
        assert_eq!(
            errors(&log).last().unwrap(),
            &format!("{f}: tolerance must be finite and > 0, got 0")
        );
        // An experiment of no length is one: stopTime = startTime is accepted.
        let accepted = match version {
            FmiVersion::Fmi2 => inst.setup_experiment(None, 1.0, Some(1.0)),
            FmiVersion::Fmi3 => inst.enter_initialization_mode_with(None, 1.0, Some(1.0)),
        };
        assert_eq!(accepted, Status::Ok);
        let (mut inst, _) = instance(version);
        let smallest = match version {
            FmiVersion::Fmi2 => inst.setup_experiment(Some(f64::MIN_POSITIVE), 0.0, None),
            FmiVersion::Fmi3 => {
                inst.enter_initialization_mode_with(Some(f64::MIN_POSITIVE), 0.0, None)
            }
        };
        assert_eq!(smallest, Status::Ok);
    }
}

#[test]
fn a_step_of_no_length_or_not_finite_is_refused_and_changes_nothing() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        drive(&mut inst, Phase::StepComplete);
        let (t, before) = (inst.time(), inst.save_state());
        let f = inst.fname(Op::DoStep);
        for (h, shown) in [
            (0.0, "0"),
            (-H, "-0.1"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(inst.do_step(t, h), Status::Error, "h = {h}");
            assert_eq!(
                errors(&log).last().unwrap(),
                &format!("{f}: communicationStepSize must be finite and > 0, got {shown}")
            );
            assert_eq!(inst.phase(), Phase::StepComplete);
            assert_eq!(inst.save_state(), before);
        }
        // The smallest step there is goes.
        assert_eq!(inst.do_step(t, f64::MIN_POSITIVE), Status::Ok);
    }
}

#[test]
fn variable_rules_with_each_versions_names() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        let (real, int) = match version {
            FmiVersion::Fmi2 => ("Real", "Integer"),
            FmiVersion::Fmi3 => ("Float64", "Int32"),
        };
        let set_real = inst.fname(Op::Set(Real));
        let get_int = inst.fname(Op::Get(Integer));
        let exit = inst.fname(Op::ExitInitializationMode);
        drive(&mut inst, Phase::InitializationMode);
        assert_eq!(inst.set_real(&[U, 99], &[5.0, 1.0]), Status::Error);
        assert_eq!(inst.get_integer(&[P], &mut [0]), Status::Error);
        assert_eq!(inst.set_real(&[Y], &[1.0]), Status::Error);
        assert_eq!(inst.set_real(&[U], &[f64::NAN]), Status::Error);
        let mut u = [7.0];
        assert_eq!(inst.get_real(&[U], &mut u), Status::Ok);
        assert_eq!(u, [0.0], "refused sets set nothing");
        // Calculated values are calculated before they are read in initialization mode.
        let mut c = [0.0];
        assert_eq!(inst.get_real(&[C], &mut c), Status::Ok);
        assert_eq!(c, [2.0]);
        assert_eq!(inst.get_string(&[TXT]), Status::Ok);
        assert_eq!(inst.strings()[0].to_str().unwrap(), "x:3");
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(
            inst.model().calculations,
            1,
            "nothing changed since: no second calculation"
        );
        assert_eq!(inst.set_integer(&[N], &[4]), Status::Error);
        assert_eq!(
            errors(&log),
            [
                format!("{set_real}: unknown value reference 99"),
                format!("{get_int}: value reference 0 is p of type {real}, not {int}"),
                format!("{set_real}: y cannot be set in state InitializationMode: variables of causality Output cannot be set"),
                format!("{set_real}: u: must be finite, got NaN"),
                format!(
                    "{}: n cannot be set in state {}: a fixed parameter can only be set before {exit}",
                    inst.fname(Op::Set(Integer)),
                    Phase::StepComplete.name(version)
                ),
            ]
        );
    }
}

#[test]
fn a_tunable_parameter_set_between_steps_is_tuned_or_rolled_back() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        drive(&mut inst, Phase::StepComplete);
        assert_eq!(inst.set_real(&[G, U], &[3.0, 2.0]), Status::Ok);
        assert_eq!(inst.set_real(&[G, U], &[-1.0, 5.0]), Status::Error);
        let mut v = [0.0; 2];
        assert_eq!(inst.get_real(&[G, U], &mut v), Status::Ok);
        assert_eq!(v, [3.0, 2.0], "the previous values stay in force");
        assert_eq!(
            errors(&log),
            [format!(
                "{}: g: must be at least 0; the previous values stay in force",
                inst.fname(Op::Set(Real))
            )]
        );
        // Not recalculated: tuning goes through `tune`.
        assert_eq!(inst.model().calculations, 1);
    }
}

#[test]
fn a_warning_of_the_model_is_the_status_of_its_step() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        drive(&mut inst, Phase::StepComplete);
        assert_eq!(inst.set_real(&[U], &[20.0]), Status::Ok);
        assert_eq!(inst.do_step(H, H), Status::Warning);
        assert_eq!(inst.do_step(2.0 * H, H), Status::Warning);
        assert_eq!(inst.set_real(&[U], &[1.0]), Status::Ok);
        assert_eq!(inst.do_step(3.0 * H, H), Status::Ok);
        let w: Vec<_> = log
            .borrow()
            .iter()
            .filter(|e| e.0 == Status::Warning)
            .map(|e| format!("{}: {}", e.1, e.2))
            .collect();
        assert_eq!(w, ["logStatusWarning: u above 10"; 2]);
    }
}

#[test]
fn fmi3_has_the_independent_variable_time_and_reads_start_values_when_instantiated() {
    let (mut inst, log) = instance(FmiVersion::Fmi3);
    let time = independent_variable(VARIABLES);
    assert_eq!(
        (time.name, time.vr, time.causality),
        ("time", 11, Causality::Independent)
    );
    assert_eq!(
        inst.variables().count(),
        VARIABLES.len() + 1 + BLOCKS.ports.len()
    );
    let mut v = [f64::NAN; 3];
    assert_eq!(
        inst.get_real(&[P, U, time.vr], &mut v),
        Status::Ok,
        "start values in Instantiated"
    );
    assert_eq!(v, [1.0, 0.0, 0.0]);
    assert_eq!(inst.get_real(&[Y], &mut [0.0]), Status::Error);
    assert_eq!(inst.set_real(&[time.vr], &[1.0]), Status::Error);
    assert_eq!(
        inst.enter_initialization_mode_with(None, 0.5, None),
        Status::Ok
    );
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
    assert_eq!(inst.do_step(0.5, 0.25), Status::Ok);
    assert_eq!(inst.get_real(&[time.vr, C], &mut v[..2]), Status::Ok);
    assert_eq!(v[..2], [0.75, 2.0]);
    assert_eq!(inst.get_integer(&[time.vr], &mut [0]), Status::Error);
    assert_eq!(
        errors(&log),
        [
            "fmi3GetFloat64: y has no start value, so nothing to read in state Instantiated; it is calculated from fmi3EnterInitializationMode on",
            "fmi3SetFloat64: time cannot be set in state Instantiated: variables of causality Independent cannot be set",
            "fmi3GetInt32: value reference 11 is time of type Float64, not Int32",
        ]
    );
    // FMI 2.0 has no such variable.
    let (mut inst2, log2) = instance(FmiVersion::Fmi2);
    drive(&mut inst2, Phase::StepComplete);
    assert_eq!(inst2.get_real(&[time.vr], &mut [0.0]), Status::Error);
    assert_eq!(errors(&log2), ["fmi2GetReal: unknown value reference 11"]);
    assert_eq!(inst2.variables().count(), VARIABLES.len());
}

#[test]
fn start_values_are_applied_and_reapplied_by_reset() {
    for version in VERSIONS {
        let mut inst = instance(version).0;
        let mut n = [0];
        drive(&mut inst, Phase::InitializationMode);
        assert_eq!(inst.get_integer(&[N], &mut n), Status::Ok);
        assert_eq!(n, [3]);
        assert_eq!(inst.set_integer(&[N], &[9]), Status::Ok);
        assert_eq!(inst.set_string(&[LABEL], &["a%s"]), Status::Ok);
        assert_eq!(inst.reset(), Status::Ok);
        drive(&mut inst, Phase::InitializationMode);
        assert_eq!(inst.get_integer(&[N], &mut n), Status::Ok);
        assert_eq!(inst.get_string(&[LABEL]), Status::Ok);
        assert_eq!((n[0], inst.strings()[0].to_str().unwrap()), (3, "x"));
    }
}

#[test]
fn fmu_states_restore_everything_in_any_instance_of_either_version() {
    for (from, to) in [
        (FmiVersion::Fmi2, FmiVersion::Fmi3),
        (FmiVersion::Fmi3, FmiVersion::Fmi2),
        (FmiVersion::Fmi3, FmiVersion::Fmi3),
    ] {
        let mut a = instance(from).0;
        drive(&mut a, Phase::InitializationMode);
        assert_eq!(a.set_real(&[U], &[3.0]), Status::Ok);
        assert_eq!(a.set_string(&[LABEL], &["s"]), Status::Ok);
        assert_eq!(a.exit_initialization_mode(), Status::Ok);
        assert_eq!(a.do_step(0.0, H), Status::Ok);
        let saved = a.save_state();
        let expected = continuation(&mut a);
        let mut b = instance(to).0;
        drive(&mut b, Phase::Terminated);
        b.load_state(&saved).unwrap();
        assert_eq!(b.phase(), Phase::StepComplete);
        assert_eq!(continuation(&mut b), expected, "{from:?} -> {to:?}");
        // All or nothing: a corrupt state changes nothing.
        let mut c = instance(to).0;
        drive(&mut c, Phase::StepComplete);
        let before = c.save_state();
        let mut bad = saved.clone();
        bad.truncate(saved.len() - 9);
        assert!(c.load_state(&bad).is_err());
        assert_eq!(c.save_state(), before);
    }
}

#[test]
fn the_independent_value_reference_is_one_above_the_largest() {
    assert_eq!(independent_value_reference(&[]), 0);
    assert_eq!(independent_value_reference(VARIABLES), 11);
    assert_eq!(independent_value_reference(&VARIABLES[..3]), 3);
}

#[test]
fn block_ports_sizes_scalars_and_state() {
    let (mut inst, log) = instance(FmiVersion::Fmi3);
    // N = 1: the scalar input and its one-element block are one value.
    assert_eq!(inst.set_real(&[U], &[3.0]), Status::Ok);
    let mut b = [0.0];
    assert_eq!(inst.get_real(&[U_BLOCK], &mut b), Status::Ok);
    assert_eq!(b, [3.0]);
    assert_eq!(inst.set_real(&[U_BLOCK], &[4.0]), Status::Ok);
    assert_eq!(inst.get_real(&[U], &mut b), Status::Ok);
    assert_eq!(b, [4.0]);
    // N = 0 and beyond max: refused, naming samples_per_step.
    assert_eq!(inst.set_uint64(&[SPS], &[0]), Status::Error);
    assert!(errors(&log)
        .last()
        .unwrap()
        .contains("samples_per_step: must be in [1, 1000], got 0"));
    assert_eq!(inst.set_uint64(&[SPS], &[1001]), Status::Error);
    // Configuration Mode: N = 4; the input block takes the scalar's value.
    assert_eq!(inst.enter_configuration_mode(), Status::Ok);
    assert_eq!(inst.set_real(&[U], &[1.0]), Status::Error);
    assert_eq!(inst.set_uint64(&[SPS], &[4]), Status::Ok);
    assert_eq!(inst.exit_configuration_mode(), Status::Ok);
    let mut n = [0u64];
    assert_eq!(inst.get_uint64(&[SPS], &mut n), Status::Ok);
    assert_eq!(n, [4]);
    let mut u4 = [0.0; 4];
    assert_eq!(inst.get_real(&[U_BLOCK], &mut u4), Status::Ok);
    assert_eq!(u4, [4.0; 4]);
    // a scalar input that a block replaces, with N > 1
    assert_eq!(inst.set_real(&[U], &[1.0]), Status::Error);
    let e = errors(&log).last().unwrap().clone();
    assert!(
        e.contains(
            "fmi3SetFloat64: u cannot be set with samples_per_step = 4: u_block replaces it"
        ),
        "{e}"
    );
    // wrong nValues, naming the array
    assert_eq!(inst.set_real(&[U_BLOCK], &[1.0; 3]), Status::Error);
    let e = errors(&log).last().unwrap().clone();
    assert!(
        e.contains("nValues = 3")
            && e.contains("u_block of 4 elements each")
            && e.contains("need 4"),
        "{e}"
    );
    assert_eq!(inst.get_real(&[P, U_BLOCK], &mut [0.0; 4]), Status::Error);
    assert!(errors(&log).last().unwrap().contains("need 5"));
    // non-finite element, named with its index
    assert_eq!(
        inst.set_real(&[G, U_BLOCK], &[1.0, 1.0, 2.0, f64::NAN, 4.0]),
        Status::Error
    );
    assert!(errors(&log)
        .last()
        .unwrap()
        .contains("u_block[2]: must be finite"));
    // the structural parameter is fixed after Instantiated, and the refusal says so
    assert_eq!(enter(&mut inst), Status::Ok);
    assert_eq!(inst.set_uint64(&[SPS], &[2]), Status::Error);
    assert_eq!(
        errors(&log).last().unwrap(),
        "fmi3SetUInt64: not allowed in state InitializationMode: samples_per_step is a \
         structural parameter, which can be set only in Instantiated or in ConfigurationMode \
         (fmi3EnterConfigurationMode)"
    );
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
    assert_eq!(
        inst.set_real(&[G, U_BLOCK], &[1.0, 1.0, 2.0, 3.0, 4.0]),
        Status::Ok
    );
    assert_eq!(inst.do_step(0.0, 0.4), Status::Ok);
    let mut y = [0.0; 5];
    assert_eq!(inst.get_real(&[Y_BLOCK, Y], &mut y), Status::Ok);
    let expect = [0.1, 0.1 + 0.2, 0.1 + 0.2 + 0.30000000000000004, 0.0];
    assert!((y[0] - expect[0]).abs() < 1e-15 && (y[3] - 1.0).abs() < 1e-15 && y[4] == y[3]);
    // check_step refuses before anything changes, without an error state
    assert_eq!(inst.do_step(0.4, 2.0), Status::Error);
    assert_eq!(inst.phase(), Phase::StepComplete);
    // state: blocks and N saved and restored, in an instance with another N
    let saved = inst.save_state();
    assert_eq!(inst.do_step(0.4, 0.4), Status::Ok);
    let mut after = [0.0; 4];
    assert_eq!(inst.get_real(&[Y_BLOCK], &mut after), Status::Ok);
    let (mut other, _) = instance(FmiVersion::Fmi3);
    other.load_state(&saved).unwrap();
    assert_eq!(other.samples_per_step(), 4);
    assert_eq!(other.do_step(0.4, 0.4), Status::Ok);
    let mut again = [0.0; 4];
    assert_eq!(other.get_real(&[Y_BLOCK], &mut again), Status::Ok);
    assert_eq!(after.map(f64::to_bits), again.map(f64::to_bits));
    let _ = expect;
    // FMI 2.0 exposes none of it
    let (mut v2, _) = instance(FmiVersion::Fmi2);
    assert_eq!(v2.set_real(&[U_BLOCK], &[1.0]), Status::Error);
    assert_eq!(v2.set_uint64(&[SPS], &[2]), Status::Error);
}

#[test]
fn input_derivatives_are_used_by_the_next_step_only() {
    let (mut inst, log) = instance(FmiVersion::Fmi2);
    drive(&mut inst, Phase::StepComplete);
    assert_eq!(inst.set_real(&[U], &[3.0]), Status::Ok);
    assert_eq!(inst.set_input_derivatives(&[U], &[1], &[4.0]), Status::Ok);
    let y = |inst: &mut Instance<Model>| {
        let mut v = [0.0];
        assert_eq!(inst.get_real(&[Y], &mut v), Status::Ok);
        v[0]
    };
    let (y0, t) = (y(&mut inst), inst.time());
    assert_eq!(inst.do_step(t, H), Status::Ok);
    let y1 = y(&mut inst);
    assert_eq!(
        y1 - y0,
        2.0 * (3.0 * H + 4.0 * H * H / 2.0),
        "g·(u·h + du·h²/2)"
    );
    assert_eq!(inst.do_step(t + H, H), Status::Ok);
    assert_eq!(
        y(&mut inst) - y1,
        2.0 * 3.0 * H,
        "held again after the step"
    );
    let f = inst.fname(Op::SetInputDerivatives);
    let n0 = log.borrow().len();
    assert_eq!(
        inst.set_input_derivatives(&[U], &[2], &[1.0]),
        Status::Warning
    );
    assert_eq!(
        log.borrow()[n0].2,
        format!("{f}: u (order 2) not used: the inputs are interpolated linearly over the step (first derivatives only)")
    );
    assert_eq!(inst.model().du, 0.0);
    for (vrs, orders, values, message) in [
        (
            &[U][..],
            &[0][..],
            &[1.0][..],
            format!("{f}: u: order 0, must be at least 1"),
        ),
        (
            &[Y],
            &[1],
            &[1.0],
            format!("{f}: value reference {Y} (y) is not a continuous Real input"),
        ),
        (
            &[99],
            &[1],
            &[1.0],
            format!("{f}: unknown value reference 99"),
        ),
        (&[U], &[1], &[f64::NAN], format!("{f}: u: derivative NaN")),
        (
            &[U],
            &[1, 1],
            &[1.0],
            format!("{f}: 1 value references take as many orders and values, not 2 and 1"),
        ),
    ] {
        let n0 = log.borrow().len();
        assert_eq!(
            inst.set_input_derivatives(vrs, orders, values),
            Status::Error
        );
        assert_eq!(log.borrow()[n0].2, message);
        assert_eq!(inst.model().du, 0.0);
    }
    let (mut inst3, _) = instance(FmiVersion::Fmi3);
    drive(&mut inst3, Phase::StepComplete);
    assert_eq!(
        inst3.set_input_derivatives(&[U], &[1], &[1.0]),
        Status::Error
    );
}

#[test]
fn output_derivatives_are_the_models_up_to_the_declared_order() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        drive(&mut inst, Phase::StepComplete);
        assert_eq!(inst.set_real(&[U], &[3.0]), Status::Ok);
        let t = inst.time();
        assert_eq!(inst.do_step(t, H), Status::Ok);
        let mut d = [0.0];
        assert_eq!(inst.get_output_derivatives(&[Y], &[1], &mut d), Status::Ok);
        assert_eq!(d, [2.0 * 3.0], "y' = g·u");
        let f = inst.fname(Op::GetOutputDerivatives);
        let real = super::machine::type_name(version, Real);
        for (vrs, orders, message) in [
            (
                &[Y][..],
                &[2][..],
                format!("{f}: y: order 2, and maxOutputDerivativeOrder is 1"),
            ),
            (
                &[Y],
                &[0],
                format!("{f}: y: order 0, and maxOutputDerivativeOrder is 1"),
            ),
            (
                &[U],
                &[1],
                format!("{f}: value reference {U} (u) is not a continuous {real} output"),
            ),
            (&[99], &[1], format!("{f}: unknown value reference 99")),
            (
                &[Y],
                &[1, 1],
                format!("{f}: 1 value references take as many orders and values, not 2 and 1"),
            ),
        ] {
            let n0 = log.borrow().len();
            assert_eq!(
                inst.get_output_derivatives(vrs, orders, &mut d),
                Status::Error
            );
            assert_eq!(
                log.borrow()[n0..]
                    .iter()
                    .map(|e| e.2.clone())
                    .collect::<Vec<_>>(),
                [message]
            );
        }
    }
}

/// Through Initialization Mode into Step Mode with the experiment `[start, stop]`.
fn started(inst: &mut Instance<Model>, start: f64, stop: Option<f64>) {
    let entered = match inst.version() {
        FmiVersion::Fmi2 => {
            assert_eq!(inst.setup_experiment(None, start, stop), Status::Ok);
            inst.enter_initialization_mode()
        }
        FmiVersion::Fmi3 => inst.enter_initialization_mode_with(None, start, stop),
    };
    assert_eq!(entered, Status::Ok);
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
}

/// The layer's tolerance on times, written out here: 1e-9 relative to the time compared with,
/// and 1e-9 absolute below |t| = 1 (masters accumulate `t += h`, which drifts from `k·h` by
/// rounding, by about an ulp of t per step).
const TIME_TOL: f64 = 1e-9;

#[test]
fn a_communication_point_continues_the_last_step_within_the_tolerance_inclusive() {
    for version in VERSIONS {
        for (start, offset, continues) in [
            // at t = 0 the tolerance is the absolute 1e-9, and a point exactly that far continues
            (0.0, TIME_TOL, true),
            (0.0, -TIME_TOL, true),
            (0.0, 2.0 * TIME_TOL, false),
            (0.0, -2.0 * TIME_TOL, false),
            // at t = 1e6 it is 1e-9 · 1e6 = 1e-3: relative, not 1e-9 absolute
            (1e6, 0.5e-3, true),
            (1e6, -0.5e-3, true),
            (1e6, 2e-3, false),
        ] {
            let (mut inst, log) = instance(version);
            started(&mut inst, start, None);
            let before = inst.save_state();
            let t = start + offset;
            let what = format!("{version:?}: a step from {t} after {start}");
            if continues {
                assert_eq!(inst.do_step(t, H), Status::Ok, "{what}");
                assert_eq!(
                    inst.time(),
                    t + H,
                    "{what}: the step starts where the master says"
                );
            } else {
                assert_eq!(inst.do_step(t, H), Status::Error, "{what}");
                assert_eq!(
                    errors(&log),
                    [format!(
                        "{}: currentCommunicationPoint {} does not continue the last step, which ended at {}",
                        inst.fname(Op::DoStep),
                        crate::num(t),
                        crate::num(start)
                    )],
                    "{what}"
                );
                assert_eq!(
                    (inst.phase(), inst.save_state()),
                    (Phase::StepComplete, before)
                );
            }
        }
    }
}

/// With a stopTime (`fmi2SetupExperiment` with stopTimeDefined, `fmi3EnterInitializationMode`
/// with stopTimeDefined) no step may end after it: a step may end at it, or within the time
/// tolerance after it (a master's accumulated time), never beyond; a refused step changes
/// nothing.
#[test]
fn a_step_may_end_at_the_stop_time_or_within_the_tolerance_after_it_never_beyond() {
    for version in VERSIONS {
        let refusal = |inst: &Instance<Model>, t: f64, end: f64, stop: f64| {
            format!(
                "{}: the step [{}, {}] s ends after the stopTime {} s declared at {}; the instance is unchanged",
                inst.fname(Op::DoStep),
                crate::num(t),
                crate::num(end),
                crate::num(stop),
                inst.fname(Op::SetupExperiment)
            )
        };
        // Steps up to stopTime go; the one after it does not.
        let (mut inst, log) = instance(version);
        started(&mut inst, 0.0, Some(1.0));
        assert_eq!(inst.do_step(0.0, 0.5), Status::Ok);
        assert_eq!(
            inst.do_step(0.5, 0.5),
            Status::Ok,
            "ends exactly at stopTime"
        );
        assert_eq!(inst.time(), 1.0);
        let before = inst.save_state();
        assert_eq!(inst.do_step(1.0, 0.5), Status::Error);
        assert_eq!(errors(&log), [refusal(&inst, 1.0, 1.5, 1.0)]);
        assert_eq!(
            (inst.phase(), inst.save_state()),
            (Phase::StepComplete, before)
        );
        // The tolerance after stopTime: 1e-9 · max(|stopTime|, 1), inclusive.
        for (stop, h, goes) in [
            // ends at stopTime + 1e-9 exactly (the same sum the layer forms)
            (1.0, 1.0 + TIME_TOL, true),
            (1.0, 1.0 + 2.0 * TIME_TOL, false),
            (1.0, 1.5, false),
            // relative: 1e-9 · 1e3 = 1e-6 after a stopTime of 1e3
            (1e3, 1e3 + 0.5e-6, true),
            (1e3, 1e3 + 2e-6, false),
        ] {
            let (mut inst, log) = instance(version);
            started(&mut inst, 0.0, Some(stop));
            let before = inst.save_state();
            let what = format!("{version:?}: a step [0, {h}] with stopTime {stop}");
            if goes {
                assert_eq!(inst.do_step(0.0, h), Status::Ok, "{what}");
                assert_eq!(inst.time(), h, "{what}");
            } else {
                assert_eq!(inst.do_step(0.0, h), Status::Error, "{what}");
                assert_eq!(errors(&log), [refusal(&inst, 0.0, h, stop)], "{what}");
                assert_eq!(inst.save_state(), before, "{what}");
            }
        }
    }
}

#[test]
fn outputs_and_calculated_parameters_read_in_initialization_mode_follow_the_parameters_set() {
    // However many of them one call reads.
    for version in VERSIONS {
        let mut inst = instance(version).0;
        drive(&mut inst, Phase::InitializationMode);
        assert_eq!(inst.set_real(&[P], &[3.0]), Status::Ok);
        let mut v = [f64::NAN; 2];
        assert_eq!(inst.get_real(&[C, Y], &mut v), Status::Ok);
        assert_eq!(v, [6.0, 0.0], "c = 2·p, y = 0 at the start");
        assert_eq!(inst.set_real(&[P], &[4.0]), Status::Ok);
        let mut v = [f64::NAN; 4];
        assert_eq!(inst.get_real(&[Y, C, C, Y], &mut v), Status::Ok);
        assert_eq!(v, [0.0, 8.0, 8.0, 0.0]);
        assert_eq!(inst.model().calculations, 2, "once per change of p");
    }
}

/// FMI 3.0 `fmi3GetFloat64` with arrays: the values in the order of the value references, N
/// for each block port; `time` (the layer's value) wherever it is among them.
#[test]
fn a_get_with_block_ports_gives_each_value_in_its_place_time_among_them() {
    let (mut inst, log) = instance(FmiVersion::Fmi3);
    let time = independent_value_reference(VARIABLES);
    assert_eq!(inst.set_uint64(&[SPS], &[3]), Status::Ok);
    started(&mut inst, 0.5, None);
    let u = [1.0, 2.0, 3.0];
    assert_eq!(inst.set_real(&[U_BLOCK], &u), Status::Ok);
    let h = 0.3;
    assert_eq!(inst.do_step(0.5, h), Status::Ok);
    let mut one = |vr: u32, n: usize| {
        let mut v = vec![f64::NAN; n];
        assert_eq!(inst.get_real(&[vr], &mut v), Status::Ok, "vr {vr}");
        v
    };
    let t = one(time, 1);
    assert_eq!(t, [0.5 + h], "time alone: the end of the last step");
    let (p, c, ub, yb) = (one(P, 1), one(C, 1), one(U_BLOCK, 3), one(Y_BLOCK, 3));
    assert_eq!((p[0], c[0], &ub[..]), (1.0, 2.0, &u[..]));
    // y after sub-interval j: g·(h/N)·(u_0 + … + u_j), g = 2
    for (j, y) in yb.iter().enumerate() {
        let expected = 2.0 * (h / 3.0) * u[..=j].iter().sum::<f64>();
        assert!(
            (y - expected).abs() < 1e-15,
            "y_block[{j}] = {y}, {expected}"
        );
    }
    let vrs = [time, P, U_BLOCK, time, Y_BLOCK, C, time];
    let mut all = [f64::NAN; 11];
    assert_eq!(inst.get_real(&vrs, &mut all), Status::Ok);
    let expected: Vec<f64> = [&t[..], &p[..], &ub[..], &t[..], &yb[..], &c[..], &t[..]].concat();
    assert_eq!(all.to_vec(), expected);
    // and without block ports
    let mut v = [f64::NAN; 3];
    assert_eq!(inst.get_real(&[time, C, time], &mut v), Status::Ok);
    assert_eq!(v, [t[0], c[0], t[0]]);
    assert!(errors(&log).is_empty(), "{:?}", errors(&log));
}

/// A set with block ports is all or nothing: any non-finite value refuses it (the first
/// named), however many there are; the scalars among the blocks take the values in their
/// places (tunable parameters through `tune`, between steps).
#[test]
fn a_set_with_block_ports_refuses_any_non_finite_value_and_takes_each_from_its_place() {
    let (mut inst, log) = instance(FmiVersion::Fmi3);
    assert_eq!(inst.set_uint64(&[SPS], &[3]), Status::Ok);
    let f = inst.fname(Op::Set(Real));
    let before = inst.save_state();
    let (nan, inf) = (f64::NAN, f64::INFINITY);
    for (vrs, values, named) in [
        (
            &[U_BLOCK][..],
            &[nan, nan, nan][..],
            "u_block[0]: must be finite, got NaN",
        ),
        (
            &[U_BLOCK],
            &[1.0, inf, -inf],
            "u_block[1]: must be finite, got inf",
        ),
        (
            &[G, U_BLOCK],
            &[nan, 1.0, -inf, 2.0],
            "g: must be finite, got NaN",
        ),
        (
            &[P, U_BLOCK],
            &[1.0, 1.0, 2.0, nan],
            "u_block[2]: must be finite, got NaN",
        ),
    ] {
        assert_eq!(inst.set_real(vrs, values), Status::Error, "{values:?}");
        assert_eq!(errors(&log).last().unwrap(), &format!("{f}: {named}"));
        assert_eq!(inst.save_state(), before, "{values:?}: nothing set");
    }
    let get = |inst: &mut Instance<Model>, vrs: &[u32], n: usize| {
        let mut v = vec![f64::NAN; n];
        assert_eq!(inst.get_real(vrs, &mut v), Status::Ok);
        v
    };
    // Instantiated: the fixed p and the tunable g after a block
    assert_eq!(
        inst.set_real(&[U_BLOCK, P, G], &[1.0, 2.0, 3.0, 4.0, 5.0]),
        Status::Ok
    );
    assert_eq!(
        get(&mut inst, &[G, P, U_BLOCK], 5),
        [5.0, 4.0, 1.0, 2.0, 3.0]
    );
    // between steps: g tuned, after the block
    started(&mut inst, 0.0, None);
    assert_eq!(
        inst.set_real(&[U_BLOCK, G], &[1.5, 2.5, 3.5, 9.0]),
        Status::Ok
    );
    assert_eq!(get(&mut inst, &[G, U_BLOCK], 4), [9.0, 1.5, 2.5, 3.5]);
    assert_eq!(
        inst.set_real(&[U_BLOCK, G], &[1.0, 1.0, 1.0, -1.0]),
        Status::Error
    );
    assert_eq!(
        errors(&log).last().unwrap(),
        &format!("{f}: g: must be at least 0; the previous values stay in force")
    );
    assert_eq!(get(&mut inst, &[G, U_BLOCK], 4), [9.0, 1.5, 2.5, 3.5]);
}

#[test]
fn samples_per_step_takes_its_declared_range_bounds_included() {
    let (mut inst, log) = instance(FmiVersion::Fmi3);
    for n in [1, 1000, 2] {
        assert_eq!(inst.set_uint64(&[SPS], &[n]), Status::Ok, "{n}");
        assert_eq!(inst.samples_per_step(), n);
        let mut u = vec![f64::NAN; n as usize];
        assert_eq!(inst.get_real(&[U_BLOCK], &mut u), Status::Ok);
        assert!(
            u.iter().all(|&x| x == 0.0),
            "the input block takes u's value"
        );
    }
    for n in [0, 1001] {
        assert_eq!(inst.set_uint64(&[SPS], &[n]), Status::Error, "{n}");
        assert_eq!(
            errors(&log).last().unwrap(),
            &format!("fmi3SetUInt64: samples_per_step: must be in [1, 1000], got {n}")
        );
        assert_eq!(inst.samples_per_step(), 2, "unchanged");
    }
}

/// A step whose end overflows (t and h finite, t + h not) is refused and changes nothing: the
/// time stays finite, so the instance's state restores (a state with an infinite time is
/// corrupt) and only the end of the last step continues it.
#[test]
fn a_step_whose_end_is_beyond_the_largest_finite_time_is_refused() {
    for version in VERSIONS {
        let (mut inst, log) = instance(version);
        let t = 1.5e308;
        started(&mut inst, t, None);
        let before = inst.save_state();
        assert_eq!(inst.do_step(t, 1e308), Status::Error);
        assert_eq!(
            errors(&log),
            [format!(
                "{}: the step [1.5e308, inf] s ends beyond the largest finite time; the instance is unchanged",
                inst.fname(Op::DoStep)
            )]
        );
        assert_eq!(
            (inst.phase(), inst.save_state()),
            (Phase::StepComplete, before)
        );
        // up to the largest finite time it goes, and the state restores
        let h = f64::MAX - t;
        assert_eq!(inst.do_step(t, h), Status::Ok);
        assert_eq!(inst.time(), f64::MAX);
        let saved = inst.save_state();
        assert_eq!(inst.load_state(&saved), Ok(()));
        // a point far from it does not continue it
        assert_eq!(inst.do_step(0.0, H), Status::Error);
    }
}
