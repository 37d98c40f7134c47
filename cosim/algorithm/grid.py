"""The run's time grid, written once: :class:`TimeGrid`.

Time is an integer count ``k`` of base steps from the start (exact, as libcosim's integer
nanoseconds). The time of ``k`` is computed as libcosim does, from integer nanoseconds,
``t_k = (t0_ns + k h_ns) / 1e9``, when the start time and the base step are whole numbers of
nanoseconds, else as ``t0 + k h`` [s]; a step from ``t_k`` to ``t_j`` is passed to an FMU as
``t_j - t_k``. The execution makes the grid (:class:`cosim.algorithm.AlgorithmSetup` ``grid``);
the algorithms, the execution's loop and its reports read times from it, and nothing else computes
a communication point's time.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TimeGrid"]


@dataclass(frozen=True)
class TimeGrid:
    """``start`` [s], ``base_step`` [s], ``steps`` (base steps of the run). ``origin``, ``unit``,
    ``divisor``: ``time(k) = (origin + k * unit) / divisor`` (integer nanoseconds and 1e9, or the
    start and the base step [s] and 1.0); ``whole_ns``: the first form."""

    start: float
    base_step: float
    steps: int
    origin: int | float
    unit: int | float
    divisor: float

    @classmethod
    def of(cls, start: float, base_step: float, steps: int) -> "TimeGrid":
        """The grid of a run from ``start`` [s] in ``steps`` base steps of ``base_step`` [s]."""
        start, h = float(start), float(base_step)
        h_ns, t0_ns = h * 1e9, start * 1e9
        whole_h = abs(h_ns - round(h_ns)) <= 1e-6 * max(1.0, h_ns)
        if whole_h and abs(t0_ns - round(t0_ns)) <= 1e-6 * max(1.0, abs(t0_ns)) and round(h_ns) > 0:
            return cls(start, h, int(steps), int(round(t0_ns)), int(round(h_ns)), 1e9)
        return cls(start, h, int(steps), start, h, 1.0)

    @property
    def whole_ns(self) -> bool:
        return self.divisor == 1e9

    def time(self, k: int) -> float:
        """The time [s] of base step ``k``."""
        return (self.origin + k * self.unit) / self.divisor

    @property
    def end(self) -> float:
        """The time [s] of the last base step."""
        return self.time(self.steps)
