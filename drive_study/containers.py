"""Container FMUs for FMI 2.0 masters: the SSP systems (`ssp.table2_cell`, `ssp.three_phase_drive`)
as single FMUs that run their components coupled at the modulator's tick inside, built with
fmpy's container engine (`fmpy.container_fmu`, fixedInternalStepSize = 1/fs).

  dist/containers/Table2Cell.fmu       source -> modulator -> linearized motor, reference motor
  dist/containers/ThreePhaseDrive.fmu  source -> three modulators -> nonlinear motor, reference motor

A master steps a container at any multiple of 1e-5 s (1 ms: 100 inner steps). Inside, every
fixed step steps all components over [t, t + 1e-5) in the order of the system, then copies each
connection's output to its input (Jacobi: the motor gets the level of the modulator's previous
tick; the source's outputs after a step are its values at the step's end, so the modulators see
v_ref(t) during [t, t + h), as in the SSP files in libcosim and Ecos). At initialization the
engine copies the connections once, connection after connection (a modulator's initial level
then follows the v_ref just copied to it), before the components leave initialization mode.

Every parameter of every component is a container parameter, with the system's value as start
(the engine sets the start values into the components when it is instantiated): `<component>.<p>`,
except that the motors (the drive's and the reference) are one machine whose parameters are one
set: `motor.<p>` is bound to every motor's `<p>` and, for Rs Rr Ls Lr Lm, to every modulator's
`motor_<p>` (one container variable, several component variables: the engine sets all of them;
see `bindings`). `load_torque` of the drive is one container input bound to both motors.
Outputs: `<component>.<output>` for the currents, the motors' mechanical outputs, the levels and
the modulators' `switching_rate` and `overload`; the modulators' calculated parameters (the NTF,
its predicted SNR) read only. documentation/index.html in the FMU lists every variable, what it is
bound to, and the engine's limits (a component's message reaches the master without the
component's name).

Usage: python -m drive_study.containers [--dist dist] [--out dist/containers]
"""
import argparse
import hashlib
import json
import pathlib
import shutil
import sys
import tempfile
import zipfile
from html import escape

from fmpy import read_model_description
from fmpy.container_fmu.cli import create_container_fmu
from fmpy.container_fmu.config import Component, Configuration, Connection
from fmpy.model_description import CoSimulation, DefaultExperiment, ModelDescription, ModelVariable, Unknown

from . import ssp
from .description import read_selectors, read_variables

#: the container outputs of each system: component -> its outputs exposed
OUTPUTS = {
    "Table2Cell": {"source": ["v_ref"], "modulator": ["v_out", "v_out_avg", "switching_rate", "overload", "y_peak"],
                   "motor": ["i_a", "i_a_avg"], "reference": ["i_a", "i_a_avg"]},
    "ThreePhaseDrive": {
        "source": ["v_a", "v_b", "v_c"],
        **{f"modulator_{leg}": ["v_out", "switching_rate", "overload"] for leg in "abc"},
        **{m: ["i_a", "i_b", "i_c", "i_a_avg", "i_b_avg", "i_c_avg", "w_m", "torque", "slip_actual"]
           for m in ("motor", "reference")}},
}
#: container inputs: name -> (start, [(component, variable)]) bound to every listed component
INPUTS = {"ThreePhaseDrive": {"load_torque": (1.366, [("motor", "load_torque"), ("reference", "load_torque")])}}
#: the component whose name the shared motor parameters carry (`motor.Rs`, `motor.slip`, ...)
MOTOR = "motor"
STEP = ssp.H
DOC = "documentation/index.html"


class Variable:
    """One container variable: `targets` are the (component, variable) pairs it is bound to (a
    set goes to all of them, a get reads the first); `source` is the first target's
    ModelVariable."""

    def __init__(self, name, causality, start, targets, source, variability=None, description=None):
        self.name, self.causality, self.start, self.targets, self.source = name, causality, start, targets, source
        self.variability = variability or source.variability
        self.description = description or source.description


def _literal(kind, value):
    if kind == "Real":
        return repr(float(value))
    if kind == "Boolean":
        return "true" if value in (True, 1, "true", "1") else "false"
    return str(int(value)) if kind == "Integer" else str(value)


