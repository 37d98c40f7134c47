"""The variable-step master on the downshift (issues 16, 28): at two adjacent step tolerances friction
work, shift duration and filtered jerk within 0.5 % of the monolithic run, with fewer FMU doSteps
(all components, rejected and estimating steps included) than the fixed-step run that first meets
0.5 % (5e-5 s); by default (no option but the tolerance) within 0.5 % at every tolerance 1e-2 ... 1e-5
and converging as the tolerance falls; the study's rows and its plot of the step size."""
import json

import pytest

from wetclutch import accuracy
from wetclutch.cosimulation import run_downshift_cosim

pytestmark = pytest.mark.slow   # whole downshifts

TARGET = ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3")


@pytest.fixture(scope="module")
def mono(downshift_reference):
    """The monolithic downshift's KPIs (scenarios.run_downshift(), the session's reference run of it)."""
    return downshift_reference.kpis


def test_two_adjacent_tolerances_meet_half_a_percent_for_fewer_do_steps(mono, tmp_path):
    fixed = run_downshift_cosim(step_size=5e-5)
    assert all(abs(fixed.kpis[k] / mono[k] - 1) < 5e-3 for k in TARGET)
    fixed_cost = accuracy.fixed_do_steps(fixed.result.info)
    for tol in (1e-2, 1e-3):
        run = run_downshift_cosim(step_size=accuracy.VARIABLE_RESOLUTION, algorithm="variable",
                                  output_dir=tmp_path / f"{tol:g}",
                                  algorithm_options={"step_tolerance": tol, "min_step": accuracy.VARIABLE_MIN_STEP,
                                                     "accept_at_min_step": "yes"})
        stats = json.loads((tmp_path / f"{tol:g}" / "run.json").read_text())["algorithm_statistics"]
        errors = {k: run.kpis[k] / mono[k] - 1 for k in TARGET}
        print(f"TOL {tol:g}: {errors}, {stats['do_steps_total']} doSteps against {fixed_cost}")
        assert all(abs(e) < 5e-3 for e in errors.values()), errors
        assert stats["do_steps_total"] < fixed_cost
        assert stats["events"] and all(a < b for a, b, _ in stats["events"])    # where it sat at the minimum


def test_study_rows_and_step_plot(tmp_path, monkeypatch, downshift_reference):
    # the study's monolithic reference (scenarios.run_downshift()) is the session's run of it
    monkeypatch.setattr(accuracy.scenarios, "run_downshift", lambda: downshift_reference)
    study = accuracy.run_study((), out_dir=tmp_path / "new", variable_tolerances=(accuracy.PLOT_TOLERANCE,))
    assert study["reference"]["friction_work_J"] == downshift_reference.kpis["friction_work_J"]
    (row,) = study["rows"]
    assert row["algorithm"] == "variable" and row["status"] == "terminated" and row["do_steps"] > 0
    assert "| variable | hold | refresh | TOL 0.001 |" in (tmp_path / "new" / "accuracy.md").read_text()
    assert (tmp_path / "new" / "variable_steps.png").stat().st_size > 10_000


def test_the_downshift_command_summarizes_the_variable_steps(tmp_path, capsys):
    """`wetclutch downshift --algorithm variable` prints the accepted and rejected steps and the
    doSteps, as run.json's algorithm_statistics has them."""
    from wetclutch import cli
    out = tmp_path / "run"
    assert cli.main(["downshift", "--algorithm", "variable", "--step-tolerance", "1e-2", "--min-step", "1e-4",
                     "--accept-at-min-step", "yes", "--step-size", "1e-5", "--no-plots", "--no-reference",
                     "--quiet", "--output", str(out)]) == 0
    stats = json.loads((out / "run.json").read_text())["algorithm_statistics"]
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("variable steps:"))
    assert f"{stats['accepted_steps']} accepted" in line and f"{stats['rejected_steps']} rejected" in line
    assert f"{stats['do_steps_total']} FMU doSteps" in line


LADDER = (1e-2, 1e-3, 1e-4, 1e-5)
#: the KPIs compared over the tolerance ladder: the three targets and the two parts of the friction work
PARTS = TARGET + ("clutch_friction_work_J", "brake_friction_work_J")


@pytest.fixture(scope="module")
def ladder(cosim_downshift_to_window):
    """The default variable-step downshift (nothing but the tolerance: the system's 1e-4 s base step, the
    default minimum step and hold error at the sampled instants) at each tolerance of :data:`LADDER`, and
    the fixed-step run of the system (Jacobi at that base step: the session's run), each ending at the KPI
    window."""
    fixed = cosim_downshift_to_window
    runs = {tol: run_downshift_cosim(accuracy.END_AT_WINDOW, algorithm="variable",
                                     algorithm_options={"step_tolerance": tol}) for tol in LADDER}
    return fixed, runs


def test_the_default_variable_step_downshift_meets_half_a_percent_at_every_tolerance(mono, ladder):
    """`--algorithm variable` with nothing else completes at every tolerance 1e-2 ... 1e-5 and meets
    issue 28's 0.5 % of the monolithic run on friction work, shift duration and filtered jerk (before
    the hold error at the sampled instants: friction work -0.63 ... -0.67 %, the clutch breakaway seen
    after the 5 ms controller sample; docs/accuracy.md)."""
    for tol, run in ladder[1].items():
        errors = {k: run.kpis[k] / mono[k] - 1 for k in TARGET}
        print(f"default variable, TOL {tol:g}: {errors}")
        assert run.result.status == "terminated" and run.kpis["shift_completed"]
        assert all(abs(e) < 5e-3 for e in errors.values()), (tol, errors)


def test_the_default_variable_step_downshift_converges_as_the_tolerance_falls(mono, ladder):
    """As the tolerance falls 1e-2 -> 1e-5 the default run converges to the fixed-step run at its
    resolution (the system's base step): the distance of every KPI of :data:`PARTS` to that run does not
    grow (within 1e-6 of it: the rounding of runs that take the same steps). Against the monolithic run
    the errors of the clutch and brake work, the shift duration and the jerk do not grow either; the
    friction work's does, by less than the fixed run's own -0.057 %, from a cancellation of its parts at
    the coarse tolerances (docs/accuracy.md)."""
    fixed, runs = ladder
    to_fixed = {k: [abs(r.kpis[k] / fixed.kpis[k] - 1) for r in runs.values()] for k in PARTS}
    to_mono = {k: [abs(r.kpis[k] / mono[k] - 1) for r in runs.values()] for k in PARTS}
    print(f"against the fixed run: {to_fixed}\nagainst the monolithic run: {to_mono}")
    for k, errors in to_fixed.items():
        assert all(b <= a + 1e-6 for a, b in zip(errors, errors[1:])), (k, errors)
    for k in PARTS[1:]:
        assert all(b <= a + 1e-6 for a, b in zip(to_mono[k], to_mono[k][1:])), (k, to_mono[k])
    assert abs(fixed.kpis["friction_work_J"] / mono["friction_work_J"] - 1) < 1e-3
    assert max(to_fixed["friction_work_J"][-2:]) < 1e-4          # converged to the fixed run at 1e-4 and 1e-5
