"""A one-state test component for the standalone FMU shells (fmu/standalone/), written twice:
as a block (:class:`ChargeBlock`, whose pythonfmu slave :class:`Charge` gives the interface)
and by hand in C against ``fmu/standalone/include/wc_component.h`` (``charge.c``), so the shells
are tested without the generated components.

    dx/dt = rate * u              x(0) = x0 (the state, [1])
    y = gain * x                  (no direct feedthrough)
    z = gain * u                  (depends on u; declared range [-10, 10])

The run ends (``finished``) at t >= t_stop. With u held over a step the state is linear in
time, so every integrator gives x(t) = x0 + rate * u * t up to rounding: the analytic reference.
"""
from pathlib import Path

from blocks import Block, Input, Output, Parameter, State

from fmu.component_slave import ComponentSlave

#: the C twin of :class:`ChargeBlock`
C_SOURCES = [Path(__file__).resolve().parent / "charge.c"]


class ChargeBlock(Block):
    """x' = rate u, y = gain x, z = gain u (see the module docstring)."""

    rate = Parameter("1/s", 2.0, min=0.0, max=10.0, tunable=True, description="charging rate [1/s]")
    gain = Parameter("1", 3.0, min=-5.0, max=5.0, description="output gain [1]")
    x0 = Parameter("1", 1.0, min=-100.0, max=100.0, description="initial charge [1]")
    t_stop = Parameter("s", 1e9, min=0.0, description="the run ends there [s]")

    u = Input("1", default=0.5, description="charging input [1]")

    y = Output("1", description="gain times the charge [1]")
    z = Output("1", depends_on=("u",), min=-10.0, max=10.0, description="gain times the input [1]")

    x = State("1", abs_tol=1e-8, description="the charge [1]")

    def initial_state(self):
        return (self.x0,)

    def outputs(self, t, x, u):
        return (self.gain * x[0], self.gain * u[0])

    def derivatives(self, t, x, u):
        return (self.rate * u[0],)

    def finished(self, t):
        return t >= self.t_stop


class Charge(ComponentSlave):
    """The pythonfmu slave of :class:`ChargeBlock` (the interface the standalone FMU copies)."""

    description = "one-state test component of the standalone shells"

    @staticmethod
    def build(parameters):
        return ChargeBlock("Charge", parameters)
