"""Execution: checks, slaves, initialization, the stepping loop, stop conditions, errors, results.

:class:`Execution` runs a :class:`cosim.system.SystemStructure`:

1. **Checks** (:func:`cosim.system.check_system`): FMU files, connection endpoints, causality,
   types, units, parameter bindings; every problem is reported before anything is instantiated.
2. **Slaves** are created (``slave_factory``, default :class:`cosim.slave.FMUSlave`) and bound to
   the master's arrays (:class:`cosim.algorithms.Coupling`).
3. **Initialization**: ``fmi2SetupExperiment``; parameters and start values; initialization mode;
   outputs propagated to inputs until a fixed point (at most ``init_max_iterations``; an error
   naming the loop of direct-feedthrough connections when it does not converge); exit.
   ``initialization="libcosim"`` makes exactly as many propagation passes as there are
   components and accepts the result, as libcosim's fixed-step algorithm does (for cross-checks
   on systems with algebraic loops, which those passes do not converge).
4. **Stepping**: base step ``k`` (an integer; ``t_k`` from integer nanoseconds as libcosim
   computes it, see :mod:`cosim.algorithms`) until ``stop_time``; recording
   every ``record_every`` base steps and at the end; a slave that reports it has terminated
   (fmi2Discard with fmi2Terminated) ends the run cleanly at that time; any other fmi2Discard,
   fmi2Error or fmi2Fatal stops it with an error naming component, function, variable(s) and time.
   The loop runs compiled (:mod:`cosim.native`, option ``native``) where it can, else in Python;
   both give the same results bit for bit.
5. **Results**: ``timeseries.csv`` and ``timeseries.parquet`` written as the run goes, and
   ``run.json`` (status, error, run time, algorithm, order, conversions, where the experiment's
   values came from, the tolerance each FMU was given, package versions and each FMU's guid and
   sha256) at the end, also after a failure, so the results up to the failure are on disk.

The experiment (start, stop, base step, tolerances) falls back to the FMUs' DefaultExperiments
(:mod:`cosim.experiment`). A SIGINT, SIGTERM or SIGHUP stops the run before its next base step
with status ``interrupted``; an in-process FMU calling ``exit()`` is reported before the process
ends (:mod:`cosim.lifecycle`).
"""
from __future__ import annotations

import json
import logging
import math
import os
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .algebraic import algebraic_loops
from .algorithms import Coupling, GaussSeidel, Jacobi, gauss_seidel_order
from .accuracy_warnings import plain_exchange_warnings
from .experiment import check_value, resolve_experiment, resolve_tolerances
from .run_settings import FEEDTHROUGH, INITIALIZATIONS, resolve_run_settings  # noqa: F401 (exported)
from .lifecycle import StopRequest, exit_guard, exit_report, stop_on_signals
from .observers import RecordingError, TimeSeries, TimeSeriesRecorder
from .provenance import provenance, run_record
from .slave import CosimError, FMIStatusError, FMUSlave, KINDS, Slave
from .system import SystemStructure, SystemStructureError, check_system, parse_endpoint, read_ssp

__all__ = ["Execution", "RunResult", "run", "InitializationError", "NonFiniteError", "NativeEngineError",
           "RunInterrupted", "count_steps", "INITIALIZATIONS"]


log = logging.getLogger("cosim")


class InitializationError(CosimError):
    """The initialization fixed point did not converge."""


class NonFiniteError(CosimError):
    """An output became NaN or infinite."""


class NativeEngineError(CosimError):
    """``native=True`` was asked for, and the compiled stepping loop cannot run this system."""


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


def _default_factory(name: str, path, description) -> Slave:
    return FMUSlave(name, path, description)


