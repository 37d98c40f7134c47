"""Session-wide fixtures: the monolithic reference runs and the built FMUs (build outputs,
made once per test session in a temporary folder, never kept in git)."""
import pytest
from cfmu_build import c_fmus  # noqa: F401  (the C test FMUs, a session fixture for every test module)

from wetclutch import scenarios


@pytest.fixture(scope="session")
def downshift_reference():
    """The monolithic downshift at the reference tolerances (about 10 s)."""
    return scenarios.run_downshift()


@pytest.fixture(scope="session")
def charging_reference():
    """The monolithic full-duty charging step test."""
    return scenarios.run_charging()


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """The five component FMUs built by fmu.build (with the source digest that tells the
    wetclutch runs they are fresh; the vendor vehicle_kmh.fmu beside them, the Model Exchange
    builds in me/, the FMI 3.0 builds in fmi3/): {model name: path}."""
    from fmu.build import COMPONENTS
    from wetclutch.cosimulation import ensure_fmus
    return {name: path for name, path in ensure_fmus(tmp_path_factory.mktemp("fmus"), fmi3=True).items() if name in COMPONENTS}


@pytest.fixture(scope="session")
def cosim_downshift(built_fmus):
    """The co-simulated downshift in its default configuration (Jacobi, hold, 1e-4 s)."""
    from wetclutch.cosimulation import run_downshift_cosim
    return run_downshift_cosim(fmu_dir=next(iter(built_fmus.values())).parent)
