"""Acceptance of the monolithic scenarios (issue 2) and of the wetclutch command."""
import functools
import json

import numpy as np
import pytest

from blocks import ParameterError, simulate
from wetclutch import cli, reference_cache, scenarios


@pytest.fixture(scope="module")
def downshift(downshift_reference):
    return downshift_reference


@pytest.fixture(scope="module")
def charging(charging_reference):
    return charging_reference


def test_charging_reaches_free_travel_end_and_system_pressure(charging):
    k = charging.kpis
    assert k["piston_travel_time_s"] == pytest.approx(0.21, abs=0.01)
    assert k["pressure_rise_time_s"] == pytest.approx(0.24, abs=0.01)
    t, p = charging.table["time"], charging.table["chamber_pressure"]
    after = t >= k["pressure_rise_time_s"]
    assert np.all(np.abs(p[after] - 2.0e6) <= 0.02 * 2.0e6)
    assert k["stable_pressure_Pa"] == pytest.approx(2.0e6, rel=1e-3)


def test_downshift_runs_the_phases_in_order(downshift):
    starts = downshift.kpis["phase_start_s"]
    order = [starts[p] for p in ("a0", "a", "b", "c", "d")]
    assert None not in order
    assert order == sorted(order) and len(set(order)) == 5
    # the phase column never goes back
    assert np.all(np.diff(downshift.table["phase"]) >= 0)


def test_downshift_ends_in_first_gear_at_synchronous_speed(downshift):
    tb = downshift.table
    assert downshift.kpis["final_gear"] == 1 and downshift.kpis["shift_completed"]
    assert tb["brake_locked"][-1] == 1.0 and tb["clutch_locked"][-1] == 0.0
    k = downshift.parameters["teeth_ratio"]
    assert tb["motor_speed"][-1] == pytest.approx((1 + k) * tb["output_speed"][-1], rel=5e-3)
    # the run goes on to the hard stop holding the new gear; the KPIs are evaluated up to
    # end_after_lock after the controller detected the lock (MODEL.md 6)
    assert tb["time"][-1] == pytest.approx(downshift.parameters["hard_stop_time"], abs=1e-9)
    assert downshift.kpis["window_end_s"] == pytest.approx(downshift.kpis["phase_start_s"]["d"] + 0.15, abs=1e-9)
    assert np.all(tb["phase"][tb["time"] >= downshift.kpis["phase_start_s"]["d"]] == 4)


def test_downshift_closes_the_energy_balance(downshift):
    k = downshift.kpis
    assert k["initial_kinetic_energy_J"] == pytest.approx(3.64e5, rel=2e-3)
    assert k["energy_residual_J"] <= 1e-8 * k["initial_kinetic_energy_J"]


def test_downshift_brake_torque_reverses_at_lock(downshift):
    # E-21: slipping brake at about +cap, locked holding torque about -k T_m
    k = downshift.kpis
    assert k["brake_torque_before_lock_Nm"] > 0
    assert k["brake_torque_after_lock_Nm"] == pytest.approx(-289.0, rel=0.02)


def test_block_qualified_override_changes_one_block_only():
    system, params = scenarios.build("downshift", {"controller.bulk_modulus": 1.2e8, "pump_speed": 40.0})
    assert system.children["controller"].bulk_modulus == 1.2e8
    assert system.children["hydraulics"].children["chamber"].bulk_modulus == 1.0e8
    assert system.children["hydraulics"].children["supply"].pump_speed == 40.0 == params["pump_speed"]
    with pytest.raises(ParameterError, match=r"no component or block 'nope' in the downshift scenario"):
        scenarios.build("downshift", {"nope.x": 1.0})


def test_component_qualified_override_sets_the_blocks_of_that_component():
    """HydraulicUnit.bulk_modulus (the co-simulation's name) is the hydraulics subsystem's oil
    in the monolithic model: chamber and supply line, not the controller's design model."""
    system, params = scenarios.build("downshift", {"HydraulicUnit.bulk_modulus": 1.2e8})
    hydraulics = system.children["hydraulics"].children
    assert hydraulics["chamber"].bulk_modulus == 1.2e8 and hydraulics["supply"].bulk_modulus == 1.2e8
    assert system.children["controller"].bulk_modulus == 1.0e8 == params["bulk_modulus"]


def test_cli_charging_writes_timeseries_and_kpis(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--output", str(out)]) == 0
    payload = json.loads((out / "kpis.json").read_text())
    assert set(payload) == {"kpis", "run"}
    assert payload["run"]["status"] == "ok" and payload["run"]["solver"]["n_rhs"] > 0
    assert payload["kpis"]["piston_travel_time_s"] == pytest.approx(0.21, abs=0.01)
    lines = (out / "timeseries.csv").read_text().splitlines()
    assert lines[0].startswith("time,charging.duty.y,")       # the header first, no comment
    assert "piston_travel_time_s" in capsys.readouterr().out


def test_cli_refuses_a_bad_parameter_with_its_name(tmp_path, capsys):
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--output", str(tmp_path),
                     "--set", "pump_speed=-5"]) == 2
    err = capsys.readouterr().err
    assert "parameter 'pump_speed' = -5" in err and "below its minimum" in err
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--set", "no_such_parameter=1"]) == 2
    assert "--set no_such_parameter: not a key of the nominal set" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["charging", "--set", "pump_speed"])


def test_cli_failed_run_keeps_partial_results(tmp_path, capsys, monkeypatch):
    # a simulator that tolerates no event fails at the piston's lift-off from
    # pack C (0.4 ms): the run must still leave what it computed and the error. The reference cache is
    # the test's own (empty: the run is solved; nothing the changed simulator computes may go into the
    # session's cache under the real model's key), and a failed solve stores nothing in it.
    monkeypatch.setattr(scenarios, "simulate", functools.partial(simulate, max_events_per_interval=0))
    monkeypatch.setattr(reference_cache, "CACHE_DIR", tmp_path / "cache")
    out = tmp_path / "fail"
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--output", str(out)]) == 1
    assert [p.name for p in (tmp_path / "cache").iterdir() if not p.name.startswith(".")] == []
    assert "simulation failed: t = 0.000" in capsys.readouterr().err
    payload = json.loads((out / "kpis.json").read_text())
    assert payload["run"]["status"] == "failed" and "more than 0 events" in payload["run"]["error"]
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
    assert data.shape[0] >= 3 and data[-1, 0] < 1e-3
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed" and run["rows"] == data.shape[0] and run["units"]["time"] == "s"
