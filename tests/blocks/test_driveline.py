"""The driveline blocks (planetary, gearset, motor, vehicle) against independent expectations.

Expected values come from MODEL.md (sections 2, 3, 7.4, 9, 10) or are derived
here from first principles (gear geometry, energy, the rigid M-4 assembled in
the test), not from the code under test.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blocks import BlockError, ParameterError, System, nominal_parameters, simulate
from blocks.library import physics
from blocks.library.gearset import Driveline, Gearset
from blocks.library.motor import Motor
from blocks.library.planetary import BRAKE, CLUTCH, LOCKED, kkt_solve, mode_label, tie_up_torques
from blocks.library.sources import table
from blocks.library.vehicle import Vehicle

P = nominal_parameters()
K = P["teeth_ratio"]
A11, A12 = -1.0 / K, (K + 1.0) / K
# clutch capacity per newton, mu z_cl R_e with R_e from M-9 (0.10339 m)
R_E = 2.0 / 3.0 * (0.119**3 - 0.086**3) / (0.119**2 - 0.086**2)
GAIN_CL = 0.13 * 6 * R_E
GAIN_BR = 0.13 * 8 * R_E
F_C_REST = P["return_spring_stiffness"] * P["return_spring_preload"]   # k_c x_c0, pack C at p_c = 0
OMEGA0 = 25.0 / 3.6 * 6.5 / 0.478                                       # 94.43 rad/s
J2 = 15000.0 * 0.478**2 / 6.5**2                                         # 81.119 kg.m2
T_FO = 760.0 / 6.5                                                       # 116.9 N.m

MODES = {"both_slipping": (1, 1), "clutch_locked": (LOCKED, 1), "brake_locked": (1, LOCKED),
         "reverse_slip": (-1, 1)}


def set_modes(block, clutch, brake):
    block.memory[CLUTCH] = clutch
    block.memory[BRAKE] = brake


def outputs(block, x, u, t=0.0):
    return dict(zip(block.output_specs, block.outputs(t, x, u)))


def rigid_mass_matrix(J2_extra):
    """M-4 assembled here from MODEL.md section 10 (corrected J11, E-1)."""
    J1, Js, Jr, Jp, m_pl, r_c, Jc = 0.43, 0.010, 0.12, 3.8e-4, 1.5, 0.0525, 0.030
    a21, a22 = -2.0 / (K - 1.0), (K + 1.0) / (K - 1.0)
    J11 = J1 + Js + Jr * A11**2 + Jp * a21**2
    J12 = Jr * A11 * A12 + Jp * a21 * a22
    J22 = Jr * A12**2 + Jp * a22**2 + m_pl * r_c**2 + Jc + J2_extra
    return np.array([[J11, J12], [J12, J22]])


def kinetic_energy_eq6(wt, wo, J2_extra):
    """Eq. 6 written out from the gear geometry (not from M-1/M-2 of the code)."""
    J1, Js, Jr, Jp, m_pl, r_c, Jc = 0.43, 0.010, 0.12, 3.8e-4, 1.5, 0.0525, 0.030
    wr = ((1 + K) * wo - wt) / K            # Willis: (w_s - w_c) = -k (w_r - w_c)
    wp = wo - 2.0 / (K - 1.0) * (wt - wo)   # sun/planet mesh, r_p = (k-1) r_s / 2
    return 0.5 * ((J1 + Js) * wt**2 + Jr * wr**2 + Jp * wp**2 + m_pl * (wo * r_c)**2 + (Jc + J2_extra) * wo**2)


@pytest.fixture
def rng():
    return np.random.default_rng(20160489)


@pytest.fixture
def driveline():
    return Driveline("driveline", P)


@pytest.fixture
def gearset():
    return Gearset("gearset", P)


# =============================================================== kinematics
def test_willis_equation_and_planet_speed(driveline, rng):
    for _ in range(20):
        wt, wo = rng.uniform(-400.0, 400.0, 2)
        y = outputs(driveline, [wt, wo, 0.0, 0.0, 0.0], [100.0, 1e3, 1e3])
        wr = y["ring_speed"]
        assert (wt - wo) == pytest.approx(-K * (wr - wo), rel=1e-12, abs=1e-9)
    # planet absolute speed from the two meshes (carrier frame): r_s (w_s - w_c) = -r_p (w_p - w_c),
    # r_r (w_r - w_c) = r_p (w_p - w_c), with r_r = k r_s and r_p = (k - 1) r_s / 2
    a11, a12, a21, a22 = physics.planetary_coefficients(K)
    r_s = 0.03
    r_p, r_r = (K - 1) * r_s / 2, K * r_s
    wt, wo = 250.0, 80.0
    wp = a21 * wt + a22 * wo
    wr = a11 * wt + a12 * wo
    assert r_s * (wt - wo) == pytest.approx(-r_p * (wp - wo), rel=1e-12)
    assert r_r * (wr - wo) == pytest.approx(r_p * (wp - wo), rel=1e-12)


def test_gear_ratios_of_the_locked_elements(driveline, rng):
    u = [300.0, 2000.0, 3000.0]
    set_modes(driveline, LOCKED, 1)
    y = outputs(driveline, [OMEGA0, OMEGA0, 0, 0, 0], u)
    assert y["motor_acceleration"] == y["output_acceleration"]          # ratio 1, exactly
    assert y["clutch_slip_power"] == 0.0
    set_modes(driveline, 1, LOCKED)
    wo = 90.0
    y = outputs(driveline, [(1 + K) * wo, wo, 0, 0, 0], u)
    assert y["motor_acceleration"] == pytest.approx((1 + K) * y["output_acceleration"], rel=1e-13)
    assert abs(y["ring_speed"]) < 1e-12
    assert (1 + K) == pytest.approx(3.5)


def test_slips_as_in_model_section_2(driveline, rng):
    set_modes(driveline, 1, 1)
    for _ in range(10):
        wt, wo = rng.uniform(0.0, 350.0, 2)
        u = [200.0, rng.uniform(100, 5000), rng.uniform(100, 5000)]
        y = outputs(driveline, [wt, wo, 0, 0, 0], u)
        wr = ((1 + K) * wo - wt) / K
        # clutch slip w_t - w_r = a12 (w_t - w_o); brake slip w_r
        assert y["clutch_slip_power"] == pytest.approx(y["clutch_torque"] * (wt - wr), rel=1e-12)
        assert y["clutch_slip_power"] == pytest.approx(y["clutch_torque"] * A12 * (wt - wo), rel=1e-12)
        assert y["brake_slip_power"] == pytest.approx(y["brake_torque"] * wr, rel=1e-12, abs=1e-9)


# ================================================================ mass matrix
def test_mass_matrix_matches_model_section_10(driveline):
    M = np.array([[driveline._J11, driveline._J12], [driveline._J12, driveline._J22]])
    assert np.allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert M[0, 0] == pytest.approx(0.459876, abs=1e-6)
    assert M[0, 1] == pytest.approx(-0.0683822, abs=1e-7)
    assert M[1, 1] == pytest.approx(81.38998, abs=1e-5)
    assert np.linalg.det(M) == pytest.approx(37.4246, abs=1e-4)
    assert np.allclose(M, rigid_mass_matrix(J2), rtol=1e-14)
    # J2 and the road load at the output shaft
    assert driveline._J2 == pytest.approx(81.119, abs=1e-3)
    y = outputs(driveline, driveline.initial_state(), [0.0, F_C_REST, 0.0])
    assert y["output_torque"] - J2 * y["output_acceleration"] == pytest.approx(116.9, abs=0.05)


def test_gearset_mass_matrix_has_no_vehicle(gearset):
    assert gearset._J22 == pytest.approx(81.38998 - J2, abs=1e-5)
    assert gearset._J22 == pytest.approx(0.27140, abs=1e-5)
    assert gearset._J11 == pytest.approx(0.459876, abs=1e-6)


def test_kinetic_energy_is_half_wMw(driveline, gearset, rng):
    M = rigid_mass_matrix(J2)
    Mg = rigid_mass_matrix(0.0)
    set_modes(gearset, 1, 1)
    for _ in range(20):
        w = rng.uniform(-400.0, 400.0, 2)
        y = outputs(driveline, [w[0], w[1], 0, 0, 0], [0.0, 0.0, 0.0])
        assert y["kinetic_energy"] == pytest.approx(0.5 * w @ M @ w, rel=1e-12)
        assert y["kinetic_energy"] == pytest.approx(kinetic_energy_eq6(w[0], w[1], J2), rel=1e-12)
        yg = outputs(gearset, [w[0], 0, 0], [0.0, 0.0, 0.0, w[1], 0.0])
        assert yg["kinetic_energy"] == pytest.approx(0.5 * w @ Mg @ w, rel=1e-12)
    # MODEL.md 12: E_kin(0) = 3.64e5 J
    assert outputs(driveline, driveline.initial_state(), [0, 0, 0])["kinetic_energy"] == pytest.approx(3.64e5, rel=2e-3)


def test_kkt_solve_matches_a_dense_solve(rng):
    for _ in range(20):
        A = rng.normal(size=(2, 2))
        M = A @ A.T + 0.1 * np.eye(2)
        g = rng.normal(size=2)
        q = rng.normal(size=2)
        K3 = np.array([[M[0, 0], M[0, 1], g[0]], [M[1, 0], M[1, 1], g[1]], [g[0], g[1], 0.0]])
        ref = np.linalg.solve(K3, [q[0], q[1], 0.0])
        got = kkt_solve(M[0, 0], M[0, 1], M[1, 1], g[0], g[1], q[0], q[1])
        assert np.allclose(got, ref, rtol=1e-10, atol=1e-12)
    T = tie_up_torques((A12, -A12), (A11, A12), 300.0, -116.9)
    assert np.allclose(np.array([[A12, A11], [-A12, A12]]) @ T, [300.0, -116.9])
    assert mode_label(LOCKED) == "LOCKED" and mode_label(-1) == "SLIPPING(-1)"


# ========================================================= closed forms 7.4 / 9
def test_required_clutch_torque_in_second_gear(driveline):
    x = driveline.initial_state()
    assert x[0] == x[1] == pytest.approx(94.43, abs=5e-3)
    T_m = 40e3 / x[0]
    y = outputs(driveline, x, [T_m, F_C_REST, 0.0])
    M = rigid_mass_matrix(J2)
    J_2nd = M.sum()
    assert J_2nd == pytest.approx(81.713, abs=1e-3)
    w_dot = (T_m - T_FO) / J_2nd
    T_req = (T_m - (M[0, 0] + M[0, 1]) * w_dot) / A12          # M-15 closed form
    assert y["clutch_torque"] == pytest.approx(T_req, rel=1e-12)
    assert y["clutch_torque"] == pytest.approx(301.5, abs=0.05)
    assert y["motor_acceleration"] == pytest.approx(w_dot, rel=1e-12)
    assert y["brake_torque"] == 0.0 and y["clutch_locked"] == 1.0 and y["brake_locked"] == 0.0
    # breakaway pressure of M-15: p_bk = [k_c x_c0 - |T_req|/(mu z_cl R_e)] / A_b = 0.1277 MPa
    A_b = physics.pressure_area(0.089, 0.135, 0.10, 0.007)
    assert (F_C_REST - T_req / GAIN_CL) / A_b == pytest.approx(0.1277e6, rel=1e-3)


def test_brake_holding_torque_in_first_gear(driveline):
    w_m = 330.0
    wo = w_m / (1 + K)
    set_modes(driveline, 1, LOCKED)
    T_m = 40e3 / w_m
    y = outputs(driveline, [w_m, wo, 0, 0, 0], [T_m, 0.0, 2.0e4])
    M = rigid_mass_matrix(J2)
    J_1st = (1 + K)**2 * M[0, 0] + 2 * (1 + K) * M[0, 1] + M[1, 1]
    assert J_1st == pytest.approx(86.545, abs=1e-3)
    wo_dot = ((1 + K) * T_m - T_FO) / J_1st
    T_hold = (T_m - ((1 + K) * M[0, 0] + M[0, 1]) * wo_dot) / A11     # M-19 closed form (signed)
    assert y["brake_torque"] == pytest.approx(T_hold, rel=1e-12)
    assert y["brake_torque"] == pytest.approx(-289.0, abs=1.0)
    assert abs(y["brake_torque"]) == pytest.approx(K * T_m, rel=0.06)     # ~ k T_m
    assert y["output_acceleration"] == pytest.approx(wo_dot, rel=1e-12)
    assert y["brake_slip_power"] == 0.0 or abs(y["brake_slip_power"]) < 1e-9


# ====================================================================== stick/slip
def test_locked_clutch_holds_below_capacity_and_breaks_away_above(driveline):
    x = driveline.initial_state()
    T_m = 40e3 / x[0]
    T_req = outputs(driveline, x, [T_m, F_C_REST, 0.0])["clutch_torque"]
    F_hold = 1.01 * T_req / GAIN_CL
    F_slip = 0.99 * T_req / GAIN_CL
    g = driveline.event_indicators(0.0, x, [T_m, F_hold, 0.0])
    assert g[1] == pytest.approx(GAIN_CL * F_hold - T_req, rel=1e-9) and g[1] > 0
    assert g[0] == g[3] == 1.0 and g[2] > 0          # inactive; ring spins forward
    assert driveline.on_event(0.0, x, [T_m, F_hold, 0.0], "clutch_zero_slip") is None   # stale: ignored
    assert driveline.memory[CLUTCH] == LOCKED
    g = driveline.event_indicators(0.0, x, [T_m, F_slip, 0.0])
    assert g[1] < 0
    driveline.on_event(0.0, x, [T_m, F_slip, 0.0], "clutch_breakaway")
    assert driveline.memory[CLUTCH] == 1
    y = outputs(driveline, x, [T_m, F_slip, 0.0])
    assert y["clutch_torque"] == pytest.approx(GAIN_CL * F_slip, rel=1e-12)
    # the slip now grows forward: d/dt a12 (w_t - w_o) > 0
    assert y["motor_acceleration"] > y["output_acceleration"]
    assert driveline.event_indicators(0.0, x, [T_m, F_slip, 0.0])[0] > 0


def _integrate_hybrid(block, x0, u_of_t, t_end, rtol=1e-10):
    """Integrate one block with scipy (events of the block, restarts after each); returns
    (t, x, events) with the event list [(t, name, modes after)]."""
    names = block.events
    events_seen = []

    def make(i):
        def ev(t, x):
            return block.event_indicators(t, list(x), u_of_t(t, list(x)))[i]
        ev.terminal, ev.direction = True, -1
        return ev

    evs = [make(i) for i in range(len(names))]
    t, x = 0.0, list(x0)
    ts, xs = [t], [list(x)]
    while t < t_end:
        sol = solve_ivp(lambda tt, xx: block.derivatives(tt, list(xx), u_of_t(tt, list(xx))), (t, t_end), x,
                        method="Radau", rtol=rtol, atol=1e-10, events=evs, dense_output=True)
        ts.extend(sol.t[1:])
        xs.extend(sol.y[:, 1:].T.tolist())
        if sol.status == 1:
            te, i = min((float(te[0]), i) for i, te in enumerate(sol.t_events) if len(te))
            x = sol.y_events[i][0].tolist()
            new = block.on_event(te, x, u_of_t(te, x), names[i])
            if new is not None:
                x = list(new)
            events_seen.append((te, names[i], dict(block.memory)))
            t = te
            ts.append(t)
            xs.append(list(x))
            if len(events_seen) > 20:
                raise AssertionError(f"chattering: {events_seen[-5:]}")
        else:
            t, x = t_end, sol.y[:, -1].tolist()
    return np.array(ts), np.array(xs), events_seen


def test_breakaway_time_under_a_falling_clutch_force(driveline):
    """Clutch force ramps down linearly: the locked clutch breaks away exactly when its
    capacity falls to the (constant) required torque, then slips forward."""
    T_m = 400.0
    x0 = driveline.initial_state()
    T_req = outputs(driveline, x0, [T_m, F_C_REST, 0.0])["clutch_torque"]
    T_ramp = 0.1

    def u(t, x):
        return [T_m, F_C_REST * max(0.0, 1.0 - t / T_ramp), 0.0]

    ts, xs, evs = _integrate_hybrid(driveline, x0, u, 0.09)
    assert [e[1] for e in evs] == ["clutch_breakaway"]
    t_expected = T_ramp * (1.0 - T_req / (GAIN_CL * F_C_REST))
    assert evs[0][0] == pytest.approx(t_expected, rel=1e-8)
    assert evs[0][2][CLUTCH] == 1
    # before: rigid 2nd gear; after: the motor runs ahead of the output
    wt, wo = xs[-1][0], xs[-1][1]
    assert wt > wo + 0.1
    before = ts <= evs[0][0]
    assert np.allclose(xs[before, 0], xs[before, 1], rtol=0, atol=1e-12)


def test_slipping_brake_locks_when_the_ring_stops_and_reverses_torque(driveline):
    """From the free state (clutch open, ring spinning forward), a constant brake force with
    enough capacity stops the ring and locks the brake; the brake torque changes sign at lock
    (MODEL.md E-21): about +cap slipping, about -k T_m holding."""
    set_modes(driveline, 1, 1)
    wo = OMEGA0
    x0 = [2.8 * wo, wo, 0.0, 0.0, 0.0]            # ring still forward: w_r = ((1+k) w_o - w_t)/k > 0
    F_B = 345.0 / GAIN_BR

    def u(t, x):
        return [physics.motor_torque(x[0], 40e3, 450.0), 0.0, F_B]

    ts, xs, evs = _integrate_hybrid(driveline, x0, u, 0.3)
    assert [e[1] for e in evs] == ["brake_zero_slip"]
    assert driveline.memory == {CLUTCH: 1, BRAKE: LOCKED}
    wt, wo = xs[-1][0], xs[-1][1]
    assert wt == pytest.approx((1 + K) * wo, rel=1e-12)
    y_after = outputs(driveline, xs[-1].tolist(), u(0, xs[-1].tolist()))
    assert y_after["brake_torque"] < 0 and abs(y_after["brake_torque"]) < 345.0
    assert y_after["brake_torque"] == pytest.approx(-K * 40e3 / wt, rel=0.06)
    assert abs(y_after["ring_speed"]) < 1e-9


def test_reversal_when_the_element_cannot_hold(driveline):
    """Zero slip with |T_req| >= cap reverses the slip direction (no lock)."""
    set_modes(driveline, 1, 1)
    x = [OMEGA0, OMEGA0, 0, 0, 0]                 # clutch slip exactly 0
    u = [400.0, 1.0, 0.0]                          # almost no clutch capacity
    assert driveline.on_event(0.0, x, u, "clutch_zero_slip") is None
    assert driveline.memory[CLUTCH] == -1
    assert driveline.event_indicators(0.0, x, u)[0] > 0      # the offset keeps it positive


def test_lock_projects_onto_the_constraint_and_books_the_energy(driveline):
    set_modes(driveline, 1, 1)
    x = [OMEGA0 + 0.05, OMEGA0, 10.0, 0.0, 0.0]           # exaggerated residual slip
    u = [300.0, F_C_REST, 0.0]
    E0 = outputs(driveline, x, u)["kinetic_energy"]
    new = driveline.on_event(0.0, x, u, "clutch_zero_slip")
    assert driveline.memory[CLUTCH] == LOCKED
    assert new[0] == new[1]
    # momentum-conserving: M w is unchanged along the null space direction (1, 1)
    M = rigid_mass_matrix(J2)
    n = np.array([1.0, 1.0])
    assert n @ M @ np.array(new[:2]) == pytest.approx(n @ M @ np.array(x[:2]), rel=1e-13)
    E1 = outputs(driveline, new, u)["kinetic_energy"]
    assert E0 - E1 == pytest.approx(new[2] - x[2], rel=1e-6)
    assert new[2] > x[2]


def test_tie_up_raises_naming_the_block(driveline, gearset):
    set_modes(driveline, LOCKED, LOCKED)
    with pytest.raises(BlockError, match="driveline.*tie-up"):
        driveline.outputs(0.0, [0.0, 0.0, 0, 0, 0], [100.0, 1e4, 1e4])
    # vehicle standing in 2nd gear, brake with capacity: the brake would lock as well
    set_modes(driveline, LOCKED, 1)
    with pytest.raises(BlockError, match="driveline.*tie-up"):
        driveline.on_event(0.5, [0.0, 0.0, 0, 0, 0], [100.0, 1e4, 1e4], "brake_zero_slip")
    set_modes(gearset, LOCKED, 1)
    with pytest.raises(BlockError, match="gearset.*tie-up"):
        gearset.on_event(0.5, [0.0, 0, 0], [100.0, 1e4, 1e4, 0.0, 0.0], "brake_zero_slip")


def test_bad_geometry_is_refused():
    with pytest.raises(ParameterError, match="disk_outer_radius"):
        Driveline("d", P, disk_outer_radius=0.08)
    with pytest.raises(ParameterError, match="teeth_ratio"):
        Gearset("g", P, teeth_ratio=1.0)


# ============================================================================ energy
def _power_balance(block_outputs, wt, wo, T_m, T_load):
    y = block_outputs
    return T_m * wt - y["clutch_slip_power"] - y["brake_slip_power"] - T_load * wo


@pytest.mark.parametrize("modes", list(MODES.values()), ids=list(MODES))
def test_power_balance_of_the_driveline(driveline, rng, modes):
    """d/dt E = T_m w_t - T_cl s_cl - T_br w_r - T_fo w_o (E quadratic: the central difference
    along the velocity derivative is exact)."""
    set_modes(driveline, *modes)
    for _ in range(10):
        wo = rng.uniform(20.0, 150.0)
        wt = {(LOCKED, 1): wo, (1, LOCKED): (1 + K) * wo}.get(modes, rng.uniform(20.0, 400.0))
        u = [rng.uniform(-450, 450), rng.uniform(0, 1e4), rng.uniform(0, 1e4)]
        x = [wt, wo, 0, 0, 0]
        y = outputs(driveline, x, u)
        h = 1e-3
        wdot = np.array([y["motor_acceleration"], y["output_acceleration"]])
        xp = (np.array([wt, wo]) + h * wdot).tolist() + [0, 0, 0]
        xm = (np.array([wt, wo]) - h * wdot).tolist() + [0, 0, 0]
        dE = (outputs(driveline, xp, u)["kinetic_energy"] - outputs(driveline, xm, u)["kinetic_energy"]) / (2 * h)
        expected = _power_balance(y, wt, wo, u[0], T_FO)
        assert dE == pytest.approx(expected, rel=1e-7, abs=1e-6 * (1 + abs(u[0]) * wt))
        # friction never produces power while slipping
        if modes[0] != LOCKED and y["clutch_slip_power"] < 0:
            assert np.sign(wt - wo) != modes[0]
        # the energy-integral derivatives are the powers
        d = driveline.derivatives(0.0, x, u)
        assert d[2] == y["clutch_slip_power"] and d[3] == y["brake_slip_power"]
        assert d[4] == pytest.approx(T_FO * wo, rel=1e-15)


@pytest.mark.parametrize("modes", list(MODES.values()), ids=list(MODES))
def test_power_balance_of_the_gearset(gearset, rng, modes):
    """The gearset alone: d/dt E_g = T_m w_t - T_cl s_cl - T_br w_r - T_out w_o."""
    set_modes(gearset, *modes)
    for _ in range(10):
        wo, wt = rng.uniform(20.0, 150.0), rng.uniform(20.0, 400.0)
        wdo = rng.uniform(-8, 8)
        u = [rng.uniform(-450, 450), rng.uniform(0, 1e4), rng.uniform(0, 1e4), wo, wdo]
        y = outputs(gearset, [wt, 0, 0], u)
        wt_eff = y["motor_speed"]
        h = 1e-3
        up, um = list(u), list(u)
        up[3], um[3] = wo + h * wdo, wo - h * wdo
        xp = [wt_eff + h * y["motor_acceleration"], 0, 0]
        xm = [wt_eff - h * y["motor_acceleration"], 0, 0]
        dE = (outputs(gearset, xp, up)["kinetic_energy"] - outputs(gearset, xm, um)["kinetic_energy"]) / (2 * h)
        expected = _power_balance(y, wt_eff, wo, u[0], y["output_torque"])
        assert dE == pytest.approx(expected, rel=1e-7, abs=1e-6 * (1 + abs(u[0]) * wt))


# ================================================== split pair against the rigid driveline
def _solve_split(gearset, vehicle, x_g, x_v, u_g3):
    """Solve the algebraic loop Gearset.output_torque -> Vehicle.driveshaft_acceleration ->
    Gearset.output_acceleration by hand (both are affine in the acceleration)."""
    wo = vehicle.outputs(0.0, x_v, [0.0])[0]

    def loop(a):
        yg = outputs(gearset, x_g, list(u_g3) + [wo, a])
        yv = outputs(vehicle, x_v, [yg["output_torque"]])
        return yv["driveshaft_acceleration"], yg, yv

    f0 = loop(0.0)[0]
    f1 = loop(1.0)[0]
    a = f0 / (1.0 - (f1 - f0))
    fa, yg, yv = loop(a)
    assert fa == pytest.approx(a, rel=1e-12, abs=1e-12)
    return a, yg, yv


@pytest.mark.parametrize("modes", list(MODES.values()), ids=list(MODES))
def test_gearset_with_vehicle_equals_driveline(driveline, gearset, rng, modes):
    vehicle = Vehicle("vehicle", P)
    set_modes(driveline, *modes)
    set_modes(gearset, *modes)
    for _ in range(10):
        wo = rng.uniform(20.0, 150.0)
        wt = {(LOCKED, 1): wo, (1, LOCKED): (1 + K) * wo}.get(modes, rng.uniform(20.0, 400.0))
        u3 = [rng.uniform(0, 450), rng.uniform(0, 1e4), rng.uniform(0, 1e4)]
        yd = outputs(driveline, [wt, wo, 0, 0, 0], u3)
        a, yg, yv = _solve_split(gearset, vehicle, [wt, 0, 0], [wo, 0.0], u3)
        assert a == pytest.approx(yd["output_acceleration"], rel=1e-10, abs=1e-11)
        assert yv["acceleration"] == pytest.approx(yd["vehicle_acceleration"], rel=1e-10, abs=1e-11)
        assert yv["vehicle_speed"] == pytest.approx(yd["vehicle_speed"], rel=1e-14)
        for name in ("motor_speed", "motor_acceleration", "ring_speed", "output_torque", "clutch_torque",
                     "brake_torque", "clutch_slip_power", "brake_slip_power"):
            assert yg[name] == pytest.approx(yd[name], rel=1e-9, abs=1e-9), name
        assert yg["kinetic_energy"] + yv["kinetic_energy"] == pytest.approx(yd["kinetic_energy"], rel=1e-12)
        assert yg["clutch_locked"] == yd["clutch_locked"] and yg["brake_locked"] == yd["brake_locked"]


def test_gearset_locked_modes_slave_the_motor_speed(gearset):
    """Locked: motor speed = ratio * output speed whatever the carried state; lock and
    breakaway put the state on the constraint."""
    u = [300.0, F_C_REST, 0.0, 90.0, 2.0]
    y = outputs(gearset, [123.0, 0, 0], u)                       # clutch locked initially
    assert y["motor_speed"] == 90.0 and y["motor_acceleration"] == 2.0 and y["clutch_slip_power"] == 0.0
    assert gearset.derivatives(0.0, [123.0, 0, 0], u)[0] == 2.0
    new = gearset.on_event(0.0, [123.0, 0, 0], [300.0, 0.0, 0.0, 90.0, 2.0], "clutch_breakaway")
    assert gearset.memory[CLUTCH] == 1 and new[0] == 90.0
    set_modes(gearset, 1, 1)
    u = [300.0, 0.0, 1e4, 90.0, 2.0]
    new = gearset.on_event(0.0, [(1 + K) * 90.0 - 1e-10, 0, 0], u, "brake_zero_slip")
    assert gearset.memory[BRAKE] == LOCKED and new[0] == (1 + K) * 90.0
    y = outputs(gearset, [0.0, 0, 0], u)
    assert y["motor_speed"] == (1 + K) * 90.0 and abs(y["ring_speed"]) < 1e-12


# ============================================================ direct feedthrough
def _feedthrough(block, x, u, mode_sets):
    """Which outputs change when each input is perturbed, over all mode sets."""
    found = {name: set() for name in block.output_specs}
    for modes in mode_sets:
        set_modes(block, *modes)
        y0 = block.outputs(0.0, x, u)
        for j, iname in enumerate(block.input_specs):
            up = list(u)
            up[j] = u[j] * 1.1 + 1.0
            y1 = block.outputs(0.0, x, up)
            for name, a, b in zip(block.output_specs, y0, y1):
                if a != b:
                    found[name].add(iname)
    return found


def test_declared_feedthrough_is_exact():
    modes = [(LOCKED, 1), (1, LOCKED), (1, 1), (-1, -1)]
    d = Driveline("d", P)
    found = _feedthrough(d, [200.0, 80.0, 1.0, 2.0, 3.0], [300.0, 5e3, 6e3], modes)
    for name, spec in d.output_specs.items():
        assert found[name] == set(spec.depends_on), name
    g = Gearset("g", P)
    found = _feedthrough(g, [200.0, 1.0, 2.0], [300.0, 5e3, 6e3, 80.0, 1.5], modes)
    for name, spec in g.output_specs.items():
        assert found[name] == set(spec.depends_on), name
    m = Motor("m", P)
    for w in (50.0, 200.0):
        found = _feedthrough(m, [0.0], [w, 3.0], [(LOCKED, 1)])
        for name, spec in m.output_specs.items():
            assert found[name] <= set(spec.depends_on), name
    found = _feedthrough(m, [0.0], [200.0, 3.0], [(LOCKED, 1)])
    assert found["torque"] == {"speed"} and found["torque_rate"] == {"speed", "acceleration"}
    v = Vehicle("v", P)
    found = _feedthrough(v, [90.0, 1.0], [300.0], [(LOCKED, 1)])
    for name, spec in v.output_specs.items():
        assert found[name] == set(spec.depends_on), name


# ============================================================================ motor
def test_motor_torque_cap_and_constant_power():
    m = Motor("motor", P)
    w_corner = 40e3 / 450.0
    for w in (0.0, 10.0, 50.0, w_corner - 1e-6):
        T, dT, _ = m.outputs(0.0, [0.0], [w, 5.0])
        assert T == 450.0 and dT == 0.0
    for w in (94.43, 150.0, 330.0):
        wd = 3.7
        T, dT, W = m.outputs(0.0, [12.0], [w, wd])
        assert T == pytest.approx(40e3 / w, rel=1e-15)
        assert T * w == pytest.approx(40e3, rel=1e-14)
        assert dT == pytest.approx(-40e3 * wd / w**2, rel=1e-14)
        # the rate is the time derivative of T along w(t) = w + wd t
        h = 1e-6
        fd = (m.outputs(0, [0.0], [w + wd * h, wd])[0] - m.outputs(0, [0.0], [w - wd * h, wd])[0]) / (2 * h)
        assert dT == pytest.approx(fd, rel=1e-6)
        assert W == 12.0
        assert m.derivatives(0.0, [0.0], [w, wd])[0] == pytest.approx(40e3, rel=1e-14)
    assert m.outputs(0, [0.0], [94.43, 0.0])[0] == pytest.approx(423.6, abs=0.05)   # MODEL.md 10


# ========================================================================== vehicle
def test_vehicle_port_contract():
    v = Vehicle("vehicle", P)
    x = v.initial_state()
    assert x[0] == pytest.approx(OMEGA0, rel=1e-14) and x[1] == 0.0
    T = 421.35
    y = outputs(v, x, [T])
    wd = (T - T_FO) / J2
    assert y["driveshaft_speed"] == x[0]
    assert y["vehicle_speed"] == pytest.approx(25.0 / 3.6, rel=1e-14)
    assert y["driveshaft_acceleration"] == pytest.approx(wd, rel=1e-12)
    assert y["acceleration"] == pytest.approx(wd * 0.478 / 6.5, rel=1e-12)
    assert y["kinetic_energy"] == pytest.approx(0.5 * 15000.0 * (25.0 / 3.6)**2, rel=1e-12)
    assert v.derivatives(0.0, x, [T]) == pytest.approx([wd, T_FO * x[0]], rel=1e-12)
    with pytest.raises(ParameterError):
        Vehicle("v", P, vehicle_mass=0.0)


# ======================================================== simulated (blocks.simulate)
def test_simulated_downshift_sequence_of_the_driveline():
    """Driveline + Motor under prescribed pack forces: clutch released by a ramp (breakaway),
    free phase, brake applied (slipping, negative output torque), brake lock in 1st gear;
    the energy balance closes."""
    F_B = 400.0 / GAIN_BR
    system = System("plant", [
        Driveline("driveline", P),
        Motor("motor", P),
        table("clutch_force", [0.0, 0.1], [F_C_REST, 0.0], unit="N"),
        table("brake_force", [0.0, 0.25, 0.27], [0.0, 0.0, F_B], unit="N"),
    ], connections=[
        ("driveline.motor_speed", "motor.speed"),
        ("driveline.motor_acceleration", "motor.acceleration"),
        ("motor.torque", "driveline.motor_torque"),
        ("clutch_force.y", "driveline.clutch_normal_force"),
        ("brake_force.y", "driveline.brake_normal_force"),
    ])
    res = simulate(system, 0.6, output_step=1e-3)
    names = [e[2] for e in res.stats.events]
    assert names == ["clutch_breakaway", "brake_zero_slip"], res.stats.events
    t_break, t_lock = res.stats.events[0][0], res.stats.events[1][0]
    assert 0.0 < t_break < 0.1 and 0.27 < t_lock < 0.6
    t = res.time
    wt, wo = res["plant.driveline.motor_speed"], res["plant.driveline.output_speed"]
    after = t > t_lock + 1e-3
    assert np.allclose(wt[after], (1 + K) * wo[after], rtol=1e-9)
    assert np.all(res["plant.driveline.brake_locked"][after] == 1.0)
    T_br = res["plant.driveline.brake_torque"]
    slipping_brake = (t > 0.27) & (t < t_lock - 1e-3)
    assert np.allclose(T_br[slipping_brake], 400.0)
    assert np.all(res["plant.driveline.output_torque"][slipping_brake] < 0)     # E-21
    assert np.all(T_br[after] < 0)
    # energy: E(t) - E(0) = W_m - W_cl - W_br - W_f
    E = res["plant.driveline.kinetic_energy"]
    resid = (E - E[0]) - (res["plant.motor.work"] - res["plant.driveline.clutch_work"]
                          - res["plant.driveline.brake_work"] - res["plant.driveline.road_load_work"])
    assert np.max(np.abs(resid)) < 1e-8 * E[0]
    assert res["plant.driveline.clutch_work"][-1] > 0 and res["plant.driveline.brake_work"][-1] > 0


def test_initial_states_agree(driveline, gearset):
    vehicle = Vehicle("vehicle", P)
    xd, xg, xv = driveline.initial_state(), gearset.initial_state(), vehicle.initial_state()
    assert xd[0] == xd[1] == xg[0] == xv[0] == pytest.approx(OMEGA0, rel=1e-14)
    assert driveline.memory == gearset.memory == {CLUTCH: LOCKED, BRAKE: 1}
    assert driveline.modes() == {"clutch": "LOCKED", "brake": "SLIPPING(+1)"}
