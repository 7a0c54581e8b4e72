"""The FMUs in third-party FMI masters: OSP libcosim (PyPI `libcosimpy`), Ecos
(PyPI `ecospy`, needs Debian's libtbb12) and fmu-manipulation-toolbox (`fmutool -check`).

Nothing here skips: scripts/setup installs every master, so a missing one is a failure that
says what to run.

The Table II cell with the σ_d = 0.6 FIR NTF driving the linearized motor at σ = 0.6
runs for 0.6 s at h = 10 µs in each master and must give *the same* i_a_avg currents as a raw
fmpy loop that reproduces the master's scheme step by step (to 1e-12 A; in practice they agree
bit for bit). Both masters are Jacobi: every FMU steps over [t, t+h) with the inputs it had at t,
and connections are transferred after all FMUs have stepped, so a connection delays by one step.
The selectors must read back as set (ntf_design = 2, model = 2): with <Enumeration> selectors
both masters drop them and run the defaults silently.

`fmutool -input X.fmu -check` must report no error for every FMU in dist/ (and dist/fmi3/).

dist/ssp/Table2Cell.ssp and dist/ssp/ThreePhaseDrive.ssp (drive_study.ssp) must validate
against the SSP 1.0 schema, load and run 0.1 s in libcosim (`from_ssp_file`), Ecos and
fmpy.ssp, with every parameter of the SSD's set read back as stated (libcosim, Ecos) and the same
currents in all three (Table2Cell).

Set TEST_MASTERS_DIST=/some/dir to run these tests on FMUs other than dist/ (e.g. patched
copies); by default they test dist/.
"""
import importlib
import math
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
from conftest import MODELS
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = pathlib.Path(os.environ.get("TEST_MASTERS_DIST", ROOT / "dist"))

# The cell (Table II row "FIR 8 designed at σ = 0.6", column σ = 0.6), 0.6 s
H = 1e-5
H_NS = 10_000                 # libcosim's step size is an integer number of nanoseconds
N_STEPS = 60_000
AMPLITUDE, FREQUENCY = 190.0, 50.0
NTF_DESIGN_MOTOR_FIR = 2      # ntf_design: delsig = 1, motor_fir = 2, custom = 3
MODEL_LINEARIZED = 2          # model: nonlinear = 1, linearized = 2
DESIGN_SLIP = SLIP = 0.6
TOL_A = 1e-12
V_REF = AMPLITUDE * np.sin(2.0 * np.pi * FREQUENCY * (np.arange(N_STEPS) * H))

INSTALL_HINT = "run scripts/setup (it installs the package's dev dependencies, pyproject.toml, into .venv)"


def require(module, extra=""):
    """Import a master's Python package or fail (never skip) with what to do."""
    try:
        return importlib.import_module(module)
    except (ImportError, OSError) as exc:   # OSError: a shared library (libtbb.so.12) is missing
        pytest.fail(f"{module} cannot be imported ({exc}): {INSTALL_HINT}{extra}", pytrace=False)


def fmu(name):
    p = DIST / f"{name}.fmu"
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus first", pytrace=False)
    return str(p)


def value_references(path):
    return {v.name: v.valueReference for v in read_model_description(path).modelVariables}


