"""The FMI 3.0 binding (:class:`cosim.fmi.fmi_binding.Binding`): an FMI 3.0 FMU loaded by FMPy
(``fmpy.fmi3.FMU3Slave`` for Co-Simulation, ``FMU3Model`` for Model Exchange).

The master addresses scalar elements (:mod:`cosim.fmi.fmi3_description`: each element of an array is
one Variable whose ``vr`` is its number in the description); this binding maps them back to the
FMU's value references and calls each ``fmi3Get<Type>``/``fmi3Set<Type>`` once per type with
every array whole, as FMI 3.0 requires:

* **values**: the inputs and parameters are held in per-type arrays of the FMI type (the
  *shadow*, initialized from the start values); setting one element writes it there and sets the
  whole array, so the other elements keep their values. Float32 receives the master's float64
  rounded to the nearest float32; a narrower integer (Int8 ... UInt16) receives the master's int32
  after a range check (SlaveError naming the variable and value, never a silent wrap); Boolean is
  0/1 in the master. Enumerations go through the Int64 calls.
* **String and Binary** are set and read by value (``set_values``/``get_values``; Binary as
  ``bytes``, or a hex string when set), not exchanged in the hot path.
* **Co-Simulation stepping** (:meth:`FMI3Binding.step`): ``fmi3DoStep`` with
  ``noSetFMUStatePriorToCurrentPoint = false`` when the FMU can get and set its state (the
  variable-step master may roll it back); ``terminateSimulation`` ends the run cleanly;
  ``eventHandlingNeeded`` of an FMU with ``hasEventMode`` (instantiated with ``eventModeUsed``)
  is left to the interface strategy (:attr:`FMI3Binding.event_needed`,
  :mod:`cosim.fmi.cs_stepping`); an early return is not allowed (``earlyReturnAllowed = false``),
  and one returned all the same raises :class:`~cosim.errors.FMIStatusError` with status 2
  (discard), which the variable-step master counts as a rejected step. Intermediate update is
  not used.
* **the event iteration** (:meth:`FMI3Binding.event_update`): fmi3EnterEventMode,
  fmi3UpdateDiscreteStates until no discrete state needs an update, then fmi3EnterStepMode
  (Co-Simulation) or fmi3EnterContinuousTimeMode (Model Exchange);
* **Model Exchange**: fmi3InstantiateModelExchange, the function names of
  :data:`cosim.fmi.me_integrator.FMI3_FUNCTIONS`; the left limits are read with the output plan's
  calls into blocks of their own (:meth:`FMI3Binding.bind_left_limits`);
* **FMU state**: fmi3GetFMUState/SetFMUState/FreeFMUState.

Times in seconds.
"""
from __future__ import annotations

from ctypes import POINTER, byref, c_bool, c_char_p, c_double, c_size_t, c_uint, c_uint8, cast
from typing import Any, Sequence

import numpy as np

from ..errors import SlaveError
from .fmi_binding import KINDS, Binding, utf8_text
from ..stop import SIGNALLED, StopSignal
from .me_integrator import FMI3_FUNCTIONS

__all__ = ["FMI3Binding", "DTYPES", "MAX_EVENT_ITERATIONS"]

#: the numpy dtype of each numeric FMI 3.0 type (Enumeration: Int64)
DTYPES = {"Float32": np.float32, "Float64": np.float64, "Int8": np.int8, "UInt8": np.uint8, "Int16": np.int16,
          "UInt16": np.uint16, "Int32": np.int32, "UInt32": np.uint32, "Int64": np.int64, "UInt64": np.uint64,
          "Boolean": np.bool_, "Enumeration": np.int64}
#: fmi3UpdateDiscreteStates calls of one event before the slave gives up
MAX_EVENT_ITERATIONS = 100


def _call_type(t: str) -> str:
    """The name in fmi3Get<name>/fmi3Set<name> of FMI 3.0 type ``t``."""
    return "Int64" if t == "Enumeration" else t


def _pointer(arr: np.ndarray):
    """A ctypes pointer of the element type of the contiguous numpy array ``arr``."""
    return arr.ctypes.data_as(POINTER(np.ctypeslib.as_ctypes_type(arr.dtype)))


def _parse(t: str, text: str | None) -> Any:
    """A start value (text of the modelDescription, or None) of FMI 3.0 type ``t``."""
    if t == "String":
        return "" if text is None else text
    if t == "Binary":
        return b"" if text is None else bytes.fromhex(text)
    if text is None:
        return 0
    if t == "Boolean":
        return text.strip().lower() in ("true", "1")
    if t in ("Float32", "Float64"):
        return float(text)
    return int(text)


