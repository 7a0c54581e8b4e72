"""InductionMotor.fmu through fmpy: the steady start (start_voltage, start_frequency).

The ideal supply is held over each step [t, t + h) at its value at t + h/2, so that the held
signal's fundamental is in phase with the supply the FMU starts in (a value sampled at t lags
it by h/2, a transient of relative size ωh/2; see fmu-motor/tests/steady_start.rs).
"""
from ctypes import CFUNCTYPE, c_char_p, c_int, c_void_p, cast

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.validation import validate_fmu

TAU3 = 2 * np.pi / 3

# The FMUs log with the format "%s" and the message as its one variadic argument; on x86-64
# System V a variadic call passes it where a callee reads a sixth fixed pointer argument. So the
# message is read without fmpy's logger proxy, whose one process-wide Python logger would be
# left dangling (and crash later FMUs of the session) once this test's callback is freed.
LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p, c_char_p)


def balanced(v, f, t):
    th = 2 * np.pi * f * t
    return [v * np.cos(th), v * np.cos(th - TAU3), v * np.cos(th + TAU3)]


@pytest.fixture(scope="module")
def motor(motor_fmu):
    md = read_model_description(motor_fmu)
    return md, extract(motor_fmu), {v.name: v for v in md.modelVariables}


class Slave:
    """An FMU2Slave of the motor whose log messages are kept in `log` as (status, text)."""

    def __init__(self, motor, name="m"):
        md, unzipdir, self.vars = motor
        self.vr = {k: v.valueReference for k, v in self.vars.items()}
        self.log = []

        def logger(env, instance, status, category, fmt, message):
            text = message.decode() if fmt == b"%s" and message else (fmt or b"").decode()
            self.log.append((status, text))

        from fmpy.fmi2 import calloc, free
        self._logger = LOGGER(logger)  # kept alive with the instance
        cb = fmi2CallbackFunctions()
        cb.logger = cast(self._logger, fmi2CallbackLoggerTYPE)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._cb = cb
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=cb, loggingOn=True)

    def set(self, **values):
        for k, x in values.items():
            if k == "model":
                self.fmu.setInteger([self.vr[k]], [x])
            else:
                self.fmu.setReal([self.vr[k]], [x])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def initialize(self, start=0.0):
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def run_settled(motor, v, f, seconds=0.2, h=1e-5, **params):
    """Starts in the steady state of (v, f) and runs on that supply; returns the slip and
    |i_sdq| at t_start, their largest relative deviations, and max |i_a + i_b + i_c|/|i_sdq|."""
    s = Slave(motor)
    s.set(start_voltage=v, start_frequency=f, **params)
    s.initialize()
    out = ["slip_actual", "i_sd", "i_sq", "i_a", "i_b", "i_c"]
    y = s.get(*out)
    slip0, amp0 = y[0], np.hypot(y[1], y[2])
    d_slip = d_amp = csum = 0.0
    phases = [s.vr["v_a"], s.vr["v_b"], s.vr["v_c"]]
    vrs = [s.vr[n] for n in out]
    for k in range(int(round(seconds / h))):
        s.fmu.setReal(phases, balanced(v, f, (k + 0.5) * h))
        s.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        y = s.fmu.getReal(vrs)
        d_slip = max(d_slip, abs(y[0] - slip0) / abs(slip0))
        d_amp = max(d_amp, abs(np.hypot(y[1], y[2]) - amp0) / amp0)
        csum = max(csum, abs(y[3] + y[4] + y[5]) / amp0)
    s.free()
    return slip0, amp0, d_slip, d_amp, csum


def test_validate_reports_no_problem(motor_fmu):
    assert validate_fmu(motor_fmu) == []


