"""The time-series recorder as an observer: which variables are recorded, and a row at each
observed communication point into a :class:`cosim.observer.recorder.TimeSeriesRecorder`.

``record``: ``["Component.variable", "Component.*", "*"]``; default (None) every connected
output, every output when nothing is connected. String and Binary variables (not exchanged) are
read from their slave at each row (value columns of the recorder). ``output_dir=None`` keeps the rows in memory only.
The compiled loop writes this observer's rows itself (:mod:`cosim.native.plan`), the same rows.
With an algorithm whose grid is not uniform (``uniform_grid = False``, declared on
:class:`cosim.algorithm.Algorithm`; every ``step`` event is one of its points: the variable-step
master's accepted points) the rows have a last column ``step_size`` [s], the communication step
that ended at the row (0 at the first row).

At an event at an observed communication point (an ME component's, :mod:`cosim.observer.event_rows`)
the observer's :meth:`TimeSeriesObserver.left_limit` records a row of the values just before the
event, then the ``step`` event the row after it: two rows with the same time (and the same
``step_size``), in memory, the CSV and the Parquet file alike. Time is then non-decreasing, not
increasing; nothing changes where no event hits a communication point.
"""
from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np

from ..errors import SystemStructureError
from ..fmi.slave import KINDS
from ..ssp.system_check import close_matches
from ..ssp.system_model import parse_endpoint
from .base import Observer, RunEvent
from .column_types import VALUE_TYPES, source_view
from .recorder import TimeSeriesRecorder

__all__ = ["TimeSeriesObserver"]


class TimeSeriesObserver(Observer):
    """Records the chosen variables (module docstring); ``recorder`` is the
    :class:`TimeSeriesRecorder` once the run is prepared, ``record_vars`` the ``(component,
    Variable)`` pairs recorded, ``sources`` the ``(array, index)`` of each column."""

    def __init__(self, record: Sequence[str] | None = None, output_dir: str | os.PathLike | None = None,
                 keep_in_memory: bool = True):
        self.record_request = list(record) if record else None
        self.output_dir = output_dir
        self.keep_in_memory = keep_in_memory
        self.record_vars: list[tuple[str, Any]] = []
        self.sources: list = []
        self.recorder: TimeSeriesRecorder | None = None
        self._uniform = True     # False: an algorithm without a uniform grid (a step_size column)
        self._step = np.zeros(1)  # the step_size column's value there [s]
        self._last_time = None

    def variables(self, record) -> list[tuple[str, Any]]:
        self.record_vars = _record_list(record.system, record.check, self.record_request)
        return self.record_vars

    def notify(self, event: RunEvent) -> None:
        kind = event.kind
        if kind == "step":
            if not self._uniform:
                self._step[0] = event.time - self._last_time
                self._last_time = event.time
            self.recorder.record(event.time)
        elif kind == "initialized":
            self._last_time = event.time
            self.recorder.record(event.time)
        elif kind == "prepared":
            self._uniform = event.record.algorithm.uniform_grid
            self._open(event.record)
        elif kind == "finished" and self.recorder is not None:
            self.recorder.close()

    def left_limit(self, event: RunEvent) -> None:
        """A row of the values just before the event at ``event.time`` [s], at a point that is recorded."""
        if not self._uniform:
            self._step[0] = event.time - self._last_time
        self.recorder.record(event.time)

    def _open(self, record) -> None:
        published = record.published
        cols, sources, units, types = [], [], [], []
        arrays = {kind: source_view(y) for kind, y in published.values.items()}     # 64-bit integers as bits
        readers = {c.name: c.read for c in record.components}
        for comp, var in self.record_vars:
            cols.append(f"{comp}.{var.name}")
            if var.kind in VALUE_TYPES:        # String, Binary: read from the FMU at each row
                sources.append(_ValueReader(readers[comp], var))
            else:
                kind, i = published.index[(comp, var.name)]
                sources.append((arrays[kind], i))
            units.append(var.unit.name if var.unit is not None else "")
            types.append(var.type)
        if not self._uniform:     # a non-uniform grid: the step that ended at each row
            cols.append("step_size")
            sources.append((self._step, 0))
            units.append("s")
            types.append("Real")
        self.sources = sources
        grid = getattr(record, "grid", None)     # uniform: a row per recorded step, the first and the last
        expected = grid.steps // record.record_every + 2 if self._uniform and grid is not None else None
        self.recorder = TimeSeriesRecorder(cols, sources, units, types, self.output_dir,
                                           keep_in_memory=self.keep_in_memory, expected_rows=expected)


