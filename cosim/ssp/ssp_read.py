"""SSP read: a :class:`cosim.ssp.system_model.SystemStructure` from a ``.ssp``, a folder, an ``.ssd``
or a lone ``.fmu``.

:func:`read_ssp` reads

* a ``.ssp`` archive (extracted safely to a temporary folder that lives as long as the process:
  :data:`cosim.files.tempdirs.TEMP`),
* a folder holding ``SystemStructure.ssd``, or
* an ``.ssd`` file,
* a lone ``.fmu`` (:mod:`cosim.ssp.lone_fmu`).

What is read (and written by :mod:`cosim.ssp.ssp_write`), the same way libcosim
(``libcosimpy.CosimExecution.from_ssp_file``) reads it:

* ``ssd:Component`` ``name`` and ``source`` (an FMU path relative to the .ssd's folder),
  ``ssd:Connectors`` (``kind`` and ``ssc:Real``/``Integer``/``Boolean``/``String`` with ``unit``),
* ``ssd:ParameterBindings``: inline ``ssd:ParameterValues/ssv:ParameterSet`` and ``.ssv`` files
  (``source``), with ``prefix``; system-level bindings name ``Component.variable``,
* the per-component step multiple as the OSP annotation ``osp:StepSizeHint value="seconds"``,
* this master's annotations (type ``org.wetclutch.cosim``): ``wc:Isolation process timeout``
  (:mod:`cosim.fmi.worker`) and ``wc:Solver tolerance`` (the relative tolerance given to the FMU in
  ``fmi2SetupExperiment``), each in an ``ssc:Annotation`` of its own, and ``wc:RunSettings`` on the
  DefaultExperiment (how the system is meant to be run: :mod:`cosim.run_settings`),
* ``ssd:Connection`` with an optional ``ssc:LinearTransformation factor offset``,
* ``ssd:DefaultExperiment startTime stopTime`` with the base step as
  ``osp:Algorithm/osp:FixedStepAlgorithm baseStepSize``.

FMPy's SSP reader (``fmpy.ssp.ssd``) reads archives only and no annotations, so this module parses
the XML itself with lxml, using FMPy's namespace table, its schemas (``validate``) and its ``.ssv``
reader.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

from ..errors import SystemStructureError, UnsafeInputError, UnsafeSystemFileError
from .lone_fmu import lone_fmu_system
from ..files.safety import parse_xml, refuse_special, safe_extract
from .ssd_values import check_inside, float_attr, read_experiment, read_isolation, read_solver, seconds_attr
from .ssp_names import NS, OSP_ANNOTATION, TYPES, WC_ANNOTATION, qname
from .system_model import IMPLEMENTATIONS, Component, Connection, Connector, ParameterValue, SystemStructure
from ..files.tempdirs import TEMP

__all__ = ["read_ssp", "UnsafeSystemFileError"]


def read_implementation(value: str | None, ssd, name: str) -> str | None:
    """A Component's ``implementation`` attribute (None if absent); SystemStructureError if it is
    none of :data:`IMPLEMENTATIONS`."""
    if value is None or value in IMPLEMENTATIONS:
        return value
    raise SystemStructureError(f"{ssd}: component '{name}': implementation {value!r} is not one of "
                               f"{', '.join(IMPLEMENTATIONS)}", name)

def _starts_like_zip(p: Path) -> bool:
    try:
        with open(p, "rb") as fh:
            return fh.read(2) == b"PK"
    except OSError:
        return False


def read_ssp(path: str | os.PathLike, *, validate: bool = False,
             allow_external_sources: bool = False) -> SystemStructure:
    """Read a system from a ``.ssp`` archive, a folder with ``SystemStructure.ssd``, an ``.ssd`` file,
    or a lone ``.fmu`` (:func:`cosim.ssp.lone_fmu.lone_fmu_system`: one component named after the file,
    no connections, no experiment times).

    ``validate``: also check the .ssd against the SSP 1.0 schema shipped with FMPy (problems are
    added to ``warnings``). Archives are extracted and XML files screened and parsed by
    :mod:`cosim.files.safety`; what it refuses raises :class:`UnsafeSystemFileError`, as does a path that
    is a FIFO, socket or device. Inside an ``.ssp`` archive, an FMU or ``.ssv`` source that resolves
    outside the extracted archive is refused unless ``allow_external_sources``.
    """
    try:
        return _read_ssp(path, validate, allow_external_sources)
    except UnsafeSystemFileError:
        raise
    except UnsafeInputError as e:
        raise UnsafeSystemFileError(e.message, e.component, e.variable, e.time) from None


def _read_ssp(path: str | os.PathLike, validate: bool, allow_external_sources: bool) -> SystemStructure:
    p = Path(path)
    refuse_special(p, "a system")
    if not p.exists() and p.suffix.lower() == ".fmu":     # a lone FMU an installed builder makes
        from ..fmu_builders import build_missing
        build_missing(p)
    if not p.exists():
        raise SystemStructureError(f"system file not found: {p}")
    if p.is_dir():
        ssd = p / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SystemStructureError(f"{p}: no SystemStructure.ssd in this folder")
        return _parse_ssd(ssd, p, validate, None)
    if p.suffix.lower() == ".fmu":
        return lone_fmu_system(p)
    zipped = zipfile.is_zipfile(p) or _starts_like_zip(p)
    if zipped and p.suffix.lower() == ".ssd":
        raise UnsafeInputError(f"{p}: a .ssd file is XML, but this one is a zip archive; refused (it would run the "
                               f"system inside it; an SSP archive is named .ssp)")
    if not (zipped or p.suffix.lower() == ".ssp"):
        return _parse_ssd(p, p, validate, None)
    tmp = Path(TEMP.mkdtemp("ssp"))
    try:
        safe_extract(p, tmp)
        ssd = tmp / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SystemStructureError(f"{p}: the archive has no SystemStructure.ssd")
        return _parse_ssd(ssd, p, validate, None if allow_external_sources else (p, tmp.resolve()))
    except BaseException:
        TEMP.remove(tmp)
        raise


def _parse_ssd(ssd: Path, path: Path, validate: bool, archive: tuple[Path, Path] | None) -> SystemStructure:
    """Parse ``ssd`` (read from ``path``); ``archive``: see :func:`cosim.ssp.ssd_values.check_inside`."""
    from lxml import etree
    from ..run_settings import read_run_settings
    try:
        root = parse_xml(ssd)
    except etree.XMLSyntaxError as e:
        raise SystemStructureError(f"{ssd}: not well-formed XML: {e}") from e
    if root.tag != qname("ssd", "SystemStructureDescription"):
        raise SystemStructureError(f"{ssd}: the root element is not ssd:SystemStructureDescription")
    base = ssd.parent.resolve()
    warnings: list[str] = []
    if validate:
        try:
            from fmpy.ssp.ssd import validate_tree
            validate_tree(root, "SystemStructureDescription.xsd")
        except Exception as e:
            warnings.append(f"schema: {e}")
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise SystemStructureError(f"{ssd}: no ssd:System element")
    system = SystemStructure(name=root.get("name") or sys_el.get("name") or "system",
                             description=sys_el.get("description"), base_dir=base,
                             source_file=Path(path).resolve(), warnings=warnings)
    for el in sys_el.findall("ssd:Elements/*", NS):
        tag = etree.QName(el).localname
        if tag == "System":
            raise SystemStructureError(f"{ssd}: nested ssd:System '{el.get('name')}' is not supported")
        if tag != "Component":
            warnings.append(f"element {tag} '{el.get('name')}' ignored")
            continue
        name = el.get("name")
        source = el.get("source")
        if not name or not source:
            raise SystemStructureError(f"{ssd}: a Component needs name and source")
        ctype = el.get("type")
        if ctype and ctype != "application/x-fmu-sharedlibrary":
            raise SystemStructureError(f"component '{name}': type {ctype} is not supported (FMUs only)", name)
        if system.has_component(name):
            raise SystemStructureError(f"{ssd}: component name '{name}' appears twice", name)
        comp = Component(name=name, source=source, base_dir=base,
                         implementation=read_implementation(el.get("implementation"), ssd, name))
        check_inside(archive, comp.path, f"component '{name}'", source, name)
        for c in el.findall("ssd:Connectors/ssd:Connector", NS):
            t, unit = None, None
            for child in c:
                ln = etree.QName(child).localname
                if ln in TYPES:
                    t, unit = ln, child.get("unit")
            comp.connectors.append(Connector(c.get("name"), c.get("kind"), t, unit))
        for b in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            _read_binding(b, base, comp.parameters, f"component '{name}'", warnings, archive)
        for ann in el.findall("ssd:Annotations/ssc:Annotation", NS):
            if ann.get("type") == OSP_ANNOTATION:
                hint = ann.find("osp:StepSizeHint", NS)
                if hint is not None:
                    comp.step_size_hint = seconds_attr(hint, "value", f"{ssd}: component '{name}' "
                                                        f"osp:StepSizeHint", positive=True)
            elif ann.get("type") == WC_ANNOTATION:
                read_isolation(ann, comp, ssd)
                read_solver(ann, comp, ssd)
        system.components.append(comp)
    # system-level bindings: names "Component.variable"
    for b in sys_el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        values: dict[str, ParameterValue] = {}
        _read_binding(b, base, values, f"system '{system.name}'", warnings, archive)
        origins = sorted({pv.origin for pv in values.values()})
        if origins:
            warnings.append(f"system-level parameter binding ({'; '.join(origins)}): libcosim ignores parameter "
                            f"bindings on the system; put them on the components")
        for key, pv in values.items():
            cname, _, var = key.partition(".")
            if not var or not system.has_component(cname):
                raise SystemStructureError(f"system parameter binding {pv.origin}: '{key}' does not name "
                                           f"COMPONENT.VARIABLE of a component of the system", cname or None, var)
            system.component(cname).parameters.setdefault(var, pv)
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        se, sc, ee, ec = (c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                          c.get("endConnector"))
        if not se or not ee:
            raise SystemStructureError(f"{ssd}: connection {se}.{sc} -> {ee}.{ec}: connections to the "
                                       f"system's own connectors are not supported")
        lt = c.find("ssc:LinearTransformation", NS)
        if lt is None:
            lt = c.find("ssd:LinearTransformation", NS)   # as FMPy's reader expects it
        factor = offset = None
        if lt is not None:
            factor = float_attr(lt, "factor", f"{ssd}: connection {se}.{sc} -> {ee}.{ec}")
            offset = float_attr(lt, "offset", f"{ssd}: connection {se}.{sc} -> {ee}.{ec}")
            factor = 1.0 if factor is None else factor
            offset = 0.0 if offset is None else offset
        for other in ("ssc:BooleanMappingTransformation", "ssc:IntegerMappingTransformation",
                      "ssc:EnumerationMappingTransformation"):
            if c.find(other, NS) is not None:
                raise SystemStructureError(f"connection {se}.{sc} -> {ee}.{ec}: {other} is not supported")
        system.connections.append(Connection(se, sc, ee, ec, factor, offset))
    read_experiment(root, sys_el, system, ssd)
    read_run_settings(root, system, ssd)
    return system


def _read_binding(b, base: Path, out: dict[str, ParameterValue], where: str, warnings: list[str],
                  archive: tuple[Path, Path] | None = None) -> None:
    from lxml import etree

    prefix = b.get("prefix") or ""
    sets = []
    src = b.get("source")
    if src:
        # a .ssv file: FMPy's reader (fmpy.ssp.ssd.read_ssv) serves here
        from fmpy.ssp.ssd import read_ssv
        f = (base / src) if not Path(src).is_absolute() else Path(src)
        check_inside(archive, f.resolve(), f"{where}: parameter file", src, None)
        refuse_special(f, f"a parameter file ({where})")
        if not f.is_file():
            raise SystemStructureError(f"{where}: parameter file {src} not found (looked in {base})")
        try:
            parse_xml(f)                # screened first: FMPy parses with a plain parser
        except etree.XMLSyntaxError as e:
            raise SystemStructureError(f"{where}: parameter file {src}: not well-formed XML: {e}") from e
        try:
            pset = read_ssv(str(f), validate=False)
        except Exception as e:
            raise SystemStructureError(f"{where}: cannot read the parameter set {src}: {e}") from e
        for p in pset.parameters:
            if p.type is None or p.type == "Binary":
                raise SystemStructureError(f"{where}: parameter '{p.name}' in {src}: type "
                                           f"{p.type or 'missing'} is not supported")
            out[prefix + p.name] = ParameterValue(p.value, p.type, p.unit, f"{where}, {src}")
    for ps in b.findall("ssd:ParameterValues/ssv:ParameterSet", NS):
        sets.append((ps, "inline ParameterSet" + (f" '{ps.get('name')}'" if ps.get("name") else "")))
    if b.find("ssd:ParameterMapping", NS) is not None:
        warnings.append(f"{where}: ssd:ParameterMapping is not supported and was ignored")
    for ps, origin in sets:
        for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
            name = p.get("name")
            for child in p:
                t = etree.QName(child).localname
                if t in TYPES:
                    if t == "Binary":
                        raise SystemStructureError(f"{where}: Binary parameter '{name}' is not supported")
                    out[prefix + name] = ParameterValue(child.get("value"), t, child.get("unit"),
                                                        f"{where}, {origin}")
                    break

