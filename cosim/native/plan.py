"""The program of the compiled stepping loop, written from the Python algorithm objects.

:class:`NativeLoop` is built once per run, after initialization (the FMU instances exist). It
does not re-derive the schedule: it translates the objects the Python path steps with, so both
paths do the same operations in the same order:

* per FMI 2.0 slave (:class:`cosim.fmi.slave.FMUSlave` after ``bind``): its fmi2Component, the fmi2DoStep
  pointer and, per kind, the fmi2Set*/fmi2Get* pointer, the ctypes value-reference array, its
  length and the buffer address (a slice of the master's ``U``/``Y``), from
  ``FMUSlave.loop_handles()``, i.e. exactly the calls ``write_inputs``, ``do_step`` and
  ``read_outputs`` make;
* per Model Exchange slave (:mod:`cosim.native.python_slaves`): its instance and batches as above, no
  doStep: its step and states are calls back into its own Python methods (loop.c's ``python`` argument);
* per FMI 3.0 slave (an FMUSlave over :class:`cosim.fmi.fmi3_binding.FMI3Binding`, ``loop_handles()``): the same for its
  per-type plans (one fmi3Set/Get<Type> of whole arrays into a block of the FMI type, the
  master's buffers scattered into it with the conversion and range check of ``write_inputs``),
  and the ctypes flags its ``do_step`` passes to fmi3DoStep, which its ``step_status`` reads;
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

For the variable-step master (:class:`SubLoop`) the program has no schedule (mode 2, no phases):
the gathers are ``VariableStep.gather`` of every set of stepping components (the continuous ones
with any subset of the sampled ones), with each slave's step multiple, and each ``VariableStep._sub``
is one ``Loop.sub(k, H)`` call, which makes the tables of the sub-step itself (what ``_sub`` steps and
reads) and keeps its bookkeeping (the doSteps per slave, the sampled components' last instants).
With rollback, the FMU states are kept in C too (each slave's Get/Set/FreeFMUstate, from its
binding's ``STATE_FUNCTIONS``), and so are the copies of the master's buffers ``Y`` and ``U``
(into the three snapshot slots of ``VariableStep.slots``): ``VariableStep._save`` and ``_restore``
are one ``Loop.save``/``Loop.restore`` call, and an attempt of step doubling (the coarse step, the
restore, the two halves) one ``Loop.attempt`` call; the estimate and the decisions stay Python's. The
per-slave tallies of doSteps, saves and restores are read once, when the loop returns
(:meth:`SubLoop.settle`).

Layout: ``version, ns, tn, hn, nslaves, ngathers, mode (0 Jacobi, 1 Gauss-Seidel, 2 sub-steps),
nphases, nrefresh, max_sweeps``;
per slave ``0, comp, doStep, nw, (fn, vr, n, buf) * nw, nr, (fn, vr, n, buf) * nr`` (FMI 2.0; 2, the same
without doStep: stepped through Python) or
``1, comp, doStep, noSetFMUStatePriorToCurrentPoint, eventModeUsed, the addresses of the four
flags fmi3DoStep writes, nw, batch * nw, nr, batch * nr`` (FMI 3.0; 3, ``comp`` and the batches:
stepped through Python) with per batch ``fn, vr, n,
block, nvalues, type, nparts, (kind, buf, js, pos, n, checked, lo, hi) * nparts``; per gather
``ntake, (kind, Y, U, src, n) * ntake, ntr, (U, factor, offset, n) * ntr``; Jacobi per phase
``gather|-1, nstep, (slave, m) * nstep, nread, slave * nread`` or Gauss-Seidel per entry
``slave, m, gather`` (nothing in mode 2); per refresh phase ``ndue, (slave, gather, U, n) * ndue``; ``nfinite,
address * nfinite, ncols, (kind, address) * ncols``; in mode 2 then ``states`` (0: the FMU states
stay Python's; 1: per slave stepped in C ``get, set, free``) and ``nbuffers, (live, slot 0, slot 1, slot 2,
bytes) * nbuffers``, per slave its step multiple, ``nsampled`` and per subset ``mask`` of the
sampled slaves (bit b: the b-th in index order) the id of the gather of the continuous slaves with
those. kind 0 is float64, 1 int32, 2 int64 or uint64
(a gather's only; the recorder reads those as float64 views).
"""
from __future__ import annotations

