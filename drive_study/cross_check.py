"""Reference results of the FMUs for the FMI cross-check: per FMU, FMI version and interface
type, a directory laid out as the cross-check rules (modelica/fmi-cross-check,
FMI-CROSS-CHECK-RULES.md, version 4.1, §9.1.4-9.1.5 and Appendix B) ask of an exporting tool:

  dist/cross-check/fmus/<FMI version>/<cs|me>/<platform>/<tool>/<tool version>/<Name>/
      <Name>.fmu  <Name>_in.csv (if the FMU has inputs)  <Name>_ref.csv  <Name>_ref.opt  README.md

- <platform>: `linux64` for FMI 2.0, the rules' platform name and the FMU's own binaries/linux64;
  `x86_64-linux` for FMI 3.0, the FMI 3.0 platform tuple and the FMU's binaries/x86_64-linux (the
  rules list FMI 1.0 and 2.0 only). The same directory again under each other platform whose
  binary the FMU carries and the rules name: `win64` for FMI 2.0 (the rules have no aarch64
  name), `x86_64-windows` and `aarch64-linux` for FMI 3.0. The references are computed with the
  native binary; scripts/test-platforms replays them with the Windows and ARM binaries (under
  Wine and qemu-user) and finds them bit for bit, or states the difference (its README).
- <tool>/<tool version>: `deltasigma-drive` (the modelDescription's generationTool) and the
  Cargo workspace version, so that `dist/cross-check` is a drop-in for a fork of the cross-check
  repository and fmpy's validator (`fmpy.cross_check.validate_vendor_repo`) runs on it unchanged.
- CSV: comma-separated, the header's names in double quotes, time first, numbers unquoted as C
  floating-point literals (Python's shortest round-trip repr, so a reader gets the very doubles
  written), Booleans 0/1, at most 10 signals, under 1 MB.
- Inputs (`_in.csv`): continuous signals linearly interpolated between rows (rules §9.1.4); a
  discontinuity is two rows at one time, the second the value after it. A co-simulation
  master applies them at each communication point; the FMUs hold inputs over the step.
- Model Exchange inputs: a zero-order hold. The `me` directories' `_in.csv` is piecewise
  constant over each output interval [t_k, t_k+1): the value a co-simulation master sets at t_k
  (the `cs` file's value at t_k), held, with two rows at every t_k (the value before, then the
  value after: the rules' step notation). An ME importer sees a linear input only where it
  applies it: fmpy's `simulateME` sets inputs at communication points and input events (rows
  with one time) and not inside CVode's right-hand side, so a linear input would be held
  piecewise constant there, and without an event CVode would integrate across the jump unaware
  of it. A ZOH whose changes are events is what every ME importer integrates exactly: each hold
  interval is a smooth initial-value problem, and fmpy re-initializes CVode at each event.

The reference is not computed by the path the tests replay (fmpy's `simulate_fmu`, its `Input`
and `Recorder`): `reference_cs` steps the FMU in this module's own loop through `drive_study.fmu`
on the grid t_k = StartTime + k·StepSize, setting the inputs read back from the written
`_in.csv` and evaluated by the rule above at t_k (the value after a discontinuity at t_k, as it
holds over [t_k, t_k+1)), and records the outputs after initialization and after each step.
For Model Exchange (`me` dirs, for any FMU whose description has ModelExchange) `reference_me`
steps the co-simulation FMU over each hold interval in ME_SUBSTEPS equal sub-steps with the
held input of the ZOH `_in.csv` (constant over the sub-step, so nothing is approximated in the
input): the motor's co-simulation step is exact for its linearized model and RK4 at <= 10 us
for the nonlinear one, so the reference is the ME system's solution for that input to far below
ME_RTOL (tests/test_cross_check.py measures the step-size dependence).

Usage: python -m drive_study.cross_check [--dist dist] [--out dist/cross-check]
"""
import argparse
import dataclasses
import math
import pathlib
import re
import shutil
import sys
import zipfile

import numpy as np

from .fmu import DIST, ROOT, Port, fmu_file, fmu_names, get_values, initialize, open_fmu

TOOL = "deltasigma-drive"
#: the platform directories of each FMI version, the native one (where the references are
#: computed) first
PLATFORMS = {"2.0": ("linux64", "win64"), "3.0": ("x86_64-linux", "x86_64-windows", "aarch64-linux")}
#: co-simulation: a master on the grid of `_ref.opt` with the inputs of `_in.csv` reproduces
#: `_ref.csv` bit for bit (the FMUs are deterministic and the CSV round trip is exact)
CS_RTOL = 0.0
#: model exchange: continuous outputs within this fraction of each signal's range (max - min of
#: the reference over the run), CVode at `RelTol` of `_ref.opt` (ME_REL_TOL) with the ZOH inputs
ME_RTOL = 1e-5
#: CVode's relative tolerance that the `me` directories' `_ref.opt` states
ME_REL_TOL = 1e-8
#: co-simulation sub-steps per hold interval in `reference_me`
ME_SUBSTEPS = 20
TAU3 = 2 * math.pi / 3


