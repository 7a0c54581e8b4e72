//! The co-simulation state machine as data: the phases an instance can be in, the operations
//! the core performs, and one table saying in which phases each operation is allowed, per FMI
//! version. The adapters name operations with their version's function names (for messages);
//! everything else about the calling sequence is decided here.
//!
//! FMI 2.0 (§4.2.4, as the Modelica Association's Reference FMUs encode it) and FMI 3.0
//! Co-Simulation without Event Mode (§2.3, §4.2) differ only in details that the table holds:
//! FMI 3.0 folds `fmi2SetupExperiment` into `fmi3EnterInitializationMode`, lets variables be
//! read in Instantiated (their start values, §2.3.2), and has no `fmi2Get*Status` functions.
//! Its Step Mode is FMI 2.0's stepComplete, and FMI 3.0 has a single Terminated state where
//! FMI 2.0 has terminated and error (they allow the same calls in FMI 3.0).

use crate::VarType;

/// Which FMI the instance was created through (the adapter that owns it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FmiVersion {
    Fmi2,
    Fmi3,
}

/// Which interface the instance was created for: the models are Co-Simulation FMUs, and those
/// whose description has `<ModelExchange>` are also Model Exchange FMUs (one binary).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

/// Both versions, FMI 2.0 first.
pub const VERSIONS: [FmiVersion; 2] = [FmiVersion::Fmi2, FmiVersion::Fmi3];

impl FmiVersion {
    /// The name in this version of an FMI 2.0 function, status code, type or state name
    /// (`"fmi2GetReal"` → `"fmi3GetFloat64"`, `"Real"` → `"Float64"`, `"StepComplete"` →
    /// `"StepMode"`), from the tables below; any other `fmi2…` word keeps its stem.
    pub fn name(self, fmi2: &str) -> String {
        use FmiVersion::{Fmi2, Fmi3};
        if self == Fmi2 {
            return fmi2.to_string();
        }
        if let Some(t) = VarType::ALL.iter().find(|t| type_name(Fmi2, **t) == fmi2) {
            return type_name(Fmi3, *t).to_string();
        }
        if let Some(p) = Phase::ALL.iter().find(|p| p.name(Fmi2) == fmi2) {
            return p.name(Fmi3).to_string();
        }
        match fmi3_name_of(fmi2) {
            Some(n) => n.to_string(),
            None => fmi2.replacen("fmi2", "fmi3", 1),
        }
    }
}

/// The states of the co-simulation state machine that a synchronous slave without event mode
/// can be in. Named as in FMI 2.0; [`Phase::name`] gives each version's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    /// FMI 2.0 stepComplete, FMI 3.0 Step Mode.
    StepComplete,
    /// FMI 2.0 stepFailed (never entered: a failing step goes to Error).
    StepFailed,
    Terminated,
    /// FMI 2.0 error (after a failed initialization or step); FMI 3.0 calls it Terminated.
    Error,
    /// FMI 3.0 Configuration Mode (structural parameters are set; FMI 2.0 has none).
    ConfigurationMode,
    /// Model Exchange: Event Mode (after initialization; no events ever occur).
    EventMode,
    /// Model Exchange: Continuous-Time Mode, where the importer's solver integrates.
    ContinuousTimeMode,
}

