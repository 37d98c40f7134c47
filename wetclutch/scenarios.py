"""The charging and downshift scenarios run monolithically.

Each scenario builds its system (:data:`wetclutch.models.BUILDERS`), applies the parameter
overrides (:mod:`wetclutch.overrides`, the names both engines understand, resolved once),
simulates it, maps the result onto the canonical signals (:func:`wetclutch.signals.monolithic_columns`)
and computes its KPIs (:mod:`wetclutch.kpis`) from that table alone, so that a co-simulated run
feeds the very same KPI code.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from blocks import Result, System, simulate
from blocks.system import flatten

from . import kpis, models, signals, overrides as override_model

#: MODEL.md section 13: relative tolerance of the reference solver
REFERENCE_RTOL = 1e-8
#: the tight reference of the convergence studies (docs/accuracy.md, "How accurate is the reference"): rtol
#: 1e-9, every state's absolute tolerance (MODEL.md 13) divided by 10, output every 1e-5 s (the KPIs' crossings
#: are interpolated between rows). Its KPIs agree with rtol 1e-10 and atol / 100 to 1e-6 relative; the default
#: reference's are off by up to 0.03 % (the downshift's brake work; the charging test's liftoff time 2.8 %, its
#: 1e-4 s rows), more than the co-simulation errors compared.
TIGHT = {"rtol": 1e-9, "atol_factor": 0.1, "output_step": 1e-5}


@dataclass
class ScenarioRun:
    """What a scenario run produced: the full result, the canonical table and the KPIs."""

    name: str
    result: Result
    table: dict[str, np.ndarray]
    kpis: dict
    parameters: dict[str, float]
    overrides: dict[str, float] = field(default_factory=dict)


def canonical_table(result: Result, columns: Mapping[str, str]) -> dict[str, np.ndarray]:
    """The canonical KPI table (``time`` plus ``columns``' keys) from a monolithic result."""
    table = {"time": result.time}
    table.update({name: result[col] for name, col in columns.items()})
    return table


def build(name: str, overrides: "override_model.Overrides | Mapping[str, float] | None" = None
          ) -> tuple[System, dict[str, float]]:
    """The system of scenario ``name`` (:data:`wetclutch.models.BUILDERS`) with ``overrides`` applied
    (resolved by :func:`wetclutch.overrides.resolved` unless they are: nominal keys, ``COMPONENT.NAME``,
    ``BLOCK.NAME``) and the parameter set it was built from (the nominal set with the nominal keys
    overridden). Raises ParameterError (one line) for an unknown name or a value out of range."""
    resolved = override_model.resolved(name, overrides)
    system = models.BUILDERS[name](resolved.parameters)
    override_model.apply(system, resolved.blocks)
    return system, resolved.parameters


def run_downshift(overrides: "override_model.Overrides | Mapping[str, float] | None" = None, *,
                  rtol: float = REFERENCE_RTOL, atol_factor: float = 1.0, output_step: float = 1e-4,
                  progress: Callable[[float, float], None] | None = None) -> ScenarioRun:
    """The monolithic downshift reference (MODEL.md sections 6-13); ``atol_factor`` scales every state's
    absolute tolerance, ``output_step`` [s] the rows' spacing (:data:`TIGHT`: the convergence studies')."""
    overrides = override_model.resolved("downshift", overrides)
    system, params = build("downshift", overrides)
    stop = params["hard_stop_time"]
    result = simulate(system, stop, rtol=rtol, atol=_atol(system, atol_factor), output_step=output_step,
                      progress=progress)
    table = canonical_table(result, signals.monolithic_columns("downshift"))
    values = kpis.downshift_kpis(table, free_travel=params["free_travel"], after_lock=params["end_after_lock"],
                                 sample_period=params["sample_period"])
    return ScenarioRun("downshift", result, table, values, params, dict(overrides.given))


def run_charging(overrides: "override_model.Overrides | Mapping[str, float] | None" = None, *,
                 stop_time: float = 0.4,
                 rtol: float = REFERENCE_RTOL, atol_factor: float = 1.0, output_step: float = 1e-4,
                 progress: Callable[[float, float], None] | None = None) -> ScenarioRun:
    """The full-duty step test of the hydraulic unit from rest (MODEL.md section 11); ``atol_factor`` and
    ``output_step`` as for :func:`run_downshift`."""
    overrides = override_model.resolved("charging", overrides)
    system, params = build("charging", overrides)
    result = simulate(system, stop_time, rtol=rtol, atol=_atol(system, atol_factor), output_step=output_step,
                      progress=progress)
    table = canonical_table(result, signals.monolithic_columns("charging"))
    values = kpis.charging_kpis(table, free_travel=params["free_travel"],
                                steady_pressure=params["system_pressure"])
    return ScenarioRun("charging", result, table, values, params, dict(overrides.given))


SCENARIOS = {"downshift": run_downshift, "charging": run_charging}


def _atol(system: System, factor: float):
    """The states' absolute tolerances (MODEL.md 13: their declared ``abs_tol``, else blocks.simulate's
    ``default_atol``) times ``factor``; None (blocks.simulate's own choice, the same values) for 1."""
    if factor == 1.0:
        return None
    default = inspect.signature(simulate).parameters["default_atol"].default     # blocks.simulate's own
    return [factor * a for a in flatten(system).state_abs_tolerances(default)]


def finite_or_none(value):
    """JSON-safe copy of a KPI value (nested dicts kept; NaN/inf become None)."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