# ---------------------------------------------------------------------------------------------
# The reference: raw fmpy FMU2Slave calls reproducing the master's Jacobi scheme
# ---------------------------------------------------------------------------------------------
def fmpy_jacobi(times):
    """The cell as a Jacobi master runs it. `times[k] = (t_k, h_k)`: the exact doubles the master
    passes to fmi2DoStep at step k (they matter: the motor's exact ZOH integration depends on h
    bit for bit; with a plain t = k*h, h = 1e-5 grid libcosim differs by ~2e-11 A).

    Why this is the master's scheme, step k over [t_k, t_k + h_k):
      * initialization: all three FMUs get their parameters, enter and exit initialization
        mode; then the masters transfer the connection once (libcosim `calculate_and_transfer`
        after `start_simulation`, Ecos `transferData` after `exit_initialization_mode`), so the
        fed motor's v_a before step 0 is the modulator's v_out read after initialization;
      * before step k, the test gives v_ref_k to the modulator's v_ref and to the reference
        motor's v_a (a libcosim override / an Ecos set_real, both applied to the FMU just before
        its fmi2DoStep of step k: no delay);
      * every FMU steps with the inputs it holds (order irrelevant: nothing is exchanged in
        between);
      * after all stepped, the connection copies the modulator's new v_out into the fed motor's
        v_a: it is used in step k+1 (one-step delay);
      * the values the test reads after step k (libcosim last-value observer, Ecos get_real)
        are the outputs at t_k + h_k.
    Returns i_a_avg of the fed and of the reference motor, v_out, and the modulator's
    calculated parameters / the selectors as fmpy reads them after initialization."""
    mod_path, mot_path = fmu("DeltaSigmaModulator"), fmu("InductionMotor")
    mv, fv = value_references(mod_path), value_references(mot_path)

    unzipped = {p: extract(p) for p in (mod_path, mot_path)}

    def load(path, name):
        md = read_model_description(path)
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzipped[path],
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        return f

    mod, fed, ref = load(mod_path, "modulator"), load(mot_path, "fed"), load(mot_path, "reference")
    try:
        mod.setInteger([mv["ntf_design"]], [NTF_DESIGN_MOTOR_FIR])
        mod.setReal([mv["design_slip"]], [DESIGN_SLIP])
        for m in (fed, ref):
            m.setInteger([fv["model"]], [MODEL_LINEARIZED])
            m.setReal([fv["slip"]], [SLIP])
        for f in (mod, fed, ref):
            f.enterInitializationMode()
            f.exitInitializationMode()
        info = {"ntf_design": mod.getInteger([mv["ntf_design"]])[0],
                "model": fed.getInteger([fv["model"]])[0],
                "predicted_snr_db": mod.getReal([mv["predicted_snr_db"]])[0],
                "ntf_peak_gain": mod.getReal([mv["ntf_peak_gain"]])[0]}
        vr_vref, vr_vout, vr_va, vr_i = [mv["v_ref"]], [mv["v_out"]], [fv["v_a"]], [fv["i_a_avg"]]
        v_conn = mod.getReal(vr_vout)          # the transfer after initialization
        i_fed, i_ref, v_out = np.empty(N_STEPS), np.empty(N_STEPS), np.empty(N_STEPS)
        for k in range(N_STEPS):
            t, h = times[k]
            x = [float(V_REF[k])]
            mod.setReal(vr_vref, x)
            ref.setReal(vr_va, x)
            fed.setReal(vr_va, v_conn)         # v_out of the end of step k-1
            mod.doStep(t, h)
            fed.doStep(t, h)
            ref.doStep(t, h)
            v_conn = mod.getReal(vr_vout)      # transferred after all stepped: used at k+1
            v_out[k] = v_conn[0]
            i_fed[k] = fed.getReal(vr_i)[0]
            i_ref[k] = ref.getReal(vr_i)[0]
    finally:
        for f in (mod, fed, ref):
            f.terminate()
            f.freeInstance()
        for d in unzipped.values():
            shutil.rmtree(d, ignore_errors=True)
    return {"i_fed": i_fed, "i_ref": i_ref, "v_out": v_out, **info}


def libcosim_times():
    """libcosim keeps time as int64 nanoseconds and converts for fmi2DoStep with
    to_double_time_point(t) = ns / 1e9 and to_double_duration(h, t) =
    to_double_time_point(t + h) - to_double_time_point(t) (include/cosim/time.hpp)."""
    return [((k * H_NS) / 1e9, ((k + 1) * H_NS) / 1e9 - (k * H_NS) / 1e9) for k in range(N_STEPS)]


def ecos_times():
    """Ecos's fixed-step algorithm passes (currentTime, stepSize) and accumulates
    currentTime += stepSize in double."""
    out, t = [], 0.0
    for _ in range(N_STEPS):
        out.append((t, H))
        t += H
    return out


def snr_db(i, i_ref, k0=20_000):
    i, i_ref = i[k0:], i_ref[k0:]
    return 10.0 * math.log10(float(np.sum(i_ref ** 2)) / float(np.sum((i - i_ref) ** 2)))


