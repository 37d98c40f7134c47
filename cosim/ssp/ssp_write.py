"""SSP write: a :class:`cosim.ssp.system_model.SystemStructure` as ``SystemStructure.ssd`` or ``.ssp``.

What is written is what :mod:`cosim.ssp.ssp_read` reads (see there) and libcosim runs: components with
their sources relative to the new file, the connectors that connections use (declared with type and
unit from the FMU), inline parameter sets, ``osp:StepSizeHint``, this master's ``wc:Isolation`` and
``wc:Solver`` annotations, connections with ``ssc:LinearTransformation``, the DefaultExperiment with
the base step (``osp:FixedStepAlgorithm baseStepSize``, seconds) and ``wc:RunSettings``.
"""
from __future__ import annotations

import os
import shutil
import zipfile
from collections import namedtuple
from pathlib import Path, PurePosixPath
from typing import Any

from ..errors import CosimError
from .ssp_names import NS, OSP_ANNOTATION, WC_ANNOTATION
from ..files.tempdirs import TEMP

__all__ = ["system_to_xml", "write_ssd", "write_ssp", "fmu_descriptions", "used_connectors", "literal",
           "connector_from_description"]

#: a connector declared from an FMU's description (the fields of a Connector that the file names)
DeclaredConnector = namedtuple("DeclaredConnector", "name kind type unit", defaults=(None, None))


def system_to_xml(system: Any, base_dir: Path | None = None, descriptions: dict | None = None) -> bytes:
    """The SystemStructure.ssd text of ``system``; sources are written relative to ``base_dir`` where
    possible; ``descriptions`` (component -> :class:`cosim.fmi.fmu_description.FMUDescription`) give the
    type and unit of the connectors that connections use and the system does not declare."""
    from lxml import etree
    from ..run_settings import write_run_settings
    root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription",
                         nsmap={k: NS[k] for k in ("ssd", "ssc", "ssv", "osp")},
                         attrib={"version": "1.0", "name": system.name})
    sys_el = etree.SubElement(root, f"{{{NS['ssd']}}}System", name=system.name)
    if system.description is not None:
        sys_el.set("description", system.description)
    elements = etree.SubElement(sys_el, f"{{{NS['ssd']}}}Elements")
    used = used_connectors(system)
    for comp in system.components:
        src = comp.source
        absolute = comp.path
        if base_dir is not None:
            try:
                src = os.path.relpath(absolute, base_dir)
            except ValueError:
                src = str(absolute)
            src = PurePosixPath(*Path(src).parts).as_posix()
        ce = etree.SubElement(elements, f"{{{NS['ssd']}}}Component", name=comp.name, source=src,
                              type="application/x-fmu-sharedlibrary")
        if comp.implementation is not None:
            ce.set("implementation", comp.implementation)
        connectors = {c.name: c for c in comp.connectors}
        desc = (descriptions or {}).get(comp.name)
        for var in used.get(comp.name, []):
            if var not in connectors:
                connectors[var] = connector_from_description(desc, var)
        if connectors:
            cons = etree.SubElement(ce, f"{{{NS['ssd']}}}Connectors")
            for c in connectors.values():
                kind = c.kind or "input"
                cel = etree.SubElement(cons, f"{{{NS['ssd']}}}Connector", name=c.name, kind=kind)
                if c.type:
                    t = etree.SubElement(cel, f"{{{NS['ssc']}}}{'Integer' if c.type == 'Enumeration' else c.type}")
                    if c.type == "Real" and c.unit:
                        t.set("unit", c.unit)
        if comp.parameters:
            pbs = etree.SubElement(ce, f"{{{NS['ssd']}}}ParameterBindings")
            pb = etree.SubElement(pbs, f"{{{NS['ssd']}}}ParameterBinding")
            pvs = etree.SubElement(pb, f"{{{NS['ssd']}}}ParameterValues")
            ps = etree.SubElement(pvs, f"{{{NS['ssv']}}}ParameterSet", version="1.0",
                                  name=f"{comp.name}-parameters")
            params = etree.SubElement(ps, f"{{{NS['ssv']}}}Parameters")
            for pname, pv in comp.parameters.items():
                pe = etree.SubElement(params, f"{{{NS['ssv']}}}Parameter", name=pname)
                te = etree.SubElement(pe, f"{{{NS['ssv']}}}{pv.type}", value=literal(pv.value, pv.type))
                if pv.type == "Real" and pv.unit:
                    te.set("unit", pv.unit)
        anns = None
        if comp.step_size_hint is not None:
            anns = etree.SubElement(ce, f"{{{NS['ssd']}}}Annotations")
            ann = etree.SubElement(anns, f"{{{NS['ssc']}}}Annotation", type=OSP_ANNOTATION)
            etree.SubElement(ann, f"{{{NS['osp']}}}StepSizeHint", value=repr(float(comp.step_size_hint)))
        wc = {}           # this master's annotations: one element each (the SSP schema's rule)
        if comp.isolate is not None:
            wc[("Isolation", "process")] = "true" if comp.isolate else "false"
        if comp.step_timeout is not None:
            wc[("Isolation", "timeout")] = repr(float(comp.step_timeout))
        if comp.tolerance is not None:
            wc[("Solver", "tolerance")] = repr(float(comp.tolerance))
        for tag in dict.fromkeys(t for t, _ in wc):
            if anns is None:
                anns = etree.SubElement(ce, f"{{{NS['ssd']}}}Annotations")
            ann = etree.SubElement(anns, f"{{{NS['ssc']}}}Annotation", type=WC_ANNOTATION)
            etree.SubElement(ann, f"{{{NS['wc']}}}{tag}", nsmap={"wc": NS["wc"]},
                             attrib={a: v for (t, a), v in wc.items() if t == tag})
    if system.connections:
        conns = etree.SubElement(sys_el, f"{{{NS['ssd']}}}Connections")
        for con in system.connections:
            cel = etree.SubElement(conns, f"{{{NS['ssd']}}}Connection", startElement=con.start_element,
                                   startConnector=con.start_connector, endElement=con.end_element,
                                   endConnector=con.end_connector)
            if con.has_transformation:
                etree.SubElement(cel, f"{{{NS['ssc']}}}LinearTransformation",
                                 factor=repr(float(1.0 if con.factor is None else con.factor)),
                                 offset=repr(float(0.0 if con.offset is None else con.offset)))
    if any(v is not None for v in (system.start_time, system.stop_time, system.base_step)) or system.run_settings:
        de = etree.SubElement(root, f"{{{NS['ssd']}}}DefaultExperiment")
        if system.start_time is not None:
            de.set("startTime", repr(float(system.start_time)))
        if system.stop_time is not None:
            de.set("stopTime", repr(float(system.stop_time)))
        if system.base_step is not None:
            anns = etree.SubElement(de, f"{{{NS['ssd']}}}Annotations")
            ann = etree.SubElement(anns, f"{{{NS['ssc']}}}Annotation", type=OSP_ANNOTATION)
            alg = etree.SubElement(ann, f"{{{NS['osp']}}}Algorithm")
            etree.SubElement(alg, f"{{{NS['osp']}}}FixedStepAlgorithm", baseStepSize=repr(float(system.base_step)))
        write_run_settings(de, system.run_settings)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def used_connectors(system: Any) -> dict[str, list[str]]:
    """component -> the connectors its connections use, in order of first use."""
    used: dict[str, list[str]] = {}
    for con in system.connections:
        for e, c in ((con.start_element, con.start_connector), (con.end_element, con.end_connector)):
            lst = used.setdefault(e, [])
            if c not in lst:
                lst.append(c)
    return used


