"""Slaves: one FMU instance behind an array-batched interface.

:class:`Slave` is the interface the algorithms use. It is deliberately coarse and array-based
so that a later implementation can run the FMU in a worker process without any change to the
algorithms:

* lifecycle: ``instantiate``, ``setup_experiment``, ``enter_initialization_mode``,
  ``exit_initialization_mode``, ``terminate``, ``free``;
* generic access by type and value-reference lists (parameters, start values; not the hot path):
  ``set_values(kind, vrs, values)``, ``get_values(kind, vrs)``;
* the hot path, bound once to numpy arrays owned by the master (:meth:`Slave.bind`):
  ``write_inputs()`` pushes the bound input arrays into the FMU, ``do_step(t, h)`` advances it,
  ``read_outputs()`` pulls the bound output variables into the output arrays;
* FMU state: ``get_state``, ``set_state``, ``free_state``.

:class:`FMUSlave` implements it in-process over FMPy (``fmpy.fmi2.FMU2Slave``): the value
references and buffer pointers are ctypes objects prepared once in ``bind``, each hot-path call is
one FMI call per variable type with its status checked, and nothing is allocated per step.

:func:`describe_fmu` reads a modelDescription (FMPy's ``read_model_description``) into a small
picklable :class:`FMUDescription` that the system checks use without instantiating the FMU.
"""
from __future__ import annotations

import collections
import logging
import math
import os
import zipfile
from abc import ABC, abstractmethod
from ctypes import POINTER, byref, c_double, c_int, c_uint
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .errors import CosimError
from .tempdirs import TEMP
from .units import Unit, unit_from_fmpy

__all__ = ["CosimError", "SlaveError", "FMIStatusError", "Variable", "FMUDescription", "describe_fmu",
           "check_model_description",
           "Slave", "FMUSlave", "KINDS", "STATUS_NAMES"]

log = logging.getLogger("cosim.slave")

STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")

#: variable types that the master exchanges, with the numpy dtype of their buffers
KINDS = {"Real": np.float64, "Integer": np.int32, "Boolean": np.int32}


class SlaveError(CosimError):
    """A slave could not be created or used (missing file, bad FMU, instantiation failure)."""


class FMIStatusError(SlaveError):
    """An FMI function returned fmi2Discard, fmi2Error, fmi2Fatal or fmi2Pending."""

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
        """The same error with the simulation time put into its message (at its ``[time]`` mark)."""
        if self.time is not None:
            return self
        stamp = f"at t = {time:.9g} s" + (f" ({where})" if where else "")
        msg = self.message.replace("[time]", stamp) if "[time]" in self.message else f"{self.message} {stamp}"
        return FMIStatusError(msg, self.component, self.function, self.status, self.variable, time, self.fmu_log)


# ---- model description ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Variable:
    """One FMU variable, as the master needs it."""

    name: str
    vr: int
    type: str                       # Real, Integer, Boolean, String, Enumeration
    causality: str
    variability: str
    initial: str | None
    start: str | None
    unit: Unit | None
    description: str | None = None
    depends_on: tuple[str, ...] | None = None   # outputs: inputs it depends on directly (None: unknown)

    @property
    def kind(self) -> str:
        """The buffer kind used to exchange it: Real, Integer (also Enumeration), Boolean, String."""
        return "Integer" if self.type == "Enumeration" else self.type

    @property
    def settable_before_init(self) -> bool:
        """Whether the variable may be set before fmi2EnterInitializationMode (FMI 2.0 table 4.2.4)."""
        if self.variability == "constant":
            return False
        return self.causality == "input" or self.initial in ("exact", "approx")


@dataclass
class FMUDescription:
    """What the master reads from a modelDescription.xml."""

    path: str
    model_name: str
    fmi_version: str
    guid: str
    model_identifier: str
    generation_tool: str | None
    description: str | None
    variables: dict[str, Variable]
    default_start: float | None = None
    default_stop: float | None = None
    default_step: float | None = None
    default_tolerance: float | None = None
    can_get_set_state: bool = False
    can_handle_variable_step: bool = False
    can_interpolate_inputs: bool = False
    max_output_derivative_order: int = 0
    instantiate_once_per_process: bool = False
    units: dict[str, Unit] = field(default_factory=dict)

    def variable(self, name: str) -> Variable | None:
        return self.variables.get(name)

    @property
    def inputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "input"]

    @property
    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output"]