import ctypes

import numpy as np

from ..algorithm import GaussSeidel, Jacobi
from ..algorithm.coupling import Gather
from ..algorithm.variable_step import VariableStep
from ..observer import TimeSeriesObserver
from ..fmi.slave import FMUSlave
from . import PROGRAM_VERSION, extension, python_slaves

__all__ = ["NativeLoop", "SubLoop", "unsupported", "ALGORITHMS", "CHUNK"]

#: the algorithms the compiled loop runs: exactly these classes (a subclass may step differently);
#: VariableStep keeps its policy in Python and steps through :class:`SubLoop`
ALGORITHMS = (Jacobi, GaussSeidel, VariableStep)

#: sampled components of a variable-step run at most: a gather per subset of them is compiled
SUB_SAMPLED = 8

#: base steps per call into C at most: progress reports, Ctrl-C and the recorder's time-based
#: flush are handled between calls, at a cost of a few microseconds per call
CHUNK = 1000

#: the FMUSlave methods whose behaviour the compiled loop reproduces for a Co-Simulation slave: a
#: Model Exchange slave's (its inputs and outputs) and its step; a subclass that overrides one of them
#: (a timing wrapper, a fault injector) runs in Python
_HOT_PATH = python_slaves.HOT_PATH + ("do_step", "step_status")
#: the FMUSlave methods the variable step's states in C reproduce; a subclass that overrides one of
#: them keeps every slave's states in Python (its sub-steps still run in C)
_STATE_PATH = ("get_state", "set_state", "free_state")


def unsupported(execution) -> str | None:
    """Why the compiled loop cannot run this (prepared) execution, or None if it can: the
    capability check. It runs the algorithms of :data:`ALGORITHMS` with hold extrapolation;
    one :class:`cosim.observer.TimeSeriesObserver` (its rows written by the loop) and observers
    that want no ``step`` events (``every_step = False``: progress, run.json), which are called
    between its calls; in-process Co-Simulation :class:`cosim.fmi.slave.FMUSlave` s, FMI 2.0 or 3.0
    (``capabilities.compiled_loop``), and in-process Model Exchange ones (:mod:`cosim.native.python_slaves`)."""
    module, why = extension()
    if module is None:
        return why
    if getattr(module, "PROGRAM_VERSION", None) != PROGRAM_VERSION:
        return ("the extension cosim.native._loop is older than its source loop.c; rebuild it with "
                "'python setup.py build_ext --inplace'")
    alg = execution.algorithm
    if type(alg) not in ALGORITHMS:
        return (f"it runs the algorithms {', '.join(a.name for a in ALGORITHMS)}, not {alg.name} "
                f"({type(alg).__module__}.{type(alg).__qualname__})")
    if type(alg) is VariableStep:
        return _sub_reason(execution)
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


def _sub_reason(execution) -> str | None:
    """Why :class:`SubLoop` cannot step this variable-step run (its loop and observers stay Python's)."""
    for s in execution.slaves:
        reason = _slave_reason(s)
        if reason:
            return reason
    alg = execution.algorithm
    if sum(m > 1 for m in alg.multiple) > SUB_SAMPLED:
        return f"more than {SUB_SAMPLED} sampled components (a compiled gather per subset of them)"
    if abs(alg.grid.origin) + (max(alg.multiple, default=1) + alg.n) * abs(alg.grid.unit) >= 2 ** 63:
        return "the communication points in nanoseconds exceed 64-bit integers"
    return None


def _slave_reason(s) -> str | None:
    caps = s.capabilities
    if python_slaves.stepped_by_python(s):
        return python_slaves.reason(s)
    if caps.isolated:
        return f"component '{s.name}' runs in its own worker process (isolated)"
    if not isinstance(s, FMUSlave):
        return f"component '{s.name}' is a {type(s).__name__}, not an in-process FMUSlave"
    if not caps.compiled_loop:
        return f"component '{s.name}' cannot be stepped by the compiled loop"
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
        self.loop = _loop(self.module, program, execution.slaves)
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


