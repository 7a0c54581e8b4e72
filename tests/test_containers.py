"""The container FMUs (dist/containers/*.fmu, fmpy's container engine) stepped at 1 ms by three
FMI 2.0 masters — fmpy, libcosim, Ecos — against the same system run one tick per step by a
Jacobi loop of our own over the component FMUs (the engine's coupling inside: every component
steps [t, t+h), then each connection's output goes to its input, connection after connection;
at initialization the connections are copied once, in the same order, before the components
leave initialization mode). Outputs at every
1 ms point must agree to 1e-12 relative, every container parameter must read back as set.
Every component parameter is a container parameter; a shared one (the motor's, bound to both
motors and to the modulators' motor_*) set once through the container must equal setting it in
every component it is bound to, and leaving any one of them out must show. The container's
documentation/index.html says what is bound to what and what the engine does with a
component's error message.
"""
import json
import math
import zipfile

import fmpy
import numpy as np
import pytest
from conftest import DIST
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from drive_study import containers, ssp
from drive_study.fmu import open_fmu

H = ssp.H
STEP = 1e-3               # the outside master's step
RATIO = int(round(STEP / H))
SECONDS = 0.05            # 50 outer steps, 5000 ticks
N_OUTER = int(round(SECONDS / STEP))


def container(name):
    p = DIST / "containers" / f"{name}.fmu"
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus (it builds the containers)", pytrace=False)
    return p


def system(name):
    return next(s for s in containers.systems(DIST) if s[0] == name)


def exposed(name):
    """[(container variable, component, component variable)] of the container's outputs."""
    return [(f"{c}.{o}", c, o) for c, outs in containers.OUTPUTS[name].items() for o in outs]


def bindings(name):
    """{container variable: [(component, component variable)]} as the built container binds
    them (resources/container.json: variable i is value reference i + 1, time is 0)."""
    path = container(name)
    with zipfile.ZipFile(path) as z:
        cfg = json.loads(z.read("resources/container.json"))
    md = read_model_description(str(path))
    names = [c["name"] for c in cfg["components"]]
    kinds = {c.name: c.kind for c in system(name)[2]}
    by_vr = {}
    for k in set(kinds.values()):
        for v in read_model_description(str(DIST / f"{ssp.FMUS[k]}.fmu")).modelVariables:
            by_vr[(k, v.type, v.valueReference)] = v.name
    types = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
    out = {}
    for i, var in enumerate(cfg["variables"]):
        v = md.modelVariables[i + 1]
        assert v.valueReference == i + 1, (v.name, v.valueReference)
        out[v.name] = [(names[c], by_vr[(kinds[names[c]], types[var["variableType"]], vr)])
                       for c, vr in var["mappings"]]
    return out


def expected_targets(name, variable):
    """What the container parameter `variable` must be bound to: `motor.<p>` to every motor's
    <p> (the drive's motor and the reference are one machine) and, for Rs Rr Ls Lr Lm, to every
    modulator's design motor motor_<p>; `<component>.<p>` to that component's <p> alone."""
    _, _, comps, _, _ = system(name)
    comp, p = variable.split(".", 1)
    if comp != "motor":
        return [(comp, p)]
    return ([(c.name, p) for c in comps if c.kind == "motor"]
            + [(c.name, f"motor_{p}") for c in comps if c.kind == "modulator" and p in ssp.MOTOR_NAMES])


def component_parameters(name):
    """{(component, parameter): (type, value)} of every parameter of every component: the
    system's value, else the FMU's start."""
    _, _, comps, _, _ = system(name)
    out = {}
    for c in comps:
        for v in read_model_description(str(DIST / f"{ssp.FMUS[c.kind]}.fmu")).modelVariables:
            if v.causality == "parameter":
                value = c.params.get(v.name, v.start)
                if v.type == "Real":
                    value = float(value)
                elif v.type == "Integer":
                    value = int(value)
                elif v.type == "Boolean":
                    value = value in (True, "true", "1", 1)
                out[(c.name, v.name)] = (v.type, value)
    return out