def bindings(comps):
    """bind(component, parameter) -> (container name, [(component, variable)]): the drive's
    motor and the reference are the same machine, so each motor parameter is one container
    parameter `motor.<p>` bound to every motor and, for Rs Rr Ls Lr Lm, to every modulator's
    design motor `motor_<p>`; any other parameter belongs to its component alone
    (`<component>.<p>`)."""
    motors = [c.name for c in comps if c.kind == "motor"]
    modulators = [c.name for c in comps if c.kind == "modulator"]

    def bind(comp, p):
        if comp in motors:
            q = p
        elif motors and comp in modulators and p.startswith("motor_") and p[len("motor_"):] in ssp.MOTOR_NAMES:
            q = p[len("motor_"):]
        else:
            return f"{comp}.{p}", [(comp, p)]
        targets = [(m, q) for m in motors]
        if q in ssp.MOTOR_NAMES:
            targets += [(mod, f"motor_{q}") for mod in modulators]
        return f"{MOTOR}.{q}", targets
    return bind


def container_variables(name, comps, descriptions):
    """The container's variables (after `time`), in value-reference order: every parameter of
    every component (a shared one once, bound to all its components; see `bindings`), the
    inputs, the outputs, the components' calculated parameters (read only)."""
    kinds = {c.name: c.kind for c in comps}
    by_name = {k: {v.name: v for v in md.modelVariables} for k, md in descriptions.items()}
    inputs = INPUTS.get(name, {})
    bound = {(comp, var) for _, targets in inputs.values() for comp, var in targets}
    bind = bindings(comps)
    values = {(c.name, p): v for c in comps for p, v in c.params.items()}
    out, done = [], set()

    def value(comp, var):
        src = by_name[kinds[comp]][var]
        return _literal(src.type, values.get((comp, var), src.start))

    params = []
    for c in comps:
        for src in descriptions[c.kind].modelVariables:
            if src.causality == "parameter" and (c.name, src.name) not in bound | done:
                cname, targets = bind(c.name, src.name)
                done.update(targets)
                params.append((cname, targets))
    # grouped by the component that names them (the shared motor parameters with the motor's)
    order = {c.name: i for i, c in enumerate(comps)}
    for cname, targets in sorted(params, key=lambda item: order[item[0].split(".")[0]]):
        starts = {value(*t) for t in targets}
        if len(starts) != 1:
            raise ValueError(f"{name}: {cname} is bound to {targets} with different values {sorted(starts)}")
        sources = [by_name[kinds[comp]][var] for comp, var in targets]
        variability = "tunable" if all(s.variability == "tunable" for s in sources) else "fixed"
        description = sources[0].description if len(targets) == 1 else (
            f"{sources[0].description} (one parameter, bound to "
            f"{', '.join(f'{comp}.{var}' for comp, var in targets)})")
        out.append(Variable(cname, "parameter", starts.pop(), targets, sources[0], variability, description))
    for n, (start, targets) in inputs.items():
        src = by_name[kinds[targets[0][0]]][targets[0][1]]
        out.append(Variable(n, "input", repr(float(start)), targets, src, "continuous",
                            f"{src.description} (bound to {', '.join(f'{c}.{v}' for c, v in targets)})"))
    for comp, outs in OUTPUTS[name].items():
        for o in outs:
            src = by_name[kinds[comp]][o]
            out.append(Variable(f"{comp}.{o}", "output", None, [(comp, o)], src,
                                "continuous" if src.type == "Real" else "discrete"))
    for c in comps:
        for src in descriptions[c.kind].modelVariables:
            if src.causality == "calculatedParameter":
                out.append(Variable(f"{c.name}.{src.name}", "calculatedParameter", None, [(c.name, src.name)],
                                    src, "fixed"))
    return out


def systems(dist):
    """(name, description, components, connections, stop time) of each SSP system, with the
    motor parameters of the InductionMotor FMU's defaults, the components' parameters resolved
    against the FMUs in `dist` (optional ones they declare added, selector codes)."""
    paths = {k: dist / f"{n}.fmu" for k, n in ssp.FMUS.items()}
    variables = {k: read_variables(p) for k, p in paths.items()}
    selectors = {k: read_selectors(p) for k, p in paths.items()}
    motor = {n: float(variables["motor"][n][2]) for n in ssp.MOTOR_NAMES}
    out = []
    for build in (ssp.table2_cell, ssp.three_phase_drive):
        system = build(motor)
        for c in system[2]:
            c.resolve(variables, selectors)
        out.append(system)
    return out


