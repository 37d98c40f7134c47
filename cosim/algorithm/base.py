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
from pathlib import Path
from typing import Any, ClassVar, NamedTuple, Sequence

import numpy as np

from .coupling import DEFAULT_REFRESH_SWEEPS, DEFAULT_REFRESH_TOLERANCE, Coupling, FeedthroughRefresh
from .grid import TimeGrid

__all__ = ["Option", "Algorithm", "AlgorithmSetup", "Step", "FixedStepAlgorithm", "EXTRAPOLATIONS", "FEEDTHROUGH",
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
    (:mod:`cosim.run_settings`): a system file may give it, and run.json records its origin, and a
    keyword of :func:`cosim.run` whose row in its table is ``doc`` (:mod:`cosim.run_options`)."""

    name: str
    kind: str
    default: Any
    help: str
    choices: tuple[str, ...] = ()
    minimum: float = 0.0
    strict: bool = False
    metavar: str | None = None
    setting: bool = False
    doc: str | None = None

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
               metavar="A,B,...", setting=True, doc="Gauss-Seidel order, every component once (default topological)")
EXTRAPOLATION = Option("extrapolation", "choice", "hold", "input extrapolation: hold, or linear to the middle "
                       "of the consumer's step", choices=EXTRAPOLATIONS, setting=True,
                       doc='``"hold"`` (default) or ``"linear"`` (to the middle of the step)')
FEEDTHROUGH_OPTION = Option(
    "feedthrough", "choice", "none", "none: exchange the outputs of the last step, as libcosim does; refresh: at "
    "each communication point re-read the outputs that depend directly on inputs after setting those inputs, "
    "until consistent (sampled components then see the values of their sample instant; algebraic loops are "
    "solved)", choices=FEEDTHROUGH, setting=True,
    doc='``"none"`` (plain exchange, default) or ``"refresh"`` (re-read outputs)')
FEEDTHROUGH_TOLERANCE = Option("feedthrough_tolerance", "float", DEFAULT_REFRESH_TOLERANCE,
                               "refresh: stop sweeping when no input changes by more than TOL (1 + |u|) "
                               "(relative, dimensionless)", metavar="TOL", setting=True,
                               doc="refresh: relative input change that ends the sweeps (default 1e-6)")
FEEDTHROUGH_SWEEPS = Option("feedthrough_sweeps", "integer", DEFAULT_REFRESH_SWEEPS,
                            "refresh: at most N sweeps per communication point", minimum=1, metavar="N", setting=True,
                            doc="refresh: at most this many sweeps per point (default 50)")


@dataclass
class AlgorithmSetup:
    """What :meth:`Algorithm.setup` is given: the ``coupling`` (slaves, connections, buffers; the
    slaves exist but are not instantiated), ``start_time`` [s], ``base_step`` [s], ``steps`` (base
    steps of the run), ``names`` (components in file order), ``edges`` (one ``(source,
    destination)`` component pair per connection) and the run's time ``grid``
    (:class:`cosim.algorithm.grid.TimeGrid`: the time [s] of every base step)."""

    coupling: Coupling
    start_time: float
    base_step: float
    steps: int
    names: list[str]
    edges: list[tuple[str, str]]
    grid: TimeGrid


class Step(NamedTuple):
    """What :meth:`Algorithm.do_step` did: ``end``, the communication point it reached (base steps
    from the start; its time is ``time(end)``), and ``ended``, the slaves that reported they
    terminated in this step (empty: none). With a slave in ``ended`` the step is not completed and
    ``end`` is the point it started from."""

    end: int
    ended: tuple = ()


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
    4. :meth:`do_step` ``(k)`` from the communication point ``k`` (base steps from the start:
       ``k = 0`` first, then the ``end`` of the :class:`Step` it returned), until the run's last
       base step (in one or several calls of :meth:`cosim.execution.Execution.run`/``step``; the
       run may stop earlier: a stop signal, an error, a terminated component). The algorithm
       chooses how far it steps: a fixed-step one to ``k + 1``, a variable-step one as far as
       its error estimate allows; every point it returns is a communication point, observed by
       the execution (every ``record_every`` one on a uniform grid, each one otherwise), and no
       call is made for the base steps in between. A step in which a slave reports it terminated
       returns ``Step(k, (slave,))``: the run ends at ``time(k)``, unless that slave's
       ``last_successful_time`` is the end of its base step and :meth:`complete_step` completes
       the step for the others: the run then ends at ``time(k + 1)``, as FMPy records a
       terminating FMU up to its last successful time.
    5. :meth:`finish` once, however the run ended, before the slaves are terminated and freed;
       then :meth:`write_results` ``(folder)`` when the run has a results folder, before
       ``run.json`` (whose manifest lists what it wrote), and :meth:`report` for ``run.json``.

    **Ownership**: the execution owns the slaves (it creates, instantiates, terminates and frees
    them; an algorithm calls only ``write_inputs``, ``do_step``, ``read_outputs``, ``set_values``
    and the state functions of the :class:`cosim.fmi.slave.Slave` interface), the step counter ``k``
    and the stop. The :class:`Coupling` owns the buffers ``U`` (inputs) and ``Y`` (published
    outputs): the algorithm fills ``U`` and has the slaves read into ``Y``, and never reallocates
    them (observers and the compiled loop hold their addresses). The execution owns the time grid
    (``setup.grid``, :class:`cosim.algorithm.grid.TimeGrid`; :meth:`time` gives the time [s] of
    base step ``k``); the algorithm owns its choice of points on it and its own bookkeeping.

    Class attributes: ``name`` (its command-line name), ``options`` (:class:`Option` s),
    ``uniform_grid`` (its communication points are ``start + k * base_step``; an observer that
    needs a uniform grid is refused otherwise), ``consistent_at_termination`` (when a component
    terminates in ``do_step(k)``, ``Y`` still holds the outputs of ``time(k)``, so they are recorded).
    """

    name: ClassVar[str] = "algorithm"
    options: ClassVar[tuple[Option, ...]] = ()
    uniform_grid: ClassVar[bool] = True
    consistent_at_termination: ClassVar[bool] = False
    #: the feedthrough refresh the algorithm runs (:class:`FeedthroughRefresh`), None without one
    refresh: FeedthroughRefresh | None = None

    def __init__(self, **options):
        known = {o.name: o for o in self.options}
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise ValueError(f"algorithm {self.name}: unknown option(s) {', '.join(unknown)} "
                             f"(its options: {', '.join(known) or 'none'})")
        self.option_values = {n: (o.default if options.get(n) is None else o.check(options[n], f"{self.name} {n}"))
                              for n, o in known.items()}

    def setup(self, setup: AlgorithmSetup) -> None:
        """Called once before the FMUs are instantiated (call order 2); a subclass calls it first."""
        self.grid = setup.grid

    def refinement(self, base_step: float) -> int:
        """The integer ``r`` by which the run's grid refines the base step [s] (the execution's grid
        then has steps of ``base_step / r`` and each step multiple is ``r`` times its own), asked
        before :meth:`setup`; 1 (the default): the base step."""
        return 1

    def initialize(self) -> None:
        """Called once after the initialization strategy, with the initial outputs in ``Y``."""

    def do_step(self, k: int) -> Step:
        """Step from communication point ``k`` to the next one (call order 4)."""
        raise NotImplementedError

    def time(self, k: int) -> float:
        """The time [s] of base step ``k`` (the run's grid)."""
        return self.grid.time(k)

    def complete_step(self, k: int, slave) -> bool:
        """After ``do_step(k)`` returned ``slave`` in ``ended``, which terminated having completed its step from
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

    def report(self) -> dict:
        """What ``run.json`` records of the algorithm's state at the end: ``order`` (the order the
        components stepped in, None without one), ``feedthrough_sweeps_made`` (None without the
        refresh) and ``statistics`` (:meth:`statistics`)."""
        refresh = self.refresh
        return {"order": None, "feedthrough_sweeps_made": refresh.sweeps if refresh is not None else None,
                "statistics": self.statistics()}

    def write_results(self, folder: Path) -> None:
        """Write the algorithm's own result files into the run's results ``folder`` (after
        :meth:`finish`, before ``run.json``); default none."""

    def half_step_options(self, folder: Path, stop_time: float) -> dict:
        """The options of the run at half the base step up to ``stop_time`` [s] that
        ``--estimate-error`` compares this run with (:mod:`cosim.algorithm.error_estimate`), beyond the halved
        base step; files it needs go into the temporary ``folder``. Default: the same options (a
        fixed-step run at half its step)."""
        return {}

    def describe(self) -> str:
        return self.name


class FixedStepAlgorithm(Algorithm):
    """The fixed-step base of Jacobi and Gauss-Seidel: the time grid, step multiples, the linear
    extrapolation's bookkeeping and the feedthrough refresh.

    Time is an integer count of base steps ``k`` (:class:`cosim.algorithm.grid.TimeGrid`); a
    component with step multiple ``m`` steps at the base steps ``k`` with ``k % m == 0`` over ``m``
    base steps, from ``t_k`` to ``t_{k+m}``. ``grid_origin``, ``grid_step`` and ``grid_divisor``
    are the grid's ``origin``, ``unit`` and ``divisor``, inlined in the stepping code (and copied
    by the compiled loop)."""

    options = (EXTRAPOLATION, FEEDTHROUGH_OPTION, FEEDTHROUGH_TOLERANCE, FEEDTHROUGH_SWEEPS)

    def __init__(self, **options):
        super().__init__(**options)
        v = self.option_values
        self.extrapolation = v["extrapolation"]
        self.linear = self.extrapolation == "linear"

    def setup(self, setup: AlgorithmSetup) -> None:
        super().setup(setup)
        coupling = setup.coupling
        self.c = coupling
        self.t0 = float(setup.start_time)
        self.h = float(setup.base_step)
        g = setup.grid
        self.grid_origin, self.grid_step, self.grid_divisor = g.origin, g.unit, g.divisor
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
