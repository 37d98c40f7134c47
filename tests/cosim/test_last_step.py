"""The last step of a terminating FMU is recorded up to its last successful time (issue 25 item 3).

The Reference FMUs' Stair answers its step 8.8 -> 9.0 s with fmi2Discard, fmi2Terminated and
fmi2LastSuccessfulTime = 9.0 s (FMI 3.0: terminateSimulation, lastSuccessfulTime = 9.0 s); FMPy
records up to 9.0 s. The C test FMUs ``stair`` (FMI 2.0 CS), ``stair3`` (FMI 3.0 CS),
``stair_me`` and ``stair3_me`` (FMI 2.0 and 3.0 Model Exchange, terminateSimulation in the event
iteration at t = 9 s) behave as Stair does (counter = 1 + the whole seconds, 10 at t = 9 s). The
expectations: FMPy's results, and in a system the Riemann sums of the held exchange.
"""
import json

import numpy as np
import pytest

import cfmu3_build
import cfmu3_me_build
import cfmu_me_build
from cosim import run
from cosim.ssp.system_model import SystemStructure

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus           # the session fixtures
c_me_fmus = cfmu_me_build.c_me_fmus
c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus

STOP, STEP = 10.0, 0.2          # the FMUs' DefaultExperiment (as Stair's)
TIMES = np.round(np.arange(46) * STEP, 12)      # 0 ... 9.0 s


@pytest.fixture
def stairs(c_fmus, c_fmi3_fmus, c_me_fmus, c_fmi3_me_fmus):
    """{name: .fmu} of the four Stair-like test FMUs."""
    return {name: fmus[name] for fmus, name in ((c_fmus, "stair"), (c_fmi3_fmus, "stair3"),
                                                (c_me_fmus, "stair_me"), (c_fmi3_me_fmus, "stair3_me"))}


@pytest.mark.parametrize("name,engine,isolate", [("stair", "native", None), ("stair", "python", None),
                                                 ("stair", "python", "all"), ("stair3", "python", None),
                                                 ("stair3", "python", "all")])
def test_co_simulation_fmu_recorded_to_its_last_successful_time(name, engine, isolate, stairs, tmp_path):
    import fmpy
    fmu = stairs[name]
    ref = fmpy.simulate_fmu(str(fmu))                      # its DefaultExperiment: 0.2 s to 10 s
    assert ref["time"][-1] == pytest.approx(9.0) and ref["counter"][-1] == 10
    r = run(fmu, output_dir=tmp_path, native=engine == "native", isolate=isolate)
    assert r.info["engine"] == engine
    assert r.status == "terminated" and r.end_time == pytest.approx(9.0)
    assert np.allclose(r.time, TIMES, rtol=0, atol=1e-12) and np.allclose(ref["time"], TIMES, rtol=0, atol=1e-12)
    assert list(r[f"{name}.counter"]) == list(ref["counter"]) == [1 + int(t + 1e-9) for t in TIMES]
    info = json.loads((tmp_path / "run.json").read_text())
    assert (info["status"], info["end_time"], info["steps"], info["terminated_by"]) == ("terminated", 9.0, 45, name)


@pytest.mark.parametrize("name,isolate", [("stair_me", None), ("stair3_me", None), ("stair_me", "all"),
                                          ("stair3_me", "all")])
def test_model_exchange_fmu_recorded_to_the_event_that_terminates(name, isolate, stairs):
    import fmpy
    fmu = stairs[name]
    ref = fmpy.simulate_fmu(str(fmu), output_interval=STEP)
    assert ref["time"][-1] == pytest.approx(9.0)
    r = run(fmu, isolate=isolate)
    # 46 communication points, and an event's time has two rows (before and after): t = 1 ... 9 s
    assert len(r.time) == 46 + 9
    assert r.status == "terminated" and r.end_time == pytest.approx(9.0) and r.time[-1] == pytest.approx(9.0)
    # the rows at the communication points (an event's time has two: before and after it)
    last = {round(float(t), 9): i for i, t in enumerate(r.time)}
    counter = [int(r[f"{name}.counter"][last[round(float(t), 9)]]) for t in TIMES]
    assert counter == [1 + int(t + 1e-9) for t in TIMES]               # 10 after the event at 9 s
    assert np.interp(ref["time"], r.time, r[f"{name}.x"]) == pytest.approx(ref["x"], abs=1e-9)
    assert r[f"{name}.x"][-1] == pytest.approx(9.0, abs=1e-9)


def _stair_and_integrator(fmu, component_first: bool):
    """Stair's seconds (t at its step's end) held into an integrator A (x' = u, x0 = 0)."""
    s = SystemStructure(name="stair-system", start_time=0.0, stop_time=STOP, base_step=STEP)
    names = ["S", "A"] if component_first else ["A", "S"]
    for n in names:
        s.add_component(n, fmu if n == "S" else fmu.parent / "integrator.fmu")
    s.connect("S.seconds", "A.u")
    return s


@pytest.mark.parametrize("algorithm,first,engine", [("jacobi", True, "python"), ("jacobi", False, "python"),
                                                    ("jacobi", True, "native"),
                                                    ("gauss-seidel", True, "python"), ("gauss-seidel", False, "python"),
                                                    ("gauss-seidel", True, "native")])
def test_in_a_system_every_component_completes_the_last_step(c_fmus, algorithm, first, engine):
    """The others step to 9.0 s too, before or after Stair in the order: A.x(9 s) is the Riemann
    sum of the held input, h^2 (0 + ... + 44) = 39.6 (Jacobi, and Gauss-Seidel with A first), or
    with Stair first in Gauss-Seidel order (A gets the seconds of the step's end) h^2 (1 + ... + 45) = 41.4."""
    r = run(_stair_and_integrator(c_fmus["stair"], first), algorithm=algorithm, native=engine == "native",
            record=["S.counter", "S.seconds", "A.x"], order=(["S", "A"] if first else ["A", "S"])
            if algorithm == "gauss-seidel" else None)
    assert r.info["engine"] == engine
    assert r.status == "terminated" and r.end_time == pytest.approx(9.0) and r.info["terminated_by"] == "S"
    assert r.time[-1] == pytest.approx(9.0) and r["S.counter"][-1] == 10 and r["S.seconds"][-1] == pytest.approx(9.0)
    expected = STEP ** 2 * (sum(range(1, 46)) if algorithm == "gauss-seidel" and first else sum(range(45)))
    assert r["A.x"][-1] == pytest.approx(expected, rel=1e-12)


def test_a_step_the_fmu_did_not_complete_still_ends_at_its_start(c_fmus):
    """The integrator's injected termination (fault mode 4: fmi2Discard, fmi2Terminated, its last
    successful time the step's start) ends the run at the start of that step, as before."""
    s = SystemStructure(name="one", start_time=0.0, stop_time=1.0, base_step=0.1)
    s.add_component("A", c_fmus["integrator"], parameters={"fault_mode": 4, "fault_time": 0.45, "u": 1.0})
    r = run(s, record=["A.x"])
    assert r.status == "terminated" and r.end_time == pytest.approx(0.4) and r["A.x"][-1] == pytest.approx(0.4)
