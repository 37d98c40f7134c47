"""The FMU description's types and the modelDescription reading that FMI 2.0 and 3.0 share.

:class:`FMUDescription` (what the master knows of an FMU without instantiating it, small and
picklable) of :class:`Variable` s, the :class:`Interface` flags and the :class:`MEInfo` of Model
Exchange; the exchange kind and SSP type of every variable type; and the readers both versions'
description modules use (:func:`interfaces_of`, :func:`me_info_of`, :func:`check_root`,
:func:`value_reference`). :mod:`cosim.fmi.fmu_description` (FMI 2.0, and :func:`describe_fmu` for
both) and :mod:`cosim.fmi.fmi3_description` (FMI 3.0) build on it; units are
:class:`cosim.fmi.units.Unit`, times in seconds.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from ..errors import SlaveError
from .units import Unit

__all__ = ["Variable", "FMUDescription", "Interface", "MEInfo", "INTERFACES", "KIND_OF_TYPE", "SSP_TYPE_OF_TYPE",
           "interfaces_of", "me_info_of", "check_root", "value_reference"]

#: the FMI 2.0 interfaces, by their SSP ``implementation`` names
INTERFACES = ("CoSimulation", "ModelExchange")

#: the exchange kind (the master's buffer type, :data:`cosim.fmi.slave.KINDS`) of each variable type of
#: FMI 2.0 and 3.0: Float32/64 travel as Real (float64), the integers that fit an int32 as Integer,
#: UInt32 and Int64 as Int64, UInt64 as UInt64. String and Binary are not exchanged (set and read only).
KIND_OF_TYPE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
                "String": "String", "Float32": "Real", "Float64": "Real", "Int8": "Integer", "UInt8": "Integer",
                "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Int64", "Int64": "Int64",
                "UInt64": "UInt64", "Binary": "Binary"}
#: the SSP 1.0 connector type (ssc) of each variable type (the FMI 3.0 mapping of docs/cosim.md)
SSP_TYPE_OF_TYPE = {**{t: "Real" for t in ("Real", "Float32", "Float64")},
                    **{t: "Integer" for t in ("Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                                              "Int64", "UInt64")},
                    "Enumeration": "Enumeration", "Boolean": "Boolean", "String": "String", "Binary": "Binary"}


@dataclass(frozen=True)
class Interface:
    """The capability flags of one interface (CoSimulation or ModelExchange) of an FMU."""

    name: str
    model_identifier: str
    can_get_set_state: bool = False
    can_handle_variable_step: bool = False
    can_interpolate_inputs: bool = False
    max_output_derivative_order: int = 0
    instantiate_once_per_process: bool = False


@dataclass(frozen=True)
class MEInfo:
    """What an ME slave needs beyond the variables: the continuous states (names of the state
    variables, in the order of GetContinuousStates; FMI 3.0 array states element by element), the
    number of event indicators, and whether CompletedIntegratorStep must be called after each
    integrator step."""

    states: tuple[str, ...]
    n_event_indicators: int
    needs_completed_integrator_step: bool


@dataclass(frozen=True, slots=True)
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
    #: FMI 3.0 only: the FMU's value reference (``vr`` is then the element's number in the
    #: description), the flat row-major index of the element and the shape of its array (() scalar)
    fmi_vr: int | None = None
    index: int = 0
    shape: tuple[int, ...] = ()
    relative_quantity: bool = False     # FMI 3.0 relativeQuantity: unit conversions without offset
    display_unit: str | None = None

    @property
    def kind(self) -> str:
        """The buffer kind used to exchange it (:data:`KIND_OF_TYPE`): Real, Integer, Boolean, Int64,
        UInt64; String and Binary (not exchanged)."""
        return KIND_OF_TYPE.get(self.type, self.type)

    @property
    def ssp_type(self) -> str:
        """The SSP 1.0 connector type: Real, Integer, Boolean, String, Enumeration or Binary."""
        return SSP_TYPE_OF_TYPE.get(self.type, self.type)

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
    interface: str = "CoSimulation"                          # the interface the flags above describe
    interfaces: dict[str, Interface] = field(default_factory=dict)   # all the FMU has, by name
    me: MEInfo | None = None                                 # if it has ModelExchange
    has_event_mode: bool = False                             # FMI 3.0 CS hasEventMode
    clocks: tuple[str, ...] = ()                             # FMI 3.0 Clock variables (refused at run time)
    structural_parameters: dict[str, str] = field(default_factory=dict)   # FMI 3.0: name -> start
    arrays: dict[str, tuple[int, ...]] = field(default_factory=dict)       # FMI 3.0: array name -> shape
    sized_by: dict[str, tuple[str, ...]] = field(default_factory=dict)     # array -> structural parameters
    warnings: tuple[str, ...] = ()                           # what was accepted although not valid
    sample_periods: tuple[float, ...] = ()        # [s] the periods it samples at (sample_periods_of)
    log_categories: tuple[str, ...] = ()          # the names of its LogCategories
    xml_sha256: str = ""                          # SHA-256 (hex) of the modelDescription.xml bytes checked

    def for_interface(self, name: str) -> "FMUDescription":
        """This description with the flags of interface ``name`` ("CoSimulation" or
        "ModelExchange"; SlaveError if the FMU has no such interface)."""
        if name == self.interface:
            return self
        i = self.interfaces.get(name)
        if i is None:
            raise SlaveError(f"{self.path}: the FMU has no {name} interface "
                             f"(it has {', '.join(self.interfaces)})")
        return replace(self, interface=name, model_identifier=i.model_identifier,
                       can_get_set_state=i.can_get_set_state, can_handle_variable_step=i.can_handle_variable_step,
                       can_interpolate_inputs=i.can_interpolate_inputs,
                       max_output_derivative_order=i.max_output_derivative_order,
                       instantiate_once_per_process=i.instantiate_once_per_process)

    def variable(self, name: str) -> Variable | None:
        return self.variables.get(name)

    @property
    def inputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "input"]

    @property
    def outputs(self) -> list[Variable]:
        return [v for v in self.variables.values() if v.causality == "output"]



def me_info_of(md, names=lambda v: [v.name]) -> MEInfo | None:
    """The :class:`MEInfo` of FMPy's model description ``md`` (FMI 2.0 or 3.0; None without Model
    Exchange); ``names(variable)``: the names of a state variable's elements (FMI 3.0 arrays)."""
    if md.modelExchange is None:
        return None
    return MEInfo(states=tuple(n for d in md.derivatives for n in names(d.variable.derivative)),
                  n_event_indicators=int(md.numberOfEventIndicators or 0),
                  needs_completed_integrator_step=bool(md.modelExchange.needsCompletedIntegratorStep))


