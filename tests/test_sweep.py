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


# --- the grid and the summary, in-process (milliseconds) ---------------------------------------
def test_comma_lists_parse_dedupe_and_refuse_bad_items():
    """float/int/bool/ntf lists: items stripped, duplicates dropped in first-seen order; empty
    items, non-finite floats, non-integers and unknown names are argparse errors naming the item."""
    import argparse

    from drive_study.sweep import grid
    assert grid.float_list(" 0.2, 0.6,0.2 ,1e3") == [0.2, 0.6, 1000.0]
    assert grid.int_list("4, 2.0,4,6") == [4, 2, 6] and all(type(v) is int for v in grid.int_list("2.0"))
    assert grid.bool_list("1,0,TRUE,no,On,off,Yes,false") == [1, 0]
    assert grid.bool_list("yes") == [1] and grid.bool_list("off") == [0]
    assert grid.ntf_list("DELSIG, motor_fir,2,delsig") == ["delsig", "motor_fir", "2"]
    assert grid._unique([3, 1, 3, 2, 1]) == [3, 1, 2]
    bad = [(grid.float_list, "0.2,,0.6", "empty items"), (grid.float_list, "", "empty items"),
           (grid.float_list, "0.2,x", "'0.2,x': could not convert"), (grid.float_list, "1,inf", "finite"),
           (grid.float_list, "nan", "finite"), (grid.int_list, "2.5", "'2.5' is not an integer"),
           (grid.int_list, "two", "'two' is not an integer"), (grid.int_list, "inf", "'inf' is not an integer"),
           (grid.bool_list, "2", "'2': expected 0 or 1"), (grid.ntf_list, "pwm", "'pwm': expected delsig or motor_fir")]
    for fn, text, msg in bad:
        with pytest.raises(argparse.ArgumentTypeError, match=msg):
            fn(text)
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected a comma-separated list without empty items"):
        grid._split("a, ")


def test_ntf_codes_resolve_to_the_families_of_the_selector():
    from drive_study.sweep import grid
    codes = {"delsig": 1, "motor_fir": 2, "custom": 3}
    assert grid.resolve_ntf(["2", "delsig", "1", "motor_fir"], codes) == ["motor_fir", "delsig"]
    with pytest.raises(SystemExit, match=r"--ntf 3: expected delsig or motor_fir \(delsig = 1, motor_fir = 2\)"):
        grid.resolve_ntf(["3"], codes)
    with pytest.raises(SystemExit, match=r"--ntf 9: .*\(motor_fir = 2\)$"):
        grid.resolve_ntf(["9"], {"motor_fir": 2})


def test_grid_expansion_counts_and_order():
    """Each family multiplies only its own parameters: DELSIG 2 orders × 1 osr × 2 h_inf × 1 ×
    1 × 2 slips = 8 cells, FIR 1 × 3 design slips × 2 band zeros × 2 h_inf × 2 slips = 24, the
    slip innermost, parameters that do not apply None."""
    from drive_study.sweep import grid
    lists = {"ntf_design": ["delsig", "motor_fir"], "order": [3, 4], "osr": [64.0], "h_inf": [1.5, 2.0],
             "fir_order": [8], "design_slip": [0.043, 0.2, 0.6], "band_zero": [0, 1], "levels": [2],
             "fs": [1e5], "slip": [0.2, 0.6]}
    cells = grid.build_grid(lists)
    assert len(cells) == 8 + 24
    assert [c["ntf_design"] for c in cells] == ["delsig"] * 8 + ["motor_fir"] * 24
    assert cells[0] == {"ntf_design": "delsig", "order": 3, "osr": 64.0, "h_inf": 1.5, "fir_order": None,
                        "design_slip": None, "band_zero": None, "levels": 2, "fs": 1e5, "slip": 0.2}
    assert [c["slip"] for c in cells[:4]] == [0.2, 0.6, 0.2, 0.6]
    assert [(c["order"], c["h_inf"]) for c in cells[:8:2]] == [(3, 1.5), (3, 2.0), (4, 1.5), (4, 2.0)]
    fir = cells[8:]
    assert all(c["order"] is None and c["osr"] is None and c["fir_order"] == 8 for c in fir)
    # GRID_ORDER: design_slip outside band_zero outside h_inf
    assert [(c["design_slip"], c["band_zero"], c["h_inf"]) for c in fir[:8:2]] == \
        [(0.043, 0, 1.5), (0.043, 0, 2.0), (0.043, 1, 1.5), (0.043, 1, 2.0)]
    assert len({grid.cell_key(c) for c in cells}) == 32 and len({grid.design_key(c) for c in cells}) == 16
    assert grid.cell_key(cells[0]) == ("delsig", 3, 64.0, 1.5, None, None, None, 2, 100000.0, 0.2)
    assert grid.cell_key({"ntf_design": "delsig", "order": "3", "slip": "0.2"})[1:3] == (3, None)
    assert grid.design_key(cells[0]) == grid.cell_key(cells[0])[:-1]


