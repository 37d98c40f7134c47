"""The run's record (cosim.run_state, issue 27): an observer made by the checklist "Add an observer"
reads the run from ``event.record`` only (the published values by their index, the components, the
time grid, the status), the FMI call in progress is data (the exit report's source), and the
variable-step master is called at its own points only, not at every base step."""
import numpy as np
import pytest

import cosim
from cfmu_build import chain_system, oscillator_system
from cosim.algorithm.variable_step import VariableStep
from cosim.lifecycle import call_in_progress
from cosim.observer import Observer
from cosim.run_state import RunRecord


class _Ramp(Observer):
    """Reads A.x (integrator x0 = 1, u = 1: x = 1 + t) at every point, from the record alone."""

    def __init__(self):
        self.seen, self.calls, self.end = [], [], None

    def notify(self, event):
        rec = event.record
        assert isinstance(rec, RunRecord)
        if event.kind == "prepared":
            assert [c.name for c in rec.components] == ["A", "G", "B", "H"]
            assert rec.component("G").multiple == 2 and rec.component("A").description.model_name
        elif event.kind == "step":
            self.seen.append((event.time, rec.time, rec.step, float(rec.published.value("A", "x"))))
            if event.step == 10:
                self.calls.append(call_in_progress(rec))
        elif event.kind == "finished":
            self.end = (rec.status, rec.step, rec.time, rec.steps)


def test_an_observer_reads_the_run_from_its_record(c_fmus):
    seen = _Ramp()
    result = cosim.run(chain_system(c_fmus), observers=[seen], native=False)
    assert result.status == "completed"
    t, rec_t, k, x = (np.array(v) for v in zip(*seen.seen))
    assert np.array_equal(t, rec_t) and list(k) == list(range(1, 51))
    assert np.allclose(t, k * 1e-3, rtol=0, atol=1e-15) and np.allclose(x, 1.0 + t, rtol=0, atol=1e-12)
    assert seen.end == ("completed", 50, pytest.approx(0.05), 50)
    # the call in progress, kept as data: the last FMI call of base step 10 was a read of outputs
    (component, call, step), = seen.calls
    assert component in ("A", "G", "B", "H") and call == "fmi2Get* (its outputs)" and step == 10


class _Counting(VariableStep):
    """The variable-step master, counting the execution's calls of do_step."""

    calls = 0

    def do_step(self, k):
        _Counting.calls += 1
        return super().do_step(k)


def test_the_variable_step_master_is_called_at_its_points_only(c_fmus):
    _Counting.calls = 0
    system = oscillator_system(c_fmus, base_step=1e-5, stop_time=1.0)          # 100000 base steps
    result = cosim.run(system, algorithm=_Counting, algorithm_options={"step_tolerance": 1e-3},
                       record=["M1.x"])
    rows = len(result.time)
    assert result.status == "completed" and result.steps == 100_000
    assert _Counting.calls == rows - 1 < 1000        # one call per accepted point, none per base step
    assert np.all(np.diff(result.time) > 0) and result.time[-1] == pytest.approx(1.0)
