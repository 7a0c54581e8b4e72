//! Unit tests of the core's Model Exchange, on a small ME model without a shared library: the
//! ME state machine table against the standards' ME tables written out independently here
//! (FMI 2.0.4 §3.2.3, FMI 3.0.2 §3.2, the Reference FMUs' masks), every operation in every ME
//! phase of both versions, the transitions, tunable parameters only in Event Mode, the state
//! vector's checks, and FMU states that do not cross interfaces.

use super::machine::{allowed, OPS, VERSIONS};
use super::test_support::{enter_initialization, recorded, variable, Log};
use super::*;
use crate::{
    Causality, CoSimModel, Context, ContinuousState, Start, StateReader, StateWriter, VarType,
    Variability, Variable,
};

const fn var(
    name: &'static str,
    vr: u32,
    causality: Causality,
    variability: Variability,
    start: Option<Start>,
) -> Variable {
    variable(name, vr, VarType::Real, causality, variability, start)
}

use Causality::*;
use Variability::*;

const P: u32 = 0;
const G: u32 = 1;
const U: u32 = 2;
const X0: u32 = 3;
const X1: u32 = 4;
const DX0: u32 = 5;
const DX1: u32 = 6;
const Y: u32 = 7;

const VARIABLES: &[Variable] = &[
    var("p", P, Parameter, Fixed, Some(Start::Real(1.0))),
    var("g", G, Parameter, Tunable, Some(Start::Real(2.0))),
    var("u", U, Input, Continuous, Some(Start::Real(0.0))),
    var("x0", X0, Output, Continuous, None),
    var("x1", X1, Output, Continuous, None),
    var("der(x0)", DX0, Local, Continuous, None),
    var("der(x1)", DX1, Local, Continuous, None),
    var("y", Y, Output, Continuous, None),
];

/// x0' = g·u − p·x0, x1' = x0; y = x1 + t (the time-dependent output). `calculate` refuses
/// p < 0 (and starts at x = (p, 0)), `tune` refuses g < 0.
#[derive(Default)]
struct MeModel {
    p: f64,
    g: f64,
    u: f64,
    x: [f64; 2],
    t: f64,
    y: f64,
    /// The experiment's start as the last `set_time` was told it (`ctx.start_time`).
    start_seen: Option<f64>,
}

