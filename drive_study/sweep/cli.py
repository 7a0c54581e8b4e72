"""`python -m drive_study.sweep` (`scripts/sweep`): the command line of the design sweeps."""
import argparse
import json
import math
import os
import pathlib
import time

from ..fmu import fmu_file, open_fmu
from .cluster import log, run_dask
from .grid import PARAMS, bool_list, build_grid, cell_key, float_list, fmu_defaults, int_list, ntf_list, resolve_ntf
from .plot import plot
from .store import RETRIED, RowAppender, fingerprint, read_rows, write_parquet, write_rows
from .summary import _designs, _plural, write_summary

MOTOR_KEYS = ("Rs", "Rr", "Ls", "Lr", "Lm")   # motor `Rs` … ; modulator `motor_Rs` …


def _cores():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def parser():
    p = argparse.ArgumentParser(
        # scripts/sweep names itself; `python -m drive_study.sweep` is the same program
        prog=os.environ.get("DRIVE_STUDY_SWEEP_PROG", "python -m drive_study.sweep"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Design-space sweep of the ΔΣ-modulated induction motor drive on Dask.\n\n"
            "The grid is the Cartesian product of the comma-separated lists below; an option left\n"
            "out takes the FMU's default (its start value in the modelDescription). A parameter\n"
            "that does not apply to a design family is not multiplied in and is empty in the CSV:\n"
            "  delsig    (ntf_design = 1): --order --osr --h-inf --levels --fs\n"
            "  motor_fir (ntf_design = 2): --fir-order --design-slip --band-zero --h-inf --levels --fs\n"
            "and every design runs at every --slip.\n\n"
            "Each cell is one Table II-style co-simulation through the FMI 3.0 FMUs\n"
            "dist/fmi3/DeltaSigmaModulator.fmu and dist/fmi3/InductionMotor.fmu in block steps\n"
            "(--one-tick: dist/*.fmu, one tick per fmi2DoStep, h = 1/fs): modulator (eval_slip = slip)\n"
            "-> linearized motor at slip, Gauss-Seidel, v_ref = 190*sin(2*pi*50*t), and a reference motor fed\n"
            "v_ref; SNR of i_a_avg over [skip, seconds). A cell whose design is infeasible or\n"
            "whose step fails is a row with the FMU's message in `error`; the sweep goes on."),
        epilog=(
            "outputs in --out DIR:\n"
            "  sweep.csv      one row per cell: ntf_design order osr h_inf fir_order design_slip\n"
            "                 band_zero levels fs slip snr_db predicted_snr_db switching_rate y_peak\n"
            "                 overload wall_s error (rows are appended as cells finish)\n"
            "  sweep.parquet  the same table, if pyarrow is installed\n"
            "  sweep.png      SNR heatmaps (design x slip) and SNR against switching rate\n"
            "  summary.md     the best design per slip and for the worst case over the slips\n"
            "  sweep.json     --seconds, --skip, the motor and the FMUs' SHA-256 of these cells\n\n"
            "Re-running with the same --out skips the cells already in sweep.csv (an interrupted\n"
            "sweep resumes; a larger grid runs only the new cells). sweep.png and summary.md\n"
            "cover the cells of the grid given on this command line.\n\n"
            "example:\n"
            "  scripts/sweep --ntf delsig,motor_fir --order 3,4,5 --h-inf 1.3,1.5 \\\n"
            "                --fir-order 8,16 --design-slip 0.043,0.2,0.6 --slip 0.043,0.2,0.6 \\\n"
            "                --workers 2 --out results/sweep"))
    g = p.add_argument_group("grid (comma-separated lists)")
    g.add_argument("--ntf", type=ntf_list, metavar="LIST",
                   help="NTF design families: delsig (DELSIG synthesizeNTF), motor_fir (the motor-aware "
                        "FIR NTF); default: the FMU's ntf_design (delsig)")
    g.add_argument("--order", type=int_list, metavar="LIST",
                   help="DELSIG order (delsig only); default: the FMU's order (4)")
    g.add_argument("--osr", type=float_list, metavar="LIST",
                   help="DELSIG over-sampling ratio (delsig only); default 1000")
    g.add_argument("--h-inf", dest="h_inf", type=float_list, metavar="LIST",
                   help="max NTF gain H_inf (both families); default 1.5")
    g.add_argument("--fir-order", dest="fir_order", type=int_list, metavar="LIST",
                   help="FIR NTF order (motor_fir only); default 8")
    g.add_argument("--design-slip", dest="design_slip", type=float_list, metavar="LIST",
                   help="slip at which the motor admittance weights the FIR design (motor_fir only); "
                        "default 0.2")
    g.add_argument("--band-zero", dest="band_zero", type=bool_list, metavar="LIST",
                   help="0/1: FIR design constrained to NTF(e^jw0) = 0 at the supply frequency "
                        "(motor_fir only; the FMU's fir_band_zero; a 1 on an FMU without that "
                        "parameter gives rows with an error); default 0")
    g.add_argument("--levels", type=int_list, metavar="LIST",
                   help="quantizer levels L (quantizer_levels); default 2")
    g.add_argument("--fs", type=float_list, metavar="LIST",
                   help="modulator clock [Hz] (the tick 1/fs; steps of up to 1000 ticks, one with --one-tick); default 100e3")
    g.add_argument("--slip", type=float_list, metavar="LIST",
                   help="slip of the linearized motor (and the modulator's eval_slip, so that "
                        "predicted_snr_db is for that slip); default: the motor FMU's slip (0.2)")
    r = p.add_argument_group("co-simulation")
    r.add_argument("--seconds", type=float, default=1.2, metavar="S",
                   help="simulated time per cell [s] (default 1.2)")
    r.add_argument("--skip", type=float, default=0.2, metavar="S",
                   help="start of the SNR window [s]: the SNR is over [skip, seconds) (default 0.2)")
    r.add_argument("--motor-params", dest="motor_params", metavar="FILE",
                   help="JSON object of motor parameters {\"Rs\": …, \"Rr\": …, \"Ls\": …, \"Lr\": …, "
                        "\"Lm\": …} (Ohm, H; any subset), applied to both motors (Rs …) and to the "
                        "modulator's design and prediction (motor_Rs …); default: the FMUs' defaults")
    r.add_argument("--one-tick", dest="one_tick", action="store_true",
                   help="the FMI 2.0 FMUs (dist/*.fmu), one tick per fmi2DoStep, instead of the FMI 3.0 "
                        "FMUs (dist/fmi3/*.fmu) in steps of up to 1000 ticks through their block ports "
                        "(the same cells bit for bit, about 30 times faster)")
    r.add_argument("--modulator", default=None, metavar="FMU",
                   help="modulator FMU, FMI 2.0 or 3.0 (default dist/fmi3/DeltaSigmaModulator.fmu; --one-tick: the FMI 2.0 one)")
    r.add_argument("--motor", default=None, metavar="FMU",
                   help="motor FMU, FMI 2.0 or 3.0 (default dist/fmi3/InductionMotor.fmu; --one-tick: dist/InductionMotor.fmu)")
    d = p.add_argument_group("Dask")
    x = d.add_mutually_exclusive_group()
    x.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"run on a LocalCluster of N single-threaded worker processes "
                        f"(default: the number of cores, {_cores()} here)")
    x.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://host:8786 (`dask scheduler` + "
                        "`dask worker`); this package is shipped with client.upload_file; "
                        "the FMU paths must be readable by the workers unless --upload-fmus")
    d.add_argument("--upload-fmus", dest="upload_fmus", action="store_true",
                   help="with --scheduler: ship both FMUs to the workers with client.upload_file "
                        "(for workers that do not see --modulator/--motor)")
    o = p.add_argument_group("output")
    o.add_argument("--out", default="results/sweep", metavar="DIR",
                   help="output directory (default results/sweep); cells already in DIR/sweep.csv "
                        "are not run again")
    o.add_argument("--fresh", action="store_true",
                   help="discard the results already in DIR (needed when --seconds, --skip, "
                        "--motor-params or the FMUs differ from those of DIR's cells)")
    return p


