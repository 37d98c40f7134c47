"""System structure: components, connectors, connections, parameter bindings; SSP 1.0 read and write.

A :class:`SystemStructure` is what the master runs. It is read from

* a ``.ssp`` archive (extracted safely to a temporary folder that lives as long as the object),
* a folder holding ``SystemStructure.ssd``, or
* an ``.ssd`` file,

with :func:`read_ssp`, or assembled in Python and saved with :meth:`SystemStructure.write_ssd`
(or :meth:`SystemStructure.write_ssp` for an archive with the FMUs under ``resources/``).

What is read and written, the same way libcosim (``libcosimpy.CosimExecution.from_ssp_file``)
reads it:

* ``ssd:Component`` ``name`` and ``source`` (an FMU path relative to the .ssd's folder),
  ``ssd:Connectors`` (``kind`` and ``ssc:Real``/``Integer``/``Boolean``/``String`` with ``unit``),
* ``ssd:ParameterBindings``: inline ``ssd:ParameterValues/ssv:ParameterSet`` and ``.ssv`` files
  (``source``), with ``prefix``; system-level bindings name ``Component.variable``,
* the per-component step multiple as the OSP annotation ``osp:StepSizeHint value="seconds"``,
* this master's annotations (type ``org.wetclutch.cosim``): ``wc:Isolation process timeout``
  (:mod:`cosim.worker`) and ``wc:Solver tolerance`` (the relative tolerance given to the FMU in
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

import math
import os
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any, Iterable

from .safety import UnsafeInputError
from .slave import CosimError
from .tempdirs import TEMP

__all__ = ["SystemStructureError", "UnsafeSystemFileError", "Connector", "ParameterValue", "Component", "Connection",
           "SystemStructure", "read_ssp", "NS", "parse_endpoint"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "wc": "http://wetclutch.org/SSP/CosimAnnotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
#: the type of this master's own component annotations (``wc:Isolation``, ``wc:Solver``, one per
#: ssc:Annotation; libcosim ignores them)
WC_ANNOTATION = "org.wetclutch.cosim"
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


class SystemStructureError(CosimError):
    """The system description cannot be read or is inconsistent."""


@dataclass
class Connector:
    """A connector of a component: an FMU variable exposed to connections."""

    name: str
    kind: str                    # input, output, parameter, calculatedParameter, inout
    type: str | None = None      # Real, Integer, Boolean, String, Enumeration
    unit: str | None = None


@dataclass
class ParameterValue:
    """A parameter value from a binding (value as written: str, or a Python value)."""

    value: Any
    type: str = "Real"
    unit: str | None = None
    origin: str = ""             # where it came from (for messages)


@dataclass
class Component:
    """A component: an FMU instance with its connectors, parameters and step multiple."""

    name: str
    source: str                              # as written in the SSD (relative to base_dir) or absolute
    connectors: list[Connector] = field(default_factory=list)
    parameters: dict[str, ParameterValue] = field(default_factory=dict)
    step_size_hint: float | None = None      # seconds (osp:StepSizeHint)
    base_dir: Path | None = None
    isolate: bool | None = None              # run in its own worker process (wc:Isolation process)
    step_timeout: float | None = None        # seconds per FMI call when isolated (wc:Isolation timeout)
    tolerance: float | None = None           # relative solver tolerance for fmi2SetupExperiment (wc:Solver)

    @property
    def path(self) -> Path:
        """The FMU file."""
        p = Path(self.source)
        if self.source.startswith("file:"):
            from urllib.parse import urlparse, unquote
            p = Path(unquote(urlparse(self.source).path))
        if not p.is_absolute() and self.base_dir is not None:
            p = self.base_dir / p
        return p.resolve()

    def connector(self, name: str) -> Connector | None:
        for c in self.connectors:
            if c.name == name:
                return c
        return None


@dataclass
class Connection:
    """A connection ``start_element.start_connector -> end_element.end_connector``.

    ``factor``/``offset`` are the SSP ``ssc:LinearTransformation`` (None: the file gives none).
    """

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float | None = None
    offset: float | None = None

    @property
    def has_transformation(self) -> bool:
        return self.factor is not None or self.offset is not None

    @property
    def start(self) -> str:
        return f"{self.start_element}.{self.start_connector}"

    @property
    def end(self) -> str:
        return f"{self.end_element}.{self.end_connector}"

    def __str__(self) -> str:
        t = f" [factor={self.factor}, offset={self.offset}]" if self.has_transformation else ""
        return f"{self.start} -> {self.end}{t}"


def parse_endpoint(text: str) -> tuple[str, str]:
    """``"Component.variable"`` -> ``("Component", "variable")`` (the variable may contain dots)."""
    comp, sep, var = text.partition(".")
    if not sep or not comp or not var:
        raise SystemStructureError(f"{text!r} is not of the form COMPONENT.VARIABLE")
    return comp, var


def _safe_extract(archive: Path, target: Path) -> None:
    """Extract a zip archive by the checked extraction of :mod:`cosim.safety` (absolute paths, '..',
    links, duplicates and oversized or corrupt archives are refused with UnsafeInputError)."""
    from .safety import safe_extract
    safe_extract(archive, target)


@dataclass
class SystemStructure:
    """A co-simulation system (see the module docstring)."""

    name: str = "system"
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    start_time: float | None = None
    stop_time: float | None = None
    base_step: float | None = None
    description: str | None = None
    base_dir: Path | None = None          # folder of the .ssd (sources are relative to it)
    source_file: Path | None = None       # the file it was read from
    warnings: list[str] = field(default_factory=list)
    run_settings: dict[str, Any] = field(default_factory=dict)   # wc:RunSettings (cosim.run_settings)

    # ---- assembling in Python
    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise SystemStructureError(f"no component named '{name}' (components: "
                                   f"{', '.join(c.name for c in self.components) or 'none'})", name)

    def has_component(self, name: str) -> bool:
        return any(c.name == name for c in self.components)

    def add_component(self, name: str, source: str | os.PathLike, parameters: dict[str, Any] | None = None,
                      step_size_hint: float | None = None, connectors: Iterable[Connector] = ()) -> Component:
        """Add an FMU instance; ``parameters``: ``{variable: value}`` (value or ParameterValue)."""
        if self.has_component(name):
            raise SystemStructureError(f"component '{name}' exists already", name)
        if "." in name:
            raise SystemStructureError(f"component name '{name}' must not contain '.'", name)
        comp = Component(name, str(source), list(connectors), {}, step_size_hint, self.base_dir)
        for k, v in (parameters or {}).items():
            comp.parameters[k] = v if isinstance(v, ParameterValue) else _python_parameter(v)
        self.components.append(comp)
        return comp

    def connect(self, start: str, end: str, factor: float | None = None, offset: float | None = None) -> Connection:
        """Connect ``"A.y"`` to ``"B.u"``, optionally with a linear transformation."""
        a, ac = parse_endpoint(start)
        b, bc = parse_endpoint(end)
        con = Connection(a, ac, b, bc, factor, offset)
        self.connections.append(con)
        return con

    def set_parameter(self, target: str, value: Any) -> None:
        """Set ``"Component.variable"`` to ``value`` (overrides a binding)."""
        c, v = parse_endpoint(target)
        self.component(c).parameters[v] = value if isinstance(value, ParameterValue) else _python_parameter(value)

    def copy(self) -> "SystemStructure":
        import copy
        return copy.deepcopy(self)

    # ---- writing
    def to_xml(self, base_dir: Path | None = None, descriptions: dict | None = None) -> bytes:
        """The SystemStructure.ssd text; sources are written relative to ``base_dir`` where possible."""
        from lxml import etree
        from .run_settings import write_run_settings
        root = etree.Element(f"{{{NS['ssd']}}}SystemStructureDescription",
                             nsmap={k: NS[k] for k in ("ssd", "ssc", "ssv", "osp")},
                             attrib={"version": "1.0", "name": self.name})
        system = etree.SubElement(root, f"{{{NS['ssd']}}}System", name=self.name)
        if self.description is not None:
            system.set("description", self.description)
        elements = etree.SubElement(system, f"{{{NS['ssd']}}}Elements")
        used = self._used_connectors()
        for comp in self.components:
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
            connectors = {c.name: c for c in comp.connectors}
            desc = (descriptions or {}).get(comp.name)
            for var in used.get(comp.name, []):
                if var not in connectors:
                    connectors[var] = _connector_from_description(desc, var)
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
                    te = etree.SubElement(pe, f"{{{NS['ssv']}}}{pv.type}", value=_literal(pv.value, pv.type))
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
        if self.connections:
            conns = etree.SubElement(system, f"{{{NS['ssd']}}}Connections")
            for con in self.connections:
                cel = etree.SubElement(conns, f"{{{NS['ssd']}}}Connection", startElement=con.start_element,
                                       startConnector=con.start_connector, endElement=con.end_element,
                                       endConnector=con.end_connector)
                if con.has_transformation:
                    etree.SubElement(cel, f"{{{NS['ssc']}}}LinearTransformation",
                                     factor=repr(float(1.0 if con.factor is None else con.factor)),
                                     offset=repr(float(0.0 if con.offset is None else con.offset)))
        if any(v is not None for v in (self.start_time, self.stop_time, self.base_step)) or self.run_settings:
            de = etree.SubElement(root, f"{{{NS['ssd']}}}DefaultExperiment")
            if self.start_time is not None:
                de.set("startTime", repr(float(self.start_time)))
            if self.stop_time is not None:
                de.set("stopTime", repr(float(self.stop_time)))
            if self.base_step is not None:
                anns = etree.SubElement(de, f"{{{NS['ssd']}}}Annotations")
                ann = etree.SubElement(anns, f"{{{NS['ssc']}}}Annotation", type=OSP_ANNOTATION)
                alg = etree.SubElement(ann, f"{{{NS['osp']}}}Algorithm")
                etree.SubElement(alg, f"{{{NS['osp']}}}FixedStepAlgorithm", baseStepSize=repr(float(self.base_step)))
            write_run_settings(de, self.run_settings)
        return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")

    def _used_connectors(self) -> dict[str, list[str]]:
        used: dict[str, list[str]] = {}
        for con in self.connections:
            for e, c in ((con.start_element, con.start_connector), (con.end_element, con.end_connector)):
                lst = used.setdefault(e, [])
                if c not in lst:
                    lst.append(c)
        return used

    def _descriptions(self) -> dict:
        from .slave import describe_fmu
        out = {}
        for c in self.components:
            try:
                out[c.name] = describe_fmu(c.path)
            except CosimError:
                pass
        return out

    def write_ssd(self, target: str | os.PathLike) -> Path:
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
        target.write_bytes(self.to_xml(target.parent.resolve(), self._descriptions()))
        return target

    def write_ssp(self, target: str | os.PathLike) -> Path:
        """Write a ``.ssp`` archive: SystemStructure.ssd with the FMUs under ``resources/``."""
        target = Path(target)
        tmp = Path(TEMP.mkdtemp("write_ssp"))
        try:
            copy = self.copy()
            (tmp / "resources").mkdir()
            names: dict[Path, str] = {}
            for comp in copy.components:
                src = comp.path
                if src not in names:
                    name = src.name
                    while name in names.values():
                        name = f"{len(names)}_{src.name}"
                    names[src] = name
                    shutil.copy2(src, tmp / "resources" / name)
                comp.source = f"resources/{names[src]}"
                comp.base_dir = tmp
            (tmp / "SystemStructure.ssd").write_bytes(copy.to_xml(None, self._descriptions()))
            target.parent.mkdir(parents=True, exist_ok=True)
            with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.write(tmp / "SystemStructure.ssd", "SystemStructure.ssd")
                for name in names.values():
                    zf.write(tmp / "resources" / name, f"resources/{name}")
        finally:
            TEMP.remove(tmp)
        return target


def _literal(value: Any, type_: str) -> str:
    if type_ == "Boolean":
        if isinstance(value, str):
            return "true" if value.strip().lower() in ("true", "1") else "false"
        return "true" if value else "false"
    if type_ == "Real" and not isinstance(value, str):
        return repr(float(value))
    return str(value)


def _python_parameter(value: Any) -> ParameterValue:
    if isinstance(value, bool):
        return ParameterValue(value, "Boolean")
    if isinstance(value, int):
        return ParameterValue(value, "Integer")
    if isinstance(value, float):
        return ParameterValue(value, "Real")
    if isinstance(value, str):
        return ParameterValue(value, "String")
    raise SystemStructureError(f"cannot use {value!r} as a parameter value")


def _connector_from_description(desc, var: str) -> Connector:
    if desc is None or var not in desc.variables:
        return Connector(var, "input")
    v = desc.variables[var]
    kind = v.causality if v.causality in ("input", "output", "parameter", "calculatedParameter") else "output"
    return Connector(var, kind, v.type, v.unit.name if v.unit is not None else None)


# ---- reading -----------------------------------------------------------------------------------------

def _q(ns: str, tag: str) -> str:
    return f"{{{NS[ns]}}}{tag}"


def _starts_like_zip(p: Path) -> bool:
    try:
        with open(p, "rb") as fh:
            return fh.read(2) == b"PK"
    except OSError:
        return False


class UnsafeSystemFileError(SystemStructureError, UnsafeInputError):
    """A system file or archive refused by :mod:`cosim.safety` (a SystemStructureError and an
    UnsafeInputError)."""


def read_ssp(path: str | os.PathLike, *, validate: bool = False,
             allow_external_sources: bool = False) -> SystemStructure:
    """Read a system from a ``.ssp`` archive, a folder with ``SystemStructure.ssd``, an ``.ssd`` file,
    or a lone ``.fmu`` (:func:`cosim.lone_fmu.lone_fmu_system`: one component named after the file,
    no connections, no experiment times).

    ``validate``: also check the .ssd against the SSP 1.0 schema shipped with FMPy (problems are
    added to ``warnings``). Archives are extracted and XML files screened and parsed by
    :mod:`cosim.safety`; what it refuses raises :class:`UnsafeSystemFileError`, as does a path that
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
    from .safety import refuse_special

    p = Path(path)
    refuse_special(p, "a system")
    if not p.exists():
        raise SystemStructureError(f"system file not found: {p}")
    if p.is_dir():
        ssd = p / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SystemStructureError(f"{p}: no SystemStructure.ssd in this folder")
        return _parse_ssd(ssd, p, validate, None)
    if p.suffix.lower() == ".fmu":
        from .lone_fmu import lone_fmu_system
        return lone_fmu_system(p)
    if not (zipfile.is_zipfile(p) or p.suffix.lower() == ".ssp" or _starts_like_zip(p)):
        return _parse_ssd(p, p, validate, None)
    tmp = Path(TEMP.mkdtemp("ssp"))
    try:
        _safe_extract(p, tmp)
        ssd = tmp / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SystemStructureError(f"{p}: the archive has no SystemStructure.ssd")
        return _parse_ssd(ssd, p, validate, None if allow_external_sources else (p, tmp.resolve()))
    except BaseException:
        TEMP.remove(tmp)
        raise