def tool_version(root=ROOT):
    """The Cargo workspace version (the FMUs' version), e.g. "0.1.0"."""
    text = (pathlib.Path(root) / "Cargo.toml").read_text(encoding="utf-8")
    return re.search(r'^\[workspace\.package\][^\[]*?^version\s*=\s*"([^"]+)"', text, re.M | re.S).group(1)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One reference run: the FMU's default parameters (the cross-check sets none), the inputs
    `inputs(grid)` -> (names, rows) or None, the outputs recorded."""
    model: str
    text: str
    stop_time: float
    step_size: float
    outputs: tuple
    inputs: object = None
    rel_tol: float = 1e-6

    def grid(self):
        n = round(self.stop_time / self.step_size)
        return [k * self.step_size for k in range(n + 1)]


def balanced(amplitude, frequency, t):
    th = 2 * math.pi * frequency * t
    return [amplitude * math.cos(th), amplitude * math.cos(th - TAU3), amplitude * math.cos(th + TAU3)]


def motor_inputs(grid, load_time=0.45, load=2.0):
    """A balanced 320 V, 50 Hz supply (v_a = 320 cos(2π·50·t)) from t = 0 and a load torque step
    0 -> `load` N·m at the grid point nearest `load_time` (two rows at that time)."""
    k_load = round(load_time / (grid[1] - grid[0]))
    rows = []
    for k, t in enumerate(grid):
        v = balanced(320.0, 50.0, t)
        if k == k_load:
            rows.append([t, *v, 0.0])
        rows.append([t, *v, load if k >= k_load else 0.0])
    return ("v_a", "v_b", "v_c", "load_torque"), rows


def sine_reference(amplitude):
    def inputs(grid):
        return ("v_ref",), [[t, amplitude * math.sin(2 * math.pi * 50.0 * t)] for t in grid]
    return inputs


def balanced_reference(amplitude):
    def inputs(grid):
        return ("v_a_ref", "v_b_ref", "v_c_ref"), [[t, *balanced(amplitude, 50.0, t)] for t in grid]
    return inputs


SCENARIOS = {s.model: s for s in (
    Scenario("InductionMotor",
             "Start-up of the nonlinear motor (model = 1, the default) from rest on a balanced 320 V, "
             "50 Hz supply, no load until a 2 N.m load torque step at t = 0.45 s: the speed settles "
             "near 150.3 rad/s (slip 0.043) by 0.45 s, then drops under the load.",
             0.6, 2e-4, ("i_a", "i_b", "i_c", "w_m", "torque", "slip_actual"), motor_inputs),
    Scenario("ThreePhaseSource",
             "The default source (192 V, 50 Hz, phase 0, no soft start) over two periods; no inputs.",
             0.04, 1e-4, ("v_a", "v_b", "v_c", "v_ref")),
    # 10 ticks per step: a bitstream recorded tick by tick fails the cross-check's own comparison
    # against itself (fmpy.cross_check.validate_result resamples the reference onto 1000 points
    # and misses single-tick pulses); at 10 ticks v_out_avg carries the pulse density.
    Scenario("DeltaSigmaModulator",
             "The default modulator (DELSIG NTF, order 4, OSR 1000, two levels +-320 V, fs = 100 kHz) "
             "over one period of v_ref = 190 sin(2 pi 50 t) V in steps of 10 ticks (100 us): v_out is "
             "the level of each step's last tick, v_out_avg the exact mean of its 10 levels.",
             0.02, 1e-4, ("v_out", "v_out_avg", "y_peak", "stability_margin", "switch_count", "overload"),
             sine_reference(190.0)),
    Scenario("PwmModulator",
             "The default PWM leg (natural sampling, 5 kHz triangle carrier, +-320 V) over one period "
             "of v_ref = 250 sin(2 pi 50 t) V (linear range), steps of 10 us: edges inside a step "
             "show in v_out_avg.",
             0.02, 1e-5, ("v_out", "v_out_avg", "switch_count", "switching_rate", "overmodulation"),
             sine_reference(250.0)),
    Scenario("VectorDeltaSigmaModulator",
             "The default vector modulator (the hexagon integrator, NTF 1 - 1/z, legs +-320 V, fs = "
             "100 kHz) over one period of balanced references 192 cos(2 pi 50 t + phase) V in steps of "
             "10 ticks (100 us): v_a_avg ... v_cm_avg the exact means of the legs over each step.",
             0.02, 1e-4, ("v_a_avg", "v_b_avg", "v_c_avg", "v_cm_avg", "state", "switch_count", "overload"),
             balanced_reference(192.0)),
)}


# ---- CSV in the cross-check's format ----------------------------------------------------

def literal(x):
    """A number as the rules want it: a C floating-point literal (ints and Booleans as 0/1...)."""
    if isinstance(x, (bool, np.bool_)):
        return "1" if x else "0"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{x} has no C literal the cross-check accepts")
    return repr(x)


def write_csv(path, names, rows):
    lines = [",".join(f'"{n}"' for n in ("time", *names))]
    lines += [",".join(literal(x) for x in row) for row in rows]
    pathlib.Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_csv(path):
    """(names without time, times, values[rows, names]) of a cross-check CSV."""
    lines = pathlib.Path(path).read_text(encoding="utf-8").splitlines()
    names = [n.strip().strip('"') for n in lines[0].split(",")]
    if names[0] != "time":
        raise ValueError(f"{path}: the first column is {names[0]!r}, not time")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:] if line], dtype=float)
    return names[1:], data[:, 0], data[:, 1:]


class InputTable:
    """The input of `_in.csv` as the rules define it at any time t: linear interpolation between
    rows, held before the first and after the last row, and at a time with several rows the last
    one (the value after the discontinuity, which holds from t on)."""

    def __init__(self, path=None, table=None):
        self.names, self.t, self.v = read_csv(path) if table is None else table
        self.t, self.v = np.asarray(self.t, dtype=float), np.asarray(self.v, dtype=float)
        if np.any(np.diff(self.t) < 0):
            raise ValueError(f"{path or 'table'}: time decreases")

    @classmethod
    def from_rows(cls, names, rows):
        rows = np.asarray(rows, dtype=float)
        return cls(table=(list(names), rows[:, 0], rows[:, 1:]))

    def at(self, t):
        j = int(np.searchsorted(self.t, t, side="right"))   # rows with time <= t
        if j == 0:
            return self.v[0]
        if self.t[j - 1] == t or j == len(self.t):
            return self.v[j - 1]
        t0, t1 = self.t[j - 1], self.t[j]
        return self.v[j - 1] + (self.v[j] - self.v[j - 1]) * ((t - t0) / (t1 - t0))


def zero_order_hold(names, rows, grid):
    """The ME input: the signal of `rows` (the rule above) sampled at each grid point t_k and held
    over [t_k, t_k+1); at every interior t_k two rows (the held value before, the new value
    after), the last row the value held over the last interval."""
    table = InputTable.from_rows(names, rows)
    held = [list(table.at(t)) for t in grid[:-1]]
    out = [[grid[0], *held[0]]]
    for k in range(1, len(grid) - 1):
        out += [[grid[k], *held[k - 1]], [grid[k], *held[k]]]
    out.append([grid[-1], *held[-1]])
    return names, out


# ---- the reference runs -------------------------------------------------------------------

def _run(ff, scn, inputs, substeps):
    """Steps the co-simulation FMU `ff` over the scenario's grid, each interval in `substeps`
    equal sub-steps; inputs at a sub-step's start (substeps = 1) or midpoint (> 1; for a ZOH
    table held over the grid intervals that is the held value). Returns the rows
    [t, outputs...] at the grid points."""
    grid = scn.grid()
    names = inputs.names if inputs else ()
    fmu = ff.new_instance("reference")
    try:
        initialize(fmu, ff, start_time=grid[0], stop_time=grid[-1], tolerance=scn.rel_tol,
                   inputs=dict(zip(names, inputs.at(grid[0]))) if inputs else None)
        port = Port(fmu, ff, *names) if names else None
        rows = [[grid[0], *get_values(fmu, ff, *scn.outputs)]]
        for t0, t1 in zip(grid[:-1], grid[1:]):
            for j in range(substeps):
                a = t0 + (t1 - t0) * j / substeps if j else t0
                b = t0 + (t1 - t0) * (j + 1) / substeps if j + 1 < substeps else t1
                if port:
                    port.set(*inputs.at(a if substeps == 1 else 0.5 * (a + b)))
                fmu.doStep(a, b - a)
            rows.append([t1, *get_values(fmu, ff, *scn.outputs)])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return rows


def reference_cs(ff, scn, inputs=None):
    """The co-simulation reference: one doStep per StepSize, the inputs at its start."""
    return _run(ff, scn, inputs, 1)


def reference_me(ff, scn, inputs=None, substeps=ME_SUBSTEPS):
    """The model-exchange reference from the co-simulation FMU at StepSize/`substeps`, the ZOH
    inputs (`zero_order_hold`) held over each StepSize (`inputs`: their InputTable)."""
    return _run(ff, scn, inputs, substeps)


# ---- the directories ----------------------------------------------------------------------

def model_dir(out, fmi_version, fmi_type, name, version=None, platform=None):
    """The directory of one FMU (the native platform's unless `platform`)."""
    return (pathlib.Path(out) / "fmus" / fmi_version / fmi_type / (platform or PLATFORMS[fmi_version][0])
            / TOOL / (version or tool_version()) / name)


def carried_platforms(ff, fmi_version):
    """The platform directories of `fmi_version` besides the native one whose binary the FMU
    carries."""
    with zipfile.ZipFile(ff.path) as z:
        folders = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2}
    return [p for p in PLATFORMS[fmi_version][1:] if p in folders]


