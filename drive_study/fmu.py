"""FMU access, the one place the package touches fmpy's FMI 2.0 API: the FMUs this repository
builds (`fmus.txt`), read and extract once per process (`open_fmu`), instances with parameters
set and initialized (`FmuFile.instantiate`, `set_parameters`), selector codes from each FMU's
modelDescription (`FmuFile.selector`), and `Port`, preallocated ctypes buffers for the raw
fmi2GetReal/fmi2SetReal calls of the co-simulation loops.
"""
import atexit
import functools
import os
import pathlib
import shutil

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from .description import read_selectors

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
FMU_LIST = ROOT / "fmus.txt"


def fmu_names(path=FMU_LIST):
    """Model names of the FMUs this repository builds, in the order of `fmus.txt`."""
    names = []
    for line in pathlib.Path(path).read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            names.append(line.split()[0])
    return names


def fmu_file(name, dist=DIST, fmi3=False):
    """Path of the packaged FMU `name` (FMI 2.0 in dist/, FMI 3.0 in dist/fmi3/)."""
    return pathlib.Path(dist) / ("fmi3" if fmi3 else "") / f"{name}.fmu"


MODULATOR_FMU = fmu_file("DeltaSigmaModulator")
MOTOR_FMU = fmu_file("InductionMotor")
SOURCE_FMU = fmu_file("ThreePhaseSource")

_CONVERT = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool, "String": str}


class FmuFile:
    """An extracted FMU: its model description, unzip directory and variables by name."""

    def __init__(self, path):
        self.path = str(path)
        self.md = read_model_description(self.path)
        self.unzipdir = extract(self.path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.selectors = read_selectors(self.path)
        pid = os.getpid()
        atexit.register(lambda: os.getpid() == pid and shutil.rmtree(self.unzipdir, ignore_errors=True))

    def start(self, name):
        """Default (start) value of a variable as declared in the XML."""
        v = self.vars[name]
        if v.start is None:
            return None
        return {"Real": float, "Integer": int, "Enumeration": int}.get(v.type, str)(v.start)

    def selector(self, variable, item):
        """The code of selector item `item` (e.g. "motor_fir") of the Integer `variable`."""
        return self.selectors[variable][item]

    def new_instance(self, name, callbacks=None):
        """A fresh instance, instantiated (not yet set up)."""
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate(callbacks=callbacks)
        return fmu

    def instantiate(self, name, params=None):
        """A co-simulation instance with `params` set, initialized, ready for fmi2DoStep at t=0."""
        fmu = self.new_instance(name)
        try:
            initialize(fmu, self, params)
        except Exception:
            fmu.freeInstance()
            raise
        return fmu

    def library_path(self):
        from fmpy import platform, sharedLibraryExtension
        return os.path.join(self.unzipdir, "binaries", platform,
                            self.md.coSimulation.modelIdentifier + sharedLibraryExtension)


def set_parameters(fmu, fmu_file, params):
    """Sets `params` ({variable name: value}) on an instance, one call per FMI type. A selector
    (an Integer with a Selector annotation, e.g. `ntf_design`) also takes its item's name
    ("motor_fir"), resolved through the modelDescription."""
    by_type = {}
    for name, value in (params or {}).items():
        if isinstance(value, str) and name in fmu_file.selectors:
            value = fmu_file.selector(name, value)
        kind = fmu_file.vars[name].type
        kind = "Integer" if kind == "Enumeration" else kind
        vrs, values = by_type.setdefault(kind, ([], []))
        vrs.append(fmu_file.vr[name])
        values.append(_CONVERT[kind](value))
    setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
               "String": fmu.setString}
    for kind, (vrs, values) in by_type.items():
        setters[kind](vrs, values)


def initialize(fmu, fmu_file, params=None, start_time=0.0):
    """setupExperiment, `params`, enter and exit initialization mode."""
    fmu.setupExperiment(startTime=start_time)
    set_parameters(fmu, fmu_file, params)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


@functools.lru_cache(maxsize=None)
def open_fmu(path):
    """The FmuFile of `path`, read and extracted once per process."""
    return FmuFile(path)


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()


class Port:
    """Real variables `names` of one instance with preallocated ctypes buffers, for the raw
    fmi2SetReal/fmi2GetReal calls (status-checked by fmpy) of the co-simulation loops: no list
    conversion per call. `c`, `vr`, `n`, `buf`, `set_fn` and `get_fn` are public so that a hot
    loop can bind them to locals."""

    def __init__(self, fmu, fmu_file, *names):
        self.fmu, self.c, self.n = fmu, fmu.component, len(names)
        self.vr = (fmi2ValueReference * self.n)(*(fmu_file.vr[n] for n in names))
        self.buf = (fmi2Real * self.n)()
        self.set_fn, self.get_fn = fmu.fmi2SetReal, fmu.fmi2GetReal

    def get(self):
        """The first variable's value (call `get_all` for every one)."""
        self.get_fn(self.c, self.vr, self.n, self.buf)
        return self.buf[0]

    def get_all(self):
        self.get_fn(self.c, self.vr, self.n, self.buf)
        return list(self.buf)

    def set(self, *values):
        for k, v in enumerate(values):
            self.buf[k] = v
        self.set_fn(self.c, self.vr, self.n, self.buf)
