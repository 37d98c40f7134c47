"""Slaves: one FMU instance behind an array-batched interface.

:class:`Slave` is the interface the algorithms use. It is deliberately coarse and array-based
so that another implementation runs the FMU in a worker process (:class:`cosim.fmi.worker.WorkerSlave`,
``--isolate``) without any change to the algorithms:

* lifecycle: ``instantiate``, ``setup_experiment``, ``enter_initialization_mode``,
  ``exit_initialization_mode``, ``terminate``, ``free``;
* generic access by type and value-reference lists (parameters, start values; not the hot path):
  ``set_values(kind, vrs, values)``, ``get_values(kind, vrs)``;
* the hot path, bound once to numpy arrays owned by the master (:meth:`Slave.bind`):
  ``write_inputs()`` pushes the bound input arrays into the FMU, ``do_step(t, h)`` advances it
  (times in seconds), ``read_outputs()`` pulls the bound output variables into the output arrays;
* FMU state: ``get_state``, ``set_state``, ``free_state``;
* what a slave can do beyond that is declared, not probed: :attr:`Slave.capabilities`
  (:class:`Capabilities`: the interface, FMU state, a solver of the master with its maximum step
  and limits, left limits at events, the compiled loop), and ``record()`` (None or what run.json
  files under the interface).

:class:`FMUSlave` implements it in-process by composition: a binding of the FMU's FMI version
(:class:`cosim.fmi.fmi2_binding.FMI2Binding`, :class:`cosim.fmi.fmi3_binding.FMI3Binding`: the library,
the project's function table, one status check per call, the values and the bound buffers)
driven by a strategy of its interface (:class:`cosim.fmi.cs_stepping.CoSimulationStepping`,
:class:`cosim.fmi.me_integration.ModelExchangeIntegration`).

This module also re-exports, from where they live, the names first defined here:
:func:`describe_fmu`, :class:`FMUDescription`, :class:`Variable`, :func:`check_model_description`
(:mod:`cosim.fmi.fmu_description`), :data:`STATUS_NAMES` (:mod:`cosim.fmi.fmi_logging`), :data:`KINDS`
and :func:`utf8_text` (:mod:`cosim.fmi.fmi_binding`) and the error types :class:`CosimError`,
:class:`SlaveError`, :class:`FMIStatusError` (:mod:`cosim.errors`).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from .cs_stepping import CoSimulationStepping
from ..errors import CosimError, FMIStatusError, SlaveError
from .fmi2_binding import FMI2Binding
from .fmi3_binding import FMI3Binding
from .fmi_binding import KINDS, utf8_text
from .fmi_logging import STATUS_NAMES, function_name
from .fmu_description import FMUDescription, Variable, check_model_description, describe_fmu
from .me_integration import ModelExchangeIntegration
from ..run_state import CALL

__all__ = ["CosimError", "SlaveError", "FMIStatusError", "Variable", "FMUDescription", "describe_fmu",
           "check_model_description", "Capabilities",
           "Slave", "FMUSlave", "KINDS", "STATUS_NAMES", "utf8_text"]


@dataclass(frozen=True)
class Capabilities:
    """What a slave can do beyond the :class:`Slave` interface's core, declared by the slave."""

    #: "CoSimulation" (the FMU steps itself) or "ModelExchange" (the master integrates it)
    interface: str
    #: get_state / set_state / free_state work (the FMU can get and set its state)
    state: bool = False
    #: a solver of the master: ``set_max_step`` and ``set_me_limits`` apply
    solver: bool = False
    #: ``left_limits(t)`` can give the outputs from just before an event
    left_limits: bool = False
    #: ``loop_handles()`` gives the compiled loop (:mod:`cosim.native`) every FMI call to make, the step
    #: included (a Model Exchange slave's step is the master's solver, which the loop calls back into
    #: Python: :mod:`cosim.native.python_slaves`)
    compiled_loop: bool = False
    #: the FMU runs in a worker process of its own (:mod:`cosim.fmi.worker`)
    isolated: bool = False

    @classmethod
    def of(cls, description, isolated: bool = False) -> "Capabilities":
        """The capabilities of a slave of ``description`` (its interface the one it runs with),
        in this process or in a worker process (``isolated``: no compiled loop)."""
        me = description.interface == "ModelExchange"
        return cls(description.interface, state=bool(description.can_get_set_state), solver=me, left_limits=me,
                   compiled_loop=not isolated, isolated=isolated)


# ---- the slave interface ---------------------------------------------------------------------------