def copy_to_platform(d, platform):
    """The native directory `d` under another platform, its README saying where the references
    come from."""
    target = d.parents[3] / platform / d.relative_to(d.parents[3]).relative_to(d.parts[-4])
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(d, target)
    native = d.parts[-4]
    with open(target / "README.md", "a", encoding="utf-8") as f:
        f.write(f"\nThe references are the {native} binary's; scripts/test-platforms replays the FMI 2.0 "
                f"co-simulation scenario with this platform's binary of the same FMU (under Wine or "
                f"qemu-user) and compares it bit for bit; the project's documentation (docs/platforms.md) states "
                f"any difference and its cause.\n")
    return target


def rel_tol(scn, fmi_type):
    """`_ref.opt`'s RelTol: the scenario's for co-simulation (the FMUs' tolerance argument),
    ME_REL_TOL for CVode in model exchange."""
    return scn.rel_tol if fmi_type == "cs" else ME_REL_TOL


def ref_opt(scn, fmi_type):
    lines = [f"StartTime, {literal(0.0)}", f"StopTime, {literal(scn.stop_time)}"]
    if fmi_type == "cs":
        lines.append(f"StepSize, {literal(scn.step_size)}")
    else:   # a variable-step solver, output every StepSize of the scenario
        lines.append(f"StepSize, {literal(0.0)}")
    lines += [f"RelTol, {literal(rel_tol(scn, fmi_type))}", f"OutputIntervalLength, {literal(scn.step_size)}"]
    return "\n".join(lines) + "\n"