def _parse_ssd(ssd: Path, path: Path, validate: bool, archive: tuple[Path, Path] | None) -> SystemStructure:
    """Parse ``ssd`` (read from ``path``); ``archive``: see :func:`cosim.ssd_values.check_inside`."""
    from lxml import etree
    from .safety import parse_xml
    from .ssd_values import check_inside, float_attr, read_experiment, read_isolation, read_solver, seconds_attr
    from .run_settings import read_run_settings
    try:
        root = parse_xml(ssd)
    except etree.XMLSyntaxError as e:
        raise SystemStructureError(f"{ssd}: not well-formed XML: {e}") from e
    if root.tag != _q("ssd", "SystemStructureDescription"):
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
        comp = Component(name=name, source=source, base_dir=base)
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
        from .safety import refuse_special
        from .ssd_values import check_inside
        check_inside(archive, f.resolve(), f"{where}: parameter file", src, None)
        refuse_special(f, f"a parameter file ({where})")
        if not f.is_file():
            raise SystemStructureError(f"{where}: parameter file {src} not found (looked in {base})")
        from .safety import parse_xml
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


# ---- checks before a run ---------------------------------------------------------------------------------

@dataclass
class Problem:
    """One finding of :func:`check_system`, naming what it concerns."""

    message: str
    component: str | None = None
    variable: str | None = None

    def __str__(self) -> str:
        return self.message