def test_grid_defaults_are_the_fmus_start_values():
    """fmu_defaults of the modulator and motor FMUs: the modelDescription start values
    (DELSIG order 4, OSR 1000, H∞ 1.5, FIR 8 at σd 0.2, no band zero, 2 levels, 100 kHz, slip
    0.2), typed; without `fir_band_zero` the band zero is 0; an ntf_design start that is not a
    sweep family falls back to delsig."""
    from types import SimpleNamespace as NS

    from drive_study.fmu import DIST, open_fmu
    from drive_study.sweep import grid
    mod, motor = open_fmu(str(DIST / "DeltaSigmaModulator.fmu")), open_fmu(str(DIST / "InductionMotor.fmu"))
    d = grid.fmu_defaults(mod, motor)
    assert d == {"order": [4], "osr": [1000.0], "h_inf": [1.5], "fir_order": [8], "design_slip": [0.2],
                 "band_zero": [0], "levels": [2], "fs": [100000.0], "ntf_design": ["delsig"], "slip": [0.2]}
    assert type(d["order"][0]) is int and type(d["osr"][0]) is float
    starts = {"order": "3", "osr": "64", "h_inf": "1.25", "fir_order": "6.0", "design_slip": "0.6",
              "quantizer_levels": "3", "fs": "5e4", "ntf_design": "2"}
    fake = NS(vars={k: NS(start=v) for k, v in starts.items()}, selectors={"ntf_design": {"delsig": 1, "motor_fir": 2}})
    fake_motor = NS(vars={"slip": NS(start="0.043")})
    d = grid.fmu_defaults(fake, fake_motor)
    assert d == {"order": [3], "osr": [64.0], "h_inf": [1.25], "fir_order": [6], "design_slip": [0.6],
                 "band_zero": [0], "levels": [3], "fs": [50000.0], "ntf_design": ["motor_fir"], "slip": [0.043]}
    for start, want in (("true", 1), ("1", 1), ("True", 1), ("false", 0)):
        fake.vars["fir_band_zero"] = NS(start=start)
        assert grid.fmu_defaults(fake, fake_motor)["band_zero"] == [want]
    fake.vars["ntf_design"] = NS(start="3")
    fake.selectors["ntf_design"]["custom"] = 3
    assert grid.fmu_defaults(fake, fake_motor)["ntf_design"] == ["delsig"]


def _row(ntf, slip, snr, sw, **kw):
    r = {"ntf_design": ntf, "order": None, "osr": None, "h_inf": 1.5, "fir_order": None, "design_slip": None,
         "band_zero": None, "levels": 2, "fs": 1e5, "slip": slip, "snr_db": snr, "predicted_snr_db": None,
         "switching_rate": sw, "y_peak": 0.5, "overload": False, "wall_s": 1.0, "error": ""}
    r.update(kw)
    return r