class Slave(ABC):
    """One FMU instance, driven by the master through arrays (see the module docstring).

    ``bind(inputs, outputs)`` takes, per kind (``"Real"``, ``"Integer"``, ``"Boolean"``), a pair
    ``(value_references, buffer)`` of equal-length 1-D numpy arrays; the buffers (views into the
    master's arrays, dtype :data:`KINDS`) stay bound for the whole run: ``write_inputs`` reads the
    input buffers, ``read_outputs`` fills the output buffers in place.
    """

    name: str
    description: FMUDescription
    #: [s] after ``do_step`` returned False (the FMU terminated): the time up to which the FMU
    #: completed that step (FMI 2.0 fmi2LastSuccessfulTime, FMI 3.0 doStep's lastSuccessfulTime,
    #: Model Exchange the time it asked to terminate at); None: not known
    last_successful_time: float | None = None
    #: [s] with ``capabilities.left_limits``: the end of the last step if the slave handled an
    #: event there (its outputs from just before it are kept: ``left_limits``); else None
    left_time: float | None = None

    @cached_property
    def capabilities(self) -> Capabilities:
        """What this slave can do beyond the interface's core (:class:`Capabilities`): by default
        those of its ``description`` in this process."""
        return Capabilities.of(self.description)

    @abstractmethod
    def instantiate(self, logging_on: bool = False) -> None: ...

    @abstractmethod
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None: ...

    @abstractmethod
    def enter_initialization_mode(self) -> None: ...

    @abstractmethod
    def exit_initialization_mode(self) -> None: ...

    @abstractmethod
    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None: ...

    @abstractmethod
    def get_values(self, kind: str, vrs: Sequence[int]) -> list: ...

    @abstractmethod
    def bind(self, inputs: dict[str, tuple[np.ndarray, np.ndarray]],
             outputs: dict[str, tuple[np.ndarray, np.ndarray]]) -> None: ...

    @abstractmethod
    def write_inputs(self) -> None: ...

    @abstractmethod
    def do_step(self, t: float, h: float) -> bool:
        """Advance from ``t`` by ``h``. True: done; False: the FMU has terminated (fmi2Discard with
        fmi2Terminated true). Raises FMIStatusError for any other failure."""

    @abstractmethod
    def read_outputs(self) -> None: ...

    def set_max_step(self, max_step: float) -> None:
        """The largest internal step [s] of the master's solver of a Model Exchange component
        (before ``exit_initialization_mode``); SlaveError for a slave without one
        (``capabilities.solver`` false)."""
        raise SlaveError(f"component '{self.name}': runs without a solver of the master (not Model Exchange); "
                         f"a maximum solver step does not apply", self.name)

    def set_me_limits(self, limits) -> None:
        """The bounds of a Model Exchange component's work (:class:`cosim.fmi.me_limits.MELimits`;
        before ``exit_initialization_mode``); SlaveError for a slave without a solver."""
        raise SlaveError(f"component '{self.name}': runs without a solver of the master (not Model Exchange); "
                         f"the Model Exchange limits do not apply", self.name)

    def left_limits(self, t: float) -> dict[str, np.ndarray] | None:
        """``{kind: values}`` of the bound outputs just before an event the last step handled at
        its end, if that end is ``t`` [s]; None if it handled none there (always None without
        ``capabilities.left_limits``)."""
        return None

    def get_state(self) -> Any:
        raise SlaveError(f"component '{self.name}': FMU state is not supported by this slave", self.name)

    def set_state(self, state: Any) -> None:
        raise SlaveError(f"component '{self.name}': FMU state is not supported by this slave", self.name)

    def free_state(self, state: Any) -> None:
        pass

    @abstractmethod
    def terminate(self) -> None: ...

    @abstractmethod
    def free(self) -> None: ...

    def recent_log(self) -> list[str]:
        """The FMU's most recent log messages (for error reports)."""
        return []

    def record(self) -> dict | None:
        """What run.json keeps of this slave's run, filed under its interface
        (``capabilities.interface``: ``model_exchange`` or ``co_simulation``): a Model Exchange
        slave's solver, statistics and event log, a Co-Simulation slave's events; None: nothing."""
        return None


