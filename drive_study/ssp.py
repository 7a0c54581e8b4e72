"""Builds the SSP 1.0 systems of the paper's cell and of the three-phase drive from the FMUs in dist/:

  dist/ssp/Table2Cell.ssp       source (190 V, 50 Hz, phase -pi/2: v_ref = 190 sin(2 pi 50 t))
                                -> modulator (motor_fir NTF, design_slip 0.6) -> linearized motor
                                (slip 0.6); a reference motor fed by the source (Table II)
  dist/ssp/ThreePhaseDrive.ssp  source (192 V, 50 Hz) -> three modulators (motor_fir, design_slip
                                0.2) -> nonlinear motor with a 1.366 N.m load (slip ~0.20), both
                                motors starting in steady state; a reference motor fed by the
                                source
  dist/ssp/VectorDrive.ssp      the same drive with one VectorDeltaSigmaModulator for the three legs
                                (the hexagon integrator, fs = 100 kHz)

Each .ssp is a zip of SystemStructure.ssd and the FMUs under resources/. Parameters are inline
ssv:ParameterSet values (ssv:Real / ssv:Integer / ssv:String only, never ssv:Enumeration: it
aborts libcosim), one set named "default" per component:
  * libcosim (`CosimExecution.from_ssp_file`) applies a component's first set by itself;
  * Ecos applies it with `init(parameter_set="default")`;
  * fmpy.ssp.simulate_ssp does not apply the SSD's bindings; pass them as its `parameter_set`.
Masters that load this file are Jacobi: every connection delays by one step. The source
compensates (its outputs after doStep(t, h) are the values at t + h), so the modulators see
v_ref(t) during [t, t + h).

The motor parameters (Rs Rr Ls Lr Lm) are stated once here: taken from the InductionMotor FMU's
defaults (or --motor Rs=...,Lm=...), then bound to every motor (`Rs`...) and to every
modulator's design motor (`motor_Rs`...). The SSD cannot state them once *inside* the file for
these masters: libcosim 0.0.6 and Ecos 0.7.2 read only component-level ParameterBindings (no
system-level parameter connectors, no ParameterMapping, no `prefix`), so each binding carries
the values; the generator guarantees they are equal.

Usage: python -m drive_study.ssp [--dist dist] [--out dist/ssp] [--motor Rs=17.7,Lm=0.4425]
Standard library only. Checks every parameter and connector
against the FMU's modelDescription.xml (name, type, causality) before writing.
"""
import argparse
import math
import pathlib
import sys
import zipfile
from xml.sax.saxutils import quoteattr

from .description import read_selectors, read_variables

ROOT = pathlib.Path(__file__).resolve().parent.parent
FMUS = {"source": "ThreePhaseSource", "modulator": "DeltaSigmaModulator", "motor": "InductionMotor",
        "vector": "VectorDeltaSigmaModulator"}
MOTOR_NAMES = ("Rs", "Rr", "Ls", "Lr", "Lm")
SET_NAME = "default"
H = 1e-5


class Component:
    """`optional` parameters are written only if the FMU declares them (features that may not
    be in every build, e.g. the motor's steady-state start)."""

    def __init__(self, name, kind, params, inputs=(), outputs=(), optional=None):
        self.name, self.kind, self.params = name, kind, params
        self.inputs, self.outputs = list(inputs), list(outputs)
        self.optional = optional or {}

    def resolve(self, variables, selectors):
        """Adds the optional parameters the FMU declares and replaces selector item names
        ("motor_fir") by the FMU's codes; returns the optional parameters it lacks."""
        have = variables[self.kind]
        dropped = [p for p in self.optional if p not in have]
        self.params = {**self.params, **{p: v for p, v in self.optional.items() if p in have}}
        codes = selectors[self.kind]
        self.params = {p: codes[p][v] if p in codes and isinstance(v, str) else v for p, v in self.params.items()}
        return dropped


