"""The observer interface: what watches a run (the time-series recorder, the progress display,
the ``run.json`` record) without taking part in it.

**One callback**: :meth:`Observer.notify` ``(event)``, with a :class:`RunEvent` whose ``kind`` is

* ``"prepared"``: the system is checked, the slaves created and bound to the master's arrays
  (``event.execution.coupling``); nothing is instantiated; ``time`` is the start time;
* ``"initialized"``: the initial values are published (``time`` the start time, ``step`` 0);
* ``"step"``: a communication point that is observed (every ``record_every`` base steps, the last
  one, and the point where a run stopped early with consistent outputs): ``time`` [s] and ``step``;
* ``"progress"``: about every 0.2 s of wall time and at completion: ``fraction`` of the run done;
* ``"finished"``: once, however the run ended, after the slaves were terminated and freed;
  ``event.execution.status`` says how (``completed``, ``terminated``, ``interrupted``,
  ``failed``), ``time`` is where it ended.

**Left limits** (an optional second callback): :meth:`Observer.left_limit` ``(event)``, with
``event.kind`` ``"left_limit"``, is called at an observed communication point where a component
handled an event exactly at that time (a Model Exchange component's state, time or step event at
the end of its step: :meth:`cosim.fmi.slave.Slave.left_limits`), just before that point's
``step`` event and with the same ``time`` and ``step``. During the call the published values hold,
for the outputs of the components that had the event, their values just before it (the left
limits), and the other outputs as published; after it they hold the values after the event again
(:mod:`cosim.observer.event_rows`). The default does nothing; the time-series recorder writes a row
(so the results have two rows at that time, before and after the event, as FMPy's ME results do).
It comes only to observers that want ``step`` events, and never when no event hits an observed
communication point (an input event, at a step's start, has no left limit of its own: the row of
the previous point holds it).

**Ownership**: the caller owns its observers (it makes them, and reads them after the run); the
execution only calls them, in the order given, and never keeps them past the run. An observer
reads the published values (``coupling.Y``, never reallocated) and must not call the slaves. An
exception from ``notify`` fails the run (at ``finished``: a run that had no error fails with it).

**Declarations** (class attributes): ``uniform_grid``: it needs the communication points
``start + k * base_step`` (refused with an algorithm whose grid is not uniform); ``every_step``:
it wants the ``"step"`` events (False: it can run beside the compiled loop, which gives only the
other events). :meth:`Observer.variables` names the values it reads, so the master publishes them.
"""
from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

__all__ = ["Observer", "RunEvent", "EVENTS"]

EVENTS = ("prepared", "initialized", "step", "progress", "finished")


class RunEvent(NamedTuple):
    """What happened (``kind``, one of :data:`EVENTS`), at ``time`` [s] and base step ``step``;
    ``fraction`` (0..1) of the run for ``progress``; the :class:`cosim.execution.Execution`."""

    kind: str
    time: float
    step: int
    execution: Any
    fraction: float = 0.0


class Observer:
    """Base of the observers (module docstring)."""

    uniform_grid: ClassVar[bool] = False
    every_step: ClassVar[bool] = True

    def variables(self, execution) -> list:
        """``[(component, Variable), ...]`` the observer reads from the published values (called once
        at preparation, before the coupling is built); default none."""
        return []

    def notify(self, event: RunEvent) -> None:
        raise NotImplementedError

    def left_limit(self, event: RunEvent) -> None:
        """The published values just before an event at ``event.time`` [s] (module docstring);
        default: nothing."""
