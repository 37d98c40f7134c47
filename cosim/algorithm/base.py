"""The master-algorithm interface (:class:`Algorithm`), its declared options (:class:`Option`) and
the fixed-step base (:class:`FixedStepAlgorithm`) of Jacobi and Gauss-Seidel.

An algorithm decides in which order the components step and which values their inputs get. Its
call order and who owns what is written once, on :class:`Algorithm`; the execution
(:class:`cosim.execution.Execution`) makes the calls. Adding one is a class in a file of its own
and a line in :data:`cosim.algorithm.registry.BUILTIN` (or an entry point of the group
``cosim.algorithms``, or ``--algorithm path/file.py:Class``); see docs/cosim.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import numpy as np

from .coupling import DEFAULT_REFRESH_SWEEPS, DEFAULT_REFRESH_TOLERANCE, Coupling, FeedthroughRefresh

__all__ = ["Option", "Algorithm", "AlgorithmSetup", "FixedStepAlgorithm", "EXTRAPOLATIONS", "FEEDTHROUGH",
           "check_choice", "check_number"]

EXTRAPOLATIONS = ("hold", "linear")
FEEDTHROUGH = ("none", "refresh")


def check_choice(value, choices: Sequence[str], where: str) -> str:
    """``value`` as one of ``choices`` (case and ``_``/``-`` ignored; ``gs`` is ``gauss-seidel``)."""
    text = str(value).strip().lower().replace("_", "-")
    if text in ("gs", "gaussseidel"):
        text = "gauss-seidel"
    if text not in choices:
        raise ValueError(f"{where} must be one of {', '.join(choices)}, got {value!r}")
    return text


def check_number(value, where: str, *, integer: bool = False, minimum: float = 0.0, strict: bool = False):
    """``value`` as a finite number ``>= minimum`` (``> minimum`` if ``strict``), an int if ``integer``."""
    try:
        x = int(value) if integer and not isinstance(value, float) else float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} {value!r} is not a number") from None
    if integer and x != int(x):
        raise ValueError(f"{where} {value!r} is not a whole number")
    if not math.isfinite(x) or x < minimum or (strict and x == minimum):
        raise ValueError(f"{where} {value!r} must be a finite number {'>' if strict else '>='} {minimum:g}")
    return int(x) if integer else float(x)


@dataclass(frozen=True)
class Option:
    """An option an algorithm declares: the keyword of its constructor and the command-line flag
    ``--name-with-dashes`` of ``cosim run`` and ``wetclutch downshift``.

    ``kind``: ``"choice"`` (one of ``choices``), ``"names"`` (``A,B,...`` or a list), ``"float"``,
    ``"integer"`` (both finite, ``>= minimum``, ``> minimum`` if ``strict``), ``"text"``;
    ``default``: the value when nobody gives one (None: "the algorithm decides"); ``help``: one
    sentence with the unit. A ``setting`` option is also a run setting of ``wc:RunSettings``
    (:mod:`cosim.run_settings`): a system file may give it, and run.json records its origin."""

    name: str
    kind: str
    default: Any
    help: str
    choices: tuple[str, ...] = ()
    minimum: float = 0.0
    strict: bool = False
    metavar: str | None = None
    setting: bool = False

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    def check(self, value: Any, where: str | None = None) -> Any:
        """``value`` checked and normalized; ValueError naming ``where`` (default: the flag)."""
        where = where or self.flag
        if self.kind == "choice":
            return check_choice(value, self.choices, where)
        if self.kind == "names":
            names = [x.strip() for x in (value.split(",") if isinstance(value, str) else value) if str(x).strip()]
            if not names:
                raise ValueError(f"{where} names no component")
            return names
        if self.kind in ("float", "integer"):
            return check_number(value, where, integer=self.kind == "integer", minimum=self.minimum,
                                strict=self.strict)
        return str(value)


ORDER = Option("order", "names", None, "Gauss-Seidel order, every component once (default: topological order "
               "of the connection graph with the fewest feedback connections, ties in file order)",
               metavar="A,B,...", setting=True)
EXTRAPOLATION = Option("extrapolation", "choice", "hold", "input extrapolation: hold, or linear to the middle "
                       "of the consumer's step", choices=EXTRAPOLATIONS, setting=True)
FEEDTHROUGH_OPTION = Option(
    "feedthrough", "choice", "none", "none: exchange the outputs of the last step, as libcosim does; refresh: at "
    "each communication point re-read the outputs that depend directly on inputs after setting those inputs, "
    "until consistent (sampled components then see the values of their sample instant; algebraic loops are "
    "solved)", choices=FEEDTHROUGH, setting=True)
FEEDTHROUGH_TOLERANCE = Option("feedthrough_tolerance", "float", DEFAULT_REFRESH_TOLERANCE,
                               "refresh: stop sweeping when no input changes by more than TOL (1 + |u|) "
                               "(relative, dimensionless)", metavar="TOL", setting=True)
FEEDTHROUGH_SWEEPS = Option("feedthrough_sweeps", "integer", DEFAULT_REFRESH_SWEEPS,
                            "refresh: at most N sweeps per communication point", minimum=1, metavar="N", setting=True)


@dataclass
class AlgorithmSetup:
    """What :meth:`Algorithm.setup` is given: the ``coupling`` (slaves, connections, buffers; the
    slaves exist but are not instantiated), ``start_time`` [s], ``base_step`` [s], ``steps`` (base
    steps of the run), ``names`` (components in file order) and ``edges`` (one ``(source,
    destination)`` component pair per connection)."""

    coupling: Coupling
    start_time: float
    base_step: float
    steps: int
    names: list[str]
    edges: list[tuple[str, str]]


class Algorithm:
    """A co-simulation master algorithm: it transfers output values to the inputs they are
    connected to, and steps the components.

    **Call order** (the execution makes these calls):

    1. ``Algorithm(**options)``: the options it declares in :attr:`options`, checked
       (:meth:`Option.check`); by the caller, or by the registry from the command line, the
       system file's ``wc:RunSettings`` and the defaults.
    2. :meth:`setup` once, with the components and their couplings (:class:`AlgorithmSetup`);
       the FMUs are not instantiated yet: no FMI call. Raise
       :class:`cosim.errors.SystemStructureError` for an option that does not fit the system.
    3. The initialization strategy (:mod:`cosim.algorithm.initialization`) runs; then :meth:`initialize`
       once, with the initial outputs published in ``Y``.
    4. :meth:`step` for ``k = 0, 1, ...`` up to the run's last base step (in one or several
       calls of :meth:`cosim.execution.Execution.run`/``step``; the run may stop earlier: a stop
       signal, an error, a terminated component). ``step(k)`` advances from communication point
       ``k`` to ``k + 1`` and returns None, or the slave that reported it terminated (the step is
       not completed; the run ends at ``time(k)``, unless that slave's ``last_successful_time``
       is the step's end and :meth:`complete_step` completes the step for the others: the run
       then ends at ``time(k + 1)``, as FMPy records a terminating FMU up to its last successful
       time).
    5. :meth:`finish` once, however the run ended, before the slaves are terminated and freed.

    **Ownership**: the execution owns the slaves (it creates, instantiates, terminates and frees
    them; an algorithm calls only ``write_inputs``, ``do_step``, ``read_outputs``, ``set_values``
    and the state functions of the :class:`cosim.fmi.slave.Slave` interface), the step counter ``k``
    and the stop. The :class:`Coupling` owns the buffers ``U`` (inputs) and ``Y`` (published
    outputs): the algorithm fills ``U`` and has the slaves read into ``Y``, and never reallocates
    them (observers and the compiled loop hold their addresses). The algorithm owns the time
    grid: :meth:`time` gives the time [s] of communication point ``k``, and its own bookkeeping.

    Class attributes: ``name`` (its command-line name), ``options`` (:class:`Option` s),
    ``uniform_grid`` (its communication points are ``start + k * base_step``; an observer that
    needs a uniform grid is refused otherwise), ``consistent_at_termination`` (when a component
    terminates in ``step(k)``, ``Y`` still holds the outputs of ``time(k)``, so they are recorded).
    """

    name: ClassVar[str] = "algorithm"
    options: ClassVar[tuple[Option, ...]] = ()
    uniform_grid: ClassVar[bool] = True
    consistent_at_termination: ClassVar[bool] = False

    def __init__(self, **options):
        known = {o.name: o for o in self.options}
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise ValueError(f"algorithm {self.name}: unknown option(s) {', '.join(unknown)} "
                             f"(its options: {', '.join(known) or 'none'})")
        self.option_values = {n: (o.default if options.get(n) is None else o.check(options[n], f"{self.name} {n}"))
                              for n, o in known.items()}

    def setup(self, setup: AlgorithmSetup) -> None:
        raise NotImplementedError

    def initialize(self) -> None:
        """Called once after the initialization strategy, with the initial outputs in ``Y``."""

    def step(self, k: int):
        raise NotImplementedError

    def time(self, k: int) -> float:
        raise NotImplementedError

    def complete_step(self, k: int, slave) -> bool:
        """After ``step(k)`` returned ``slave``, which terminated having completed its step from
        ``time(k)`` to ``time(k + 1)``: finish the step for the components that had not stepped
        yet and publish the outputs at ``time(k + 1)``. True if done; False if the algorithm
        cannot (the default), or another component terminated on the way."""
        return False

    def finish(self) -> None:
        """Called once at the end of the run (any status), before the slaves are freed."""

    def statistics(self) -> dict | None:
        """What the algorithm reports of its run (steps taken, rejected, ...) for ``run.json``
        (``algorithm_statistics``) and the summary; None: nothing to report."""
        return None

    def describe(self) -> str:
        return self.name


class FixedStepAlgorithm(Algorithm):
    """The fixed-step base of Jacobi and Gauss-Seidel: the time grid, step multiples, the linear
    extrapolation's bookkeeping and the feedthrough refresh.

    Time is an integer count of base steps ``k``; a component with step multiple ``m`` steps at
    the base steps ``k`` with ``k % m == 0`` over ``m`` base steps. The communication point of
    ``k`` is computed as libcosim does, from integer nanoseconds, ``t_k = (t0_ns + k h_ns) / 1e9``,
    and a step from ``t_k`` to ``t_{k+m}`` is passed as ``t_{k+m} - t_k`` (``t0 + k h`` when the
    base step is not a whole number of nanoseconds)."""

    options = (EXTRAPOLATION, FEEDTHROUGH_OPTION, FEEDTHROUGH_TOLERANCE, FEEDTHROUGH_SWEEPS)

    def __init__(self, **options):
        super().__init__(**options)
        v = self.option_values
        self.extrapolation = v["extrapolation"]
        self.linear = self.extrapolation == "linear"
        self.refresh: FeedthroughRefresh | None = None

    def setup(self, setup: AlgorithmSetup) -> None:
        coupling = setup.coupling
        self.c = coupling
        self.t0 = float(setup.start_time)
        self.h = float(setup.base_step)
        h_ns, t0_ns = self.h * 1e9, self.t0 * 1e9
        whole_h = abs(h_ns - round(h_ns)) <= 1e-6 * max(1.0, h_ns)
        if whole_h and abs(t0_ns - round(t0_ns)) <= 1e-6 * max(1.0, abs(t0_ns)) and round(h_ns) > 0:
            self.grid_origin, self.grid_step, self.grid_divisor = int(round(t0_ns)), int(round(h_ns)), 1e9
        else:
            self.grid_origin, self.grid_step, self.grid_divisor = self.t0, self.h, 1.0
        self.multiples = [io.multiple for io in coupling.io]
        self.period = 1
        for m in self.multiples:
            self.period = self.period * m // math.gcd(self.period, m)
        # publishing bookkeeping for linear extrapolation
        self._pub = [(io.out_slices["Real"], io.out_slices["Real"].stop > io.out_slices["Real"].start)
                     for io in coupling.io]
        v = self.option_values
        self.refresh = FeedthroughRefresh(coupling, self.h, v["feedthrough_tolerance"], v["feedthrough_sweeps"],
                                          self.period) if v["feedthrough"] == "refresh" else None

    def time(self, k: int) -> float:
        """The time [s] of base step ``k`` (see the class docstring)."""
        return (self.grid_origin + k * self.grid_step) / self.grid_divisor

    def published(self, i: int, t: float) -> None:
        """Bookkeeping after slave ``i`` published its Real outputs at ``t`` (linear extrapolation)."""
        sl, nonempty = self._pub[i]
        if not nonempty:
            return
        c = self.c
        dt = t - c.tpub[sl.start]
        if dt > 0:
            np.subtract(c.Y["Real"][sl], c.Yprev[sl], out=c.slope[sl])
            c.slope[sl] /= dt
        c.Yprev[sl] = c.Y["Real"][sl]
        c.tpub[sl] = t

    def initialize(self) -> None:
        c = self.c
        c.Yprev[:] = c.Y["Real"]
        c.slope[:] = 0.0
        c.tpub[:] = self.t0