def _parse_starts(t: str, texts: list) -> list:
    """:func:`_parse` of each start value, each distinct text once (an array of a million
    elements has one start value or a few)."""
    parsed: dict = {}
    return [parsed[x] if x in parsed else parsed.setdefault(x, _parse(t, x)) for x in texts]


def _consecutive(vrs: Sequence[int], j: int, limit: int) -> int:
    """How many of ``vrs[j:]``, at most ``limit`` (at least 1), are the consecutive numbers from ``vrs[j]``."""
    if limit <= 1:
        return 1
    run = np.asarray(vrs[j:j + limit], dtype=np.int64)
    off = np.flatnonzero(run != run[0] + np.arange(len(run)))
    return int(off[0]) if off.size else len(run)


class _Elements:
    """``elements[number]``: ``(FMI type, the FMU's value reference, flat index)`` of an element of
    an FMI 3.0 description's :class:`~cosim.fmi.fmi3_elements.ElementVariables`, found when asked."""

    def __init__(self, variables):
        self._variables = variables

    def __getitem__(self, number: int) -> tuple[str, int, int]:
        v, k = self._variables.locate(int(number))
        return v.type, v.fmi_vr, k


#: the FMI 3.0 types of the fmi3Get<Type>/fmi3Set<Type> functions
_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
          "String", "Binary")
_VALUES = tuple(f"fmi3{op}{t}" for op in ("Get", "Set") for t in _TYPES)
_COMMON = ("fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3FreeInstance",
           "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3EnterEventMode",
           "fmi3UpdateDiscreteStates", *_VALUES)


