"""Docs that run: every code example in README.md, in the pages of the documentation site
(docs/**/*.md, built by scripts/docs) and in the documentation fragments
modelDescription/<Model>.html (packaged as documentation/index.html in dist/<Model>.fmu) is
executed, and the numbers its comments state are checked.

Examples
  * README.md and every page of the site, docs/**/*.md (but the folders scripts/docs generates,
    docs/fmus/ and docs/results/): every ```python fenced block, run with cwd = the repository
    root (their paths are 'dist/...'); ids README-1, README-2, ..., docs/<page>-1, ...; every
    ```sh block too (bash, cwd = a copy of the root, exit status 0), but those of SH_SKIP, each
    with its reason; ids README-sh-1, docs/<page>-sh-1, ...
  * modelDescription/<Model>.html: every <pre> block, HTML entities unescaped, run with
    cwd = dist/ (the examples open '<Model>.fmu'); ids <Model>-1, <Model>-2, ...
  * dist/fmi3/<Model>.fmu's documentation/index.html (the FMI 3.0 page fmi-build generates: an
    FMI 3.0 fmpy example, and the fragment's examples except those that call fmpy's FMI 2.0
    interface directly), every <pre> block, run with cwd = dist/fmi3/; ids <Model>-fmi3-1, ...
  * test_packaged_doc_is_the_tested_one: documentation/index.html inside dist/<Model>.fmu holds
    exactly the same <pre> blocks as the fragment (so the shipped doc is what was run here;
    rebuild with scripts/build-fmus after editing a fragment).

Each block runs in its own subprocess of this Python (sys.executable, the .venv), unchanged:
a small runner compiles it under its own file name and wraps print() so that it records, for
every print call made from the block's own code, the line number and the printed text.

Claims: a line of the form

    print(<expr>)   # prints <N> [anything else]     (the figure the example prints)
    print(<expr>)   # about <N> [anything else]      (an approximate figure)

is a claim. Every line that this print writes must be a number x (the whole printed text,
parsed with float()) that agrees with N to N's stated precision:

  * 'prints N': N is a decimal number (optional sign, optional fraction, optional exponent) and
    x must round to it at its last stated digit, |x - N| <= 10**(e - d) / 2, d the number of
    digits after N's decimal point, e its exponent (0 without one): 'prints 38.1885' allows
    +-0.00005, 'prints 2.5e-08' +-5e-10, 'prints 320' +-0.5. So a stated figure one unit of its
    last digit off what the example prints fails: for every 'prints' claim of a README block,
    test_example_runs_and_says_the_truth also checks, on the run's own prints, that the claim
    with its figure changed by one unit of the last digit, up or down, is rejected.
  * 'about N': N has no exponent and |x - N| <= max(0.005 * |N|, 10**-d), i.e. within 0.5 % of N
    or within one unit of N's last stated digit, whichever is larger ('about 0.0427' allows
    +-0.00021, 'about 28.30' +-0.14, 'about 0.00' +-0.01, 'about 320' +-1.6): for rounded
    figures and for what varies by more than a last digit.

The claim's print must be a single-line call and must run at least once. Every block must
contain at least one claim, so an example that stops computing what its text states fails
instead of passing silently. The block must also exit with status 0.

Quiet: a block of README.md or of the site writes nothing but its own print calls' lines (no
library log on stdout, nothing on stderr), so that what a reader sees is what the page shows.
And the table of the SSP runs (docs/masters.md, *Running the SSP systems*) states, cell by cell,
the figures that the SSP example's 'prints' claims state
(test_readme_ssp_table_is_what_the_example_prints); every relative link of README.md names a
file of the repository, and an anchor of a Markdown page one of its headings (the site's own
links are checked by scripts/docs: mkdocs build --strict).
"""
import collections
import decimal
import html
import json
import pathlib
import re
import subprocess
import sys
import zipfile

import pytest
from conftest import MODELS

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
DOCS = ROOT / "docs"
#: the folders of docs/ that scripts/docs generates (from dist/ and results/), not pages to run
DOCS_GENERATED = ("fmus", "results")
TIMEOUT_S = 300

CLAIM = re.compile(r"^\s*print\(.*\)\s*#\s*(?P<kind>about|prints)\s+"
                   r"(?P<n>[-+]?\d+(?:\.(?P<frac>\d+))?(?:[eE](?P<exp>[-+]?\d+))?)(?![\d.eE])")
