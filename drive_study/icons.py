"""The FMUs' icons, drawn with matplotlib (Agg) from code, the one source of the PNGs that
`scripts/build-fmus` packages: for each model of `fmus.txt`, `<out>/<Model>/icon.png` (the block
symbol with the model's name; `fmi-build package --icons` packs it as the FMI 2.0 `model.png`
and the FMI 3.0 `terminalsAndIcons/icon.png`) and the two terminal symbols `input.png` (a filled
triangle) and `output.png` (a hollow one) that `modelDescription/<Model>.terminalsAndIcons.xml`
names as `iconBaseName`.

The drawing is deterministic: fixed sizes, no text layout from the environment beyond
matplotlib's bundled DejaVu fonts, and no metadata that changes between runs (no Software tag,
no date), so the same matplotlib writes the same bytes (`tests/test_icons.py` regenerates and
compares). A model without a symbol of its own gets a plain block with its name.

Usage: python -m drive_study.icons [--out target/icons] [Model ...]   (default: every FMU)
"""
import argparse
import math
import pathlib

from .fmu import ROOT, fmu_names

#: pixel size of the FMU icon (square: the terminalsAndIcons.xml maps it onto -100..100)
ICON_PX = 160
#: pixel size of a terminal symbol
TERMINAL_PX = 32
DPI = 100
INK = "#1f2d3d"
BLUE = "#1f5fa8"
#: IEC 60445 phase colours L1, L2, L3 (brown, black, grey)
PHASES = ("#8b4513", "#222222", "#888888")


