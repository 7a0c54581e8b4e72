"""The FMI 3.0 FMUs: dist/fmi3/<Name>.fmu from the same model code and the same XML
source as the FMI 2.0 ones.

- fmpy's validator finds no problem; the description has the FMI 2.0 FMU's variables with the
  same value references and FMI 3.0 types, `instantiationToken` = the GUID, the independent
  variable `time`, the vendor annotations; the binary is the FMI 2.0 FMU's, under
  binaries/x86_64-linux/;
- a Table II cell run through fmpy.fmi3.FMU3Slave gives the FMI 2.0 run's currents bit for bit;
- FMU state (get/set/serialize), the non-variadic logger (messages with % verbatim, categories),
  what the FMU refuses (event mode, Model Exchange, types it has none of), `time`, the
  generated documentation example.
"""
import ctypes
import html
import math
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import fmpy
import numpy as np
import pytest
from conftest import MODELS
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
NAMES = MODELS
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


def fmu_path(name, version):
    p = DIST / (f"{name}.fmu" if version == 2 else f"fmi3/{name}.fmu")
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus first", pytrace=False)
    return str(p)


_extracted = {}


def unzipped(path):
    if path not in _extracted:
        _extracted[path] = extract(path)
    return _extracted[path]


def load(name, version, instance, logger=None, logging_on=False):
    path = fmu_path(name, version)
    md = read_model_description(path)
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid, unzipDirectory=unzipped(path), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName=instance)
    if version == 2:
        fmu.instantiate(loggingOn=logging_on, callbacks=None)
    else:
        fmu.instantiate(loggingOn=logging_on, logMessage=logger)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


# ---------------------------------------------------------------------------------------------
# The archives and their descriptions
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_is_clean(name):
    assert validate_fmu(fmu_path(name, 3)) == []


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_the_description_validates_against_the_fmi_schema(name, version):
    """The packaged modelDescription.xml against the schema of its version that fmpy ships
    (fmpy's validator reads through it too; this names the schema)."""
    from lxml import etree
    xsd = pathlib.Path(fmpy.__file__).parent / "schema" / f"fmi{version}" / f"fmi{version}ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    with zipfile.ZipFile(fmu_path(name, version)) as z:
        tree = etree.fromstring(z.read("modelDescription.xml"))
    assert schema.validate(tree), f"{name} FMI {version}: {schema.error_log}"


@pytest.mark.parametrize("version", [2, 3])
def test_display_units_and_quantities(version):
    """Speeds shown in rpm, angles in deg, slips in % (display = factor * value, FMI 2.0 and
    3.0 alike), and a quantity on every Real/Float64 with a unit, in each FMU."""
    exact = {"rad/s": ("rpm", 60 / (2 * math.pi)), "rad": ("deg", 180 / math.pi), "1": ("%", 100.0)}
    for name in NAMES:
        md = read_model_description(fmu_path(name, version))
        units = {u.name: [(d.name, d.factor, d.offset) for d in u.displayUnits] for u in md.unitDefinitions}
        for unit, shown in units.items():
            assert shown == ([(*exact[unit], 0.0)] if unit in exact else []), f"{name}: {unit}"
        for v in md.modelVariables:
            if v.type in ("Real", "Float64") and v.unit is not None:
                assert v.quantity, f"{name}: {v.name} ({v.unit}) has no quantity"
                assert v.displayUnit == exact.get(v.unit, (None,))[0], f"{name}: {v.name}"
    motor = {v.name: v for v in read_model_description(fmu_path("InductionMotor", version)).modelVariables}
    want = {"w_m": ("AngularVelocity", "rad/s", "rpm"), "w_m_start": ("AngularVelocity", "rad/s", "rpm"),
            "slip_actual": ("Slip", "1", "%"), "slip": ("Slip", "1", "%"),
            "start_phase": ("Angle", "rad", "deg"), "torque": ("Torque", "N.m", None)}
    if version == 3:
        want |= {"w_m_block": want["w_m"], "slip_block": want["slip"], "time": ("Time", "s", None)}
    for n, w in want.items():
        assert (motor[n].quantity, motor[n].unit, motor[n].displayUnit) == w, n
    source = {v.name: v for v in read_model_description(fmu_path("ThreePhaseSource", version)).modelVariables}
    assert (source["phase"].unit, source["phase"].displayUnit) == ("rad", "deg")
    # 1470 rpm, the nameplate speed of a 4-pole 50 Hz motor at 2 % slip, is 153.94 rad/s
    factor = dict((d.name, d.factor) for u in read_model_description(fmu_path("InductionMotor", version))
                  .unitDefinitions for d in u.displayUnits)["rpm"]
    assert 153.93804002589985 * factor == pytest.approx(1470.0, rel=1e-15)


