"""Our components as FMI 2.0 Model Exchange FMUs (issue 17 item 4; fmu/model_exchange.py,
the C front end's Model Exchange functions).

* the modelDescriptions: FMPy's validation, the ModelExchange element (with CoSimulation
  beside it for ``interface="both"`` only), states with their ``derivative=`` references,
  ``ModelStructure/Derivatives``, ``numberOfEventIndicators`` as many as the block's events,
  and the ports, parameters and units of the Co-Simulation FMUs;
* the Vehicle under FMPy's Model Exchange simulation against its analytic solution;
* Vehicle, Motor and Gearset under FMPy's Model Exchange simulation (CVODE) on the
  component-verification inputs of tests/fmu/test_fmu_components.py, against the monolithic run
  and against our Co-Simulation FMUs on the same inputs, with that test's threshold (1e-3 of
  the signal's peak, samples within one step of an event masked).
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from blocks import nominal_parameters
from blocks.library import physics
from blocks.library.gearset import Gearset
from blocks.library.motor import Motor
from blocks.library.vehicle import Vehicle

import fmu_me_runs as mr
import fmu_runs as fr
import test_fmu_components as tc

NAMES = ("Gearset", "Motor", "Vehicle")
BLOCKS = {"Gearset": Gearset, "Motor": Motor, "Vehicle": Vehicle}
STEP = tc.STEP

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")




# ----------------------------------------------------------------------------- model descriptions
@pytest.mark.parametrize("interface", ["me", "both"])
@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_reports_no_problem(name, interface, me_fmus, both_fmus):
    path = (me_fmus if interface == "me" else both_fmus)[name]
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize("interface", ["me", "both"])
@pytest.mark.parametrize("name", NAMES)
def test_states_derivatives_and_event_indicators_are_declared(name, interface, me_fmus, both_fmus):
    md = read_model_description(str((me_fmus if interface == "me" else both_fmus)[name]))
    block = BLOCKS[name]
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == name
    assert (md.coSimulation is not None) == (interface == "both")
    assert md.numberOfEventIndicators == len(block.events)
    states = [f"state.{s}" for s in block.state_specs]
    derivatives = [d.variable for d in md.derivatives]
    assert [d.name for d in derivatives] == [f"der({s})" for s in states]
    assert [d.derivative.name for d in derivatives] == states
    for d, spec in zip(derivatives, block.state_specs.values()):
        assert d.derivative.unit == spec.unit.name and d.derivative.causality == "local"


@pytest.mark.parametrize("name", NAMES)
def test_the_ports_parameters_and_units_are_the_co_simulation_ones(name, me_fmus, built_fmus):
    def public(path):
        md = read_model_description(str(path))
        return [(v.name, v.valueReference, v.causality, v.variability, v.unit, v.min, v.max, v.nominal, v.start)
                for v in md.modelVariables if v.causality != "local"]
    assert public(me_fmus[name]) == public(built_fmus[name])


# ----------------------------------------------------------------------------- analytic
def test_the_vehicle_under_fmpy_model_exchange_follows_its_analytic_solution(me_fmus):
    """Constant driveshaft torque: omega_o = omega_0 + alpha t, alpha = (T - T_fo) / J2, and the
    road-load work W_f = T_fo (omega_0 t + alpha t^2 / 2) (MODEL.md 3)."""
    p = nominal_parameters()
    J2 = physics.vehicle_inertia_at_output(p["vehicle_mass"], p["wheel_radius"], p["final_drive_ratio"])
    T_fo = p["road_load_torque"] / p["final_drive_ratio"]
    f = p["wheel_radius"] / p["final_drive_ratio"]
    w0 = p["initial_vehicle_speed"] / f
    torque, stop = 350.0, 2.0
    table = np.array([(0.0, torque), (stop, torque)], dtype=[("time", float), ("driveshaft_torque", float)])
    r = simulate_fmu(str(me_fmus["Vehicle"]), fmi_type="ModelExchange", stop_time=stop, output_interval=0.01,
                     input=table, relative_tolerance=1e-10,
                     output=["driveshaft_speed", "vehicle_speed", "acceleration", "road_load_work"])
    t = r["time"]
    alpha = (torque - T_fo) / J2
    assert t[-1] == pytest.approx(stop) and len(t) == 201
    np.testing.assert_allclose(r["driveshaft_speed"], w0 + alpha * t, rtol=1e-9)
    np.testing.assert_allclose(r["vehicle_speed"], (w0 + alpha * t) * f, rtol=1e-9)
    np.testing.assert_allclose(r["acceleration"], alpha * f, rtol=1e-12)
    np.testing.assert_allclose(r["road_load_work"], T_fo * (w0 * t + 0.5 * alpha * t * t), rtol=1e-8, atol=1e-9)


# ----------------------------------------------------------------------------- component verification
def expected_outputs(reference, name: str, n: int) -> tuple[dict, dict]:
    """The monolithic values of the component's outputs at t_k and their peaks (the Gearset's
    output torque: J2 omega_o_dot + T_fo, as tests/fmu/test_fmu_components.py computes it)."""
    expected = fr.recorded_outputs(reference, name, STEP, n)
    peaks = {q: tc.peak(reference, c) for q, c in fr.OUTPUTS[name].items()}
    if name == "Gearset":
        p = reference.parameters
        J2 = physics.vehicle_inertia_at_output(p["vehicle_mass"], p["wheel_radius"], p["final_drive_ratio"])
        T_fo = p["road_load_torque"] / p["final_drive_ratio"]
        expected["output_torque"] = J2 * fr.column(reference, "driveline.output_acceleration")[:n + 1] + T_fo
        peaks["output_torque"] = float(np.max(np.abs(expected["output_torque"])))
    return expected, peaks


@pytest.mark.slow   # FMPy's CVODE on the Python FMU over the whole downshift: 8-25 s of CPU each (pyproject.toml)
@pytest.mark.parametrize("name", NAMES)
def test_model_exchange_run_reproduces_the_monolithic_run_and_the_co_simulation_fmu(
        name, me_fmus, built_fmus, downshift_reference):
    ref = downshift_reference
    run = mr.me_component_run(me_fmus[name], ref, name, STEP, list(fr.OUTPUTS[name]))
    n = len(run.time) - 1
    assert n == fr.n_steps_of(ref, STEP)
    expected, peaks = expected_outputs(ref, name, n)
    masked = fr.event_mask(run.time, tc.events(ref), STEP)
    tc.check(tc.relative_errors(run.time, run.outputs, expected, peaks, masked),
             what=f"{name} (Model Exchange) against the monolithic run")
    cs = fr.component_run(built_fmus, ref, name, STEP)
    np.testing.assert_allclose(cs.time, run.time, rtol=0.0, atol=1e-12)
    tc.check(tc.relative_errors(run.time, run.outputs, {q: cs.outputs[q] for q in expected}, peaks, masked),
             what=f"{name} (Model Exchange) against its Co-Simulation FMU")


@pytest.mark.slow   # the Gearset's run above (shared with it)
def test_the_model_exchange_gearset_switches_where_the_monolithic_run_does(me_fmus, downshift_reference):
    """Its stick/slip events (event indicators, fmi2NewDiscreteStates): the lock flags switch
    within one step of the monolithic switches, and it ends in locked first gear."""
    ref = downshift_reference
    run = mr.me_component_run(me_fmus["Gearset"], ref, "Gearset", STEP, ["clutch_locked", "brake_locked"])
    t = ref.result.time[:len(run.time)]
    for flag in ("clutch_locked", "brake_locked"):
        got = fr.switch_times(run.time, run.outputs[flag])
        expected = fr.switch_times(t, fr.column(ref, f"driveline.{flag}")[:len(t)])
        assert len(got) == len(expected) > 0, (flag, got, expected)
        assert np.max(np.abs(np.array(got) - np.array(expected))) <= STEP * (1 + 1e-9), (flag, got, expected)
    assert run.outputs["brake_locked"][-1] == 1.0 and run.outputs["clutch_locked"][-1] == 0.0


# ----------------------------------------------------------------------------- building
def test_co_simulation_only_components_are_refused_for_model_exchange(tmp_path):
    from fmu.build import BuildError, build
    for name in ("HydraulicUnit", "ShiftController", "vehicle_kmh"):
        with pytest.raises(BuildError, match=f"^{name}: Co-Simulation only"):
            build([name], tmp_path, interface="me")
    assert not list(tmp_path.glob("*.fmu"))


def test_building_another_interface_into_a_folder_removes_its_stamp(tmp_path):
    """A folder's stamp vouches for the FMUs of one interface: a Model Exchange FMU built into
    a folder of Co-Simulation FMUs removes it, so ensure_built builds them again."""
    from fmu.build import STAMP, build, sources_digest
    (tmp_path / STAMP).write_text(sources_digest() + "\n")        # a Co-Simulation folder's stamp
    (path,) = build(["Vehicle"], tmp_path, interface="me")
    assert not (tmp_path / STAMP).exists()
    assert read_model_description(str(path)).coSimulation is None