_description_cache: dict[tuple[str, float, int], FMUDescription] = {}


def _float(x) -> float | None:
    return float(x) if x not in (None, "") else None


def describe_fmu(path: str | os.PathLike) -> FMUDescription:
    """Read an FMI 2.0 Co-Simulation FMU's modelDescription (cached on path and modification time).

    The archive is checked first (:func:`cosim.safety.check_archive`: paths, links, size, a
    truncated or corrupt archive), the modelDescription.xml screened and parsed without DTDs or
    entities (:func:`cosim.safety.parse_xml`) and checked (:func:`check_model_description`) before
    FMPy reads it. Raises SlaveError if the file is missing, is not FMI 2.0, has no Co-Simulation
    interface or is inconsistent, UnsafeInputError (a CosimError) if it is refused as unsafe.
    """
    import fmpy
    from lxml import etree
    from .safety import UnsafeInputError, check_archive, parse_xml, read_member, refuse_special

    p = Path(path).resolve()
    refuse_special(p, "an FMU")
    if not p.exists():
        raise SlaveError(f"FMU file not found: {p}")
    st = p.stat()
    key = (str(p), st.st_mtime, st.st_size)
    if key in _description_cache:
        return _description_cache[key]
    if p.is_dir():
        xml_path = p / "modelDescription.xml"
        if not xml_path.is_file():
            raise SlaveError(f"{p}: no modelDescription.xml in this folder")
        data = xml_path.read_bytes()
    elif p.suffix.lower() == ".xml":
        data = p.read_bytes()
    else:
        if not zipfile.is_zipfile(p):
            raise UnsafeInputError(f"{p}: not an FMU: not a zip archive (or a truncated or corrupt one)")
        data = read_member(p, "modelDescription.xml", infos=check_archive(p))
        if data is None:
            raise SlaveError(f"{p}: not an FMU: the archive has no modelDescription.xml")
    where = f"{p}: modelDescription.xml"
    try:
        root = parse_xml(data, where)
    except etree.XMLSyntaxError as e:
        raise SlaveError(f"{where}: not well-formed XML: {e}") from None
    check_model_description(root, str(p))
    fd, tmp = TEMP.mkstemp("md", suffix=".xml")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        md = fmpy.read_model_description(tmp, validate=True)
    except Exception as e:  # FMPy raises plain Exception/ValidationError
        raise SlaveError(f"cannot read the modelDescription of {p}: {e}") from e
    finally:
        TEMP.remove(tmp)
    if md.fmiVersion != "2.0":
        raise SlaveError(f"{p}: FMI version {md.fmiVersion} is not supported (FMI 2.0 Co-Simulation only)")
    if md.coSimulation is None:
        raise SlaveError(f"{p}: the FMU has no Co-Simulation interface")
    units = {}
    for u in md.unitDefinitions:
        units[u.name] = unit_from_fmpy(u.name, md.unitDefinitions)
    deps: dict[str, tuple[str, ...] | None] = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:
            deps[unknown.variable.name] = None
        else:
            deps[unknown.variable.name] = tuple(v.name for v in unknown.dependencies if v.causality == "input")
    variables: dict[str, Variable] = {}
    for v in md.modelVariables:
        unit_name = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        variables[v.name] = Variable(
            name=v.name, vr=int(v.valueReference), type=v.type, causality=v.causality,
            variability=v.variability, initial=v.initial, start=v.start,
            unit=unit_from_fmpy(unit_name, md.unitDefinitions) if v.type == "Real" else None,
            description=v.description,
            depends_on=deps.get(v.name) if v.causality == "output" else None)
    de = md.defaultExperiment
    cs = md.coSimulation
    desc = FMUDescription(
        path=str(p), model_name=md.modelName, fmi_version=md.fmiVersion, guid=md.guid,
        model_identifier=cs.modelIdentifier, generation_tool=md.generationTool,
        description=md.description, variables=variables,
        default_start=_float(de.startTime) if de else None, default_stop=_float(de.stopTime) if de else None,
        default_step=_float(de.stepSize) if de else None, default_tolerance=_float(de.tolerance) if de else None,
        can_get_set_state=bool(cs.canGetAndSetFMUstate),
        can_handle_variable_step=bool(cs.canHandleVariableCommunicationStepSize),
        can_interpolate_inputs=bool(cs.canInterpolateInputs),
        max_output_derivative_order=int(cs.maxOutputDerivativeOrder or 0),
        instantiate_once_per_process=bool(cs.canBeInstantiatedOnlyOncePerProcess),
        units=units)
    _description_cache[key] = desc
    return desc