D3, D4 = {"order": 3, "osr": 1000.0}, {"order": 4, "osr": 1000.0}
FIR = {"fir_order": 8, "design_slip": 0.2, "band_zero": 0}
SUMMARY_ROWS = [
    _row("delsig", 0.2, 30.0, 40e3, **D3), _row("delsig", 0.6, 36.0, 40e3, **D3),
    _row("delsig", 0.2, 31.0, 50e3, **D4), _row("delsig", 0.6, 35.0, 52e3, **D4),
    _row("motor_fir", 0.2, 33.0, 60e3, **FIR), _row("motor_fir", 0.6, 34.0, 61e3, predicted_snr_db=35.5, **FIR),
    _row("motor_fir", 0.2, 40.0, 70e3, overload=True, **{**FIR, "design_slip": 0.6}),
    _row("motor_fir", 0.6, None, None, error="modulator: h_inf: infeasible | x", wall_s=None, **{**FIR, "design_slip": 0.6}),
]
#: by hand: σ = 0.2 eligible 30 (DELSIG 3), 31 (DELSIG 4), 33 (FIR σd 0.2; σd 0.6 overloaded);
#: σ = 0.6: 36, 35, 34 (σd 0.6: error). Worst cases: FIR 33 @ 0.2 (mean 33.5, up to 61 kHz),
#: DELSIG 4 31 @ 0.2 (33.0, 52 kHz), DELSIG 3 30 @ 0.2 (33.0, 40 kHz): each a step up the front.
SUMMARY_MD = "\n".join([
    '# Design sweep: summary',
    '',
    '8 cells: 4 designs × 2 slips (σ = 0.2, 0.6). Each cell is a Gauss-Seidel co-simulation through '
    'the FMUs, modulator → linearized motor at σ with h = 1/fs over [0, 1.2) s, v_ref = '
    '190·sin(2π·50·t); SNR of `i_a_avg` over [0.2, 1.2) s against a reference motor fed v_ref. '
    'Motor: Rs = 1.5.',
    '',
    'Common to the designs: osr = 1000 (delsig), h_inf = 1.5, fir_order = 8 (motor_fir), band_zero = '
    '0 (motor_fir), quantizer levels = 2, fs = 100 kHz.',
    '',
    'Without error: 7 (1 of them overloaded the quantizer and are not eligible below: FIR 8 σd 0.6); '
    'with error: 1. `sweep.csv` holds 8 rows.',
    '',
    "This run computed 8 cells in 4.0 s (2.00 cells/s; 6.5 s with the cluster's start) on a "
    'LocalCluster (1 thread); 0 were already done.',
    '',
    'Worker time of the cells (sum of `wall_s`): 7.0 s.',
    '',
    '## Best design per slip',
    '',
    '| σ | design | SNR [dB] | predicted [dB] | switching rate [kHz] | y_peak | runner-up (SNR) |',
    '| --- | --- | --- | --- | --- | --- | --- |',
    '| 0.2 | FIR 8 σd 0.2 | 33.00 | — | 60.0 | 0.500 | DELSIG 4 (31.00) |',
    '| 0.6 | DELSIG 3 | 36.00 | — | 40.0 | 0.500 | DELSIG 4 (35.00) |',
    '',
    '## Worst case over σ ∈ {0.2, 0.6}',
    '',
    'Best worst case: **FIR 8 σd 0.2**, 33.00 dB at σ = 0.2 (mean over the slips 33.50 dB, switching '
    'rate up to 61.0 kHz).',
    '',
    '| rank | design | worst SNR [dB] | at σ | mean SNR [dB] | max switching rate [kHz] |',
    '| --- | --- | --- | --- | --- | --- |',
    '| 1 | FIR 8 σd 0.2 | 33.00 | 0.2 | 33.50 | 61.0 |',
    '| 2 | DELSIG 4 | 31.00 | 0.2 | 33.00 | 52.0 |',
    '| 3 | DELSIG 3 | 30.00 | 0.2 | 33.00 | 40.0 |',
    '',
    'Pareto front of worst-case SNR against the highest switching rate (no other design has both a '
    'higher worst-case SNR and a lower switching rate):',
    '',
    '- DELSIG 3: 30.00 dB, 40.0 kHz',
    '- DELSIG 4: 31.00 dB, 52.0 kHz',
    '- FIR 8 σd 0.2: 33.00 dB, 61.0 kHz',
    '',
    '## Cells with an error',
    '',
    '| cells | first cell | error |',
    '| --- | --- | --- |',
    '| 1 | FIR 8 σd 0.6 @ σ = 0.6 | modulator: h_inf: infeasible \\| x |',
    '',
])


