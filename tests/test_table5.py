"""Table V's building blocks (drive_study.table5, drive_study.vector_legs), in short runs:

* the common current grid: a clock's period a whole number of sub-intervals, each tick's level
  repeated exactly (also through the FMU, as the study builds it), the study's clocks all on it;
* the interpolation linear in log rate (the figures at the target rates);
* the common-mode rms against closed forms (the eight states; three PWM legs on DC references,
  the edges on the grid);
* the fast figures equal paper.snr_db and pwm.spectral_peak_db;
* the vector FMU's block levels are ±v_full_scale and their Clarke transform tracks the
  reference (order 1: the running sum of V − U is the loop's last error, bounded);
* Table V cells reproducible and pinned (a 0.1 dB change fails).
"""
import math

import numpy as np
import pytest

from drive_study import pwm, table5
from drive_study.fmu import fmu_file
from drive_study.legs import ThreeLegs
from drive_study.paper import snr_db
from drive_study.vector_legs import MODEL as VECTOR_MODEL
from drive_study.vector_legs import VectorLegs, clarke

V_FS = table5.V_FS


def vector_fmu():
    p = fmu_file(VECTOR_MODEL, fmi3=True)
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus first")
    return p


# --- the grid -----------------------------------------------------------------------------------

@pytest.mark.parametrize("fs, r", [(500e3, 4), (250e3, 8), (125e3, 16), (100e3, 20), (62.5e3, 32), (20e3, 100),
                                   (1 / (58 * 0.5e-6), 58)])
def test_a_clock_on_the_grid_has_a_whole_number_of_sub_intervals(fs, r):
    assert table5.subintervals_per_tick(fs) == r
    assert table5.grid_clock(r) == pytest.approx(fs, rel=1e-15)


@pytest.mark.parametrize("fs", [30e3, 150e3, 300e3, 3e6])
def test_a_clock_off_the_grid_is_refused(fs):
    with pytest.raises(ValueError, match="not a whole number"):
        table5.subintervals_per_tick(fs)


def test_each_tick_level_is_repeated_over_its_sub_intervals():
    rng = np.random.default_rng(1)
    ticks = np.where(rng.random((3, 37)) > 0.5, V_FS, -V_FS)
    g = table5.to_grid(ticks, 7, 37 * 7 - 3)
    assert g.shape == (3, 37 * 7 - 3) and g.flags.c_contiguous
    full = np.concatenate([g, np.repeat(ticks[:, -1:], 3, axis=1)], axis=1).reshape(3, 37, 7)
    assert np.array_equal(full, np.repeat(ticks[:, :, None], 7, axis=2))
    with pytest.raises(ValueError):
        table5.to_grid(ticks, 7, 37 * 7 + 1)


