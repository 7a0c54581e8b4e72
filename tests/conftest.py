import pytest

from drive_study.fmu import DIST, ROOT, fmu_names  # noqa: F401  (ROOT, DIST for the tests)

#: the FMUs this repository builds (fmus.txt)
MODELS = tuple(fmu_names())


def fmu_path(name):
    p = DIST / f"{name}.fmu"
    if not p.exists():
        pytest.fail(f"{p} missing: run scripts/build-fmus first")
    return str(p)


@pytest.fixture(scope="session")
def motor_fmu():
    return fmu_path("InductionMotor")


@pytest.fixture(scope="session")
def modulator_fmu():
    return fmu_path("DeltaSigmaModulator")


@pytest.fixture(scope="session")
def source_fmu():
    return fmu_path("ThreePhaseSource")
