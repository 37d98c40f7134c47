"""Model Exchange components in the compiled stepping loop (cosim.native.python_slaves): the loop sets
their inputs and reads their outputs in C, calls their step (the master's CVODE with its events) and, in
a variable-step run with rollback, their state saves and restores back in Python. Against the Python
loop: the same rows bit for bit (numpy's bytes), the same solver records and event logs, the same event
rows, termination and errors; and against the analytic solutions, so that "the same" is also right.

The C ME FMUs of tests/cfmus_me (FMI 2.0) and tests/cfmus3_me (FMI 3.0, with the feedthrough twin of
tests/cosim/test_fmi3_me.py), with C Co-Simulation gains (tests/cfmus, tests/cfmus3).
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

import cfmu3_build
import cfmu3_me_build
import cfmu_me_build
from cfmu_me_build import bounce_times, close, staircase_exact
from cosim import Execution, NativeEngineError, SystemStructure, run
from cosim.cli import main
from cosim.native import extension, plan
from test_cosim_native_fmi3 import both  # (Python result, compiled result) of a system
import test_fmi3_me

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixtures (c_fmus: tests/conftest.py)
c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus
c_fmi3_fmus = cfmu3_build.c_fmi3_fmus
feedthrough3 = test_fmi3_me.feedthrough3   # the FMI 3.0 ME feedthrough with an input

pytestmark = pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))


@pytest.fixture
def fmus(request, c_fmus, c_me_fmus, c_fmi3_me_fmus, c_fmi3_fmus, feedthrough3):
    """The FMUs of one FMI version (``request.param``: 2 or 3; the gain K of FMI 2.0 in both)."""
    if request.param == 2:
        return {"harmonic": c_me_fmus["harmonic"], "feedthrough": c_me_fmus["feedthrough"], "gain": c_fmus["gain"],
                "ball": c_me_fmus["bouncing_ball"], "stairs": c_me_fmus["staircase"], "gain2": c_fmus["gain"]}
    return {"harmonic": c_fmi3_me_fmus["harmonic3"], "feedthrough": feedthrough3, "gain": c_fmi3_fmus["gain3"],
            "ball": c_fmi3_me_fmus["bouncing_ball3"], "stairs": c_fmi3_me_fmus["staircase3"], "gain2": c_fmus["gain"]}


def chain(f, stop=2.0, step=0.01):
    """H (ME harmonic, x = cos 2t, no inputs) -> G (CS gain, y = 2 u) -> F (ME feedthrough, y = 2 u,
    x' = u) -> K (CS gain): an ME component with an input and one without, between CS ones."""
    s = SystemStructure(name="chain", start_time=0.0, stop_time=stop, base_step=step)
    s.add_component("H", f["harmonic"])
    s.add_component("G", f["gain"])
    s.add_component("F", f["feedthrough"])
    s.add_component("K", f["gain2"])
    s.connect("H.x", "G.u")
    s.connect("G.y", "F.u")
    s.connect("F.y", "K.u")
    return s


RECORD = ["H.x", "G.y", "F.y", "F.x", "K.y"]


def assert_same(py, nat):
    """The rows (bytes), the run's counters and every ME component's record (solver statistics, events)."""
    r_py, r_nat = py, nat
    assert (r_nat.status, r_nat.steps, r_nat.end_time, r_nat.columns) == (r_py.status, r_py.steps, r_py.end_time,
                                                                          r_py.columns)
    assert r_py.table.data.shape == r_nat.table.data.shape and r_py.table.data.tobytes() == r_nat.table.data.tobytes()
    for key in ("rows", "feedthrough_sweeps_made", "terminated_by", "algorithm_statistics", "model_exchange"):
        assert r_nat.info.get(key) == r_py.info.get(key), key
    assert r_py.info["model_exchange"]


@pytest.mark.parametrize("fmus", [2, 3], indirect=True)
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fixed_step_with_the_refresh_is_the_python_loop_bit_for_bit(fmus, algorithm):
    """With the refresh, F.y = 4 H.x at every point (4 cos 2t to the solver's tolerance), as in Python."""
    py, nat = both(lambda: chain(fmus), tolerance=1e-10, feedthrough="refresh", algorithm=algorithm, record=RECORD)
    assert_same(py, nat)
    r = nat
    assert close(r["F.y"], 4.0 * np.cos(2.0 * r.time))
    assert nat.info["feedthrough_sweeps_made"] > 0


@pytest.mark.parametrize("fmus", [2, 3], indirect=True)
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_step_multiples_without_the_refresh(fmus, algorithm):
    """F (ME) stepping every 3 base steps, G every 2: the phases of the compiled loop with ME components."""
    def make():
        s = chain(fmus, stop=1.0)
        s.component("F").step_size_hint = 0.03
        s.component("G").step_size_hint = 0.02
        return s
    py, nat = both(make, tolerance=1e-8, algorithm=algorithm, feedthrough="none", record=RECORD)
    assert_same(py, nat)
    assert nat.info["model_exchange"]["F"]["statistics"]["events"]["input"] > 0


@pytest.mark.parametrize("fmus", [2, 3], indirect=True)
def test_variable_step_rolls_the_me_components_back_in_the_compiled_loop(fmus, monkeypatch):
    """The variable-step master with rollback: the sub-steps, saves, restores and attempts in C, the ME
    components' states through their own get_state/set_state/free_state; steps were rejected and repeated."""
    held = []
    init = plan.SubLoop.__init__

    def spy(self, execution):
        init(self, execution)
        held.append(self.states)
    monkeypatch.setattr(plan.SubLoop, "__init__", spy)
    py, nat = both(lambda: chain(fmus, stop=1.5), tolerance=1e-8, algorithm="variable", feedthrough="refresh",
                   algorithm_options={"step_tolerance": 1e-4}, record=RECORD)
    assert held == [True]                   # the states in C (the ME components' through Python)
    assert_same(py, nat)
    stats = nat.info["algorithm_statistics"]
    assert stats["rejected_steps"] > 0 and stats["state_restores"]["F"] > 0 and stats["rollback"]
    r = nat
    assert close(r["F.y"], 4.0 * np.cos(2.0 * r.time), rel=1e-3)


@pytest.mark.parametrize("fmus", [2, 3], indirect=True)
def test_event_rows_and_state_events_in_the_compiled_loop(fmus):
    """Staircase time events at k 0.25 s on a 0.05 s grid: two rows at each (before and after), the CS gain
    of the ball's height beside them; the ball's bounces (state events between points) add no row: the Python loop's rows."""
    def make():
        s = SystemStructure(name="events", start_time=0.0, stop_time=1.0, base_step=0.05)
        s.add_component("M", fmus["stairs"])
        s.add_component("B", fmus["ball"])
        s.add_component("G", fmus["gain"])
        s.connect("B.h", "G.u")
        return s
    py, nat = both(make, tolerance=1e-10, record=["M.x", "M.y", "M.steps", "B.h", "G.y"])
    assert_same(py, nat)
    r = nat
    t = r.time
    assert len(t) == 21 + 4 and r.info["rows"] == 25
    at = np.flatnonzero(np.diff(t) == 0.0)
    assert np.allclose(t[at], [0.25, 0.5, 0.75, 1.0], rtol=0, atol=1e-12)
    k = np.round(t[at] / 0.25)
    assert np.array_equal(r["M.y"][at], k - 1) and np.array_equal(r["M.y"][at + 1], k)
    single = np.ones(len(t), dtype=bool)
    single[at] = False
    y, _ = staircase_exact(t[single])
    assert np.array_equal(r["M.y"][single], y)
    bounces = [e["time"] for e in r.info["model_exchange"]["B"]["event_log"]]
    assert bounces == pytest.approx([b for b in bounce_times(10) if b < 1.0], abs=1e-6) and len(bounces) == 1


@pytest.mark.parametrize("fmus", [2, 3], indirect=True)
@pytest.mark.parametrize("base_step,stop,record_every", [(0.05, 1.0, 2), (0.05, 1.0, 5), (0.001, 1.5, 1)])
def test_event_rows_with_rows_skipped_and_at_a_chunk_boundary(fmus, base_step, stop, record_every):
    """The staircase's time events (every 0.25 s) where only some communication points are recorded
    (record_every 2: the events of 0.25 and 0.75 s fall between rows, 5: every event at a row) and at the
    compiled loop's chunk boundary (base step 1 ms: the event of 1 s is base step CHUNK = 1000): the Python
    loop's rows and records, and two rows (before and after) at every recorded event."""
    def make():
        s = SystemStructure(name="events", start_time=0.0, stop_time=stop, base_step=base_step)
        s.add_component("M", fmus["stairs"])
        s.add_component("B", fmus["ball"])
        s.add_component("G", fmus["gain"])
        s.connect("B.h", "G.u")
        return s
    assert plan.CHUNK == 1000
    py, nat = both(make, tolerance=1e-10, record=["M.x", "M.y", "B.h", "G.y"], record_every=record_every)
    assert_same(py, nat)
    t = nat.time
    events = np.arange(0.25, stop + 1e-9, 0.25)
    recorded = [e for e in events if abs(e / (base_step * record_every) - round(e / (base_step * record_every))) < 1e-9]
    at = np.flatnonzero(np.diff(t) == 0.0)
    assert np.allclose(t[at], recorded, rtol=0, atol=1e-12)
    assert np.array_equal(nat["M.y"][at + 1] - nat["M.y"][at], np.ones(len(at)))


def test_termination_by_an_me_component_in_the_compiled_loop(c_me_fmus, c_fmus):
    """stair_me asks to terminate at its event of t = 9 s: the run ends there, as in Python."""
    def make():
        s = SystemStructure(name="stair", start_time=0.0, stop_time=12.0, base_step=0.1)
        s.add_component("M", c_me_fmus["stair_me"])
        s.add_component("G", c_fmus["gain"])
        s.connect("M.x", "G.u")
        return s
    py, nat = both(make, tolerance=1e-10)
    assert_same(py, nat)
    assert nat.status == "terminated" and nat.info["terminated_by"] == "M"
    assert nat.end_time == pytest.approx(9.0, abs=1e-9)


def test_an_error_inside_the_me_step_is_the_python_loops(c_me_fmus, c_fmus, monkeypatch):
    """fmi2GetDerivatives of F failing from t = 0.5 s on, inside CVODE's right-hand side (CVODE may look
    ahead of the step it is in): the same error and rows. The FMU's function is wrapped, so the C
    callbacks call the failing one as the Python ones do."""
    from cosim.fmi import me_integrator
    init = me_integrator.Integrator.__init__
    keep = []

    def failing(self, fmi, raw, *args, **kwargs):
        comp, functions = raw
        if args[7] == "F":                                  # the component's name
            functions, now = dict(functions), [0.0]
            real_time, real_dx = functions["fmi2SetTime"], functions["fmi2GetDerivatives"]

            def set_time(c, t):
                now[0] = t
                return real_time(c, t)

            def get_dx(c, dx, n):
                return 3 if now[0] >= 0.5 else real_dx(c, dx, n)       # fmi2Error
            functions["fmi2SetTime"] = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double)(set_time)
            functions["fmi2GetDerivatives"] = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p,
                                                               ctypes.POINTER(ctypes.c_double), ctypes.c_size_t)(get_dx)
            keep.append(functions)
        init(self, fmi, (comp, functions), *args, **kwargs)
    monkeypatch.setattr(me_integrator.Integrator, "__init__", failing)
    out = []
    for native in (False, True):
        r = run(chain({"harmonic": c_me_fmus["harmonic"], "feedthrough": c_me_fmus["feedthrough"],
                       "gain": c_fmus["gain"], "gain2": c_fmus["gain"]}, stop=1.0),
                tolerance=1e-8, native=native, raise_errors=False, record=RECORD)
        assert r.info["engine"] == ("native" if native else "python")
        out.append(r)
    py, nat = out
    assert py.status == nat.status == "failed" and str(nat.error) == str(py.error)
    assert str(py.error).startswith("component 'F': fmi2GetDerivatives returned fmi2Error")
    assert py.table.data.tobytes() == nat.table.data.tobytes() and 0.4 < nat.end_time <= 0.5


