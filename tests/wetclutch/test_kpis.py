"""Tests of wetclutch.kpis on synthetic tables with independently known answers."""

import json
import math

import numpy as np
import pytest

from wetclutch import kpis
from wetclutch.signals import SIGNALS
from wetclutch.kpis import (
    MissingColumnError,
    brake_lock_time,
    charging_kpis,
    downshift_kpis,
    from_prefixed,
    jerk_traces,
)

# ---- synthetic downshift ----------------------------------------------------------------------
# phase switch times (on the 0.1 ms and the 0.5 ms grid), lock time between grid points
T_A, T_B, T_C, T_D = 0.002, 0.142, 0.402, 0.489
T_LOCK = 0.48837          # ring speed reaches 0 here (between samples)
T_END = 0.6
T_CLUTCH_OPEN = 0.0021    # first sample with the clutch slipping
RING_SLOPE = 50.0         # rad/s per s
P_CL = 2000.0             # W, clutch slip power during [T_CLUTCH_OPEN, T_B)
T_BR = 300.0              # N.m slipping brake torque used for the brake work
P_M, P_F = 40.0e3, 11.0e3  # W, motor and road-load power
KE0 = 3.64e5              # J

# piston: triangular velocity, apex V_PEAK at T_APEX, total travel X_TOT
V_PEAK, T_APEX = 0.025, 0.300
X_TOT = 4.0e-3 + 1.6e-6
T1 = T_APEX - T_B                       # acceleration time
T2 = 2.0 * X_TOT / V_PEAK - T1          # deceleration time
T_STOP = T_APEX + T2


def piston(t):
    tau = t - T_B
    v = np.where(tau < 0, 0.0, np.where(t < T_APEX, V_PEAK * tau / T1,
                                        np.where(t < T_STOP, V_PEAK * (T_STOP - t) / T2, 0.0)))
    x1 = 0.5 * V_PEAK * T1
    x = np.where(tau < 0, 0.0,
                 np.where(t < T_APEX, 0.5 * V_PEAK * tau ** 2 / T1,
                          np.where(t < T_STOP, X_TOT - 0.5 * V_PEAK * (T_STOP - t) ** 2 / T2, X_TOT)))
    assert abs(x1 + 0.5 * V_PEAK * T2 - X_TOT) < 1e-15
    return x, v


def grid(dt):
    return np.arange(int(round(T_END / dt)) + 1) / round(1.0 / dt)


def make_table(dt=1e-4, ring_after_lock="zero"):
    t = grid(dt)
    phase = np.select([t < T_A, t < T_B, t < T_C, t < T_D], [0.0, 1.0, 2.0, 3.0], 4.0)
    ring = RING_SLOPE * (T_LOCK - t)
    if ring_after_lock == "zero":
        ring = np.where(t < T_LOCK, ring, 0.0)
    brake_locked = (t >= T_LOCK).astype(float)
    clutch_locked = (t < T_CLUTCH_OPEN).astype(float)
    w_cl = P_CL * np.clip(t - T_CLUTCH_OPEN, 0.0, T_B - T_CLUTCH_OPEN)
    s = np.clip(t, T_C, T_LOCK)
    w_br = T_BR * RING_SLOPE * ((T_LOCK - T_C) ** 2 - (T_LOCK - s) ** 2) / 2.0
    w_m, w_f = P_M * t, P_F * t
    ke = KE0 + w_m - w_f - w_cl - w_br
    x, v = piston(t)
    motor = 94.43 + 500.0 * t
    err = np.select([phase == 1, (t >= T_C) & (t < T_LOCK), (t >= T_LOCK) & (phase == 3)],
                    [0.7, 0.3, 5.0], 0.0)
    duty = np.select([phase == 0, phase == 1, phase == 2, phase == 3], [1.0, 0.25, 0.0, 0.7], 1.0)
    duty = np.where(phase == 2, np.where(np.arange(t.size) % 2 == 0, 0.4, 0.6), duty)
    # output torque: 301 N.m, V-shaped dip to 12 N.m at 0.25 s in (b), -440 N.m in (c), +400 after
    t_out = np.select(
        [t < T_B, t < 0.25, t < T_C, t < 0.45, t < T_LOCK],
        [301.0, 301.0 - (301.0 - 12.0) * (t - T_B) / (0.25 - T_B),
         12.0 + 88.0 * (t - 0.25) / (T_C - 0.25), 100.0 - 540.0 * (t - T_C) / (0.45 - T_C), -440.0],
        400.0)
    return {
        "time": t,
        "duty_cycle": duty,
        "phase": phase,
        "chamber_pressure": 3.0e5 + 2.5e6 * t,
        "supply_pressure": 2.0e6 - 1.09e6 * np.clip(1.0 - np.abs(t - 0.2) / 0.1, 0.0, 1.0),
        "piston_position": x,
        "piston_velocity": v,
        "ref_motor_speed": motor + err,
        "ref_piston_position": x + np.where(phase == 2, np.where(np.arange(t.size) % 2, 1e-5, -1e-5), 0.0),
        "ref_piston_velocity": v + np.where(phase == 2, 2e-4, 0.0),
        "motor_speed": motor,
        "output_speed": np.full_like(t, 94.43),
        "ring_speed": ring,
        "motor_acceleration": np.full_like(t, 500.0),
        "output_acceleration": np.zeros_like(t),
        "vehicle_acceleration": np.where(t < T_LOCK, -0.5, 0.3),
        "motor_torque": np.full_like(t, 400.0),
        "clutch_torque": np.zeros_like(t),
        "brake_torque": np.select([t < T_C, t < T_LOCK], [0.0, 345.0], -289.0),
        "output_torque": t_out,
        "clutch_work": w_cl,
        "brake_work": w_br,
        "motor_work": w_m,
        "road_load_work": w_f,
        "kinetic_energy": ke,
        "clutch_locked": clutch_locked,
        "brake_locked": brake_locked,
    }


