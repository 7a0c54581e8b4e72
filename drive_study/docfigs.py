"""The figures of the FMU pages (`documentation/` inside each FMU), drawn at build time from the
built FMUs themselves (dist/, FMI 2.0) by code, no PNG committed: `scripts/build-fmus` runs this
after a first packaging and packs `<out>/<Model>/*.png` with `<out>/<Model>/captions.txt` (one
line per figure, `file<TAB>caption`, in page order) into the archives (`fmi-build package
--figures`). Every model gets `ports.png`, its icon with the names of its inputs (left) and
outputs (right), for the page's first screen; then, per model:

  DeltaSigmaModulator        |NTF| of the default design over the motor's |Y|; a bitstream
  InductionMotor             torque and current against speed (steady states); |Y(j2πf)| (Fig. 2)
  PwmModulator               carrier, reference and pulses for each `sampling`
  ThreePhaseSource           the soft start (`ramp_time`); the phases with each `zero_sequence`
  VectorDeltaSigmaModulator  the hexagon with the step averages tracing the reference; the legs

Usage: python -m drive_study.docfigs [--dist dist] [--out target/docfigs] [Model ...]
"""
import argparse
import functools
import json
import math
import pathlib

import numpy as np

from .fmu import DIST, ROOT, fmu_file, fmu_names
from .plots import fig2_admittance, mpl
from .response import admittance_eq2, ntf_response

DPI = 110