def test_summary_of_hand_made_rows(tmp_path):
    """The best design per slip, the worst case per design ranked, the Pareto front, the common
    parameters and the error table of eight hand-made rows, against the values worked out by
    hand (comment above SUMMARY_MD)."""
    from types import SimpleNamespace

    from drive_study.sweep import summary
    p = tmp_path / "summary.md"
    info = {"cells": 8, "compute_s": 4.0, "cells_per_s": 2.0, "wall_s": 6.5, "where": "LocalCluster", "threads": 1}
    summary.write_summary(p, SUMMARY_ROWS, SimpleNamespace(seconds=1.2, skip=0.2), {"Rs": 1.5}, info, 0, 8)
    assert p.read_text(encoding="utf-8") == SUMMARY_MD


def test_summary_labels_and_edge_cases(tmp_path):
    """Design labels show what varies (osr, band zero, H∞, levels, fs in kHz); a run that computed
    nothing names the last one that did; a slip without an eligible cell and no complete design
    say so; more than 15 distinct errors are cut with a count; a dominated design is off the front."""
    from types import SimpleNamespace

    from drive_study.sweep import summary
    d = _row("delsig", 0.2, 1.0, 1.0, order=5, osr=64.0, h_inf=1.25, levels=3, fs=5e4)
    assert summary.design_label(d) == "DELSIG 5 osr 64 H∞ 1.25 L3 50 kHz"
    assert summary.design_label(d, {"fs"}) == "DELSIG 5 50 kHz"
    f = _row("motor_fir", 0.2, 1.0, 1.0, fir_order=6, design_slip=0.043, band_zero=1)
    assert summary.design_label(f) == "FIR 6 σd 0.043 band-zero H∞ 1.5 L2 100 kHz"
    assert summary.design_label({**f, "band_zero": 0}, {"band_zero"}) == "FIR 6 σd 0.043"
    assert summary.design_label(f, set()) == "FIR 6 σd 0.043"
    assert summary._plural(1, "slip") == "1 slip" and summary._plural(2, "slip") == "2 slips"
    assert summary._num(None) == "—" and summary._num(1.234) == "1.23" and summary._num(1.25, ".1f") == "1.2"
    assert summary._md_row([1, "a"]) == "| 1 | a |"
    assert summary.distinct_decimals([1.0, 1.0]) == 1 and summary.distinct_decimals([1.00001, 1.00002]) == 4
    assert summary.distinct_decimals([1.5, 1.5], least=2) == 2
    # a dominated design (lower worst case at a higher rate) is ranked but not on the front
    rows = [_row("delsig", s, snr, sw, **D3) for s, snr, sw in ((0.2, 30.0, 40e3), (0.6, 31.0, 41e3))]
    rows += [_row("delsig", s, snr, sw, **D4) for s, snr, sw in ((0.2, 29.0, 50e3), (0.6, 32.0, 50e3))]
    wc = summary.worst_case(rows, [0.2, 0.6])
    assert [(w, s, m, sw) for _, w, s, m, sw in wc] == [(30.0, 0.2, 30.5, 41e3), (29.0, 0.2, 30.5, 50e3)]
    assert summary.worst_case(rows, [0.2, 0.6, 0.9]) == []
    p = tmp_path / "s.md"
    summary.write_summary(p, rows, SimpleNamespace(seconds=0.5, skip=0.1), {}, None, 4, 4,
                          past_runs=[{"time": "t1", "cells": 1, "compute_s": 1.0, "where": "a"},
                                     {"time": "t2", "cells": 3, "compute_s": 2.5, "where": "b"}])
    text = p.read_text()
    assert "Motor: the FMUs' defaults." in text
    assert ("This run computed nothing: all 4 cells were already in `sweep.csv` (the last run that computed "
            "cells, t2: 3 cells in 2.5 s on a b).") in text
    assert text.endswith("- DELSIG 3: 30.00 dB, 41.0 kHz\n")
    assert "| 2 | DELSIG 4 | 29.00 | 0.2 | 30.50 | 50.0 |" in text
    summary.write_summary(p, rows, SimpleNamespace(seconds=0.5, skip=0.1), {}, None, 4, 4)
    assert "This run computed nothing: all 4 cells were already in `sweep.csv`.\n" in p.read_text()
    bad = [_row("delsig", 0.2 + k / 100, None, None, error=f"e{k}", **D3) for k in range(17)]
    summary.write_summary(p, bad + [_row("delsig", 0.5, 20.0, 1e3, overload=True, **D3)],
                          SimpleNamespace(seconds=0.5, skip=0.1), {}, None, 0, 18)
    text = p.read_text()
    assert "| 0.2 | (no cell without error or overload) |  |  |  |  |  |" in text
    assert "No design has a result without error or overload at every slip." in text
    assert "Without error: 1 (1 of them overloaded the quantizer and are not eligible below: DELSIG 3); with error: 17." in text
    assert "| 1 | DELSIG 3 @ σ = 0.2 | e0 |" in text and "| 1 | DELSIG 3 @ σ = 0.34 | e14 |" in text
    assert "e15" not in text and "… and 2 more distinct messages (see `sweep.csv`)." in text


