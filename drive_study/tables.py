"""Tables I and II through the FMUs.

Table I is the modulator FMU's own prediction (`predicted_snr_paper_db`, `predicted_snr_db`);
Table II a Gauss-Seidel co-simulation at h = 1/fs: modulator → linearized motor, a second
linearized motor fed the ideal reference, SNR of the step-averaged currents.
"""
import csv
import functools
import json
import math
import multiprocessing
import sys
import time

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2True

from .fmu import MODULATOR_FMU, MOTOR_FMU, BlockPort, Port, close, get_booleans, get_reals, get_string, open_fmu, release
from .paper import AMPLITUDE, DESIGNS, FREQUENCY, K_START, LINEARIZED, N_STEPS, PAPER_TABLE1, PAPER_TABLE2, SLIPS, H, snr_db


def log(msg):
    """Progress on stderr."""
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# Table I: the modulator FMU's SNR prediction
# ---------------------------------------------------------------------------------------------
def predict(modulator_path, design_params, eval_slip):
    """Calculated parameters of one modulator instance (design + evaluation slip)."""
    mod = open_fmu(str(modulator_path))
    fmu = mod.instantiate("table1", {**design_params, "eval_slip": eval_slip})
    try:
        names = ["predicted_snr_paper_db", "predicted_snr_db", "noise_gain", "ntf_peak_gain"]
        values = get_reals(fmu, mod, *names)
        ntf = json.loads(get_string(fmu, mod, "ntf"))
    finally:
        close(fmu)
    out = dict(zip(names, values))
    out["ntf"] = ntf
    return out


def table1(modulator_path=MODULATOR_FMU):
    """4x3 arrays of the paper-convention and physically consistent SNR, plus the 4 NTFs."""
    paper_conv = np.zeros((len(DESIGNS), len(SLIPS)))
    physical = np.zeros_like(paper_conv)
    ntfs, peaks = {}, {}
    for i, (key, _, params) in enumerate(DESIGNS):
        for j, s in enumerate(SLIPS):
            p = predict(modulator_path, params, s)
            paper_conv[i, j] = p["predicted_snr_paper_db"]
            physical[i, j] = p["predicted_snr_db"]
            ntfs[key], peaks[key] = p["ntf"], p["ntf_peak_gain"]
    return {"paper_convention": paper_conv, "physical": physical, "ntf": ntfs, "peak_gain": peaks}


# ---------------------------------------------------------------------------------------------
# Table II: co-simulation
# ---------------------------------------------------------------------------------------------
def reference_voltage(k, h=H):
    """v_ref at t = k·h."""
    return AMPLITUDE * math.sin(2.0 * math.pi * FREQUENCY * (k * h))


def ideal_loop(fmu, motor_file, n_steps, h=H):
    """i_a_avg of an initialized linearized motor fed v_ref(t_k) held over [t_k, t_k + h)."""
    v_in, i_out = Port(fmu, motor_file, "v_a"), Port(fmu, motor_file, "i_a_avg")
    set_real, get_real, do_step = fmu.fmi2SetReal, fmu.fmi2GetReal, fmu.fmi2DoStep
    c, vr_v, vb, vr_i, ib = fmu.component, v_in.vr, v_in.buf, i_out.vr, i_out.buf
    w = 2.0 * math.pi * FREQUENCY
    i_ref = np.empty(n_steps)
    for k in range(n_steps):
        t = k * h
        vb[0] = AMPLITUDE * math.sin(w * t)
        set_real(c, vr_v, 1, vb)
        do_step(c, t, h, fmi2True)
        get_real(c, vr_i, 1, ib)
        i_ref[k] = ib[0]
    return i_ref


