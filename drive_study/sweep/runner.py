"""The worker side of a sweep: one `Runner` per worker thread (the FMUs read and extracted once
per process, their shared libraries held loaded, three instances — modulator, fed motor,
reference motor — reused from cell to cell through `fmi2Reset`), the FMUs' log messages
collected through fmpy's logger callback so that a failing cell reports the FMU's own message,
and the two Dask tasks: the reference motor per (slip, fs) and the cell.
"""
import ctypes
import itertools
import os
import threading
import time

from fmpy.fmi1 import FMICallException

from ..fmu import get_booleans, get_reals, initialize, open_fmu
from ..paper import LINEARIZED, snr_db
from ..tables import fed_block_loop, fed_loop, ideal_block_loop, ideal_loop
from .grid import BAND_ZERO_VAR, DESIGN_COLUMNS, PARAMS, RESULTS
from .store import PYTHON_ERROR


class FmuError(Exception):
    """A cell failed; the message names the failing instance ("modulator", "fed motor",
    "reference motor") and gives the FMU's own message (or the reason the cell was not run)."""


_LOG = {}                 # instance name -> list of (status, message), filled by _logger
_LOG_LOCK = threading.Lock()
_CALLBACKS = None         # one fmi2CallbackFunctions per process (fmpy's proxy holds one logger)
_LOCAL = threading.local()
_RUNNER_IDS = itertools.count(1)


def _record(name, status, message):
    """Keeps the last 20 (status, text) of instance `name`."""
    text = message.decode("utf-8", "replace") if message else ""
    with _LOG_LOCK:
        buf = _LOG.setdefault(name, [])
        buf.append((int(status), text))
        del buf[:-20]


def _logger(component, instance_name, status, category, message):
    _record(instance_name.decode("utf-8", "replace") if instance_name else "", status, message)


def _callbacks():
    """fmpy's logger proxy formats the FMU's printf-style message and calls one Python logger
    per process (a static pointer in fmpy's logging library), so all instances share this
    struct and the messages are told apart by instance name."""
    global _CALLBACKS
    with _LOG_LOCK:
        if _CALLBACKS is None:
            _CALLBACKS = _make_callbacks()
    return _CALLBACKS