def _set(fmu, kind, vr, value):
    {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
     "String": fmu.setString}[kind]([vr], [value])


def _get(fmu, kind, vr):
    if kind == "String":
        return fmu.getString([vr])[0].decode()
    return {"Real": fmu.getReal, "Integer": fmu.getInteger, "Boolean": fmu.getBoolean}[kind]([vr])[0]


def calculated(name):
    """[(container variable, component, component variable)] of the calculated parameters
    (Real) the container exposes: the modulators' NTF figures."""
    md = read_model_description(str(container(name)))
    return [(v.name, *v.name.split(".", 1)) for v in md.modelVariables
            if v.causality == "calculatedParameter" and v.type == "Real"]


def jacobi_one_tick(name, load_torque=None, overrides=None, seconds=SECONDS, with_calculated=False):
    """The system's outputs at every STEP point, one tick per step, Jacobi as the engine.
    `overrides` {(component, variable): value} are set after the system's parameters; with
    `with_calculated` also the calculated parameters {container variable: value}."""
    _, _, comps, conns, _ = system(name)
    overrides = overrides or {}
    inst, files = {}, {}
    try:
        for c in comps:
            f = files[c.name] = open_fmu(str(DIST / f"{ssp.FMUS[c.kind]}.fmu"))
            fmu = inst[c.name] = FMU2Slave(guid=f.md.guid, unzipDirectory=f.unzipdir,
                                            modelIdentifier=f.md.coSimulation.modelIdentifier, instanceName=c.name)
            fmu.instantiate()
            values = dict(c.params)
            if load_torque is not None and "load_torque" in values:
                values["load_torque"] = load_torque
            values.update({var: v for (comp, var), v in overrides.items() if comp == c.name})
            for p, v in values.items():
                _set(fmu, f.vars[p].type, f.vr[p], v)
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()

        def copy():
            # connection after connection, as the engine does: at initialization an output
            # can depend on an input just copied (a modulator's initial level on its v_ref)
            for (a, ac), (b, bc) in conns:
                inst[b].setReal([files[b].vr[bc]], inst[a].getReal([files[a].vr[ac]]))

        copy()
        for c in comps:
            inst[c.name].exitInitializationMode()
        calc = {n: inst[comp].getReal([files[comp].vr[var]])[0] for n, comp, var in calculated(name)}
        rows = []
        for k in range(int(round(seconds / STEP)) * RATIO):
            for c in comps:
                inst[c.name].doStep(k * H, H)
            copy()
            if (k + 1) % RATIO == 0:
                row = []
                for _, comp, var in exposed(name):
                    f, fmu = files[comp], inst[comp]
                    row.append(fmu.getBoolean([f.vr[var]])[0] if f.vars[var].type == "Boolean"
                               else fmu.getReal([f.vr[var]])[0])
                rows.append(row)
    finally:
        for fmu in inst.values():
            fmu.terminate()
            fmu.freeInstance()
    out = np.array(rows, dtype=float)
    return (out, calc) if with_calculated else out


def fmpy_container(name, load_torque=None, start=None, seconds=SECONDS):
    """The container stepped at STEP by fmpy's FMU2Slave: outputs per point, its parameters and
    calculated parameters as read through it. `start` {container variable: value} is set
    after instantiation, before initialization (as fmpy's simulate_fmu sets start_values)."""
    path = container(name)
    md = read_model_description(str(path))
    f = open_fmu(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=f.unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="container")
    fmu.instantiate()
    try:
        for n, v in (start or {}).items():
            _set(fmu, f.vars[n].type, f.vr[n], v)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if load_torque is not None:
            fmu.setReal([f.vr["load_torque"]], [load_torque])
        fmu.exitInitializationMode()
        params = {v.name: _get(fmu, v.type, v.valueReference) for v in md.modelVariables
                  if v.causality in ("parameter", "calculatedParameter")}
        rows = []
        for k in range(int(round(seconds / STEP))):
            fmu.doStep(k * STEP, STEP)
            rows.append([fmu.getBoolean([f.vr[n]])[0] if f.vars[n].type == "Boolean" else fmu.getReal([f.vr[n]])[0]
                         for n, _, _ in exposed(name)])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return np.array(rows, dtype=float), params


