"""Model Exchange can't hang or lose the run (issue 23 item 1): the hostile C ME FMU
(tests/cfmus_me_hostile/hostile_me, its faults by ``mode`` from ``fault_time`` = 0.02 s; built by
the session fixture ``hostile_me_fmus``) run by ``cosim run`` in a child process with a time-out (a fork, tests/forked_cli.py; the signal test starts a fresh one), so a
hang fails the test instead of blocking it. Each fault ends in one line naming the component (and
the variable and time where there is one), exit 1, and the rows so far with ``run.json`` on disk;
a stop signal during the solve ends the run as interrupted.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import cfmu3_me_build
import cfmu_me_build
import cosim
import forked_cli
from cfmu_me_build import compile_fmu
from cosim import read_timeseries

ROOT = Path(__file__).resolve().parents[2]
hostile_me_fmus = cfmu_me_build.hostile_me_fmus       # the session fixture
FAULT_TIME = 0.02      # [s] hostile_me's fault_time
TIMEOUT = 120          # [s] for one run of the command: a hang fails the test
#: the warning of a lone FMU's input, which nothing can feed (cosim.ssp.system_check.check_unconnected_inputs)
UNCONNECTED = "WARNING: input not connected"


def _run(fmu, out, *extra, mode=None, timeout=TIMEOUT):
    """``cosim run FMU`` (step 0.01 s to the FMU's stop time 0.1 s) in a child process (:mod:`forked_cli`):
    (exit status, stderr lines)."""
    args = ["run", fmu, "--step-size", "0.01", "--output", out, "--no-progress", "-q", "--no-report",
            *extra]                                   # the page: tests/cosim/test_report_page.py
    if mode is not None:
        args += ["--param", f"hostile_me.mode={mode}"]
    proc = forked_cli.run("cosim.cli", args, cwd=ROOT, timeout=timeout)
    lines = proc.stderr.strip().splitlines()
    return proc.returncode, [line for line in lines if not line.startswith(UNCONNECTED)]


def _failed(out: Path, rows_to: float) -> dict:
    """run.json says failed; the CSV and Parquet hold the rows 0 ... ``rows_to`` [s] of x = t."""
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["component"] == "hostile_me"
    table = read_timeseries(out)
    assert len(table) == info["rows"] == len(read_timeseries(out / "timeseries.csv"))
    assert table.time[-1] == pytest.approx(rows_to, abs=1e-12)
    assert np.allclose(table["hostile_me.x"], table.time, atol=1e-9)
    return info


def _one_line_error(code, err, pattern):
    """Exit 1, the error in one line matching ``pattern``, then the line saying where the rows are."""
    import re
    assert code == 1, err
    assert len(err) == 2 and err[0].startswith("cosim: error: ") and "results up to t = " in err[1], err
    assert re.search(pattern, err[0]), err[0]


# ---- non-finite derivatives and indicators ---------------------------------------------------------------

@pytest.mark.parametrize("mode,pattern", [
    (1, r"the derivative of state 'x' is nan at t = (\S+) s \(fmi2GetDerivatives\)"),
    (2, r"the derivative of state 'x' is inf at t = (\S+) s \(fmi2GetDerivatives\)"),
    (3, r"event indicator 0 \(of 1\) is nan at t = (\S+) s \(fmi2GetEventIndicators\)"),
    (4, r"event indicator 0 \(of 1\) is -inf at t = (\S+) s \(fmi2GetEventIndicators\)")])
def test_non_finite_derivatives_and_indicators_are_refused(hostile_me_fmus, tmp_path, mode, pattern):
    import re
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, mode=mode)
    _one_line_error(code, err, r"component 'hostile_me': " + pattern)
    t = float(re.search(pattern, err[0]).group(1))
    assert FAULT_TIME <= t < FAULT_TIME + 0.01          # where the FMU turned it non-finite, not later
    info = _failed(out, 0.01)                          # the solver's step that met it began before 0.02 s
    assert info["error"]["variable"] == ("x" if mode <= 2 else None)


# ---- the event iteration ---------------------------------------------------------------------------------

@pytest.mark.parametrize("extra,bound", [((), 100), (("--me-max-event-iterations", 7), 7)])
def test_an_fmi2_event_iteration_that_never_ends_is_bounded(hostile_me_fmus, tmp_path, extra, bound):
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, *extra, mode=5)
    _one_line_error(code, err, rf"component 'hostile_me': the event iteration at t = 0.02 s did not end after "
                               rf"{bound} fmi2NewDiscreteStates calls")
    info = _failed(out, 0.01)
    assert info["model_exchange"]["hostile_me"]["limits"]["event_iterations"] == bound


@pytest.fixture(scope="module")
def endless_fmi3(c_fmi3_me_fmus, tmp_path_factory):
    """staircase3 on a copy of the FMI 3.0 scaffold whose fmi3UpdateDiscreteStates always asks for more."""
    from fmpy import platform_tuple
    tmp = tmp_path_factory.mktemp("endless3")
    header = cfmu3_me_build.FMI3_ME_HEADER
    text = header.read_text()
    include = '"../../cfmus3/common/cfmu3_not_provided.h"'
    assert include in text and "*needUpdate = fmi3False;" in text
    text = text.replace(include, f'"{(header.parent / include.strip(chr(34))).resolve()}"')
    (tmp / "cfmu3_me.h").write_text(text.replace("*needUpdate = fmi3False;", "*needUpdate = fmi3True;"))
    src = cfmu_me_build.sources(cfmu3_me_build.CFMU3_ME_DIR)["staircase3"]
    return compile_fmu(src, tmp / "staircase3.fmu", tmp / "cfmu3_me.h", platform_tuple)


c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus


@pytest.mark.parametrize("extra,bound", [((), 100), (("--me-max-event-iterations", 3), 3)])
def test_an_fmi3_event_iteration_that_never_ends_is_bounded(endless_fmi3, tmp_path, extra, bound):
    out = tmp_path / "out"
    code, err = _run(endless_fmi3, out, "--stop-time", "1", *extra)
    assert code == 1 and len(err) == 2, err
    assert (f"component 'staircase3': the event iteration at t = 0 s did not end after {bound} "
            f"fmi3UpdateDiscreteStates calls") in err[0]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["component"] == "staircase3"


# ---- nextEventTime ---------------------------------------------------------------------------------------

def test_next_event_time_infinite_means_no_time_event(hostile_me_fmus, tmp_path):
    """+inf (mode 6) is "no time event": the run completes with x = t, no time event handled and
    as few solver steps as without it (mode 0); it used to make every internal step a time event."""
    records = {}
    for mode in (0, 6):
        out = tmp_path / f"out{mode}"
        code, err = _run(hostile_me_fmus["hostile_me"], out, mode=mode)
        assert code == 0, err
        info = json.loads((out / "run.json").read_text())
        table = read_timeseries(out)
        assert info["status"] == "completed" and table.time[-1] == pytest.approx(0.1)
        assert np.allclose(table["hostile_me.x"], table.time, atol=1e-9)
        records[mode] = info["model_exchange"]["hostile_me"]
    assert records[6]["statistics"]["events"]["time"] == 0 and records[6]["event_log"] == []
    assert records[6]["statistics"]["steps"] == records[0]["statistics"]["steps"]


@pytest.mark.parametrize("mode,what", [(7, r"-0\.98 s is before the event that set it"), (8, "nan s is not a number")])
def test_bad_next_event_times_are_refused(hostile_me_fmus, tmp_path, mode, what):
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, mode=mode)
    _one_line_error(code, err, rf"component 'hostile_me': the FMU's nextEventTime {what} \(event iteration at "
                               rf"t = 0.02 s\)")
    _failed(out, 0.01)


# ---- Zeno time events and chattering indicators: events per communication step ---------------------------

@pytest.mark.parametrize("mode,kind", [(9, "time"), (11, "state")])
def test_event_floods_are_bounded_per_communication_step(hostile_me_fmus, tmp_path, mode, kind):
    """Time events 1e-9 s apart (mode 9) and a relay chattering in a band of 2e-10 s (mode 11)."""
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, "--me-max-events", 500, mode=mode)
    _one_line_error(code, err, rf"component 'hostile_me': more than 500 events in one communication step \(the "
                               rf"last: {kind} at t = 0.0200\d* s")
    info = _failed(out, 0.02)
    me = info["model_exchange"]["hostile_me"]
    first_at_the_previous_end = mode == 9          # the time event at 0.02 s ends the step before
    assert me["limits"]["events_per_step"] == 500
    assert me["statistics"]["events"][kind] == 500 + first_at_the_previous_end


@pytest.mark.parametrize("mode,extra,pattern", [
    (1, (), r"the derivative of state 'x' is nan at t = \S+ s \(fmi2GetDerivatives\)"),
    (9, ("--me-max-events", 300), r"more than 300 events in one communication step"),
    (5, ("--me-max-event-iterations", 4), r"the event iteration at t = 0.02 s did not end after 4 fmi2NewDiscreteStates")])
def test_checks_and_bounds_hold_in_a_worker_process(hostile_me_fmus, tmp_path, mode, extra, pattern):
    """--isolate all: the ME slave in its worker gets the bounds and refuses the same way."""
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, "--isolate", "all", *extra, mode=mode)
    _one_line_error(code, err, r"component 'hostile_me': " + pattern)
    info = _failed(out, 0.01 if mode != 9 else 0.02)
    assert info["isolated"]


@pytest.mark.parametrize("mode,extra,pattern", [
    (2, (), r"the derivative of state 'x' is inf at t = \S+ s \(fmi2GetDerivatives\)"),
    (11, ("--me-max-events", 300), r"more than 300 events in one communication step \(the last: state"),
    (12, ("--me-max-solver-steps", 1500), r"more than 1500 solver steps in the communication step from t = 0.02 s")])
def test_checks_and_bounds_hold_with_connected_inputs(hostile_me_fmus, c_fmus, tmp_path, mode, extra, pattern):
    """hostile_me with its input u connected (to a gain of k = 0: u = 0, x = t): the solver stops at
    every communication point (CV_NORMAL) instead of running across them, with the same refusals."""
    from cosim import SystemStructure
    s = SystemStructure(name="fed", start_time=0.0, stop_time=0.1, base_step=0.01)
    s.add_component("G", c_fmus["gain"], parameters={"k": 0.0})
    s.add_component("hostile_me", hostile_me_fmus["hostile_me"], parameters={"mode": mode})
    s.connect("G.y", "hostile_me.u")
    out = tmp_path / "out"
    code, err = _run(s.write_ssd(tmp_path / "fed"), out, *extra)
    _one_line_error(code, err, r"component 'hostile_me': " + pattern)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["component"] == "hostile_me"
    table = read_timeseries(out)
    assert table.time[-1] == pytest.approx(0.02 if mode != 2 else 0.01) and len(table) == info["rows"]


def test_zeno_time_events_end_in_one_line(hostile_me_fmus, tmp_path):
    """Time events halving their distance to 0.025 s (mode 10) meet the rounding of time: the
    event that follows another at the same time is refused."""
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, mode=10)
    _one_line_error(code, err, r"component 'hostile_me': the FMU's nextEventTime 0.02499\d+ s is not after the "
                               r"event it follows at t = 0.02499\d+ s")
    _failed(out, 0.02)


# ---- solver steps per communication step, the largest solver step ---------------------------------------

def test_solver_steps_per_communication_step_are_bounded(hostile_me_fmus, tmp_path):
    """A discontinuous derivative without an event indicator (mode 12: x slides on x = 0.02) makes
    CVODE crawl; the step from 0.02 s stops at the bound, naming CVODE's last step."""
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, "--me-max-solver-steps", 2000, mode=12)
    _one_line_error(code, err, r"component 'hostile_me': more than 2000 solver steps in the communication step "
                               r"from t = 0.02 s to 0.03 s \(CVODE at t = \S+ s, last internal step \S+ s\)")
    info = _failed(out, 0.02)
    assert info["model_exchange"]["hostile_me"]["statistics"]["steps"] >= 2000


