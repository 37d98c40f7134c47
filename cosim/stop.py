"""The stop request: what the signal handlers of a run set (:func:`cosim.lifecycle.stop_on_signals`)
and what the code deep inside a step reads (the FMI bindings, the Model Exchange solver), which
raises :class:`StopSignal`. A leaf module: the slaves need it without the run's lifecycle.
"""
from __future__ import annotations

import signal

__all__ = ["StopRequest", "StopSignal", "SIGNALLED"]


class StopRequest:
    """What the signal handlers set: ``signum`` (None until a stop signal arrived)."""

    def __init__(self):
        self.signum: int | None = None

    @property
    def name(self) -> str | None:
        """The signal's name, e.g. ``"SIGTERM"`` (None: no signal)."""
        return None if self.signum is None else signal.Signals(self.signum).name


class StopSignal(BaseException):
    """A stop signal arrived while the master computed inside one step (the ME solver's callbacks,
    its event loop): raised there and caught by the stepping loop, which ends the run at that
    step's start. A BaseException, so that no ``except Exception`` on the way turns it into a failure."""


#: the stop signal of the running :func:`stop_on_signals` (``signum``; None: none), for the code
#: deep inside a step that cannot be handed the run's :class:`StopRequest`
SIGNALLED = StopRequest()