class SubLoop:
    """The mechanics of a variable-step run in C (:class:`cosim.algorithm.variable_step.VariableStep`:
    ``_sub``, ``_save``, ``_restore`` and the attempts of ``_double``), whose policy (estimate,
    accept/reject, next step, events) stays in Python.

    Its program has the slaves, the gathers of every set of stepping components (continuous ones and
    any subset of the sampled ones: ``VariableStep.gather``, the objects the Python path uses), the
    feedthrough refresh, no schedule, and (``states``) the slaves' FMU state functions and the
    snapshot slots of ``Y`` and ``U`` (``VariableStep.slots``), and each slave's step multiple. ``loop``
    is the loop.c ``Loop``: ``sub``, ``save``, ``restore``, ``attempt``, ``tallies``, ``free_states``;
    it keeps the bookkeeping of its calls (also of those that raise), which :meth:`settle` brings
    into the algorithm's statistics and the Python refresh object's counters."""

    def __init__(self, execution):
        self.module, why = extension()
        if self.module is None:
            raise RuntimeError(why)
        alg = execution.algorithm
        sampled = [i for i, m in enumerate(alg.multiple) if m > 1]
        continuous = [i for i, m in enumerate(alg.multiple) if m == 1]
        for mask in range(1 << len(sampled)):
            alg.gather(tuple(sorted(continuous + [i for b, i in enumerate(sampled) if mask >> b & 1])))
        self.refresh = alg.refresh
        program = _Program(execution)
        self.loop = _loop(self.module, program, execution.slaves)
        #: whether the FMU states (and the copies of Y and U) are kept in C: Loop.save, restore, attempt
        self.states = program.states
        self._keep = program.keep
        self._sweeps = self._calls = 0
        self._tallies = ((0,) * len(alg.names),) * 3

    def settle(self, alg) -> None:
        """The bookkeeping of the loop's calls since the last settle added to ``alg.stats`` (doSteps,
        saves and restores per component) and to the Python refresh object's counters."""
        tallies = self.loop.tallies()
        stats = alg.stats
        for counts, now, before in zip((stats.do_steps, stats.saves, stats.restores), tallies, self._tallies):
            for name, a, b in zip(alg.names, now, before):
                counts[name] += a - b
        self._tallies = tallies
        if self.refresh is not None:
            self.refresh.sweeps += self.loop.sweeps - self._sweeps
            self.refresh.calls += self.loop.calls - self._calls
            self._sweeps, self._calls = self.loop.sweeps, self.loop.calls


def _loop(module, program, slaves):
    """loop.c's Loop of ``program``, with the status handler and the callbacks of the slaves it steps
    through Python (:mod:`cosim.native.python_slaves`)."""
    return module.Loop(np.array(program.ints, dtype=np.int64), np.array(program.doubles),
                       _status_handler(list(slaves)), python_slaves.callbacks(slaves))