def mismatches(got, want, name):
    """[(point, output, got, want)] where `got` and `want` differ by more than 1e-12 relative."""
    assert got.shape == want.shape, (got.shape, want.shape)
    scale = np.maximum(np.abs(want), 1e-300)
    rel = np.abs(got - want) / scale
    bad = np.argwhere((rel > 1e-12) & (np.abs(got - want) > 1e-12 * np.max(np.abs(want), axis=0)))
    names = [n for n, _, _ in exposed(name)]
    return [(int(k), names[j], got[k, j], want[k, j]) for k, j in bad]


def assert_same(got, want, name):
    bad = mismatches(got, want, name)
    assert not bad, bad[:5]


@pytest.fixture(scope="module", params=["Table2Cell", "ThreePhaseDrive"])
def reference(request):
    return request.param, jacobi_one_tick(request.param)


def test_fmpy_at_1_ms_equals_the_one_tick_jacobi_run(reference):
    name, want = reference
    got, _ = fmpy_container(name)
    assert_same(got, want, name)
    assert np.any(want != 0)


def test_every_parameter_reads_back_as_set(reference):
    name, _ = reference
    _, params = fmpy_container(name)
    values = component_parameters(name)
    md = read_model_description(str(container(name)))
    for v in md.modelVariables:
        if v.causality == "parameter":
            comp, var = bindings(name)[v.name][0]
            assert params[v.name] == values[(comp, var)][1], (v.name, params[v.name], values[(comp, var)])
    _, _, comps, _, _ = system(name)
    for c in comps:                        # the system's own values, each where it is bound
        for p, value in c.params.items():
            if (c.name, p) not in {t for _, (_, ts) in containers.INPUTS.get(name, {}).items() for t in ts}:
                n = next(n for n, ts in bindings(name).items() if (c.name, p) in ts)
                assert params[n] == value, (c.name, p, n, params[n], value)


def test_every_component_parameter_is_a_container_parameter(reference):
    """Reported: fmpy refused modulator.h_inf, fir_order, fs and motor.J ("could not be set"):
    the container exposed only the parameters the system sets. Now every parameter of every
    component is bound to exactly one container parameter, the motors' to one `motor.<p>` for
    both motors (and for Rs Rr Ls Lr Lm the modulators' motor_<p>), and simulate_fmu sets them
    all."""
    name, _ = reference
    bound = bindings(name)
    md = read_model_description(str(container(name)))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    inputs = {t for _, (_, ts) in containers.INPUTS.get(name, {}).items() for t in ts}
    covered = [t for n in params for t in bound[n]]
    assert len(covered) == len(set(covered))
    assert set(covered) == set(component_parameters(name)) - inputs
    _, _, comps, _, _ = system(name)
    motors = [c.name for c in comps if c.kind == "motor"]
    modulators = [c.name for c in comps if c.kind == "modulator"]
    for (comp, p) in component_parameters(name):
        n = next(n for n in params if (comp, p) in bound[n])
        shared = comp in motors or (comp in modulators and p.startswith("motor_")
                                    and p[len("motor_"):] in ssp.MOTOR_NAMES)
        assert n == (f"motor.{p.removeprefix('motor_')}" if shared else f"{comp}.{p}"), (comp, p, n)
        assert bound[n] == expected_targets(name, n), (n, bound[n])
    start = {n: {"Real": float, "Integer": int, "Boolean": lambda s: s == "true", "String": str}[v.type](v.start)
             for n, v in params.items()}
    assert {n for n in start if n.split(".")[1] in ("h_inf", "fir_order", "fs", "J")} >= {
        f"{m}.{p}" for m in modulators for p in ("h_inf", "fir_order", "fs")} | {"motor.J"}
    simulate_fmu(str(container(name)), start_values=start, stop_time=2 * STEP, output_interval=STEP)