@dataclass
class Link:
    """A checked connection from an output to an input, with the transformation the master applies."""

    connection: Connection
    src_component: str
    src: Any                     # slave.Variable
    dst_component: str
    dst: Any                     # slave.Variable
    factor: float = 1.0
    offset: float = 0.0
    origin: str | None = None    # "ssp" (the file's LinearTransformation), "units" (declared units) or None

    @property
    def kind(self) -> str:
        return self.src.kind

    @property
    def name(self) -> str:
        return f"{self.src_component}.{self.src.name} -> {self.dst_component}.{self.dst.name}"


@dataclass
class Suggestion:
    """A unit mismatch without a transformation in the file, and the transformation that fixes it."""

    connection: Connection
    src_unit: str
    dst_unit: str
    factor: float
    offset: float

    @property
    def xml(self) -> str:
        return f'<ssc:LinearTransformation factor="{self.factor!r}" offset="{self.offset!r}"/>'

    def __str__(self) -> str:
        return (f"{self.connection.start} [{self.src_unit}] -> {self.connection.end} [{self.dst_unit}]: "
                f"add {self.xml} to this ssd:Connection")


@dataclass
class SystemCheck:
    """The result of :func:`check_system`: problems, notes and the resolved plan of a run."""

    system: SystemStructure
    descriptions: dict[str, Any] = field(default_factory=dict)
    links: list[Link] = field(default_factory=list)
    parameters: dict[str, list[tuple[Any, Any]]] = field(default_factory=dict)   # comp -> [(Variable, value)]
    step_multiples: dict[str, int] = field(default_factory=dict)
    base_step: float | None = None
    errors: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    notes: list[Problem] = field(default_factory=list)
    suggestions: list[Suggestion] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    def raise_if_errors(self) -> None:
        if self.errors:
            first = self.errors[0]
            text = "; ".join(str(e) for e in self.errors) if len(self.errors) <= 3 else \
                "\n  " + "\n  ".join(str(e) for e in self.errors)
            raise SystemStructureError(f"system '{self.system.name}' is not valid: {text}",
                                       first.component, first.variable)

    def fixed_system(self) -> SystemStructure:
        """A copy of the system with every declared-unit conversion written as an explicit
        ``ssc:LinearTransformation`` (so that libcosim, which does not convert units, means the same)."""
        fixed = self.system.copy()
        index = {id(c): i for i, c in enumerate(self.system.connections)}
        for link in self.links:
            if link.origin == "units":
                i = index.get(id(link.connection))
                if i is not None:
                    fixed.connections[i].factor = link.factor
                    fixed.connections[i].offset = link.offset
        return fixed