impl Phase {
    pub const ALL: [Phase; 9] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::StepFailed,
        Phase::Terminated,
        Phase::Error,
        Phase::ConfigurationMode,
        Phase::EventMode,
        Phase::ContinuousTimeMode,
    ];

    pub(crate) fn code(self) -> u8 {
        self as u8
    }

    pub(crate) fn from_code(c: u8) -> Option<Phase> {
        Phase::ALL.get(c as usize).copied()
    }

    /// The state's name in `version`'s standard, as log messages use it.
    pub fn name(self, version: FmiVersion) -> &'static str {
        match (version, self) {
            (_, Phase::Instantiated) => "Instantiated",
            (_, Phase::InitializationMode) => "InitializationMode",
            (FmiVersion::Fmi2, Phase::StepComplete) => "StepComplete",
            (FmiVersion::Fmi3, Phase::StepComplete) => "StepMode",
            (FmiVersion::Fmi2, Phase::StepFailed) => "StepFailed",
            (FmiVersion::Fmi3, Phase::StepFailed) => "StepDiscarded",
            (_, Phase::Terminated) => "Terminated",
            (FmiVersion::Fmi2, Phase::Error) => "Error",
            (FmiVersion::Fmi3, Phase::Error) => "Terminated",
            (_, Phase::ConfigurationMode) => "ConfigurationMode",
            (_, Phase::EventMode) => "EventMode",
            (_, Phase::ContinuousTimeMode) => "ContinuousTimeMode",
        }
    }
}

/// A set of phases (a bit per phase).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Phases(u16);

impl Phases {
    pub const NONE: Phases = Phases(0);
    pub const ALL: Phases = Phases(0b1_1111_1111);

    pub const fn of(phases: &[Phase]) -> Phases {
        let mut bits = 0u16;
        let mut i = 0;
        while i < phases.len() {
            bits |= 1 << phases[i] as u8;
            i += 1;
        }
        Phases(bits)
    }

    #[inline]
    pub const fn contains(self, p: Phase) -> bool {
        self.0 & (1 << p as u8) != 0
    }
}

/// The fmi2Get*Status functions (FMI 2.0 only).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StatusFn {
    Status,
    Real,
    Integer,
    Boolean,
    String,
}

/// Everything the core does on behalf of an adapter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    Instantiate,
    FreeInstance,
    SetDebugLogging,
    /// FMI 2.0 `fmi2SetupExperiment`; in FMI 3.0 part of `fmi3EnterInitializationMode`.
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    Get(VarType),
    Set(VarType),
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeserializeFmuState,
    DoStep,
    /// FMI 2.0 only.
    GetStatus(StatusFn),
    /// FMI 3.0 only: Configuration Mode and the UInt64 structural parameter.
    EnterConfigurationMode,
    ExitConfigurationMode,
    GetUInt64,
    SetUInt64,
    /// Model Exchange only.
    EnterEventMode,
    /// `fmi2NewDiscreteStates`, `fmi3UpdateDiscreteStates`.
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominals,
    /// FMI 3.0 only: `fmi3GetNumberOfContinuousStates`, `fmi3GetNumberOfEventIndicators`.
    GetNumberOf,
    /// Partial derivatives, for the models that provide them (`providesDirectionalDerivative`).
    GetDirectionalDerivative,
    /// FMI 3.0 only.
    GetAdjointDerivative,
    /// Co-Simulation, for the models that provide them (`maxOutputDerivativeOrder` > 0).
    GetOutputDerivatives,
    /// FMI 2.0 Co-Simulation only, for the models that take them (`canInterpolateInputs`).
    SetInputDerivatives,
}

use Phase::*;

const READABLE_FMI2: Phases = Phases::of(&[
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
]);
const SETTABLE: Phases = Phases::of(&[Instantiated, InitializationMode, StepComplete]);

const ME_SOLVING: Phases = Phases::of(&[EventMode, ContinuousTimeMode]);
const ME_READABLE: Phases = Phases::of(&[
    InitializationMode,
    EventMode,
    ContinuousTimeMode,
    Terminated,
]);

/// THE table: the phases in which `op` may be called through `version`'s `interface`. A call
/// in any other phase is refused with fmi2Error/fmi3Error and a log, and changes nothing.
#[inline]
pub const fn allowed(version: FmiVersion, interface: Interface, op: Op) -> Phases {
    match interface {
        Interface::CoSimulation => allowed_co_simulation(version, op),
        Interface::ModelExchange => allowed_model_exchange(version, op),
    }
}

