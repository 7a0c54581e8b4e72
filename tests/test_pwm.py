"""PwmModulator.fmu through fmpy and the ΔΣ-against-PWM comparison (drive_study.pwm):

* v_out_avg over fractional, variable and long steps equals the exact average of the carrier
  comparison computed here in numpy from the triangle's closed form (a DC reference, natural
  sampling: the leg is high where u > carrier);
* its switch_count is the comparison's number of edges (two per carrier period);
* a Table IV cell is reproducible and pinned.
"""
import math
import time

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


# --- the comparison's helpers on closed forms and a miniature Table IV (fast) -------------------


def test_cells_and_their_steps():
    """2 ΔΣ rows × 4 clocks + 2 PWM rows × 5 carriers = 18 cells; h = 1/fs or 1/(20·f_c)."""
    c = pwm.cells()
    assert len(c) == 18 and c[0] == ("dsm", "delsig", 20e3) and c[7] == ("dsm", "motor_fir_0.2_bz", 200e3)
    assert c[8] == ("pwm", "pwm_natural", 2.5e3) and c[-1] == ("pwm", "pwm_regular_symmetric", 30e3)
    assert pwm.step_of("dsm", 50e3) == 2e-5 and pwm.step_of("pwm", 5e3) == pytest.approx(1e-5, rel=1e-15)
    assert pwm.label("pwm_natural") == "PWM, natural sampling" and pwm.label("delsig") == "ΔΣ, standard NTF (DELSIG)"
    u = pwm.commands(5, 0.005)          # a quarter period per step
    np.testing.assert_allclose(u[:, 0], [192.0, 0.0, -192.0, 0.0, 192.0], atol=1e-12)
    np.testing.assert_allclose(u[0, 1:], [-96.0, -96.0], atol=1e-12)


def _tone(n, f, a, h):
    return a * np.sin(2 * math.pi * f * np.arange(n) * h)


def test_spectral_peak_of_bin_centred_tones():
    """With the Hann window a bin-centred tone's line is amplitude·N/4: a 1 kHz error of 0.01
    against a 50 Hz reference of 2 is 20·log10(0.005) = −46.02 dB; a larger 80 Hz error is below
    the 100 Hz limit and not counted (nor one at 100 Hz itself), unless the limit is lowered."""
    h, n = 1e-4, 2000                      # 5 Hz bins
    ref = _tone(n, 50.0, 2.0, h)
    err = _tone(n, 1000.0, 0.01, h) + _tone(n, 80.0, 0.5, h) + _tone(n, 100.0, 0.015, h)   # 100 Hz: not above
    peak, freq, spec = pwm.spectral_peak_db(err, ref, h)
    assert peak == pytest.approx(20 * math.log10(0.005), abs=1e-4)   # np.hanning: symmetric, N/4 to 1e-3
    assert freq[200] == 1000.0 and spec[200] == pytest.approx(0.005, rel=1e-4) and spec[16] == pytest.approx(0.25, rel=1e-4)
    assert pwm.spectral_peak_db(err, ref, h, above=50.0)[0] == pytest.approx(20 * math.log10(0.25), abs=1e-4)
    h, n = 1e-4, 20_000                    # 0.5 Hz bins: a line at 100.5 Hz is above 100 Hz
    ref, err = _tone(n, 50.0, 2.0, h), _tone(n, 100.5, 0.02, h) + _tone(n, 1000.0, 0.01, h)
    assert pwm.spectral_peak_db(err, ref, h)[0] == pytest.approx(20 * math.log10(0.01), abs=1e-4)


def test_figures_of_a_hand_made_run():
    """figures: over [SKIP, end), the SNR (a whole-period 150 Hz error of 1 % plus a 50 Hz one:
    40 dB without the latter), the spectral peak, the torque's peak-to-peak."""
    h, n = 1e-4, 5000                      # 0.5 s; window [0.2 s, 0.5 s)
    ref = _tone(n, 50.0, 1.0, h)
    i = ref + _tone(n, 150.0, 0.01, h) + _tone(n, 50.0, 0.02, h)
    i[:100] += 10.0
    torque = np.zeros(n)
    torque[2000:] = np.linspace(1.0, 1.5, n - 2000)
    torque[10] = 99.0                      # before the window
    f = pwm.figures({"i": i, "h": h, "torque": torque, "switching_rate": 5e3, "overload": False}, {"i": ref})
    assert f["snr_no_fundamental_db"] == pytest.approx(40.0, abs=1e-6)
    assert f["snr_db"] == pytest.approx(10 * math.log10(0.5 / (0.01 ** 2 / 2 + 0.02 ** 2 / 2)), abs=1e-9)
    assert f["spectral_peak_db"] == pytest.approx(-40.0, abs=1e-4)
    assert f["torque_ripple_nm"] == pytest.approx(0.5, abs=1e-12)
    assert (f["switching_rate"], f["overload"]) == (5e3, False) and len(f["spectrum"][0]) == 1501


