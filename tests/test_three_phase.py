"""The three-phase study's building blocks through the FMUs, in short runs: the floating
neutral, the band zero's exact fundamental, a Table III cell pinned and reproducible."""
import math
import shutil
import time

import numpy as np
import pytest

from drive_study import fmu
from drive_study import three_phase as tp
from drive_study.legs import ThreeLegs
from drive_study.paper import H, snr_db


def test_three_phase_currents_sum_to_zero_with_a_floating_neutral(motor_fmu, modulator_fmu):
    """The nonlinear motor projects the legs with the power-invariant Clarke transform, so the
    zero sequence of the bitstreams (large: three binary legs) carries no current."""
    legs = ThreeLegs(modulator_fmu, {"ntf_design": "motor_fir", "design_slip": 0.2}, H)
    f = fmu.open_fmu(motor_fmu)
    m = f.instantiate("m", {"model": "nonlinear", "start_voltage": tp.V_PEAK, "load_torque": 1.366})
    u = tp.commands(2000)
    worst, peak = 0.0, 0.0
    try:
        for k in range(2000):
            v = legs.step(k * H, u[k])
            m.setReal([f.vr["v_a"], f.vr["v_b"], f.vr["v_c"]], v)
            m.doStep(k * H, H)
            i = m.getReal([f.vr["i_a"], f.vr["i_b"], f.vr["i_c"]])
            worst, peak = max(worst, abs(sum(i))), max(peak, max(abs(x) for x in i))
    finally:
        legs.close()
        fmu.close(m)
    assert worst < 1e-12 * peak, (worst, peak)


def test_the_band_zero_carries_the_exact_fundamental_and_a_plain_fir_does_not():
    assert tp.legs_fundamental_gain({"ntf_design": "motor_fir", "design_slip": 0.2, "fir_band_zero": True}) == pytest.approx(1.0, abs=1e-5)
    assert tp.legs_fundamental_gain({"ntf_design": "motor_fir", "design_slip": 0.2}) > 1.004
    assert tp.legs_fundamental_gain({"ntf_design": "delsig"}) == pytest.approx(1.0, abs=1e-5)


CELL = {"ntf_design": "motor_fir", "design_slip": 0.2}
N, K0 = 20_000, 5_000  # 0.2 s, SNR over [0.05, 0.2) s


def _cell():
    run = tp.run_drive(CELL, tp._constant(5.08), N)
    ref_i, _ = tp.run_reference(tp._constant(5.08), N)
    return snr_db(run["i"], ref_i, K0, N), snr_db(run["i"], ref_i, K0, N, remove_fundamental=True), run


def test_a_table3_cell_is_reproducible_and_pinned():
    """FIR σd = 0.2 at 5.08 N·m, 0.2 s: the same to 0.01 dB when run again, and at its recorded
    value (the drive is deterministic: a change here is a change of the model or the coupling)."""
    a, a_nf, run = _cell()
    b, b_nf, _ = _cell()
    assert abs(a - b) < 0.01 and abs(a_nf - b_nf) < 0.01
    assert a == pytest.approx(PINNED_SNR_DB, abs=0.01)
    assert a_nf == pytest.approx(PINNED_SNR_NO_FUNDAMENTAL_DB, abs=0.01)
    assert not run["overload"]


def test_windowed_snr_covers_the_run():
    i_ref = np.sin(np.arange(40_000) * 2 * math.pi * 50 * H)
    run = {"i": i_ref * 1.001}
    w = tp.windowed_snr(run, {"i": i_ref})
    assert len(w) == 7 and all(s == pytest.approx(60.0, abs=1e-6) for _, s in w)


PINNED_SNR_DB = 37.2450  # recorded 2026-12-15
PINNED_SNR_NO_FUNDAMENTAL_DB = 40.8136  # recorded 2026-12-15


