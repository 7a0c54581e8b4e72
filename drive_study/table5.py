"""Table V (beyond the paper): vector (hexagonal) ΔΣ against per-leg ΔΣ and carrier PWM with
its zero sequences, at equal per-leg switching rate, every design measured on one common fine
current grid.

The drive is Table III's: the nonlinear motor (192 V = M 0.6 of the 320 V rail, 50 Hz, the three
loads of three_phase.LOADS), both motors starting in the steady state of the ideal supply, the
reference motor fed the ideal voltages. Every voltage comes out of an FMU:

* the commands out of `ThreePhaseSource.fmu` (FMI 3.0 block outputs): at each modulator tick
  for the ΔΣ legs, at each grid sub-interval for the PWM legs and the reference motor, with its
  `zero_sequence` (none, min_max = SVPWM, dpwm1) for the PWM rows;
* the legs out of `VectorDeltaSigmaModulator.fmu` (one instance, three legs), three
  `DeltaSigmaModulator.fmu` or three `PwmModulator.fmu` instances;
* the currents and the torque out of `InductionMotor.fmu` (nonlinear), stepped in blocks of
  10 ms of GRID sub-intervals.

The common grid: GRID = 0.5 µs sub-intervals of the motor's block ports, for every design and
the reference. A ΔΣ clock fs has a period of a whole number r ≥ MIN_TICK_SUBINTERVALS of grid
sub-intervals (fs = 1/(r·GRID)) and each tick's level is repeated over its r sub-intervals: the
motor sees the pulse train itself, never per-tick averages. The PWM legs are stepped on the
grid, their block output the exact average over each sub-interval (an edge inside a
sub-interval keeps its volt-seconds, its position inside the 0.5 µs is lost).

Clocks: each ΔΣ design's switching rate per clock tick (ρ) is probed first from the modulator
alone (PROBE_SECONDS at PROBE_FS); then the clocks on the grid nearest to TARGET_RATES / ρ,
the lowest rounded down and the highest up so that the cells bracket the targets (Table IV's
ΔΣ and PWM rows also at Table IV's clocks: the re-measurement). PWM: f_c = rate/2, rate·3/4
for DPWM1 (each leg clamped a third of the time). The figures at exactly the target rates are
interpolated linearly in log rate between a design's cells (as Table IV's report does; up to
EXTRAPOLATE beyond the measured range along the end segment).

Per cell: per-leg switching rate (all transitions / 3 per second), SNR of i_a, SNR without the
error's 50 Hz part, the largest line of the current error above 100 Hz (dB re the reference's
fundamental, Hann window), torque ripple (peak-to-peak), rms common-mode voltage
(v_a + v_b + v_c)/3 of the legs on the grid, over [SKIP, RUN_SECONDS).

The modulation-index sweep: M ∈ M_SWEEP at SWEEP_LOAD, every design at about SWEEP_RATE
(ΔΣ: the two grid clocks around it, interpolated; PWM: f_c from the rate).
"""
import csv
import functools
import math
import multiprocessing
import time

import numpy as np

from .fmu import DIST, BlockPort, close, fmu_file, get_reals, open_fmu
from .legs import ThreeLegs
from .paper import FREQUENCY, SKIP
from .pwm import RUN_SECONDS
from .tables import log
from .three_phase import LOADS, V_PEAK
from .vector_legs import MODEL as VECTOR_MODEL
from .vector_legs import VectorLegs

GRID = 0.5e-6                 # s: the common current grid, the motor's block sub-interval
STEP_SECONDS = 0.01           # one motor block step: 10 ms = 20 000 sub-intervals
MIN_TICK_SUBINTERVALS = 4     # a ΔΣ tick spans at least 4 sub-intervals: fs ≤ 500 kHz
V_FS = 320.0                  # the rail of every modulator (their default)
M_TABLE = V_PEAK / V_FS       # 0.6
TARGET_RATES = (20e3, 40e3, 60e3, 100e3)
M_SWEEP = (0.3, 0.6, 0.9, 1.1)
SWEEP_LOAD = 0.0              # N·m: a steady state at every M (1.366 N·m stalls at 96 V)
SWEEP_RATE = 60e3
EXTRAPOLATE = 0.10            # relative rate beyond the measured range that interpolation may reach
PROBE_SECONDS = 0.1
PROBE_FS = 125e3              # on the grid: 16 sub-intervals
SPECTRUM_LOAD = 1.366
SPECTRUM_ROWS = ("vector_o1", "vector_o1_pen_la4", "pwm_natural_svpwm", "motor_fir_0.2_bz")
PENALTY = 0.3                 # λ of the penalized rows (normalized units, SPEC §16)
LOOKAHEAD = 2
LOOKAHEAD_MAX = 4             # the FMU's largest
#: the rows' zero sequences: ThreePhaseSource's `zero_sequence` items (codes from its modelDescription)
ZERO_SEQUENCE = {"none": "none", "svpwm": "min_max", "dpwm1": "dpwm1"}
DPWM1_DUTY = 2.0 / 3.0        # DPWM1 legs switch two thirds of the time

