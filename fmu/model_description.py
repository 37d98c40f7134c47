"""The modelDescription.xml of a component FMU: what :mod:`fmu.model_description` adds to the
element tree pythonfmu writes (:meth:`pythonfmu.Fmi2Slave.to_xml`).

* a description on every variable, a unit on every Real and its min/max/nominal (written with
  ``repr``, so they round-trip exactly);
* ``UnitDefinitions`` with the SI base-unit exponents, factor and offset of each unit used;
* ``ModelStructure``: the outputs with their exact ``dependencies`` (the inputs they depend on
  directly) and ``InitialUnknowns`` (those inputs and every parameter);
* the note on the generating tool (:data:`GENERATION_NOTE`).

Everything comes from the slave's variable table (:class:`fmu.variables.VariableTable`).
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from xml.etree.ElementTree import Element, SubElement

from blocks import parse_unit

from fmu.variables import VariableTable

GENERATION_NOTE = "Built from the wetclutch-cosim block library with pythonfmu"


def complete(root: Element, variables: Mapping, table: VariableTable,
             dependencies: Mapping[int, Iterable[int]]) -> Element:
    """Complete pythonfmu's ``root`` in place and return it. ``variables``: pythonfmu's
    {value reference: ScalarVariable} (name, description; its order gives the indices);
    ``dependencies``: {output value reference: the input value references it depends on directly}."""
    root.set("generationTool", f"{root.get('generationTool')} ({GENERATION_NOTE})")
    units: dict = {}
    for sv in root.find("ModelVariables"):
        vr = int(sv.get("valueReference"))
        real = sv.find("Real")
        if real is None:
            continue
        sv.set("description", variables[vr].description or variables[vr].name)
        var = table[vr]
        units[var.unit] = parse_unit(var.unit)
        real.set("unit", var.unit)
        if var.range is not None:
            for attr, value in (("min", var.range.min), ("max", var.range.max), ("nominal", var.range.nominal)):
                if value is not None:
                    real.set(attr, repr(float(value)))  # round-trips exactly
    _insert_unit_definitions(root, units)
    _write_model_structure(root, variables, table, dependencies)
    return root


def _insert_unit_definitions(root: Element, units: dict) -> None:
    """UnitDefinitions right after the CoSimulation element (FMI 2.0 element order)."""
    defs = Element("UnitDefinitions")
    for name in sorted(units):
        unit = units[name]
        u = SubElement(defs, "Unit", name=name)
        attrs = {b: str(e) for b, e in unit.base_unit_exponents().items()}
        if unit.factor != 1.0:
            attrs["factor"] = repr(unit.factor)
        if unit.offset != 0.0:
            attrs["offset"] = repr(unit.offset)
        SubElement(u, "BaseUnit", attrs)
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, defs)


def _write_model_structure(root: Element, variables: Mapping, table: VariableTable,
                           dependencies: Mapping[int, Iterable[int]]) -> None:
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    index = {vr: i + 1 for i, vr in enumerate(variables)}
    params = sorted(index[vr] for vr, v in table.items() if v.kind in ("parameter", "solver"))
    outputs = SubElement(structure, "Outputs")
    initial = []
    for vr, _ in table.slots("output"):
        deps = sorted(index[dep] for dep in dependencies[vr])
        SubElement(outputs, "Unknown", index=str(index[vr]), dependencies=" ".join(map(str, deps)))
        initial.append((index[vr], sorted(set(deps) | set(params))))
    unknowns = SubElement(structure, "InitialUnknowns")
    for idx, deps in initial:
        SubElement(unknowns, "Unknown", index=str(idx), dependencies=" ".join(map(str, deps)))


def add_model_exchange(root: Element, variables: Mapping, state_vrs: list[int], derivative_vrs: list[int],
                       n_event_indicators: int, co_simulation: bool) -> Element:
    """Make the completed ``root`` (:func:`complete`) a Model Exchange one, in place, and return
    it: a ``ModelExchange`` element before the ``CoSimulation`` one (which stays only with
    ``co_simulation``), ``numberOfEventIndicators``, each derivative's ``derivative=`` (the index
    of its state), ``ModelStructure/Derivatives`` and the states and derivatives among the
    ``InitialUnknowns`` (their dependencies not stated: on every known)."""
    cs = root.find("CoSimulation")
    attrs = {key: cs.get(key) for key in ("modelIdentifier", "needsExecutionTool", "canGetAndSetFMUstate",
                                          "canSerializeFMUstate", "canNotUseMemoryManagementFunctions",
                                          "providesDirectionalDerivative") if cs.get(key) is not None}
    attrs["completedIntegratorStepNotNeeded"] = "false"
    position = list(root).index(cs)
    root.insert(position, Element("ModelExchange", attrs))
    if not co_simulation:
        root.remove(cs)
    root.set("numberOfEventIndicators", str(n_event_indicators))
    index = {vr: i + 1 for i, vr in enumerate(variables)}
    by_vr = {int(sv.get("valueReference")): sv for sv in root.find("ModelVariables")}
    for state, der in zip(state_vrs, derivative_vrs):
        by_vr[der].find("Real").set("derivative", str(index[state]))
    structure = root.find("ModelStructure")
    derivatives = Element("Derivatives")
    for vr in derivative_vrs:
        SubElement(derivatives, "Unknown", index=str(index[vr]))
    structure.insert(list(structure).index(structure.find("InitialUnknowns")), derivatives)
    initial = structure.find("InitialUnknowns")
    unknowns = list(initial) + [Element("Unknown", index=str(index[vr])) for vr in (*state_vrs, *derivative_vrs)]
    for child in list(initial):
        initial.remove(child)
    for unknown in sorted(unknowns, key=lambda u: int(u.get("index"))):
        initial.append(unknown)
    return root
