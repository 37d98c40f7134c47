"""The monolithic systems of the scenarios and the co-simulated components their blocks make.

:data:`BUILDERS` builds each scenario's system from a parameter set (the component library of
``blocks``); :data:`COMPONENT_BLOCKS` says which of its blocks each component of the scenario's
co-simulated system (``wetclutch.systems``, the FMUs of :data:`fmu.components.COMPONENTS`) is made
of; :data:`SOURCES` names what the monolithic system computes outside those blocks (the charging
bench's constant duty). The overrides (:mod:`wetclutch.overrides`) and the column maps of both
engines (:mod:`wetclutch.signals`) read these tables; the runs are :mod:`wetclutch.scenarios`.
"""
from __future__ import annotations

from typing import Mapping

from blocks import Block, System
from blocks.library.control import ShiftController
from blocks.library.gearset import Driveline
from blocks.library.hydraulics import hydraulic_unit
from blocks.library.motor import Motor
from blocks.library.sources import constant

__all__ = ["BUILDERS", "COMPONENT_BLOCKS", "SOURCES", "build_downshift", "build_charging"]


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


#: scenario -> the builder of its monolithic system (named as the scenario)
BUILDERS = {"downshift": build_downshift, "charging": build_charging}

#: scenario -> co-simulated component -> the monolithic blocks (paths in the scenario's system) that make
#: it; its keys, in this order, are the components of the scenario's co-simulated system
COMPONENT_BLOCKS: dict[str, dict[str, tuple[str, ...]]] = {
    "downshift": {"ShiftController": ("controller",), "HydraulicUnit": ("hydraulics",),
                  "Gearset": ("driveline",), "Vehicle": ("driveline",), "Motor": ("motor",)},
    "charging": {"HydraulicUnit": ("hydraulics",)},
}

#: scenario -> canonical signal -> the column (below the system's name) of a monolithic block that is no
#: component's: the charging bench's duty source
SOURCES: dict[str, dict[str, str]] = {"charging": {"duty_cycle": "duty.y"}}
