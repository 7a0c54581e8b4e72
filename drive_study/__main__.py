"""Reproduce Tables I and II and Figs. 2 and 3 of Callegari & Bizzarri (ICECS 2012) through the
FMUs (dist/DeltaSigmaModulator.fmu, dist/InductionMotor.fmu) with fmpy, then the studies beyond
the paper: the coupling (also with dist/ThreePhaseSource.fmu), the three-phase drive, ΔΣ
against PWM (Table IV, with dist/fmi3/PwmModulator.fmu) and vector ΔΣ against per-leg ΔΣ and
PWM with its zero sequences on one fine current grid (Table V, with
dist/fmi3/VectorDeltaSigmaModulator.fmu).

Everything physical comes out of the FMUs:
  * Table I   -- the modulator's calculated parameters `predicted_snr_paper_db` (the paper's
                 convention) and `predicted_snr_db` (physically consistent, 3.01 dB lower);
  * Table II  -- a Gauss-Seidel co-simulation at h = 10 us: modulator -> linearized motor,
                 a second linearized motor fed the ideal reference, step-averaged currents;
  * Fig. 2    -- |Y(j2 pi f)| of the FMU's linearized motor, identified exactly from its pulse
                 response (eq. (2) is overlaid as a check);
  * Fig. 3    -- |NTF| from the b/a coefficients in the modulator's `ntf` JSON string.

Usage:  .venv/bin/python -m drive_study [--out results] [--processes 2] [--dist dist]
"""
import argparse
import os
import pathlib
import sys
import time

from . import coupling, paper, plots, pwm, report, table5, tables, three_phase
from .fmu import DIST, ROOT, fmu_file, open_fmu
from .fmu import SAMPLES_PER_STEP as SAMPLES_PER_STEP_VAR
from .paper import DESIGNS, N_STEPS, PAPER_TABLE1, PAPER_TABLE2, H
from .tables import log