SHORT = 0.02              # s: the parameter runs
#: a value for each motor parameter (the shared set); `model` flips between the systems' models
MOTOR_VALUES = {"Rs": 10.0, "Rr": 10.0, "Ls": 0.5, "Lr": 0.5, "Lm": 0.4, "P": 6, "B": 0.05, "J": 0.05,
                "f_supply": 45.0, "slip": 0.043, "w_m_start": 100.0, "start_voltage": 150.0,
                "start_frequency": 45.0, "start_phase": 0.5}
CASES = ([("Table2Cell", "motor.model", 1), ("ThreePhaseDrive", "motor.model", 2)]
         + [(s, f"motor.{p}", v) for s in ("Table2Cell", "ThreePhaseDrive") for p, v in MOTOR_VALUES.items()]
         # the reported ones and one that shows only in the prediction, on one component each
         + [("Table2Cell", "modulator.h_inf", 1.3), ("Table2Cell", "modulator.fir_order", 5),
            ("Table2Cell", "modulator.fs", 5e4), ("Table2Cell", "modulator.eval_slip", 0.3),
            ("ThreePhaseDrive", "modulator_b.h_inf", 1.3)])
#: (system, parameter) that changes no output and no calculated parameter of that system: the
#: linearized motor (Table2Cell) has no mechanics, its speed (f_supply) is not an output and it
#: starts from start_voltage = 0, so the start supply's frequency and phase do nothing; the
#: nonlinear one (ThreePhaseDrive) has no fixed slip and starts in the steady state, not at
#: w_m_start
INERT = ({("Table2Cell", f"motor.{p}") for p in ("P", "B", "J", "f_supply", "w_m_start", "start_frequency",
                                                  "start_phase")}
         | {("ThreePhaseDrive", "motor.slip"), ("ThreePhaseDrive", "motor.w_m_start")})


@pytest.mark.parametrize("name,variable,value", CASES, ids=[f"{s}:{v}" for s, v, _ in CASES])
def test_a_parameter_set_once_reaches_every_component_bound_to_it(name, variable, value):
    """Reported: `motor.Rs = 10` alone gave 12.5 dB and `motor.slip = 0.043` 1.86 dB, the
    reference and the modulator's design keeping the old values. Set through the container, a
    parameter must equal the one-tick Jacobi run with it set in every component it is bound to
    (outputs at every 1 ms point and the modulators' calculated parameters), and the run that
    leaves any one of those components out must differ from it."""
    got, params = fmpy_container(name, start={variable: value}, seconds=SHORT)
    assert params[variable] == value
    targets = expected_targets(name, variable)
    assert bindings(name)[variable] == targets
    want, calc = jacobi_one_tick(name, overrides={t: value for t in targets}, seconds=SHORT, with_calculated=True)
    assert_same(got, want, name)
    assert {n: params[n] for n in calc} == calc
    if (name, variable) in INERT:
        plain, plain_calc = jacobi_one_tick(name, seconds=SHORT, with_calculated=True)
        assert not mismatches(want, plain, name) and plain_calc == calc, f"{variable} acts in {name}: not inert"
        return
    for t in targets:
        partial, partial_calc = jacobi_one_tick(name, overrides={u: value for u in targets if u != t},
                                                seconds=SHORT, with_calculated=True)
        assert mismatches(got, partial, name) or partial_calc != calc, f"{variable}: without {t} no difference"


def test_the_documentation_lists_every_variable_and_what_it_is_bound_to(reference):
    name, _ = reference
    with zipfile.ZipFile(container(name)) as z:
        doc = z.read("documentation/index.html").decode()
    rows = {}
    for row in doc.split("<tr>")[1:]:
        cells = row.split("</td>")
        if len(cells) > 1:
            rows.setdefault(cells[0].removeprefix("<td>").removeprefix("<code>").removesuffix("</code>"), []).append(row)
    for n, targets in bindings(name).items():
        assert n in rows, n
        for comp, var in targets:
            assert any(f"<code>{comp}.{var}</code>" in r for r in rows[n]), (n, comp, var)
    assert "motor.&lt;p&gt;" in doc and "reference.*" in doc


