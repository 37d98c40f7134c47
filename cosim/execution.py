"""Execution: checks, slaves, initialization, the stepping loop, stop conditions, errors.

:class:`Execution` runs a :class:`cosim.ssp.system_model.SystemStructure` with an algorithm object
(:class:`cosim.algorithm.Algorithm`, whose docstring gives the call order and who owns what), an
initialization strategy (:mod:`cosim.algorithm.initialization`) and observers (:class:`cosim.observer.Observer`):

1. **Checks** (:func:`cosim.ssp.system_check.check_run`, the same as ``cosim validate``): FMU files,
   connection endpoints, causality, types, units, parameter bindings, the experiment, the step of
   each component against the sample periods its FMU declares; every problem is reported before
   anything is instantiated.
2. **Slaves** are created (``slave_factory``, default :class:`cosim.fmi.slave.FMUSlave`, or worker
   processes, :mod:`cosim.fmi.worker`; Model Exchange components a Model Exchange :class:`cosim.fmi.slave.FMUSlave`,
   :mod:`cosim.fmi.interface_choice`) and bound to the master's arrays (:class:`cosim.algorithm.Coupling`);
   ``algorithm.setup``; the observers get ``prepared``.
3. **Initialization**: ``fmi2SetupExperiment``; parameters and start values; initialization mode;
   the strategy propagates outputs to inputs; exit; ``algorithm.initialize``; ``initialized``.
4. **Stepping** (:mod:`cosim.stepping`): ``algorithm.do_step(k)`` from each communication point to
   the next, on time, until ``stop_time``; the observers get a ``step`` every ``record_every`` base
   steps (every point of a non-uniform grid) and at the end; a slave that reports it has terminated
   (fmi2Discard with fmi2Terminated) ends the run cleanly at that time; any other fmi2Discard,
   fmi2Error or fmi2Fatal stops it with an error naming component, function, variable(s) and time.
   The loop runs compiled (:mod:`cosim.native`, option ``native``) where its capability check
   (:func:`cosim.native.plan.unsupported`) allows, else in Python; both give the same results bit for bit.
5. **End**: ``algorithm.finish``; the slaves terminated and freed; the observers get ``finished``
   (the recorder closes its files, ``run.json`` is written), also after a failure.

Everything the run is and has done is kept in its record (:class:`cosim.run_state.RunRecord`,
``Execution.record``), which the observers, ``run.json``, the warnings and the error reports read.
The experiment (start, stop, base step, tolerances) falls back to the FMUs' DefaultExperiments
(:mod:`cosim.experiment`). A SIGINT, SIGTERM or SIGHUP stops the run before its next base step
with status ``interrupted``; an in-process FMU calling ``exit()`` is reported before the process
ends (:mod:`cosim.lifecycle`). The public entry point is :func:`cosim.run` (:mod:`cosim.api`).
"""
from __future__ import annotations

import logging
import math
import os
import time as _time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .ssp.accuracy_warnings import plain_exchange_warnings
from .algorithm import Algorithm, AlgorithmSetup, Coupling, algorithm_class
from .algorithm.grid import TimeGrid
from .errors import CosimError, FMIStatusError, NativeEngineError, NonFiniteError, SystemStructureError
from .experiment import check_value, resolve_tolerances
from .algorithm.initialization import (Initialization, InitializationError, captured_warnings, initialization_for,
                                       set_parameters, warn_changed_on_exit)
from .fmi.interface_choice import InterfaceFactory
from .lifecycle import StopRequest, StopSignal, exit_guard, exit_report, stop_on_signals
from .fmi.me_limits import OPTIONS as ME_LIMIT_OPTIONS, check_max_step, limits_from
from .observer import Observer, ProgressObserver, RecordingError, RunEvent, RunRecordObserver, TimeSeriesObserver
from .observer.event_rows import event_rows_for
from .output.outputs import release_results_dir, take_results_dir
from .provenance import provenance, run_record
from .output.run_result import RunInterrupted, RunResult, count_steps
from .run_options import SETTINGS, run_keywords
from .run_settings import resolve_run_settings
from .run_state import ComponentRecord, Published, RunRecord
from .fmi.slave import KINDS, Slave
from .stepping import Stepping
from .ssp.ssp_read import read_ssp
from .ssp.system_model import SystemStructure
from .ssp.system_check import check_run

