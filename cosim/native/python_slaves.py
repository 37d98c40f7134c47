"""The slaves the compiled loop steps through Python: Model Exchange components.

An in-process Model Exchange :class:`cosim.fmi.slave.FMUSlave` is integrated by the master's own
solver (:class:`cosim.fmi.me_integration.ModelExchangeIntegration`: CVODE, the event iteration, the
left limits, its FMU state with the solver's bookkeeping), which is Python. The compiled loop
(``loop.c``) still makes every other call of such a slave itself, as for a Co-Simulation one: its
inputs set and its outputs read by the binding's own batches (``loop_handles()``: the fmi2Set*/fmi2Get*
or fmi3Set/Get<Type> plans that ``write_inputs``/``read_outputs`` call), in the feedthrough refresh too;
only its step, and in a variable-step run with rollback its state saves and restores, are calls back
into Python, of the slave's own methods, at the point where the Python path calls them:

* ``step(t, h)``: ``slave.do_step(t, h)``; 0 the FMU asked to terminate, 1 done, 2 done with left
  limits at the step's end (``slave.left_time`` set: an event there), which makes the compiled loop
  return ``LEFT_LIMITS`` at that communication point when it is recorded, before its row, so that the
  execution shows the observers the row before the event and the row after it as the Python loop does
  (:mod:`cosim.observer.event_rows`);
* ``get_state()``, ``set_state(state)``, ``free_state(state)``: the slave's, the states held by the
  compiled loop (:class:`cosim.native.plan.SubLoop`) as Python objects.

The calls are the Python path's, in its order, with its values (times computed by the loop as for the
Co-Simulation slaves), so the results are those of the Python loop bit for bit.
"""
from __future__ import annotations

from ..fmi.slave import FMUSlave

__all__ = ["stepped_by_python", "reason", "callbacks"]

#: the FMUSlave methods of a slave stepped through Python that the compiled loop reproduces itself
#: (its inputs and outputs); a subclass that overrides one of them runs in the Python loop
HOT_PATH = ("write_inputs", "read_outputs", "writer_status", "reader_status", "loop_handles")


def stepped_by_python(s) -> bool:
    """Whether the compiled loop steps slave ``s`` through Python (an in-process Model Exchange FMUSlave)."""
    return s.capabilities.interface == "ModelExchange"


def reason(s) -> str | None:
    """Why the compiled loop cannot run the Model Exchange slave ``s`` (None: it can)."""
    if s.capabilities.isolated:
        return (f"component '{s.name}' is a Model Exchange FMU in its own worker process (isolated), whose "
                f"inputs, outputs and steps are messages to that process")
    if not isinstance(s, FMUSlave):
        return f"component '{s.name}' is a {type(s).__name__}, not an in-process FMUSlave"
    if not s.capabilities.compiled_loop:
        return f"component '{s.name}' cannot be stepped by the compiled loop"
    for name in HOT_PATH:
        if getattr(type(s), name) is not getattr(FMUSlave, name):
            return f"component '{s.name}': {type(s).__name__} overrides FMUSlave.{name}"
    return None


def callbacks(slaves) -> tuple | None:
    """loop.c's ``python`` argument: per slave None (stepped in C) or ``(step, get_state, set_state,
    free_state)`` (module docstring); None when no slave is stepped through Python.

    Closures over one slave each, never over the plan: the C object holding them is not tracked by the
    garbage collector, so a reference back to it would be a cycle never freed."""
    out = tuple(_callbacks(s) if stepped_by_python(s) else None for s in slaves)
    return out if any(c is not None for c in out) else None


def _callbacks(s) -> tuple:
    do_step = s.do_step

    def step(t: float, h: float) -> int:
        if not do_step(t, h):
            return 0
        return 1 if s.left_time is None else 2
    return step, s.get_state, s.set_state, s.free_state