def interfaces_of(md) -> dict[str, Interface]:
    """The Co-Simulation and Model Exchange interfaces of FMPy's model description ``md`` (FMI 2.0
    or 3.0), Co-Simulation first. An ME slave is integrated by the master, so it takes any
    communication step (variable step) and no input derivatives."""
    out: dict[str, Interface] = {}
    cs = md.coSimulation
    if cs is not None:
        out["CoSimulation"] = Interface(
            "CoSimulation", cs.modelIdentifier, can_get_set_state=bool(cs.canGetAndSetFMUstate),
            can_handle_variable_step=bool(cs.canHandleVariableCommunicationStepSize),
            can_interpolate_inputs=bool(cs.canInterpolateInputs),
            max_output_derivative_order=int(cs.maxOutputDerivativeOrder or 0),
            instantiate_once_per_process=bool(cs.canBeInstantiatedOnlyOncePerProcess))
    me = md.modelExchange
    if me is not None:
        out["ModelExchange"] = Interface(
            "ModelExchange", me.modelIdentifier, can_get_set_state=bool(me.canGetAndSetFMUstate),
            can_handle_variable_step=True,
            instantiate_once_per_process=bool(me.canBeInstantiatedOnlyOncePerProcess))
    return out


def check_root(root, where: str, version: str, interfaces: tuple[str, ...], token: str) -> None:
    """The checks of a parsed modelDescription's root shared by FMI 2.0 and 3.0: the element
    fmiModelDescription, ``fmiVersion`` ``version``, at least one of ``interfaces`` and a
    modelIdentifier on each, the identifying attribute ``token`` (guid, instantiationToken)."""
    tag = root.tag if isinstance(root.tag, str) else ""
    if tag != "fmiModelDescription":
        raise SlaveError(f"{where}: the root element of modelDescription.xml is <{tag}>, not <fmiModelDescription>")
    if root.get("fmiVersion") != version:
        raise SlaveError(f"{where}: FMI version {root.get('fmiVersion')!r} is not supported (FMI 2.0 and 3.0 only)")
    found = [root.find(t) for t in interfaces]
    if all(e is None for e in found):
        names = [" ".join(_WORDS.findall(t)).replace("Co Simulation", "Co-Simulation") for t in interfaces]
        what = (f"neither a {names[0]} nor a {names[1]} interface" if len(names) == 2 else
                f"no {', '.join(names[:-1])} or {names[-1]} interface")
        raise SlaveError(f"{where}: the FMU has {what}")
    for t, e in zip(interfaces, found):
        if e is not None and not e.get("modelIdentifier"):
            raise SlaveError(f"{where}: the {t} element has no modelIdentifier")
    if not root.get(token):
        raise SlaveError(f"{where}: the modelDescription has no {token}")


_WORDS = re.compile(r"[A-Z][a-z]*")


def value_reference(element, name: str, where: str) -> int:
    """The valueReference of a variable's element (FMI 2.0 or 3.0): SlaveError naming the variable
    when it is missing, not an integer or outside 0 ... 2**32 - 1."""
    text = element.get("valueReference")
    try:
        vr = int(text)
    except (TypeError, ValueError):
        raise SlaveError(f"{where}: variable '{name}' has no valid valueReference ({text!r})") from None
    if not 0 <= vr < 2 ** 32:
        raise SlaveError(f"{where}: variable '{name}': valueReference {vr} is out of range")
    return vr
