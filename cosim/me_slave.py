"""Model Exchange slaves: an FMI 2.0 ME FMU integrated by the master between communication points.

:class:`MESlave` is an :class:`cosim.slave.FMUSlave` (same loading, logging, status checks,
parameter access and array-bound inputs/outputs) whose ``do_step(t, h)`` integrates the FMU
from ``t`` to ``t + h`` [s] with CVODE (:class:`cosim.me_integrator.Integrator`) and handles
every event on the way with the FMI 2.0 event iteration (fmi2EnterEventMode, fmi2NewDiscreteStates
until no new discrete states are needed, fmi2EnterContinuousTimeMode) and a re-initialization
of the solver:

* **state events**: a sign change of an event indicator, located by CVODE's root finding;
* **time events**: the FMU's ``nextEventTime``; the solver stops there;
* **step events**: fmi2CompletedIntegratorStep asking for event mode (called after each solver
  return if the FMU says ``needsCompletedIntegratorStep``);
* **input events**: the inputs differ from those of the previous step (the master holds them
  constant over a step, so each change is a discontinuity).

``terminateSimulation`` from the FMU ends the run cleanly (``do_step`` returns False). The
relative tolerance is the one given to ``setup_experiment`` (``--tolerance``, else the FMU's
DefaultExperiment, :mod:`cosim.experiment`), else :data:`DEFAULT_TOLERANCE`; the absolute
tolerance of each state is that x its nominal. ``max_step`` [s] bounds the internal step
(default: a fiftieth of the experiment, as FMPy's ``simulate_fmu``).

The FMU state (``get_state``/``set_state``) is the FMU's (fmi2GetFMUstate: time, states, discrete
states, mode) plus the slave's own: its time, the pending time event, the inputs of the last
step and the length of the event log; restoring it re-initializes CVODE at the restored time,
so a step repeated after a roll-back restarts the solver (CVODE's history is not restored).
:meth:`record` gives the solver statistics and the event log (time [s], kind, indicators).
"""
from __future__ import annotations

import math
from ctypes import byref, c_int
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import SlaveError
from .me_integrator import SOLVER_NAME, Integrator
from .slave import FMUSlave

__all__ = ["MESlave", "MEState", "DEFAULT_TOLERANCE"]

#: relative tolerance when neither the run nor the FMU's DefaultExperiment gives one (FMPy's default)
DEFAULT_TOLERANCE = 1e-5


@dataclass
class MEState:
    """A saved state of an :class:`MESlave`: the FMU's state and the slave's own (times in s)."""

    fmu: Any
    time: float
    next_event: float | None
    inputs: np.ndarray
    n_events: int