def readme(scn, fmi_version, fmi_type, has_inputs):
    name = scn.model
    kind = {"cs": "Co-Simulation", "me": "Model Exchange"}[fmi_type]
    if fmi_type == "cs":
        how = (f"`drive_study.cross_check.reference_cs`: one `doStep` per communication step on the grid "
               f"t_k = k * {scn.step_size:g} s"
               + (", the inputs of `_in.csv` set at t_k (the value after a discontinuity at t_k)" if has_inputs else "")
               + "; outputs after initialization and after every step.")
        tol = ("Expected: identical (bit for bit) from a master on that grid with the inputs of `_in.csv` applied "
               "at each communication point (linear interpolation between rows; at a time with two rows the "
               "second). The FMU holds its inputs over a step (it cannot interpolate inputs), so a master "
               "stepping at another step size gets another, equally valid, result.")
        sim = (f"simulate_fmu('{name}.fmu', stop_time={scn.stop_time:g}, output_interval={scn.step_size:g}, "
               f"relative_tolerance={scn.rel_tol:g}"
               + (f", input=read_csv('{name}_in.csv')" if has_inputs else "") + f", output={list(scn.outputs)!r})")
    else:
        how = (f"`drive_study.cross_check.reference_me`: the Co-Simulation interface of the same FMU stepped at "
               f"{scn.step_size / ME_SUBSTEPS:g} s ({ME_SUBSTEPS} steps per output interval)"
               + (", each step's input the value `_in.csv` holds over it (constant: the reference is the "
                  "solution for exactly that input)" if has_inputs else "")
               + f"; outputs every {scn.step_size:g} s.")
        tol = (f"Expected: within {ME_RTOL:g} of each signal's range (max - min of the reference) with CVode at "
               f"RelTol = {ME_REL_TOL:g}"
               + (", the inputs applied at the events of `_in.csv` (every output interval)" if has_inputs else "")
               + ".")
        sim = (f"simulate_fmu('{name}.fmu', fmi_type='ModelExchange', solver='CVode', record_events=False, "
               f"stop_time={scn.stop_time:g}, "
               f"output_interval={scn.step_size:g}, relative_tolerance={ME_REL_TOL:g}"
               + (f", input=read_csv('{name}_in.csv')" if has_inputs else "") + f", output={list(scn.outputs)!r})")
    inputs_text = (f"`{name}_in.csv` (linear interpolation between rows; two rows at one time are a step, "
                   "the second row the value after it).")
    if fmi_type == "me":
        inputs_text = (
            f"`{name}_in.csv`, a zero-order hold: piecewise constant over each output interval "
            f"[t_k, t_k + {scn.step_size:g} s), the value the `cs` directory's `_in.csv` has at t_k, with two "
            "rows at every t_k (the value before, then the value after: a step in the rules' notation). "
            "Why: a Model Exchange importer applies inputs where it stops the solver, not inside its "
            "right-hand side (fmpy's `simulateME` sets them at communication points and at input events, "
            "i.e. rows with one time, and re-initializes CVode at each event), so a linearly interpolated "
            "input would reach the model held piecewise constant anyway, and its jumps would be "
            "integrated without an event; a ZOH whose changes are events is the input every ME importer "
            "integrates exactly.")
    return f"""# {name} — FMI {fmi_version} {kind}, x86-64 Linux

{scn.text}

- Parameters: the FMU's defaults (none is set).
- Inputs: {inputs_text if has_inputs else 'none.'}
- Outputs (`{name}_ref.csv`): {', '.join(f'`{o}`' for o in scn.outputs)}; see the FMU's documentation/index.html.
- Reference: {how}
- Comparison: {tol}

Replay with FMPy:

```python
from fmpy import simulate_fmu
from fmpy.util import read_csv
result = {sim}
```

Exported by {TOOL} (the FMUs' generationTool, fmi-build; a submission to the cross-check repository
names a tool ID of fmi-standard.org's tools.csv there), generated by `scripts/build-fmus`
(`python -m drive_study.cross_check`), checked by `tests/test_cross_check.py`.
"""


