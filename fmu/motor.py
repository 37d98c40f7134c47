"""Motor FMU: electric motor at constant power with a torque cap (50 % throttle)."""
from blocks.library.motor import Motor as MotorBlock
from blocks.kernels import leaf_kernel
from fmu.component_slave import ComponentSlave


class Motor(ComponentSlave):
    description = "Electric traction motor at constant power with a torque cap"

    @staticmethod
    def build(parameters):
        return MotorBlock("Motor", parameters)

    @staticmethod
    def kernel(flat, averaged_slots):
        # one block with external inputs: its derivatives and indicators called directly
        return leaf_kernel(flat, averaged_slots)
