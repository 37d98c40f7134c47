"""FMI 3.0 Model Exchange slaves: an FMI 3.0 ME FMU integrated by the master.

:class:`FMI3MESlave` is the master's Model Exchange machinery (:class:`cosim.me_slave.ModelExchange`:
CVODE, state, time, step and input events, the free-running path without inputs, left limits,
FMU state with the solver's own, ``record()``) on an :class:`cosim.fmi3_slave.FMI3Slave` (FMPy's
``fmpy.fmi3.FMU3Model`` loaded, array elements mapped to whole-array typed calls, shadow values,
fmi3GetFMUState/SetFMUState). What is FMI 3.0's own:

* fmi3InstantiateModelExchange (visible false);
* fmi3EnterInitializationMode carries the tolerance, start and stop time (from ``setup_experiment``);
* the function names of :data:`cosim.me_integrator.FMI3_FUNCTIONS` (fmi3SetTime,
  fmi3SetContinuousStates, fmi3GetContinuousStateDerivatives, fmi3GetEventIndicators, ...;
  fmi3CompletedIntegratorStep's flags are C bools);
* the event iteration: fmi3EnterEventMode (no arguments), fmi3UpdateDiscreteStates until no
  discrete state needs an update (:meth:`cosim.fmi3_slave.FMI3Slave._discrete_iteration`, at most
  :data:`cosim.fmi3_slave.MAX_EVENT_ITERATIONS` calls), its ``nextEventTime`` kept,
  fmi3EnterContinuousTimeMode; ``terminateSimulation`` ends the run cleanly; the solver is always
  re-initialized after an event (so ``valuesOfContinuousStatesChanged`` and
  ``nominalsOfContinuousStatesChanged`` need no handling of their own);
* the left limits are read with the output plan's calls into blocks of their own, scattered into
  :attr:`left` like ``read_outputs`` scatters into the master's buffers.

Times in seconds.
"""
from __future__ import annotations

import numpy as np

from .me_integrator import FMI3_FUNCTIONS
from .me_slave import ModelExchange
from .fmi3_slave import FMI3Slave

__all__ = ["FMI3MESlave"]


class FMI3MESlave(ModelExchange, FMI3Slave):
    """An FMI 3.0 Model Exchange FMU in this process (see the module docstring)."""

    fmpy_class = "FMU3Model"
    me_functions = FMI3_FUNCTIONS
    instantiate_function = "fmi3InstantiateModelExchange"

    def __init__(self, name: str, path, description=None, max_step: float | None = None):
        super().__init__(name, path, description, max_step)
        self._event_mode = False            # hasEventMode is Co-Simulation's (FMI3Slave)
        self._left_reads: list = []         # (function, name, vr, n, block, pointer, [(left, js, pos)])

    def _instantiate_options(self) -> dict:
        return {}

    def _event_iteration(self, enter: bool = True) -> bool:
        """The FMI 3.0 event iteration at the current time; False if the FMU asks to terminate."""
        if enter:
            self._fmi("fmi3EnterEventMode")
        terminate, next_event, _ = self._discrete_iteration(self._t)
        if terminate:
            return False
        self._fmi("fmi3EnterContinuousTimeMode")
        self._next_event = next_event
        return True

    def bind(self, inputs, outputs) -> None:
        """:meth:`cosim.fmi3_slave.FMI3Slave.bind`, and the left limits' buffers and calls."""
        super().bind(inputs, outputs)
        left_of = {id(buf): np.empty_like(buf) for kind, (ids, buf) in outputs.items() if len(ids)}
        self.left = {kind: left_of[id(buf)] for kind, (ids, buf) in outputs.items() if len(ids)}
        self._left_reads = []
        for f, fname, vr, n, block, ptr, entries in self._reads:
            own = np.empty_like(block)
            self._left_reads.append((f, fname, vr, n, own, own.ctypes.data_as(type(ptr)),
                                     [(left_of[id(buf)], js, pos) for buf, js, pos, lo_hi, names in entries]))

    def _keep_left_limits(self, t: float) -> None:
        """Read the bound outputs before the event at the step's end ``t`` [s] into :attr:`left`."""
        comp = self._comp
        for f, fname, vr, n, block, ptr, entries in self._left_reads:
            st = f(comp, vr, n, ptr, len(block))
            if st:
                self._check(fname, st, [self._arrays[r][2] for r in vr])
            for left, js, pos in entries:
                left[js] = block[pos]
        self.left_time = t

    def __repr__(self) -> str:
        return f"FMI3MESlave({self.name!r}, {self.description.path!r})"