def fed_loop(mod, mod_file, fed, motor_file, n_steps, h=H):
    """Gauss-Seidel on initialized instances: v_ref -> modulator.doStep -> v_out -> motor.v_a ->
    motor.doStep. Returns (i_a_avg of the fed motor, v_out) per step. An FMI call that fails
    raises fmpy's FMICallException with `.instance` = "modulator" or "fed motor"."""
    m_in, m_out = Port(mod, mod_file, "v_ref"), Port(mod, mod_file, "v_out")
    f_in, f_out = Port(fed, motor_file, "v_a"), Port(fed, motor_file, "i_a_avg")
    m_set, m_get, m_step, mc = mod.fmi2SetReal, mod.fmi2GetReal, mod.fmi2DoStep, mod.component
    f_set, f_get, f_step, fc = fed.fmi2SetReal, fed.fmi2GetReal, fed.fmi2DoStep, fed.component
    m_vr_in, m_vr_out, vbuf = m_in.vr, m_out.vr, m_in.buf
    f_vr_in, f_vr_out, ibuf = f_in.vr, f_out.vr, f_out.buf
    w = 2.0 * math.pi * FREQUENCY
    i = np.empty(n_steps)
    v = np.empty(n_steps)
    instance = "modulator"
    try:
        for k in range(n_steps):
            t = k * h
            vbuf[0] = AMPLITUDE * math.sin(w * t)
            instance = "modulator"
            m_set(mc, m_vr_in, 1, vbuf)
            m_step(mc, t, h, fmi2True)
            m_get(mc, m_vr_out, 1, vbuf)        # vbuf now holds v_out
            instance = "fed motor"
            f_set(fc, f_vr_in, 1, vbuf)
            f_step(fc, t, h, fmi2True)
            f_get(fc, f_vr_out, 1, ibuf)
            i[k] = ibuf[0]
            v[k] = vbuf[0]
    except FMICallException as exc:
        exc.instance = instance
        raise
    return i, v


@functools.lru_cache(maxsize=8)
def reference_voltages(n_steps, h=H):
    """v_ref(t_k), t_k = k·h, k < n_steps, computed with math.sin as the one-tick loops do (the
    DELSIG bitstream depends on the last bit of its input: block runs must feed the same
    doubles). Computed once per (n_steps, h); read-only."""
    w = 2.0 * math.pi * FREQUENCY
    v = np.array([AMPLITUDE * math.sin(w * (k * h)) for k in range(n_steps)])
    v.flags.writeable = False
    return v


@functools.lru_cache(maxsize=8)
def _reference_for_views(n_steps, h=H):
    """reference_voltages as a writable array (ctypes views need one), made once per run length:
    the block loops pass its blocks to fmi3SetFloat64, which only reads them."""
    return reference_voltages(n_steps, h).copy()


def _blocks(n_steps, n):
    if n_steps % n:
        raise ValueError(f"samples_per_step = {n} does not divide the run's {n_steps} ticks")
    return n_steps // n


def ideal_block_loop(fmu, motor_file, n_steps, n, h=H, out=None):
    """ideal_loop in steps of n ticks (FMI 3.0 block ports): v_a_block = v_ref(t_k) of each tick,
    i_a_block = the current averaged over each tick. The same per-tick values as ideal_loop.
    `out`: an array of n_steps to fill (default: a new one)."""
    blocks = _blocks(n_steps, n)
    v = _reference_for_views(n_steps, h)
    v_in, i_out = BlockPort(fmu, motor_file, n, "v_a_block"), BlockPort(fmu, motor_file, n, "i_a_block")
    i_ref = np.empty(n_steps) if out is None else out
    v_blocks, i_blocks = v_in.views(v), i_out.views(i_ref)
    for b in range(blocks):
        v_in.set_view(v_blocks[b])
        fmu.doStep(b * n * h, n * h)
        i_out.get_view(i_blocks[b])
    return i_ref


def fed_block_loop(mod, mod_file, fed, motor_file, n_steps, n, h=H):
    """fed_loop in steps of n ticks (FMI 3.0 block ports), Gauss-Seidel per step: v_ref_block ->
    modulator -> v_out_block (the level of each tick) -> v_a_block -> motor -> i_a_block. The
    same per-tick levels and currents as fed_loop. A failing call raises FMICallException with
    `.instance` as fed_loop."""
    currents, levels = fed_block_loop_many(mod, mod_file, [fed], motor_file, n_steps, n, h)
    return currents[0], levels