_FIR = {"ntf_design": "motor_fir", "design_slip": 0.2, "fir_band_zero": True}
_O1 = {"ntf_design": "delsig", "order": 1}        # the vector FMU's default h_inf = 2: H = 1 − z⁻¹, the hexagon integrator
_H15 = {"h_inf": 1.5}                             # the per-leg modulator's default: the same NTFs as Table IV's ΔΣ rows
#: (key, label in the report, family, parameters). Families: "vector" (VectorDeltaSigmaModulator),
#: "leg" (three DeltaSigmaModulator), "pwm" (three PwmModulator fed by the source with `zero_sequence`).
ROWS = (
    ("vector_o1", "vector ΔΣ, order 1 (hexagon integrator 1 − z⁻¹)", "vector", dict(_O1)),
    ("vector_o1_h15", "vector ΔΣ, order 1, DELSIG H∞ = 1.5", "vector", {**_O1, **_H15}),
    ("vector_o1_pen", f"vector ΔΣ, order 1, λ = {PENALTY:g}", "vector", {**_O1, "switching_penalty": PENALTY}),
    ("vector_o1_la", f"vector ΔΣ, order 1, look-ahead D = {LOOKAHEAD}", "vector", {**_O1, "lookahead": LOOKAHEAD}),
    ("vector_o1_pen_la", f"vector ΔΣ, order 1, λ = {PENALTY:g}, D = {LOOKAHEAD}", "vector",
     {**_O1, "switching_penalty": PENALTY, "lookahead": LOOKAHEAD}),
    ("vector_o1_pen_la4", f"vector ΔΣ, order 1, λ = {PENALTY:g}, D = {LOOKAHEAD_MAX}", "vector",
     {**_O1, "switching_penalty": PENALTY, "lookahead": LOOKAHEAD_MAX}),
    ("vector_o2", "vector ΔΣ, order 2 (DELSIG H∞ = 1.5)", "vector", {"ntf_design": "delsig", "order": 2, **_H15}),
    ("vector_o2_la", f"vector ΔΣ, order 2 (DELSIG H∞ = 1.5), D = {LOOKAHEAD}", "vector",
     {"ntf_design": "delsig", "order": 2, **_H15, "lookahead": LOOKAHEAD}),
    ("vector_o3", "vector ΔΣ, order 3 (DELSIG H∞ = 1.5)", "vector", {"ntf_design": "delsig", "order": 3, **_H15}),
    ("vector_o4", "vector ΔΣ, order 4 (DELSIG H∞ = 1.5)", "vector", {"ntf_design": "delsig", "order": 4, **_H15}),
    ("vector_motor_fir", "vector ΔΣ, FIR NTF σd = 0.2, band zero (H∞ = 1.5)", "vector", {**_FIR, **_H15}),
    ("delsig", "per-leg ΔΣ, standard NTF (DELSIG)", "leg", {"ntf_design": "delsig"}),
    ("motor_fir_0.2_bz", "per-leg ΔΣ, FIR NTF σd = 0.2, band zero", "leg", dict(_FIR)),
    ("pwm_natural", "PWM natural, no zero sequence", "pwm", {"sampling": "natural", "zero_sequence": "none"}),
    ("pwm_regular_symmetric", "PWM regular, no zero sequence", "pwm",
     {"sampling": "regular_symmetric", "zero_sequence": "none"}),
    ("pwm_natural_svpwm", "SVPWM natural (min–max)", "pwm", {"sampling": "natural", "zero_sequence": "svpwm"}),
    ("pwm_regular_symmetric_svpwm", "SVPWM regular (min–max)", "pwm",
     {"sampling": "regular_symmetric", "zero_sequence": "svpwm"}),
    ("pwm_natural_dpwm1", "DPWM1 natural", "pwm", {"sampling": "natural", "zero_sequence": "dpwm1"}),
    ("pwm_regular_symmetric_dpwm1", "DPWM1 regular", "pwm", {"sampling": "regular_symmetric", "zero_sequence": "dpwm1"}),
)
#: Table IV's rows (same keys) and their clocks: re-measured on the grid
TABLE4_CLOCKS = {"delsig": (20e3, 50e3, 100e3, 200e3), "motor_fir_0.2_bz": (20e3, 50e3, 100e3, 200e3),
                 "pwm_natural": (2.5e3, 5e3, 10e3, 15e3, 30e3), "pwm_regular_symmetric": (2.5e3, 5e3, 10e3, 15e3, 30e3)}
FIELDS = ("switching_rate", "snr_db", "snr_no_fundamental_db", "spectral_peak_db", "torque_ripple_nm", "cm_rms_v")
MODELS = ("InductionMotor", "ThreePhaseSource", "DeltaSigmaModulator", "PwmModulator", VECTOR_MODEL)
PATHS = {name: fmu_file(name, fmi3=True) for name in MODELS}


def row(key):
    return next(r for r in ROWS if r[0] == key)


def label(key):
    return row(key)[1]


def family(key):
    return row(key)[2]


def rows(families=None):
    return [r for r in ROWS if families is None or r[2] in families]


# --- the grid -----------------------------------------------------------------------------------

