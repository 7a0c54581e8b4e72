"""The paper's question for a three-phase drive with the nonlinear motor: Table III and a load
step, through the FMUs with fmpy's raw calls.

Three DeltaSigmaModulator instances (legs 120° apart, 192 V peak = 60 % of 320 V, 50 Hz) drive
one InductionMotor (nonlinear, eq. 1); a second nonlinear motor fed the ideal leg voltages is
the reference. Both start in the sinusoidal steady state of their supply and the load
(`start_voltage`, `start_frequency`): the reference that of 192 V, the driven motor that of the
fundamental its legs actually carry (measured first from the modulators alone, which do not
depend on the motor; an FIR NTF without a band zero puts 0.4–1.1 % more on it), so the window
sees the operating point the drive settles at rather than a seconds-long drift towards it.
h = 1/fs, Gauss-Seidel: the modulators step first, their levels drive the motor over the same
step; the reference motor gets the commands held over the step, as the modulators see them.

Per Table III cell: the SNR of `i_a_avg` against the reference over [SKIP, RUN_SECONDS); the
SNR with the error's 50 Hz component removed (least-squares sine fit: what is left is noise);
the fundamental error of leg a (the 50 Hz amplitude of its levels against that of its command,
both fitted on the same samples, %); the slip the driven motor reaches (mean over the window).
"""
import math
import multiprocessing
import time

import numpy as np
from fmpy.fmi2 import fmi2True

from .fmu import DIST, BlockPort, Port, close, fmu_file, open_fmu
from .legs import ThreeLegs
from .paper import FREQUENCY, SKIP, SLIPS, H, fundamental_basis, snr_db
from .tables import log, predict

V_PEAK = 192.0
RUN_SECONDS = 0.7
LOADS = (0.0, 1.366, 5.08)
STEP_TIME = 1.0          # the load step: 1.366 -> 5.08 N.m at this time
STEP_SECONDS = 3.0
PROBE_SECONDS = 0.2      # the legs' fundamental, measured before a drive run
STEP_LOADS = (1.366, 5.08)
TRACK_TAU = 0.02         # s, low-pass of the slip the tracking master follows
TRACK_THRESHOLD = 0.02   # re-design when the filtered slip moved by more than this
WINDOW = 0.1             # s, sliding SNR windows of the load step
PATHS = {"modulator": fmu_file("DeltaSigmaModulator"), "motor": fmu_file("InductionMotor")}

DELSIG = {"ntf_design": "delsig"}
FIR = {"ntf_design": "motor_fir"}
NONLINEAR = {"model": "nonlinear"}
ROWS = (
    ("delsig", "Standard NTF (DELSIG, order 4)", DELSIG),
    ("motor_fir_0.043", "FIR 8 at σd = 0.043", {**FIR, "design_slip": 0.043}),
    ("motor_fir_0.2", "FIR 8 at σd = 0.2", {**FIR, "design_slip": 0.2}),
    ("motor_fir_0.6", "FIR 8 at σd = 0.6", {**FIR, "design_slip": 0.6}),
    ("motor_fir_0.043_bz", "FIR 8 at σd = 0.043, band zero", {**FIR, "design_slip": 0.043, "fir_band_zero": True}),
    ("motor_fir_0.2_bz", "FIR 8 at σd = 0.2, band zero", {**FIR, "design_slip": 0.2, "fir_band_zero": True}),
    ("motor_fir_0.6_bz", "FIR 8 at σd = 0.6, band zero", {**FIR, "design_slip": 0.6, "fir_band_zero": True}),
    ("motor_fir_matched", "FIR 8 at the reference motor's slip", {**FIR}),
    ("motor_fir_matched_bz", "FIR 8 at the reference motor's slip, band zero", {**FIR, "fir_band_zero": True}),
)
STRATEGIES = (
    ("delsig", "standard NTF", DELSIG, False),
    ("motor_fir_0.2", "FIR fixed at σd = 0.2", {**FIR, "design_slip": 0.2}, False),
    ("motor_fir_tracking", "FIR tracking the slip", {**FIR, "design_slip": 0.2}, True),
    ("motor_fir_0.2_bz", "FIR fixed at σd = 0.2, band zero", {**FIR, "design_slip": 0.2, "fir_band_zero": True}, False),
    ("motor_fir_tracking_bz", "FIR tracking the slip, band zero", {**FIR, "design_slip": 0.2, "fir_band_zero": True}, True),
)
PHASES = (0.0, -2.0 * math.pi / 3.0, 2.0 * math.pi / 3.0)


