"""Hydraulic blocks (MODEL.md section 4) against hand values and the step test of section 11.

Expected values are computed here from the formulas and numbers of MODEL.md
(sections 4, 10, 11), not through the blocks' own helpers.
"""
import math

import numpy as np
import pytest

from blocks import ParameterError
from blocks.library import physics
from blocks.library.hydraulics import Chamber, OnOffValve, Piston, SupplyLine, hydraulic_unit
from blocks.parameters import nominal_parameters
from blocks.system import System, flatten

P = nominal_parameters()
G = 1.60e-5 * math.sqrt(2.0 / 875.0)   # CdAd sqrt(2/rho) [m3/s per sqrt(Pa)]
DP_R = 1.0e3                           # Delta p_r [Pa]


@pytest.fixture
def valve():
    return OnOffValve("valve", P)


@pytest.fixture
def piston():
    return Piston("piston", P)


@pytest.fixture
def supply():
    return SupplyLine("supply", P)


# ---------------------------------------------------------------------------------- valve
def test_valve_fills_at_full_duty(valve):
    p_s, p_c = 2.0e6, 0.5e6
    q_in, q_out, q_c = valve.outputs(0.0, (), (1.0, p_s, p_c))
    assert q_out == 0.0
    assert q_c > 0.0
    # regularisation error of sqrt~ relative to sqrt: below (Delta p_r/dp)^2 / 4
    assert q_c == pytest.approx(G * math.sqrt(p_s - p_c), rel=(DP_R / (p_s - p_c)) ** 2)
    assert q_in == q_c


def test_valve_drains_at_zero_duty(valve):
    p_s, p_c = 2.0e6, 1.0e6
    q_in, q_out, q_c = valve.outputs(0.0, (), (0.0, p_s, p_c))
    assert q_in == 0.0
    assert q_c < 0.0
    assert -q_c == pytest.approx(G * math.sqrt(p_c), rel=(DP_R / p_c) ** 2)
    assert q_out == -q_c


def test_valve_matches_k1_k2_form_and_clips_duty(valve):
    p_s, p_c, tau = 1.7e6, 0.6e6, 0.37
    k1, k2 = physics.valve_coefficients(p_s, p_c, 0.0, 1.60e-5, 875.0, DP_R)
    q_in, q_out, q_c = valve.outputs(0.0, (), (tau, p_s, p_c))
    assert q_c == pytest.approx(k1 * tau - k2, rel=1e-12)
    assert q_in - q_out == pytest.approx(q_c, rel=1e-15)
    assert valve.outputs(0.0, (), (1.4, p_s, p_c)) == valve.outputs(0.0, (), (1.0, p_s, p_c))
    assert valve.outputs(0.0, (), (-0.2, p_s, p_c)) == valve.outputs(0.0, (), (0.0, p_s, p_c))


@pytest.mark.parametrize("p_s, p_c", [(2.0e6, 0.8e6), (2.0e6, 0.3e6), (1.2e6, 1.1e6)])
def test_valve_duty_equilibrium(valve, p_s, p_c):
    """MODEL.md 4.1: at (p_c - p0)/(p_s - p_c) = (tau/(1-tau))^2 the net flow vanishes.

    With sqrt~(d) = sqrt(d) (1 + (r/d)^2)^(-1/4) = sqrt(d) (1 - eps(d)),
    0 <= eps(d) <= (r/d)^2/4, and tau sqrt(a) = (1 - tau) sqrt(b) (a = p_s - p_c,
    b = p_c - p0): Q_c = G tau sqrt(a) (eps(b) - eps(a)), so
    |Q_c| <= G tau sqrt(a) (r / min(a, b))^2 / 4."""
    a, b = p_s - p_c, p_c
    tau = math.sqrt(b) / (math.sqrt(a) + math.sqrt(b))
    assert b / a == pytest.approx((tau / (1.0 - tau)) ** 2, rel=1e-12)
    q_c = valve.outputs(0.0, (), (tau, p_s, p_c))[2]
    bound = G * tau * math.sqrt(a) * (DP_R / min(a, b)) ** 2 / 4.0
    assert abs(q_c) <= bound
    k1 = G * (math.sqrt(a) + math.sqrt(b))
    assert abs(q_c) / k1 < 1e-4          # the bound itself is tiny relative to K1
    # ... and the check discriminates: a duty off by 1e-3 gives far more than the bound
    assert abs(valve.outputs(0.0, (), (tau + 1e-3, p_s, p_c))[2]) > 10.0 * bound


