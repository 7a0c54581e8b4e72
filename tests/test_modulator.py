"""DeltaSigmaModulator.fmu through fmpy: conformance, defaults, the designs' reported NTF."""
import json

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu


def test_validate_reports_no_problem(modulator_fmu):
    assert validate_fmu(modulator_fmu) == []


def test_simulates_with_defaults(modulator_fmu):
    r = simulate_fmu(modulator_fmu, output=["v_out", "overload"])
    assert r["time"][-1] == pytest.approx(0.1)
    # After initialization v_out is a level: the quantizer's for the initial v_ref (0 V, and
    # a binary quantizer maps y >= 0 to +1, so +v_full_scale).
    assert r["v_out"][0] == 320.0
    assert set(np.unique(r["v_out"][1:])) == {-320.0, 320.0}
    assert not r["overload"].any()


@pytest.mark.parametrize("design, start", [
    (1, {}),
    (2, {"design_slip": 0.6}),
    (3, {"ntf_custom": '{"b":[1,-2,1],"a":[1,-1.2,0.4]}'}),
])
def test_reported_ntf_is_realizable_and_peak_gain_is_consistent(modulator_fmu, design, start):
    from drive_study.fmu import close, get_reals, get_string, open_fmu
    f = open_fmu(modulator_fmu)
    fmu = f.instantiate("m", {"ntf_design": design, **start})
    ntf = json.loads(get_string(fmu, f, "ntf"))
    peak = get_reals(fmu, f, "ntf_peak_gain")[0]
    close(fmu)
    b, a = np.array(ntf["b"]), np.array(ntf["a"])
    assert b[0] == 1.0 and a[0] == 1.0
    w = np.linspace(0, np.pi, 200001)
    z = np.exp(-1j * w)
    grid = np.abs(np.polyval(b[::-1], z) / np.polyval(a[::-1], z))
    assert grid.max() <= peak + 1e-9 and grid.max() == pytest.approx(peak, rel=1e-6)
    if design in (1, 2):
        assert peak == pytest.approx(1.5, abs=1e-6)


# --- the re-design and the exact step average, through the packaged FMU ------------------------
def _modulator(modulator_fmu, name, params):
    from drive_study.fmu import open_fmu
    f = open_fmu(modulator_fmu)
    return f, f.instantiate(name, params)


def _levels(fmu, f, v_ref, t0, n, h=1e-5):
    out = np.empty(n)
    for k in range(n):
        fmu.setReal([f.vr["v_ref"]], [v_ref(t0 + k * h)])
        fmu.doStep(t0 + k * h, h)
        out[k] = fmu.getReal([f.vr["v_out"]])[0]
    return out


def test_design_slip_set_between_steps_redesigns_the_fir_ntf(modulator_fmu):
    """design_slip 0.2 -> 0.6 after 2000 ticks: the NTF, its peak and the prediction become
    those of a fresh design at 0.6 (bit for bit), and the bitstream after the change differs
    from the one of the NTF kept at 0.2."""
    from drive_study.fmu import close
    v_ref = lambda t: 190.0 * np.sin(2 * np.pi * 50.0 * t)
    f, a = _modulator(modulator_fmu, "redesigned", {"ntf_design": "motor_fir", "design_slip": 0.2})
    _, b = _modulator(modulator_fmu, "kept", {"ntf_design": "motor_fir", "design_slip": 0.2})
    _, fresh = _modulator(modulator_fmu, "fresh", {"ntf_design": "motor_fir", "design_slip": 0.6})
    names = ["ntf_peak_gain", "predicted_snr_db", "noise_gain"]
    try:
        before = a.getString([f.vr["ntf"]])[0]
        assert np.array_equal(_levels(a, f, v_ref, 0.0, 2000), _levels(b, f, v_ref, 0.0, 2000))
        a.setReal([f.vr["design_slip"]], [0.6])
        after = a.getString([f.vr["ntf"]])[0]
        assert after != before
        assert after == fresh.getString([f.vr["ntf"]])[0]
        assert a.getReal([f.vr[n] for n in names]) == fresh.getReal([f.vr[n] for n in names])
        la, lb = _levels(a, f, v_ref, 2000e-5, 3000), _levels(b, f, v_ref, 2000e-5, 3000)
        assert set(np.unique(la)) <= {-320.0, 320.0}
        assert np.count_nonzero(la != lb) > 100
    finally:
        for fmu in (a, b, fresh):
            close(fmu)


@pytest.mark.parametrize("ticks", [2.5, 0.4, 7.0, "variable"])
def test_v_out_avg_is_the_exact_average_of_the_one_tick_bitstream(modulator_fmu, ticks):
    """A DC input (the bitstream does not depend on the steps): over steps of 2.5, 0.4, 7 ticks
    and a variable cycle, `v_out_avg` equals the time average of the one-tick levels, each level
    held from its tick to the next, partial ticks weighted by their overlap (1e-9 V)."""
    from drive_study.fmu import close
    n_ticks, h = 3000, 1e-5
    f, one = _modulator(modulator_fmu, "one_tick", {"ntf_design": "motor_fir"})
    try:
        levels = _levels(one, f, lambda t: 100.0, 0.0, n_ticks)
    finally:
        close(one)
    cycle = [10, 25, 100, 33] if ticks == "variable" else [int(round(10 * ticks))]   # tenths of a tick
    tenths = [0]
    while tenths[-1] + max(cycle) < 10 * (n_ticks - 1):
        tenths.append(tenths[-1] + cycle[(len(tenths) - 1) % len(cycle)])
    edges = [m / 10 for m in tenths]   # a master's step ends: whole ticks are exact
    _, m = _modulator(modulator_fmu, "steps", {"ntf_design": "motor_fir"})
    try:
        for x0, x1 in zip(edges[:-1], edges[1:]):
            m.setReal([f.vr["v_ref"]], [100.0])
            m.doStep(x0 * h, (x1 - x0) * h)
            got = m.getReal([f.vr["v_out_avg"]])[0]
            # level of tick k holds over [k, k+1) ticks: overlap of each with [x0, x1)
            k = np.arange(int(np.floor(x0)), int(np.ceil(x1)))
            overlap = np.minimum(k + 1, x1) - np.maximum(k, x0)
            want = float(np.sum(levels[k] * overlap) / (x1 - x0))
            assert got == pytest.approx(want, abs=1e-9), (x0, x1, got, want)
    finally:
        close(m)