def commands(n):
    """Leg commands at t_k = k·h, shape (n, 3): 192·cos(ωt + phase)."""
    t = np.arange(n) * H
    return V_PEAK * np.cos(2.0 * math.pi * FREQUENCY * t[:, None] + np.array(PHASES)[None, :])


class _Motor:
    """A nonlinear motor instance: its leg-voltage, load and output ports; with `n`, the FMI 3.0
    motor stepped in blocks of n ticks (v_a/b/c_block in, i_a_block out)."""

    def __init__(self, name, load, start_voltage=V_PEAK, n=None):
        self.file = open_fmu(str(PATHS["motor"]))
        self.fmu = self.file.instantiate(name, {**NONLINEAR, "start_voltage": start_voltage,
                                                "start_frequency": FREQUENCY, "load_torque": load},
                                         samples_per_step=n)
        self.n = n
        if n is None:
            self.v = Port(self.fmu, self.file, "v_a", "v_b", "v_c")
            self.out = Port(self.fmu, self.file, "i_a_avg", "slip_actual")
            self.c, self.step_fn = self.fmu.component, self.fmu.fmi2DoStep
        else:
            self.v_block = BlockPort(self.fmu, self.file, n, "v_a_block", "v_b_block", "v_c_block")
            self.i_block = BlockPort(self.fmu, self.file, n, "i_a_block")
            self.slip_block = BlockPort(self.fmu, self.file, n, "slip_block")
            self.out = Port(self.fmu, self.file, "i_a_avg", "slip_actual")
        self.load = Port(self.fmu, self.file, "load_torque")

    def step(self, t, v):
        buf = self.v.buf
        buf[0], buf[1], buf[2] = v
        self.v.set_fn(self.c, self.v.vr, 3, buf)
        self.step_fn(self.c, t, H, fmi2True)
        i, s = self.out.get_all()
        return i, s

    def step_block(self, t, v, i_out, slip_out):
        """One step of n ticks from t: v (n × 3) the legs' levels; i_out and slip_out (n) get
        i_a (mean) and the slip (at its end) of each tick."""
        self.v_block.set(np.ascontiguousarray(v.T))
        self.fmu.doStep(t, self.n * H)
        self.i_block.get(i_out)
        self.slip_block.get(slip_out)

    def slip(self):
        return self.out.get_all()[1]

    def close(self):
        close(self.fmu)


def _legs(params, block=None):
    return ThreeLegs(PATHS["modulator"], params, H, block)


def _legs_status(legs):
    rate, y_peak = legs.leg_a("switching_rate", "y_peak")
    return {"switching_rate": rate, "y_peak": y_peak, "overload": legs.any("overload")}


def reference_slip(load, block=None):
    """The slip of the steady start (the reference motor's operating point)."""
    m = _Motor("probe", load, n=block)
    try:
        return m.slip()
    finally:
        m.close()


def run_reference(load_of_t, n, block=None):
    """i_a_avg and slip of the motor fed the ideal commands; `load_of_t(k)` the load at tick k.
    With `block` = N: steps of N ticks (FMI 3.0 block ports, the same values per tick)."""
    u = commands(n)
    m = _Motor("reference", load_of_t(0), n=block)
    i, s = np.empty(n), np.empty(n)
    load = load_of_t(0)
    try:
        for k in range(0, n, block or 1):
            if load_of_t(k) != load:
                load = load_of_t(k)
                m.load.set(load)
            if block is None:
                i[k], s[k] = m.step(k * H, u[k])
            else:
                m.step_block(k * H, u[k:k + block], i[k:k + block], s[k:k + block])
    finally:
        m.close()
    return i, s


