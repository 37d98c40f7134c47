"""FMI 3.0 modelDescriptions: the checks FMPy does not make, and the master's
:class:`~cosim.fmi.fmu_description.FMUDescription` of an FMI 3.0 FMU read by FMPy.

The master works on scalar :class:`~cosim.fmi.fmu_description.Variable` s, so an array variable of
FMI 3.0 becomes one Variable per element, named in FMI 3.0's structured form ``name[i]``,
``name[i,j]`` (indices from 1, row-major order as the FMI 3.0 get/set functions serialize them).
Each element's ``vr`` is its number in the description (unique per FMU: elements of one array
share the FMU's value reference, which is ``fmi_vr``); ``index`` is its flat position in the
array and ``shape`` the array's shape. :class:`cosim.fmi.fmi3_binding.FMI3Binding` maps the numbers back
to the FMU's value references.

The sizes are counted from the modelDescription before FMPy reads it (:func:`check_dimensions`:
each Dimension a whole number >= 1 or an integer structural parameter of this FMU, at most
:data:`MAX_ELEMENTS` elements in all), and the elements are named only when used
(:mod:`cosim.fmi.fmi3_elements`). The sizes are those of the structural parameters' start values;
binding a structural parameter that sizes an array to another value is refused by the system check
(:func:`cosim.ssp.system_check.check_parameters`). Clock variables are listed (``clocks``) and the
FMU is refused at check time (:func:`cosim.ssp.system_check.check_components`): the master has no
clocked partitions.
"""
from __future__ import annotations

import math
import os

from ..errors import SlaveError
from .fmi3_elements import ElementNames, ElementVariables, element_names
from .description_types import FMUDescription, check_root, interfaces_of, me_info_of, value_reference
from .units import unit_from_fmpy

__all__ = ["check_model_description_fmi3", "check_dimensions", "description_from_fmpy", "FMI3_TYPES", "element_names",
           "MAX_ELEMENTS"]

#: the FMI 3.0 variable elements (type names of the modelDescription)
FMI3_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
              "Boolean", "String", "Binary", "Enumeration", "Clock")
_INTERFACES3 = ("CoSimulation", "ModelExchange", "ScheduledExecution")


def check_model_description_fmi3(root, where: str) -> None:
    """Consistency checks of a parsed FMI 3.0 modelDescription (an lxml element) that FMPy does not
    make: the root element, an instantiationToken, at least one interface with a modelIdentifier,
    and per variable a name, a valid valueReference used by no other variable (FMI 3.0 has no
    aliases by value reference). SlaveError naming the variable."""
    check_root(root, where, "3.0", _INTERFACES3, "instantiationToken")
    seen: dict[int, str] = {}
    by_vr: dict[int, object] = {}
    variables = root.find("ModelVariables")
    for i, el in enumerate(variables if variables is not None else (), start=1):
        if not isinstance(el.tag, str):
            continue
        name = el.get("name")
        if not name:
            raise SlaveError(f"{where}: variable number {i} ({el.tag}) has no name")
        if el.tag not in FMI3_TYPES:
            raise SlaveError(f"{where}: variable '{name}' has the unknown type element <{el.tag}>")
        vr = value_reference(el, name, where)
        if vr in seen:
            raise SlaveError(f"{where}: duplicate value reference: variables '{seen[vr]}' and '{name}' both have "
                             f"valueReference {vr} (FMI 3.0 value references are unique)")
        seen[vr] = name
        by_vr[vr] = el
    check_dimensions(variables if variables is not None else (), by_vr, where)


#: the most array elements an FMI 3.0 FMU may declare (all its arrays together; a scalar counts
#: one); override with COSIM_MAX_ARRAY_ELEMENTS
MAX_ELEMENTS = int(os.environ.get("COSIM_MAX_ARRAY_ELEMENTS", "10000000"))


def check_dimensions(variables, by_vr: dict, where: str, limit: int | None = None) -> int:
    """The sizes of the FMI 3.0 arrays, counted before anything is allocated: each ``<Dimension>``
    has a ``start`` or the ``valueReference`` of a variable of this FMU (a structural parameter or
    a constant of an integer type) whose start is a whole number >= 1, and all elements together
    are at most ``limit`` (:data:`MAX_ELEMENTS`). SlaveError naming the variable; returns the
    number of elements."""
    limit = MAX_ELEMENTS if limit is None else limit
    total = 0
    for el in variables:
        if not isinstance(el.tag, str):
            continue
        name, size = el.get("name"), 1
        for d in el.iterfind("Dimension"):
            start, ref = d.get("start"), d.get("valueReference")
            if (start is None) == (ref is None):
                raise SlaveError(f"{where}: variable '{name}': a Dimension needs either a start or a valueReference")
            if ref is not None:
                try:
                    sizer = by_vr.get(int(ref))
                except ValueError:
                    sizer = None
                if sizer is None:
                    raise SlaveError(f"{where}: variable '{name}': its Dimension names valueReference {ref!r}, "
                                     f"which is no variable of the FMU")
                sname = sizer.get("name")
                if sizer.tag not in _SIZE_TYPES or (sizer.get("causality") != "structuralParameter"
                                                    and sizer.get("variability") != "constant"):
                    raise SlaveError(f"{where}: variable '{name}': its Dimension names '{sname}', which is not a "
                                     f"structural parameter or constant of an integer type")
                start, what = sizer.get("start"), f"its size '{sname}'"
            else:
                what = "its Dimension start"
            try:
                n = int(start)
            except (TypeError, ValueError):
                raise SlaveError(f"{where}: variable '{name}': {what} = {start!r} is not a whole number") from None
            if n < 1:
                raise SlaveError(f"{where}: variable '{name}': {what} = {n}; an array size must be at least 1")
            size *= n
        total += size
        if size > limit or total > limit:
            raise SlaveError(f"{where}: variable '{name}' makes {size} elements"
                             + (f" ({total} in all)" if total != size else "")
                             + f", more than the limit of {limit} (set COSIM_MAX_ARRAY_ELEMENTS to raise it)")
    return total


