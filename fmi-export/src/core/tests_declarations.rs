//! Unit tests of what the core derives from a model's declarations, on a model that declares
//! what the other test models do not: no partial derivatives (each FMI 3.0 function names the
//! capability it lacks), partials that are not finite, a `samples_per_step` starting above 1
//! (in Co-Simulation; Model Exchange keeps 1) with an input block of its own start value, a
//! variable only FMI 3.0 exposes, parameters bounded on both sides or on one, and the trace of
//! calls (`logCalls`).

use super::test_support::{enter_initialization, recorded, variable, Log};
use super::*;
use crate::{
    BlockPort, BlockPorts, Blocks, Causality, CoSimModel, Context, Start, StateReader, StateWriter,
    StructuralParameter, VarType, Variability, Variable,
};

const fn real(
    name: &'static str,
    vr: u32,
    causality: Causality,
    variability: Variability,
    start: Option<f64>,
) -> Variable {
    let start = match start {
        Some(x) => Some(Start::Real(x)),
        None => None,
    };
    variable(name, vr, VarType::Real, causality, variability, start)
}

const U: u32 = 0;
const Y: u32 = 1;
const Z: u32 = 2;
/// Parameters in [0, 10], ≥ 1 and ≤ −1.
const K: u32 = 3;
const LO: u32 = 4;
const HI: u32 = 5;
/// FMI 3.0 only (6 is `time`'s, one above the largest of `VARIABLES`).
const W: u32 = 7;
const SPS: u32 = 10;
const A_BLOCK: u32 = 11;
const Y_BLOCK: u32 = 12;
/// The start of `samples_per_step` and of the input block (which replaces no scalar).
const N0: u64 = 4;
const A0: f64 = 0.75;
const W0: f64 = 0.5;

const VARIABLES: &[Variable] = &[
    real("u", U, Causality::Input, Variability::Continuous, Some(0.0)),
    real("y", Y, Causality::Output, Variability::Continuous, None),
    real("z", Z, Causality::Output, Variability::Continuous, None),
    bounded("k", K, Some(0.0), Some(10.0)),
    bounded("lo", LO, Some(1.0), None),
    bounded("hi", HI, None, Some(-1.0)),
];

/// A fixed parameter within `min`/`max`, starting at 0 (so `lo` and `hi` start outside).
const fn bounded(name: &'static str, vr: u32, min: Option<f64>, max: Option<f64>) -> Variable {
    let mut v = real(
        name,
        vr,
        Causality::Parameter,
        Variability::Fixed,
        Some(0.0),
    );
    v.min = min;
    v.max = max;
    v
}

const BLOCKS: Blocks = Blocks {
    samples_per_step: Some(StructuralParameter {
        name: "samples_per_step",
        vr: SPS,
        start: N0,
        min: 1,
        max: 8,
    }),
    ports: &[
        BlockPort {
            var: real(
                "a_block",
                A_BLOCK,
                Causality::Input,
                Variability::Continuous,
                Some(A0),
            ),
            scalar: None,
        },
        BlockPort {
            var: real(
                "y_block",
                Y_BLOCK,
                Causality::Output,
                Variability::Continuous,
                None,
            ),
            scalar: None,
        },
    ],
    fmi3_variables: &[real(
        "w",
        W,
        Causality::Parameter,
        Variability::Fixed,
        Some(W0),
    )],
};

/// y = u, z = ln u (∂z/∂u = 1/u: infinite at the start u = 0); `PARTIALS` is its
/// `providesDirectionalDerivative`.
struct Probe<const PARTIALS: bool> {
    u: f64,
    w: f64,
    /// k, lo, hi
    bounded: [f64; 3],
    blocks: BlockPorts,
}