def _save(fig, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    import matplotlib.pyplot as plt
    plt.close(fig)


def _simulate(model, dist, stop, step, start=None, inputs=None, outputs=()):
    """fmpy.simulate_fmu of the FMI 2.0 FMU; `inputs` {name: f(t)} sampled on the step grid."""
    from fmpy import simulate_fmu
    signals = None
    if inputs:
        t = np.arange(0.0, stop + step / 2, step)
        signals = np.zeros(len(t), dtype=[("time", np.float64)] + [(n, np.float64) for n in inputs])
        signals["time"] = t
        for n, f in inputs.items():
            signals[n] = f(t)
    return simulate_fmu(str(fmu_file(model, dist)), stop_time=stop, step_size=step, output_interval=step,
                        start_values=start or {}, input=signals, output=list(outputs))


@functools.cache
def _unzipped(path):
    """The FMU at `path` extracted once (fmpy instantiates from a directory), and its description."""
    from fmpy import extract
    from fmpy.model_description import read_model_description
    d = extract(path)
    return d, read_model_description(d)


def _instance(path):
    from fmpy import instantiate_fmu
    d, md = _unzipped(str(path))
    return instantiate_fmu(d, md), {v.name: v.valueReference for v in md.modelVariables}, md


def ports(path, model, dist, icons, per_column=9):
    """The icon with the model's (scalar) inputs on its left and outputs on its right, the
    outputs in columns of at most `per_column`."""
    plt = mpl()
    from fmpy.model_description import read_model_description
    md = read_model_description(str(fmu_file(model, dist)))
    ins = [v.name for v in md.modelVariables if v.causality == "input"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    columns = [outs[k:k + per_column] for k in range(0, len(outs), per_column)] or [[]]
    rows = max(len(ins), len(columns[0]), 5)
    char = 0.078                      # inches per character at 9 pt monospace
    left = char * (max(map(len, ins), default=0) + 3) + 0.1
    widths = [char * (max(map(len, c), default=0) + 3) + 0.15 for c in columns]
    width = left + 1.5 + sum(widths)
    fig = plt.figure(figsize=(width, 0.26 * rows + 0.5))
    icon_w = 1.5 / width
    x_icon = left / width
    ax = fig.add_axes((x_icon, 0.05, icon_w, 0.9))
    ax.axis("off")
    icon = pathlib.Path(icons) / model / "icon.png"
    if icon.exists():
        ax.imshow(plt.imread(str(icon)))
    style = {"fontsize": 9, "family": "monospace", "va": "center", "color": "#1f2d3d"}

    def y(k, n):
        return 0.5 + (n - 1 - 2 * k) / 2 * (0.9 / rows)
    for k, name in enumerate(ins):
        fig.text(x_icon - 0.01, y(k, len(ins)), f"{name} ▶", ha="right", **style)
    for c, names in enumerate(columns):
        x = x_icon + icon_w + 0.01 + sum(widths[:c]) / width
        for k, name in enumerate(names):
            fig.text(x, y(k, len(names)), f"▶ {name}", ha="left", **style)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def _default_ntf(dist):
    """(b, a) of the DeltaSigmaModulator's default design, from its `ntf` calculated parameter."""
    fmu, vr, md = _instance(fmu_file("DeltaSigmaModulator", dist))
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        ntf = json.loads(fmu.getString([vr["ntf"]])[0].decode())
        start = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("motor_") and v.start}
        fs = fmu.getReal([vr["fs"]])[0]
    finally:
        fmu.terminate()
        fmu.freeInstance()
    return ntf, start, fs


def modulator(out, dist):
    plt = mpl()
    ntf, motor, fs = _default_ntf(dist)
    f = np.logspace(0, math.log10(fs / 2), 800)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.semilogx(f, 20 * np.log10(np.maximum(np.abs(ntf_response(ntf, f, fs)), 1e-12)), color="black", lw=2,
                label="|NTF| (default: DELSIG order 4, OSR 1000)")
    ax.set_ylabel("|NTF| [dB]")
    ax.set_xlabel("frequency [Hz]  (fs = %g kHz)" % (fs / 1e3))
    ax.set_ylim(-160, 15)
    y = admittance_eq2(f, 0.2, *(motor[f"motor_{k}"] for k in ("Rs", "Rr", "Ls", "Lr", "Lm")))
    ax2 = ax.twinx()
    ax2.grid(False)
    ax2.semilogx(f, 20 * np.log10(np.abs(y)), color="tab:orange", lw=1.8, label="motor |Y| at slip 0.2")
    ax2.set_ylabel("|Y| [dB re 1 S]", color="tab:orange")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower right", fontsize=9)
    _save(fig, out / "ntf_over_y.png")
    r = _simulate("DeltaSigmaModulator", dist, 0.02, 1.0 / fs, inputs={"v_ref": lambda t: 190 * np.sin(2 * np.pi * 50 * t)},
                  outputs=("v_out",))
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    t = r["time"] * 1e3
    ax.step(t, r["v_out"], where="post", lw=0.25, color="#1f2d3d", label="v_out (each tick's level)")
    k = 50
    avg = np.convolve(r["v_out"], np.ones(k) / k, mode="same")
    ax.plot(t, avg, color="tab:blue", lw=1.6, label=f"mean of {k} ticks")
    ax.plot(t, 190 * np.sin(2 * np.pi * 50 * r["time"]), color="tab:orange", ls="--", lw=1.2, label="v_ref = 190 sin(2π·50 t)")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("V")
    ax.set_xlim(0, 20)
    ax.legend(loc="lower left", fontsize=8)
    _save(fig, out / "bitstream.png")
    return [("ntf_over_y.png", "The default NTF (DELSIG order 4, OSR 1000, h_inf 1.5, read from the FMU's "
             "ntf parameter) against the motor admittance |Y| at slip 0.2: the motor filters what the NTF "
             "pushes to high frequencies (the paper's Fig. 3 idea)."),
            ("bitstream.png", "One period of v_ref = 190 sin(2π·50 t) V at the defaults: the two-level "
             "bitstream, one level per tick, and its moving mean following the reference.")]


def motor(out, dist):
    plt = mpl()
    points = []
    for load in np.linspace(0.0, 6.4, 33):   # to standstill: 6.45 N·m is the most it holds
        fmu, vr, _ = _instance(fmu_file("InductionMotor", dist))
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([vr["start_voltage"], vr["start_frequency"], vr["load_torque"]], [192.0, 50.0, float(load)])
            fmu.exitInitializationMode()
            w, tq, ia, ib = fmu.getReal([vr["w_m"], vr["torque"], vr["i_a"], vr["i_b"]])
            # the amplitude of the balanced currents from two phases at one instant (Clarke)
            points.append((w * 60 / (2 * math.pi), tq, math.hypot(ia, (ia + 2 * ib) / math.sqrt(3))))
            fmu.terminate()
        finally:
            fmu.freeInstance()
    p = np.array(points)
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(p[:, 0], p[:, 1], "o-", color="#1f2d3d", ms=3.5, label="torque")
    ax.set_xlabel("speed [rpm]  (steady states on 192 V, 50 Hz)")
    ax.set_ylabel("torque [N·m]")
    ax2 = ax.twinx()
    ax2.grid(False)
    ax2.plot(p[:, 0], p[:, 2], "s-", color="tab:orange", ms=3, label="phase current amplitude")
    ax2.set_ylabel("|i_s| [A]", color="tab:orange")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower left", fontsize=9)
    _save(fig, out / "torque_speed.png")
    fig2_admittance(out / "admittance.png", fmu_file("InductionMotor", dist))
    return [("torque_speed.png", "Torque and phase-current amplitude against speed: the FMU's own steady "
             "states (start_voltage = 192 V, start_frequency = 50 Hz) for load torques 0 … 6.4 N·m, up to "
             "standstill (the stable branch reaches slip 0.69, the breakdown torque 6.69 N·m)."),
            ("admittance.png", "|Y(j2πf)| of phase a at three slips from the linearized model (model = 2), "
             "identified through the FMU, against the paper's eq. (2) (circles): its Fig. 2.")]


def pwm(out, dist):
    plt = mpl()
    fc, f_ref, step = 2500.0, 250.0, 2e-6
    modes = (("natural", 1), ("regular_symmetric", 2), ("regular_asymmetric", 3))
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 6.0), sharex=True)
    for ax, (name, code) in zip(axes, modes):
        r = _simulate("PwmModulator", dist, 1 / f_ref, step, start={"sampling": code, "carrier_frequency": fc},
                      inputs={"v_ref": lambda t: 250 * np.sin(2 * np.pi * f_ref * t)}, outputs=("v_out_avg",))
        t = r["time"]
        carrier = 320 * (4 * np.abs(((t * fc) % 1) - 0.5) - 1)   # a peak at t_start (carrier_phase 0)
        ax.plot(t * 1e3, carrier, color="#888888", lw=0.9, label="carrier")
        ax.plot(t * 1e3, 250 * np.sin(2 * np.pi * f_ref * t), color="tab:orange", lw=1.4, label="v_ref")
        ax.step(t * 1e3, r["v_out_avg"], where="post", color="#1f2d3d", lw=0.8, label="v_out_avg (2 µs steps)")
        ax.set_ylabel("V")
        ax.set_title(f"sampling = {code} ({name})", fontsize=10)
    axes[0].legend(loc="upper right", fontsize=7.5, ncol=3)
    axes[-1].set_xlabel("t [ms]  (f_c = 2.5 kHz, reference 250 Hz)")
    _save(fig, out / "sampling.png")
    return [("sampling.png", "Carrier, reference and pulses of one reference period at a low carrier "
             "ratio (10), for each sampling: natural compares the reference itself, regular sampling holds "
             "it from the carrier's peak (symmetric) or from each peak and valley (asymmetric).")]


