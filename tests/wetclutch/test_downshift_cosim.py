"""The co-simulated downshift and charging (issue 5) against the monolithic reference."""
import shutil

import numpy as np
import pytest


import cosim
from blocks import nominal_parameters
from wetclutch.overrides import for_cosim
from wetclutch import cosimulation, systems


pytestmark = pytest.mark.slow   # co-simulated and monolithic downshifts

def _fmu_dir(built_fmus):
    return next(iter(built_fmus.values())).parent


def test_committed_systems_are_what_the_generator_writes(built_fmus, tmp_path):
    fmus = tmp_path / "build" / "fmus"
    fmus.mkdir(parents=True)
    for path in _fmu_dir(built_fmus).glob("*.fmu"):   # ours and the vendor vehicle built beside them
        shutil.copy(path, fmus / path.name)
    shutil.copytree(_fmu_dir(built_fmus) / systems.ME_SUBDIR, fmus / systems.ME_SUBDIR)   # the ME builds
    shutil.copytree(_fmu_dir(built_fmus) / systems.FMI3_SUBDIR, fmus / systems.FMI3_SUBDIR)   # the FMI 3.0 ones
    # downshift-standalone's folder: the interfaces of the standalone FMUs are the pythonfmu ones
    # (tests/fmu/test_standalone_fmus.py), and an .ssd holds only the interfaces
    shutil.copytree(fmus, systems.standalone_dir(fmus), ignore=shutil.ignore_patterns(systems.ME_SUBDIR,
                                                                                      systems.FMI3_SUBDIR))
    written = systems.write_systems(tmp_path / "systems", fmus)
    for path in written:
        committed = systems.SYSTEMS_DIR / path.parent.name / "SystemStructure.ssd"
        assert committed.read_text() == path.read_text(), f"{committed} is stale: run 'wetclutch systems'"


def test_systems_validate(built_fmus):
    for name in systems.NAMES:
        rep = cosim.check_system(cosimulation.load_system(name, _fmu_dir(built_fmus)))
        assert rep.ok, (name, rep.errors)


def test_charging_through_the_master_reproduces_the_monolithic_kpis(built_fmus, charging_reference):
    run = cosimulation.run_charging_cosim(fmu_dir=_fmu_dir(built_fmus))
    for key in ("piston_travel_time_s", "pressure_rise_time_s", "stable_pressure_Pa"):
        assert run.kpis[key] == pytest.approx(charging_reference.kpis[key], rel=0.01), key


def test_cosim_downshift_completes_in_first_gear(cosim_downshift):
    k = cosim_downshift.kpis
    assert cosim_downshift.result.status == "completed"           # to the stop time, in the new gear
    assert k["final_gear"] == 1 and k["shift_completed"]
    starts = [k["phase_start_s"][p] for p in ("a0", "a", "b", "c", "d")]
    assert starts == sorted(starts) and len(set(starts)) == 5
    # the KPIs are evaluated up to end_after_lock after the sample that detected the lock
    assert cosim_downshift.result.end_time == pytest.approx(1.5, abs=1e-9)
    assert k["window_end_s"] == pytest.approx(k["phase_start_s"]["d"] + 0.15, abs=1e-9)


def test_ending_early_is_an_option_with_the_same_kpis(cosim_downshift_to_window, cosim_downshift):
    """ShiftController.end_run = 1: the controller ends the run at the end of the evaluation window
    (fmi2Discard with fmi2Terminated), with the rows and KPIs of the run to the stop time up to there."""
    early = cosim_downshift_to_window
    k = cosim_downshift.kpis
    assert early.result.status == "terminated" and early.result.end_time == pytest.approx(k["window_end_s"])
    assert {n: v for n, v in early.kpis.items() if n != "run_end_s"} == {n: v for n, v in k.items() if n != "run_end_s"}
    n = len(early.table["time"])
    for name, values in early.table.items():
        assert np.array_equal(values, cosim_downshift.table[name][:n]), name