def subintervals_per_tick(fs, grid=GRID):
    """r = 1/(fs·grid), the grid sub-intervals of one tick of clock fs; a ValueError unless it
    is a whole number."""
    r = 1.0 / (fs * grid)
    k = int(round(r))
    if k < 1 or abs(r - k) > 1e-9 * r:
        raise ValueError(f"fs = {fs:g} Hz: its period is {r:.6g} grid sub-intervals of {grid:g} s, not a whole number")
    return k


def grid_clock(r, grid=GRID):
    """The clock whose period is r grid sub-intervals."""
    return 1.0 / (r * grid)


def to_grid(tick_levels, r, n):
    """Each tick's levels repeated over its r sub-intervals: (3, ticks) -> (3, n), the first n."""
    out = np.repeat(tick_levels, r, axis=1)[:, :n]
    if out.shape[1] < n:
        raise ValueError(f"to_grid: {tick_levels.shape[1]} ticks of {r} sub-intervals do not cover {n}")
    return np.ascontiguousarray(out)


def pwm_carrier(key, rate):
    """f_c that gives a PWM leg `rate` switchings per second in the linear range."""
    duty = DPWM1_DUTY if row(key)[3]["zero_sequence"] == "dpwm1" else 1.0
    return rate / (2.0 * duty)


def dsm_clocks(rho, rates, bracket=True, grid=GRID):
    """Grid clocks for a ΔΣ design with ρ switchings per tick: the nearest to each rate/ρ;
    with `bracket` the lowest rounded down, the highest up (sorted, distinct)."""
    ks = []
    for j, rate in enumerate(rates):
        k = 1.0 / (rate / rho * grid)
        if bracket and j == 0:
            k = math.ceil(k - 1e-9)
        elif bracket and j == len(rates) - 1:
            k = math.floor(k + 1e-9)
        else:
            k = round(k)
        ks.append(max(MIN_TICK_SUBINTERVALS, int(k)))
    return sorted({grid_clock(k, grid) for k in ks})


def around(rho, rate, grid=GRID):
    """The two grid clocks whose predicted rates are just below and just above `rate`."""
    k = 1.0 / (rate / rho * grid)
    return sorted({grid_clock(max(MIN_TICK_SUBINTERVALS, int(j)), grid) for j in (math.floor(k), math.ceil(k))})


def at_rate(points, rate, extrapolate=EXTRAPOLATE):
    """A value at switching rate `rate` from [(rate, value)] measured: linear in log rate
    between the neighbours, along the end segment up to `extrapolate` (relative) beyond the
    measured range (a single point: its value within that distance); None further out."""
    pts = sorted(points)
    xs = np.log([p[0] for p in pts])
    ys = np.array([p[1] for p in pts], dtype=float)
    x, tol = math.log(rate), math.log1p(extrapolate)
    if x < xs[0] - tol or x > xs[-1] + tol:
        return None
    if len(pts) == 1:
        return float(ys[0])
    j = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(xs) - 2))
    return float(ys[j] + (ys[j + 1] - ys[j]) * (x - xs[j]) / (xs[j + 1] - xs[j]))


def common_mode_rms(levels, k0=0, k1=None):
    """rms over sub-intervals [k0, k1) of (v_a + v_b + v_c)/3, levels (3, n)."""
    cm = (levels[0, k0:k1] + levels[1, k0:k1] + levels[2, k0:k1]) / 3.0
    return float(np.sqrt(np.mean(cm * cm)))


# --- the FMUs -----------------------------------------------------------------------------------

def source_blocks(m, zero_sequence, n_block, period, n_steps):
    """ThreePhaseSource (amplitude m·V_FS, 50 Hz) sampled every `period` s, `n_steps` blocks of
    `n_block`: (3, n_steps·n_block), sample j at t = j·period."""
    f = open_fmu(str(PATHS["ThreePhaseSource"]))
    s = f.instantiate("source", {"amplitude": m * V_FS, "frequency": FREQUENCY, "v_full_scale": V_FS,
                                 "zero_sequence": ZERO_SEQUENCE[zero_sequence], "sample_period": period},
                      samples_per_step=n_block)
    port = BlockPort(s, f, n_block, "v_a_block", "v_b_block", "v_c_block")
    out = np.empty((n_steps, 3, n_block))
    try:
        for j in range(n_steps):
            port.get(out[j])
            s.doStep(j * n_block * period, n_block * period)
    finally:
        close(s)
    return np.ascontiguousarray(out.transpose(1, 0, 2).reshape(3, -1))


def _dsm_levels(fam, params, fs, m, seconds):
    """Leg levels per tick of a ΔΣ design at clock fs over `seconds` (3, ticks) and its status."""
    n_tick = max(1, int(round(STEP_SECONDS * fs)))
    n_steps = math.ceil(seconds * fs / n_tick - 1e-9)
    u = source_blocks(m, "none", n_tick, 1.0 / fs, n_steps)
    out = np.empty((3, n_steps * n_tick))
    if fam == "vector":
        with VectorLegs(PATHS[VECTOR_MODEL], {**params, "fs": fs}, n_tick) as legs:
            block = np.empty((3, n_tick))
            for j in range(n_steps):
                sl = slice(j * n_tick, (j + 1) * n_tick)
                legs.step_block(j * n_tick / fs, np.ascontiguousarray(u[:, sl]), block)
                out[:, sl] = block
            st = legs.status()
    else:
        with ThreeLegs(PATHS["DeltaSigmaModulator"], {**params, "fs": fs}, 1.0 / fs, n_tick) as legs:
            block = np.empty((n_tick, 3))
            for j in range(n_steps):
                sl = slice(j * n_tick, (j + 1) * n_tick)
                legs.step_block(j * n_tick / fs, u[:, sl].T, block)
                out[:, sl] = block.T
            st = {"switching_rate": float(np.mean(_leg_rates(legs))), "overload": legs.any("overload")}
    return out, st


