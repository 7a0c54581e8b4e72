"""summary.md of a sweep: the best design per slip, the best worst case over the slips and the
Pareto front of worst-case SNR against switching rate; the design labels the plot shares."""
import math

import numpy as np

from ..paper import AMPLITUDE, FREQUENCY
from .grid import PARAMS, _unique, design_key


def _plural(n, word):
    return f"{n} {word}" + ("" if n == 1 else "s")


def _g(v):
    return f"{v:g}"


def design_label(d, varying=None):
    """`d`: a row. The design's identity (DELSIG order; FIR order and design slip) and, of the
    other parameters that apply, those in `varying` (all of them if None)."""
    def show(c):
        return d.get(c) is not None and (varying is None or c in varying)
    if d["ntf_design"] == "delsig":
        s = f"DELSIG {d['order']}"
        if show("osr"):
            s += f" osr {_g(d['osr'])}"
    else:
        s = f"FIR {d['fir_order']} σd {_g(d['design_slip'])}"
        if show("band_zero"):
            s += " band-zero" if d["band_zero"] else ""
    if show("h_inf"):
        s += f" H∞ {_g(d['h_inf'])}"
    if show("levels"):
        s += f" L{d['levels']}"
    if show("fs"):
        s += f" {_g(d['fs'] / 1e3)} kHz"
    return s


def common_parameters(rows):
    """Parameters that take one value over the rows (per family where they apply)."""
    out = []
    for c in PARAMS[1:-1]:
        vals = {r[c] for r in rows if r.get(c) is not None}
        if len(vals) == 1:
            v = vals.pop()
            fams = sorted({r["ntf_design"] for r in rows if r.get(c) is not None})
            name = {"levels": "quantizer levels", "band_zero": "band_zero"}.get(c, c)
            txt = f"{_g(v / 1e3)} kHz" if c == "fs" else (_g(v) if isinstance(v, float) else str(v))
            out.append(f"{name} = {txt}" + ("" if len(fams) == len({r['ntf_design'] for r in rows})
                                             else f" ({', '.join(fams)})"))
    return out


def _eligible(r):
    return not r.get("error") and r.get("snr_db") is not None and not r.get("overload")


def _varying(rows):
    return {c for c in PARAMS if len({r.get(c) for r in rows if r.get(c) is not None}) > 1}


def _designs(rows):
    out = {}
    for r in rows:
        out.setdefault(design_key(r), []).append(r)
    return out


def worst_case(rows, slips):
    """Per design with an eligible result at every slip: (design row, worst SNR, its slip, mean,
    max switching rate), best first."""
    out = []
    for _, rs in _designs(rows).items():
        by_slip = {r["slip"]: r for r in rs}
        if not all(s in by_slip and _eligible(by_slip[s]) for s in slips):
            continue
        snrs = [by_slip[s]["snr_db"] for s in slips]
        j = int(np.argmin(snrs))
        out.append((rs[0], snrs[j], slips[j], float(np.mean(snrs)),
                    max(by_slip[s]["switching_rate"] for s in slips)))
    out.sort(key=lambda x: -x[1])
    return out


def distinct_decimals(values, least=1, most=4):
    """The fewest decimals (least … most) at which the distinct `values` print distinctly."""
    distinct = sorted(set(values))
    for d in range(least, most + 1):
        if len({f"{v:.{d}f}" for v in distinct}) == len(distinct):
            return d
    return most


