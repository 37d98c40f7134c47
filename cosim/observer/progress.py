"""The progress display as an observer: a callback ``f(fraction, time)`` called at the
``"progress"`` events (about every 0.2 s of wall time, and 1.0 at completion)."""
from __future__ import annotations

from typing import Callable

from .base import Observer, RunEvent

__all__ = ["ProgressObserver"]


class ProgressObserver(Observer):
    """``callback(fraction, t)``: fraction of the run done (0..1) and the simulation time [s]."""

    every_step = False

    def __init__(self, callback: Callable[[float, float], None]):
        self.callback = callback

    def notify(self, event: RunEvent) -> None:
        if event.kind == "progress":
            self.callback(event.fraction, event.time)