def test_each_boolean_word_maps_to_its_value():
    from drive_study.sweep import grid
    for word, want in (("0", 0), ("1", 1), ("false", 0), ("true", 1), ("no", 0), ("yes", 1), ("off", 0), ("on", 1)):
        assert grid.bool_list(word) == [want], word


def test_worst_case_skips_incomplete_designs_and_errors():
    """A design without an eligible cell at every slip is left out — also the first one, and
    also when the missing cell has a number but an error or an overload — the rest are ranked."""
    from drive_study.sweep import summary
    rows = [_row("delsig", 0.2, 50.0, 1e3, **D3),                                    # no σ = 0.6 cell
            _row("delsig", 0.2, 30.0, 1e3, **D4), _row("delsig", 0.6, 31.0, 2e3, **D4),
            _row("motor_fir", 0.2, 60.0, 1e3, **FIR), _row("motor_fir", 0.6, 60.0, 1e3, error="late failure", **FIR),
            _row("motor_fir", 0.2, 70.0, 1e3, **{**FIR, "fir_order": 6}),
            _row("motor_fir", 0.6, 70.0, 1e3, overload=True, **{**FIR, "fir_order": 6})]
    wc = summary.worst_case(rows, [0.2, 0.6])
    assert [(d["order"], w, s, m, sw) for d, w, s, m, sw in wc] == [(4, 30.0, 0.2, 30.5, 2e3)]
    assert not summary._eligible({"snr_db": 1.0, "error": "x"}) and summary._eligible({"snr_db": 1.0, "error": ""})
    assert not summary._eligible({"snr_db": None}) and not summary._eligible({"snr_db": 1.0, "overload": True})


def _summary_text(tmp_path, rows, motor=None):
    from types import SimpleNamespace

    from drive_study.sweep import summary
    p = tmp_path / "s.md"
    summary.write_summary(p, rows, SimpleNamespace(seconds=0.5, skip=0.1), motor or {}, None, len(rows), len(rows))
    raw = p.read_bytes()
    assert raw.decode("utf-8") == p.read_text(encoding="utf-8")
    return raw.decode("utf-8")


