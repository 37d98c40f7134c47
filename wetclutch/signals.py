"""The signals of the study, in one table: name, SI unit, where each engine computes it.

Every canonical signal a KPI (:mod:`wetclutch.kpis`), a plot, the accuracy study or a sweep reads
is one row of :data:`SIGNALS`: its unit (SI), its description, its column in the monolithic
result (the path of a block's output below the scenario system's name, e.g.
``hydraulics.chamber_pressure``) and its column in the co-simulation's result
(``COMPONENT.VARIABLE``, or several whose values are added). The column maps of both engines
derive from it:

* :func:`monolithic_columns`: the monolithic result of a scenario -> canonical table
  (:func:`wetclutch.scenarios.canonical_table`), the rows whose block belongs to one of the
  scenario's components (:data:`wetclutch.models.COMPONENT_BLOCKS`) and the scenario's own sources
  (:data:`wetclutch.models.SOURCES`);
* :func:`cosim_columns`: the co-simulation's result -> canonical table
  (:func:`wetclutch.kpis.from_prefixed`), the rows whose components are all in the scenario's
  system; :func:`recorded` lists the columns to record for it.

Adding a signal is one row here (and the block output and FMU variable it is read from).
"""
from __future__ import annotations

from dataclasses import dataclass

from . import models

__all__ = ["Signal", "SIGNALS", "monolithic_columns", "cosim_columns", "recorded"]


@dataclass(frozen=True)
class Signal:
    """One canonical signal: ``unit`` (SI), ``description`` (sign conventions), ``monolithic``
    (its column in the monolithic result below the system's name; None for ``time``), ``cosim``
    (its co-simulation column, or a tuple of columns summed; None for ``time``)."""

    name: str
    unit: str
    monolithic: str | None
    cosim: str | tuple[str, ...] | None
    description: str

    @property
    def components(self) -> tuple[str, ...]:
        """The co-simulated components its column(s) come from."""
        names = (self.cosim,) if isinstance(self.cosim, str) else tuple(self.cosim or ())
        return tuple(dict.fromkeys(n.split(".", 1)[0] for n in names))


