"""Design model and closed-form reference trajectories of the downshift controller.

This module holds the model-based part of the sliding-mode controller of
MODEL.md sections 7 and 9, as plain-float code with no dependency on the block
framework:

* :class:`DesignModel`: the controller's own copy of the plant constants and
  the design-model quantities derived from them: the free motor acceleration
  ``alpha_free(omega)``, the input gains b1 and b2 of M-10 (phases (a) and (c),
  signs corrected by E-4/E-5), the effective area A_eff of the reduced
  phase-(b) model (section 7.3), the locked-clutch torque T_cl,req and the
  breakaway pressure p_bk (M-15), the locked-1st-gear brake holding torque
  T_hold (section 9) and the PWM valve coefficients K1, K2 (M-5).
* The reference trajectories, each a pure function of a coefficient tuple (so
  that a controller can keep the tuple in its plain-value memory) and a small
  class wrapping it:

  - :class:`SpeedHermite` (M-17), phase (a): cubic Hermite on motor speed;
  - :class:`MinimumJerk` (M-18), phase (b): quintic minimum-jerk piston position;
  - :class:`SpeedRamp` (M-19), phase (c): quadratic motor speed, whose duration
    T_c comes from the fixed-point iteration :func:`phase_c_duration`.

Units are SI. Speeds are positive forward (rad/s); the piston coordinate x_c is
positive toward brake pack B, 0 at contact with pack C, h_p at contact with
pack B (m); pressures are gauge (Pa). Reference times ``t_rel`` are measured
from the phase start (s).
"""
from __future__ import annotations

import math
from typing import Mapping

from . import physics

__all__ = [
    "DesignModel",
    "SpeedHermite", "MinimumJerk", "SpeedRamp",
    "hermite_coefficients", "hermite_speed",
    "minimum_jerk", "minimum_jerk_coefficients",
    "phase_c_duration", "ramp_coefficients", "ramp_speed",
    "PhaseCDurationError",
]


class PhaseCDurationError(ArithmeticError):
    """The fixed-point iteration M-19 for T_c did not converge or gave T_c <= 0."""


