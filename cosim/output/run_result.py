"""The outcome of a run (:class:`RunResult`), the interruption that carries it, and the count of
base steps of an experiment."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import CosimError, SystemStructureError
from ..observer.recorder import TimeSeries

__all__ = ["RunResult", "RunInterrupted", "count_steps"]


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT, SIGTERM or SIGHUP (``raise_errors=True``); its results are written.
    ``signal`` is the signal's name, ``result`` the :class:`RunResult` (status ``interrupted``)."""

    def __init__(self, result: "RunResult"):
        super().__init__(f"run interrupted by {result.info['signal']} at t = {result.end_time:.9g} s")
        self.signal = result.info["signal"]
        self.result = result


def count_steps(start: float, stop: float, h: float) -> int:
    """Base steps from ``start`` to ``stop``: (stop - start) / h rounded up, with a 1e-9 step tolerance."""
    x = (stop - start) / h
    if not math.isfinite(x):
        raise SystemStructureError(f"{stop!r} s - {start!r} s is not a finite number of base steps of {h!r} s")
    n = round(x)
    if abs(x - n) <= 1e-9 * max(1.0, abs(x)):
        return int(n)
    return int(math.ceil(x))


@dataclass
class RunResult:
    """The outcome of a run: status, times, the recorded table, the results folder, the error."""

    status: str                          # completed, terminated, interrupted, failed
    start_time: float
    end_time: float
    steps: int
    table: TimeSeries | None
    output_dir: Path | None
    error: CosimError | None = None
    info: dict = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return self.table.time

    @property
    def columns(self) -> list[str]:
        return self.table.columns

    def __getitem__(self, name: str) -> np.ndarray:
        return self.table[name]