def _make_callbacks():
    from ctypes import byref

    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(_logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    return cb


class Runner:
    """The FMUs of one worker thread: read and extracted once per process, instantiated once per
    thread, reset between cells."""

    def __init__(self, modulator_path, motor_path):
        self.id = next(_RUNNER_IDS)
        self.mod = open_fmu(str(modulator_path))
        self.motor = open_fmu(str(motor_path))
        # fmpy's freeInstance() dlcloses the library; holding a handle keeps it loaded
        self._libs = [ctypes.CDLL(f.library_path()) for f in (self.mod, self.motor)]
        self.instances = {}
        self.band_zero_supported = BAND_ZERO_VAR in self.mod.vars

    def _name(self, role):
        return f"{role}#{os.getpid()}.{self.id}"

    def _fresh(self, role, fmu_file):
        if not fmu_file.fmi3:
            return fmu_file.new_instance(self._name(role), callbacks=_callbacks())
        name = self._name(role)

        def log(_env, status, _category, message):   # FMI 3.0: one callback per instance
            _record(name, status, message)
        return fmu_file.new_instance(name, callbacks=log)

    def _instance(self, role, fmu_file):
        """The role's instance, back in the instantiated state (fmi2Reset, or a new one)."""
        fmu = self.instances.get(role)
        if fmu is not None:
            try:
                fmu.reset()
            except Exception:
                try:
                    fmu.freeInstance()
                except Exception:
                    pass
                fmu = None
        if fmu is None:
            fmu = self._fresh(role, fmu_file)
            self.instances[role] = fmu
        return fmu

    def messages(self, role):
        with _LOG_LOCK:
            return list(_LOG.get(self._name(role), []))

    def _clear_log(self, role):
        with _LOG_LOCK:
            _LOG.setdefault(self._name(role), []).clear()

    def error_text(self, role, exc):
        """The FMU's last error (or warning) message for `role`, else the exception's text."""
        msgs = self.messages(role)
        for wanted in (3, 1):   # fmi2Error / fmi2Fatal (3, 4), then fmi2Warning / fmi2Discard
            for status, text in reversed(msgs):
                if status >= wanted:
                    return text.replace("\n", " ").strip()
        return f"{type(exc).__name__}: {exc}".replace("\n", " ")

    def initialize(self, role, params, samples_per_step=None):
        """`role`'s instance with `params` set (and, FMI 3.0, `samples_per_step`), initialized;
        raises FmuError with the FMU's log."""
        fmu_file = self.mod if role == "modulator" else self.motor
        self._clear_log(role)
        try:
            fmu = self._instance(role, fmu_file)
            initialize(fmu, fmu_file, params, samples_per_step=samples_per_step)
        except Exception as exc:
            raise FmuError(f"{role}: {self.error_text(role, exc)}") from exc
        return fmu

    def finish(self, role):
        fmu = self.instances.get(role)
        if fmu is not None:
            try:
                fmu.terminate()
            except Exception:
                pass


def _resolve(path, uploaded):
    """The FMU's path on this worker: as given, or the copy `client.upload_file` put into the
    worker's local directory (--upload-fmus)."""
    if uploaded:
        from distributed import get_worker
        return os.path.join(get_worker().local_directory, os.path.basename(path))
    return path


def runner(settings):
    mod = _resolve(settings["modulator"], settings.get("upload_fmus", False))
    motor = _resolve(settings["motor"], settings.get("upload_fmus", False))
    cache = getattr(_LOCAL, "runners", None)
    if cache is None:
        cache = _LOCAL.runners = {}
    key = (mod, motor)
    if key not in cache:
        cache[key] = Runner(mod, motor)
    return cache[key]


def n_steps(settings, fs):
    return int(round(settings["seconds"] * fs)), int(round(settings["skip"] * fs))


def block_length(fmu_file, n, most=1000):
    """Ticks per step: one for an FMI 2.0 FMU, else the largest divisor of the run's n ticks up
    to `most` (FMI 3.0 block ports; every block run gives the one-tick run's values)."""
    if not fmu_file.fmi3:
        return None
    return max(d for d in range(1, min(n, most) + 1) if n % d == 0)


def motor_params(settings, slip):
    p = {**LINEARIZED, "slip": slip}
    p.update(settings.get("motor_params") or {})
    return p


def modulator_params(cell, settings, r):
    """Every parameter the sweep controls, set explicitly on each (reset) instance: the cell's
    value where it applies, the FMU's start value otherwise."""
    p = {"ntf_design": cell["ntf_design"], "eval_slip": cell["slip"]}
    for col, (var, _, _) in DESIGN_COLUMNS.items():
        if var == BAND_ZERO_VAR:
            if r.band_zero_supported:
                p[var] = bool(cell[col]) if cell[col] is not None else r.mod.start(var) in (True, "true", "1")
            continue
        p[var] = cell[col] if cell[col] is not None else r.mod.start(var)
    for k, v in (settings.get("motor_params") or {}).items():
        p["motor_" + k] = v
    return p


def reference_task(settings, slip, fs):
    """i_a_avg of the linearized motor at `slip` fed v_ref itself, h = 1/fs (the ideal drive);
    {"error": text} if the motor rejects its parameters."""
    r = runner(settings)
    n, _ = n_steps(settings, fs)
    h = 1.0 / fs
    block = block_length(r.motor, n)
    try:
        fmu = r.initialize("reference motor", motor_params(settings, slip), block)
    except FmuError as exc:
        return {"error": str(exc)}
    try:
        i_ref = ideal_loop(fmu, r.motor, n, h) if block is None else ideal_block_loop(fmu, r.motor, n, block, h)
    except FMICallException as exc:
        return {"error": f"reference motor: {r.error_text('reference motor', exc)}"}
    finally:
        r.finish("reference motor")
    return i_ref


def cell_task(cell, settings, i_ref):
    """One cell: modulator -> fed motor, SNR against `i_ref`. Never raises: a failure is the
    row's `error` (the FMU's message)."""
    t0 = time.perf_counter()
    row = {c: cell.get(c) for c in PARAMS}
    row.update({c: None for c in RESULTS})
    try:
        row.update(_run_cell(cell, settings, i_ref))
    except FmuError as exc:
        row["error"] = str(exc) or "failed"
    except Exception as exc:  # a bug or an unexpected failure: still one row, not a stopped sweep
        row["error"] = f"{PYTHON_ERROR}{type(exc).__name__}: {exc}".replace("\n", " ")
    row["wall_s"] = time.perf_counter() - t0
    return row


def _run_cell(cell, settings, i_ref):
    out = {}
    if isinstance(i_ref, dict):
        raise FmuError(i_ref["error"])
    r = runner(settings)
    if cell["ntf_design"] == "motor_fir" and cell["band_zero"] and not r.band_zero_supported:
        raise FmuError(f"modulator: {BAND_ZERO_VAR}: not supported by this FMU "
                       f"(no such parameter in {os.path.basename(settings['modulator'])}'s modelDescription)")
    fs, slip = float(cell["fs"]), float(cell["slip"])
    n, k_start = n_steps(settings, fs)
    h = 1.0 / fs
    block = block_length(r.mod, n)
    mod = r.initialize("modulator", modulator_params(cell, settings, r), block)
    try:
        out["predicted_snr_db"] = get_reals(mod, r.mod, "predicted_snr_db")[0]
        fed = r.initialize("fed motor", motor_params(settings, slip), block)
        try:
            if block is None:
                i, _ = fed_loop(mod, r.mod, fed, r.motor, n, h)
            else:
                i, _ = fed_block_loop(mod, r.mod, fed, r.motor, n, block, h)
            out["overload"] = get_booleans(mod, r.mod, "overload")[0]
            out["y_peak"], out["switching_rate"] = get_reals(mod, r.mod, "y_peak", "switching_rate")
        except FMICallException as exc:
            role = getattr(exc, "instance", "modulator")
            text = r.error_text(role, exc)
            raise FmuError(f"{role}: {text}") from exc
        finally:
            r.finish("fed motor")
    finally:
        r.finish("modulator")
    if len(i_ref) != n:
        raise FmuError(f"reference motor: {len(i_ref)} steps, the cell has {n}")
    out["snr_db"] = snr_db(i, i_ref, k_start)
    return out
