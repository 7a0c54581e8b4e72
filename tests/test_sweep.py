"""scripts/sweep (design sweeps on Dask): a 2 × 2 sweep on a LocalCluster of 2 workers.

* the DELSIG cell at σ = 0.2 equals the study's own Table II functions for that cell
  (simulate_fed / simulate_ideal / snr_db with the same n_steps and skip) to 1e-9 dB;
* infeasible designs (h_inf = 1.0000001: DELSIG's pole iteration fails; the FIR design with
  the band zero is infeasible, since b₀ = 1 and a unit-circle zero force max|NTF| > 1 + 1e-7)
  are rows whose `error` is the FMU's own log message, and the other cells complete;
* a second run with the same --out does no work; a larger grid runs only its new cells;
* `--band-zero 1` on an FMU whose modelDescription has no `fir_band_zero` gives rows with
  "fir_band_zero: not supported by this FMU";
* `--help` documents every option.
Runs are short (0.05 s simulated, SNR over [0.01, 0.05) s) on copies of the FMUs in tmp_path.
"""
import csv
import math
import pathlib
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import pytest

from drive_study import fmu, tables
from drive_study.paper import snr_db

ROOT = pathlib.Path(__file__).resolve().parent.parent
SWEEP = ROOT / "scripts" / "sweep"

SECONDS, SKIP, FS = 0.05, 0.01, 100e3
N_STEPS, K_START = int(round(SECONDS * FS)), int(round(SKIP * FS))
SHORT = ["--seconds", str(SECONDS), "--skip", str(SKIP)]
GRID = ["--ntf", "delsig,motor_fir", "--h-inf", "1.5,1.0000001", "--band-zero", "1", "--slip", "0.2"]
COLUMNS = ("ntf_design order osr h_inf fir_order design_slip band_zero levels fs slip snr_db "
           "predicted_snr_db switching_rate y_peak overload wall_s error").split()