def _status_handler(slaves):
    """``on_status(slave, op, j, status, t, h)`` for loop.c: FMUSlave's own handlers, called where
    the Python path calls them (op 0: the j-th batch of write_inputs, 1: of read_outputs, 2:
    do_step). True: go on (fmi2Warning); False: the FMU terminated; otherwise they raise.

    A closure over the slaves, not a method of the plan: the C object holding it is not tracked
    by the garbage collector, so a reference back to the plan would be a cycle never freed."""
    def on_status(i: int, op: int, j: int, status: int, t: float, h: float) -> bool:
        s = slaves[i]
        if op >= 3:                   # Get/Set/FreeFMUstate: the binding's check of its call
            s.binding.check(s.binding.STATE_FUNCTIONS[op - 3], status)
            return True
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
        if type(alg) not in ALGORITHMS:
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
        self.states = False
        if isinstance(alg, VariableStep):
            self._states(alg, c.slaves)

    def _header(self, alg, nslaves: int, ngathers: int) -> None:
        """Time (int64 nanoseconds or floats, as Algorithm.time), sizes, the refresh's bounds."""
        refresh = alg.refresh
        g = alg.grid
        ns = isinstance(g.origin, int)
        mode = _MODES[type(alg)]
        phases = len(alg.phases) if mode == 0 else len(alg.schedule) if mode == 1 else 0
        self.put(PROGRAM_VERSION, ns, g.origin if ns else 0, g.unit if ns else 0, nslaves, ngathers, mode,
                 phases, len(refresh.due) if refresh else 0,
                 refresh.max_sweeps if refresh else 1)
        self.doubles = [0.0 if ns else g.origin, 0.0 if ns else g.unit, g.divisor,
                        refresh.tol if refresh else 0.0]

    def _schedule(self, alg) -> None:
        """Gauss-Seidel's entries in its order, or Jacobi's phase table (none: the variable step's)."""
        if isinstance(alg, VariableStep):
            return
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
        """The Real outputs the NaN/Inf check reads, then the recorded values (kind, address); none
        for the variable step, whose loop (and its checks and rows) is Python's."""
        if isinstance(execution.algorithm, VariableStep):
            self.put(0, 0)
            return
        finite = [self.address(a) + int(i) * a.itemsize for a, idx, _ in execution.finite_checks for i in idx]
        self.put(len(finite), *finite)
        sources = execution.timeseries.sources
        self.put(len(sources))
        for arr, i in sources:
            self.put(_kind(arr), self.address(arr) + int(i) * arr.itemsize)

    def _states(self, alg, slaves) -> None:
        """The variable step's FMU state functions per slave (none: its states stay Python's, when it
        does not roll back or a slave's class overrides them), then its snapshot buffers."""
        in_c = [s for s in slaves if not python_slaves.stepped_by_python(s)]    # the others: their own calls
        functions = [[s.binding.f.get(name) for name in s.binding.STATE_FUNCTIONS] for s in in_c]
        self.states = alg.rollback and all(getattr(type(s), name) is getattr(FMUSlave, name)
                                           for s in in_c for name in _STATE_PATH) and all(map(all, functions))
        self.put(int(self.states))
        for fs in functions if self.states else ():
            self.put(*[_function(f) for f in fs])
        buffers = [(alg.live(key), [slot[key] for slot in alg.slots]) for key in alg.slots[0]]
        buffers = [(live, copies) for live, copies in buffers if live.nbytes]
        self.put(len(buffers))
        for live, copies in buffers:
            if any(a.nbytes != live.nbytes for a in copies):
                raise RuntimeError("a snapshot slot of the variable step differs from its buffer")
            self.put(self.address(live), *[self.address(a) for a in copies], live.nbytes)
        self.put(*alg.multiple)
        continuous = [i for i, m in enumerate(alg.multiple) if m == 1]
        sampled = [i for i, m in enumerate(alg.multiple) if m > 1]
        self.put(len(sampled))
        for mask in range(1 << len(sampled)):
            stepping = tuple(sorted(continuous + [i for b, i in enumerate(sampled) if mask >> b & 1]))
            self.put(self.gather_id[id(alg.gathers[stepping])])

    def put(self, *values) -> None:
        self.ints.extend(int(v) for v in values)

    def address(self, a: np.ndarray) -> int:
        if not a.flags["C_CONTIGUOUS"]:
            raise RuntimeError("the compiled loop needs contiguous arrays")
        self.keep.append(a)
        return a.ctypes.data

    def _slave(self, s: FMUSlave) -> None:
        if str(s.description.fmi_version).startswith("3"):
            self._slave3(s)
            return
        comp, do_step, writers, readers = s.loop_handles()
        if python_slaves.stepped_by_python(s):         # kind 2: its step through Python
            self.put(2, _instance(s, comp))
        else:
            self.put(0, _instance(s, comp), _function(do_step))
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


    def _slave3(self, s: FMUSlave) -> None:
        """An FMI 3.0 slave: its fmi3DoStep arguments and flags, then per FMI type of
        ``write_inputs``/``read_outputs`` the call, its block and the parts of the master's
        buffers scattered into it (``FMI3Binding.loop_handles``)."""
        comp, do_step, writes, reads, flags, no_set_prior, event_mode = s.loop_handles()
        if python_slaves.stepped_by_python(s):         # kind 3: its step through Python
            self.put(3, _instance(s, comp))
        else:
            self.put(1, _instance(s, comp), _function(do_step), no_set_prior, event_mode,
                     *[ctypes.addressof(f) for f in flags])
            self.keep.append(flags)
        for table in (writes, reads):
            self.put(len(table))
            for f, fname, vr, n, block, ptr, entries in table:
                self.keep.append(vr)
                ftype = _FMI3_TYPES.get(block.dtype.type)
                if ftype is None:
                    raise RuntimeError(f"component '{s.name}': no compiled loop for {fname} of {block.dtype}")
                self.put(_function(f), ctypes.addressof(vr), n, self.address(block), len(block), ftype, len(entries))
                for buf, js, pos, lo_hi, names in entries:
                    kind = _KIND3.get(buf.dtype.type)
                    if kind not in _PAIRS[ftype] or (lo_hi is not None and kind not in (1, 2)):
                        raise RuntimeError(f"component '{s.name}': no compiled loop for {fname} from {buf.dtype}")
                    lo, hi = lo_hi if lo_hi is not None else (0, 0)
                    self.put(kind, self.address(buf), self.address(_index(js)), self.address(_index(pos)), len(js),
                             lo_hi is not None, lo, hi)