# ----------------------------------------------------------------------------- design model
class DesignModel:
    """Plant constants as the controller believes them, and the M-10/M-15/7.3 quantities.

    Build it with :meth:`from_parameters` from a mapping keyed like
    ``blocks/data/nominal.toml`` (hydraulics, friction, driveline, vehicle and
    motor keys). The driveline model is the rigid M-4 with the vehicle inertia
    J2 = m_v r_w^2 / i0^2 at the output shaft and the road load
    T_fo = T_f / i0 at the output shaft (E-14).

    Attributes (plain floats, SI): ``k, a11, a12, a21, a22``; ``J11, J12, J22``
    [kg.m2] and ``det`` [kg2.m4]; ``J_2nd, J_1st`` [kg.m2] (see below);
    ``T_fo`` [N.m]; ``A_c, A_b`` [m2]; ``R_e`` [m]; ``clutch_gain = mu z_cl R_e``
    and ``brake_gain = mu z_br R_e`` [m]; ``b1 = J22/det`` [1/(kg.m2)];
    ``g_br`` [rad/s2 per N.m], the motor acceleration per N.m of brake torque
    with the clutch open.

    ``J_2nd = J11 + 2 J12 + J22`` is the inertia of locked 2nd gear referred to
    the (common) shaft speed; ``J_1st = (1+k)^2 J11 + 2(1+k) J12 + J22`` is the
    inertia of locked 1st gear referred to the output shaft.
    """

    #: nominal-set keys the design model reads
    KEYS = (
        "piston_inner_radius", "piston_outer_radius", "seal_friction_coefficient", "seal_width",
        "dead_volume", "piston_mass", "return_spring_stiffness", "return_spring_preload",
        "free_travel", "piston_damping", "oil_density", "bulk_modulus", "valve_flow_area",
        "sqrt_regularisation_pressure", "drain_pressure",
        "disk_inner_radius", "disk_outer_radius", "friction_coefficient",
        "clutch_friction_pairs", "brake_friction_pairs",
        "teeth_ratio", "motor_rotor_inertia", "sun_inertia", "ring_inertia",
        "planet_spin_inertia", "planet_mass", "carrier_radius", "carrier_inertia",
        "vehicle_mass", "wheel_radius", "final_drive_ratio", "road_load_torque",
        "rated_power", "torque_max",
    )

    def __init__(self, *, piston_inner_radius, piston_outer_radius, seal_friction_coefficient,
                 seal_width, dead_volume, piston_mass, return_spring_stiffness,
                 return_spring_preload, free_travel, piston_damping, oil_density, bulk_modulus,
                 valve_flow_area, sqrt_regularisation_pressure, drain_pressure,
                 disk_inner_radius, disk_outer_radius, friction_coefficient,
                 clutch_friction_pairs, brake_friction_pairs,
                 teeth_ratio, motor_rotor_inertia, sun_inertia, ring_inertia,
                 planet_spin_inertia, planet_mass, carrier_radius, carrier_inertia,
                 vehicle_mass, wheel_radius, final_drive_ratio, road_load_torque,
                 rated_power, torque_max):
        f = float
        # hydraulics
        self.V0 = f(dead_volume)
        self.m_c = f(piston_mass)
        self.k_c = f(return_spring_stiffness)
        self.x_c0 = f(return_spring_preload)
        self.h_p = f(free_travel)
        self.c_c = f(piston_damping)
        self.rho = f(oil_density)
        self.beta = f(bulk_modulus)
        self.CdAd = f(valve_flow_area)
        self.dp_reg = f(sqrt_regularisation_pressure)
        self.p0 = f(drain_pressure)
        self.A_c = physics.annular_area(f(piston_inner_radius), f(piston_outer_radius))
        self.A_b = physics.pressure_area(f(piston_inner_radius), f(piston_outer_radius),
                                         f(seal_friction_coefficient), f(seal_width))
        # friction
        self.R_e = physics.effective_friction_radius(f(disk_inner_radius), f(disk_outer_radius))
        self.mu = f(friction_coefficient)
        self.clutch_gain = self.mu * f(clutch_friction_pairs) * self.R_e
        self.brake_gain = self.mu * f(brake_friction_pairs) * self.R_e
        # driveline + vehicle
        self.k = f(teeth_ratio)
        self.a11, self.a12, self.a21, self.a22 = physics.planetary_coefficients(self.k)
        J2 = physics.vehicle_inertia_at_output(f(vehicle_mass), f(wheel_radius), f(final_drive_ratio))
        self.J2 = J2
        self.J11, self.J12, self.J22 = physics.mass_matrix(
            self.k, f(motor_rotor_inertia), f(sun_inertia), f(ring_inertia), f(planet_spin_inertia),
            f(planet_mass), f(carrier_radius), f(carrier_inertia), J2)
        self.det = self.J11 * self.J22 - self.J12 * self.J12
        self.T_fo = f(road_load_torque) / f(final_drive_ratio)
        self.J_2nd = self.J11 + 2.0 * self.J12 + self.J22
        i1 = 1.0 + self.k
        self.J_1st = i1 * i1 * self.J11 + 2.0 * i1 * self.J12 + self.J22
        # motor
        self.P_m = f(rated_power)
        self.T_max = f(torque_max)
        # design-model gains
        self.b1 = self.J22 / self.det
        self.g_br = (self.a12 * self.J12 - self.a11 * self.J22) / self.det
        self.g_cl = self.a12 * (self.J12 + self.J22) / self.det   # motor accel per N.m of clutch torque released
        if not (self.det > 0.0 and self.A_b > 0.0 and self.V0 > 0.0 and self.beta > 0.0):
            raise ValueError("design model: the mass matrix, the pressure area A_b, the dead volume "
                             "and the bulk modulus must be positive")

    @classmethod
    def from_parameters(cls, values: Mapping[str, float]) -> "DesignModel":
        """Build from a mapping with (at least) the keys in :attr:`KEYS`."""
        missing = [key for key in cls.KEYS if key not in values]
        if missing:
            raise KeyError(f"design model: missing parameter(s) {', '.join(missing)}")
        return cls(**{key: float(values[key]) for key in cls.KEYS})

    # ---------------------------------------------------------------- motor and driveline
    def motor_torque(self, omega: float) -> float:
        """Motor torque map T_m(omega) = min(T_max, P_m/omega) [N.m]."""
        return physics.motor_torque(omega, self.P_m, self.T_max)

    def alpha_free(self, omega: float) -> float:
        """Motor acceleration [rad/s2] with both clutch and brake open, at motor speed
        ``omega`` [rad/s]: [J22 T_m(omega) + J12 T_fo]/det (section 9)."""
        return (self.J22 * self.motor_torque(omega) + self.J12 * self.T_fo) / self.det

    def clutch_torque_required(self, motor_torque: float) -> float:
        """Locked-clutch constraint torque T_cl,req [N.m] in locked 2nd gear (M-15 closed
        form): [T_m - (J11 + J12) omega_dot]/a12 with omega_dot = (T_m - T_fo)/J_2nd.
        Positive when the clutch holds the ring against positive slip."""
        omega_dot = (motor_torque - self.T_fo) / self.J_2nd
        return (motor_torque - (self.J11 + self.J12) * omega_dot) / self.a12

    def breakaway_pressure(self, motor_torque: float) -> float:
        """Clutch breakaway pressure p_bk [Pa] (M-15): the chamber pressure at which the
        quasi-static clutch capacity mu z_cl R_e (k_c x_c0 - p_c A_b) falls to |T_cl,req|."""
        t_req = abs(self.clutch_torque_required(motor_torque))
        return (self.k_c * self.x_c0 - t_req / self.clutch_gain) / self.A_b

    def brake_holding_torque(self, omega: float) -> float:
        """|T_br| [N.m] the brake must hold in locked 1st gear at motor speed ``omega``
        (section 9): |[T_m - ((1+k) J11 + J12) omega_o_dot]/a11| with
        omega_o_dot = ((1+k) T_m - T_fo)/J_1st."""
        t_m = self.motor_torque(omega)
        i1 = 1.0 + self.k
        omega_o_dot = (i1 * t_m - self.T_fo) / self.J_1st
        return abs((t_m - (i1 * self.J11 + self.J12) * omega_o_dot) / self.a11)

    # ---------------------------------------------------------------- hydraulics
    def chamber_volume(self, x_c: float) -> float:
        """V_c = V0 + A_c x_c [m3] (E-5), at piston position ``x_c`` [m]."""
        return self.V0 + self.A_c * x_c

    def valve(self, p_s: float, p_c: float) -> tuple[float, float]:
        """(K1, K2) [m3/s] of M-5 at supply ``p_s`` and chamber ``p_c`` pressures [Pa]:
        the mean chamber inflow is K1 * duty - K2."""
        return physics.valve_coefficients(p_s, p_c, self.p0, self.CdAd, self.rho, self.dp_reg)

    def b2_phase_a(self, chamber_volume: float) -> float:
        """b2 of M-10 in phase (a) [rad/(s2.m3)]:
        + mu z_cl R_e A_b beta_e a12 (J12 + J22) / (V_c det) (sign corrected, E-4).
        Motor jerk per m3/s of net chamber inflow; positive."""
        return self.clutch_gain * self.A_b * self.beta * self.g_cl / chamber_volume

    def b2_phase_c(self, chamber_volume: float) -> float:
        """b2 of M-10 in phase (c) [rad/(s2.m3)]:
        + mu z_br R_e A_b beta_e (a12 J12 - a11 J22) / (V_c det) (volume corrected, E-5).
        Motor jerk per m3/s of net chamber inflow; positive."""
        return self.brake_gain * self.A_b * self.beta * self.g_br / chamber_volume

    def effective_area(self, chamber_volume: float) -> float:
        """A_eff = A_c + V_c k_c/(beta_e A_b) [m2] of the reduced phase-(b) model (7.3):
        A_eff * x_c_dot = K1 duty - K2."""
        return self.A_c + chamber_volume * self.k_c / (self.beta * self.A_b)

    def piston_acceleration(self, p_c: float, x_c: float, v_c: float) -> float:
        """Model piston acceleration [m/s2] in free travel (7.2):
        (p_c A_b - c_c v_c - k_c (x_c0 + x_c)) / m_c."""
        return (p_c * self.A_b - self.c_c * v_c - self.k_c * (self.x_c0 + x_c)) / self.m_c


