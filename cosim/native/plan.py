"""The program of the compiled stepping loop, written from the Python algorithm objects.

:class:`NativeLoop` is built once per run, after initialization (the FMU instances exist). It
does not re-derive the schedule: it translates the objects the Python path steps with, so both
paths do the same operations in the same order:

* per slave (:class:`cosim.fmi.slave.FMUSlave` after ``bind``): its fmi2Component, the fmi2DoStep
  pointer and, per kind, the fmi2Set*/fmi2Get* pointer, the ctypes value-reference array, its
  length and the buffer address (a slice of the master's ``U``/``Y``), from
  ``FMUSlave.loop_handles()``, i.e. exactly the calls ``write_inputs``, ``do_step`` and
  ``read_outputs`` make;
* per :class:`cosim.algorithm.coupling.Gather`: its takes (``Y``, the ``U`` view, the index array) and
  transformations (the ``U`` view, factor, offset);
* Jacobi: the phase table ``Jacobi.phases`` (index ``k % period``: the gather, the stepping
  slaves with their multiples, the publishing slaves); Gauss-Seidel: ``GaussSeidel.schedule`` in
  its order;
* the feedthrough refresh: ``FeedthroughRefresh.due`` (per phase the components due, their
  gathers and Real input views), its tolerance and bound of sweeps;
* the addresses of every Real output the NaN/Inf check reads and of every recorded value.

The program is a flat int64 array (layout below, read by ``loop.c``) and four doubles
``t0, h, div, tol``; addresses are taken from numpy (``.ctypes.data``) and ctypes, and every
array they point into is kept alive by the plan (and by the Execution, which owns them).

Layout: ``version, ns, tn, hn, nslaves, ngathers, gauss_seidel, nphases, nrefresh, max_sweeps``;
per slave ``comp, doStep, nw, (fn, vr, n, buf) * nw, nr, (fn, vr, n, buf) * nr``; per gather
``ntake, (kind, Y, U, src, n) * ntake, ntr, (U, factor, offset, n) * ntr``; Jacobi per phase
``gather|-1, nstep, (slave, m) * nstep, nread, slave * nread`` or Gauss-Seidel per entry
``slave, m, gather``; per refresh phase ``ndue, (slave, gather, U, n) * ndue``; ``nfinite,
address * nfinite, ncols, (kind, address) * ncols``. kind 0 is float64, 1 int32.
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..algorithm import GaussSeidel, Jacobi
from ..algorithm.coupling import Gather
from ..observer import TimeSeriesObserver
from ..fmi.slave import FMUSlave
from . import extension

__all__ = ["NativeLoop", "unsupported", "ALGORITHMS", "CHUNK"]

#: the algorithms the compiled loop runs: exactly these classes (a subclass may step differently)
ALGORITHMS = (Jacobi, GaussSeidel)

#: base steps per call into C at most: progress reports, Ctrl-C and the recorder's time-based
#: flush are handled between calls, at a cost of a few microseconds per call
CHUNK = 1000

#: the FMUSlave methods whose behaviour the compiled loop reproduces; a subclass that overrides
#: one of them (a timing wrapper, a fault injector) runs in Python
_HOT_PATH = ("write_inputs", "read_outputs", "do_step", "step_status", "writer_status", "reader_status",
             "loop_handles")


def unsupported(execution) -> str | None:
    """Why the compiled loop cannot run this (prepared) execution, or None if it can: the
    capability check. It runs the algorithms of :data:`ALGORITHMS` with hold extrapolation;
    one :class:`cosim.observer.TimeSeriesObserver` (its rows written by the loop) and observers
    that want no ``step`` events (``every_step = False``: progress, run.json), which are called
    between its calls; in-process Co-Simulation :class:`cosim.fmi.slave.FMUSlave` s (not a Model
    Exchange slave, not FMI 3.0: ``capabilities.compiled_loop``)."""
    module, why = extension()
    if module is None:
        return why
    if not hasattr(module, "STOPPED"):
        return ("the extension cosim.native._loop is older than its source loop.c; rebuild it with "
                "'python setup.py build_ext --inplace'")
    alg = execution.algorithm
    if type(alg) not in ALGORITHMS:
        return (f"it runs the algorithms {', '.join(a.name for a in ALGORITHMS)}, not {alg.name} "
                f"({type(alg).__module__}.{type(alg).__qualname__})")
    if alg.extrapolation != "hold":
        return f"{alg.extrapolation} extrapolation runs in Python only"
    recorders = [o for o in execution.observers if type(o) is TimeSeriesObserver]
    others = [type(o).__name__ for o in execution.observers if o.every_step and type(o) is not TimeSeriesObserver]
    if others:
        return f"the observer(s) {', '.join(others)} want every communication point, which the loop does not give"
    if len(recorders) != 1:
        return f"it writes the rows of exactly one TimeSeriesObserver, and this run has {len(recorders)}"
    if any(callable(s) for s in recorders[0].sources):
        return "String or Binary variables are recorded (read from their FMUs per row, in Python)"
    for s in execution.slaves:
        reason = _slave_reason(s)
        if reason:
            return reason
    if isinstance(alg.grid_origin, int):
        reach = max(execution.multiples.values(), default=1) + execution.n_steps
        if abs(alg.grid_origin) + reach * abs(alg.grid_step) >= 2 ** 63:
            return "the communication points in nanoseconds exceed 64-bit integers"
    return None


def _slave_reason(s) -> str | None:
    caps = s.capabilities
    if caps.interface == "ModelExchange":
        return (f"component '{s.name}' is a Model Exchange FMU, integrated by the master's solver "
                f"(cosim.fmi.me_integration) in Python")
    if caps.isolated:
        return f"component '{s.name}' runs in its own worker process (isolated)"
    if not isinstance(s, FMUSlave):
        return f"component '{s.name}' is a {type(s).__name__}, not an in-process FMUSlave"
    if not caps.compiled_loop:
        return f"component '{s.name}' is an FMI 3.0 FMU (cosim.fmi.fmi3_binding), stepped by the Python loop"
    for name in _HOT_PATH:
        if getattr(type(s), name) is not getattr(FMUSlave, name):
            return f"component '{s.name}': {type(s).__name__} overrides FMUSlave.{name}"
    return None


class NativeLoop:
    """The compiled loop of one prepared and initialized :class:`cosim.execution.Execution`.

    ``run(k, stop, end)`` advances from base step ``k`` toward ``end`` (``<= stop``, the bound
    of the Execution's loop: a row is recorded there) and returns the loop's code
    (``DONE``, ``BLOCK_FULL``, ``TERMINATED``, ``NONFINITE``); ``k``, ``slave`` tell where it
    stopped. Rows go straight into the recorder's block; the refresh counters of the Python
    refresh object are kept up to date.
    """

    def __init__(self, execution):
        self.module, why = extension()
        if self.module is None:
            raise RuntimeError(why)
        alg = execution.algorithm
        self.refresh = alg.refresh
        self.sink = _RowSink(execution.recorder)
        program = _Program(execution)
        self.loop = self.module.Loop(np.array(program.ints, dtype=np.int64), np.array(program.doubles),
                                     _status_handler(list(execution.slaves)))
        self._keep = program.keep
        self._sweeps = self._calls = 0

    @property
    def k(self) -> int:
        return self.loop.k

    @property
    def slave(self) -> int:
        return self.loop.slave

    def run(self, k: int, stop: int, end: int, every: int, check: bool) -> int:
        address, free = self.sink.free()
        try:
            return self.loop.run(k, stop, end, every, check, address, free)
        finally:
            self.sink.commit(self.loop.rows)
            self._count_refresh()

    def _count_refresh(self) -> None:
        if self.refresh is not None:
            self.refresh.sweeps += self.loop.sweeps - self._sweeps
            self.refresh.calls += self.loop.calls - self._calls
            self._sweeps, self._calls = self.loop.sweeps, self.loop.calls


def _status_handler(slaves):
    """``on_status(slave, op, j, status, t, h)`` for loop.c: FMUSlave's own handlers, called where
    the Python path calls them (op 0: the j-th batch of write_inputs, 1: of read_outputs, 2:
    do_step). True: go on (fmi2Warning); False: the FMU terminated; otherwise they raise.

    A closure over the slaves, not a method of the plan: the C object holding it is not tracked
    by the garbage collector, so a reference back to the plan would be a cycle never freed."""
    def on_status(i: int, op: int, j: int, status: int, t: float, h: float) -> bool:
        s = slaves[i]
        if op == 2:
            return s.step_status(status, t, h)
        if op == 0:
            s.writer_status(j, status)
        else:
            s.reader_status(j, status)
        return True
    return on_status


class _RowSink:
    """Rows written by the compiled loop straight into the free rows of a
    :class:`cosim.observer.recorder.TimeSeriesRecorder` (``free_rows`` / ``commit``)."""

    def __init__(self, recorder):
        rows = recorder.free_rows()
        if rows.dtype != np.float64 or not rows.flags["C_CONTIGUOUS"]:
            raise RuntimeError("the recorder's rows must be a C-contiguous float64 array")
        self.recorder = recorder

    def free(self) -> tuple[int, int]:
        """Address of the first free row of the block, and the free rows (at least one)."""
        rows = self.recorder.free_rows()
        return rows.ctypes.data, rows.shape[0]

    def commit(self, rows: int) -> None:
        self.recorder.commit(rows)


class _Program:
    """The flat program of one execution (module docstring)."""

    def __init__(self, execution):
        c, alg = execution.coupling, execution.algorithm
        if not isinstance(alg, (Jacobi, GaussSeidel)):
            raise RuntimeError(f"no compiled loop for the algorithm {alg.name}")
        self.ints: list[int] = []
        self.keep: list = []
        self.index = {id(s): i for i, s in enumerate(c.slaves)}
        gathers = _gathers_of(alg)
        self.gather_id = {id(g): n for n, g in enumerate(gathers)}
        self._header(alg, len(c.slaves), len(gathers))
        for s in c.slaves:
            self._slave(s)
        for g in gathers:
            self._gather(g)
        self._schedule(alg)
        self._refresh(alg.refresh)
        self._cells(execution)

    def _header(self, alg, nslaves: int, ngathers: int) -> None:
        """Time (int64 nanoseconds or floats, as Algorithm.time), sizes, the refresh's bounds."""
        refresh = alg.refresh
        ns = isinstance(alg.grid_origin, int)
        gs = isinstance(alg, GaussSeidel)
        self.put(1, ns, alg.grid_origin if ns else 0, alg.grid_step if ns else 0, nslaves, ngathers, gs,
                 len(alg.schedule) if gs else len(alg.phases), len(refresh.due) if refresh else 0,
                 refresh.max_sweeps if refresh else 1)
        self.doubles = [0.0 if ns else alg.grid_origin, 0.0 if ns else alg.grid_step, alg.grid_divisor,
                        refresh.tol if refresh else 0.0]

    def _schedule(self, alg) -> None:
        """Gauss-Seidel's entries in its order, or Jacobi's phase table."""
        if isinstance(alg, GaussSeidel):
            for i, m, _, g in alg.schedule:
                self.put(i, m, self.gather_id[id(g)])
            return
        for g, steps, reads in alg.phases:
            self.put(-1 if g is None else self.gather_id[id(g)], len(steps))
            for s, m in steps:
                self.put(self.index[id(s)], m)
            self.put(len(reads), *[i for i, _ in reads])

    def _refresh(self, refresh) -> None:
        """Per phase of the feedthrough refresh the components due, their gathers and Real inputs."""
        for due in (refresh.due if refresh is not None else ()):
            self.put(len(due))
            for s, g, view in due:
                self.put(self.index[id(s)], self.gather_id[id(g)], self.address(view), len(view))

    def _cells(self, execution) -> None:
        """The Real outputs the NaN/Inf check reads, then the recorded values (kind, address)."""
        finite = [self.address(a) + int(i) * a.itemsize for a, idx, _ in execution.finite_checks for i in idx]
        self.put(len(finite), *finite)
        sources = execution.timeseries.sources
        self.put(len(sources))
        for arr, i in sources:
            self.put(_kind(arr), self.address(arr) + int(i) * arr.itemsize)

    def put(self, *values) -> None:
        self.ints.extend(int(v) for v in values)

    def address(self, a: np.ndarray) -> int:
        if not a.flags["C_CONTIGUOUS"]:
            raise RuntimeError("the compiled loop needs contiguous arrays")
        self.keep.append(a)
        return a.ctypes.data

    def _slave(self, s: FMUSlave) -> None:
        comp, do_step, writers, readers = s.loop_handles()
        comp = getattr(comp, "value", comp)               # FMPy keeps the fmi2Component as an int
        if not comp:
            raise RuntimeError(f"component '{s.name}': the FMU is not instantiated (or was freed)")
        self.put(comp, _function(do_step))
        for table in (writers, readers):
            self.put(len(table))
            for f, vr, n, ptr, kind, vrs, buf in table:
                self.keep.append(vr)
                self.put(_function(f), ctypes.addressof(vr), n, ctypes.cast(ptr, ctypes.c_void_p).value)

    def _gather(self, g: Gather) -> None:
        if g.ex is not None:
            raise RuntimeError("extrapolated gathers run in Python only")
        self.put(len(g.parts))
        for y, view, src in g.parts:
            if src.dtype != np.int64 or _kind(y) != _kind(view):
                raise RuntimeError("gather index arrays must be int64 and the buffers of one kind")
            self.put(_kind(y), self.address(y), self.address(view), self.address(src), len(view))
        self.put(len(g.tr))
        for view, f, o in g.tr:
            self.put(self.address(view), self.address(f), self.address(o), len(view))


def _gathers_of(alg) -> list[Gather]:
    """Every _Gather the algorithm steps with, once each, in order of first use."""
    found: dict[int, Gather] = {}
    if isinstance(alg, GaussSeidel):
        candidates = [g for _, _, _, g in alg.schedule]
    else:
        candidates = [g for g, _, _ in alg.phases if g is not None]
    if alg.refresh is not None:
        candidates += [g for due in alg.refresh.due for _, g, _ in due]
    for g in candidates:
        found.setdefault(id(g), g)
    return list(found.values())


def _kind(a: np.ndarray) -> int:
    if a.dtype == np.float64:
        return 0
    if a.dtype == np.int32:
        return 1
    raise RuntimeError(f"no compiled loop for buffers of {a.dtype}")


def _function(f) -> int:
    """The C address of a ctypes function pointer (FMPy's loaded fmi2 functions)."""
    address = ctypes.cast(f, ctypes.c_void_p).value
    if not address:
        raise RuntimeError("an fmi2 function pointer is NULL")
    return address
