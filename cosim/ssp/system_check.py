"""Checks before a run: a :class:`cosim.ssp.system_model.SystemStructure` against its FMUs.

:func:`check_system` gives a :class:`SystemCheck`: the errors, warnings and notes (each a
:class:`Problem` naming component and variable), the checked connections (:class:`Link`, with the
transformation the master applies), the parameter values resolved to the FMUs' types and units,
the step multiples, and the unit fixes the file could carry (:class:`Suggestion`).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Iterable

from ..errors import CosimError, SystemStructureError
from ..fmu_builders import build_missing
from ..fmi.fmu_description import describe_fmu
from ..files.safety import check_extraction_budget
from .array_bindings import WholeArray, bindings, parse_elements, unfed_inputs
from .system_model import Connection, ParameterValue, SystemStructure, parse_endpoint
from .type_rules import connection_notes, finite_float, parse_typed
from ..fmi.units import IncompatibleUnitsError, UnitError, conversion, parse_unit

__all__ = ["Problem", "Link", "Suggestion", "SystemCheck", "check_system", "check_run", "parse_value",
           "step_multiple", "MAX_STEP_MULTIPLE", "close_matches"]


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
    # comp -> [(Variable, value)]; an FMI 3.0 array bound whole: (its element 0, WholeArray)
    parameters: dict[str, list[tuple[Any, Any]]] = field(default_factory=dict)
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


def close_matches(name: str, names: Iterable[str]) -> str:
    """`` (did you mean 'a', 'b'?)`` for the names close to ``name``, else ``""`` (for messages)."""
    browse = getattr(names, "browse_names", None)        # FMI 3.0 arrays: not every element
    m = difflib.get_close_matches(name, browse() if browse else list(names), n=3)
    return f" (did you mean {', '.join(repr(x) for x in m)}?)" if m else ""


def parse_value(text: Any, var) -> Any:
    """A parameter value (string from a file or the command line, or a Python value) for ``var``."""
    t = var.type
    if t not in ("Real", "Boolean", "String"):     # FMI 3.0 types, FMI 2.0 Integer and Enumeration (Int32)
        return parse_typed(text, t)
    if t == "Real":
        return finite_float(text, t)
    if t == "String":                 # FMI strings are UTF-8: a command-line byte that is not stays a surrogate
        text = str(text)
        try:
            text.encode("utf-8")
        except UnicodeEncodeError as e:
            raise ValueError(f"{text!r} is not UTF-8 text (character {e.start + 1})") from None
        return text
    if not isinstance(text, str):
        if t == "Boolean":
            return bool(text)
        return str(text)
    s = text.strip()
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

    * every component's FMU exists (a missing one is first asked of the installed builders,
      :mod:`cosim.fmu_builders`) and is an FMI 2.0 Co-Simulation or Model Exchange FMU;
    * every connection's endpoints exist, one is an output and the other an input, the types match,
      no input is connected twice; the units: a ``ssc:LinearTransformation`` in the file is applied
      as given; without one, declared units that differ but are convertible are converted by their
      factor and offset (a note, and a :class:`Suggestion` with the transformation); never both;
      incompatible dimensions are an error naming both ends;
    * every parameter binding (and ``overrides``: ``{"Component.variable": value}``) names a
      settable variable of the FMU and has a value of its type;
    * step size hints against the base step.
    """
    rep = SystemCheck(system)
    rep.base_step = base_step if base_step is not None else system.base_step
    descs = rep.descriptions
    for w in system.warnings:
        rep.warnings.append(Problem(w))
    for comp in system.components:
        try:
            if not comp.path.exists():      # an installed builder may make it (cosim.fmu_builders)
                build_missing(comp.path)
            descs[comp.name] = describe_fmu(comp.path)
        except CosimError as e:
            rep.errors.append(Problem(f"component '{comp.name}': {e}", comp.name))
            continue
        for w in descs[comp.name].warnings:
            rep.warnings.append(Problem(f"component '{comp.name}': {comp.path.name}: {w}", comp.name))
    if not rep.errors:
        try:
            ssp = [(None, system.source_file)] if system.source_file is not None else []
            check_extraction_budget(ssp + [(c.name, c.path) for c in system.components])
        except CosimError as e:
            rep.errors.append(Problem(f"system '{system.name}': {e}", e.component))
    check_fmi3_components(system, rep)
    check_connectors(system, rep)
    check_connections(system, rep)
    check_parameters(system, rep, overrides)
    check_step_multiples(system, rep)
    check_sampling(system, rep)
    return rep