def test_default_limits_are_recorded(hostile_me_fmus, tmp_path):
    r = cosim.run(str(hostile_me_fmus["hostile_me"]), step_size=0.01, output_dir=tmp_path / "o")
    assert r.status == "completed"
    limits = json.loads((tmp_path / "o" / "run.json").read_text())["model_exchange"]["hostile_me"]["limits"]
    assert limits == {"event_iterations": 100, "events_per_step": 10_000, "solver_steps_per_step": 100_000}


@pytest.mark.parametrize("extra,text", [
    (("--me-max-step", "1e-9"), "--me-max-step = 1e-09 s: component 'hostile_me' would take at least 1e+07 solver "
                                "steps in each communication step of 0.01 s, more than the limit of 100000"),
    (("--me-max-step", "1e-5", "--me-max-solver-steps", "999"), "more than the limit of 999"),
    (("--me-max-events", "0"), "--me-max-events: 0 must be a whole number of at least 1")])
def test_bad_me_options_are_one_line_usage_errors(hostile_me_fmus, tmp_path, extra, text):
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus["hostile_me"], out, *extra)
    assert code == 2 and len(err) == 1 and err[0].startswith("cosim: error: ") and text in err[0], err
    assert not out.exists()


def test_a_tiny_max_step_from_python_is_refused(hostile_me_fmus):
    with pytest.raises(ValueError, match=r"me_max_step \(caller\) = 1e-09 s: .* more than the limit of 100000"):
        cosim.run(str(hostile_me_fmus["hostile_me"]), step_size=0.01, me_max_step=1e-9)