def fed_block_loop_many(mod, mod_file, feds, motor_file, n_steps, n, h=H, out=None):
    """fed_block_loop with one modulator driving several motors (`feds`, e.g. one per slip):
    the modulator does not see the motors, so each motor's currents are those of a run of its
    own with the same modulator. Returns (the currents of each motor, the levels), into `out`
    (len(feds) + 1 arrays of n_steps: the currents, then the levels) if given."""
    blocks = _blocks(n_steps, n)
    v = _reference_for_views(n_steps, h)
    m_in, m_out = BlockPort(mod, mod_file, n, "v_ref_block"), BlockPort(mod, mod_file, n, "v_out_block")
    ports = [(fed, BlockPort(fed, motor_file, n, "v_a_block"), BlockPort(fed, motor_file, n, "i_a_block"))
             for fed in feds]
    if out is None:
        out = [np.empty(n_steps) for _ in range(len(feds) + 1)]
    currents, levels = out[:len(feds)], out[len(feds)]
    v_blocks, level_blocks = m_in.views(v), m_out.views(levels)
    current_blocks = [f_out.views(i) for (_, _, f_out), i in zip(ports, currents)]
    instance = "modulator"
    try:
        for b in range(blocks):
            t = b * n * h
            instance = "modulator"
            m_in.set_view(v_blocks[b])
            mod.doStep(t, n * h)
            m_out.get_view(level_blocks[b])
            instance = "fed motor"
            for (fed, f_in, f_out), i_blocks in zip(ports, current_blocks):
                f_in.set_view(level_blocks[b])
                fed.doStep(t, n * h)
                f_out.get_view(i_blocks[b])
    except FMICallException as exc:
        exc.instance = instance
        raise
    return currents, levels


def modulator_status(mod, mod_file):
    """overload, y_peak and switching_rate of a modulator instance after its run."""
    out = dict(zip(["y_peak", "switching_rate"], get_reals(mod, mod_file, "y_peak", "switching_rate")))
    out["overload"] = get_booleans(mod, mod_file, "overload")[0]
    return out


def simulate_ideal(motor_path, slip, n_steps=N_STEPS, samples_per_step=None, out=None):
    """i_a_avg per tick of a linearized motor fed v_ref itself (the ideal drive); one tick per
    step, or blocks of `samples_per_step` ticks (an FMI 3.0 `motor_path`, into `out` if given)."""
    motor = open_fmu(str(motor_path))
    # The role of a fed motor's instance (reset in between): a process creates one fewer.
    fmu = motor.reused("fed0", {**LINEARIZED, "slip": slip}, samples_per_step=samples_per_step)
    try:
        if samples_per_step is None:
            return ideal_loop(fmu, motor, n_steps)
        return ideal_block_loop(fmu, motor, n_steps, samples_per_step, out=out)
    finally:
        release(fmu)


def simulate_fed(modulator_path, motor_path, design_params, slip, n_steps=N_STEPS, samples_per_step=None):
    """Gauss-Seidel: v_ref -> modulator.doStep -> v_out -> motor.v_a -> motor.doStep, one tick per
    step or blocks of `samples_per_step` ticks (FMI 3.0 FMUs). Returns (i_a_avg of the fed
    motor, modulator v_out) per tick, and the modulator's status."""
    mod_file, motor_file = open_fmu(str(modulator_path)), open_fmu(str(motor_path))
    mod = mod_file.reused("modulator", design_params, samples_per_step=samples_per_step)
    try:
        fed = motor_file.reused("fed0", {**LINEARIZED, "slip": slip}, samples_per_step=samples_per_step)
    except Exception:
        release(mod)
        raise
    try:
        if samples_per_step is None:
            i, v = fed_loop(mod, mod_file, fed, motor_file, n_steps)
        else:
            i, v = fed_block_loop(mod, mod_file, fed, motor_file, n_steps, samples_per_step)
        status = modulator_status(mod, mod_file)
    finally:
        release(mod)
        release(fed)
    return i, v, status


def table2_cell(design, slip, modulator_path=MODULATOR_FMU, motor_path=MOTOR_FMU, n_steps=N_STEPS,
                samples_per_step=None):
    """SNR (dB) of one Table II cell: design key (e.g. "motor_fir_0.6") at the motor's slip."""
    params = next(p for k, _, p in DESIGNS if k == design)
    i, _, _ = simulate_fed(modulator_path, motor_path, params, slip, n_steps, samples_per_step)
    return snr_db(i, simulate_ideal(motor_path, slip, n_steps, samples_per_step))