def _leg_rates(legs):
    return [get_reals(f, legs.file, "switching_rate")[0] for f in legs.fmus]


def _pwm_levels(params, fc, m, seconds):
    n_block = int(round(STEP_SECONDS / GRID))
    n_steps = math.ceil(seconds / STEP_SECONDS - 1e-9)
    u = source_blocks(m, params["zero_sequence"], n_block, GRID, n_steps)
    out = np.empty_like(u)
    with ThreeLegs(PATHS["PwmModulator"], {"sampling": params["sampling"], "carrier_frequency": fc}, GRID, n_block) as legs:
        block = np.empty((n_block, 3))
        for j in range(n_steps):
            sl = slice(j * n_block, (j + 1) * n_block)
            legs.step_block(j * n_block * GRID, u[:, sl].T, block)
            out[:, sl] = block.T
        st = {"switching_rate": float(np.mean(_leg_rates(legs))), "overload": legs.any("overmodulation")}
    return out, st


def grid_levels(key, clock, m, seconds=RUN_SECONDS):
    """The legs of design `key` at clock fs (ΔΣ) or carrier f_c (PWM), commands of index m, on
    the grid over `seconds`: (3, n) and the run's status {switching_rate (per leg), overload}."""
    _, _, fam, params = row(key)
    n = int(round(seconds / GRID))
    if fam == "pwm":
        levels, st = _pwm_levels(params, clock, m, seconds)
        return np.ascontiguousarray(levels[:, :n]), st
    ticks, st = _dsm_levels(fam, params, clock, m, seconds)
    return to_grid(ticks, subintervals_per_tick(clock), n), st


def probe_rate(key, m, fs=PROBE_FS, seconds=PROBE_SECONDS):
    """ρ: switchings per leg and tick of ΔΣ design `key` alone at clock fs, index m."""
    _, _, fam, params = row(key)
    _, st = _dsm_levels(fam, params, fs, m, seconds)
    return st["switching_rate"] / fs


def run_motor(load, m, levels):
    """The nonlinear motor (starting in the steady state of m·V_FS, 50 Hz, `load`) fed `levels`
    (3, n) on the grid in blocks of STEP_SECONDS: (i_a per sub-interval (mean), torque at each
    sub-interval's end)."""
    n_total, n = levels.shape[1], int(round(STEP_SECONDS / GRID))
    f = open_fmu(str(PATHS["InductionMotor"]))
    mot = f.instantiate("motor", {"model": "nonlinear", "start_voltage": m * V_FS, "start_frequency": FREQUENCY,
                                  "load_torque": load}, samples_per_step=n)
    v_in = BlockPort(mot, f, n, "v_a_block", "v_b_block", "v_c_block")
    i_out, tq_out = BlockPort(mot, f, n, "i_a_block"), BlockPort(mot, f, n, "torque_block")
    i, tq = np.empty(n_total), np.empty(n_total)
    try:
        for k0 in range(0, n_total, n):
            v_in.set(np.ascontiguousarray(levels[:, k0:k0 + n]))
            mot.doStep(k0 * GRID, n * GRID)
            i_out.get(i[k0:k0 + n])
            tq_out.get(tq[k0:k0 + n])
    finally:
        close(mot)
    return i, tq


# --- the figures --------------------------------------------------------------------------------

@functools.lru_cache(maxsize=4)
def _hann(n):
    return np.hanning(n)


@functools.lru_cache(maxsize=4)
def _fundamental_q(k0, k1, h):
    """Orthonormal basis of cos, sin (50 Hz) and 1 at t = k·h, k in [k0, k1): the space the
    least-squares sine fit of paper.snr_db projects on."""
    t = np.arange(k0, k1) * h
    w = 2.0 * math.pi * FREQUENCY
    q, _ = np.linalg.qr(np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)]))
    return q


def reference_figures(i_ref, k0, k1, h=GRID):
    """What every cell's figures need of the reference current: Σ i_ref², its 50 Hz line (Hann)."""
    r = i_ref[k0:k1]
    spec = np.abs(np.fft.rfft(r * _hann(len(r))))
    freq = np.fft.rfftfreq(len(r), h)
    return {"i": i_ref, "power": float(np.sum(r * r)), "line": float(spec[int(np.argmin(np.abs(freq - FREQUENCY)))])}