CLAIM_WORD = re.compile(r"#\s*(about|prints)\b")
PRE = re.compile(r"<pre(?:\s[^>]*)?>(.*?)</pre>", re.S | re.I)
FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
SH_FENCE = re.compile(r"^```sh[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)
#: shell blocks (README.md, docs/) not run here: the first line of the block -> why
SH_SKIP = {
    "scripts/reproduce": "the two entry points themselves: scripts/test runs this suite (CI runs "
                         "scripts/test); scripts/reproduce is the study that tests/test_study.py "
                         "recomputes cell by cell",
    "scripts/bench": "the benchmarks: minutes of wall-clock timing, meaningful only on a quiet machine",
    ".venv/bin/dask scheduler": "a multi-host recipe: host A, its workers and the … grid are placeholders",
}

# Runs one block (argv[1]) unchanged; records (line, text) of the block's own print calls
# into argv[2] as JSON, also on failure.
RUNNER = r"""
import builtins, json, sys
path, out = sys.argv[1], sys.argv[2]
sys.argv = [path]
with open(path, encoding="utf-8") as f:
    code = compile(f.read(), path, "exec")
records, _print = [], builtins.print
def print(*args, sep=" ", end="\n", file=None, flush=False):
    caller = sys._getframe(1)
    if caller.f_code.co_filename == path and file is None:
        records.append((caller.f_lineno, (" " if sep is None else sep).join(map(str, args))))
    _print(*args, sep=sep, end=end, file=file, flush=flush)
builtins.print = print
try:
    exec(code, {"__name__": "__main__", "__file__": path, "__builtins__": builtins})
finally:
    with open(out, "w") as f:
        json.dump(records, f)
"""


def doc_pages():
    """The site's pages: docs/**/*.md but the generated folders, sorted."""
    return sorted(p for p in DOCS.rglob("*.md") if p.relative_to(DOCS).parts[0] not in DOCS_GENERATED)


def markdown_docs():
    """(label, path) of README.md and of each page of the site; labels README, docs/<page>."""
    return [("README", ROOT / "README.md")] + [(f"docs/{p.relative_to(DOCS).with_suffix('').as_posix()}", p)
                                               for p in doc_pages()]


def md_blocks(path, fence=None):
    return (fence or FENCE).findall(path.read_text(encoding="utf-8"))


def readme_blocks():
    return md_blocks(ROOT / "README.md")


def docs_blocks():
    """Every ```python block of README.md and of the site's pages."""
    return [b for _, path in markdown_docs() for b in md_blocks(path)]


def pre_blocks(doc):
    return [html.unescape(b).strip("\n") + "\n" for b in PRE.findall(doc)]


def fragment_blocks(model):
    return pre_blocks((ROOT / "modelDescription" / f"{model}.html").read_text(encoding="utf-8"))


def sh_blocks():
    """pytest params of every ```sh block of README.md and of the site's pages."""
    return [pytest.param(code, id=f"{label}-sh-{k}") for label, path in markdown_docs()
            for k, code in enumerate(md_blocks(path, SH_FENCE), 1)]


def sh_skip_reason(code):
    first = code.strip().splitlines()[0]
    return next((why for start, why in SH_SKIP.items() if first.startswith(start)), None)


@pytest.mark.parametrize("code", sh_blocks())
def test_readme_shell_block_runs(code, tmp_path):
    """Run in a directory that links the repository's entries but results/, so that what a
    block writes there (e.g. results/sweep) starts empty, as on a fresh clone."""
    why = sh_skip_reason(code)
    if why is not None:
        pytest.skip(why)
    for entry in ROOT.iterdir():
        if entry.name != "results":
            (tmp_path / entry.name).symlink_to(entry)
    proc = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          timeout=TIMEOUT_S)
    assert proc.returncode == 0, f"exit status {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"


def test_every_sh_skip_names_a_readme_block():
    firsts = [p.values[0].strip().splitlines()[0] for p in sh_blocks()]
    for start in SH_SKIP:
        assert any(f.startswith(start) for f in firsts), f"SH_SKIP entry {start!r} matches no block of README.md or docs/"


def fmi3_blocks(model):
    """The <pre> blocks of the FMI 3.0 FMU's packaged page (None if it is not built)."""
    fmu = DIST / "fmi3" / f"{model}.fmu"
    if not fmu.exists():
        return None
    with zipfile.ZipFile(fmu) as z:
        return pre_blocks(z.read("documentation/index.html").decode("utf-8"))