def _figure(px):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(px / DPI, px / DPI), dpi=DPI)
    fig.patch.set_alpha(0.0)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(-100, 100)
    ax.set_ylim(-100, 100)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def _save(fig, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    # metadata: no "Software" entry (it carries matplotlib's version), PNG has no date
    fig.savefig(path, dpi=DPI, transparent=True, metadata={"Software": None})


def _block(ax, name):
    """The frame every icon shares: a rounded block and the model's name under the symbol."""
    from matplotlib.patches import FancyBboxPatch
    ax.add_patch(FancyBboxPatch((-88, -88), 176, 176, boxstyle="round,pad=0,rounding_size=14",
                                facecolor="white", edgecolor=INK, linewidth=2.2))
    size = 11 if len(name) <= 14 else 8.5 if len(name) <= 20 else 7
    ax.text(0, -74, name, ha="center", va="center", fontsize=size, color=INK, family="DejaVu Sans")


def _motor(ax):
    from matplotlib.patches import Circle, Rectangle
    ax.add_patch(Rectangle((42, 2), 34, 12, facecolor="#cccccc", edgecolor=INK, linewidth=1.6))  # shaft
    ax.add_patch(Circle((-8, 8), 50, facecolor="#e8eef6", edgecolor=INK, linewidth=2.4))
    ax.text(-8, 22, "M", ha="center", va="center", fontsize=26, weight="bold", color=INK)
    ax.text(-8, -14, "3~", ha="center", va="center", fontsize=17, color=INK)


def _wave(n=200, periods=1.0, lo=-70, hi=70):
    xs = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    return xs, [2 * math.pi * periods * k / (n - 1) for k in range(n)]


def _source(ax):
    from matplotlib.patches import Circle
    ax.add_patch(Circle((0, 14), 58, facecolor="#f4f4f4", edgecolor=INK, linewidth=2.0))
    xs, ph = _wave(periods=1.0, lo=-46, hi=46)
    for k, colour in enumerate(PHASES):
        ax.plot(xs, [14 + 30 * math.cos(p - 2 * math.pi * k / 3) for p in ph], color=colour, linewidth=2.2)
    ax.text(66, 70, "3~", ha="center", va="center", fontsize=11, color=INK)


def _delta_sigma(ax):
    ax.text(0, 36, "ΔΣ", ha="center", va="center", fontsize=30, weight="bold", color=BLUE)
    # a first-order ΔΣ bitstream of a slow sine: the pulse density follows the reference
    xs, ys, acc, prev = [], [], 0.0, None
    n = 48
    for k in range(n):
        u = 0.8 * math.sin(2 * math.pi * k / n)
        v = 1.0 if acc + u >= 0 else -1.0
        acc += u - v
        x0, x1 = -70 + 140 * k / n, -70 + 140 * (k + 1) / n
        level = -12 + 16 * v
        if prev is not None and prev != level:
            xs.append(x0)
            ys.append(prev)
        xs += [x0, x1]
        ys += [level, level]
        prev = level
    ax.plot(xs, ys, color=INK, linewidth=1.6, solid_joinstyle="miter")


def _pwm(ax):
    # a triangle carrier, the sine reference and the two-level pulses they make
    n = 6
    cx = [-70 + 140 * k / (2 * n) for k in range(2 * n + 1)]
    cy = [50 + 24 * (1 if k % 2 == 0 else -1) for k in range(2 * n + 1)]
    ax.plot(cx, cy, color="#888888", linewidth=1.4)
    xs, ph = _wave(lo=-70, hi=70)
    ax.plot(xs, [50 + 18 * math.sin(p) for p in ph], color=BLUE, linewidth=2.0)
    steps = 600
    px, py, prev = [], [], None
    for k in range(steps + 1):
        x = -70 + 140 * k / steps
        t = (x + 70) / 140
        carrier = 24 * (1 - 4 * abs(((t * n) % 1) - 0.5))  # +24 at the peaks of cx/cy
        level = 4 if 18 * math.sin(2 * math.pi * t) > -carrier else -22
        if prev is not None and level != prev:
            px.append(x)
            py.append(prev)
        px.append(x)
        py.append(level)
        prev = level
    ax.plot(px, py, color=INK, linewidth=1.6, solid_joinstyle="miter")
    ax.text(0, -42, "PWM", ha="center", va="center", fontsize=13, weight="bold", color=INK)


def _vector(ax):
    # the inverter's hexagon of six active vectors (phase colours at a, b, c) around the zero
    # vector, and ΔΣ under it
    r, y0 = 40, 22
    corners = [(r * math.cos(math.pi * k / 3), y0 + r * math.sin(math.pi * k / 3)) for k in range(7)]
    ax.plot([x for x, _ in corners], [y for _, y in corners], color="#888888", linewidth=1.4)
    for k, (x, y) in enumerate(corners[:6]):
        color = PHASES[k // 2] if k % 2 == 0 else INK
        ax.annotate("", xy=(x, y), xytext=(0, y0),
                    arrowprops={"arrowstyle": "-|>", "color": color, "linewidth": 1.6, "mutation_scale": 9})
    ax.plot([0], [y0], marker="o", markersize=4, color=BLUE)
    ax.text(0, -42, "ΔΣ 3~", ha="center", va="center", fontsize=13, weight="bold", color=INK)


SYMBOLS = {"InductionMotor": _motor, "ThreePhaseSource": _source, "DeltaSigmaModulator": _delta_sigma,
           "PwmModulator": _pwm, "VectorDeltaSigmaModulator": _vector}


def icon(path, model):
    """Writes the FMU icon of `model` to `path`."""
    fig, ax = _figure(ICON_PX)
    _block(ax, model)
    SYMBOLS.get(model, lambda ax: None)(ax)
    _save(fig, path)


def terminal(path, filled):
    """Writes a terminal symbol: a triangle pointing into the block (input, filled) or out of
    it (output, hollow), the convention of Modelica's RealInput/RealOutput."""
    from matplotlib.patches import Polygon
    fig, ax = _figure(TERMINAL_PX)
    ax.add_patch(Polygon([(-90, 90), (90, 0), (-90, -90)], closed=True, linewidth=2.0, edgecolor=BLUE,
                         facecolor=BLUE if filled else "white"))
    _save(fig, path)


def write(out, models):
    """Writes `<out>/<Model>/icon.png`, `input.png` and `output.png` for each model; returns the paths."""
    out = pathlib.Path(out)
    paths = []
    for m in models:
        d = out / m
        icon(d / "icon.png", m)
        terminal(d / "input.png", filled=True)
        terminal(d / "output.png", filled=False)
        paths += [d / "icon.png", d / "input.png", d / "output.png"]
    return paths


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=str(ROOT / "target" / "icons"))
    p.add_argument("models", nargs="*", help="default: every FMU of fmus.txt")
    a = p.parse_args(argv)
    for path in write(a.out, a.models or fmu_names()):
        print(path)


if __name__ == "__main__":
    main()