impl CoSimModel for MeModel {
    const MODEL_IDENTIFIER: &'static str = "MeTest";
    const GUID: &'static str = "{me-test}";
    const VARIABLES: &'static [Variable] = VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] =
        &["logStatusWarning", "logStatusError", "logInfo", "logCalls"];
    const MODEL_EXCHANGE: bool = true;
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = true;
    const CONTINUOUS_STATES: &'static [ContinuousState] = &[
        ContinuousState {
            state: X0,
            derivative: DX0,
            nominal: 1.0,
        },
        ContinuousState {
            state: X1,
            derivative: DX1,
            nominal: 10.0,
        },
    ];

    fn new() -> Self {
        MeModel::default()
    }
    fn continuous_states(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x);
    }
    fn set_continuous_states(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
        self.y = self.x[1] + self.t;
    }
    fn derivatives(&self, dx: &mut [f64]) {
        dx[0] = self.g * self.u - self.p * self.x[0];
        dx[1] = self.x[0];
    }
    fn partial_derivative(&self, unknown: u32, known: u32) -> f64 {
        match (unknown, known) {
            (DX0, U) => self.g,
            (DX0, X0) => -self.p,
            (DX1, X0) | (X0, X0) | (X1, X1) | (Y, X1) => 1.0,
            _ => 0.0,
        }
    }
    fn set_time(&mut self, ctx: &Context, t: f64) -> Result<(), String> {
        self.start_seen = Some(ctx.start_time);
        self.t = t;
        self.y = self.x[1] + t;
        Ok(())
    }
    fn get_real(&self, vr: u32) -> f64 {
        let mut dx = [0.0; 2];
        self.derivatives(&mut dx);
        match vr {
            P => self.p,
            G => self.g,
            U => self.u,
            X0 => self.x[0],
            X1 => self.x[1],
            DX0 => dx[0],
            DX1 => dx[1],
            Y => self.y,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn set_real(&mut self, vr: u32, x: f64) {
        match vr {
            P => self.p = x,
            G => self.g = x,
            U => self.u = x,
            X0 => self.x[0] = x,
            X1 => self.x[1] = x,
            Y => self.y = x,
            DX0 | DX1 => {}
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn calculate(&mut self, _ctx: &Context) -> Result<(), String> {
        if self.p < 0.0 {
            return Err("p: must be at least 0".into());
        }
        self.x = [self.p, 0.0];
        self.y = self.t;
        Ok(())
    }
    fn tune(&mut self, _ctx: &Context) -> Result<(), String> {
        if self.g < 0.0 {
            return Err("g: must be at least 0".into());
        }
        Ok(())
    }
    fn do_step(&mut self, _ctx: &Context, _t: f64, h: f64) -> Result<(), String> {
        let mut dx = [0.0; 2];
        self.derivatives(&mut dx);
        self.x[0] += h * dx[0];
        self.x[1] += h * dx[1];
        Ok(())
    }
    fn save_state(&self, w: &mut StateWriter) {
        w.f64(self.t);
    }
    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.t = r.f64()?;
        Ok(())
    }
}

fn instance(version: FmiVersion, interface: Interface) -> (Instance<MeModel>, Log) {
    recorded(version, interface)
}

fn me(version: FmiVersion) -> (Instance<MeModel>, Log) {
    instance(version, Interface::ModelExchange)
}

fn enter(inst: &mut Instance<MeModel>) -> Status {
    enter_initialization(inst, 0.0)
}

/// The phases a Model Exchange instance can be in (Configuration Mode: FMI 3.0, from
/// Instantiated; FMI 2.0 has none: both checked as set directly, the model has no structural
/// parameters).
const ME_PHASES: [Phase; 7] = [
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::EventMode,
    Phase::ContinuousTimeMode,
    Phase::Terminated,
    Phase::Error,
    Phase::ConfigurationMode,
];

/// The solver's time of a driven instance in Event or Continuous-Time Mode.
const T: f64 = 0.25;

/// Drives a fresh ME instance into `phase` by the shortest legal sequence.
fn drive(inst: &mut Instance<MeModel>, phase: Phase) {
    match phase {
        Phase::Instantiated => {}
        Phase::InitializationMode => assert_eq!(enter(inst), Status::Ok),
        Phase::EventMode | Phase::ContinuousTimeMode | Phase::Terminated => {
            assert_eq!(enter(inst), Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Ok);
            assert_eq!(inst.phase(), Phase::EventMode);
            assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
            assert_eq!(inst.set_real(&[U], &[1.0]), Status::Ok);
            assert_eq!(inst.set_time(T), Status::Ok);
            assert_eq!(inst.set_continuous_states(&[0.5, 0.125]), Status::Ok);
            assert_eq!(inst.completed_integrator_step(), Ok((false, false)));
            match phase {
                Phase::EventMode => assert_eq!(inst.enter_event_mode(), Status::Ok),
                Phase::Terminated => assert_eq!(inst.terminate(), Status::Ok),
                _ => {}
            }
        }
        Phase::Error => {
            assert_eq!(inst.set_real(&[P], &[-1.0]), Status::Ok);
            assert_eq!(enter(inst), Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Error);
        }
        // The model has no structural parameters: set directly, to check the table there.
        Phase::ConfigurationMode => inst.phase = Phase::ConfigurationMode,
        Phase::StepComplete | Phase::StepFailed => unreachable!("Co-Simulation phases"),
    }
    assert_eq!(inst.phase(), phase);
}

/// The standards' ME tables, written out here: may `op` be called in `phase`?
fn standard_allows(version: FmiVersion, op: Op, phase: Phase) -> bool {
    use FmiVersion::{Fmi2, Fmi3};
    use Phase::*;
    let solving = matches!(phase, EventMode | ContinuousTimeMode);
    let readable = matches!(
        phase,
        InitializationMode | EventMode | ContinuousTimeMode | Terminated
    );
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
        (Fmi2, Op::SetupExperiment) => phase == Instantiated,
        (Fmi3, Op::SetupExperiment) => false,
        (_, Op::EnterInitializationMode) => phase == Instantiated,
        (_, Op::ExitInitializationMode) => phase == InitializationMode,
        // FMI 2.0 §3.2.3: fmi2Terminate in Event and Continuous-Time Mode; FMI 3.0 the same
        // (its other states are Co-Simulation's and Scheduled Execution's).
        (_, Op::Terminate) => solving,
        // FMI 2.0: gets after initialization started (and in Error, for debugging); FMI 3.0:
        // in every state (Instantiated: start values).
        (Fmi2, Op::Get(_)) => readable || phase == Error,
        (Fmi3, Op::Get(_)) => true,
        // Continuous inputs (Real) also in Continuous-Time Mode; discrete ones not.
        (_, Op::Set(VarType::Real)) => matches!(
            phase,
            Instantiated | InitializationMode | EventMode | ContinuousTimeMode
        ),
        (_, Op::Set(_)) => matches!(phase, Instantiated | InitializationMode | EventMode),
        (_, Op::DoStep | Op::GetStatus(_)) => false,
        (Fmi2, Op::EnterConfigurationMode | Op::ExitConfigurationMode) => false,
        (Fmi2, Op::GetUInt64 | Op::SetUInt64) => false,
        (Fmi3, Op::EnterConfigurationMode) => phase == Instantiated,
        (Fmi3, Op::ExitConfigurationMode) => phase == ConfigurationMode,
        (Fmi3, Op::GetUInt64) => true,
        (Fmi3, Op::SetUInt64) => matches!(phase, Instantiated | ConfigurationMode),
        // FMI 2.0: fmi2EnterEventMode also in Event Mode; FMI 3.0 only from Continuous-Time
        // Mode (and Step Mode, which ME has not).
        (Fmi2, Op::EnterEventMode) => solving,
        (Fmi3, Op::EnterEventMode) => phase == ContinuousTimeMode,
        (_, Op::NewDiscreteStates | Op::EnterContinuousTimeMode) => phase == EventMode,
        (_, Op::CompletedIntegratorStep | Op::SetContinuousStates) => phase == ContinuousTimeMode,
        (_, Op::SetTime) => solving,
        (_, Op::GetEventIndicators | Op::GetContinuousStates) => readable,
        (Fmi2, Op::GetDerivatives) => matches!(phase, EventMode | ContinuousTimeMode | Terminated),
        (Fmi3, Op::GetDerivatives) => readable,
        (Fmi2, Op::GetNominals) => matches!(
            phase,
            Instantiated | EventMode | ContinuousTimeMode | Terminated
        ),
        (Fmi3, Op::GetNominals) => readable,
        (Fmi2, Op::GetNumberOf) => false,
        (Fmi3, Op::GetNumberOf) => true,
        // As the getters of each version (the Reference FMUs' masks).
        (Fmi2, Op::GetDirectionalDerivative) => readable || phase == Error,
        (Fmi2, Op::GetAdjointDerivative) => false,
        (Fmi3, Op::GetDirectionalDerivative | Op::GetAdjointDerivative) => readable,
        // A Co-Simulation function.
        (_, Op::GetOutputDerivatives | Op::SetInputDerivatives) => false,
    }
}

#[test]
fn the_me_table_is_the_standards_me_table() {
    for version in VERSIONS {
        for op in OPS {
            for phase in ME_PHASES {
                assert_eq!(
                    allowed(version, Interface::ModelExchange, op).contains(phase),
                    standard_allows(version, op, phase),
                    "{version:?} {op:?} in {phase:?}"
                );
            }
        }
    }
}

/// Runs `op` with the arguments a legal call would have (the present time, states and
/// inputs: nothing changes but the phase). None: not callable on the core.
fn perform(inst: &mut Instance<MeModel>, op: Op) -> Option<Status> {
    let t = inst.time();
    let x = inst.model.x;
    Some(match op {
        Op::Instantiate | Op::FreeInstance => return None,
        Op::SetDebugLogging => inst.set_debug_logging(true, &["logInfo", "logStatusError"]),
        Op::SetupExperiment => match inst.version() {
            FmiVersion::Fmi2 => inst.setup_experiment(None, 0.0, None),
            FmiVersion::Fmi3 => inst.require(op).err().unwrap_or(Status::Ok),
        },
        Op::EnterInitializationMode => enter_only(inst),
        Op::ExitInitializationMode => inst.exit_initialization_mode(),
        Op::Terminate => inst.terminate(),
        Op::Reset => inst.reset(),
        Op::Get(VarType::Real) => inst.get_real(&[P, U], &mut [0.0; 2]),
        Op::Get(_) | Op::Set(VarType::Integer | VarType::Boolean | VarType::String) => {
            // The model has Reals only: the state check alone.
            inst.require(op).err().unwrap_or(Status::Ok)
        }
        Op::Set(VarType::Real) => {
            let u = inst.model.u;
            inst.set_real(&[U], &[u])
        }
        Op::GetFmuState | Op::FreeFmuState | Op::SerializedFmuStateSize | Op::SerializeFmuState => {
            let _ = inst.save_state();
            Status::Ok
        }
        Op::SetFmuState | Op::DeserializeFmuState => {
            let s = inst.save_state();
            inst.load_state(&s).map(|()| Status::Ok).unwrap()
        }
        Op::DoStep => inst.do_step(t, 0.1),
        Op::GetStatus(_) => inst.require(op).err().unwrap_or(Status::Ok),
        // The model has no structural parameter (Configuration Mode is tested on the CS
        // model): the state check alone.
        Op::EnterConfigurationMode | Op::ExitConfigurationMode | Op::GetUInt64 | Op::SetUInt64 => {
            inst.require(op).err().unwrap_or(Status::Ok)
        }
        Op::EnterEventMode => inst.enter_event_mode(),
        Op::NewDiscreteStates => match inst.new_discrete_states() {
            Ok(e) => {
                assert_eq!(e, EventInfo::default(), "no events");
                Status::Ok
            }
            Err(s) => s,
        },
        Op::EnterContinuousTimeMode => inst.enter_continuous_time_mode(),
        Op::CompletedIntegratorStep => match inst.completed_integrator_step() {
            Ok(flags) => {
                assert_eq!(flags, (false, false));
                Status::Ok
            }
            Err(s) => s,
        },
        Op::SetTime => inst.set_time(t),
        Op::SetContinuousStates => inst.set_continuous_states(&x),
        Op::GetDerivatives => inst.get_derivatives(&mut [0.0; 2]),
        Op::GetEventIndicators => inst.get_event_indicators(0),
        Op::GetContinuousStates => inst.get_continuous_states(&mut [0.0; 2]),
        Op::GetNominals => {
            let mut n = [0.0; 2];
            let s = inst.get_nominals(&mut n);
            if s == Status::Ok {
                assert_eq!(n, [1.0, 10.0]);
            }
            s
        }
        Op::GetDirectionalDerivative => {
            inst.get_directional_derivative(&[DX0], &[X0], &[1.0], &mut [0.0])
        }
        Op::GetAdjointDerivative => inst.get_adjoint_derivative(&[DX0], &[X0], &[1.0], &mut [0.0]),
        Op::GetOutputDerivatives => inst.get_output_derivatives(&[Y], &[1], &mut [0.0]),
        Op::SetInputDerivatives => inst.set_input_derivatives(&[U], &[1], &[0.0]),
        Op::GetNumberOf => match inst.get_number_of(inst.fname(op)) {
            Ok(n) => {
                assert_eq!(n, (2, 0));
                Status::Ok
            }
            Err(s) => s,
        },
    })
}

/// fmi*EnterInitializationMode alone (FMI 2.0 without fmi2SetupExperiment: it is optional).
fn enter_only(inst: &mut Instance<MeModel>) -> Status {
    match inst.version() {
        FmiVersion::Fmi2 => inst.enter_initialization_mode(),
        FmiVersion::Fmi3 => inst.enter_initialization_mode_with(None, 0.0, None),
    }
}

/// What an ME instance does from here: a legal continuation as statuses and bits.
fn continuation(inst: &mut Instance<MeModel>) -> Vec<u64> {
    let mut out = vec![inst.phase() as u64, inst.time().to_bits()];
    let mut v = [0.0; 2];
    if inst.phase() == Phase::ConfigurationMode {
        out.push(inst.require(Op::ExitConfigurationMode).is_ok() as u64);
        inst.phase = Phase::Instantiated;
    }
    if matches!(inst.phase(), Phase::Terminated | Phase::Error) {
        out.push(inst.get_real(&[X0, Y], &mut v) as u64);
        out.extend(v.map(f64::to_bits));
        out.push(inst.reset() as u64);
    }
    if inst.phase() == Phase::Instantiated {
        out.push(enter(inst) as u64);
    }
    if inst.phase() == Phase::InitializationMode {
        out.push(inst.get_continuous_states(&mut v) as u64);
        out.extend(v.map(f64::to_bits));
        out.push(inst.exit_initialization_mode() as u64);
    }
    if inst.phase() == Phase::EventMode {
        out.push(inst.get_derivatives(&mut v) as u64);
        out.extend(v.map(f64::to_bits));
        out.push(inst.enter_continuous_time_mode() as u64);
    }
    for _ in 0..3 {
        let t = inst.time() + 0.01;
        out.push(inst.set_real(&[U], &[2.0]) as u64);
        out.push(inst.set_time(t) as u64);
        let (mut x, mut dx) = ([0.0; 2], [0.0; 2]);
        out.push(inst.get_continuous_states(&mut x) as u64);
        out.push(inst.get_derivatives(&mut dx) as u64);
        let x1 = [x[0] + 0.01 * dx[0], x[1] + 0.01 * dx[1]];
        out.push(inst.set_continuous_states(&x1) as u64);
        out.push(inst.get_real(&[X0, X1, DX0, Y], &mut [0.0; 4]) as u64);
        let mut y = [0.0; 4];
        inst.get_real(&[X0, X1, DX0, Y], &mut y);
        out.extend(y.map(f64::to_bits));
    }
    out
}

#[test]
fn every_operation_in_every_me_phase_of_both_versions() {
    for version in VERSIONS {
        for phase in ME_PHASES {
            for op in OPS {
                let (mut inst, log) = me(version);
                drive(&mut inst, phase);
                let before = inst.save_state();
                let n = log.borrow().len();
                let Some(status) = perform(&mut inst, op) else {
                    continue;
                };
                let legal = allowed(version, Interface::ModelExchange, op).contains(phase);
                let new: Vec<String> = log.borrow()[n..].iter().map(|e| e.2.clone()).collect();
                let what = format!("{version:?} {op:?} in {phase:?}");
                if legal {
                    assert_eq!(status, Status::Ok, "{what}: {new:?}");
                } else {
                    assert_eq!(status, Status::Error, "{what}");
                    let cs_only = matches!(
                        op,
                        Op::DoStep
                            | Op::GetStatus(_)
                            | Op::GetOutputDerivatives
                            | Op::SetInputDerivatives
                    );
                    let expected = if cs_only {
                        format!(
                            "{}: a Co-Simulation function, and this instance was instantiated for Model Exchange",
                            inst.fname(op)
                        )
                    } else {
                        format!(
                            "{}: not allowed in state {}",
                            inst.fname(op),
                            phase.name(version)
                        )
                    };
                    // FMI 2.0 has no Configuration Mode, fmi3 no fmi2SetupExperiment or
                    // fmi2GetStatus: refused as in Co-Simulation.
                    let no_such = matches!(
                        (version, op),
                        (FmiVersion::Fmi3, Op::SetupExperiment | Op::GetStatus(_))
                            | (
                                FmiVersion::Fmi2,
                                Op::EnterConfigurationMode
                                    | Op::ExitConfigurationMode
                                    | Op::GetUInt64
                                    | Op::SetUInt64
                                    | Op::GetNumberOf
                                    | Op::GetAdjointDerivative
                            )
                    );
                    if !no_such {
                        assert_eq!(new, [expected], "{what}");
                    } else {
                        assert_eq!(new.len(), 1, "{what}: {new:?}");
                    }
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
                        | Op::EnterEventMode
                        | Op::EnterContinuousTimeMode
                );
                if !(legal && changes_phase) {
                    let mut r = me(version).0;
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
fn me_transitions() {
    for version in VERSIONS {
        let (mut inst, _) = me(version);
        assert_eq!(inst.phase(), Phase::Instantiated);
        assert_eq!(enter(&mut inst), Status::Ok);
        assert_eq!(inst.phase(), Phase::InitializationMode);
        // ExitInitializationMode leads to Event Mode (not Step Mode), at the start time.
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!((inst.phase(), inst.time()), (Phase::EventMode, 0.0));
        assert_eq!(inst.new_discrete_states(), Ok(EventInfo::default()));
        assert_eq!(inst.phase(), Phase::EventMode);
        assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
        assert_eq!(inst.phase(), Phase::ContinuousTimeMode);
        assert_eq!(inst.set_time(0.5), Status::Ok);
        assert_eq!(inst.time(), 0.5);
        assert_eq!(inst.completed_integrator_step(), Ok((false, false)));
        assert_eq!(inst.phase(), Phase::ContinuousTimeMode);
        assert_eq!(inst.enter_event_mode(), Status::Ok);
        assert_eq!(inst.phase(), Phase::EventMode);
        // FMI 2.0 allows fmi2EnterEventMode in Event Mode too; FMI 3.0 does not.
        let again = inst.enter_event_mode();
        match version {
            FmiVersion::Fmi2 => assert_eq!(again, Status::Ok),
            FmiVersion::Fmi3 => assert_eq!(again, Status::Error),
        }
        assert_eq!(inst.phase(), Phase::EventMode);
        assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
        // Terminate from Continuous-Time Mode, and from Event Mode.
        assert_eq!(inst.terminate(), Status::Ok);
        assert_eq!(inst.phase(), Phase::Terminated);
        assert_eq!(inst.reset(), Status::Ok);
        assert_eq!((inst.phase(), inst.time()), (Phase::Instantiated, 0.0));
        drive(&mut inst, Phase::EventMode);
        assert_eq!(inst.terminate(), Status::Ok);
        assert_eq!(inst.phase(), Phase::Terminated);
        // A failed initialization goes to Error.
        let (mut inst, _) = me(version);
        drive(&mut inst, Phase::Error);
    }
}

#[test]
fn the_state_vector_and_the_time() {
    for version in VERSIONS {
        let (mut inst, log) = me(version);
        drive(&mut inst, Phase::InitializationMode);
        // In Initialization Mode the states follow the parameters (calculate runs first).
        assert_eq!(inst.set_real(&[P], &[3.0]), Status::Ok);
        let mut x = [0.0; 2];
        assert_eq!(inst.get_continuous_states(&mut x), Status::Ok);
        assert_eq!(x, [3.0, 0.0]);
        assert_eq!(inst.exit_initialization_mode(), Status::Ok);
        assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
        assert_eq!(inst.set_real(&[U], &[1.0]), Status::Ok);
        let mut dx = [0.0; 2];
        assert_eq!(inst.get_derivatives(&mut dx), Status::Ok);
        assert_eq!(dx, [2.0 * 1.0 - 3.0 * 3.0, 3.0]);
        assert_eq!(inst.set_continuous_states(&[1.0, 2.0]), Status::Ok);
        assert_eq!(inst.set_time(0.5), Status::Ok);
        let mut y = [0.0; 3];
        assert_eq!(inst.get_real(&[X0, X1, Y], &mut y), Status::Ok);
        assert_eq!(y, [1.0, 2.0, 2.5]);
        // Refused, each naming the call, changing nothing.
        let before = inst.save_state();
        let f = |op| inst.fname(op);
        let (set, get, der, nom, time, ei) = (
            f(Op::SetContinuousStates),
            f(Op::GetContinuousStates),
            f(Op::GetDerivatives),
            f(Op::GetNominals),
            f(Op::SetTime),
            f(Op::GetEventIndicators),
        );
        let n0 = log.borrow().len();
        assert_eq!(inst.set_continuous_states(&[f64::NAN, 0.0]), Status::Error);
        assert_eq!(
            inst.set_continuous_states(&[0.0, f64::INFINITY]),
            Status::Error
        );
        assert_eq!(inst.set_continuous_states(&[0.0]), Status::Error);
        assert_eq!(inst.set_continuous_states(&[0.0; 3]), Status::Error);
        assert_eq!(inst.get_continuous_states(&mut [0.0; 3]), Status::Error);
        assert_eq!(inst.get_derivatives(&mut [0.0; 1]), Status::Error);
        assert_eq!(inst.get_nominals(&mut [0.0; 3]), Status::Error);
        assert_eq!(inst.set_time(f64::NAN), Status::Error);
        assert_eq!(inst.get_event_indicators(1), Status::Error);
        let new: Vec<String> = log.borrow()[n0..].iter().map(|e| e.2.clone()).collect();
        assert_eq!(
            new,
            [
                format!("{set}: x[0] (x0) must be finite, got NaN"),
                format!("{set}: x[1] (x1) must be finite, got inf"),
                format!("{set}: x has 1 elements, but this FMU has 2 continuous states"),
                format!("{set}: x has 3 elements, but this FMU has 2 continuous states"),
                format!("{get}: x has 3 elements, but this FMU has 2 continuous states"),
                format!("{der}: derivatives has 1 elements, but this FMU has 2 continuous states"),
                format!("{nom}: x_nominal has 3 elements, but this FMU has 2 continuous states"),
                format!("{time}: time must be finite, got NaN"),
                format!("{ei}: 1 event indicators requested, this FMU has none (numberOfEventIndicators = 0)"),
            ]
        );
        assert_eq!(inst.save_state(), before);
        assert_eq!(inst.phase(), Phase::ContinuousTimeMode);
    }
}

#[test]
fn tunable_parameters_change_in_event_mode_not_in_continuous_time_mode() {
    for version in VERSIONS {
        let (mut inst, log) = me(version);
        drive(&mut inst, Phase::ContinuousTimeMode);
        // Inputs: yes; the tunable g: no, with a message pointing to Event Mode.
        assert_eq!(inst.set_real(&[U], &[3.0]), Status::Ok);
        let before = inst.save_state();
        let n0 = log.borrow().len();
        assert_eq!(inst.set_real(&[G], &[5.0]), Status::Error);
        let msg = log.borrow()[n0].2.clone();
        assert!(
            msg.starts_with(&format!("{}: ", inst.fname(Op::Set(VarType::Real))))
                && msg.contains("in ContinuousTimeMode only inputs can be set")
                && msg.contains(inst.fname(Op::EnterEventMode)),
            "{msg}"
        );
        assert_eq!(inst.save_state(), before);
        // In Event Mode it is tuned (and `tune` checks it).
        assert_eq!(inst.enter_event_mode(), Status::Ok);
        assert_eq!(inst.set_real(&[G], &[5.0]), Status::Ok);
        assert_eq!(inst.set_real(&[G], &[-1.0]), Status::Error);
        let mut g = [0.0];
        assert_eq!(inst.get_real(&[G], &mut g), Status::Ok);
        assert_eq!(g, [5.0], "a refused tuning keeps the value");
        assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
        let mut dx = [0.0; 2];
        assert_eq!(inst.get_derivatives(&mut dx), Status::Ok);
        assert_eq!(dx[0], 5.0 * 3.0 - 1.0 * inst.model.x[0]);
        // A fixed parameter: in neither.
        assert_eq!(inst.set_real(&[P], &[2.0]), Status::Error);
        assert_eq!(inst.enter_event_mode(), Status::Ok);
        assert_eq!(inst.set_real(&[P], &[2.0]), Status::Error);
    }
}

#[test]
fn fmu_states_do_not_cross_interfaces() {
    for version in VERSIONS {
        // Saved in Event or Continuous-Time Mode: restorable in ME, not in CS.
        for phase in [Phase::EventMode, Phase::ContinuousTimeMode] {
            let (mut a, _) = me(version);
            drive(&mut a, phase);
            let saved = a.save_state();
            let (mut b, _) = me(version);
            assert_eq!(b.load_state(&saved), Ok(()));
            assert_eq!(b.phase(), phase);
            assert_eq!(continuation(&mut b), continuation(&mut a));
            let (mut cs, _) = instance(version, Interface::CoSimulation);
            let before = cs.save_state();
            let err = cs.load_state(&saved).unwrap_err();
            assert!(
                err.contains("Model Exchange and Co-Simulation states do not mix"),
                "{err}"
            );
            assert_eq!(cs.save_state(), before);
        }
        // Saved in Step Mode by a CS instance: not in ME.
        let (mut cs, _) = instance(version, Interface::CoSimulation);
        assert_eq!(enter(&mut cs), Status::Ok);
        assert_eq!(cs.exit_initialization_mode(), Status::Ok);
        assert_eq!(cs.phase(), Phase::StepComplete);
        assert_eq!(cs.do_step(0.0, 0.1), Status::Ok);
        let saved = cs.save_state();
        let (mut m, _) = me(version);
        drive(&mut m, Phase::EventMode);
        let before = m.save_state();
        assert!(m
            .load_state(&saved)
            .unwrap_err()
            .contains("Model Exchange and Co-Simulation states do not mix"));
        assert_eq!(m.save_state(), before);
        // Before initialization the interfaces agree: such a state goes either way.
        let (fresh_cs, _) = instance(version, Interface::CoSimulation);
        let (mut m, _) = me(version);
        assert_eq!(m.load_state(&fresh_cs.save_state()), Ok(()));
        assert_eq!(m.phase(), Phase::Instantiated);
    }
}

#[test]
fn me_calls_in_a_cs_instance_are_refused_as_the_other_interfaces() {
    // A CS instance of an ME model: the ME calls are refused as the other interface's.
    for version in VERSIONS {
        let (mut cs, log) = instance(version, Interface::CoSimulation);
        assert_eq!(enter(&mut cs), Status::Ok);
        assert_eq!(cs.exit_initialization_mode(), Status::Ok);
        let n0 = log.borrow().len();
        assert_eq!(cs.set_time(0.1), Status::Error);
        assert_eq!(cs.get_derivatives(&mut [0.0; 2]), Status::Error);
        let new: Vec<String> = log.borrow()[n0..].iter().map(|e| e.2.clone()).collect();
        for (m, op) in new.iter().zip([Op::SetTime, Op::GetDerivatives]) {
            assert_eq!(
                *m,
                format!(
                    "{}: a Model Exchange function, and this instance was instantiated for Co-Simulation",
                    cs.fname(op)
                )
            );
        }
    }
}

/// The Jacobian of x0' = g·u − p·x0, x1' = x0, y = x1 + t at p = 1, g = 2: rows der(x0),
/// der(x1), y; columns x0, x1, u.
const JACOBIAN: [[f64; 3]; 3] = [[-1.0, 0.0, 2.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
const UNKNOWNS: [u32; 3] = [DX0, DX1, Y];
const KNOWNS: [u32; 3] = [X0, X1, U];

#[test]
fn directional_and_adjoint_derivatives_are_the_jacobian_and_its_transpose() {
    for version in VERSIONS {
        let (mut inst, _) = me(version);
        drive(&mut inst, Phase::ContinuousTimeMode);
        let seed = [0.5, -1.0, 2.0];
        let mut out = [0.0; 3];
        assert_eq!(
            inst.get_directional_derivative(&UNKNOWNS, &KNOWNS, &seed, &mut out),
            Status::Ok
        );
        let j_seed: Vec<f64> = JACOBIAN
            .iter()
            .map(|row| row.iter().zip(seed).map(|(a, b)| a * b).sum())
            .collect();
        assert_eq!(out.to_vec(), j_seed, "{version:?}");
        // A subset in another order: ∂der(x0)/∂u alone.
        let mut one = [0.0];
        assert_eq!(
            inst.get_directional_derivative(&[DX0], &[U], &[1.0], &mut one),
            Status::Ok
        );
        assert_eq!(one, [2.0]);
        if version == FmiVersion::Fmi3 {
            assert_eq!(
                inst.get_adjoint_derivative(&UNKNOWNS, &KNOWNS, &seed, &mut out),
                Status::Ok
            );
            let jt_seed: Vec<f64> = (0..3)
                .map(|k| (0..3).map(|u| JACOBIAN[u][k] * seed[u]).sum())
                .collect();
            assert_eq!(out.to_vec(), jt_seed);
            // Not square: two unknowns take two seed values and give one sensitivity per
            // known, (∂der(x0)/∂u, ∂der(x1)/∂u)·(1, 3) = 2.
            let mut per_known = [0.0];
            assert_eq!(
                inst.get_adjoint_derivative(&[DX0, DX1], &[U], &[1.0, 3.0], &mut per_known),
                Status::Ok
            );
            assert_eq!(per_known, [2.0]);
            assert_eq!(
                inst.get_adjoint_derivative(&[DX0, DX1], &[U], &[1.0], &mut per_known),
                Status::Error
            );
        }
    }
}

#[test]
fn the_jacobian_is_the_derivatives_difference_quotient() {
    // The model is linear: a difference quotient of fmi*GetDerivatives and y along each
    // known is the Jacobian's column up to rounding.
    let (mut inst, _) = me(FmiVersion::Fmi3);
    drive(&mut inst, Phase::ContinuousTimeMode);
    let read = |inst: &mut Instance<MeModel>| {
        let (mut dx, mut y) = ([0.0; 2], [0.0]);
        assert_eq!(inst.get_derivatives(&mut dx), Status::Ok);
        assert_eq!(inst.get_real(&[Y], &mut y), Status::Ok);
        [dx[0], dx[1], y[0]]
    };
    let (x, u0) = (inst.model.x, inst.model.u);
    let f0 = read(&mut inst);
    for (k, known) in KNOWNS.iter().enumerate() {
        let d = 1e-3;
        match *known {
            U => assert_eq!(inst.set_real(&[U], &[u0 + d]), Status::Ok),
            _ => {
                let mut xk = x;
                xk[k] += d;
                assert_eq!(inst.set_continuous_states(&xk), Status::Ok);
            }
        }
        let f1 = read(&mut inst);
        for u in 0..3 {
            let quotient = (f1[u] - f0[u]) / d;
            assert!(
                (quotient - JACOBIAN[u][k]).abs() < 1e-9,
                "{u} {k}: {quotient}"
            );
        }
        assert_eq!(inst.set_real(&[U], &[u0]), Status::Ok);
        assert_eq!(inst.set_continuous_states(&x), Status::Ok);
    }
}

/// Unknowns, knowns, seed, the message.
type Case<'a> = (&'a [u32], &'a [u32], &'a [f64], String);

#[test]
fn partials_refuse_bad_references_lengths_and_seeds_naming_them() {
    for version in VERSIONS {
        let (mut inst, log) = me(version);
        drive(&mut inst, Phase::ContinuousTimeMode);
        let f = inst.fname(Op::GetDirectionalDerivative);
        let real = super::machine::type_name(version, VarType::Real);
        let mut out = [0.0];
        let cases: [Case; 5] = [
            (&[U], &[X0], &[1.0], format!("{f}: value reference {U} (u): an unknown must be a {real} output or a state derivative")),
            (&[DX0], &[Y], &[1.0], format!("{f}: value reference {Y} (y): a known must be a {real} input or a continuous state")),
            (&[DX0], &[99], &[1.0], format!("{f}: value reference 99 (unknown value reference): a known must be a {real} input or a continuous state")),
            (&[DX0, DX1], &[X0], &[1.0], format!("{f}: 2 unknowns and 1 knowns take 1 seed values and give 2 sensitivities, not 1 and 1")),
            (&[DX0], &[X0], &[f64::NAN], format!("{f}: seed[0] is NaN")),
        ];
        for (unknowns, knowns, seed, message) in cases {
            let before = inst.save_state();
            let n0 = log.borrow().len();
            assert_eq!(
                inst.get_directional_derivative(unknowns, knowns, seed, &mut out),
                Status::Error
            );
            assert_eq!(
                log.borrow()[n0..]
                    .iter()
                    .map(|e| e.2.clone())
                    .collect::<Vec<_>>(),
                [message]
            );
            assert_eq!(inst.save_state(), before);
        }
    }
}

#[test]
fn a_cs_instance_takes_outputs_and_inputs_only() {
    for version in VERSIONS {
        let (mut cs, log) = instance(version, Interface::CoSimulation);
        assert_eq!(enter(&mut cs), Status::Ok);
        assert_eq!(cs.exit_initialization_mode(), Status::Ok);
        let mut out = [0.0];
        assert_eq!(
            cs.get_directional_derivative(&[Y], &[U], &[1.0], &mut out),
            Status::Ok
        );
        assert_eq!(
            cs.get_directional_derivative(&[DX0], &[U], &[1.0], &mut out),
            Status::Error
        );
        let last = log.borrow().last().unwrap().2.clone();
        assert!(
            last.ends_with("an unknown must be a Float64 output")
                || last.ends_with("an unknown must be a Real output"),
            "{last}"
        );
    }
}

/// The importer's solver sets the time, and the model sees the experiment's startTime with it
/// (`ctx.start_time`, as in every hook): that of `fmi2SetupExperiment` or
/// `fmi3EnterInitializationMode`, and after a reset that of the next experiment.
#[test]
fn set_time_gives_the_model_the_experiments_start_time() {
    for version in VERSIONS {
        let (mut inst, _) = me(version);
        for (start, t) in [(2.5, 3.0), (-4.0, -3.75)] {
            let entered = match version {
                FmiVersion::Fmi2 => {
                    assert_eq!(inst.setup_experiment(None, start, None), Status::Ok);
                    inst.enter_initialization_mode()
                }
                FmiVersion::Fmi3 => inst.enter_initialization_mode_with(None, start, None),
            };
            assert_eq!(entered, Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Ok);
            assert_eq!(inst.time(), start);
            assert_eq!(inst.enter_continuous_time_mode(), Status::Ok);
            assert_eq!(inst.set_time(t), Status::Ok);
            assert_eq!(
                (inst.time(), inst.model().start_seen),
                (t, Some(start)),
                "{version:?}"
            );
            assert_eq!(inst.reset(), Status::Ok);
        }
    }
}