def plain(obj):
    """True if obj is made of plain JSON types only, all floats finite."""
    if obj is None or type(obj) in (bool, int, str):
        return True
    if type(obj) is float:
        return math.isfinite(obj)
    if type(obj) is dict:
        return all(type(k) is str and plain(v) for k, v in obj.items())
    return False


# second-order Butterworth low-pass, analog, independent of scipy
W_C = 2.0 * math.pi * 10.0
ZETA = 1.0 / math.sqrt(2.0)
W_D = W_C * math.sqrt(1.0 - ZETA ** 2)


def step_response(tau):
    tau = np.maximum(tau, 0.0)
    return 1.0 - np.exp(-ZETA * W_C * tau) * (np.cos(W_D * tau) + ZETA / math.sqrt(1 - ZETA ** 2) * np.sin(W_D * tau))


# ------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def nominal():
    table = make_table()
    return table, downshift_kpis(table)


def test_signals_documented():
    for name, signal in SIGNALS.items():
        assert signal.name == name and signal.unit and signal.description
    assert set(kpis.DOWNSHIFT_COLUMNS) <= set(SIGNALS)
    assert set(kpis.CHARGING_COLUMNS) <= set(SIGNALS)


def test_phase_starts_and_lock(nominal):
    _, k = nominal
    assert k["phase_start_s"] == pytest.approx({"a0": 0.0, "a": T_A, "b": T_B, "c": T_C, "d": T_D}, abs=1e-12)
    assert k["shift_duration_s"] == pytest.approx(T_LOCK, abs=1e-10)
    assert k["shift_completed"] is True and k["final_gear"] == 1 and k["tie_up"] is False
    assert k["run_end_s"] == pytest.approx(T_END) and k["evaluation_end_s"] == pytest.approx(T_LOCK)


@pytest.mark.parametrize("after", ["zero", "linear"])
@pytest.mark.parametrize("dt", [1e-4, 5e-4])
def test_lock_time_refined(after, dt):
    table = make_table(dt=dt, ring_after_lock=after)
    t = table["time"]
    first_locked = t[np.argmax(table["brake_locked"] >= 0.5)]
    assert first_locked - T_LOCK > 0.2 * dt          # a grid-point answer would be wrong
    assert brake_lock_time(table) == pytest.approx(T_LOCK, abs=1e-10)
    assert downshift_kpis(table)["shift_duration_s"] == pytest.approx(T_LOCK, abs=1e-10)


