"""The master's error types: every refusal and failure of ``cosim`` is a :class:`CosimError`.

Kept in a module of its own, importing nothing of the master, so that any module (safety checks,
slaves, the system reader and checks, the worker, results folders) can raise them without
importing the others. The modules that raise them re-export them where they were first defined
(``cosim.fmi.slave.SlaveError``, ``cosim.errors.SystemStructureError``, ``cosim.files.safety.UnsafeInputError``,
``cosim.fmi.worker.WorkerError`` ... are these classes).

::

    CosimError
    ├── SlaveError
    │   └── FMIStatusError
    │       └── WorkerError
    │           ├── WorkerCrashError
    │           └── WorkerTimeoutError
    ├── SystemStructureError
    │   └── UnsafeSystemFileError (also an UnsafeInputError)
    └── UnsafeInputError
"""
from __future__ import annotations

from typing import Sequence

__all__ = ["CosimError", "SlaveError", "FMIStatusError", "SystemStructureError", "UnsafeInputError",
           "UnsafeSystemFileError", "WorkerError", "WorkerCrashError", "WorkerTimeoutError", "NonFiniteError",
           "NativeEngineError"]


class CosimError(Exception):
    """Base class of the master's errors. ``component``, ``variable`` and ``time`` [s] when known."""

    def __init__(self, message: str, component: str | None = None, variable: str | None = None,
                 time: float | None = None):
        super().__init__(message)
        self.message = message
        self.component = component
        self.variable = variable
        self.time = time

    def __str__(self) -> str:
        return self.message


class SlaveError(CosimError):
    """A slave could not be created or used (missing file, bad FMU, instantiation failure)."""


class FMIStatusError(SlaveError):
    """An FMI function returned fmi2Discard, fmi2Error, fmi2Fatal or fmi2Pending.

    ``function`` the FMI call, ``status`` its fmi2Status (0 OK ... 5 Pending), ``fmu_log`` the
    FMU's last log messages."""

    def __init__(self, message: str, component: str, function: str, status: int,
                 variable: str | None = None, time: float | None = None, fmu_log: Sequence[str] = ()):
        super().__init__(message, component, variable, time)
        self.function = function
        self.status = status
        self.fmu_log = list(fmu_log)

    @property
    def fatal(self) -> bool:
        return self.status == 4

    def at_time(self, time: float, where: str = "") -> "FMIStatusError":
        """The same error with the simulation time [s] put into its message (at its ``[time]`` mark)."""
        if self.time is not None:
            return self
        stamp = f"at t = {time:.9g} s" + (f" ({where})" if where else "")
        msg = self.message.replace("[time]", stamp) if "[time]" in self.message else f"{self.message} {stamp}"
        return FMIStatusError(msg, self.component, self.function, self.status, self.variable, time, self.fmu_log)


class SystemStructureError(CosimError):
    """The system description cannot be read or is inconsistent."""


class UnsafeInputError(CosimError):
    """An archive or XML file was refused: unsafe (paths, links, DTDs, entities), too large, or corrupt."""


class UnsafeSystemFileError(SystemStructureError, UnsafeInputError):
    """A system file or archive refused by :mod:`cosim.files.safety` (a SystemStructureError and an
    UnsafeInputError)."""


class WorkerError(FMIStatusError):
    """The worker process of an isolated FMU (:mod:`cosim.fmi.worker`) failed (crash or time-out); fatal
    for that FMU. ``returncode``: the worker's exit status (negative: the signal), if it ended."""

    def __init__(self, message: str, component: str, function: str, time: float | None,
                 returncode: int | None = None, fmu_log: Sequence[str] = ()):
        super().__init__(message, component, function, 4, None, time, fmu_log)
        self.returncode = returncode

    def at_time(self, time: float, where: str = "") -> "FMIStatusError":
        return self


class WorkerCrashError(WorkerError):
    """The worker process died (segfault, abort, exit) during a call."""


class WorkerTimeoutError(WorkerError):
    """A call did not return within its time-out; the worker process was killed."""


class NonFiniteError(CosimError):
    """An output became NaN or infinite."""


class NativeEngineError(CosimError):
    """``native=True`` was asked for, and the compiled stepping loop cannot run this system."""