_ROWS = (
    Signal("time", "s", None, None, "simulation time; the first sample is the shift command (t = 0)"),
    Signal("duty_cycle", "1", "controller.duty_cycle", "ShiftController.duty_cycle",
           "PWM duty cycle of the on-off valve, in [0, 1] (zero-order hold, 1 ms)"),
    Signal("phase", "1", "controller.phase", "ShiftController.phase",
           "controller phase code: 0 = (a0) pre-fill, 1 = (a) clutch disengagement, 2 = (b) free travel, "
           "3 = (c) brake engagement, 4 = (d) fill to system pressure (zero-order hold of the 1 ms controller)"),
    Signal("ref_motor_speed", "rad/s", "controller.ref_motor_speed", "ShiftController.ref_motor_speed",
           "controller reference motor speed w* (phases a and c)"),
    Signal("ref_piston_position", "m", "controller.ref_piston_position", "ShiftController.ref_piston_position",
           "controller reference piston position x* (phase b)"),
    Signal("ref_piston_velocity", "m/s", "controller.ref_piston_velocity", "ShiftController.ref_piston_velocity",
           "controller reference piston velocity v* (phase b)"),
    Signal("chamber_pressure", "Pa", "hydraulics.chamber_pressure", "HydraulicUnit.chamber_pressure",
           "clutch/brake piston chamber pressure p_c (gauge)"),
    Signal("supply_pressure", "Pa", "hydraulics.supply_pressure", "HydraulicUnit.supply_pressure",
           "supply-line pressure p_s (gauge)"),
    Signal("piston_position", "m", "hydraulics.piston_position", "HydraulicUnit.piston_position",
           "piston coordinate x_c, positive toward brake pack B; 0 = touching pack C unloaded, "
           "h_p = touching pack B unloaded"),
    Signal("piston_velocity", "m/s", "hydraulics.piston_velocity", "HydraulicUnit.piston_velocity",
           "piston velocity dx_c/dt"),
    Signal("motor_speed", "rad/s", "driveline.motor_speed", "Gearset.motor_speed", "motor = sun speed w_m = w_t"),
    Signal("output_speed", "rad/s", "driveline.output_speed", "Vehicle.driveshaft_speed",
           "output shaft = carrier speed w_o"),
    Signal("ring_speed", "rad/s", "driveline.ring_speed", "Gearset.ring_speed",
           "ring gear speed w_r (= brake slip speed)"),
    Signal("motor_acceleration", "rad/s2", "driveline.motor_acceleration", "Gearset.motor_acceleration",
           "motor angular acceleration dw_m/dt"),
    Signal("output_acceleration", "rad/s2", "driveline.output_acceleration", "Vehicle.driveshaft_acceleration",
           "output shaft angular acceleration dw_o/dt"),
    Signal("vehicle_acceleration", "m/s2", "driveline.vehicle_acceleration", "Vehicle.acceleration",
           "vehicle longitudinal acceleration a = (dw_o/dt) r_w / i0"),
    Signal("motor_torque", "N.m", "motor.torque", "Motor.torque", "motor torque T_m"),
    Signal("clutch_torque", "N.m", "driveline.clutch_torque", "Gearset.clutch_torque",
           "clutch C friction torque T_cl (signed, MODEL.md section 0)"),
    Signal("brake_torque", "N.m", "driveline.brake_torque", "Gearset.brake_torque",
           "brake B friction torque T_br (signed, MODEL.md section 0)"),
    Signal("output_torque", "N.m", "driveline.output_torque", "Gearset.output_torque",
           "torque delivered to the vehicle side of the output shaft, T_out = J2 dw_o/dt + T_fo"),
    Signal("clutch_work", "J", "driveline.clutch_work", "Gearset.clutch_work",
           "running integral of the clutch slip power T_cl (w_t - w_r) from t = 0"),
    Signal("brake_work", "J", "driveline.brake_work", "Gearset.brake_work",
           "running integral of the brake slip power T_br w_r from t = 0"),
    Signal("motor_work", "J", "motor.work", "Motor.work", "running integral of the motor power T_m w_m from t = 0"),
    Signal("road_load_work", "J", "driveline.road_load_work", "Vehicle.road_load_work",
           "running integral of the road-load power T_fo w_o from t = 0"),
    Signal("kinetic_energy", "J", "driveline.kinetic_energy", ("Gearset.kinetic_energy", "Vehicle.kinetic_energy"),
           "kinetic energy of the whole driveline including the vehicle"),
    Signal("clutch_locked", "1", "driveline.clutch_locked", "Gearset.clutch_locked",
           "1.0 while clutch C is LOCKED (stick), else 0.0"),
    Signal("brake_locked", "1", "driveline.brake_locked", "Gearset.brake_locked",
           "1.0 while brake B is LOCKED (stick), else 0.0"),
)

#: canonical name -> :class:`Signal`, ``time`` first
SIGNALS: dict[str, Signal] = {s.name: s for s in _ROWS}


def _scenario(scenario: str) -> dict[str, tuple[str, ...]]:
    if scenario not in models.COMPONENT_BLOCKS:
        raise KeyError(f"no scenario '{scenario}' (the scenarios are {', '.join(models.COMPONENT_BLOCKS)})")
    return models.COMPONENT_BLOCKS[scenario]


def monolithic_columns(scenario: str) -> dict[str, str]:
    """Canonical signal -> column of the monolithic result of ``scenario`` (without ``time``)."""
    blocks = {b for made_of in _scenario(scenario).values() for b in made_of}
    own = models.SOURCES.get(scenario, {})
    out = {}
    for s in SIGNALS.values():
        path = own.get(s.name) or s.monolithic
        if path is not None and (s.name in own or path.split(".", 1)[0] in blocks):
            out[s.name] = f"{scenario}.{path}"
    return out


def cosim_columns(scenario: str) -> dict[str, str | tuple[str, ...]]:
    """Canonical signal -> co-simulation column(s) of ``scenario`` (a tuple is summed; without ``time``)."""
    components = _scenario(scenario)
    return {s.name: s.cosim for s in SIGNALS.values()
            if s.cosim is not None and all(c in components for c in s.components)}


def recorded(columns) -> list[str]:
    """The co-simulation columns a column map (:func:`cosim_columns`) reads, sorted."""
    return sorted({n for v in columns.values() for n in ((v,) if isinstance(v, str) else v)})
