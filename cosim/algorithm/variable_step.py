"""The variable-step master (``--algorithm variable``): Jacobi coupling with hold, the
communication step chosen from an error estimate of the coupled solution, rejected steps
repeated from the saved FMU states.

**Grid.** Communication points lie on the run's grid (the resolution of the step size): the base step,
refined as the tolerance falls below its default (``resolution``, :mod:`cosim.algorithm.step_control`;
:meth:`VariableStep.refinement`); time is an integer count ``k`` of grid steps, ``t_k = (t0_ns + k h_ns) /
1e9`` in integer nanoseconds, as for Jacobi: :class:`cosim.algorithm.grid.TimeGrid`). The execution calls
:meth:`VariableStep.do_step` at its accepted points only, each the end of the step before (one row
per accepted point; nothing is done for the base steps in between). Steps never cross the instants
of a sampled component (step multiple ``m > 1`` from its step size hint, or the DefaultExperiment step
of an FMU with ``canHandleVariableCommunicationStepSize="false"``): such a component steps over
its period at its instants only, and publishes at the end of the period.

**Error estimate (step doubling).** From the point ``T`` the system is stepped once over ``H``
and, after the states are restored, twice over ``H/2``. For every exchanged Real output ``i``
(every Real output when nothing is connected) the local error of the coarse step is estimated as
for ``--estimate-error`` (:mod:`cosim.algorithm.error_estimate`), by Richardson's factor for the first-order
hold coupling, ``e_i = 2 |y_H - y_{H/2,H/2}|``, and normalized,
``err = max_i e_i / (TOL * s_i)``, with the scale ``s_i = max(1, largest |y_i| so far)``. A step
with ``err <= 1`` is accepted and the run goes on with the two half steps (both are accepted
communication points, and the schedule lists them); otherwise the states and outputs of ``T`` are
restored and the step is retried smaller. The step size comes from the PI controller of
:mod:`cosim.algorithm.step_control` (local order 2; the planned step a real number of base steps,
:meth:`VariableStep._plan`). Steps are even multiples of the base step; a last piece of one base step
before a boundary is taken without an estimate.

**Discarded steps.** With rollback, an FMU that discards a step (``fmi2DoStep`` returning
``fmi2Discard`` without ``fmi2Terminated``, an FMI 3.0 early return: :func:`is_discard`) makes
the step a rejection (``discarded_steps`` counts them apart): the states are restored and the step
is retried at half its length. At the minimum step, and without rollback, it stays the FMU's error.

**Hold error** (``hold_error``). Step doubling measures how much the consumers' outputs react to
the held inputs; a consumer that does not react until an event of its own (a locked clutch until the
force on it falls below the transmitted torque) shows no estimate when neither the step nor its halves
register the event, and the event comes late by up to a step: an error the tolerance does not control.
When a sampled component reads the consumer at its next instant, such a late event changes what it
reads, and it answers a period late (the downshift's clutch breakaway 0.13 ms before the 5 ms
controller sample: friction work -0.67 % at every tolerance, docs/accuracy.md). So the error of
holding each exchanged output of a continuous component (step multiple 1; a sampled component's
outputs are exact under hold between its instants) is bounded by the tolerance too:

* ``"instants"`` (the default): over every doubled step the chord term
  ``|y_i(T+H/2) - (y_i(T) + y_i(T+H)) / 2|``, the distance of the mid point from the chord (second order
  in ``H``, as the estimate: a pulse or a ringing the points do not resolve, which a consumer holds but
  does not show in its exchanged outputs, the contact bounces of the downshift's brake pack); and over
  each step that ends at an instant of a sampled component also ``|y_i(T+H) - y_i(T+H/2)|``, the change over
  the accepted half step that ends at the instant. What a sampled component reads at its instant then reflects every
  event the continuous components had before it, to within the tolerance on the signals that trigger
  them (an event inside that last step is registered after the instant, but its triggering input
  moved by at most TOL of its scale over the step). With nothing exchanged (the charging test) the terms bound
  every Real output's: the rows are all the run gives, read between the points by linear interpolation.
* ``"yes"``: the chord term and over every step ``|y_i(T+H) - y_i(T)| / 2`` (the estimate without
  rollback below, first order in ``H``: many more doSteps).
* ``"no"``: step doubling alone.

Each term enters ``err`` at its own order (:func:`cosim.algorithm.step_control.normalized_error`): the doubling
term, the coarse step's local error ``C H^2``, and the chord term, ``H^2 |y''| / 8``, as they are (order 2, the
controller's); the change before an instant, ``H |y'| / 2``, and ``"yes"``'s half change, first order, as the
square of their ratio to ``TOL s_i``: accepted where each is within the tolerance, the step after them set by
their own order (docs/accuracy.md, "Every term at its own order").

**Events.** At a discontinuity of an exchanged signal (a lock, a breakaway, a valve opening) the
estimate does not fall with the step; with ``accept_at_min_step = "yes"`` (the default) the step is
accepted at the minimum step instead of being rejected again (with ``"no"`` the run stops there),
and the statistics list each such interval (``events``: start, end [s] and the output whose estimate
was largest). Inside an event the next :data:`EVENT_STEPS` steps are taken once, at half the minimum
step, without an estimate, state save or rejection; then a doubled step estimates again, and the event
ends when one is within the tolerance. The steps inside an event are those an accepted doubled step at
the minimum step takes (its two halves), so :data:`EVENT_STEPS` sets no step: only how often the
estimate is paid for (3 doSteps per component for two halves, against 2), and how many half steps
at most the event ends late (a finer step than the estimate asked for); a cost ratio like the
controller's, not a property of a system (docs/accuracy.md: the split oscillator's answer is the same
for 2 ... 162). The minimum step is the user's choice of how finely an event is resolved.

A sampled component due at ``T`` is stepped once over its period, saved and restored never (its inputs
at ``T`` are the same in every attempt), by whichever step first starts at ``T`` (doubled, repeated,
inside an event, replayed).

**Without state support** (any FMU without ``canGetAndSetFMUstate``: a warning names each) nothing
is repeated: each step is taken once, the estimate is ``e_i = |y_i(T+H) - y_i(T)| / 2`` (the held
input against the linear one at mid-step), and the controller (local order 1) only sets the next step.

At the minimum step, or after :data:`MAX_REJECTIONS` rejections in a row, a step whose estimate is
still above the tolerance stops the run with :class:`StepSizeError` naming the component, the output
and the estimate when ``accept_at_min_step = "no"``; by default it is accepted (a warning, an event).
``step_schedule = FILE`` replays the accepted steps of an earlier run (its ``step_schedule.txt``):
each step is taken once, as listed, with no estimate and no state saved; the results are bit-identical to the run's.
With feedthrough refresh (:class:`cosim.algorithm.coupling.FeedthroughRefresh`) the refresh runs at
every point a step ends (coarse and half steps alike); its input writes are part of the saved FMU
states, and the inputs ``U`` are saved and restored with the outputs ``Y``.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from ..errors import CosimError, FMIStatusError, SystemStructureError
from ..fmi.slave import KINDS
from .base import FEEDTHROUGH_OPTION, FEEDTHROUGH_SWEEPS, FEEDTHROUGH_TOLERANCE, Algorithm, AlgorithmSetup, Option, Step
from .coupling import FeedthroughRefresh, Gather
from .step_control import (DEFAULT_TOLERANCE, PIController, StepStatistics, halved_schedule, normalized_error,
                           read_schedule, refinement, write_schedule)
from .variable_mechanics import CompiledMechanics

__all__ = ["VariableStep", "StepSizeError", "MAX_REJECTIONS", "EVENT_STEPS", "is_discard"]

log = logging.getLogger("cosim")

#: rejections of one step in a row before the run stops
MAX_REJECTIONS = 20
#: inside an event, steps of half the minimum step taken without an estimate before the next estimate (a cost
#: ratio, module docstring "Events"): the estimate costs 1/20 of the doSteps there
EVENT_STEPS = 18

OPTIONS = (
    Option("step_tolerance", "float", DEFAULT_TOLERANCE, "tolerance of the local error estimate of each communication "
           "step, relative to max(1, largest |y| so far) of each exchanged output (dimensionless)",
           strict=True, metavar="TOL"),
    Option("initial_step", "float", None, "first communication step [s] (default: 1/100 of the run, "
           "within the minimum and maximum step)", strict=True, metavar="H"),
    Option("min_step", "float", None, "smallest communication step [s] (default and lower bound: two base "
           "steps; one base step without state support)", strict=True, metavar="H"),
    Option("max_step", "float", None, "largest communication step [s] (default: 1/10 of the run)",
           strict=True, metavar="H"),
    Option("accept_at_min_step", "choice", "yes", "yes accepts a step at the minimum step whose estimate "
           "is above the tolerance (with a warning; an event in the statistics), no stops the run there",
           choices=("no", "yes")),
    Option("hold_error", "choice", "instants", "bounds also the error of holding each exchanged output of a "
           "continuous component by the tolerance: instants (default) its mid point's distance from the chord of "
           "each step and its change over the step that ends at a sampled component's instant; yes the chord and "
           "half its change over every step (many more doSteps); no never", choices=("instants", "yes", "no")),
    Option("resolution", "choice", "tolerance", "what the steps are multiples of: tolerance (default) the base step "
           "divided by about sqrt(1e-3 / TOL) (the base step at TOL >= 1e-3), base the base step",
           choices=("tolerance", "base")),
    Option("step_schedule", "text", None, "replay the accepted steps of an earlier run from its "
           "step_schedule.txt (one step [ns] a line): no estimate, no rejection", metavar="FILE"),
    FEEDTHROUGH_OPTION, FEEDTHROUGH_TOLERANCE, FEEDTHROUGH_SWEEPS,
)


class StepSizeError(CosimError):
    """A communication step at the minimum step (or after too many rejections) is still above the
    tolerance; names the component, the output and the estimate."""


class VariableStep(CompiledMechanics, Algorithm):
    """The variable-step master (module docstring)."""

    name = "variable"
    options = OPTIONS
    uniform_grid = False
    consistent_at_termination = False

    #: the compiled mechanics of :meth:`_sub` (:class:`cosim.native.plan.SubLoop`), set by the execution
    #: when its engine is native; None: Python
    native = None

    def __init__(self, **options):
        super().__init__(**options)
        v = self.option_values
        self.tol = v["step_tolerance"]
        self.schedule = read_schedule(v["step_schedule"]) if v["step_schedule"] else None
        self.stats = StepStatistics()

    # ---- setup
    def refinement(self, base_step: float) -> int:
        """The grid's refinement of the base step: :func:`cosim.algorithm.step_control.refinement` (1 with
        ``resolution = "base"``); for a replay the coarsest grid that holds every step of the schedule."""
        if self.schedule is not None:        # the coarsest grid the schedule's steps lie on
            h_ns = round(base_step * 1e9)
            return h_ns // math.gcd(h_ns, *self.schedule) if h_ns > 0 else 1
        return refinement(base_step, self.tol) if self.option_values["resolution"] == "tolerance" else 1

    def setup(self, setup: AlgorithmSetup) -> None:
        super().setup(setup)
        c = self.c = setup.coupling
        if not setup.grid.whole_ns:
            raise SystemStructureError(f"algorithm variable: the base step {setup.base_step!r} s and the start "
                                       f"time {setup.start_time!r} s must be whole numbers of nanoseconds")
        self.h_ns, self.t0_ns, self.n = setup.grid.unit, setup.grid.origin, setup.steps
        self.names = [s.name for s in c.slaves]
        self.multiple = [self._multiple(s, io.multiple, setup.base_step) for s, io in zip(c.slaves, c.io)]
        no_state = [s.name for s in c.slaves if not _description(s, "can_get_set_state")]
        self.rollback = not no_state and self.schedule is None
        if no_state and self.schedule is None:
            for name in no_state:
                log.warning("algorithm variable: component '%s' cannot get and set its FMU state "
                            "(canGetAndSetFMUstate); the system runs without rollback: no step is repeated, "
                            "the error estimate only sets the next step", name)
        self.no_state = no_state
        v = self.option_values
        lowest = 2 if self.rollback else 1
        self.min_q = max(lowest, self._quanta(v["min_step"], "min_step", math.ceil) if v["min_step"] else lowest)
        self.max_q = max(self.min_q, self._quanta(v["max_step"], "max_step", math.floor) if v["max_step"]
                         else self.n // 10)
        first = self._quanta(v["initial_step"], "initial_step", math.floor) if v["initial_step"] else self.n // 100
        self.h_next = float(min(self.max_q, max(self.min_q, first)))
        # the outputs whose error is estimated: the connection sources (every Real output if none)
        where = {i: key for key, (kind, i) in c.position.items() if kind == "Real"}
        src = sorted({c.position[(lk.src_component, lk.src.name)][1] for lk in c.links if lk.kind == "Real"})
        self.est = np.array(src if src else sorted(where), dtype=np.intp)
        self.est_names = [where[i] for i in self.est]
        self.controller = PIController(2 if self.rollback else 1)
        # the exchanged outputs whose hold error is bounded (hold_error instants, yes): of continuous components
        # (every Real output of one when nothing is exchanged: the rows, interpolated, are the result)
        owner = {i: comp for (comp, _), (kind, i) in c.position.items() if kind == "Real"}
        multiple = dict(zip(self.names, self.multiple))
        self.held = (np.array([multiple[owner[i]] == 1 for i in self.est], dtype=bool)
                     if v["hold_error"] != "no" else None)
        self.hold_everywhere = v["hold_error"] == "yes"
        # the components whose states a doubled step saves and restores
        self.continuous = tuple(i for i, m in enumerate(self.multiple) if m == 1)
        self.gathers: dict[tuple, Gather] = {}
        self.refresh = None
        if v["feedthrough"] == "refresh":
            if self.multiple != [io.multiple for io in c.io]:
                raise SystemStructureError("algorithm variable: feedthrough refresh with a component that cannot "
                                           "handle a variable step (canHandleVariableCommunicationStepSize false) "
                                           "is not supported; give --feedthrough none")
            period = math.lcm(*self.multiple) if self.multiple else 1
            self.refresh = FeedthroughRefresh(c, setup.base_step, v["feedthrough_tolerance"],
                                              v["feedthrough_sweeps"], period)
        for name in self.names:
            self.stats.do_steps[name] = self.stats.saves[name] = self.stats.restores[name] = 0

    def _multiple(self, slave, m: int, h: float) -> int:
        """The step multiple of a component: its hint's, else its DefaultExperiment step's when it cannot
        handle a variable step (SystemStructureError when it gives none that is a multiple of ``h``)."""
        if m > 1 or _description(slave, "can_handle_variable_step", True):
            return m
        step = _description(slave, "default_step", None)
        if step is None:
            raise SystemStructureError(f"component '{slave.name}': canHandleVariableCommunicationStepSize is false "
                                       f"and it has neither a step size hint nor a DefaultExperiment stepSize; the "
                                       f"variable-step master cannot step it", slave.name)
        q = step / h
        if abs(q - round(q)) > 1e-9 * max(1.0, q) or round(q) < 1:
            raise SystemStructureError(f"component '{slave.name}': canHandleVariableCommunicationStepSize is false "
                                       f"and its DefaultExperiment stepSize {step!r} s is not a multiple of the base "
                                       f"step {h!r} s", slave.name)
        return int(round(q))

    def _quanta(self, seconds: float, what: str, rounding) -> int:
        """``seconds`` in base steps; a step longer than the run is the whole run, except a minimum
        step (SystemStructureError: nothing could be accepted)."""
        q = seconds * 1e9 / self.h_ns * ((1 - 1e-12) if rounding is math.ceil else (1 + 1e-12))   # 2.0 stays 2
        if not q <= self.n:
            if what == "min_step":
                raise SystemStructureError(f"algorithm variable: --min-step {seconds!r} s is longer than the run "
                                           f"({self.n * self.h_ns / 1e9:g} s)")
            return self.n
        return int(rounding(q))

    def initialize(self) -> None:
        self.k = 0                               # the current accepted point
        self.pending = None                      # (k, Y copies) of the end of a doubled step
        self.scale = np.maximum(1.0, np.abs(self.c.Y["Real"][self.est]))
        self.states: dict[int, object] = {}
        self.rejections_in_row = 0
        self.event_steps = 0                     # steps left to take inside an event before the next estimate
        self.replay_index = 0
        # {sampled component: the base step k it was last stepped from}: stepped once from its instant k, in
        # whichever step (estimated, repeated, in an event, replayed) first starts there, never again from k
        self.sampled_from: dict[int, int] = {}
        # the snapshots of Y and U a compiled run copies into (cosim.native.plan.SubLoop): 0 the start of a
        # doubled step (_save), 1 the mid point of an attempt, 2 the end of its coarse step
        keys = [(a, kind) for a in "YU" for kind in KINDS]
        self._live = {key: self.live(key) for key in keys if key == ("Y", "Real") or self.live(key).size}
        self.slots = [self._outputs() for _ in range(3)]
        self._held = None                        # the SubLoop that holds the saved FMU states (or None)

    # ---- stepping
    def do_step(self, k: int) -> Step:
        """The step from the accepted point ``k`` to the next accepted point (the mid point of a
        doubled step, then its end) or the slave that terminated on the way."""
        ended = self._step(k)
        return Step(self.k) if ended is None else Step(k, (ended,))

    def _step(self, k: int):
        if self.pending is not None:             # publish the end of the doubled step
            self.k, saved = self.pending
            self.pending = None
            self._restore_outputs(saved)
            self._accept_point(self.k)
            return None
        if self.schedule is not None:
            return self._replay(k)
        if self.event_steps:
            return self._in_event(k)
        planned = self.h_next
        H = self._bounded(k, max(1, int(planned)))
        cut = H < int(planned)
        if not self.rollback or H == 1:
            return self._plain(k, H, planned, cut)
        return self._doubled(k, H, planned, cut)

    def _bounded(self, k: int, H: int) -> int:
        """``H`` base steps from ``k``, cut at the stop and at the next instant of a sampled component."""
        H = min(H, self.n - k)
        for m in self.multiple:
            if m > 1:
                H = min(H, m - k % m)
        return H

    def _at_instant(self, k: int) -> bool:
        """Whether the base step ``k`` is an instant of a sampled component (step multiple > 1)."""
        return any(m > 1 and k % m == 0 for m in self.multiple)

    def gather(self, stepping: tuple) -> Gather:
        """The gather of the inputs of the components ``stepping`` (indices), made once."""
        g = self.gathers.get(stepping)
        if g is None:
            c = self.c
            g = self.gathers[stepping] = Gather(c, [c.io[i] for i in stepping], self.h_ns / 1e9, None)
        return g

    def _sub(self, k: int, H: int):
        """One Jacobi step of ``H`` base steps from ``k`` (sampled components at their instants over their
        period; they publish at its end). Returns the slave that terminated, or None. Its mechanics
        run in C (:class:`cosim.native.plan.SubLoop`, the same FMU calls in the same order) when the
        execution's engine is native (``self.native`` set), else in Python (``native = False``)."""
        if self.native is not None:
            return self._sub_native(k, H)
        c = self.c
        stepping = tuple(i for i, m in enumerate(self.multiple) if m == 1 or k % m == 0)
        gather = self.gather(stepping)
        steps = [(i, k + (H if self.multiple[i] == 1 else self.multiple[i])) for i in stepping
                 if self.sampled_from.get(i) != k]
        reads = [i for i, m in enumerate(self.multiple) if m == 1 or (k + H) % m == 0]
        t = self.time(k)
        gather(t)
        stats = self.stats.do_steps
        for i, end in steps:
            s = c.slaves[i]
            s.write_inputs()
            stats[s.name] += 1
            if not s.do_step(t, self.time(end) - t):
                return s
            if self.multiple[i] > 1:
                self.sampled_from[i] = k
        for i in reads:
            c.slaves[i].read_outputs()
        if self.refresh is not None:
            self.refresh(k + H, self.time(k + H))
        return None

    def _plain(self, k: int, H: int, planned: float, cut: bool):
        """A step taken once: one base step, or any step without rollback (estimate: half the change)."""
        before = self.c.Y["Real"][self.est].copy()
        done = self._sub(k, H)
        if done is not None:
            return done
        self.stats.steps_ns.append(H * self.h_ns)
        if H == 1 and self.rollback:
            self.stats.unestimated += 1
        else:
            err, j, own = self._error(0.5 * np.abs(self.c.Y["Real"][self.est] - before))
            if err > 1.0 and H <= self.min_q:
                self._at_min_step(k, H, own, j)
            ratio = self.controller.accepted(err)
            if err > 1.0:                 # no rollback: the step stands, the next one is reduced
                self.stats.reductions.append((self.time(k), ratio))
            self._plan(planned, H, cut, ratio)
        self.k = k + H
        self._accept_point(self.k)
        return None

    def _doubled(self, k: int, H: int, planned: float, cut: bool):
        """A step by step doubling, repeated smaller from the saved states until accepted (a step an FMU
        discards counts as a rejection)."""
        H -= H % 2
        stepping = self.continuous
        y0 = self._save(stepping)
        while True:
            try:
                done, err, j, own, mid = self._double(k, H, stepping, y0)
            except FMIStatusError as exc:
                if not is_discard(exc) or H <= self.min_q:
                    raise
                self.stats.discarded += 1
                err, j, own, ratio = math.inf, -1, math.inf, self.controller.discarded()
                log.info("algorithm variable: component '%s' discarded the step of %.9g s from t = %.9g s; "
                         "repeated smaller", exc.component, H * self.h_ns / 1e9, self.time(k))
            else:
                if done is not None:
                    return done
                if err <= 1.0 or H <= self.min_q:
                    if err > 1.0:
                        self._at_min_step(k, H, own, j)
                    break
                ratio = self.controller.rejected(err)
            self.stats.rejected += 1
            self.rejections_in_row += 1
            self.stats.reductions.append((self.time(k), ratio))
            if self.rejections_in_row > MAX_REJECTIONS:
                self._fail(k, H, own, j, f"after {MAX_REJECTIONS} rejections in a row")
            self._restore(stepping, y0)
            planned, cut = max(self.min_q, H * ratio), False
            H = int(planned) - int(planned) % 2
        self.rejections_in_row = 0
        if err > 1.0:                     # accepted at the minimum step: an event
            self.event_steps = EVENT_STEPS
        self._plan(planned, H, cut, self.controller.accepted(err))
        self.stats.steps_ns += [H // 2 * self.h_ns] * 2
        self.pending = (k + H, self._outputs())
        self._restore_outputs(mid)
        self.k = k + H // 2
        self._accept_point(self.k)
        return None

    def _double(self, k: int, H: int, stepping, y0):
        """One attempt of step doubling from ``k``: the step over ``H``, the states and outputs of ``k``
        restored, the two steps over ``H/2``. Returns (the slave that terminated or None, the normalized
        error, the index of its output, its term's ratio to the tolerance, the outputs at the mid point)."""
        done, coarse, mid = self._attempt(k, H, stepping, y0)
        if done is not None:
            return done, 0.0, -1, 0.0, None
        end = self.c.Y["Real"][self.est]
        # e: the terms of order 2 in H (the doubling term, the chord term); first: those of order 1 (or None)
        e, first = 2.0 * np.abs(coarse - end), None
        if self.held is not None:
            start, middle = y0[("Y", "Real")][self.est], mid[("Y", "Real")][self.est]
            # the chord term: the mid point's distance from the chord of the step (every step)
            e = np.maximum(e, np.where(self.held, np.abs(middle - 0.5 * (start + end)), 0.0))
            if self.hold_everywhere:
                first = np.where(self.held, 0.5 * np.abs(end - start), 0.0)
            elif self._at_instant(k + H):
                first = np.where(self.held, np.abs(end - middle), 0.0)
        return None, *self._error(e, first), mid

    def _in_event(self, k: int):
        """A step of half the minimum step inside an event, taken once without an estimate."""
        H = self._bounded(k, max(1, self.min_q // 2))
        done = self._sub(k, H)
        if done is not None:
            return done
        self.event_steps -= 1
        self.stats.steps_ns.append(H * self.h_ns)
        self.stats.unestimated += 1
        self.stats.event(self.time(k), self.time(k + H), self.stats.events[-1][2])
        self.k = k + H
        self._accept_point(self.k)
        return None

    def _replay(self, k: int):
        """The next step of the schedule, taken once."""
        if self.replay_index >= len(self.schedule):
            raise SystemStructureError(f"--step-schedule {self.option_values['step_schedule']}: the schedule ends at "
                                       f"t = {self.time(k):.9g} s, before the stop time")
        ns = self.schedule[self.replay_index]
        self.replay_index += 1
        H, rest = divmod(ns, self.h_ns)
        if rest or H < 1 or self._bounded(k, H) != H:
            raise SystemStructureError(f"--step-schedule {self.option_values['step_schedule']}, step "
                                       f"{self.replay_index}: {ns} ns from t = {self.time(k):.9g} s is not a whole "
                                       f"number of base steps ({self.h_ns} ns) within the run and the instants of "
                                       f"its sampled components")
        done = self._sub(k, H)
        if done is not None:
            return done
        self.stats.steps_ns.append(ns)
        self.stats.unestimated += 1
        self.k = k + H
        self._accept_point(self.k)
        return None

    # ---- helpers
    def _error(self, e: np.ndarray, first: np.ndarray | None = None) -> tuple[float, int, float]:
        """:func:`cosim.algorithm.step_control.normalized_error` of ``e`` (the controller's order) and ``first`` (order
        1) at this run's tolerance, scales and order: (err, output, the ratio of its term the messages give)."""
        return normalized_error(e, first, self.tol * self.scale, self.controller.order)

    def _plan(self, planned: float, H: int, cut: bool, ratio: float) -> None:
        """The next step (in base steps, kept as a float: flooring each product would pin a step of a
        few base steps, whose growth by the ratio is less than one base step): the controller's
        ``ratio`` applied to the step as planned; for a step cut at a boundary (the stop, a sampled
        instant) applied to the step taken, and never below the plan when the error allows growth."""
        nxt = H * ratio if cut else planned * ratio
        if cut and ratio >= 1.0:
            nxt = max(nxt, planned)
        self.h_next = min(float(self.max_q), max(float(self.min_q), nxt))

    def _accept_point(self, k: int) -> None:
        np.maximum(self.scale, np.abs(self.c.Y["Real"][self.est]), out=self.scale)

    def _save(self, stepping) -> dict:
        """The FMU states of ``stepping`` saved (each one saved before freed first); returns the copies of
        ``Y`` and ``U`` (:meth:`_outputs`; in a compiled run the snapshot slot 0, in C like the states)."""
        if self.native is not None and self.native.states:
            return self._save_native(stepping)
        for i in stepping:
            s = self.c.slaves[i]
            old = self.states.pop(i, None)
            if old is not None:
                s.free_state(old)
            self.states[i] = s.get_state()
            self.stats.saves[s.name] += 1
        return self._outputs()

    def _restore(self, stepping, y0) -> None:
        if self._held is not None:
            self._restore_native(stepping, y0)
            return
        for i in stepping:
            s = self.c.slaves[i]
            s.set_state(self.states[i])
            self.stats.restores[s.name] += 1
        self._restore_outputs(y0)

    def _outputs(self) -> dict:
        """Copies of the published outputs ``Y`` and of the inputs ``U`` last given (per kind; the
        kinds the system has, and the Real outputs always)."""
        return {key: a.copy() for key, a in self._live.items()}

    def _restore_outputs(self, saved) -> None:
        """``Y`` and ``U`` as :meth:`_outputs` copied them (in place)."""
        live = self._live
        for key, values in saved.items():
            np.copyto(live[key], values)

    def _at_min_step(self, k: int, H: int, own: float, j: int) -> None:
        """A step at the minimum step whose term of output ``j`` is ``own`` times the tolerance (> 1)."""
        if self.option_values["accept_at_min_step"] != "yes":
            self._fail(k, H, own, j, "at the minimum step")
        comp, var = self.est_names[j]
        self.stats.accepted_at_min_step += 1
        if self.stats.accepted_at_min_step == 1:       # the others are counted (statistics, the summary at finish)
            log.warning("algorithm variable: step of %.9g s from t = %.9g s accepted at the minimum step with the "
                        "error estimate of %s.%s %.3g times the tolerance", H * self.h_ns / 1e9, self.time(k), comp,
                        var, own)
        self.stats.event(self.time(k), self.time(k + H), f"{comp}.{var}")

    def _fail(self, k: int, H: int, own: float, j: int, why: str):
        if j < 0:                       # discards only
            raise StepSizeError(f"the step from t = {self.time(k):.9g} s was discarded {why}; give a smaller "
                                f"--min-step", None, None, self.time(k))
        comp, var = self.est_names[j]
        raise StepSizeError(f"component '{comp}': the error estimate of output '{var}' is {own:.3g} times "
                            f"the step tolerance {self.tol:g} {why} (step {H * self.h_ns / 1e9:.9g} s from t = "
                            f"{self.time(k):.9g} s); give a smaller --min-step or --step-tolerance larger, or "
                            f"--accept-at-min-step yes", comp, var, self.time(k))

    def finish(self) -> None:
        for i, state in getattr(self, "states", {}).items():
            try:
                self.c.slaves[i].free_state(state)
            except CosimError:
                pass               # the slave failed; it is freed next
        self.states = {}
        if getattr(self, "_held", None) is not None:
            self._held.loop.free_states()     # the states the compiled loop saved (errors dropped likewise)
            self._held = None
        r = self.statistics()
        if r["accepted_at_min_step"] > 1:
            log.warning("algorithm variable: %d steps accepted at the minimum step with estimates above the tolerance",
                        r["accepted_at_min_step"])
        log.info("algorithm variable: %d accepted steps (%s ... %s s, mean %s s), %d rejected (%d discarded by an "
                 "FMU), %d FMU doSteps, %d events", r["accepted_steps"], r["min_step"], r["max_step"], r["mean_step"],
                 r["rejected_steps"], r["discarded_steps"], r["do_steps_total"], len(r["events"]))

    def statistics(self) -> dict:
        """The statistics of the run (:class:`cosim.algorithm.step_control.StepStatistics`), the components
        without state support and whether steps were repeated; None before the run was set up."""
        if not hasattr(self, "rollback"):
            return None
        return dict(self.stats.record(), rollback=self.rollback, without_state=list(getattr(self, "no_state", [])),
                    step_tolerance=self.tol)

    def write_results(self, folder: Path) -> None:
        """``step_schedule.txt`` (the accepted steps) in ``folder``; the statistics go to ``run.json``
        (``algorithm_statistics``, :meth:`statistics`)."""
        write_schedule(Path(folder) / "step_schedule.txt", self.stats.steps_ns,
                       f"step tolerance {self.tol:g}, base step {self.h_ns} ns")

    def half_step_options(self, folder: Path, stop_time: float) -> dict:
        """``--estimate-error`` compares with the replay of the accepted steps, each halved, at half
        the base step (:func:`cosim.algorithm.step_control.halved_schedule`): no estimate, no rejection."""
        path = Path(folder) / "step_schedule.txt"
        write_schedule(path, halved_schedule(self.stats.steps_ns, round((stop_time - self.grid.start) * 1e9)),
                       "the accepted steps of a run, halved (--estimate-error)")
        own = {o.name: self.option_values[o.name] for o in self.options if not o.setting}
        return {"algorithm": "variable", "algorithm_options": dict(own, step_schedule=str(path))}

    def describe(self) -> str:
        return f"variable (step tolerance {self.tol:g}{', replay' if self.schedule else ''})"


def is_discard(exc: FMIStatusError) -> bool:
    """Whether ``exc`` is an FMU's refusal of a step it can repeat: fmi2DoStep returning fmi2Discard
    without fmi2Terminated, or an FMI 3.0 early return (``fmi3DoStep``, status 2)."""
    return exc.status == 2 and exc.function in ("fmi2DoStep", "fmi3DoStep")


def _description(slave, attribute: str, default=False):
    d = getattr(slave, "description", None)
    return getattr(d, attribute, default) if d is not None else default