/// Model Exchange (FMI 2.0 §3.2.3, FMI 3.0 §3.2, as the Reference FMUs encode them): the calls
/// common to both interfaces as in Co-Simulation, but for the states that replace steps.
#[inline]
const fn allowed_model_exchange(version: FmiVersion, op: Op) -> Phases {
    use FmiVersion::{Fmi2, Fmi3};
    match (version, op) {
        (_, Op::Terminate) => ME_SOLVING,
        (Fmi2, Op::Get(_)) => Phases::of(&[
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            Terminated,
            Error,
        ]),
        (_, Op::Set(VarType::Real)) => Phases::of(&[
            Instantiated,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
        ]),
        (_, Op::Set(_)) => Phases::of(&[Instantiated, InitializationMode, EventMode]),
        (_, Op::DoStep | Op::GetStatus(_) | Op::GetOutputDerivatives | Op::SetInputDerivatives) => {
            Phases::NONE
        }
        (Fmi2, Op::EnterEventMode) => ME_SOLVING,
        (Fmi3, Op::EnterEventMode) => Phases::of(&[ContinuousTimeMode]),
        (_, Op::NewDiscreteStates | Op::EnterContinuousTimeMode) => Phases::of(&[EventMode]),
        (_, Op::CompletedIntegratorStep | Op::SetContinuousStates) => {
            Phases::of(&[ContinuousTimeMode])
        }
        (_, Op::SetTime) => ME_SOLVING,
        (_, Op::GetEventIndicators | Op::GetContinuousStates) => ME_READABLE,
        (Fmi2, Op::GetDerivatives) => Phases::of(&[EventMode, ContinuousTimeMode, Terminated]),
        (Fmi2, Op::GetNominals) => {
            Phases::of(&[Instantiated, EventMode, ContinuousTimeMode, Terminated])
        }
        (Fmi3, Op::GetDerivatives | Op::GetNominals) => ME_READABLE,
        (Fmi2, Op::GetNumberOf) => Phases::NONE,
        (Fmi3, Op::GetNumberOf) => Phases::ALL,
        // As the getters (the Reference FMUs' masks).
        (Fmi2, Op::GetDirectionalDerivative) => Phases::of(&[
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            Terminated,
            Error,
        ]),
        (Fmi3, Op::GetDirectionalDerivative | Op::GetAdjointDerivative) => ME_READABLE,
        _ => allowed_co_simulation(version, op),
    }
}