def test_valve_flow_reverses_smoothly(valve):
    """sqrt~ is odd and smooth: back-flow into the supply when p_c > p_s at full duty."""
    q_fwd = valve.outputs(0.0, (), (1.0, 1.0e6, 0.9e6))[0]
    q_rev = valve.outputs(0.0, (), (1.0, 0.9e6, 1.0e6))[0]
    assert q_rev == pytest.approx(-q_fwd, rel=1e-14)
    q_zero = valve.outputs(0.0, (), (1.0, 1.0e6, 1.0e6))[0]
    assert q_zero == 0.0
    # slope at zero: G / sqrt(Delta p_r)
    dq = valve.outputs(0.0, (), (1.0, 1.0e6 + 1.0, 1.0e6))[0]
    assert dq == pytest.approx(G / math.sqrt(DP_R), rel=1e-6)


# ---------------------------------------------------------------------------- relief / supply
K_S = 0.70 * math.pi**2 * 0.010**3 * math.sin(math.radians(30.0)) / (4.0 * 1.043e4)
Q_P = 50.0 * 12.44e-6 * 0.90


def test_supply_derived_constants(supply):
    assert K_S == pytest.approx(8.28e-11, rel=1e-3)   # MODEL.md section 10
    assert supply.relief_coefficient == pytest.approx(K_S, rel=1e-12)
    assert supply.pump_delivery == pytest.approx(5.598e-4, rel=1e-12)
    assert supply.outputs(0.0, [2.0e6], [0.0])[2] == pytest.approx(Q_P, rel=1e-12)


def test_relief_closed_below_cracking(supply):
    p = 1.8e6
    q_s = supply.outputs(0.0, [p], [0.0])[1]
    # softplus(z w, w) = w log(1 + e^z) <= w e^z
    bound = K_S * 1.0e3 * math.exp((p - 1.90e6) / 1.0e3) * math.sqrt(2.0 / 875.0) * math.sqrt(p)
    assert 0.0 <= q_s <= bound
    assert bound < 1e-40


def test_relief_passes_pump_flow_at_2mpa(supply):
    q_s = supply.outputs(0.0, [2.0e6], [0.0])[1]
    assert q_s == pytest.approx(Q_P, rel=1e-3)
    # the hand formula of M-8 at 2 MPa (softplus = identity 1e5/1e3 = 100 widths above p_k)
    assert q_s == pytest.approx(K_S * 1.0e5 * math.sqrt(2.0 / 875.0) * math.sqrt(2.0e6), rel=1e-6)


def test_supply_initial_state_is_relief_equilibrium(supply):
    (p0,) = supply.initial_state()
    assert p0 == pytest.approx(1.999996e6, abs=0.5)      # MODEL.md section 11
    assert abs(supply.derivatives(0.0, [p0], [0.0])[0]) < 1e-3     # Pa/s
    # dp_s/dt = beta_e / V_y (Q_p - Q_in - Q_s) with a valve draw
    q_in = 3.0e-4
    assert supply.derivatives(0.0, [p0], [q_in])[0] == pytest.approx(-1.0e8 / 1.316e-3 * q_in, rel=1e-9)
    # without the pump the line settles at the drain pressure
    off = SupplyLine("off", P, pump_speed=0.0)
    assert off.initial_state() == [0.0]


# ---------------------------------------------------------------------------------- chamber
def test_chamber_pressure_rate():
    ch = Chamber("chamber", P)
    a_c = math.pi * (0.135**2 - 0.089**2)
    # filling with the piston moving toward B: V = V0 + A_c x, dp = beta/V (Q - A_c v)
    q, x, v = 1.0e-4, 2.0e-3, 0.01
    expected = 1.0e8 / (1.13e-4 + a_c * 2.0e-3) * (1.0e-4 - a_c * 0.01)
    assert expected == pytest.approx(-1.2586e8, rel=1e-4)
    assert ch.derivatives(0.0, [3.0e5], [q, x, v])[0] == pytest.approx(expected, rel=1e-12)
    # piston at rest at x = 0: dp = beta Q / V0
    assert ch.derivatives(0.0, [0.0], [2.0e-5, 0.0, 0.0])[0] == pytest.approx(1.0e8 * 2.0e-5 / 1.13e-4, rel=1e-12)
    # pack C compressed (x < 0): smaller volume, same formula
    assert ch.derivatives(0.0, [0.0], [1.0e-5, -2.5e-7, 0.0])[0] == pytest.approx(
        1.0e8 * 1.0e-5 / (1.13e-4 - a_c * 2.5e-7), rel=1e-12)
    assert ch.outputs(0.0, [1.23e6], [0.0, 0.0, 0.0]) == (1.23e6,)
    assert ch.initial_state() == [0.0]


