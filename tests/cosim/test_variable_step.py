"""The variable-step master (issue 16) on the split oscillator: the error against the analytic
solution falls with the step tolerance, a run with rejections equals a replay of its accepted
steps bit for bit, FMUs without state support run without rollback and are named, sampled
components' instants are never crossed, and the refusals are one line each."""
import json
import logging
import zipfile

import numpy as np
import pytest

import cosim
from cfmu_build import chain_system, oscillator_exact, oscillator_system
from cosim.algorithm.step_control import (MIN_RATIO, SAFETY, PIController, halved, normalized_error, read_schedule, refinement,
                                         write_schedule)
from cosim.algorithm.variable_step import StepSizeError
from cosim.algorithm.error_estimate import compare
from cosim.cli import main

TOLERANCES = [1e-2, 1e-3, 1e-4, 1e-5]


def _run(fmus, output_dir=None, base_step=1e-4, stop_time=4.0, **options):
    return cosim.run(oscillator_system(fmus, base_step=base_step, stop_time=stop_time), algorithm="variable",
                     algorithm_options=options, record=["M1.x", "M2.x"], output_dir=output_dir)


def _error(r):
    exact = oscillator_exact(r.time)
    return max(np.max(np.abs(r["M1.x"] - exact[:, 0])), np.max(np.abs(r["M2.x"] - exact[:, 2])))


def _stats(folder):
    return json.loads((folder / "run.json").read_text())["algorithm_statistics"]


def test_error_falls_with_the_tolerance(c_fmus):
    errors = [_error(_run(c_fmus, step_tolerance=tol)) for tol in TOLERANCES]
    slope = np.polyfit(np.log(TOLERANCES), np.log(errors), 1)[0]
    print(f"variable: errors {['%.3e' % e for e in errors]}, slope {slope:.3f}")
    assert all(b < 0.7 * a for a, b in zip(errors, errors[1:]))
    # the estimate sees the exchanged positions, whose local hold error is O(H^3): error ~ TOL^(1/3)
    assert 0.25 <= slope <= 0.5


def test_hold_error_bounds_the_change_of_the_exchanged_signals(c_fmus):
    """With hold_error the error of holding each exchanged output (half its change over a step) is
    bounded by the tolerance as well: no accepted step changes an output by more than 2 TOL of its
    scale (here max(1, |x|) = 1 for both masses) except at the minimum step, and the error against
    the analytic solution is smaller than by step doubling alone at each tolerance and falls with it."""
    plain, held = [], []
    for tol in (1e-2, 1e-3):
        r0 = _run(c_fmus, stop_time=1.0, step_tolerance=tol)
        r1 = _run(c_fmus, stop_time=1.0, step_tolerance=tol, hold_error="yes")
        plain.append(_error(r0))
        held.append(_error(r1))
        change = np.maximum(np.abs(np.diff(r1["M1.x"])), np.abs(np.diff(r1["M2.x"])))
        steps = np.diff(r1.time)
        # rows are at half steps: x is monotone over a step away from its turning points (small changes there)
        assert np.all((change <= 2 * tol * (1 + 1e-9)) | (steps <= 1e-4 * (1 + 1e-9))), change.max()
        assert np.max(np.abs(np.diff(r0["M1.x"]))) > 2 * tol        # step doubling alone allows more
    print(f"doubling {plain}, with hold error {held}")
    assert all(h < 0.5 * p for h, p in zip(held, plain)) and held[1] < 0.5 * held[0]