def fundamental(x, k0, k1):
    """Complex 50 Hz amplitude of samples x[k0:k1] at t = k·h (least squares with a mean)."""
    coef, *_ = np.linalg.lstsq(fundamental_basis(k0, k1), x[k0:k1], rcond=None)
    return complex(coef[0], -coef[1])


def positive_sequence(v):
    """Complex 50 Hz positive-sequence amplitude of three legs' samples v (n × 3)."""
    a = np.exp(2j * math.pi / 3.0)
    f = [fundamental(v[:, k], 0, len(v)) for k in range(3)]
    return (f[0] + a * f[1] + a * a * f[2]) / 3.0


def legs_fundamental_gain(params, seconds=PROBE_SECONDS, block=None):
    """|V⁺ of the levels| / |V⁺ of the commands| of three modulators alone."""
    n = int(round(seconds / H))
    u = commands(n)
    legs = _legs(params, block)
    try:
        if block is None:
            v = np.array([legs.step(k * H, u[k]) for k in range(n)])
        else:
            v = np.empty((n, 3))
            for k in range(0, n, block):
                legs.step_block(k * H, u[k:k + block], v[k:k + block])
    finally:
        legs.close()
    return abs(positive_sequence(v)) / abs(positive_sequence(u))


def run_drive(params, load_of_t, n, tracking=False, block=None):
    """The modulated drive: i_a_avg, slip, leg-a levels and the design slip in force per tick,
    and the re-designs of a tracking master [(t, design_slip, wall seconds of the 3 designs)].
    The driven motor starts in the steady state of the legs' actual fundamental. With `block`
    = N: steps of N ticks (FMI 3.0 block ports: the same levels, currents and slips per tick),
    and the tracking master, its low-pass run over the step's slips, re-designs at step
    boundaries."""
    u = commands(n)
    gain = legs_fundamental_gain(params, block=block)
    legs = _legs(params, block)
    m = _Motor("driven", load_of_t(0), V_PEAK * gain, n=block)
    i, s, va, sd = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    levels = np.empty((block, 3)) if block else None
    load = load_of_t(0)
    design = params.get("design_slip", 0.2)
    filt = m.slip()
    redesigns = []
    ticks = block or 1
    try:
        for k in range(0, n, ticks):
            if load_of_t(k) != load:
                load = load_of_t(k)
                m.load.set(load)
            if block is None:
                v = legs.step(k * H, u[k])
                i[k], s[k] = m.step(k * H, v)
                va[k], sd[k] = v[0], design
            else:
                legs.step_block(k * H, u[k:k + block], levels)
                m.step_block(k * H, levels, i[k:k + block], s[k:k + block])
                va[k:k + block], sd[k:k + block] = levels[:, 0], design
            if tracking:
                for x in s[k:k + ticks]:
                    filt += H / TRACK_TAU * (x - filt)
                if abs(filt - design) > TRACK_THRESHOLD:
                    t0 = time.perf_counter()
                    design = filt
                    legs.set_parameters({"design_slip": design})
                    redesigns.append(((k + ticks) * H, design, time.perf_counter() - t0))
        status = _legs_status(legs)
    finally:
        legs.close()
        m.close()
    return {"i": i, "slip": s, "v_a": va, "design_slip": sd, "redesigns": redesigns, "fundamental_gain": gain, **status}


def _constant(load):
    return lambda k: load


K_STEP = int(round(STEP_TIME / H))


def _step_load(k):
    return STEP_LOADS[0] if k < K_STEP else STEP_LOADS[1]