def test_the_studys_delta_sigma_legs_on_the_grid_are_the_fmus_ticks_repeated():
    """grid_levels of per-leg ΔΣ at 125 kHz (16 sub-intervals a tick) against the three
    modulators' per-tick levels: every sub-interval of a tick holds that tick's level, exactly."""
    fs, seconds = 125e3, 0.02
    levels, _ = table5.grid_levels("delsig", fs, table5.M_TABLE, seconds)
    ticks, _ = table5._dsm_levels("leg", table5.row("delsig")[3], fs, table5.M_TABLE, seconds)
    r = table5.subintervals_per_tick(fs)
    assert levels.shape == (3, int(round(seconds / table5.GRID)))
    assert np.array_equal(levels.reshape(3, -1, r), np.repeat(ticks[:, :levels.shape[1] // r, None], r, axis=2))
    assert set(np.unique(levels)) == {-V_FS, V_FS}


def test_the_planned_clocks_are_on_the_grid_and_bracket_the_targets():
    keys = [k for k, _, fam, _ in table5.ROWS if fam != "pwm"]
    rho = {(k, m): 0.3 + 0.04 * j + 0.01 * m for j, k in enumerate(keys) for m in table5.M_SWEEP}
    cells = table5.plan(rho, keys + ["pwm_natural_dpwm1"])
    for key, clock, _, _ in cells:
        if table5.family(key) == "pwm":
            continue
        assert table5.subintervals_per_tick(clock) >= table5.MIN_TICK_SUBINTERVALS
    for key in keys:
        rates = [rho[(key, table5.M_TABLE)] * c for k, c, load, m in cells if k == key and m == table5.M_TABLE and load == 0.0]
        assert min(rates) <= table5.TARGET_RATES[0] and max(rates) >= table5.TARGET_RATES[-1], key
    fc = sorted({c for k, c, _, m in cells if k == "pwm_natural_dpwm1" and m == table5.M_TABLE})
    assert fc == [r * 3 / 4 for r in table5.TARGET_RATES]


# --- interpolation in log rate ------------------------------------------------------------------

def test_interpolation_is_linear_in_log_rate():
    f = lambda rate: 3.0 + 20.0 * math.log10(rate)        # exactly linear in log rate
    pts = [(19e3, f(19e3)), (41e3, f(41e3)), (63e3, f(63e3)), (104e3, f(104e3))]
    for rate in (19e3, 20e3, 40e3, 60e3, 100e3, 104e3):
        assert table5.at_rate(pts, rate) == pytest.approx(f(rate), abs=1e-12)
    # between two cells: the straight line in log rate, not in rate
    two = [(20e3, 0.0), (80e3, 2.0)]
    assert table5.at_rate(two, 40e3) == pytest.approx(1.0, abs=1e-12)
    # at most EXTRAPOLATE beyond the range, along the end segment
    assert table5.at_rate(pts, 104e3 * 1.09) == pytest.approx(f(104e3 * 1.09), abs=1e-12)
    assert table5.at_rate(pts, 104e3 * 1.11) is None
    assert table5.at_rate(pts, 19e3 / 1.11) is None
    assert table5.at_rate([(60e3, 5.0)], 61e3) == 5.0
    assert table5.used_clocks([(19e3, 1), (41e3, 2), (63e3, 3)], 41e3) == [2]
    assert table5.used_clocks([(19e3, 1), (41e3, 2), (63e3, 3)], 50e3) == [2, 3]


# --- the common mode ----------------------------------------------------------------------------

def test_common_mode_rms_of_the_eight_states_is_v_over_sqrt3():
    """Each state once: (v_a + v_b + v_c)/3 is ±V for 000 and 111, ±V/3 for the six others,
    so rms² = (2·V² + 6·V²/9)/8 = V²/3."""
    states = np.arange(8)
    levels = np.array([np.where(states >> k & 1, V_FS, -V_FS) for k in range(3)], dtype=float)
    assert table5.common_mode_rms(np.repeat(levels, 5, axis=1)) == pytest.approx(V_FS / math.sqrt(3), rel=1e-15)
    assert table5.common_mode_rms(levels, 0, 1) == pytest.approx(V_FS, rel=1e-15)


def test_common_mode_rms_of_three_pwm_legs_on_dc_references():
    """Three PwmModulator legs (natural, one carrier, 10 kHz: 200 sub-intervals of 0.5 µs a
    period) on DC references whose edges fall on the grid: with a centred symmetric carrier
    the legs are high together, so j legs are high for the fraction d_(j) − d_(j+1) of the time
    (d sorted duties (1 + u)/2, descending) and the common mode is (2j − 3)·V/3 meanwhile."""
    u, fc, n = (0.5, -0.2, 0.1), 10e3, 2000    # 10 carrier periods
    with ThreeLegs(table5.PATHS["PwmModulator"], {"carrier_frequency": fc}, table5.GRID, n) as legs:
        out = np.empty((n, 3))
        legs.step_block(0.0, np.tile(np.array(u) * V_FS, (n, 1)), out)
    d = sorted(((1 + x) / 2 for x in u), reverse=True) + [0.0]
    want = math.sqrt(sum((([1.0] + d)[j] - d[j]) * ((2 * j - 3) * V_FS / 3) ** 2 for j in range(4)))
    assert np.allclose(np.abs(out), V_FS, rtol=0, atol=1e-9 * V_FS)      # the edges on the grid (to rounding)
    assert table5.common_mode_rms(np.ascontiguousarray(out.T)) == pytest.approx(want, rel=1e-9)


# --- the figures --------------------------------------------------------------------------------

def test_the_fast_figures_are_paper_snr_and_pwm_spectral_peak():
    h, n, k0 = table5.GRID, 40_000, 10_000
    t = np.arange(n) * h
    rng = np.random.default_rng(3)
    ref = 1.3 * np.cos(2 * math.pi * 50 * t)
    i = ref + 0.01 * np.cos(2 * math.pi * 50 * t + 0.3) + 0.003 * rng.standard_normal(n) + 0.002 * np.sin(2 * math.pi * 17e3 * t)
    levels = np.ones((3, n))
    got = table5.figures(i, np.zeros(n), levels, table5.reference_figures(ref, k0, n, h), k0, n, h)
    assert got["snr_db"] == pytest.approx(snr_db(i, ref, k0, n, h=h), abs=1e-9)
    assert got["snr_no_fundamental_db"] == pytest.approx(snr_db(i, ref, k0, n, remove_fundamental=True, h=h), abs=1e-9)
    assert got["spectral_peak_db"] == pytest.approx(pwm.spectral_peak_db(i[k0:] - ref[k0:], ref[k0:], h)[0], abs=1e-9)


# --- the vector FMU -----------------------------------------------------------------------------

@pytest.mark.parametrize("params", [{}, {"switching_penalty": 0.1, "lookahead": 2}, {"order": 3, "h_inf": 1.5}])
def test_vector_levels_are_the_rails_and_their_clarke_transform_tracks_the_reference(params):
    """Through the block ports, 0.1 s at 125 kHz, M = 0.6: every leg level is ±v_full_scale;
    the Clarke transform of the levels has the reference's 50 Hz positive sequence (to 0.1 %),
    and for order 1 (H = 1 − z⁻¹, the default) the running sum of V − U stays bounded (it is
    the loop's last error); switch_count is the levels' transitions."""
    fs, n_tick, steps = 125e3, 1250, 10
    u = table5.source_blocks(table5.M_TABLE, "none", n_tick, 1 / fs, steps)
    v = np.empty_like(u)
    with VectorLegs(vector_fmu(), {**params, "fs": fs}, n_tick) as legs:
        block = np.empty((3, n_tick))
        for j in range(steps):
            legs.step_block(j * n_tick / fs, np.ascontiguousarray(u[:, j * n_tick:(j + 1) * n_tick]), block)
            v[:, j * n_tick:(j + 1) * n_tick] = block
        st = legs.status()
    assert np.all(np.abs(v) == V_FS)
    cu, cv = clarke(u), clarke(v)
    t = np.arange(u.shape[1]) / fs
    phasor = lambda z: np.mean(z * np.exp(-2j * math.pi * 50 * t))    # 5 whole periods
    assert abs(phasor(cv) / phasor(cu) - 1) < 1e-3
    if not params:
        assert np.max(np.abs(np.cumsum(cv - cu))) < 2 * V_FS
    transitions = int(np.sum(v[:, 1:] != v[:, :-1]))     # between consecutive ticks (+ ≤ 3 at the first tick)
    assert transitions <= st["switch_count"] <= transitions + 3
    assert st["switching_rate"] == pytest.approx(st["switch_count"] / 3 / (steps * n_tick / fs), rel=1e-9)
    assert not st["overload"]


# --- pinned cells -------------------------------------------------------------------------------

SHORT = {"seconds": 0.1, "skip": 0.04}
#: (key, clock, load, M): snr_db, spectral_peak_db, cm_rms_v, switching_rate (measured here, 0.1 s runs)
PINNED = {
    ("pwm_natural_svpwm", 30e3, 1.366, 0.6): (42.75316491426338, -47.107913937642785, 237.78985822021218, 60000.0),
    ("delsig", 125e3, 1.366, 0.6): (33.459736788599244, -55.59654429862757, 168.10522278003717, 72970.0),
    ("vector_o1", 250e3, 1.366, 0.6): (43.74329472739895, -65.48647909943682, 232.60182477549242, 101000.0),
    ("vector_o1_pen_la4", 250e3, 1.366, 0.6): (41.09175996620287, -62.571998459569855, 239.2759448372898, 60070.0),
}


@pytest.mark.parametrize("cell", list(PINNED))
def test_a_table5_cell_is_reproducible_and_pinned(cell):
    a = table5.run_cell(*cell, **SHORT)
    b = table5.run_cell(*cell, **SHORT)
    for f in table5.FIELDS:
        assert a[f] == b[f], f
    snr, peak, cm, rate = PINNED[cell]
    assert a["snr_db"] == pytest.approx(snr, abs=0.01)
    assert a["spectral_peak_db"] == pytest.approx(peak, abs=0.01)
    assert a["cm_rms_v"] == pytest.approx(cm, rel=1e-6)
    assert a["switching_rate"] == pytest.approx(rate, rel=1e-9)
    assert not a["overload"]
