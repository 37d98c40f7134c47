"""The Co-Simulation strategy of a slave: the FMU steps itself (its own solver), the master asks.

:class:`CoSimulationStepping` drives the binding of the FMU's version
(:class:`cosim.fmi.fmi2_binding.FMI2Binding`, :class:`cosim.fmi.fmi3_binding.FMI3Binding`): ``do_step(t,
h)`` is the binding's DoStep from ``t`` by ``h`` [s]. An FMI 3.0 FMU in event mode
(``hasEventMode``, instantiated with ``eventModeUsed``) that asks for event handling after a step
or after fmi3ExitInitializationMode gets it at once: the binding's event iteration
(fmi3EnterEventMode, fmi3UpdateDiscreteStates until no discrete state needs an update,
fmi3EnterStepMode, at most :data:`MAX_EVENT_ITERATIONS` calls); each event after a step is kept
in :attr:`CoSimulationStepping.events` (time [s], kind, iterations), which ``record()`` gives
for run.json (``co_simulation.<component>.events``).
"""
from __future__ import annotations

from typing import Any

__all__ = ["CoSimulationStepping", "MAX_EVENT_ITERATIONS"]

#: fmi3UpdateDiscreteStates calls of one event before the slave gives up
MAX_EVENT_ITERATIONS = 100


class CoSimulationStepping:
    """The Co-Simulation strategy (module docstring) over ``binding``."""

    interface = "CoSimulation"
    #: no values from just before an event (:attr:`cosim.fmi.slave.Slave.left_time`)
    left_time = None

    def __init__(self, binding):
        self.b = binding
        self.events: list[dict] = []            # {time [s], kind, iterations} of each event handled
        self._start = 0.0

    @property
    def last_successful_time(self) -> float | None:
        return self.b.last_successful_time

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start = start_time
        self.b.setup_experiment(start_time, stop_time, tolerance)

    def exit_initialization_mode(self) -> None:
        self.b.exit_initialization_mode()
        if self.b.event_mode:            # the FMU is in Event Mode now (eventModeUsed)
            self.b.event_update(self._start, False, MAX_EVENT_ITERATIONS)

    def bind(self, inputs, outputs) -> None:
        """Nothing of its own: the binding holds the bound buffers."""

    def do_step(self, t: float, h: float) -> bool:
        b = self.b
        if not b.step(t, h):
            return False
        if b.event_needed:
            terminate, _, n = b.event_update(t + h, True, MAX_EVENT_ITERATIONS)
            if terminate:
                return False
            self.events.append({"time": t + h, "kind": "event handling", "iterations": n})
        return True

    def left_limits(self, t: float) -> None:
        """None: a Co-Simulation FMU gives no values from just before an event."""
        return None

    def get_state(self) -> Any:
        return self.b.get_state()

    def set_state(self, state: Any) -> None:
        self.b.set_state(state)

    def free_state(self, state: Any) -> None:
        self.b.free_state(state)

    def free(self) -> None:
        """Nothing of its own to free."""

    def record(self) -> dict | None:
        """The events handled after a step (time [s], kind, iterations) of an FMU in event mode,
        for run.json; None for one without event mode."""
        return {"interface": "CoSimulation", "events": list(self.events)} if self.b.event_mode else None
