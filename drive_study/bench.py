"""Wall-clock benchmarks of the Python side (`scripts/bench` runs this after the Rust bench):

  table2_fmpy_blocks_s     Table II (12 cells + 3 references) through fmpy, FMI 3.0 FMUs in
                           steps of 1000 ticks (block ports), one process, as a fresh master:
                           the FMUs extracted and instantiated again
  table2_fmpy_blocks_warm_s  the same run again in the same process (extraction and instances
                           reused, as a script that runs the study more than once)
  table2_fmpy_one_tick_s   the same, FMI 2.0 FMUs one tick per fmi2DoStep, 2 processes
  table2_pydsm_s           the paper authors' monolithic pipeline on the same cells: pydsm's
                           simulateDSM on each FMU NTF, scipy.signal.lfilter through Ŷ(z)
                           (bilinear eq. (2)) for the fed and the ideal current
  three_phase_fmpy_blocks_s  Table III + the load step through fmpy with blocks, 2 processes
  pwm_cell_s / dsm_cell_s  one cell of Table IV (three legs + the nonlinear motor, 0.7 s, blocks
                           of 10 ms): PWM natural sampling at f_c = 30 kHz, ΔΣ (DELSIG) at fs =
                           100 kHz — both about 60 kHz switching
  sweep_100_cells_s        the 100-cell sweep of docs/sweeps.md on a LocalCluster of 2 workers (blocks)
  reproduce_study_s        `python -m drive_study` as scripts/reproduce runs it (every table,
                           figure and the report), in a fresh process
  table5_s                 Table V's part of it (as the study prints it)
  scripts_test_native_s    the last `scripts/test` run's native part (before the platform
                           checks), with its stages, as it recorded them in target/

Usage: python -m drive_study.bench [--quick] [--no-sweep] [--no-study]   (median of the runs, min…max)
"""
import argparse
import json
import math
import pathlib
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

from . import pwm, tables, three_phase
from .fmu import ROOT, fmu_file, open_fmu
from .paper import AMPLITUDE, DESIGNS, FREQUENCY, K_START, N_STEPS, SLIPS, H, snr_db

#: reproduce_study_s: the study's 35 s before Table V and Table V's own 90 s
TARGETS = {"three_phase_fmpy_blocks_s": 1.5, "sweep_100_cells_s": 3.0, "reproduce_study_s": 35.0 + 90.0,
           "table5_s": 90.0, "scripts_test_native_s": 720.0}
#: lower bounds: how many times faster than the monolithic pipeline Table II runs through fmpy.
#: The pipeline's time is its computation with its set-up done (library imported, NTFs given),
#: like for like with the warm run; the fresh master's ratio is printed without a target.
RATIO_TARGETS = {"table2_fmpy_blocks_s": None, "table2_fmpy_blocks_warm_s": 2.5}
SWEEP_100 = ["--ntf", "delsig,motor_fir", "--order", "3,4,5,6", "--h-inf", "1.3,1.5", "--fir-order", "8,16",
             "--design-slip", "0.043,0.2,0.6", "--slip", "0.043,0.1,0.2,0.4,0.6", "--workers", "2"]


def table2_blocks():
    tables.table2(fmu_file("DeltaSigmaModulator", fmi3=True), fmu_file("InductionMotor", fmi3=True),
                  processes=1, keep_traces=(), progress=False, samples_per_step=1000)


def table2_one_tick():
    tables.table2(processes=2, keep_traces=(), progress=False)


def yhat(slip, fs=1.0 / H, Rs=17.7, Rr=13.8, Ls=0.4592, Lr=0.457, Lm=0.4425):
    """Ŷ(z) = Y(s) of eq. (2) through the bilinear transform at fs: (b, a)."""
    from scipy.signal import bilinear
    delta = 1.0 - Lm ** 2 / (Ls * Lr)
    return bilinear([slip / Ls, Rr / (Ls * Lr)], [slip * delta, Rr / Lr + slip * Rs / Ls, Rr * Rs / (Lr * Ls)], fs)


def fmu_ntfs():
    """The zeros and poles of the four Table II designs, from the modulator FMU."""
    out = {}
    for key, _, params in DESIGNS:
        ntf = tables.predict(tables.MODULATOR_FMU, params, 0.2)["ntf"]
        out[key] = (np.array([complex(*z) for z in ntf["zeros"]]), np.array([complex(*p) for p in ntf["poles"]]))
    return out


def table2_pydsm(ntfs):
    """The 12 cells by pydsm + lfilter: the time of what a monolithic script does."""
    from pydsm.delsig import simulateDSM
    from scipy.signal import lfilter
    w = 2.0 * math.pi * FREQUENCY
    v_ref = np.array([AMPLITUDE * math.sin(w * (k * H)) for k in range(N_STEPS)])
    filters = {s: yhat(s) for s in SLIPS}
    refs = {s: lfilter(*filters[s], v_ref) for s in SLIPS}
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for key, (z, p) in ntfs.items():
            v = simulateDSM(v_ref / 320.0, (z, p, 1.0), 2)[0] * 320.0
            for s in SLIPS:
                out[key, s] = snr_db(lfilter(*filters[s], v), refs[s], K_START)
    return out