@pytest.mark.parametrize("name", NAMES)
def test_same_variables_value_references_and_binary_as_fmi2(name):
    md2 = read_model_description(fmu_path(name, 2))
    md3 = read_model_description(fmu_path(name, 3))
    assert (md2.fmiVersion, md3.fmiVersion) == ("2.0", "3.0")
    assert md3.guid == md2.guid and re.fullmatch(r"\{[0-9a-f-]{36}\}", md3.guid), "instantiationToken = the GUID"
    assert md3.coSimulation.modelIdentifier == name
    # Model Exchange beside Co-Simulation exactly where the FMI 2.0 FMU has it (SPEC §15)
    assert (md3.modelExchange is None) == (md2.modelExchange is None)
    if md3.modelExchange is not None:
        assert md3.modelExchange.modelIdentifier == name
        assert [d.variable.name for d in md3.derivatives] == [d.variable.name for d in md2.derivatives]
        assert all(d.variable.derivative.name == e.variable.derivative.name
                   for d, e in zip(md3.derivatives, md2.derivatives))
        assert md3.numberOfContinuousStates == md2.numberOfContinuousStates
    v3 = {v.name: v for v in md3.modelVariables}
    time = v3.pop("time")
    assert (time.type, time.causality, time.variability, time.start) == ("Float64", "independent", "continuous", None)
    assert time.valueReference == max(v.valueReference for v in md2.modelVariables) + 1
    # FMI 3.0 adds the block ports (SPEC §12) after the FMI 2.0 variables, with value references
    # of their own (neither an FMI 2.0 variable's nor time's)
    only3 = list(v3)[len(md2.modelVariables):]
    assert [v.name for v in md2.modelVariables] == list(v3)[:len(md2.modelVariables)]
    taken = {v.valueReference for v in md2.modelVariables} | {time.valueReference}
    vrs3 = [v3[n].valueReference for n in only3]
    assert only3[0] == "samples_per_step" and not taken & set(vrs3) and len(set(vrs3)) == len(vrs3)
    block_outputs = [n for n in only3 if v3[n].causality == "output"]
    for a in md2.modelVariables:
        b = v3[a.name]
        assert (b.valueReference, b.type, b.causality, b.variability, b.unit, b.min, b.max) == \
            (a.valueReference, TYPES[a.type], a.causality, a.variability, a.unit, a.min, a.max), a.name
        assert str(b.start) == str(a.start) or (a.start, b.start) in {("false", False), ("true", True)} \
            or b.start == a.start, f"{a.name}: {a.start!r} vs {b.start!r}"
        assert "fmi2" not in (b.description or ""), f"{a.name}: FMI 3.0 names in the description"
    assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs] + block_outputs
    assert sorted(u.variable.name for u in md3.initialUnknowns) == \
        sorted([u.variable.name for u in md2.initialUnknowns] + block_outputs)
    inputs = {v.name for v in md3.modelVariables if v.causality == "input"}
    for u in md3.outputs:   # no direct feedthrough: no output depends on an input
        deps = u.dependencies
        assert (deps is None and not inputs) or not {d.name for d in deps or []} & inputs, u.variable.name
    deps2 = {u.variable.name: [d.name for d in (u.dependencies or [])] for u in md2.outputs}
    assert all([d.name for d in (u.dependencies or [])] == deps2.get(u.variable.name, []) for u in md3.outputs)
    assert (md3.defaultExperiment.stepSize, md3.defaultExperiment.stopTime) == \
        (md2.defaultExperiment.stepSize, md2.defaultExperiment.stopTime)
    with zipfile.ZipFile(fmu_path(name, 2)) as z2, zipfile.ZipFile(fmu_path(name, 3)) as z3:
        # (terminalsAndIcons/: tests/test_icons.py)
        # each FMI 2.0 platform folder has its FMI 3.0 tuple (tests/test_platforms.py: which ones)
        binaries2 = [n for n in z2.namelist() if n.startswith("binaries/")]
        binaries3 = {n: n.replace("/linux64/", "/x86_64-linux/").replace("/win64/", "/x86_64-windows/")
                     for n in binaries2}
        assert f"binaries/x86_64-linux/{name}.so" in binaries3.values()
        # the page's figures are the same files in both (drive_study.docfigs)
        figures2 = {n for n in z2.namelist() if n.startswith("documentation/") and n.endswith(".png")}
        assert figures2 and "documentation/ports.png" in figures2
        assert {n for n in z3.namelist() if not n.startswith("terminalsAndIcons/")} == \
            {"modelDescription.xml", "documentation/index.html", *figures2, *binaries3.values()}
        for n in figures2:
            assert z3.read(n) == z2.read(n), n
        for n2, n3 in binaries3.items():
            assert z3.read(n3) == z2.read(n2), f"{n3}: one binary of the same model code serves both versions"
        xml2 = z2.read("modelDescription.xml").decode()
        xml3 = z3.read("modelDescription.xml").decode()
        page = z3.read("documentation/index.html").decode()
    assert 'hasEventMode="false"' in xml3 and 'canGetAndSetFMUState="true"' in xml3 and \
        'canSerializeFMUState="true"' in xml3 and 'canHandleVariableCommunicationStepSize="true"' in xml3
    # VendorAnnotations (the Integer selectors) carried over as an FMI 3.0 Annotation.
    selectors2 = re.findall(r"<Selector .*?</Selector>", xml2, re.S)
    assert selectors2 == re.findall(r"<Selector .*?</Selector>", xml3, re.S)
    if selectors2:
        assert '<Annotation type="deltasigma-drive">' in xml3
    assert "FMI 3.0 Co-Simulation" in page and md3.guid in page and "FMU3Slave" in page


