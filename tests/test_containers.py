"""The container FMUs (dist/containers/*.fmu, fmpy's container engine) stepped at 1 ms by three
FMI 2.0 masters — fmpy, libcosim, Ecos — against the same system run one tick per step by a
Jacobi loop of our own over the component FMUs (the engine's coupling inside: every component
steps [t, t+h), then each connection's output goes to its input, connection after connection;
at initialization the connections are copied once, in the same order, before the components
leave initialization mode). Outputs at every
1 ms point must agree to 1e-12 relative, every container parameter must read back as set.
"""
import math

import numpy as np
import pytest
from conftest import DIST
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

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


def jacobi_one_tick(name, load_torque=None):
    """The system's outputs at every STEP point, one tick per step, Jacobi as the engine."""
    _, _, comps, conns, _ = system(name)
    inst, files = {}, {}
    try:
        for c in comps:
            f = files[c.name] = open_fmu(str(DIST / f"{ssp.FMUS[c.kind]}.fmu"))
            fmu = inst[c.name] = FMU2Slave(guid=f.md.guid, unzipDirectory=f.unzipdir,
                                            modelIdentifier=f.md.coSimulation.modelIdentifier, instanceName=c.name)
            fmu.instantiate()
            for p, v in c.params.items():
                if load_torque is not None and p == "load_torque":
                    v = load_torque
                kind = f.vars[p].type
                (fmu.setReal if kind == "Real" else fmu.setInteger)([f.vr[p]], [v])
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
        rows = []
        for k in range(N_OUTER * RATIO):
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
    return np.array(rows, dtype=float)


def fmpy_container(name, load_torque=None):
    """The container stepped at STEP by fmpy's FMU2Slave: outputs per point and parameters."""
    path = container(name)
    md = read_model_description(str(path))
    f = open_fmu(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=f.unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="container")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if load_torque is not None:
            fmu.setReal([f.vr["load_torque"]], [load_torque])
        fmu.exitInitializationMode()
        params = {v.name: (fmu.getReal([v.valueReference])[0] if v.type == "Real" else fmu.getInteger([v.valueReference])[0])
                  for v in md.modelVariables if v.causality == "parameter"}
        rows = []
        for k in range(N_OUTER):
            fmu.doStep(k * STEP, STEP)
            rows.append([fmu.getBoolean([f.vr[n]])[0] if f.vars[n].type == "Boolean" else fmu.getReal([f.vr[n]])[0]
                         for n, _, _ in exposed(name)])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return np.array(rows, dtype=float), params


def assert_same(got, want, name):
    assert got.shape == want.shape, (got.shape, want.shape)
    scale = np.maximum(np.abs(want), 1e-300)
    rel = np.abs(got - want) / scale
    bad = np.argwhere((rel > 1e-12) & (np.abs(got - want) > 1e-12 * np.max(np.abs(want), axis=0)))
    names = [n for n, _, _ in exposed(name)]
    assert bad.size == 0, [(int(k), names[j], got[k, j], want[k, j]) for k, j in bad[:5]]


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
    _, _, comps, _, _ = system(name)
    inputs = {(comp, var) for _, (_, targets) in containers.INPUTS.get(name, {}).items() for comp, var in targets}
    expected = {}
    for c in comps:
        for p, v in c.params.items():
            if (c.name, p) not in inputs:
                expected[f"{c.name}.{p}"] = v
    assert set(params) == set(expected)
    for n, v in expected.items():
        assert params[n] == v, (n, params[n], v)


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
