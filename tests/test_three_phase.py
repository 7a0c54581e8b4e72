"""The three-phase study's building blocks through the FMUs, in short runs: the floating
neutral, the band zero's exact fundamental, a Table III cell pinned and reproducible."""
import math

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