def all_examples():
    out = [pytest.param(code, ROOT, id=f"{label}-{k}")
           for label, path in markdown_docs() for k, code in enumerate(md_blocks(path), 1)]
    for model in MODELS:
        out += [pytest.param(code, DIST, id=f"{model}-{k}")
                for k, code in enumerate(fragment_blocks(model), 1)]
        blocks = fmi3_blocks(model)
        if blocks is None:   # fails in the test, with the reason
            out.append(pytest.param(f"# dist/fmi3/{model}.fmu\n", DIST / "fmi3", id=f"{model}-fmi3"))
        out += [pytest.param(code, DIST / "fmi3", id=f"{model}-fmi3-{k}")
                for k, code in enumerate(blocks or [], 1)]
    return out


def claims(code):
    """{line number (1-based): (N as float, tolerance, claim text)} of the block's claims."""
    found = {}
    for no, line in enumerate(code.splitlines(), 1):
        m = CLAIM.match(line)
        if not m or (m["kind"] == "about" and m["exp"] is not None):   # 'about' has no exponent
            continue
        n = float(m["n"])
        unit = 10.0 ** (int(m["exp"] or 0) - len(m["frac"] or ""))
        tol = unit / 2 * (1 + 1e-9) if m["kind"] == "prints" else max(0.005 * abs(n), unit)
        found[no] = (n, tol, line.strip())
    return found


def changed_figures(code):
    """For each 'prints' claim: (line number, its figure, (the figure one unit of its last digit
    up or down, the code with that figure instead)), both ways."""
    lines = code.splitlines(keepends=True)
    for no, line in enumerate(lines, 1):
        m = CLAIM.match(line)
        if m and m["kind"] == "prints":
            n = decimal.Decimal(m["n"])
            unit = decimal.Decimal((0, (1,), n.as_tuple().exponent))
            for other in (str(n + unit), str(n - unit)):
                changed = line[:m.start("n")] + other + line[m.end("n"):]
                yield no, m["n"], (other, "".join(lines[:no - 1] + [changed] + lines[no:]))


def noise(proc, prints):
    """What the block's process wrote besides its own print calls: stdout lines that are none of
    those prints' lines (as many of each as printed), and stderr's lines."""
    own = collections.Counter(line for _, s in prints for line in s.splitlines())
    extra = []
    for line in proc.stdout.splitlines():
        if own[line] > 0:
            own[line] -= 1
        else:
            extra.append(line)
    return extra + proc.stderr.splitlines()


