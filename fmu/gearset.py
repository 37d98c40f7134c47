"""Gearset FMU: two-speed planetary with clutch C and brake B (stick-slip), without the
vehicle inertia, which belongs to the Vehicle (ARCHITECTURE.md, the driveline split)."""
from blocks.library.gearset import Gearset as GearsetBlock
from blocks.kernels import leaf_kernel
from fmu.component_slave import ComponentSlave


class Gearset(ComponentSlave):
    description = ("Two-speed planetary gearset (sun input, carrier output) with clutch C and "
                   "brake B stick-slip friction; the vehicle inertia and road load are the Vehicle's")

    @staticmethod
    def build(parameters):
        return GearsetBlock("Gearset", parameters)

    @staticmethod
    def kernel(flat, averaged_slots):
        # one block with external inputs: its derivatives and indicators called directly
        return leaf_kernel(flat, averaged_slots)
