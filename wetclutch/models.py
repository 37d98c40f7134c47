"""The monolithic systems of the scenarios, built from a parameter set (MODEL.md): the downshift
and the charging test bench. :mod:`wetclutch.scenarios` runs them with overrides applied;
:mod:`wetclutch.overrides` reads their parameters (it cannot import the scenarios, which import it).
"""
from __future__ import annotations

from typing import Callable, Mapping

from blocks import Block, System
from blocks.library.control import ShiftController
from blocks.library.gearset import Driveline
from blocks.library.hydraulics import hydraulic_unit
from blocks.library.motor import Motor
from blocks.library.sources import constant

__all__ = ["build_downshift", "build_charging", "BUILDERS"]


def build_downshift(parameters: Mapping[str, float]) -> System:
    """The 2->1 downshift: controller, hydraulic unit, motor and rigid driveline (MODEL.md M-4)."""
    blocks_: list[Block | System] = [
        ShiftController("controller", parameters),
        hydraulic_unit("hydraulics", parameters),
        Motor("motor", parameters),
        Driveline("driveline", parameters),
    ]
    c = [("controller.duty_cycle", "hydraulics.duty_cycle"),
         ("hydraulics.clutch_normal_force", "driveline.clutch_normal_force"),
         ("hydraulics.brake_normal_force", "driveline.brake_normal_force"),
         ("motor.torque", "driveline.motor_torque"),
         ("driveline.motor_speed", "motor.speed"),
         ("driveline.motor_acceleration", "motor.acceleration")]
    for port in ("chamber_pressure", "supply_pressure", "piston_position", "piston_velocity"):
        c.append((f"hydraulics.{port}", f"controller.{port}"))
    for port in ("motor_speed", "motor_acceleration", "output_speed", "output_acceleration"):
        c.append((f"driveline.{port}", f"controller.{port}"))
    c += [("motor.torque", "controller.motor_torque"), ("motor.torque_rate", "controller.motor_torque_rate")]
    return System("downshift", blocks_, c)


def build_charging(parameters: Mapping[str, float], duty: float = 1.0) -> System:
    """The test-bench step: the hydraulic unit alone under a constant duty cycle (MODEL.md 11)."""
    return System("charging", [constant("duty", duty, "1"), hydraulic_unit("hydraulics", parameters)],
                  [("duty.y", "hydraulics.duty_cycle")])


#: canonical KPI signal -> column of the monolithic downshift result


#: the system builder of each scenario, by name
BUILDERS: dict[str, Callable[[Mapping[str, float]], System]] = {"downshift": build_downshift,
                                                                 "charging": build_charging}