def _md_row(cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _num(v, fmt=".2f"):
    return "—" if v is None else format(v, fmt)


def write_summary(path, rows, args, motor, run_info, n_cached, total_rows, past_runs=()):
    slips = sorted({r["slip"] for r in rows})
    designs = _designs(rows)
    n_err = sum(1 for r in rows if r.get("error"))
    n_ovl = sum(1 for r in rows if not r.get("error") and r.get("overload"))
    varying = _varying(rows)

    def label(d):
        return design_label(d, varying)

    L = []
    L.append("# Design sweep: summary\n")
    L.append(f"{len(rows)} cells: {_plural(len(designs), 'design')} × {_plural(len(slips), 'slip')} "
             f"(σ = {', '.join(_g(s) for s in slips)}). Each cell is a Gauss-Seidel co-simulation "
             f"through the FMUs, modulator → linearized motor at σ with h = 1/fs over "
             f"[0, {_g(args.seconds)}) s, v_ref = {AMPLITUDE:g}·sin(2π·{FREQUENCY:g}·t); "
             f"SNR of `i_a_avg` over [{_g(args.skip)}, {_g(args.seconds)}) s against a reference "
             f"motor fed v_ref. Motor: "
             + (", ".join(f"{k} = {_g(v)}" for k, v in motor.items()) if motor else "the FMUs' defaults")
             + ".\n")
    common = common_parameters(rows)
    if common:
        L.append("Common to the designs: " + ", ".join(common) + ".\n")
    ovl = _unique([label(r) for r in rows if not r.get("error") and r.get("overload")])
    L.append(f"Without error: {len(rows) - n_err} ({n_ovl} of them overloaded the quantizer and are not "
             f"eligible below" + (f": {', '.join(ovl[:12])}{' …' if len(ovl) > 12 else ''}" if ovl else "")
             + f"); with error: {n_err}. `sweep.csv` holds {total_rows} rows.\n")
    if run_info:
        L.append(f"This run computed {run_info['cells']} cells in {run_info['compute_s']:.1f} s "
                 f"({run_info['cells_per_s']:.2f} cells/s; {run_info['wall_s']:.1f} s with the cluster's "
                 f"start) on a {run_info['where']} ({_plural(run_info['threads'], 'thread')}); "
                 f"{n_cached} were already done.\n")
    else:
        last = (past_runs or [None])[-1]
        L.append(f"This run computed nothing: all {n_cached} cells were already in `sweep.csv`"
                 + (f" (the last run that computed cells, {last['time']}: {last['cells']} cells in "
                    f"{last['compute_s']:.1f} s on a {last['where']})" if last else "") + ".\n")
    L.append(f"Worker time of the cells (sum of `wall_s`): "
             f"{sum(r.get('wall_s') or 0.0 for r in rows):.1f} s.\n")

    L.append("## Best design per slip\n")
    L.append(_md_row(["σ", "design", "SNR [dB]", "predicted [dB]", "switching rate [kHz]",
                      "y_peak", "runner-up (SNR)"]))
    L.append(_md_row(["---"] * 7))
    for s in slips:
        cand = sorted((r for r in rows if r["slip"] == s and _eligible(r)), key=lambda r: -r["snr_db"])
        if not cand:
            L.append(_md_row([_g(s), "(no cell without error or overload)", "", "", "", "", ""]))
            continue
        b = cand[0]
        ru = f"{label(cand[1])} ({cand[1]['snr_db']:.2f})" if len(cand) > 1 else "—"
        L.append(_md_row([_g(s), label(b), f"{b['snr_db']:.2f}", _num(b.get("predicted_snr_db")),
                          _num(b["switching_rate"] / 1e3 if b.get("switching_rate") is not None else None, ".1f"),
                          _num(b.get("y_peak"), ".3f"), ru]))
    L.append("")

    L.append(f"## Worst case over σ ∈ {{{', '.join(_g(s) for s in slips)}}}\n")
    wc = worst_case(rows, slips)
    if not wc:
        L.append("No design has a result without error or overload at every slip.\n")
    else:
        b = wc[0]
        L.append(f"Best worst case: **{label(b[0])}**, {b[1]:.2f} dB at σ = {_g(b[2])} "
                 f"(mean over the slips {b[3]:.2f} dB, switching rate up to {b[4] / 1e3:.1f} kHz).\n")
        L.append(_md_row(["rank", "design", "worst SNR [dB]", "at σ", "mean SNR [dB]",
                          "max switching rate [kHz]"]))
        L.append(_md_row(["---"] * 6))
        dw = distinct_decimals([x[1] for x in wc[:10]], least=2)
        dk = distinct_decimals([x[4] / 1e3 for x in wc[:10]])
        for n, (d, w, ws, mean, sw) in enumerate(wc[:10], 1):
            L.append(_md_row([n, label(d), f"{w:.{dw}f}", _g(ws), f"{mean:.2f}", f"{sw / 1e3:.{dk}f}"]))
        L.append("")
        front, best_snr = [], -math.inf
        for d, w, _, _, sw in sorted(wc, key=lambda x: (x[4], -x[1])):
            if w > best_snr:
                front.append((d, w, sw))
                best_snr = w
        L.append("Pareto front of worst-case SNR against the highest switching rate (no other design "
                 "has both a higher worst-case SNR and a lower switching rate):\n")
        dw = distinct_decimals([w for _, w, _ in front], least=2)
        dk = distinct_decimals([sw / 1e3 for _, _, sw in front])
        for d, w, sw in front:
            L.append(f"- {label(d)}: {w:.{dw}f} dB, {sw / 1e3:.{dk}f} kHz")
        L.append("")

    errs = [r for r in rows if r.get("error")]
    if errs:
        L.append("## Cells with an error\n")
        by_msg = {}
        for r in errs:
            by_msg.setdefault(r["error"], []).append(r)
        L.append(_md_row(["cells", "first cell", "error"]))
        L.append(_md_row(["---"] * 3))
        for msg, rs in list(by_msg.items())[:15]:
            L.append(_md_row([len(rs), f"{label(rs[0])} @ σ = {_g(rs[0]['slip'])}",
                              msg.replace("|", "\\|")]))
        if len(by_msg) > 15:
            L.append(f"\n… and {len(by_msg) - 15} more distinct messages (see `sweep.csv`).")
        L.append("")
    path.write_text("\n".join(L), encoding="utf-8")