def test_lock_flagged_after_the_crossing_is_the_last_slipping_sample():
    """The rows' ring speed crossed zero before the last slipping sample (a co-simulated gearset locks on its own
    view of the speed, an input held over the step): the flag puts the lock in (t[i-1], t[i]], the crossing is
    before t[i-1], so t[i-1] is the nearest admissible time (the far end t[i] was returned before)."""
    dt = 1e-4
    table = make_table(dt=dt)
    t = table["time"]
    i = int(np.flatnonzero(t >= T_LOCK)[0]) + 1                # flagged one sample late
    table["brake_locked"] = (np.arange(t.size) >= i).astype(float)
    table["ring_speed"] = np.where(np.arange(t.size) < i, RING_SLOPE * (T_LOCK - t), 0.0)
    assert table["ring_speed"][i - 2] > 0.0 > table["ring_speed"][i - 1]
    assert brake_lock_time(table) == t[i - 1]
    assert downshift_kpis(table)["shift_duration_s"] == pytest.approx(t[i - 1], abs=1e-15)
    assert 0.0 < t[i - 1] - T_LOCK < dt


def test_lock_without_crossing_falls_back_to_sample():
    table = make_table()
    table["ring_speed"] = np.full_like(table["time"], 3.0)   # never crosses zero
    t_first = table["time"][np.argmax(table["brake_locked"] >= 0.5)]
    assert brake_lock_time(table) == pytest.approx(t_first, abs=1e-15)


def test_friction_work(nominal):
    _, k = nominal
    w_cl = P_CL * (T_B - T_CLUTCH_OPEN)
    w_br = T_BR * RING_SLOPE * (T_LOCK - T_C) ** 2 / 2.0      # integral of T_br * w_r
    assert k["clutch_friction_work_J"] == pytest.approx(w_cl, abs=1e-9)
    # the running integral is interpolated at t_lock: error <= T_br*slope*dt^2/2 = 7.5e-5 J
    assert k["brake_friction_work_J"] == pytest.approx(w_br, abs=1e-4)
    assert k["friction_work_J"] == pytest.approx(w_cl + w_br, abs=1e-4)


def test_energy_residual(nominal):
    table, k = nominal
    assert k["initial_kinetic_energy_J"] == KE0
    assert k["energy_residual_J"] < 1e-8
    bad = dict(table)
    bad["kinetic_energy"] = table["kinetic_energy"] + np.where(table["time"] > 0.3, 5.0, 0.0)
    kb = downshift_kpis(bad)
    assert kb["energy_residual_J"] == pytest.approx(5.0, abs=1e-8)
    assert kb["energy_residual_relative"] == pytest.approx(5.0 / KE0, rel=1e-8)


def test_evaluation_window_leaves_out_what_follows_it(nominal):
    """A run that goes on after the window (lock at 0.48837 s -> controller sample 0.489 s,
    + 0.05 s: window end 0.539 s) gives the KPIs of the same run cut there, whatever it does
    after; only run_end_s tells the longer run."""
    table, _ = nominal
    window_end = 0.489 + 0.05
    assert kpis.evaluation_window_end(T_LOCK, 0.05, 1e-3) == pytest.approx(window_end, abs=1e-12)
    later = dict(table)
    after = table["time"] > window_end + 1e-12
    later["kinetic_energy"] = table["kinetic_energy"] + np.where(after, 50.0, 0.0)    # energy made after it
    later["supply_pressure"] = np.where(after, -1e6, table["supply_pressure"])
    later["clutch_locked"] = np.where(after, 1.0, table["clutch_locked"])          # a tie-up after it
    cut = {name: values[~after] for name, values in table.items()}
    full, short = downshift_kpis(later, after_lock=0.05), downshift_kpis(cut, after_lock=0.05)
    assert short["run_end_s"] == pytest.approx(window_end) and full["run_end_s"] == pytest.approx(T_END)
    assert full["window_end_s"] == short["window_end_s"] == pytest.approx(window_end)
    assert {k: v for k, v in full.items() if k != "run_end_s"} == {k: v for k, v in short.items() if k != "run_end_s"}
    whole = downshift_kpis(later)                       # no window: the whole run counts
    assert whole["tie_up"] and whole["energy_residual_J"] == pytest.approx(50.0, abs=1e-6)
    assert kpis.evaluation_window_end(None, 0.05, 1e-3) == math.inf


def test_torque_hole_and_sanity(nominal):
    _, k = nominal
    assert k["torque_hole_depth_Nm"] == pytest.approx(301.0 - 12.0, abs=1e-9)
    assert k["min_output_torque_Nm"] == pytest.approx(-440.0)
    assert k["min_supply_pressure_Pa"] == pytest.approx(0.91e6)
    assert k["brake_torque_before_lock_Nm"] == 345.0
    assert k["brake_torque_after_lock_Nm"] == -289.0
    assert k["chamber_pressure_at_lock_Pa"] == pytest.approx(3.0e5 + 2.5e6 * T_LOCK, rel=1e-12)
    assert k["accel_step_at_lock_m_s2"] == pytest.approx(0.8)
    assert k["mean_duty_per_phase"] == pytest.approx({"a0": 1.0, "a": 0.25, "b": 0.5, "c": 0.7, "d": 1.0})