def _instance(s, comp) -> int:
    """The address of the FMU instance (FMPy keeps the fmi2Component as an int or c_void_p)."""
    comp = getattr(comp, "value", comp)
    if not comp:
        raise RuntimeError(f"component '{s.name}': the FMU is not instantiated (or was freed)")
    return comp


def _index(a: np.ndarray) -> np.ndarray:
    if a.dtype != np.int64:
        raise RuntimeError("the compiled loop needs int64 index arrays")
    return a


#: loop.c's code of each FMI 3.0 block dtype (T_F64 ... T_BOOL) and of each master buffer dtype
#: (K_F64 ... K_U64), and which buffer kinds each FMI 3.0 type is exchanged with
#: (cosim.fmi.fmu_description.KIND_OF_TYPE; Enumeration is called as Int64 with an int32 buffer)
_FMI3_TYPES = {np.float64: 0, np.float32: 1, np.int8: 2, np.uint8: 3, np.int16: 4, np.uint16: 5, np.int32: 6,
               np.uint32: 7, np.int64: 8, np.uint64: 9, np.bool_: 10}
_KIND3 = {np.float64: 0, np.int32: 1, np.int64: 2, np.uint64: 3}
_PAIRS = {0: (0,), 1: (0,), 2: (1,), 3: (1,), 4: (1,), 5: (1,), 6: (1,), 7: (2,), 8: (1, 2), 9: (3,), 10: (1,)}


#: loop.c's mode of each algorithm: MODE_JACOBI, MODE_GAUSS_SEIDEL, MODE_SUB
_MODES = {Jacobi: 0, GaussSeidel: 1, VariableStep: 2}


def _gathers_of(alg) -> list[Gather]:
    """Every _Gather the algorithm steps with, once each, in order of first use."""
    found: dict[int, Gather] = {}
    if isinstance(alg, VariableStep):
        candidates = list(alg.gathers.values())
    elif isinstance(alg, GaussSeidel):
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
    if a.dtype in (np.int64, np.uint64):      # FMI 3.0's 64-bit integers, copied as they are
        return 2
    raise RuntimeError(f"no compiled loop for buffers of {a.dtype}")


def _function(f) -> int:
    """The C address of a ctypes function pointer (FMPy's loaded fmi2 functions)."""
    address = ctypes.cast(f, ctypes.c_void_p).value
    if not address:
        raise RuntimeError("an fmi2 function pointer is NULL")
    return address
