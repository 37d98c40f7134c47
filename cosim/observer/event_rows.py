"""The left limits of events at communication points, shown to the observers: :class:`EventRows`.

A Model Exchange slave that handled an event exactly at the end of its step keeps its outputs
from just before it (:meth:`cosim.fmi.slave.Slave.left_limits`, also through the worker process:
:meth:`cosim.fmi.worker.IsolatedMESlave.left_limits`). At an observed communication point the master
calls :meth:`EventRows.observe` before the point's ``step`` event: if any slave has left limits at
that time, their values are written into the slave's slices of the published arrays
(``coupling.Y``), each observer's :meth:`cosim.observer.base.Observer.left_limit` is called, and the
published values after the event are put back. Without such a slave (no ME component) the master
has no EventRows at all (:func:`event_rows_for` gives None), so nothing is done per point.
"""
from __future__ import annotations

from typing import Sequence

from .base import Observer, RunEvent

__all__ = ["EventRows", "event_rows_for"]


class EventRows:
    """The slaves that may have left limits, with their slices of the published arrays
    (``coupling.Y``): ``sources`` = ``[(slave, {kind: slice}), ...]``. ``shown``: how many
    communication points had left limits."""

    def __init__(self, published: dict, sources: Sequence[tuple]):
        self.published = published
        self.sources = list(sources)
        self.shown = 0

    def observe(self, event: RunEvent, observers: Sequence[Observer]) -> bool:
        """At the communication point of the ``step`` event ``event``: the ``left_limit`` calls of
        ``observers`` if a slave handled an event at ``event.time`` (module docstring); True if so."""
        t = event.time
        after = []
        for slave, slices in self.sources:
            if slave.left_time is None:           # no event at the end of its last step
                continue
            left = slave.left_limits(t)
            if not left:
                continue
            for kind, values in left.items():
                y, sl = self.published[kind], slices[kind]
                after.append((y, sl, y[sl].copy()))
                y[sl] = values
        if not after:
            return False
        self.shown += 1
        shown = RunEvent("left_limit", t, event.step, event.execution, event.fraction)
        try:
            for o in observers:
                o.left_limit(shown)
        finally:
            for y, sl, values in after:
                y[sl] = values
        return True


def event_rows_for(execution) -> EventRows | None:
    """The EventRows of a prepared execution (its coupling built): None if no slave declares
    ``capabilities.left_limits`` (``left_limits(t)``, and ``left_time``, the end of its last step
    if it had an event there, else None) or none of those publishes an output."""
    c = execution.coupling
    sources = [(s, {k: sl for k, sl in io.out_slices.items() if sl.stop > sl.start})
               for s, io in zip(c.slaves, c.io) if s.capabilities.left_limits]
    sources = [(s, slices) for s, slices in sources if slices]
    return EventRows(c.Y, sources) if sources else None