def test_rows_at_accepted_points_and_statistics(c_fmus, tmp_path):
    r = _run(c_fmus, tmp_path / "a", step_tolerance=1e-4)
    st = _stats(tmp_path / "a")
    steps = np.diff(r.time)
    assert len(r.time) == st["accepted_steps"] + 1 and r.time[0] == 0.0 and r.time[-1] == 4.0
    assert np.all(steps > 0) and steps.min() < 0.5 * steps.max()       # not a uniform grid
    assert st["min_step"] == pytest.approx(steps.min()) and st["max_step"] == pytest.approx(steps.max())
    assert st["mean_step"] == pytest.approx(4.0 / st["accepted_steps"])
    # step doubling: three FMU steps per pair of accepted half steps, plus three per rejection
    for comp in ("M1", "M2"):
        assert st["do_steps"][comp] == 3 * (st["accepted_steps"] - st["unestimated_steps"]) // 2 + \
            st["unestimated_steps"] + 3 * st["rejected_steps"]
        assert st["state_restores"][comp] == st["state_saves"][comp] + 2 * st["rejected_steps"]
    assert st["do_steps_total"] == sum(st["do_steps"].values())
    # the step that ended at each row, as a column of its own (0 at the first row)
    assert r["step_size"][0] == 0.0 and np.allclose(r["step_size"][1:], steps, rtol=0, atol=1e-12)


def test_replay_of_a_run_with_rejections_is_bit_identical(c_fmus, tmp_path):
    r = _run(c_fmus, tmp_path / "run", step_tolerance=1e-4, initial_step=0.4)
    st = _stats(tmp_path / "run")
    assert st["rejected_steps"] > 0 and st["rejections_at"][0] == 0.0
    replay = _run(c_fmus, tmp_path / "replay", step_schedule=str(tmp_path / "run" / "step_schedule.txt"))
    again = _stats(tmp_path / "replay")
    assert again["rejected_steps"] == 0 and again["accepted_steps"] == st["accepted_steps"]
    assert again["do_steps"] == {"M1": st["accepted_steps"], "M2": st["accepted_steps"]}
    assert again["state_saves"] == {"M1": 0, "M2": 0}
    assert replay.columns == r.columns and np.array_equal(replay.table.data, r.table.data)


def test_reported_in_the_measure_of_estimate_error(c_fmus, tmp_path):
    """Against a replay at half its steps (half the base step), the Richardson estimate of the variable
    run's error matches its true error from the analytic solution, as for the fixed-step runs."""
    r = _run(c_fmus, tmp_path / "run", step_tolerance=1e-4)
    steps = read_schedule(tmp_path / "run" / "step_schedule.txt")
    write_schedule(tmp_path / "half.txt", halved(steps))
    fine = _run(c_fmus, base_step=0.5e-4, step_schedule=str(tmp_path / "half.txt"))
    assert len(fine.time) == 2 * len(r.time) - 1
    estimate = compare(r, fine, 1e-4, 0.0)
    exact = oscillator_exact(r.time)
    for name, col in (("M1.x", 0), ("M2.x", 2)):
        true = np.max(np.abs(r[name] - exact[:, col]))
        print(f"{name}: estimated {estimate['outputs'][name]['estimated_error']:.3e}, true {true:.3e}")
        assert estimate["outputs"][name]["estimated_error"] == pytest.approx(true, rel=0.1)


def _patched(fmu, folder, name, *replacements):
    """A copy of the FMU with its modelDescription's ``(old, new)`` byte strings replaced."""
    out = folder / f"{name}.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                for old, new in replacements:
                    assert old in data
                    data = data.replace(old, new)
            dst.writestr(item, data)
    return out


