//! What the core's unit tests share: their models' variables, an instance whose logger records
//! every message, and the way into Initialization Mode in either version.

use super::*;
use crate::{Causality, CoSimModel, Start, VarType, Variability, Variable};
use std::cell::RefCell;
use std::rc::Rc;

/// The messages an instance logged: (status, category, text).
pub(super) type Log = Rc<RefCell<Vec<(Status, String, String)>>>;

/// A fresh instance of `M` whose messages go to the returned log (`loggingOn` false).
pub(super) fn recorded<M: CoSimModel>(
    version: FmiVersion,
    interface: Interface,
) -> (Instance<M>, Log) {
    let log: Log = Rc::default();
    let l = log.clone();
    let sink: Sink =
        std::rc::Rc::new(move |s, c, m| l.borrow_mut().push((s, c.to_string(), m.to_string())));
    let logger = Logger::new(Some(sink), M::LOG_CATEGORIES, false);
    (Instance::new(version, interface, logger), log)
}

/// fmi2SetupExperiment + fmi2EnterInitializationMode, or fmi3EnterInitializationMode, from
/// `start` without tolerance or stop time.
pub(super) fn enter_initialization<M: CoSimModel>(inst: &mut Instance<M>, start: f64) -> Status {
    match inst.version() {
        FmiVersion::Fmi2 => {
            assert_eq!(inst.setup_experiment(None, start, None), Status::Ok);
            inst.enter_initialization_mode()
        }
        FmiVersion::Fmi3 => inst.enter_initialization_mode_with(None, start, None),
    }
}

/// A variable of a test model, unbounded.
pub(super) const fn variable(
    name: &'static str,
    vr: u32,
    ty: VarType,
    causality: Causality,
    variability: Variability,
    start: Option<Start>,
) -> Variable {
    Variable {
        name,
        vr,
        ty,
        causality,
        variability,
        start,
        min: None,
        max: None,
    }
}
