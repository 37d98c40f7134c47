"""The FMI-version binding of a slave: the FMU's library, its function table and the status checks.

A slave (:class:`cosim.fmi.slave.FMUSlave`) is a binding of the FMU's FMI version
(:class:`cosim.fmi.fmi2_binding.FMI2Binding`, :class:`cosim.fmi.fmi3_binding.FMI3Binding`) driven by a
strategy of its interface (:class:`cosim.fmi.cs_stepping.CoSimulationStepping`,
:class:`cosim.fmi.me_integration.ModelExchangeIntegration`). :class:`Binding` is what the two versions
share:

* **loading**: the FMU is checked whole and what running it reads (:func:`run_members`: the
  modelDescription, ``resources/`` and the host's ``binaries/<platform>/``; not ``sources/``,
  ``documentation/`` or other platforms' binaries) is extracted to a temporary folder
  (``cosim-<pid>-<name>-...``,
  :data:`cosim.files.tempdirs.TEMP`: removed at once if loading fails, else at process exit), its
  modelDescription's guid checked against the one that was described, and its shared library
  loaded by FMPy's class of the version and interface (:attr:`Binding.FMPY_CLASSES`; its subclass
  of :func:`cosim.fmi.fmpy_prototypes.fmpy_class`, which declares the C prototypes once per
  process), which also instantiates it (FMPy's callbacks and logger proxy);
* **the function table** :attr:`Binding.f` (:class:`FunctionTable`, the project's own): by name,
  the C functions of the library that the master calls (:attr:`Binding.FUNCTIONS`), taken from
  FMPy's loaded library object ``dll``, whose function objects carry the C prototypes FMPy
  declares when it loads an FMU (argument and result types), so every call converts its
  arguments as FMPy's own calls do; a function FMPy does not declare is refused when the table
  is made, one the library lacks is None;
* **one status check per call** (FMPy's style: ``call(name, *args)``): fmiOK passes, fmiWarning is
  logged, anything else raises :class:`cosim.errors.FMIStatusError` naming the component, the
  function, the variables and the FMU's last log messages (:meth:`Binding.fail`); fmiError puts
  the instance in the state ``error`` (no Terminate), fmiFatal forbids every further call;
* the instance's lifecycle state (:attr:`Binding.state`: created, instantiated, initialization,
  step, terminated, terminated-by-fmu, error) and the FMU state (Get/Set/FreeFMUState).

Log messages reach the binding through :data:`cosim.fmi.fmi_logging.LOG_ROUTER`.
"""
from __future__ import annotations

import collections
import hashlib
import importlib
import logging
import math
from ctypes import byref, c_void_p
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..errors import CosimError, FMIStatusError, SlaveError
from . import fmpy_prototypes
from .fmi_logging import LOG_ROUTER, STATUS_NAMES, status_name
from .fmu_description import FMUDescription
from ..run_state import CALL
from ..files.safety import parse_xml, safe_extract
from ..files.tempdirs import TEMP

__all__ = ["Binding", "FunctionTable", "run_members", "STATUS_CATEGORIES", "KINDS", "utf8_text"]

#: the FMI log categories of messages with a status (FMI 3.0's recommended names, also pythonfmu's)
STATUS_CATEGORIES = ("logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal")

#: variable kinds that the master exchanges (:data:`cosim.fmi.fmu_description.KIND_OF_TYPE`), with the
#: numpy dtype of their buffers; Int64 and UInt64 carry FMI 3.0's UInt32, Int64 and UInt64
KINDS = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32, "Int64": np.int64, "UInt64": np.uint64}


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


def run_members(fmi_version: str) -> tuple[str, ...]:
    """The members of an FMU that loading and running it reads (:func:`cosim.files.safety.wanted`'s
    form): ``modelDescription.xml``, ``resources/`` (the FMU's resource location) and the
    binaries of this host's platform, in the folder FMPy loads them from (FMI 2.0
    ``binaries/linux64/``, FMI 3.0 ``binaries/x86_64-linux/``, ...; with the shared libraries they
    depend on). The FMI standard gives an FMU no other files at run time; a standalone FMU's
    generated ``sources/`` (tens of MB) are not unpacked."""
    import fmpy
    platform = fmpy.platform_tuple if str(fmi_version).startswith("3") else fmpy.platform
    return ("modelDescription.xml", "resources/", f"binaries/{platform}/")


