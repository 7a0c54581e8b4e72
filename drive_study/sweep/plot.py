"""sweep.png: SNR heatmaps (design × slip per NTF family) and SNR against switching rate."""
import numpy as np

from ..plots import mpl
from .grid import PARAMS, _unique, cell_key
from .summary import _designs, _g, _varying, design_label


def plot(path, rows):
    from matplotlib import gridspec
    plt = mpl()

    varying = _varying(rows)
    slips = sorted({r["slip"] for r in rows})
    families = _unique([r["ntf_design"] for r in rows])
    designs = {fam: [k for k in _designs(rows) if k[0] == fam] for fam in families}
    total = sum(len(v) for v in designs.values())
    height = min(60.0, max(4.5, 0.32 * total + 1.2 * len(families) + 1.0))
    fig = plt.figure(figsize=(14, height))
    # hspace is a fraction of the mean panel height: about 0.75 in between panels, room for a
    # panel's slip tick labels and the next one's title
    mean_panel = max(0.5, (0.8 * height - 0.75 * (len(families) - 1)) / max(1, len(families)))
    gs = gridspec.GridSpec(len(families), 4, figure=fig, width_ratios=[1.1, 0.035, 0.22, 1], wspace=0.05,
                           hspace=0.75 / mean_panel,
                           height_ratios=[max(1, len(designs[f])) for f in families])
    cell = {cell_key(r): r for r in rows}
    ok = [r["snr_db"] for r in rows if r.get("snr_db") is not None and not r.get("error")]
    vmin, vmax = (min(ok), max(ok)) if ok else (0.0, 1.0)
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("#dddddd")
    im = None
    for a, fam in enumerate(families):
        ax = fig.add_subplot(gs[a, 0])
        keys = designs[fam]
        m = np.full((len(keys), len(slips)), np.nan)
        marks = {}
        for i, dk in enumerate(keys):
            for j, s in enumerate(slips):
                r = cell.get(dk + (s,))
                if r is None:
                    continue
                if r.get("error"):
                    marks[i, j] = "error"
                elif r.get("snr_db") is not None:
                    m[i, j] = r["snr_db"]
                    if r.get("overload"):
                        marks[i, j] = f"{r['snr_db']:.1f}*"
        im = ax.imshow(np.ma.masked_invalid(m), aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                       interpolation="nearest")
        if m.size <= 600:
            fs = 8 if len(keys) <= 30 else 6
            for i in range(m.shape[0]):
                for j in range(m.shape[1]):
                    text = marks.get((i, j), "" if np.isnan(m[i, j]) else f"{m[i, j]:.1f}")
                    if text:
                        bright = not np.isnan(m[i, j]) and (m[i, j] - vmin) > 0.6 * (vmax - vmin)
                        ax.text(j, i, text, ha="center", va="center", fontsize=fs,
                                color="black" if bright or np.isnan(m[i, j]) else "white")
        ax.set_yticks(range(len(keys)))
        ax.set_yticklabels([design_label(dict(zip(PARAMS, k)), varying) for k in keys],
                           fontsize=8 if len(keys) <= 30 else 6)
        ax.set_xticks(range(len(slips)))
        ax.set_xticklabels([_g(s) for s in slips])
        ax.set_title(f"SNR of i_a_avg [dB]: {fam} designs × slip σ"
                     + ("  (* overload)" if any("*" in v for v in marks.values()) else ""), fontsize=10)
        if a == len(families) - 1:
            ax.set_xlabel("motor slip σ")
    if im is not None:
        fig.colorbar(im, cax=fig.add_subplot(gs[:, 1]), label="SNR [dB]")
    ax = fig.add_subplot(gs[:, 3])
    colors = plt.get_cmap("tab10")
    markers = {"delsig": "o", "motor_fir": "s"}
    any_overload = False
    for j, s in enumerate(slips):
        for fam in families:
            for overloaded in (False, True):
                pts = [(r["switching_rate"] / 1e3, r["snr_db"]) for r in rows
                       if r["slip"] == s and r["ntf_design"] == fam and not r.get("error")
                       and r.get("snr_db") is not None and r.get("switching_rate") is not None
                       and bool(r.get("overload")) == overloaded]
                if not pts:
                    continue
                x, y = zip(*pts)
                marker = markers.get(fam, "^")
                if overloaded:   # hollow: the quantizer overloaded (not eligible in summary.md)
                    any_overload = True
                    ax.scatter(x, y, s=40, marker=marker, facecolors="none", edgecolors=colors(j % 10),
                               linewidths=1.2, label=f"σ = {_g(s)}, {fam}, overload")
                else:
                    ax.scatter(x, y, s=28, marker=marker, color=colors(j % 10), alpha=0.8,
                               edgecolors="none", label=f"σ = {_g(s)}, {fam}")
    ax.set_xlabel("switching rate [kHz] (level changes per second)")
    ax.set_ylabel("SNR of i_a_avg [dB]")
    ax.set_title("SNR against switching rate (every cell without error"
                 + ("; hollow: overloaded" if any_overload else "") + ")", fontsize=10)
    ax.grid(True, alpha=0.3)
    if ax.has_data():
        ax.legend(fontsize=8, loc="best")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
