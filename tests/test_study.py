"""The paper's Tables I and II through the FMUs (fmpy), with the drive_study package.

Each cell is held three ways, each a test per cell so that a failure names it:
  * to an independent computation outside the co-simulation (tests/independent_model.py): Table II
    from the modulator FMU's bitstream filtered in numpy through eq. (2) (exact zero-order-hold
    step average: 1e-9 dB; the paper's bilinear Ŷ(z): 0.01 dB), Table I from g by quadrature;
  * to its recorded value (tests/pinned_cells.csv, tolerance from its measured spread), so that
    any change of a number is a decision;
  * to the paper (the report's tolerances, drive_study.paper) and the paper's conclusions.
Table II is co-simulated once per session; fmpy and the Rust importer must agree to 1e-9 dB."""
import csv
import math
import pathlib
import time

import independent_model as ref
import numpy as np
import pytest

from drive_study import coupling, paper, readme_table, tables
from drive_study.fmu import ROOT
from drive_study.response import admittance_eq2, fmu_admittance, ntf_response

HERE = pathlib.Path(__file__).resolve().parent

CELLS = [(i, j) for i in range(len(paper.DESIGNS)) for j in range(len(paper.SLIPS))]
cell_id = lambda c: f"{paper.DESIGNS[c[0]][0]}@{paper.SLIPS[c[1]]}"  # noqa: E731
key_of = lambda c: (paper.DESIGNS[c[0]][0], paper.SLIPS[c[1]])  # noqa: E731


