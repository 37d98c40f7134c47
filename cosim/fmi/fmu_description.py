"""FMU descriptions: what the master reads from a modelDescription.xml, without instantiating the FMU
(FMI 2.0 Co-Simulation and/or Model Exchange; FMI 3.0 through :mod:`cosim.fmi.fmi3_description`).

:func:`describe_fmu` checks the archive and the XML (:mod:`cosim.files.safety`), checks the
modelDescription's consistency (:func:`check_model_description`: what FMPy does not check), reads
it with FMPy (``fmpy.read_model_description``) and gives a small picklable :class:`FMUDescription`
of :class:`Variable` s (units as :class:`cosim.fmi.units.Unit`; times in seconds). The system checks
(:mod:`cosim.ssp.system_check`), the slaves (:mod:`cosim.fmi.slave`, :mod:`cosim.fmi.worker`) and the SSP
writer use it.
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import zipfile
from pathlib import Path

from ..errors import SlaveError, UnsafeInputError
from ..files.safety import check_archive, parse_xml, read_member, refuse_special
from ..files.tempdirs import TEMP
from .description_types import (INTERFACES, KIND_OF_TYPE, SSP_TYPE_OF_TYPE, FMUDescription, Interface, MEInfo,
                                Variable, check_root, interfaces_of, me_info_of, value_reference)
from .fmi3_description import MAX_ELEMENTS, check_model_description_fmi3, description_from_fmpy
from .units import unit_from_fmpy

# the description's types live in cosim.fmi.description_types; they are named here too, where every
# user of describe_fmu finds them
__all__ = ["Variable", "FMUDescription", "Interface", "MEInfo", "DescriptionCache", "DESCRIPTIONS", "describe_fmu",
           "check_model_description", "check_root", "INTERFACES", "KIND_OF_TYPE", "SSP_TYPE_OF_TYPE",
           "interfaces_of", "me_info_of", "value_reference"]

class DescriptionCache:
    """The FMU descriptions read in this process, keyed by (resolved path, modification time [s],
    size [bytes]): a file replaced or changed in place is read again, an unchanged one is not.

    One per process, :data:`DESCRIPTIONS`, used by :func:`describe_fmu`; ``clear()`` forgets all."""

    def __init__(self) -> None:
        self._by_key: dict[tuple[str, float, int], FMUDescription] = {}

    def get(self, key: tuple[str, float, int]) -> FMUDescription | None:
        return self._by_key.get(key)

    def put(self, key: tuple[str, float, int], description: FMUDescription) -> None:
        self._by_key[key] = description

    def clear(self) -> None:
        self._by_key.clear()


#: the descriptions read in this process (see :class:`DescriptionCache`)
DESCRIPTIONS = DescriptionCache()


def _float(x) -> float | None:
    return float(x) if x not in (None, "") else None



def describe_fmu(path: str | os.PathLike) -> FMUDescription:
    """Read an FMI 2.0 or 3.0 FMU's modelDescription (cached in :data:`DESCRIPTIONS`).

    The description's flags are those of its Co-Simulation interface if it has one, else of its
    Model Exchange interface (``interface``); ``interfaces`` has all it has, and
    :meth:`FMUDescription.for_interface` gives the other view.

    The archive is checked first (:func:`cosim.files.safety.check_archive`: paths, links, size, a
    truncated or corrupt archive), the modelDescription.xml screened and parsed without DTDs or
    entities (:func:`cosim.files.safety.parse_xml`) and checked (:func:`check_model_description`) before
    FMPy reads it. Raises SlaveError if the file is missing, is neither FMI 2.0 nor 3.0, has neither a
    Co-Simulation nor a Model Exchange interface or is inconsistent, UnsafeInputError (a
    CosimError) if it is refused as unsafe.
    """
    from lxml import etree

    p = Path(path).resolve()
    refuse_special(p, "an FMU")
    if not p.exists():
        raise SlaveError(f"FMU file not found: {p}")
    st = p.stat()
    key = (str(p), st.st_mtime, st.st_size)
    known = DESCRIPTIONS.get(key)
    if known is not None:
        return known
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
    version = root.get("fmiVersion") or ""
    if version.startswith("3."):
        check_model_description_fmi3(root, str(p))
    else:
        check_model_description(root, str(p))
    fd, tmp = TEMP.mkstemp("md", suffix=".xml")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        md, notes = _read_with_fmpy(tmp)
    except Exception as e:  # FMPy raises plain Exception/ValidationError
        raise SlaveError(f"cannot read the modelDescription of {p}: {e}") from e
    finally:
        TEMP.remove(tmp)
    if md.fmiVersion.startswith("3."):
        desc = description_from_fmpy(md, str(p), root)
        desc.warnings = notes
        desc.sample_periods = sample_periods_of(root, where)
        desc.log_categories = _log_categories(root)
        desc.xml_sha256 = hashlib.sha256(data).hexdigest()
        DESCRIPTIONS.put(key, desc)
        return desc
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
    interfaces = interfaces_of(md)
    first = interfaces[next(iter(interfaces))]
    me = me_info_of(md)
    desc = FMUDescription(
        path=str(p), model_name=md.modelName, fmi_version=md.fmiVersion, guid=md.guid,
        model_identifier=first.model_identifier, generation_tool=md.generationTool,
        description=md.description, variables=variables,
        default_start=_float(de.startTime) if de else None, default_stop=_float(de.stopTime) if de else None,
        default_step=_float(de.stepSize) if de else None, default_tolerance=_float(de.tolerance) if de else None,
        can_get_set_state=first.can_get_set_state, can_handle_variable_step=first.can_handle_variable_step,
        can_interpolate_inputs=first.can_interpolate_inputs,
        max_output_derivative_order=first.max_output_derivative_order,
        instantiate_once_per_process=first.instantiate_once_per_process,
        units=units, interface=first.name, interfaces=interfaces, me=me, warnings=notes,
        sample_periods=sample_periods_of(root, where), log_categories=_log_categories(root),
        xml_sha256=hashlib.sha256(data).hexdigest())
    DESCRIPTIONS.put(key, desc)
    return desc


#: FMPy's validation problem of a non-Real variable with variability "continuous" (pythonfmu's default)
_CONTINUOUS_NON_REAL = re.compile(r'The variable "(.+)" \(line \d+\) is of type (\w+) and must have '
                                  r'variability != "continuous"\.')


def _read_with_fmpy(xml_path: str):
    """``(FMPy's model description, warnings)`` of the modelDescription file ``xml_path``, read with
    FMPy's validation. One problem is accepted with a warning, as FMPy runs such an FMU when not
    validating: Integer, Boolean, String (FMI 3.0: any non-float) variables with variability
    "continuous", which pythonfmu writes for every variable whose variability it is not given
    (FMI 2.0 allows it for Real only); they are taken as "discrete" (their values change only at
    communication points or events). Any other problem raises FMPy's ValidationError as before."""
    import fmpy
    from fmpy.model_description import ValidationError
    try:
        return fmpy.read_model_description(xml_path, validate=True), ()
    except ValidationError as e:
        found = [_CONTINUOUS_NON_REAL.fullmatch(problem) for problem in e.problems]
        if not found or not all(found):
            raise
    md = fmpy.read_model_description(xml_path, validate=False)    # the schema passed: only these problems
    relaxed = {m.group(1) for m in found}
    for v in md.modelVariables:
        if v.name in relaxed:
            v.variability = "discrete"
    names = ", ".join(f"'{m.group(1)}' ({m.group(2)})" for m in found)
    return md, (f"variable(s) {names} declare variability=\"continuous\", which FMI allows for Real "
                f"variables only (pythonfmu's default when none is given): taken as \"discrete\"",)


def _log_categories(root) -> tuple[str, ...]:
    return tuple(c.get("name") for c in root.findall("LogCategories/Category") if c.get("name"))


#: the tool of the sampling annotation (written by fmu.sampling; docs/cosim.md)
SAMPLING_TOOL = "wetclutch-cosim"


def sample_periods_of(root, where: str = "modelDescription.xml") -> tuple[float, ...]:
    """The sample periods [s] an FMU declares: ``<Sampling period="..."/>`` in the vendor annotation
    of tool ``wetclutch-cosim`` (FMI 2.0 ``VendorAnnotations/Tool``, FMI 3.0
    ``Annotations/Annotation``). A communication step of such an FMU must not cross a multiple of
    a period (:func:`cosim.ssp.system_check.check_sampling`). SlaveError for a period that is not a
    positive finite number."""
    out = []
    for element in root.findall(f"VendorAnnotations/Tool[@name='{SAMPLING_TOOL}']/Sampling") + \
            root.findall(f"Annotations/Annotation[@type='{SAMPLING_TOOL}']/Sampling"):
        text = element.get("period")
        try:
            period = float(text)
        except (TypeError, ValueError):
            period = math.nan
        if not (math.isfinite(period) and period > 0):
            raise SlaveError(f"{where}: the {SAMPLING_TOOL} annotation's Sampling period {text!r} is not a "
                             f"positive number of seconds")
        out.append(period)
    return tuple(sorted(set(out)))


_TYPE_TAGS = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
              "String": "String"}


