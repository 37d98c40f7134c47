"""Component verification of the five FMUs (issue 3): each FMU, run standalone in FMPy on
input tables recorded from the monolithic downshift, reproduces the monolithic run; and
FMPy and libcosim give equal outputs for the same inputs and step.

Protocol (tests/fmu_runs.py): zero-order hold, the recorded inputs at t_k are set at the
start of each communication step, outputs are read after the inputs at t_k were set.
Error measure: max |FMU - monolithic| / peak |monolithic| over the whole downshift, with
the samples within one communication step of an event masked (the pack forces too: the
HydraulicUnit publishes them at the communication point, as every other output).
"""
from __future__ import annotations

import numpy as np
import pytest

from blocks.library import physics

import fmu_runs as fr

TOL = 1e-3            # issue 3: error at most 1e-3 of the signal's peak magnitude
STEP = 1e-4           # the communication step of the component verification [s]
HYDRAULIC_STEP = 1e-3  # the hydraulic unit also at 1 ms, over the whole run
#: 0.1 ms windows of the hydraulic unit [s]: the pre-fill from rest, the clutch pack lift-off
#: (about 0.148 s) and the brake pack contact (about 0.4865 s) with the start of phase (c)
HYDRAULIC_WINDOWS = ((0.0, 0.01), (0.13, 0.16), (0.48, 0.51))


# ----------------------------------------------------------------------------- helpers
def peak(reference, column):
    return float(np.max(np.abs(fr.column(reference, column))))


def events(reference) -> list[float]:
    """Times of the downshift's state-machine events (both grid rows around each): clutch
    and brake stick/slip switches and the piston's contact switches (x_c crossing 0 and h_p)."""
    t = reference.result.time
    x_c = fr.column(reference, "hydraulics.piston_position")
    return (fr.switch_times(t, fr.column(reference, "driveline.clutch_locked"))
            + fr.switch_times(t, fr.column(reference, "driveline.brake_locked"))
            + fr.crossing_times(t, x_c, 0.0)
            + fr.crossing_times(t, x_c, reference.parameters["free_travel"]))


def relative_errors(times, got: dict, expected: dict, peaks: dict, masked) -> dict[str, tuple[float, float, float]]:
    """{signal: (masked max error / peak, unmasked, time of the masked maximum)}."""
    out = {}
    for name, y in expected.items():
        e = np.abs(np.asarray(got[name]) - np.asarray(y)) / peaks[name]
        em = np.where(masked, 0.0, e)
        i = int(np.argmax(em))
        out[name] = (float(em[i]), float(np.max(e)), float(times[i]))
    return out


def check(errors: dict, tol: float = TOL, what: str = "") -> None:
    table = "\n".join(f"  {n:26s} {m:.3g} (unmasked {u:.3g}) at t = {t:.4f} s"
                      for n, (m, u, t) in errors.items())
    bad = [n for n, (m, _, _) in errors.items() if not m <= tol]
    assert not bad, f"{what}: error / peak above {tol:g} for {', '.join(bad)}:\n{table}"


# ----------------------------------------------------------------------------- Motor, Vehicle, controller
@pytest.mark.parametrize("name", ["Motor", "Vehicle", "ShiftController"])
def test_component_reproduces_the_monolithic_run(name, built_fmus, downshift_reference):
    ref = downshift_reference
    run = fr.component_run(built_fmus, ref, name, STEP)
    n = len(run.time) - 1
    assert run.time[-1] == pytest.approx(ref.result.time[-1])
    expected = fr.recorded_outputs(ref, name, STEP, n)
    peaks = {p: peak(ref, c) for p, c in fr.OUTPUTS[name].items()}
    masked = fr.event_mask(run.time, events(ref), STEP)
    check(relative_errors(run.time, run.outputs, expected, peaks, masked), what=f"{name} at {STEP:g} s")


def test_shift_controller_samples_every_tenth_step(built_fmus, downshift_reference):
    """At a 0.1 ms step the 1 ms controller changes its outputs only at step starts that are
    sample instants, and goes through the phases at the monolithic run's times."""
    run = fr.component_run(built_fmus, downshift_reference, "ShiftController", STEP)
    k = np.nonzero(np.diff(run.outputs["duty_cycle"]) != 0.0)[0] + 1
    assert k.size > 100
    assert np.all(k % 10 == 0)
    phase = run.outputs["phase"]
    starts = {int(p): float(run.time[np.argmax(phase >= p)]) for p in range(1, 5)}
    expected = downshift_reference.kpis["phase_start_s"]
    for p, key in zip(range(1, 5), "abcd"):
        assert starts[p] == pytest.approx(expected[key], abs=1e-9), key