def test_tracking_errors(nominal):
    _, k = nominal
    assert k["rms_error_a_rad_s"] == pytest.approx(0.7)
    assert k["rms_error_b_position_m"] == pytest.approx(1e-5)
    assert k["rms_error_b_velocity_m_s"] == pytest.approx(2e-4)
    # over [t_c0, t_lock): the 5 rad/s error between lock and the start of (d) is excluded
    assert k["rms_error_c_rad_s"] == pytest.approx(0.3)


def test_piston_kpis(nominal):
    _, k = nominal
    # analytic crossing of x = h_p - 5 um on the deceleration branch
    tau = math.sqrt((X_TOT - (4.0e-3 - 5e-6)) * 2.0 * T2 / V_PEAK)
    # linear interpolation of a parabola: |dx| <= x'' dt^2 / 8, so |dt_cross| <= x'' dt^2 / (8 v)
    acc = V_PEAK / T2
    v_c = V_PEAK * tau / T2
    dt_bound = acc * 1e-8 / 8.0 / v_c
    assert k["piston_contact_time_s"] == pytest.approx(T_STOP - tau, abs=dt_bound)
    assert k["piston_velocity_at_contact_m_s"] == pytest.approx(v_c, abs=acc * dt_bound)
    assert k["peak_piston_velocity_b_m_s"] == pytest.approx(V_PEAK, rel=1e-12)


def test_filtered_jerk_of_ramp():
    s, t_r, a0 = 2.0, 0.05, -0.3
    for dt in (1e-4, 5e-4):                     # 5e-4: resampled to 1e-4 (exact for a ramp)
        table = make_table(dt=dt)
        t = table["time"]
        table["vehicle_acceleration"] = a0 + s * np.clip(t - t_r, 0.0, None)   # ramp through lock
        k = downshift_kpis(table)
        # 2nd-order Butterworth step response (of the jerk) overshoots by exp(-pi)
        assert k["peak_jerk_filtered_m_s3"] == pytest.approx(s * (1.0 + math.exp(-math.pi)), rel=1e-5)
        assert k["peak_jerk_with_lock_m_s3"] == pytest.approx(s * (1.0 + math.exp(-math.pi)), rel=1e-5)
        assert k["peak_jerk_raw_m_s3"] == pytest.approx(s, rel=1e-9)
        assert k["accel_step_at_lock_m_s2"] == pytest.approx(s * dt, rel=1e-6)
    tr = jerk_traces(t, table["vehicle_acceleration"])
    assert np.allclose(np.diff(tr["time"]), 1e-4)
    expected = s * step_response(tr["time"] - t_r)
    assert np.max(np.abs(tr["jerk_filtered"] - expected)) < 2e-3 * s
    assert tr["jerk_filtered"][-1] == pytest.approx(s, rel=1e-6)       # steady-state slope
    assert tr["acceleration_filtered"][0] == a0


def test_filtered_jerk_of_lock_step():
    table = make_table()
    k = downshift_kpis(table)                   # a = -0.5 before lock, +0.3 after
    da = 0.8
    # peak of the impulse response of the Butterworth: w_c exp(-pi/4)
    assert k["peak_jerk_with_lock_m_s3"] == pytest.approx(da * W_C * math.exp(-math.pi / 4), rel=1e-4)
    # before lock only the leak of the causal filter through the central difference remains
    assert k["peak_jerk_filtered_m_s3"] < 0.01 * k["peak_jerk_with_lock_m_s3"]
    assert k["peak_jerk_raw_m_s3"] == 0.0       # the lock sample is masked


def test_raw_jerk_masks_state_machine_events():
    table = make_table()
    t = table["time"]
    i_c = int(np.argmax(table["clutch_locked"] < 0.5))       # first slipping sample
    base = 0.1 + 3.0 * t
    table["vehicle_acceleration"] = base + np.where(np.arange(t.size) >= i_c, 0.5, 0.0)
    assert downshift_kpis(table)["peak_jerk_raw_m_s3"] == pytest.approx(3.0, rel=1e-9)
    # the same step 3 samples later is not masked
    table["vehicle_acceleration"] = base + np.where(np.arange(t.size) >= i_c + 3, 0.5, 0.0)
    assert downshift_kpis(table)["peak_jerk_raw_m_s3"] == pytest.approx(3.0 + 0.5 / 2e-4, rel=1e-9)