# ----------------------------------------------------------------------------- phase (a): M-17
def hermite_coefficients(omega0: float, alpha0: float, omega1: float, alpha1: float,
                         duration: float) -> tuple[float, float, float, float, float, float, float]:
    """Coefficients of the phase-(a) cubic Hermite M-17 from (omega0 [rad/s], alpha0
    [rad/s2]) at t_rel = 0 to (omega1, alpha1) at t_rel = duration [s].

    Returns the tuple (omega0, alpha0, c2, c3, omega1, alpha1, duration) with
    omega* = omega0 + alpha0 t + c2 t^2 + c3 t^3 on [0, duration]."""
    T = float(duration)
    if not T > 0.0:
        raise ValueError(f"phase (a) reference: duration {T} s must be positive")
    D = omega1 - omega0 - alpha0 * T
    dA = (alpha1 - alpha0) * T
    c3 = (dA - 2.0 * D) / T**3
    c2 = (3.0 * D - dA) / T**2
    return (float(omega0), float(alpha0), c2, c3, float(omega1), float(alpha1), T)


def hermite_speed(coeffs: tuple, t_rel: float) -> tuple[float, float, float]:
    """(omega*, omega_dot*, omega_ddot*) [rad/s, rad/s2, rad/s3] of M-17 at ``t_rel`` [s]
    after the phase start; for t_rel > duration the end acceleration alpha1 is held
    (omega_ddot* = 0); for t_rel < 0 the start values are returned."""
    w0, a0, c2, c3, w1, a1, T = coeffs
    if t_rel >= T:
        return w1 + a1 * (t_rel - T), a1, 0.0
    if t_rel <= 0.0:
        t_rel = 0.0
    t = t_rel
    return (w0 + t * (a0 + t * (c2 + t * c3)),
            a0 + t * (2.0 * c2 + 3.0 * c3 * t),
            2.0 * c2 + 6.0 * c3 * t)