def run_block(code, cwd, tmp_path):
    script, records = tmp_path / "example.py", tmp_path / "prints.json"
    script.write_text(code, encoding="utf-8")
    proc = subprocess.run([sys.executable, "-c", RUNNER, str(script), str(records)], cwd=cwd,
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    prints = json.loads(records.read_text()) if records.exists() else []
    return proc, prints


def check(code, proc, prints, quiet=False):
    """The list of problems (empty: the block runs and says the truth; with `quiet`, and prints
    nothing else)."""
    problems = []
    if proc.returncode != 0:
        problems.append(f"exit status {proc.returncode}\n--- stderr ---\n{proc.stderr[-4000:]}")
    stated = claims(code)
    for no, line in enumerate(code.splitlines(), 1):
        if CLAIM_WORD.search(line) and no not in stated:
            problems.append(f"line {no}: malformed claim (want 'print(expr)  # prints N' or "
                            f"'# about N'): {line.strip()}")
    if not stated:
        problems.append("no checkable claim (a line 'print(expr)  # prints N' or '# about N')")
    for no, (n, tol, text) in stated.items():
        got = [s for line, s in prints if line == no]
        if not got:
            problems.append(f"line {no} never printed: {text}")
        for s in got:
            try:
                x = float(s)
            except ValueError:
                problems.append(f"line {no} printed {s!r}, not a number: {text}")
                continue
            if not abs(x - n) <= tol:
                problems.append(f"line {no} printed {x!r}, claim {n:g} +- {tol:.3g}: {text}")
    extra = noise(proc, prints) if quiet else []
    if extra:
        problems.append(f"not quiet: {len(extra)} lines besides the block's own prints, e.g.\n"
                        + "\n".join(line[:300] for line in extra[:5]))
    return problems


@pytest.mark.parametrize("code, cwd", all_examples())
def test_example_runs_and_says_the_truth(code, cwd, tmp_path):
    where = DIST if cwd == ROOT else cwd   # README and site blocks open dist/<Model>.fmu
    for model in MODELS:
        if f"{model}.fmu" in code and not (where / f"{model}.fmu").exists():
            pytest.fail(f"{where / model}.fmu missing: run scripts/build-fmus first")
    proc, prints = run_block(code, cwd, tmp_path)
    problems = check(code, proc, prints, quiet=cwd == ROOT)   # README's and the site's blocks: quiet too
    assert not problems, "\n".join(problems) + f"\n--- stdout ---\n{proc.stdout[-4000:]}"
    if cwd == ROOT:
        problems = [f"line {no}: the stated {figure} changed to {other} still passes"
                    for no, figure, (other, changed) in changed_figures(code) if not check(changed, proc, prints)]
        assert not problems, "\n".join(problems)


@pytest.mark.parametrize("model", MODELS)
def test_packaged_doc_is_the_tested_one(model):
    fmu = DIST / f"{model}.fmu"
    if not fmu.exists():
        pytest.fail(f"{fmu} missing: run scripts/build-fmus first")
    with zipfile.ZipFile(fmu) as z:
        shipped = pre_blocks(z.read("documentation/index.html").decode("utf-8"))
    assert shipped == fragment_blocks(model), \
        f"{fmu.name}: documentation/index.html differs from modelDescription/{model}.html: rebuild"


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_doc_has_fmi3_examples_only(model):
    blocks = fmi3_blocks(model)
    assert blocks, f"dist/fmi3/{model}.fmu missing or without examples: run scripts/build-fmus"
    assert any("FMU3Slave" in b for b in blocks)
    for b in blocks:
        assert "fmpy.fmi2" not in b and "FMU2Slave" not in b and "linux64" not in b, b


def test_every_doc_has_examples():
    assert readme_blocks(), "README.md: no ```python block"
    assert doc_pages(), "docs/: no page"
    assert len(docs_blocks()) > len(readme_blocks()), "docs/: no ```python block"
    for model in MODELS:
        assert fragment_blocks(model), f"modelDescription/{model}.html: no <pre> example"


def test_the_claim_checker_rejects_wrong_claims():
    """The checker itself: a wrong number, a non-number, a missing print, no claim at all."""
    ok = subprocess.CompletedProcess([], 0, "", "")
    code = "x = 2\nprint(x)  # about 2.0\n"
    assert check(code, ok, [(2, "2.03")]) == []
    assert check(code, ok, [(2, "2.2")])             # 10 % off (tolerance max(0.5 %, 0.1) = 0.1)
    assert check(code, ok, [(2, "2.0"), (2, "3.0")]) # every print of a claim line is checked
    assert check("print(2)  # about 2.\n", ok, [(1, "2")])   # a malformed claim is not ignored
    assert check(code, ok, [(2, "2 V")])             # not a number
    assert check(code, ok, [])                       # never printed
    assert check("print(1)\n", ok, [(1, "1")])       # no claim
    assert check(code, subprocess.CompletedProcess([], 1, "", "boom"), [(2, "2")])
    assert claims("print(r['v'][-1])   # about -113.1 V at t = 0.05 s")[1][:2] == (-113.1, 0.005 * 113.1)
    assert claims("print(e)  # about 0.00 V")[1][:2] == (0.0, 0.01)
    assert claims("print(e)  # about 1e-3") == {}    # exponents are not an 'about' format
    # 'prints N': the printed number rounds to N at N's last stated digit
    code = "x = 38.18851972\nprint(x)  # prints 38.1885 dB\n"
    assert check(code, ok, [(2, "38.18851972453607")]) == []
    assert check(code, ok, [(2, "38.1885")]) == []
    assert check(code, ok, [(2, "38.18846")]) == []
    assert check(code, ok, [(2, "38.1886")])          # one unit of the last digit off
    assert check(code, ok, [(2, "38.18844")])         # 'about' would take 38.00 ... 38.38
    assert check(code.replace("38.1885", "38.196"), ok, [(2, "38.18851972453607")])
    assert claims("print(e)  # prints 2.5e-08")[1][:2] == (2.5e-08, pytest.approx(5e-10))
    assert claims("print(n)  # prints 320 V")[1][:2] == (320.0, pytest.approx(0.5))
    assert check("print(2)  # prints 2.\n", ok, [(1, "2")])   # malformed, not ignored
    assert [(no, f, c[0]) for no, f, c in changed_figures(code)] == [(2, "38.1885", "38.1886"),
                                                                      (2, "38.1885", "38.1884")]
    assert [c[0] for _, _, c in changed_figures("print(e)  # prints 2.5e-08\n")] == ["2.6E-8", "2.4E-8"]
    assert all(check(c[1], ok, [(2, "38.1885")]) for _, _, c in changed_figures(code))
    # quiet: nothing but the block's own prints
    loud = subprocess.CompletedProcess([], 0, "[debug] [FMI Library: FMILIB] Parsing\n38.1885\n", "")
    assert check(code, loud, [(2, "38.1885")]) == []
    assert check(code, loud, [(2, "38.1885")], quiet=True)
    assert check(code, subprocess.CompletedProcess([], 0, "38.1885\n", "Warning\n"), [(2, "38.1885")], quiet=True)
    assert check(code, subprocess.CompletedProcess([], 0, "38.1885\n", ""), [(2, "38.1885")], quiet=True) == []


SSP_TABLE_ROW = re.compile(r"^\| `(?P<name>\w+)\.ssp` [^|]*\|(?P<cells>(?:[^|]*\|){3})", re.M)
SSP_PRINT = re.compile(r'snrs\["(?P<name>\w+)", "(?P<master>[\w.]+)"\]')


SSP_PAGE = DOCS / "masters.md"


def test_readme_ssp_table_is_what_the_example_prints():
    """docs/masters.md (*Running the SSP systems*): the table of the SSP runs states, for each
    system and master (libcosim, Ecos, fmpy.ssp), the figure that the SSP example's 'prints'
    claim states, and that the docs test compares with what the example prints."""
    text = SSP_PAGE.read_text(encoding="utf-8")
    block = next(b for b in md_blocks(SSP_PAGE) if "simulate_ssp" in b and "CosimExecution" in b)
    stated = {}
    for line in block.splitlines():
        m, p = SSP_PRINT.search(line), CLAIM.match(line)
        if m and p and p["kind"] == "prints":
            stated[m["name"], m["master"]] = p["n"]
    rows = {m["name"]: [c.strip() for c in m["cells"].split("|")[:3]] for m in SSP_TABLE_ROW.finditer(text)}
    assert len(stated) == 6 and set(rows) == {"Table2Cell", "ThreePhaseDrive"}, (stated, rows)
    for name, cells in rows.items():
        for master, cell in zip(("libcosim", "Ecos", "fmpy.ssp"), cells):
            assert cell == f"{stated[name, master]} dB", \
                f"{SSP_PAGE.name} table, {name} / {master}: {cell!r}, the example prints {stated[name, master]}"


MD_LINK = re.compile(r"\]\((?P<target>[^)\s#]*)(?:#(?P<anchor>[^)\s]+))?\)")
MD_HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*$", re.M)


def slug(heading):
    """The anchor of a heading, as mkdocs' toc and GitHub make it of a plain heading."""
    text = re.sub(r"[`*]", "", heading)
    return re.sub(r"[\s]+", "-", re.sub(r"[^\w\s-]", "", text).strip().lower())


def test_readme_links_resolve():
    """README.md is not part of the site (whose build checks its links): every relative link of
    it names a file or folder of the repository, and a '#anchor' on a Markdown file one of that
    file's headings."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = [m for m in MD_LINK.finditer(text) if not re.match(r"[a-z]+:", m["target"])]
    assert links, "README.md: no relative link (to the documentation)"
    for m in links:
        target = (ROOT / m["target"]) if m["target"] else ROOT / "README.md"
        assert target.exists(), f"README.md links {m['target']!r}, which does not exist"
        if m["anchor"] and target.suffix == ".md":
            anchors = {slug(h) for h in MD_HEADING.findall(target.read_text(encoding="utf-8"))}
            assert m["anchor"] in anchors, f"README.md links {m.group(0)!r}: no such heading in {m['target']}"
    assert slug("Block steps (FMI 3.0): exact at any multiple of the tick") == "block-steps-fmi-30-exact-at-any-multiple-of-the-tick"