def _finish_archive(path, documentation):
    """fmpy 0.3.32 writes a connection's FMI 2.0 type name ("Real") into container.json where
    its engine expects the FMI 3.0 one ("Float64") and refuses to instantiate; it also leaves a
    stray Container.zip in the archive. Adds documentation/index.html."""
    with zipfile.ZipFile(path) as z:
        items = [(info, z.read(info)) for info in z.infolist()
                 if info.filename not in ("Container.zip", DOC)]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in items:
            if info.filename == "resources/container.json":
                cfg = json.loads(data)
                for c in cfg["connections"]:
                    c["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(c["variableType"], c["variableType"])
                data = json.dumps(cfg, indent=4).encode()
            z.writestr(info, data)
        z.writestr(DOC, documentation.encode())


def _token(name, cfg_text):
    h = hashlib.sha256(f"{name}\n{cfg_text}".encode()).hexdigest()
    return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def container_configuration(dist, name, description, comps, conns, stop):
    """fmpy's Configuration of the container of one system."""
    paths = {c.name: dist / f"{ssp.FMUS[c.kind]}.fmu" for c in comps}
    descriptions = {c.kind: read_model_description(str(dist / f"{ssp.FMUS[c.kind]}.fmu")) for c in comps}
    by_name = {k: {v.name: v for v in md.modelVariables} for k, md in descriptions.items()}
    components = {c.name: Component(name=c.name, filename=paths[c.name], modelDescription=descriptions[c.kind])
                  for c in comps}
    kinds = {c.name: c.kind for c in comps}

    # the engine reserves value reference 0 for time: the first variable
    model_variables = [ModelVariable(name="time", type="Real", causality="independent", variability="continuous")]
    mappings = {}
    for v in container_variables(name, comps, descriptions):
        src = v.source
        mv = ModelVariable(name=v.name, type=src.type, causality=v.causality, variability=v.variability,
                           initial={"parameter": "exact", "input": None}.get(v.causality, "calculated"),
                           start=v.start, unit=src.unit, description=v.description)
        if v.causality == "parameter":
            mv.min, mv.max = src.min, src.max
        model_variables.append(mv)
        mappings[mv] = [(components[comp], by_name[kinds[comp]][var]) for comp, var in v.targets]
    connections = [Connection(components[a], [by_name[kinds[a]][ac]], components[b], [by_name[kinds[b]][bc]])
                   for (a, ac), (b, bc) in conns]
    text = json.dumps({"vars": [(v.name, v.start, [(c.name, t.name) for c, t in mappings.get(v, [])])
                                for v in model_variables],
                       "conns": conns, "fmus": {k: str(md.guid) for k, md in descriptions.items()}})
    units = {}
    for d in descriptions.values():
        for u in d.unitDefinitions:
            units.setdefault(u.name, u)
    used = {v.unit for v in model_variables if v.unit}
    md = ModelDescription(
        fmiVersion="2.0", modelName=name, unitDefinitions=[u for n, u in units.items() if n in used], instantiationToken=_token(name, text),
        description=f"{description} Container FMU (fmpy container_fmu): components coupled at "
                    f"{STEP:g} s inside (Jacobi), stepped from outside at any multiple of it. The motor "
                    f"parameters are single container parameters {MOTOR}.<p> bound to every motor and "
                    f"(Rs Rr Ls Lr Lm) to every modulator's motor_<p>; see {DOC}.",
        generationTool="deltasigma-drive drive_study.containers (fmpy container_fmu)",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=repr(float(stop)), stepSize="0.001"),
        coSimulation=CoSimulation(fixedInternalStepSize=STEP, canHandleVariableCommunicationStepSize=True),
        modelVariables=model_variables)
    # outputs depend on no input within a step (each component's outputs have no direct feedthrough)
    outputs = [v for v in model_variables if v.causality == "output"]
    md.outputs = [Unknown(variable=v, dependencies=[]) for v in outputs]
    md.initialUnknowns = [Unknown(variable=v, dependencies=[]) for v in model_variables
                          if v.causality in ("output", "calculatedParameter")]
    return Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                         connections=connections, variableMappings=mappings)


