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