def test_table4_csv_of_hand_made_figures(tmp_path):
    c = {"switching_rate": 20012.34, "snr_db": 33.123456, "snr_no_fundamental_db": 35.5, "spectral_peak_db": -38.404,
         "torque_ripple_nm": 0.384240485, "overload": False}
    pwm.write_table4_csv(tmp_path / "t4.csv", {"table4": {(k, r, load): c for _, k, r in pwm.cells() for load in pwm.LOADS}})
    lines = (tmp_path / "t4.csv").read_text().splitlines()
    assert lines[0] == ("family,design,clock_hz,load_nm,switching_rate_hz,snr_db,snr_no_fundamental_db,"
                        "spectral_peak_db,torque_ripple_nm,overload")
    assert len(lines) == 1 + 18 * 3
    assert lines[1] == "dsm,delsig,20000,0.0,20012.3,33.1235,35.5000,-38.40,0.38424,0"
    assert lines[-1] == "pwm,pwm_regular_symmetric,30000,5.08,20012.3,33.1235,35.5000,-38.40,0.38424,0"


def test_a_miniature_table4_is_its_cells_computed_one_by_one(monkeypatch, tmp_path, capsys):
    """study_pwm over one ΔΣ and one PWM cell at one load, shortened (30 ms, window from 10 ms):
    each entry is figures() of run_cell against run_motor's reference computed here."""
    monkeypatch.setattr(pwm, "PATHS", dict(pwm.PATHS))       # study_pwm points it at `dist`
    monkeypatch.setattr(pwm, "RUN_SECONDS", 0.03)
    monkeypatch.setattr(pwm, "SKIP", 0.01)
    monkeypatch.setattr(pwm, "LOADS", (1.366,))
    monkeypatch.setattr(pwm, "DSM_FS", (20e3,))
    monkeypatch.setattr(pwm, "PWM_FC", (2.5e3,))
    monkeypatch.setattr(pwm, "DSM_ROWS", pwm.DSM_ROWS[1:])
    monkeypatch.setattr(pwm, "PWM_ROWS", pwm.PWM_ROWS[:1])
    t0 = time.perf_counter()
    r = pwm.study_pwm(processes=1)                         # progress on stderr by default
    elapsed = time.perf_counter() - t0
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4 and all(f"[pwm {k:3d}/4]" in line for k, line in enumerate(lines, 1))
    assert sorted(line.split("] ")[1].split(":")[0] for line in lines) == [
        "cell motor_fir_0.2_bz 20 kHz Λ=1.366", "cell pwm_natural 2.5 kHz Λ=1.366",
        "reference dsm 20 kHz Λ=1.366", "reference pwm 2.5 kHz Λ=1.366"]
    assert 0 < r["wall_s"] <= elapsed
    assert set(r["table4"]) == {("motor_fir_0.2_bz", 20e3, 1.366), ("pwm_natural", 2.5e3, 1.366)} and r["wall_s"] > 0
    for fam, key, rate in (("dsm", "motor_fir_0.2_bz", 20e3), ("pwm", "pwm_natural", 2.5e3)):
        ref, _ = pwm.run_motor(1.366, pwm.step_of(fam, rate))
        want = pwm.figures(pwm.run_cell(fam, key, rate, 1.366), {"i": ref})
        got = r["table4"][(key, rate, 1.366)]
        for k in ("snr_db", "snr_no_fundamental_db", "spectral_peak_db", "torque_ripple_nm", "switching_rate", "overload"):
            assert got[k] == want[k], (key, k)
        assert got["overload"] is False         # 60 % of full scale: no overload, no overmodulation
        t0 = time.perf_counter()
        args, out = pwm._task(("cell", fam, key, rate, 1.366))           # the pool's units of work
        assert args == ("cell", fam, key, rate, 1.366) and 0 < out["wall_s"] <= time.perf_counter() - t0
        assert pwm.figures(out, {"i": ref})["snr_db"] == want["snr_db"]
        _, out = pwm._task(("reference", fam, None, rate, 1.366))
        assert np.array_equal(out["i"], ref) and len(out["torque"]) == len(ref)
    with pytest.raises(FileNotFoundError):
        pwm.study_pwm(dist=tmp_path, processes=1, progress=False)     # the FMUs of `dist`, none here