def test_a_component_error_reaches_the_master_as_documented():
    """Reported: ThreePhaseDrive with modulator_b.design_slip = 0 logged only "fmi2GetReal:
    design_slip: must be in (0, 1], got 0" under the container's instance name. The engine
    (fmpy 0.3.32) instantiates the components with their names but forwards their messages
    with the container's instance name and without it; with loggingOn it names the component
    of every call it makes, the failing one with fmi2Error. The documentation must say so."""
    path = container("ThreePhaseDrive")
    md = read_model_description(str(path))
    f = open_fmu(str(path))

    def run(logging_on):
        logs = []
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: logs.append(
            (inst.decode(), status, cat.decode(), msg.decode())))
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=f.unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="drive")
        fmu.instantiate(callbacks=callbacks, loggingOn=logging_on)
        try:
            fmu.setReal([f.vr["modulator_b.design_slip"]], [0.0])
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
                fmu.exitInitializationMode()
        finally:
            fmu.freeInstance()
        return logs

    quiet = run(False)
    errors = [m for m in quiet if m[1] >= 3]
    assert errors and all(inst == "drive" for inst, _, _, _ in quiet)
    assert any("design_slip: must be in (0, 1], got 0" in m for _, _, _, m in errors)
    assert not any("modulator_b" in m for _, _, _, m in quiet)      # the engine's limit, documented
    loud = run(True)
    assert any(m.startswith("[modulator_b] fmi2GetReal(") and m.endswith("-> fmi2Error") and s >= 3
               for _, s, _, m in loud)
    with zipfile.ZipFile(path) as z:
        doc = z.read("documentation/index.html").decode()
    for phrase in ("container's</em> instance name", "logFMICalls", "loggingOn = fmi2True", "debug_logging=True",
                   "[modulator_b] fmi2GetReal", "fmi2SetDebugLogging</code> is not", "fmi2ExitInitializationMode"):
        assert phrase in doc, phrase


def test_the_container_input_reaches_both_motors():
    """ThreePhaseDrive's load_torque, set through the container, equals setting it on each motor."""
    got, _ = fmpy_container("ThreePhaseDrive", load_torque=3.0)
    want = jacobi_one_tick("ThreePhaseDrive", load_torque=3.0)
    assert_same(got, want, "ThreePhaseDrive")


def test_libcosim_at_1_ms(reference):
    name, want = reference
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(int(round(STEP * 1e9)))
    s = ex.add_local_slave(CosimLocalSlave(str(container(name)), "container"))
    assert s >= 0, "libcosim refused the container"
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(s)}
    observer = CosimObserver.create_last_value()
    assert ex.add_observer(observer)
    names = [n for n, _, _ in exposed(name)]
    kinds = {v.name: v.type for v in read_model_description(str(container(name))).modelVariables}
    rows = []
    for _ in range(N_OUTER):
        assert ex.step(), ex.status()
        rows.append([float(observer.last_boolean_values(s, [vr[n]])[0]) if kinds[n] == "Boolean"
                     else observer.last_real_values(s, [vr[n]])[0] for n in names])
    assert math.isclose(ex.status().current_time * 1e-9, SECONDS)
    assert_same(np.array(rows), want, name)


def test_ecos_at_1_ms(reference):
    name, want = reference
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("container", str(container(name)))
    sim = EcosSimulation(structure=structure, step_size=STEP)
    kinds = {v.name: v.type for v in read_model_description(str(container(name))).modelVariables}
    try:
        assert sim.init()
        rows = []
        for _ in range(N_OUTER):
            sim.step()
            rows.append([float(sim.get_bool(f"container::{n}")) if kinds[n] == "Boolean"
                         else sim.get_real(f"container::{n}") for n, _, _ in exposed(name)])
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    assert_same(np.array(rows), want, name)
