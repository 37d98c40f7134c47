"""Step-size control of the variable-step master (:mod:`cosim.algorithm.variable_step`): the PI
controller, the statistics of a run and the step-schedule file.

**PI controller** (Gustafsson's, in the form of Hairer and Wanner, Solving ODE II, IV.2 (2.43)):
after an accepted step with the normalized error estimate ``err`` (<= 1) and the one of the step
before, ``err_prev``, the next step is ``H * 0.9 * err**(-0.7 / q) * err_prev**(0.4 / q)``, the
ratio bounded to [0.2, 5] (and to at most 1 right after a rejection); after a rejected step
(``err > 1``) the step is retried with ``H * max(0.2, 0.9 * err**(-1 / q))``, after a step an FMU
discarded (fmi2Discard, FMI 3.0 early return: no error to scale by) with ``H * 0.5``. ``q`` is the order of
the local estimate in ``H``: 2 for step doubling of the first-order hold coupling, 1 for the
estimate without rollback; a term of first order in an estimate of order 2 enters ``err`` at that order
(:func:`normalized_error`). Errors are floored at 1e-10 (a step without error grows by 5).

**Resolution** (``resolution = "tolerance"``, the default). The steps are multiples of the grid step, the base
step divided by :func:`refinement`: the smallest divisor of the base step [ns] that is at least
``sqrt(DEFAULT_TOLERANCE / TOL)``. The base step is the resolution the system is meant to be run with at the
default tolerance; below it the grid follows the tolerance as the steps do (``H ~ TOL^(1/2)`` for the local order
2 of step doubling), so that where the steps sit at the minimum step (two grid steps: events, the step before a
sampled instant) the resolution is not what bounds the error: base step 1e-4 s: 1e-4 s at TOL >= 1e-3,
2.5e-5 s at 1e-4, 1e-5 s at 1e-5 (docs/accuracy.md). With ``"base"`` the steps are multiples of the base step.

**Schedule file** (``step_schedule.txt`` in the results folder, ``--step-schedule FILE``): one
accepted communication step per line, its length in integer nanoseconds; ``#`` starts a comment.
A regular file of at most :data:`MAX_SCHEDULE_BYTES` bytes (a FIFO or device is refused before it
is opened, :func:`cosim.files.safety.refuse_special`).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PIController", "normalized_error", "StepStatistics", "read_schedule", "write_schedule", "halved",
           "halved_schedule", "SAFETY", "MIN_RATIO", "MAX_RATIO", "DISCARD_RATIO", "MAX_SCHEDULE_BYTES",
           "DEFAULT_TOLERANCE", "refinement"]

#: the largest schedule file read (bytes: about 6 million steps); override with COSIM_MAX_SCHEDULE_BYTES
MAX_SCHEDULE_BYTES = int(os.environ.get("COSIM_MAX_SCHEDULE_BYTES", str(64 * 1024 ** 2)))

SAFETY = 0.9
MIN_RATIO = 0.2
MAX_RATIO = 5.0
DISCARD_RATIO = 0.5
_ERR_FLOOR = 1e-10
#: the variable-step master's default step tolerance: the base step is its resolution there
DEFAULT_TOLERANCE = 1e-3


def refinement(base_step: float, tol: float) -> int:
    """The integer ``r`` the variable-step master divides the base step [s] by at the step tolerance ``tol``
    (module docstring, "Resolution"): the smallest divisor of the base step in nanoseconds from
    ``sqrt(DEFAULT_TOLERANCE / tol)`` to twice that (1 from the default tolerance up), else the largest
    divisor below it (a base step with few divisors, e.g. 100042 ns = 2 x 50021: a grid coarser than the
    tolerance asks, never one of a few nanoseconds); a base step of no whole number of nanoseconds: that
    root rounded up, and the master refuses the grid."""
    r = max(1, math.ceil(math.sqrt(DEFAULT_TOLERANCE / tol) * (1 - 1e-9)))
    h_ns = base_step * 1e9
    if r == 1 or abs(h_ns - round(h_ns)) > 1e-6 * max(1.0, h_ns):
        return r
    h_ns = round(h_ns)
    return next((d for d in range(r, 2 * r + 1) if h_ns % d == 0), None) or next(
        d for d in range(r - 1, 0, -1) if h_ns % d == 0)


def normalized_error(e, first, unit, q: int) -> tuple[float, int, float]:
    """The normalized error the controller of order ``q`` takes, the index of its output (-1: no output) and
    the ratio to the tolerance of the term that sets it (what a message reports: ``err ** (1 / q)`` where a
    first-order term sets it): ``err`` is the largest over the outputs ``i`` of ``e_i / unit_i`` and
    ``(first_i / unit_i) ** q``, ``unit_i = TOL s_i``.
    ``e`` are terms of order ``q`` in ``H`` (step doubling and the chord term: 2), ``first`` (or None) terms of
    first order (the change before a sampled instant, ``hold_error = "yes"``'s half change): each term is taken
    at its own order. A first-order term ``r`` (over ``unit``) entering as ``r ** q`` is accepted exactly where
    ``r <= 1``, as it would be entering as ``r``; the step ratios follow its order: the controller's
    ``err ** (-1 / q)`` is ``r ** -1`` on a rejection (the step that brings this term to the tolerance) and its
    growth ``r ** -0.7`` after an acceptance (entering as ``r``, ``r ** -0.5`` and ``r ** -0.35``: the square roots
    of what the term asks for and allows). A term that is not a number (an output NaN in one of the attempt's
    steps only) counts as infinite: the attempt is rejected, never accepted by ``err <= 1`` being false."""
    if not len(e):
        return 0.0, -1, 0.0
    r = np.where(np.isnan(e), np.inf, e / unit)
    if first is None:
        j = int(np.argmax(r))
        return float(r[j]), j, float(r[j])
    r1 = np.where(np.isnan(first), np.inf, first / unit)
    err = np.maximum(r, r1 ** q)
    j = int(np.argmax(err))
    return float(err[j]), j, float(r1[j] if r1[j] ** q > r[j] else r[j])


class PIController:
    """The PI step-size controller (module docstring); ``order`` is ``q``."""

    def __init__(self, order: int):
        self.order = order
        self.err_prev = 1.0
        self.after_rejection = False

    def accepted(self, err: float) -> float:
        """The ratio of the next step to the accepted one whose normalized error is ``err``."""
        err = max(err, _ERR_FLOOR)
        q = self.order
        ratio = SAFETY * err ** (-0.7 / q) * self.err_prev ** (0.4 / q)
        ratio = min(MAX_RATIO if not self.after_rejection else 1.0, max(MIN_RATIO, ratio))
        self.err_prev = err
        self.after_rejection = False
        return ratio

    def rejected(self, err: float) -> float:
        """The ratio of the retried step to the rejected one (``err > 1``)."""
        self.after_rejection = True
        return max(MIN_RATIO, SAFETY * err ** (-1.0 / self.order))

    def discarded(self) -> float:
        """The ratio of the retried step to one an FMU discarded."""
        self.after_rejection = True
        return DISCARD_RATIO


@dataclass
class StepStatistics:
    """What a variable-step run did: accepted communication steps (their lengths [ns]), rejected
    attempts (``discarded`` of them because an FMU discarded the step), steps taken without an
    estimate (one base step, or a replay), per component the FMU doSteps (rejected and estimating
    ones included) and the state saves and restores, and the events: the intervals [s] over which
    steps were accepted at the minimum step with the estimate above the tolerance (a discontinuity
    in the exchanged signals), with the output whose estimate was largest at their first step."""

    steps_ns: list[int] = field(default_factory=list)
    rejected: int = 0
    discarded: int = 0
    unestimated: int = 0
    do_steps: dict[str, int] = field(default_factory=dict)
    saves: dict[str, int] = field(default_factory=dict)
    restores: dict[str, int] = field(default_factory=dict)
    reductions: list[tuple[float, float]] = field(default_factory=list)   # (time [s], ratio) of each rejection
    accepted_at_min_step: int = 0
    events: list[list] = field(default_factory=list)                    # [start [s], end [s], output]

    def event(self, start: float, end: float, output: str) -> None:
        """A step from ``start`` to ``end`` [s] accepted at the minimum step above the tolerance: it
        extends the last event when it follows it without a gap."""
        if self.events and self.events[-1][1] == start:
            self.events[-1][1] = end
        else:
            self.events.append([start, end, output])

    def record(self) -> dict:
        """The statistics as a JSON-ready mapping (steps in seconds)."""
        s = self.steps_ns
        return {"accepted_steps": len(s), "rejected_steps": self.rejected, "discarded_steps": self.discarded,
                "unestimated_steps": self.unestimated,
                "accepted_at_min_step": self.accepted_at_min_step,
                "min_step": min(s) / 1e9 if s else None, "max_step": max(s) / 1e9 if s else None,
                "mean_step": sum(s) / len(s) / 1e9 if s else None,
                "do_steps": dict(self.do_steps), "do_steps_total": sum(self.do_steps.values()),
                "state_saves": dict(self.saves), "state_restores": dict(self.restores),
                "rejections_at": [t for t, _ in self.reductions], "events": [list(e) for e in self.events]}


def write_schedule(path: str | os.PathLike, steps_ns: list[int], note: str = "") -> None:
    """Write the accepted steps [ns], one a line (module docstring)."""
    head = f"# accepted communication steps [ns], one a line{'; ' + note if note else ''}\n"
    from ..output.result_files import write_whole
    write_whole(path, head + "".join(f"{n}\n" for n in steps_ns))     # never through a link, whole


def halved(steps_ns: list[int]) -> list[int]:
    """Each step [ns] split in two halves (the run "at half its steps" of ``--estimate-error``'s measure,
    at half the base step); ValueError for a step of an odd number of nanoseconds."""
    if any(n % 2 for n in steps_ns):
        raise ValueError("a step of an odd number of nanoseconds has no half on the nanosecond grid")
    return [n // 2 for n in steps_ns for _ in (0, 1)]


def read_schedule(path: str | os.PathLike) -> list[int]:
    """The steps [ns] of a schedule file; ValueError naming the file and line for a bad one."""
    from ..errors import UnsafeInputError
    from ..files.safety import refuse_special
    out = []
    try:
        refuse_special(path, "a step schedule")
        with open(path, "rb") as fh:
            data = fh.read(MAX_SCHEDULE_BYTES + 1)
    except UnsafeInputError as e:
        raise ValueError(f"--step-schedule {e}") from None
    except OSError as e:
        raise ValueError(f"--step-schedule {path}: cannot read it: {e.strerror or e}") from None
    if len(data) > MAX_SCHEDULE_BYTES:
        raise ValueError(f"--step-schedule {path}: more than {MAX_SCHEDULE_BYTES} bytes (limit; set "
                         f"COSIM_MAX_SCHEDULE_BYTES to raise it)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"--step-schedule {path}: not a text file (not UTF-8)") from None
    for no, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            n = int(line)
        except ValueError:
            raise ValueError(f"--step-schedule {path}, line {no}: {line!r} is not a whole number of "
                             f"nanoseconds") from None
        if n <= 0:
            raise ValueError(f"--step-schedule {path}, line {no}: a step must be positive, got {n}")
        out.append(n)
    if not out:
        raise ValueError(f"--step-schedule {path}: no steps")
    return out


def halved_schedule(steps_ns: list[int], span_ns: int) -> list[int]:
    """The accepted steps [ns] of a variable-step run, each split in two halves
    (:func:`halved`), and, when the run ended before ``span_ns`` (a
    component terminated), continued with the last half step up to it: the run at half the step
    may end a little later."""
    out = halved(steps_ns)
    rest = span_ns - sum(out)
    last = out[-1] if out else span_ns
    while rest > 0:
        out.append(min(last, rest))
        rest -= out[-1]
    return out
