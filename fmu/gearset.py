"""Gearset FMU: two-speed planetary with clutch C and brake B (stick-slip), without the
vehicle inertia, which belongs to the Vehicle (ARCHITECTURE.md, the driveline split)."""
from blocks.library.gearset import Gearset as GearsetBlock
from fmu.adapter import ComponentSlave


class Gearset(ComponentSlave):
    description = ("Two-speed planetary gearset (sun input, carrier output) with clutch C and "
                   "brake B stick-slip friction; the vehicle inertia and road load are the Vehicle's")

    @staticmethod
    def build(parameters):
        return GearsetBlock("Gearset", parameters)