#[inline]
const fn allowed_co_simulation(version: FmiVersion, op: Op) -> Phases {
    match (version, op) {
        (_, Op::Instantiate | Op::FreeInstance | Op::SetDebugLogging | Op::Reset) => Phases::ALL,
        (
            _,
            Op::GetFmuState
            | Op::SetFmuState
            | Op::FreeFmuState
            | Op::SerializedFmuStateSize
            | Op::SerializeFmuState
            | Op::DeserializeFmuState,
        ) => Phases::ALL,
        (FmiVersion::Fmi2, Op::SetupExperiment) => Phases::of(&[Instantiated]),
        (FmiVersion::Fmi3, Op::SetupExperiment) => Phases::NONE,
        (_, Op::EnterInitializationMode) => Phases::of(&[Instantiated]),
        (_, Op::ExitInitializationMode) => Phases::of(&[InitializationMode]),
        (_, Op::Terminate) => Phases::of(&[StepComplete, StepFailed]),
        // FMI 3.0 §2.3.2: in Instantiated a get returns start values (the variable rules
        // refuse variables that have none).
        (FmiVersion::Fmi2, Op::Get(_)) => READABLE_FMI2,
        (FmiVersion::Fmi3, Op::Get(_)) => Phases::ALL,
        (_, Op::Set(_)) => SETTABLE,
        (_, Op::DoStep) => Phases::of(&[StepComplete]),
        // FMI 2.0 §4.2.4: stepComplete, stepInProgress, stepFailed and terminated (not error).
        (FmiVersion::Fmi2, Op::GetStatus(_)) => Phases::of(&[StepComplete, StepFailed, Terminated]),
        (FmiVersion::Fmi3, Op::GetStatus(_)) => Phases::NONE,
        (
            FmiVersion::Fmi2,
            Op::EnterConfigurationMode | Op::ExitConfigurationMode | Op::GetUInt64 | Op::SetUInt64,
        ) => Phases::NONE,
        (FmiVersion::Fmi3, Op::EnterConfigurationMode) => Phases::of(&[Instantiated]),
        (FmiVersion::Fmi3, Op::ExitConfigurationMode) => Phases::of(&[ConfigurationMode]),
        (FmiVersion::Fmi3, Op::GetUInt64) => Phases::ALL,
        // FMI 3.0 §2.4.7.3: a fixed structural parameter in Configuration Mode; also in
        // Instantiated, for masters that never enter Configuration Mode.
        (FmiVersion::Fmi3, Op::SetUInt64) => Phases::of(&[Instantiated, ConfigurationMode]),
        // FMI 2.0 as fmi2GetReal; FMI 3.0 Initialization Mode, Step Mode and Terminated.
        (FmiVersion::Fmi2, Op::GetDirectionalDerivative) => READABLE_FMI2,
        (FmiVersion::Fmi2, Op::GetAdjointDerivative) => Phases::NONE,
        (FmiVersion::Fmi3, Op::GetDirectionalDerivative | Op::GetAdjointDerivative) => {
            Phases::of(&[InitializationMode, StepComplete, Terminated, Error])
        }
        // After a step (the Reference FMUs' masks: Step Mode, a discarded step, Terminated).
        (_, Op::GetOutputDerivatives) => Phases::of(&[StepComplete, StepFailed, Terminated, Error]),
        // FMI 2.0 §4.2.4: as fmi2SetReal.
        (FmiVersion::Fmi2, Op::SetInputDerivatives) => SETTABLE,
        (FmiVersion::Fmi3, Op::SetInputDerivatives) => Phases::NONE,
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
        ) => Phases::NONE,
    }
}

/// FMI 2.0 type names (as in `fmi2GetReal`), FMI 3.0 ones (as in `fmi3GetFloat64`).
pub fn type_name(version: FmiVersion, t: VarType) -> &'static str {
    match (version, t) {
        (FmiVersion::Fmi2, VarType::Real) => "Real",
        (FmiVersion::Fmi2, VarType::Integer) => "Integer",
        (FmiVersion::Fmi3, VarType::Real) => "Float64",
        (FmiVersion::Fmi3, VarType::Integer) => "Int32",
        (_, VarType::Boolean) => "Boolean",
        (_, VarType::String) => "String",
    }
}