_TYPE_TAGS = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


def check_model_description(root, where: str) -> None:
    """Consistency checks of a parsed modelDescription (an lxml element) that FMPy does not make.

    Refused (SlaveError, naming the variables): a root other than fmiModelDescription; an FMI
    version other than 2.0; no CoSimulation element or no modelIdentifier; no guid; a
    ScalarVariable without a name, a type element or a valid valueReference; variables of the same
    base type (Integer and Enumeration share one) with the same valueReference unless they form a
    valid FMI 2.0 alias set: at most one of them has a start value and at most one of them can be
    set (causality input or parameter), since one value would then be written under two names.
    """
    tag = root.tag if isinstance(root.tag, str) else ""
    if tag != "fmiModelDescription":
        raise SlaveError(f"{where}: the root element of modelDescription.xml is <{tag}>, not <fmiModelDescription>")
    version = root.get("fmiVersion")
    if version != "2.0":
        raise SlaveError(f"{where}: FMI version {version!r} is not supported (FMI 2.0 Co-Simulation only)")
    cs = root.find("CoSimulation")
    if cs is None:
        other = " (it has ModelExchange only)" if root.find("ModelExchange") is not None else ""
        raise SlaveError(f"{where}: the FMU has no Co-Simulation interface{other}")
    if not cs.get("modelIdentifier"):
        raise SlaveError(f"{where}: the CoSimulation element has no modelIdentifier")
    if not root.get("guid"):
        raise SlaveError(f"{where}: the modelDescription has no guid")
    sets: dict[tuple[str, int], list] = {}
    for i, sv in enumerate(root.iterfind("ModelVariables/ScalarVariable"), start=1):
        name = sv.get("name")
        if not name:
            raise SlaveError(f"{where}: ScalarVariable number {i} has no name")
        types = [c for c in sv if isinstance(c.tag, str) and c.tag in _TYPE_TAGS]
        if len(types) != 1:
            raise SlaveError(f"{where}: variable '{name}' must have exactly one type element "
                             f"(Real, Integer, Boolean, String or Enumeration)")
        text = sv.get("valueReference")
        try:
            vr = int(text)
        except (TypeError, ValueError):
            raise SlaveError(f"{where}: variable '{name}' has no valid valueReference ({text!r})") from None
        if not 0 <= vr < 2 ** 32:
            raise SlaveError(f"{where}: variable '{name}': valueReference {vr} is out of range")
        base = _TYPE_TAGS[types[0].tag]
        sets.setdefault((base, vr), []).append((name, sv.get("causality") or "local",
                                                sv.get("variability") or "continuous",
                                                types[0].get("start") is not None))
    for (base, vr), members in sets.items():
        if len(members) < 2:
            continue
        names = ", ".join(f"'{m[0]}'" for m in members)
        with_start = [m[0] for m in members if m[1:] and m[3] and m[2] != "constant"]
        settable = [m[0] for m in members if m[1] in ("input", "parameter", "structuralParameter")]
        if len(with_start) > 1 or len(settable) > 1:
            why = (f"{len(with_start)} of them have start values" if len(with_start) > 1 else
                   f"{len(settable)} of them can be set ({', '.join(settable)})")
            raise SlaveError(f"{where}: duplicate value reference: {base} variables {names} all have "
                             f"valueReference {vr}, and {why}; an alias set may have at most one (the "
                             f"modelDescription is inconsistent)")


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


# ---- FMI logger routing -----------------------------------------------------------------------------
# FMPy's native logger proxy formats the variadic message and calls ONE global Python logger; ours
# dispatches on the componentEnvironment (the slave's id) and prints like FMPy for anything else.

_slaves_by_env: dict[int, "FMUSlave"] = {}
_logger_cb = None