def figures(i, tq, levels, ref, k0, k1, h=GRID, spectrum=False):
    """A cell's figures against the reference (`reference_figures`) over sub-intervals [k0, k1):
    the same SNRs as paper.snr_db, the spectral peak as pwm.spectral_peak_db (computed once per
    reference for the reference's part)."""
    err = i[k0:k1] - ref["i"][k0:k1]
    q = _fundamental_q(k0, k1, h)
    rest = err - q @ (q.T @ err)
    e = np.abs(np.fft.rfft(err * _hann(len(err))))
    freq = np.fft.rfftfreq(len(err), h)
    above = freq > 100.0
    out = {"snr_db": 10.0 * math.log10(ref["power"] / float(np.sum(err * err))),
           "snr_no_fundamental_db": 10.0 * math.log10(ref["power"] / float(np.sum(rest * rest))),
           "spectral_peak_db": 20.0 * math.log10(float(np.max(e[above])) / ref["line"]),
           "torque_ripple_nm": float(np.ptp(tq[k0:k1])),
           "cm_rms_v": common_mode_rms(levels, k0, k1)}
    if spectrum:
        out["spectrum"] = decimated_spectrum(freq, e / ref["line"])
    return out


def decimated_spectrum(freq, mag, f_lo=10.0, f_hi=500e3, bins=800):
    """The largest line in each of `bins` log-spaced bands of [f_lo, f_hi): for the figure."""
    edges = np.logspace(math.log10(f_lo), math.log10(f_hi), bins + 1)
    idx = np.searchsorted(freq, edges)
    f_out, m_out = [], []
    for a, b in zip(idx[:-1], idx[1:]):
        if b > a:
            j = a + int(np.argmax(mag[a:b]))
            f_out.append(float(freq[j]))
            m_out.append(float(mag[j]))
    return np.array(f_out), np.array(m_out)


def window(seconds=RUN_SECONDS, skip=SKIP):
    return int(round(skip / GRID)), int(round(seconds / GRID))


@functools.lru_cache(maxsize=8)
def reference(load, m, seconds=RUN_SECONDS, skip=SKIP):
    """The reference motor's run on the ideal voltages (the source on the grid) and its figures."""
    n = int(round(seconds / GRID))
    n_block = int(round(STEP_SECONDS / GRID))
    ideal = source_blocks(m, "none", n_block, GRID, math.ceil(n / n_block))[:, :n]
    i, tq = run_motor(load, m, np.ascontiguousarray(ideal))
    return reference_figures(i, *window(seconds, skip))


def run_cell(key, clock, load, m, seconds=RUN_SECONDS, skip=SKIP, spectrum=False):
    """One cell: design `key` at clock fs or f_c drives the motor; its figures."""
    levels, st = grid_levels(key, clock, m, seconds)
    i, tq = run_motor(load, m, levels)
    k0, k1 = window(seconds, skip)
    return {**figures(i, tq, levels, reference(load, m, seconds, skip), k0, k1, spectrum=spectrum), **st}


# --- the study ----------------------------------------------------------------------------------

def _cost(task):
    """A rough wall-time estimate to schedule the long tasks first."""
    _, key, clock, _, _, _ = task
    fam, params = row(key)[2], row(key)[3]
    est = 0.5 if fam == "pwm" else 0.3
    if fam == "vector" and params.get("lookahead", 0) > 0:
        est += 2.5e-5 * clock * RUN_SECONDS * (1 + params.get("lookahead", 0))
    return est


def _worker(task):
    t0 = time.perf_counter()
    kind = task[0]
    if kind == "probe":
        _, key, m = task
        out = {"rho": probe_rate(key, m)}
    else:
        _, key, clock, load, m, spectrum = task
        out = run_cell(key, clock, load, m, spectrum=spectrum)
    out["wall_s"] = time.perf_counter() - t0
    return task, out


def predicted_rate(key, clock, rho, m=M_TABLE):
    """The switching rate a cell should show: 2·f_c (·2/3 for DPWM1), or ρ·fs."""
    return clock * pwm_carrier(key, 1.0) ** -1 if family(key) == "pwm" else rho[(key, m)] * clock


def plan(rho, keys):
    """The cells: {(key, clock, load, m): spectrum wanted} for Table V (M_TABLE, every load)
    and the sweep (the other M of M_SWEEP at SWEEP_LOAD)."""
    cells = {}
    for key in keys:
        fam = family(key)
        if fam == "pwm":
            clocks = sorted({pwm_carrier(key, r) for r in TARGET_RATES} | set(TABLE4_CLOCKS.get(key, ())))
        else:
            clocks = sorted(set(dsm_clocks(rho[(key, M_TABLE)], TARGET_RATES)) | set(TABLE4_CLOCKS.get(key, ())))
        near = min(clocks, key=lambda c: abs(math.log(predicted_rate(key, c, rho) / SWEEP_RATE)))
        for clock in clocks:
            for load in LOADS:
                cells[(key, clock, load, M_TABLE)] = key in SPECTRUM_ROWS and load == SPECTRUM_LOAD and clock == near
        for m in M_SWEEP:
            if m == M_TABLE:
                continue
            sweep = [pwm_carrier(key, SWEEP_RATE)] if fam == "pwm" else around(rho[(key, m)], SWEEP_RATE)
            for clock in sweep:
                cells.setdefault((key, clock, SWEEP_LOAD, m), False)
    return cells


