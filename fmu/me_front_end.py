"""The Model Exchange function a slave hands the FMU's C front end (``fmu/shim/fmi2_front.c``,
section "Model Exchange"): one C-callable function through which the front end reaches the
model for every FMI 2.0 Model Exchange call (pythonfmu has none of them).

:func:`attach` is called by the slave's constructor, which runs inside the front end's
``fmi2Instantiate`` (or ``fmi2Reset``) of a Model Exchange instance; for a Co-Simulation
instance, or without a front end, it returns None. The front end checks the state machine and
the array sizes before it calls; the model's :class:`Operations` only compute. Every
exception becomes ``fmi2Error`` with its text as the logged message (a Python exception must
not cross a ctypes callback: ctypes would return 0, fmi2OK).
"""
from __future__ import annotations

import _ctypes
import ctypes
import os
from pathlib import Path
from typing import Protocol

from blocks import BlockError

from fmu.value_cache import FMI2_PLATFORM_DIR

#: the operations of the front end's C source (keep in step: enum ME_* and its flags)
ABI = 1
SET_TIME, SET_STATES, GET_STATES, GET_NOMINALS, GET_DERIVATIVES, GET_INDICATORS = range(1, 7)
ENTER_EVENT_MODE, NEW_DISCRETE_STATES, ENTER_CONTINUOUS_TIME_MODE, COMPLETED_STEP = range(7, 11)
#: fmi2Status values
OK, ERROR = 0, 3

#: int32 op, double t, const double *in, size_t n_in, double *out, size_t n_out, int32 *flags,
#: char *message, size_t message_size -> int32 fmi2Status
ME_CALL = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_int32, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                           ctypes.c_size_t, ctypes.POINTER(ctypes.c_double), ctypes.c_size_t,
                           ctypes.POINTER(ctypes.c_int32), ctypes.c_void_p, ctypes.c_size_t)


class Operations(Protocol):
    """What the model does for each operation (times in s, states in their units)."""

    def set_time(self, t: float) -> None: ...
    def set_states(self, x: list[float]) -> None: ...
    def states(self) -> list[float]: ...
    def nominals(self) -> list[float]: ...
    def derivatives(self) -> list[float]: ...
    def indicators(self) -> list[float]: ...
    def enter_event_mode(self) -> None: ...
    def new_discrete_states(self) -> tuple[bool, bool]:
        """(terminate the simulation, the continuous states changed) after the event iteration."""
    def enter_continuous_time_mode(self) -> None: ...
    def completed_step(self) -> tuple[bool, bool]:
        """(enter event mode, terminate the simulation)."""
    def around(self):
        """A context manager around every operation (the value cache's pull and push)."""


def _dispatch(ops: Operations, name: str, op, t, values_in, n_in, values_out, n_out, flags, message, size) -> int:
    try:
        with ops.around():
            if op == SET_TIME:
                ops.set_time(t)
            elif op == SET_STATES:
                ops.set_states(values_in[:n_in])
            elif op in (GET_STATES, GET_NOMINALS, GET_DERIVATIVES, GET_INDICATORS):
                getter = {GET_STATES: ops.states, GET_NOMINALS: ops.nominals, GET_DERIVATIVES: ops.derivatives,
                          GET_INDICATORS: ops.indicators}[op]
                for i, v in enumerate(getter()[:n_out]):
                    values_out[i] = v
            elif op == ENTER_EVENT_MODE:
                ops.enter_event_mode()
            elif op == NEW_DISCRETE_STATES:
                terminate, changed = ops.new_discrete_states()
                flags[0], flags[1], flags[2], flags[3], flags[4] = 0, int(terminate), 0, int(changed), 0
                values_out[0] = 0.0
            elif op == ENTER_CONTINUOUS_TIME_MODE:
                ops.enter_continuous_time_mode()
            elif op == COMPLETED_STEP:
                enter, terminate = ops.completed_step()
                flags[1], flags[2] = int(enter), int(terminate)
            else:
                raise BlockError(f"unknown Model Exchange operation {op}")
        return OK
    except BaseException as exc:        # noqa: BLE001 - nothing may cross the callback
        text = str(exc) if isinstance(exc, BlockError) else f"{type(exc).__name__}: {exc}"
        data = f"{name}: {text}".encode()[:max(0, size - 1)] + b"\0"
        if message and size:
            ctypes.memmove(message, data, len(data))
        return ERROR


def attach(resources: str | None, model_identifier: str, ops: Operations, name: str, n_states: int,
           n_indicators: int):
    """Hand ``ops`` to the front end constructing this Model Exchange instance; return the
    C function object (keep it alive as long as the instance) or None when the instance is a
    Co-Simulation one or there is no front end. ``name`` opens the messages (the instance)."""
    if not resources or not hasattr(os, "RTLD_NOLOAD"):
        return None
    path = Path(resources).parent / FMI2_PLATFORM_DIR / f"{model_identifier}.so"
    try:
        library = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    except OSError:
        return None
    try:
        try:
            attach_c = library.fmuFrontEndModelExchangeAttach
        except AttributeError:
            return None
        attach_c.restype = ctypes.c_int32
        attach_c.argtypes = [ctypes.c_int32, ME_CALL, ctypes.c_size_t, ctypes.c_size_t]
        function = ME_CALL(lambda *args: _dispatch(ops, name, *args))
        return function if attach_c(ABI, function, n_states, n_indicators) else None
    finally:
        _ctypes.dlclose(library._handle)
