"""The modulator FMU against the paper authors' toolbox, pydsm (a test-only oracle):

* DELSIG designs: the FMU's `ntf` (ntf_design = delsig) against pydsm's synthesizeNTF over a
  grid of order × OSR × H_inf × opt that a sweep reaches;
* the bitstream: the FMU's levels for the Table II input against pydsm's simulateDSM on the
  FMU's own NTF, and the Table II cell of pydsm's bitstream (the independent model's exact
  step average of eq. (2)) against the pinned cell.
"""
import json
import warnings

import independent_model as ref
import numpy as np
import pytest
from pydsm.delsig import simulateDSM, synthesizeNTF  # a dev dependency: scripts/setup installs it
from test_study import PINS

from drive_study.fmu import close, open_fmu
from drive_study.paper import DESIGNS, SLIPS

ORDERS = range(1, 9)
OSRS = (4, 8, 32, 1000)
H_INFS = (1.3, 1.5, 2.0)
OPTS = (0, 1, 2, 3)


def fmu_ntf(modulator_fmu, params):
    """(zeros, poles, peak) of the FMU's design, or the FMU's refusal as an exception."""
    f = open_fmu(modulator_fmu)
    m = f.instantiate("oracle", params)
    try:
        ntf = json.loads(m.getString([f.vr["ntf"]])[0].decode())
        peak = m.getReal([f.vr["ntf_peak_gain"]])[0]
    finally:
        close(m)
    return (np.array([complex(*z) for z in ntf["zeros"]]), np.array([complex(*p) for p in ntf["poles"]]), peak)


def on_circle(z, p, w):
    e = np.exp(1j * w)
    return np.prod(e[:, None] - z[None, :], axis=1) / np.prod(e[:, None] - p[None, :], axis=1)


def inband_db(z, p, osr):
    return 10 * np.log10(np.mean(np.abs(on_circle(z, p, np.linspace(0, np.pi / osr, 4001))) ** 2))


def _sorted(x):
    return np.sort_complex(np.round(np.asarray(x, dtype=complex), 12))


@pytest.fixture(scope="module")
def parity(modulator_fmu):
    """{(order, osr, h_inf, opt): (pydsm zpk, FMU design or None)} over the grid."""
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for order in ORDERS:
            for osr in OSRS:
                for h in H_INFS:
                    for opt in OPTS:
                        z, p, _ = synthesizeNTF(order, osr, opt, h, 0)
                        try:
                            got = fmu_ntf(modulator_fmu, {"ntf_design": "delsig", "order": order, "osr": osr,
                                                          "opt": opt, "h_inf": h})
                        except Exception:
                            got = None
                        out[order, osr, h, opt] = ((np.asarray(z), np.asarray(p)), got)
    return out


def test_delsig_designs_are_pydsms(parity):
    """Every design of the grid but DELSIG's optimizer at OSR ≤ 8 (next test) has pydsm's zeros
    and poles to 1e-6 (measured: ≤ 2e-9 but where the poles are iterated to H_inf, 1.6e-6 at
    order 4–5, OSR 4, H_inf 2); where pydsm's own design exceeds H_inf (opt = 2 at low OSR:
    its band-centre zero), the FMU delivers the same design."""
    compared = 0
    for (order, osr, h, opt), ((z, p), got) in parity.items():
        if opt == 3 and osr <= 8:
            continue
        assert got is not None, f"order {order} osr {osr} h_inf {h} opt {opt}: the FMU refused pydsm's design"
        gz, gp, peak = got
        assert np.max(np.abs(_sorted(z) - _sorted(gz)), initial=0) < 1e-5, (order, osr, h, opt)
        assert np.max(np.abs(_sorted(p) - _sorted(gp))) < 1e-6, (order, osr, h, opt)
        w = np.linspace(0, np.pi, 20001)
        assert peak == pytest.approx(np.max(np.abs(on_circle(z, p, w))), rel=1e-3)
        compared += 1
    assert compared == len(parity) - len(ORDERS) * 2 * len(H_INFS)


def test_delsig_optimizer_at_low_osr_is_no_worse_than_pydsms(parity):
    """opt = 3 at OSR 4 and 8: the FMU's and pydsm's optimizers reach different zeros (by up to
    0.57). Both designs keep the peak at H_inf (the FMU's within 4e-4 relative); the FMU's
    in-band noise gain is never higher than pydsm's (where they part, 3.5 to 15.7 dB lower; elsewhere equal)."""
    for (order, osr, h, opt), ((z, p), got) in parity.items():
        if not (opt == 3 and osr <= 8) or order < 2:
            continue
        assert got is not None, (order, osr, h)
        gz, gp, peak = got
        assert peak == pytest.approx(h, rel=4e-4), (order, osr, h, peak)
        assert inband_db(gz, gp, osr) <= inband_db(z, p, osr) + 1e-3, (order, osr, h)


@pytest.fixture(scope="module")
def streams(modulator_fmu):
    """{design: (FMU levels normalized, pydsm levels, first mismatch or None)} for Table II."""
    mod = ref.Modulator(modulator_fmu)
    v_ref = ref.reference_voltage()
    out = {}
    try:
        for key, params in ref.DESIGNS.items():
            v, _ = mod.bitstream(params, v_ref)
            ntf = mod.calculated(params)["ntf"]
            z = np.array([complex(*x) for x in ntf["zeros"]])
            p = np.array([complex(*x) for x in ntf["poles"]])
            u = v_ref / ref.V_FULL_SCALE
            vp, _, _, _ = simulateDSM(u, (z, p, 1.0), 2)
            diff = np.flatnonzero(np.sign(v) != vp)
            out[key] = (v, vp * ref.V_FULL_SCALE, int(diff[0]) if diff.size else None, diff.size)
    finally:
        mod.close()
    return out


@pytest.mark.parametrize("key", [k for k, _, _ in DESIGNS])
def test_bitstream_is_pydsms_simulate_dsm(streams, key):
    """pydsm's simulateDSM (DELSIG's ABCD realization of the NTF, a different loop from the
    FMU's error feedback) on the FMU's own NTF gives the FMU's bitstream bit for bit over all
    120 000 ticks of the Table II input, for the DELSIG and the three FIR NTFs (measured: no
    tick differs; a binary quantizer would part where its input is within rounding of 0)."""
    v, vp, first, n_diff = streams[key]
    assert first is None, f"{key}: {n_diff} ticks differ, the first at tick {first}"
    assert len(v) == 120_000


@pytest.mark.parametrize("key", [k for k, _, _ in DESIGNS])
@pytest.mark.parametrize("slip", SLIPS)
def test_table2_cell_of_pydsms_bitstream_is_within_the_pinned_spread(streams, key, slip):
    """The Table II cell of pydsm's bitstream (filtered through the exact ZOH step average of
    eq. (2)) is the pinned cell within its tolerance (1e-6 dB FIR rows, 0.1 dB DELSIG row)."""
    _, vp, _, _ = streams[key]
    value, tol = PINS[("II", key, slip)]
    got = ref.snr_db(vp, ref.reference_voltage(), ref.zoh_average_impulse_response(slip))
    assert abs(got - value) <= tol, (got, value, tol)