def check_run(system: SystemStructure, overrides: dict[str, Any] | None = None, *, start: float | None = None,
              stop: float | None = None, step: float | None = None, given_by: str = "caller"):
    """Everything a run refuses for the system's own reasons, found before anything is
    instantiated; ``cosim validate`` and :meth:`cosim.execution.Execution.prepare` both call it.

    :func:`check_system` at the base step the run takes (``step``, else the system's, else the
    FMUs' DefaultExperiment: :func:`cosim.experiment.resolve_experiment`), so that the step
    multiples and the sample periods of the FMUs are checked against it; a base step and a stop
    time after the start must be found; an input that nothing feeds (no connection, no parameter
    binding or override) is a warning naming it. Returns ``(SystemCheck, Experiment)``; the
    errors are in the SystemCheck (:meth:`SystemCheck.raise_if_errors`)."""
    from ..experiment import resolve_experiment
    rep = check_system(system, overrides, base_step=step)
    try:
        exp = resolve_experiment(system, rep.descriptions, start=start, stop=stop, step=step, given_by=given_by)
    except SystemStructureError as e:           # a time in the file that is not a finite number
        rep.errors.append(Problem(str(e)))
        return rep, None
    if exp.step is None:
        rep.errors.append(Problem("no base step: give a step size (--step-size), osp:FixedStepAlgorithm "
                                  "baseStepSize in the system's DefaultExperiment, or an FMU with a "
                                  "DefaultExperiment stepSize"))
    elif exp.step != rep.base_step:
        rep = check_system(system, overrides, base_step=exp.step)
    if exp.stop is None:
        rep.errors.append(Problem("no stop time: give one (--stop-time), DefaultExperiment stopTime in the "
                                  "system, or an FMU with a DefaultExperiment stopTime"))
    elif not exp.stop > exp.start:
        rep.errors.append(Problem(f"the stop time {exp.stop!r} s ({exp.origins['stop']}) must be after the start "
                                  f"time {exp.start!r} s ({exp.origins['start']})"))
    check_sampling_start(system, rep, exp.start)
    check_unconnected_inputs(system, rep, overrides)
    return rep, exp


def check_unconnected_inputs(system: SystemStructure, rep: SystemCheck, overrides: dict[str, Any] | None) -> None:
    """One warning naming the inputs that nothing feeds (no connection, no parameter binding in the
    file, no override): they keep their start values for the whole run."""
    fed: dict[str, set[str]] = {c.name: set(c.parameters) for c in system.components}
    for c in system.connections:
        fed.setdefault(c.end_element, set()).add(c.end_connector)
        fed.setdefault(c.start_element, set()).add(c.start_connector)
    for key in overrides or {}:
        comp, _, var = str(key).partition(".")
        fed.setdefault(comp, set()).add(var)
    left, count = [], 0                  # the first 12 (component, Variable), how many in all
    for comp in system.components:
        d = rep.descriptions.get(comp.name)
        if d is not None:
            some, n = unfed_inputs(comp.name, d, fed[comp.name])
            left += [(comp.name, v) for v in some]
            count += n
    if left:
        shown = ", ".join(f"{c}.{v.name} = {v.start if v.start is not None else 'no start value'}"
                          for c, v in left[:12]) + (f" and {count - 12} more" if count > 12 else "")
        many = count > 1
        rep.warnings.append(Problem(f"input{'s' if many else ''} not connected, kept at {'their' if many else 'its'} "
                                    f"start value{'s' if many else ''} for the whole run: {shown}",
                                    left[0][0], left[0][1].name))


def check_fmi3_components(system: SystemStructure, rep: SystemCheck) -> None:
    """FMI 3.0 components: a clocked FMU is refused, naming its clocks (the master has no clocked
    partitions)."""
    for comp in system.components:
        d = rep.descriptions.get(comp.name)
        if d is not None and d.clocks:
            rep.errors.append(Problem(f"component '{comp.name}': the FMI 3.0 FMU {comp.path.name} has clocks "
                                      f"({', '.join(d.clocks)}); clocked FMUs and scheduled execution are not "
                                      f"supported", comp.name, d.clocks[0]))


