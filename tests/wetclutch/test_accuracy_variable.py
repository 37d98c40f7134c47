"""The variable-step master on the downshift (issue 16): at two adjacent step tolerances friction
work, shift duration and filtered jerk within 0.5 % of the monolithic run, with fewer FMU doSteps
(all components, rejected and estimating steps included) than the fixed-step run that first meets
0.5 % (5e-5 s); the study's rows and its plot of the step size."""
import json

import pytest

from wetclutch import accuracy, scenarios
from wetclutch.cosimulation import run_downshift_cosim

pytestmark = pytest.mark.slow   # whole downshifts

TARGET = ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3")


@pytest.fixture(scope="module")
def mono():
    return scenarios.run_downshift().kpis


@pytest.mark.xfail(strict=True, reason="friction work -0.68 % at 1e-2, -0.64 % at 1e-3 since the HydraulicUnit "
                   "publishes its pack forces at the point (issue 28): the long steps before the clutch breakaway "
                   "see it late, which the step means' own +0.6 % used to offset (docs/accuracy.md, the variable "
                   "rows); --hold-error yes meets it, not a default")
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


def test_study_rows_and_step_plot(tmp_path):
    study = accuracy.run_study((), out_dir=tmp_path / "new", variable_tolerances=(accuracy.PLOT_TOLERANCE,))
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


def test_the_default_variable_step_downshift_completes_at_every_tolerance(mono):
    """`--algorithm variable` with nothing else (the system's 1e-4 s base step, the default minimum step,
    steps above the tolerance at the minimum step accepted as events) completes at every tolerance and
    meets the targets the default fixed-step run is held to (friction work and shift duration within
    1 %, filtered jerk within 3 %: tests/wetclutch/test_downshift_cosim.py). Not the 0.5 % of issue 28:
    the steps grow long in the quiet first 5 ms and the Gearset sees the clutch breakaway late
    (friction work -0.6 % at every tolerance; docs/accuracy.md, "Why smaller steps do not converge")."""
    for tol in (1e-2, 1e-3, 1e-4, 1e-5):
        run = run_downshift_cosim(accuracy.END_AT_WINDOW, algorithm="variable", algorithm_options={"step_tolerance": tol})
        errors = {k: run.kpis[k] / mono[k] - 1 for k in TARGET}
        print(f"default variable, TOL {tol:g}: {errors}")
        assert run.result.status == "terminated" and run.kpis["shift_completed"]
        assert abs(errors["friction_work_J"]) < 0.01 and abs(errors["shift_duration_s"]) < 0.01, errors
        assert abs(errors["peak_jerk_filtered_m_s3"]) < 0.03, errors