class FMUSlave(Slave):
    """An FMU in this process (FMI 2.0 or 3.0, Co-Simulation or Model Exchange), loaded with FMPy.

    ``FMUSlave(name, path, description=None, interface=None, max_step=None)``: ``interface``
    ("CoSimulation", "ModelExchange"; None: the description's) picks the strategy, the FMU's
    FMI version the binding; the binding extracts the FMU (a temporary folder, removed at process
    exit) and loads its shared library; ``instantiate`` creates the instance named ``name``.
    ``max_step`` [s]: a Model Exchange component's largest solver step (None: a fiftieth of the
    experiment).
    """

    def __init__(self, name: str, path, description: FMUDescription | None = None,
                 interface: str | None = None, max_step: float | None = None):
        self.name = name
        description = description or describe_fmu(path)
        if interface is not None or description.interface == "ModelExchange":
            description = description.for_interface(interface or description.interface)
        self.description = description
        CALL.now = (name, "loading its shared library")
        # the call in progress of the hot path (cosim.run_state.CALL), in the FMI version's names
        self._busy_set, self._busy_get, self._busy_step, self._busy_instantiate = (
            (name, function_name(f, description)) for f in ("fmi2Set* (its inputs)", "fmi2Get* (its outputs)",
                                                            "fmi2DoStep", "fmi2Instantiate"))
        version = FMI3Binding if str(description.fmi_version).startswith("3") else FMI2Binding
        self.binding = version(name, description)
        if description.interface == "ModelExchange":
            self.strategy = ModelExchangeIntegration(self.binding, max_step)
        else:
            self.strategy = CoSimulationStepping(self.binding)

    @property
    def unzip_dir(self) -> str:
        """The folder the FMU was extracted to (removed at process exit: :data:`cosim.files.tempdirs.TEMP`)."""
        return self.binding.unzip_dir

    @property
    def last_successful_time(self) -> float | None:
        return self.strategy.last_successful_time

    @property
    def left_time(self) -> float | None:
        return self.strategy.left_time

    def recent_log(self) -> list[str]:
        return list(self.binding.log)

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
        CALL.now = self._busy_instantiate
        self.binding.instantiate(logging_on)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self.strategy.setup_experiment(start_time, stop_time, tolerance)

    def enter_initialization_mode(self) -> None:
        self.binding.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.strategy.exit_initialization_mode()

    def set_max_step(self, max_step: float) -> None:
        if not self.capabilities.solver:
            return super().set_max_step(max_step)
        self.strategy.set_max_step(max_step)

    def set_me_limits(self, limits) -> None:
        if not self.capabilities.solver:
            return super().set_me_limits(limits)
        self.strategy.set_me_limits(limits)

    def terminate(self) -> None:
        self.binding.terminate()

    def free(self) -> None:
        self.strategy.free()
        self.binding.free()

    # ---- generic access
    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        self.binding.set_values(kind, vrs, values)

    def get_values(self, kind: str, vrs: Sequence[int]) -> list:
        return self.binding.get_values(kind, vrs)

    # ---- the hot path
    def bind(self, inputs, outputs) -> None:
        self.binding.bind(inputs, outputs)
        self.strategy.bind(inputs, outputs)

    def write_inputs(self) -> None:
        CALL.now = self._busy_set
        self.binding.write_inputs()

    def read_outputs(self) -> None:
        CALL.now = self._busy_get
        self.binding.read_outputs()

    def do_step(self, t: float, h: float) -> bool:
        CALL.now = self._busy_step
        return self.strategy.do_step(t, h)

    def left_limits(self, t: float):
        return self.strategy.left_limits(t)

    # ---- for the compiled loop (cosim.native), which calls the same FMI functions itself
    def loop_handles(self) -> tuple:
        """``(component, fmi2DoStep, writers, readers)`` for :mod:`cosim.native` (with
        ``capabilities.compiled_loop``): the fmi2Component handle, the ctypes fmi2DoStep function,
        and per batch of ``write_inputs``/``read_outputs`` a tuple ``(function, vr array, n, buffer
        pointer, kind, vrs, buffer)`` (valid after ``bind``)."""
        return self.binding.loop_handles()

    def writer_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``write_inputs`` (for the compiled loop,
        :mod:`cosim.native`, which calls the same fmi2Set* functions): what write_inputs does."""
        self.binding.writer_status(j, st)

    def reader_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``read_outputs`` (see writer_status)."""
        self.binding.reader_status(j, st)

    def step_status(self, st: int, t: float, h: float) -> bool:
        """The outcome of a doStep from ``t`` by ``h`` [s] that the compiled loop made with status
        ``st`` (FMI 2.0: a non-OK status; FMI 3.0: also OK with flags to handle): True go on (after
        any event handling), False the FMU terminated, else raises FMIStatusError."""
        return self.strategy.step_status(st, t, h)

    # ---- FMU state
    def get_state(self):
        if not self.capabilities.state:
            return super().get_state()
        return self.strategy.get_state()

    def set_state(self, state) -> None:
        if not self.capabilities.state:
            return super().set_state(state)
        self.strategy.set_state(state)

    def free_state(self, state) -> None:
        self.strategy.free_state(state)

    def record(self) -> dict | None:
        return self.strategy.record()

    def __repr__(self) -> str:
        return f"FMUSlave({self.name!r}, {self.description.path!r}, {self.description.interface})"