def _task(args):
    kind, key, load, params, block = args
    t0 = time.perf_counter()
    n = int(round(RUN_SECONDS / H))
    if kind == "reference":
        out = dict(zip(("i", "slip"), run_reference(_constant(load), n, block)))
    elif kind == "cell":
        out = run_drive(params, _constant(load), n, block=block)
    elif kind == "step_reference":
        out = dict(zip(("i", "slip"), run_reference(_step_load, int(round(STEP_SECONDS / H)), block)))
    else:
        out = run_drive(params, _step_load, int(round(STEP_SECONDS / H)),
                        tracking=key.startswith("motor_fir_tracking"), block=block)
    out["wall_s"] = time.perf_counter() - t0
    return args[:3], out


def study_three_phase(dist=DIST, processes=2, progress=True, samples_per_step=None):
    """Table III and the load step, one tick per step with the FMI 2.0 FMUs in `dist`, or with
    `samples_per_step` = N the FMI 3.0 FMUs in `dist`/fmi3 stepped in blocks of N ticks.
    Returns {"table3": {(row, load): figures}, "sigma_ref": {load: slip}, "load_step":
    {strategy: run}, "step_reference": run, "wall_s": …}."""
    for kind, name in (("modulator", "DeltaSigmaModulator"), ("motor", "InductionMotor")):
        PATHS[kind] = fmu_file(name, dist, fmi3=samples_per_step is not None)
    block = samples_per_step
    t_start = time.perf_counter()
    sigma_ref = {load: reference_slip(load, block) for load in LOADS}
    tasks = [("reference", "reference", load, None, block) for load in LOADS]
    for key, _, params in ROWS:
        for load in LOADS:
            p = dict(params)
            if key.startswith("motor_fir_matched"):
                p["design_slip"] = sigma_ref[load]
            tasks.append(("cell", key, load, p, block))
    tasks.append(("step_reference", "reference", None, None, block))
    tasks += [("step", key, None, params, block) for key, _, params, _ in STRATEGIES]
    # the long runs first, so that the pool does not end on one of them
    tasks.sort(key=lambda t: not t[0].startswith("step"))
    results = {}
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(max(1, processes)) as pool:
        for n, (key, out) in enumerate(pool.imap_unordered(_task, tasks), 1):
            results[key] = out
            if progress:
                log(f"  [three-phase {n:2d}/{len(tasks)}] {key[0]} {key[1]} Λ={key[2]}: {out['wall_s']:.1f} s")
    k0, k1 = int(round(SKIP / H)), int(round(RUN_SECONDS / H))
    table3 = {}
    cmd = commands(k1)[:, 0]
    for key, _, _ in ROWS:
        for load in LOADS:
            run, ref = results[("cell", key, load)], results[("reference", "reference", load)]
            table3[(key, load)] = {
                "snr_db": snr_db(run["i"], ref["i"], k0, k1),
                "snr_no_fundamental_db": snr_db(run["i"], ref["i"], k0, k1, remove_fundamental=True),
                "fundamental_error_pct": 100.0 * (abs(fundamental(run["v_a"], k0, k1)) / abs(fundamental(cmd, k0, k1)) - 1.0),
                "slip": float(np.mean(run["slip"][k0:k1])),
                "slip_ref": float(np.mean(ref["slip"][k0:k1])),
                "switching_rate": run["switching_rate"], "overload": run["overload"],
            }
    load_step = {key: results[("step", key, None)] for key, _, _, _ in STRATEGIES}
    return {"table3": table3, "sigma_ref": sigma_ref, "load_step": load_step,
            "step_reference": results[("step_reference", "reference", None)],
            "wall_s": time.perf_counter() - t_start, "samples_per_step": samples_per_step}


