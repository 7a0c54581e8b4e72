"""Per-module counts of a mutmut run (scripts/mutmut): reads `mutmut results --all true` (lines
`    drive_study.paper.x_snr_db__mutmut_12: survived`) on stdin and prints, per mutated module,
the mutants, killed, survived, no tests, timeout, suspicious and any other status, and the share
killed of the viable mutants (those some selected test ran: killed + survived + timeout +
suspicious).

    .venv/bin/mutmut results --all true | .venv/bin/python -m drive_study.mutation
"""
import sys
from collections import Counter, defaultdict

COLUMNS = ("killed", "survived", "no tests", "timeout", "suspicious")
VIABLE = ("killed", "survived", "timeout", "suspicious")


def module_of(name):
    """`drive_study.paper.x_snr_db__mutmut_12` -> `drive_study.paper` (also for methods,
    `drive_study.three_phase.xǁ_Motorǁstep__mutmut_3`)."""
    return name.split("__mutmut_")[0].rsplit(".", 1)[0]


def count(lines):
    """{module: Counter(status)} of the result lines (others ignored)."""
    out = defaultdict(Counter)
    for line in lines:
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            out[module_of(name)][status.strip()] += 1
    return out


def table(counts):
    """The per-module table (text), with a total row."""
    others = sorted({s for c in counts.values() for s in c} - set(COLUMNS))
    head = ["module", "mutants", *COLUMNS, *others, "killed/viable"]
    rows = []
    total = Counter()
    for module in sorted(counts):
        c = counts[module]
        total.update(c)
        rows.append([module, *_cells(c, others)])
    rows.append(["total", *_cells(total, others)])
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    return "\n".join("  ".join(str(x).rjust(w) if k else str(x).ljust(w) for k, (x, w) in enumerate(zip(r, widths)))
                     for r in [head, *rows])


def _cells(c, others):
    viable = sum(c[s] for s in VIABLE)
    share = f"{100.0 * c['killed'] / viable:.1f} %" if viable else "—"
    return [sum(c.values()), *(c[s] for s in COLUMNS), *(c[s] for s in others), share]


if __name__ == "__main__":
    print(table(count(sys.stdin)))