/// The C function through which `version` performs `op`.
pub fn function_name(version: FmiVersion, op: Op) -> &'static str {
    use FmiVersion::*;
    match (version, op) {
        (Fmi2, Op::Instantiate) => "fmi2Instantiate",
        (Fmi3, Op::Instantiate) => "fmi3InstantiateCoSimulation",
        (Fmi2, Op::FreeInstance) => "fmi2FreeInstance",
        (Fmi3, Op::FreeInstance) => "fmi3FreeInstance",
        (Fmi2, Op::SetDebugLogging) => "fmi2SetDebugLogging",
        (Fmi3, Op::SetDebugLogging) => "fmi3SetDebugLogging",
        (Fmi2, Op::SetupExperiment) => "fmi2SetupExperiment",
        (Fmi3, Op::SetupExperiment) => "fmi3EnterInitializationMode",
        (Fmi2, Op::EnterInitializationMode) => "fmi2EnterInitializationMode",
        (Fmi3, Op::EnterInitializationMode) => "fmi3EnterInitializationMode",
        (Fmi2, Op::ExitInitializationMode) => "fmi2ExitInitializationMode",
        (Fmi3, Op::ExitInitializationMode) => "fmi3ExitInitializationMode",
        (Fmi2, Op::Terminate) => "fmi2Terminate",
        (Fmi3, Op::Terminate) => "fmi3Terminate",
        (Fmi2, Op::Reset) => "fmi2Reset",
        (Fmi3, Op::Reset) => "fmi3Reset",
        (Fmi2, Op::Get(VarType::Real)) => "fmi2GetReal",
        (Fmi2, Op::Get(VarType::Integer)) => "fmi2GetInteger",
        (Fmi2, Op::Get(VarType::Boolean)) => "fmi2GetBoolean",
        (Fmi2, Op::Get(VarType::String)) => "fmi2GetString",
        (Fmi3, Op::Get(VarType::Real)) => "fmi3GetFloat64",
        (Fmi3, Op::Get(VarType::Integer)) => "fmi3GetInt32",
        (Fmi3, Op::Get(VarType::Boolean)) => "fmi3GetBoolean",
        (Fmi3, Op::Get(VarType::String)) => "fmi3GetString",
        (Fmi2, Op::Set(VarType::Real)) => "fmi2SetReal",
        (Fmi2, Op::Set(VarType::Integer)) => "fmi2SetInteger",
        (Fmi2, Op::Set(VarType::Boolean)) => "fmi2SetBoolean",
        (Fmi2, Op::Set(VarType::String)) => "fmi2SetString",
        (Fmi3, Op::Set(VarType::Real)) => "fmi3SetFloat64",
        (Fmi3, Op::Set(VarType::Integer)) => "fmi3SetInt32",
        (Fmi3, Op::Set(VarType::Boolean)) => "fmi3SetBoolean",
        (Fmi3, Op::Set(VarType::String)) => "fmi3SetString",
        (Fmi2, Op::GetFmuState) => "fmi2GetFMUstate",
        (Fmi3, Op::GetFmuState) => "fmi3GetFMUState",
        (Fmi2, Op::SetFmuState) => "fmi2SetFMUstate",
        (Fmi3, Op::SetFmuState) => "fmi3SetFMUState",
        (Fmi2, Op::FreeFmuState) => "fmi2FreeFMUstate",
        (Fmi3, Op::FreeFmuState) => "fmi3FreeFMUState",
        (Fmi2, Op::SerializedFmuStateSize) => "fmi2SerializedFMUstateSize",
        (Fmi3, Op::SerializedFmuStateSize) => "fmi3SerializedFMUStateSize",
        (Fmi2, Op::SerializeFmuState) => "fmi2SerializeFMUstate",
        (Fmi3, Op::SerializeFmuState) => "fmi3SerializeFMUState",
        (Fmi2, Op::DeserializeFmuState) => "fmi2DeSerializeFMUstate",
        (Fmi3, Op::DeserializeFmuState) => "fmi3DeserializeFMUState",
        (Fmi2, Op::DoStep) => "fmi2DoStep",
        (Fmi3, Op::DoStep) => "fmi3DoStep",
        (Fmi2, Op::GetStatus(StatusFn::Status)) => "fmi2GetStatus",
        (Fmi2, Op::GetStatus(StatusFn::Real)) => "fmi2GetRealStatus",
        (Fmi2, Op::GetStatus(StatusFn::Integer)) => "fmi2GetIntegerStatus",
        (Fmi2, Op::GetStatus(StatusFn::Boolean)) => "fmi2GetBooleanStatus",
        (Fmi2, Op::GetStatus(StatusFn::String)) => "fmi2GetStringStatus",
        (Fmi3, Op::GetStatus(_)) => "(no FMI 3.0 status function)",
        (Fmi2, Op::EnterConfigurationMode | Op::ExitConfigurationMode) => {
            "(no FMI 2.0 Configuration Mode)"
        }
        (Fmi2, Op::GetUInt64 | Op::SetUInt64) => "(no FMI 2.0 UInt64)",
        (Fmi3, Op::EnterConfigurationMode) => "fmi3EnterConfigurationMode",
        (Fmi3, Op::ExitConfigurationMode) => "fmi3ExitConfigurationMode",
        (Fmi3, Op::GetUInt64) => "fmi3GetUInt64",
        (Fmi3, Op::SetUInt64) => "fmi3SetUInt64",
        (Fmi2, Op::EnterEventMode) => "fmi2EnterEventMode",
        (Fmi3, Op::EnterEventMode) => "fmi3EnterEventMode",
        (Fmi2, Op::NewDiscreteStates) => "fmi2NewDiscreteStates",
        (Fmi3, Op::NewDiscreteStates) => "fmi3UpdateDiscreteStates",
        (Fmi2, Op::EnterContinuousTimeMode) => "fmi2EnterContinuousTimeMode",
        (Fmi3, Op::EnterContinuousTimeMode) => "fmi3EnterContinuousTimeMode",
        (Fmi2, Op::CompletedIntegratorStep) => "fmi2CompletedIntegratorStep",
        (Fmi3, Op::CompletedIntegratorStep) => "fmi3CompletedIntegratorStep",
        (Fmi2, Op::SetTime) => "fmi2SetTime",
        (Fmi3, Op::SetTime) => "fmi3SetTime",
        (Fmi2, Op::SetContinuousStates) => "fmi2SetContinuousStates",
        (Fmi3, Op::SetContinuousStates) => "fmi3SetContinuousStates",
        (Fmi2, Op::GetDerivatives) => "fmi2GetDerivatives",
        (Fmi3, Op::GetDerivatives) => "fmi3GetContinuousStateDerivatives",
        (Fmi2, Op::GetEventIndicators) => "fmi2GetEventIndicators",
        (Fmi3, Op::GetEventIndicators) => "fmi3GetEventIndicators",
        (Fmi2, Op::GetContinuousStates) => "fmi2GetContinuousStates",
        (Fmi3, Op::GetContinuousStates) => "fmi3GetContinuousStates",
        (Fmi2, Op::GetNominals) => "fmi2GetNominalsOfContinuousStates",
        (Fmi3, Op::GetNominals) => "fmi3GetNominalsOfContinuousStates",
        (Fmi2, Op::GetNumberOf) => "(no FMI 2.0 fmi2GetNumberOf*)",
        (Fmi3, Op::GetNumberOf) => "fmi3GetNumberOfContinuousStates",
        (Fmi2, Op::GetDirectionalDerivative) => "fmi2GetDirectionalDerivative",
        (Fmi3, Op::GetDirectionalDerivative) => "fmi3GetDirectionalDerivative",
        (Fmi2, Op::GetAdjointDerivative) => "(no FMI 2.0 adjoint derivatives)",
        (Fmi3, Op::GetAdjointDerivative) => "fmi3GetAdjointDerivative",
        (Fmi2, Op::GetOutputDerivatives) => "fmi2GetRealOutputDerivatives",
        (Fmi3, Op::GetOutputDerivatives) => "fmi3GetOutputDerivatives",
        (Fmi2, Op::SetInputDerivatives) => "fmi2SetRealInputDerivatives",
        (Fmi3, Op::SetInputDerivatives) => "(no FMI 3.0 input derivatives)",
    }
}

