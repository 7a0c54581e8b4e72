"""How the Table II cells depend on the coupling: the communication step (any h, fractional or
variable, the motor fed the modulator's exact step average `v_out_avg`) and the master's
ordering when the reference comes from the ThreePhaseSource FMU (Jacobi, Gauss-Seidel with the
source first). Everything runs through the FMUs with fmpy's raw calls.

The SNR of a run with steps h_k is the time-weighted one,
    SNR = Σ h_k·i_ref,k² / Σ h_k·(i_k − i_ref,k)²  over the steps inside [skip, seconds),
i_k = `i_a_avg` of the fed motor and i_ref,k that of a reference motor fed the reference
voltage held over the same steps; with equal steps it is paper.snr_db.
"""
import math
import multiprocessing
import pathlib

import numpy as np
from fmpy.fmi2 import fmi2True

from .fmu import DIST, Port, close, fmu_file, open_fmu
from .paper import AMPLITUDE, DESIGNS, FREQUENCY, LINEARIZED, SECONDS, SKIP, SLIPS, H, design_params, snr_db
from .tables import fed_block_loop, ideal_block_loop, log, modulator_status

#: the cells of the step-size table: (design key, slip)
STEP_CELLS = (("motor_fir_0.6", 0.6), ("delsig", 0.2))
#: ticks per step; "variable" cycles through VARIABLE_CYCLE
STEP_TICKS = (1.0, 1.5, 2.0, 2.5, 3.3, 10.0, "variable")
VARIABLE_CYCLE = (1.0, 2.5, 10.0, 3.3)
ORDERINGS = ("jacobi", "gauss_seidel_source_first")
#: ticks per step of the FMI 3.0 block runs (blocks of the one-tick levels: the h = 1/fs cells)
BLOCK_TICKS = (10, 100)
PATHS = {"modulator": fmu_file("DeltaSigmaModulator"), "motor": fmu_file("InductionMotor"),
         "source": fmu_file("ThreePhaseSource"), "modulator_fmi3": fmu_file("DeltaSigmaModulator", fmi3=True),
         "motor_fmi3": fmu_file("InductionMotor", fmi3=True)}


def step_boundaries(ticks, fs=1e5, seconds=SECONDS):
    """Communication points t_0 = 0 < t_1 < … ≥ seconds for a step of `ticks` clock periods, or
    cycling VARIABLE_CYCLE for "variable"; each computed from whole cycles (not accumulated)."""
    if ticks != "variable":
        # k·h, as the Table II loop computes its communication points
        n = int(math.ceil(seconds * fs / float(ticks) - 1e-9))
        return np.arange(n + 1) * (float(ticks) / fs)
    cycle = VARIABLE_CYCLE
    offsets = np.concatenate(([0.0], np.cumsum(cycle)))
    n_cycles = int(math.ceil(seconds * fs / offsets[-1]))
    x = (np.arange(n_cycles)[:, None] * offsets[-1] + offsets[None, :-1]).ravel()
    x = np.append(x, n_cycles * offsets[-1])
    return x[: np.searchsorted(x, seconds * fs, side="left") + 1] / fs


def weighted_snr_db(i, i_ref, t, skip=SKIP):
    """SNR over the steps [t_k, t_k+1) with t_k ≥ skip, each weighted by its length."""
    h = np.diff(t)
    keep = t[:-1] >= skip - 1e-12
    num = float(np.sum(h[keep] * i_ref[keep] ** 2))
    den = float(np.sum(h[keep] * (i[keep] - i_ref[keep]) ** 2))
    return 10.0 * math.log10(num / den)


