"""The designs of a sweep: which factor values each run gets.

A design is a function ``(factors, samples, seed) -> [{factor name: value}]`` of the raw values
(relative deviations still relative, see :meth:`cosim_sweep.Sweep.points`); a factor missing from a
point is at its base value. ``DESIGNS`` maps the names a sweep file gives (``[design] kind``) to
them; a design that always includes the base point says so (``centre``), the others add it when
the file asks (``centre = true``).

The points are counted before any is made (:func:`count_points`): a design of more than
:data:`MAX_POINTS` runs (``COSIM_MAX_SWEEP_POINTS``, default one million) is refused in one line,
so three factors of 1000 values (1e9 runs) or ``samples = 1e12`` fail at once, not with a
MemoryError.
"""
from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

from .errors import SweepError

__all__ = ["Design", "DESIGNS", "design_points", "count_points", "MAX_POINTS"]

#: the most runs a sweep's design may have; override with COSIM_MAX_SWEEP_POINTS
MAX_POINTS = int(os.environ.get("COSIM_MAX_SWEEP_POINTS", "1000000"))


def grid(factors: Sequence, samples: int, seed: int | None) -> list[dict]:
    """The full factorial of the factors' ``values``."""
    names = [f.name for f in factors]
    return [dict(zip(names, combo)) for combo in itertools.product(*(f.levels() for f in factors))]


def random_draws(factors: Sequence, samples: int, seed: int | None) -> list[dict]:
    """``samples`` draws (numpy ``default_rng(seed)``), each factor from its distribution (a
    factor with ``values``: one of them), factor after factor."""
    rng = np.random.default_rng(seed)
    columns = [f.draw(rng, samples) for f in factors]
    names = [f.name for f in factors]
    return [dict(zip(names, row)) for row in zip(*columns)] if columns else [{} for _ in range(samples)]


def one_at_a_time(factors: Sequence, samples: int, seed: int | None) -> list[dict]:
    """The base point, then each factor through its ``values`` with the others at base."""
    return [{}] + [{f.name: v} for f in factors for v in f.levels()]


def _levels(factors: Sequence) -> list[int]:
    """The number of values of each factor (1 for a distribution: refused when the points are made)."""
    return [len(f.values) if f.values is not None else 1 for f in factors]


@dataclass(frozen=True)
class Design:
    """A design: its ``points`` function, whether those include the base point already, and
    ``count(factors, samples)``, the number of points without making them."""

    points: Callable[[Sequence, int, "int | None"], list[dict]]
    centre: bool = False
    count: Callable[[Sequence, int], int] = lambda factors, samples: 0


DESIGNS: Mapping[str, Design] = MappingProxyType({
    "grid": Design(grid, count=lambda factors, samples: math.prod(_levels(factors))),
    "random": Design(random_draws, count=lambda factors, samples: samples),
    "one-at-a-time": Design(one_at_a_time, centre=True, count=lambda factors, samples: 1 + sum(_levels(factors))),
})


def count_points(kind: str, factors: Sequence, samples: int = 0, centre: bool = False,
                 limit: int | None = None) -> int:
    """The number of runs of the design ``kind`` (the base point included when ``centre``),
    counted without making them; ValueError (a SweepError, :mod:`cosim_sweep.errors`) over
    ``limit`` (:data:`MAX_POINTS`)."""
    limit = MAX_POINTS if limit is None else limit
    design = DESIGNS[kind]
    n = design.count(factors, samples) + (1 if centre and not design.centre else 0)
    if n > limit:
        sizes = " x ".join(map(str, _levels(factors))) if kind == "grid" else f"samples = {samples}"
        raise SweepError(f"[design] kind = {kind!r} makes {n:.4g} runs ({sizes}), more than the limit of {limit} "
                         f"(set COSIM_MAX_SWEEP_POINTS to raise it)")
    return n


def design_points(kind: str, factors: Sequence, samples: int = 0, seed: int | None = None,
                  centre: bool = False) -> list[dict]:
    """The raw factor values of each run of the design ``kind``, the base point first when
    ``centre`` (once, also for a design that has it anyway)."""
    design = DESIGNS[kind]
    count_points(kind, factors, samples, centre)
    pts = design.points(factors, samples, seed)
    return ([{}] + pts) if centre and not design.centre else pts
