"""The charging and downshift scenarios, built from the component library and run monolithically.

Each scenario builds its system, applies parameter overrides (:mod:`wetclutch.overrides`,
the names both engines understand), simulates it, maps the result onto the canonical signal
names of :mod:`wetclutch.kpis` and computes its KPIs from that table alone, so that a
co-simulated run can feed the very same KPI code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from blocks import Result, System, simulate

from . import kpis, overrides as override_model
from .models import BUILDERS

#: MODEL.md section 13: relative tolerance of the reference solver
REFERENCE_RTOL = 1e-8


@dataclass
class ScenarioRun:
    """What a scenario run produced: the full result, the canonical table and the KPIs."""

    name: str
    result: Result
    table: dict[str, np.ndarray]
    kpis: dict
    parameters: dict[str, float]
    overrides: dict[str, float] = field(default_factory=dict)


DOWNSHIFT_COLUMNS = {
    "duty_cycle": "downshift.controller.duty_cycle",
    "phase": "downshift.controller.phase",
    "ref_motor_speed": "downshift.controller.ref_motor_speed",
    "ref_piston_position": "downshift.controller.ref_piston_position",
    "ref_piston_velocity": "downshift.controller.ref_piston_velocity",
    "chamber_pressure": "downshift.hydraulics.chamber_pressure",
    "supply_pressure": "downshift.hydraulics.supply_pressure",
    "piston_position": "downshift.hydraulics.piston_position",
    "piston_velocity": "downshift.hydraulics.piston_velocity",
    "motor_speed": "downshift.driveline.motor_speed",
    "output_speed": "downshift.driveline.output_speed",
    "ring_speed": "downshift.driveline.ring_speed",
    "motor_acceleration": "downshift.driveline.motor_acceleration",
    "output_acceleration": "downshift.driveline.output_acceleration",
    "vehicle_acceleration": "downshift.driveline.vehicle_acceleration",
    "motor_torque": "downshift.motor.torque",
    "clutch_torque": "downshift.driveline.clutch_torque",
    "brake_torque": "downshift.driveline.brake_torque",
    "output_torque": "downshift.driveline.output_torque",
    "clutch_work": "downshift.driveline.clutch_work",
    "brake_work": "downshift.driveline.brake_work",
    "motor_work": "downshift.motor.work",
    "road_load_work": "downshift.driveline.road_load_work",
    "kinetic_energy": "downshift.driveline.kinetic_energy",
    "clutch_locked": "downshift.driveline.clutch_locked",
    "brake_locked": "downshift.driveline.brake_locked",
}

#: canonical KPI signal -> column of the monolithic charging result
CHARGING_COLUMNS = {
    "duty_cycle": "charging.duty.y",
    "chamber_pressure": "charging.hydraulics.chamber_pressure",
    "supply_pressure": "charging.hydraulics.supply_pressure",
    "piston_position": "charging.hydraulics.piston_position",
    "piston_velocity": "charging.hydraulics.piston_velocity",
}


def canonical_table(result: Result, columns: Mapping[str, str]) -> dict[str, np.ndarray]:
    """The canonical KPI table (``time`` plus ``columns``' keys) from a monolithic result."""
    table = {"time": result.time}
    table.update({name: result[col] for name, col in columns.items()})
    return table


def build(name: str, overrides: Mapping[str, float] | None = None) -> tuple[System, dict[str, float]]:
    """The system of scenario ``name`` with ``overrides`` applied (:mod:`wetclutch.overrides`:
    nominal keys, ``COMPONENT.NAME``, ``BLOCK.NAME``) and the parameter set it was built from
    (the nominal set with the nominal keys overridden). Raises ParameterError (one line) for an
    unknown name or a value out of range."""
    params, per_block = override_model.for_monolithic(name, overrides or {})
    system = BUILDERS[name](params)
    override_model.apply(system, per_block)
    return system, params


def run_downshift(overrides: Mapping[str, float] | None = None, *, rtol: float = REFERENCE_RTOL,
                  progress: Callable[[float, float], None] | None = None) -> ScenarioRun:
    """The monolithic downshift reference (MODEL.md sections 6-13)."""
    system, params = build("downshift", overrides)
    stop = params["hard_stop_time"]
    result = simulate(system, stop, rtol=rtol, output_step=1e-4, progress=progress)
    table = canonical_table(result, DOWNSHIFT_COLUMNS)
    values = kpis.downshift_kpis(table, free_travel=params["free_travel"], after_lock=params["end_after_lock"],
                                 sample_period=params["sample_period"])
    return ScenarioRun("downshift", result, table, values, params, dict(overrides or {}))


def run_charging(overrides: Mapping[str, float] | None = None, *, stop_time: float = 0.4,
                 rtol: float = REFERENCE_RTOL,
                 progress: Callable[[float, float], None] | None = None) -> ScenarioRun:
    """The full-duty step test of the hydraulic unit from rest (MODEL.md section 11)."""
    system, params = build("charging", overrides)
    result = simulate(system, stop_time, rtol=rtol, output_step=1e-4, progress=progress)
    table = canonical_table(result, CHARGING_COLUMNS)
    values = kpis.charging_kpis(table, free_travel=params["free_travel"],
                                steady_pressure=params["system_pressure"])
    return ScenarioRun("charging", result, table, values, params, dict(overrides or {}))


SCENARIOS = {"downshift": run_downshift, "charging": run_charging}


def finite_or_none(value):
    """JSON-safe copy of a KPI value (nested dicts kept; NaN/inf become None)."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
