"""The Model Exchange strategy of a slave: an ME FMU integrated by the master between communication points.

:class:`ModelExchangeIntegration` is the machinery, one for FMI 2.0 and 3.0: its ``do_step(t, h)``
integrates the FMU from ``t`` to ``t + h`` [s] with CVODE (:class:`cosim.fmi.me_integrator.Integrator`)
and handles every event on the way with the event iteration (EnterEventMode, the version's
iteration until no discrete state needs an update, EnterContinuousTimeMode) and a
re-initialization of the solver. It drives the binding of the FMU's version
(:class:`cosim.fmi.fmi2_binding.FMI2Binding`, :class:`cosim.fmi.fmi3_binding.FMI3Binding`), which does the
loading, logging, status checks, parameter access and bound inputs/outputs; a slave
(:class:`cosim.fmi.slave.FMUSlave`) of a Model Exchange description is the two composed.

What differs between the versions is the binding's: the function names
(:class:`cosim.fmi.me_integrator.MEFunctions`), the event iteration (``event_update``:
fmi2NewDiscreteStates with fmi2EventInfo, fmi3UpdateDiscreteStates) and the reading of the bound
outputs before an event into :attr:`ModelExchangeIntegration.left` (``read_left_limits``). The events:

* **state events**: a sign change of an event indicator, located by CVODE's root finding;
* **time events**: the FMU's ``nextEventTime``; the solver stops there;
* **step events**: CompletedIntegratorStep asking for event mode (called after each solver
  return if the FMU says ``needsCompletedIntegratorStep``);
* **input events**: the inputs differ from those of the previous step (the master holds them
  constant over a step, so each change is a discontinuity).

Two ways of stepping, by whether the slave has bound inputs (connected ones):

* **with inputs** the solver stops at each step's end (``CV_NORMAL`` toward ``t + h``), where the
  inputs may change;
* **without inputs** nothing can change at a communication point, so the solver runs across
  them one internal CVODE step at a time (``CV_ONE_STEP``, never past the next time event or the
  stop time) and the FMU's states at ``t + h`` are CVODE's interpolant there (``CVodeGetDky``); a
  communication point inside an internal step costs two FMI calls (SetContinuousStates,
  SetTime) and no solver call, and CompletedIntegratorStep follows each internal step. An
  event the solver meets beyond ``t + h`` waits for the step that reaches it. The outputs agree
  with a solver stopped at every point to the solver's tolerance (the C test FMUs against FMPy's
  ME loop at rtol 1e-10: tests/cosim/test_me_slave.py).

``terminateSimulation`` from the FMU ends the run cleanly (``do_step`` returns False). The
relative tolerance is the one given to ``setup_experiment`` (``--tolerance``, else the FMU's
DefaultExperiment, :mod:`cosim.experiment`), else :data:`DEFAULT_TOLERANCE`; the absolute
tolerance of each state is that x its nominal. ``max_step`` [s] bounds the internal step
(default: a fiftieth of the experiment, as FMPy's ``simulate_fmu``).

Nothing an FMU does hangs the run (:mod:`cosim.fmi.me_limits`, set by :meth:`ModelExchangeIntegration.set_me_limits`):
the event iteration, the events of one communication step and the solver's internal steps in it
are bounded; ``nextEventTime`` is checked (+inf: no time event; NaN or a time before the event:
refused); non-finite derivatives and indicators and bad nominals are refused by the solver
(:mod:`cosim.fmi.me_integrator`); a stop signal raises :class:`cosim.lifecycle.StopSignal` between
events as in the solver's callbacks.

The FMU state (``get_state``/``set_state``) is the FMU's (GetFMUstate: time, states, discrete
states, mode) plus the slave's own: its time, the pending time event, the inputs of the last
step and the length of the event log; restoring it re-initializes CVODE at the restored time,
so a step repeated after a roll-back restarts the solver (CVODE's history is not restored).
:meth:`record` gives the solver statistics and the event log (time [s], kind, indicators).

**Left limits**: when the slave handles a state, time or step event exactly at the end of its
step (an event at a communication point), it reads its bound outputs just before the event
iteration, i.e. the values before the event (the left limits; the outputs read after ``do_step``
are those after it). :meth:`left_limits` gives them, until the next step, for the observers'
extra row at that time (:mod:`cosim.observer.event_rows`). An input event (at a step's start) has
none: the row recorded at that time already holds the values before it.
"""
from __future__ import annotations

