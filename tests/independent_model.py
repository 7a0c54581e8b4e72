"""Tables I and II a second way, outside the co-simulation and without the motor FMU (numpy only,
no drive_study): the yardstick of tests/test_study.py.

* Table II: the modulator FMU alone records its bitstream at h = 1/fs (v_ref = 190·sin(2π·50·t),
  every parameter of the paper's cell set explicitly, so a wrong default or a wrong parameter in
  the study's co-simulation shows); the bitstream and the reference voltage are filtered through
    - Ŷ(z), eq. (2) discretized with the bilinear transform at fs, no prewarp (the paper's
      discrete-time model), and
    - the exact step average of eq. (2) under a zero-order-hold input (what a motor integrated
      exactly and averaged over each step must give; closed form from the poles of Y(s)),
  and the SNR is taken over the same window [0.2 s, 1.2 s).
* Table I: g = (1/π)∫₀^π |NTF(e^{jω})|²·|Ŷ(e^{jω})|² dω by dense trapezoidal quadrature (the
  integrand is smooth and periodic, so the rule converges geometrically), NTF from the FMU's
  `ntf` JSON, Ŷ(e^{jω}) = Y(j·2fs·tan(ω/2)); predicted_snr_db by its definition.

Filtering is the zero-state response, computed exactly as the convolution with the first N
samples of the impulse response (by FFT): for an input that starts at k = 0 no truncation is
involved.
"""
import json
import math
import multiprocessing
import shutil

import numpy as np
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from drive_study.fmu import FmuFile

# The paper's cell, stated here, independently of the drive_study package.
FS = 1e5
H = 1e-5                # one modulator tick per step
N = 120_000             # 1.2 s
K_START = 20_000        # SNR window [0.2 s, 1.2 s)
AMPLITUDE = 190.0       # V
FREQUENCY = 50.0        # Hz
V_FULL_SCALE = 320.0    # V, binary quantizer: Δ = 640 V
MOTOR = {"Rs": 17.7, "Rr": 13.8, "Ls": 0.4592, "Lr": 0.4570, "Lm": 0.4425}
MODULATOR_COMMON = {"fs": FS, "v_full_scale": V_FULL_SCALE, "quantizer_levels": 2, "dither": 0.0,
                    "h_inf": 1.5, **{f"motor_{k}": v for k, v in MOTOR.items()}}
#: design key -> modulator parameters (DELSIG synthesizeNTF(4, 1000, 3, 1.5); FIR order 8)
DESIGNS = {
    "delsig": {**MODULATOR_COMMON, "ntf_design": 1, "order": 4, "osr": 1000.0, "opt": 3},
    **{f"motor_fir_{s}": {**MODULATOR_COMMON, "ntf_design": 2, "fir_order": 8, "design_slip": s}
       for s in (0.043, 0.2, 0.6)},
}
SLIPS = (0.043, 0.2, 0.6)


# --- eq. (2) and its discretizations --------------------------------------------------------
def eq2_coefficients(slip, Rs=MOTOR["Rs"], Rr=MOTOR["Rr"], Ls=MOTOR["Ls"], Lr=MOTOR["Lr"], Lm=MOTOR["Lm"]):
    """Y(s) = (n0 + n1 s) / (d0 + d1 s + d2 s²), eq. (2) of the paper."""
    delta = 1.0 - Lm ** 2 / (Ls * Lr)
    return ((Rr / (Ls * Lr), slip / Ls),
            (Rr * Rs / (Lr * Ls), Rr / Lr + slip * Rs / Ls, slip * delta))


def y_of_s(s, slip):
    (n0, n1), (d0, d1, d2) = eq2_coefficients(slip)
    return (n0 + n1 * s) / (d0 + d1 * s + d2 * s * s)


def yhat_on_circle(w, slip, fs=FS):
    """Ŷ(e^{jω}) of the bilinear transform s = 2fs(1 − z⁻¹)/(1 + z⁻¹) = j·2fs·tan(ω/2)."""
    return y_of_s(2j * fs * np.tan(np.asarray(w, dtype=float) / 2.0), slip)