def ssv_value(vtype, value):
    if vtype == "Real":
        return f'<ssv:Real value="{float(value)!r}"/>'
    if vtype == "Integer":
        return f'<ssv:Integer value="{int(value)}"/>'
    if vtype == "String":
        return f"<ssv:String value={quoteattr(str(value))}/>"
    raise ValueError(f"parameter type {vtype} is not written (Real, Integer, String only: ssv:Enumeration aborts libcosim)")


def check(components, variables):
    for c in components:
        v = variables[c.kind]
        for p in c.params:
            if p not in v:
                raise SystemExit(f"{c.name}: {FMUS[c.kind]}.fmu has no variable {p!r}")
            vtype, causality, _ = v[p]
            if vtype not in ("Real", "Integer", "String"):
                raise SystemExit(f"{c.name}.{p} is {vtype}: selectors and parameters must be Integer/Real/String "
                                 f"(libcosim and Ecos drop Enumeration)")
            if causality not in ("parameter", "input"):
                raise SystemExit(f"{c.name}.{p} has causality {causality}: not settable")
        for names, want in ((c.inputs, "input"), (c.outputs, "output")):
            for n in names:
                if n not in v or v[n][1] != want or v[n][0] != "Real":
                    raise SystemExit(f"{c.name}.{n}: not a Real {want} of {FMUS[c.kind]}.fmu")