def test_summary_front_ties_decimals_and_cuts(tmp_path):
    """By hand: the Pareto front takes, at one switching rate, only the best worst case (DELSIG 3,
    not 2, which comes first in the grid), and not a design that only equals the best so far
    (DELSIG 4); the worst-case table's decimals are those its
    SNRs and kHz values need (not the slips'); more than 12 overloaded designs and more than 15
    distinct errors are cut with a mark; a slip with one candidate has no runner-up."""
    rows = []
    for k, (w, sw) in enumerate([(30.001, 40.5e3), (30.0015, 40.55e3), (30.002, 40.55e3), (30.002, 41e3)]):
        rows += [_row("delsig", s, w + (s == 0.6), sw, order=k + 1, osr=64.0) for s in (0.2, 0.6)]
    text = _summary_text(tmp_path, rows, {"Rs": 1.5, "Lm": 0.2})
    assert "Motor: Rs = 1.5, Lm = 0.2." in text
    assert "Common to the designs: osr = 64, h_inf = 1.5, quantizer levels = 2, fs = 100 kHz.\n" in text
    assert "Without error: 8 (0 of them overloaded the quantizer and are not eligible below); with error: 0." in text
    assert "| 1 | DELSIG 3 | 30.0020 | 0.2 | 30.50 | 40.55 |" in text     # ties keep the grid's order
    assert "| 3 | DELSIG 2 | 30.0015 | 0.2 | 30.50 | 40.55 |" in text
    assert "| 4 | DELSIG 1 | 30.0010 | 0.2 | 30.50 | 40.50 |" in text
    front = [line for line in text.splitlines() if line.startswith("- ")]
    assert front == ["- DELSIG 1: 30.001 dB, 40.50 kHz", "- DELSIG 3: 30.002 dB, 40.55 kHz"]
    many = [_row("delsig", 0.2, 10.0 + k, 1e3, order=k + 1, osr=64.0) for k in range(11)]
    many[1]["snr_db"], many[0]["switching_rate"] = 11.001, 1000.1      # the 10th and the 11th (not shown)
    text = _summary_text(tmp_path, many)
    assert "| 10 | DELSIG 2 | 11.00 | 0.2 | 11.00 | 1.0 |" in text and "| 11 |" not in text
    assert "| 1 | DELSIG 11 | 20.00 |" in text
    assert "| 0.2 | DELSIG 11 | 20.00 | — | 1.0 | 0.500 | DELSIG 10 (19.00) |" in text
    ovl = [_row("delsig", 0.2, 10.0, 1e3, order=k + 1, overload=True) for k in range(13)]
    errs = [_row("delsig", 0.2, None, None, order=1, error=f"e{k}") for k in range(16)]
    one = [_row("delsig", 0.6, 12.0, 1e3, order=1, predicted_snr_db=13.25)]
    text = _summary_text(tmp_path, ovl + errs + one)
    labels = ", ".join(f"DELSIG {k + 1}" for k in range(12))
    assert f"not eligible below: {labels} …); with error: 16." in text
    assert "… and 1 more distinct messages (see `sweep.csv`)." in text
    assert "| 0.6 | DELSIG 1 | 12.00 | 13.25 | 1.0 | 0.500 | — |" in text
    text = _summary_text(tmp_path, ovl[:12] + errs[:15] + one)
    assert f"not eligible below: {labels}); with error: 15." in text and "more distinct messages" not in text
    text = _summary_text(tmp_path, ovl[:1] + errs[:1] + one[:0] + [_row("delsig", 0.6, None, None, order=2, error="x")])
    assert "\nNo design has a result without error or overload at every slip.\n\n" in text


def test_summary_common_parameters_per_family():
    """One value over the rows: the DELSIG order too (the first grid column); FIR-only
    parameters named with their family; the kHz of fs."""
    from drive_study.sweep import summary
    rows = [_row("delsig", 0.2, 1.0, 1.0, **D3), _row("motor_fir", 0.2, 1.0, 1.0, fs=5e4, **FIR),
            _row("delsig", 0.6, 1.0, 1.0, **D3)]
    assert summary.common_parameters(rows) == ["order = 3 (delsig)", "osr = 1000 (delsig)", "h_inf = 1.5",
                                               "fir_order = 8 (motor_fir)", "design_slip = 0.2 (motor_fir)",
                                               "band_zero = 0 (motor_fir)", "quantizer levels = 2"]
    assert summary._varying(rows) == {"ntf_design", "order", "osr", "fir_order", "design_slip", "band_zero", "fs", "slip"} - \
        {"order", "osr", "fir_order", "design_slip", "band_zero"}