# ---- nominals --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("variant,value", [("hostile_me_negative_nominal", "-1.0"), ("hostile_me_zero_nominal", "0.0")])
def test_a_bad_nominal_is_one_line(hostile_me_fmus, tmp_path, variant, value):
    out = tmp_path / "out"
    code, err = _run(hostile_me_fmus[variant], out)
    _one_line_error(code, err, rf"component '{variant}': the nominal of state 'x' is {value} "
                               rf"\(fmi2GetNominalsOfContinuousStates at t = 0 s\); a nominal must be a positive "
                               rf"finite number")
    assert "CVode" not in err[0]
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["variable"] == "x"


# ---- stop signals during the solve -----------------------------------------------------------------------

@pytest.mark.parametrize("mode,extra,signame", [
    (12, ("--me-max-solver-steps", 10**12), "SIGTERM"),      # inside CVode's callbacks
    (11, ("--me-max-events", 10**12), "SIGINT"),             # between events
    (5, ("--me-max-event-iterations", 10**12), "SIGTERM"),   # in the event iteration
    (12, ("--me-max-solver-steps", 10**12, "--isolate", "all"), "SIGTERM"),   # the solve in a worker process
    (5, ("--me-max-event-iterations", 10**12, "--isolate", "all"), "SIGINT")])
