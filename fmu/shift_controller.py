"""ShiftController FMU: the sliding-mode downshift controller sampled at its own period
(1 ms nominal), zero-order hold; it carries its own design-model parameters."""
from blocks.library.control import ShiftController as ShiftControllerBlock
from fmu.component_slave import ComponentSlave


class ShiftController(ComponentSlave):
    description = ("Sliding-mode 2->1 downshift controller with pre-fill, phase logic and reference "
                   "trajectories, sampled with zero-order hold")

    @staticmethod
    def build(parameters):
        return ShiftControllerBlock("ShiftController", parameters)