def sweep(*args, timeout=300):
    p = subprocess.run([str(SWEEP), *map(str, args)], cwd=ROOT,
                       capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"scripts/sweep {' '.join(map(str, args))}\n{p.stdout}\n{p.stderr}"
    return p


def rows(out):
    with open(out / "sweep.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == COLUMNS
        return list(reader)


def has_band_zero(fmu):
    return "fir_band_zero" in open_vars(fmu)


def open_vars(fmu):
    from fmpy import read_model_description
    return {v.name for v in read_model_description(str(fmu)).modelVariables}


def fmu_message(path, params, capsys):
    """The FMU's own error message when `params` fail at initialization ('' if they do not):
    drive_study's FmuFile instantiates with fmpy's default logger, which prints '[ERROR] <message>'."""
    capsys.readouterr()
    try:
        inst = fmu.open_fmu(str(path)).instantiate("check", params)
    except Exception:
        lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[ERROR] ")]
        assert lines, "the FMU failed without an error message"
        return lines[-1][len("[ERROR] "):].strip()
    fmu.close(inst)
    return ""


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Copies of the FMUs, so that a rebuild of dist/ during the test does not change them."""
    d = tmp_path_factory.mktemp("fmus")
    for name in ("DeltaSigmaModulator", "InductionMotor"):
        src = ROOT / "dist" / f"{name}.fmu"
        if not src.exists():
            pytest.fail(f"{src} missing: run scripts/build-fmus first")
        shutil.copy(src, d / src.name)
    return d / "DeltaSigmaModulator.fmu", d / "InductionMotor.fmu"


def test_sweep_2x2_matches_study_errors_and_resume(fmus, tmp_path, capsys):
    mod, motor = fmus
    out = tmp_path / "out"
    common = ["--modulator", mod, "--motor", motor, *SHORT, "--out", out]
    first = sweep(*GRID, *common, "--workers", 2)
    assert "LocalCluster of 2 worker processes" in first.stderr
    assert "4/4 cells" in first.stderr  # the progress bar
    got = rows(out)
    assert len(got) == 4
    cell = {(r["ntf_design"], float(r["h_inf"])): r for r in got}
    assert set(cell) == {(n, h) for n in ("delsig", "motor_fir") for h in (1.5, 1.0000001)}
    for r in got:  # parameters that do not apply to a family are empty
        if r["ntf_design"] == "delsig":
            assert (r["order"], r["osr"], r["fir_order"], r["design_slip"], r["band_zero"]) == ("4", "1000.0", "", "", "")
        else:
            assert (r["order"], r["osr"], r["fir_order"], r["design_slip"], r["band_zero"]) == ("", "", "8", "0.2", "1")
        assert (r["levels"], float(r["fs"]), float(r["slip"])) == ("2", FS, 0.2)
        assert float(r["wall_s"]) > 0

    # the DELSIG cell at σ = 0.2 is the study's own Table II cell
    d = cell["delsig", 1.5]
    assert d["error"] == ""
    i, _, status = tables.simulate_fed(mod, motor, {"ntf_design": "delsig"}, 0.2, N_STEPS)
    i_ref = tables.simulate_ideal(motor, 0.2, N_STEPS)
    assert abs(float(d["snr_db"]) - snr_db(i, i_ref, K_START)) <= 1e-9
    assert float(d["switching_rate"]) == status["switching_rate"]
    assert float(d["y_peak"]) == status["y_peak"]
    assert d["overload"] == str(status["overload"])
    pred = tables.predict(mod, {"ntf_design": "delsig"}, 0.2)["predicted_snr_db"]
    assert float(d["predicted_snr_db"]) == pred

    # infeasible designs: the row carries the FMU's message, no results
    msg = fmu_message(mod, {"ntf_design": "delsig", "h_inf": 1.0000001}, capsys)
    assert msg.startswith("fmi2ExitInitializationMode: h_inf:")
    assert cell["delsig", 1.0000001]["error"] == f"modulator: {msg}"
    assert cell["delsig", 1.0000001]["snr_db"] == ""
    fir_bad, fir_ok = cell["motor_fir", 1.0000001], cell["motor_fir", 1.5]
    if has_band_zero(mod):
        msg = fmu_message(mod, {"ntf_design": "motor_fir", "fir_band_zero": True, "h_inf": 1.0000001}, capsys)
        assert msg.startswith("fmi2ExitInitializationMode: h_inf:") and "infeasible" in msg
        assert fir_bad["error"] == f"modulator: {msg}" and fir_bad["snr_db"] == ""
        assert fir_ok["error"] == "" and math.isfinite(float(fir_ok["snr_db"]))
    else:
        assert fir_bad["error"].startswith("modulator: fir_band_zero: not supported by this FMU")
        assert fir_ok["error"].startswith("modulator: fir_band_zero: not supported by this FMU")

    for name in ("sweep.png", "summary.md", "sweep.json"):
        assert (out / name).stat().st_size > 0
    summary = (out / "summary.md").read_text()
    assert "## Best design per slip" in summary and "## Worst case" in summary

    # the same command again: nothing to run, no cluster, the same table
    before = (out / "sweep.csv").read_text()
    again = sweep(*GRID, *common, "--workers", 2)
    assert "4 already done" in again.stderr and "0 to run" in again.stderr
    assert "dask:" not in again.stderr
    assert (out / "sweep.csv").read_text() == before

    # a larger grid runs only its new cells
    more = sweep(*GRID[:-1], "0.2,0.6", *common, "--workers", 1)
    assert "4 already done" in more.stderr and "4 to run" in more.stderr
    assert len(rows(out)) == 8
    assert [r for r in rows(out) if r["slip"] == "0.2"] == got


def strip_band_zero(src, dst):
    """A copy of the modulator FMU whose modelDescription lacks `fir_band_zero` (the binary is
    unchanged; ModelStructure indices renumbered)."""
    with zipfile.ZipFile(src) as zin:
        root = ET.fromstring(zin.read("modelDescription.xml"))
        mv = root.find("ModelVariables")
        variables = list(mv)
        idx = next(k for k, v in enumerate(variables, 1) if v.get("name") == "fir_band_zero")
        mv.remove(variables[idx - 1])

        def shift(k):
            assert int(k) != idx
            return str(int(k) - 1 if int(k) > idx else int(k))
        for u in root.iter("Unknown"):
            u.set("index", shift(u.get("index")))
            if u.get("dependencies"):
                u.set("dependencies", " ".join(shift(k) for k in u.get("dependencies").split()))
        xml = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
        with zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                zout.writestr(item, xml if item.filename == "modelDescription.xml" else zin.read(item))


def test_band_zero_not_supported(fmus, tmp_path):
    mod, motor = fmus
    if has_band_zero(mod):
        old = tmp_path / "DeltaSigmaModulator.fmu"
        strip_band_zero(mod, old)
        mod = old
    assert not has_band_zero(mod)
    out = tmp_path / "out"
    sweep("--ntf", "motor_fir", "--band-zero", "0,1", "--slip", "0.2", "--modulator", mod,
          "--motor", motor, *SHORT, "--workers", 1, "--out", out)
    got = {r["band_zero"]: r for r in rows(out)}
    assert got["0"]["error"] == "" and math.isfinite(float(got["0"]["snr_db"]))
    assert got["1"]["error"].startswith("modulator: fir_band_zero: not supported by this FMU")
    assert got["1"]["snr_db"] == ""


def test_help_documents_every_option():
    p = subprocess.run([str(SWEEP), "--help"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0
    for opt in ("--ntf", "--order", "--osr", "--h-inf", "--fir-order", "--design-slip", "--band-zero",
                "--levels", "--fs", "--slip", "--seconds", "--skip", "--motor-params", "--workers",
                "--scheduler", "--out", "--modulator", "--motor", "--upload-fmus", "--fresh"):
        assert f"  {opt} " in p.stdout, opt


def test_cells_away_from_every_default_are_the_study_cells(fmus, tmp_path):
    """Every swept parameter away from its FMU default (a sweep that ran its motors at the
    default slip 0.2, or dropped any parameter, would differ): each cell equals the same cell
    computed here with drive_study.tables' own loops, to 1e-9 dB."""
    mod, motor = fmus
    fs, slip = 50e3, 0.33
    grid = ["--ntf", "delsig,motor_fir", "--order", "3", "--osr", "400", "--h-inf", "1.4",
            "--fir-order", "6", "--design-slip", "0.45", "--fs", str(fs), "--slip", str(slip)]
    out = tmp_path / "out"
    sweep(*grid, "--modulator", mod, "--motor", motor, *SHORT, "--workers", 1, "--out", out)
    got = {r["ntf_design"]: r for r in rows(out)}
    n, k0 = int(round(SECONDS * fs)), int(round(SKIP * fs))
    motor_file, mod_file = fmu.open_fmu(str(motor)), fmu.open_fmu(str(mod))
    ref = motor_file.instantiate("reference", {"model": "linearized", "slip": slip})
    try:
        i_ref = tables.ideal_loop(ref, motor_file, n, 1.0 / fs)
    finally:
        fmu.close(ref)
    designs = {"delsig": {"order": 3, "osr": 400.0}, "motor_fir": {"fir_order": 6, "design_slip": 0.45}}
    for name, params in designs.items():
        m = mod_file.instantiate("modulator", {"ntf_design": name, "h_inf": 1.4, "fs": fs, "eval_slip": slip, **params})
        fed = motor_file.instantiate("fed", {"model": "linearized", "slip": slip})
        try:
            i, _ = tables.fed_loop(m, mod_file, fed, motor_file, n, 1.0 / fs)
            predicted = m.getReal([mod_file.vr["predicted_snr_db"]])[0]
        finally:
            fmu.close(m)
            fmu.close(fed)
        row = got[name]
        assert row["error"] == "", row["error"]
        assert float(row["fs"]) == fs and float(row["slip"]) == slip and float(row["h_inf"]) == 1.4
        assert abs(float(row["snr_db"]) - snr_db(i, i_ref, k0)) <= 1e-9, (name, row["snr_db"], snr_db(i, i_ref, k0))
        assert float(row["predicted_snr_db"]) == predicted


def test_summary_prints_pareto_entries_apart():
    from drive_study.sweep.summary import distinct_decimals
    assert distinct_decimals([60.41, 60.44, 60.38]) == 2
    assert distinct_decimals([58.5, 60.8]) == 1
    assert distinct_decimals([60.4012, 60.4013, 60.4014], most=4) == 4


def test_the_fmi3_block_sweep_gives_the_one_tick_cells(fmus, tmp_path):
    """The default sweep (FMI 3.0 FMUs, steps of up to 1000 ticks through the block ports) and
    --one-tick (the FMI 2.0 FMUs) give the same cells bit for bit, with an infeasible design's
    row naming the modulator in both."""
    out3, out2 = tmp_path / "fmi3", tmp_path / "fmi2"
    grid = ["--ntf", "delsig,motor_fir", "--h-inf", "1.5,1.0000001", "--slip", "0.33", *SHORT, "--workers", 1]
    sweep(*grid, "--out", out3)
    sweep(*grid, "--one-tick", "--out", out2)
    a, b = rows(out3), rows(out2)
    assert len(a) == len(b) == 4
    for x, y in zip(a, b):
        for col in ("ntf_design", "h_inf", "slip", "snr_db", "predicted_snr_db", "y_peak", "overload"):
            assert x[col] == y[col], (col, x, y)
        assert x["error"].startswith("modulator: ") == y["error"].startswith("modulator: ")
        if not x["error"]:
            assert float(x["switching_rate"]) == pytest.approx(float(y["switching_rate"]), rel=1e-14)