def test_a_signal_during_the_solve_interrupts_the_run(hostile_me_fmus, tmp_path, mode, extra, signame):
    """With the bounds lifted, the run hangs in the step from 0.02 s (or 0.01 s); the signal ends
    it as interrupted: exit 128 + signal, run.json status interrupted with the rows so far. Isolated
    (``--isolate all``) the same, at once: the master, waiting for its worker, sees the signal
    (the worker ignores it) instead of waiting for the step's time-out."""
    out = tmp_path / "out"
    reached = tmp_path / "reached"      # made by the FMU (in whichever process runs it) at t >= fault_time
    args = [sys.executable, "-m", "cosim.cli", "run", str(hostile_me_fmus["hostile_me"]), "--step-size", "0.01",
            "--output", str(out), "--no-progress", "-q", "--no-report", "--param", f"hostile_me.mode={mode}",
            *map(str, extra)]
    started = time.monotonic()
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "HOSTILE_ME_REACHED": str(reached)})
    try:
        # the signal once the FMU has reached its fault (the endless step), however slow the start
        while not reached.exists() and time.monotonic() - started < 60 and proc.poll() is None:
            time.sleep(0.02)
        assert reached.exists() and proc.poll() is None, proc.communicate()
        sig = getattr(signal, signame)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + sig, err
    lines = err.strip().splitlines()
    assert lines[-1].startswith(f"cosim: interrupted by {signame} at t = "), err
    assert "Traceback" not in err and all(line.startswith(("cosim: ", "WARNING: ")) for line in lines), err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and info["signal"] == signame and info["error"] is None
    table = read_timeseries(out)
    assert len(table) == info["rows"] >= 2 and table.time[-1] == pytest.approx(info["end_time"])
    assert np.allclose(table["hostile_me.x"], table.time, atol=1e-9)