class _ValueReader:
    """``f()``: the current value of a String or Binary variable of a component (a value column of
    the recorder, :class:`cosim.observer.recorder.TimeSeriesRecorder`), by the component's
    ``read(kind, value_references)`` (:class:`cosim.run_state.ComponentRecord`)."""

    def __init__(self, read, var):
        self.read, self.kind, self.vrs = read, var.kind, [var.vr]

    def __call__(self):
        return self.read(self.kind, self.vrs)[0]


def _record_list(system, rep, request) -> list[tuple[str, Any]]:
    """The ``(component, Variable)`` pairs of a record request (module docstring), their column
    names checked (:func:`_checked_columns`)."""
    return _checked_columns(_requested(system, rep, request))


def _checked_columns(pairs: list[tuple[str, Any]]) -> list[tuple[str, Any]]:
    """``pairs`` if each gives its own column ``Component.variable`` that a CSV header can hold;
    SystemStructureError naming component and variable for a name with a control character (a
    newline or carriage return would split the header) and for two pairs with one column name
    (component ``A`` variable ``b.c`` and component ``A.b`` variable ``c`` are both ``A.b.c``)."""
    seen: dict[str, tuple[str, str]] = {}
    for comp, var in pairs:
        column = f"{comp}.{var.name}"
        bad = next((ch for ch in column if ord(ch) < 32 or ord(ch) == 127), None)
        if bad is not None:
            raise SystemStructureError(f"cannot record component {comp!r} variable {var.name!r}: the name has the "
                                       f"control character {bad!r}, which a CSV header cannot hold", comp, var.name)
        if column in seen:
            a, b = seen[column]
            raise SystemStructureError(f"cannot record both component '{a}' variable '{b}' and component '{comp}' "
                                       f"variable '{var.name}': both would be the column '{column}'; record one of "
                                       f"them (--record) or rename a component", comp, var.name)
        seen[column] = (comp, var.name)
    return pairs


def _requested(system, rep, request) -> list[tuple[str, Any]]:
    """The ``(component, Variable)`` pairs of a record request (module docstring)."""
    descs = rep.descriptions
    out: list[tuple[str, Any]] = []
    seen = set()

    def add(comp, var):
        if (comp, var.name) not in seen and (var.kind in KINDS or var.kind in VALUE_TYPES):
            seen.add((comp, var.name))
            out.append((comp, var))

    if request is None:
        sources = {(link.src_component, link.src.name) for link in rep.links}
        for comp in system.components:
            for v in descs[comp.name].variables.values():
                if (comp.name, v.name) in sources or (not sources and v.causality == "output"):
                    add(comp.name, v)
        return out
    for item in request:
        if item in ("*", "*.*"):
            for comp in system.components:
                for v in descs[comp.name].outputs:
                    add(comp.name, v)
            continue
        comp, var = parse_endpoint(item)
        if comp not in descs:
            raise SystemStructureError(f"record {item}: no component named '{comp}'", comp, var)
        d = descs[comp]
        if var == "*":
            for v in d.outputs:
                add(comp, v)
            continue
        v = d.variables.get(var)
        if v is None:
            raise SystemStructureError(f"record {item}: component '{comp}' has no variable '{var}'"
                                       f"{close_matches(var, d.variables)}", comp, var)
        add(comp, v)
    return out