def test_cosim_downshift_friction_work_and_duration_within_1_percent(cosim_downshift, downshift_reference):
    for key in ("friction_work_J", "shift_duration_s"):
        assert cosim_downshift.kpis[key] == pytest.approx(downshift_reference.kpis[key], rel=0.01), key


def test_cosim_downshift_jerk_and_motor_speed_targets(cosim_downshift, downshift_reference):
    assert cosim_downshift.kpis["peak_jerk_filtered_m_s3"] == pytest.approx(
        downshift_reference.kpis["peak_jerk_filtered_m_s3"], rel=0.03)
    t, w = cosim_downshift.table["time"], cosim_downshift.table["motor_speed"]
    ref = downshift_reference.table
    m = t <= ref["time"][-1]
    assert np.max(np.abs(w[m] - np.interp(t[m], ref["time"], ref["motor_speed"]))) <= 1.0


def test_native_vehicle_gives_the_same_kpis(cosim_system_runs, cosim_downshift):
    native = cosim_system_runs("downshift-native-vehicle")
    for key in ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3"):
        assert native.kpis[key] == pytest.approx(cosim_downshift.kpis[key], rel=0.005), key
    # the vendor reports rpm: the master converted it on the way in, the KPI table in rad/s
    assert native.table["output_speed"][0] == pytest.approx(94.43, rel=1e-3)
    # its energy terms are reconstructed from its speed (it does not report them)
    assert native.kpis["energy_residual_J"] == pytest.approx(cosim_downshift.kpis["energy_residual_J"], rel=0.05)


def test_model_exchange_vehicle_gives_the_same_kpis(cosim_system_runs, cosim_downshift):
    """The Vehicle as a Model Exchange FMU, integrated by the master (CVODE) inside the algebraic
    loop with the Gearset: the KPIs of the CS run to 0.5 % (issue 17; measured: within 1e-6)."""
    me = cosim_system_runs("downshift-me-vehicle")
    assert me.result.info["model_exchange"]["Vehicle"]["interface"] == "ModelExchange"
    for key in ("shift_duration_s", "clutch_friction_work_J", "brake_friction_work_J", "friction_work_J",
                "peak_jerk_filtered_m_s3"):
        assert me.kpis[key] == pytest.approx(cosim_downshift.kpis[key], rel=0.005), key


def test_cli_cosim_charging_writes_results(built_fmus, tmp_path, capsys):
    from wetclutch import cli
    import json
    out = tmp_path / "run"
    assert cli.main(["charging", "--quiet", "--no-reference", "--fmu-dir", str(_fmu_dir(built_fmus)),
                     "--output", str(out)]) == 0
    payload = json.loads((out / "kpis.json").read_text())
    assert payload["run"]["status"] == "ok" and payload["run"]["engine"] == "cosim"
    assert payload["kpis"]["pressure_rise_time_s"] == pytest.approx(0.24, abs=0.01)
    for name in ("timeseries.csv", "timeseries.parquet", "run.json", "charging.png"):
        assert (out / name).is_file(), name
    assert cli.main(["charging", "--quiet", "--no-reference", "--fmu-dir", str(_fmu_dir(built_fmus)),
                     "--output", str(tmp_path / "bad"), "--set", "HydraulicUnit.no_such=1"]) == 2
    assert "component 'HydraulicUnit' has no parameter 'no_such'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()          # refused before anything ran or was written