class MESlave(FMUSlave):
    """An FMI 2.0 Model Exchange FMU in this process (see the module docstring)."""

    fmpy_class = "FMU2Model"

    def __init__(self, name: str, path, description=None, max_step: float | None = None):
        from .fmu_description import describe_fmu
        description = (description or describe_fmu(path)).for_interface("ModelExchange")
        super().__init__(name, path, description)
        me = description.me
        self._nx, self._nz = len(me.states), me.n_event_indicators
        self._completed_step = me.needs_completed_integrator_step
        self._max_step = max_step
        self._solver: Integrator | None = None
        self._t = 0.0
        self._stop: float | None = None
        self._rtol = DEFAULT_TOLERANCE
        self._next_event: float | None = None
        self._inputs = np.zeros(0)
        self._reset_due = False
        self._statistics: dict[str, int] = {}      # the solver's, kept when it is freed
        self.events: list[dict] = []
        self.event_counts = {"state": 0, "time": 0, "step": 0, "input": 0}

    # ---- FMI calls with status checks (the hot path of the callbacks)
    def _fmi(self, function: str, *args) -> None:
        st = self._f[function](self._comp, *args)
        if st:
            self._check(function, st)

    # ---- lifecycle
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        super().setup_experiment(start_time, stop_time, tolerance)
        self._t = float(start_time)
        self._stop = stop_time
        if tolerance is not None:
            self._rtol = float(tolerance)
        elif self.description.default_tolerance:
            self._rtol = float(self.description.default_tolerance)

    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode, the event iteration of the initial event mode,
        continuous-time mode, and the solver created at the start time."""
        super().exit_initialization_mode()
        if not self._event_iteration(enter=False):
            raise SlaveError(f"component '{self.name}': the FMU asked to terminate the simulation in "
                             f"its initial event iteration at t = {self._t:.9g} s", self.name)
        max_step = self._max_step
        if max_step is None:
            span = (self._stop - self._t) if self._stop is not None else math.inf
            max_step = span / 50.0 if 0.0 < span < math.inf else math.inf
        self._solver = Integrator(self._fmi, self._nx, self._nz, self._t, self._rtol, max_step)
        self._inputs = self._input_values()

    def free(self) -> None:
        if self._solver is not None:
            self._statistics = self._solver.statistics()
        self._solver = None          # CVodeFree before the instance goes
        super().free()

    # ---- events
    def _event_iteration(self, enter: bool = True) -> bool:
        """The FMI 2.0 event iteration at the current time; False if the FMU asks to terminate."""
        from fmpy.fmi2 import fmi2EventInfo
        if enter:
            self._fmi("fmi2EnterEventMode")
        info = fmi2EventInfo()
        info.newDiscreteStatesNeeded = 1
        info.terminateSimulation = 0
        while info.newDiscreteStatesNeeded and not info.terminateSimulation:
            self._fmi("fmi2NewDiscreteStates", byref(info))
        if info.terminateSimulation:
            self._state = "terminated-by-fmu"
            return False
        self._fmi("fmi2EnterContinuousTimeMode")
        self._next_event = float(info.nextEventTime) if info.nextEventTimeDefined else None
        return True

    def _event(self, t: float, kinds: list[str], roots=None) -> bool:
        """Handle an event at ``t`` [s] of the ``kinds`` found; re-initialize the solver."""
        for k in kinds:
            self.event_counts[k] += 1
        if kinds != ["input"]:
            entry = {"time": t, "kind": "+".join(kinds), "component": self.name}
            if roots is not None:
                entry["indicators"] = [int(i) for i in np.flatnonzero(roots)]
            self.events.append(entry)
        if not self._event_iteration():
            return False
        self._solver.reset(t)
        return True

    def _input_values(self) -> np.ndarray:
        bufs = [buf for *_, buf in self._writers]
        return np.concatenate([b.astype(np.float64) for b in bufs]) if bufs else np.zeros(0)

    # ---- stepping
    def do_step(self, t: float, h: float) -> bool:
        """Integrate from ``t`` to ``t + h`` [s] with all events on the way (module docstring).
        True: done; False: the FMU asked to terminate the simulation."""
        try:
            return self._integrate(float(t), float(t) + float(h))
        except SlaveError:
            raise
        except Exception as e:
            raise self._fail("fmi2DoStep", 3, detail=f"{SOLVER_NAME} failed integrating from t = {t:.9g} s "
                             f"by h = {h:.9g} s: {e}") from e

    def _integrate(self, t: float, t_end: float) -> bool:
        solver = self._solver
        eps = 1e-13 * max(1.0, abs(t_end))
        if self._reset_due or abs(t - self._t) > eps:
            self._fmi("fmi2SetTime", t)
            solver.reset(t)
            self._reset_due = False
        if self._writers:                 # an FMU without inputs has no input events to look for
            inputs = self._input_values()
            if not np.array_equal(inputs, self._inputs):
                self._inputs = inputs
                if not self._event(t, ["input"]):
                    return False
        time = t
        due_now = 0
        while True:
            te = self._next_event
            if te is not None and te <= time + eps:        # due now (at the step's start)
                due_now += 1
                if due_now > 1:
                    raise SlaveError(f"component '{self.name}': the FMU's nextEventTime {te:.17g} s is not after "
                                     f"the event it follows at t = {time:.17g} s", self.name)
                if not self._event(time, ["time"]):
                    return False
                continue
            target = te if te is not None and te < t_end - eps else t_end
            state_event, roots, time = solver.step(time, target)
            if abs(time - t_end) <= eps:
                time = t_end
            self._fmi("fmi2SetTime", time)
            kinds = []
            if state_event:
                kinds.append("state")
            if te is not None and abs(time - te) <= eps:
                kinds.insert(0, "time")
            if self._completed_step:
                enter, terminate = c_int(0), c_int(0)
                self._fmi("fmi2CompletedIntegratorStep", 1, byref(enter), byref(terminate))
                if terminate.value:
                    self._state = "terminated-by-fmu"
                    self._t = time
                    return False
                if enter.value:
                    kinds.append("step")
            if kinds and not self._event(time, kinds, roots if state_event else None):
                self._t = time
                return False
            if time >= t_end:
                break
        self._t = t_end
        return True

    # ---- FMU state
    def get_state(self) -> MEState:
        return MEState(super().get_state(), self._t, self._next_event, self._inputs.copy(), len(self.events))

    def set_state(self, state: MEState) -> None:
        super().set_state(state.fmu)
        self._t, self._next_event = state.time, state.next_event
        self._inputs = state.inputs.copy()
        del self.events[state.n_events:]
        self._reset_due = True

    def free_state(self, state: MEState) -> None:
        if state is not None:
            super().free_state(state.fmu)

    # ---- the run record
    def record(self) -> dict:
        """Solver, tolerance, statistics and the event log, for ``run.json``."""
        stats = self._solver.statistics() if self._solver is not None else self._statistics
        return {"interface": "ModelExchange", "solver": SOLVER_NAME, "relative_tolerance": self._rtol,
                "absolute_tolerance": "relative tolerance x nominal of each state",
                "statistics": {**stats, "events": dict(self.event_counts)}, "event_log": list(self.events)}

    def __repr__(self) -> str:
        return f"MESlave({self.name!r}, {self.description.path!r})"