# ----------------------------------------------------------------------------------- piston
def test_piston_derived_constants(piston):
    assert piston.piston_area == pytest.approx(0.032371, abs=5e-7)        # MODEL.md section 10
    assert piston.pressure_area == pytest.approx(0.031386, abs=5e-7)
    assert physics.effective_friction_radius(0.086, 0.119) == pytest.approx(0.10339, abs=5e-6)
    assert piston.contact_damping == pytest.approx(2.0 * 0.3 * math.sqrt(3.07e10 * 6.82), rel=1e-12)
    assert piston.contact_damping == pytest.approx(2.74e5, rel=2e-3)
    assert piston.rest_position == pytest.approx(-0.252e-6, abs=0.001e-6)
    # key pressures of MODEL.md section 5 follow from A_b
    assert 1.8445e6 * 4.2e-3 / piston.pressure_area == pytest.approx(0.2468e6, rel=2e-4)
    assert 1.8445e6 * 8.2e-3 / piston.pressure_area == pytest.approx(0.4819e6, rel=2e-4)


def test_piston_rest_equilibrium(piston):
    x0 = piston.initial_state()
    assert x0 == [pytest.approx(-1.8445e6 * 4.2e-3 / (3.07e10 + 1.8445e6), rel=1e-12), 0.0]
    assert piston.memory["contact"] == "C"
    dx, dv = piston.derivatives(0.0, x0, [0.0])
    assert dx == 0.0
    assert abs(dv) < 1e-9                        # m/s2 (forces ~ 8 kN balance to rounding)
    x_c, v, f_c, f_b = piston.outputs(0.0, x0, [0.0])
    assert (x_c, v, f_b) == (x0[0], 0.0, 0.0)
    # the pack carries the spring force less the pack deflection's share
    assert f_c == pytest.approx(1.8445e6 * (4.2e-3 + x0[0]), rel=1e-12)
    assert f_c == pytest.approx(7746.9, rel=1e-4)
    assert all(g > 0.0 for g in piston.event_indicators(0.0, x0, [0.0]))


def test_piston_quasi_static_clutch_force(piston):
    """On pack C at rest, F_C = k_c (x_c0 + x_c) - p_c A_b (MODEL.md section 5)."""
    p_c = 0.1e6
    a_b = math.pi * (0.135**2 - 0.089**2) - 2.0 * math.pi * 0.10 * 0.007 * (0.089 + 0.135)
    x_eq = -(1.8445e6 * 4.2e-3 - p_c * a_b) / (3.07e10 + 1.8445e6)
    _, dv = piston.derivatives(0.0, [x_eq, 0.0], [p_c])
    assert abs(dv) < 1e-9
    f_c = piston.outputs(0.0, [x_eq, 0.0], [p_c])[2]
    assert f_c == pytest.approx(1.8445e6 * (4.2e-3 + x_eq) - p_c * a_b, rel=1e-9)


def test_piston_free_travel_force_balance(piston):
    piston.memory["contact"] = "free"
    a_b = piston.pressure_area
    x, v, p = 2.0e-3, 0.017, 0.4e6
    expected = (p * a_b - 1500.0 * v - 1.8445e6 * (4.2e-3 + x)) / 6.82
    assert piston.derivatives(0.0, [x, v], [p]) == (v, pytest.approx(expected, rel=1e-12))
    assert piston.outputs(0.0, [x, v], [p])[2:] == (0.0, 0.0)