class FunctionTable(dict):
    """``{name: ctypes function}`` of the FMI functions ``names`` of a loaded ``library`` (a
    ctypes CDLL whose functions FMPy gave their prototypes); a name the library lacks maps to
    None. ValueError for a function without a declared prototype (it would be called untyped)."""

    def __init__(self, library, names: Iterable[str]):
        super().__init__()
        for name in names:
            f = getattr(library, name, None)
            if f is not None and f.argtypes is None:
                raise ValueError(f"the FMI function {name} has no declared C prototype")
            self[name] = f


class Binding:
    """One FMU instance of one FMI version (module docstring). Subclasses give the version's
    :attr:`prefix`, :attr:`FMPY_MODULE`, :attr:`FMPY_CLASSES`, :attr:`FUNCTIONS` and calls."""

    #: the prefix of the FMI function and status names in messages ("fmi2", "fmi3")
    prefix: str
    #: the FMPy module loading this version
    FMPY_MODULE: str
    #: per interface, the FMPy class that loads the FMU's library
    FMPY_CLASSES: dict[str, str]
    #: per interface, the names of the FMI functions of the table
    FUNCTIONS: dict[str, tuple[str, ...]]
    #: the FMU state's get, set and free functions
    STATE_FUNCTIONS: tuple[str, str, str]
    #: Co-Simulation in event mode (FMI 3.0 eventModeUsed): the strategy handles the FMU's events
    event_mode = False
    #: after ``step``: the FMU asks for event handling (only in event mode)
    event_needed = False
    #: [s] after ``step`` returned False: the time up to which the FMU completed that step
    last_successful_time: float | None = None

    def __init__(self, name: str, description: FMUDescription):
        self.name = name
        self.description = description
        self.interface = description.interface
        self.log = collections.deque(maxlen=20)
        self.logger = logging.getLogger(f"cosim.fmu.{name}")
        self.comp = None
        self.fatal = False
        self.state = "created"
        self.unzip_dir = TEMP.mkdtemp(name)
        try:
            safe_extract(description.path, self.unzip_dir, only=run_members(description.fmi_version))
            self._check_extracted_guid()
            fmpy_class = fmpy_prototypes.fmpy_class(
                getattr(importlib.import_module(self.FMPY_MODULE), self.FMPY_CLASSES[self.interface]))
            self.fmu = fmpy_class(guid=description.guid, unzipDirectory=self.unzip_dir,
                                  modelIdentifier=description.model_identifier, instanceName=name)
            self.f = FunctionTable(self.fmu.dll, self.FUNCTIONS[self.interface])
        except CosimError as e:
            TEMP.remove(self.unzip_dir)
            e.component = e.component or name
            if not e.message.startswith("component "):
                e.message = f"component '{name}': {e.message}"
                e.args = (e.message,)
            raise
        except Exception as e:
            TEMP.remove(self.unzip_dir)
            raise SlaveError(f"component '{name}': cannot load FMU {description.path}: {e}", name) from e
        self.env = LOG_ROUTER.register(self.on_log)

    def _check_extracted_guid(self) -> None:
        """The extracted modelDescription must be the one that was checked (same guid): the file may
        have been replaced between the check and the extraction. The same bytes as those checked
        (``description.xml_sha256``) are the same guid without parsing them again."""
        md = Path(self.unzip_dir) / "modelDescription.xml"
        if self.description.xml_sha256 and md.is_file() \
                and hashlib.sha256(md.read_bytes()).hexdigest() == self.description.xml_sha256:
            return
        root = parse_xml(md, f"{self.description.path}: modelDescription.xml") if md.is_file() else None
        guid = None if root is None else root.get("guid") or root.get("instantiationToken")
        if guid != self.description.guid:
            raise SlaveError(f"component '{self.name}': GUID mismatch: the FMU {self.description.path} now has "
                             f"guid {guid!r} but {self.description.guid!r} when it was checked (the file "
                             f"changed during the run's preparation)", self.name)

    # ---- logging and errors
    def on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        """A message the FMU logged: kept for error reports, and logged (cosim.fmu.<name>)."""
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        label = status_name(status).replace("fmi2", self.prefix)
        self.log.append(f"[{label}{'/' + cat if cat else ''}] {text}")
        if status == 1:
            self.logger.warning("%s", text)
        elif status == 0:
            self.logger.debug("%s", text)
        else:
            self.logger.info("[%s] %s", label, text)

    def fail(self, function: str, status: int, variables: Sequence[str] = (), detail: str = "") -> FMIStatusError:
        """The error of ``function`` returning ``status`` (also marks the instance errored or fatal)."""
        label = (STATUS_NAMES[status].replace("fmi2", self.prefix) if 0 <= status < len(STATUS_NAMES)
                 else f"illegal status {status}")
        if status == 4:
            self.fatal = True
        elif status == 3:               # FMI state "error": no Terminate, only reset or free
            self.state = "error"
        var = ", ".join(variables)
        msg = f"component '{self.name}': {function} returned {label}"
        if var:
            msg += f" for {'variable' if len(variables) == 1 else 'variables'} {var}"
        msg += " [time]"
        if detail:
            msg += f"; {detail}"
        recent = [m for m in self.log if not m.startswith(f"[{self.prefix}OK")] or list(self.log)
        if recent:
            msg += "; FMU log: " + " | ".join(recent[-3:])
        return FMIStatusError(msg, self.name, function, status, var or None, None, recent)

    def check(self, function: str, status: int, variables: Sequence[str] = ()) -> None:
        """The status check of every call: OK passes, Warning is logged, else FMIStatusError."""
        if status == 0:
            return
        if status == 1:
            self.logger.warning("%s returned %sWarning", function, self.prefix)
            return
        raise self.fail(function, status, variables)

    def call(self, function: str, *args, variables: Sequence[str] = ()) -> None:
        """``function(instance, *args)`` with its status checked (the call in progress recorded)."""
        CALL.now = (self.name, function)
        st = self.f[function](self.comp, *args)
        if st:
            self.check(function, st, variables)

    def make_reads_fast(self) -> None:
        """Prepare ``read_outputs`` for a run of many calls (after initialization; FMI 2.0 makes its
        calls' arguments once, :meth:`cosim.fmi.fmi2_binding.FMI2Binding.make_reads_fast`)."""

    def instantiation_failed(self, function: str, e: Exception, hint: str = "") -> SlaveError:
        detail = " | ".join(self.log)
        return SlaveError(f"component '{self.name}': {function} failed ({e})" + hint
                          + (f"; FMU log: {detail}" if detail else ""), self.name)

    def enable_status_logging(self, logging_on: bool) -> None:
        """Without debug logging, ask the FMU for the messages of the status categories it declares
        (``logStatusWarning``, ``logStatusError``, ...: an FMU's warnings, e.g. a model that left its
        valid range, reach the user; its debug chatter does not)."""
        cats = [c for c in STATUS_CATEGORIES if c in getattr(self.description, "log_categories", ())]
        if cats and not logging_on:
            self.fmu.setDebugLogging(True, cats)

    def checked_tolerance(self, tolerance, function: str) -> float:
        """``tolerance`` as a float; SlaveError unless it is positive and finite (for ``function``)."""
        try:
            tol = float(tolerance)
        except (TypeError, ValueError):
            tol = math.nan
        if not 0.0 < tol < math.inf:
            raise SlaveError(f"component '{self.name}': the solver tolerance {tolerance!r} for "
                             f"{function} must be a positive finite number", self.name)
        return tol

    # ---- lifecycle
    def terminate(self) -> None:
        if self.comp is not None and not self.fatal and self.state in ("step", "initialization"):
            self.state = "terminated"
            self.call(f"{self.prefix}Terminate")

    def free_instance(self) -> None:
        """The version's FreeInstance (the instance exists and is not fatal)."""
        self.f[f"{self.prefix}FreeInstance"](self.comp)

    def free(self) -> None:
        if self.comp is not None and not self.fatal:
            try:
                self.free_instance()
            except Exception:
                pass
        self.comp = None
        if self.fmu is not None:
            try:
                self.fmu.freeLibrary()
            except Exception:
                pass
            self.fmu = None
        LOG_ROUTER.unregister(self.env)
        # The extraction folder is removed at process exit, not now: FMUs that embed Python
        # (pythonfmu) share one interpreter per process, and its module cache keeps pointing
        # into the first extraction of a module (resources found via __file__ would vanish).
        TEMP.register(self.unzip_dir)

    # ---- FMU state (an fmi2FMUstate / fmi3FMUState: a void pointer)
    def get_state(self) -> Any:
        state = c_void_p()
        self.call(self.STATE_FUNCTIONS[0], byref(state))
        return state

    def set_state(self, state: Any) -> None:
        self.call(self.STATE_FUNCTIONS[1], state)

    def free_state(self, state: Any) -> None:
        if state is not None and self.comp is not None:
            self.call(self.STATE_FUNCTIONS[2], byref(state))