def fmi_types(ff):
    """The interface types of an FMU: "cs", and "me" if its description has ModelExchange."""
    return ["cs"] + (["me"] if ff.md.modelExchange is not None else [])


def write_model(out, ff, scn, fmi_type, version=None):
    """Writes one directory; returns its path."""
    fmi_version = "3.0" if ff.fmi3 else "2.0"
    d = model_dir(out, fmi_version, fmi_type, scn.model, version)
    d.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(ff.path, d / f"{scn.model}.fmu")
    inputs = None
    if scn.inputs is not None:
        names, rows = scn.inputs(scn.grid())
        if fmi_type == "me":
            names, rows = zero_order_hold(names, rows, scn.grid())
        write_csv(d / f"{scn.model}_in.csv", names, rows)
        inputs = InputTable(d / f"{scn.model}_in.csv")   # the values as the file gives them
    rows = (reference_cs if fmi_type == "cs" else reference_me)(ff, scn, inputs)
    write_csv(d / f"{scn.model}_ref.csv", scn.outputs, rows)
    (d / f"{scn.model}_ref.opt").write_text(ref_opt(scn, fmi_type), encoding="utf-8")
    (d / "README.md").write_text(readme(scn, fmi_version, fmi_type, inputs is not None), encoding="utf-8")
    return d


def build(dist=DIST, out=None, names=None):
    """All directories (FMI 2.0 and 3.0, cs and, where the FMU has it, me), `out` emptied first."""
    out = pathlib.Path(out or pathlib.Path(dist) / "cross-check")
    shutil.rmtree(out, ignore_errors=True)
    written = []
    for name in names or fmu_names():
        if name not in SCENARIOS:
            raise KeyError(f"{name} (fmus.txt) has no cross-check scenario in drive_study.cross_check.SCENARIOS")
        for fmi3 in (False, True):
            ff = open_fmu(str(fmu_file(name, dist, fmi3=fmi3)))
            for fmi_type in fmi_types(ff):
                d = write_model(out, ff, SCENARIOS[name], fmi_type)
                written.append(d)
                for platform in carried_platforms(ff, "3.0" if fmi3 else "2.0"):
                    written.append(copy_to_platform(d, platform))
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", default=str(DIST))
    ap.add_argument("--out", default=None, help="default: <dist>/cross-check")
    args = ap.parse_args(argv)
    for d in build(args.dist, args.out):
        size = sum(f.stat().st_size for f in d.iterdir() if f.suffix != ".fmu")
        print(f"{d}  {size // 1024:5d} kB besides the FMU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