impl<const PARTIALS: bool> CoSimModel for Probe<PARTIALS> {
    const MODEL_IDENTIFIER: &'static str = "Probe";
    const GUID: &'static str = "{probe}";
    const VARIABLES: &'static [Variable] = VARIABLES;
    const LOG_CATEGORIES: &'static [&'static str] =
        &["logStatusWarning", "logStatusError", "logCalls"];
    const BLOCKS: Blocks = BLOCKS;
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = PARTIALS;
    const MODEL_EXCHANGE: bool = true;

    fn new() -> Self {
        Probe {
            u: 0.0,
            w: 0.0,
            bounded: [0.0; 3],
            blocks: BlockPorts::new(BLOCKS.ports),
        }
    }
    fn partial_derivative(&self, unknown: u32, _known: u32) -> f64 {
        match unknown {
            Y => 1.0,
            _ => 1.0 / self.u,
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
            U | Y => self.u,
            Z => self.u.ln(),
            W => self.w,
            K | LO | HI => self.bounded[(vr - K) as usize],
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn set_real(&mut self, vr: u32, x: f64) {
        match vr {
            U => self.u = x,
            W => self.w = x,
            K | LO | HI => self.bounded[(vr - K) as usize] = x,
            _ => unreachable!("real vr {vr}"),
        }
    }
    fn calculate(&mut self, _ctx: &Context) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _ctx: &Context, _t: f64, _h: f64) -> Result<(), String> {
        Ok(())
    }
    fn save_state(&self, w: &mut StateWriter) {
        w.f64(self.u);
    }
    fn load_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        self.u = r.f64()?;
        Ok(())
    }
}

fn probe<const PARTIALS: bool>(version: FmiVersion) -> (Instance<Probe<PARTIALS>>, Log) {
    recorded(version, Interface::CoSimulation)
}

fn last_message(log: &Log) -> String {
    log.borrow().last().map(|e| e.2.clone()).unwrap_or_default()
}

fn initialized<const PARTIALS: bool>(version: FmiVersion) -> (Instance<Probe<PARTIALS>>, Log) {
    let (mut inst, log) = probe::<PARTIALS>(version);
    assert_eq!(inst.set_real(&[LO, HI], &[1.0, -1.0]), Status::Ok);
    assert_eq!(enter_initialization(&mut inst, 0.0), Status::Ok);
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
    (inst, log)
}

#[test]
fn without_partials_each_function_names_the_capability_it_lacks() {
    let cases = [
        (
            FmiVersion::Fmi2,
            false,
            "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative is false)",
        ),
        (
            FmiVersion::Fmi3,
            false,
            "fmi3GetDirectionalDerivative: not supported (providesDirectionalDerivatives is false)",
        ),
        (
            FmiVersion::Fmi3,
            true,
            "fmi3GetAdjointDerivative: not supported (providesAdjointDerivatives is false)",
        ),
    ];
    for (version, adjoint, message) in cases {
        let (mut inst, log) = initialized::<false>(version);
        let mut out = [0.0];
        let status = if adjoint {
            inst.get_adjoint_derivative(&[Y], &[U], &[1.0], &mut out)
        } else {
            inst.get_directional_derivative(&[Y], &[U], &[1.0], &mut out)
        };
        assert_eq!(status, Status::Error);
        assert_eq!(last_message(&log), message);
    }
}

#[test]
fn a_partial_that_is_not_finite_is_an_error_naming_its_variable() {
    for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
        let (mut inst, log) = initialized::<true>(version);
        let f = inst.fname(Op::GetDirectionalDerivative);
        let mut out = [0.0; 2];
        assert_eq!(
            inst.get_directional_derivative(&[Y, Z], &[U], &[1.0], &mut out),
            Status::Error
        );
        assert_eq!(
            last_message(&log),
            format!("{f}: the derivative for z is inf at t = 0")
        );
        // A finite row alone is fine.
        assert_eq!(
            inst.get_directional_derivative(&[Y], &[U], &[1.0], &mut out[..1]),
            Status::Ok
        );
        assert_eq!(out[0], 1.0);
    }
    // The adjoint's rows are the knowns: 1·1 + ∞·0 is NaN, and its name is the known's.
    let (mut inst, log) = initialized::<true>(FmiVersion::Fmi3);
    let mut out = [0.0];
    assert_eq!(
        inst.get_adjoint_derivative(&[Y, Z], &[U], &[1.0, 0.0], &mut out),
        Status::Error
    );
    assert_eq!(
        last_message(&log),
        "fmi3GetAdjointDerivative: the derivative for u is NaN at t = 0"
    );
}