def test_a_table3_cell_with_blocks_is_the_one_tick_cell():
    """FIR σd = 0.2 at 5.08 N·m over 0.2 s in steps of 1000 ticks (FMI 3.0 block ports, three
    modulators and the nonlinear motor): the same currents, levels and slips per tick as one
    tick per step, so the same Table III figures."""
    from drive_study.fmu import fmu_file
    one = tp.run_drive(CELL, tp._constant(5.08), N)
    saved = dict(tp.PATHS)
    try:
        tp.PATHS.update(modulator=fmu_file("DeltaSigmaModulator", fmi3=True), motor=fmu_file("InductionMotor", fmi3=True))
        blk = tp.run_drive(CELL, tp._constant(5.08), N, block=1000)
        ref_blk, slip_blk = tp.run_reference(tp._constant(5.08), N, block=1000)
    finally:
        tp.PATHS.update(saved)
    ref_one, slip_one = tp.run_reference(tp._constant(5.08), N)
    for key in ("i", "v_a", "slip"):
        assert np.array_equal(one[key], blk[key]), key
    assert np.array_equal(ref_one, ref_blk) and np.array_equal(slip_one, slip_blk)
    assert one["fundamental_gain"] == blk["fundamental_gain"]
    # the same level changes; the rate divides by the end time, which the step sizes reach by
    # different roundings (k·h + h against k·h + 1000·h): the last bit may differ
    assert one["switching_rate"] == pytest.approx(blk["switching_rate"], rel=1e-14)
    assert one["overload"] == blk["overload"]


def test_band_zero_cost_is_the_same_through_either_fmi_version():
    """Table I with and without the band zero (the report's cost table) from the FMI 3.0
    modulator, which the block-step study uses, equals the FMI 2.0 one's."""
    from drive_study.fmu import fmu_file
    assert tp.band_zero_cost(fmu_file("DeltaSigmaModulator", fmi3=True)) == tp.band_zero_cost(fmu_file("DeltaSigmaModulator"))


# --- closed forms of the study's helpers and a miniature study (fast) --------------------------
PER = int(round(1.0 / (tp.FREQUENCY * H)))   # 2000 ticks per 50 Hz period