def test_results_are_plain_json(nominal):
    _, k = nominal
    assert plain(k)
    json.dumps(k, allow_nan=False)
    for key in ("shift_duration_s", "phase_start_s", "clutch_friction_work_J", "brake_friction_work_J",
                "friction_work_J", "peak_jerk_raw_m_s3", "peak_jerk_filtered_m_s3",
                "peak_jerk_with_lock_m_s3", "accel_step_at_lock_m_s2", "torque_hole_depth_Nm",
                "min_output_torque_Nm", "rms_error_a_rad_s", "rms_error_b_position_m",
                "rms_error_b_velocity_m_s", "rms_error_c_rad_s", "piston_velocity_at_contact_m_s",
                "peak_piston_velocity_b_m_s", "energy_residual_J", "initial_kinetic_energy_J",
                "min_supply_pressure_Pa", "mean_duty_per_phase", "brake_torque_before_lock_Nm",
                "chamber_pressure_at_lock_Pa", "final_gear", "shift_completed"):
        assert key in k


def test_unreached_phases_give_none():
    table = make_table()
    t = table["time"]
    table["phase"] = np.minimum(table["phase"], 1.0)          # stuck in (a)
    table["brake_locked"] = np.zeros_like(t)
    table["ring_speed"] = np.full_like(t, 30.0)
    k = downshift_kpis(table)
    assert plain(k)
    assert k["phase_start_s"]["a"] == pytest.approx(T_A)
    for p in "bcd":
        assert k["phase_start_s"][p] is None and k["mean_duty_per_phase"][p] is None
    for key in ("shift_duration_s", "torque_hole_depth_Nm", "rms_error_b_position_m",
                "rms_error_b_velocity_m_s", "rms_error_c_rad_s", "peak_piston_velocity_b_m_s",
                "peak_jerk_with_lock_m_s3", "accel_step_at_lock_m_s2", "chamber_pressure_at_lock_Pa",
                "brake_torque_before_lock_Nm"):
        assert k[key] is None, key
    assert k["shift_completed"] is False and k["final_gear"] == 0
    assert k["evaluation_end_s"] == pytest.approx(T_END)
    # failed shift: work "up to lock" is the work of the whole run
    assert k["brake_friction_work_J"] == pytest.approx(table["brake_work"][-1])


def test_final_gear_two_and_nan_gives_none():
    table = make_table()
    t = table["time"]
    table["brake_locked"] = np.zeros_like(t)
    table["clutch_locked"] = np.ones_like(t)
    table["supply_pressure"] = table["supply_pressure"].copy()
    table["supply_pressure"][10] = np.nan
    k = downshift_kpis(table)
    assert k["final_gear"] == 2 and k["shift_completed"] is False
    assert k["min_supply_pressure_Pa"] is None
    assert plain(k)


def test_missing_column():
    table = make_table()
    del table["ring_speed"]
    with pytest.raises(KeyError) as info:
        downshift_kpis(table)
    assert isinstance(info.value, MissingColumnError)
    assert "ring_speed" in str(info.value) and info.value.columns == ("ring_speed",)


def test_from_prefixed():
    table = make_table()
    source = {"time": table["time"]}
    mapping = {}
    for name in kpis.DOWNSHIFT_COLUMNS:
        if name in ("time", "kinetic_energy"):
            continue
        source["X." + name] = table[name]
        mapping[name] = "X." + name
    source["Gearset.kinetic_energy"] = 0.25 * table["kinetic_energy"]
    source["Vehicle.kinetic_energy"] = 0.75 * table["kinetic_energy"]
    mapping["kinetic_energy"] = ("Gearset.kinetic_energy", "Vehicle.kinetic_energy")
    renamed = from_prefixed(source, mapping)
    assert set(renamed) == set(kpis.DOWNSHIFT_COLUMNS)
    np.testing.assert_allclose(renamed["kinetic_energy"], table["kinetic_energy"], rtol=1e-15)
    a, b = downshift_kpis(table), downshift_kpis(renamed)
    assert b["energy_residual_J"] < 1e-8
    a.pop("energy_residual_J"), a.pop("energy_residual_relative")
    b.pop("energy_residual_J"), b.pop("energy_residual_relative")
    assert a == b
    with pytest.raises(MissingColumnError, match="Vehicle.speed"):
        from_prefixed(source, {"output_speed": "Vehicle.speed"})


