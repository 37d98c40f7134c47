"""The modelDescription.xml of a standalone FMU: the one the pythonfmu build writes for the same
component and interface, minus what is Python's, so the two interfaces cannot drift apart.

The pythonfmu slave is constructed in this process (no FMU, no front end: its value cache is
:data:`fmu.value_cache.NO_CACHE`) and writes its modelDescription as the pythonfmu build does:
:meth:`fmu.component_slave.ComponentSlave.to_xml` (FMI 2.0 Co-Simulation),
:class:`fmu.model_exchange.ModelExchangeSlave` (FMI 2.0 Model Exchange), :func:`fmu.fmi3.model_description.build`
over :class:`fmu.fmi3.slave.ComponentFmi3` (FMI 3.0). Then:

* ``needsExecutionTool="false"`` (no Python), ``generationTool`` and the guid / instantiationToken
  (a UUID 5 of the rest: the same description, the same token) are the standalone build's;
* FMI 3.0 Model Exchange (pythonfmu3 has none): the ``ModelExchange`` element in place of
  ``CoSimulation``, and the event indicators as local ``Float64`` variables named
  ``event_indicator.<block path>.<event>`` with their ``EventIndicator`` elements;
* FMI 2.0 ``<SourceFiles>`` in each interface element (:func:`add_source_files`; FMI 3.0 has
  ``sources/buildDescription.xml`` instead, :mod:`fmu.standalone.sources`).

Names, value references, causalities, variabilities, units, ranges, start values, descriptions,
dependencies, InitialUnknowns, DefaultExperiment and the sample-period annotation stay as the
slave wrote them (``tests/fmu/test_standalone_description.py`` compares them with a built
pythonfmu FMU's).
"""
from __future__ import annotations

import uuid
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement, indent, tostring

#: the generating tool of every standalone FMU
GENERATION_TOOL = "wetclutch-cosim fmu/standalone (generated C, no Python at run time)"
#: the interface attributes of the pythonfmu elements that a standalone FMU states otherwise
STANDALONE_ATTRIBUTES = {"needsExecutionTool": "false"}
#: namespace of the deterministic guid / instantiationToken
TOKEN_NAMESPACE = uuid.UUID("6b3f0f6e-8d9a-4c7e-9f1e-2b5d4a7c9e10")


@dataclass
class Description:
    """A standalone FMU's modelDescription and what the C shell's table needs beyond it."""

    root: Element
    fmi_version: int                  # 2 or 3
    interfaces: tuple[str, ...]       # "ModelExchange", "CoSimulation"
    state_names: list[str]            # the component's state names (flat.state_names()), in order
    n_indicators: int

    @property
    def model_identifier(self) -> str:
        return self.root.find(self.interfaces[0]).get("modelIdentifier")

    @property
    def token(self) -> str:
        return self.root.get("guid" if self.fmi_version == 2 else "instantiationToken")

    def xml(self) -> bytes:
        indent(self.root)
        return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(self.root, encoding="utf-8") + b"\n"


def describe(slave_class, interface: str = "cs", fmi_version: int = 2) -> Description:
    """The standalone modelDescription of the component whose FMI 2.0 Co-Simulation slave class
    is ``slave_class`` (a :class:`fmu.component_slave.ComponentSlave`), for ``interface``
    ("cs", "me") and ``fmi_version`` (2, 3)."""
    name = slave_class.__name__
    if fmi_version == 2:
        if interface == "cs":
            slave = slave_class(instance_name=name, resources=None)
            root = slave.to_xml()
        else:
            from fmu.model_exchange import ModelExchangeSlave
            me_class = type(name, (ModelExchangeSlave, slave_class), {"interfaces": ("ModelExchange",)})
            slave = me_class(instance_name=name, resources=None)
            root = slave.to_xml()
        flat = slave.flat
    else:
        from pythonfmu3 import Fmi3Slave

        from fmu.fmi3 import model_description
        from fmu.fmi3.slave import ComponentFmi3
        fmi3_class = type(name, (ComponentFmi3, Fmi3Slave), {"twin": slave_class})
        slave = fmi3_class(instance_name=name, resources=None)
        root = model_description.build(slave)
        flat = slave.fmi2.flat
        if interface == "me":
            _fmi3_model_exchange(root, flat)
    interfaces = tuple(tag for tag in ("ModelExchange", "CoSimulation") if root.find(tag) is not None)
    for tag in interfaces:
        element = root.find(tag)
        for key, value in STANDALONE_ATTRIBUTES.items():
            if element.get(key) is not None:
                element.set(key, value)
    root.set("generationTool", GENERATION_TOOL)
    root.attrib.pop("generationDateAndTime", None)
    token_key = "guid" if fmi_version == 2 else "instantiationToken"
    root.set(token_key, "")
    token = str(uuid.uuid5(TOKEN_NAMESPACE, tostring(root, encoding="unicode")))
    root.set(token_key, token if fmi_version == 2 else f"{{{token}}}")
    return Description(root, fmi_version, interfaces, list(flat.state_names()), flat.n_events)


def indicator_names(flat) -> list[str]:
    """``event_indicator.<block path below the root>.<event>`` of each event indicator."""
    names = []
    for i in range(flat.n_events):
        leaf, event = flat.event_name(i)
        path = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
        names.append(".".join(p for p in ("event_indicator", path, event) if p))
    return names


def _fmi3_model_exchange(root: Element, flat) -> None:
    """The FMI 3.0 Co-Simulation description ``root`` made a Model Exchange one, in place."""
    cs = root.find("CoSimulation")
    me = Element("ModelExchange", {"modelIdentifier": cs.get("modelIdentifier"),
                                   "needsExecutionTool": cs.get("needsExecutionTool"),
                                   "canBeInstantiatedOnlyOncePerProcess": "false",
                                   "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
                                   "needsCompletedIntegratorStep": "true"})
    root.insert(list(root).index(cs), me)
    root.remove(cs)
    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    vr = 1 + max(int(v.get("valueReference")) for v in variables)
    for i, name in enumerate(indicator_names(flat)):
        SubElement(variables, "Float64", name=name, valueReference=str(vr + i), causality="local",
                   variability="continuous", initial="calculated",
                   description=f"event indicator {i} (an event: a crossing from > 0 to <= 0)")
        SubElement(structure, "EventIndicator", valueReference=str(vr + i))


def add_source_files(root: Element, files: list[str]) -> None:
    """FMI 2.0: ``<SourceFiles>`` with ``files`` (relative to ``sources/``) in every interface element."""
    for tag in ("ModelExchange", "CoSimulation"):
        element = root.find(tag)
        if element is None:
            continue
        for old in element.findall("SourceFiles"):
            element.remove(old)
        listing = SubElement(element, "SourceFiles")
        for name in files:
            SubElement(listing, "File", name=name)