def read_motor_params(path):
    if not path:
        return {}
    try:
        raw = json.loads(pathlib.Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SystemExit(f"--motor-params {path}: {exc}") from None
    if not isinstance(raw, dict):
        raise SystemExit(f"--motor-params {path}: expected a JSON object")
    out = {}
    for k, v in raw.items():
        key = k[len("motor_"):] if k.startswith("motor_") else k
        if key not in MOTOR_KEYS:
            raise SystemExit(f"--motor-params {path}: unknown parameter {k!r} (expected {', '.join(MOTOR_KEYS)})")
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise SystemExit(f"--motor-params {path}: {k} must be a finite number")
        out[key] = float(v)
    return {k: out[k] for k in MOTOR_KEYS if k in out}


def main(argv=None):
    args = parser().parse_args(argv)
    if args.seconds <= 0 or not 0 <= args.skip < args.seconds:
        raise SystemExit("need 0 <= --skip < --seconds")
    if args.workers is not None and args.workers < 1:
        raise SystemExit("--workers must be >= 1")
    if args.upload_fmus and not args.scheduler:
        raise SystemExit("--upload-fmus goes with --scheduler (a LocalCluster reads the FMUs in place)")
    args.workers = args.workers or _cores()
    fmi3 = not args.one_tick
    args.modulator = str(pathlib.Path(args.modulator or fmu_file("DeltaSigmaModulator", fmi3=fmi3)).resolve())
    args.motor = str(pathlib.Path(args.motor or fmu_file("InductionMotor", fmi3=fmi3)).resolve())
    for f in (args.modulator, args.motor):
        if not os.path.isfile(f):
            raise SystemExit(f"{f} missing: run scripts/build-fmus first")
    motor = read_motor_params(args.motor_params)

    mod_file, motor_file = open_fmu(args.modulator), open_fmu(args.motor)
    defaults = fmu_defaults(mod_file, motor_file)
    if args.ntf:
        args.ntf = resolve_ntf(args.ntf, mod_file.selectors["ntf_design"])
    lists = {c: getattr(args, {"ntf_design": "ntf"}.get(c, c)) or defaults[c] for c in PARAMS}
    cells = build_grid(lists)
    for c in cells:
        n, k = int(round(args.seconds * c["fs"])), int(round(args.skip * c["fs"]))
        if not 0 <= k < n:
            raise SystemExit(f"fs = {c['fs']:g}: the SNR window [skip, seconds) holds no step")

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, meta_path = out / "sweep.csv", out / "sweep.json"
    fp = fingerprint(args, motor)
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else None
    if args.fresh:
        for name in ("sweep.csv", "sweep.parquet", "sweep.json"):
            (out / name).unlink(missing_ok=True)
        meta = None
    elif csv_path.exists() and (meta is None or meta.get("fingerprint") != fp):
        old = (meta or {}).get("fingerprint", {})
        diff = [k for k in fp if old.get(k) != fp[k]] or ["sweep.json missing"]
        raise SystemExit(f"{out} holds cells of another sweep (different: {', '.join(diff)}); "
                         f"use another --out, or --fresh to discard them")
    done = {}
    for r in read_rows(csv_path):
        if not str(r.get("error") or "").startswith(RETRIED):
            done[cell_key(r)] = r
    pending = [c for c in cells if cell_key(c) not in done]
    n_cached = len(cells) - len(pending)
    log(f"sweep: {len(cells)} cells ({_plural(len(_designs(cells)), 'design')} × "
        f"{_plural(len(lists['slip']), 'slip')}), "
        f"{n_cached} already done in {out}, {len(pending)} to run")
    meta = meta or {"fingerprint": fp, "runs": []}
    meta["fingerprint"] = fp
    meta_path.write_text(json.dumps(meta, indent=1))

    run_info, new_rows = None, []
    if pending:
        settings = {"modulator": args.modulator, "motor": args.motor, "seconds": args.seconds,
                    "skip": args.skip, "motor_params": motor, "upload_fmus": args.upload_fmus}
        appender = RowAppender(csv_path)
        try:
            new_rows, run_info = run_dask(args, pending, settings, appender)
        except KeyboardInterrupt:
            log(f"\ninterrupted: the finished cells are in {csv_path}; run again to continue")
            return 130
        finally:
            appender.close()
        for r in new_rows:
            done[cell_key(r)] = r
        meta["runs"].append({"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "grid_cells": len(cells),
                             **{k: v for k, v in run_info.items()}})
        meta_path.write_text(json.dumps(meta, indent=1))
        log(f"sweep: {run_info['cells']} cells in {run_info['compute_s']:.1f} s "
            f"({run_info['cells_per_s']:.2f} cells/s), {run_info['wall_s']:.1f} s with the cluster's start")

    # sweep.csv: this grid's cells in grid order, then any others from earlier runs
    keys = [cell_key(c) for c in cells]
    in_grid = set(keys)
    all_rows = [done[k] for k in keys] + [r for k, r in done.items() if k not in in_grid]
    write_rows(csv_path, all_rows)
    wrote_parquet = write_parquet(out / "sweep.parquet", all_rows)
    grid_rows = [done[k] for k in keys]
    plot(out / "sweep.png", grid_rows)
    write_summary(out / "summary.md", grid_rows, args, motor, run_info, n_cached, len(all_rows),
                  meta.get("runs", []))
    log(f"sweep: wrote {csv_path}" + (", sweep.parquet" if wrote_parquet else "")
        + f", sweep.png, summary.md in {out}")
    return 0