def ssd_text(name, description, components, connections, stop_time, variables):
    L = ['<?xml version="1.0" encoding="UTF-8"?>',
         '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
         '    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
         '    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"',
         '    xmlns:osp="https://opensimulationplatform.com/SSP/OSPAnnotations"',
         f'    name="{name}" version="1.0" generationTool="deltasigma-drive drive_study.ssp">',
         f'  <ssd:System name="{name}" description={quoteattr(description)}>',
         "    <ssd:Elements>"]
    for c in components:
        L.append(f'      <ssd:Component name="{c.name}" type="application/x-fmu-sharedlibrary" '
                 f'source="resources/{FMUS[c.kind]}.fmu">')
        L.append("        <ssd:Connectors>")
        for n in c.inputs:
            L.append(f'          <ssd:Connector name="{n}" kind="input"><ssc:Real/></ssd:Connector>')
        for n in c.outputs:
            L.append(f'          <ssd:Connector name="{n}" kind="output"><ssc:Real/></ssd:Connector>')
        L.append("        </ssd:Connectors>")
        L.append("        <ssd:ParameterBindings>")
        L.append("          <ssd:ParameterBinding>")
        L.append("            <ssd:ParameterValues>")
        L.append(f'              <ssv:ParameterSet version="1.0" name="{SET_NAME}">')
        L.append("                <ssv:Parameters>")
        for p, value in c.params.items():
            vtype = variables[c.kind][p][0]
            L.append(f'                  <ssv:Parameter name="{p}">{ssv_value(vtype, value)}</ssv:Parameter>')
        L.append("                </ssv:Parameters>")
        L.append("              </ssv:ParameterSet>")
        L.append("            </ssd:ParameterValues>")
        L.append("          </ssd:ParameterBinding>")
        L.append("        </ssd:ParameterBindings>")
        L.append("      </ssd:Component>")
    L.append("    </ssd:Elements>")
    L.append("    <ssd:Connections>")
    for (a, ac), (b, bc) in connections:
        L.append(f'      <ssd:Connection startElement="{a}" startConnector="{ac}" '
                 f'endElement="{b}" endConnector="{bc}"/>')
    L.append("    </ssd:Connections>")
    L.append("  </ssd:System>")
    L.append(f'  <ssd:DefaultExperiment startTime="0" stopTime="{stop_time!r}">')
    L.append("    <ssd:Annotations>")
    L.append('      <ssc:Annotation type="com.opensimulationplatform">')
    L.append(f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{H!r}"/></osp:Algorithm>')
    L.append("      </ssc:Annotation>")
    L.append("    </ssd:Annotations>")
    L.append("  </ssd:DefaultExperiment>")
    L.append("</ssd:SystemStructureDescription>")
    return "\n".join(L) + "\n"


def table2_cell(motor):
    design = {"ntf_design": "motor_fir", "design_slip": 0.6, "eval_slip": 0.6, "eval_amplitude": 190.0,
              "eval_frequency": 50.0, **{f"motor_{k}": v for k, v in motor.items()}}
    motor_params = {"model": "linearized", "slip": 0.6, **motor}
    comps = [
        Component("source", "source", {"amplitude": 190.0, "frequency": 50.0, "phase": -math.pi / 2,
                                       "ramp_time": 0.0}, outputs=["v_ref"]),
        Component("modulator", "modulator", design, inputs=["v_ref"], outputs=["v_out"]),
        Component("motor", "motor", motor_params, inputs=["v_a"], outputs=["i_a_avg"]),
        Component("reference", "motor", dict(motor_params), inputs=["v_a"], outputs=["i_a_avg"]),
    ]
    conns = [(("source", "v_ref"), ("modulator", "v_ref")),
             (("modulator", "v_out"), ("motor", "v_a")),
             (("source", "v_ref"), ("reference", "v_a"))]
    desc = ("Table II cell of Callegari & Bizzarri (ICECS 2012): v_ref = 190 sin(2 pi 50 t) V -> "
            "delta-sigma modulator (motor-aware FIR NTF designed at slip 0.6) -> linearized motor "
            "(slip 0.6); reference motor fed v_ref. SNR of motor.i_a_avg against reference.i_a_avg. "
            "h = 1e-5 s. Parameter set 'default' (Ecos: init(parameter_set='default')). Motor "
            "parameters Rs Rr Ls Lr Lm are one set bound to the motors and to modulator motor_*.")
    return "Table2Cell", desc, comps, conns, 1.2


def three_phase_drive(motor):
    design = {"ntf_design": "motor_fir", "design_slip": 0.2, "eval_slip": 0.2, "eval_amplitude": 192.0,
              "eval_frequency": 50.0, **{f"motor_{k}": v for k, v in motor.items()}}
    motor_params = {"model": "nonlinear", "f_supply": 50.0, "load_torque": 1.366, **motor}
    start = {"start_voltage": 192.0, "start_frequency": 50.0}   # steady-state start
    outs = ["i_a_avg", "w_m", "torque", "slip_actual"]
    comps = [Component("source", "source", {"amplitude": 192.0, "frequency": 50.0, "phase": 0.0,
                                            "ramp_time": 0.0}, outputs=["v_a", "v_b", "v_c"])]
    for leg in "abc":
        comps.append(Component(f"modulator_{leg}", "modulator", dict(design), inputs=["v_ref"],
                               outputs=["v_out"]))
    comps.append(Component("motor", "motor", motor_params, inputs=["v_a", "v_b", "v_c"], outputs=outs,
                           optional=start))
    comps.append(Component("reference", "motor", dict(motor_params), inputs=["v_a", "v_b", "v_c"],
                           outputs=outs, optional=dict(start)))
    conns = []
    for leg in "abc":
        conns += [(("source", f"v_{leg}"), (f"modulator_{leg}", "v_ref")),
                  ((f"modulator_{leg}", "v_out"), ("motor", f"v_{leg}")),
                  (("source", f"v_{leg}"), ("reference", f"v_{leg}"))]
    desc = ("Three-phase drive: balanced 192 V, 50 Hz source -> three delta-sigma "
            "modulators (motor-aware FIR NTF designed at slip 0.2) -> nonlinear motor with a "
            "1.366 N.m load (slip ~0.20), starting in steady state; reference motor fed the source. "
            "h = 1e-5 s. Parameter set 'default' (Ecos: init(parameter_set='default')). Motor "
            "parameters Rs Rr Ls Lr Lm are one set bound to the motors and to modulator motor_*.")
    return "ThreePhaseDrive", desc, comps, conns, 1.0


def vector_drive(motor):
    """The three-phase drive with the inverter's legs as one vector ΔΣ quantizer."""
    design = {"ntf_design": "delsig", "order": 1, "h_inf": 2.0, **{f"motor_{k}": v for k, v in motor.items()}}
    motor_params = {"model": "nonlinear", "f_supply": 50.0, "load_torque": 1.366, **motor}
    start = {"start_voltage": 192.0, "start_frequency": 50.0}   # steady-state start
    outs = ["i_a_avg", "w_m", "torque", "slip_actual"]
    legs = [f"v_{leg}" for leg in "abc"]
    comps = [Component("source", "source", {"amplitude": 192.0, "frequency": 50.0, "phase": 0.0,
                                            "ramp_time": 0.0}, outputs=legs),
             Component("modulator", "vector", design, inputs=[f"{v}_ref" for v in legs], outputs=legs),
             Component("motor", "motor", motor_params, inputs=legs, outputs=outs, optional=start),
             Component("reference", "motor", dict(motor_params), inputs=legs, outputs=outs,
                       optional=dict(start))]
    conns = []
    for v in legs:
        conns += [(("source", v), ("modulator", f"{v}_ref")), (("modulator", v), ("motor", v)),
                  (("source", v), ("reference", v))]
    desc = ("Three-phase drive with a vector delta-sigma modulator: balanced 192 V, 50 Hz source -> one "
            "VectorDeltaSigmaModulator (the three legs as one quantizer of 8 switching states, NTF 1 - 1/z, "
            "fs = 100 kHz) -> nonlinear motor with a 1.366 N.m load, starting in steady state; reference "
            "motor fed the source. h = 1e-5 s. Parameter set 'default' (Ecos: init(parameter_set='default')).")
    return "VectorDrive", desc, comps, conns, 1.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dist", default=str(ROOT / "dist"))
    ap.add_argument("--out", default=None, help="default: <dist>/ssp")
    ap.add_argument("--motor", default="", help="override motor parameters, e.g. Rs=17.7,Lm=0.4425")
    args = ap.parse_args(argv)
    dist = pathlib.Path(args.dist)
    out = pathlib.Path(args.out) if args.out else dist / "ssp"
    paths = {k: dist / f"{v}.fmu" for k, v in FMUS.items()}
    missing = [str(p) for p in paths.values() if not p.exists()]
    if missing:
        sys.exit(f"missing {', '.join(missing)}: run scripts/build-fmus first")
    variables = {k: read_variables(p) for k, p in paths.items()}
    selectors = {k: read_selectors(p) for k, p in paths.items()}

    # The motor parameters, stated once: the motor FMU's defaults, optionally overridden.
    motor = {n: float(variables["motor"][n][2]) for n in MOTOR_NAMES}
    for item in filter(None, args.motor.split(",")):
        key, _, value = item.partition("=")
        if key not in motor:
            sys.exit(f"--motor: unknown parameter {key!r} (one of {', '.join(MOTOR_NAMES)})")
        motor[key] = float(value)

    out.mkdir(parents=True, exist_ok=True)
    for build in (table2_cell, three_phase_drive, vector_drive):
        name, desc, comps, conns, stop = build(motor)
        for c in comps:
            dropped = c.resolve(variables, selectors)
            if dropped:
                print(f"note: {name}: {FMUS[c.kind]}.fmu has no {', '.join(dropped)}; "
                      f"{c.name} is built without them", file=sys.stderr)
        check(comps, variables)
        for (a, ac), (b, bc) in conns:
            ca = next(c for c in comps if c.name == a)
            cb = next(c for c in comps if c.name == b)
            assert ac in ca.outputs and bc in cb.inputs, ((a, ac), (b, bc))
        ssd = ssd_text(name, desc, comps, conns, stop, variables)
        target = out / f"{name}.ssp"
        tmp = target.with_suffix(".ssp.tmp")
        with zipfile.ZipFile(tmp, "w") as z:
            z.writestr("SystemStructure.ssd", ssd, compress_type=zipfile.ZIP_DEFLATED)
            for kind in sorted({c.kind for c in comps}):
                z.write(paths[kind], f"resources/{FMUS[kind]}.fmu", compress_type=zipfile.ZIP_STORED)
        tmp.replace(target)
        print(f"{target}  {target.stat().st_size // 1024:6d} kB  ({len(comps)} components, "
              f"{len(conns)} connections)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