__all__ = ["Execution", "RunResult", "InitializationError", "NonFiniteError", "NativeEngineError",
           "RunInterrupted", "count_steps"]


log = logging.getLogger("cosim")


def _from_record(name: str, doc: str = "") -> property:
    """A read-only attribute of the execution that is its record's ``name``."""
    return property(lambda self: getattr(self.record, name), doc=doc or f"The record's ``{name}``.")


class Execution(Stepping):
    """A co-simulation run (see the module docstring; the options are those of :func:`cosim.run`).

    ``algorithm``: a name or plug-in spec (:mod:`cosim.algorithm.registry`), an
    :class:`~cosim.algorithm.Algorithm` class, or an instance (its options are its own); None: the
    system file's, else ``jacobi``. ``algorithm_options``: ``{name: value}`` of the options a
    plug-in algorithm declares beyond the run settings. ``observers``: observers called beside the
    default ones (the recorder of ``record``/``output_dir``, the ``progress`` callback, ``run.json``
    in ``output_dir``). ``options``: the run options, declared in :mod:`cosim.run_options` (the
    step, start and stop times, the run settings, the tolerances, the Model Exchange bounds; a
    keyword not declared there is a TypeError naming the nearest one). The run settings
    (``algorithm`` ... ``init_tolerance``, ``tolerance``) default to None, "not given": the system
    file's ``wc:RunSettings``, else the master's default (:mod:`cosim.run_settings`); ``given_by``
    is the origin recorded for those given.
    """

    def __init__(self, system: SystemStructure | str | os.PathLike, *,
                 algorithm: str | Algorithm | type[Algorithm] | None = None,
                 algorithm_options: dict[str, Any] | None = None, parameters: dict[str, Any] | None = None,
                 output_dir: str | os.PathLike | None = None, record: Sequence[str] | None = None,
                 observers: Sequence[Observer] = (), progress: Callable[[float, float], None] | None = None,
                 keep_in_memory: bool = True, slave_factory: Callable[..., Slave] | None = None,
                 isolate: str | Sequence[str] | None = None, step_timeout: float | None = None,
                 native: bool | str = "auto", given_by: str = "caller", **options):
        # the run options (step, times, run settings, tolerances, ME bounds): declared in cosim.run_options,
        # an unknown one a TypeError naming the nearest
        o = run_keywords(options, "Execution()")
        if not isinstance(system, SystemStructure):
            system = read_ssp(system, validate=True)     # its schema problems are warnings, as in cosim validate
        self.system = system
        self.given_by = given_by       # the origin of the options given here ("command line", "sweep file")
        given = {key: o.get(key) for key in SETTINGS}      # the run settings (declared in cosim.run_options)
        initialization = o["initialization"]
        given["algorithm"] = algorithm if isinstance(algorithm, str) else None
        given["initialization"] = initialization if not isinstance(initialization, Initialization) else None
        if isinstance(algorithm, Algorithm):      # an instance: its options are its own
            given.update({k: v for k, v in algorithm.option_values.items() if k in given and v is not None})
        self.settings = resolve_run_settings(system, given, given_by)
        if algorithm is not None and not isinstance(algorithm, str):
            self.settings.values["algorithm"], self.settings.origins["algorithm"] = algorithm.name, given_by
        self.algorithm = self._make_algorithm(algorithm, dict(algorithm_options or {}))
        v = self.settings.values
        record_every = o["record_every"]
        if record_every < 1:
            raise ValueError("record_every must be at least 1")
        self.algorithm_name = v["algorithm"]
        self.parameters = dict(parameters or {})
        self.output_dir = Path(output_dir) if output_dir is not None else None
        self.record_every = int(record_every)
        if slave_factory is None:      # isolation: cosim.fmi.worker (SSP wc:Isolation, isolate, step_timeout)
            from .fmi.worker import slave_factory_for
            slave_factory = slave_factory_for(system, isolate, step_timeout)
        # the interface per component (SSP implementation): ME components get a Model Exchange FMUSlave
        self.slave_factory = InterfaceFactory(slave_factory, {c.name: c.implementation for c in system.components})
        if isinstance(initialization, Initialization):      # a strategy object: the caller's
            v["initialization"], self.settings.origins["initialization"] = initialization.name, given_by
            self.initializer = initialization
        else:
            self.initializer = initialization_for(v["initialization"], v["init_max_iterations"], v["init_tolerance"])
        self.initialization = v["initialization"]
        self.record = RunRecord(system, self.settings, self.algorithm, self.parameters, self.output_dir,
                                self.record_every, given_by, self.initialization,
                                isolated=self.slave_factory.isolated, interfaces=self.slave_factory.interfaces)
        self.check_finite = o["check_finite"]
        if native not in (True, False, "auto"):
            raise ValueError(f"native must be True, False or 'auto', got {native!r}")
        self.native = native
        self._native = None
        self.observers = self._observers(record, keep_in_memory, progress, list(observers))
        try:          # finite (a step and a tolerance positive), so that nothing later overflows
            self._step_size, self._start_time, self._stop_time, self._tolerance = (
                None if v is None else check_value(name, v, "given", positive=positive) for name, v, positive in
                (("step size", o["step_size"], True), ("start time", o["start_time"], False),
                 ("stop time", o["stop_time"], False), ("tolerance", o["tolerance"], True)))
        except SystemStructureError as e:
            raise ValueError(str(e)) from None
        self._tolerances = dict(o["tolerances"] or {})
        #: [s] the largest internal step of the ME components' solver (None: a fiftieth of the run)
        self.me_max_step = (check_value("the maximum ME solver step", o["me_max_step"], given_by, positive=True)
                            if o["me_max_step"] is not None else None)
        self.me_limits = limits_from({name: o[name] for name in ME_LIMIT_OPTIONS}, given_by)
        self.stop_request = StopRequest()
        self.slaves: list[Slave] = []
        self.coupling: Coupling | None = None
        self._last_time: float | None = None      # the time of the last observed communication point
        self._freed = False
        self._set_up = False                      # algorithm.setup done (finish is due)
        self.event_rows = None                    # left limits of events at communication points (_bind)

    def _make_algorithm(self, algorithm, options: dict) -> Algorithm:
        """The algorithm object: the one given, or its class (by name, plug-in spec or class) made
        with the run settings among its options and ``options`` for the others."""
        if isinstance(algorithm, Algorithm):
            if options:
                raise ValueError("algorithm_options apply to an algorithm given by name or class, "
                                 "not to an instance (give them to its constructor)")
            return algorithm
        cls = algorithm_class(algorithm if algorithm is not None and not isinstance(algorithm, str)
                              else self.settings.values["algorithm"], key="algorithm")
        values = self.settings.values
        made = {o.name: values[o.name] if o.name in values else options.pop(o.name, None) for o in cls.options}
        if options:
            raise ValueError(f"algorithm {cls.name}: unknown option(s) {', '.join(sorted(options))} "
                             f"(its options: {', '.join(o.name for o in cls.options) or 'none'})")
        return cls(**made)

    def _observers(self, record, keep_in_memory: bool, progress, extra: list) -> list[Observer]:
        """The default observers (recorder, progress, run.json last) around the caller's."""
        out: list[Observer] = [TimeSeriesObserver(record, self.output_dir, keep_in_memory)]
        if progress is not None:
            out.append(ProgressObserver(progress))
        out += extra
        if self.output_dir is not None:
            out.append(RunRecordObserver(self.output_dir))
        return out

    status = _from_record("status", "created, prepared, initialized, completed, terminated, interrupted, failed")
    k = _from_record("step", "The base steps done.")
    error = _from_record("error")
    engine = _from_record("engine", '"native" or "python", chosen in prepare.')
    engine_note = _from_record("engine_note", "Why the compiled loop does not run (auto, False).")
    check = _from_record("check")
    experiment = _from_record("experiment")
    tolerances = _from_record("tolerances")
    multiples = _from_record("multiples")
    provenance = _from_record("provenance", "Package versions, FMU guids and sha256 (prepare).")
    init_iterations = _from_record("init_iterations")
    wall_time_s = _from_record("wall_time_s")
    h = _from_record("base_step", "[s] the base step, once prepared.")
    t0 = _from_record("start_time", "[s] the start time, once prepared.")
    stop = _from_record("stop_time", "[s] the stop time, once prepared.")
    n_steps = _from_record("steps", "The base steps of the whole run (0 before it is prepared).")

    @property
    def timeseries(self) -> TimeSeriesObserver | None:
        """The first time-series observer (whose table the RunResult holds)."""
        return next((o for o in self.observers if isinstance(o, TimeSeriesObserver)), None)

    @property
    def recorder(self):
        ts = self.timeseries
        return ts.recorder if ts is not None else None

    @property
    def order(self) -> list[str] | None:
        """The Gauss-Seidel order that runs (None for an algorithm without one)."""
        return self.algorithm.report()["order"]

    def _notify(self, kind: str, t: float, k: int = 0, fraction: float = 0.0, observers=None) -> None:
        event = RunEvent(kind, t, k, self.record, fraction)
        for o in (self.observers if observers is None else observers):
            o.notify(event)

    # ---- preparation
    def prepare(self) -> None:
        """Check the system, create and bind the slaves, set up the algorithm and the observers
        (nothing is instantiated yet). The results folder is locked first, until the run is finished."""
        self._lock = getattr(self, "_lock", False) or bool(self.output_dir and take_results_dir(self.output_dir))
        system, record = self.system, self.record
        # what a run refuses for the system's own reasons, as `cosim validate` finds it (one check)
        rep, exp = check_run(system, self.parameters, start=self._start_time, stop=self._stop_time,
                             step=self._step_size, given_by=self.given_by)
        record.check = rep
        record.provenance = provenance(system, rep.descriptions)
        rep.raise_if_errors()
        record.experiment = exp
        record.tolerances = resolve_tolerances(system, rep.descriptions, self._tolerance, self._tolerances,
                                               self.given_by, system.run_settings.get("tolerance"))
        for w in rep.warnings:           # a refused run shows its errors only (cosim validate shows all)
            log.warning("%s", w)
        for n in rep.notes:
            log.info("%s", n)
        h, t0, stop = float(exp.step), float(exp.start), float(exp.stop)
        # the algorithm's grid: base step / refine (1: the base step); a sampled component's multiple scales
        refine = self.algorithm.refinement(h)
        h /= refine
        record.base_step, record.start_time, record.stop_time = h, t0, stop
        record.grid = grid = TimeGrid.of(t0, h, count_steps(t0, stop, h))
        if not math.isclose(t0 + grid.steps * h, stop, rel_tol=1e-12, abs_tol=1e-12 * h):
            log.warning("stop time %g s is not a whole number of base steps of %g s; the run ends at %.12g s",
                        stop, h, t0 + grid.steps * h)
        record.multiples = {name: m * refine if m > 1 else 1 for name, m in rep.step_multiples.items()}
        check_max_step(self.me_max_step, self.me_limits, record)
        record.accuracy_warnings = plain_exchange_warnings(record)
        self._check_grid()
        published: dict[str, list] = {}
        for o in self.observers:
            for comp, var in o.variables(record):
                published.setdefault(comp, []).append(var)
        self.slaves = []
        try:                                   # the slaves are freed again if anything below fails
            for comp in system.components:
                self.slaves.append(self.slave_factory(comp.name, comp.path, rep.descriptions[comp.name]))
            self._bind(rep, published)
        except BaseException:
            self._free_all()
            raise
        record.status = "prepared"

    def _check_grid(self) -> None:
        """An algorithm without a uniform grid runs only with observers that do not need one."""
        if self.algorithm.uniform_grid:
            return
        needs = [type(o).__name__ for o in self.observers if o.uniform_grid]
        if needs or self.record_every > 1:
            what = ", ".join(needs) if needs else f"record_every = {self.record_every}"
            raise ValueError(f"algorithm {self.algorithm.name} has no uniform time grid; {what} needs one")

    def _bind(self, rep, published) -> None:
        """Couple the slaves, set up the algorithm and the observers, choose the stepping loop."""
        record = self.record
        self.coupling = c = Coupling(self.slaves, rep.links, record.multiples, published)
        c.bind()
        names = [comp.name for comp in self.system.components]
        edges = [(link.src_component, link.dst_component) for link in rep.links]
        g = record.grid
        self.algorithm.setup(AlgorithmSetup(c, g.start, g.base_step, g.steps, names, edges, g))
        self._set_up = True
        record.published = Published(c.Y, c.position)
        record.components = [ComponentRecord(s.name, s.description, s.capabilities.interface, io.multiple,
                                             s.get_values, s.record)
                             for s, io in zip(self.slaves, c.io)]
        # every Real output the master reads (connected or recorded) is checked for NaN/Inf
        reals = sorted((i, f"{comp}.{v}") for (comp, v), (kind, i) in c.position.items() if kind == "Real")
        self.finite_checks = [(c.Y["Real"], np.array([i for i, _ in reals], dtype=np.intp),
                              [name for _, name in reals])]
        self.event_rows = event_rows_for(c)
        self._notify("prepared", g.start)
        record.recorder = self.recorder
        self._choose_engine()

    def _choose_engine(self) -> None:
        """``engine``: "native" when the compiled loop's capability check accepts this execution (and
        ``native`` allows it), else "python"; ``engine_note`` says why not. ``native=True``: NativeEngineError."""
        rec = self.record
        if self.native is False:
            rec.engine, rec.engine_note = "python", "native=False"
            return
        from .native.plan import unsupported
        why = unsupported(self)
        if why is None:
            rec.engine, rec.engine_note = "native", None
        elif self.native is True:
            self._free_all()
            raise NativeEngineError(f"the compiled stepping loop (native=True, --engine native) cannot run "
                                    f"this system: {why}; use native='auto' or False (--engine auto|python)")
        else:
            rec.engine, rec.engine_note = "python", why
        log.debug("stepping loop: %s%s", rec.engine, f" ({why})" if why else "")

    # ---- initialization
    def initialize(self) -> None:
        """Instantiate, set up, set parameters, run the initialization strategy, exit."""
        rec = self.record
        if rec.status == "created":
            self.prepare()
        t0 = rec.start_time
        c = self.coupling
        try:
            with captured_warnings() as rec.initialization_warnings:   # for run.json
                for s in self.slaves:
                    s.instantiate()
                for s in self.slaves:
                    s.setup_experiment(t0, rec.stop_time, tolerance=rec.tolerances.get(s.name, (None,))[0])
                    if s.description.interface == "ModelExchange":
                        s.set_me_limits(self.me_limits)
                        if self.me_max_step is not None:
                            s.set_max_step(self.me_max_step)
                set_parameters(self.slaves, self.check.parameters)
                for s in self.slaves:
                    s.enter_initialization_mode()
                rec.init_iterations = self.initializer.propagate(self.slaves, c, rec.check, t0)
                for s in self.slaves:
                    s.read_outputs()           # with the inputs as last set
                before = {k: c.Y[k].copy() for k in KINDS}
                for s in self.slaves:
                    s.exit_initialization_mode()
                for s in self.slaves:
                    s.read_outputs()
                warn_changed_on_exit(c, before)
        except FMIStatusError as e:
            raise e.at_time(t0, "initialization") from None
        self.algorithm.initialize()
        rec.step = 0
        t = rec.grid.time(0)
        self._notify("initialized", t, 0)
        self._last_time = t
        self._check_finite(t0)
        rec.status = "initialized"

    # ---- running
    def run(self, raise_errors: bool = True) -> RunResult:
        """Prepare, initialize and step to the stop time; finish; return a RunResult.

        Errors stop the run; the observers get ``finished`` (the results up to that time and
        ``run.json`` are written), then the error is raised (``raise_errors``) or returned in the
        result. SIGINT, SIGTERM and SIGHUP (main thread) stop it before the next step: status
        ``interrupted``, ``info["signal"]`` the signal's name; :class:`RunInterrupted` is raised if
        ``raise_errors``.
        """
        wall0 = _time.perf_counter()
        rec = self.record
        if rec.status == "created" and self.output_dir is not None:
            self._lock = take_results_dir(self.output_dir)      # refused (in use): nothing is written
        with stop_on_signals(self.stop_request), exit_guard(lambda status: exit_report(rec, status)):
            try:
                if rec.status == "created":
                    self.prepare()
                if rec.status == "prepared":
                    self.initialize()
                self._loop()
            except CosimError as e:
                rec.status = "failed"
                rec.error = e
            except StopSignal:          # inside a step (the ME solver) or the initialization: at the last step done
                self._interrupted(rec.step, observe=False)
            except BaseException:       # a second signal (KeyboardInterrupt), or a bug
                rec.status = "interrupted" if self.stop_request.signum is not None else "failed"
                rec.signal = self.stop_request.name
                rec.wall_time_s = _time.perf_counter() - wall0
                self._finish()
                raise
            rec.wall_time_s = _time.perf_counter() - wall0
            result = self._finish()
        if rec.error is not None and raise_errors:
            raise rec.error
        if rec.status == "interrupted" and raise_errors:
            raise RunInterrupted(result)
        return result

    # ---- finishing
    def _finish(self) -> RunResult:
        """The algorithm's ``finish``, the slaves terminated and freed, the observers' ``finished``
        (an observer failing there fails a run that had no error), the RunResult."""
        rec = self.record
        prepared = self._set_up
        t0 = rec.start_time if rec.start_time is not None else 0.0
        end_time = rec.time if prepared else t0
        if rec.status == "failed" and rec.error is not None and rec.error.time is not None:
            end_time = rec.error.time
        self._native = rec.pending_rows = None            # it points into the FMUs freed next
        if prepared:
            self._guarded(self.algorithm.finish)
        self._terminate_all()
        self._free_all()
        if prepared and self.output_dir is not None:       # its files, before run.json's manifest
            self._guarded(self.algorithm.write_results, self.output_dir)
        rec.recorder = self.recorder
        event = RunEvent("finished", end_time, rec.step, rec)
        for o in self.observers:
            self._guarded(o.notify, event)
        if getattr(self, "_lock", False):
            release_results_dir(self.output_dir)
        ts = self.timeseries
        return RunResult(rec.status if rec.status != "initialized" else "stopped", t0, end_time, rec.step,
                         ts.recorder.table() if ts is not None and ts.recorder is not None else None,
                         self.output_dir, rec.error, self.info(end_time))

    def _guarded(self, call, *args) -> None:
        """``call(*args)`` at the end of a run: a failure is logged and fails a run that had no error."""
        try:
            call(*args)
        except Exception as e:
            log.error("%s", e)
            if self.record.error is None:
                self.record.status = "failed"
                self.record.error = e if isinstance(e, CosimError) else RecordingError(str(e))

    def info(self, end_time: float | None = None) -> dict:
        """What ``run.json`` holds (:func:`cosim.provenance.run_record` of the record)."""
        return run_record(self.record, end_time)

    def _terminate_all(self) -> None:
        for s in self.slaves:
            try:
                s.terminate()
            except Exception:
                pass

    def _free_all(self) -> None:
        if self._freed:
            return
        for s in self.slaves:
            try:
                s.free()
            except Exception:
                pass
        self._freed = True
