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

Every parameter of every component is a container parameter `<component>.<parameter>` with the
system's value as start (the engine sets the start values into the components when it is
instantiated); `load_torque` of the drive is one container input bound to both motors. Outputs:
`<component>.<output>` for the currents, the motors' mechanical outputs, the levels and the
modulators' `switching_rate` and `overload`.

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
STEP = ssp.H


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


def _fix_connection_types(path):
    """fmpy 0.3.32 writes a connection's FMI 2.0 type name ("Real") into container.json where
    its engine expects the FMI 3.0 one ("Float64") and refuses to instantiate; it also leaves a
    stray Container.zip in the archive."""
    with zipfile.ZipFile(path) as z:
        items = [(info, z.read(info)) for info in z.infolist() if info.filename != "Container.zip"]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in items:
            if info.filename == "resources/container.json":
                cfg = json.loads(data)
                for c in cfg["connections"]:
                    c["variableType"] = {"Real": "Float64", "Integer": "Int32"}.get(c["variableType"], c["variableType"])
                data = json.dumps(cfg, indent=4).encode()
            z.writestr(info, data)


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
    inputs = INPUTS.get(name, {})
    bound = {(comp, var) for _, targets in inputs.values() for comp, var in targets}

    # the engine reserves value reference 0 for time: the first variable
    model_variables = [ModelVariable(name="time", type="Real", causality="independent", variability="continuous")]
    mappings = {}

    def add(variable, targets):
        model_variables.append(variable)
        mappings[variable] = [(components[comp], by_name[kinds[comp]][var]) for comp, var in targets]

    for c in comps:
        for p, value in c.params.items():
            if (c.name, p) in bound:
                continue
            src = by_name[c.kind][p]
            add(ModelVariable(name=f"{c.name}.{p}", type=src.type, causality="parameter", variability="fixed",
                              initial="exact", start=repr(float(value)) if src.type == "Real" else str(value),
                              unit=src.unit, description=src.description), [(c.name, p)])
    for n, (start, targets) in inputs.items():
        src = by_name[kinds[targets[0][0]]][targets[0][1]]
        add(ModelVariable(name=n, type="Real", causality="input", variability="continuous", start=repr(float(start)),
                          unit=src.unit, description=f"{src.description} (bound to {', '.join(c for c, _ in targets)})"),
            targets)
    for comp, outs in OUTPUTS[name].items():
        for o in outs:
            src = by_name[kinds[comp]][o]
            add(ModelVariable(name=f"{comp}.{o}", type=src.type, causality="output",
                              variability="continuous" if src.type == "Real" else "discrete",
                              initial="calculated", unit=src.unit, description=src.description), [(comp, o)])
    connections = [Connection(components[a], [by_name[kinds[a]][ac]], components[b], [by_name[kinds[b]][bc]])
                   for (a, ac), (b, bc) in conns]
    text = json.dumps({"params": [(v.name, v.start) for v in model_variables], "conns": conns,
                       "fmus": {k: str(md.guid) for k, md in descriptions.items()}})
    units = {}
    for d in descriptions.values():
        for u in d.unitDefinitions:
            units.setdefault(u.name, u)
    used = {v.unit for v in model_variables if v.unit}
    md = ModelDescription(
        fmiVersion="2.0", modelName=name, unitDefinitions=[u for n, u in units.items() if n in used], instantiationToken=_token(name, text),
        description=f"{description} Container FMU (fmpy container_fmu): components coupled at "
                    f"{STEP:g} s inside (Jacobi), stepped from outside at any multiple of it.",
        generationTool="deltasigma-drive drive_study.containers (fmpy container_fmu)",
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=repr(float(stop)), stepSize="0.001"),
        coSimulation=CoSimulation(fixedInternalStepSize=STEP, canHandleVariableCommunicationStepSize=True),
        modelVariables=model_variables)
    # outputs depend on no input within a step (each component's outputs have no direct feedthrough)
    outputs = [v for v in model_variables if v.causality == "output"]
    md.outputs = [Unknown(variable=v, dependencies=[]) for v in outputs]
    md.initialUnknowns = [Unknown(variable=v, dependencies=[]) for v in outputs]
    return Configuration(parallelDoStep=False, modelDescription=md, components=list(components.values()),
                         connections=connections, variableMappings=mappings)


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
        _fix_connection_types(tmp)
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
