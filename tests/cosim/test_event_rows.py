"""Two rows at an event at a communication point (cosim.observer.event_rows): the values before the
event (its left limits) and after it, in memory, the CSV and the Parquet file; no extra row where no
event hits a communication point. The staircase C ME FMU (time events at t = k T, y = k dy jumps
there, x = integral of y is continuous) gives the analytic values on both sides.

The master's call of :meth:`EventRows.observe` before each observed point's ``step`` event is
emulated here by a first observer (:class:`EventRowsExecution`) as long as cosim.execution does not
make it itself (``Execution.event_rows``)."""
from __future__ import annotations

import numpy as np
import pytest

import cfmu_me_build
from cfmu_me_build import staircase_exact
from cosim import read_timeseries
from cosim.execution import Execution
from cosim.observer.base import Observer, RunEvent
from cosim.observer.event_rows import event_rows_for
from cosim.ssp.system_model import SystemStructure

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixture

RECORD = ["M.x", "M.y", "M.steps"]


class _EventRowsCall(Observer):
    """The test double of the master's call: first among the observers, it calls EventRows before
    the others get a point's ``step`` event."""

    def notify(self, event: RunEvent) -> None:
        ex = event.execution
        if event.kind == "prepared":
            self.rows = event_rows_for(ex)
            self.others = [o for o in ex.observers if o.every_step and o is not self]
        elif event.kind == "step" and self.rows is not None:
            self.rows.observe(event, self.others)


class EventRowsExecution(Execution):
    def _observers(self, *args):
        return [_EventRowsCall()] + super()._observers(*args)


def execution(system, **kwargs) -> Execution:
    """An Execution whose master calls EventRows (its own call once it has one, else the double)."""
    master_calls_it = hasattr(Execution(system), "event_rows")
    return (Execution if master_calls_it else EventRowsExecution)(system, **kwargs)


def staircase(fmu, stop, step, **kwargs):
    s = SystemStructure(name="stairs", start_time=0.0, stop_time=stop, base_step=step)
    s.add_component("M", fmu)
    ex = execution(s, tolerance=1e-10, record=RECORD, **kwargs)
    return ex, ex.run()


def check_stairs(table, n_points, events):
    """``events`` [s] at communication points: each has a row before (k - 1 steps) and after (k);
    every other row is the analytic staircase."""
    t = table.time
    assert len(t) == n_points + len(events) and np.all(np.diff(t) >= 0.0)
    twice = t[1:][np.diff(t) == 0.0]
    assert np.allclose(twice, events, rtol=0, atol=1e-12)
    at = np.flatnonzero(np.diff(t) == 0.0)
    k = np.round(t[at] / 0.25)
    assert np.array_equal(table["M.y"][at], k - 1) and np.array_equal(table["M.y"][at + 1], k)
    assert np.array_equal(table["M.steps"][at], k - 1) and np.array_equal(table["M.steps"][at + 1], k)
    x_event = 0.25 * k * (k - 1) / 2                    # x(k T) = dy T k (k - 1) / 2, continuous
    assert np.allclose(table["M.x"][at], x_event, rtol=1e-9) and np.array_equal(table["M.x"][at],
                                                                                 table["M.x"][at + 1])
    single = np.ones(len(t), dtype=bool)
    single[at] = False                                  # the rows before an event
    y, x = staircase_exact(t[single])
    assert np.array_equal(table["M.y"][single], y) and np.allclose(table["M.x"][single], x, rtol=1e-9, atol=1e-12)


def test_time_events_at_communication_points_give_a_row_before_and_after(c_me_fmus, tmp_path):
    ex, result = staircase(c_me_fmus["staircase"], 1.0, 0.05, output_dir=tmp_path)
    events = [0.25, 0.5, 0.75, 1.0]                   # the last one at the stop time
    check_stairs(result.table, 21, events)
    for f in ("timeseries.csv", "timeseries.parquet"):  # the files hold the same rows
        on_disk = read_timeseries(tmp_path / f)
        assert on_disk.columns == result.table.columns and np.array_equal(on_disk.data, result.table.data), f
    assert ex.info()["rows"] == 25


def test_no_extra_row_where_no_event_hits_a_communication_point(c_me_fmus):
    """Events at 0.25, 0.5, 0.75 s, points every 0.07 s: one row per point, and the very rows of a
    run without the call (the same float64 values)."""
    ex, result = staircase(c_me_fmus["staircase"], 0.98, 0.07)
    assert len(result.time) == 15 and np.all(np.diff(result.time) > 0.0)
    s = SystemStructure(name="stairs", start_time=0.0, stop_time=0.98, base_step=0.07)
    s.add_component("M", c_me_fmus["staircase"])
    plain = Execution(s, tolerance=1e-10, record=RECORD).run()
    assert np.array_equal(result.table.data, plain.table.data)
    assert [e["time"] for e in ex.slaves[0].record()["event_log"]] == pytest.approx([0.25, 0.5, 0.75], abs=1e-12)


def test_state_events_off_the_grid_add_no_row(c_me_fmus):
    s = SystemStructure(name="ball", start_time=0.0, stop_time=3.6, base_step=0.01)
    s.add_component("M", c_me_fmus["bouncing_ball"])
    ex = execution(s, tolerance=1e-10, record=["M.h", "M.v"])
    result = ex.run()
    assert len(result.time) == 361 and len(ex.slaves[0].record()["event_log"]) == 10


def test_event_rows_through_the_worker_process(c_me_fmus):
    _, local = staircase(c_me_fmus["staircase"], 1.0, 0.05)
    _, isolated = staircase(c_me_fmus["staircase"], 1.0, 0.05, isolate="M")
    check_stairs(isolated.table, 21, [0.25, 0.5, 0.75, 1.0])
    assert np.array_equal(local.table.data, isolated.table.data)


def test_variable_step_rows_at_an_event_share_the_step_size(c_me_fmus):
    """The variable-step master on a base step of 0.125 s (its steps here: one base step): the two
    rows of an event carry the step that ended there."""
    _, result = staircase(c_me_fmus["staircase"], 1.0, 0.125, algorithm="variable",
                          algorithm_options={"max_step": 0.25})
    check_stairs(result.table, 9, [0.25, 0.5, 0.75, 1.0])
    assert list(result["step_size"]) == [0.0] + [0.125] * 12


def test_no_event_rows_without_a_model_exchange_component(c_fmus):
    s = SystemStructure(name="cs", start_time=0.0, stop_time=0.01, base_step=0.001)
    s.add_component("A", c_fmus["integrator"])
    ex = Execution(s)
    ex.prepare()
    try:
        assert event_rows_for(ex) is None
    finally:
        ex.run()
