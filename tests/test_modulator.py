"""DeltaSigmaModulator.fmu through fmpy: conformance, defaults, the designs' reported NTF."""
import json
import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu


def test_validate_reports_no_problem(modulator_fmu):
    assert validate_fmu(modulator_fmu) == []


def test_simulates_with_defaults(modulator_fmu):
    r = simulate_fmu(modulator_fmu, output=["v_out", "overload"])
    assert r["time"][-1] == pytest.approx(0.1)
    # After initialization v_out is a level: the quantizer's for the initial v_ref (0 V, and
    # a binary quantizer maps y >= 0 to +1, so +v_full_scale).
    assert r["v_out"][0] == 320.0
    assert set(np.unique(r["v_out"][1:])) == {-320.0, 320.0}
    assert not r["overload"].any()


@pytest.mark.parametrize("design, start", [
    (1, {}),
    (2, {"design_slip": 0.6}),
    (3, {"ntf_custom": '{"b":[1,-2,1],"a":[1,-1.2,0.4]}'}),
])
def test_reported_ntf_is_realizable_and_peak_gain_is_consistent(modulator_fmu, design, start):
    from fmpy import read_model_description, extract
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(modulator_fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(modulator_fmu),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="m")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.setInteger([vr["ntf_design"]], [design])
    for name, value in start.items():
        (fmu.setString if isinstance(value, str) else fmu.setReal)([vr[name]], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    ntf = json.loads(fmu.getString([vr["ntf"]])[0].decode())
    peak = fmu.getReal([vr["ntf_peak_gain"]])[0]
    fmu.terminate()
    fmu.freeInstance()
    b, a = np.array(ntf["b"]), np.array(ntf["a"])
    assert b[0] == 1.0 and a[0] == 1.0
    w = np.linspace(0, np.pi, 200001)
    z = np.exp(-1j * w)
    grid = np.abs(np.polyval(b[::-1], z) / np.polyval(a[::-1], z))
    assert grid.max() <= peak + 1e-9 and grid.max() == pytest.approx(peak, rel=1e-6)
    if design in (1, 2):
        assert peak == pytest.approx(1.5, abs=1e-6)