def simulate_design(modulator_path, motor_path, design_params, slips, n_steps, samples_per_step, out=None):
    """simulate_fed for every slip of `slips` with one modulator run on blocks (FMI 3.0 FMUs): one
    linearized motor per slip on the same levels. Returns [(i_a_avg, v_out, status) per slip],
    the arrays `out` if given (as fed_block_loop_many)."""
    mod_file, motor_file = open_fmu(str(modulator_path)), open_fmu(str(motor_path))
    mod = mod_file.reused("modulator", design_params, samples_per_step=samples_per_step)
    feds = []
    try:
        for j, slip in enumerate(slips):
            feds.append(motor_file.reused(f"fed{j}", {**LINEARIZED, "slip": slip},
                                          samples_per_step=samples_per_step))
        currents, v = fed_block_loop_many(mod, mod_file, feds, motor_file, n_steps, samples_per_step, out=out)
        status = modulator_status(mod, mod_file)
    finally:
        release(mod)
        for fed in feds:
            release(fed)
    return [(i, v, status) for i in currents]


#: table2's arrays on blocks, per task and run length, reused by this process from run to run:
#: a fresh array of a run (~1 MB) costs ~250 page faults as it is first written, ~1.5 ms per
#: Table II cell. table2 copies what it returns out of them.
_RUN_ARRAYS = {}


def clear_run_arrays():
    """Frees the arrays table2 keeps for its next run (a fresh process's state)."""
    _RUN_ARRAYS.clear()


def _run_arrays(task, n_steps, count):
    key = (task, n_steps)
    if key not in _RUN_ARRAYS:
        _RUN_ARRAYS[key] = [np.empty(n_steps) for _ in range(count)]
    return _RUN_ARRAYS[key]


def _task(args):
    """One unit of work for the pool: ('ideal', j), ('design', i) or ('cell', i, j)."""
    kind, modulator_path, motor_path, idx, n_steps, samples_per_step = args
    t0 = time.perf_counter()
    blocks = samples_per_step is not None
    if kind == "ideal":
        out = simulate_ideal(motor_path, SLIPS[idx[0]], n_steps, samples_per_step,
                             out=_run_arrays(args[:4], n_steps, 1)[0] if blocks else None)
    elif kind == "design":
        out = simulate_design(modulator_path, motor_path, DESIGNS[idx[0]][2], SLIPS, n_steps, samples_per_step,
                              out=_run_arrays(args[:4], n_steps, len(SLIPS) + 1))
    else:
        i, j = idx
        out = simulate_fed(modulator_path, motor_path, DESIGNS[i][2], SLIPS[j], n_steps, samples_per_step)
    return kind, idx, out, time.perf_counter() - t0