def _pins():
    with open(HERE / "pinned_cells.csv", newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    return {(r["table"], r["design"], float(r["slip"])): (float(r["value_db"]), float(r["tol_db"])) for r in rows}


PINS = _pins()


@pytest.fixture(scope="session")
def table1(modulator_fmu):
    return tables.table1(modulator_fmu)


@pytest.fixture(scope="session")
def table2(modulator_fmu, motor_fmu):
    return tables.table2(modulator_fmu, motor_fmu, processes=2, keep_traces=(), progress=False)


@pytest.fixture(scope="session")
def independent_table2(modulator_fmu):
    return ref.table2(modulator_fmu)


@pytest.fixture(scope="session")
def independent_modulator(modulator_fmu):
    mod = ref.Modulator(modulator_fmu)
    yield mod
    mod.close()


@pytest.fixture(scope="session")
def rust_importer_cells():
    """cargo test (run before pytest by scripts/test) co-simulates the 12 cells through the C ABI."""
    record = ROOT / "target" / "table2_cells_rust_importer.csv"
    if not record.exists():
        pytest.fail(f"{record} missing: run cargo test --release -p fmu-modulator --test table2_cell first")
    out = {}
    with open(record, newline="") as fh:
        for r in csv.DictReader(fh):
            key = "delsig" if int(r["ntf_design"]) == 1 else f"motor_fir_{float(r['design_slip'])}"
            out[(key, float(r["slip"]))] = float(r["snr_db"])
    return out


def test_the_study_computes_the_cells_of_the_reference():
    assert [d[0] for d in paper.DESIGNS] == list(ref.DESIGNS)
    assert tuple(paper.SLIPS) == ref.SLIPS
    assert set(PINS) == {(t, k, s) for t in ("I", "II") for k in ref.DESIGNS for s in ref.SLIPS}


# --- the independent reference model itself ---------------------------------------------------
@pytest.mark.parametrize("slip", ref.SLIPS)
def test_reference_model_is_consistent(slip):
    """Its bilinear coefficients are Ŷ(e^{jω}) = Y(j·2fs·tan(ω/2)); its impulse responses have
    Y(0) as DC gain; it matches eq. (2) as drive_study.response evaluates it."""
    w = np.linspace(0.0, math.pi * (1 - 1e-3), 4001)
    (b, a), z = ref.bilinear_coefficients(slip), np.exp(-1j * w)
    np.testing.assert_allclose(np.polyval(b[::-1], z) / np.polyval(a[::-1], z), ref.yhat_on_circle(w, slip), rtol=1e-9)
    y0 = ref.y_of_s(0.0, slip)
    assert np.sum(ref.bilinear_impulse_response(slip)) == pytest.approx(y0, rel=1e-9)
    assert np.sum(ref.zoh_average_impulse_response(slip)) == pytest.approx(y0, rel=1e-9)
    f = np.logspace(0, 4.5, 20)
    np.testing.assert_allclose(ref.y_of_s(2j * np.pi * f, slip), admittance_eq2(f, slip), rtol=1e-12)


# --- Table I ---------------------------------------------------------------------------------
@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table1_cell_matches_paper(table1, cell):
    ours = table1["paper_convention"][cell]
    assert ours == pytest.approx(paper.PAPER_TABLE1[cell], abs=paper.TOL_TABLE1)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table1_cell_is_pinned(table1, cell):
    value, tol = PINS[("I", *key_of(cell))]
    assert abs(table1["paper_convention"][cell] - value) <= tol, (table1["paper_convention"][cell], value)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table1_cell_equals_independent_noise_gain(table1, independent_modulator, cell):
    """noise_gain against g = (1/π)∫₀^π |NTF|²|Ŷ|² dω by quadrature of the FMU's `ntf` and eq. (2)
    bilinear, predicted_snr_db and predicted_snr_paper_db against their definitions from that g; the study's
    Table I cell is that value."""
    key, slip = key_of(cell)
    fmu = independent_modulator.calculated({**ref.DESIGNS[key], "eval_slip": slip,
                                            "eval_amplitude": ref.AMPLITUDE, "eval_frequency": ref.FREQUENCY})
    g = ref.noise_gain(fmu["ntf"], slip)
    assert ref.noise_gain(fmu["ntf"], slip, m=1 << 18) == pytest.approx(g, rel=1e-12)  # converged
    assert fmu["noise_gain"] == pytest.approx(g, rel=1e-10)
    snr = ref.predicted_snr_db(g, slip)
    assert fmu["predicted_snr_db"] == pytest.approx(snr, abs=1e-9)
    assert fmu["predicted_snr_paper_db"] == pytest.approx(snr + 10 * math.log10(2), abs=1e-9)
    assert table1["paper_convention"][cell] == pytest.approx(snr + 10 * math.log10(2), abs=1e-9)
    assert table1["physical"][cell] == pytest.approx(snr, abs=1e-9)


def test_table1_best_of_each_column_on_diagonal_of_rows_2_to_4(table1):
    t = table1["paper_convention"]
    for j in range(3):
        assert int(np.argmax(t[1:, j])) == j, f"column σ={paper.SLIPS[j]}: {t[1:, j]}"


def test_table1_optimized_rows_beat_standard_by_3_db(table1):
    t = table1["paper_convention"]
    assert np.all(t[1:, :] - t[0, :] >= 3.0), t[1:, :] - t[0, :]


def test_ntfs_respect_h_inf(table1):
    for key, peak in table1["peak_gain"].items():
        assert peak == pytest.approx(1.5, abs=1e-6), key
        f = np.linspace(0, 50e3, 20001)
        assert np.max(np.abs(ntf_response(table1["ntf"][key], f))) <= 1.5 + 1e-6, key


# --- Table II --------------------------------------------------------------------------------
@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_equals_exact_zoh_model(table2, independent_table2, cell):
    """The co-simulation equals the bitstream (modulator FMU alone) filtered through the exact
    zero-order-hold step average of eq. (2), computed in numpy: 1e-13 dB measured."""
    ours = independent_table2["cells"][key_of(cell)]["zoh_average"]
    assert table2["snr"][cell] == pytest.approx(ours, abs=1e-9)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_equals_bilinear_model(table2, independent_table2, cell):
    """The co-simulation equals the bitstream filtered through the paper's Ŷ(z) (bilinear, no
    prewarp) to 0.01 dB: the step-averaged current of the exact-ZOH motor is the bilinear model's
    output to that order (measured: ≤ 0.0073 dB at σ = 0.043, where Y's fast pole is highest,
    ≤ 0.0005 dB at σ = 0.2 and 0.6)."""
    ours = independent_table2["cells"][key_of(cell)]["bilinear"]
    assert table2["snr"][cell] == pytest.approx(ours, abs=0.01)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_is_pinned(table2, cell):
    value, tol = PINS[("II", *key_of(cell))]
    assert abs(table2["snr"][cell] - value) <= tol, (table2["snr"][cell], value, tol)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_matches_paper(table2, cell):
    assert table2["snr"][cell] == pytest.approx(paper.PAPER_TABLE2[cell], abs=paper.paper_tolerance_table2(*cell))


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_agrees_with_the_rust_importer(table2, rust_importer_cells, cell):
    assert len(rust_importer_cells) == len(CELLS)
    assert table2["snr"][cell] == pytest.approx(rust_importer_cells[key_of(cell)], abs=1e-9)


def test_table2_modulator_never_overloads(table2, independent_table2):
    assert not any(st["overload"] for st in table2["status"].values())
    assert not any(independent_table2["overload"].values())


def test_table2_optimized_rows_beat_standard_by_0_8_db_at_low_slips(table2):
    t = table2["snr"]
    margin = t[1:, :2] - t[0, :2]
    assert np.all(margin >= 0.8), margin


def test_table2_design_slip_0_6_row_is_best_in_every_column(table2):
    t = table2["snr"]
    for j in range(3):
        assert t[3, j] >= np.max(t[:, j]) - 0.05, f"column σ={paper.SLIPS[j]}: {t[:, j]}"


# --- the results table (docs/studies/tables-1-2.md) -------------------------------------------
def test_readme_results_table_is_generated_from_the_cells(table1, table2, tmp_path):
    """The results table of the documentation page of Tables I and II (readme_table.PAGE, once
    README.md's) is what drive_study.readme_table makes of this session's CSVs."""
    tables.write_table1_csv(tmp_path / "table1.csv", table1)
    tables.write_table2_csv(tmp_path / "table2.csv", table2)
    block = readme_table.render(tmp_path / "table1.csv", tmp_path / "table2.csv")
    page = readme_table.PAGE.read_text(encoding="utf-8")
    assert readme_table.current_block(page) == block, \
        f"{readme_table.PAGE.relative_to(ROOT)}: run scripts/reproduce (or python -m drive_study.readme_table)"


# --- Fig. 2 source ---------------------------------------------------------------------------
@pytest.mark.parametrize("slip", paper.SLIPS)
def test_fmu_linearized_admittance_is_eq2(motor_fmu, slip):
    f = np.logspace(0, np.log10(50e3), 50)
    y, info = fmu_admittance(motor_fmu, slip, f)
    np.testing.assert_allclose(np.abs(y), np.abs(admittance_eq2(f, slip)), rtol=1e-8)
    assert info["hankel_singular_values"][2] < 1e-12  # two states per phase


# --- Coupling (drive_study.coupling) -----------------------------------------------------------
def test_coupling_at_one_tick_is_the_table2_cell(table2):
    """The general-step loop, at h = 1/fs, is the Table II loop: same cell to 1e-9 dB, and the
    one-tick run's block averages hide the ripple (the SNR rises with the block length)."""
    out = coupling.run_steps("motor_fir_0.6", 0.6, 1.0)
    assert out["snr_db"] == pytest.approx(table2["snr"][3, 2], abs=1e-9)
    blocks = [out["block_snr_db"][k] for k in (2, 3, 10)]
    assert out["snr_db"] < blocks[0] < blocks[1] < blocks[2], blocks


def test_switching_rate_is_reported_per_cell(table2):
    for (i, j), st in table2["status"].items():
        assert 0.3e5 < st["switching_rate"] <= 1e5, (i, j, st)


# --- block steps (FMI 3.0 block ports) ---------------------------------------------------------
@pytest.fixture(scope="session")
def table2_blocks(modulator_fmu, motor_fmu):
    from drive_study.fmu import fmu_file
    return tables.table2(fmu_file("DeltaSigmaModulator", fmi3=True), fmu_file("InductionMotor", fmi3=True),
                         processes=1, keep_traces=(), progress=False, samples_per_step=1000)


@pytest.mark.parametrize("cell", CELLS, ids=cell_id)
def test_table2_cell_with_blocks_of_1000_ticks_is_the_one_tick_cell(table2, table2_blocks, cell):
    """Steps of 1000 ticks through the FMI 3.0 block ports (the study's default) give the
    one-tick FMI 2.0 run's cell bit for bit, and the same switching rate and overload flag."""
    assert table2_blocks["snr"][cell] == table2["snr"][cell]
    a, b = table2_blocks["status"][cell], table2["status"][cell]
    assert (a["overload"], a["y_peak"]) == (b["overload"], b["y_peak"])
    assert a["switching_rate"] == pytest.approx(b["switching_rate"], rel=1e-14)  # count / end time


@pytest.mark.parametrize("n", coupling.BLOCK_TICKS)
def test_coupling_block_rows_are_the_one_tick_cell(table2, n):
    out = coupling.run_blocks("motor_fir_0.6", 0.6, n)
    assert out["snr_db"] == table2["snr"][3, 2]


def _source_cell(design, slip, n_block, n=60_000, h=1e-5):
    """SNR of a cell with the ThreePhaseSource FMU in the loop (Jacobi on the source, whose
    outputs after a step are the next values, Gauss-Seidel modulator -> motor), one tick per
    step through the FMI 2.0 FMUs (n_block None) or blocks of n_block ticks through FMI 3.0."""
    from drive_study.fmu import BlockPort, Port, close, fmu_file, open_fmu
    fmi3 = n_block is not None
    files = [open_fmu(str(fmu_file(x, fmi3=fmi3))) for x in ("ThreePhaseSource", "DeltaSigmaModulator", "InductionMotor")]
    params = ({"amplitude": 190.0, "frequency": 50.0, "phase": -math.pi / 2}, paper.design_params(design),
              {"model": "linearized", "slip": slip})
    s, m, mo = (f.instantiate(name, p, samples_per_step=n_block) for f, p, name in zip(files, params, ("s", "m", "mo")))
    step = n_block or 1
    if fmi3:
        ports = [BlockPort(x, f, step, v) for x, f, v in ((s, files[0], "v_ref_block"), (m, files[1], "v_ref_block"),
                 (m, files[1], "v_out_block"), (mo, files[2], "v_a_block"), (mo, files[2], "i_a_block"))]
    i, u, lv = np.empty(n), np.empty(step), np.empty(step)
    try:
        for k0 in range(0, n, step):
            t = k0 * h
            if fmi3:
                ports[0].get(u), ports[1].set(u)
                m.doStep(t, step * h), ports[2].get(lv), ports[3].set(lv)
                mo.doStep(t, step * h), s.doStep(t, step * h), ports[4].get(i[k0:k0 + step])
            else:
                Port(m, files[1], "v_ref").set(Port(s, files[0], "v_ref").get())
                m.doStep(t, h)
                Port(mo, files[2], "v_a").set(Port(m, files[1], "v_out").get())
                mo.doStep(t, h), s.doStep(t, h)
                i[k0] = Port(mo, files[2], "i_a_avg").get()
    finally:
        for x in (s, m, mo):
            close(x)
    return paper.snr_db(i, tables.simulate_ideal(fmu_file("InductionMotor"), slip, n), 20_000)


@pytest.mark.parametrize("design, slip", [("motor_fir_0.6", 0.6), ("delsig", 0.2)])
def test_blocks_with_the_source_in_the_loop(design, slip):
    """The source's block samples (t + h + j·h/N) may differ from its one-tick outputs in the last
    bit (measured: 31 % of the samples, at most 1.7e-11 V): FIR cells stay the same to 1e-9 dB
    (measured: 0.0), the DELSIG cell within the DELSIG row's pinned spread (0.1 dB; measured
    −0.006 dB over 1.2 s)."""
    a, b = _source_cell(design, slip, None), _source_cell(design, slip, 1000)
    tol = 1e-9 if design.startswith("motor_fir") else PINS[("II", design, slip)][1]
    assert abs(a - b) <= tol, (a, b)


# --- short runs and the pure helpers (fast: the mutation-test selection, scripts/mutmut) ---------
SHORT_STEPS = paper.K_START + 1000   # SNR over 1000 ticks after K_START


@pytest.fixture(scope="module")
def short_table_ii(modulator_fmu, motor_fmu):
    return tables.table2(modulator_fmu, motor_fmu, processes=1, n_steps=SHORT_STEPS, keep_traces=((0, 0), (3, 2)),
                         progress=False)


def test_short_table_ii_run_equals_the_independent_zoh_model(short_table_ii, independent_modulator):
    """Every cell of a short co-simulation (K_START + 1000 ticks) equals the modulator FMU's
    bitstream filtered in numpy through the exact zero-order-hold step average of eq. (2) over
    the same window (tests/independent_model.py); the traces are the runs' own currents and
    levels, the signal rms that of the reference current over the window."""
    t = short_table_ii
    v_ref = ref.reference_voltage(SHORT_STEPS)
    assert t["processes"] == 1 and t["samples_per_step"] is None and t["wall_s"] > 0
    for i, (key, _, params) in enumerate(paper.DESIGNS):
        v, overload = independent_modulator.bitstream(params, v_ref)
        assert not overload and not t["status"][i, 0]["overload"]
        for j, s in enumerate(paper.SLIPS):
            want = ref.snr_db(v, v_ref, ref.zoh_average_impulse_response(s, SHORT_STEPS), paper.K_START)
            assert t["snr"][i, j] == pytest.approx(want, abs=1e-9), (key, s)
            assert t["cell_s"][i, j] > 0
            if (i, j) in ((0, 0), (3, 2)):
                tr = t["traces"][i, j]
                assert np.array_equal(tr["v"], v)
                i_ref = ref.zero_state_response(ref.zoh_average_impulse_response(s, SHORT_STEPS), v_ref)
                np.testing.assert_allclose(tr["i_ref"], i_ref, rtol=1e-9, atol=1e-12)
                assert paper.snr_db(tr["i"], tr["i_ref"]) == t["snr"][i, j]
    assert set(t["traces"]) == {(0, 0), (3, 2)} and set(t["ideal_s"]) == {0, 1, 2}
    i_ref = t["traces"][0, 0]["i_ref"]
    assert t["signal_rms"][0] == pytest.approx(math.sqrt(np.mean(i_ref[paper.K_START:] ** 2)), rel=1e-14)
    assert sorted(t["signal_rms"]) == [0, 1, 2]
    assert all(0.3e5 < st["switching_rate"] <= 1e5 and st["y_peak"] > 0 for st in t["status"].values())


def test_short_table_ii_in_blocks_and_its_one_cell_function(short_table_ii, modulator_fmu, motor_fmu):
    """The same short run through the FMI 3.0 block ports (one modulator run per design, driving
    a motor per slip; in this process, so on the arrays it reuses from run to run) and a single
    cell by table2_cell give the one-tick cells bit for bit; a block length that does not divide
    the run is refused."""
    from drive_study.fmu import fmu_file
    mod3, motor3 = fmu_file("DeltaSigmaModulator", fmi3=True), fmu_file("InductionMotor", fmi3=True)
    b = tables.table2(mod3, motor3, processes=1, n_steps=SHORT_STEPS, keep_traces=((1, 1), (3, 2)), progress=False,
                      samples_per_step=700)
    for key in ("i", "v", "i_ref"):
        assert np.array_equal(b["traces"][3, 2][key], short_table_ii["traces"][3, 2][key]), key
    assert sum(b["cell_s"].values()) + sum(b["ideal_s"].values()) <= b["wall_s"]
    assert np.array_equal(b["snr"], short_table_ii["snr"]) and b["processes"] == 1 and b["samples_per_step"] == 700
    assert b["signal_rms"] == short_table_ii["signal_rms"]
    for cell, st in short_table_ii["status"].items():
        assert (b["status"][cell]["overload"], b["status"][cell]["y_peak"]) == (st["overload"], st["y_peak"])
    assert set(b["traces"]) == {(1, 1), (3, 2)} and paper.snr_db(b["traces"][1, 1]["i"], b["traces"][1, 1]["i_ref"]) == b["snr"][1, 1]
    assert tables.table2_cell("delsig", 0.6, modulator_fmu, motor_fmu, SHORT_STEPS) == short_table_ii["snr"][0, 2]
    assert tables.table2_cell("motor_fir_0.2", 0.043, mod3, motor3, SHORT_STEPS, samples_per_step=1000) == \
        short_table_ii["snr"][2, 0]
    with pytest.raises(ValueError, match="samples_per_step = 300 does not divide the run's 1000 ticks"):
        tables.simulate_ideal(motor3, 0.2, 1000, samples_per_step=300)


def test_reference_voltage_closed_form_and_its_cached_array():
    """v_ref = 190·sin(2π·50·k·h): 0 at k = 0, the peak at a quarter period (k = 500), −190 at
    three quarters; reference_voltages is that per k, read-only, cached; its view copy is writable."""
    assert tables.reference_voltage(0) == 0.0
    assert tables.reference_voltage(500) == pytest.approx(190.0, rel=1e-15)
    assert tables.reference_voltage(1500) == pytest.approx(-190.0, rel=1e-15)
    assert tables.reference_voltage(1, h=0.005) == pytest.approx(190.0, rel=1e-15)
    v = tables.reference_voltages(2001)
    assert v.shape == (2001,) and not v.flags.writeable and tables.reference_voltages(2001) is v
    assert v[500] == tables.reference_voltage(500) and v[1999] == tables.reference_voltage(1999)
    assert tables.reference_voltages(3, 0.005)[1] == pytest.approx(190.0, rel=1e-15)
    w = tables._reference_for_views(2001)
    assert w.flags.writeable and np.array_equal(w, v) and w is not v and tables._reference_for_views(2001) is w
    assert tables._blocks(12, 4) == 3 and tables._blocks(12, 12) == 1


def test_run_arrays_are_reused_per_task_until_cleared():
    tables.clear_run_arrays()
    a = tables._run_arrays(("x", 1), 5, 2)
    assert len(a) == 2 and all(x.shape == (5,) for x in a)
    assert tables._run_arrays(("x", 1), 5, 2) is a and tables._run_arrays(("x", 1), 6, 2) is not a
    tables.clear_run_arrays()
    assert tables._run_arrays(("x", 1), 5, 2) is not a
    tables.clear_run_arrays()


def test_table_csvs_of_hand_made_results(tmp_path):
    """write_table1_csv / write_table2_csv: one row per cell, the design slip empty for DELSIG,
    the paper's value and our distance to it."""
    t1 = {"paper_convention": paper.PAPER_TABLE1 + 0.01, "physical": paper.PAPER_TABLE1 - 3.0}
    tables.write_table1_csv(tmp_path / "t1.csv", t1)
    rows = list(csv.reader(open(tmp_path / "t1.csv", newline="")))
    assert rows[0] == ["row", "design", "design_slip", "eval_slip", "snr_paper_convention_db", "snr_physical_db",
                       "paper_db", "diff_db"]
    assert len(rows) == 13
    assert rows[1] == ["1", "delsig", "", "0.043", "24.7300", "21.7200", "24.72", "+0.0100"]
    assert rows[12] == ["4", "motor_fir_0.6", "0.6", "0.6", "39.6800", "36.6700", "39.67", "+0.0100"]
    snr = paper.PAPER_TABLE2 - 0.125
    t2 = {"snr": snr, "status": {c: {"overload": c == (1, 2)} for c in CELLS}, "cell_s": {c: 1.234 for c in CELLS}}
    tables.write_table2_csv(tmp_path / "t2.csv", t2)
    rows = list(csv.reader(open(tmp_path / "t2.csv", newline="")))
    assert rows[0] == ["row", "design", "design_slip", "slip", "snr_db", "paper_db", "diff_db", "overload", "wall_s"]
    assert rows[1] == ["1", "delsig", "", "0.043", "25.7450", "25.87", "-0.1250", "0", "1.23"]
    assert rows[6] == ["2", "motor_fir_0.043", "0.043", "0.6", "35.2650", "35.39", "-0.1250", "1", "1.23"]
    assert len(rows) == 13


def test_coupling_step_boundaries_closed_forms():
    """Steps of k ticks: t_m = m·k/fs up to the first point ≥ the run's end (1.2 s: 120 001 points
    at one tick, 80 001 at 1.5, 36 365 at 3.3, the last 1.200012 s); the variable cycle
    1, 2.5, 10, 3.3 ticks gives the cumulative points, from whole cycles."""
    t = coupling.step_boundaries(1.0)
    assert len(t) == 120_001 and t[1] == 1e-5 and t[-1] == pytest.approx(1.2, abs=1e-15)
    t = coupling.step_boundaries(1.5)
    assert len(t) == 80_001 and t[-1] == pytest.approx(1.2, abs=1e-15) and t[2] == 3e-5
    t = coupling.step_boundaries(3.3)
    assert len(t) == 36_365 and t[-1] == pytest.approx(36_364 * 3.3e-5, rel=1e-15) and t[-2] < 1.2
    assert list(coupling.step_boundaries(2, fs=1.0, seconds=5.0)) == [0.0, 2.0, 4.0, 6.0]
    assert list(coupling.step_boundaries("variable", fs=1.0, seconds=20.0)) == [0.0, 1.0, 3.5, 13.5, 16.8, 17.8, 20.3]
    assert list(coupling.step_boundaries("variable", fs=2.0, seconds=8.4)) == [0.0, 0.5, 1.75, 6.75, 8.4]
    t = coupling.step_boundaries("variable")
    assert t[-1] >= 1.2 > t[-2] and t[4] == pytest.approx(16.8e-5, rel=1e-15)


def test_coupling_weighted_snr_and_block_means_by_hand():
    """Steps [0, 1), [1, 3), [3, 4), skip 1: Σh·i_ref² = 2·1 + 1·4 = 6, Σh·e² = 2·0.25 + 1·1 = 1.5,
    SNR = 10·log10(4); the skip keeps a step starting within 1e-12 of it; block means drop a
    partial block."""
    t, i_ref, i = np.array([0.0, 1.0, 3.0, 4.0]), np.array([9.0, 1.0, 2.0]), np.array([0.0, 1.5, 1.0])
    assert coupling.weighted_snr_db(i, i_ref, t, skip=1.0) == pytest.approx(10 * math.log10(4.0), abs=1e-12)
    assert coupling.weighted_snr_db(i, i_ref, t - 5e-13, skip=1.0) == pytest.approx(10 * math.log10(4.0), abs=1e-12)
    tt = np.array([0.0, 0.1, paper.SKIP, 0.3])   # the default skip: 0.2 s
    assert coupling.weighted_snr_db(i, i_ref, tt) == pytest.approx(10 * math.log10(4.0), abs=1e-9)
    np.testing.assert_array_equal(coupling.block_mean(np.arange(1.0, 8.0), 3), [2.0, 5.0])
    np.testing.assert_array_equal(coupling.block_mean(np.arange(6.0), 2), [0.5, 2.5, 4.5])


def test_coupling_csv_of_hand_made_results(tmp_path):
    o = {"snr_db": 30.1234567, "switching_rate": 5e4, "y_peak": 0.75, "overload": False}
    c = {"steps": {("delsig", 0.2, 1.5): o}, "blocks": {("delsig", 0.2, 10): {**o, "overload": True}},
         "orderings": {("motor_fir_0.6", 0.6, "jacobi"): o}}
    coupling.write_csv(tmp_path / "c.csv", c)
    assert (tmp_path / "c.csv").read_text().splitlines() == [
        "study,ntf,slip,coupling,snr_db,switching_rate_hz,y_peak,overload",
        "step,delsig,0.2,h_fs=1.5,30.123457,50000.000,0.750000,0",
        "block,delsig,0.2,samples_per_step=10,30.123457,50000.000,0.750000,1",
        "ordering,motor_fir_0.6,0.6,jacobi,30.123457,50000.000,0.750000,0"]
    del c["blocks"]
    coupling.write_csv(tmp_path / "c.csv", c)
    assert len((tmp_path / "c.csv").read_text().splitlines()) == 3


def _recorded_coupling():
    """results/coupling.csv (scripts/reproduce's record): {(study, ntf, slip, coupling): row};
    the test is skipped where scripts/reproduce has not run (a clean clone, CI)."""
    path = ROOT / "results" / "coupling.csv"
    if not path.exists():
        pytest.skip(f"{path.relative_to(ROOT)} missing: run scripts/reproduce")
    with open(path, newline="") as fh:
        return {(r["study"], r["ntf"], float(r["slip"]), r["coupling"]): r for r in csv.DictReader(fh)}


def _independent_fir_cell(independent_modulator, k=None):
    """The FIR σd = 0.6 cell at σ = 0.6 from the bitstream through the exact ZOH step average of
    eq. (2): the SNR, or with k the SNR of the currents' means over blocks of k ticks."""
    v_ref = ref.reference_voltage()
    v, _ = independent_modulator.bitstream(ref.DESIGNS["motor_fir_0.6"], v_ref)
    g = ref.zoh_average_impulse_response(0.6)
    i, i_ref = ref.zero_state_response(g, v), ref.zero_state_response(g, v_ref)
    if k is None:
        return paper.snr_db(i, i_ref)
    return {b: paper.snr_db(coupling.block_mean(i, b), coupling.block_mean(i_ref, b), paper.K_START // b) for b in k}


def test_coupling_one_tick_and_block_rows_equal_the_independent_cell(independent_modulator):
    """At h = 1/fs the general-step loop (motor fed v_out_avg) and the FMI 3.0 block rows (10 and
    100 ticks per step) give the Table II cell of the independent ZOH model; the one-tick run's
    block SNRs are those of the model's currents averaged over 2, 3 and 10 ticks."""
    want = _independent_fir_cell(independent_modulator)
    one = coupling.run_steps("motor_fir_0.6", 0.6, 1.0)
    assert one["snr_db"] == pytest.approx(want, abs=1e-9) and one["steps"] == 120_000
    blocks = _independent_fir_cell(independent_modulator, (2, 3, 10))
    assert set(one["block_snr_db"]) == {2, 3, 10}
    for b, x in blocks.items():
        assert one["block_snr_db"][b] == pytest.approx(x, abs=1e-9), b
    assert not one["overload"]
    for n in (10, 100):
        out = coupling.run_blocks("motor_fir_0.6", 0.6, n)
        assert out["snr_db"] == pytest.approx(want, abs=1e-9), n
        assert (out["y_peak"], out["switching_rate"]) == pytest.approx((one["y_peak"], one["switching_rate"]), rel=1e-12)


@pytest.mark.parametrize("coupling_name", ["h_fs=10.0", "h_fs=variable", "jacobi", "gauss_seidel_source_first"])
def test_coupling_rows_are_the_recorded_ones(coupling_name):
    """Steps of 10 ticks and the variable cycle (motor fed v_out_avg), the two orderings with the
    source FMU: the FIR σd = 0.6 cell at σ = 0.6 as results/coupling.csv recorded it (6 decimals;
    an FIR cell does not move with last-bit inputs)."""
    study = "ordering" if coupling_name in coupling.ORDERINGS else "step"
    rec = _recorded_coupling()[(study, "motor_fir_0.6", 0.6, coupling_name)]
    ticks = {"h_fs=10.0": 10.0, "h_fs=variable": "variable"}.get(coupling_name)
    if study == "step":
        out = coupling.run_steps("motor_fir_0.6", 0.6, ticks)
    else:
        out = coupling.run_ordering("motor_fir_0.6", 0.6, coupling_name)
    assert out["snr_db"] == pytest.approx(float(rec["snr_db"]), abs=1e-6)
    assert out["switching_rate"] == pytest.approx(float(rec["switching_rate_hz"]), abs=1e-3)
    assert out["y_peak"] == pytest.approx(float(rec["y_peak"]), abs=1e-6)
    assert out["overload"] == bool(int(rec["overload"]))
    if study == "step":
        assert out["steps"] == len(coupling.step_boundaries(ticks)) - 1
        assert "block_snr_db" not in out


def test_a_miniature_coupling_study_is_its_rows_computed_one_by_one(monkeypatch, tmp_path, capsys):
    """coupling_study over one step cell, one block length and one ordering cell (runs of 0.21 s
    where the study sets the length): its rows are run_steps / run_blocks / run_ordering of
    the same cells, and write_csv writes them."""
    monkeypatch.setattr(coupling, "SECONDS", 0.21)
    monkeypatch.setattr(coupling, "STEP_CELLS", (("motor_fir_0.6", 0.6),))
    monkeypatch.setattr(coupling, "STEP_TICKS", (10.0,))
    monkeypatch.setattr(coupling, "BLOCK_TICKS", (100,))
    monkeypatch.setattr(coupling, "DESIGNS", paper.DESIGNS[3:])
    monkeypatch.setattr(coupling, "SLIPS", (0.2,))
    monkeypatch.setattr(coupling, "ORDERINGS", ("jacobi",))
    dist = tmp_path / "dist"                         # the FMUs of `dist`: links to the built ones
    (dist / "fmi3").mkdir(parents=True)
    for name in ("DeltaSigmaModulator", "InductionMotor", "ThreePhaseSource"):
        for sub in ("", "fmi3"):
            (dist / sub / f"{name}.fmu").symlink_to(ROOT / "dist" / sub / f"{name}.fmu")
    saved = dict(coupling.PATHS)
    try:
        c = coupling.coupling_study(dist, processes=1)  # progress on stderr by default
        assert sorted(coupling.PATHS) == sorted([*saved, "source_fmi3"])
        assert all(str(v).startswith(str(dist)) for v in coupling.PATHS.values())
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 3 and all(f"[coupling {k:2d}/3]" in line for k, line in enumerate(lines, 1))
        snr = {line.split("] ")[1].split(" σ=")[0]: float(line.split(": ")[-1][:-3]) for line in lines}
        assert snr["blocks motor_fir_0.6"] == round(c["blocks"][("motor_fir_0.6", 0.6, 100)]["snr_db"], 2)
        want = {"steps": {("motor_fir_0.6", 0.6, 10.0): coupling.run_steps("motor_fir_0.6", 0.6, 10.0)},
                "blocks": {("motor_fir_0.6", 0.6, 100): coupling.run_blocks("motor_fir_0.6", 0.6, 100)},
                "orderings": {("motor_fir_0.6", 0.2, "jacobi"): coupling.run_ordering("motor_fir_0.6", 0.2, "jacobi")}}
        assert c == want
        for kind, key, slip, x in (("steps", "motor_fir_0.6", 0.6, 10.0), ("blocks", "motor_fir_0.6", 0.6, 100),
                                   ("orderings", "motor_fir_0.6", 0.2, "jacobi")):
            assert coupling._task((kind, key, slip, x)) == ((kind, key, slip, x), want[kind][(key, slip, x)])
        assert coupling.coupling_study(processes=1, progress=False, blocks=False)["blocks"] == {}
    finally:
        coupling.PATHS.clear()
        coupling.PATHS.update(saved)
    coupling.write_csv(tmp_path / "c.csv", c)
    assert len((tmp_path / "c.csv").read_text().splitlines()) == 4
    o = c["steps"][("motor_fir_0.6", 0.6, 10.0)]
    c["steps"] = {("motor_fir_0.6", 0.6, x): o for x in ("variable", 10.0, 1.5)}   # float and str ticks
    coupling.write_csv(tmp_path / "c.csv", c)
    rows = (tmp_path / "c.csv").read_text().splitlines()
    assert [r.split(",")[3] for r in rows[1:4]] == ["h_fs=variable", "h_fs=1.5", "h_fs=10.0"]   # sorted as text


def test_table1_in_both_conventions_with_its_ntfs(modulator_fmu, independent_modulator):
    """tables.table1 called here (the session fixture's calls count for its first test only): the
    physical SNR is the paper-convention one minus 10·log10(2) (the factor 2 the paper's noise
    integral dropped), each design's NTF is the FMU's `ntf` (zeros and poles of an order-4 or
    FIR-8 design), its peak gain the H∞ bound 1.5; predict returns the FMU's values by name."""
    t = tables.table1(modulator_fmu)
    np.testing.assert_allclose(t["physical"], t["paper_convention"] - paper.PAPER_CONVENTION_OFFSET_DB, atol=1e-9)
    assert paper.PAPER_CONVENTION_OFFSET_DB == pytest.approx(3.0103, abs=1e-4)
    assert list(t["ntf"]) == [d[0] for d in paper.DESIGNS] and set(t["peak_gain"]) == set(t["ntf"])
    assert all(p == pytest.approx(1.5, abs=1e-6) for p in t["peak_gain"].values())
    for key, ntf in t["ntf"].items():
        want = independent_modulator.calculated({**ref.DESIGNS[key], "eval_slip": 0.6})["ntf"]
        assert ntf == want, key
    p = tables.predict(modulator_fmu, {"ntf_design": "motor_fir", "design_slip": 0.2}, 0.6)
    fmu = independent_modulator.calculated({"ntf_design": "motor_fir", "design_slip": 0.2, "eval_slip": 0.6})
    assert p["ntf"] == fmu["ntf"] and p["noise_gain"] == fmu["noise_gain"]
    assert (p["predicted_snr_db"], p["predicted_snr_paper_db"]) == (fmu["predicted_snr_db"], fmu["predicted_snr_paper_db"])
    assert p["predicted_snr_paper_db"] == t["paper_convention"][2, 2] and p["ntf_peak_gain"] == t["peak_gain"]["motor_fir_0.2"]


# --- the co-simulation loops on stand-in FMUs: the master's order and its error labels ----------
class _StandIn:
    """A stand-in FMU (raw FMI 2.0 calls and FMI 3.0 block calls on ctypes buffers): `step(self,
    t, h)` computes its outputs; doSteps are recorded; `fail_at` t raises fmpy's FMICallException."""

    def __init__(self, step, fail_at=None):
        self.component, self.vals, self.steps, self.step, self.fail_at = None, {}, [], step, fail_at

    def fmi2SetReal(self, c, vr, n, buf):
        for k in range(n):
            self.vals[vr[k]] = [buf[k]]

    def fmi2GetReal(self, c, vr, n, buf):
        for k in range(n):
            buf[k] = self.vals[vr[k]][0]

    def fmi3SetFloat64(self, c, vr, nvr, buf, nv):
        m = nv // nvr
        for k in range(nvr):
            self.vals[vr[k]] = [buf[k * m + j] for j in range(m)]

    def fmi3GetFloat64(self, c, vr, nvr, buf, nv):
        m = nv // nvr
        for k in range(nvr):
            for j in range(m):
                buf[k * m + j] = self.vals[vr[k]][j]

    def fmi2DoStep(self, c, t, h, flag):
        self.doStep(t, h)

    def doStep(self, t, h):
        from fmpy.fmi1 import FMICallException
        if self.fail_at is not None and t >= self.fail_at:
            raise FMICallException("doStep", 3)
        self.steps.append((t, h))
        self.step(self, t, h)


def _sign_modulator(fmu, t, h):      # v_out: the sign of each v_ref value, ±1
    fmu.vals[1] = [1.0 if v >= 0 else -1.0 for v in fmu.vals[0]]


def _integrator(fmu, t, h):          # i: the running integral of v over each tick, at its end
    state = fmu.vals.get(1, [0.0])[-1]
    out = []
    for v in fmu.vals[0]:
        state += v * h / len(fmu.vals[0])
        out.append(state)
    fmu.vals[1] = out


def _files(fmi3):
    from types import SimpleNamespace
    suffix = "_block" if fmi3 else ""
    return (SimpleNamespace(fmi3=fmi3, vr={"v_ref" + suffix: 0, ("v_out_block" if fmi3 else "v_out"): 1}),
            SimpleNamespace(fmi3=fmi3, vr={"v_a" + suffix: 0, ("i_a_block" if fmi3 else "i_a_avg"): 1}))


def test_loops_are_gauss_seidel_on_stand_in_fmus():
    """fed_loop / fed_block_loop_many on a sign modulator and integrating motors: each step (tick
    k at t = k·h) sets v_ref(t_k), steps the modulator, feeds its level of the same step to the
    motors, so v = sign(v_ref) and i = h·cumsum(v); ideal_loop / ideal_block_loop integrate
    v_ref itself; blocks of 5 ticks give the same per-tick values."""
    n, h = 40, 1e-3
    v_ref = tables.reference_voltages(n, h)
    mod_file, motor_file = _files(False)
    mod, fed = _StandIn(_sign_modulator), _StandIn(_integrator)
    i, v = tables.fed_loop(mod, mod_file, fed, motor_file, n, h)
    np.testing.assert_array_equal(v, np.where(v_ref >= 0, 1.0, -1.0))
    np.testing.assert_allclose(i, h * np.cumsum(v), rtol=1e-12)
    assert mod.steps == fed.steps == [(k * h, h) for k in range(n)]
    ideal = _StandIn(_integrator)
    np.testing.assert_allclose(tables.ideal_loop(ideal, motor_file, n, h), h * np.cumsum(v_ref), rtol=1e-12, atol=1e-12)
    assert ideal.steps == [(k * h, h) for k in range(n)]
    mod3, motor3 = _files(True)
    m3, feds = _StandIn(_sign_modulator), [_StandIn(_integrator), _StandIn(_integrator)]
    (c0, c1), levels = tables.fed_block_loop_many(m3, mod3, feds, motor3, n, 5, h)
    np.testing.assert_array_equal(levels, v)
    np.testing.assert_allclose(c0, i, rtol=1e-12)
    np.testing.assert_array_equal(c0, c1)
    assert m3.steps == feds[1].steps and [t for t, _ in m3.steps] == pytest.approx([5 * b * h for b in range(8)])
    assert all(x == pytest.approx(5 * h) for _, x in m3.steps)
    c, lv = tables.fed_block_loop(_StandIn(_sign_modulator), mod3, _StandIn(_integrator), motor3, n, 5, h)
    np.testing.assert_array_equal(c, c0)
    np.testing.assert_array_equal(lv, levels)
    out = [np.zeros(n) for _ in range(3)]
    got = tables.fed_block_loop_many(_StandIn(_sign_modulator), mod3, feds[:2], motor3, n, 5, h, out=out)
    assert got[0][0] is out[0] and got[1] is out[2]
    ib = tables.ideal_block_loop(_StandIn(_integrator), motor3, n, 5, h)
    np.testing.assert_allclose(ib, h * np.cumsum(v_ref), rtol=1e-12, atol=1e-12)
    into = np.zeros(n)
    assert tables.ideal_block_loop(_StandIn(_integrator), motor3, n, 5, h, out=into) is into


@pytest.mark.parametrize("who", ["modulator", "fed motor"])
def test_a_failing_fmi_call_names_its_instance(who):
    """An FMI call that fails raises fmpy's FMICallException with `.instance` naming the
    modulator or the fed motor, one tick per step and in blocks."""
    from fmpy.fmi1 import FMICallException
    n, h = 20, 1e-3
    for fmi3 in (False, True):
        mod_file, motor_file = _files(fmi3)
        mod = _StandIn(_sign_modulator, fail_at=5 * h if who == "modulator" else None)
        fed = _StandIn(_integrator, fail_at=5 * h if who == "fed motor" else None)
        with pytest.raises(FMICallException) as exc:
            if fmi3:
                tables.fed_block_loop_many(mod, mod_file, [fed], motor_file, n, 5, h)
            else:
                tables.fed_loop(mod, mod_file, fed, motor_file, n, h)
        assert exc.value.instance == who


def test_a_motor_that_refuses_its_slip_fails_the_cell_and_frees_the_modulator(modulator_fmu, motor_fmu):
    """σ = 0 is outside the motor's range: its initialization fails with fmpy's FMICallException
    (not another error from the clean-up), and the modulator instance goes back to the pool, so
    the next cell runs and gives the same values as a first run."""
    from fmpy.fmi1 import FMICallException
    i0, v0, st0 = tables.simulate_fed(modulator_fmu, motor_fmu, {"ntf_design": "delsig"}, 0.2, 500)
    with pytest.raises(FMICallException):
        tables.simulate_fed(modulator_fmu, motor_fmu, {"ntf_design": "delsig"}, 0.0, 500)
    i1, v1, st1 = tables.simulate_fed(modulator_fmu, motor_fmu, {"ntf_design": "delsig"}, 0.2, 500)
    assert np.array_equal(i0, i1) and np.array_equal(v0, v1) and st0 == st1


def test_short_table_ii_in_two_processes_is_the_same_run(short_table_ii, modulator_fmu, motor_fmu, capsys):
    """The same short run on a pool of 2 processes (the default): the same cells bit for bit;
    per-cell and per-reference wall times are durations within the run's; one progress line
    per task on stderr, the last with nothing remaining."""
    t0 = time.perf_counter()
    t = tables.table2(modulator_fmu, motor_fmu, n_steps=SHORT_STEPS, keep_traces=((2, 1),))
    assert 0 < t["wall_s"] <= time.perf_counter() - t0
    assert np.array_equal(t["snr"], short_table_ii["snr"]) and t["processes"] == 2
    tr = t["traces"][2, 1]
    assert set(t["traces"]) == {(2, 1)} and paper.snr_db(tr["i"], tr["i_ref"]) == t["snr"][2, 1]
    for times in (t["cell_s"], t["ideal_s"], short_table_ii["cell_s"], short_table_ii["ideal_s"]):
        assert all(0 < x <= t["wall_s"] + short_table_ii["wall_s"] for x in times.values())
    assert sum(short_table_ii["cell_s"].values()) + sum(short_table_ii["ideal_s"].values()) <= short_table_ii["wall_s"]
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 15 and all(f"[Table II {k:2d}/15]" in line for k, line in enumerate(lines, 1))
    assert sum("ideal reference motor, σ=" in line for line in lines) == 3 and lines[-1].endswith("remaining ~   0 s")
    assert "motor_fir_0.6 @ σ=0.6" in "".join(lines)