def _close(name: str, names: Iterable[str]) -> str:
    import difflib
    m = difflib.get_close_matches(name, list(names), n=3)
    return f" (did you mean {', '.join(repr(x) for x in m)}?)" if m else ""


def parse_value(text: Any, var) -> Any:
    """A parameter value (string from a file or the command line, or a Python value) for ``var``."""
    t = var.type
    if not isinstance(text, str):
        if t == "Real":
            return float(text)
        if t in ("Integer", "Enumeration"):
            if isinstance(text, float) and not text.is_integer():
                raise ValueError(f"{text!r} is not an integer")
            return int(text)
        if t == "Boolean":
            return bool(text)
        return str(text)
    s = text.strip()
    if t == "Real":
        return float(s)
    if t in ("Integer", "Enumeration"):
        f = float(s)
        if not f.is_integer():
            raise ValueError(f"{text!r} is not an integer")
        return int(f)
    if t == "Boolean":
        if s.lower() in ("true", "1"):
            return True
        if s.lower() in ("false", "0"):
            return False
        raise ValueError(f"{text!r} is not a Boolean (true/false/1/0)")
    return text


#: the largest step multiple (base steps per step of a component)
MAX_STEP_MULTIPLE = 2 ** 31 - 1


def step_multiple(hint: float | None, base_step: float) -> int:
    """The step multiple of a component: its ``osp:StepSizeHint`` in base steps (at least 1)."""
    if hint is None or hint <= 0:
        return 1
    ratio = hint / base_step
    if not ratio <= MAX_STEP_MULTIPLE:
        raise ValueError(f"the step size hint {hint!r} s is more than {MAX_STEP_MULTIPLE} base steps of "
                         f"{base_step!r} s")
    return max(1, int(math.floor(ratio + 1e-6)))