def _without_state(fmu, folder):
    return _patched(fmu, folder, "oscillator_nostate", (b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"'))


def test_a_component_without_variable_steps_gets_its_default_step(c_fmus, tmp_path):
    fixed = b'canHandleVariableCommunicationStepSize="false"'
    s = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0)
    s.components[1].source = str(_patched(
        c_fmus["oscillator"], tmp_path, "osc_fixed", (b'canHandleVariableCommunicationStepSize="true"', fixed)))
    r = cosim.run(s, algorithm="variable", algorithm_options={"step_tolerance": 1e-3}, record=["M2.x"])
    ns = set(np.round(r.time * 1e9).astype(np.int64))
    assert set(range(0, 1_000_000_001, 10_000_000)) <= ns           # its DefaultExperiment stepSize, 0.01 s
    s.components[1].source = str(_patched(
        c_fmus["oscillator"], tmp_path, "osc_fixed_nostep", (b'canHandleVariableCommunicationStepSize="true"', fixed),
        (b' stepSize="0.01"', b"")))
    with pytest.raises(cosim.SystemStructureError, match="component 'M2': canHandleVariableCommunicationStepSize is "
                                                         "false and it has neither a step size hint nor"):
        cosim.run(s, algorithm="variable")


def test_fmus_without_state_run_without_rollback_and_are_named(c_fmus, tmp_path, caplog):
    fmus = dict(c_fmus, oscillator=_without_state(c_fmus["oscillator"], tmp_path))
    errors = []
    for tol in (1e-2, 1e-3):
        with caplog.at_level(logging.WARNING, logger="cosim"):
            caplog.clear()
            r = _run(fmus, tmp_path / f"t{tol:g}", step_tolerance=tol)
        warned = [m for m in caplog.messages if "canGetAndSetFMUstate" in m]
        assert len(warned) == 2 and "'M1'" in warned[0] and "'M2'" in warned[1]
        st = _stats(tmp_path / f"t{tol:g}")
        assert not st["rollback"] and st["without_state"] == ["M1", "M2"] and st["rejected_steps"] == 0
        assert st["state_saves"] == st["state_restores"] == {"M1": 0, "M2": 0}
        assert st["do_steps"]["M1"] == st["accepted_steps"]
        errors.append(_error(r))
    assert errors[1] < 0.5 * errors[0] < 0.05


def test_sampled_instants_are_never_crossed(c_fmus):
    s = oscillator_system(c_fmus, base_step=1e-4, stop_time=2.0)
    s.components[1].step_size_hint = 0.05
    r = cosim.run(s, algorithm="variable", algorithm_options={"step_tolerance": 1e-3, "max_step": 0.5},
                  record=["M1.x", "M2.x"])
    ns = np.round(r.time * 1e9).astype(np.int64)
    instants = np.arange(0, 2_000_000_001, 50_000_000)
    assert set(instants) <= set(ns)
    # M2 publishes only at its instants: between them its value is held
    held = ~np.isin(ns, instants)
    assert np.all(r["M2.x"][held] == r["M2.x"][np.searchsorted(ns, ns[held] // 50_000_000 * 50_000_000)])


def test_a_sampled_component_steps_at_each_instant_inside_events(c_fmus):
    """Steps accepted at the minimum step (an event: the next steps are taken once, without an estimate)
    cross no sampled instant unstepped: the gain G (period 0.01 s) is stepped once from each of its
    instants and publishes 3 * M1.x of the instant before (the master once skipped it after its first
    step inside an event, and a pythonfmu controller then stopped the run at its time)."""
    s = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0)
    s.add_component("G", c_fmus["gain"], parameters={"k": 3.0}, step_size_hint=0.01)
    s.connect("M1.x", "G.u")
    r = cosim.run(s, algorithm="variable", record=["M1.x", "G.y"], algorithm_options={
        "step_tolerance": 1e-12, "min_step": 0.01, "accept_at_min_step": "yes"})
    st = r.info["algorithm_statistics"]
    assert r.status == "completed" and st["unestimated_steps"] > 0.5 * st["accepted_steps"]   # mostly in events
    assert st["do_steps"]["G"] == 100
    ns = np.round(r.time * 1e9).astype(np.int64)
    at = ns % 10_000_000 == 0
    assert at.sum() == 101
    assert np.array_equal(r["G.y"][at][1:], 3.0 * r["M1.x"][at][:-1])


def test_minimum_step_stops_the_run_naming_component_and_estimate(c_fmus):
    with pytest.raises(StepSizeError, match=r"component 'M[12]': the error estimate of output 'x' is .* times the "
                                            r"step tolerance 1e-12 at the minimum step"):
        _run(c_fmus, stop_time=0.5, step_tolerance=1e-12, min_step=0.01, accept_at_min_step="no")
    r = _run(c_fmus, stop_time=0.5, step_tolerance=1e-12, min_step=0.01)        # accepted by default
    assert r.status == "completed" and np.allclose(np.diff(r.time), 0.005)


def test_refusals(c_fmus):
    with pytest.raises(ValueError, match="record_every = 2"):
        cosim.run(oscillator_system(c_fmus, base_step=1e-3), algorithm="variable", record_every=2)


def test_command_line_options_and_replay(c_fmus, tmp_path):
    ssd = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0).write_ssd(tmp_path / "osc")
    common = ["run", str(ssd), "--algorithm", "variable", "-q", "--no-progress"]
    assert main(common + ["--step-tolerance", "1e-4", "--max-step", "0.02", "--output", str(tmp_path / "a")]) == 0
    assert json.loads((tmp_path / "a" / "run.json").read_text())["algorithm_options"]["step_tolerance"] == 1e-4
    assert _stats(tmp_path / "a")["max_step"] <= 0.02 and _stats(tmp_path / "a")["step_tolerance"] == 1e-4
    assert main(common + ["--step-schedule", str(tmp_path / "a" / "step_schedule.txt"),
                          "--output", str(tmp_path / "b")]) == 0
    a, b = cosim.read_timeseries(tmp_path / "a"), cosim.read_timeseries(tmp_path / "b")
    assert np.array_equal(a.data, b.data) and _stats(tmp_path / "b")["state_saves"] == {"M1": 0, "M2": 0}


def test_feedthrough_refresh_runs_and_replays(c_fmus, tmp_path):
    """With refresh, the direct-feedthrough gain G is consistent at every accepted point (G.y = 3 A.x
    exactly, which plain exchange misses by one step), and the run with rejections replays bit for bit."""
    def run(folder, **options):
        s = chain_system(c_fmus, stop_time=0.2, base_step=1e-3)
        s.components[1].step_size_hint = None                            # G steps with the others
        return cosim.run(s, step_size=1e-4, algorithm="variable", feedthrough="refresh", output_dir=folder,
                         record=["A.x", "G.y", "B.x", "H.y"], algorithm_options=options)
    r = run(tmp_path / "run", step_tolerance=1e-6, initial_step=0.1)
    st = _stats(tmp_path / "run")
    assert st["rejected_steps"] > 0 and r.info["feedthrough_sweeps_made"] > 0
    assert np.array_equal(r["G.y"], 3.0 * r["A.x"])
    replay = run(tmp_path / "replay", step_schedule=str(tmp_path / "run" / "step_schedule.txt"))
    assert np.array_equal(replay.table.data, r.table.data)
    s = chain_system(c_fmus, stop_time=0.2, base_step=1e-3)
    s.components[1].step_size_hint = None
    plain = cosim.run(s, step_size=1e-4, algorithm="variable",
                      feedthrough="none", record=["A.x", "G.y"], algorithm_options={"step_tolerance": 1e-2})
    assert not np.array_equal(plain["G.y"], 3.0 * plain["A.x"])


# ---------------------------------------------------------------------------- a step an FMU discards
@pytest.fixture(scope="module")
def discard_fmu(tmp_path_factory):
    from cfmu_discard_build import build_discard_fmu
    return build_discard_fmu(tmp_path_factory.mktemp("cfmu-discard"))


H_MAX = 0.02      # s: M2 discards any step longer
DISCARDING = {"M2.h_max": H_MAX}


def _discarding_system(c_fmus, fmu, stop_time=2.0):
    s = oscillator_system(c_fmus, base_step=1e-4, stop_time=stop_time)
    s.components[1].source = str(fmu)
    return s


def test_a_discarded_step_is_rejected_and_repeated_smaller(c_fmus, discard_fmu, tmp_path):
    """M2 discards every step longer than h_max: each discard is a rejection (counted apart), the run
    completes with steps that M2 accepts, and it equals, bit for bit, the replay of its accepted steps
    with the plain oscillator (a discarded attempt leaves no trace: the states are restored)."""
    r = cosim.run(_discarding_system(c_fmus, discard_fmu), algorithm="variable", output_dir=tmp_path / "run",
                  algorithm_options={"step_tolerance": 1e-2, "initial_step": 0.1}, record=["M1.x", "M2.x"],
                  parameters=DISCARDING)
    st = _stats(tmp_path / "run")
    assert r.status == "completed" and r.time[-1] == 2.0
    assert st["discarded_steps"] > 0 and st["rejected_steps"] >= st["discarded_steps"]
    assert st["max_step"] <= H_MAX / 2 + 1e-12            # accepted half steps of coarse steps within h_max
    replay = cosim.run(oscillator_system(c_fmus, base_step=1e-4, stop_time=2.0), algorithm="variable",
                       algorithm_options={"step_schedule": str(tmp_path / "run" / "step_schedule.txt")},
                       record=["M1.x", "M2.x"])
    assert np.array_equal(replay.table.data, r.table.data)
    assert _error(r) < 0.05


def test_a_discarded_step_without_rollback_stays_an_error(c_fmus, discard_fmu, tmp_path):
    nostate = _patched(discard_fmu, tmp_path, "discard_nostate",
                       (b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"'))
    with pytest.raises(cosim.FMIStatusError, match="component 'M2': fmi2DoStep returned fmi2Discard") as info:
        cosim.run(_discarding_system(c_fmus, nostate), algorithm="variable", parameters=DISCARDING,
                  algorithm_options={"step_tolerance": 1e-2, "initial_step": 0.1})
    assert info.value.status == 2 and info.value.function == "fmi2DoStep"
    # at the minimum step a discard cannot be repeated smaller: the FMU's error, as it is
    with pytest.raises(cosim.FMIStatusError, match="fmi2Discard"):
        cosim.run(_discarding_system(c_fmus, discard_fmu), algorithm="variable", parameters=DISCARDING,
                  algorithm_options={"step_tolerance": 1e-2, "initial_step": 0.1, "min_step": 0.05})


# ---------------------------------------------------------------------------- --estimate-error
def test_estimate_error_replays_the_accepted_steps_halved(c_fmus, tmp_path):
    """--estimate-error of a variable-step run: the run at half the step is the replay of its accepted
    steps halved; the Richardson estimate matches the true error (analytic solution)."""
    r = cosim.run(oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0), algorithm="variable",
                  algorithm_options={"step_tolerance": 1e-4}, record=["M1.x", "M2.x"], estimate_error=True)
    estimate = r.info["error_estimate"]
    assert estimate["instants_compared"] == len(r.time) and set(estimate["outputs"]) == {"M1.x", "M2.x"}
    exact = oscillator_exact(r.time)
    for name, col in (("M1.x", 0), ("M2.x", 2)):
        true = np.max(np.abs(r[name] - exact[:, col]))
        assert estimate["outputs"][name]["estimated_error"] == pytest.approx(true, rel=0.1)


def test_estimate_error_on_the_command_line(c_fmus, tmp_path, capsys):
    ssd = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0).write_ssd(tmp_path / "osc")
    assert main(["run", str(ssd), "--algorithm", "variable", "--step-tolerance", "1e-4", "--estimate-error",
                 "--no-progress", "--output", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out           # TOL 1e-4: a grid of 1e-4 / 4 s (the resolution follows the tolerance)
    assert "base step 0.0001 s (system file) on a grid of 2.5e-05 s" in out
    assert "error estimate (against a run at 1.25e-05 s" in out
    est = json.loads((tmp_path / "a" / "run.json").read_text())["error_estimate"]
    assert est["largest"]["output"] in ("M1.x", "M2.x")


# ---------------------------------------------------------------------------- sweeps
def test_a_sweep_runs_the_variable_algorithm(c_fmus, tmp_path):
    """A sweep file's [run] algorithm = "variable": each run is the variable-step master's (its final
    values equal a direct run with the same parameters, and differ from fixed-step Jacobi's)."""
    import cosim_sweep as sw
    oscillator_system(c_fmus, base_step=1e-3, stop_time=4.0).write_ssd(tmp_path / "osc")
    (tmp_path / "sweep.toml").write_text('name = "osc-variable"\nsystem = "osc"\nkpi = "cosim_sweep:final_values"\n'
                                         'record = ["M1.x", "M2.x"]\n[run]\nalgorithm = "variable"\n'
                                         'stop_time = 2.0\n[design]\nkind = "grid"\n[factors]\n'
                                         '"M1.k" = { values = [0.5, 2.0] }\n')
    s = sw.read_sweep(tmp_path / "sweep.toml")
    for task in s.tasks(tmp_path / "out"):
        row = sw.execute_run(task)
        assert row["status"] == "ok", row["error"]
        system = oscillator_system(c_fmus, base_step=1e-3, stop_time=2.0)
        direct = cosim.run(system, algorithm="variable", parameters=task["parameters"], record=["M1.x", "M2.x"])
        fixed = cosim.run(system, parameters=task["parameters"], record=["M1.x", "M2.x"])
        final = [k for k in row if k.startswith("M1.x") and k.endswith("final")]
        assert final and row[final[0]] == direct["M1.x"][-1] != fixed["M1.x"][-1]
        assert row["step_size.final"] == direct["step_size"][-1] > 0      # the variable master's column


def _with_sampled_gain(fmus, stop_time=1.0):
    """The split oscillator with a gain G sampled every 0.01 s reading M1.x (G.y = 3 M1.x)."""
    s = oscillator_system(fmus, base_step=1e-4, stop_time=stop_time)
    s.add_component("G", fmus["gain"], parameters={"k": 3.0}, step_size_hint=0.01)
    s.connect("M1.x", "G.u")
    return s


def test_hold_error_at_the_instants_of_a_sampled_component(c_fmus, tmp_path):
    """By default (hold_error "instants") the change of each exchanged output of a continuous component
    over the step that ends at an instant of a sampled component is at most TOL of its scale (here
    max(1, |x|) = 1: x1(0) = 1 is the largest) unless that step is the smallest (one base step, 1e-4 s);
    elsewhere step doubling alone decides (larger changes than at the instants, fewer doSteps than
    bounding every step); with "no" the steps that end at instants are not bounded."""
    tol = 1e-3
    runs, stats = {}, {}
    for mode in ("instants", "yes", "no"):
        runs[mode] = cosim.run(_with_sampled_gain(c_fmus), algorithm="variable", record=["M1.x", "M2.x"],
                               output_dir=tmp_path / mode, algorithm_options={"step_tolerance": tol,
                                                                              "hold_error": mode})
        stats[mode] = _stats(tmp_path / mode)
    default = cosim.run(_with_sampled_gain(c_fmus), algorithm="variable", record=["M1.x", "M2.x"],
                        algorithm_options={"step_tolerance": tol})
    assert np.array_equal(default.table.data, runs["instants"].table.data)

    def changes(r):
        ns = np.round(r.time * 1e9).astype(np.int64)
        change = np.maximum(np.abs(np.diff(r["M1.x"])), np.abs(np.diff(r["M2.x"])))
        at = ns[1:] % 10_000_000 == 0
        return change, at, np.diff(r.time)
    change, at, steps = changes(runs["instants"])
    assert at.sum() == 100
    assert np.all((change[at] <= tol * (1 + 1e-9)) | (steps[at] <= 1e-4 * (1 + 1e-9))), change[at].max()
    assert change[~at].max() > 2 * tol                              # between instants step doubling alone
    change, at, steps = changes(runs["no"])
    assert change[at].max() > 2 * tol
    assert stats["no"]["do_steps_total"] < stats["instants"]["do_steps_total"] < stats["yes"]["do_steps_total"]


def test_without_a_sampled_component_the_default_bounds_the_chord_term(c_fmus, tmp_path):
    """The split oscillator (no sampled component): by default (hold_error "instants") each doubled step
    also bounds the distance of the exchanged positions at its mid point from the chord of the step (their
    hold error as signals, second order in the step like the estimate): the error against the analytic
    solution is smaller than by step doubling alone ("no") at each tolerance, and falls with it."""
    default, alone = [], []
    for tol in (1e-2, 1e-3, 1e-4):
        default.append(_error(_run(c_fmus, tmp_path / f"a{tol:g}", step_tolerance=tol)))
        alone.append(_error(_run(c_fmus, tmp_path / f"b{tol:g}", step_tolerance=tol, hold_error="no")))
    print(f"default {default}, step doubling alone {alone}")
    assert all(d < 0.8 * a for d, a in zip(default, alone))
    assert all(b < 0.7 * a for a, b in zip(default, default[1:]))


def test_the_grid_follows_the_tolerance_by_a_divisor_near_its_root():
    """The base step is divided by its smallest divisor from sqrt(1e-3 / TOL) to twice that: the
    downshift's 1e-4 s by 1, 1, 4, 10 at TOL 1e-2 ... 1e-5; a base step with few divisors
    (100042 ns = 2 x 50021) by the largest divisor below, never by 50021 (a grid of 2 ns)."""
    assert [refinement(1e-4, tol) for tol in (1e-2, 1e-3, 1e-4, 1e-5)] == [1, 1, 4, 10]
    assert refinement(100042e-9, 1e-4) == 2
    assert refinement(21e-9, 1e-5) == 7


def test_each_term_enters_the_controller_at_its_own_order():
    """A first-order term (error c H) and a second-order one (c H^2), each r times the tolerance: one rejection
    brings each to SAFETY times the tolerance (the first at H / r, the second at H / sqrt(r)), and a term at the
    tolerance is accepted and one above rejected whatever its order (the normalized error is 1 where the term is)."""
    unit = np.array([1e-3, 2e-3])                 # TOL s_i of two outputs
    for r in (1.5, 2.0, 4.0):                     # within the bound of the ratio (0.2)
        for first, e, order in ((unit * r, np.zeros(2), 1), (None, unit * r, 2)):
            err, j, own = normalized_error(e, first, unit, 2)
            ratio = PIController(2).rejected(err)
            assert j == 0 and ratio * r ** (1 / order) == pytest.approx(SAFETY)
            assert own == pytest.approx(r)           # what a message reports: the term's own ratio
    for scale in (1.0, 1.0 + 1e-12):
        err, _, _ = normalized_error(np.zeros(2), unit * scale, unit, 2)
        assert (err <= 1.0) == (scale == 1.0)
    assert normalized_error(np.zeros(0), None, np.zeros(0), 2) == (0.0, -1, 0.0)
    # the output whose term sets err, and that term's own ratio, where the outputs differ: output 0's doubling
    # term 1.5, output 1's first-order term 1.4 (err 1.96) and doubling term 1.8 (below 1.96: not the one)
    err, j, own = normalized_error(unit * [1.5, 1.8], unit * [0.0, 1.4], unit, 2)
    assert (j, err, own) == (1, pytest.approx(1.96), pytest.approx(1.4))
    err, j, own = normalized_error(unit * [1.5, 2.0], unit * [0.0, 1.4], unit, 2)     # the doubling term sets it
    assert (j, err, own) == (1, pytest.approx(2.0), pytest.approx(2.0))


def test_an_estimate_that_is_not_a_number_rejects_the_attempt():
    """An output NaN in one of the attempt's steps (the coarse one, say) makes its term NaN: that is an infinite
    error, so the attempt is retried smaller (at the minimum step: reported), not accepted because NaN <= 1 and
    NaN > 1 are both false; the other outputs' finite terms do not hide it."""
    unit = np.array([1e-3, 2e-3])
    for e, first, nan_at in (([np.nan, 0.0], None, 0), ([0.0, 0.5e-3], [np.nan, 0.0], 0), ([0.0, np.nan], [0.0, 0.0], 1)):
        err, j, own = normalized_error(np.array(e), None if first is None else np.array(first), unit, 2)
        assert (err, j, own) == (np.inf, nan_at, np.inf)
        assert PIController(2).rejected(err) == MIN_RATIO