def test_piston_contact_events(piston):
    h, u = 4.0e-3, [0.3e6]
    assert piston.memory["contact"] == "C"
    # lift-off from pack C: pack_C indicator -x_c goes from > 0 to <= 0
    g_before = piston.event_indicators(0.0, [-1e-9, 0.02], u)
    g_after = piston.event_indicators(0.0, [1e-9, 0.02], u)
    assert g_before[0] > 0.0 >= g_after[0] and g_after[1] > 0.0
    assert piston.on_event(0.0, [1e-9, 0.02], u, "pack_C") is None
    assert piston.memory["contact"] == "free"
    assert all(g > 0.0 for g in piston.event_indicators(0.0, [1e-9, 0.02], u))
    # touch-down on pack B
    assert piston.event_indicators(0.0, [h + 1e-9, 0.017], u)[1] <= 0.0
    piston.on_event(0.0, [h + 1e-9, 0.017], u, "pack_B")
    assert piston.memory["contact"] == "B"
    assert all(g > 0.0 for g in piston.event_indicators(0.0, [h + 1e-9, 0.017], u))
    # inside the damping ramp: F_B = k_non pen + c_non (pen/delta_c) v
    c_non = 2.0 * 0.3 * math.sqrt(3.07e10 * 6.82)
    f_b = piston.outputs(0.0, [h + 1e-9, 0.017], u)[3]
    assert f_b == pytest.approx(3.07e10 * 1e-9 + c_non * 0.01 * 0.017, rel=1e-9)
    # past the ramp: full damping, and the pack force acts toward -x
    pen, v = 1.0e-6, -0.002
    f_b = piston.outputs(0.0, [h + pen, v], u)[3]
    assert f_b == pytest.approx(3.07e10 * pen + c_non * v, rel=1e-9)
    dv = piston.derivatives(0.0, [h + pen, v], u)[1]
    assert dv == pytest.approx((0.3e6 * piston.pressure_area - 1500.0 * v - 1.8445e6 * (4.2e-3 + h + pen) - f_b)
                               / 6.82, rel=1e-12)
    # a separating pack does not pull: the force clamps at zero
    assert piston.outputs(0.0, [h + 1e-8, -0.05], u)[3] == 0.0
    # lift-off from pack B, then touch-down on pack C
    assert piston.event_indicators(0.0, [h - 1e-9, -0.01], u)[1] <= 0.0
    piston.on_event(0.0, [h - 1e-9, -0.01], u, "pack_B")
    assert piston.memory["contact"] == "free"
    assert piston.event_indicators(0.0, [-1e-9, -0.01], u)[0] <= 0.0
    piston.on_event(0.0, [-1e-9, -0.01], u, "pack_C")
    assert piston.memory["contact"] == "C"
    f_c = piston.outputs(0.0, [-2.0e-7, -0.01], u)[2]
    assert f_c == pytest.approx(3.07e10 * 2.0e-7 + c_non * 0.01, rel=1e-9)
    assert piston.outputs(0.0, [-1.0e-8, 0.05], u)[2] == 0.0


def test_piston_memory_round_trip(piston):
    saved = piston.get_memory()
    piston.on_event(0.0, [1e-9, 0.0], [0.0], "pack_C")
    assert piston.memory["contact"] == "free"
    piston.set_memory(saved)
    assert piston.memory["contact"] == "C"


def test_unphysical_parameters_are_refused():
    with pytest.raises(ParameterError, match="piston_outer_radius"):
        Piston("p", P, piston_outer_radius=0.08)
    # each value inside its catalog range, together no pressure area left: A_c = 8.17e-3 m2 of a
    # 10 mm wide annulus, seal friction 2 pi mu_seal b_c (R1c + R2c) = 9.80e-3 m2
    with pytest.raises(ParameterError, match="A_b"):
        Piston("p", P, piston_inner_radius=0.125, seal_friction_coefficient=0.3, seal_width=0.02)
    with pytest.raises(ParameterError, match="piston_mass"):
        Piston("p", P, piston_mass=-1.0)
    with pytest.raises(ParameterError, match="pump_volumetric_efficiency"):
        SupplyLine("s", P, pump_volumetric_efficiency=1.2)


