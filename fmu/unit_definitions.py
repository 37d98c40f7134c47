"""The ``UnitDefinitions`` element of a component FMU's modelDescription.xml (written by
:meth:`fmu.adapter.ComponentSlave.to_xml`)."""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement


def insert_unit_definitions(root: Element, units: dict) -> None:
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
