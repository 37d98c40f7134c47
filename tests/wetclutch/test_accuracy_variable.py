"""The variable-step master on the downshift (issues 16, 28): at two adjacent step tolerances friction
work, shift duration and filtered jerk within 0.5 % of the monolithic run, with fewer FMU doSteps
(all components, rejected and estimating steps included) than the fixed-step run that first meets
0.5 % (5e-5 s); by default (no option but the tolerance) within 0.5 % at every tolerance 1e-2 ... 1e-5,
the error not growing as the tolerance falls (0.05 % at 1e-5) nor as the minimum step falls; the study's
rows and its plot of the step size."""
import json

import pytest

from wetclutch import accuracy, reference_cache
from wetclutch.cosimulation import run_downshift_cosim

pytestmark = pytest.mark.slow   # whole downshifts

TARGET = ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3")


@pytest.fixture(scope="module")
def mono():
    """The KPIs of the tight monolithic downshift (:data:`wetclutch.scenarios.TIGHT`, cached in the session's
    build folder for the workers): the default reference's own error (brake work +0.028 %, filtered jerk
    -0.015 %, friction work +0.008 %) is larger than the differences the ladders compare (docs/accuracy.md)."""
    return reference_cache.load_or_run("downshift", tight=True)[0].kpis


def test_two_adjacent_tolerances_meet_half_a_percent_for_fewer_do_steps(mono, tmp_path):
    fixed = run_downshift_cosim(step_size=5e-5)
    assert all(abs(fixed.kpis[k] / mono[k] - 1) < 5e-3 for k in TARGET)
    fixed_cost = accuracy.fixed_do_steps(fixed.result.info)
    for tol in (1e-2, 1e-3):
        run = run_downshift_cosim(step_size=accuracy.VARIABLE_RESOLUTION, algorithm="variable",
                                  output_dir=tmp_path / f"{tol:g}",
                                  algorithm_options={"step_tolerance": tol, "min_step": accuracy.VARIABLE_MIN_STEP,
                                                     "accept_at_min_step": "yes", "resolution": "base"})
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
    """As the tolerance falls 1e-2 -> 1e-5 the error against the monolithic run does not grow (issue 28's
    acceptance): of the filtered jerk, the clutch work and the brake work each, and of the friction work as
    its parts bound it (|error of the clutch work| + |error of the brake work| [J], which no cancellation of
    the parts makes small); of the shift duration (0.0064, 0.0015, 0.0009, 0.0006 %; a lock time at 1e-4 of
    0.0033 % before it took the last slipping row where the rows' ring speed had crossed zero before it:
    wetclutch.kpis, docs/accuracy.md (a)). At 1e-5 friction work, shift duration and jerk are within
    0.05 %, closer than the fixed-step run at the system's base step (friction work -0.048 %): the grid
    follows the tolerance (docs/accuracy.md). The friction work's own error: the next test."""
    fixed, runs = ladder

    def err(r, k):
        return abs(r.kpis[k] / mono[k] - 1)
    for k in ("peak_jerk_filtered_m_s3", "clutch_friction_work_J", "brake_friction_work_J"):
        e = [err(r, k) for r in runs.values()]
        assert all(b <= a + 1e-6 for a, b in zip(e, e[1:])), (k, e)
    parts = [abs(r.kpis["clutch_friction_work_J"] - mono["clutch_friction_work_J"])
             + abs(r.kpis["brake_friction_work_J"] - mono["brake_friction_work_J"]) for r in runs.values()]
    print(f"friction work's parts' errors [J]: {parts}")
    assert all(b <= a for a, b in zip(parts, parts[1:])), parts
    e = [err(r, "shift_duration_s") for r in runs.values()]
    assert all(b <= a for a, b in zip(e, e[1:])), e
    finest = runs[LADDER[-1]]
    assert all(err(finest, k) < 5e-4 for k in TARGET), {k: err(finest, k) for k in TARGET}
    assert err(finest, "friction_work_J") < err(fixed, "friction_work_J")


def test_the_friction_work_itself_does_not_grow_as_the_tolerance_falls(mono, ladder):
    """The friction work's own error against the tight reference does not grow as the tolerance falls 1e-2 -> 1e-5
    (issue 28 item 2: smaller steps must not give a worse answer), not only the bound of it by its parts (above).
    Since every term of the error estimate enters the step controller at its own order (the change before a
    sampled instant, first order in the step, as the square of its ratio to the tolerance:
    cosim.algorithm.step_control.normalized_error) 0.029, 0.0076, 0.0070, 0.0005 %; before, when that term was
    taken as of the controller's order 2, 0.051, 0.0048, 0.0059, 0.0012 %: the 1e-3 rung was small because the
    clutch work's +0.12 J (phase (a)) cancelled most of the brake work's -0.13 J (docs/accuracy.md, (a))."""
    e = [abs(r.kpis["friction_work_J"] / mono["friction_work_J"] - 1) for r in ladder[1].values()]
    print(f"friction work's errors: {e}")
    assert all(b <= a for a, b in zip(e, e[1:])), e


#: minimum steps [s], falling to the default (two base steps) at the default tolerance
MIN_STEPS = (1e-3, 6e-4, 4e-4, 2e-4)


def test_the_answer_does_not_get_worse_as_the_minimum_step_falls(mono):
    """At the default tolerance the errors of friction work, shift duration and filtered jerk against the
    monolithic run do not grow as the minimum step falls to its default (issue 28 item 2; before the chord
    term friction work was -0.118 % at 6e-4 s and -0.634 % at 4e-4 s: docs/accuracy.md)."""
    errors = {k: [] for k in TARGET}
    for h in MIN_STEPS:
        run = run_downshift_cosim(accuracy.END_AT_WINDOW, algorithm="variable", algorithm_options={"min_step": h})
        for k in TARGET:
            errors[k].append(abs(run.kpis[k] / mono[k] - 1))
    print(f"minimum steps {MIN_STEPS}: {errors}")
    for k, e in errors.items():
        # the lock is registered at a communication point: the shift duration down to one minimum step
        floor = [h / mono[k] if k == "shift_duration_s" else 0.0 for h in MIN_STEPS]
        assert all(b <= max(a, f) + 1e-6 for a, b, f in zip(e, e[1:], floor[1:])), (k, e)