# ------------------------------------------------------------------------------------- unit
def test_unit_ports_and_rest_equilibrium():
    unit = hydraulic_unit()
    assert isinstance(unit, System) and unit.name == "hydraulics"
    assert unit.port_names("input") == ["duty_cycle"]
    assert unit.port_names("output") == ["chamber_pressure", "supply_pressure", "piston_position",
                                         "piston_velocity", "clutch_normal_force", "brake_normal_force"]
    flat = flatten(unit, allow_external_inputs=True)
    flat.set_external_inputs({"duty_cycle": 0.0})
    x0 = flat.initial_state()
    names = flat.state_names()
    assert x0[names.index("hydraulics.supply.state.pressure")] == pytest.approx(1.999996e6, abs=0.5)
    assert x0[names.index("hydraulics.piston.state.position")] == pytest.approx(-0.252e-6, abs=1e-9)
    dx = dict(zip(names, flat.derivatives(0.0, x0)))
    # at duty 0 and p_c = 0 nothing flows and nothing moves
    assert dx["hydraulics.chamber.state.pressure"] == 0.0
    assert dx["hydraulics.piston.state.position"] == 0.0
    assert abs(dx["hydraulics.piston.state.velocity"]) < 1e-9
    assert abs(dx["hydraulics.supply.state.pressure"]) < 1e-3
    sig = dict(zip(flat.signal_names, flat.evaluate(0.0, x0)))
    assert sig["hydraulics.piston.clutch_normal_force"] == pytest.approx(7746.9, rel=1e-4)
    # parameters pass through to the children
    slow = flatten(hydraulic_unit("h2", {**P, "pump_speed": 25.0}))
    assert [lf.block.pump_delivery for lf in slow.leaves if lf.path == "h2.supply"] == [pytest.approx(Q_P / 2)]


def test_charging_step_test():
    """MODEL.md section 11: tau = 1 from rest; t_C = 0.21 s, t_D = 0.24 s, p_s,min ~ 0.91 MPa."""
    from blocks.library.sources import constant
    from blocks.simulate import simulate

    model = System("step", [constant("duty", 1.0), hydraulic_unit()], [("duty.y", "hydraulics.duty_cycle")])
    res = simulate(model, 0.3)
    t = res.time
    x_c = res["step.hydraulics.piston_position"]
    p_c = res["step.hydraulics.chamber_pressure"]
    p_s = res["step.hydraulics.supply_pressure"]
    h_p = 4.0e-3
    # End of free travel. The piston hits pack B at ~17 mm/s and bounces twice
    # (contacts of ~50 and ~70 us, restitution ~0.4 with zeta_non = 0.3) before it
    # settles ~0.27 ms later; the first contact is the located pack_B event, the
    # 0.1 ms output grid sees only the settled contact. MODEL.md's t_C = 0.2100 s
    # is the grid value; the located first contact is 0.2097 s.
    contacts = [te for te, path, name in res.stats.events if name == "pack_B"]
    assert contacts and contacts[0] == pytest.approx(0.21, abs=0.01)
    assert contacts[0] == pytest.approx(0.2100, abs=1e-3)        # calibrated value, tighter
    t_c = t[np.argmax(x_c >= h_p)]
    assert x_c.max() >= h_p and t_c == pytest.approx(0.21, abs=0.01)
    assert contacts[0] <= t_c < contacts[0] + 1e-3
    # lift-off from pack C within the first millisecond
    assert t[np.argmax(x_c > 1e-6)] < 1e-3
    # chamber pressure within 2 % of 2 MPa from t_D on
    near = np.abs(p_c - 2.0e6) <= 0.02 * 2.0e6
    t_d = t[np.flatnonzero(~near)[-1] + 1]
    assert t_d == pytest.approx(0.24, abs=0.01)
    assert t_d == pytest.approx(0.2400, abs=1e-3)                 # calibrated value, tighter
    assert near[t >= t_d].all()
    assert p_c[-1] == pytest.approx(2.0e6, rel=1e-3)
    # the line sags to ~0.91 MPa during free travel, then recovers
    free = (x_c > 0.0) & (t < t_c)
    assert p_s[free].min() == pytest.approx(0.91e6, rel=0.03)
    assert p_s[-1] == pytest.approx(2.0e6, rel=1e-3)
    # the brake pack carries p_c A_b - k_c (x_c0 + h_p) at the end
    f_b = res["step.hydraulics.brake_normal_force"][-1]
    a_b = math.pi * (0.135**2 - 0.089**2) - 2.0 * math.pi * 0.10 * 0.007 * (0.089 + 0.135)
    assert f_b == pytest.approx(p_c[-1] * a_b - 1.8445e6 * 8.2e-3, rel=1e-3)
    assert res["step.hydraulics.clutch_normal_force"][-1] == 0.0