class Execution:
    """A co-simulation run (see the module docstring).

    ``system``: a SystemStructure or a path (.ssp, folder, .ssd). Options:
    ``step_size`` (base step, s; default the file's osp:FixedStepAlgorithm baseStepSize, else the
    smallest FMU DefaultExperiment stepSize), ``start_time``/``stop_time`` (s; default the file's
    DefaultExperiment, else the FMUs': the latest start, the earliest stop), ``tolerance`` (relative
    tolerance given to every FMU's fmi2SetupExperiment) and ``tolerances`` ({component: tolerance},
    which take precedence over it); default the component's annotation, else the FMU's
    DefaultExperiment tolerance, else undefined; see :mod:`cosim.experiment`),
    ``algorithm`` ("jacobi" or "gauss-seidel"), ``order`` (Gauss-Seidel order, component names),
    ``extrapolation`` ("hold" or "linear"), ``parameters`` ({"Component.variable": value}),
    ``output_dir`` (None: nothing written), ``record`` (["Component.variable", "Component.*", "*"];
    default: every connected output, every output when nothing is connected), ``record_every``
    (base steps), ``slave_factory`` (``f(name, path, description) -> Slave``),
    ``initialization`` ("fixed-point" or "libcosim"),
    ``init_max_iterations``, ``init_tolerance``, ``feedthrough`` ("none", the default: plain
    exchange of the outputs of the last step, as libcosim does; "refresh": at each communication
    point the outputs that depend directly on inputs are read again after their inputs were set,
    until consistent, so a sampled component samples the values of that instant and an algebraic
    loop is solved), ``feedthrough_tolerance`` (the refresh sweeps stop when no input changes by
    more than this, relative: ``|du| <= tol (1 + |u|)``; default 1e-6), ``feedthrough_sweeps``
    (their bound, default 50),
    ``check_finite`` (stop on a NaN/Inf recorded value), ``progress`` (``f(fraction, t)``, called
    about every 0.2 s of wall time), ``native`` (the stepping loop: ``"auto"``, the default, runs the
    compiled loop of :mod:`cosim.native` when the extension is importable and the run allows it, else
    Python; ``True`` requires it and raises :class:`NativeEngineError` saying why it cannot run;
    ``False`` runs Python, the reference; both give the same results bit for bit). The run settings
    (``algorithm`` ... ``init_tolerance``, ``tolerance``) default to None, "not given": the system
    file's ``wc:RunSettings``, else the master's default named here (:mod:`cosim.run_settings`);
    ``given_by`` is the origin recorded for those given ("command line", "sweep file"; "caller").
    """

    def __init__(self, system: SystemStructure | str | os.PathLike, *, step_size: float | None = None,
                 start_time: float | None = None, stop_time: float | None = None, algorithm: str | None = None,
                 order: Sequence[str] | None = None, extrapolation: str | None = None,
                 parameters: dict[str, Any] | None = None, output_dir: str | os.PathLike | None = None,
                 record: Sequence[str] | None = None, record_every: int = 1,
                 slave_factory: Callable[..., Slave] | None = None, initialization: str | None = None,
                 feedthrough: str | None = None, feedthrough_tolerance: float | None = None,
                 feedthrough_sweeps: int | None = None, init_max_iterations: int | None = None,
                 init_tolerance: float | None = None, check_finite: bool = True, given_by: str = "caller",
                 progress: Callable[[float, float], None] | None = None, keep_in_memory: bool = True,
                 isolate: str | Sequence[str] | None = None, step_timeout: float | None = None,
                 native: bool | str = "auto", tolerance: float | None = None,
                 tolerances: dict[str, float] | None = None):
        if not isinstance(system, SystemStructure):
            system = read_ssp(system)
        self.system = system
        self.given_by = given_by       # the origin of the options given here ("command line", "sweep file")
        self.settings = resolve_run_settings(system, dict(
            algorithm=algorithm, order=order, extrapolation=extrapolation, feedthrough=feedthrough,
            feedthrough_tolerance=feedthrough_tolerance, feedthrough_sweeps=feedthrough_sweeps,
            initialization=initialization, init_max_iterations=init_max_iterations, init_tolerance=init_tolerance,
            tolerance=tolerance), given_by)
        v = self.settings.values
        if record_every < 1:
            raise ValueError("record_every must be at least 1")
        self.algorithm_name = v["algorithm"]
        self.order_request = v["order"]
        self.extrapolation = v["extrapolation"]
        self.parameters = dict(parameters or {})
        self.output_dir = Path(output_dir) if output_dir is not None else None
        self.record_request = list(record) if record else None
        self.record_every = int(record_every)
        if slave_factory is None:      # isolation: cosim.worker (SSP wc:Isolation, isolate, step_timeout)
            from .worker import slave_factory_for
            slave_factory = slave_factory_for(system, isolate, step_timeout)
        self.slave_factory = slave_factory
        self.feedthrough = v["feedthrough"]
        self.refresh_options = {"refresh_tolerance": v["feedthrough_tolerance"],
                                "refresh_sweeps": v["feedthrough_sweeps"]}
        self.initialization = v["initialization"]
        self.init_max_iterations = v["init_max_iterations"]
        self.init_tolerance = v["init_tolerance"]
        self.check_finite = check_finite
        if native not in (True, False, "auto"):
            raise ValueError(f"native must be True, False or 'auto', got {native!r}")
        self.native = native
        self.engine: str | None = None          # "native" or "python", chosen in prepare
        self.engine_note: str | None = None     # why the compiled loop does not run (auto, False)
        self._native = None
        self.progress = progress
        self.keep_in_memory = keep_in_memory
        try:          # finite (a step and a tolerance positive), so that nothing later overflows
            self._step_size, self._start_time, self._stop_time, self._tolerance = (
                None if v is None else check_value(name, v, "given", positive=positive) for name, v, positive in
                (("step size", step_size, True), ("start time", start_time, False),
                 ("stop time", stop_time, False), ("tolerance", tolerance, True)))
        except SystemStructureError as e:
            raise ValueError(str(e)) from None
        self._tolerances = dict(tolerances or {})
        self.tolerances: dict[str, tuple[float | None, str]] = {}
        self.experiment = None
        self.provenance: dict | None = None       # package versions, FMU guids and sha256 (prepare)
        self._stop_request = StopRequest()
        self.slaves: list[Slave] = []
        self.coupling: Coupling | None = None
        self.algorithm = None
        self.recorder: TimeSeriesRecorder | None = None
        self.check = None
        self.k = 0
        self.n_steps = 0
        self.init_iterations = 0
        self.status = "created"
        self.error: CosimError | None = None
        self._wall = 0.0

    # ---- preparation
    def prepare(self) -> None:
        """Check the system and create, bind and order the slaves (nothing is instantiated yet)."""
        system = self.system
        rep = check_system(system, overrides=self.parameters, base_step=self._step_size)
        self.check = rep
        self.provenance = provenance(system, rep.descriptions)
        for w in rep.warnings:
            log.warning("%s", w)
        for n in rep.notes:
            log.info("%s", n)
        exp = self.experiment = resolve_experiment(system, rep.descriptions, start=self._start_time,
                                                   stop=self._stop_time, step=self._step_size, given_by=self.given_by)
        if exp.step is None:
            rep.errors.append(_problem("no base step: give a step size (--step-size), osp:FixedStepAlgorithm "
                                       "baseStepSize in the system's DefaultExperiment, or an FMU with a "
                                       "DefaultExperiment stepSize"))
        elif exp.step != rep.base_step:
            rep.base_step = exp.step
            rep.step_multiples = check_system(system, overrides=self.parameters, base_step=exp.step).step_multiples
        if exp.stop is None:
            rep.errors.append(_problem("no stop time: give one (--stop-time), DefaultExperiment stopTime in the "
                                       "system, or an FMU with a DefaultExperiment stopTime"))
        rep.raise_if_errors()
        self.tolerances = resolve_tolerances(system, rep.descriptions, self._tolerance, self._tolerances, self.given_by,
                                             system.run_settings.get("tolerance"))
        self.h = float(exp.step)
        self.t0 = float(exp.start)
        self.stop = float(exp.stop)
        if not self.stop > self.t0:
            raise SystemStructureError(f"the stop time {self.stop!r} must be after the start time {self.t0!r}")
        self.n_steps = count_steps(self.t0, self.stop, self.h)
        if not math.isclose(self.t0 + self.n_steps * self.h, self.stop, rel_tol=1e-12, abs_tol=1e-12 * self.h):
            log.warning("stop time %g s is not a whole number of base steps of %g s; the run ends at %.12g s",
                        self.stop, self.h, self.t0 + self.n_steps * self.h)
        self.multiples = dict(rep.step_multiples)
        self.accuracy_warnings = plain_exchange_warnings(self)
        names = [c.name for c in system.components]
        # ---- what to record
        self.record_vars = self._record_list(rep)
        published: dict[str, list] = {}
        for comp, var in self.record_vars:
            published.setdefault(comp, []).append(var)
        # ---- order
        edges = [(l.src_component, l.dst_component) for l in rep.links]
        if self.order_request:
            unknown = [n for n in self.order_request if n not in names]
            if unknown:
                raise SystemStructureError(f"--order names unknown component(s) {', '.join(unknown)} "
                                           f"(components: {', '.join(names)})", unknown[0])
            missing = [n for n in names if n not in self.order_request]
            if missing or len(set(self.order_request)) != len(self.order_request):
                raise SystemStructureError(f"--order must name every component once; missing: "
                                           f"{', '.join(missing) or 'none'}")
            self.order = list(self.order_request)
        else:
            self.order = gauss_seidel_order(names, edges)
        # ---- slaves (freed again if anything below fails)
        self.slaves = []
        self.slaves_freed = False
        try:
            for comp in system.components:
                self.slaves.append(self.slave_factory(comp.name, comp.path, rep.descriptions[comp.name]))
            self._bind(rep, published)
        except BaseException:
            self._free_all()
            raise
        self.status = "prepared"

    def _bind(self, rep, published) -> None:
        """Couple the slaves, make the algorithm and the recorder, choose the stepping loop."""
        self.coupling = Coupling(self.slaves, rep.links, self.multiples, published)
        self.coupling.bind()
        if self.algorithm_name == "jacobi":
            self.algorithm = Jacobi(self.coupling, self.t0, self.h, self.extrapolation,
                                    refresh=self.feedthrough == "refresh", **self.refresh_options)
        else:
            self.algorithm = GaussSeidel(self.coupling, self.t0, self.h, self.order, self.extrapolation,
                                         refresh=self.feedthrough == "refresh", **self.refresh_options)
        # ---- recorder
        cols, sources, units, types = [], [], [], []
        for comp, var in self.record_vars:
            kind, i = self.coupling.position[(comp, var.name)]
            cols.append(f"{comp}.{var.name}")
            sources.append((self.coupling.Y[kind], i))
            units.append(var.unit.name if var.unit is not None else "")
            types.append(kind)
        # every Real output the master reads (connected or recorded) is checked for NaN/Inf
        reals = sorted((i, f"{c}.{v}") for (c, v), (kind, i) in self.coupling.position.items() if kind == "Real")
        self._finite_cols = [(self.coupling.Y["Real"], np.array([i for i, _ in reals], dtype=np.intp),
                              [name for _, name in reals])]
        self._record_sources = sources
        self.recorder = TimeSeriesRecorder(cols, sources, units, types, self.output_dir,
                                           keep_in_memory=self.keep_in_memory)
        self._choose_engine()

    def _choose_engine(self) -> None:
        """``engine``: "native" when the compiled loop can run this execution (and ``native`` allows
        it), else "python"; ``engine_note`` says why not. ``native=True``: NativeEngineError."""
        if self.native is False:
            self.engine, self.engine_note = "python", "native=False"
            return
        from .native.plan import unsupported
        why = unsupported(self)
        if why is None:
            self.engine, self.engine_note = "native", None
        elif self.native is True:
            self._free_all()
            raise NativeEngineError(f"the compiled stepping loop (native=True, --engine native) cannot run "
                                    f"this system: {why}; use native='auto' or False (--engine auto|python)")
        else:
            self.engine, self.engine_note = "python", why
        log.debug("stepping loop: %s%s", self.engine, f" ({why})" if why else "")

    def _record_list(self, rep) -> list[tuple[str, Any]]:
        descs = rep.descriptions
        out: list[tuple[str, Any]] = []
        seen = set()

        def add(comp, var):
            if (comp, var.name) not in seen and var.kind in KINDS:
                seen.add((comp, var.name))
                out.append((comp, var))

        if self.record_request is None:
            sources = {(l.src_component, l.src.name) for l in rep.links}
            for comp in self.system.components:
                for v in descs[comp.name].variables.values():
                    if (comp.name, v.name) in sources or (not sources and v.causality == "output"):
                        add(comp.name, v)
            return out
        for item in self.record_request:
            if item in ("*", "*.*"):
                for comp in self.system.components:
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
                from .system import _close
                raise SystemStructureError(f"record {item}: component '{comp}' has no variable '{var}'"
                                           f"{_close(var, d.variables)}", comp, var)
            if v.kind not in KINDS:
                raise SystemStructureError(f"record {item}: {v.type} variables cannot be recorded", comp, var)
            add(comp, v)
        return out

    # ---- initialization
    def initialize(self) -> None:
        """Instantiate, set up, set parameters, iterate the initialization fixed point, exit."""
        if self.status == "created":
            self.prepare()
        t0 = self.t0
        c = self.coupling
        try:
            for s in self.slaves:
                s.instantiate()
            for s in self.slaves:
                s.setup_experiment(t0, self.stop, tolerance=self.tolerances.get(s.name, (None,))[0])
            for s in self.slaves:
                by_kind: dict[str, tuple[list, list]] = {}
                for var, value in self.check.parameters.get(s.name, []):
                    vrs, vals = by_kind.setdefault(var.kind, ([], []))
                    vrs.append(var.vr)
                    vals.append(value)
                for kind, (vrs, vals) in by_kind.items():
                    s.set_values(kind, vrs, vals)
            for s in self.slaves:
                s.enter_initialization_mode()
            prev = {k: np.full(len(c.U[k]), np.nan if k == "Real" else -2 ** 31, dtype=c.U[k].dtype)
                    for k in KINDS}
            converged = False
            it = 0
            if self.initialization == "libcosim":
                # as libcosim: N passes (N = number of components) of get, transfer, set; no check
                for it in range(1, self._libcosim_passes() + 1):
                    for s in self.slaves:
                        s.read_outputs()
                    for k in KINDS:
                        prev[k][:] = c.U[k]
                    c.gather_all()
                    for s in self.slaves:
                        s.write_inputs()
                converged = True
                if it > 1 and not self._same(prev, c.U):
                    log.warning("initialization (libcosim passes): the inputs still changed in the last of "
                                "%d passes; %s", it, self._loop_error(prev).message.split("; ", 1)[1])
            else:
                for it in range(1, self.init_max_iterations + 1):
                    for s in self.slaves:
                        s.read_outputs()
                    c.gather_all()
                    if it > 1 and self._same(prev, c.U):
                        converged = True
                        break
                    if it == self.init_max_iterations:
                        break                      # keep prev: _loop_error compares it with U
                    for k in KINDS:
                        prev[k][:] = c.U[k]
                    for s in self.slaves:
                        s.write_inputs()
            self.init_iterations = it
            if not converged:
                raise self._loop_error(prev)
            for s in self.slaves:
                s.read_outputs()           # with the inputs as last set
            before = {k: c.Y[k].copy() for k in KINDS}
            for s in self.slaves:
                s.exit_initialization_mode()
            for s in self.slaves:
                s.read_outputs()
            self._warn_changed_on_exit(before)
        except FMIStatusError as e:
            raise e.at_time(t0, "initialization") from None
        self.algorithm.start()
        self.k = 0
        self.recorder.record(self.algorithm.time(0))
        self._check_finite(t0)
        self.status = "initialized"

    def _libcosim_passes(self) -> int:
        """libcosim's number of initialization passes: one per simulator and per function (it makes
        each connection with a LinearTransformation a function)."""
        n = getattr(self, "_passes", None)
        if n is not None:
            return n
        return len(self.slaves) + sum(1 for l in self.check.links if l.origin == "ssp")

    def _warn_changed_on_exit(self, before) -> None:
        """Outputs that changed on fmi2ExitInitializationMode: inputs computed from them during
        initialization are one step stale (libcosim behaves the same); say so."""
        c = self.coupling
        names = {}
        for (comp, var), (kind, i) in c.position.items():
            names[(kind, i)] = f"{comp}.{var}"
        changed = []
        for k in KINDS:
            diff = np.flatnonzero(before[k] != c.Y[k])
            for i in diff:
                changed.append(f"{names.get((k, int(i)), '?')} ({before[k][i]:.6g} -> {c.Y[k][i]:.6g})")
        if changed:
            self.exit_changes = changed
            log.warning("outputs changed on fmi2ExitInitializationMode: %s; the inputs fed from them were "
                        "computed in initialization mode and are used for the first step (an FMU should give "
                        "its outputs in initialization mode)", ", ".join(changed[:8]))

    def _same(self, prev, U) -> bool:
        for k in KINDS:
            a, b = prev[k], U[k]
            if not len(a):
                continue
            if k == "Real":
                if not np.all(np.abs(a - b) <= self.init_tolerance * (1.0 + np.abs(b))):
                    return False
            elif not np.array_equal(a, b):
                return False
        return True

    def _loop_error(self, prev) -> InitializationError:
        c = self.coupling
        changing = []
        for k in KINDS:
            names = c.input_names(k)
            a, b = prev[k], c.U[k]
            for i, nm in enumerate(names):
                if k == "Real":
                    if not abs(a[i] - b[i]) <= self.init_tolerance * (1.0 + abs(b[i])):
                        changing.append((nm, float(a[i]), float(b[i])))
                elif a[i] != b[i]:
                    changing.append((nm, a[i], b[i]))
        loops = algebraic_loops(self.check)
        loop_text = "; ".join(" -> ".join(cyc + [cyc[0]]) for cyc in loops) if loops else "none found"
        ch = ", ".join(f"{n} ({x:.9g} -> {y:.9g})" for n, x, y in changing[:6])
        first = changing[0][0] if changing else None
        comp, _, var = (first or "").partition(".")
        return InitializationError(
            f"initialization did not converge in {self.init_max_iterations} iterations; still changing: "
            f"{ch or '?'}; algebraic loop(s) through direct feedthrough: {loop_text}",
            comp or None, var or None, self.t0)

    # ---- stepping
    def run(self, raise_errors: bool = True) -> RunResult:
        """Prepare, initialize and step to the stop time; write the results; return a RunResult.

        Errors stop the run; the results up to that time and ``run.json`` are written, then the
        error is raised (``raise_errors``) or returned in the result. SIGINT, SIGTERM and SIGHUP
        (main thread) stop it before the next base step: status ``interrupted``,
        ``info["signal"]`` the signal's name; :class:`RunInterrupted` is raised if ``raise_errors``.
        """
        wall0 = _time.perf_counter()
        with stop_on_signals(self._stop_request), exit_guard(lambda status: exit_report(self, status)):
            try:
                if self.status == "created":
                    self.prepare()
                if self.status == "prepared":
                    self.initialize()
                self._loop()
            except CosimError as e:
                self.status = "failed"
                self.error = e
            except BaseException:       # a second signal (KeyboardInterrupt), or a bug
                self.status = "interrupted" if self._stop_request.signum is not None else "failed"
                self._wall = _time.perf_counter() - wall0
                self._finish()
                raise
            self._wall = _time.perf_counter() - wall0
            result = self._finish()
        if self.error is not None and raise_errors:
            raise self.error
        if self.status == "interrupted" and raise_errors:
            raise RunInterrupted(result)
        return result

    def step(self, n: int = 1) -> None:
        """Advance ``n`` base steps (for interactive use; ``run`` does the whole run)."""
        if self.status in ("created", "prepared"):
            self.initialize()
        self._loop(min(self.n_steps, self.k + n))

    def _loop(self, until: int | None = None) -> None:
        if self.engine == "native":
            self._native_loop(until)
            return
        n = self.n_steps if until is None else until
        step = self.algorithm.step
        time_of = self.algorithm.time
        every = self.record_every
        record = self.recorder.record
        progress = self.progress
        k = self.k
        next_check = k + 1000
        check_between = self.check_finite and every > 1
        last_progress = _time.perf_counter()
        stop = self._stop_request
        try:
            while k < n:
                kend = min((k // every + 1) * every, n)
                for k in range(k, kend):
                    if stop.signum is not None:
                        self._interrupted(k)
                        return
                    if step(k) is not None:
                        self._terminated(k)
                        return
                    if check_between and k + 1 < kend:
                        self.k = k + 1
                        self._check_finite(time_of(k + 1))   # stop at the step that made it
                k = kend
                self.k = k
                t = time_of(k)
                record(t)
                if self.check_finite:
                    self._check_finite(t)
                if k >= next_check:
                    next_check = k + 1000
                    if progress is not None:
                        now = _time.perf_counter()
                        if now - last_progress > 0.2:
                            last_progress = now
                            progress(k / self.n_steps, t)
        except FMIStatusError as e:
            self.k = k
            raise e.at_time(time_of(k), f"base step {k}") from None
        self.k = k
        if self.k >= self.n_steps:
            self.status = "completed"
            if progress is not None:
                progress(1.0, time_of(self.k))

    def _native_loop(self, until: int | None = None) -> None:
        """The stepping loop of ``_loop`` in C (:mod:`cosim.native`), in calls of at most
        ``CHUNK`` base steps: the same steps, rows, checks, errors and termination."""
        from .native.plan import CHUNK, NativeLoop
        if self._native is None:
            self._native = NativeLoop(self)
        loop = self._native
        module = loop.module
        n = self.n_steps if until is None else until
        time_of = self.algorithm.time
        progress = self.progress
        last_progress = _time.perf_counter()
        k = self.k
        stop = self._stop_request
        try:
            while k < n:
                if stop.signum is not None:
                    self._interrupted(k)
                    return
                code = loop.run(k, n, min(n, k + CHUNK), self.record_every, self.check_finite)
                k = self.k = loop.k
                if code == module.TERMINATED:
                    self._terminated(k)
                    return
                if code == module.STOPPED:
                    self._interrupted(k)
                    return
                if code == module.NONFINITE:
                    self._check_finite(time_of(k))
                if progress is not None:
                    now = _time.perf_counter()
                    if now - last_progress > 0.2:
                        last_progress = now
                        progress(k / self.n_steps, time_of(k))
        except FMIStatusError as e:
            self.k = k = loop.k
            raise e.at_time(time_of(k), f"base step {k}") from None
        except BaseException:
            self.k = loop.k
            raise
        if self.k >= self.n_steps:
            self.status = "completed"
            if progress is not None:
                progress(1.0, time_of(self.k))

    def _terminated(self, k: int) -> None:
        t = self.algorithm.time(k)
        self.k = k
        self.status = "terminated"
        who = [x.name for x in self.slaves if getattr(x, "_state", "") == "terminated-by-fmu"]
        self.terminated_by = who[0] if who else None
        log.info("component '%s' reported that it terminated (fmi2Discard, fmi2Terminated) at t = %.9g s; "
                 "the run ends there", self.terminated_by, t)
        if self.algorithm_name == "jacobi" and self.recorder.last_time != t:
            self.recorder.record(t)

    def _interrupted(self, k: int) -> None:
        """A stop signal arrived: the run ends before base step ``k``, whose time is recorded."""
        t = self.algorithm.time(k)
        self.k = k
        self.status = "interrupted"
        log.warning("%s: the run stops at t = %.9g s (base step %d of %d)", self._stop_request.name, t, k,
                    self.n_steps)
        if self.recorder.last_time != t:
            self.recorder.record(t)

    def _check_finite(self, t: float) -> None:
        for arr, idx, names in self._finite_cols:
            if len(idx):
                vals = arr[idx]
                if not np.isfinite(vals).all():
                    j = int(np.flatnonzero(~np.isfinite(vals))[0])
                    comp, _, var = names[j].partition(".")
                    raise NonFiniteError(f"component '{comp}': output '{var}' is {vals[j]} at t = {t:.9g} s",
                                         comp, var, t)

    # ---- finishing
    def _finish(self) -> RunResult:
        end_time = self.algorithm.time(self.k) if self.algorithm is not None else getattr(self, "t0", 0.0)
        if self.status == "failed" and self.error is not None and self.error.time is not None:
            end_time = self.error.time
        if self.recorder is not None:
            try:
                self.recorder.close()
            except Exception as e:  # a run that went well fails by it; else keep the original error
                log.error("writing the results failed: %s", e)
                if self.error is None:
                    self.status = "failed"
                    self.error = e if isinstance(e, CosimError) else RecordingError(str(e))
        self._native = None            # it points into the FMUs freed next
        self._terminate_all()
        self._free_all()
        info = self.info(end_time)
        if self.output_dir is not None:
            self._write_run_json(info)
        return RunResult(self.status if self.status != "initialized" else "stopped",
                         getattr(self, "t0", 0.0), end_time, self.k,
                         self.recorder.table() if self.recorder is not None else None,
                         self.output_dir, self.error, info)

    def _write_run_json(self, info: dict) -> None:
        """``run.json`` written whole or not at all (temporary name, then ``os.replace``); a failure
        (a full disk) fails a run that had no error, with the reason."""
        path = self.output_dir / "run.json"
        tmp = path.with_name(f"run.json.{os.getpid()}.tmp")
        try:
            self.output_dir.mkdir(parents=True, exist_ok=True)
            with open(tmp, "w") as fh:
                json.dump(info, fh, indent=2, default=str)
            os.replace(tmp, path)
        except OSError as e:
            tmp.unlink(missing_ok=True)
            log.error("cannot write %s: %s", path, e.strerror or e)
            if self.error is None:
                self.status = "failed"
                self.error = RecordingError(f"cannot write {path}: {e.strerror or e}")

    def info(self, end_time: float | None = None) -> dict:
        """What ``run.json`` holds (:func:`cosim.provenance.run_record`)."""
        return run_record(self, end_time)

    def _terminate_all(self) -> None:
        for s in self.slaves:
            try:
                s.terminate()
            except Exception:
                pass

    def _free_all(self) -> None:
        if getattr(self, "slaves_freed", False):
            return
        for s in self.slaves:
            try:
                s.free()
            except Exception:
                pass
        self.slaves_freed = True


def _problem(msg: str):
    from .system import Problem
    return Problem(msg)


def run(system: SystemStructure | str | os.PathLike, **options) -> RunResult:
    """Run a system (see :class:`Execution` for the options) and return its :class:`RunResult`."""
    raise_errors = options.pop("raise_errors", True)
    if options.pop("estimate_error", False):        # and again at half the step: cosim.error_estimate
        from .error_estimate import run_with_estimate
        return run_with_estimate(system, raise_errors=raise_errors, **options)
    return Execution(system, **options).run(raise_errors=raise_errors)