def source(out, dist):
    plt = mpl()
    r = _simulate("ThreePhaseSource", dist, 0.06, 1e-4, start={"ramp_time": 0.03}, outputs=("v_a", "v_b", "v_c"))
    fig, ax = plt.subplots(figsize=(6.4, 2.8))
    for name, color in zip(("v_a", "v_b", "v_c"), ("#8b4513", "#222222", "#888888")):
        ax.plot(r["time"] * 1e3, r[name], color=color, lw=1.4, label=name)
    ax.set_xlabel("t [ms]  (ramp_time = 30 ms)")
    ax.set_ylabel("V")
    ax.legend(loc="lower right", fontsize=8, ncol=3)
    _save(fig, out / "ramp.png")
    fig, axes = plt.subplots(1, 3, figsize=(6.8, 2.8), sharey=True)
    for ax, (name, code) in zip(axes, (("none", 0), ("min_max", 1), ("dpwm1", 3))):
        r = _simulate("ThreePhaseSource", dist, 0.02, 5e-5, start={"zero_sequence": code, "amplitude": 270.0},
                      outputs=("v_a", "v_b", "v_c"))
        for v, color in zip(("v_a", "v_b", "v_c"), ("#8b4513", "#222222", "#888888")):
            ax.plot(r["time"] * 1e3, r[v], color=color, lw=1.2)
        ax.axhline(320, color="red", ls=":", lw=0.8)
        ax.axhline(-320, color="red", ls=":", lw=0.8)
        ax.set_title(f"zero_sequence = {code} ({name})", fontsize=9)
        ax.set_xlabel("t [ms]")
    axes[0].set_ylabel("V  (270 V amplitude)")
    _save(fig, out / "zero_sequence.png")
    return [("ramp.png", "The three phases at the defaults (192 V, 50 Hz) with a linear soft start over "
             "ramp_time = 30 ms."),
            ("zero_sequence.png", "One period at 270 V with each zero sequence: none (a sine beyond "
             "0.84 of the 320 V rail cannot be made by a leg at 320 V only up to 320 V), min_max (SVPWM: "
             "linear to 2/√3 of the rail) and dpwm1 (each phase clamped to a rail for a third of the time).")]