def bilinear_coefficients(slip, fs=FS):
    """Ŷ(z) = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²): eq. (2) with
    s = c(1 − w)/(1 + w), w = z⁻¹, c = 2fs, multiplied through by (1 + w)²."""
    (n0, n1), (d0, d1, d2) = eq2_coefficients(slip)
    c = 2.0 * fs
    pp, pm, mm = np.array([1.0, 2.0, 1.0]), np.array([1.0, 0.0, -1.0]), np.array([1.0, -2.0, 1.0])
    num = n0 * pp + n1 * c * pm
    den = d0 * pp + d1 * c * pm + d2 * c * c * mm
    return num / den[0], den / den[0]


def bilinear_impulse_response(slip, n=N):
    """First n samples of Ŷ's impulse response, by its difference equation."""
    (b0, b1, b2), (_, a1, a2) = bilinear_coefficients(slip)
    h = np.empty(n)
    y1 = y2 = 0.0
    for k in range(n):
        x0, x1, x2 = (k == 0), (k == 1), (k == 2)
        y = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        h[k] = y
        y2, y1 = y1, y
    return h


def _phi2(x):
    """(eˣ − 1 − x)/x², accurate for small |x|."""
    if abs(x) < 0.5:
        term, total = 0.5, 0.0
        for k in range(30):
            total += term
            term *= x / (k + 3)
        return total
    return (math.expm1(x) - x) / (x * x)


def zoh_average_impulse_response(slip, n=N, h=H):
    """Response of the step averages i_avg[k] = (1/h)∫ i dt over [kh, (k+1)h) of Y(s) to a unit
    input held over the first step (zero-order hold), exact: Y(s) = Σ r/(s − λ) over its two
    (real, distinct) poles, each a first-order system ẋ = λx + v, i = r·x."""
    (n0, n1), (d0, d1, d2) = eq2_coefficients(slip)
    lam = np.roots([d2, d1, d0])
    assert np.all(np.isreal(lam)) and lam[0] != lam[1], lam
    lam = np.real(lam)
    g = np.zeros(n)
    k = np.arange(1, n)
    for i, pole in enumerate(lam):
        r = (n0 + n1 * pole) / (d2 * (pole - lam[1 - i]))
        x = pole * h
        i1 = h * (math.expm1(x) / x)          # ∫₀^h e^{λτ} dτ
        i2 = h * h * _phi2(x)                 # ∫₀^h ∫₀^τ e^{λs} ds dτ
        g[0] += r * i2 / h                    # average over the step in which the pulse is on
        g[1:] += r * (i1 / h) * np.exp(pole * h * (k - 1)) * i1
    return g


def zero_state_response(impulse, x):
    """y[k] = Σ_{m≤k} impulse[m]·x[k−m], k < len(x) (exact convolution, by FFT)."""
    n = len(x)
    size = 1 << (2 * n - 1).bit_length()
    return np.fft.irfft(np.fft.rfft(impulse[:n], size) * np.fft.rfft(x, size), size)[:n]


def snr_db(v, v_ref, impulse, k_start=K_START):
    """SNR of the filtered bitstream against the filtered reference over k ≥ k_start."""
    i, i_ref = zero_state_response(impulse, v), zero_state_response(impulse, v_ref)
    e = (i - i_ref)[k_start:]
    return 10.0 * math.log10(float(np.sum(i_ref[k_start:] ** 2)) / float(np.sum(e ** 2)))


# --- the modulator FMU alone ----------------------------------------------------------------
def reference_voltage(n=N):
    """v_ref(t_k) at t_k = k·h, evaluated with math.sin as a master computes it per step (the
    DELSIG bitstream depends on the last bit of its input, so the co-simulation must feed the
    same doubles)."""
    w = 2.0 * math.pi * FREQUENCY
    return np.array([AMPLITUDE * math.sin(w * (k * H)) for k in range(n)])


