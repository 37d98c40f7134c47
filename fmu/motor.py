"""Motor FMU: electric motor at constant power with a torque cap (50 % throttle)."""
from blocks.library.motor import Motor as MotorBlock
from fmu.adapter import ComponentSlave


class Motor(ComponentSlave):
    description = "Electric traction motor at constant power with a torque cap"

    @staticmethod
    def build(parameters):
        return MotorBlock("Motor", parameters)