def test_summary_edge_cells_by_hand(tmp_path):
    """A design whose worst case is at its second slip; an overloaded cell with an error counts
    as an error only; two candidates give a runner-up; a best cell without a switching rate
    shows —; kHz decimals follow the kHz values (1.05 and 1.10 need two)."""
    from drive_study.sweep import summary
    rows = [_row("delsig", 0.2, 32.0, 1050.0, **D3), _row("delsig", 0.6, 31.0, 1000.0, **D3),
            _row("delsig", 0.2, 34.0, 1100.0, **D4), _row("delsig", 0.6, 33.0, 1100.0, **D4),
            _row("motor_fir", 0.2, None, None, error="boom", overload=True, **FIR)]
    wc = summary.worst_case(rows, [0.2, 0.6])
    assert [(w, s) for _, w, s, _, _ in wc] == [(33.0, 0.6), (31.0, 0.6)]
    text = _summary_text(tmp_path, rows)
    assert "Without error: 4 (0 of them overloaded the quantizer and are not eligible below); with error: 1." in text
    assert "| 0.2 | DELSIG 4 | 34.00 | — | 1.1 | 0.500 | DELSIG 3 (32.00) |" in text
    assert "| 1 | DELSIG 4 | 33.00 | 0.6 | 33.50 | 1.10 |" in text and "| 2 | DELSIG 3 | 31.00 | 0.6 | 31.50 | 1.05 |" in text
    assert text.endswith("- DELSIG 3: 31.00 dB, 1.05 kHz\n- DELSIG 4: 33.00 dB, 1.10 kHz\n\n## Cells with an error\n\n"
                         "| cells | first cell | error |\n| --- | --- | --- |\n| 1 | FIR 8 σd 0.2 @ σ = 0.2 | boom |\n")
    rows[2]["switching_rate"] = None
    assert "| 0.2 | DELSIG 4 | 34.00 | — | — | 0.500 | DELSIG 3 (32.00) |" in _summary_text(tmp_path, rows[:3])


def test_summary_decimals_are_those_of_the_ten_designs_shown(tmp_path):
    """The worst-case table shows the ten best designs at the fewest decimals (at least 2) at which
    those ten print apart: an 11th design, not shown, whose worst case (11.00) prints like the
    10th's (11.001) at 2 decimals does not add a decimal to the table."""
    many = [_row("delsig", 0.2, 10.0 + k, 1e3, order=k + 1, osr=64.0) for k in range(11)]
    many[1]["snr_db"], many[0]["snr_db"] = 11.001, 11.0
    text = _summary_text(tmp_path, many)
    shown = [(12 - n, 21.0 - n if n < 10 else 11.001) for n in range(1, 11)]  # (DELSIG order, worst case)
    for n, (order, w) in enumerate(shown, 1):
        assert f"| {n} | DELSIG {order} | {w:.2f} | 0.2 | {w:.2f} | 1.0 |\n" in text
    assert len({f"{w:.2f}" for _, w in shown}) == 10 and "| 11 |" not in text


def test_summary_front_keeps_the_best_of_designs_at_one_rate_whatever_their_worst_slips(tmp_path):
    """Two designs up to the same switching rate (40 kHz), the worse one (DELSIG 3, 30 dB) with its
    worst case at the larger slip (0.6), the better one (DELSIG 4, 32 dB) at 0.2, and a slower one
    (DELSIG 2, 28.5 dB at 30 kHz): the front is the designs no other matches or beats in worst-case
    SNR at no higher a rate (worked out here from the worst cases), one per rate: DELSIG 2, DELSIG 4."""
    from drive_study.sweep import summary

    d2 = {"order": 2, "osr": 1000.0}
    rows = [
        _row("delsig", 0.2, 31.0, 40e3, **D3),
        _row("delsig", 0.6, 30.0, 40e3, **D3),
        _row("delsig", 0.2, 32.0, 40e3, **D4),
        _row("delsig", 0.6, 33.0, 40e3, **D4),
        _row("delsig", 0.2, 29.0, 30e3, **d2),
        _row("delsig", 0.6, 28.5, 30e3, **d2),
    ]
    wc = summary.worst_case(rows, [0.2, 0.6])
    assert [(d["order"], w, s, sw) for d, w, s, _, sw in wc] == [(4, 32.0, 0.2, 40e3), (3, 30.0, 0.6, 40e3), (2, 28.5, 0.6, 30e3)]
    undominated = [
        (d["order"], w, sw) for d, w, _, _, sw in wc if not any(w2 >= w and sw2 <= sw and (w2, sw2) != (w, sw) for _, w2, _, _, sw2 in wc)
    ]
    assert sorted(undominated, key=lambda x: x[2]) == [(2, 28.5, 30e3), (4, 32.0, 40e3)]
    front = [line for line in _summary_text(tmp_path, rows).splitlines() if line.startswith("- ")]
    assert front == ["- DELSIG 2: 28.50 dB, 30.0 kHz", "- DELSIG 4: 32.00 dB, 40.0 kHz"]
