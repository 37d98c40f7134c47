"""Signal sources: constant, step and piecewise-linear table, each with the unit you give.

A source's output unit is part of its class (ports are declared on classes), so
these functions create (and cache) one small class per unit.
"""
from __future__ import annotations

import bisect
from typing import Sequence

from ..core import Block, BlockError, Output, Parameter

_classes: dict[tuple[str, str], type] = {}


def _source_class(kind: str, unit: str, base: type) -> type:
    key = (kind, unit)
    if key not in _classes:
        attrs = {"y": Output(unit, description=f"{kind} signal [{unit}]")}
        if kind != "Table":
            attrs.update({name: Parameter(unit, 0.0, description=f"{name} [{unit}]")
                          for name in base.value_parameters})
        _classes[key] = type(f"{kind}_{unit.replace('/', '_per_').replace('.', '_')}", (base,), attrs)
    return _classes[key]


class _Constant(Block):
    """y = value."""

    value_parameters = ("value",)

    def outputs(self, t, x, u):
        return (self.value,)


class _Step(Block):
    """y = before for t < at, after for t >= at."""

    value_parameters = ("before", "after")
    at = Parameter("s", 0.0, description="step time [s]")

    def initial_memory(self):
        return {"value": self.after if self.at <= 0.0 else self.before}

    def outputs(self, t, x, u):
        return (self.memory["value"],)

    def time_events(self):
        return (self.at,)

    def on_time_event(self, t):
        self.memory["value"] = self.after


class _Table(Block):
    """Piecewise-linear interpolation of (times, values), held constant outside."""

    value_parameters = ()

    def __init__(self, name: str, times: Sequence[float], values: Sequence[float]):
        super().__init__(name)
        self._t = [float(v) for v in times]
        self._v = [float(v) for v in values]
        if len(self._t) != len(self._v) or not self._t:
            raise BlockError(f"block '{name}': table needs equally many times and values (got "
                             f"{len(self._t)} and {len(self._v)})")
        if any(b < a for a, b in zip(self._t, self._t[1:])):
            raise BlockError(f"block '{name}': table times must not decrease")

    def outputs(self, t, x, u):
        ts, vs = self._t, self._v
        if t <= ts[0]:
            return (vs[0],)
        if t >= ts[-1]:
            return (vs[-1],)
        i = bisect.bisect_right(ts, t) - 1
        w = (t - ts[i]) / (ts[i + 1] - ts[i])
        return (vs[i] + w * (vs[i + 1] - vs[i]),)


def constant(name: str, value: float, unit: str = "1") -> Block:
    """A block with one output ``y`` = ``value`` [unit]."""
    return _source_class("Constant", unit, _Constant)(name, value=value)


def step(name: str, before: float, after: float, at: float, unit: str = "1") -> Block:
    """A block with one output ``y`` stepping from ``before`` to ``after`` at time ``at`` [s]."""
    return _source_class("Step", unit, _Step)(name, before=before, after=after, at=at)


def table(name: str, times: Sequence[float], values: Sequence[float], unit: str = "1") -> Block:
    """A block with one output ``y`` interpolating ``values`` [unit] linearly over ``times`` [s]."""
    return _source_class("Table", unit, _Table)(name, times, values)