def test_new_parameters_are_declared(motor):
    _, _, v = motor
    for name, unit, start in (("start_voltage", "V", "0"), ("start_frequency", "Hz", "50")):
        var = v[name]
        assert (var.causality, var.variability, var.type) == ("parameter", "fixed", "Real")
        assert var.unit == unit and var.start == start
    # Appended after the existing variables: the old value references are unchanged.
    assert v["slip_actual"].valueReference == 28
    assert v["start_voltage"].valueReference == 29 and v["start_frequency"].valueReference == 30


@pytest.mark.parametrize("load, expected", [(0.0, 0.131), (1.366, 0.20), (5.08, 0.60)])
def test_nonlinear_steady_start_stays_settled(motor, load, expected):
    slip0, amp0, d_slip, d_amp, csum = run_settled(motor, 192.0, 50.0, load_torque=load)
    print(f"load {load}: slip {slip0:.6f}, |i_sdq| {amp0:.6f} A, dev slip {d_slip:.1e}, amp {d_amp:.1e}")
    assert slip0 == pytest.approx(expected, abs=5e-3)
    assert d_slip < 1e-3 and d_amp < 1e-3
    assert csum < 1e-12  # floating neutral: the phase currents sum to zero


def test_generator_load_starts_below_synchronous_slip(motor):
    slip0, _, d_slip, d_amp, _ = run_settled(motor, 192.0, 50.0, load_torque=-20.0)
    assert slip0 < 0 and d_slip < 1e-3 and d_amp < 1e-3


@pytest.mark.parametrize("slip, v, f", [(0.2, 192.0, 50.0), (0.043, 320.0, 50.0), (0.6, 100.0, 20.0)])
def test_linearized_steady_start_stays_settled(motor, slip, v, f):
    _, amp0, _, d_amp, _ = run_settled(motor, v, f, model=2, slip=slip)
    assert amp0 > 0.1 and d_amp < 1e-3


def test_simulate_fmu_starts_settled_and_from_rest_does_not(motor_fmu):
    # 5.08 N.m at 192 V: settled from the first step; from rest, still far off after 0.2 s.
    h, stop = 1e-5, 0.2
    t = np.arange(0.0, stop + h, h)
    v = np.array(balanced(192.0, 50.0, t + h / 2))  # fmpy applies the value at t over [t, t + h)
    sig = np.array(list(zip(t, *v)), dtype=[("time", float), ("v_a", float), ("v_b", float), ("v_c", float)])
    slips = {}
    for start in (192.0, 0.0):
        r = simulate_fmu(motor_fmu, stop_time=stop, output_interval=h, input=sig,
                         start_values={"start_voltage": start, "load_torque": 5.08},
                         output=["slip_actual"])
        slips[start] = r["slip_actual"]
    steady = slips[192.0]
    assert steady[0] == pytest.approx(0.600, abs=1e-3)
    assert np.max(np.abs(steady - steady[0])) < 1e-3 * steady[0]
    assert abs(slips[0.0][-1] - steady[0]) > 0.1


@pytest.mark.parametrize("values, name", [
    ({"start_voltage": -1.0}, "start_voltage:"),
    ({"start_voltage": 192.0, "start_frequency": 0.0}, "start_frequency:"),
    ({"start_voltage": 192.0, "load_torque": 10.0}, "load_torque:"),
])
def test_bad_values_fail_initialization_naming_the_variable(motor, values, name):
    s = Slave(motor)
    s.set(**values)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as e:
        s.fmu.exitInitializationMode()
    assert "status 3" in str(e.value)
    errors = [m for st, m in s.log if st == 3]
    assert any(name in m for m in errors), s.log
    if name == "load_torque:":
        assert any("breakdown torque" in m for m in errors), errors
    s.fmu.freeInstance()


def test_nan_start_voltage_is_refused_by_set_real(motor):
    s = Slave(motor)
    with pytest.raises(FMICallException) as e:
        s.set(start_voltage=float("nan"))
    assert "status 3" in str(e.value)
    assert any(st == 3 and "start_voltage" in m for st, m in s.log), s.log
    s.fmu.freeInstance()
