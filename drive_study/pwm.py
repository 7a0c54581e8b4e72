"""ΔΣ against PWM at the same switching rate (beyond the paper: the comparison its introduction
weighs): the three-phase nonlinear drive of Table III (192 V, 50 Hz, the three loads, both motors
starting in the steady state of 192 V, a reference motor fed the ideal voltages), the legs
driven by three DeltaSigmaModulator or three PwmModulator instances, through the FMI 3.0 FMUs'
block ports in steps of 10 ms.

Rows: ΔΣ with the standard NTF (DELSIG) and the motor-aware FIR NTF with band zero (σd = 0.2),
at fs ∈ DSM_FS, h = 1/fs (the FIR re-designed for each fs by the FMU); PWM with natural and
regular-symmetric sampling at f_c ∈ PWM_FC, h = 1/(PWM_SAMPLES·f_c), the PWM legs' exact
average over each h (the motor holds it over h: the edges' timing inside h is lost, their
volt-seconds are not). The reference motor runs on the same h as the driven one.

Per cell: switching rate (leg a), SNR of the phase-a current (the mean over each h), the SNR with
the error's 50 Hz part removed, the largest spectral line of the current error above 100 Hz in
dB below the reference current's fundamental (Hann window over the SNR window), the torque
ripple (peak-to-peak of `torque_block` over the window).
"""
import math
import multiprocessing
import time

import numpy as np

from .fmu import DIST, BlockPort, close, fmu_file, open_fmu
from .legs import ThreeLegs
from .paper import FREQUENCY, SKIP, snr_db
from .tables import log
from .three_phase import LOADS, PHASES, V_PEAK

RUN_SECONDS = 0.7
STEP_SECONDS = 0.01          # one block step: 10 ms
PWM_SAMPLES = 20             # sub-intervals per carrier period
DSM_FS = (20e3, 50e3, 100e3, 200e3)
PWM_FC = (2.5e3, 5e3, 10e3, 15e3, 30e3)
DSM_ROWS = (
    ("delsig", "ΔΣ, standard NTF (DELSIG)", {"ntf_design": "delsig"}),
    ("motor_fir_0.2_bz", "ΔΣ, FIR NTF σd = 0.2, band zero", {"ntf_design": "motor_fir", "design_slip": 0.2,
                                                               "fir_band_zero": True}),
)
PWM_ROWS = (
    ("pwm_natural", "PWM, natural sampling", {"sampling": "natural"}),
    ("pwm_regular_symmetric", "PWM, regular symmetric sampling", {"sampling": "regular_symmetric"}),
)
SPECTRA = (("pwm_natural", 30e3), ("delsig", 100e3), ("motor_fir_0.2_bz", 100e3))  # ≈ 60 kHz switching
SPECTRUM_LOAD = 1.366
PATHS = {"DeltaSigmaModulator": fmu_file("DeltaSigmaModulator", fmi3=True),
         "PwmModulator": fmu_file("PwmModulator", fmi3=True), "InductionMotor": fmu_file("InductionMotor", fmi3=True)}


def cells():
    """(family, key, rate): every cell's design and its clock fs (ΔΣ) or carrier f_c (PWM)."""
    out = [("dsm", key, fs) for key, _, _ in DSM_ROWS for fs in DSM_FS]
    return out + [("pwm", key, fc) for key, _, _ in PWM_ROWS for fc in PWM_FC]


def step_of(family, rate):
    """The sub-interval h of a cell: 1/fs, or 1/(PWM_SAMPLES·f_c)."""
    return 1.0 / rate if family == "dsm" else 1.0 / (PWM_SAMPLES * rate)


def commands(n, h):
    t = np.arange(n) * h
    return V_PEAK * np.cos(2.0 * math.pi * FREQUENCY * t[:, None] + np.array(PHASES)[None, :])


def _motor(name, load, n_block):
    f = open_fmu(str(PATHS["InductionMotor"]))
    m = f.instantiate(name, {"model": "nonlinear", "start_voltage": V_PEAK, "start_frequency": FREQUENCY,
                             "load_torque": load}, samples_per_step=n_block)
    return f, m


def run_motor(load, h, levels_of_step=None):
    """The nonlinear motor over RUN_SECONDS in steps of STEP_SECONDS, fed `levels_of_step(k0,
    n)` (n × 3 leg voltages of the step's sub-intervals) or, without it, the ideal commands.
    Returns (i_a per sub-interval, torque at each sub-interval's end)."""
    n_total, n = int(round(RUN_SECONDS / h)), int(round(STEP_SECONDS / h))
    f, m = _motor("motor", load, n)
    v_in = BlockPort(m, f, n, "v_a_block", "v_b_block", "v_c_block")
    i_out, tq_out = BlockPort(m, f, n, "i_a_block"), BlockPort(m, f, n, "torque_block")
    i, tq = np.empty(n_total), np.empty(n_total)
    u = commands(n_total, h)
    try:
        for k0 in range(0, n_total, n):
            v = u[k0:k0 + n] if levels_of_step is None else levels_of_step(k0, n)
            v_in.set(np.ascontiguousarray(v.T))
            m.doStep(k0 * h, n * h)
            i_out.get(i[k0:k0 + n])
            tq_out.get(tq[k0:k0 + n])
    finally:
        close(m)
    return i, tq