def windowed_snr(run, ref, window=WINDOW):
    """[(t_center, SNR dB)] over sliding windows of `window` s, half-overlapping."""
    n, w = len(ref["i"]), int(round(window / H))
    return [((k + w / 2) * H, snr_db(run["i"], ref["i"], k, k + w)) for k in range(0, n - w + 1, w // 2)]


def step_summary(r):
    """Per strategy: SNR before the step and in the last 0.5 s, the re-designs, latency."""
    ref = r["step_reference"]
    k_step, n = int(round(STEP_TIME / H)), len(ref["i"])
    k_late = n - int(round(0.5 / H))
    out = {}
    for key, label, _, _ in STRATEGIES:
        run = r["load_step"][key]
        after = [(t, d, w) for t, d, w in run["redesigns"] if t >= STEP_TIME]
        out[key] = {
            "label": label,
            "snr_before_db": snr_db(run["i"], ref["i"], int(round(0.1 / H)), k_step),
            "snr_after_db": snr_db(run["i"], ref["i"], k_late, n),
            "snr_after_no_fundamental_db": snr_db(run["i"], ref["i"], k_late, n, remove_fundamental=True),
            "slip_end": float(np.mean(run["slip"][k_late:])),
            "slip_ref_end": float(np.mean(ref["slip"][k_late:])),
            "redesigns": len(run["redesigns"]),
            "first_redesign_after_step_s": (after[0][0] - STEP_TIME) if after else None,
            "design_wall_ms": 1e3 * float(np.mean([w for _, _, w in run["redesigns"]])) if run["redesigns"] else None,
            "design_slip_end": float(run["design_slip"][-1]),
            "overload": run["overload"],
        }
    return out


def band_zero_cost(modulator_path=None):
    """Table I with and without the band zero: the price of the exact zero in predicted SNR.
    Returns ({(design slip, slip): (without, with)}, (smallest, largest difference))."""
    modulator_path = modulator_path or PATHS["modulator"]
    cells, diffs = {}, []
    for ds in SLIPS:
        for s in SLIPS:
            free = predict(modulator_path, {**FIR, "design_slip": ds}, s)["predicted_snr_paper_db"]
            bz = predict(modulator_path, {**FIR, "design_slip": ds, "fir_band_zero": True}, s)["predicted_snr_paper_db"]
            cells[(ds, s)] = (free, bz)
            diffs.append(bz - free)
    return cells, (min(diffs), max(diffs))


def write_table3_csv(path, r):
    with open(path, "w") as f:
        f.write("row,design,load_nm,sigma_ref,snr_db,snr_no_fundamental_db,fundamental_error_pct,slip,slip_ref,switching_rate_hz,overload\n")
        for n, (key, _, _) in enumerate(ROWS, 1):
            for load in LOADS:
                c = r["table3"][(key, load)]
                f.write(f"{n},{key},{load},{r['sigma_ref'][load]:.6f},{c['snr_db']:.4f},{c['snr_no_fundamental_db']:.4f},"
                        f"{c['fundamental_error_pct']:+.4f},{c['slip']:.5f},{c['slip_ref']:.5f},{c['switching_rate']:.1f},{int(c['overload'])}\n")


def write_load_step_csv(path, r):
    ref = r["step_reference"]
    keys = [k for k, _, _, _ in STRATEGIES]
    wins = {k: windowed_snr(r["load_step"][k], ref) for k in keys}
    with open(path, "w") as f:
        f.write("t_s," + ",".join(f"snr_{k}_db" for k in keys) + ",slip_ref," + ",".join(f"slip_{k}" for k in keys)
                + "," + ",".join(f"design_slip_{k}" for k in keys) + "\n")
        for j, (t, _) in enumerate(wins[keys[0]]):
            kk = min(int(round(t / H)), len(ref["slip"]) - 1)
            f.write(f"{t:.3f}," + ",".join(f"{wins[k][j][1]:.4f}" for k in keys) + f",{ref['slip'][kk]:.5f},"
                    + ",".join(f"{r['load_step'][k]['slip'][kk]:.5f}" for k in keys) + ","
                    + ",".join(f"{r['load_step'][k]['design_slip'][kk]:.5f}" for k in keys) + "\n")
