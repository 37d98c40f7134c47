"""Session-wide fixtures: the monolithic reference runs and the built FMUs (build outputs,
made once per test session in a temporary folder, never kept in git)."""
import pytest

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
    """The five component FMUs built by fmu.build: {model name: path}."""
    from fmu.build import build
    paths = build(out=tmp_path_factory.mktemp("fmus"))
    return {p.stem: p for p in paths}
