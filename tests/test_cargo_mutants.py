"""The per-crate scores of a cargo-mutants run, on a hand-made mutants.out."""
import json

from drive_study import cargo_mutants


def _out(tmp_path, **files):
    out = tmp_path / "fmu-x" / "mutants.out"
    out.mkdir(parents=True)
    for name, lines in files.items():
        (out / f"{name}.txt").write_text("".join(f"{x}\n" for x in lines), encoding="utf-8")
    return out


def test_a_resumed_run_counts_the_mutants_caught_before(tmp_path):
    out = _out(tmp_path, previously_caught=["a", "b", "c"], caught=["d"], missed=["e"], timeout=["f"], unviable=["g", "h"])
    outcomes = {"outcomes": [
        {"scenario": "Baseline", "phase_results": [{"duration": 100.0}]},
        {"scenario": {"Mutant": {}}, "phase_results": [{"duration": 2.0}, {"duration": 1.0}]},
        {"scenario": {"Mutant": {}}, "phase_results": [{"duration": 4.5}]},
    ]}
    (out / "outcomes.json").write_text(json.dumps(outcomes), encoding="utf-8")
    s = cargo_mutants.scores(out)
    assert s == {"caught": 4, "missed": 1, "timeout": 1, "unviable": 2, "mutants": 8, "seconds": 7.5}
    assert cargo_mutants.share(s) == 80.0
    assert cargo_mutants.table(tmp_path).splitlines()[2] == "| fmu-x | 8 | 4 | 1 | 1 | 2 | 80.0 % | 0 min |"


def test_a_mutant_caught_on_a_retry_is_no_longer_missed(tmp_path):
    out = _out(tmp_path, previously_caught=["a"], caught=["b"], missed=["b", "c"])
    s = cargo_mutants.scores(out)
    assert (s["caught"], s["missed"], s["mutants"]) == (2, 1, 3)
    assert cargo_mutants.share({"caught": 0, "missed": 0}) is None


def test_unviable_mutants_filed_with_the_caught_by_a_resume_stay_unviable(tmp_path):
    out = _out(tmp_path, previously_caught=["a", "u"], previously_unviable=["u"], caught=["b"])
    s = cargo_mutants.scores(out)
    assert (s["caught"], s["unviable"], s["mutants"]) == (2, 1, 3)


def test_only_the_mutants_of_the_current_source_are_counted(tmp_path):
    out = _out(tmp_path, previously_caught=["f.rs:10:1: old name", "f.rs:12:1: kept"], caught=["f.rs:17:1: moved"])
    current = ["f.rs:12:1: kept", "f.rs:17:1: moved"]
    assert cargo_mutants.scores(out, current)["caught"] == 2
    (tmp_path / "lists").mkdir()
    (tmp_path / "lists" / "fmu-x.txt").write_text("\n".join(current) + "\n", encoding="utf-8")
    assert "| fmu-x | 2 | 2 | 0 |" in cargo_mutants.table(tmp_path, tmp_path / "lists")