def table2(modulator_path=MODULATOR_FMU, motor_path=MOTOR_FMU, processes=2, n_steps=N_STEPS,
           keep_traces=((0, 0), (3, 0)), progress=True, samples_per_step=None):
    """12 cells of Table II by co-simulation; the ideal motor is simulated once per slip. One
    tick per step (FMI 2.0 or 3.0 FMUs), or blocks of `samples_per_step` ticks (FMI 3.0).
    Returns SNR (4x3), per-cell wall times, modulator status and the requested traces."""
    modulator_path, motor_path = str(modulator_path), str(motor_path)
    open_fmu(modulator_path), open_fmu(motor_path)  # extract once, before forking
    tasks = [("ideal", modulator_path, motor_path, (j,), n_steps, samples_per_step) for j in range(len(SLIPS))]
    if samples_per_step is None:
        tasks += [("cell", modulator_path, motor_path, (i, j), n_steps, samples_per_step)
                  for i in range(len(DESIGNS)) for j in range(len(SLIPS))]
    else:
        # On blocks a design's modulator runs once for its three cells (one motor per slip).
        tasks += [("design", modulator_path, motor_path, (i,), n_steps, samples_per_step)
                  for i in range(len(DESIGNS))]
    # the ideal run steps one FMU where a cell steps two
    weight = {"ideal": 0.5, "cell": 1.0, "design": 1.0 + len(SLIPS) / 2}
    total_w = sum(weight[t[0]] for t in tasks)

    i_ref, i_fed, status, cell_time, ideal_time, traces = {}, {}, {}, {}, {}, {}
    t0 = time.perf_counter()
    done_w = 0.0
    processes = max(1, min(int(processes), len(tasks)))
    if processes > 1:
        pool = multiprocessing.get_context("fork").Pool(processes)
        results = pool.imap_unordered(_task, tasks, chunksize=1)
    else:
        pool, results = None, map(_task, tasks)
    try:
        for n, (kind, idx, out, dt) in enumerate(results, 1):
            done_w += weight[kind]
            if kind == "ideal":
                i_ref[idx[0]] = out
                ideal_time[idx[0]] = dt
                what = f"ideal reference motor, σ={SLIPS[idx[0]]}"
            elif kind == "design":
                for j, cell in enumerate(out):
                    i_fed[idx[0], j], status[idx[0], j] = cell[0], cell[2]
                    if (idx[0], j) in keep_traces:
                        traces[idx[0], j] = {"i": cell[0].copy(), "v": cell[1].copy()}
                    cell_time[idx[0], j] = dt / len(out)     # the shared run's time, per cell
                what = f"{DESIGNS[idx[0]][0]} @ every σ"
            else:
                i_fed[idx], status[idx] = out[0], out[2]
                if idx in keep_traces:
                    traces[idx] = {"i": out[0], "v": out[1]}
                cell_time[idx] = dt
                what = f"{DESIGNS[idx[0]][0]} @ σ={SLIPS[idx[1]]}"
            if progress:
                el = time.perf_counter() - t0
                eta = el / done_w * (total_w - done_w)
                log(f"  [Table II {n:2d}/{len(tasks)}] {what:<28s} {dt:5.1f} s | "
                    f"elapsed {el:5.1f} s | remaining ~{eta:4.0f} s")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    wall = time.perf_counter() - t0

    snr = np.zeros((len(DESIGNS), len(SLIPS)))
    for (i, j), cur in i_fed.items():
        snr[i, j] = snr_db(cur, i_ref[j])
    for idx in traces:
        traces[idx]["i_ref"] = i_ref[idx[1]].copy()
    return {"snr": snr, "wall_s": wall, "cell_s": cell_time, "ideal_s": ideal_time,
            "status": status, "traces": traces, "processes": processes, "samples_per_step": samples_per_step,
            "signal_rms": {j: float(np.sqrt(np.mean(r[K_START:] ** 2))) for j, r in i_ref.items()}}


# ---------------------------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------------------------
def write_table1_csv(path, t1):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["row", "design", "design_slip", "eval_slip", "snr_paper_convention_db",
                    "snr_physical_db", "paper_db", "diff_db"])
        for i, (key, _, params) in enumerate(DESIGNS):
            for j, s in enumerate(SLIPS):
                w.writerow([i + 1, key, params.get("design_slip", ""), s,
                            f"{t1['paper_convention'][i, j]:.4f}", f"{t1['physical'][i, j]:.4f}",
                            f"{PAPER_TABLE1[i, j]:.2f}",
                            f"{t1['paper_convention'][i, j] - PAPER_TABLE1[i, j]:+.4f}"])


def write_table2_csv(path, t2):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["row", "design", "design_slip", "slip", "snr_db", "paper_db", "diff_db",
                    "overload", "wall_s"])
        for i, (key, _, params) in enumerate(DESIGNS):
            for j, s in enumerate(SLIPS):
                w.writerow([i + 1, key, params.get("design_slip", ""), s, f"{t2['snr'][i, j]:.4f}",
                            f"{PAPER_TABLE2[i, j]:.2f}", f"{t2['snr'][i, j] - PAPER_TABLE2[i, j]:+.4f}",
                            int(t2["status"][(i, j)]["overload"]), f"{t2['cell_s'][(i, j)]:.2f}"])
