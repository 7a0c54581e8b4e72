"""The cross-check reference results (dist/cross-check, drive_study.cross_check, written by
scripts/build-fmus): every directory replayed with fmpy's `simulate_fmu` (its own master loop,
`Input` and `Recorder`: not the loop that wrote the reference) and compared within the stated
tolerance — co-simulation bit for bit (CS_RTOL = 0), model exchange (CVode at ME_REL_TOL, the
zero-order-hold inputs of the `me` directories applied at their events) within ME_RTOL of each
signal's range —, also by the cross-check's own acceptance test (`fmpy.cross_check.validate_result`),
and the layout checked by fmpy's cross-check validator (`validate_vendor_repo`). Each check is
shown to fail on a perturbed copy.
"""
import dataclasses
import filecmp
import functools
import shutil
import zipfile

import numpy as np
import pytest
from conftest import DIST, MODELS
from fmpy import read_model_description, simulate_fmu
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import validate_repo, validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

from drive_study import cross_check as cc
from drive_study.fmu import fmu_file, open_fmu

OUT = DIST / "cross-check"
VERSIONS = (("2.0", False), ("3.0", True))
#: the FMUs that SPEC §15 gives Model Exchange (the others are Co-Simulation only)
ME_MODELS = ("InductionMotor", "ThreePhaseSource")


def directory(version, fmi_type, name):
    d = cc.model_dir(OUT, version, fmi_type, name)
    if not d.is_dir():
        pytest.fail(f"{d} missing: run scripts/build-fmus")
    return d


@functools.cache
def replay(d, name, fmi_type, inputs=None, rel_tol=None, stop_time=None):
    """fmpy's replay of a directory as the README there says (the inputs of another `_in.csv`
    if `inputs`, another RelTol if `rel_tol`, the reference up to `stop_time` if given), and the
    reference and options; cached (copy before changing them)."""
    opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
    ref = read_csv(d / f"{name}_ref.csv")
    if stop_time is not None:
        opt["StopTime"], ref = stop_time, ref[ref["time"] <= stop_time]
    inputs = inputs or d / f"{name}_in.csv"
    # ME: one sample per output time (record_events=False: no extra rows at the load step's input event)
    kwargs = dict(fmi_type="ModelExchange", solver="CVode", record_events=False) if fmi_type == "me" else \
        dict(fmi_type="CoSimulation")
    res = simulate_fmu(str(d / f"{name}.fmu"), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                       output_interval=opt["OutputIntervalLength"], relative_tolerance=rel_tol or opt["RelTol"],
                       input=read_csv(inputs) if inputs.exists() else None,
                       output=list(ref.dtype.names[1:]), **kwargs)
    return res, ref, opt


def mismatch(res, ref, rtol):
    """The first difference beyond `rtol` of each signal's range (0: exact), or None."""
    if len(res) != len(ref) or not np.array_equal(res["time"], ref["time"]):
        return f"time grid: {len(res)} samples against the reference's {len(ref)}"
    for name in ref.dtype.names[1:]:
        y, y_ref = np.asarray(res[name], dtype=float), np.asarray(ref[name], dtype=float)
        bound = rtol * (np.max(y_ref) - np.min(y_ref))
        bad = np.flatnonzero(np.abs(y - y_ref) > bound)
        if bad.size:
            k = bad[0]
            return f"{name} at t = {float(ref['time'][k])!r}: {float(y[k])!r} against {float(y_ref[k])!r} (bound {bound:g})"
    return None


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("version,fmi3", VERSIONS, ids=("fmi2", "fmi3"))
def test_cs_replay(name, version, fmi3):
    d = directory(version, "cs", name)
    assert filecmp.cmp(d / f"{name}.fmu", fmu_file(name, DIST, fmi3=fmi3), shallow=False), \
        f"{d}: stale FMU (dist/ rebuilt without scripts/build-fmus?)"
    res, ref, opt = replay(d, name, "cs")
    assert mismatch(res, ref, cc.CS_RTOL) is None
    assert validate_result(res, ref, opt["StartTime"], opt["StopTime"]) is None


@pytest.mark.parametrize("name", ME_MODELS)
@pytest.mark.parametrize("version,fmi3", VERSIONS, ids=("fmi2", "fmi3"))
def test_me_replay(name, version, fmi3):
    """Skipped only while the FMU has no <ModelExchange> (SPEC §15, being added)."""
    if read_model_description(str(fmu_file(name, DIST, fmi3=fmi3))).modelExchange is None:
        pytest.skip(f"{name} FMI {version} has no ModelExchange yet")
    d = directory(version, "me", name)
    res, ref, opt = replay(d, name, "me")
    assert mismatch(res, ref, cc.ME_RTOL) is None
    assert validate_result(res, ref, opt["StartTime"], opt["StopTime"]) is None