class SpeedHermite:
    """Phase-(a) motor-speed reference M-17; ``ref(t_rel) -> (w, w_dot, w_ddot)``.

    ``coefficients`` is a plain tuple (see :func:`hermite_coefficients`) and
    ``SpeedHermite.from_tuple(c)`` rebuilds the reference from it."""

    __slots__ = ("coefficients",)

    def __init__(self, omega0: float, alpha0: float, omega1: float, alpha1: float, duration: float):
        self.coefficients = hermite_coefficients(omega0, alpha0, omega1, alpha1, duration)

    @classmethod
    def from_tuple(cls, coefficients: tuple) -> "SpeedHermite":
        obj = cls.__new__(cls)
        obj.coefficients = tuple(float(c) for c in coefficients)
        return obj

    @classmethod
    def for_phase_a(cls, model: DesignModel, omega0: float, alpha0: float, target_speed: float,
                    duration: float) -> "SpeedHermite":
        """The M-17 reference of phase (a): from the measured (omega0, alpha0) at t_a0 to
        (omega_a, alpha_free(omega_a)) after T_a, so that the clutch torque reaches 0
        without a step at the end of (a)."""
        return cls(omega0, alpha0, target_speed, model.alpha_free(target_speed), duration)

    def __call__(self, t_rel: float) -> tuple[float, float, float]:
        return hermite_speed(self.coefficients, t_rel)


