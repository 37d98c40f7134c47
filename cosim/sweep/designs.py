"""The designs of a sweep: which factor values each run gets.

A design is a function ``(factors, samples, seed) -> [{factor name: value}]`` of the raw values
(relative deviations still relative, see :meth:`cosim.sweep.Sweep.points`); a factor missing from a
point is at its base value. ``DESIGNS`` maps the names a sweep file gives (``[design] kind``) to
them; a design that always includes the base point says so (``centre``), the others add it when
the file asks (``centre = true``).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping, Sequence

import numpy as np

__all__ = ["Design", "DESIGNS", "design_points"]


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


@dataclass(frozen=True)
class Design:
    """A design: its ``points`` function, and whether those include the base point already."""

    points: Callable[[Sequence, int, "int | None"], list[dict]]
    centre: bool = False


DESIGNS: Mapping[str, Design] = MappingProxyType({
    "grid": Design(grid),
    "random": Design(random_draws),
    "one-at-a-time": Design(one_at_a_time, centre=True),
})


def design_points(kind: str, factors: Sequence, samples: int = 0, seed: int | None = None,
                  centre: bool = False) -> list[dict]:
    """The raw factor values of each run of the design ``kind``, the base point first when
    ``centre`` (once, also for a design that has it anyway)."""
    design = DESIGNS[kind]
    pts = design.points(factors, samples, seed)
    return ([{}] + pts) if centre and not design.centre else pts