def test_every_interface_has_a_directory():
    """cs for every FMU and version, me exactly where the description has ModelExchange."""
    expected = set()
    for name in MODELS:
        for version, fmi3 in VERSIONS:
            md = read_model_description(str(fmu_file(name, DIST, fmi3=fmi3)))
            expected |= {(version, t, name) for t in ("cs", "me") if getattr(md, {"cs": "coSimulation", "me": "modelExchange"}[t])}
    found = {(p.parts[-6], p.parts[-5], p.name) for p in OUT.glob("fmus/*/*/*/*/*/*") if p.is_dir()}
    assert found == expected


def test_layout_by_fmpys_validator():
    """validate_repo finds every directory and checks the FMI 2.0 ones (it knows 1.0 and 2.0
    only); validate_test_fmu checks each, FMI 3.0 included (its checks are version-neutral:
    sizes, the description, version and type against the path, _ref.opt, the CSVs' names and
    time); and the rules' ≤ 10 signals, time first."""
    dirs = [p for p in OUT.glob("fmus/*/*/*/*/*/*") if p.is_dir()]
    count, _, problems = validate_repo(str(OUT))
    assert problems == []
    assert count == len(dirs)
    assert len(dirs) >= 2 * len(MODELS)
    for d in dirs:
        assert validate_test_fmu(str(d)) == []
        header = (d / f"{d.name}_ref.csv").read_text().splitlines()[0]
        assert header.startswith('"time",') and len(header.split(",")) - 1 <= 10
        assert (d / "README.md").is_file()


def test_the_checks_can_fail(tmp_path):
    """A perturbed copy of a directory fails each check: one sample off by one ulp (the CS
    comparison), a renamed column (the validator), a time going back (the validator)."""
    name = "InductionMotor"
    src = directory("2.0", "cs", name)
    res, ref, _ = replay(src, name, "cs")
    bent = ref.copy()
    bent["w_m"][1000] = np.nextafter(bent["w_m"][1000], np.inf)
    assert "w_m at t = 0.2" in mismatch(res, bent, cc.CS_RTOL)
    assert mismatch(res, bent, 1e-9) is None   # within a loose band it passes

    d = tmp_path / "fmus/2.0/cs/linux64" / cc.TOOL / "0" / name
    shutil.copytree(src, d)
    assert validate_test_fmu(str(d)) == []
    ref_csv = d / f"{name}_ref.csv"
    text = ref_csv.read_text()
    ref_csv.write_text(text.replace('"w_m"', '"w_mech"', 1))
    assert any("w_mech" in p for p in validate_test_fmu(str(d)))
    lines = text.splitlines()
    lines[2], lines[3] = lines[3], lines[2]
    ref_csv.write_text("\n".join(lines) + "\n")
    assert any("monotonically" in p for p in validate_test_fmu(str(d)))


def test_input_rule():
    """The generator's reading of _in.csv: linear between rows, the second of two rows at one
    time from that time on, held outside (the rules' interpolation; fmpy's Input agrees)."""
    d = directory("2.0", "cs", "InductionMotor")
    table = cc.InputTable(d / "InductionMotor_in.csv")
    k = int(np.flatnonzero(np.diff(table.t) == 0)[0])      # the load step: two rows at one time
    t_step = table.t[k]
    assert table.at(t_step)[3] == 2.0 and table.at(np.nextafter(t_step, 0))[3] == 0.0
    mid = 0.5 * (table.t[1] + table.t[2])
    assert table.at(mid)[0] == pytest.approx(0.5 * (table.v[1, 0] + table.v[2, 0]), rel=1e-15)
    assert list(table.at(-1.0)) == list(table.v[0]) and list(table.at(9.0)) == list(table.v[-1])


def test_me_generator_path(tmp_path):
    """The ME generator (its reference steps the FMU's Co-Simulation interface): a
    variable-step _ref.opt, the source's reference equal to the CS one within ME_RTOL, and an
    `me` directory that fmpy's validator accepts (the source has Model Exchange)."""
    name = "ThreePhaseSource"
    ff = open_fmu(str(fmu_file(name, DIST)))
    d = cc.write_model(tmp_path, ff, cc.SCENARIOS[name], "me", version="0")
    opt = read_ref_opt_file(str(d / f"{name}_ref.opt"))
    assert opt["StepSize"] == 0.0 and opt["OutputIntervalLength"] == cc.SCENARIOS[name].step_size
    me_ref = read_csv(d / f"{name}_ref.csv")
    cs_ref = read_csv(directory("2.0", "cs", name) / f"{name}_ref.csv")
    assert mismatch(me_ref, cs_ref, cc.ME_RTOL) is None
    assert ff.md.modelExchange is not None
    assert validate_test_fmu(str(d)) == []