def check_against_fmpy(master, got, want):
    """Selectors and calculated parameters read back from the master, then the currents."""
    assert got["ntf_design"] == NTF_DESIGN_MOTOR_FIR, \
        f"{master}: modulator ntf_design reads {got['ntf_design']}, set {NTF_DESIGN_MOTOR_FIR}"
    assert got["model"] == MODEL_LINEARIZED, \
        f"{master}: motor model reads {got['model']}, set {MODEL_LINEARIZED}"
    assert got["ref_model"] == MODEL_LINEARIZED, \
        f"{master}: reference motor model reads {got['ref_model']}, set {MODEL_LINEARIZED}"
    # the design happened with the parameters the master set (FIR at σ_d = 0.6)
    assert got["predicted_snr_db"] == want["predicted_snr_db"], (master, got["predicted_snr_db"], want["predicted_snr_db"])
    assert got["ntf_peak_gain"] == want["ntf_peak_gain"], (master, got["ntf_peak_gain"], want["ntf_peak_gain"])
    for key in ("v_out", "i_ref", "i_fed"):
        d = np.abs(got[key] - want[key])
        bad = np.nonzero(d > TOL_A)[0]
        assert bad.size == 0, (f"{master}: {key} differs from the fmpy Jacobi loop by up to {d.max():.3e} "
                               f"(first at step {bad[0]}, {bad.size} steps beyond {TOL_A:g})")
    s = snr_db(got["i_fed"], got["i_ref"])
    assert 37.0 < s < 39.5, f"{master}: SNR over [0.2, 0.6) s = {s:.2f} dB (Table II cell 38.2 dB)"
    return s