def study_table5(dist=DIST, processes=2, progress=True, keys=None):
    """Table V: {"cells": {(key, clock, load, m): figures}, "rho": {(key, m): switchings per
    tick}, "table": {(key, rate, load): figures at TARGET_RATES}, "sweep": {(key, m): figures
    at SWEEP_RATE}, "keys": the rows run, "wall_s"}. `keys`: the rows (default: every row whose
    FMUs are in `dist`)."""
    for name in MODELS:
        PATHS[name] = fmu_file(name, dist, fmi3=True)
    if keys is None:
        keys = [k for k, _, fam, _ in ROWS if fam != "vector" or PATHS[VECTOR_MODEL].exists()]
    for name in MODELS:
        if PATHS[name].exists():
            open_fmu(str(PATHS[name]))          # extract once, before forking
    reference.cache_clear()
    t_start = time.perf_counter()
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(max(1, processes)) as pool:
        probes = [("probe", k, m) for k in keys if family(k) != "pwm" for m in M_SWEEP]
        rho = {(t[1], t[2]): out["rho"] for t, out in pool.imap_unordered(_worker, probes)}
        t_probe = time.perf_counter() - t_start
        if progress:
            log(f"  [table5] {len(probes)} probes of ρ in {t_probe:.1f} s")
        wanted = plan(rho, keys)
        tasks = sorted((("cell", *c, s) for c, s in wanted.items()), key=_cost, reverse=True)
        cells, wall = {}, {}
        for n, (task, out) in enumerate(pool.imap_unordered(_worker, tasks), 1):
            c = task[1:5]
            wall[c] = out.pop("wall_s")
            cells[c] = out
            if progress and (n % 25 == 0 or n == len(tasks)):
                log(f"  [table5 {n:3d}/{len(tasks)}] {c[0]} {c[1] / 1e3:g} kHz Λ={c[2]} M={c[3]}: {wall[c]:.2f} s "
                    f"({time.perf_counter() - t_start:.1f} s)")
    r = {"cells": cells, "rho": rho, "keys": list(keys), "cell_wall_s": wall, "probe_s": t_probe, "processes": processes}
    r["table"] = {(k, rate, load): interpolate(r, k, rate, load, M_TABLE) for k in keys for rate in TARGET_RATES for load in LOADS}
    r["sweep"] = {(k, m): interpolate(r, k, SWEEP_RATE, SWEEP_LOAD, m) for k in keys for m in M_SWEEP}
    r["wall_s"] = time.perf_counter() - t_start
    return r


def used_clocks(pts, rate):
    """The clocks of [(measured rate, clock)] that at_rate weighs at `rate`: the cell at that
    rate, or the two of the segment used."""
    pts = sorted(pts)
    exact = [c for rt, c in pts if abs(math.log(rt / rate)) < 1e-9]
    if exact:
        return exact[:1]
    j = int(np.clip(np.searchsorted([p[0] for p in pts], rate) - 1, 0, len(pts) - 2))
    return sorted((pts[j][1], pts[j + 1][1]))


def interpolate(r, key, rate, load, m):
    """The figures of design `key` at switching rate `rate` (at_rate over its cells at load,
    m), with the clocks used and any overload of those cells; None out of range. A design
    with one cell there (PWM in the sweep): that cell, at its measured rate."""
    pts = sorted((c["switching_rate"], clock) for (k, clock, ld, mm), c in r["cells"].items()
                 if k == key and ld == load and mm == m)
    if not pts:
        return None
    if len(pts) == 1:
        c = r["cells"][(key, pts[0][1], load, m)]
        return {**{f: c[f] for f in FIELDS}, "clocks": [pts[0][1]], "overload": c["overload"]}
    out = {}
    for f in FIELDS[1:]:
        out[f] = at_rate([(rt, r["cells"][(key, clock, load, m)][f]) for rt, clock in pts], rate)
        if out[f] is None:
            return None
    out["switching_rate"] = rate
    out["clocks"] = used_clocks(pts, rate)
    out["overload"] = any(r["cells"][(key, c, load, m)]["overload"] for c in out["clocks"])
    return out


# --- the targets and the CSV --------------------------------------------------------------------

def best(r, keys, rate, load, field="snr_db"):
    """The key of `keys` with the largest `field` at (rate, load) in Table V, or None."""
    have = [k for k in keys if k in r["keys"] and r["table"].get((k, rate, load))]
    return max(have, key=lambda k: r["table"][(k, rate, load)][field]) if have else None


