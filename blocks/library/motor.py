"""Traction motor at 50 % throttle: constant power with a torque cap (MODEL.md 3).

Sign convention: speed and torque positive in the forward driving direction;
the torque is the torque the motor applies to its rotor (the sun shaft).
"""
from __future__ import annotations

from ..core import Block, Input, Output, Parameter, State
from . import physics

__all__ = ["Motor"]


class _MotorStates(Block):
    """The state of :class:`Motor` (on a base class so the output of the same name can exist)."""

    work = State("J", abs_tol=1e-6, description="motor work [J], W_m = int T_m omega dt")


class Motor(_MotorStates):
    """Constant power with a torque cap: T_m(omega) = min(T_max, P_m / omega) [N.m].

    The torque rate is dT_m/dt = -P_m omega_dot / omega^2 [N.m/s] in the
    constant-power region (omega > P_m / T_max) and 0 on the cap; at or below
    zero speed the torque is the cap. The work W_m = int T_m omega dt [J] is
    integrated as a state (the energy-balance KPI of MODEL.md 12).
    """

    rated_power = Parameter(key="rated_power")
    torque_max = Parameter(key="torque_max")

    speed = Input("rad/s", description="motor (rotor) speed [rad/s], omega, positive forward")
    acceleration = Input("rad/s2", description="motor angular acceleration [rad/s2], omega_dot")

    torque = Output("N.m", depends_on=("speed",),
                    description="motor torque on the rotor [N.m], T_m = min(T_max, P_m / omega)")
    torque_rate = Output("N.m/s", depends_on=("speed", "acceleration"),
                         description="torque rate [N.m/s], dT_m/dt = -P_m omega_dot / omega^2 "
                                     "(0 on the torque cap)")
    work = Output("J", description="motor work [J], W_m = int T_m omega dt (the state)")

    def setup(self) -> None:
        self._P = self.rated_power
        self._T_max = self.torque_max

    def outputs(self, t, x, u):
        w = u[0]
        return (physics.motor_torque(w, self._P, self._T_max),
                physics.motor_torque_rate(w, u[1], self._P, self._T_max),
                x[0])

    def derivatives(self, t, x, u):
        w = u[0]
        return (physics.motor_torque(w, self._P, self._T_max) * w,)