#: the block length of the study's runs: 1000 ticks = 10 ms per step, 120 steps for 1.2 s
SAMPLES_PER_STEP = 1000


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m drive_study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results"), help="output directory (default results/)")
    ap.add_argument("--dist", default=str(DIST), help="directory holding the .fmu files")
    ap.add_argument("--processes", type=int, default=min(2, os.cpu_count() or 1),
                    help="worker processes for Table II (default: 2)")
    ap.add_argument("--samples-per-step", type=int, default=SAMPLES_PER_STEP, metavar="N",
                    help=f"step the FMI 3.0 FMUs (dist/fmi3/) by N ticks through their block ports "
                         f"(default {SAMPLES_PER_STEP}; the cells equal the one-tick run's bit for bit)")
    ap.add_argument("--one-tick", action="store_true",
                    help="the FMI 2.0 FMUs, one modulator tick per fmi2DoStep (the slow path of earlier rounds)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    block = None if args.one_tick else args.samples_per_step
    modulator_path = fmu_file("DeltaSigmaModulator", args.dist)
    motor_path = fmu_file("InductionMotor", args.dist)
    paths = [modulator_path, motor_path]
    if block is not None:   # Table I and the figures use the FMI 2.0 FMUs, the runs the FMI 3.0 ones
        run_paths = fmu_file("DeltaSigmaModulator", args.dist, fmi3=True), fmu_file("InductionMotor", args.dist, fmi3=True)
        paths += list(run_paths)
    else:
        run_paths = modulator_path, motor_path
    for p in paths:
        if not p.exists():
            sys.exit(f"{p} missing: run scripts/build-fmus first")
    if block is not None and SAMPLES_PER_STEP_VAR not in open_fmu(str(run_paths[0])).vars:
        sys.exit(f"{run_paths[0]} has no {SAMPLES_PER_STEP_VAR}: rebuild (scripts/build-fmus) or use --one-tick")

    t_all = time.perf_counter()
    timing = {"load": os.getloadavg()[0]}
    log("Table I: predicted SNR from the modulator FMU (12 cells)")
    t0 = time.perf_counter()
    t1 = tables.table1(modulator_path)
    timing["table1"] = time.perf_counter() - t0
    log(f"  done in {timing['table1']:.2f} s")
    tables.write_table1_csv(out / "table1.csv", t1)

    how = "one tick per step (FMI 2.0)" if block is None else f"steps of {block} ticks (FMI 3.0 block ports)"
    log(f"Table II: co-simulation, 12 cells + 3 ideal references, {N_STEPS} ticks of {H:g} s, {how}, "
        f"{args.processes} process(es)")
    t0 = time.perf_counter()
    t2 = tables.table2(*run_paths, processes=args.processes, samples_per_step=block)
    timing["table2"] = time.perf_counter() - t0
    log(f"  done in {timing['table2']:.1f} s")
    tables.write_table2_csv(out / "table2.csv", t2)

    log("Coupling: SNR against the step size and the master's ordering")
    t0 = time.perf_counter()
    cpl = coupling.coupling_study(args.dist, processes=args.processes, blocks=block is not None)
    timing["coupling"] = time.perf_counter() - t0
    coupling.write_csv(out / "coupling.csv", cpl)
    coupling_md = report.coupling_section(cpl, t2)
    log(f"  done in {timing['coupling']:.1f} s")

    log("Three-phase drive: Table III and the load step (nonlinear motor)")
    t0 = time.perf_counter()
    tp = three_phase.study_three_phase(args.dist, processes=args.processes, samples_per_step=block)
    timing["three_phase"] = time.perf_counter() - t0
    three_phase.write_table3_csv(out / "table3.csv", tp)
    three_phase.write_load_step_csv(out / "load_step.csv", tp)
    plots.fig_load_step(out / "load_step.png", tp)
    three_phase_md, _ = report.three_phase_section(tp)
    coupling_md = coupling_md + "\n" + three_phase_md
    log(f"  done in {timing['three_phase']:.1f} s")

    if fmu_file("PwmModulator", args.dist, fmi3=True).exists():
        log("ΔΣ against PWM: Table IV (three-phase drive, FMI 3.0 block steps)")
        t0 = time.perf_counter()
        p4 = pwm.study_pwm(args.dist, processes=args.processes)
        timing["pwm"] = time.perf_counter() - t0
        pwm.write_table4_csv(out / "table4.csv", p4)
        plots.fig_pwm_vs_dsm(out / "pwm_vs_dsm.png", p4)
        plots.fig_spectra(out / "spectra.png", p4)
        coupling_md = coupling_md + "\n" + report.pwm_section(p4)
        log(f"  done in {timing['pwm']:.1f} s")
    else:
        p4 = None
        log(f"ΔΣ against PWM: skipped, {fmu_file('PwmModulator', args.dist, fmi3=True)} missing (scripts/build-fmus)")

    needed = [fmu_file(n, args.dist, fmi3=True) for n in table5.MODELS]
    if all(p.exists() for p in needed):
        log(f"Table V: vector ΔΣ against per-leg ΔΣ and PWM, one {table5.GRID * 1e6:g} µs current grid (FMI 3.0 block steps)")
        t0 = time.perf_counter()
        p5 = table5.study_table5(args.dist, processes=args.processes)
        p5["cm_grid_bias"] = table5.cm_grid_bias()
        timing["table5"] = time.perf_counter() - t0
        table5.write_table5_csv(out / "table5.csv", p5)
        plots.fig_vector_dsm(out / "vector_dsm.png", p5)
        before = table5.table4_as_read(p4) if p4 is not None else None
        coupling_md = coupling_md + "\n" + report.table5_section(p5, before, "Table IV above (its own grids)")
        log(f"  done in {timing['table5']:.1f} s")
    else:
        log("Table V: skipped, " + ", ".join(str(p) for p in needed if not p.exists()) + " missing (scripts/build-fmus)")

    log("Figures")
    t0 = time.perf_counter()
    worst = plots.fig2_admittance(out / "fig2_admittance.png", motor_path)
    plots.fig3_ntf(out / "fig3_ntf.png", t1["ntf"], fs=open_fmu(str(modulator_path)).start("fs"),
             h_inf=open_fmu(str(modulator_path)).start("h_inf"))
    plots.fig_currents(out / "currents.png", t2["traces"])
    timing["figures"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_all

    checks = paper.conclusions(t1["paper_convention"], t2["snr"])
    obs = paper.observations(t2["snr"])
    bad1, bad2 = report.write_report(out / "report.md", t1, t2, checks, obs, timing, worst,
                              modulator_path, motor_path, coupling_md)

    # summary
    print("\nTable I (paper convention, dB)          σ=0.043        σ=0.2          σ=0.6")
    for i, (_, label, _) in enumerate(DESIGNS):
        print(f"  {label:<36s}" + "".join(
            f"  {t1['paper_convention'][i, j]:6.2f} ({t1['paper_convention'][i, j] - PAPER_TABLE1[i, j]:+.2f})"
            for j in range(3)))
    print("Table II (co-simulation, dB)")
    for i, (_, label, _) in enumerate(DESIGNS):
        print(f"  {label:<36s}" + "".join(
            f"  {t2['snr'][i, j]:6.2f} ({t2['snr'][i, j] - PAPER_TABLE2[i, j]:+.2f})" for j in range(3)))
    print("  (ours (ours − paper))")
    for c in checks:
        print(f"  {'PASS' if c[2] else 'FAIL'}  Table {c[0]}: {c[1]} — {c[3]}")
    print(f"Table I {timing['table1']:.1f} s, Table II {timing['table2']:.1f} s "
          f"({t2['processes']} processes), figures {timing['figures']:.1f} s, total {timing['total']:.1f} s")
    print(f"coupling study {timing['coupling']:.1f} s, three-phase study (Table III + load step) "
          f"{timing['three_phase']:.1f} s" + (f", ΔΣ against PWM {timing['pwm']:.1f} s" if "pwm" in timing else "")
          + (f", Table V {timing['table5']:.1f} s" if "table5" in timing else ""))
    print(f"wrote {out}/table1.csv table2.csv table3.csv table4.csv table5.csv load_step.csv coupling.csv report.md "
          "fig2_admittance.png fig3_ntf.png currents.png load_step.png pwm_vs_dsm.png spectra.png vector_dsm.png")
    ok = not bad1 and not bad2 and all(c[2] for c in checks)
    if not ok:
        print("SOME CELLS OR CONCLUSIONS DO NOT REPRODUCE: see report.md", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