def documentation(cfg, name, description, comps, conns, stop):
    """documentation/index.html of the container: what runs inside, every variable and the
    component variables it is bound to, the engine's limits."""
    md = cfg.modelDescription
    mapped = {v.name: [f"{c.name}.{t.name}" for c, t in targets] for v, targets in cfg.variableMappings.items()}
    variables = [v for v in md.modelVariables if v.name in mapped]

    def table(rows, head):
        cells = "".join(f"<th>{h}</th>" for h in head)
        body = "".join("<tr>" + "".join(f"<td>{x}</td>" for x in r) + "</tr>\n" for r in rows)
        return f"<table>\n<tr>{cells}</tr>\n{body}</table>\n"

    def code(x):
        return f"<code>{escape(str(x))}</code>"

    def rows(causality, start=True):
        out = []
        for v in variables:
            if v.causality == causality:
                bound = ", ".join(code(t) for t in mapped[v.name])
                r = [code(v.name), v.type] + ([code(v.start if v.start is not None else ""), v.variability]
                                              if start else []) + [escape(v.unit or ""), bound, escape(v.description or "")]
                out.append(r)
        return out

    shared = [v for v in variables if v.causality == "parameter" and len(mapped[v.name]) > 1]
    fmus = {c.name: ssp.FMUS[c.kind] for c in comps}
    mods = [c.name for c in comps if c.kind == "modulator"]
    motors = [c.name for c in comps if c.kind == "motor"]
    m0, m1 = mods[0], mods[min(1, len(mods) - 1)]
    L = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{name}</title>",
         "<style>body{font-family:sans-serif;max-width:70em;margin:auto}table{border-collapse:collapse}"
         "td,th{border:1px solid #999;padding:2px 6px;vertical-align:top;text-align:left}</style></head><body>",
         f"<h1>{name}: container FMU</h1>", f"<p>{escape(description)}</p>",
         "<h2>What runs inside</h2>",
         f"<p>fmpy's container engine (fmpy.container_fmu) runs the components below at the fixed "
         f"internal step {STEP:g} s (<code>fixedInternalStepSize</code>); a master steps the container "
         f"at any whole multiple of it (1 ms = {int(round(1e-3 / STEP))} inner steps). Every inner step "
         f"steps every component over [t, t + {STEP:g} s) in the order below, then copies each "
         f"connection's output to its input, connection after connection (Jacobi). "
         f"<code>fmi2ExitInitializationMode</code> copies the connections once, in the same order, "
         f"before the components leave initialization mode. Stop time of the default experiment: "
         f"{stop:g} s.</p>",
         table([[code(c), code(f + ".fmu")] for c, f in fmus.items()], ["component", "FMU"]),
         table([[code(f"{a}.{ac}"), code(f"{b}.{bc}")] for (a, ac), (b, bc) in conns], ["from", "to"]),
         "<h2>Parameters</h2>",
         "<p>Every parameter of every component is a container parameter, with the system's value as "
         "start; the engine sets the start values into the components when the container is "
         "instantiated and passes every later set on to the components. A parameter bound to "
         "several component variables is <em>one</em> parameter: a set goes to all of them, a get "
         "reads the first. Set a container parameter before <code>fmi2EnterInitializationMode</code> "
         "(fmpy: <code>simulate_fmu(..., start_values={...})</code>); only the tunable ones may be set "
         "between steps.</p>",
         f"<h3>Shared: set once, bound to every component that uses it</h3>"
         f"<p>{' and '.join(code(m) for m in motors)} are the same machine (the drive's motor and "
         f"the reference the SNR is measured against), and each modulator's design motor "
         f"(<code>motor_Rs</code> ... <code>motor_Lm</code>) is that machine: each motor parameter is "
         f"one container parameter <code>{MOTOR}.&lt;p&gt;</code>, bound to all of them. There are no "
         f"separate <code>reference.*</code> or <code>{m0}.motor_*</code> parameters, so the "
         f"motors and the design cannot be set apart by mistake.</p>",
         table([[code(v.name), code(v.start), ", ".join(code(t) for t in mapped[v.name])] for v in shared],
               ["container parameter", "start", "bound to"]),
         f"<h3>Separate on purpose</h3><ul>"
         f"<li><code>{m0}.design_slip</code> (the slip the NTF is designed for) and "
         f"<code>{m0}.eval_slip</code>, <code>eval_amplitude</code>, <code>eval_frequency</code> (the "
         f"operating point of the predicted SNR, <code>{m0}.predicted_snr_db</code>) belong to the "
         f"modulator: a design is run at slips it was not designed for. Set <code>eval_slip</code> to "
         f"<code>{MOTOR}.slip</code> and <code>eval_amplitude</code>, <code>eval_frequency</code> to the "
         f"source's <code>amplitude</code>, <code>frequency</code> for a prediction of this run.</li>"
         + (f"<li>The three modulators {', '.join(code(m) for m in mods)} are set each on its own "
            f"(one leg can be given another design).</li>" if len(mods) > 1 else "")
         + f"<li><code>{m0}.fs</code>: the container's coupling step is fixed at {STEP:g} s (one tick "
         f"at the system's fs = {1 / STEP:g} Hz). A clock above {1 / STEP:g} Hz ticks more than once per "
         f"inner step and the motor sees only the level of the last tick of each step; a clock "
         f"whose period is a whole number of inner steps is coupled as at {1 / STEP:g} Hz.</li></ul>",
         "<h3>All parameters</h3>",
         table(rows("parameter"), ["name", "type", "start", "variability", "unit", "bound to", "description"])]
    if any(v.causality == "input" for v in variables):
        L += ["<h2>Inputs</h2>", table(rows("input"), ["name", "type", "start", "variability", "unit",
                                                       "bound to", "description"])]
    L += ["<h2>Outputs</h2>", table(rows("output", start=False), ["name", "type", "unit", "of", "description"]),
          "<h2>Calculated parameters (read only)</h2>",
          "<p>The components' calculated parameters, read through the container after "
          "<code>fmi2ExitInitializationMode</code> (the NTF the modulator designed with the "
          "parameters above, its predicted SNR).</p>",
          table(rows("calculatedParameter", start=False), ["name", "type", "unit", "of", "description"]),
          "<h2>Messages and errors: limits of the engine (fmpy 0.3.32)</h2><ul>",
          "<li>The engine instantiates each component with the component's name as "
          f"<code>instanceName</code> (<code>{m1}</code>, ...), but it forwards a component's "
          "log message to the master with the <em>container's</em> instance name, the category "
          "<code>logFMICalls</code> and the message text only: the component's own instance name and "
          "category are dropped, and the message does not say which component wrote it. The "
          "components cannot add it (they pass it as the logger's instanceName argument, which the "
          "engine does not forward); this container cannot change the engine.</li>",
          "<li>The call a component names is the call the engine made on it, not the master's call "
          "on the container. An invalid parameter is reported by a component when it first needs it: "
          f"for a modulator that is the engine reading its <code>v_out</code> for the connections "
          f"inside the container's <code>fmi2ExitInitializationMode</code>, so e.g. "
          f"<code>{m1}.design_slip = 0</code> logs <q>fmi2GetReal: design_slip: must be in (0, 1], "
          f"got 0</q> and the master sees <code>fmi2ExitInitializationMode</code> return "
          f"<code>fmi2Error</code>; the container adds no message of its own.</li>",
          "<li>To see which component failed, instantiate the container with "
          "<code>loggingOn = fmi2True</code> (fmpy: <code>simulate_fmu(..., debug_logging=True)</code>): "
          "the engine then logs every call it makes on a component, prefixed with the component's "
          f"name, the failing one with its status, e.g. <q>[{m1}] fmi2GetReal(valueReferences=[...], "
          "...) -&gt; fmi2Error</q>. That is several messages per component and inner step: for "
          "diagnosing initialization, not for long runs. <code>fmi2SetDebugLogging</code> is not "
          "implemented by the engine (it returns <code>fmi2Error</code>), so logging can only be "
          "switched on at instantiation.</li></ul>",
          "<p>Generated by <code>python -m drive_study.containers</code> (deltasigma-drive) with "
          "fmpy's container engine.</p></body></html>"]
    return "\n".join(L) + "\n"