_SIZE_TYPES = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")


def _starts(v, n: int) -> list[str | None]:
    """The start value of each of the ``n`` elements of FMPy variable ``v`` (strings; None: none)."""
    if v.start is None:
        return [None] * n
    if v.type == "String":      # FMPy gives one string, or a list for an array
        return list(v.start) if isinstance(v.start, list) else [v.start] * n
    parts = str(v.start).split()
    if n == 1:
        return [str(v.start).strip()]
    if len(parts) == 1:
        return parts * n
    if len(parts) != n:
        raise SlaveError(f"variable '{v.name}': {len(parts)} start values for an array of {n} elements")
    return parts


def description_from_fmpy(md, path: str, root=None) -> FMUDescription:
    """The :class:`FMUDescription` of the FMI 3.0 FMU at ``path`` from FMPy's model description ``md``
    (module docstring); ``root``, the parsed modelDescription (lxml), gives what FMPy does not read
    (a variable's own ``relativeQuantity``). The flags are those of its Co-Simulation interface if
    it has one, else of its Model Exchange interface (as for FMI 2.0); SlaveError for an FMU with
    Scheduled Execution only."""
    cs = md.coSimulation
    if cs is None and md.modelExchange is None:
        raise SlaveError(f"{path}: an FMI 3.0 FMU with Scheduled Execution only; the master runs FMI 3.0 "
                         f"Co-Simulation and Model Exchange FMUs")
    deps: dict[str, tuple[str, ...] | None] = {}
    inputs = {v.name: v for v in md.modelVariables if v.causality == "input"}
    for unknown in md.outputs:
        if unknown.dependencies is None:
            deps[unknown.variable.name] = None
        else:
            deps[unknown.variable.name] = ElementNames((d.name, tuple(inputs[d.name].shape or ()))
                                                       for d in unknown.dependencies if d.causality == "input")
    variables = ElementVariables()
    arrays: dict[str, tuple[int, ...]] = {}
    relative_attr = {} if root is None else {el.get("name"): el.get("relativeQuantity") in ("true", "1")
                                             for el in root.iterfind("ModelVariables/*")
                                             if el.get("relativeQuantity") is not None}
    name_of_vr = {int(v.valueReference): v.name for v in md.modelVariables}
    sized_by = {v.name: tuple(name_of_vr[int(d.valueReference)] for d in v.dimensions if d.valueReference is not None)
                for v in md.modelVariables if any(d.valueReference is not None for d in v.dimensions)}
    clocks, structural = [], {}
    for v in md.modelVariables:
        if v.type == "Clock":
            clocks.append(v.name)
            continue
        if v.causality == "structuralParameter":
            structural[v.name] = v.start
        shape = tuple(int(n) for n in (v.shape or ()))
        if shape:
            arrays[v.name] = shape
        declared = v.declaredType
        unit_name = v.unit or (declared.unit if declared is not None else None)
        unit = unit_from_fmpy(unit_name, md.unitDefinitions) if v.type in ("Float32", "Float64") else None
        relative = relative_attr.get(v.name, bool(declared.relativeQuantity) if declared is not None else False)
        display = v.displayUnit or (declared.displayUnit if declared is not None else None)
        variables.add(v.name, shape, _starts(v, math.prod(shape)), type=v.type, causality=v.causality,
                      variability=v.variability, initial=v.initial, unit=unit, description=v.description,
                      depends_on=deps.get(v.name) if v.causality == "output" else None,
                      fmi_vr=int(v.valueReference), relative_quantity=relative, display_unit=display)
    de = md.defaultExperiment
    interfaces = interfaces_of(md)
    interface = interfaces[next(iter(interfaces))]

    def num(x):
        return float(x) if x not in (None, "") else None

    return FMUDescription(
        path=path, model_name=md.modelName, fmi_version=md.fmiVersion, guid=md.guid,
        model_identifier=interface.model_identifier, generation_tool=md.generationTool, description=md.description,
        variables=variables,
        default_start=num(de.startTime) if de else None, default_stop=num(de.stopTime) if de else None,
        default_step=num(de.stepSize) if de else None, default_tolerance=num(de.tolerance) if de else None,
        can_get_set_state=interface.can_get_set_state, can_handle_variable_step=interface.can_handle_variable_step,
        can_interpolate_inputs=interface.can_interpolate_inputs,
        max_output_derivative_order=interface.max_output_derivative_order,
        instantiate_once_per_process=interface.instantiate_once_per_process,
        units={u.name: unit_from_fmpy(u.name, md.unitDefinitions) for u in md.unitDefinitions},
        interface=interface.name, interfaces=interfaces,
        me=me_info_of(md, lambda v: element_names(v.name, tuple(int(n) for n in (v.shape or ())))),
        has_event_mode=bool(cs is not None and cs.hasEventMode), clocks=tuple(clocks), structural_parameters=structural,
        arrays=arrays, sized_by=sized_by)