#[test]
fn block_ports_start_at_the_declared_size_and_input_start_in_fmi3_only() {
    let (mut inst, _) = probe::<true>(FmiVersion::Fmi3);
    assert_eq!(inst.samples_per_step(), N0);
    let mut a = [0.0; N0 as usize];
    assert_eq!(inst.get_real(&[A_BLOCK], &mut a), Status::Ok);
    assert_eq!(a, [A0; N0 as usize]);
    let mut n = [0];
    assert_eq!(inst.get_uint64(&[SPS], &mut n), Status::Ok);
    assert_eq!(n, [N0]);
    // Resized in Configuration Mode, then back to the start by a reset.
    assert_eq!(inst.enter_configuration_mode(), Status::Ok);
    assert_eq!(inst.set_uint64(&[SPS], &[2]), Status::Ok);
    assert_eq!(inst.exit_configuration_mode(), Status::Ok);
    assert_eq!(inst.set_real(&[A_BLOCK], &[1.0, 2.0]), Status::Ok);
    assert_eq!(inst.reset(), Status::Ok);
    assert_eq!(inst.samples_per_step(), N0);
    assert_eq!(inst.get_real(&[A_BLOCK], &mut a), Status::Ok);
    assert_eq!(a, [A0; N0 as usize]);
    // FMI 2.0 has no block ports: one sample per step, whatever the FMI 3.0 start; Model
    // Exchange keeps one element (and refuses more).
    let (inst, _) = probe::<true>(FmiVersion::Fmi2);
    assert_eq!(inst.samples_per_step(), 1);
    assert_eq!(inst.model().blocks.get(A_BLOCK).len(), 1);
    let logger = Logger::new(None, Probe::<true>::LOG_CATEGORIES, false);
    let mut me = Instance::<Probe<true>>::new(FmiVersion::Fmi3, Interface::ModelExchange, logger);
    assert_eq!(me.samples_per_step(), 1);
    assert_eq!(me.get_uint64(&[SPS], &mut n), Status::Ok);
    assert_eq!(n, [1]);
    assert_eq!(me.get_real(&[A_BLOCK], &mut a[..1]), Status::Ok);
    assert_eq!(a[0], A0);
    assert_eq!(me.reset(), Status::Ok);
    assert_eq!(me.samples_per_step(), 1);
}

#[test]
fn a_variable_only_fmi3_exposes_is_unknown_to_fmi2() {
    let (mut inst, _) = probe::<true>(FmiVersion::Fmi3);
    let mut w = [0.0];
    assert_eq!(inst.get_real(&[W], &mut w), Status::Ok);
    assert_eq!(w, [W0]);
    assert_eq!(inst.set_real(&[W], &[0.25]), Status::Ok);
    assert_eq!(inst.get_real(&[U, W], &mut [0.0, 0.0]), Status::Ok);
    assert_eq!(inst.model().w, 0.25);
    let (mut inst, log) = initialized::<true>(FmiVersion::Fmi2);
    assert_eq!(inst.get_real(&[W], &mut w), Status::Error);
    assert_eq!(last_message(&log), "fmi2GetReal: unknown value reference 7");
}

#[test]
fn calls_are_traced_only_once_log_calls_is_enabled() {
    let (mut inst, log) = probe::<true>(FmiVersion::Fmi3);
    let formatted = std::cell::Cell::new(0);
    let trace = |inst: &Instance<Probe<true>>| {
        inst.log_call(|| {
            formatted.set(formatted.get() + 1);
            "fmi3DoStep: t = 0, h = 0.001".into()
        })
    };
    trace(&inst);
    assert!(log.borrow().is_empty());
    assert_eq!(formatted.get(), 0, "formatted although not delivered");
    assert_eq!(inst.set_debug_logging(true, &["logCalls"]), Status::Ok);
    trace(&inst);
    assert_eq!(
        log.borrow().last().cloned(),
        Some((
            Status::Ok,
            "logCalls".to_string(),
            "fmi3DoStep: t = 0, h = 0.001".to_string()
        ))
    );
    assert_eq!(formatted.get(), 1);
}

#[test]
fn a_parameter_outside_its_bounds_is_refused_naming_them() {
    let cases = [
        (K, 10.5, "k: must be in [0, 10], got 10.5"),
        (LO, 0.5, "lo: must be >= 1, got 0.5"),
        (HI, 0.0, "hi: must be <= -1, got 0"),
    ];
    for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
        for (vr, x, message) in cases {
            let (mut inst, log) = probe::<true>(version);
            assert_eq!(inst.set_real(&[LO, HI, vr], &[1.0, -1.0, x]), Status::Ok);
            assert_eq!(enter_initialization(&mut inst, 0.0), Status::Ok);
            assert_eq!(inst.exit_initialization_mode(), Status::Error);
            let f = inst.fname(Op::ExitInitializationMode);
            assert_eq!(last_message(&log), format!("{f}: {message}"));
        }
    }
}
