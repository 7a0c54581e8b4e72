"""FMU access, the one place the package touches fmpy's FMI API: the FMUs this repository builds
(`fmus.txt`), read and extract once per process (`open_fmu`), instances with parameters set and
initialized (`FmuFile.instantiate`, `set_parameters`), selector codes from each FMU's
modelDescription (`FmuFile.selector`), `Port`, preallocated ctypes buffers for the raw
fmi2GetReal/fmi2SetReal calls of the co-simulation loops, and for the FMI 3.0 FMUs
(dist/fmi3/) `BlockPort`, the same for the Float64 block ports of a block step (N values per
port and step, N = `samples_per_step`). Model Exchange (the motor and the source):
`FmuFile.instantiate(..., model_exchange=True)` gives an FMU2Model/FMU3Model initialized and in
Continuous-Time Mode, `MeSystem` one of those integrated by fmpy's CVode with its inputs
computed from the solver's time at every right-hand side evaluation.
"""
import atexit
import ctypes
import functools
import os
import pathlib
import shutil
import tempfile
import zipfile

import fmpy
import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Real, fmi2ValueReference
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Float64, fmi3ValueReference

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

_CONVERT = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool, "String": str,
            "Float64": float, "Int32": int, "UInt64": int}
#: the structural parameter of the FMI 3.0 FMUs that sizes the block ports
SAMPLES_PER_STEP = "samples_per_step"