def check_connectors(system: SystemStructure, rep: SystemCheck) -> None:
    """The connectors declared in the file against the FMU variables they name."""
    descs = rep.descriptions
    for comp in system.components:
        d = descs.get(comp.name)
        if d is None:
            continue
        for c in comp.connectors:
            v = d.variables.get(c.name)
            if v is None:
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is not a variable of "
                                          f"its FMU {comp.path.name}{close_matches(c.name, d.variables)}",
                                          comp.name, c.name))
                continue
            if c.kind and c.kind != v.causality and not (c.kind == "inout"):
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is declared kind "
                                          f"'{c.kind}' but the FMU variable has causality '{v.causality}'",
                                          comp.name, c.name))
            if c.type and c.type != v.ssp_type and not {c.type, v.ssp_type} <= {"Integer", "Enumeration"}:
                rep.errors.append(Problem(f"component '{comp.name}': connector '{c.name}' is declared "
                                          f"{c.type} but the FMU variable is {v.type}", comp.name, c.name))
            if c.unit and v.unit is not None and c.unit != v.unit.name:
                rep.warnings.append(Problem(f"component '{comp.name}': connector '{c.name}' declares unit "
                                            f"'{c.unit}' but the FMU declares '{v.unit.name}'; the FMU's unit "
                                            f"is used", comp.name, c.name))


def check_connections(system: SystemStructure, rep: SystemCheck) -> None:
    """Each connection: endpoints, causality, types, inputs fed once, units; its Link."""
    descs = rep.descriptions
    fed: dict[tuple[str, str], str] = {}
    for con in system.connections:
        ends = []
        bad = False
        for el, cn in ((con.start_element, con.start_connector), (con.end_element, con.end_connector)):
            if not system.has_component(el):
                rep.errors.append(Problem(f"connection {con.start} -> {con.end}: no component named '{el}'"
                                          f"{close_matches(el, [c.name for c in system.components])}", el, cn))
                bad = True
                continue
            d = descs.get(el)
            if d is None:
                bad = True
                continue
            v = d.variables.get(cn)
            if v is None:
                rep.errors.append(Problem(f"connection {con.start} -> {con.end}: component '{el}' has no "
                                          f"variable '{cn}'{close_matches(cn, d.variables)}", el, cn))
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
        if va.kind != vb.kind or va.kind in ("String", "Binary"):
            what = f"{va.kind} connections are not supported" if va.kind == vb.kind else \
                f"type mismatch: {a}.{va.name} is {va.type}, {b}.{vb.name} is {vb.type}" + (
                    f" (exchange kinds {va.kind} and {vb.kind}: the type rules of docs/cosim.md)"
                    if (va.type, vb.type) != (va.kind, vb.kind) else "")
            rep.errors.append(Problem(f"connection {con.start} -> {con.end}: {what}", b, vb.name))
            continue
        note = connection_notes(va.type, vb.type)
        if note:
            rep.warnings.append(Problem(f"connection {con.start} -> {con.end}: {note}", b, vb.name))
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
                if needed is not None and (va.relative_quantity or vb.relative_quantity):
                    # FMI 3.0 relativeQuantity: a difference of values, converted without the offset
                    needed = None if needed[0] == 1.0 else (needed[0], 0.0)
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