def test_leg_commands_are_a_balanced_192_v_set():
    """192·cos(ωt + 0, −120°, +120°): at t = 0 192, −96, −96; a quarter period on 0, ±166.3;
    the three sum to zero at every tick."""
    u = tp.commands(PER + 1)
    assert u.shape == (PER + 1, 3)
    np.testing.assert_allclose(u[0], [192.0, -96.0, -96.0], atol=1e-12)
    np.testing.assert_allclose(u[PER // 4], [0.0, 96.0 * math.sqrt(3), -96.0 * math.sqrt(3)], atol=1e-9)
    np.testing.assert_allclose(u[PER], u[0], atol=1e-9)
    assert np.max(np.abs(u.sum(axis=1))) < 1e-10


def test_fundamental_and_positive_sequence_of_exact_sinusoids():
    """A·cos(ωt + φ) + c over whole periods: the fit gives A·e^{jφ} whatever the mean; the
    positive sequence of the commands is 192 (phase 0), of a negative-sequence set 0."""
    t = np.arange(3 * PER) * H
    x = 2.5 * np.cos(2 * math.pi * 50 * t + 0.4) + 7.0
    assert tp.fundamental(x, 0, 3 * PER) == pytest.approx(2.5 * np.exp(0.4j), abs=1e-9)
    y = x.copy()
    y[:PER] = 100.0                         # outside [k0, k1)
    assert tp.fundamental(y, PER, 3 * PER) == pytest.approx(2.5 * np.exp(0.4j), abs=1e-9)
    assert tp.positive_sequence(tp.commands(2 * PER)) == pytest.approx(192.0, abs=1e-8)
    neg = tp.commands(2 * PER)[:, [0, 2, 1]]
    assert abs(tp.positive_sequence(neg)) < 1e-8
    assert tp.positive_sequence(0.5 * tp.commands(2 * PER)) == pytest.approx(96.0, abs=1e-8)


def test_load_profiles():
    assert tp.K_STEP == 100_000 and tp._constant(2.5)(123) == 2.5
    assert (tp._step_load(0), tp._step_load(tp.K_STEP - 1), tp._step_load(tp.K_STEP)) == (1.366, 1.366, 5.08)


def _tone(n, f, a):
    return a * np.sin(2 * math.pi * f * np.arange(n) * H)


def test_step_summary_of_hand_made_runs():
    """SNR before the step over [0.1 s, 1 s) and in the last 0.5 s (closed forms of whole-period
    tones: 40 dB and 20 dB, 20 dB also with the 50 Hz error removed), the re-designs and the time
    from the step to the first after it, their mean wall time, the slips at the end."""
    n = int(round(tp.STEP_SECONDS / H))
    i_ref = _tone(n, 50.0, 1.0)
    i = i_ref + np.where(np.arange(n) < tp.K_STEP, _tone(n, 150.0, 0.01), _tone(n, 250.0, 0.1))
    i[:10_000] += 5.0                                        # before 0.1 s: not counted
    late = n - 50_000
    i_nf = i.copy()
    i_nf[late:] += _tone(n, 50.0, 0.3)[late:]                # a 50 Hz error at the end
    slip = np.full(n, 0.1)
    slip[late:] = 0.3
    run = {"i": i_nf, "slip": slip, "redesigns": [(0.5, 0.1, 0.002), (1.02, 0.3, 0.004), (1.5, 0.31, 0.006)],
           "design_slip": np.linspace(0.2, 0.31, n), "overload": False}
    r = {"step_reference": {"i": i_ref, "slip": slip * 0.5}, "load_step": {k: run for k, *_ in tp.STRATEGIES}}
    out = tp.step_summary(r)
    assert list(out) == [k for k, *_ in tp.STRATEGIES]
    s = out["motor_fir_tracking"]
    assert s["label"] == "FIR tracking the slip"
    assert s["snr_before_db"] == pytest.approx(40.0, abs=1e-9)
    want_after = 10 * math.log10(0.5 / (0.1 ** 2 / 2 + 0.3 ** 2 / 2))
    assert s["snr_after_db"] == pytest.approx(want_after, abs=1e-9)
    assert s["snr_after_no_fundamental_db"] == pytest.approx(20.0, abs=1e-6)
    assert (s["slip_end"], s["slip_ref_end"]) == (pytest.approx(0.3), pytest.approx(0.15))
    assert s["redesigns"] == 3 and s["first_redesign_after_step_s"] == pytest.approx(0.02, abs=1e-12)
    assert s["design_wall_ms"] == pytest.approx(4.0, rel=1e-12) and s["design_slip_end"] == 0.31
    assert s["overload"] is False
    run2 = {**run, "redesigns": [(0.5, 0.1, 0.002)]}
    r["load_step"]["delsig"] = run2
    d = tp.step_summary(r)["delsig"]
    assert d["first_redesign_after_step_s"] is None and d["design_wall_ms"] == pytest.approx(2.0)
    r["load_step"]["delsig"] = {**run, "redesigns": []}
    d = tp.step_summary(r)["delsig"]
    assert d["design_wall_ms"] is None and d["redesigns"] == 0


def test_table3_and_load_step_csvs_of_hand_made_results(tmp_path):
    cell = {"snr_db": 30.0, "snr_no_fundamental_db": 31.5, "fundamental_error_pct": -0.25, "slip": 0.05,
            "slip_ref": 0.04, "switching_rate": 12345.67, "overload": True}
    r = {"table3": {(k, load): cell for k, *_ in tp.ROWS for load in tp.LOADS},
         "sigma_ref": {load: 0.01 * (j + 1) for j, load in enumerate(tp.LOADS)}}
    tp.write_table3_csv(tmp_path / "t3.csv", r)
    lines = (tmp_path / "t3.csv").read_text().splitlines()
    assert lines[0] == ("row,design,load_nm,sigma_ref,snr_db,snr_no_fundamental_db,fundamental_error_pct,slip,"
                        "slip_ref,switching_rate_hz,overload")
    assert len(lines) == 1 + len(tp.ROWS) * len(tp.LOADS)
    assert lines[1] == "1,delsig,0.0,0.010000,30.0000,31.5000,-0.2500,0.05000,0.04000,12345.7,1"
    assert lines[-1] == "9,motor_fir_matched_bz,5.08,0.030000,30.0000,31.5000,-0.2500,0.05000,0.04000,12345.7,1"
    n = 20_000                                   # windows of 0.1 s, half-overlapping: 3
    i_ref = _tone(n, 50.0, 1.0)
    slip = np.linspace(0.0, 1.0, n)
    runs = {k: {"i": i_ref * (1 + 0.01 * (j + 1)), "slip": slip * (j + 2), "design_slip": slip + j}
            for j, (k, *_) in enumerate(tp.STRATEGIES)}
    tp.write_load_step_csv(tmp_path / "ls.csv", {"step_reference": {"i": i_ref, "slip": slip}, "load_step": runs})
    lines = (tmp_path / "ls.csv").read_text().splitlines()
    keys = [k for k, *_ in tp.STRATEGIES]
    assert lines[0].split(",") == (["t_s"] + [f"snr_{k}_db" for k in keys] + ["slip_ref"] + [f"slip_{k}" for k in keys]
                                   + [f"design_slip_{k}" for k in keys])
    assert len(lines) == 4
    row = lines[2].split(",")                    # centre 0.1 s: tick 10 000
    assert row[0] == "0.100"
    want = [20 * math.log10(100 / (j + 1)) for j in range(5)]   # errors of 1 … 5 % of the reference
    assert [float(x) for x in row[1:6]] == pytest.approx(want, abs=1e-4)
    assert float(row[6]) == pytest.approx(slip[10_000], abs=1e-5)
    assert float(row[7]) == pytest.approx(2 * slip[10_000], abs=1e-5) and float(row[12]) == pytest.approx(slip[10_000], abs=1e-5)
    assert float(lines[3].split(",")[11]) == pytest.approx(6 * slip[15_000], abs=1e-5)


def test_reference_slip_grows_with_the_load():
    s0, s1, s2 = (tp.reference_slip(load) for load in tp.LOADS)
    assert 0.0 <= s0 < s1 < s2 < 1.0


def test_a_miniature_study_is_its_cells_computed_one_by_one(monkeypatch, capsys):
    """study_three_phase over two rows (one at the reference's own slip), one load and two
    load-step strategies (one tracking), shortened (30 ms, window from 10 ms): each figure of its
    Table III equals run_drive / run_reference / snr_db / fundamental computed here."""
    rows, strategies = (tp.ROWS[1], tp.ROWS[7]), (tp.STRATEGIES[0], tp.STRATEGIES[2])
    monkeypatch.setattr(tp, "RUN_SECONDS", 0.03)
    monkeypatch.setattr(tp, "STEP_SECONDS", 0.02)
    monkeypatch.setattr(tp, "SKIP", 0.01)
    monkeypatch.setattr(tp, "LOADS", (1.366,))
    monkeypatch.setattr(tp, "ROWS", rows)
    monkeypatch.setattr(tp, "STRATEGIES", strategies)
    r = tp.study_three_phase(processes=1)                   # progress on stderr by default
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 6 and all(f"[three-phase {k:2d}/6]" in line for k, line in enumerate(lines, 1))
    assert sorted(line.split("] ")[1].split(":")[0] for line in lines) == sorted(
        ["reference reference Λ=1.366", "cell motor_fir_0.043 Λ=1.366", "cell motor_fir_matched Λ=1.366",
         "step_reference reference Λ=None", "step delsig Λ=None", "step motor_fir_tracking Λ=None"])
    n, k0 = 3000, 1000
    sigma = tp.reference_slip(1.366)
    assert r["sigma_ref"] == {1.366: sigma} and r["samples_per_step"] is None and r["wall_s"] > 0
    ref_i, ref_s = tp.run_reference(tp._constant(1.366), n)
    for key, params in (("motor_fir_0.043", rows[0][2]), ("motor_fir_matched", {**tp.FIR, "design_slip": sigma})):
        run = tp.run_drive(params, tp._constant(1.366), n)
        c = r["table3"][(key, 1.366)]
        assert c["snr_db"] == snr_db(run["i"], ref_i, k0, n)
        assert c["snr_no_fundamental_db"] == snr_db(run["i"], ref_i, k0, n, remove_fundamental=True)
        cmd = tp.commands(n)[:, 0]
        want = 100.0 * (abs(tp.fundamental(run["v_a"], k0, n)) / abs(tp.fundamental(cmd, k0, n)) - 1.0)
        assert c["fundamental_error_pct"] == pytest.approx(want, abs=1e-12)
        assert c["slip"] == float(np.mean(run["slip"][k0:])) and c["slip_ref"] == float(np.mean(ref_s[k0:]))
        assert (c["switching_rate"], c["overload"]) == (run["switching_rate"], run["overload"])
    assert set(r["load_step"]) == {"delsig", "motor_fir_tracking"}
    ref_step, _ = tp.run_reference(tp._step_load, 2000)
    assert np.array_equal(r["step_reference"]["i"], ref_step)
    tracked = tp.run_drive(strategies[1][2], tp._step_load, 2000, tracking=True)
    assert np.array_equal(r["load_step"]["motor_fir_tracking"]["i"], tracked["i"])
    # the pool's unit of work, called here: each kind is its run
    key, out = tp._task(("cell", "motor_fir_0.043", 1.366, rows[0][2], None))
    assert key == ("cell", "motor_fir_0.043", 1.366) and out["wall_s"] > 0
    assert np.array_equal(out["i"], tp.run_drive(rows[0][2], tp._constant(1.366), n)["i"])
    _, out = tp._task(("reference", "reference", 1.366, None, None))
    assert np.array_equal(out["i"], ref_i) and np.array_equal(out["slip"], ref_s)
    _, out = tp._task(("step_reference", "reference", None, None, None))
    assert np.array_equal(out["i"], ref_step) and np.array_equal(out["slip"], tp.run_reference(tp._step_load, 2000)[1])
    far = {**tp.FIR, "design_slip": 0.6}                    # far from the slip: re-designs at once
    _, out = tp._task(("step", "motor_fir_tracking", None, far, None))
    assert out["redesigns"] and np.array_equal(out["i"], tp.run_drive(far, tp._step_load, 2000, tracking=True)["i"])
    _, out = tp._task(("step", "motor_fir_tracking", None, strategies[1][2], None))
    assert np.array_equal(out["i"], tracked["i"])
    _, out = tp._task(("step", "delsig", None, tp.DELSIG, None))
    assert out["redesigns"] == [] and np.array_equal(out["i"], r["load_step"]["delsig"]["i"])
    got = r["load_step"]["motor_fir_tracking"]
    assert [x[:2] for x in got["redesigns"]] == [x[:2] for x in tracked["redesigns"]]
    assert np.array_equal(got["design_slip"], tracked["design_slip"])


def _miniature(monkeypatch, rows, strategies, loads=(1.366,)):
    """The miniature study of the test above (30 ms, window from 10 ms, a 20 ms load step); the
    paths the study sets are restored after the test."""
    short = {"RUN_SECONDS": 0.03, "STEP_SECONDS": 0.02, "SKIP": 0.01, "LOADS": loads, "ROWS": rows, "STRATEGIES": strategies}
    for name, value in short.items():
        monkeypatch.setattr(tp, name, value)
    monkeypatch.setattr(tp, "PATHS", dict(tp.PATHS))


def test_a_study_runs_the_fmus_of_its_dist_directory(tmp_path, monkeypatch):
    """study_three_phase(dist=d) with d a directory of the test's own holding copies of the two
    FMUs: every FMU file it opens, in this process and in the pool's (logged to a file across the
    fork), is one of d's, and both are; its wall_s lies between 0 and the wall time measured
    around the call. At 0 N·m (σ_ref = 0.131, far from the FMU's default design slip 0.2) the
    matched row's cell is that of run_drive at σd = σ_ref, which differs from the one at 0.2."""
    d = tmp_path / "elsewhere"
    d.mkdir()
    for name in ("DeltaSigmaModulator", "InductionMotor"):
        shutil.copy(fmu.fmu_file(name), d / f"{name}.fmu")
    opened, init = tmp_path / "opened.txt", fmu.FmuFile.__init__

    def logged_init(self, path):
        with open(opened, "a") as f:
            f.write(f"{path}\n")
        init(self, path)

    monkeypatch.setattr(fmu.FmuFile, "__init__", logged_init)
    _miniature(monkeypatch, (tp.ROWS[7],), (tp.STRATEGIES[0],), loads=(0.0,))
    t = time.perf_counter()
    r = tp.study_three_phase(dist=d, processes=1, progress=False)
    wall = time.perf_counter() - t
    assert set(opened.read_text().splitlines()) == {str(d / "DeltaSigmaModulator.fmu"), str(d / "InductionMotor.fmu")}
    assert 0 < r["wall_s"] <= wall
    n, k0 = 3000, 1000
    sigma = tp.reference_slip(0.0)
    assert r["sigma_ref"] == {0.0: sigma} and abs(sigma - 0.2) > 0.05
    ref_i, _ = tp.run_reference(tp._constant(0.0), n)
    matched = tp.run_drive({**tp.FIR, "design_slip": sigma}, tp._constant(0.0), n)
    c = r["table3"][("motor_fir_matched", 0.0)]
    assert c["snr_db"] == snr_db(matched["i"], ref_i, k0, n) and c["switching_rate"] == matched["switching_rate"]
    assert c["snr_db"] != snr_db(tp.run_drive(tp.FIR, tp._constant(0.0), n)["i"], ref_i, k0, n)


def test_a_block_step_study_runs_the_fmi3_fmus_in_blocks(monkeypatch):
    """samples_per_step = 500: every run of the study (the references, the cells, the load-step
    strategies) steps dist/fmi3's FMUs in blocks of 500 ticks: its figures are those of the
    one-tick runs through the FMI 2.0 FMUs (block runs are those bit for bit), and a tracking
    master far from the slip (σd = 0.6) re-designs at step boundaries only, first after the first
    block (500 ticks), in force from the next block on."""
    row, far = tp.ROWS[2], ("motor_fir_tracking", "FIR tracking the slip", {**tp.FIR, "design_slip": 0.6}, True)
    _miniature(monkeypatch, (row,), (far,))
    r = tp.study_three_phase(processes=1, progress=False, samples_per_step=500)
    assert r["samples_per_step"] == 500
    tp.PATHS.update(modulator=fmu.fmu_file("DeltaSigmaModulator"), motor=fmu.fmu_file("InductionMotor"))
    n, k0 = 3000, 1000
    assert r["sigma_ref"] == {1.366: tp.reference_slip(1.366)}
    ref_i, ref_s = tp.run_reference(tp._constant(1.366), n)
    run = tp.run_drive(row[2], tp._constant(1.366), n)
    c = r["table3"][("motor_fir_0.2", 1.366)]
    assert c["snr_db"] == snr_db(run["i"], ref_i, k0, n) and c["slip_ref"] == float(np.mean(ref_s[k0:]))
    assert np.array_equal(r["step_reference"]["i"], tp.run_reference(tp._step_load, 2000)[0])
    trk = r["load_step"]["motor_fir_tracking"]
    red = trk["redesigns"]
    assert red and red[0][0] == pytest.approx(500 * H, rel=1e-12) and all(round(t / H) % 500 == 0 for t, _, _ in red)
    assert np.all(trk["design_slip"][:500] == 0.6) and np.all(trk["design_slip"][500:1000] == red[0][1])


def _load_step_at_300(k):
    return 0.0 if k < 300 else 5.08


def test_a_load_step_inside_a_run_and_the_tracking_low_pass():
    """A load step 0 → 5.08 N·m at tick 300: both motors' currents before it are those of the
    constant-load runs, the slips rise after it. The tracking master re-designs at once (σd = 0.6
    is far from the slip), then whenever the first-order low-pass of the slip (τ = 20 ms, closed
    form Σ a(1−a)^(K−m)·s_m, a = h/τ) has moved more than 0.02 from the design in force; each
    design applies from the next tick."""
    n = 6000
    ref_i, ref_s = tp.run_reference(_load_step_at_300, n)
    ref0_i, ref0_s = tp.run_reference(tp._constant(0.0), 300)
    assert np.array_equal(ref_i[:300], ref0_i) and np.array_equal(ref_s[:300], ref0_s)
    assert ref_s[-1] > ref_s[299] + 0.02
    ref1, _ = tp.run_reference(lambda k: 0.0 if k < 1 else 5.08, 2)      # the start is that of tick 0's load
    assert ref1[0] == ref0_i[0]
    p = {**tp.FIR, "design_slip": 0.6}
    r = tp.run_drive(p, _load_step_at_300, n, tracking=True)
    r0 = tp.run_drive(p, tp._constant(0.0), 300, tracking=True)
    assert np.array_equal(r["i"][:300], r0["i"]) and r["slip"][-1] > r["slip"][299] + 0.05
    assert 0 < r["y_peak"] < 1.6 and r["overload"] is False and r["switching_rate"] > 0
    red = r["redesigns"]
    assert len(red) == 3 and red[0][0] == H and abs(red[0][1] - r["slip"][0]) < 1e-5
    a, s = H / tp.TRACK_TAU, r["slip"]

    def low_pass(k):                                    # filt after tick k, from red[0] after tick 0
        m = np.arange(1, k + 1)
        return (1 - a) ** k * red[0][1] + float(np.sum(a * (1 - a) ** (k - m) * s[m]))
    for (_, d0, _), (t1, d1, w) in zip(red, red[1:]):
        k = int(round(t1 / H)) - 1                      # the tick that re-designed
        assert d1 == pytest.approx(low_pass(k), rel=1e-9)
        assert abs(d1 - d0) > tp.TRACK_THRESHOLD >= abs(low_pass(k - 1) - d0)
        assert r["design_slip"][k] == d0 and r["design_slip"][k + 1] == d1 and w >= 0
    assert r["design_slip"][0] == 0.6 and r["design_slip"][1] == red[0][1] and r["design_slip"][-1] == red[-1][1]
    fixed = tp.run_drive(p, _load_step_at_300, 400)
    assert fixed["redesigns"] == [] and np.all(fixed["design_slip"] == 0.6)
    assert tp.run_drive(tp.DELSIG, tp._constant(0.0), 10)["design_slip"][0] == 0.2   # no design slip: 0.2


def test_blocks_carry_the_design_slip_and_re_design_at_step_boundaries():
    """In blocks of 500 ticks (FMI 3.0) the design slip in force is recorded for every tick, and a
    tracking master re-designs only at step boundaries, the low-pass run over the step's slips:
    its first re-design, after the first step, is (1−a)^500·s_start + Σ a(1−a)^(499−m)·s_m with
    the start slip that of the first tick to 1e-5, and applies from the next step on."""
    from drive_study.fmu import fmu_file
    p = {**tp.FIR, "design_slip": 0.6}
    one = tp.run_drive(p, tp._constant(0.0), 1000)
    saved = dict(tp.PATHS)
    try:
        tp.PATHS.update(modulator=fmu_file("DeltaSigmaModulator", fmi3=True), motor=fmu_file("InductionMotor", fmi3=True))
        blk = tp.run_drive(p, tp._constant(0.0), 1000, block=500)
        trk = tp.run_drive(p, _load_step_at_300, 1500, tracking=True, block=500)
    finally:
        tp.PATHS.update(saved)
    assert np.array_equal(blk["design_slip"], np.full(1000, 0.6)) and np.array_equal(blk["v_a"], one["v_a"])
    red = trk["redesigns"]
    assert red[0][0] == pytest.approx(500 * H, rel=1e-12) and all(round(t / H) % 500 == 0 for t, _, _ in red)
    a, s, m = H / tp.TRACK_TAU, trk["slip"], np.arange(500)
    lp = (1 - a) ** 500 * s[0] + float(np.sum(a * (1 - a) ** (499 - m) * s[:500]))
    assert red[0][1] == pytest.approx(lp, abs=1e-5)
    assert np.all(trk["design_slip"][:500] == 0.6) and np.all(trk["design_slip"][500:1000] == red[0][1])


def test_the_driven_motor_starts_in_the_steady_state_of_tick_0s_load():
    """A load that changes at tick 1 (0 → 5.08 N·m): the driven motor's first tick is that of a
    run at a constant 0 N·m, its slip near the reference's steady no-load slip (0.131; the legs'
    fundamental is 0.4–1.1 % above the command's), not near 5.08 N·m's (0.6); the new load
    acts from tick 1 on (the motor slows: the slip grows above the constant-load run's)."""
    p = {**tp.FIR, "design_slip": 0.2}
    step = tp.run_drive(p, lambda k: 0.0 if k < 1 else 5.08, 3)
    zero = tp.run_drive(p, tp._constant(0.0), 3)
    assert step["i"][0] == zero["i"][0] and step["slip"][0] == zero["slip"][0]
    assert abs(step["slip"][0] - tp.reference_slip(0.0)) < 0.01
    assert step["slip"][1] > zero["slip"][1] and step["slip"][2] > zero["slip"][2]


def test_a_re_design_reaches_the_modulators_and_its_wall_time_is_bounded():
    """A tracking master at σd = 0.6 at no load (slip 0.13) re-designs once, after tick 0: from
    then on leg a carries the levels of three modulators stepped here by hand and re-designed at
    that slip between ticks 0 and 1, which differ from those of the fixed design; the
    re-design's wall time lies between 0 and the wall time measured around the run."""
    p, n = {**tp.FIR, "design_slip": 0.6}, 400
    t = time.perf_counter()
    r = tp.run_drive(p, tp._constant(0.0), n, tracking=True)
    wall = time.perf_counter() - t
    ((t1, d1, w),) = r["redesigns"]
    assert t1 == H and abs(d1 - 0.6) > 0.4 and 0 <= w <= wall
    u = tp.commands(n)

    def leg_a(design_at_tick_1):
        with ThreeLegs(fmu.fmu_file("DeltaSigmaModulator"), p, H) as legs:
            out = []
            for k in range(n):
                if k == 1 and design_at_tick_1 is not None:
                    legs.set_parameters({"design_slip": design_at_tick_1})
                out.append(legs.step(k * H, u[k])[0])
        return np.array(out)

    redesigned, fixed = leg_a(d1), leg_a(None)
    assert np.array_equal(r["v_a"], redesigned) and not np.array_equal(redesigned, fixed)


def test_a_task_reports_its_own_wall_time(monkeypatch):
    """The pool's unit of work times itself: 0 < wall_s ≤ the wall time measured around it."""
    monkeypatch.setattr(tp, "RUN_SECONDS", 0.03)
    t = time.perf_counter()
    _, out = tp._task(("reference", "reference", 1.366, None, None))
    wall = time.perf_counter() - t
    assert len(out["i"]) == 3000 and 0 < out["wall_s"] <= wall


def test_windowed_snr_of_a_changing_error():
    """Windows of 0.1 s every 0.05 s: an error of 1 % in the first 0.1 s and 10 % after gives
    40 dB, then (half and half) 10·log10(2/(1e-4 + 1e-2)) dB, then 20 dB; a run one tick short of
    two windows has only the windows that fit."""
    w = int(round(tp.WINDOW / H))
    i_ref = np.sin(np.arange(3 * w) * 2 * math.pi * 50 * H)
    i = i_ref * np.where(np.arange(3 * w) < w, 1.01, 1.1)
    out = tp.windowed_snr({"i": i}, {"i": i_ref})
    assert [t for t, _ in out] == pytest.approx([0.05, 0.1, 0.15, 0.2, 0.25])
    assert [s for _, s in out] == pytest.approx([40.0, 10 * math.log10(2 / (1e-4 + 1e-2)), 20.0, 20.0, 20.0], abs=1e-6)
    short = tp.windowed_snr({"i": i[:2 * w - 1]}, {"i": i_ref[:2 * w - 1]})
    assert len(short) == 2
    mixed = 10 * math.log10(2 / (1e-4 + 1e-2))
    assert [s for _, s in tp.windowed_snr({"i": i}, {"i": i_ref}, window=0.2)] == pytest.approx([mixed, 20.0], abs=1e-6)


def test_a_re_design_at_the_step_itself_counts_as_after_it():
    n = int(round(tp.STEP_SECONDS / H))
    i_ref = _tone(n, 50.0, 1.0)
    run = {"i": i_ref * 1.01, "slip": np.zeros(n), "redesigns": [(tp.STEP_TIME, 0.3, 0.001)],
           "design_slip": np.zeros(n), "overload": False}
    r = {"step_reference": {"i": i_ref, "slip": np.zeros(n)}, "load_step": {k: run for k, *_ in tp.STRATEGIES}}
    assert tp.step_summary(r)["delsig"]["first_redesign_after_step_s"] == 0.0


def test_the_band_zero_costs_predicted_snr_in_every_cell():
    """Table I with and without the band zero (FIR σd × σ): the exact zero at 50 Hz costs predicted
    SNR in every cell; the range is that of the cells' differences; by default the study's
    modulator FMU."""
    from drive_study.fmu import fmu_file
    cells, (lo, hi) = tp.band_zero_cost()
    assert set(cells) == {(ds, s) for ds in tp.SLIPS for s in tp.SLIPS}
    diffs = [bz - free for free, bz in cells.values()]
    assert all(d < 0 for d in diffs) and (lo, hi) == (min(diffs), max(diffs)) and lo < hi
    free, bz = cells[(0.2, 0.6)]
    p = {**tp.FIR, "design_slip": 0.2}
    assert free == tp.predict(fmu_file("DeltaSigmaModulator"), p, 0.6)["predicted_snr_paper_db"]
    assert bz == tp.predict(fmu_file("DeltaSigmaModulator"), {**p, "fir_band_zero": True}, 0.6)["predicted_snr_paper_db"]