def test_only_the_builder_writes_the_fmi3_description():
    """The packaged FMI 3.0 description is what fmi-build writes from the FMI 2.0 source."""
    exe = ROOT / "target" / "release" / "fmi-build"
    if not exe.exists():
        pytest.fail(f"{exe} missing: run scripts/build-fmus first", pytrace=False)
    for name in NAMES:
        out = subprocess.run([str(exe), "describe", "--fmi3", name], capture_output=True, text=True, check=True).stdout
        with zipfile.ZipFile(fmu_path(name, 3)) as z:
            assert z.read("modelDescription.xml").decode() == out, f"{name}: rebuild (scripts/build-fmus)"


# ---------------------------------------------------------------------------------------------
# Bit-identical co-simulation
# ---------------------------------------------------------------------------------------------
def table2_cell(version, n=20_000, h=1e-5):
    """The Table II cell FIR σ_design = 0.6 at σ = 0.6: modulator (ntf_design = 2,
    design_slip = 0.6) then linearized motor (model = 2, slip = 0.6), Gauss-Seidel, h = 10 µs;
    i_a_avg over n steps."""
    dsm, dv = load("DeltaSigmaModulator", version, "dsm")
    mot, mv = load("InductionMotor", version, "motor")
    seti, setr, getr = (("setInteger", "setReal", "getReal") if version == 2 else ("setInt32", "setFloat64", "getFloat64"))
    getattr(dsm, seti)([dv["ntf_design"]], [2])
    getattr(dsm, setr)([dv["design_slip"]], [0.6])
    getattr(mot, seti)([mv["model"]], [2])
    getattr(mot, setr)([mv["slip"]], [0.6])
    for f in (dsm, mot):
        if version == 2:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        else:
            f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()
    dsm_set, dsm_get, dsm_step = getattr(dsm, setr), getattr(dsm, getr), dsm.doStep
    mot_set, mot_get, mot_step = getattr(mot, setr), getattr(mot, getr), mot.doStep
    vr_ref, vr_out, vr_va, vr_i = [dv["v_ref"]], [dv["v_out"]], [mv["v_a"]], [mv["i_a_avg"]]
    i = np.empty(n)
    for k in range(n):
        t = k * h
        dsm_set(vr_ref, [190 * np.sin(2 * np.pi * 50 * t)])
        dsm_step(t, h)
        mot_set(vr_va, dsm_get(vr_out))
        mot_step(t, h)
        i[k] = mot_get(vr_i)[0]
    ntf = dsm.getString([dv["ntf"]])[0]
    ntf = ntf.decode() if isinstance(ntf, bytes) else ntf  # fmpy: bytes in FMI 2.0, str in FMI 3.0
    for f in (dsm, mot):
        f.terminate()
        f.freeInstance()
    return i, ntf


