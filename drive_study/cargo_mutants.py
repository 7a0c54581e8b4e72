"""Per-crate scores of cargo-mutants runs (scripts/mutants): reads each
`target/mutants/<crate>/mutants.out/` and prints one Markdown row per crate — mutants, caught,
missed, timeout, unviable, the share caught of the viable mutants that finished (caught and
missed; a timeout is counted apart) and the build-and-test time the run spent.

A run continued with `scripts/mutants --resume` (cargo-mutants --iterate) keeps the mutants
caught before in `previously_caught.txt` (the unviable ones among them too, which the script
keeps apart in `previously_unviable.txt`) and tests only the rest again, so the counts here are
those of the whole run, earlier parts included.

    .venv/bin/python -m drive_study.cargo_mutants [target/mutants] [--current DIR]

Tests added to a source file move the lines after them, and a resumed run then tests the moved
mutants again under their new names: with `--current DIR`, holding `<crate>.txt` as
`cargo mutants --list` prints the crate's mutants now, only those are counted.
"""
import json
import pathlib
import sys

HEAD = "| crate | mutants | caught | missed | timeout | unviable | caught / (caught + missed) | build + test time |"
RULE = "|---|---:|---:|---:|---:|---:|---:|---:|"


def _lines(path):
    return [x for x in path.read_text(encoding="utf-8").splitlines() if x.strip()] if path.exists() else []


def scores(out, current=None):
    """{caught, missed, timeout, unviable, mutants, seconds} of one mutants.out directory (of
    the mutants in `current` only, if given)."""
    out = pathlib.Path(out)
    unviable = set(_lines(out / "unviable.txt")) | set(_lines(out / "previously_unviable.txt"))
    caught = (set(_lines(out / "caught.txt")) | set(_lines(out / "previously_caught.txt"))) - unviable
    missed = set(_lines(out / "missed.txt")) - caught
    timeout = set(_lines(out / "timeout.txt")) - caught
    if current is not None:
        caught, missed, timeout, unviable = (x & set(current) for x in (caught, missed, timeout, unviable))
    seconds = 0.0
    outcomes = out / "outcomes.json"
    if outcomes.exists():
        for o in json.loads(outcomes.read_text(encoding="utf-8"))["outcomes"]:
            if o.get("scenario") != "Baseline":
                seconds += sum(p.get("duration", 0.0) for p in o.get("phase_results", []))
    s = {"caught": len(caught), "missed": len(missed), "timeout": len(timeout), "unviable": len(unviable)}
    s["mutants"] = sum(s.values())
    s["seconds"] = seconds
    return s


def share(s):
    """caught / (caught + missed), in percent (None without any)."""
    n = s["caught"] + s["missed"]
    return 100.0 * s["caught"] / n if n else None


def row(crate, s):
    p = share(s)
    return (f"| {crate} | {s['mutants']} | {s['caught']} | {s['missed']} | {s['timeout']} | {s['unviable']} | "
            f"{'—' if p is None else f'{p:.1f} %'} | {s['seconds'] / 60.0:.0f} min |")


def table(root, current_dir=None):
    """The Markdown table of every crate under `root` (target/mutants) with a mutants.out (not
    CI's sample, `ci-sample`)."""
    rows = [HEAD, RULE]
    for d in sorted(pathlib.Path(root).iterdir()):
        if (d / "mutants.out").is_dir() and d.name != "ci-sample":
            listed = pathlib.Path(current_dir) / f"{d.name}.txt" if current_dir else None
            current = _lines(listed) if listed and listed.exists() else None
            rows.append(row(d.name, scores(d / "mutants.out", current)))
    return "\n".join(rows)


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    current = None
    if "--current" in argv:
        k = argv.index("--current")
        current = argv[k + 1]
        del argv[k : k + 2]
    print(table(argv[0] if argv else "target/mutants", current))


if __name__ == "__main__":
    main()
