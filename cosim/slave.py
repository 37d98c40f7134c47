"""Slaves: one FMU instance behind an array-batched interface.

:class:`Slave` is the interface the algorithms use. It is deliberately coarse and array-based
so that another implementation runs the FMU in a worker process (:class:`cosim.worker.WorkerSlave`,
``--isolate``) without any change to the algorithms:

* lifecycle: ``instantiate``, ``setup_experiment``, ``enter_initialization_mode``,
  ``exit_initialization_mode``, ``terminate``, ``free``;
* generic access by type and value-reference lists (parameters, start values; not the hot path):
  ``set_values(kind, vrs, values)``, ``get_values(kind, vrs)``;
* the hot path, bound once to numpy arrays owned by the master (:meth:`Slave.bind`):
  ``write_inputs()`` pushes the bound input arrays into the FMU, ``do_step(t, h)`` advances it
  (times in seconds), ``read_outputs()`` pulls the bound output variables into the output arrays;
* FMU state: ``get_state``, ``set_state``, ``free_state``.

:class:`FMUSlave` implements it in-process over FMPy (``fmpy.fmi2.FMU2Slave``): the value
references and buffer pointers are ctypes objects prepared once in ``bind``, each hot-path call is
one FMI call per variable type with its status checked, and nothing is allocated per step. Its
FMU's log messages reach it through :data:`cosim.fmi_logging.LOG_ROUTER`.

This module also re-exports, from where they live, the names first defined here:
:func:`describe_fmu`, :class:`FMUDescription`, :class:`Variable`, :func:`check_model_description`
(:mod:`cosim.fmu_description`), :data:`STATUS_NAMES` (:mod:`cosim.fmi_logging`) and the error types
:class:`CosimError`, :class:`SlaveError`, :class:`FMIStatusError` (:mod:`cosim.errors`).
"""
from __future__ import annotations

import collections
import logging
import math
import os
from abc import ABC, abstractmethod
from ctypes import POINTER, byref, c_double, c_int, c_uint, c_void_p
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .errors import CosimError, FMIStatusError, SlaveError
from .fmi_logging import LOG_ROUTER, STATUS_NAMES, function_name, status_name
from .run_state import CALL
from .fmu_description import FMUDescription, Variable, check_model_description, describe_fmu
from .safety import parse_xml, safe_extract
from .tempdirs import TEMP

#: the FMI log categories of messages with a status (FMI 3.0's recommended names, also pythonfmu's)
STATUS_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")

__all__ = ["CosimError", "SlaveError", "FMIStatusError", "Variable", "FMUDescription", "describe_fmu",
           "check_model_description",
           "Slave", "FMUSlave", "KINDS", "STATUS_NAMES", "utf8_text"]

#: variable kinds that the master exchanges (:data:`cosim.fmu_description.KIND_OF_TYPE`), with the
#: numpy dtype of their buffers; Int64 and UInt64 carry FMI 3.0's UInt32, Int64 and UInt64
KINDS = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32, "Int64": np.int64, "UInt64": np.uint64}


# ---- the slave interface ---------------------------------------------------------------------------

class Slave(ABC):
    """One FMU instance, driven by the master through arrays (see the module docstring).

    ``bind(inputs, outputs)`` takes, per kind (``"Real"``, ``"Integer"``, ``"Boolean"``), a pair
    ``(value_references, buffer)`` of equal-length 1-D numpy arrays; the buffers (views into the
    master's arrays, dtype :data:`KINDS`) stay bound for the whole run: ``write_inputs`` reads the
    input buffers, ``read_outputs`` fills the output buffers in place.
    """

    name: str
    description: FMUDescription
    #: [s] after ``do_step`` returned False (the FMU terminated): the time up to which the FMU
    #: completed that step (FMI 2.0 fmi2LastSuccessfulTime, FMI 3.0 doStep's lastSuccessfulTime,
    #: Model Exchange the time it asked to terminate at); None: not known
    last_successful_time: float | None = None

    @abstractmethod
    def instantiate(self, logging_on: bool = False) -> None: ...

    @abstractmethod
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None: ...

    @abstractmethod
    def enter_initialization_mode(self) -> None: ...

    @abstractmethod
    def exit_initialization_mode(self) -> None: ...

    @abstractmethod
    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None: ...

    @abstractmethod
    def get_values(self, kind: str, vrs: Sequence[int]) -> list: ...

    @abstractmethod
    def bind(self, inputs: dict[str, tuple[np.ndarray, np.ndarray]],
             outputs: dict[str, tuple[np.ndarray, np.ndarray]]) -> None: ...

    @abstractmethod
    def write_inputs(self) -> None: ...

    @abstractmethod
    def do_step(self, t: float, h: float) -> bool:
        """Advance from ``t`` by ``h``. True: done; False: the FMU has terminated (fmi2Discard with
        fmi2Terminated true). Raises FMIStatusError for any other failure."""

    @abstractmethod
    def read_outputs(self) -> None: ...

    def set_max_step(self, max_step: float) -> None:
        """The largest internal step [s] of the master's solver of a Model Exchange component
        (before ``exit_initialization_mode``); SlaveError for a slave without one."""
        raise SlaveError(f"component '{self.name}': runs without a solver of the master (not Model Exchange); "
                         f"a maximum solver step does not apply", self.name)

    def get_state(self) -> Any:
        raise SlaveError(f"component '{self.name}': FMU state is not supported by this slave", self.name)

    def set_state(self, state: Any) -> None:
        raise SlaveError(f"component '{self.name}': FMU state is not supported by this slave", self.name)

    def free_state(self, state: Any) -> None:
        pass

    @abstractmethod
    def terminate(self) -> None: ...

    @abstractmethod
    def free(self) -> None: ...

    def recent_log(self) -> list[str]:
        """The FMU's most recent log messages (for error reports)."""
        return []



_CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int}
_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}


def utf8_text(raw: bytes | None, component: str, variable: str, call: str) -> str | None:
    """A String value an FMU gave by ``call`` as text (None for a null pointer); SlaveError naming
    component and variable for bytes that are not UTF-8 (FMI strings are UTF-8)."""
    if raw is None:
        return None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SlaveError(f"component '{component}': {call} gave String variable '{variable}' bytes that are not "
                         f"UTF-8 ({raw[:24]!r}: {e.reason} at byte {e.start}); FMI strings are UTF-8 text",
                         component, variable) from None


class FMUSlave(Slave):
    """An FMI 2.0 Co-Simulation FMU in this process, loaded with FMPy.

    ``FMUSlave(name, path)`` extracts the FMU to a temporary folder (``cosim-<pid>-<name>-...``,
    :data:`cosim.tempdirs.TEMP`: removed at once if loading fails, else at process exit) and
    loads its shared library; ``instantiate`` creates the instance named ``name``.
    """

    #: the FMPy module and class that load the FMU's library for this slave's interface
    fmpy_module = "fmpy.fmi2"
    fmpy_class = "FMU2Slave"
    #: the prefix of the FMI function and status names in messages
    fmi_prefix = "fmi2"

    def __init__(self, name: str, path: str | os.PathLike, description: FMUDescription | None = None):
        import importlib

        self.name = name
        self.description = description or describe_fmu(path)
        CALL.now = (name, "loading its shared library")
        # the call in progress of the hot path (cosim.run_state.CALL), in the FMI version's names
        self._busy_set, self._busy_get, self._busy_step = (
            (name, function_name(f, self.description)) for f in ("fmi2Set* (its inputs)", "fmi2Get* (its outputs)",
                                                                 "fmi2DoStep"))
        self._log = collections.deque(maxlen=20)
        self._logger = logging.getLogger(f"cosim.fmu.{name}")
        self._comp = None
        self._fatal = False
        self._state = "created"
        self._unzip = TEMP.mkdtemp(name)
        try:
            safe_extract(self.description.path, self._unzip)
            self._check_extracted_guid()
            fmpy_class = getattr(importlib.import_module(self.fmpy_module), self.fmpy_class)
            self._fmu = fmpy_class(guid=self.description.guid, unzipDirectory=self._unzip,
                                   modelIdentifier=self.description.model_identifier, instanceName=name)
        except CosimError as e:
            TEMP.remove(self._unzip)
            e.component = e.component or name
            if not e.message.startswith("component "):
                e.message = f"component '{name}': {e.message}"
                e.args = (e.message,)
            raise
        except Exception as e:
            TEMP.remove(self._unzip)
            raise SlaveError(f"component '{name}': cannot load FMU {self.description.path}: {e}", name) from e
        self._f = self._fmu._functions
        self._env = LOG_ROUTER.register(self._on_log)
        self._cb = LOG_ROUTER.callbacks(self._env)
        self._writers: list = []
        self._readers: list = []
        self._names_by_vr: dict[tuple[str, int], str] | None = None     # FMI 3.0: by element number, when asked
        if not hasattr(self.description.variables, "by_number"):
            self._names_by_vr = {}
            for v in self.description.variables.values():
                self._names_by_vr.setdefault((v.kind, v.vr), v.name)

    def _check_extracted_guid(self) -> None:
        """The extracted modelDescription must be the one that was checked (same guid): the file may
        have been replaced between the check and the extraction."""
        md = Path(self._unzip) / "modelDescription.xml"
        root = parse_xml(md, f"{self.description.path}: modelDescription.xml") if md.is_file() else None
        guid = None if root is None else root.get("guid") or root.get("instantiationToken")
        if guid != self.description.guid:
            raise SlaveError(f"component '{self.name}': GUID mismatch: the FMU {self.description.path} now has "
                             f"guid {guid!r} but {self.description.guid!r} when it was checked (the file "
                             f"changed during the run's preparation)", self.name)

    @property
    def unzip_dir(self) -> str:
        """The folder the FMU was extracted to (removed at process exit: :data:`cosim.tempdirs.TEMP`)."""
        return self._unzip

    # ---- logging and errors
    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        label = status_name(status).replace("fmi2", self.fmi_prefix)
        self._log.append(f"[{label}{'/' + cat if cat else ''}] {text}")
        if status == 1:
            self._logger.warning("%s", text)
        elif status == 0:
            self._logger.debug("%s", text)
        else:
            self._logger.info("[%s] %s", label, text)

    def recent_log(self) -> list[str]:
        return list(self._log)

    def _fail(self, function: str, status: int, variables: Sequence[str] = (), detail: str = "") -> FMIStatusError:
        label = (STATUS_NAMES[status].replace("fmi2", self.fmi_prefix) if 0 <= status < len(STATUS_NAMES)
                 else f"illegal status {status}")
        if status == 4:
            self._fatal = True
        elif status == 3:               # FMI 2.0 state "error": no fmi2Terminate, only reset or free
            self._state = "error"
        var = ", ".join(variables)
        msg = f"component '{self.name}': {function} returned {label}"
        if var:
            msg += f" for {'variable' if len(variables) == 1 else 'variables'} {var}"
        msg += " [time]"
        if detail:
            msg += f"; {detail}"
        recent = [m for m in self._log if not m.startswith(f"[{self.fmi_prefix}OK")] or list(self._log)
        if recent:
            msg += "; FMU log: " + " | ".join(recent[-3:])
        return FMIStatusError(msg, self.name, function, status, var or None, None, recent)

    def _check(self, function: str, status: int, variables: Sequence[str] = ()) -> None:
        if status == 0:
            return
        if status == 1:
            self._logger.warning("%s returned %sWarning", function, self.fmi_prefix)
            return
        raise self._fail(function, status, variables)

    def _call(self, function: str, *args, variables: Sequence[str] = ()) -> None:
        CALL.now = (self.name, function)
        st = self._f[function](*args)
        if st:
            self._check(function, st, variables)

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
        CALL.now = (self.name, "fmi2Instantiate")
        try:
            self._fmu.instantiate(visible=False, callbacks=self._cb, loggingOn=logging_on)
        except Exception as e:
            detail = " | ".join(self._log)
            hint = ""
            if "guid" in detail.lower():
                hint = (f"; GUID mismatch: the FMU's binary does not accept the modelDescription's guid "
                        f"{self.description.guid} (the archive mixes files of different builds)")
            raise SlaveError(f"component '{self.name}': fmi2Instantiate failed ({e})" + hint
                             + (f"; FMU log: {detail}" if detail else ""), self.name) from e
        self._comp = self._fmu.component
        self._state = "instantiated"
        self._enable_status_logging(logging_on)

    def _enable_status_logging(self, logging_on: bool) -> None:
        """Without debug logging, ask the FMU for the messages of the status categories it declares
        (``logStatusWarning``, ``logStatusError``, ...: an FMU's warnings, e.g. a model that left its
        valid range, reach the user; its debug chatter does not)."""
        cats = [c for c in STATUS_CATEGORIES if c in getattr(self.description, "log_categories", ())]
        if cats and not logging_on:
            self._fmu.setDebugLogging(True, cats)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """fmi2SetupExperiment: times [s]; ``tolerance`` (relative, > 0 and finite) given to the FMU
        with toleranceDefined = fmi2True, None: toleranceDefined = fmi2False."""
        tol = 0.0 if tolerance is None else self._checked_tolerance(tolerance, "fmi2SetupExperiment")
        self._call("fmi2SetupExperiment", self._comp, tolerance is not None, tol,
                   start_time, stop_time is not None, stop_time if stop_time is not None else 0.0)

    def _checked_tolerance(self, tolerance, function: str) -> float:
        """``tolerance`` as a float; SlaveError unless it is positive and finite (for ``function``)."""
        try:
            tol = float(tolerance)
        except (TypeError, ValueError):
            tol = math.nan
        if not 0.0 < tol < math.inf:
            raise SlaveError(f"component '{self.name}': the solver tolerance {tolerance!r} for "
                             f"{function} must be a positive finite number", self.name)
        return tol

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode", self._comp)
        self._state = "initialization"

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode", self._comp)
        self._state = "step"

    def terminate(self) -> None:
        if self._comp is not None and not self._fatal and self._state in ("step", "initialization"):
            self._state = "terminated"
            self._call("fmi2Terminate", self._comp)

    def free(self) -> None:
        if self._comp is not None and not self._fatal:
            try:
                self._fmu.fmi2FreeInstance(self._comp)
            except Exception:
                pass
        self._comp = None
        if self._fmu is not None:
            try:
                self._fmu.freeLibrary()
            except Exception:
                pass
            self._fmu = None
        LOG_ROUTER.unregister(self._env)
        # The extraction folder is removed at process exit, not now: FMUs that embed Python
        # (pythonfmu) share one interpreter per process, and its module cache keeps pointing
        # into the first extraction of a module (resources found via __file__ would vanish).
        TEMP.register(self._unzip)

    # ---- generic access
    def _names(self, kind: str, vrs: Sequence[int]) -> list[str]:
        if self._names_by_vr is None:
            return [self._number_name(int(r)) for r in vrs]
        return [self._names_by_vr.get((kind, int(r)), f"vr {int(r)}") for r in vrs]

    def _number_name(self, number: int) -> str:
        try:
            return self.description.variables.by_number(number).name
        except IndexError:
            return f"vr {number}"

    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        n = len(vrs)
        if n == 0:
            return
        vr = (c_uint * n)(*[int(r) for r in vrs])
        if kind == "String":
            from fmpy.fmi2 import fmi2String
            buf = (fmi2String * n)(*[str(v).encode("utf-8") for v in values])
            self._call("fmi2SetString", self._comp, vr, n, buf, variables=self._names(kind, vrs))
            return
        ct = _CTYPES[kind]
        if kind == "Real":
            buf = (ct * n)(*[float(v) for v in values])
        else:
            buf = (ct * n)(*[int(v) for v in values])
        st = self._f[_SET[kind]](self._comp, vr, n, buf)
        if st:
            self._check_batch(_SET[kind], st, kind, vrs, values)

    def _check_batch(self, function: str, st: int, kind: str, vrs, values=None) -> None:
        """Status of a batched call; on failure try to find the variable that the FMU refuses."""
        if st == 1:
            self._logger.warning("%s returned fmi2Warning", function)
            return
        names = self._names(kind, vrs)
        culprits = names
        if len(vrs) > 1 and st in (2, 3) and values is not None and not self._fatal:
            found = []
            for r, v, nm in zip(vrs, values, names):
                one = (c_uint * 1)(int(r))
                val = (_CTYPES[kind] * 1)(float(v) if kind == "Real" else int(v))
                if self._f[function](self._comp, one, 1, val) > 1:
                    found.append(nm)
            culprits = found or names
        raise self._fail(function, st, culprits)

    def get_values(self, kind: str, vrs: Sequence[int]) -> list:
        n = len(vrs)
        if n == 0:
            return []
        vr = (c_uint * n)(*[int(r) for r in vrs])
        if kind == "String":
            from fmpy.fmi2 import fmi2String
            buf = (fmi2String * n)()
            self._call("fmi2GetString", self._comp, vr, n, buf, variables=self._names(kind, vrs))
            return [utf8_text(b, self.name, v, "fmi2GetString") for b, v in zip(buf, self._names(kind, vrs))]
        buf = (_CTYPES[kind] * n)()
        st = self._f[_GET[kind]](self._comp, vr, n, buf)
        if st:
            self._check_batch(_GET[kind], st, kind, vrs)
        out = list(buf)
        return [bool(x) for x in out] if kind == "Boolean" else out

    # ---- the hot path
    def bind(self, inputs, outputs) -> None:
        self._bound = (inputs, outputs)      # keep the arrays alive
        self._writers = []
        self._readers = []
        for table, target, fnames in ((inputs, self._writers, _SET), (outputs, self._readers, _GET)):
            for kind, (vrs, buf) in table.items():
                n = len(vrs)
                if n == 0:
                    continue
                if buf.dtype != KINDS[kind] or not buf.flags["C_CONTIGUOUS"] or len(buf) != n:
                    raise ValueError(f"{self.name}: {kind} buffer must be a contiguous {KINDS[kind]} array "
                                     f"of length {n}")
                vr = (c_uint * n)(*[int(r) for r in vrs])
                ptr = buf.ctypes.data_as(POINTER(_CTYPES[kind]))
                target.append((self._f[fnames[kind]], vr, n, ptr, kind, tuple(int(r) for r in vrs), buf))
        self._do_step_f = self._f.get("fmi2DoStep")      # None: a Model Exchange FMU (cosim.me_slave)

    def write_inputs(self) -> None:
        CALL.now = self._busy_set
        comp = self._comp
        for f, vr, n, ptr, kind, vrs, buf in self._writers:
            st = f(comp, vr, n, ptr)
            if st:
                self._check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def read_outputs(self) -> None:
        CALL.now = self._busy_get
        comp = self._comp
        for f, vr, n, ptr, kind, vrs, buf in self._readers:
            st = f(comp, vr, n, ptr)
            if st:
                self._check_batch(_GET[kind], st, kind, vrs)

    # ---- for the compiled loop (cosim.native), which calls the same FMI functions itself
    def loop_handles(self) -> tuple:
        """``(component, fmi2DoStep, writers, readers)`` for :mod:`cosim.native`: the fmi2Component
        handle, the ctypes fmi2DoStep function, and per batch of ``write_inputs``/``read_outputs``
        a tuple ``(function, vr array, n, buffer pointer, kind, vrs, buffer)`` (valid after ``bind``)."""
        return self._comp, self._do_step_f, self._writers, self._readers

    def writer_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``write_inputs`` (for the compiled loop,
        :mod:`cosim.native`, which calls the same fmi2Set* functions): what write_inputs does."""
        f, vr, n, ptr, kind, vrs, buf = self._writers[j]
        self._check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def reader_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``read_outputs`` (see writer_status)."""
        f, vr, n, ptr, kind, vrs, buf = self._readers[j]
        self._check_batch(_GET[kind], st, kind, vrs)

    def do_step(self, t: float, h: float) -> bool:
        CALL.now = self._busy_step
        st = self._do_step_f(self._comp, t, h, 1)
        if st == 0:
            return True
        return self.step_status(st, t, h)

    def step_status(self, st: int, t: float, h: float) -> bool:
        """A non-OK status ``st`` of fmi2DoStep from ``t`` by ``h`` [s] (also for the compiled loop):
        True on fmi2Warning, False if the FMU terminated (fmi2Discard with fmi2Terminated), else
        raises FMIStatusError."""
        if st == 1:
            self._logger.warning("fmi2DoStep returned fmi2Warning at t = %.9g s", t)
            return True
        if st == 2:
            from fmpy.fmi2 import fmi2Terminated
            flag = c_int(0)
            st2 = self._f["fmi2GetBooleanStatus"](self._comp, fmi2Terminated, byref(flag))
            if st2 == 0 and flag.value:
                self._state = "terminated-by-fmu"
                from fmpy.fmi2 import fmi2LastSuccessfulTime
                last = c_double(math.nan)
                if self._f["fmi2GetRealStatus"](self._comp, fmi2LastSuccessfulTime, byref(last)) == 0 \
                        and math.isfinite(last.value):
                    self.last_successful_time = float(last.value)
                return False
            raise self._fail("fmi2DoStep", st, detail=f"the step from t = {t:.9g} s by h = {h:.9g} s was "
                             f"discarded and the FMU did not report fmi2Terminated; inputs: "
                             f"{self._input_summary()}")
        raise self._fail("fmi2DoStep", st, detail=f"step from t = {t:.9g} s by h = {h:.9g} s; inputs: "
                         f"{self._input_summary()}")

    def _input_summary(self) -> str:
        parts = []
        for f, vr, n, ptr, kind, vrs, buf in self._writers:
            for name, v in zip(self._names(kind, vrs), buf.tolist()):
                parts.append(f"{name}={v:.9g}" if kind == "Real" else f"{name}={v}")
        return ", ".join(parts) if parts else "(none)"

    # ---- FMU state (an fmi2FMUstate / fmi3FMUState: a void pointer)
    #: the FMU's get, set and free state functions
    state_functions = ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")

    def get_state(self):
        if not self.description.can_get_set_state:
            return super().get_state()
        state = c_void_p()
        self._call(self.state_functions[0], self._comp, byref(state))
        return state

    def set_state(self, state) -> None:
        if not self.description.can_get_set_state:
            return super().set_state(state)
        self._call(self.state_functions[1], self._comp, state)

    def free_state(self, state) -> None:
        if state is not None and self._comp is not None:
            self._call(self.state_functions[2], self._comp, byref(state))

    def __repr__(self) -> str:
        return f"FMUSlave({self.name!r}, {self.description.path!r})"
