"""Model Exchange FMUs as components of a co-simulation (cosim.fmi.me_integration): the hand-written C ME
FMUs (tests/cfmus_me/) integrated by the master, against their analytic solutions and against
FMPy's own ME simulation at rtol 1e-10 (|a - b| <= 1e-6 max(|b|, nominal) on the output grid,
samples within 1e-6 s of an event left out, event times compared on their own)."""
from __future__ import annotations

import numpy as np
import pytest

import cfmu_me_build
from cfmu_me_build import (away_from_events, bounce_times, close, event_times, fmpy_me, harmonic_exact,
                           staircase_exact)
from cosim.execution import Execution
from cosim.fmi.slave import FMUSlave
from cosim.ssp.system_model import SystemStructure

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixture


def lone(fmu, stop, step, **kwargs):
    """A one-component system of ``fmu`` (component ``M``) and its Execution, run."""
    s = SystemStructure(name="one", start_time=0.0, stop_time=stop, base_step=step)
    s.add_component("M", fmu)
    ex = Execution(s, **kwargs)
    return ex, ex.run()


def event_log_times(ex, kind=None):
    rec = ex.slaves[0].record()
    return np.array([e["time"] for e in rec["event_log"] if kind is None or e["kind"] == kind])


def against_fmpy(result, ref, names, nominal=1.0):
    """Our grid values against FMPy's at the same times (FMPy's event samples left out)."""
    events = event_times(ref)
    t_ref = ref["time"]
    single = np.ones(len(t_ref), dtype=bool)
    single[1:] &= np.diff(t_ref) != 0.0
    single[:-1] &= np.diff(t_ref) != 0.0
    t = result.time
    keep = away_from_events(t, events)
    idx = np.searchsorted(t_ref[single], t[keep])
    assert np.allclose(t_ref[single][idx], t[keep], rtol=0, atol=1e-12)
    for n in names:
        assert close(result[f"M.{n}"][keep], ref[n][single][idx], nominal=nominal), n


def test_bouncing_ball_bounce_times_and_fmpy(c_me_fmus):
    fmu = c_me_fmus["bouncing_ball"]
    ex, result = lone(fmu, 3.6, 0.01, tolerance=1e-10, record=["M.h", "M.v", "M.bounces"])
    assert result.status == "completed"
    bounces = event_log_times(ex, "state")
    assert len(bounces) == 10
    assert np.max(np.abs(bounces - bounce_times(10))) < 1e-8
    assert {e["indicators"][0] for e in ex.slaves[0].record()["event_log"]} == {0}
    ref = fmpy_me(fmu, 1e-10, stop_time=3.6, output_interval=0.01)
    assert np.max(np.abs(bounces - event_times(ref))) < 1e-8
    against_fmpy(result, ref, ["h", "v", "bounces"])
    stats = ex.slaves[0].record()["statistics"]
    assert stats["events"]["state"] == 10 and stats["resets"] == 10 and stats["rhs_evaluations"] > 0


def test_staircase_time_events(c_me_fmus):
    fmu = c_me_fmus["staircase"]
    ex, result = lone(fmu, 2.0, 0.01, tolerance=1e-10, record=["M.y", "M.x", "M.steps"])
    steps = event_log_times(ex, "time")
    assert np.max(np.abs(steps - 0.25 * np.arange(1, 9))) < 1e-12
    keep = away_from_events(result.time, steps)
    y, x = staircase_exact(result.time[keep])
    assert np.array_equal(result["M.y"][keep], y) and close(result["M.x"][keep], x)
    against_fmpy(result, fmpy_me(fmu, 1e-10, stop_time=2.0, output_interval=0.01), ["y", "x", "steps"])


def test_harmonic_amplitude_at_rtol_1e_8_and_fmpy(c_me_fmus):
    fmu = c_me_fmus["harmonic"]
    ex, result = lone(fmu, 10.0, 0.01, tolerance=1e-8, record=["M.x", "M.v", "M.amplitude"])
    x, v, amplitude = harmonic_exact(result.time)
    assert np.max(np.abs(result["M.amplitude"] - amplitude)) < 1e-6
    assert ex.slaves[0].record()["relative_tolerance"] == 1e-8
    _, fine = lone(fmu, 10.0, 0.01, tolerance=1e-10, record=["M.x", "M.v"])
    against_fmpy(fine, fmpy_me(fmu, 1e-10, stop_time=10.0, output_interval=0.01), ["x", "v"])


def test_feedthrough_alone_against_fmpy(c_me_fmus):
    fmu = c_me_fmus["feedthrough"]
    _, result = lone(fmu, 2.0, 0.01, tolerance=1e-10, record=["M.x", "M.y"], parameters={"M.u": 1.5})
    assert close(result["M.x"], 1.5 * result.time) and np.all(result["M.y"] == 3.0)
    ref = fmpy_me(fmu, 1e-10, stop_time=2.0, output_interval=0.01, start_values={"u": 1.5})
    against_fmpy(result, ref, ["x", "y"])


def _loop_system(c_fmus, c_me_fmus):
    """ME feedthrough F (y = 2 u, x' = u) and CS gain G (y = 2 u) in an algebraic loop:
    G.u = F.y, F.u = 1 - 0.125 G.y, so F.u = 1 - 0.5 F.u: F.u = 2/3, F.y = 4/3, G.y = 8/3."""
    s = SystemStructure(name="loop", start_time=0.0, stop_time=1.0, base_step=0.01)
    s.add_component("F", c_me_fmus["feedthrough"])
    s.add_component("G", c_fmus["gain"])
    s.connect("F.y", "G.u")
    s.connect("G.y", "F.u", factor=-0.125, offset=1.0)
    return s


