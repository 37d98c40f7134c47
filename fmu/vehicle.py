"""Vehicle FMU: longitudinal dynamics with final drive and road load (the Vehicle port contract)."""
from blocks.library.vehicle import Vehicle as VehicleBlock
from fmu.adapter import ComponentSlave


class Vehicle(ComponentSlave):
    description = "Vehicle longitudinal dynamics with final drive and road load"

    @staticmethod
    def build(parameters):
        return VehicleBlock("Vehicle", parameters)