def _check_event_indicators(root, where: str) -> None:
    """FMI 2.0 ``numberOfEventIndicators`` sizes the Model Exchange slave's arrays: a whole number
    from 0 to :data:`cosim.fmi.fmi3_description.MAX_ELEMENTS` (COSIM_MAX_ARRAY_ELEMENTS)."""
    text = root.get("numberOfEventIndicators")
    if text is None:
        return
    try:
        n = int(text)
    except ValueError:
        raise SlaveError(f"{where}: numberOfEventIndicators={text!r} is not a whole number") from None
    if not 0 <= n <= MAX_ELEMENTS:
        raise SlaveError(f"{where}: numberOfEventIndicators={n} must be from 0 to {MAX_ELEMENTS} (the limit; set "
                         f"COSIM_MAX_ARRAY_ELEMENTS to raise it)")


def check_model_description(root, where: str) -> None:
    """Consistency checks of a parsed modelDescription (an lxml element) that FMPy does not make.

    Refused (SlaveError, naming the variables): a root other than fmiModelDescription; an FMI
    version other than 2.0; neither a CoSimulation nor a ModelExchange element, or one without a
    modelIdentifier; no guid; a
    ScalarVariable without a name, a type element or a valid valueReference; variables of the same
    base type (Integer and Enumeration share one) with the same valueReference unless they form a
    valid FMI 2.0 alias set: at most one of them has a start value and at most one of them can be
    set (causality input or parameter), since one value would then be written under two names.
    """
    check_root(root, where, "2.0", INTERFACES, "guid")
    _check_event_indicators(root, where)
    sets: dict[tuple[str, int], list] = {}
    for i, sv in enumerate(root.iterfind("ModelVariables/ScalarVariable"), start=1):
        name = sv.get("name")
        if not name:
            raise SlaveError(f"{where}: ScalarVariable number {i} has no name")
        types = [c for c in sv if isinstance(c.tag, str) and c.tag in _TYPE_TAGS]
        if len(types) != 1:
            raise SlaveError(f"{where}: variable '{name}' must have exactly one type element "
                             f"(Real, Integer, Boolean, String or Enumeration)")
        vr = value_reference(sv, name, where)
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