def test_table2_cell_is_bit_identical_to_fmi2():
    i2, ntf2 = table2_cell(2)
    i3, ntf3 = table2_cell(3)
    assert ntf3 == ntf2, "the same NTF designed"
    assert np.any(i2 != 0.0) and np.all(np.isfinite(i2))
    assert np.array_equal(i2.view(np.uint64), i3.view(np.uint64)), \
        f"{np.count_nonzero(i2 != i3)} of {len(i2)} samples differ, max {np.max(np.abs(i2 - i3))} A"
    print(f"FMI 3.0 = FMI 2.0 bit for bit over {len(i2)} steps (0.2 s), rms i_a_avg {np.sqrt(np.mean(i2**2)):.6f} A")


# ---------------------------------------------------------------------------------------------
# FMU state, time, logging, refusals
# ---------------------------------------------------------------------------------------------
def run_motor(fmu, vr, k0, n, h=1e-5):
    out = []
    for k in range(k0, k0 + n):
        t = k * h
        fmu.setFloat64([vr["v_a"], vr["v_b"], vr["v_c"]],
                       [320 * np.cos(2 * np.pi * 50 * t + p) for p in (0, -2 * np.pi / 3, 2 * np.pi / 3)])
        fmu.doStep(t, h)
        out.append(fmu.getFloat64([vr["i_a"], vr["w_m"], vr["time"]]))
    return out


def test_fmu_state_get_set_and_serialize():
    a, vr = load("InductionMotor", 3, "a")
    a.enterInitializationMode(startTime=0.0)
    a.exitInitializationMode()
    run_motor(a, vr, 0, 200)
    state = a.getFMUState()
    blob = a.serializeFMUState(state)
    expected = run_motor(a, vr, 200, 300)
    a.setFMUState(state)
    assert run_motor(a, vr, 200, 300) == expected, "rewound"
    b, _ = load("InductionMotor", 3, "b")
    restored = b.deserializeFMUState(blob)
    b.setFMUState(restored)
    assert run_motor(b, vr, 200, 300) == expected, "deserialized into another instance"
    assert b.serializeFMUState(restored) == blob
    b.freeFMUState(restored)
    a.freeFMUState(state)
    # The serialized state is version-neutral: the FMI 2.0 FMU restores it as well.
    c, vr2 = load("InductionMotor", 2, "c")
    s2 = c.deSerializeFMUstate(blob)
    c.setFMUstate(s2)
    got = []
    for k in range(200, 203):
        t = k * 1e-5
        c.setReal([vr2["v_a"], vr2["v_b"], vr2["v_c"]],
                  [320 * np.cos(2 * np.pi * 50 * t + p) for p in (0, -2 * np.pi / 3, 2 * np.pi / 3)])
        c.doStep(t, 1e-5)
        got.append(c.getReal([vr2["i_a"], vr2["w_m"]]))
    assert got == [e[:2] for e in expected[:3]]
    for f in (a, b, c):
        f.freeInstance()


def test_time_is_the_independent_variable():
    fmu, vr = load("ThreePhaseSource", 3, "src")
    assert fmu.getFloat64([vr["amplitude"], vr["time"]]) == [192.0, 0.0], "start values when instantiated"
    fmu.enterInitializationMode(startTime=0.25)
    fmu.exitInitializationMode()
    assert fmu.getFloat64([vr["time"]]) == [0.25]
    t = 0.25
    for _ in range(10):
        _, _, early, last = fmu.doStep(t, 1e-3)
        t += 1e-3
        assert not early and last == pytest.approx(t, abs=1e-15)
    assert fmu.getFloat64([vr["time"]])[0] == pytest.approx(0.26, abs=1e-15)
    with pytest.raises(FMICallException):
        fmu.setFloat64([vr["time"]], [1.0])
    fmu.freeInstance()


class Log(list):
    def callback(self):
        def log(env, status, category, message):
            self.append((status, category.decode(), message.decode()))
        return fmi3LogMessageCallback(log)


