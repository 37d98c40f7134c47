"""Closed-form relations of MODEL.md shared by plant blocks and the model-based controller.

All functions take and return plain floats in SI units. Pressures are gauge
pressures; see MODEL.md section 0 for the sign conventions.
"""
from __future__ import annotations

import math


def signed_sqrt(dp: float, dp_reg: float) -> float:
    """Regularised signed square root dp / (dp^2 + dp_reg^2)^(1/4) [sqrt(Pa)] (MODEL.md 4.1).

    Tends to sign(dp) * sqrt(|dp|) for |dp| >> dp_reg and is smooth through 0."""
    return dp / math.sqrt(math.sqrt(dp * dp + dp_reg * dp_reg))


def softplus(x: float, width: float) -> float:
    """Smooth max(0, x) with transition width ``width`` (same unit as x)."""
    z = x / width
    if z > 30.0:
        return x
    if z < -30.0:
        return width * math.exp(z)
    return width * math.log1p(math.exp(z))


def valve_coefficients(p_s: float, p_c: float, p_0: float, flow_area: float, density: float,
                       dp_reg: float) -> tuple[float, float]:
    """(K1, K2) [m3/s] of the PWM-averaged 3-way on-off valve, M-5: Q_c = K1 * duty - K2.

    ``flow_area`` is CdAd [m2]; K1 = CdAd sqrt(2/rho) [sqrt~(p_s-p_c) + sqrt~(p_c-p_0)],
    K2 = CdAd sqrt(2/rho) sqrt~(p_c-p_0)."""
    g = flow_area * math.sqrt(2.0 / density)
    out = signed_sqrt(p_c - p_0, dp_reg)
    return g * (signed_sqrt(p_s - p_c, dp_reg) + out), g * out


def annular_area(r_inner: float, r_outer: float) -> float:
    """pi (r_outer^2 - r_inner^2) [m2]; the piston area A_c."""
    return math.pi * (r_outer**2 - r_inner**2)


def pressure_area(r_inner: float, r_outer: float, seal_friction: float, seal_width: float) -> float:
    """A_b = A_c - 2 pi mu_seal b_c (R1c + R2c) [m2]: piston area net of the
    pressure-proportional seal friction (M-7)."""
    return annular_area(r_inner, r_outer) - 2.0 * math.pi * seal_friction * seal_width * (r_inner + r_outer)


def effective_friction_radius(r_inner: float, r_outer: float) -> float:
    """Uniform-pressure effective radius R_e = (2/3)(R2^3 - R1^3)/(R2^2 - R1^2) [m] (M-9)."""
    return 2.0 / 3.0 * (r_outer**3 - r_inner**3) / (r_outer**2 - r_inner**2)


def planetary_coefficients(k: float) -> tuple[float, float, float, float]:
    """(a11, a12, a21, a22) of M-1/M-2 for ring/sun teeth ratio k:
    omega_ring = a11 omega_sun + a12 omega_carrier, omega_planet = a21 omega_sun + a22 omega_carrier."""
    return -1.0 / k, (k + 1.0) / k, -2.0 / (k - 1.0), (k + 1.0) / (k - 1.0)


def vehicle_inertia_at_output(vehicle_mass: float, wheel_radius: float, final_drive: float) -> float:
    """J2 = m_v r_w^2 / i0^2 [kg.m2]: vehicle mass reflected to the output shaft."""
    return vehicle_mass * wheel_radius**2 / final_drive**2


def mass_matrix(k: float, J1: float, Js: float, Jr: float, Jp: float, m_pl: float, r_c: float,
                Jc: float, J2: float) -> tuple[float, float, float]:
    """(J11, J12, J22) [kg.m2] of M-4 in the coordinates (theta_sun, theta_carrier),
    with the corrected J11 (E-1). J2 is the inertia at the output shaft beyond the
    carrier (the vehicle's, or 0 for the gearset alone)."""
    a11, a12, a21, a22 = planetary_coefficients(k)
    J11 = J1 + Js + Jr * a11**2 + Jp * a21**2
    J12 = Jr * a11 * a12 + Jp * a21 * a22
    J22 = Jr * a12**2 + Jp * a22**2 + m_pl * r_c**2 + Jc + J2
    return J11, J12, J22


def motor_torque(speed: float, rated_power: float, torque_max: float) -> float:
    """T_m = min(T_max, P_m / omega) [N.m] for omega > 0 (constant power with a torque cap)."""
    if speed <= rated_power / torque_max:
        return torque_max
    return rated_power / speed


def motor_torque_rate(speed: float, acceleration: float, rated_power: float, torque_max: float) -> float:
    """dT_m/dt [N.m/s]: -P_m omega_dot / omega^2 in the constant-power region, 0 on the cap."""
    if speed <= rated_power / torque_max:
        return 0.0
    return -rated_power * acceleration / (speed * speed)
