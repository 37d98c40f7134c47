"""The accuracy study's rows (wetclutch.accuracy.run_study): a configuration the master refuses or that
diverges is a row of the study ("failed: ..."); a mistake in the code that runs it (a misspelled keyword,
a TypeError) stops the study instead of hiding in a row."""
from types import SimpleNamespace

import pytest

from cosim.errors import CosimError
from wetclutch import accuracy


@pytest.fixture
def no_reference(monkeypatch):
    """A stand-in for the monolithic reference: the study's rows need only its KPIs and wall time."""
    ref = SimpleNamespace(kpis={k: 1.0 for k in accuracy.KPI_KEYS + ("energy_residual_J",)},
                          result=SimpleNamespace(stats=SimpleNamespace(wall_time_s=0.0)))
    monkeypatch.setattr(accuracy.scenarios, "run_downshift", lambda: ref)


def test_a_run_the_master_refuses_is_a_row_of_the_study(no_reference, monkeypatch):
    def refused(*args, **kwargs):
        raise CosimError("the error estimate is 30 times the tolerance at the minimum step")
    monkeypatch.setattr(accuracy.cosimulation, "run_downshift_cosim", refused)
    study = accuracy.run_study((1e-3,), configs=(("jacobi", "hold", "refresh"),), variable_tolerances=(1e-3,))
    assert [r["status"] for r in study["rows"]] == ["failed: the error estimate is 30 times the tolerance at "
                                                    "the minimum step"] * 2


@pytest.mark.parametrize("variable", [False, True])
def test_a_mistake_in_the_code_stops_the_study(no_reference, monkeypatch, variable):
    def mistyped(*args, stepsize=None):
        return None
    monkeypatch.setattr(accuracy.cosimulation, "run_downshift_cosim", mistyped)
    with pytest.raises(TypeError, match="step_size"):
        accuracy.run_study(() if variable else (1e-3,), configs=(("jacobi", "hold", "refresh"),),
                           variable_tolerances=(1e-3,) if variable else ())
