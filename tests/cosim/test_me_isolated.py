"""Model Exchange components in their own worker process (``--isolate``, cosim.fmi.worker.IsolatedMESlave):
the worker hosts the Model Exchange FMUSlave and its CVODE solver, and the run is the in-process run bit for bit
(float64 result arrays, solver statistics, event log); the FMU state rolls back through the worker;
a crash in the FMU's code is reported as for a Co-Simulation FMU, and the results written so far
survive."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import cfmu_me_build
from cfmu_me_build import bounce_times
from cosim import read_timeseries
from cosim.execution import Execution
from cosim.fmi.slave import FMUSlave
from cosim.ssp.system_model import SystemStructure
from cosim.fmi.worker import IsolatedMESlave, WorkerCrashError, WorkerTimeoutError

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixture


def lone(fmu, stop, step, **kwargs):
    s = SystemStructure(name="one", start_time=0.0, stop_time=stop, base_step=step)
    s.add_component("M", fmu)
    ex = Execution(s, **kwargs)
    return ex, ex.run()


@pytest.mark.parametrize("name,stop,record", [
    ("bouncing_ball", 3.6, ["M.h", "M.v", "M.bounces"]),
    ("harmonic", 2.0, ["M.x", "M.v", "M.amplitude"]),
    ("staircase", 1.0, ["M.x", "M.y", "M.steps"]),
])
def test_isolated_run_equals_the_in_process_run_bit_for_bit(c_me_fmus, tmp_path, name, stop, record):
    fmu = c_me_fmus[name]
    ex_a, a = lone(fmu, stop, 0.01, tolerance=1e-10, record=record, output_dir=tmp_path / "in")
    ex_b, b = lone(fmu, stop, 0.01, tolerance=1e-10, record=record, output_dir=tmp_path / "iso", isolate="M")
    assert isinstance(ex_a.slaves[0], FMUSlave) and ex_a.slaves[0].capabilities.interface == "ModelExchange" and isinstance(ex_b.slaves[0], IsolatedMESlave)
    assert b.status == "completed" and a.table.data.dtype == b.table.data.dtype == np.float64
    assert np.array_equal(a.table.data, b.table.data)
    rec_a = json.loads((tmp_path / "in" / "run.json").read_text())
    rec_b = json.loads((tmp_path / "iso" / "run.json").read_text())
    assert rec_b["isolated"] == {"M": 60.0} and rec_b["interfaces"] == {"M": "ModelExchange"}
    me_a, me_b = rec_a["model_exchange"]["M"], rec_b["model_exchange"]["M"]
    assert me_b == me_a                       # solver, tolerances, max step, statistics, event log
    assert me_b["statistics"]["rhs_evaluations"] > 0 and me_b["max_step"] == pytest.approx(stop / 50)
    if name == "bouncing_ball":
        bounces = np.array([e["time"] for e in me_b["event_log"]])
        assert len(bounces) == 10 and np.max(np.abs(bounces - bounce_times(10))) < 1e-8
    assert np.array_equal(read_timeseries(tmp_path / "iso").data, read_timeseries(tmp_path / "in").data)


def test_tolerance_and_max_step_reach_the_isolated_solver(c_me_fmus):
    """The run's --tolerance goes to the worker's Model Exchange FMUSlave (setup_experiment), and its default
    maximum step is the in-process one (a fiftieth of the run)."""
    ex, _ = lone(c_me_fmus["harmonic"], 1.0, 0.01, tolerance=1e-7, isolate="M")
    rec = ex.slaves[0].record()
    assert rec["relative_tolerance"] == 1e-7 and rec["max_step"] == 1.0 / 50


def _started(cls, fmu, **kwargs):
    slave = cls("M", fmu, **kwargs)
    slave.instantiate()
    slave.setup_experiment(0.0, 1.0, tolerance=1e-10)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.bind({}, {})
    return slave


def _roll_back(slave):
    """Steps to 0.4 s, saves, steps over the first bounce (T1 = 0.4515 s) twice, restores, steps
    again: the values after each pass, the event logs."""
    vrs = [slave.description.variable(n).vr for n in ("h", "v")]
    for k in range(4):
        assert slave.do_step(0.1 * k, 0.1)
    saved = slave.get_state()
    assert slave.do_step(0.4, 0.1) and slave.do_step(0.5, 0.1)
    first = slave.get_values("Real", vrs) + slave.get_values("Integer", [0])
    log1 = slave.record()["event_log"]
    slave.set_state(saved)
    restored = slave.get_values("Real", vrs) + slave.get_values("Integer", [0])
    log_restored = slave.record()["event_log"]
    assert slave.do_step(0.4, 0.1) and slave.do_step(0.5, 0.1)
    second = slave.get_values("Real", vrs) + slave.get_values("Integer", [0])
    slave.free_state(saved)
    out = (first, log1, restored, log_restored, second, slave.record())
    slave.terminate()
    slave.free()
    return out


def test_state_rolls_back_through_the_worker_as_in_process(c_me_fmus):
    fmu = c_me_fmus["bouncing_ball"]
    iso = _roll_back(_started(IsolatedMESlave, fmu, timeout=20))
    local = _roll_back(_started(FMUSlave, fmu, interface="ModelExchange"))
    first, log1, restored, log_restored, second, rec = iso
    assert restored == pytest.approx([1.0 - 0.5 * 9.81 * 0.4 ** 2, -9.81 * 0.4, 0], rel=1e-8)
    assert log_restored == [] and len(log1) == 1 and abs(log1[0]["time"] - bounce_times(1)[0]) < 1e-8
    assert first[2] == second[2] == 1 and second == pytest.approx(first, rel=1e-8, abs=1e-9)
    assert iso == local                   # every value, log and the statistics: bit-identical
    assert rec["statistics"]["resets"] >= 2          # the bounce twice, the restore


def test_variable_step_algorithm_rolls_an_isolated_me_component_back(c_fmus, c_me_fmus):
    """The variable-step master restores every component's state for each step's second pass and
    after a rejected step: the ME feedthrough F between the two CS oscillator masses (M1.x -> F.u,
    F.y = F.u -> M2.x_in) integrates F.x = int F.u through all of it. With all three components in
    worker processes the rows, the step schedule and F's solver record are the in-process ones."""
    s = SystemStructure(name="masses", start_time=0.0, stop_time=4.0, base_step=0.001)
    s.add_component("M1", c_fmus["oscillator"], parameters={"m": 1.0, "k": 1.0, "kc": 1.0, "x0": 1.0})
    s.add_component("M2", c_fmus["oscillator"], parameters={"m": 1.5, "k": 2.0, "kc": 1.0})
    s.add_component("F", c_me_fmus["feedthrough"], parameters={"k": 1.0})
    s.connect("M1.x", "F.u")
    s.connect("F.y", "M2.x_in")
    s.connect("M2.x", "M1.x_in")
    kw = dict(tolerance=1e-10, record=["M1.x", "M2.x", "F.y", "F.x"], algorithm="variable",
              algorithm_options={"step_tolerance": 1e-4}, feedthrough="refresh")
    ex_a = Execution(s, **kw)
    a = ex_a.run()
    ex_b = Execution(s, isolate="all", **kw)
    b = ex_b.run()
    assert isinstance(ex_b.slaves[2], IsolatedMESlave)
    assert b.status == "completed" and np.array_equal(a.table.data, b.table.data)
    stats = ex_b.algorithm.statistics()
    assert stats == ex_a.algorithm.statistics() and stats["rejected_steps"] >= 1
    assert ex_b.slaves[2].record() == ex_a.slaves[2].record()
    # F.x integrates the input it was given over the accepted steps (held over each: a left sum)
    t, u = b.time, b["M1.x"]
    assert np.allclose(b["F.x"], np.concatenate([[0.0], np.cumsum(np.diff(t) * u[:-1])]), rtol=0, atol=1e-8)