def check_parameters(system: SystemStructure, rep: SystemCheck, overrides: dict[str, Any] | None) -> None:
    """Each binding and override: a settable variable of the FMU, a value of its type and unit."""
    descs = rep.descriptions
    merged: dict[str, dict[str, ParameterValue]] = {c.name: dict(c.parameters) for c in system.components}
    for key, value in (overrides or {}).items():
        try:
            cname, var = parse_endpoint(key)
        except SystemStructureError as e:
            rep.errors.append(Problem(f"parameter {key}: {e}"))
            continue
        if cname not in merged:
            rep.errors.append(Problem(f"parameter {key}: no component named '{cname}'"
                                      f"{close_matches(cname, merged)}", cname, var))
            continue
        merged[cname][var] = value if isinstance(value, ParameterValue) else \
            ParameterValue(value, None, None, "command line")
    for comp in system.components:
        d = descs.get(comp.name)
        if d is None:
            continue
        lst = rep.parameters.setdefault(comp.name, [])
        refused = rep.errors.append
        for pname, pv, parts in bindings(d, comp.name, merged[comp.name], lambda *p: refused(Problem(*p))):
            origin = f" ({pv.origin})" if pv.origin else ""
            v = d.variables.get(pname)
            if parts is not None:           # a whole FMI 3.0 array: checked once, named as the array
                pname = pname.rpartition("[")[0]
            if v is None:
                rep.errors.append(Problem(f"component '{comp.name}': parameter binding{origin} names variable "
                                          f"'{pname}' which its FMU {comp.path.name} does not have"
                                          f"{close_matches(pname, d.variables)}", comp.name, pname))
                continue
            if not v.settable_before_init:
                rep.errors.append(Problem(f"component '{comp.name}': variable '{pname}'{origin} cannot be set "
                                          f"(causality {v.causality}, variability {v.variability}, initial "
                                          f"{v.initial})", comp.name, pname))
                continue
            if pv.type and pv.type != v.ssp_type and not {pv.type, v.ssp_type} <= {"Integer", "Enumeration"}:
                if not (pv.type == "Real" and v.ssp_type in ("Integer", "Enumeration")
                        or pv.type == "String" and v.ssp_type == "Binary"):     # Binary given as hex text
                    rep.errors.append(Problem(f"component '{comp.name}': parameter '{pname}'{origin} is given "
                                              f"as {pv.type} but the FMU variable is {v.type}", comp.name, pname))
                    continue
            try:
                value = parse_value(pv.value, v) if parts is None else parse_elements(parts, v, parse_value)
            except (TypeError, ValueError) as e:
                at = getattr(e, "element", pname)
                rep.errors.append(Problem(f"component '{comp.name}': parameter '{at}'{origin}: {e}", comp.name, at))
                continue
            if v.causality == "structuralParameter" and _sizes_arrays(d, pname):
                if str(value) != str(parse_value(d.structural_parameters[pname], v)):
                    rep.errors.append(Problem(f"component '{comp.name}': structural parameter '{pname}'{origin} "
                                              f"sizes the arrays {', '.join(_sizes_arrays(d, pname))}; the master "
                                              f"runs FMI 3.0 arrays at the sizes of the modelDescription only "
                                              f"({pname} = {d.structural_parameters[pname]})", comp.name, pname))
                    continue
            if v.kind == "Real" and pv.unit and v.unit is not None and pv.unit != v.unit.name:
                try:
                    src_unit = d.units.get(pv.unit) or parse_unit(pv.unit)
                    conv = conversion(src_unit, v.unit)
                except UnitError as e:
                    rep.errors.append(Problem(f"component '{comp.name}': parameter '{pname}'{origin} in "
                                              f"'{pv.unit}' cannot be converted to '{v.unit.name}': {e}",
                                              comp.name, pname))
                    continue
                if conv is not None:
                    value = conv[0] * value + conv[1] if parts is None else \
                        WholeArray([conv[0] * x + conv[1] for x in value.values])
                    rep.notes.append(Problem(f"component '{comp.name}': parameter '{pname}' converted from "
                                             f"{pv.unit} to {v.unit.name}", comp.name, pname))
            lst.append((v, value))


def _sizes_arrays(d, name: str) -> list[str]:
    """The arrays of FMI 3.0 description ``d`` sized by the structural parameter ``name``."""
    return sorted(a for a, params in d.sized_by.items() if name in params)


def check_sampling(system: SystemStructure, rep: SystemCheck) -> None:
    """A component whose FMU declares that it samples at the multiples of a period
    (``sample_periods`` of its description, the vendor annotation of docs/cosim.md) refuses a
    communication step that crosses one: its step (step multiple x base step) must divide each
    period."""
    if rep.base_step is None or not rep.base_step > 0:
        return
    for comp in system.components:
        d = rep.descriptions.get(comp.name)
        m = rep.step_multiples.get(comp.name)
        if d is None or m is None:
            continue
        h = m * rep.base_step
        for period in getattr(d, "sample_periods", ()):
            n = period / h
            if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
                every = f"every {m} base steps of {rep.base_step!r} s = {h:.9g} s" if m != 1 else \
                    f"every base step of {rep.base_step!r} s"
                rep.errors.append(Problem(f"component '{comp.name}': its FMU samples every {period!r} s and "
                                          f"refuses a step that crosses a sample instant, but it would step "
                                          f"{every}, which does not divide {period!r} s; choose a base step "
                                          f"that divides it (e.g. {_divisor_hint(period, rep.base_step)!r} s)",
                                          comp.name))


def check_sampling_start(system: SystemStructure, rep: SystemCheck, start: float) -> None:
    """A sampling FMU (:func:`check_sampling`) starts at a multiple of its period [s]."""
    for comp in system.components:
        for period in getattr(rep.descriptions.get(comp.name), "sample_periods", ()):
            if abs(start / period - round(start / period)) > 1e-6:
                rep.errors.append(Problem(f"component '{comp.name}': its FMU samples at the multiples of "
                                          f"{period!r} s; the start time {start!r} s is not one", comp.name))


def _divisor_hint(period: float, base_step: float) -> float:
    """A step [s] that divides ``period`` [s], at most ``base_step`` [s], written with at most three
    significant digits where one is near (0.000125 rather than 0.000142857...)."""
    first = max(1, math.ceil(period / base_step - 1e-9))
    for n in range(first, 2 * first + 1):
        if float(f"{period / n:.3g}") == period / n:
            return period / n
    return period / first


def check_step_multiples(system: SystemStructure, rep: SystemCheck) -> None:
    """The step multiple of each component (its osp:StepSizeHint against the base step)."""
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