class Modulator:
    """One extracted DeltaSigmaModulator.fmu (opened by the package's FMU access, the one place
    that loads FMUs; everything computed from its outputs is this module's own)."""

    def __init__(self, path):
        self.file = FmuFile(path)
        self.vars = self.file.vars

    def close(self):
        shutil.rmtree(self.file.unzipdir, ignore_errors=True)

    def instance(self, params):
        return self.file.instantiate("independent", params)

    def bitstream(self, params, v_ref):
        """v_out after each one-tick step, v_ref[k] set before the step at t = k·h."""
        fmu = self.instance(params)
        try:
            c = fmu.component
            vr_in = (fmi2ValueReference * 1)(self.vars["v_ref"].valueReference)
            vr_out = (fmi2ValueReference * 1)(self.vars["v_out"].valueReference)
            buf = (fmi2Real * 1)()
            set_real, get_real, do_step = fmu.fmi2SetReal, fmu.fmi2GetReal, fmu.fmi2DoStep
            v = np.empty(len(v_ref))
            for k, x in enumerate(v_ref.tolist()):
                buf[0] = x
                set_real(c, vr_in, 1, buf)
                do_step(c, k * H, H, fmi2True)
                get_real(c, vr_out, 1, buf)
                v[k] = buf[0]
            overload = bool(fmu.getBoolean([self.vars["overload"].valueReference])[0])
        finally:
            fmu.terminate()
            fmu.freeInstance()
        return v, overload

    def calculated(self, params):
        """The modulator's calculated parameters (Table I) and its NTF."""
        fmu = self.instance(params)
        try:
            names = ["noise_gain", "predicted_snr_db", "predicted_snr_paper_db"]
            out = dict(zip(names, fmu.getReal([self.vars[n].valueReference for n in names])))
            out["ntf"] = json.loads(fmu.getString([self.vars["ntf"].valueReference])[0].decode("utf-8"))
        finally:
            fmu.terminate()
            fmu.freeInstance()
        return out


_POOL_MODULATOR = None


def _bitstream_task(key):
    return key, _POOL_MODULATOR.bitstream(DESIGNS[key], reference_voltage())


def table2(modulator_path, processes=2):
    """{(design key, slip): {"bilinear": dB, "zoh_average": dB}} and the overload flags."""
    global _POOL_MODULATOR
    mod = Modulator(modulator_path)
    try:
        v_ref = reference_voltage()
        if processes > 1:
            _POOL_MODULATOR = mod
            with multiprocessing.get_context("fork").Pool(processes) as pool:
                streams = dict(pool.map(_bitstream_task, list(DESIGNS), chunksize=1))
        else:
            streams = {key: mod.bitstream(p, v_ref) for key, p in DESIGNS.items()}
    finally:
        _POOL_MODULATOR = None
        mod.close()
    impulses = {s: {"bilinear": bilinear_impulse_response(s), "zoh_average": zoh_average_impulse_response(s)}
                for s in SLIPS}
    cells = {(key, s): {model: snr_db(v, v_ref, imp) for model, imp in impulses[s].items()}
             for key, (v, _) in streams.items() for s in SLIPS}
    return {"cells": cells, "overload": {key: ov for key, (_, ov) in streams.items()}}


# --- Table I --------------------------------------------------------------------------------
def ntf_on_circle(ntf, w):
    zinv = np.exp(-1j * np.asarray(w, dtype=float))
    return np.polyval(ntf["b"][::-1], zinv) / np.polyval(ntf["a"][::-1], zinv)


def noise_gain(ntf, slip, m=1 << 19):
    """(1/π)∫₀^π |NTF|²|Ŷ|² dω by the trapezoidal rule on m intervals."""
    w = np.linspace(0.0, math.pi, m + 1)
    f = np.abs(ntf_on_circle(ntf, w)) ** 2 * np.abs(yhat_on_circle(w, slip)) ** 2
    return float((np.sum(f) - 0.5 * (f[0] + f[-1])) / m)


def predicted_snr_db(g, slip, amplitude=AMPLITUDE, frequency=FREQUENCY, levels=2, v_full_scale=V_FULL_SCALE):
    """The prediction: 10·log10((A²/2)·|Y(j2πf)|² / ((Δ²/12)·g)), Δ = 2·v_full_scale/(L − 1)."""
    step = 2.0 * v_full_scale / (levels - 1)
    y = abs(y_of_s(2j * math.pi * frequency, slip))
    return 10.0 * math.log10((amplitude ** 2 / 2.0) * y ** 2 / ((step ** 2 / 12.0) * g))