# ---------------------------------------------------------------------------------------------
# (a) the Table II cell in libcosim and in Ecos against fmpy
# ---------------------------------------------------------------------------------------------
def run_libcosim():
    """The cell in OSP libcosim (libcosimpy 0.0.6). Returns what check_against_fmpy needs."""
    require("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)   # the default level traces every FMI call
    ex = CosimExecution.from_step_size(H_NS)  # integer nanoseconds
    mod = ex.add_local_slave(CosimLocalSlave(fmu("DeltaSigmaModulator"), "modulator"))
    fed = ex.add_local_slave(CosimLocalSlave(fmu("InductionMotor"), "fed"))
    ref = ex.add_local_slave(CosimLocalSlave(fmu("InductionMotor"), "reference"))
    assert min(mod, fed, ref) >= 0, "libcosim refused an FMU"
    vr = {s: {v.name.decode(): v.reference for v in ex.slave_variables(s)} for s in (mod, fed, ref)}
    for s, name in ((mod, "ntf_design"), (fed, "model"), (ref, "model")):
        assert name in vr[s], (f"libcosim does not list `{name}`: it drops Enumeration variables "
                               f"(selectors must be Integer parameters)")
    assert ex.integer_initial_value(mod, vr[mod]["ntf_design"], NTF_DESIGN_MOTOR_FIR)
    assert ex.real_initial_value(mod, vr[mod]["design_slip"], DESIGN_SLIP)
    for s in (fed, ref):
        assert ex.integer_initial_value(s, vr[s]["model"], MODEL_LINEARIZED)
        assert ex.real_initial_value(s, vr[s]["slip"], SLIP)
    assert ex.connect_real_variables(mod, vr[mod]["v_out"], fed, vr[fed]["v_a"]) == 0
    observer = CosimObserver.create_last_value()
    assert ex.add_observer(observer)
    override = CosimManipulator.create_override()
    assert ex.add_manipulator(override)

    vr_vref, vr_va = [vr[mod]["v_ref"]], [vr[ref]["v_a"]]
    vr_vout, vr_i = [vr[mod]["v_out"]], [vr[fed]["i_a_avg"]]
    i_fed, i_ref, v_out = np.empty(N_STEPS), np.empty(N_STEPS), np.empty(N_STEPS)
    t0 = time.perf_counter()
    for k in range(N_STEPS):
        x = [float(V_REF[k])]
        override.slave_real_values(mod, vr_vref, x)
        override.slave_real_values(ref, vr_va, x)
        assert ex.step(), f"libcosim step {k} failed: {ex.status()}"
        v_out[k] = observer.last_real_values(mod, vr_vout)[0]
        i_fed[k] = observer.last_real_values(fed, vr_i)[0]
        i_ref[k] = observer.last_real_values(ref, vr_i)[0]
    wall = time.perf_counter() - t0
    assert ex.status().current_time == N_STEPS * H_NS
    real = observer.last_real_values(mod, [vr[mod]["predicted_snr_db"], vr[mod]["ntf_peak_gain"]])
    return {"i_fed": i_fed, "i_ref": i_ref, "v_out": v_out, "wall_s": wall,
            "ntf_design": observer.last_integer_values(mod, [vr[mod]["ntf_design"]])[0],
            "model": observer.last_integer_values(fed, [vr[fed]["model"]])[0],
            "ref_model": observer.last_integer_values(ref, [vr[ref]["model"]])[0],
            "predicted_snr_db": real[0], "ntf_peak_gain": real[1]}


def run_ecos():
    """The cell in Ecos (ecospy 0.7.2). Returns what check_against_fmpy needs."""
    require("ecospy", extra="; ecospy's libecosc.so also needs Debian's libtbb12")
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("modulator", fmu("DeltaSigmaModulator"))
    structure.add_model("fed", fmu("InductionMotor"))
    structure.add_model("reference", fmu("InductionMotor"))
    structure.make_real_connection("modulator::v_out", "fed::v_a")
    # Python int -> ecos_parameter_set_add_int, float -> add_real. Ecos only *warns* ("No
    # variable named 'ntf_design' of type int registered") when a name is not an Integer.
    structure.add_parameter_set("cell", {
        "modulator::ntf_design": NTF_DESIGN_MOTOR_FIR, "modulator::design_slip": DESIGN_SLIP,
        "fed::model": MODEL_LINEARIZED, "fed::slip": SLIP,
        "reference::model": MODEL_LINEARIZED, "reference::slip": SLIP})
    sim = EcosSimulation(structure=structure, step_size=H)   # seconds (double)
    try:
        assert sim.init(parameter_set="cell")
        sel = {}
        for key, ident in (("ntf_design", "modulator::ntf_design"), ("model", "fed::model"),
                           ("ref_model", "reference::model")):
            try:
                sel[key] = sim.get_integer(ident)
            except Exception as exc:
                pytest.fail(f"Ecos has no Integer `{ident}` ({exc}): it drops Enumeration "
                            f"variables (selectors must be Integer parameters)", pytrace=False)
        set_real, get_real, step = sim.set_real, sim.get_real, sim.step
        i_fed, i_ref, v_out = np.empty(N_STEPS), np.empty(N_STEPS), np.empty(N_STEPS)
        t0 = time.perf_counter()
        for k in range(N_STEPS):
            x = float(V_REF[k])
            set_real("modulator::v_ref", x)
            set_real("reference::v_a", x)
            step()
            v_out[k] = get_real("modulator::v_out")
            i_fed[k] = get_real("fed::i_a_avg")
            i_ref[k] = get_real("reference::i_a_avg")
        wall = time.perf_counter() - t0
        assert abs(sim.get_time() - N_STEPS * H) < 1e-9
        out = {"i_fed": i_fed, "i_ref": i_ref, "v_out": v_out, "wall_s": wall, **sel,
               "predicted_snr_db": get_real("modulator::predicted_snr_db"),
               "ntf_peak_gain": get_real("modulator::ntf_peak_gain")}
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    return out


@pytest.mark.parametrize("master", ["libcosim", "ecos"])
def test_table2_cell_matches_fmpy_jacobi(master):
    got = run_libcosim() if master == "libcosim" else run_ecos()
    want = fmpy_jacobi(libcosim_times() if master == "libcosim" else ecos_times())
    s = check_against_fmpy(master, got, want)
    print(f"{master}: {N_STEPS} steps in {got['wall_s']:.1f} s "
          f"({got['wall_s'] / N_STEPS * 1e6:.0f} µs/step), SNR {s:.3f} dB, identical to fmpy")


# ---------------------------------------------------------------------------------------------
# (b) fmu-manipulation-toolbox: `fmutool -input X.fmu -check` on every FMU in dist/
# ---------------------------------------------------------------------------------------------
def dist_fmus():
    """Every FMU of fmus.txt, FMI 2.0 and 3.0 (None for one that is missing: a failure)."""
    paths = [DIST / f"{n}.fmu" for n in MODELS] + [DIST / "fmi3" / f"{n}.fmu" for n in MODELS]
    return [pytest.param(p if p.exists() else None, id=str(p.relative_to(DIST))) for p in paths]


def fmutool_command():
    exe = pathlib.Path(sys.executable).parent / "fmutool"
    if exe.exists():
        return [str(exe)]
    require("fmu_manipulation_toolbox")
    pytest.fail(f"fmutool not found next to {sys.executable}: {INSTALL_HINT}", pytrace=False)


@pytest.mark.parametrize("path", dist_fmus())
def test_fmutool_check(path):
    if path is None:
        pytest.fail(f"an FMU of fmus.txt is missing in {DIST}: run scripts/build-fmus first", pytrace=False)
    cmd = fmutool_command() + ["-input", str(path), "-check"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    out = run.stdout + run.stderr
    # fmutool 2.0 logs "LEVEL    | message"; -check errors are ERROR lines and a non-zero exit
    # status ("-check: N error(s) found.", status 7); a missing file is CRITICAL (status 3).
    bad = [line for line in out.splitlines() if re.match(r"\s*(ERROR|CRITICAL)\b", line)]
    assert run.returncode == 0 and not bad, f"fmutool -check {path.name}: exit {run.returncode}\n{out}"
    assert "No semantic error" in out, out
    assert re.search(r"compliant with FMI-[23]\.0", out), out


# ---------------------------------------------------------------------------------------------
# SSP: dist/ssp/Table2Cell.ssp, ThreePhaseDrive.ssp and VectorDrive.ssp (drive_study.ssp)
# ---------------------------------------------------------------------------------------------
SSP_NAMES = ("Table2Cell", "ThreePhaseDrive", "VectorDrive")
SSP_STEPS = 10_000            # 0.1 s at h = 1e-5
SSP_SIGNALS = (("motor", "i_a_avg"), ("reference", "i_a_avg"))
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}
MOTOR_PARAMETERS = ("Rs", "Rr", "Ls", "Lr", "Lm")


def ssp_path(name):
    p = DIST / "ssp" / f"{name}.ssp"
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus (it runs drive_study.ssp)", pytrace=False)
    return str(p)


def ssd_root(path):
    import xml.etree.ElementTree as ET
    import zipfile
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("SystemStructure.ssd")), set(z.namelist())


