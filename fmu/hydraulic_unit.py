"""HydraulicUnit FMU: PWM on-off valve, chamber, piston with return spring, seal friction
and pack contacts, pump and relief valve (MODEL.md section 4).

The clutch and brake normal forces are published at the communication point, as every other
output: the instantaneous force, which the monolithic Gearset sees and, through the accelerations
it gives, the sampled controller. Their mean over the step just taken (published until issue 28)
lags the instant by half a step in the 10.7 kHz pack transient; the controller latches a sample
of it at the start of phase (c), and the co-simulation did not converge as the step fell
(docs/accuracy.md, "Pack forces at the point").
"""
from blocks.library.hydraulic_fast import kernel_for
from blocks.library.hydraulics import hydraulic_unit
from fmu.component_slave import ComponentSlave


class HydraulicUnit(ComponentSlave):
    description = ("Wet-clutch hydraulic unit: PWM on-off valve, chamber, piston with return spring, "
                   "seal friction and damped disk contact, pump line with relief valve")

    @staticmethod
    def build(parameters):
        return hydraulic_unit("HydraulicUnit", parameters)

    @staticmethod
    def kernel(flat, averaged_slots):
        """The fused right-hand side with an analytic Jacobian (blocks/library/hydraulic_fast.py),
        with its sub-steps in compiled code where blocks.native._hydraulic is built (packed in
        the FMU's resources by fmu/build.py), else in Python with the same results. To compare
        both in one process: ``stepper.set_kernel(kernel_for(flat, averaged_slots, native=False))``."""
        return kernel_for(flat, averaged_slots)
