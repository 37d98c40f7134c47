"""The experiment of a run: start, stop, base step and each FMU's tolerance, and where each came from.

Every value is taken from the first source that gives it:

==========  ==============================================================================
start       the caller (``--start-time``); the system's DefaultExperiment ``startTime``; the
            latest ``startTime`` of the FMUs' DefaultExperiments; 0 s
stop        the caller (``--stop-time``); the system's DefaultExperiment ``stopTime``; the
            earliest ``stopTime`` of the FMUs' DefaultExperiments; else an error
base step   the caller (``--step-size``); the system's ``osp:FixedStepAlgorithm baseStepSize``
            (or ``FixedStepMaster stepSize``); the smallest ``stepSize`` of the FMUs'
            DefaultExperiments; else, with a stop time, the step FMPy's ``simulate_fmu`` samples
            such an FMU at (``fmpy.util.auto_interval``: 500 to 1000 steps over the run, a
            1, 2 or 5 times a power of ten; origin :data:`ORIGIN_FMPY_STEP`); else an error
tolerance   per component: the caller's value for that component (``--tolerance C=TOL``); the
            caller's value for all (``--tolerance TOL``); the component's SSP annotation; the
            system's ``wc:RunSettings tolerance``; the FMU's DefaultExperiment ``tolerance``; else
            undefined (``fmi2SetupExperiment`` is called with ``toleranceDefined = fmi2False``)
==========  ==============================================================================

The origin of a value the caller gave is the caller's label (``given_by``: "command line", "sweep
file", "caller"), of the system's values "system file", of the last fallback "master default"; the
other run settings follow the same rule (:mod:`cosim.run_settings`). Times are in seconds; a
tolerance is relative (dimensionless). Every value must be finite (a
step and a tolerance also positive), so no later computation overflows.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from .run_settings import ORIGIN_DEFAULT, ORIGIN_SYSTEM
from .errors import SystemStructureError
from .ssp.system_model import SystemStructure

__all__ = ["Experiment", "resolve_experiment", "resolve_tolerances", "check_value", "ORIGIN_FMPY_STEP"]

#: the origin of a base step that no source gave, chosen by FMPy's rule
ORIGIN_FMPY_STEP = "chosen as FMPy does: no FMU has a DefaultExperiment stepSize"


@dataclass
class Experiment:
    """The resolved times [s] with their origins (e.g. ``"command line"``, ``"FMU Vehicle"``)."""

    start: float
    stop: float | None
    step: float | None
    origins: dict[str, str] = field(default_factory=dict)


def check_value(name: str, value, origin: str, *, positive: bool = False) -> float:
    """``float(value)``, refused (SystemStructureError naming ``origin``) when not finite, or not
    positive when ``positive``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SystemStructureError(f"{name} {value!r} ({origin}) is not a number") from None
    if not math.isfinite(x):
        raise SystemStructureError(f"{name} {value!r} ({origin}) is not finite")
    if positive and not x > 0.0:
        raise SystemStructureError(f"{name} {value!r} ({origin}) must be positive")
    return x


def _from_fmus(descriptions: Mapping, attr: str, pick) -> tuple[float, str] | None:
    found = [(getattr(d, attr), name) for name, d in descriptions.items() if getattr(d, attr) is not None]
    if not found:
        return None
    value, name = pick(found, key=lambda item: item[0])
    return value, f"DefaultExperiment of FMU {name}"


def resolve_experiment(system: SystemStructure, descriptions: Mapping, *, start: float | None = None,
                       stop: float | None = None, step: float | None = None, given_by: str = "caller") -> Experiment:
    """The run's start, stop and base step [s] (see the module docstring); ``descriptions`` maps
    component names to their :class:`cosim.fmi.slave.FMUDescription`. ``stop``/``step`` stay None when
    nothing gives them (the caller reports it with its other checks)."""
    values: dict[str, float | None] = {}
    origins: dict[str, str] = {}
    for key, given, in_system, attr, pick, default in (
            ("start", start, system.start_time, "default_start", max, 0.0),
            ("stop", stop, system.stop_time, "default_stop", min, None),
            ("step", step, system.base_step, "default_step", min, None)):
        if given is not None:
            value, origin = given, given_by
        elif in_system is not None:
            value, origin = in_system, ORIGIN_SYSTEM
        else:
            value, origin = _from_fmus(descriptions, attr, pick) or (default, ORIGIN_DEFAULT)
        if value is not None:
            value = check_value({"start": "start time", "stop": "stop time", "step": "base step"}[key], value,
                                origin, positive=key == "step")
        values[key] = value
        origins[key] = origin
    if values["step"] is None and values["stop"] is not None and values["stop"] > values["start"]:
        from fmpy.util import auto_interval
        values["step"], origins["step"] = float(auto_interval(values["stop"] - values["start"])), ORIGIN_FMPY_STEP
    return Experiment(values["start"], values["stop"], values["step"], origins)


def resolve_tolerances(system: SystemStructure, descriptions: Mapping, tolerance: float | None = None,
                       per_component: Mapping[str, float] | None = None, given_by: str = "caller",
                       system_tolerance: float | None = None) -> dict[str, tuple[float | None, str]]:
    """``{component: (relative tolerance or None, origin)}``: what each FMU's
    ``fmi2SetupExperiment`` is given (see the module docstring); ``system_tolerance``: the system's
    ``wc:RunSettings tolerance``. ValueError for a component
    ``per_component`` names that the system does not have."""
    per_component = dict(per_component or {})
    names = [c.name for c in system.components]
    unknown = [n for n in per_component if n not in names]
    if unknown:
        raise ValueError(f"--tolerance names unknown component '{unknown[0]}' (components: {', '.join(names)})")
    out = {}
    for comp in system.components:
        d = descriptions.get(comp.name)
        annotated = comp.tolerance
        if comp.name in per_component:
            value, origin = per_component[comp.name], f"{given_by} for {comp.name}"
        elif tolerance is not None:
            value, origin = tolerance, given_by
        elif annotated is not None:
            value, origin = annotated, f"annotation of component {comp.name} in {ORIGIN_SYSTEM}"
        elif system_tolerance is not None:
            value, origin = system_tolerance, ORIGIN_SYSTEM
        elif d is not None and d.default_tolerance is not None:
            value, origin = d.default_tolerance, "DefaultExperiment of the FMU"
        else:
            out[comp.name] = (None, "not defined")
            continue
        out[comp.name] = (check_value(f"component '{comp.name}': tolerance", value, origin, positive=True), origin)
    return out