def test_me_inputs_are_a_zero_order_hold():
    """The `me` _in.csv is the `cs` one sampled at every output time t_k and held over
    [t_k, t_k+1): two rows at each interior t_k (so fmpy sees an input event there), the first
    the value held before, the second the `cs` value at t_k; one row at the start and the end.
    Its ME reference is its CS one for the ZOH that is the `cs` input (the values the CS master
    sets at t_k), hence close to the `cs` reference but not equal to it."""
    name = "InductionMotor"
    scn = cc.SCENARIOS[name]
    grid = np.array(scn.grid())
    cs = cc.InputTable(directory("2.0", "cs", name) / f"{name}_in.csv")
    for version, _ in VERSIONS:
        me = cc.InputTable(directory(version, "me", name) / f"{name}_in.csv")
        assert me.names == cs.names
        assert np.array_equal(me.t, np.concatenate([grid[:1], np.repeat(grid[1:-1], 2), grid[-1:]]))
        held = np.array([cs.at(t) for t in grid[:-1]])
        assert np.array_equal(me.v[0::2], held) and np.array_equal(me.v[1::2], held)
        assert all(np.array_equal(me.at(t), cs.at(t)) for t in grid[:-1])
    opt = read_ref_opt_file(str(directory("2.0", "me", name) / f"{name}_ref.opt"))
    assert opt["RelTol"] == cc.ME_REL_TOL and opt["StepSize"] == 0.0


def test_me_reference_is_converged():
    """The ME reference's own error: ME_SUBSTEPS against 5 * ME_SUBSTEPS sub-steps per hold
    interval (RK4 at 2 us inside the motor) over the start-up's first 20 ms, within ME_RTOL/1000
    of each signal's range (measured: about 3e-11 over the whole run)."""
    name = "InductionMotor"
    scn = dataclasses.replace(cc.SCENARIOS[name], stop_time=0.02)
    ff = open_fmu(str(fmu_file(name, DIST)))
    table = cc.InputTable.from_rows(*cc.zero_order_hold(*scn.inputs(scn.grid()), scn.grid()))
    a, b = (np.array(cc.reference_me(ff, scn, table, substeps=n)) for n in (cc.ME_SUBSTEPS, 5 * cc.ME_SUBSTEPS))
    err = np.max(np.abs(a[:, 1:] - b[:, 1:]), axis=0) / np.ptp(a[:, 1:], axis=0)
    assert np.all(err < cc.ME_RTOL / 1000), err


def test_me_checks_can_fail():
    """The ME comparison fails on the other input reading: fmpy replaying the `cs` directory's
    linearly interpolated _in.csv applies it only at communication points and without events,
    so CVode meets a jump it is not told about (at ME_REL_TOL its error test fails right after
    the second one; at RelTol 1e-6 it passes the jumps, off by about 4e-4 of i_a's range after
    two steps); and it fails on a reference sample moved by twice the bound. The true replay is
    within ME_RTOL/10."""
    name = "InductionMotor"
    d = directory("2.0", "me", name)
    linear = directory("2.0", "cs", name) / f"{name}_in.csv"
    with pytest.raises(RuntimeError, match="error test failed"):
        replay(d, name, "me", inputs=linear)
    res, ref, _ = replay(d, name, "me", inputs=linear, rel_tol=1e-6, stop_time=0.01)
    assert "at t = 0.0004:" in mismatch(res, ref, cc.ME_RTOL)
    res, ref, _ = replay(d, name, "me")
    assert mismatch(res, ref, cc.ME_RTOL / 10) is None
    bent = ref.copy()
    bent["torque"][1000] += 2 * cc.ME_RTOL * np.ptp(ref["torque"])
    assert "torque at t = 0.2" in mismatch(res, bent, cc.ME_RTOL)


@pytest.mark.cross
@pytest.mark.parametrize("version,fmi3", VERSIONS)
@pytest.mark.parametrize("name", MODELS)
def test_each_carried_platform_has_the_native_directory(name, version, fmi3):
    """win64 (FMI 2.0), x86_64-windows and aarch64-linux (FMI 3.0) where the FMU carries that
    binary: the native directory's files, the README saying where the references come from."""
    ff = open_fmu(str(fmu_file(name, fmi3=fmi3)))
    with zipfile.ZipFile(ff.path) as z:
        if not any(n.startswith(("binaries/win64/", "binaries/x86_64-windows/")) for n in z.namelist()):
            pytest.skip("native binaries only (no cross toolchain where the FMUs were built)")
    carried = cc.carried_platforms(ff, version)
    assert carried == list(cc.PLATFORMS[version][1:])
    for fmi_type in cc.fmi_types(ff):
        native = directory(version, fmi_type, name)
        for platform in carried:
            d = cc.model_dir(OUT, version, fmi_type, name, platform=platform)
            files = sorted(f.name for f in native.iterdir())
            assert sorted(f.name for f in d.iterdir()) == files
            for f in files:
                if f != "README.md":
                    assert (d / f).read_bytes() == (native / f).read_bytes(), f"{d / f}"
            readme = (d / "README.md").read_text()
            assert readme.startswith((native / "README.md").read_text()) and "scripts/test-platforms" in readme
