"""Vehicle FMU: longitudinal dynamics with final drive and road load (the Vehicle port contract)."""
from blocks.library.vehicle import Vehicle as VehicleBlock
from blocks.kernels import leaf_kernel
from fmu.component_slave import ComponentSlave


class Vehicle(ComponentSlave):
    description = "Vehicle longitudinal dynamics with final drive and road load"

    @staticmethod
    def build(parameters):
        return VehicleBlock("Vehicle", parameters)

    @staticmethod
    def kernel(flat, averaged_slots):
        # one block with external inputs: its derivatives and indicators called directly
        return leaf_kernel(flat, averaged_slots)