def block_mean(x, k):
    """Means over consecutive blocks of k samples (a trailing partial block is dropped)."""
    return x[: len(x) // k * k].reshape(-1, k).mean(axis=1)


def _motors(slip):
    motor = open_fmu(str(PATHS["motor"]))
    params = {**LINEARIZED, "slip": slip}
    return motor, motor.instantiate("fed", params), motor.instantiate("reference", params)


def run_steps(design_key, slip, ticks, feed="v_out_avg"):
    """Gauss-Seidel cell (the script sets v_ref(t_k), modulator then motors) at any steps."""
    t = step_boundaries(ticks)
    mod_file = open_fmu(str(PATHS["modulator"]))
    mod = mod_file.instantiate("modulator", design_params(design_key))
    motor, fed, ref = _motors(slip)
    try:
        v_ref, v_fed = Port(mod, mod_file, "v_ref"), Port(mod, mod_file, feed)
        fed_v, fed_i = Port(fed, motor, "v_a"), Port(fed, motor, "i_a_avg")
        ref_v, ref_i = Port(ref, motor, "v_a"), Port(ref, motor, "i_a_avg")
        steps = (mod.fmi2DoStep, mod.component), (fed.fmi2DoStep, fed.component), (ref.fmi2DoStep, ref.component)
        w = 2.0 * math.pi * FREQUENCY
        n = len(t) - 1
        i, i_ref = np.empty(n), np.empty(n)
        for k in range(n):
            tk, h = t[k], t[k + 1] - t[k]
            u = AMPLITUDE * math.sin(w * tk)
            v_ref.set(u)
            steps[0][0](steps[0][1], tk, h, fmi2True)
            fed_v.set(v_fed.get())
            ref_v.set(u)
            steps[1][0](steps[1][1], tk, h, fmi2True)
            steps[2][0](steps[2][1], tk, h, fmi2True)
            i[k], i_ref[k] = fed_i.get(), ref_i.get()
        out = modulator_status(mod, mod_file)
    finally:
        for f in (mod, fed, ref):
            close(f)
    out["snr_db"] = weighted_snr_db(i, i_ref, t)
    out["steps"] = n
    if ticks == 1.0:
        # The one-tick run's currents averaged over blocks of k ticks: what a k-tick step would
        # show of the same bitstream (it hides the ripple inside the block), without the
        # k-tick step's other change, the reference sampled only every k ticks.
        out["block_snr_db"] = {k: snr_db(block_mean(i, k), block_mean(i_ref, k), int(SKIP / H) // k)
                               for k in (2, 3, 10)}
    return out


def run_blocks(design_key, slip, n):
    """The Gauss-Seidel cell with steps of n ticks through the FMI 3.0 FMUs' block ports: the
    modulator's v_out_block (each tick's level) drives the motor's v_a_block, so the motor gets
    the bitstream itself; SNR of i_a_block (each tick's mean), as at h = 1/fs."""
    mod_file = open_fmu(str(PATHS["modulator_fmi3"]))
    motor = open_fmu(str(PATHS["motor_fmi3"]))
    mod = mod_file.instantiate("modulator", design_params(design_key), samples_per_step=n)
    params = {**LINEARIZED, "slip": slip}
    fed = motor.instantiate("fed", params, samples_per_step=n)
    ref = motor.instantiate("reference", params, samples_per_step=n)
    steps = int(round(SECONDS / H))
    try:
        i, _ = fed_block_loop(mod, mod_file, fed, motor, steps, n)
        i_ref = ideal_block_loop(ref, motor, steps, n)
        out = modulator_status(mod, mod_file)
    finally:
        for f in (mod, fed, ref):
            close(f)
    out["snr_db"] = snr_db(i, i_ref)
    return out


def run_ordering(design_key, slip, ordering):
    """The cell at h = 1/fs with the reference from the ThreePhaseSource FMU.

    jacobi: every FMU steps [t, t+h) on the outputs the others had at t — the source's value
    at t (FMI outputs after a step are the values at its end) to the modulator and the
    reference motor, the modulator's previous level to the fed motor (one step late).
    gauss_seidel_source_first: the source steps first, so the modulator and the reference
    motor both get its value at t+h (a uniform shift), then modulator, then the motors."""
    h = H
    n = int(round(SECONDS / h))
    src_file = open_fmu(str(PATHS["source"]))
    src = src_file.instantiate("source", {"amplitude": AMPLITUDE, "frequency": FREQUENCY,
                                          "phase": -math.pi / 2})
    mod_file = open_fmu(str(PATHS["modulator"]))
    mod = mod_file.instantiate("modulator", design_params(design_key))
    motor, fed, ref = _motors(slip)
    try:
        s_out, v_ref, v_out = Port(src, src_file, "v_ref"), Port(mod, mod_file, "v_ref"), Port(mod, mod_file, "v_out")
        fed_v, fed_i = Port(fed, motor, "v_a"), Port(fed, motor, "i_a_avg")
        ref_v, ref_i = Port(ref, motor, "v_a"), Port(ref, motor, "i_a_avg")
        s_step, m_step = (src.fmi2DoStep, src.component), (mod.fmi2DoStep, mod.component)
        f_step, r_step = (fed.fmi2DoStep, fed.component), (ref.fmi2DoStep, ref.component)
        i, i_ref = np.empty(n), np.empty(n)
        for k in range(n):
            tk = k * h
            if ordering == "jacobi":
                u, level = s_out.get(), v_out.get()
                v_ref.set(u), fed_v.set(level), ref_v.set(u)
                for fn, c in (s_step, m_step, f_step, r_step):
                    fn(c, tk, h, fmi2True)
            else:
                s_step[0](s_step[1], tk, h, fmi2True)
                u = s_out.get()
                v_ref.set(u)
                m_step[0](m_step[1], tk, h, fmi2True)
                fed_v.set(v_out.get()), ref_v.set(u)
                f_step[0](f_step[1], tk, h, fmi2True)
                r_step[0](r_step[1], tk, h, fmi2True)
            i[k], i_ref[k] = fed_i.get(), ref_i.get()
        out = modulator_status(mod, mod_file)
    finally:
        for f in (src, mod, fed, ref):
            close(f)
    out["snr_db"] = snr_db(i, i_ref)
    return out


def _task(args):
    kind, key, slip, x = args
    run = {"steps": run_steps, "orderings": run_ordering, "blocks": run_blocks}[kind]
    return args, run(key, slip, x)


def coupling_study(dist=DIST, processes=2, progress=True, blocks=True):
    """SNR against the step size (STEP_CELLS × STEP_TICKS; with `blocks` also BLOCK_TICKS
    through the FMI 3.0 block ports) and against the ordering (every Table II cell ×
    ORDERINGS), with the FMUs in `dist`. Returns {"steps": {(key, slip, ticks): out},
    "blocks": {(key, slip, n): out}, "orderings": {(key, slip, ordering): out}}."""
    for kind, name in (("modulator", "DeltaSigmaModulator"), ("motor", "InductionMotor"), ("source", "ThreePhaseSource")):
        PATHS[kind] = pathlib.Path(dist) / f"{name}.fmu"
        PATHS[kind + "_fmi3"] = fmu_file(name, dist, fmi3=True)
    for kind, path in PATHS.items():
        if blocks or not kind.endswith("_fmi3"):
            open_fmu(str(path))  # extract once, before forking
    tasks = [("steps", key, slip, x) for key, slip in STEP_CELLS for x in STEP_TICKS]
    if blocks:
        tasks += [("blocks", key, slip, n) for key, slip in STEP_CELLS for n in BLOCK_TICKS]
    tasks += [("orderings", key, slip, o) for key, _, _ in DESIGNS for slip in SLIPS for o in ORDERINGS]
    result = {"steps": {}, "blocks": {}, "orderings": {}}
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(max(1, processes)) as pool:
        for n, ((kind, key, slip, x), out) in enumerate(pool.imap_unordered(_task, tasks), 1):
            result[kind][(key, slip, x)] = out
            if progress:
                log(f"  [coupling {n:2d}/{len(tasks)}] {kind} {key} σ={slip} {x}: {out['snr_db']:.2f} dB")
    return result


def write_csv(path, c):
    with open(path, "w") as f:
        f.write("study,ntf,slip,coupling,snr_db,switching_rate_hz,y_peak,overload\n")
        for (k, s, x), o in sorted(c["steps"].items(), key=str):
            f.write(f"step,{k},{s},h_fs={x},{o['snr_db']:.6f},{o['switching_rate']:.3f},{o['y_peak']:.6f},{int(o['overload'])}\n")
        for (k, s, x), o in sorted(c.get("blocks", {}).items(), key=str):
            f.write(f"block,{k},{s},samples_per_step={x},{o['snr_db']:.6f},{o['switching_rate']:.3f},{o['y_peak']:.6f},{int(o['overload'])}\n")
        for (k, s, x), o in sorted(c["orderings"].items(), key=str):
            f.write(f"ordering,{k},{s},{x},{o['snr_db']:.6f},{o['switching_rate']:.3f},{o['y_peak']:.6f},{int(o['overload'])}\n")