def write_table5_csv(path, r):
    """Every measured cell (kind = cell) and the figures at the target rates (kind =
    at_rate, interpolated) and of the sweep (kind = sweep)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["kind", "family", "design", "m", "load_nm", "clock_hz", "switching_rate_hz", "snr_db",
                    "snr_no_fundamental_db", "spectral_peak_db", "torque_ripple_nm", "cm_rms_v", "overload"])
        fmt = lambda c: [f"{c['switching_rate']:.1f}", f"{c['snr_db']:.4f}", f"{c['snr_no_fundamental_db']:.4f}",
                         f"{c['spectral_peak_db']:.2f}", f"{c['torque_ripple_nm']:.5f}", f"{c['cm_rms_v']:.3f}",
                         int(c["overload"])]
        order = lambda kv: (r["keys"].index(kv[0][0]), kv[0][3], kv[0][2], kv[0][1])
        for (key, clock, load, m), c in sorted(r["cells"].items(), key=order):
            w.writerow(["cell", family(key), key, m, load, f"{clock:.6g}", *fmt(c)])
        for key in r["keys"]:
            for load in LOADS:
                for rate in TARGET_RATES:
                    c = r["table"][(key, rate, load)]
                    if c:
                        w.writerow(["at_rate", family(key), key, M_TABLE, load, "", *fmt(c)])
            for m in M_SWEEP:
                c = r["sweep"][(key, m)]
                if c:
                    w.writerow(["sweep", family(key), key, m, SWEEP_LOAD, "", *fmt(c)])


def read_table4_csv(path):
    """results/table4.csv as {(design, clock, load): {field: value}} (the "before" of the
    re-measurement)."""
    out = {}
    with open(path, newline="") as fh:
        for rec in csv.DictReader(fh):
            out[(rec["design"], float(rec["clock_hz"]), float(rec["load_nm"]))] = {
                f: float(rec[f]) for f in ("switching_rate_hz", "snr_db", "snr_no_fundamental_db", "spectral_peak_db", "torque_ripple_nm")}
    return out


def table4_moves(r, t4):
    """Table IV's cells re-measured on the grid against `t4` (pwm.study_pwm's "table4" or
    read_table4_csv): [(design, clock, load, Δsnr, Δsnr without 50 Hz, Δpeak, ripple ratio)]."""
    out = []
    for key, clocks in TABLE4_CLOCKS.items():
        for clock in clocks:
            for load in LOADS:
                new, old = r["cells"].get((key, clock, load, M_TABLE)), t4.get((key, clock, load))
                if new is None or old is None:
                    continue
                out.append((key, clock, load, new["snr_db"] - old["snr_db"],
                            new["snr_no_fundamental_db"] - old["snr_no_fundamental_db"],
                            new["spectral_peak_db"] - old["spectral_peak_db"],
                            new["torque_ripple_nm"] / old["torque_ripple_nm"]))
    return out


def table4_as_read(p4):
    """pwm.study_pwm's result in read_table4_csv's shape."""
    return {(k, float(rate), float(load)): {**c, "switching_rate_hz": c["switching_rate"]}
            for (k, rate, load), c in p4["table4"].items()}


# --- what the table says ------------------------------------------------------------------------

VECTOR_O1 = "vector_o1"
SVPWM = "pwm_natural_svpwm"
PER_LEG = ("delsig", "motor_fir_0.2_bz")
LOOKAHEAD_PAIRS = (("vector_o1_la", "vector_o1"), ("vector_o1_pen_la", "vector_o1_pen"), ("vector_o1_pen_la4", "vector_o1_pen"),
                   ("vector_o2_la", "vector_o2"))
#: figures where lower is better
LOWER_IS_BETTER = ("spectral_peak_db", "torque_ripple_nm", "cm_rms_v")
M_HIGH = (0.9, 1.1)


def value(r, key, rate, load, field):
    c = r["table"].get((key, rate, load))
    return None if c is None else c[field]


def sweep_value(r, key, m, field):
    c = r["sweep"].get((key, m))
    return None if c is None else c[field]


def vector_keys(r):
    return [k for k in r["keys"] if family(k) == "vector"]


def gap_closure(r):
    """Per (rate, load) at M_TABLE: SNR of the best per-leg ΔΣ, the best vector ΔΣ (key) and
    SVPWM (natural), and the fraction of the per-leg → SVPWM gap the vector closes."""
    out = []
    for load in LOADS:
        for rate in TARGET_RATES:
            leg, vec = best(r, PER_LEG, rate, load), best(r, vector_keys(r), rate, load)
            sv = value(r, SVPWM, rate, load, "snr_db")
            if leg is None or vec is None or sv is None:
                continue
            a, b = value(r, leg, rate, load, "snr_db"), value(r, vec, rate, load, "snr_db")
            out.append({"rate": rate, "load": load, "leg": leg, "leg_snr": a, "vector": vec, "vector_snr": b,
                        "svpwm_snr": sv, "fraction": (b - a) / (sv - a) if sv != a else float("nan")})
    return out


def beats_svpwm(r):
    """Per figure, the places (rate, load, m) of Table V (M_TABLE) and of the sweep's other M:
    {field: [(where, best vector key, margin)]}, margin the best vector row's advantage over
    natural SVPWM: dB for SNRs and the largest line (> 0: higher SNR, lower line), the ratio
    SVPWM / vector for torque ripple and common mode (> 1: the vector's is smaller)."""
    places = [((rate, load, M_TABLE), lambda k, rate=rate, load=load: r["table"].get((k, rate, load)))
              for load in LOADS for rate in TARGET_RATES]
    places += [((SWEEP_RATE, SWEEP_LOAD, m), lambda k, m=m: r["sweep"].get((k, m))) for m in M_SWEEP if m != M_TABLE]
    out = {}
    for field in FIELDS[1:]:
        out[field] = []
        for where, get in places:
            s = get(SVPWM)
            cands = [(k, get(k)) for k in vector_keys(r) if get(k)]
            if not s or not cands:
                continue
            if field in ("torque_ripple_nm", "cm_rms_v"):
                k, c = min(cands, key=lambda kc: kc[1][field])
                out[field].append((where, k, s[field] / c[field]))
            elif field == "spectral_peak_db":
                k, c = min(cands, key=lambda kc: kc[1][field])
                out[field].append((where, k, s[field] - c[field]))
            else:
                k, c = max(cands, key=lambda kc: kc[1][field])
                out[field].append((where, k, c[field] - s[field]))
    return out


def gap_closure_of(r, key):
    """[fraction of the per-leg → SVPWM SNR gap that `key` closes] over Table V's rate × load."""
    out = []
    for g in gap_closure(r):
        v = value(r, key, g["rate"], g["load"], "snr_db")
        if v is not None:
            out.append((v - g["leg_snr"]) / (g["svpwm_snr"] - g["leg_snr"]))
    return out


def lookahead_gain(r):
    """[(with, without, rate, load, ΔSNR dB, Δ largest line dB, Δ common-mode rms V)]."""
    out = []
    for la, base in LOOKAHEAD_PAIRS:
        if la not in r["keys"] or base not in r["keys"]:
            continue
        for load in LOADS:
            for rate in TARGET_RATES:
                a, b = r["table"].get((la, rate, load)), r["table"].get((base, rate, load))
                if a and b:
                    out.append((la, base, rate, load, a["snr_db"] - b["snr_db"], a["spectral_peak_db"] - b["spectral_peak_db"],
                                a["cm_rms_v"] - b["cm_rms_v"]))
    return out


def targets(r):
    """The quick linearized model's targets, on the nonlinear drive: [{name, statement,
    margins [(where, margin)], held, total}] (margin ≥ 0: the target holds there)."""
    def table_margins(fn):
        out = []
        for load in LOADS:
            for rate in TARGET_RATES:
                m = fn(rate, load)
                if m is not None:
                    out.append(((rate, load, M_TABLE), m))
        return out

    def vs_leg(rate, load):
        v, legs = value(r, VECTOR_O1, rate, load, "snr_db"), [value(r, k, rate, load, "snr_db") for k in PER_LEG]
        return None if v is None or None in legs else v - max(legs) - 7.0

    def vs_sv(rate, load):
        v, s = value(r, VECTOR_O1, rate, load, "snr_db"), value(r, SVPWM, rate, load, "snr_db")
        return None if v is None or s is None else v - (s - 2.5)

    def line(rate, load):
        v, s = value(r, VECTOR_O1, rate, load, "spectral_peak_db"), value(r, SVPWM, rate, load, "spectral_peak_db")
        return None if v is None or s is None else (s - 10.0) - v

    high = []
    for m in M_HIGH:
        v, s = sweep_value(r, VECTOR_O1, m, "snr_db"), sweep_value(r, SVPWM, m, "snr_db")
        if v is not None and s is not None:
            high.append(((SWEEP_RATE, SWEEP_LOAD, m), v - s))
    out = [
        {"name": "≥ 7 dB above per-leg ΔΣ", "statement": "vector ΔΣ order 1 at equal switching is at least 7 dB above per-leg ΔΣ "
         "(the better of the two per-leg rows), M = 0.6", "margins": table_margins(vs_leg)},
        {"name": "within 2.5 dB of SVPWM", "statement": "vector ΔΣ order 1 is no more than 2.5 dB below natural SVPWM at M = 0.6",
         "margins": table_margins(vs_sv)},
        {"name": "not below SVPWM at M ≥ 0.9", "statement": "vector ΔΣ order 1 is not below natural SVPWM at M = "
         + " and ".join(f"{m:g}" for m in M_HIGH) + f" (≈ {SWEEP_RATE / 1e3:g} kHz, Λ = {SWEEP_LOAD:g} N·m)", "margins": high},
        {"name": "largest line ≥ 10 dB below SVPWM's", "statement": "the largest current-error line of vector ΔΣ order 1 is at least "
         "10 dB below natural SVPWM's, M = 0.6", "margins": table_margins(line)},
    ]
    for t in out:
        t["held"] = sum(m >= 0 for _, m in t["margins"])
        t["total"] = len(t["margins"])
    return out


def verdict(t):
    if t["total"] == 0:
        return "not measured"
    if t["held"] == t["total"]:
        return "holds"
    return "refuted" if t["held"] == 0 else f"holds in {t['held']} of {t['total']} cells"


def cm_grid_bias(key=SVPWM, rate=SWEEP_RATE, m=M_TABLE, fine=0.05e-6, seconds=0.02):
    """The common-mode rms of PWM design `key` over one fundamental period from the legs'
    averages on GRID and on a 10× finer grid (the rms of averages is below the waveform's
    where an edge falls inside a sub-interval): (rms on GRID, rms on `fine`)."""
    out = []
    for h in (GRID, fine):
        n_block = int(round(seconds / h))
        u = source_blocks(m, row(key)[3]["zero_sequence"], n_block, h, 1)
        with ThreeLegs(PATHS["PwmModulator"], {"sampling": row(key)[3]["sampling"], "carrier_frequency": pwm_carrier(key, rate)},
                       h, n_block) as legs:
            block = np.empty((n_block, 3))
            legs.step_block(0.0, u.T, block)
        out.append(common_mode_rms(np.ascontiguousarray(block.T)))
    return tuple(out)
