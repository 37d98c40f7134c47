"""The system model: components, connectors, connections, parameter bindings, experiment times.

A :class:`SystemStructure` is what the master runs. It is read from an SSP file with
:func:`cosim.ssp.ssp_read.read_ssp`, or assembled in Python (:meth:`SystemStructure.add_component`,
:meth:`~SystemStructure.connect`, :meth:`~SystemStructure.set_parameter`) and saved with
:meth:`SystemStructure.write_ssd` or :meth:`SystemStructure.write_ssp` (:mod:`cosim.ssp.ssp_write`).
It is checked against its FMUs by :func:`cosim.ssp.system_check.check_system`. All times in seconds.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from . import ssp_write
from ..errors import SystemStructureError

__all__ = ["SystemStructureError", "Connector", "ParameterValue", "Component", "Connection", "SystemStructure",
           "IMPLEMENTATIONS", "parse_endpoint", "python_parameter"]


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


#: the values of the SSP 1.0 Component attribute ``implementation`` (which FMI interface runs)
IMPLEMENTATIONS = ("ModelExchange", "CoSimulation", "any")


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
    implementation: str | None = None        # SSP: "ModelExchange", "CoSimulation" or "any" (None: not given)
    # ((source, base_dir), the resolved path): :attr:`path` is asked for dozens of times per run
    _resolved: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def path(self) -> Path:
        """The FMU file (resolved once per ``source`` and ``base_dir``: changing either resolves again)."""
        key = (self.source, self.base_dir)
        if self._resolved is None or self._resolved[0] != key:
            self._resolved = (key, self._resolve())
        return self._resolved[1]

    def _resolve(self) -> Path:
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


def python_parameter(value: Any) -> ParameterValue:
    """A Python value (bool, int, float, str) as a ParameterValue of the matching SSP type."""
    if isinstance(value, bool):
        return ParameterValue(value, "Boolean")
    if isinstance(value, int):
        return ParameterValue(value, "Integer")
    if isinstance(value, float):
        return ParameterValue(value, "Real")
    if isinstance(value, str):
        return ParameterValue(value, "String")
    raise SystemStructureError(f"cannot use {value!r} as a parameter value")


@dataclass
class SystemStructure:
    """A co-simulation system (see the module docstring); times [s]."""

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
            comp.parameters[k] = v if isinstance(v, ParameterValue) else python_parameter(v)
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
        self.component(c).parameters[v] = value if isinstance(value, ParameterValue) else python_parameter(value)

    def copy(self) -> "SystemStructure":
        return copy.deepcopy(self)

    # ---- writing (cosim.ssp.ssp_write, which takes any system and imports nothing of this module)
    def to_xml(self, base_dir: Path | None = None, descriptions: dict | None = None) -> bytes:
        """The SystemStructure.ssd text (:func:`cosim.ssp.ssp_write.system_to_xml`)."""
        return ssp_write.system_to_xml(self, base_dir, descriptions)

    def write_ssd(self, target: str | os.PathLike) -> Path:
        """Write ``SystemStructure.ssd`` (:func:`cosim.ssp.ssp_write.write_ssd`)."""
        return ssp_write.write_ssd(self, target)

    def write_ssp(self, target: str | os.PathLike) -> Path:
        """Write a ``.ssp`` archive (:func:`cosim.ssp.ssp_write.write_ssp`)."""
        return ssp_write.write_ssp(self, target)