def _legs(family, params, rate, h, n):
    model = "DeltaSigmaModulator" if family == "dsm" else "PwmModulator"
    extra = {"fs": rate} if family == "dsm" else {"carrier_frequency": rate}
    return ThreeLegs(PATHS[model], {**params, **extra}, h, n)


def run_cell(family, key, rate, load):
    """One cell: the legs drive the motor; returns its figures and the runs' currents."""
    params = dict(next(p for k, _, p in DSM_ROWS + PWM_ROWS if k == key))
    h = step_of(family, rate)
    n_total, n = int(round(RUN_SECONDS / h)), int(round(STEP_SECONDS / h))
    u = commands(n_total, h)
    out = np.empty((n, 3))
    with _legs(family, params, rate, h, n) as legs:
        i, tq = run_motor(load, h, lambda k0, n_step: legs.step_block(k0 * h, u[k0:k0 + n_step], out))
        rate_hz = legs.leg_a("switching_rate")[0]
        bad = legs.any("overload" if family == "dsm" else "overmodulation")
    return {"i": i, "torque": tq, "h": h, "switching_rate": rate_hz, "overload": bad}


def spectral_peak_db(err, i_ref, h, above=100.0):
    """The largest line of err's spectrum above `above` Hz, dB against i_ref's 50 Hz line (Hann)."""
    w = np.hanning(len(err))
    e, r = np.abs(np.fft.rfft(err * w)), np.abs(np.fft.rfft(i_ref * w))
    freq = np.fft.rfftfreq(len(err), h)
    k50 = int(np.argmin(np.abs(freq - FREQUENCY)))
    return 20.0 * math.log10(float(np.max(e[freq > above])) / float(r[k50])), freq, e / r[k50]


def figures(run, ref):
    h = run["h"]
    k0, k1 = int(round(SKIP / h)), len(ref["i"])
    err = run["i"][k0:k1] - ref["i"][k0:k1]
    peak, freq, spectrum = spectral_peak_db(err, ref["i"][k0:k1], h)
    return {"snr_db": snr_db(run["i"], ref["i"], k0, k1, h=h),
            "snr_no_fundamental_db": snr_db(run["i"], ref["i"], k0, k1, remove_fundamental=True, h=h),
            "spectral_peak_db": peak, "torque_ripple_nm": float(np.ptp(run["torque"][k0:k1])),
            "switching_rate": run["switching_rate"], "overload": run["overload"],
            "spectrum": (freq, spectrum)}


def _task(args):
    kind, family, key, rate, load = args
    t0 = time.perf_counter()
    if kind == "reference":
        i, tq = run_motor(load, step_of(family, rate))
        out = {"i": i, "torque": tq}
    else:
        out = run_cell(family, key, rate, load)
    out["wall_s"] = time.perf_counter() - t0
    return args, out


def study_pwm(dist=DIST, processes=2, progress=True):
    """Table IV: {(key, rate, load): figures}, the spectra of SPECTRA at SPECTRUM_LOAD, wall time."""
    for name in PATHS:
        PATHS[name] = fmu_file(name, dist, fmi3=True)
        open_fmu(str(PATHS[name]))          # extract once, before forking
    t_start = time.perf_counter()
    tasks = [("cell", fam, key, rate, load) for fam, key, rate in cells() for load in LOADS]
    refs = sorted({(fam, rate) for fam, _, rate in cells()})
    tasks += [("reference", fam, None, rate, load) for fam, rate in refs for load in LOADS]
    tasks.sort(key=lambda t: -1.0 / step_of(t[1], t[3]))     # the finest steps first
    results = {}
    with multiprocessing.get_context("fork").Pool(max(1, processes)) as pool:
        for n, (args, out) in enumerate(pool.imap_unordered(_task, tasks), 1):
            results[args] = out
            if progress:
                log(f"  [pwm {n:3d}/{len(tasks)}] {args[0]} {args[2] or args[1]} {args[3] / 1e3:g} kHz "
                    f"Λ={args[4]}: {out['wall_s']:.1f} s")
    table = {}
    for fam, key, rate in cells():
        for load in LOADS:
            ref = results[("reference", fam, None, rate, load)]
            table[(key, rate, load)] = figures(results[("cell", fam, key, rate, load)], ref)
    return {"table4": table, "wall_s": time.perf_counter() - t_start}


def label(key):
    return next(lab for k, lab, _ in DSM_ROWS + PWM_ROWS if k == key)


def write_table4_csv(path, r):
    with open(path, "w") as f:
        f.write("family,design,clock_hz,load_nm,switching_rate_hz,snr_db,snr_no_fundamental_db,"
                "spectral_peak_db,torque_ripple_nm,overload\n")
        for fam, key, rate in cells():
            for load in LOADS:
                c = r["table4"][(key, rate, load)]
                f.write(f"{fam},{key},{rate:g},{load},{c['switching_rate']:.1f},{c['snr_db']:.4f},"
                        f"{c['snr_no_fundamental_db']:.4f},{c['spectral_peak_db']:.2f},"
                        f"{c['torque_ripple_nm']:.5f},{int(c['overload'])}\n")