/// Every operation, for tables and tests.
pub const OPS: [Op; 47] = [
    Op::Instantiate,
    Op::FreeInstance,
    Op::SetDebugLogging,
    Op::SetupExperiment,
    Op::EnterInitializationMode,
    Op::ExitInitializationMode,
    Op::Terminate,
    Op::Reset,
    Op::Get(VarType::Real),
    Op::Get(VarType::Integer),
    Op::Get(VarType::Boolean),
    Op::Get(VarType::String),
    Op::Set(VarType::Real),
    Op::Set(VarType::Integer),
    Op::Set(VarType::Boolean),
    Op::Set(VarType::String),
    Op::GetFmuState,
    Op::SetFmuState,
    Op::FreeFmuState,
    Op::SerializedFmuStateSize,
    Op::SerializeFmuState,
    Op::DeserializeFmuState,
    Op::DoStep,
    Op::GetStatus(StatusFn::Status),
    Op::GetStatus(StatusFn::Real),
    Op::GetStatus(StatusFn::Integer),
    Op::GetStatus(StatusFn::Boolean),
    Op::GetStatus(StatusFn::String),
    Op::EnterConfigurationMode,
    Op::ExitConfigurationMode,
    Op::GetUInt64,
    Op::SetUInt64,
    Op::EnterEventMode,
    Op::NewDiscreteStates,
    Op::EnterContinuousTimeMode,
    Op::CompletedIntegratorStep,
    Op::SetTime,
    Op::SetContinuousStates,
    Op::GetDerivatives,
    Op::GetEventIndicators,
    Op::GetContinuousStates,
    Op::GetNominals,
    Op::GetNumberOf,
    Op::GetDirectionalDerivative,
    Op::GetAdjointDerivative,
    Op::GetOutputDerivatives,
    Op::SetInputDerivatives,
];

