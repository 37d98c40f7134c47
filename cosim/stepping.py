"""The execution's stepping loops: the Python loop on time, the compiled loop in chunks, and how a
run ends inside them (completed, terminated by a component, interrupted by a signal, a NaN/Inf).

Part of :class:`cosim.execution.Execution` (its base :class:`Stepping`); the call order is the
algorithm's (:class:`cosim.algorithm.Algorithm`): the Python loop calls ``do_step(k)`` from the
current communication point ``k`` and goes on from the ``end`` of the :class:`Step` it returns,
until the run's last base step. At each point it keeps the run record's ``step`` current, checks
the published outputs for NaN/Inf (``check_finite``) and gives the observers a ``step`` event at
every ``record_every``-th point of a uniform grid (and the last), at every point of a non-uniform
one. No call is made for base steps the algorithm steps over.
"""
from __future__ import annotations

import logging
import time as _time

import numpy as np

from .errors import FMIStatusError, NonFiniteError
from .observer import RunEvent
from .run_state import CALL

__all__ = ["Stepping"]

log = logging.getLogger("cosim")

#: base steps between two looks at the wall clock for a progress event
PROGRESS_STEPS = 1000


class Stepping:
    """The loops of :class:`cosim.execution.Execution` (module docstring)."""

    def step(self, n: int = 1) -> None:
        """Advance ``n`` base steps (for interactive use; ``run`` does the whole run); an algorithm
        whose step is longer may end a little past them."""
        if self.record.status in ("created", "prepared"):
            self.initialize()
        self._loop(min(self.record.grid.steps, self.record.step + n))

    def _observe(self, k: int, t: float, observers) -> None:
        """A ``step`` event at communication point ``k``."""
        event = RunEvent("step", t, k, self.record)
        if self.event_rows is not None:
            self.event_rows.observe(event, observers)
        for o in observers:
            o.notify(event)
        self._last_time = t

    def _progress(self, k: int, t: float) -> None:
        self._notify("progress", t, k, k / self.record.grid.steps)

    def _loop(self, until: int | None = None) -> None:
        if self.record.engine == "native" and self.algorithm.uniform_grid:
            self._native_loop(until)
            return
        if self.record.engine != "native":
            self._python_loop(until)
            return
        # the variable step: this loop, its policy in Python, its Jacobi steps in C (cosim.native.plan.SubLoop)
        from .native.plan import SubLoop
        if self._native is None:
            self._native = SubLoop(self)
        CALL.native, CALL.names = self._native.loop, [s.name for s in self.slaves]
        self.algorithm.native = self._native
        try:
            self._python_loop(until)
        finally:
            self.algorithm.native = CALL.native = None
            self._native.settle(self.algorithm)       # the loop's tallies into the algorithm's statistics

    def _python_loop(self, until: int | None) -> None:
        rec = self.record
        grid = rec.grid
        n = grid.steps if until is None else until
        do_step = self.algorithm.do_step
        time_of = grid.time
        every = rec.record_every
        observers = [o for o in self.observers if o.every_step]
        notifiers = [o.notify for o in observers]
        event_rows = self.event_rows
        check = self.check_finite
        k = rec.step
        next_check = k + PROGRESS_STEPS
        last_progress = _time.perf_counter()
        stop = self.stop_request
        try:
            while k < n:
                if stop.signum is not None:
                    self._interrupted(k)
                    return
                step = do_step(k)
                if step.ended:
                    self._terminated(k, step.ended[0])
                    return
                k = rec.step = step.end
                if k % every == 0 or k >= n:
                    t = time_of(k)
                    event = RunEvent("step", t, k, rec)
                    if event_rows is not None:
                        event_rows.observe(event, observers)
                    for notify in notifiers:
                        notify(event)
                    self._last_time = t
                    if check:
                        self._check_finite(t)
                elif check:
                    self._check_finite(time_of(k))       # stop at the step that made it
                if k >= next_check:
                    next_check = k + PROGRESS_STEPS
                    now = _time.perf_counter()
                    if now - last_progress > 0.2:
                        last_progress = now
                        self._progress(k, time_of(k))
        except FMIStatusError as e:
            rec.step = k
            raise e.at_time(time_of(k), f"base step {k}") from None
        if rec.step >= grid.steps:
            self._completed()

    def _native_loop(self, until: int | None = None) -> None:
        """The stepping loop of ``_loop`` in C (:mod:`cosim.native`), in calls of at most
        ``CHUNK`` base steps: the same steps, rows, checks, errors and termination."""
        from .native.plan import CHUNK, NativeLoop
        rec = self.record
        if self._native is None:
            self._native = NativeLoop(self)
            rec.pending_rows = lambda loop=self._native: loop.sink.commit(loop.loop.rows)
        loop = self._native
        module = loop.module
        n = rec.grid.steps if until is None else until
        time_of = rec.grid.time
        last_progress = _time.perf_counter()
        k = rec.step
        stop = self.stop_request
        CALL.native, CALL.names = loop.loop, [s.name for s in self.slaves]
        try:
            while k < n:
                if stop.signum is not None:
                    self._interrupted(k)
                    return
                code = loop.run(k, n, min(n, k + CHUNK), rec.record_every, self.check_finite)
                k = rec.step = loop.k
                self._last_time = self.recorder.last_time
                if code == module.TERMINATED:
                    self._terminated(k, self.slaves[loop.slave])
                    return
                if code == module.STOPPED:
                    self._interrupted(k)
                    return
                if code == module.NONFINITE:
                    self._check_finite(time_of(k))
                if code == module.LEFT_LIMITS:     # an ME component's event at a recorded point: its two rows
                    self._observe(k, time_of(k), [o for o in self.observers if o.every_step])
                    if self.check_finite:
                        self._check_finite(time_of(k))
                now = _time.perf_counter()
                if now - last_progress > 0.2:
                    last_progress = now
                    self._progress(k, time_of(k))
        except FMIStatusError as e:
            rec.step = k = loop.k
            raise e.at_time(time_of(k), f"base step {k}") from None
        except BaseException:
            rec.step = loop.k
            raise
        finally:
            CALL.native = None
        if rec.step >= rec.grid.steps:
            self._completed()

    def _completed(self) -> None:
        self.record.status = "completed"
        self._notify("progress", self.record.time, self.record.step, 1.0)

    def _terminated(self, k: int, slave) -> None:
        """``slave`` terminated in the step from ``k``: the run ends at ``time(k + 1)`` if the slave
        completed its base step (its last successful time is the step's end, as the Reference Stair
        FMU's last step) and the algorithm completes it for the others, else at ``time(k)``."""
        alg, rec, last = self.algorithm, self.record, slave.last_successful_time
        rec.status, rec.terminated_by = "terminated", slave.name
        grid = rec.grid
        done = last is not None and last >= grid.time(k + 1) - 1e-9 * grid.base_step and alg.complete_step(k, slave)
        k += bool(done)
        t = grid.time(k)
        rec.step = k
        log.info("component '%s' reported that it terminated (last successful time %s s); the run ends at "
                 "t = %.9g s", slave.name, "unknown" if last is None else f"{last:.9g}", t)
        if (done or alg.consistent_at_termination) and self._last_time != t:
            self._observe(k, t, [o for o in self.observers if o.every_step])

    def _interrupted(self, k: int, observe: bool = True) -> None:
        """A stop signal arrived: the run ends before the step from ``k``, whose time is ``observe``d."""
        rec = self.record
        t = rec.grid.time(k)
        rec.step = k
        rec.status, rec.signal = "interrupted", self.stop_request.name
        log.warning("%s: the run stops at t = %.9g s (base step %d of %d)", self.stop_request.name, t, k,
                    rec.grid.steps)
        if observe and self._last_time != t:
            self._observe(k, t, [o for o in self.observers if o.every_step])

    def _check_finite(self, t: float) -> None:
        for arr, idx, names in self.finite_checks:
            if len(idx):
                vals = arr[idx]
                if not np.isfinite(vals).all():
                    j = int(np.flatnonzero(~np.isfinite(vals))[0])
                    comp, _, var = names[j].partition(".")
                    raise NonFiniteError(f"component '{comp}': output '{var}' is {vals[j]} at t = {t:.9g} s",
                                         comp, var, t)