def vector(out, dist):
    plt = mpl()
    fs, ticks = 100e3, 10
    step = ticks / fs
    amp = 192.0
    def phase(ph):
        return lambda t: amp * np.cos(2 * np.pi * 50 * t + ph)
    inputs = {f"v_{p}_ref": phase(ph) for p, ph in zip("abc", (0.0, -2 * np.pi / 3, 2 * np.pi / 3))}
    r = _simulate("VectorDeltaSigmaModulator", dist, 0.02, step, inputs=inputs,
                  outputs=("v_a_avg", "v_b_avg", "v_c_avg"))
    va, vb, vc = (r[f"v_{p}_avg"] / 320.0 for p in "abc")
    alpha, beta = (2 * va - vb - vc) / 3, (vb - vc) / math.sqrt(3)
    fig, ax = plt.subplots(figsize=(4.6, 4.6))
    corners = [(4 / 3 * math.cos(k * math.pi / 3), 4 / 3 * math.sin(k * math.pi / 3)) for k in range(7)]
    ax.plot([c[0] for c in corners], [c[1] for c in corners], color="#888888", lw=1.2)
    states = ["100", "110", "010", "011", "001", "101"]
    for (x, y), s in zip(corners[:6], states):
        ax.plot([x], [y], "o", color="#1f2d3d", ms=5)
        ax.text(x * 1.1, y * 1.1, s, ha="center", va="center", fontsize=8, family="monospace")
    ax.plot([0], [0], "o", color="#1f5fa8", ms=5)
    ax.text(0.08, -0.1, "000 / 111", fontsize=8, family="monospace")
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(0.6 * np.cos(th), 0.6 * np.sin(th), color="tab:orange", ls="--", lw=1.2, label="reference, M = 0.6")
    ax.plot(alpha[1:], beta[1:], ".", color="tab:blue", ms=3, label="10-tick step averages")
    ax.set_aspect("equal")
    ax.set_xlim(-1.6, 1.6)
    ax.set_ylim(-1.6, 1.6)
    ax.set_xlabel("α (units of v_full_scale)")
    ax.set_ylabel("β")
    ax.legend(loc="lower right", fontsize=7.5)
    _save(fig, out / "hexagon.png")
    r = _simulate("VectorDeltaSigmaModulator", dist, 0.002, 1 / fs, inputs=inputs, outputs=("v_a", "v_b", "v_c"))
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 3.6), sharex=True)
    for ax, p, color in zip(axes, "abc", ("#8b4513", "#222222", "#888888")):
        ax.step(r["time"] * 1e3, r[f"v_{p}"], where="post", color=color, lw=0.6)
        ax.set_ylabel(f"v_{p} [V]", fontsize=8)
        ax.set_yticks([-320, 320])
    axes[-1].set_xlabel("t [ms]  (one level per tick, fs = 100 kHz)")
    _save(fig, out / "legs.png")
    return [("hexagon.png", "The eight switching states in the αβ plane and, at the defaults (the hexagon "
             "integrator, 100 kHz), the averages of 10-tick steps tracing balanced 192 V references (M = 0.6)."),
            ("legs.png", "The three legs over the first 2 ms of the same run: each tick one state of eight.")]


FIGURES = {"DeltaSigmaModulator": modulator, "InductionMotor": motor, "PwmModulator": pwm,
           "ThreePhaseSource": source, "VectorDeltaSigmaModulator": vector}


def write(out, models, dist=DIST, icons=ROOT / "target" / "icons"):
    """Writes `<out>/<Model>/` for each model: ports.png, its figures and captions.txt."""
    written = []
    for m in models:
        d = pathlib.Path(out) / m
        d.mkdir(parents=True, exist_ok=True)
        ports(d / "ports.png", m, dist, icons)
        captions = FIGURES[m](d, dist) if m in FIGURES else []
        (d / "captions.txt").write_text("".join(f"{f}\t{c}\n" for f, c in captions), encoding="utf-8")
        written.append(d)
    return written


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dist", default=str(DIST))
    p.add_argument("--out", default=str(ROOT / "target" / "docfigs"))
    p.add_argument("--icons", default=str(ROOT / "target" / "icons"))
    p.add_argument("models", nargs="*", help="default: every FMU of fmus.txt")
    a = p.parse_args(argv)
    for d in write(a.out, a.models or fmu_names(), pathlib.Path(a.dist), a.icons):
        print(d)


if __name__ == "__main__":
    main()