def ssd_parameters(path):
    """{component: {parameter: (type, value)}} from the inline ssv:ParameterSet of each component."""
    root, _ = ssd_root(path)
    out = {}
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        params = out.setdefault(comp.get("name"), {})
        for p in comp.iterfind(".//ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            (value,) = list(p)
            vtype = value.tag.split("}")[1]
            params[p.get("name")] = (vtype, value.get("value"))
    return out


def typed(vtype, text):
    return {"Real": float, "Integer": int}.get(vtype, str)(text)


@pytest.mark.parametrize("name", SSP_NAMES)
def test_ssp_structure(name):
    """SSP 1.0 schema (fmpy's XSD), FMUs under resources/, Integer/Real/String values only, the
    motor parameters equal in every motor and every modulator's motor_*."""
    path = ssp_path(name)
    from fmpy.ssp.ssd import read_ssd
    read_ssd(path, validate=True)                         # raises on a schema violation
    root, members = ssd_root(path)
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        assert comp.get("source").startswith("resources/") and comp.get("source") in members, comp.get("source")
    params = ssd_parameters(path)
    types = {t for comp in params.values() for t, _ in comp.values()}
    assert types <= {"Real", "Integer", "String"}, f"{name}: parameter types {types} (only Real, Integer, String)"
    motors = [c for c in params if c in ("motor", "reference")]
    modulators = [c for c in params if c.startswith("modulator")]
    assert motors and modulators, params.keys()
    stated = {k: params[motors[0]][k][1] for k in MOTOR_PARAMETERS}
    for c in motors:
        assert {k: params[c][k][1] for k in MOTOR_PARAMETERS} == stated, (c, stated)
    for c in modulators:
        assert {k: params[c][f"motor_{k}"][1] for k in MOTOR_PARAMETERS} == stated, (c, stated)
    if name == "Table2Cell":
        assert params["motor"]["model"] == ("Integer", str(MODEL_LINEARIZED))
        assert params["modulator"]["ntf_design"] == ("Integer", str(NTF_DESIGN_MOTOR_FIR))


_SSP_RUNS = {}


def ssp_run(master, name):
    """Runs an SSP for 0.1 s in a master (once per session). Returns the per-step i_a_avg of
    `motor` and `reference` (columns) and, for libcosim/Ecos, the parameters read back."""
    key = (master, name)
    if key not in _SSP_RUNS:
        path = ssp_path(name)
        params = ssd_parameters(path)
        sig = np.empty((SSP_STEPS, len(SSP_SIGNALS)))
        readback = {}
        if master == "libcosim":
            require("libcosimpy")
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimObserver import CosimObserver
            log_output_level(CosimLogLevel.WARNING)
            ex = CosimExecution.from_ssp_file(path, H_NS)   # the .ssp archive itself
            observer = CosimObserver.create_last_value()
            assert ex.add_observer(observer)
            index = {i.name.decode(): i.index for i in ex.slave_infos()}
            assert set(index) == set(params), (index, params.keys())
            vr = {c: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for c, i in index.items()}
            cols = [(index[c], [vr[c][v]]) for c, v in SSP_SIGNALS]
            for k in range(SSP_STEPS):
                assert ex.step(), f"libcosim {name}: step {k} failed: {ex.status()}"
                for j, (s, r) in enumerate(cols):
                    sig[k, j] = observer.last_real_values(s, r)[0]
            assert ex.status().current_time == SSP_STEPS * H_NS
            for c, ps in params.items():
                for p, (vtype, _) in ps.items():
                    assert p in vr[c], f"libcosim does not list {c}.{p}"
                    get = observer.last_integer_values if vtype == "Integer" else \
                        observer.last_real_values if vtype == "Real" else observer.last_string_values
                    readback[c, p] = get(index[c], [vr[c][p]])[0]
        elif master == "ecos":
            require("ecospy", extra="; ecospy's libecosc.so also needs Debian's libtbb12")
            from ecospy import EcosSimulation
            # Ecos 0.7.2 unzips the .ssp into $TMPDIR/ecos_ssp_<uuid> and never removes it
            tmp, old_tmp = tempfile.mkdtemp(prefix="test_masters_ecos_"), os.environ.get("TMPDIR")
            os.environ["TMPDIR"] = tmp
            try:
                sim = EcosSimulation(ssp_path=path, step_size=H)
            finally:
                if old_tmp is None:
                    del os.environ["TMPDIR"]
                else:
                    os.environ["TMPDIR"] = old_tmp
            try:
                assert sim.init(parameter_set="default")
                for k in range(SSP_STEPS):
                    sim.step()
                    for j, (c, v) in enumerate(SSP_SIGNALS):
                        sig[k, j] = sim.get_real(f"{c}::{v}")
                assert abs(sim.get_time() - SSP_STEPS * H) < 1e-9
                for c, ps in params.items():
                    for p, (vtype, _) in ps.items():
                        get = sim.get_integer if vtype == "Integer" else \
                            sim.get_real if vtype == "Real" else sim.get_string
                        readback[c, p] = get(f"{c}::{p}")
                sim.terminate()
            finally:
                sim.free()
                shutil.rmtree(tmp, ignore_errors=True)
        else:  # fmpy.ssp: Jacobi as well, but it does not apply the SSD's own ParameterBindings
            from fmpy.ssp.simulation import simulate_ssp
            from fmpy.ssp.ssd import Parameter, ParameterSet
            ps = ParameterSet(name="default")
            for c, p_ in params.items():
                for p, (vtype, value) in p_.items():
                    ps.parameters.append(Parameter(name=f"{c}.{p}", type=vtype, value=value))
            # time accumulates as in Ecos; `while time < stop` gives one step more than 0.1 s / h
            res = simulate_ssp(path, stop_time=SSP_STEPS * H, step_size=H, parameter_set=ps)
            assert len(res) >= SSP_STEPS
            for j, (c, v) in enumerate(SSP_SIGNALS):
                sig[:, j] = res[f"{c}.{v}"][:SSP_STEPS]
        _SSP_RUNS[key] = (sig, readback, params)
    return _SSP_RUNS[key]


@pytest.mark.parametrize("master", ["libcosim", "ecos", "fmpy"])
@pytest.mark.parametrize("name", SSP_NAMES)
def test_ssp_loads_runs_and_applies_parameters(master, name):
    sig, readback, params = ssp_run(master, name)
    assert np.all(np.isfinite(sig)), f"{master} {name}: non-finite currents"
    for (c, p), got in readback.items():
        vtype, value = params[c][p]
        assert got == typed(vtype, value), f"{master} {name}: {c}.{p} reads {got!r}, the SSD sets {value}"
    if master != "fmpy":
        assert readback, f"{master}: nothing read back"
        if name == "Table2Cell":
            assert readback["motor", "model"] == MODEL_LINEARIZED
            assert readback["reference", "model"] == MODEL_LINEARIZED
            assert readback["modulator", "ntf_design"] == NTF_DESIGN_MOTOR_FIR
        for c in params:
            for k in MOTOR_PARAMETERS:
                if (c, f"motor_{k}") in readback:
                    assert readback[c, f"motor_{k}"] == readback["motor", k], (c, k)
    s = snr_db(sig[:, 0], sig[:, 1], k0=2_000)   # [0.02, 0.1) s
    if name == "Table2Cell":     # 38.2 dB: the Table II cell
        assert 37.0 < s < 39.5, f"{master} {name}: SNR {s:.2f} dB over [0.02, 0.1) s"
    else:                        # the drive works: the fed motor follows the reference motor
        assert s > 20.0, f"{master} {name}: SNR {s:.2f} dB over [0.02, 0.1) s"


@pytest.mark.parametrize("name", SSP_NAMES)
def test_ssp_same_currents_in_libcosim_ecos_fmpy(name):
    """libcosim and Ecos run the same Jacobi scheme on different time grids (int64 ns vs an
    accumulated double): the currents agree to ~1e-11 A. fmpy.ssp accumulates time like Ecos but
    does not transfer the initial outputs before the first step (its connectors start at 0):
    in Table2Cell the motor sees 0 V in the first step instead of the modulator's initial level
    (+320 V, the quantizer level of v_ref = 0), a one-step pulse whose response decays (0.10 A
    at first, 2.5e-4 A at 0.1 s, the SNR within 0.01 dB); in ThreePhaseDrive the source's 192 V
    at t = 0 on leg a as well, so there it is only required to run (test above)."""
    a, _, _ = ssp_run("libcosim", name)
    b, _, _ = ssp_run("ecos", name)
    if name == "VectorDrive":
        # The vector quantizer meets exact ties at the references' symmetric points (t = 0.01 s:
        # (-192, 96, 96) V, beta = 0), where the grids' 1e-13 differences pick the zero vector
        # and an active one in the other order for a tick: equal to 1e-9 A until then, the
        # transient of that swap decays, and the SNR is the same.
        d = np.abs(a - b)
        assert d[:1000].max() < 1e-9, f"{name}: libcosim and Ecos differ by {d[:1000].max():.3e} A before 0.01 s"
        assert d[-1000:].max() < 1e-4, f"{name}: still {d[-1000:].max():.3e} A apart at 0.1 s"
        sa, sb = snr_db(a[:, 0], a[:, 1], k0=2_000), snr_db(b[:, 0], b[:, 1], k0=2_000)
        assert abs(sa - sb) < 0.01, f"{name}: SNR {sa:.3f} dB (libcosim) vs {sb:.3f} dB (Ecos)"
        return
    d = np.abs(a - b).max()
    assert d < 1e-9, f"{name}: libcosim and Ecos differ by {d:.3e} A"
    if name == "Table2Cell":
        c, _, _ = ssp_run("fmpy", name)
        d = np.abs(b - c).max(axis=1)
        assert 0.05 < d[:10].max() < 0.2, f"{name}: first steps differ by {d[:10].max():.3e} A"
        assert d[-1000:].max() < 1e-3, f"{name}: Ecos and fmpy.ssp still differ by {d[-1000:].max():.3e} A"
        assert np.all(np.diff(d[2::100]) < 0), f"{name}: the difference does not decay"
        se, sf = snr_db(b[:, 0], b[:, 1], k0=2_000), snr_db(c[:, 0], c[:, 1], k0=2_000)
        assert abs(se - sf) < 0.02, f"{name}: SNR {se:.3f} dB (Ecos) vs {sf:.3f} dB (fmpy.ssp)"
