"""The FMI 2.0 binding (:class:`cosim.fmi.fmi_binding.Binding`): an FMI 2.0 FMU loaded by FMPy
(``fmpy.fmi2.FMU2Slave`` for Co-Simulation, ``FMU2Model`` for Model Exchange).

* values by kind and value reference (Real, Integer, Boolean, String), one FMI call per kind; a
  batch the FMU refuses is retried one variable at a time to name the variable at fault;
* the hot path: ``bind`` prepares, per kind, the ctypes value-reference array and the pointer
  into the master's buffer once, so ``write_inputs``/``read_outputs`` are one call per kind with
  nothing allocated per step; the same tuples are the compiled loop's (:meth:`loop_handles`,
  :mod:`cosim.native`), whose non-OK statuses come back to :meth:`writer_status`,
  :meth:`reader_status` and :meth:`step_status`;
* Co-Simulation stepping: fmi2DoStep (:meth:`step`); fmi2Discard with fmi2Terminated is the FMU
  ending the run (fmi2LastSuccessfulTime kept);
* Model Exchange: the function names :data:`cosim.fmi.me_integrator.FMI2_FUNCTIONS`, the event
  iteration (fmi2NewDiscreteStates with fmi2EventInfo, :meth:`event_update`) and the reading of
  the bound outputs into buffers of their own before an event (:meth:`bind_left_limits`,
  :meth:`read_left_limits`).

Times in seconds.
"""
from __future__ import annotations

import functools
import math
from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_uint, c_void_p
from typing import Any, Sequence

import numpy as np

from ..errors import SlaveError
from .fmi_binding import KINDS, Binding, utf8_text
from .fmi_logging import LOG_ROUTER
from ..stop import SIGNALLED, StopSignal
from .me_integrator import FMI2_FUNCTIONS, untyped
from .me_limits import limit_names

__all__ = ["FMI2Binding"]

_CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int}
_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}
_COMMON = ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
           "fmi2FreeInstance", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2GetString",
           "fmi2SetString", *_GET.values(), *_SET.values())