def test_an_isolated_me_component_is_refused_with_the_reason(c_me_fmus, c_fmus, tmp_path, capsys):
    """What the compiled loop cannot run: an ME component in a worker process. --engine native fails
    with the reason; auto runs Python and says why (run.json's engine_note)."""
    def make():
        return chain({"harmonic": c_me_fmus["harmonic"], "feedthrough": c_me_fmus["feedthrough"],
                      "gain": c_fmus["gain"], "gain2": c_fmus["gain"]}, stop=0.05)
    why = "component 'F' is a Model Exchange FMU in its own worker process (isolated)"
    with pytest.raises(NativeEngineError, match=rf"cannot run this system: {why.replace('(', '[(]').replace(')', '[)]')}"):
        Execution(make(), native=True, isolate=["F"]).run()
    auto = run(make(), isolate=["F"])
    assert auto.info["engine"] == "python" and auto.info["engine_note"].startswith(why)
    make().write_ssd(tmp_path / "sys")
    assert main(["run", str(tmp_path / "sys"), "--isolate", "F", "--engine", "native", "--output",
                 str(tmp_path / "out"), "--quiet", "--no-progress"]) != 0
    assert why in capsys.readouterr().err


@pytest.mark.parametrize("fmus", [2], indirect=True)
def test_a_failing_free_state_at_the_end_is_raised_as_in_the_python_loop(fmus, monkeypatch):
    """VariableStep.finish frees the saved states: a CosimError of an ME component's free_state is dropped
    (the slave failed; it is freed next), any other exception is raised after every state is freed, in the
    compiled loop (Loop.free_states) as in the Python loop."""
    from cosim.algorithm.variable_step import VariableStep
    from cosim.errors import CosimError
    from cosim.fmi.slave import FMUSlave
    finishing, free, finish = [], FMUSlave.free_state, VariableStep.finish

    def at_finish(self):
        finishing.append(True)
        return finish(self)

    def failing(kind):
        def free_state(self, state):
            free(self, state)
            if finishing and self.capabilities.interface == "ModelExchange":
                raise kind(f"{self.name}: free_state failed")
        return free_state
    monkeypatch.setattr(VariableStep, "finish", at_finish)
    options = dict(tolerance=1e-8, algorithm="variable", feedthrough="refresh",
                   algorithm_options={"step_tolerance": 1e-4}, record=RECORD)
    raised = []
    for native in (False, True):
        finishing.clear()
        monkeypatch.setattr(FMUSlave, "free_state", failing(CosimError))
        assert run(chain(fmus, stop=0.5), native=native, **options).status == "completed"
        finishing.clear()
        monkeypatch.setattr(FMUSlave, "free_state", failing(TypeError))
        with pytest.raises(Exception, match="free_state failed") as e:
            run(chain(fmus, stop=0.5), native=native, **options)
        raised.append((type(e.value), str(e.value), type(e.value.__cause__ or e.value.__context__)))
    assert raised[0] == raised[1]