# ----------------------------------------------------------------------------- Gearset
def test_gearset_reproduces_motor_speed_and_output_torque(built_fmus, downshift_reference):
    """The Gearset has no vehicle inertia (the driveline split): driven with the recorded
    output-shaft speed and acceleration, its motor speed is the monolithic one and its output
    torque is the torque the monolithic rigid driveline passes to the vehicle side,
    J2 omega_o_dot + T_fo (MODEL.md 12.4)."""
    ref = downshift_reference
    p = ref.parameters
    run = fr.component_run(built_fmus, ref, "Gearset", STEP)
    n = len(run.time) - 1
    rows = slice(0, n + 1)
    J2 = physics.vehicle_inertia_at_output(p["vehicle_mass"], p["wheel_radius"], p["final_drive_ratio"])
    T_fo = p["road_load_torque"] / p["final_drive_ratio"]
    vehicle_side = J2 * fr.column(ref, "driveline.output_acceleration")[rows] + T_fo
    expected = {"motor_speed": fr.column(ref, "driveline.motor_speed")[rows], "output_torque": vehicle_side}
    peaks = {"motor_speed": peak(ref, "driveline.motor_speed"), "output_torque": float(np.max(np.abs(vehicle_side)))}
    masked = fr.event_mask(run.time, events(ref), STEP)
    check(relative_errors(run.time, run.outputs, expected, peaks, masked), what="Gearset at 0.1 ms")


def test_gearset_other_outputs_reproduce_the_monolithic_run(built_fmus, downshift_reference):
    ref = downshift_reference
    run = fr.component_run(built_fmus, ref, "Gearset", STEP)
    expected = fr.recorded_outputs(ref, "Gearset", STEP, len(run.time) - 1)
    peaks = {q: peak(ref, c) for q, c in fr.OUTPUTS["Gearset"].items()}
    masked = fr.event_mask(run.time, events(ref), STEP)
    check(relative_errors(run.time, run.outputs, expected, peaks, masked), what="Gearset at 0.1 ms")
    # and it ends in locked 1st gear, like the monolithic run
    assert run.outputs["brake_locked"][-1] == 1.0 and run.outputs["clutch_locked"][-1] == 0.0


# ----------------------------------------------------------------------------- HydraulicUnit
def _hydraulic_peaks(ref):
    return {q: peak(ref, c) for q, c in fr.OUTPUTS["HydraulicUnit"].items()}


def test_hydraulic_unit_at_1ms_reproduces_the_monolithic_run(built_fmus, downshift_reference):
    """The whole downshift at a 1 ms step: every output, the pack forces included, against the
    monolithic samples at the same instants."""
    ref = downshift_reference
    run = fr.component_run(built_fmus, ref, "HydraulicUnit", HYDRAULIC_STEP)
    expected = fr.recorded_outputs(ref, "HydraulicUnit", HYDRAULIC_STEP, len(run.time) - 1)
    masked = fr.event_mask(run.time, events(ref), HYDRAULIC_STEP)
    check(relative_errors(run.time, run.outputs, expected, _hydraulic_peaks(ref), masked),
          what="HydraulicUnit at 1 ms")


@pytest.mark.parametrize("window", HYDRAULIC_WINDOWS, ids=lambda w: f"{w[0]:g}-{w[1]:g}s")
def test_hydraulic_unit_at_0_1ms_reproduces_the_monolithic_run(window, built_fmus, downshift_reference):
    """Windows at a 0.1 ms step, each started from the FMU's own state at the window start in
    its 1 ms run: every output, the pack forces in their contact transients included, against
    the monolithic samples at the same instants."""
    ref = downshift_reference
    start, stop = window
    run = fr.window_run(built_fmus, ref, "HydraulicUnit", STEP, start, stop, warm_step=HYDRAULIC_STEP)
    n = len(run.time) - 1
    assert run.time[0] == pytest.approx(start) and run.time[-1] == pytest.approx(stop)
    expected = fr.recorded_outputs(ref, "HydraulicUnit", STEP, n, k0=round(start / STEP))
    masked = fr.event_mask(run.time, events(ref), STEP)
    check(relative_errors(run.time, run.outputs, expected, _hydraulic_peaks(ref), masked),
          what=f"HydraulicUnit at 0.1 ms over {start:g}-{stop:g} s")


# ----------------------------------------------------------------------------- FMPy vs libcosim
#: (FMU, communication step [s], end of the compared run [s] or None for the whole run)
CROSS_CHECKS = [("HydraulicUnit", 1e-3, 0.05), ("Gearset", 1e-3, None), ("ShiftController", 1e-3, None),
                ("Motor", 1e-3, None), ("Vehicle", 1e-3, None), ("Gearset", 1e-4, 0.02)]


@pytest.mark.parametrize("name, step, stop", CROSS_CHECKS,
                         ids=[f"{n}-{s * 1e3:g}ms" for n, s, _ in CROSS_CHECKS])
def test_fmpy_and_libcosim_give_equal_outputs(name, step, stop, built_fmus, downshift_reference):
    """The same FMU, inputs and communication points in libcosim (override manipulator,
    last-value observer) and in FMPy: equal outputs to 1e-12 of their peak. The points are
    the doubles libcosim derives from integer nanoseconds (t_k = k*step_ns/1e9, the step the
    difference of two): the hydraulic unit's adaptive integrator notices a step size that
    differs in its last bit at the 1e-7 level."""
    fmpy_run, cosim_run = fr.cross_check_runs(built_fmus, downshift_reference, name, step, stop)
    assert len(cosim_run.time) == len(fmpy_run.time) > 10
    worst = {}
    for q, y in fmpy_run.outputs.items():
        scale = max(float(np.max(np.abs(y))), 1e-300)
        worst[q] = float(np.max(np.abs(cosim_run.outputs[q] - y))) / scale
    assert all(e <= 1e-12 for e in worst.values()), worst
    # the run did something: the outputs change over it
    assert any(np.ptp(y) > 0.0 for y in fmpy_run.outputs.values())