def test_logging_goes_through_the_non_variadic_callback_verbatim():
    log = Log()
    path = fmu_path("DeltaSigmaModulator", 3)
    md = read_model_description(path)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped(path), modelIdentifier="DeltaSigmaModulator",
                    instanceName="%s%n")
    cb = log.callback()
    fmu.instantiate(loggingOn=False, logMessage=cb)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setInt32([vr["ntf_design"]], [3])
    fmu.setString([vr["ntf_custom"]], ['{"b":[1,0],"a":[1,-2]}%s%n%d'])
    fmu.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    errors = [m for s, c, m in log if s == 3 and c == "logStatusError"]
    assert any(m.startswith("fmi3ExitInitializationMode: ntf_custom: not valid JSON") for m in errors), log
    # Categories: only logCalls on, then every call is logged with its FMI 3.0 name.
    fmu.reset()
    fmu.setDebugLogging(True, ["logCalls"])
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-5)
    calls = [m for s, c, m in log if c == "logCalls"]
    assert calls[-1] == "fmi3DoStep: t = 0, h = 0.00001", calls
    n = len(log)
    with pytest.raises(FMICallException):
        fmu.doStep(5.0, 1e-5)  # an error, but logStatusError is off now
    assert [e for e in log[n:] if e[1] != "logCalls"] == []
    fmu.freeInstance()


def test_what_the_fmu_refuses():
    path = fmu_path("InductionMotor", 3)
    md = read_model_description(path)
    log = Log()
    cb = log.callback()
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped(path), modelIdentifier="InductionMotor", instanceName="m")
    assert fmu.getVersion() == "3.0"
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(eventModeUsed=True, logMessage=cb)
    assert any("eventModeUsed = true requested; this FMU has no Event Mode" in m for _, _, m in log), log
    wrong = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped(path),
                      modelIdentifier="InductionMotor", instanceName="m")
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong.instantiate(logMessage=cb)
    assert any("instantiationToken" in m and "does not match" in m for _, _, m in log), log
    fmu.instantiate(logMessage=cb)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    for call in (lambda: fmu.enterEventMode(), lambda: fmu.enterStepMode(),
                 lambda: fmu.getFloat32([vr["i_a"]]), lambda: fmu.getInt8([vr["model"]]),
                 lambda: fmu.getOutputDerivatives([vr["i_a"]], [2]),
                 lambda: fmu.fmi3EnterConfigurationMode(fmu.component)):
        with pytest.raises(FMICallException):
            call()
    messages = [m for _, _, m in log]
    assert "fmi3EnterEventMode: not supported (hasEventMode is false)" in messages
    assert "fmi3GetOutputDerivatives: i_a: order 2, and maxOutputDerivativeOrder is 1" in messages, messages
    assert any(m.startswith("fmi3GetInt8: this FMU has no variables of type Int8") and
               "value reference 0 is model of type Int32" in m for m in messages), messages
    # Still in Step Mode: the refusals changed nothing.
    fmu.doStep(0.0, 1e-5)
    n = ctypes.c_size_t()
    with pytest.raises(FMICallException):
        fmu.fmi3GetNumberOfContinuousStates(fmu.component, ctypes.byref(n))
    fmu.terminate()
    fmu.freeInstance()


def test_fmpy_simulate_fmu_runs_the_fmi3_fmus_like_the_fmi2_ones():
    from fmpy import simulate_fmu
    for name in NAMES:
        r2 = simulate_fmu(fmu_path(name, 2), stop_time=0.01, output_interval=1e-4)
        r3 = simulate_fmu(fmu_path(name, 3), stop_time=0.01, output_interval=1e-4)
        outputs = [n for n in r2.dtype.names if n != "time"]
        assert len(r2) == len(r3) and outputs
        for o in outputs:
            assert np.array_equal(r2[o], r3[o]), f"{name}.{o}"


PRE = re.compile(r"<h2 id=\"fmi-3-0-calls\">FMI 3\.0 calls</h2>.*?<pre>\n(.*?)</pre>", re.S)


@pytest.mark.parametrize("name", NAMES)
def test_the_generated_documentation_example_runs(name, tmp_path):
    with zipfile.ZipFile(fmu_path(name, 3)) as z:
        page = z.read("documentation/index.html").decode()
    blocks = [b for b in PRE.findall(page) if "FMU3Slave" in b]
    assert len(blocks) == 1, "one FMI 3.0 example with FMU3Slave (the others use simulate_fmu)"
    shutil.copy(fmu_path(name, 3), tmp_path / f"{name}.fmu")
    run = subprocess.run([sys.executable, "-c", html.unescape(blocks[0])], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    first, second = run.stdout.strip().splitlines()
    t, y = eval(first)
    assert float(second) == t, "the claim line prints time"
    assert t == pytest.approx(1e-3, abs=1e-15) and np.isfinite(y)