class FmuFile:
    """An extracted FMU: its model description, unzip directory and variables by name."""

    def __init__(self, path):
        self.path = str(path)
        self.md = read_model_description(self.path)
        self.unzipdir = extract_for_this_platform(self.path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.selectors = read_selectors(self.path)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        pid = os.getpid()
        atexit.register(lambda: os.getpid() == pid and shutil.rmtree(self.unzipdir, ignore_errors=True))

    def start(self, name):
        """Default (start) value of a variable as declared in the XML."""
        v = self.vars[name]
        if v.start is None:
            return None
        return {"Real": float, "Integer": int, "Enumeration": int, "Float64": float, "Int32": int,
                "UInt64": int}.get(v.type, str)(v.start)

    def selector(self, variable, item):
        """The code of selector item `item` (e.g. "motor_fir") of the Integer `variable`."""
        return self.selectors[variable][item]

    def new_instance(self, name, callbacks=None, model_exchange=False):
        """A fresh instance, instantiated (not yet set up); FMI 2.0 or 3.0 as the FMU is,
        Co-Simulation or (`model_exchange`) Model Exchange.
        `callbacks`: FMI 2.0 an fmi2CallbackFunctions, FMI 3.0 a log function
        (instanceEnvironment, status, category, message)."""
        if model_exchange:
            if self.md.modelExchange is None:
                raise ValueError(f"{self.path} has no Model Exchange interface")
            cls = FMU3Model if self.fmi3 else FMU2Model
            fmu = cls(guid=self.md.guid, unzipDirectory=self.unzipdir,
                      modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=name)
            if self.fmi3:
                fmu.instantiate(logMessage=callbacks)
            else:
                fmu.instantiate(callbacks=callbacks)
            return fmu
        if self.fmi3:
            fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                            modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
            fmu.instantiate(logMessage=callbacks)
            return fmu
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate(callbacks=callbacks)
        return fmu

    def instantiate(self, name, params=None, samples_per_step=None, model_exchange=False, start_time=0.0):
        """A co-simulation instance with `params` set, initialized, ready for a step at t=0.
        `samples_per_step` (FMI 3.0 only): the block length N, set in Configuration Mode.
        `model_exchange`: a Model Exchange instance instead, initialized, through the initial
        event update (the FMUs have no events) and in Continuous-Time Mode at `start_time`."""
        fmu = self.new_instance(name, model_exchange=model_exchange)
        try:
            initialize(fmu, self, params, start_time=start_time, samples_per_step=samples_per_step)
            if model_exchange:
                enter_continuous_time_mode(fmu, self)
        except Exception:
            fmu.freeInstance()
            raise
        return fmu

    def reused(self, role, params=None, samples_per_step=None):
        """This process's instance for `role`, reset (fmi2Reset/fmi3Reset) and initialized with
        `params` anew: fmpy needs ~20 ms to create an instance (it binds every FMI function),
        a reset takes microseconds. Give it back with `release`, not `close`."""
        pool = self.__dict__.setdefault("_pool", {})
        fmu = pool.get(role)
        if fmu is None:
            fmu = pool[role] = self.new_instance(role)
        else:
            fmu.reset()
        try:
            initialize(fmu, self, params, samples_per_step=samples_per_step)
        except Exception:
            pool.pop(role).freeInstance()
            raise
        return fmu

    def library_path(self):
        from fmpy import platform, platform_tuple, sharedLibraryExtension
        return os.path.join(self.unzipdir, "binaries", platform_tuple if self.fmi3 else platform,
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
    if fmu_file.fmi3:
        setters = {"Float64": fmu.setFloat64, "Int32": fmu.setInt32, "Boolean": fmu.setBoolean,
                   "String": fmu.setString, "UInt64": fmu.setUInt64}
    else:
        setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                   "String": fmu.setString}
    for kind, (vrs, values) in by_type.items():
        setters[kind](vrs, values)


def initialize(fmu, fmu_file, params=None, start_time=0.0, samples_per_step=None, stop_time=None, tolerance=None,
               inputs=None):
    """FMI 2.0: setupExperiment, `params`, enter and exit initialization mode. FMI 3.0: the
    structural parameter `samples_per_step` in Configuration Mode (if given), `params`, enter
    and exit initialization mode. `stop_time` and `tolerance` go to setupExperiment (FMI 2.0) or
    enterInitializationMode (FMI 3.0); `inputs` ({name: value}) are set in initialization mode."""
    if not fmu_file.fmi3:
        if samples_per_step not in (None, 1):
            raise ValueError(f"{fmu_file.path}: samples_per_step needs the FMI 3.0 FMU (dist/fmi3/)")
        fmu.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        set_parameters(fmu, fmu_file, params)
        fmu.enterInitializationMode()
        set_parameters(fmu, fmu_file, inputs)
        fmu.exitInitializationMode()
        return
    if samples_per_step is not None:
        fmu.enterConfigurationMode()
        fmu.setUInt64([fmu_file.vr[SAMPLES_PER_STEP]], [int(samples_per_step)])
        fmu.exitConfigurationMode()
    set_parameters(fmu, fmu_file, params)
    fmu.enterInitializationMode(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
    set_parameters(fmu, fmu_file, inputs)
    fmu.exitInitializationMode()


def enter_continuous_time_mode(fmu, fmu_file):
    """Model Exchange, after exitInitializationMode: the event iteration (FMI 2.0
    newDiscreteStates, FMI 3.0 updateDiscreteStates) until no new discrete states are needed,
    then Continuous-Time Mode."""
    update = fmu.updateDiscreteStates if fmu_file.fmi3 else fmu.newDiscreteStates
    while True:
        needed, terminate = update()[:2]
        if terminate:
            raise RuntimeError(f"{fmu_file.path}: the FMU requested termination at the initial event update")
        if not needed:
            break
    fmu.enterContinuousTimeMode()


def get_reals(fmu, fmu_file, *names):
    """The Real (FMI 2.0) or Float64 (FMI 3.0) variables `names` of an instance, a list."""
    vrs = [fmu_file.vr[n] for n in names]
    return list(fmu.getFloat64(vrs) if fmu_file.fmi3 else fmu.getReal(vrs))


def set_reals(fmu, fmu_file, names, values):
    """Sets the Real (FMI 2.0) or Float64 (FMI 3.0) variables `names` to `values`."""
    vrs = [fmu_file.vr[n] for n in names]
    values = [float(v) for v in values]
    fmu.setFloat64(vrs, values) if fmu_file.fmi3 else fmu.setReal(vrs, values)


def set_states(fmu, x):
    """Model Exchange: sets the continuous-state vector `x`."""
    fmu.setContinuousStates((ctypes.c_double * len(x))(*map(float, x)), len(x))


def state_derivatives(fmu, fmu_file):
    """Model Exchange: the state derivatives at the present time, states and inputs."""
    n = fmu_file.md.numberOfContinuousStates
    dx = (ctypes.c_double * n)()
    (fmu.getContinuousStateDerivatives if fmu_file.fmi3 else fmu.getDerivatives)(dx, n)
    return list(dx)


def jacobian(fmu, fmu_file, unknowns, knowns, adjoint=False):
    """The matrix ∂unknowns/∂knowns (variable names), one directional derivative (or, FMI 3.0
    with `adjoint`, one adjoint derivative: a row) per unit seed."""
    u = [fmu_file.vr[n] for n in unknowns]
    k = [fmu_file.vr[n] for n in knowns]
    if adjoint:
        rows = [fmu.getAdjointDerivative(u, k, [float(i == r) for i in range(len(u))], len(k))
                for r in range(len(u))]
        return [list(row) for row in rows]
    columns = []
    for c in range(len(k)):
        seed = [float(i == c) for i in range(len(k))]
        columns.append(fmu.getDirectionalDerivative(u, k, seed, len(u)) if fmu_file.fmi3
                       else fmu.getDirectionalDerivative(u, k, seed))
    return [list(row) for row in zip(*columns)]


def output_derivatives(fmu, fmu_file, names, order=1):
    """The `order`-th time derivatives of the continuous outputs `names` after a step."""
    vrs = [fmu_file.vr[n] for n in names]
    get = fmu.getOutputDerivatives if fmu_file.fmi3 else fmu.getRealOutputDerivatives
    return list(get(vrs, [order] * len(vrs)))


def get_string(fmu, fmu_file, name):
    """The String variable `name` of an instance (fmpy gives bytes for FMI 2.0, str for 3.0)."""
    value = fmu.getString([fmu_file.vr[name]])[0]
    return value.decode("utf-8") if isinstance(value, bytes) else value


def get_booleans(fmu, fmu_file, *names):
    """The Boolean variables `names` of an instance (either version), a list of bool."""
    return [bool(b) for b in fmu.getBoolean([fmu_file.vr[n] for n in names])]


def get_values(fmu, fmu_file, *names):
    """The variables `names` of an instance, whatever their types (Real/Float64 as float,
    Integer/Int32/UInt64 as int, Boolean as bool), a list in the order of `names`."""
    getters = {"Real": fmu.getReal, "Integer": fmu.getInteger} if not fmu_file.fmi3 else \
        {"Float64": fmu.getFloat64, "Int32": fmu.getInt32, "UInt64": fmu.getUInt64}
    getters["Boolean"] = fmu.getBoolean
    out = [None] * len(names)
    by_type = {}
    for k, name in enumerate(names):
        kind = fmu_file.vars[name].type
        by_type.setdefault("Integer" if kind == "Enumeration" else kind, []).append(k)
    for kind, ks in by_type.items():
        for k, value in zip(ks, getters[kind]([fmu_file.vr[names[k]] for k in ks])):
            out[k] = _CONVERT[kind](value)
    return out


def extract_for_this_platform(path):
    """Unzips what an instance on this machine loads: the model description, this platform's
    binaries (FMI 2.0 or 3.0 folder name) and the resources; not the other platforms'
    binaries, the documentation or the icons (most of the archive, and of the time to unzip)."""
    wanted = ("modelDescription.xml", f"binaries/{fmpy.platform}/", f"binaries/{fmpy.platform_tuple}/",
              "resources/")
    unzipdir = tempfile.mkdtemp(prefix="fmu-")
    with zipfile.ZipFile(path) as z:
        z.extractall(unzipdir, [n for n in z.namelist() if n.startswith(wanted)])
    return unzipdir


@functools.lru_cache(maxsize=None)
def open_fmu(path):
    """The FmuFile of `path`, read and extracted once per process."""
    return FmuFile(path)


def close(fmu):
    fmu.terminate()
    fmu.freeInstance()


def release(fmu):
    """Ends the run of an instance from `FmuFile.reused` (the next `reused` resets it)."""
    fmu.terminate()


class Port:
    """Real variables `names` of one instance with preallocated ctypes buffers, for the raw
    fmi2SetReal/fmi2GetReal calls (status-checked by fmpy) of the co-simulation loops: no list
    conversion per call. `c`, `vr`, `n`, `buf`, `set_fn` and `get_fn` are public so that a hot
    loop can bind them to locals."""

    def __init__(self, fmu, fmu_file, *names):
        self.fmu, self.c, self.n = fmu, fmu.component, len(names)
        if fmu_file.fmi3:   # Float64 scalars: fmi3Get/SetFloat64 take nValues = n as well
            self.vr = (fmi3ValueReference * self.n)(*(fmu_file.vr[n] for n in names))
            self.buf = (fmi3Float64 * self.n)()
            get3, set3 = fmu.fmi3GetFloat64, fmu.fmi3SetFloat64
            self.get_fn = lambda c, vr, n, buf: get3(c, vr, n, buf, n)
            self.set_fn = lambda c, vr, n, buf: set3(c, vr, n, buf, n)
        else:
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


class BlockPort:
    """Float64 block ports `names` (FMI 3.0) of one instance, `n` values each per step, with
    one preallocated ctypes buffer; `set` and `get` move numpy arrays in and out with memmove.
    Element j of a port's block belongs to sub-interval j of the step."""

    def __init__(self, fmu, fmu_file, n, *names):
        self.fmu, self.c, self.n, self.k = fmu, fmu.component, int(n), len(names)
        self.vr = (fmi3ValueReference * self.k)(*(fmu_file.vr[name] for name in names))
        self.buf = (fmi3Float64 * (self.n * self.k))()
        self.nbytes = ctypes.sizeof(self.buf)
        self.set_fn, self.get_fn = fmu.fmi3SetFloat64, fmu.fmi3GetFloat64

    def set(self, values):
        """`values`: a C-contiguous float64 array of n·k values (port after port)."""
        ctypes.memmove(self.buf, values.ctypes.data, self.nbytes)
        self.set_fn(self.c, self.vr, self.k, self.buf, self.n * self.k)

    def get(self, out):
        """Fills `out` (a C-contiguous float64 array of n·k values) with the ports' blocks."""
        self.get_fn(self.c, self.vr, self.k, self.buf, self.n * self.k)
        ctypes.memmove(out.ctypes.data, self.buf, self.nbytes)

    def views(self, array):
        """The blocks of a writable C-contiguous float64 `array` (a whole run, block after
        block) as ctypes arrays sharing its memory: `set_view`/`get_view` pass them to the FMU
        directly, with no copy and no numpy attribute lookup per step."""
        size = self.n * self.k
        if not array.flags.c_contiguous or array.dtype != np.float64 or array.size % size:
            raise ValueError(f"views: need a C-contiguous float64 array of whole blocks of {size}")
        block = fmi3Float64 * size
        return [block.from_buffer(array, b * self.nbytes) for b in range(array.size // size)]

    def set_view(self, view):
        self.set_fn(self.c, self.vr, self.k, view, self.n * self.k)

    def get_view(self, view):
        self.get_fn(self.c, self.vr, self.k, view, self.n * self.k)


class MeSystem:
    """A Model Exchange instance (`FmuFile.instantiate(..., model_exchange=True)`) integrated by
    fmpy's CVode (BDF, dense Newton, absolute tolerance `rtol` × the FMU's state nominals) with
    the Real inputs `input_names` set to `inputs(t)` at every evaluation of the right-hand side:
    a supply that varies continuously, as a system model's solver integrates the FMU.
    (`fmpy.simulate_fmu` sets inputs only at output points and input events, and its right-hand
    side does not, so a smooth input reaches its CVode as a staircase.) `advance(t)` integrates
    to t and leaves the instance at t (its outputs are those of the solution at t)."""

    def __init__(self, fmu, fmu_file, input_names, inputs, rtol=1e-8, start_time=0.0,
                 max_step=1e-3, max_num_steps=100_000):
        from fmpy.sundials import CVodeSolver
        self.fmu, self.file, self.inputs, self.t = fmu, fmu_file, inputs, float(start_time)
        self.port = Port(fmu, fmu_file, *input_names)
        nx = fmu_file.md.numberOfContinuousStates
        self._set_time(self.t)
        self.solver = CVodeSolver(
            nx=nx, nz=0, get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if fmu_file.fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators, get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=self._set_time, input=None, startTime=self.t, maxStep=max_step,
            relativeTolerance=rtol, maxNumSteps=max_num_steps)

    def _set_time(self, t):
        self.fmu.setTime(t)
        self.port.set(*self.inputs(t))

    def advance(self, t):
        _, _, reached = self.solver.step(self.t, t)
        self.t = reached
        self._set_time(reached)
        return reached
