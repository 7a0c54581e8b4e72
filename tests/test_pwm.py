"""PwmModulator.fmu through fmpy and the ΔΣ-against-PWM comparison (drive_study.pwm):

* v_out_avg over fractional, variable and long steps equals the exact average of the carrier
  comparison computed here in numpy from the triangle's closed form (a DC reference, natural
  sampling: the leg is high where u > carrier);
* its switch_count is the comparison's number of edges (two per carrier period);
* a Table IV cell is reproducible and pinned.
"""
import numpy as np
import pytest

from drive_study import pwm
from drive_study.fmu import close, fmu_file, get_reals, open_fmu

V_FS = 320.0


def high_time(u, fc, t0, t1):
    """Time in [t0, t1) with u > carrier(t), the carrier a symmetric triangle in [-1, 1] with
    its peaks at t = m/fc: in half-period units y = 2·fc·t, high on [2m + (1-u)/2,
    2m + 1 + (1+u)/2] for every integer m."""
    y0, y1 = 2 * fc * t0, 2 * fc * t1
    m = np.arange(np.floor(y0 / 2) - 1, np.ceil(y1 / 2) + 1)
    a, b = 2 * m + (1 - u) / 2, 2 * m + 1 + (1 + u) / 2
    return float(np.sum(np.clip(np.minimum(b, y1) - np.maximum(a, y0), 0, None))) / (2 * fc)


@pytest.mark.parametrize("periods", [0.37, 1.3, 7.9, "variable"])
def test_v_out_avg_is_the_exact_average_of_the_comparison(periods):
    fc, u = 5000.0, 0.3
    f = open_fmu(str(fmu_file("PwmModulator")))
    m = f.instantiate("pwm", {"carrier_frequency": fc})
    cycle = [0.37, 1.3, 7.9, 0.05] if periods == "variable" else [periods]
    t, k = 0.0, 0
    try:
        while t < 0.02:
            h = cycle[k % len(cycle)] / fc
            m.setReal([f.vr["v_ref"]], [u * V_FS])
            m.doStep(t, h)
            got = get_reals(m, f, "v_out_avg")[0]
            hi = high_time(u, fc, t, t + h)
            want = V_FS * (2 * hi / h - 1)
            assert got == pytest.approx(want, abs=1e-10 * V_FS), (t, h)
            t, k = t + h, k + 1
        count = m.getInteger([f.vr["switch_count"]])[0]
    finally:
        close(m)
    # the comparison's edges in (0, t): rising at y = 2m + (1-u)/2, falling at 2m + 1 + (1+u)/2
    y = 2 * fc * t
    ms = np.arange(0, np.ceil(y / 2) + 1)
    edges = np.concatenate([2 * ms + (1 - u) / 2, 2 * ms + 1 + (1 + u) / 2])
    assert count == int(np.sum((edges > 0) & (edges < y)))


def test_a_table4_cell_is_reproducible_and_pinned():
    """PWM with natural sampling at f_c = 10 kHz, 1.366 N·m (the three-phase drive over 0.7 s,
    FMI 3.0 block steps of 10 ms): the same figures run after run, at their recorded values."""
    def cell():
        run = pwm.run_cell("pwm", "pwm_natural", 10e3, 1.366)
        ref, _ = pwm.run_motor(1.366, pwm.step_of("pwm", 10e3))
        return pwm.figures(run, {"i": ref})
    a, b = cell(), cell()
    for key in ("snr_db", "snr_no_fundamental_db", "spectral_peak_db", "torque_ripple_nm", "switching_rate"):
        assert a[key] == b[key], key
    assert a["snr_db"] == pytest.approx(33.18766770792482, abs=1e-6)
    assert a["spectral_peak_db"] == pytest.approx(-38.403356369635695, abs=1e-6)
    assert a["torque_ripple_nm"] == pytest.approx(0.38424048509901976, rel=1e-6)
    assert a["switching_rate"] == pytest.approx(20e3, rel=1e-12)
    assert not a["overload"]


def regular_sampling_average(sampling, u_of_step, k, h_us, half_us):
    """The exact mean level over step k (length h_us µs) of regularly sampled PWM, computed in
    integer microseconds: the reference is sampled at each carrier peak (sampling 2: the start
    of each even half-period j, held for the period) or at each peak and valley (3: every
    half-period), and the sample is the reference of the step that contains the instant
    (step floor(j·half_us / h_us): exact, also where the instant is a step boundary). Falling
    half-periods (j even) are high from s = (1 - u)/2 on, rising ones (j odd) up to (1 + u)/2."""
    a, b = k * h_us, (k + 1) * h_us
    high = 0.0
    for j in range(a // half_us, (b - 1) // half_us + 1):
        js = j - (j % 2) if sampling == 2 else j
        u = u_of_step[(js * half_us) // h_us]
        lo, hi = (j + (1 - u) / 2, j + 1.0) if j % 2 == 0 else (float(j), j + (1 + u) / 2)
        high += max(0.0, min(hi * half_us, b) - max(lo * half_us, a))
    return V_FS * (2 * high / h_us - 1)


@pytest.mark.parametrize("h_us", [10, 37])
@pytest.mark.parametrize("accumulation", ["t = k h", "t += h"])
@pytest.mark.parametrize("sampling", [2, 3])
def test_regular_sampling_takes_each_sample_in_the_step_that_contains_it(sampling, accumulation, h_us):
    """A 50 Hz reference held step by step, 5 kHz carrier (a peak or valley every 100 µs, at a
    step boundary every 10 steps of 10 µs): v_out_avg of every step equals the regularly
    sampled waveform computed above in exact integer time, whichever way the master adds up
    its time (k·h or t += h, which lands a few ulp off the boundaries), and at an odd step of
    37 µs."""
    fc, half_us, n = 5000.0, 100, 1000 if h_us == 37 else 4000
    f = open_fmu(str(fmu_file("PwmModulator")))
    m = f.instantiate("pwm", {"carrier_frequency": fc, "sampling": sampling})
    h = h_us * 1e-6
    t, u_of_step, got = 0.0, [], []
    try:
        for k in range(n):
            if accumulation == "t = k h":
                t = k * h
            v = 250.0 * np.sin(2 * np.pi * 50.0 * t)
            u_of_step.append(v / V_FS)
            m.setReal([f.vr["v_ref"]], [v])
            m.doStep(t, h)
            got.append(get_reals(m, f, "v_out_avg")[0])
            if accumulation == "t += h":
                t += h
    finally:
        close(m)
    want = [regular_sampling_average(sampling, u_of_step, k, h_us, half_us) for k in range(n)]
    wrong = [(k, g, w) for k, (g, w) in enumerate(zip(got, want)) if abs(g - w) > 1e-9 * V_FS]
    assert not wrong, f"{len(wrong)} of {n} steps differ, first {wrong[:3]}"