# ----------------------------------------------------------------------------- phase (b): M-18
def minimum_jerk_coefficients(x0: float, x1: float, duration: float) -> tuple[float, float, float]:
    """(x0, h, T) of the quintic M-18 from x0 [m] to x1 [m] over ``duration`` [s], h = x1 - x0."""
    T = float(duration)
    if not T > 0.0:
        raise ValueError(f"phase (b) reference: duration {T} s must be positive")
    return (float(x0), float(x1) - float(x0), T)


def minimum_jerk(coeffs: tuple, t_rel: float) -> tuple[float, float, float, float]:
    """(x*, v*, a*, j*) [m, m/s, m/s2, m/s3] of M-18 at ``t_rel`` [s]; sigma = t_rel/T is
    clamped to [0, 1] (the reference rests at x0 before and at x0 + h after)."""
    x0, h, T = coeffs
    s = t_rel / T
    if s <= 0.0:
        return x0, 0.0, 0.0, 0.0
    if s >= 1.0:
        return x0 + h, 0.0, 0.0, 0.0
    s2 = s * s
    return (x0 + h * s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
            h / T * s2 * (30.0 - 60.0 * s + 30.0 * s2),
            h / (T * T) * s * (60.0 - 180.0 * s + 120.0 * s2),
            h / (T * T * T) * (60.0 - 360.0 * s + 360.0 * s2))


class MinimumJerk:
    """Phase-(b) piston-position reference M-18; ``ref(t_rel) -> (x, v, a, j)``.

    Peak velocity 1.875 h/T at t_rel = T/2; zero velocity and acceleration at both ends."""

    __slots__ = ("coefficients",)

    def __init__(self, x0: float, x1: float, duration: float):
        self.coefficients = minimum_jerk_coefficients(x0, x1, duration)

    @classmethod
    def from_tuple(cls, coefficients: tuple) -> "MinimumJerk":
        obj = cls.__new__(cls)
        obj.coefficients = tuple(float(c) for c in coefficients)
        return obj

    @property
    def peak_velocity(self) -> float:
        """1.875 h/T [m/s]."""
        return 1.875 * self.coefficients[1] / self.coefficients[2]

    def __call__(self, t_rel: float) -> tuple[float, float, float, float]:
        return minimum_jerk(self.coefficients, t_rel)


# ----------------------------------------------------------------------------- phase (c): M-19
def phase_c_duration(model: DesignModel, omega_c0: float, alpha_c0: float, omega_o0: float,
                     alpha_o0: float, capacity_reserve: float, *, initial_guess: float = 0.1,
                     tol: float = 1e-9, max_iter: int = 200) -> tuple[float, float, float, int]:
    """Fixed-point iteration M-19 for the phase-(c) duration.

    From the measurements at t_c0 (motor speed ``omega_c0`` [rad/s] and
    acceleration ``alpha_c0`` [rad/s2], output speed ``omega_o0`` [rad/s] and
    acceleration ``alpha_o0`` [rad/s2]) and lambda_h = ``capacity_reserve``, iterate::

        omega_sync = (1+k)(omega_o0 + alpha_o0 T_c)
        alpha_c1   = alpha_free(omega_sync) + g_br lambda_h T_hold(omega_sync)
        T_c        = 2 (omega_sync - omega_c0) / (alpha_c0 + alpha_c1)

    from T_c = ``initial_guess`` until |Delta T_c| < ``tol``.

    Returns (T_c [s], omega_sync [rad/s], alpha_c1 [rad/s2], iterations).
    Raises :class:`PhaseCDurationError` if it does not converge or T_c <= 0
    (motor already above the synchronous speed, or alpha_c0 + alpha_c1 <= 0).
    """
    i1 = 1.0 + model.k
    T_c = float(initial_guess)
    for it in range(1, max_iter + 1):
        omega_sync = i1 * (omega_o0 + alpha_o0 * T_c)
        alpha_c1 = model.alpha_free(omega_sync) + model.g_br * capacity_reserve * model.brake_holding_torque(omega_sync)
        denom = alpha_c0 + alpha_c1
        if not denom > 0.0:
            raise PhaseCDurationError(f"phase (c) reference: alpha_c0 + alpha_c1 = {denom:g} rad/s2 is not positive")
        T_new = 2.0 * (omega_sync - omega_c0) / denom
        if not (T_new > 0.0 and math.isfinite(T_new)):
            raise PhaseCDurationError(
                f"phase (c) reference: T_c = {T_new:g} s (motor speed {omega_c0:g} rad/s is not below "
                f"the synchronous speed {omega_sync:g} rad/s)")
        if abs(T_new - T_c) < tol:
            T_c = T_new
            omega_sync = i1 * (omega_o0 + alpha_o0 * T_c)
            alpha_c1 = (model.alpha_free(omega_sync)
                        + model.g_br * capacity_reserve * model.brake_holding_torque(omega_sync))
            return T_c, omega_sync, alpha_c1, it
        T_c = T_new
    raise PhaseCDurationError(f"phase (c) reference: T_c iteration did not converge in {max_iter} steps")