def test_downshift_ssp_runs_the_same_in_libcosim(built_fmus, tmp_path):
    """The committed systems/downshift file, as it is, in libcosim and in our Jacobi master with
    plain exchange and libcosim's initialization passes (libcosim does neither a fixed point nor a
    feedthrough refresh): both run to the system's stop time without an error state (the
    controller holds the new gear after the shift), with the same trajectories to 1e-9."""
    from libcosimpy.CosimEnums import CosimExecutionState
    from cfmu_build import libcosim_run
    (tmp_path / "build" / "fmus").mkdir(parents=True)
    for path in built_fmus.values():
        shutil.copy(path, tmp_path / "build" / "fmus" / path.name)
    ssp = tmp_path / "systems" / "downshift"
    ssp.mkdir(parents=True)
    shutil.copy(systems.SYSTEMS_DIR / "downshift" / "SystemStructure.ssd", ssp)
    record = ["Gearset.motor_speed", "HydraulicUnit.chamber_pressure", "HydraulicUnit.piston_position",
              "Vehicle.acceleration", "ShiftController.duty_cycle", "Gearset.output_torque"]
    ours = cosim.run(ssp, record=record, initialization="libcosim", feedthrough="none")
    assert ours.status == "completed" and ours.end_time == pytest.approx(1.5)
    n = int(round(ours.end_time / 1e-4))
    theirs, ok, status = libcosim_run(ssp, 1e-4, n, record)
    assert ok and status.state == CosimExecutionState.STOPPED.value and status.error_code == 0
    assert status.current_time == n * 100_000                  # ns: the stop time
    assert theirs["ShiftController.duty_cycle"][1][-1] == 1.0   # phase (d): the new gear held
    for name in record:
        t, v = theirs[name]
        idx = np.searchsorted(ours.time, np.asarray(t) - 1e-12)
        a, b = ours[name][idx], np.asarray(v)
        scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-9 * np.max(np.abs(b)))
        assert np.max(np.abs(a - b) / scale) < 1e-9, name


def test_downshift_ssp_runs_in_fmpy_simulate_ssp(built_fmus, tmp_path):
    """The downshift as an .ssp archive (cosim's write_ssp: the FMUs under resources/) runs in
    FMPy's own SSP simulator (fmpy.ssp.simulation.simulate_ssp: every FMU stepped at the base
    step, plain exchange, inputs 0 before the first step) to the system's stop time without an
    exception, and ends in first gear: the motor at the synchronous speed (1 + k) w_o, duty 1."""
    from fmpy.ssp.simulation import simulate_ssp
    structure = cosimulation.load_system("downshift", _fmu_dir(built_fmus))
    archive = structure.write_ssp(tmp_path / "downshift.ssp")
    result = simulate_ssp(str(archive), stop_time=structure.stop_time, step_size=structure.base_step)
    # FMPy adds up the steps (time += step_size while time < stop_time): 15000 or one more
    n = int(round(structure.stop_time / structure.base_step))
    assert len(result) in (n, n + 1) and result["time"][-1] >= structure.stop_time - structure.base_step * 1.001
    k = nominal_parameters()["teeth_ratio"]
    w_m, w_o = result["Gearset.motor_speed"][-1], result["Vehicle.driveshaft_speed"][-1]
    assert w_m == pytest.approx((1 + k) * w_o, rel=1e-4)
    assert result["ShiftController.duty_cycle"][-1] == 1.0
    assert np.all(np.isfinite(result["HydraulicUnit.chamber_pressure"]))


def test_the_controller_stepped_at_the_base_step_gives_the_results_of_its_1_ms_steps(built_fmus):
    """Issue 25 item 8: without its step size hint our master steps the 1 ms ShiftController at the
    0.1 ms base step and sets its inputs at every step; between its sample instants it holds its
    outputs, so the run is the one with the hint: every signal that feeds the plant and the plant's
    bit for bit (the unconnected references to the feedthrough refresh's tolerance, whose sweeps
    at a point differ with the components that step there)."""
    structure = cosimulation.load_system("downshift", _fmu_dir(built_fmus))
    params = cosimulation.component_parameters(structure, for_cosim("downshift", {}))
    hinted = cosim.run(structure, stop_time=0.05, parameters=params, record=["*"])
    structure.component("ShiftController").step_size_hint = None
    every_step = cosim.run(structure, stop_time=0.05, parameters=params, record=["*"])
    assert hinted.table.columns == every_step.table.columns and len(hinted.time) == 501
    for name in hinted.table.columns:
        a, b = hinted[name], every_step[name]
        if name.startswith("ShiftController.ref_") or name == "ShiftController.sliding_variable":
            assert np.allclose(a, b, rtol=1e-9, atol=0.0), name
        else:
            assert np.array_equal(a, b), name