import math
from ctypes import byref, c_void_p
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SlaveError
from ..stop import SIGNALLED, StopSignal
from .me_integrator import SOLVER_NAME, STEP_AT_ROOT, Integrator, untyped
from .me_limits import MELimits, limit_names, next_event_time
from .me_limits import record as limits_record

__all__ = ["ModelExchangeIntegration", "MEState", "DEFAULT_TOLERANCE", "lost_record"]

#: relative tolerance when neither the run nor the FMU's DefaultExperiment gives one (FMPy's default)
DEFAULT_TOLERANCE = 1e-5


@dataclass
class MEState:
    """A saved state of a Model Exchange slave (:class:`ModelExchangeIntegration`): the FMU's state
    and the slave's own (times in s)."""

    fmu: Any
    time: float
    next_event: float | None
    inputs: np.ndarray
    n_events: int


class ModelExchangeIntegration:
    """The Model Exchange strategy (module docstring) over ``binding``, the FMU's
    :class:`cosim.fmi.fmi_binding.Binding` of a Model Exchange description; ``max_step`` [s]: the
    solver's largest internal step (None: a fiftieth of the experiment)."""

    interface = "ModelExchange"

    def __init__(self, binding, max_step: float | None = None):
        self.b = binding
        self.name = binding.name
        self.description = description = binding.description
        me = description.me
        self._nx, self._nz = len(me.states), me.n_event_indicators
        self._completed_step = me.needs_completed_integrator_step
        self._max_step = max_step
        self.limits = MELimits()
        self._events_in_step = 0                # events handled in the current communication step
        self._solver: Integrator | None = None
        self._solver_max_step: float | None = None     # [s], None: unbounded
        self._t = 0.0
        self._stop: float | None = None
        self._rtol = DEFAULT_TOLERANCE
        self._next_event: float | None = None
        self._inputs = np.zeros(0)
        self._reset_due = False
        self._statistics: dict[str, int] = {}      # the solver's, kept when it is freed
        self._bound_inputs: dict = {}            # the master's input buffers (bind)
        self.events: list[dict] = []
        self.event_counts = {"state": 0, "time": 0, "step": 0, "input": 0}
        #: per kind of bound output, a buffer of its own for the values before an event (bind fills it)
        self.left: dict[str, np.ndarray] = {}
        #: [s] the end of the last step if the slave handled an event there (its left limits are kept)
        self.left_time: float | None = None
        self._free_running = False              # no inputs: the solver runs across communication points
        self._reached = 0.0                     # [s] how far the solver has integrated
        self._pending: tuple | None = None      # (time [s], kinds, root flags) of an event found ahead
        boolean = binding.me_functions.boolean
        self._enter, self._terminate = boolean(0), boolean(0)    # CompletedIntegratorStep's flags
        self._enter_ref, self._terminate_ref = byref(self._enter), byref(self._terminate)

    @property
    def last_successful_time(self) -> float | None:
        """[s] the time at which the FMU asked to terminate (None while it has not)."""
        return self._t if self.b.state == "terminated-by-fmu" else None

    def set_max_step(self, max_step: float) -> None:
        """Bound CVODE's internal step to ``max_step`` [s] (a positive number; math.inf: unbounded)."""
        try:
            h = float(max_step)
        except (TypeError, ValueError):
            h = math.nan
        if not h > 0.0:
            raise SlaveError(f"component '{self.name}': the maximum solver step {max_step!r} must be a positive "
                             f"number of seconds", self.name)
        self._max_step = h

    def set_me_limits(self, limits: MELimits) -> None:
        """The bounds of this component's work (:class:`cosim.fmi.me_limits.MELimits`; before
        ``exit_initialization_mode``)."""
        self.limits = limits

    # ---- lifecycle
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self.b.setup_experiment(start_time, stop_time, tolerance)
        self._t = float(start_time)
        self._stop = stop_time
        if tolerance is not None:
            self._rtol = float(tolerance)
        elif self.description.default_tolerance:
            self._rtol = float(self.description.default_tolerance)

    def exit_initialization_mode(self) -> None:
        """ExitInitializationMode, the event iteration of the initial event mode,
        continuous-time mode, and the solver created at the start time."""
        self.b.exit_initialization_mode()
        if not self._event_iteration(enter=False):
            raise SlaveError(f"component '{self.name}': the FMU asked to terminate the simulation in "
                             f"its initial event iteration at t = {self._t:.9g} s", self.name)
        self._next_event = next_event_time(self.name, self._next_event, self._t)
        max_step = self._max_step
        if max_step is None:
            span = (self._stop - self._t) if self._stop is not None else math.inf
            max_step = span / 50.0 if 0.0 < span < math.inf else math.inf
        self._solver_max_step = max_step if max_step < math.inf else None
        b = self.b
        names = b.me_functions
        self._solver = Integrator(b.call, (b.comp, b.f), b.check, self._nx, self._nz, self._t,
                                  self._rtol, max_step, names, self.name, self.description.me.states, self.limits)
        self._inputs = self._input_values()
        self._free_running = not self._input_buffers()
        self._reached, self._pending = self._t, None
        self._set_time = b.f[names.set_time]
        self._completed_f = untyped(b.f[names.completed_step])
        self._completed_args = (c_void_p(b.comp), names.boolean(1), self._enter_ref, self._terminate_ref)
        b.make_reads_fast()

    def free(self) -> None:
        """Keep the solver's statistics and free it (before the binding frees the instance)."""
        if self._solver is not None:
            self._statistics = self._solver.statistics()
        self._solver = None          # CVodeFree before the instance goes

    # ---- events
    def _event(self, t: float, kinds: list[str], roots=None) -> bool:
        """Handle an event at ``t`` [s] of the ``kinds`` found; re-initialize the solver. SlaveError
        past the bound of events per communication step; StopSignal after a stop signal."""
        if SIGNALLED.signum is not None:
            raise StopSignal(SIGNALLED.signum)
        self._events_in_step += 1
        if self._events_in_step > self.limits.events_per_step:
            raise SlaveError(f"component '{self.name}': more than {self.limits.events_per_step} events in one "
                             f"communication step (the last: {'+'.join(kinds)} at t = {t:.9g} s; Zeno time events "
                             f"or a chattering event indicator; {limit_names()['events_per_step']} raises the "
                             f"bound)", self.name)
        self._t = t
        for k in kinds:
            self.event_counts[k] += 1
        if kinds != ["input"]:
            entry = {"time": t, "kind": "+".join(kinds), "component": self.name}
            if roots is not None:
                entry["indicators"] = [int(i) for i in np.flatnonzero(roots)]
            self.events.append(entry)
        if not self._event_iteration():
            return False
        self._next_event = next_event_time(self.name, self._next_event, t)
        self._solver.reset(t)
        return True

    def left_limits(self, t: float) -> dict[str, np.ndarray] | None:
        """``{kind: values}`` of the bound outputs (in their bound order) just before an event the
        last step handled at its end, if that end is ``t`` [s]; None if it handled none there."""
        end = self.left_time
        if end is None or abs(end - t) > 1e-13 * max(1.0, abs(t)):
            return None
        return self.left

    def bind(self, inputs, outputs) -> None:
        """After the binding's ``bind``: the master's input buffers, and the left limits' buffers."""
        self._bound_inputs = inputs
        self.left = self.b.bind_left_limits()

    def _event_iteration(self, enter: bool = True) -> bool:
        """The version's event iteration at the current time (the binding's ``event_update``,
        bounded by the limits); False if the FMU asks to terminate."""
        terminate, next_event, _ = self.b.event_update(self._t, enter, self.limits.event_iterations)
        if terminate:
            return False
        self._next_event = next_event
        return True

    def _keep_left_limits(self, t: float) -> None:
        """Read the bound outputs before the event at the step's end ``t`` [s] into :attr:`left`."""
        self.b.read_left_limits()
        self.left_time = t

    def _input_buffers(self) -> list[np.ndarray]:
        """The master's bound input buffers (:meth:`cosim.fmi.slave.Slave.bind`; none before bind)."""
        return [buf for ids, buf in self._bound_inputs.values() if len(ids)]

    def _input_values(self) -> np.ndarray:
        """The bound inputs (:meth:`_input_buffers`) as one float64 array, to compare with the last step's."""
        bufs = self._input_buffers()
        if len(bufs) == 1 and bufs[0].dtype == np.float64:
            return bufs[0].copy()                # what the concatenation of one float64 buffer gives
        return np.concatenate([b.astype(np.float64) for b in bufs]) if bufs else np.zeros(0)

    # ---- stepping
    def do_step(self, t: float, h: float) -> bool:
        """Integrate from ``t`` to ``t + h`` [s] with all events on the way (module docstring).
        True: done; False: the FMU asked to terminate the simulation."""
        t = float(t)
        t_end = t + float(h)
        self._events_in_step = 0
        try:
            if self._free_running:
                if self._reached >= t_end and self._pending is None and not self._reset_due \
                        and (t == self._t or abs(t - self._t) <= 1e-13 * max(1.0, abs(t_end))) \
                        and (self._next_event is None or self._next_event > t_end):
                    self.left_time = None     # the common case: the solver is past t_end, nothing is due
                    return self._solution_at_end(t_end, t_end)
                return self._integrate_free(t, t_end)
            return self._integrate(t, t_end)
        except SlaveError:
            raise
        except Exception as e:
            raise self.b.fail(f"{self.b.prefix}DoStep", 3, detail=f"{SOLVER_NAME} failed integrating from "
                             f"t = {t:.9g} s by h = {h:.9g} s: {e}") from e

    def _restart_if_moved(self, t: float, eps: float) -> None:
        """Re-initialize the solver at ``t`` [s] after a restored state or a step from elsewhere (a
        step that does not start where the last one ended, by more than ``eps`` [s])."""
        if self._reset_due or abs(t - self._t) > eps:
            self.b.call(self.b.me_functions.set_time, t)
            self._solver.reset(t)
            self._reset_due = False
            self._reached, self._pending = t, None

    def _due_now(self, t: float, eps: float) -> bool:
        """Time events due at the step's start ``t`` [s]; False if the FMU asks to terminate."""
        due = 0
        while self._next_event is not None and self._next_event <= t + eps:
            due += 1
            if due > 1:
                raise SlaveError(f"component '{self.name}': the FMU's nextEventTime {self._next_event:.17g} s is "
                                 f"not after the event it follows at t = {t:.17g} s", self.name)
            if not self._event(t, ["time"]):
                self._t = t
                return False
            self._reached = t
        return True

    def _completed_integrator_step(self, time: float, kinds: list[str]) -> bool:
        """CompletedIntegratorStep at ``time`` [s] (the FMU's states set there): appends "step" to
        ``kinds`` if the FMU asks for an event; False if it asks to terminate."""
        enter, terminate = self._enter, self._terminate
        self.b.call(self.b.me_functions.completed_step, 1, self._enter_ref, self._terminate_ref)
        if terminate.value:
            self.b.state = "terminated-by-fmu"
            self._t = time
            return False
        if enter.value:
            kinds.append("step")
        return True

    def _integrate(self, t: float, t_end: float) -> bool:
        """Stop the solver at ``t_end`` [s] (an FMU with inputs: they may change there)."""
        solver = self._solver
        self.left_time = None
        eps = 1e-13 * max(1.0, abs(t_end))
        self._restart_if_moved(t, eps)
        solver.begin_step(t, t_end)
        inputs, last = self._input_values(), self._inputs
        if inputs.shape != last.shape or not (inputs == last).all():      # numpy.array_equal's test
            self._inputs = inputs
            if not self._event(t, ["input"]):
                return False
        time = t
        while True:
            if not self._due_now(time, eps):
                return False
            te = self._next_event
            target = te if te is not None and te < t_end - eps else t_end
            state_event, roots, time = solver.step(time, target)
            if abs(time - t_end) <= eps:
                time = t_end
            self.b.call(self.b.me_functions.set_time, time)
            kinds = ["state"] if state_event else []
            if te is not None and abs(time - te) <= eps:
                kinds.insert(0, "time")
            if self._completed_step and not self._completed_integrator_step(time, kinds):
                return False
            if kinds:
                if time == t_end and self.left:
                    self._keep_left_limits(time)
                if not self._event(time, kinds, roots if state_event else None):
                    self._t = time
                    return False
            if time >= t_end:
                break
        self._t = t_end
        return True

    def _integrate_free(self, t: float, t_end: float) -> bool:
        """An FMU without inputs: the solver runs across communication points, one internal step at
        a time (never past the next time event or the stop time), and the FMU's states at ``t_end``
        [s] are CVODE's interpolant; an event the solver found beyond ``t_end`` waits (``_pending``)
        for the step that reaches it. CompletedIntegratorStep comes where the solver hands the
        FMU a solution: at an event and at ``t_end`` (as in FMPy's loop, at its output points), so
        the FMU never sees a time before one it completed."""
        self.left_time = None
        eps = 1e-13 * max(1.0, abs(t_end))
        if self._reset_due or abs(t - self._t) > eps:
            self._restart_if_moved(t, eps)
        self._solver.begin_step(t, t_end)
        if self._pending is None:
            te = self._next_event
            if te is not None and te <= t + eps and not self._due_now(t, eps):
                return False
        solver = self._solver
        while True:
            pending = self._pending
            if pending is not None and pending[0] <= t_end + eps:
                self._pending = None
                time, kinds, roots = pending
                at_end = abs(time - t_end) <= eps
                if at_end:
                    time = t_end
                solver.load_states()
                self.b.call(self.b.me_functions.set_time, time)
                if self._completed_step and not self._completed_integrator_step(time, kinds):
                    return False
                if at_end and self.left:
                    self._keep_left_limits(time)
                if not self._event(time, kinds, roots):
                    self._t = time
                    return False
                self._reached = time
                if at_end:
                    break
                if not self._due_now(time, eps):
                    return False
                continue
            reached = self._reached
            if reached >= t_end - eps:
                return self._solution_at_end(t_end if reached >= t_end else reached, t_end)
            te = self._next_event
            bound = max(self._stop, t_end) if self._stop is not None else math.inf
            flag, time = solver.advance(t_end, te if te is not None and te < bound else bound)
            self._reached = time
            kinds = ["state"] if flag == STEP_AT_ROOT else []
            if te is not None and abs(time - te) <= 1e-13 * max(1.0, abs(te)):
                kinds.insert(0, "time")
            if kinds:
                self._pending = (time, kinds, solver.roots.copy() if flag == STEP_AT_ROOT else None)
        self._t = t_end
        return True

    def _solution_at_end(self, t_int: float, t_end: float) -> bool:
        """The FMU at the step's end ``t_end`` [s]: CVODE's interpolant at ``t_int`` (``t_end``, or
        the solver's time when that is within rounding of it), SetTime, and
        CompletedIntegratorStep with a step event it asks for; False if the FMU terminates."""
        self._solver.interpolate(t_int)
        st = self._set_time(self.b.comp, t_end)
        if st:
            self.b.check(self.b.me_functions.set_time, st)
        self._t = t_end
        if self._completed_step:
            st = self._completed_f(*self._completed_args)
            if st:
                self.b.check(self.b.me_functions.completed_step, st)
            if self._terminate.value:
                self.b.state = "terminated-by-fmu"
                return False
            if self._enter.value:             # a step event at t_end
                if self.left:
                    self._keep_left_limits(t_end)
                if not self._event(t_end, ["step"]):
                    return False
                self._reached, self._pending = t_end, None
        return True

    # ---- FMU state
    def get_state(self) -> MEState:
        return MEState(self.b.get_state(), self._t, self._next_event, self._inputs.copy(), len(self.events))

    def set_state(self, state: MEState) -> None:
        self.b.set_state(state.fmu)
        self._t, self._next_event = state.time, state.next_event
        self._inputs = state.inputs.copy()
        del self.events[state.n_events:]
        self._reset_due = True
        self.left_time = None

    def free_state(self, state: MEState) -> None:
        if state is not None:
            self.b.free_state(state.fmu)

    # ---- the run record
    def record(self) -> dict:
        """Solver, tolerance, statistics and the event log, for ``run.json``."""
        stats = self._solver.statistics() if self._solver is not None else self._statistics
        return {"interface": "ModelExchange", "solver": SOLVER_NAME, "relative_tolerance": self._rtol,
                "absolute_tolerance": "relative tolerance x nominal of each state",
                "max_step": self._solver_max_step, "limits": limits_record(self.limits),
                "statistics": {**stats, "events": dict(self.event_counts)}, "event_log": list(self.events)}



def lost_record(reason: str) -> dict:
    """The ``run.json`` record of an ME slave whose process died before it was asked (an isolated
    one, :class:`cosim.fmi.worker.IsolatedMESlave`): its statistics and event log are lost (``reason``)."""
    return {"interface": "ModelExchange", "solver": SOLVER_NAME, "statistics": None, "event_log": None,
            "lost": reason}