def _ball_with(tmp_path_factory, name: str, statement: str):
    """The bouncing ball, rebuilt with ``statement`` in its second bounce (T2 = 1.1741 s), i.e. in
    the event iteration of fmi2NewDiscreteStates."""
    src = tmp_path_factory.mktemp(name) / "bouncing_ball"
    shutil.copytree(cfmu_me_build.sources()["bouncing_ball"], src)
    code = (src / "bouncing_ball.c").read_text()
    code = code.replace("    c->d.BOUNCES += 1;\n", f"    c->d.BOUNCES += 1;\n    if (c->d.BOUNCES == 2) {statement}\n")
    code = code.replace('#include "cfmu_me.h"\n',
                        '#include "cfmu_me.h"\n#include <stdint.h>\nstatic volatile uintptr_t crash_address = 0;\n'
                        'static volatile int forever = 1;\n')
    (src / "bouncing_ball.c").write_text(code)
    return cfmu_me_build.compile_fmu(src, src.parent / f"{name}.fmu", cfmu_me_build.ME_HEADER,
                                     cfmu_me_build.platform_dir()[0])


@pytest.fixture(scope="module")
def crashing_ball(c_me_fmus, tmp_path_factory):
    return _ball_with(tmp_path_factory, "crashing_ball", "*(volatile int *)crash_address = 42;")


@pytest.fixture(scope="module")
def hanging_ball(c_me_fmus, tmp_path_factory):
    return _ball_with(tmp_path_factory, "hanging_ball", "while (forever) {}")


def test_a_crash_in_the_isolated_me_fmu_is_reported_like_a_co_simulation_one(crashing_ball, tmp_path):
    with pytest.raises(WorkerCrashError) as info:
        lone(crashing_ball, 2.0, 0.01, tolerance=1e-10, isolate="M", output_dir=tmp_path,
             record=["M.h", "M.bounces"])
    e = info.value
    assert str(e).startswith("component 'M': the FMU's worker process died of SIGSEGV (a crash in the FMU's "
                             "code) during fmi2DoStep at t = 1.17 s (step from t = 1.17 s by h = 0.01 s)")
    assert (e.component, e.function, e.time, e.status) == ("M", "fmi2DoStep", pytest.approx(1.17), 4)
    table = read_timeseries(tmp_path)                     # the rows up to the step that crashed
    assert table.time[-1] == pytest.approx(1.17) and len(table) == 118
    assert list(np.unique(table["M.bounces"])) == [0.0, 1.0]
    info_json = json.loads((tmp_path / "run.json").read_text())
    assert info_json["status"] == "failed" and info_json["error"]["component"] == "M"
    assert info_json["error"]["type"] == "WorkerCrashError"
    me = info_json["model_exchange"]["M"]
    assert me["statistics"] is None and me["event_log"] is None and "worker process died of SIGSEGV" in me["lost"]


def test_a_hang_in_the_isolated_me_fmu_times_out(hanging_ball, tmp_path):
    with pytest.raises(WorkerTimeoutError) as info:
        lone(hanging_ball, 2.0, 0.01, tolerance=1e-10, isolate="M", step_timeout=1.0, output_dir=tmp_path,
             record=["M.h"])
    assert str(info.value).startswith("component 'M': fmi2DoStep did not return within 1 s at t = 1.17 s "
                                      "(step from t = 1.17 s by h = 0.01 s); the FMU's worker process was killed")
    assert len(read_timeseries(tmp_path)) == 118
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "failed"