def fmu_descriptions(system: Any) -> dict:
    """component -> its FMU's description, for the components whose FMU can be read."""
    from ..fmi.fmu_description import describe_fmu
    out = {}
    for c in system.components:
        try:
            out[c.name] = describe_fmu(c.path)
        except CosimError:
            pass
    return out


def write_ssd(system: Any, target: str | os.PathLike) -> Path:
    """Write ``SystemStructure.ssd`` (``target``: a folder, or a file name ending in .ssd).

    The FMU sources are written relative to the new file's folder, so the file runs from there
    in this master and in libcosim. Connectors referenced by connections are declared (with
    type and unit from the FMU).
    """
    target = Path(target)
    if target.suffix.lower() != ".ssd":
        target.mkdir(parents=True, exist_ok=True)
        target = target / "SystemStructure.ssd"
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
    target.write_bytes(system_to_xml(system, target.parent.resolve(), fmu_descriptions(system)))
    return target


def write_ssp(system: Any, target: str | os.PathLike) -> Path:
    """Write a ``.ssp`` archive: SystemStructure.ssd with the FMUs under ``resources/``."""
    target = Path(target)
    tmp = Path(TEMP.mkdtemp("write_ssp"))
    try:
        packed = system.copy()
        (tmp / "resources").mkdir()
        names: dict[Path, str] = {}
        for comp in packed.components:
            src = comp.path
            if src not in names:
                name = src.name
                while name in names.values():
                    name = f"{len(names)}_{src.name}"
                names[src] = name
                shutil.copy2(src, tmp / "resources" / name)
            comp.source = f"resources/{names[src]}"
            comp.base_dir = tmp
        (tmp / "SystemStructure.ssd").write_bytes(system_to_xml(packed, None, fmu_descriptions(system)))
        target.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(tmp / "SystemStructure.ssd", "SystemStructure.ssd")
            for name in names.values():
                zf.write(tmp / "resources" / name, f"resources/{name}")
    finally:
        TEMP.remove(tmp)
    return target


def literal(value: Any, type_: str) -> str:
    """A parameter value as the ``value`` attribute of an ``ssv:<type_>`` element."""
    if type_ == "Boolean":
        if isinstance(value, str):
            return "true" if value.strip().lower() in ("true", "1") else "false"
        return "true" if value else "false"
    if type_ == "Real" and not isinstance(value, str):
        return repr(float(value))
    return str(value)


def connector_from_description(desc, var: str) -> DeclaredConnector:
    """The connector of FMU variable ``var`` with its kind, SSP 1.0 type (FMI 3.0's types mapped:
    :attr:`cosim.fmi.fmu_description.Variable.ssp_type`) and unit from ``desc`` (an input of unknown
    type if ``desc`` is None or lacks it)."""
    if desc is None or var not in desc.variables:
        return DeclaredConnector(var, "input")
    v = desc.variables[var]
    kind = v.causality if v.causality in ("input", "output", "parameter", "calculatedParameter") else "output"
    return DeclaredConnector(var, kind, v.ssp_type, v.unit.name if v.unit is not None else None)
