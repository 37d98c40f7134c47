"""FMI logger routing: the messages an FMU logs reach the slave that owns the instance.

FMPy's native logger proxy formats the variadic message and calls ONE Python logger function for
every FMU in the process; :class:`LogRouter` is that function's registry. Each in-process slave
registers a callback (``on_log(status, category, message)``) and gets an id, the FMI
``componentEnvironment`` of the callback struct it gives to ``fmi2Instantiate``
(:meth:`LogRouter.callbacks`); a message for an unknown id is printed as FMPy prints it.
One router per process, :data:`LOG_ROUTER` (the FMI callback must outlive every instance).
"""
from __future__ import annotations

from ctypes import byref
from typing import Callable

__all__ = ["STATUS_NAMES", "LogRouter", "LOG_ROUTER", "status_name", "function_name"]

#: fmi2Status values 0..5 by name
STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")


def status_name(status: int) -> str:
    """``"fmi2Warning"`` for 1; the number itself for a status outside the FMI 2.0 range."""
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)


#: the FMI 3.0 names of the FMI 2.0 functions whose name is not simply fmi2 -> fmi3
_FMI3_NAMES = {"fmi2SetupExperiment": "fmi3EnterInitializationMode", "fmi2GetFMUstate": "fmi3GetFMUState",
               "fmi2SetFMUstate": "fmi3SetFMUState", "fmi2FreeFMUstate": "fmi3FreeFMUState"}


def function_name(name: str, description) -> str:
    """The FMI function ``name`` (an FMI 2.0 name, e.g. ``"fmi2DoStep"``, ``"fmi2Set* (its
    inputs)"``) as the FMU of ``description`` (a :class:`cosim.fmi.fmu_description.FMUDescription`,
    or None) calls it: unchanged for FMI 2.0, else its FMI 3.0 name (``fmi3DoStep``,
    ``fmi3InstantiateCoSimulation``, ``fmi3GetFMUState``, ...)."""
    if description is None or not str(description.fmi_version).startswith("3") or not name.startswith("fmi2"):
        return name
    head, sep, rest = name.partition(" ")
    if head == "fmi2Instantiate":
        fmi3 = f"fmi3Instantiate{description.interface}"
    else:
        fmi3 = _FMI3_NAMES.get(head, "fmi3" + head[4:])
    return fmi3 + sep + rest


class LogRouter:
    """Routes the FMI logger callback to the registered slaves by ``componentEnvironment`` id.

    ``register(on_log)`` -> a new id (never reused in the process); ``unregister(id)``;
    ``callbacks(id)`` -> a fresh ``fmi2CallbackFunctions`` whose logger routes to ``on_log``.
    """

    def __init__(self) -> None:
        self._routes: dict[int, Callable[[int, bytes | None, bytes | None], None]] = {}
        self._next_id = 1
        self._c_logger = None          # the one ctypes logger function, made at first use

    def register(self, on_log: Callable[[int, bytes | None, bytes | None], None]) -> int:
        env = self._next_id
        self._next_id += 1
        self._routes[env] = on_log
        return env

    def unregister(self, env: int) -> None:
        self._routes.pop(env, None)

    def dispatch(self, env, instance_name, status, category, message) -> None:
        """The FMI logger (called from C through FMPy's proxy): never raises."""
        try:
            on_log = self._routes.get(env or 0)
            if on_log is None:
                print(f"[{status_name(status)}] {message.decode('utf-8', 'replace') if message else ''}")
                return
            on_log(status, category, message)
        except Exception:  # never raise through C
            pass

    def callbacks(self, env: int):
        """A fresh fmi2CallbackFunctions struct whose logger routes to the slave with id ``env``."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        if self._c_logger is None:
            self._c_logger = fmi2CallbackLoggerTYPE(self.dispatch)
        cb = fmi2CallbackFunctions()
        cb.logger = self._c_logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = env
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(byref(cb))
        except Exception:  # no proxy: messages arrive unformatted
            pass
        return cb


#: the process's router (see :class:`LogRouter`)
LOG_ROUTER = LogRouter()