def check_system(system: SystemStructure, overrides: dict[str, Any] | None = None,
                 base_step: float | None = None) -> SystemCheck:
    """Check everything that can be checked before a run (ARCHITECTURE.md, The master).

    * every component's FMU exists and is an FMI 2.0 Co-Simulation FMU;
    * every connection's endpoints exist, one is an output and the other an input, the types match,
      no input is connected twice; the units: a ``ssc:LinearTransformation`` in the file is applied
      as given; without one, declared units that differ but are convertible are converted by their
      factor and offset (a note, and a :class:`Suggestion` with the transformation); never both;
      incompatible dimensions are an error naming both ends;
    * every parameter binding (and ``overrides``: ``{"Component.variable": value}``) names a
      settable variable of the FMU and has a value of its type;
    * step size hints against the base step.
    """
    from .slave import CosimError as _CE, describe_fmu
    from .units import IncompatibleUnitsError, conversion

    rep = SystemCheck(system)
    rep.base_step = base_step if base_step is not None else system.base_step
    descs = rep.descriptions
    for w in system.warnings:
        rep.warnings.append(Problem(w))
    for comp in system.components:
        try:
            descs[comp.name] = describe_fmu(comp.path)
        except _CE as e:
            rep.errors.append(Problem(f"component '{comp.name}': {e}", comp.name))
    # ---- connectors declared in the file against the FMU
    for comp in system.components:
        d = descs.get(comp.name)
        if d is None:
            continue
        for c in comp.connectors:
            v = d.variables.get(c.name)
            if v is None:
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is not a variable of "
                                          f"its FMU {comp.path.name}{_close(c.name, d.variables)}",
                                          comp.name, c.name))
                continue
            if c.kind and c.kind != v.causality and not (c.kind == "inout"):
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is declared kind "
                                          f"'{c.kind}' but the FMU variable has causality '{v.causality}'",
                                          comp.name, c.name))
            if c.type and c.type != v.type and not {c.type, v.type} <= {"Integer", "Enumeration"}:
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is declared "
                                          f"{c.type} but the FMU variable is {v.type}", comp.name, c.name))
            if c.unit and v.unit is not None and c.unit != v.unit.name:
                rep.warnings.append(Problem(f"component '{comp.name}': connector '{c.name}' declares unit "
                                            f"'{c.unit}' but the FMU declares '{v.unit.name}'; the FMU's unit "
                                            f"is used", comp.name, c.name))
    # ---- connections
    fed: dict[tuple[str, str], str] = {}
    for con in system.connections:
        ends = []
        bad = False
        for el, cn in ((con.start_element, con.start_connector), (con.end_element, con.end_connector)):
            if not system.has_component(el):
                rep.errors.append(Problem(f"connection {con.start} -> {con.end}: no component named '{el}'"
                                          f"{_close(el, [c.name for c in system.components])}", el, cn))
                bad = True
                continue
            d = descs.get(el)
            if d is None:
                bad = True
                continue
            v = d.variables.get(cn)
            if v is None:
                rep.errors.append(Problem(f"connection {con.start} -> {con.end}: component '{el}' has no "
                                          f"variable '{cn}'{_close(cn, d.variables)}", el, cn))
                bad = True
                continue
            ends.append((el, v))
        if bad:
            continue
        (a, va), (b, vb) = ends
        if va.causality == "input" and vb.causality == "output":
            rep.warnings.append(Problem(f"connection {con.start} -> {con.end} runs from an input to an "
                                        f"output; taken as {con.end} -> {con.start}", a, va.name))
            (a, va), (b, vb) = (b, vb), (a, va)
        if va.causality != "output" or vb.causality != "input":
            rep.errors.append(Problem(
                f"connection {con.start} -> {con.end}: must connect an output to an input, but "
                f"{a}.{va.name} is {va.causality} and {b}.{vb.name} is {vb.causality}", b, vb.name))
            continue
        if va.kind != vb.kind or va.kind == "String":
            what = "String connections are not supported" if va.kind == vb.kind else \
                f"type mismatch: {a}.{va.name} is {va.type}, {b}.{vb.name} is {vb.type}"
            rep.errors.append(Problem(f"connection {con.start} -> {con.end}: {what}", b, vb.name))
            continue
        key = (b, vb.name)
        if key in fed:
            rep.errors.append(Problem(f"input {b}.{vb.name} is connected twice (from {fed[key]} and "
                                      f"{a}.{va.name})", b, vb.name))
            continue
        fed[key] = f"{a}.{va.name}"
        link = Link(con, a, va, b, vb)
        if va.kind != "Real":
            if con.has_transformation:
                rep.errors.append(Problem(f"connection {con.start} -> {con.end}: a LinearTransformation "
                                          f"needs Real variables ({va.type})", b, vb.name))
                continue
            rep.links.append(link)
            continue
        ua, ub = va.unit, vb.unit
        needed = None
        unit_error = None
        if ua is not None and ub is not None:
            try:
                needed = conversion(ua, ub)
            except IncompatibleUnitsError as e:
                unit_error = e
        if con.has_transformation:
            link.factor = 1.0 if con.factor is None else con.factor
            link.offset = 0.0 if con.offset is None else con.offset
            link.origin = "ssp"
            if unit_error is not None:
                rep.warnings.append(Problem(f"connection {con.start} [{ua.name}] -> {con.end} [{ub.name}]: "
                                            f"units of different dimension ({unit_error}); the file's "
                                            f"LinearTransformation factor={link.factor!r} offset={link.offset!r} "
                                            f"is applied as given", b, vb.name))
            elif needed is not None and not (math.isclose(needed[0], link.factor, rel_tol=1e-9)
                                             and math.isclose(needed[1], link.offset, rel_tol=1e-9, abs_tol=1e-12)):
                rep.notes.append(Problem(f"connection {con.start} [{ua.name}] -> {con.end} [{ub.name}]: the "
                                         f"file's LinearTransformation (factor={link.factor!r}, "
                                         f"offset={link.offset!r}) is applied as given; the declared units "
                                         f"alone would give factor={needed[0]!r}, offset={needed[1]!r}", b, vb.name))
        elif unit_error is not None:
            rep.errors.append(Problem(f"connection {con.start} [{ua.name}] -> {con.end} [{ub.name}]: "
                                      f"incompatible units: {unit_error}", b, vb.name))
            continue
        elif needed is not None:
            link.factor, link.offset = needed
            link.origin = "units"
            rep.notes.append(Problem(f"converting {con.start} [{ua.name}] -> {con.end} [{ub.name}] by "
                                     f"factor={needed[0]!r}, offset={needed[1]!r} (declared units; the file "
                                     f"gives no LinearTransformation)", b, vb.name))
            rep.suggestions.append(Suggestion(con, ua.name, ub.name, needed[0], needed[1]))
        rep.links.append(link)
    # ---- parameters
    merged: dict[str, dict[str, ParameterValue]] = {c.name: dict(c.parameters) for c in system.components}
    for key, value in (overrides or {}).items():
        try:
            cname, var = parse_endpoint(key)
        except SystemStructureError as e:
            rep.errors.append(Problem(f"parameter {key}: {e}"))
            continue
        if cname not in merged:
            rep.errors.append(Problem(f"parameter {key}: no component named '{cname}'"
                                      f"{_close(cname, merged)}", cname, var))
            continue
        merged[cname][var] = value if isinstance(value, ParameterValue) else \
            ParameterValue(value, None, None, "command line")
    for comp in system.components:
        d = descs.get(comp.name)
        if d is None:
            continue
        lst = rep.parameters.setdefault(comp.name, [])
        for pname, pv in merged[comp.name].items():
            origin = f" ({pv.origin})" if pv.origin else ""
            v = d.variables.get(pname)
            if v is None:
                rep.errors.append(Problem(f"component '{comp.name}': parameter binding{origin} names variable "
                                          f"'{pname}' which its FMU {comp.path.name} does not have"
                                          f"{_close(pname, d.variables)}", comp.name, pname))
                continue
            if not v.settable_before_init:
                rep.errors.append(Problem(f"component '{comp.name}': variable '{pname}'{origin} cannot be set "
                                          f"(causality {v.causality}, variability {v.variability}, initial "
                                          f"{v.initial})", comp.name, pname))
                continue
            if pv.type and pv.type != v.type and not {pv.type, v.type} <= {"Integer", "Enumeration"}:
                if not (pv.type == "Real" and v.type in ("Integer", "Enumeration")):
                    rep.errors.append(Problem(f"component '{comp.name}': parameter '{pname}'{origin} is given "
                                              f"as {pv.type} but the FMU variable is {v.type}", comp.name, pname))
                    continue
            try:
                value = parse_value(pv.value, v)
            except (TypeError, ValueError) as e:
                rep.errors.append(Problem(f"component '{comp.name}': parameter '{pname}'{origin}: {e}",
                                          comp.name, pname))
                continue
            if v.type == "Real" and pv.unit and v.unit is not None and pv.unit != v.unit.name:
                from .units import UnitError, parse_unit
                try:
                    src_unit = d.units.get(pv.unit) or parse_unit(pv.unit)
                    conv = conversion(src_unit, v.unit)
                except UnitError as e:
                    rep.errors.append(Problem(f"component '{comp.name}': parameter '{pname}'{origin} in "
                                              f"'{pv.unit}' cannot be converted to '{v.unit.name}': {e}",
                                              comp.name, pname))
                    continue
                if conv is not None:
                    value = conv[0] * value + conv[1]
                    rep.notes.append(Problem(f"component '{comp.name}': parameter '{pname}' converted from "
                                             f"{pv.unit} to {v.unit.name}", comp.name, pname))
            lst.append((v, value))
    # ---- step multiples
    if rep.base_step is not None:
        if not rep.base_step > 0:
            rep.errors.append(Problem(f"the base step must be positive, got {rep.base_step!r}"))
        else:
            for comp in system.components:
                try:
                    m = step_multiple(comp.step_size_hint, rep.base_step)
                except ValueError as e:
                    rep.errors.append(Problem(f"component '{comp.name}': {e}", comp.name))
                    continue
                rep.step_multiples[comp.name] = m
                if comp.step_size_hint is not None and not math.isclose(m * rep.base_step, comp.step_size_hint,
                                                                        rel_tol=1e-6):
                    rep.warnings.append(Problem(f"component '{comp.name}': step size hint "
                                                f"{comp.step_size_hint!r} s is not a multiple of the base step "
                                                f"{rep.base_step!r} s; it steps every {m} base steps",
                                                comp.name))
    return rep