class FMI2Binding(Binding):
    """One FMI 2.0 FMU instance (module docstring)."""

    prefix = "fmi2"
    FMPY_MODULE = "fmpy.fmi2"
    FMPY_CLASSES = {"CoSimulation": "FMU2Slave", "ModelExchange": "FMU2Model"}
    FUNCTIONS = {"CoSimulation": (*_COMMON, "fmi2DoStep", "fmi2GetBooleanStatus", "fmi2GetRealStatus"),
                 "ModelExchange": (*_COMMON, "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
                                   "fmi2GetEventIndicators", "fmi2GetContinuousStates",
                                   "fmi2GetNominalsOfContinuousStates", "fmi2CompletedIntegratorStep",
                                   "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode")}
    STATE_FUNCTIONS = ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")
    me_functions = FMI2_FUNCTIONS

    def __init__(self, name: str, description):
        super().__init__(name, description)
        self.callbacks = LOG_ROUTER.callbacks(self.env)
        self.writers: list = []
        self.readers: list = []
        self.left_readers: list = []           # per output batch: the readers' tuple for a buffer of its own
        self.fast_readers: list | None = None  # read_outputs' untyped calls (Model Exchange, after initialization)
        self.do_step_f = self.f.get("fmi2DoStep")
        self.last_successful_time: float | None = None

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
        try:
            self.fmu.instantiate(visible=False, callbacks=self.callbacks, loggingOn=logging_on)
        except Exception as e:
            hint = ""
            if "guid" in " | ".join(self.log).lower():
                hint = (f"; GUID mismatch: the FMU's binary does not accept the modelDescription's guid "
                        f"{self.description.guid} (the archive mixes files of different builds)")
            raise self.instantiation_failed("fmi2Instantiate", e, hint) from e
        self.comp = self.fmu.component
        self.state = "instantiated"
        self.enable_status_logging(logging_on)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """fmi2SetupExperiment: times [s]; ``tolerance`` (relative, > 0 and finite) given to the FMU
        with toleranceDefined = fmi2True, None: toleranceDefined = fmi2False."""
        tol = 0.0 if tolerance is None else self.checked_tolerance(tolerance, "fmi2SetupExperiment")
        self.call("fmi2SetupExperiment", tolerance is not None, tol,
                  start_time, stop_time is not None, stop_time if stop_time is not None else 0.0)

    def enter_initialization_mode(self) -> None:
        self.call("fmi2EnterInitializationMode")
        self.state = "initialization"

    def exit_initialization_mode(self) -> None:
        self.call("fmi2ExitInitializationMode")
        self.state = "step"

    # ---- generic access
    @functools.cached_property
    def names_by_vr(self) -> dict[tuple[str, int], str]:
        """``{(kind, value reference): name}`` (the first variable of an alias set), for messages:
        made when a message first needs it, not for every FMU loaded."""
        names: dict[tuple[str, int], str] = {}
        for v in self.description.variables.values():
            names.setdefault((v.kind, v.vr), v.name)
        return names

    def names(self, kind: str, vrs: Sequence[int]) -> list[str]:
        return [self.names_by_vr.get((kind, int(r)), f"vr {int(r)}") for r in vrs]

    def set_values(self, kind: str, vrs: Sequence[int], values: Sequence[Any]) -> None:
        n = len(vrs)
        if n == 0:
            return
        vr = (c_uint * n)(*[int(r) for r in vrs])
        if kind == "String":
            from fmpy.fmi2 import fmi2String
            buf = (fmi2String * n)(*[str(v).encode("utf-8") for v in values])
            self.call("fmi2SetString", vr, n, buf, variables=self.names(kind, vrs))
            return
        ct = _CTYPES[kind]
        if kind == "Real":
            buf = (ct * n)(*[float(v) for v in values])
        else:
            buf = (ct * n)(*[int(v) for v in values])
        st = self.f[_SET[kind]](self.comp, vr, n, buf)
        if st:
            self.check_batch(_SET[kind], st, kind, vrs, values)

    def check_batch(self, function: str, st: int, kind: str, vrs, values=None) -> None:
        """Status of a batched call; on failure try to find the variable that the FMU refuses."""
        if st == 1:
            self.logger.warning("%s returned fmi2Warning", function)
            return
        names = self.names(kind, vrs)
        culprits = names
        if len(vrs) > 1 and st in (2, 3) and values is not None and not self.fatal:
            found = []
            for r, v, nm in zip(vrs, values, names):
                one = (c_uint * 1)(int(r))
                val = (_CTYPES[kind] * 1)(float(v) if kind == "Real" else int(v))
                if self.f[function](self.comp, one, 1, val) > 1:
                    found.append(nm)
            culprits = found or names
        raise self.fail(function, st, culprits)

    def get_values(self, kind: str, vrs: Sequence[int]) -> list:
        n = len(vrs)
        if n == 0:
            return []
        vr = (c_uint * n)(*[int(r) for r in vrs])
        if kind == "String":
            from fmpy.fmi2 import fmi2String
            buf = (fmi2String * n)()
            self.call("fmi2GetString", vr, n, buf, variables=self.names(kind, vrs))
            return [utf8_text(b, self.name, v, "fmi2GetString") for b, v in zip(buf, self.names(kind, vrs))]
        buf = (_CTYPES[kind] * n)()
        st = self.f[_GET[kind]](self.comp, vr, n, buf)
        if st:
            self.check_batch(_GET[kind], st, kind, vrs)
        out = list(buf)
        return [bool(x) for x in out] if kind == "Boolean" else out

    # ---- the hot path
    def bind(self, inputs, outputs) -> None:
        self.writers = []
        self.readers = []
        self.fast_readers = None
        for table, target, fnames in ((inputs, self.writers, _SET), (outputs, self.readers, _GET)):
            for kind, (vrs, buf) in table.items():
                n = len(vrs)
                if n == 0:
                    continue
                if buf.dtype != KINDS[kind] or not buf.flags["C_CONTIGUOUS"] or len(buf) != n:
                    raise ValueError(f"{self.name}: {kind} buffer must be a contiguous {KINDS[kind]} array "
                                     f"of length {n}")
                vr = (c_uint * n)(*[int(r) for r in vrs])
                ptr = buf.ctypes.data_as(POINTER(_CTYPES[kind]))
                target.append((self.f[fnames[kind]], vr, n, ptr, kind, tuple(int(r) for r in vrs), buf))

    def write_inputs(self) -> None:
        comp = self.comp
        for f, vr, n, ptr, kind, vrs, buf in self.writers:
            st = f(comp, vr, n, ptr)
            if st:
                self.check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def read_outputs(self) -> None:
        if self.fast_readers is not None:
            for f, args, kind, vrs in self.fast_readers:
                st = f(*args)
                if st:
                    self.check_batch(f"fmi2Get{kind}", st, kind, vrs)
            return
        comp = self.comp
        for f, vr, n, ptr, kind, vrs, buf in self.readers:
            st = f(comp, vr, n, ptr)
            if st:
                self.check_batch(_GET[kind], st, kind, vrs)

    def make_reads_fast(self) -> None:
        """``read_outputs`` with the calls' arguments made once (untyped calls; after initialization,
        until the next ``bind``)."""
        comp = c_void_p(self.comp)
        self.fast_readers = [(untyped(f), (comp, vr, c_size_t(n), ptr), kind, vrs)
                             for f, vr, n, ptr, kind, vrs, buf in self.readers]

    # ---- for the compiled loop (cosim.native), which calls the same FMI functions itself
    def loop_handles(self) -> tuple:
        """``(component, fmi2DoStep, writers, readers)`` (see :meth:`cosim.fmi.slave.FMUSlave.loop_handles`)."""
        return self.comp, self.do_step_f, self.writers, self.readers

    def writer_status(self, j: int, st: int) -> None:
        f, vr, n, ptr, kind, vrs, buf = self.writers[j]
        self.check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def reader_status(self, j: int, st: int) -> None:
        f, vr, n, ptr, kind, vrs, buf = self.readers[j]
        self.check_batch(_GET[kind], st, kind, vrs)

    # ---- Co-Simulation stepping
    def step(self, t: float, h: float) -> bool:
        """fmi2DoStep from ``t`` by ``h`` [s]: True done, False the FMU terminated."""
        st = self.do_step_f(self.comp, t, h, 1)
        if st == 0:
            return True
        return self.step_status(st, t, h)

    def step_status(self, st: int, t: float, h: float) -> bool:
        """A non-OK status ``st`` of fmi2DoStep from ``t`` by ``h`` [s] (also for the compiled loop):
        True on fmi2Warning, False if the FMU terminated (fmi2Discard with fmi2Terminated), else
        raises FMIStatusError."""
        if st == 1:
            self.logger.warning("fmi2DoStep returned fmi2Warning at t = %.9g s", t)
            return True
        if st == 2:
            from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
            flag = c_int(0)
            st2 = self.f["fmi2GetBooleanStatus"](self.comp, fmi2Terminated, byref(flag))
            if st2 == 0 and flag.value:
                self.state = "terminated-by-fmu"
                last = c_double(math.nan)
                if self.f["fmi2GetRealStatus"](self.comp, fmi2LastSuccessfulTime, byref(last)) == 0 \
                        and math.isfinite(last.value):
                    self.last_successful_time = float(last.value)
                return False
            raise self.fail("fmi2DoStep", st, detail=f"the step from t = {t:.9g} s by h = {h:.9g} s was "
                            f"discarded and the FMU did not report fmi2Terminated; inputs: "
                            f"{self.input_summary()}")
        raise self.fail("fmi2DoStep", st, detail=f"step from t = {t:.9g} s by h = {h:.9g} s; inputs: "
                        f"{self.input_summary()}")

    def input_summary(self) -> str:
        parts = []
        for f, vr, n, ptr, kind, vrs, buf in self.writers:
            for name, v in zip(self.names(kind, vrs), buf.tolist()):
                parts.append(f"{name}={v:.9g}" if kind == "Real" else f"{name}={v}")
        return ", ".join(parts) if parts else "(none)"

    # ---- Model Exchange
    def event_update(self, t: float, enter: bool, max_iterations: int) -> tuple[bool, float | None, int]:
        """The FMI 2.0 event iteration at ``t`` [s] (fmi2EnterEventMode first if ``enter``),
        then fmi2EnterContinuousTimeMode: ``(True if the FMU asks to terminate, its nextEventTime
        [s] or None, calls made)``; SlaveError after ``max_iterations`` fmi2NewDiscreteStates."""
        from fmpy.fmi2 import fmi2EventInfo
        if enter:
            self.call("fmi2EnterEventMode")
        info = fmi2EventInfo()
        info.newDiscreteStatesNeeded = 1
        info.terminateSimulation = 0
        calls = 0
        while info.newDiscreteStatesNeeded and not info.terminateSimulation:
            calls += 1
            if SIGNALLED.signum is not None:
                raise StopSignal(SIGNALLED.signum)
            if calls > max_iterations:
                raise SlaveError(f"component '{self.name}': the event iteration at t = {t:.9g} s did not end "
                                 f"after {max_iterations} fmi2NewDiscreteStates calls (newDiscrete"
                                 f"StatesNeeded stayed true; {limit_names()['event_iterations']} raises the bound)",
                                 self.name)
            self.call("fmi2NewDiscreteStates", byref(info))
        if info.terminateSimulation:
            self.state = "terminated-by-fmu"
            return True, None, calls
        self.call("fmi2EnterContinuousTimeMode")
        return False, (float(info.nextEventTime) if info.nextEventTimeDefined else None), calls

    def bind_left_limits(self) -> dict[str, np.ndarray]:
        """Buffers of their own for the bound outputs' values before an event (after ``bind``)."""
        self.left_readers = []
        for f, vr, n, ptr, kind, vrs, buf in self.readers:
            left = np.empty_like(buf)
            self.left_readers.append((f, vr, n, left.ctypes.data_as(type(ptr)), kind, vrs, left))
        return {kind: buf for *_, kind, vrs, buf in self.left_readers}

    def read_left_limits(self) -> None:
        """Read the bound outputs into the buffers of :meth:`bind_left_limits`."""
        comp = self.comp
        for f, vr, n, ptr, kind, vrs, buf in self.left_readers:
            st = f(comp, vr, n, ptr)
            if st:
                self.check_batch(f"fmi2Get{kind}", st, kind, vrs)