def build_container(dist, out, system):
    """Writes out/<name>.fmu for one system; returns its path."""
    name = system[0]
    cfg = container_configuration(dist, *system)
    target = out / f"{name}.fmu"
    work = pathlib.Path(tempfile.mkdtemp(prefix=f"{name}-"))
    try:
        tmp = work / f"{name}.fmu.tmp"
        (work / "unzipped").mkdir()
        create_container_fmu(cfg, work / "unzipped", tmp)
        _finish_archive(tmp, documentation(cfg, *system))
        shutil.move(str(tmp), target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m drive_study.containers", description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", default=str(ssp.ROOT / "dist"))
    ap.add_argument("--out", default=None, help="default: <dist>/containers")
    args = ap.parse_args(argv)
    dist = pathlib.Path(args.dist)
    out = pathlib.Path(args.out) if args.out else dist / "containers"
    missing = [n for n in ssp.FMUS.values() if not (dist / f"{n}.fmu").exists()]
    if missing:
        sys.exit(f"missing {', '.join(missing)} in {dist}: run scripts/build-fmus first")
    out.mkdir(parents=True, exist_ok=True)
    for system in systems(dist):
        target = build_container(dist, out, system)
        print(f"{target}  {target.stat().st_size // 1024:6d} kB  ({len(system[2])} components, "
              f"{len(system[3])} connections, inner step {STEP:g} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