def test_feedthrough_me_in_an_algebraic_loop_with_a_cs_gain(c_fmus, c_me_fmus):
    ex = Execution(_loop_system(c_fmus, c_me_fmus), tolerance=1e-10, record=["F.y", "F.x", "G.y"])
    result = ex.run()
    assert ex.slaves[0].capabilities.interface == "ModelExchange" and ex.slaves[1].capabilities.interface == "CoSimulation"
    assert ex.init_iterations > 2
    assert result["F.y"] == pytest.approx(np.full(len(result.time), 4 / 3), rel=1e-6)
    assert result["G.y"] == pytest.approx(np.full(len(result.time), 8 / 3), rel=1e-6)
    assert close(result["F.x"], 2 / 3 * result.time)


def test_feedthrough_refresh_reaches_the_me_component(c_fmus, c_me_fmus):
    """H (ME, x = cos 2t) -> G (CS, y = 2 u) -> F (ME, y = 2 u) -> K (CS gain): with the refresh,
    F.y = 4 H.x at every communication point (the refresh reaches the outputs that feed a
    connection); F.x integrates F.u held over each step (a left Riemann sum)."""
    h = 0.01
    s = SystemStructure(name="chain", start_time=0.0, stop_time=1.0, base_step=h)
    s.add_component("H", c_me_fmus["harmonic"])
    s.add_component("G", c_fmus["gain"])
    s.add_component("F", c_me_fmus["feedthrough"])
    s.connect("H.x", "G.u")
    s.add_component("K", c_fmus["gain"])
    s.connect("G.y", "F.u")
    s.connect("F.y", "K.u")
    ex = Execution(s, tolerance=1e-10, feedthrough="refresh", record=["H.x", "F.y", "F.x"])
    result = ex.run()
    t = result.time
    assert close(result["F.y"], 4.0 * np.cos(2.0 * t))
    u = 2.0 * np.cos(2.0 * t)
    assert close(result["F.x"], np.concatenate([[0.0], np.cumsum(h * u[:-1])]))


def test_both_interfaces_runs_as_co_simulation_by_default(c_fmus, c_me_fmus):
    from cosim.fmi.fmu_description import describe_fmu
    d = describe_fmu(c_me_fmus["harmonic"])
    assert (d.interface, list(d.interfaces), d.me.states) == ("ModelExchange", ["ModelExchange"], ("x", "v"))
    g = describe_fmu(c_fmus["gain"])
    assert (g.interface, list(g.interfaces), g.me) == ("CoSimulation", ["CoSimulation"], None)


def test_state_roll_back_repeats_the_step_and_the_event_log(c_me_fmus):
    """Save at 0.4 s, before the first bounce (T1 = 0.4515 s), step over it, restore, step again:
    the same states and event log as the first pass (to the solver's tolerance)."""
    slave = FMUSlave("M", c_me_fmus["bouncing_ball"], interface="ModelExchange")
    slave.instantiate()
    slave.setup_experiment(0.0, 1.0, tolerance=1e-10)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.bind({}, {})
    vrs = [slave.description.variable(n).vr for n in ("h", "v")]
    for k in range(4):
        assert slave.do_step(0.1 * k, 0.1)
    saved = slave.get_state()
    assert slave.get_values("Real", vrs) == pytest.approx([1.0 - 0.5 * 9.81 * 0.4 ** 2, -9.81 * 0.4], rel=1e-8)
    assert slave.do_step(0.4, 0.1)
    first, log1 = slave.get_values("Real", vrs), slave.record()["event_log"]
    assert len(log1) == 1 and abs(log1[0]["time"] - bounce_times(1)[0]) < 1e-8
    assert slave.do_step(0.5, 0.1)
    slave.set_state(saved)
    assert slave.record()["event_log"] == []
    assert slave.get_values("Real", vrs) == pytest.approx([1.0 - 0.5 * 9.81 * 0.4 ** 2, -9.81 * 0.4], rel=1e-8)
    assert slave.do_step(0.4, 0.1)
    assert slave.get_values("Real", vrs) == pytest.approx(first, rel=1e-8, abs=1e-9)
    assert len(slave.record()["event_log"]) == 1 and abs(slave.record()["event_log"][0]["time"] - log1[0]["time"]) < 1e-9
    slave.free_state(saved)
    slave.terminate()
    slave.free()


def test_run_json_holds_the_solver_statistics_and_the_event_log(c_me_fmus, tmp_path):
    import json
    ex, result = lone(c_me_fmus["bouncing_ball"], 3.6, 0.01, tolerance=1e-10, output_dir=tmp_path / "out")
    rec = json.loads((tmp_path / "out" / "run.json").read_text())["model_exchange"]["M"]
    assert rec["interface"] == "ModelExchange" and rec["relative_tolerance"] == 1e-10
    assert rec["statistics"]["events"]["state"] == 10
    bounces = np.array([e["time"] for e in rec["event_log"] if e["kind"] == "state"])
    assert np.max(np.abs(bounces - bounce_times(10))) < 1e-8