/// The FMI 3.0 name of an FMI 2.0 identifier that a text (a variable's description, a log
/// category's) may mention: status codes and the functions of [`Op`] that exist in both. Used
/// by fmi-build to write the FMI 3.0 model description from the FMI 2.0 source.
pub fn fmi3_name_of(fmi2: &str) -> Option<&'static str> {
    const STATUSES: [(&str, &str); 7] = [
        ("fmi2OK", "fmi3OK"),
        ("fmi2Warning", "fmi3Warning"),
        ("fmi2Discard", "fmi3Discard"),
        ("fmi2Error", "fmi3Error"),
        ("fmi2Fatal", "fmi3Fatal"),
        ("fmi2True", "fmi3True"),
        ("fmi2False", "fmi3False"),
    ];
    if fmi2 == "fmi2" {
        return Some("fmi3");
    }
    if let Some((_, n)) = STATUSES.iter().find(|(a, _)| *a == fmi2) {
        return Some(n);
    }
    OPS.iter()
        .filter(|op| {
            !matches!(
                op,
                Op::GetStatus(_)
                    | Op::GetNumberOf
                    | Op::GetAdjointDerivative
                    | Op::SetInputDerivatives
            )
        })
        .find(|op| function_name(FmiVersion::Fmi2, **op) == fmi2)
        .map(|op| function_name(FmiVersion::Fmi3, *op))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_codes_round_trip_and_every_phase_has_a_name() {
        for p in Phase::ALL {
            assert_eq!(Phase::from_code(p.code()), Some(p));
            assert!(!p.name(FmiVersion::Fmi2).is_empty() && !p.name(FmiVersion::Fmi3).is_empty());
        }
        assert_eq!(Phase::from_code(9), None);
        assert_eq!(Phase::StepComplete.name(FmiVersion::Fmi3), "StepMode");
        assert_eq!(Phase::Error.name(FmiVersion::Fmi3), "Terminated");
    }

    #[test]
    fn phase_sets() {
        let s = Phases::of(&[Instantiated, Terminated]);
        assert!(s.contains(Instantiated) && s.contains(Terminated) && !s.contains(Error));
        // A set: a phase named twice is in it once, not toggled out.
        assert!(Phases::of(&[EventMode, EventMode, EventMode]).contains(EventMode));
        assert!(Phases::of(&[EventMode, EventMode]).contains(EventMode));
        assert!(Phase::ALL
            .iter()
            .all(|p| Phases::ALL.contains(*p) && !Phases::NONE.contains(*p)));
    }

    #[test]
    fn the_versions_differ_only_where_the_standards_do() {
        for op in OPS {
            let cs = Interface::CoSimulation;
            let (a, b) = (
                allowed(FmiVersion::Fmi2, cs, op),
                allowed(FmiVersion::Fmi3, cs, op),
            );
            match op {
                Op::SetupExperiment | Op::GetStatus(_) => assert_eq!(b, Phases::NONE, "{op:?}"),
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
                | Op::GetNumberOf => assert!(a == Phases::NONE && b == Phases::NONE, "{op:?}"),
                Op::EnterConfigurationMode
                | Op::ExitConfigurationMode
                | Op::GetUInt64
                | Op::SetUInt64
                | Op::GetAdjointDerivative => assert_eq!(a, Phases::NONE, "{op:?}"),
                // FMI 3.0 has no input derivatives.
                Op::SetInputDerivatives => assert_eq!(b, Phases::NONE, "{op:?}"),
                // FMI 3.0 has no StepFailed for it.
                Op::GetDirectionalDerivative => {
                    assert!(a.contains(StepFailed) && !b.contains(StepFailed));
                    assert!(Phase::ALL
                        .iter()
                        .filter(|p| **p != StepFailed)
                        .all(|p| a.contains(*p) == b.contains(*p)));
                }
                Op::Get(_) => {
                    assert!(!a.contains(Instantiated) && b.contains(Instantiated));
                    assert!(Phase::ALL
                        .iter()
                        .filter(|p| !matches!(
                            p,
                            Instantiated | ConfigurationMode | EventMode | ContinuousTimeMode
                        ))
                        .all(|p| a.contains(*p) == b.contains(*p)));
                }
                _ => assert_eq!(a, b, "{op:?}"),
            }
        }
    }

    #[test]
    fn names_follow_each_standard() {
        assert_eq!(
            function_name(FmiVersion::Fmi2, Op::Get(VarType::Real)),
            "fmi2GetReal"
        );
        assert_eq!(
            function_name(FmiVersion::Fmi3, Op::Get(VarType::Real)),
            "fmi3GetFloat64"
        );
        assert_eq!(
            function_name(FmiVersion::Fmi3, Op::DeserializeFmuState),
            "fmi3DeserializeFMUState"
        );
        assert_eq!(type_name(FmiVersion::Fmi3, VarType::Integer), "Int32");
        assert_eq!(fmi3_name_of("fmi2Error"), Some("fmi3Error"));
        assert_eq!(
            fmi3_name_of("fmi2ExitInitializationMode"),
            Some("fmi3ExitInitializationMode")
        );
        assert_eq!(fmi3_name_of("fmi2SetReal"), Some("fmi3SetFloat64"));
        assert_eq!(fmi3_name_of("fmi2"), Some("fmi3"));
        assert_eq!(fmi3_name_of("fmi2GetRealStatus"), None);
        assert_eq!(fmi3_name_of("fmi2CancelStep"), None);
    }

    #[test]
    fn fmi2_names_translate_to_fmi3() {
        for (fmi2, fmi3) in [
            ("Real", "Float64"),
            ("Integer", "Int32"),
            ("Boolean", "Boolean"),
            ("StepComplete", "StepMode"),
            ("Error", "Terminated"),
            ("Instantiated", "Instantiated"),
            ("fmi2Instantiate", "fmi3InstantiateCoSimulation"),
            ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
            ("fmi2GetInteger", "fmi3GetInt32"),
            ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
            ("fmi2DoStep", "fmi3DoStep"),
            ("fmi2GetRealStatus", "fmi3GetRealStatus"),
            ("fmi2OK", "fmi3OK"),
        ] {
            assert_eq!(FmiVersion::Fmi3.name(fmi2), fmi3);
            assert_eq!(FmiVersion::Fmi2.name(fmi2), fmi2);
        }
    }
}