def ramp_coefficients(omega_c0: float, alpha_c0: float, alpha_c1: float,
                      duration: float) -> tuple[float, float, float, float]:
    """(omega_c0, alpha_c0, alpha_c1, T_c) of the phase-(c) quadratic speed reference."""
    T = float(duration)
    if not T > 0.0:
        raise ValueError(f"phase (c) reference: duration {T} s must be positive")
    return (float(omega_c0), float(alpha_c0), float(alpha_c1), T)


def ramp_speed(coeffs: tuple, t_rel: float) -> tuple[float, float, float]:
    """(omega*, omega_dot*, omega_ddot*) of M-19 at ``t_rel`` [s] after t_c0: the
    acceleration ramps linearly from alpha_c0 to alpha_c1 over T_c, then alpha_c1 is held."""
    w0, a0, a1, T = coeffs
    if t_rel >= T:
        return w0 + 0.5 * (a0 + a1) * T + a1 * (t_rel - T), a1, 0.0
    if t_rel <= 0.0:
        t_rel = 0.0
    r = (a1 - a0) / T
    return w0 + t_rel * (a0 + 0.5 * r * t_rel), a0 + r * t_rel, r


class SpeedRamp:
    """Phase-(c) motor-speed reference M-19; ``ref(t_rel) -> (w, w_dot, w_ddot)``.

    Build it with :meth:`for_phase_c` (runs the T_c iteration); ``omega_sync``
    and ``iterations`` record the iteration's result (not part of the tuple)."""

    __slots__ = ("coefficients", "omega_sync", "iterations")

    def __init__(self, omega_c0: float, alpha_c0: float, alpha_c1: float, duration: float):
        self.coefficients = ramp_coefficients(omega_c0, alpha_c0, alpha_c1, duration)
        self.omega_sync = omega_c0 + 0.5 * (alpha_c0 + alpha_c1) * duration
        self.iterations = 0

    @classmethod
    def from_tuple(cls, coefficients: tuple) -> "SpeedRamp":
        w0, a0, a1, T = (float(c) for c in coefficients)
        return cls(w0, a0, a1, T)

    @classmethod
    def for_phase_c(cls, model: DesignModel, omega_c0: float, alpha_c0: float, omega_o0: float,
                    alpha_o0: float, capacity_reserve: float, **kwargs) -> "SpeedRamp":
        T_c, omega_sync, alpha_c1, it = phase_c_duration(model, omega_c0, alpha_c0, omega_o0, alpha_o0,
                                                         capacity_reserve, **kwargs)
        obj = cls(omega_c0, alpha_c0, alpha_c1, T_c)
        obj.omega_sync = omega_sync
        obj.iterations = it
        return obj

    @property
    def duration(self) -> float:
        return self.coefficients[3]

    def __call__(self, t_rel: float) -> tuple[float, float, float]:
        return ramp_speed(self.coefficients, t_rel)