def three_phase_blocks():
    three_phase.study_three_phase(processes=2, progress=False, samples_per_step=1000)


def pwm_cell():
    pwm.run_cell("pwm", "pwm_natural", 30e3, 1.366)


def dsm_cell():
    pwm.run_cell("dsm", "delsig", 100e3, 1.366)


def sweep_100():
    out = pathlib.Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        t0 = time.perf_counter()
        subprocess.run([str(ROOT / "scripts" / "sweep"), *SWEEP_100, "--out", str(out)], check=True,
                       capture_output=True, text=True)
        return time.perf_counter() - t0
    finally:
        shutil.rmtree(out, ignore_errors=True)


def reproduce_study():
    """Seconds of the study scripts/reproduce runs, into a scratch directory, and of its Table V
    (as it prints it; None if it printed none)."""
    out = pathlib.Path(tempfile.mkdtemp(prefix="bench-study-"))
    try:
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "drive_study", "--out", str(out)], check=True,
                             capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        m = re.search(r"Table V ([0-9.]+) s", run.stdout)
        return seconds, float(m.group(1)) if m else None
    finally:
        shutil.rmtree(out, ignore_errors=True)


def test_stages(path=ROOT / "target" / "test-stages.tsv"):
    """The stages (name, seconds) the last scripts/test recorded, or [] if it has not run here."""
    if not path.exists():
        return []
    rows = [line.split("\t") for line in path.read_text().splitlines() if "\t" in line]
    return [(name, int(seconds)) for name, seconds in rows]


def timed(fn, runs, fresh=True):
    walls = []
    for _ in range(runs):
        if fresh:
            open_fmu.cache_clear()      # a fresh master: extract the FMUs again,
            tables.clear_run_arrays()   # instantiate them and allocate its arrays
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
    return walls


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m drive_study.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one run of each (default: 3, the sweep once)")
    ap.add_argument("--no-sweep", action="store_true", help="skip the 100-cell sweep (about 2 s)")
    ap.add_argument("--no-study", action="store_true", help="skip the reproduce study (about 25 s)")
    args = ap.parse_args(argv)
    runs = 1 if args.quick else 3
    ntfs = fmu_ntfs()
    results = {
        "table2_fmpy_blocks_s": timed(table2_blocks, runs),
        "table2_fmpy_blocks_warm_s": timed(table2_blocks, runs, fresh=False),
        "table2_fmpy_one_tick_s": timed(table2_one_tick, 1),
        "table2_pydsm_s": timed(lambda: table2_pydsm(ntfs), runs),
        "three_phase_fmpy_blocks_s": timed(three_phase_blocks, 1 if args.quick else 2),
        "pwm_cell_s": timed(pwm_cell, runs),
        "dsm_cell_s": timed(dsm_cell, runs),
    }
    if not args.no_sweep:
        results["sweep_100_cells_s"] = [sweep_100()]
    if not args.no_study:
        study, table5 = reproduce_study()
        results["reproduce_study_s"] = [study]
        if table5 is not None:
            results["table5_s"] = [table5]
    stages = test_stages()
    native = [s for name, s in stages if name == "native part"]
    if native:
        print("the last scripts/test here (target/test-stages.tsv):")
        for name, seconds in stages:
            print(f"  {name:<34s} {seconds:5d} s")
        results["scripts_test_native_s"] = [float(native[0])]
    med = {k: statistics.median(v) for k, v in results.items()}
    print(f"{'figure':<28} {'median':>9} {'min…max':>17} {'runs':>4} {'target':>8}")
    for k, v in results.items():
        target = TARGETS.get(k)
        verdict = "" if target is None else ("MET" if med[k] <= target else "MISSED")
        print(f"{k:<28} {med[k]:9.3f} {min(v):8.3f}…{max(v):<8.3f} {len(v):4d} "
              f"{'' if target is None else f'≤ {target:g}':>8} {verdict}")
    print(f"ratio one tick / blocks {med['table2_fmpy_one_tick_s'] / med['table2_fmpy_blocks_s']:.1f}")
    for k, target in RATIO_TARGETS.items():
        ratio = med["table2_pydsm_s"] / med[k]
        med[f"pydsm_over_{k}"] = ratio
        verdict = "" if target is None else f" (target ≥ {target:g}) {'MET' if ratio >= target else 'MISSED'}"
        print(f"ratio pydsm / {k}: {ratio:.2f}{verdict}")
    print(json.dumps({k: round(x, 4) for k, x in med.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