# ---- charging step test ------------------------------------------------------------------------
T_C_TRAVEL = 0.21003
T_D_RISE = 0.24004


def make_charging(dt=1e-4):
    t = np.arange(int(round(0.3 / dt)) + 1) / round(1.0 / dt)
    x0, t_move = -0.252e-6, 0.0002
    v = (4.0e-3 - x0) / (T_C_TRAVEL - t_move)
    x = np.minimum(np.where(t < t_move, x0, x0 + v * (t - t_move)), 4.0016e-3)
    p_c = np.minimum(2.0e6, 1.96e6 * t / T_D_RISE)
    p_s = 2.0e6 - 1.09e6 * np.clip(1.0 - np.abs(t - 0.1) / 0.08, 0.0, 1.0)
    return {"time": t, "piston_position": x, "chamber_pressure": p_c, "supply_pressure": p_s}, v, t_move, x0


def test_charging_kpis():
    table, v, t_move, x0 = make_charging()
    k = charging_kpis(table)
    assert plain(k)
    t_lift = t_move + (1e-6 - x0) / v
    assert k["liftoff_time_s"] == pytest.approx(t_lift, abs=1e-12)
    assert k["piston_travel_time_s"] == pytest.approx(T_C_TRAVEL, abs=1e-12)
    assert k["free_travel_duration_s"] == pytest.approx(T_C_TRAVEL - t_lift, abs=1e-12)
    assert k["pressure_rise_time_s"] == pytest.approx(T_D_RISE, abs=1e-12)
    assert k["stable_pressure_Pa"] == 2.0e6
    assert k["min_supply_pressure_Pa"] == pytest.approx(0.91e6)
    p_mean = 1.96e6 / T_D_RISE * (t_lift + T_C_TRAVEL) / 2.0
    assert k["mean_pressure_free_travel_Pa"] == pytest.approx(p_mean, rel=1e-3)


def test_charging_unreached_and_missing():
    table, *_ = make_charging()
    k = charging_kpis(table, steady_pressure=3.0e6, free_travel=5e-3)
    assert k["pressure_rise_time_s"] is None and k["piston_travel_time_s"] is None
    assert k["free_travel_duration_s"] is None and k["mean_pressure_free_travel_Pa"] is None
    # a numpy structured array works as a table too
    rec = np.zeros(table["time"].size, dtype=[(n, float) for n in table])
    for n in table:
        rec[n] = table[n]
    assert charging_kpis(rec)["piston_travel_time_s"] == pytest.approx(T_C_TRAVEL, abs=1e-12)
    del table["supply_pressure"]
    with pytest.raises(KeyError, match="supply_pressure"):
        charging_kpis(table)


def test_the_kpi_table_compares_near_zero_references_absolutely():
    """The energy residual (ideally zero: 1e-8 of the kinetic energy in the reference) shows its
    absolute difference, not +1.03e+09; a KPI with a zero reference too; the others relative
    (issue 24 item 6)."""
    from wetclutch.report import format_kpi_table
    value = {"friction_work_J": 101.0, "energy_residual_J": 1.03e-3, "energy_residual_relative": 1.03e-5,
             "mean_duty_per_phase": {"a": 0.25, "b": 0.5}, "shift_completed": True}
    reference = {"friction_work_J": 100.0, "energy_residual_J": 1.0e-12, "energy_residual_relative": 1.0e-14,
                 "mean_duty_per_phase": {"a": 0.0, "b": 0.4}, "shift_completed": True}
    rows = {line.split()[0]: line.split()[3:] for line in format_kpi_table(value, reference).splitlines()[2:-1]}
    assert rows["friction_work_J"] == ["+1.00e-02"]
    assert rows["energy_residual_J"] == [f"{1.03e-3 - 1e-12:+.2e}", "abs"]
    assert rows["energy_residual_relative"] == [f"{1.03e-5 - 1e-14:+.2e}", "abs"]
    assert rows["mean_duty_per_phase.a"] == ["+2.50e-01", "abs"]
    assert rows["mean_duty_per_phase.b"] == ["+2.50e-01"]
    assert rows["shift_completed"] == []
    assert "abs" in format_kpi_table(value, reference).splitlines()[-1]
