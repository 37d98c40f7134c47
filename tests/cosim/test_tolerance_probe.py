"""The solver tolerance reaches the FMU (issue 14 item 5, the slave layer).

tests/cfmus/tolerance_probe reports the arguments of its fmi2SetupExperiment call as outputs
(tolerance, start_time, stop_time [s]; tolerance_defined, stop_time_defined: 1/0, -1 before the
call) and declares DefaultExperiment tolerance 1e-5 and stopTime 1.5 s.
"""
import math

import pytest


from cosim import SlaveError, describe_fmu
from cosim.fmi.slave import FMUSlave
from cosim.fmi.worker import WorkerSlave

REAL = {"tolerance": 1, "start_time": 2, "stop_time": 3}
INT = {"tolerance_defined": 1, "stop_time_defined": 2}


def _slave(kind, fmus):
    path = fmus["tolerance_probe"]
    return FMUSlave("P", path) if kind == "in-process" else WorkerSlave("P", path, timeout=20.0)


def _received(s):
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    real = dict(zip(REAL, s.get_values("Real", list(REAL.values()))))
    ints = dict(zip(INT, s.get_values("Integer", list(INT.values()))))
    return {**real, **ints}


def test_the_probe_declares_its_default_experiment(c_fmus):
    d = describe_fmu(c_fmus["tolerance_probe"])
    assert (d.default_tolerance, d.default_start, d.default_stop, d.default_step) == (1e-5, 0.0, 1.5, 0.01)
    assert {v.name for v in d.variables.values() if v.causality == "output"} == set(REAL) | set(INT)


@pytest.mark.parametrize("kind", ["in-process", "isolated"])
def test_a_given_tolerance_is_defined_for_the_fmu(c_fmus, kind):
    s = _slave(kind, c_fmus)
    try:
        s.instantiate()
        s.setup_experiment(0.25, 2.0, tolerance=3e-7)
        got = _received(s)
    finally:
        s.free()
    assert got == {"tolerance": 3e-7, "start_time": 0.25, "stop_time": 2.0, "tolerance_defined": 1,
                   "stop_time_defined": 1}


@pytest.mark.parametrize("kind", ["in-process", "isolated"])
def test_no_tolerance_is_not_defined(c_fmus, kind):
    s = _slave(kind, c_fmus)
    try:
        s.instantiate()
        s.setup_experiment(0.0)
        got = _received(s)
    finally:
        s.free()
    assert (got["tolerance_defined"], got["stop_time_defined"], got["start_time"]) == (0, 0, 0.0)


@pytest.mark.parametrize("kind", ["in-process", "isolated"])
@pytest.mark.parametrize("bad", [0.0, -1e-6, math.inf, math.nan, "1e-6x"])
def test_a_bad_tolerance_is_refused_before_the_fmu_sees_it(c_fmus, kind, bad):
    s = _slave(kind, c_fmus)
    try:
        s.instantiate()
        with pytest.raises(SlaveError, match=r"component 'P': the solver tolerance .* for fmi2SetupExperiment "
                                             r"must be a positive finite number"):
            s.setup_experiment(0.0, 1.0, tolerance=bad)
        s.setup_experiment(0.0, 1.0)                    # the FMU is still usable and saw no tolerance
        assert _received(s)["tolerance_defined"] == 0
    finally:
        s.free()