class FMI3Binding(Binding):
    """One FMI 3.0 FMU instance (module docstring)."""

    prefix = "fmi3"
    FMPY_MODULE = "fmpy.fmi3"
    FMPY_CLASSES = {"CoSimulation": "FMU3Slave", "ModelExchange": "FMU3Model"}
    FUNCTIONS = {"CoSimulation": (*_COMMON, "fmi3DoStep", "fmi3EnterStepMode"),
                 "ModelExchange": (*_COMMON, "fmi3SetTime", "fmi3SetContinuousStates",
                                   "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators",
                                   "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
                                   "fmi3CompletedIntegratorStep", "fmi3EnterContinuousTimeMode")}
    STATE_FUNCTIONS = ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState")
    INSTANTIATE = {"CoSimulation": "fmi3InstantiateCoSimulation", "ModelExchange": "fmi3InstantiateModelExchange"}
    me_functions = FMI3_FUNCTIONS

    def __init__(self, name: str, description):
        super().__init__(name, description)
        d = self.description
        if d.clocks:
            self.free()
            raise SlaveError(f"component '{name}': the FMI 3.0 FMU {d.path} has clocks ({', '.join(d.clocks)}); "
                             f"clocked FMUs are not supported", name)
        #: eventModeUsed (Co-Simulation with hasEventMode): the strategy handles the events
        self.event_mode = d.has_event_mode and self.interface == "CoSimulation"
        #: after :meth:`step`: the FMU asked for event handling (eventHandlingNeeded in event mode)
        self.event_needed = False
        self.last_successful_time: float | None = None
        self._tolerance: float | None = None
        self._start, self._stop = 0.0, None
        # element number -> (FMI type, the FMU's value reference, flat index); per FMU value reference
        # its FMI type, size and name (per FMI variable, not per element: cosim.fmi.fmi3_elements)
        self._element = _Elements(d.variables)
        self._arrays: dict[int, tuple[str, int, str]] = {}
        self._shadow: dict[int, Any] = {}        # settable arrays: value reference -> values
        for v, size in d.variables.variables():
            self._arrays[v.fmi_vr] = (v.type, size, v.name)
            if v.causality in ("input", "parameter", "structuralParameter") and v.variability != "constant" \
                    and v.fmi_vr not in self._shadow:
                starts = _parse_starts(v.type, d.variables.starts(v.name))
                self._shadow[v.fmi_vr] = starts if v.type in ("String", "Binary") else np.array(starts, DTYPES[v.type])
        self._writes: list = []
        self._reads: list = []
        self._left_reads: list = []         # (function, name, vr, n, block, pointer, [(left, js, pos)])
        self._do_step_f = self.f.get("fmi3DoStep")
        self._step_flags = (c_bool(), c_bool(), c_bool(), c_double())   # the flags fmi3DoStep returns

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
        def log(env, status, category, message):
            self.on_log(status, category, message)
        options = {"eventModeUsed": self.event_mode, "earlyReturnAllowed": False} \
            if self.interface == "CoSimulation" else {}
        try:
            self.fmu.instantiate(visible=False, loggingOn=logging_on, logMessage=log, **options)
        except Exception as e:
            raise self.instantiation_failed(self.INSTANTIATE[self.interface], e) from e
        self.comp = self.fmu.component
        self.state = "instantiated"
        self.enable_status_logging(logging_on)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Keep the times [s] and the relative tolerance for fmi3EnterInitializationMode (FMI 3.0
        has no fmi3SetupExperiment); SlaveError for a tolerance that is not positive and finite."""
        if tolerance is not None:
            self.checked_tolerance(tolerance, "fmi3EnterInitializationMode")
        self._start, self._stop, self._tolerance = start_time, stop_time, tolerance

    def enter_initialization_mode(self) -> None:
        tol, stop = self._tolerance, self._stop
        self.call("fmi3EnterInitializationMode", tol is not None, tol if tol is not None else 0.0,
                  self._start, stop is not None, stop if stop is not None else 0.0)
        self.state = "initialization"

    def exit_initialization_mode(self) -> None:
        """fmi3ExitInitializationMode (an FMU in event mode, ``event_mode``, is in Event Mode after it)."""
        self.call("fmi3ExitInitializationMode")
        self.state = "step"

    def names(self, kind: str, vrs: Sequence[int]) -> list[str]:
        """The names of the elements numbered ``vrs``."""
        out = []
        for r in vrs:
            try:
                out.append(self.description.variables.by_number(int(r)).name)
            except IndexError:
                out.append(f"vr {int(r)}")
        return out

    # ---- generic access (element numbers of the description)
    def _raw_get(self, t: str, vrs: Sequence[int]) -> list:
        """The whole arrays of value references ``vrs`` (all of FMI type ``t``), one list each."""
        sizes = [self._arrays[r][1] for r in vrs]
        n, nv = len(vrs), sum(sizes)
        vr = (c_uint * n)(*vrs)
        name = f"fmi3Get{_call_type(t)}"
        names = [self._arrays[r][2] for r in vrs]
        if t == "String":
            buf = (c_char_p * nv)()
            self.call(name, vr, n, buf, nv, variables=names)
            owner = [nm for nm, size in zip(names, sizes) for _ in range(size)]
            flat = [utf8_text(b, self.name, nm, name) for b, nm in zip(buf, owner)]
        elif t == "Binary":
            size = (c_size_t * nv)()
            ptrs = (POINTER(c_uint8) * nv)()
            self.call(name, vr, n, size, ptrs, nv, variables=names)
            flat = [bytes(cast(p, POINTER(c_uint8 * size[i])).contents) if p else b"" for i, p in enumerate(ptrs)]
        else:
            arr = np.zeros(nv, dtype=DTYPES[t])
            self.call(name, vr, n, _pointer(arr), nv, variables=names)
            flat = arr.tolist()
        out, a = [], 0
        for s in sizes:
            out.append(flat[a:a + s])
            a += s
        return out

    def _raw_set(self, t: str, vrs: Sequence[int]) -> None:
        """Set the whole arrays of value references ``vrs`` (FMI type ``t``) from the shadow."""
        n = len(vrs)
        vr = (c_uint * n)(*vrs)
        names = [self._arrays[r][2] for r in vrs]
        name = f"fmi3Set{_call_type(t)}"
        if t == "String":
            flat = [s for r in vrs for s in self._shadow[r]]
            buf = (c_char_p * len(flat))(*[(s or "").encode("utf-8") for s in flat])
            self.call(name, vr, n, buf, len(flat), variables=names)
        elif t == "Binary":
            flat = [b or b"" for r in vrs for b in self._shadow[r]]
            keep = [(c_uint8 * max(len(b), 1)).from_buffer_copy(b or b"\0") for b in flat]
            ptrs = (POINTER(c_uint8) * len(flat))(*[cast(k, POINTER(c_uint8)) for k in keep])
            size = (c_size_t * len(flat))(*[len(b) for b in flat])
            self.call(name, vr, n, size, ptrs, len(flat), variables=names)
        else:
            arr = np.concatenate([self._shadow[r] for r in vrs]) if n > 1 else self._shadow[vrs[0]]
            self.call(name, vr, n, _pointer(arr), len(arr), variables=names)

    def _by_type(self, ids: Sequence[int]) -> dict[str, list[int]]:
        """The FMU value references of elements ``ids``, grouped by FMI type (each once, in order)."""
        groups: dict[str, list[int]] = {}
        for i in ids:
            t, r, _ = self._element[int(i)]
            lst = groups.setdefault(t, [])
            if r not in lst:
                lst.append(r)
        return groups

    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        """Into the shadows, then one fmi3Set<Type> per FMI type; consecutive element numbers of one
        numeric array (a whole array bound: :class:`cosim.ssp.array_bindings.WholeArray`) are
        copied as one slice, the others element by element."""
        j, n = 0, len(vrs)
        groups: dict[str, dict[int, None]] = {}         # FMI type -> the value references set, in order
        while j < n:
            t, r, k = self._element[int(vrs[j])]
            groups.setdefault(t, {})[r] = None
            if r not in self._shadow:
                raise SlaveError(f"component '{self.name}': variable '{self.names(kind, [vrs[j]])[0]}' cannot be "
                                 f"set", self.name)
            shadow = self._shadow[r]
            m = _consecutive(vrs, j, min(len(shadow) - k, n - j)) if isinstance(shadow, np.ndarray) else 1
            if m > 1:
                try:
                    shadow[k:k + m] = values[j:j + m]
                    j += m
                    continue
                except (OverflowError, ValueError, TypeError):
                    pass                # element by element below, naming the one at fault
            for i, value in zip(vrs[j:j + m], values[j:j + m]):
                t, r, k = self._element[int(i)]
                groups.setdefault(t, {})[r] = None
                if t == "Binary" and isinstance(value, str):
                    value = bytes.fromhex(value)
                try:
                    self._shadow[r][k] = value
                except (OverflowError, ValueError, TypeError) as e:
                    raise SlaveError(f"component '{self.name}': value {value!r} does not fit variable "
                                     f"'{self.names(kind, [i])[0]}' ({t}): {e}", self.name) from None
            j += m
        for t, rs in groups.items():
            self._raw_set(t, list(rs))

    def get_values(self, kind: str, vrs: Sequence[int]) -> list:
        groups = self._by_type(vrs)
        arrays = {}
        for t, rs in groups.items():
            arrays.update(zip(rs, self._raw_get(t, rs)))
        out = []
        for i in vrs:
            t, r, k = self._element[int(i)]
            out.append(arrays[r][k])
        return out

    # ---- the hot path
    def bind(self, inputs, outputs) -> None:
        """Bind the master's buffers (:meth:`cosim.fmi.slave.Slave.bind`): per FMI type one set (the
        input shadow, all arrays whole) and one get (into a staging array) per step."""
        self._bound_outputs = outputs
        self._writes, self._reads = self._plan(inputs, self._shadow_block), self._plan(outputs, self._staging_block)

    def _shadow_block(self, t: str, vrs: list[int]) -> np.ndarray:
        """One array of FMI type ``t`` holding the shadows of ``vrs`` in order; the shadows become
        views of it, so set_values and write_inputs share the values."""
        block = np.concatenate([self._shadow[r] for r in vrs])
        a = 0
        for r in vrs:
            n = len(self._shadow[r])
            self._shadow[r] = block[a:a + n]
            a += n
        return block

    def _staging_block(self, t: str, vrs: list[int]) -> np.ndarray:
        return np.zeros(sum(self._arrays[r][1] for r in vrs), dtype=DTYPES[t])

    def _plan(self, table, block_of) -> list:
        """Per FMI type: ``(function, vr array, n, block, pointer, [(buffer, positions, (lo, hi) or None)])``."""
        per_type: dict[str, list] = {}
        for kind, (ids, buf) in table.items():
            if len(ids) == 0:
                continue
            if buf.dtype != KINDS[kind] or not buf.flags["C_CONTIGUOUS"] or len(buf) != len(ids):
                raise ValueError(f"{self.name}: {kind} buffer must be a contiguous {KINDS[kind]} array "
                                 f"of length {len(ids)}")
            for j, i in enumerate(ids):
                t, r, k = self._element[int(i)]
                per_type.setdefault(t, []).append((kind, buf, j, r, k, self.names(kind, [i])[0]))
        plan = []
        for t, items in per_type.items():
            if t in ("String", "Binary"):
                raise SlaveError(f"component '{self.name}': {t} variables are not exchanged", self.name)
            vrs = list(dict.fromkeys(item[3] for item in items))
            offset, a = {}, 0
            for r in vrs:
                offset[r] = a
                a += self._arrays[r][1]
            block = block_of(t, vrs)
            scatter: dict[int, tuple] = {}
            for kind, buf, j, r, k, name in items:
                e = scatter.setdefault(id(buf), (buf, [], [], kind, []))
                e[1].append(j)
                e[2].append(offset[r] + k)
                e[4].append(name)
            entries = []
            for buf, js, pos, kind, names in scatter.values():
                lo_hi = None
                info = np.iinfo(DTYPES[t]) if np.issubdtype(DTYPES[t], np.integer) else None
                if info is not None and (info.min > np.iinfo(KINDS[kind]).min or info.max < np.iinfo(KINDS[kind]).max):
                    lo_hi = (info.min, info.max)
                entries.append((buf, np.array(js, dtype=np.intp), np.array(pos, dtype=np.intp), lo_hi, names))
            fname = ("fmi3Set" if block_of == self._shadow_block else "fmi3Get") + _call_type(t)
            plan.append((self.f[fname], fname, (c_uint * len(vrs))(*vrs), len(vrs), block,
                         _pointer(block), entries))
        return plan

    def write_inputs(self) -> None:
        comp = self.comp
        for f, fname, vr, n, block, ptr, entries in self._writes:
            for buf, js, pos, lo_hi, names in entries:
                values = buf[js]
                if lo_hi is not None and (values.min() < lo_hi[0] or values.max() > lo_hi[1]):
                    self._out_of_range(values, lo_hi, names)
                block[pos] = values
            st = f(comp, vr, n, ptr, len(block))
            if st:
                self.check(fname, st, [self._arrays[r][2] for r in vr])

    def _out_of_range(self, values, lo_hi, names) -> None:
        for value, name in zip(values.tolist(), names):
            if not lo_hi[0] <= value <= lo_hi[1]:
                t = self.description.variables[name].type
                raise SlaveError(f"component '{self.name}': input '{name}' ({t}) cannot take the value {value}: "
                                 f"out of its range [{lo_hi[0]}, {lo_hi[1]}]", self.name, name)

    def read_outputs(self) -> None:
        comp = self.comp
        for f, fname, vr, n, block, ptr, entries in self._reads:
            st = f(comp, vr, n, ptr, len(block))
            if st:
                self.check(fname, st, [self._arrays[r][2] for r in vr])
            for buf, js, pos, lo_hi, names in entries:
                buf[js] = block[pos]

    # ---- for the compiled loop (cosim.native), which makes the same calls with the same flags
    def loop_handles(self) -> tuple:
        """``(instance, fmi3DoStep, writes, reads, flags, noSetFMUStatePriorToCurrentPoint,
        eventModeUsed)`` for :mod:`cosim.native` (valid after ``bind``): the plans of
        ``write_inputs``/``read_outputs`` and the ctypes flags that :meth:`step` passes and
        :meth:`step_status` reads."""
        return (self.comp, self._do_step_f, self._writes, self._reads, self._step_flags,
                not self.description.can_get_set_state, self.event_mode)

    def writer_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th set of ``write_inputs`` (-1: a value out of its range,
        found before the call), as ``write_inputs`` handles it."""
        f, fname, vr, n, block, ptr, entries = self._writes[j]
        if st == -1:
            for buf, js, pos, lo_hi, names in entries:
                values = buf[js]
                if lo_hi is not None and (values.min() < lo_hi[0] or values.max() > lo_hi[1]):
                    self._out_of_range(values, lo_hi, names)
        self.check(fname, st, [self._arrays[r][2] for r in vr])

    def reader_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th get of ``read_outputs`` (see writer_status)."""
        f, fname, vr, n, block, ptr, entries = self._reads[j]
        self.check(fname, st, [self._arrays[r][2] for r in vr])

    # ---- Co-Simulation stepping
    def step(self, t: float, h: float) -> bool:
        """fmi3DoStep from ``t`` by ``h`` [s]: True done (:attr:`event_needed` tells whether the FMU
        asks for event handling), False the FMU terminated (``last_successful_time`` kept)."""
        ev, term, early, last = self._step_flags
        self.event_needed = False
        st = self._do_step_f(self.comp, t, h, not self.description.can_get_set_state, byref(ev), byref(term),
                             byref(early), byref(last))
        return self.step_status(st, t, h)

    def step_status(self, st: int, t: float, h: float) -> bool:
        """The outcome of fmi3DoStep from ``t`` by ``h`` [s] with status ``st`` and the flags it wrote
        into ``_step_flags`` (the module docstring); True: go on, False: the FMU terminated."""
        ev, term, early, last = self._step_flags
        if st:
            if st == 1:
                self.logger.warning("fmi3DoStep returned fmi3Warning at t = %.9g s", t)
            elif st == 2 and term.value:
                self.state = "terminated-by-fmu"
                self.last_successful_time = float(last.value)
                return False
            else:
                raise self.fail("fmi3DoStep", st, detail=f"step from t = {t:.9g} s by h = {h:.9g} s")
        if term.value:
            self.state = "terminated-by-fmu"
            self.last_successful_time = float(last.value)
            return False
        if early.value:
            raise self.fail("fmi3DoStep", 2, detail=f"the step from t = {t:.9g} s by h = {h:.9g} s returned "
                            f"early at t = {last.value:.9g} s although early return was not allowed")
        self.event_needed = bool(ev.value) and self.event_mode
        return True

    # ---- the event iteration
    def discrete_iteration(self, t: float, max_iterations: int) -> tuple[bool, float | None, int]:
        """fmi3UpdateDiscreteStates in Event Mode at ``t`` [s] until no discrete state needs an
        update: ``(True if the FMU asks to terminate, its nextEventTime [s] or None, calls made)``.
        SlaveError after ``max_iterations`` calls. Each call starts from the standard's
        defaults (every flag false), as FMPy's fresh arguments do: an FMU that writes no flag
        (pythonfmu3's Model Exchange FMUs) has nothing to update."""
        need, term = c_bool(), c_bool()
        nominals, values, next_defined, next_time = c_bool(), c_bool(), c_bool(), c_double()
        for n in range(1, max_iterations + 1):
            if SIGNALLED.signum is not None:
                raise StopSignal(SIGNALLED.signum)
            need.value = term.value = nominals.value = values.value = next_defined.value = False
            self.call("fmi3UpdateDiscreteStates", byref(need), byref(term), byref(nominals),
                      byref(values), byref(next_defined), byref(next_time))
            if term.value:
                self.state = "terminated-by-fmu"
                return True, None, n
            if not need.value:
                return False, (float(next_time.value) if next_defined.value else None), n
        raise SlaveError(f"component '{self.name}': the event iteration at t = {t:.9g} s did not end after "
                         f"{max_iterations} fmi3UpdateDiscreteStates calls", self.name)

    def event_update(self, t: float, enter: bool, max_iterations: int) -> tuple[bool, float | None, int]:
        """The event iteration at ``t`` [s] (fmi3EnterEventMode first if ``enter``), then
        fmi3EnterStepMode (Co-Simulation) or fmi3EnterContinuousTimeMode (Model Exchange):
        ``(True if the FMU asks to terminate, its nextEventTime [s] or None, calls made)``."""
        if enter:
            self.call("fmi3EnterEventMode")
        terminate, next_event, n = self.discrete_iteration(t, max_iterations)
        if terminate:
            return True, None, n
        self.call("fmi3EnterStepMode" if self.interface == "CoSimulation" else "fmi3EnterContinuousTimeMode")
        return False, next_event, n

    # ---- Model Exchange: the left limits
    def bind_left_limits(self) -> dict:
        """Buffers of their own for the bound outputs' values before an event (after ``bind``),
        read by the output plan's calls into blocks of their own."""
        outputs = self._bound_outputs
        left_of = {id(buf): np.empty_like(buf) for kind, (ids, buf) in outputs.items() if len(ids)}
        self._left_reads = []
        for f, fname, vr, n, block, ptr, entries in self._reads:
            own = np.empty_like(block)
            self._left_reads.append((f, fname, vr, n, own, own.ctypes.data_as(type(ptr)),
                                     [(left_of[id(buf)], js, pos) for buf, js, pos, lo_hi, names in entries]))
        return {kind: left_of[id(buf)] for kind, (ids, buf) in outputs.items() if len(ids)}

    def read_left_limits(self) -> None:
        """Read the bound outputs into the buffers of :meth:`bind_left_limits`."""
        comp = self.comp
        for f, fname, vr, n, block, ptr, entries in self._left_reads:
            st = f(comp, vr, n, ptr, len(block))
            if st:
                self.check(fname, st, [self._arrays[r][2] for r in vr])
            for left, js, pos in entries:
                left[js] = block[pos]
