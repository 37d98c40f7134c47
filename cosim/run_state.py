"""The run's record: what the execution fills as it runs, and what everyone else reads.

:class:`RunRecord` is the one contract between a run (:class:`cosim.execution.Execution`) and what
watches or reports it: the observers (:class:`cosim.observer.RunEvent` carries it), ``run.json``
(:func:`cosim.provenance.run_record`), the accuracy warnings, the error estimate and the exit report
of an FMU that ends the process (:func:`cosim.lifecycle.exit_report`). Only the execution writes
it; nobody reads the execution's attributes or its stack frames.

* time: ``grid`` (:class:`cosim.algorithm.grid.TimeGrid`, once prepared), ``step`` (the base steps
  done; the loops keep it current at every step) and :attr:`RunRecord.time` [s];
* the published values with their index (:class:`Published`: the master's arrays by kind, never
  reallocated, and ``(component, variable) -> (kind, position)``);
* the components (:class:`ComponentRecord`: description, step multiple, interface, isolation, a
  reader of values the master does not exchange, their statistics);
* the status (``created``, ``prepared``, ``initialized``, ``completed``, ``terminated``,
  ``interrupted``, ``failed``), the error, the engine, the settings with their origins;
* the FMI call in progress (:class:`CallInProgress`), kept as data: a slave's call wrapper sets
  :data:`CALL` before each FMI call it makes (component and FMI function), the compiled loop keeps
  its own (``busy_slave``/``busy_op``) and is consulted through :attr:`CallInProgress.native`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

__all__ = ["RunRecord", "Published", "ComponentRecord", "CallInProgress", "CALL", "NATIVE_OPS"]

#: the compiled loop's op codes (cosim/native/loop.c OP_SET, OP_GET, OP_STEP and the variable step's
#: OP_GET_STATE, OP_SET_STATE, OP_FREE_STATE) as FMI 2.0 calls
NATIVE_OPS = {0: "fmi2Set* (its inputs)", 1: "fmi2Get* (its outputs)", 2: "fmi2DoStep", 3: "fmi2GetFMUstate",
              4: "fmi2SetFMUstate", 5: "fmi2FreeFMUstate"}


class CallInProgress:
    """The FMI call the process is in: ``now`` = ``(component, FMI function)`` of the last call a
    slave started (None before any), set by the slaves' call wrappers; ``native``: the compiled
    loop while it runs (its ``busy_slave``, ``busy_op`` and ``k`` are the call in progress there),
    set by the execution. One per process: an FMU that calls ``exit()`` ends the whole process."""

    __slots__ = ("now", "native", "names")

    def __init__(self):
        self.now: tuple[str, str] | None = None
        self.native = None
        self.names: Sequence[str] = ()

    def current(self) -> tuple[str | None, str | None, int | None]:
        """``(component, FMI function, base step of the compiled loop or None)``."""
        loop = self.native
        if loop is not None and loop.busy_slave >= 0:
            return self.names[loop.busy_slave], NATIVE_OPS.get(loop.busy_op), loop.k
        comp, call = self.now if self.now is not None else (None, None)
        return comp, call, None


#: the process's call in progress (see :class:`CallInProgress`)
CALL = CallInProgress()


@dataclass
class Published:
    """The published values: ``values[kind]`` (the master's output array of that kind, filled by
    the slaves' ``read_outputs``, never reallocated: hold it) and ``index[(component, variable)] =
    (kind, position)``."""

    values: dict[str, np.ndarray]
    index: dict[tuple[str, str], tuple[str, int]]

    def value(self, component: str, variable: str):
        kind, i = self.index[(component, variable)]
        return self.values[kind][i]


@dataclass
class ComponentRecord:
    """One component: ``name``, ``description`` (:class:`cosim.fmi.fmu_description.FMUDescription`),
    ``interface`` (``CoSimulation``/``ModelExchange``), ``multiple`` (its step multiple), ``read``
    (``read(kind, value_references) -> values``: the current values of variables the master does not
    exchange, String and Binary) and ``statistics`` (``() -> dict``: what its interface reports for
    ``run.json``, e.g. an ME component's events and solver steps; None: nothing)."""

    name: str
    description: Any
    interface: str
    multiple: int
    read: Callable[[str, Sequence[int]], list]
    statistics: Callable[[], dict] | None = None
    #: the key of run.json under which ``statistics`` is filed (None: none)
    statistics_key: str | None = None


@dataclass
class RunRecord:
    """The record of one run (module docstring). Fields before preparation: the ``system``, the
    resolved ``settings`` (:class:`cosim.run_settings.RunSettings`), the ``algorithm`` object (its
    declared interface: name, options, ``uniform_grid``, :meth:`~cosim.algorithm.Algorithm.report`),
    ``parameters``, ``output_dir``, ``record_every``, ``given_by``, ``initialization`` (its name)."""

    system: Any
    settings: Any
    algorithm: Any
    parameters: dict
    output_dir: Path | None
    record_every: int
    given_by: str
    initialization: str
    isolated: dict = field(default_factory=dict)
    interfaces: dict = field(default_factory=dict)
    status: str = "created"
    step: int = 0
    grid: Any = None
    check: Any = None
    experiment: Any = None
    tolerances: dict = field(default_factory=dict)
    start_time: float | None = None   # [s] the experiment's, once prepared
    stop_time: float | None = None    # [s]
    base_step: float | None = None    # [s]
    multiples: dict | None = None
    published: Published | None = None
    components: list[ComponentRecord] = field(default_factory=list)
    recorder: Any = None              # the TimeSeriesRecorder of the result table (rows, units)
    #: commits the rows the compiled loop wrote in its current call (None: no compiled loop)
    pending_rows: Callable[[], None] | None = None
    call: CallInProgress = CALL
    engine: str | None = None
    engine_note: str | None = None
    error: Exception | None = None
    signal: str | None = None
    terminated_by: str | None = None
    wall_time_s: float = 0.0
    init_iterations: int = 0
    initialization_warnings: list = field(default_factory=list)
    accuracy_warnings: list = field(default_factory=list)
    error_estimate: dict | None = None
    provenance: dict | None = None

    @property
    def time(self) -> float | None:
        """[s] the time of the current base step (None before the run is prepared)."""
        return self.grid.time(self.step) if self.grid is not None else None

    @property
    def steps(self) -> int:
        """The base steps of the whole run (0 before it is prepared)."""
        return self.grid.steps if self.grid is not None else 0

    def component(self, name: str) -> ComponentRecord:
        return next(c for c in self.components if c.name == name)