def _dispatch_log(env, instance_name, status, category, message):
    try:
        slave = _slaves_by_env.get(env or 0)
        if slave is None:
            label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
            print(f"[{label}] {message.decode('utf-8', 'replace') if message else ''}")
            return
        slave._on_log(status, category, message)
    except Exception:  # never raise through C
        pass


def _callbacks(env: int):
    """A fresh fmi2CallbackFunctions struct whose logger routes to the slave with id ``env``."""
    global _logger_cb
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    if _logger_cb is None:
        _logger_cb = fmi2CallbackLoggerTYPE(_dispatch_log)
    cb = fmi2CallbackFunctions()
    cb.logger = _logger_cb
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = env
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(cb))
    except Exception:  # no proxy: messages arrive unformatted
        pass
    return cb


_CTYPES = {"Real": c_double, "Integer": c_int, "Boolean": c_int}
_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}


class FMUSlave(Slave):
    """An FMI 2.0 Co-Simulation FMU in this process, loaded with FMPy.

    ``FMUSlave(name, path)`` extracts the FMU to a temporary folder (``cosim-<pid>-<name>-...``,
    :data:`cosim.tempdirs.TEMP`: removed at once if loading fails, else at process exit) and
    loads its shared library; ``instantiate`` creates the instance named ``name``.
    """

    _next_env = 1

    def __init__(self, name: str, path: str | os.PathLike, description: FMUDescription | None = None):
        from fmpy.fmi2 import FMU2Slave
        from .safety import safe_extract

        self.name = name
        self.description = description or describe_fmu(path)
        self._log = collections.deque(maxlen=20)
        self._logger = logging.getLogger(f"cosim.fmu.{name}")
        self._comp = None
        self._fatal = False
        self._state = "created"
        self._unzip = TEMP.mkdtemp(name)
        try:
            safe_extract(self.description.path, self._unzip)
            self._check_extracted_guid()
            self._fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self._unzip,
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
        self._env = FMUSlave._next_env
        FMUSlave._next_env += 1
        self._cb = _callbacks(self._env)
        _slaves_by_env[self._env] = self
        self._writers: list = []
        self._readers: list = []
        self._names_by_vr: dict[tuple[str, int], str] = {}
        for v in self.description.variables.values():
            self._names_by_vr.setdefault((v.kind, v.vr), v.name)

    def _check_extracted_guid(self) -> None:
        """The extracted modelDescription must be the one that was checked (same guid): the file may
        have been replaced between the check and the extraction."""
        from .safety import parse_xml
        md = Path(self._unzip) / "modelDescription.xml"
        guid = parse_xml(md, f"{self.description.path}: modelDescription.xml").get("guid") if md.is_file() else None
        if guid != self.description.guid:
            raise SlaveError(f"component '{self.name}': GUID mismatch: the FMU {self.description.path} now has "
                             f"guid {guid!r} but {self.description.guid!r} when it was checked (the file "
                             f"changed during the run's preparation)", self.name)

    # ---- logging and errors
    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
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
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal status {status}"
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
        recent = [m for m in self._log if not m.startswith("[fmi2OK")] or list(self._log)
        if recent:
            msg += "; FMU log: " + " | ".join(recent[-3:])
        return FMIStatusError(msg, self.name, function, status, var or None, None, recent)

    def _check(self, function: str, status: int, variables: Sequence[str] = ()) -> None:
        if status == 0:
            return
        if status == 1:
            self._logger.warning("%s returned fmi2Warning", function)
            return
        raise self._fail(function, status, variables)

    def _call(self, function: str, *args, variables: Sequence[str] = ()) -> None:
        st = self._f[function](*args)
        if st:
            self._check(function, st, variables)

    # ---- lifecycle
    def instantiate(self, logging_on: bool = False) -> None:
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

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """fmi2SetupExperiment: times [s]; ``tolerance`` (relative, > 0 and finite) given to the FMU
        with toleranceDefined = fmi2True, None: toleranceDefined = fmi2False."""
        tol = 0.0
        if tolerance is not None:
            try:
                tol = float(tolerance)
            except (TypeError, ValueError):
                tol = math.nan
            if not 0.0 < tol < math.inf:
                raise SlaveError(f"component '{self.name}': the solver tolerance {tolerance!r} for "
                                 f"fmi2SetupExperiment must be a positive finite number", self.name)
        self._call("fmi2SetupExperiment", self._comp, tolerance is not None, tol,
                   start_time, stop_time is not None, stop_time if stop_time is not None else 0.0)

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
        _slaves_by_env.pop(self._env, None)
        # The extraction folder is removed at process exit, not now: FMUs that embed Python
        # (pythonfmu) share one interpreter per process, and its module cache keeps pointing
        # into the first extraction of a module (resources found via __file__ would vanish).
        TEMP.register(self._unzip)

    # ---- generic access
    def _names(self, kind: str, vrs: Sequence[int]) -> list[str]:
        return [self._names_by_vr.get((kind, int(r)), f"vr {int(r)}") for r in vrs]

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
            return [b.decode("utf-8") if b is not None else None for b in buf]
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
        self._do_step_f = self._f["fmi2DoStep"]

    def write_inputs(self) -> None:
        comp = self._comp
        for f, vr, n, ptr, kind, vrs, buf in self._writers:
            st = f(comp, vr, n, ptr)
            if st:
                self._check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def read_outputs(self) -> None:
        comp = self._comp
        for f, vr, n, ptr, kind, vrs, buf in self._readers:
            st = f(comp, vr, n, ptr)
            if st:
                self._check_batch(_GET[kind], st, kind, vrs)

    def _writer_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``write_inputs`` (for the compiled loop,
        :mod:`cosim.native`, which calls the same fmi2Set* functions): what write_inputs does."""
        f, vr, n, ptr, kind, vrs, buf = self._writers[j]
        self._check_batch(_SET[kind], st, kind, vrs, buf.tolist())

    def _reader_status(self, j: int, st: int) -> None:
        """The status ``st`` of the ``j``-th batch of ``read_outputs`` (see _writer_status)."""
        f, vr, n, ptr, kind, vrs, buf = self._readers[j]
        self._check_batch(_GET[kind], st, kind, vrs)

    def do_step(self, t: float, h: float) -> bool:
        st = self._do_step_f(self._comp, t, h, 1)
        if st == 0:
            return True
        return self._step_status(st, t, h)

    def _step_status(self, st: int, t: float, h: float) -> bool:
        if st == 1:
            self._logger.warning("fmi2DoStep returned fmi2Warning at t = %.9g s", t)
            return True
        if st == 2:
            from fmpy.fmi2 import fmi2Terminated
            flag = c_int(0)
            st2 = self._f["fmi2GetBooleanStatus"](self._comp, fmi2Terminated, byref(flag))
            if st2 == 0 and flag.value:
                self._state = "terminated-by-fmu"
                return False
            raise self._fail("fmi2DoStep", st, detail=f"the step from t = {t:.9g} s by h = {h:.9g} s was "
                             f"discarded and the FMU did not report fmi2Terminated; inputs: "
                             f"{self._input_summary()}")
        raise self._fail("fmi2DoStep", st, detail=f"step from t = {t:.9g} s by h = {h:.9g} s; inputs: "
                         f"{self._input_summary()}")

    def _input_summary(self) -> str:
        parts = []
        for f, vr, n, ptr, kind, vrs, buf in self._writers:
            for r, v in zip(vrs, buf.tolist()):
                parts.append(f"{self._names_by_vr.get((kind, r), r)}={v:.9g}" if kind == "Real"
                             else f"{self._names_by_vr.get((kind, r), r)}={v}")
        return ", ".join(parts) if parts else "(none)"

    # ---- FMU state
    def get_state(self):
        if not self.description.can_get_set_state:
            return super().get_state()
        from fmpy.fmi2 import fmi2FMUstate
        state = fmi2FMUstate()
        self._call("fmi2GetFMUstate", self._comp, byref(state))
        return state

    def set_state(self, state) -> None:
        if not self.description.can_get_set_state:
            return super().set_state(state)
        self._call("fmi2SetFMUstate", self._comp, state)

    def free_state(self, state) -> None:
        if state is not None and self._comp is not None:
            self._call("fmi2FreeFMUstate", self._comp, byref(state))

    def __repr__(self) -> str:
        return f"FMUSlave({self.name!r}, {self.description.path!r})"
