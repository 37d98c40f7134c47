"""``wetclutch downshift`` stopped by a scheduler's SIGTERM: exit 143, the results up to it kept and
marked interrupted, never taken for a finished run; Ctrl-C in the phases outside the master's
stepping loop (the monolithic run, the FMU build, the reference run): one line, exit 130, what was
finished kept and marked."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest


pytestmark = pytest.mark.slow   # wetclutch downshift in a subprocess

@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_signal_stops_the_downshift_and_keeps_its_rows(built_fmus, tmp_path, sig):
    fmu_dir = next(iter(built_fmus.values())).parent
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "wetclutch.cli", "downshift", "--fmu-dir", str(fmu_dir),
                             "--output", str(out), "--no-plots", "--no-reference", "--step-size", "2e-5",
                             "--engine", "cosim"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv = out / "timeseries.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if csv.is_file() and csv.stat().st_size > 20000:   # rows past the header: the run is stepping
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    os.kill(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert f"interrupted by {signal.Signals(sig).name}" in stderr and "Traceback" not in stderr
    master = json.loads((out / "run.json").read_text())
    assert master["status"] == "interrupted" and master["signal"] == signal.Signals(sig).name
    kpis = json.loads((out / "kpis.json").read_text())
    assert kpis["run"]["status"] == "interrupted" and kpis["kpis"] == {}
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("time,") and len(rows) > 10
    t_last = float(rows[-1].split(",")[0])
    assert 0 < t_last < 0.74 and t_last == pytest.approx(master["end_time"], abs=1e-9)


# ---- Ctrl-C outside the master's stepping loop (issue 23 item 7) -----------------------------------------

def _start(*args, cwd=None):
    """``wetclutch ARGS`` in a subprocess, its stderr read line by line into a list by a thread."""
    import threading
    proc = subprocess.Popen([sys.executable, "-m", "wetclutch.cli", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, "")), daemon=True)
    reader.start()
    return proc, lines, reader


def _interrupt_when(proc, lines, reader, text: str, sig=signal.SIGINT, timeout=240):
    """Send ``sig`` once a stderr line holds ``text``; (exit status, stderr lines, stdout)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None and not any(text in line for line in lines):
        time.sleep(0.05)
    assert proc.poll() is None, ("the command ended before the phase", lines)
    os.kill(proc.pid, sig)
    try:
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    reader.join(timeout=10)
    return proc.returncode, [line.rstrip("\n") for line in lines], proc.stdout.read()


def _one_interrupt_line(code, lines, phase):
    assert code == 130, lines
    assert not any("Traceback" in line for line in lines), lines
    stop = [line for line in lines if "interrupted by SIGINT" in line]
    assert len(stop) == 1 and f"interrupted by SIGINT during {phase};" in stop[0], lines


def test_ctrl_c_in_the_monolithic_run_keeps_its_rows(downshift_reference, tmp_path):
    """The rows up to the interruption are the reference's first rows (the same solver, the same grid);
    ``--fresh-reference``: the solver runs (the session's reference cache holds the run), and the cache's
    entry stays whole (nothing half-written replaces it)."""
    from cosim import read_timeseries
    from wetclutch import reference_cache
    out = tmp_path / "mono"
    proc, lines, reader = _start("downshift", "--engine", "monolithic", "--output", out, "--no-plots",
                                 "--fresh-reference")
    code, lines, stdout = _interrupt_when(proc, lines, reader, " %  t = ")      # the first progress line
    _one_interrupt_line(code, lines, "the monolithic run")
    kpis = json.loads((out / "kpis.json").read_text())
    assert kpis["run"]["status"] == "interrupted" and kpis["run"]["signal"] == "SIGINT" and kpis["kpis"] == {}
    record = json.loads((out / "run.json").read_text())
    assert record["status"] == "interrupted" and record["solver"]["stopped_by"] == "interrupted"
    table = read_timeseries(out)
    ref = downshift_reference.result
    n = len(table)
    assert 10 < n < len(ref) and record["rows"] == n
    assert np.array_equal(table.time, ref.time[:n])
    for name in ("downshift.hydraulics.chamber.pressure", "downshift.driveline.motor_speed"):
        assert np.allclose(table[name], ref[name][:n], rtol=1e-9, atol=1e-9)
    kept = reference_cache.load_or_run_entry("downshift")
    assert kept.cached and np.array_equal(kept.run.result.data, ref.data)


def test_ctrl_c_in_the_fmu_build_is_one_line(tmp_path):
    out, fmu_dir = tmp_path / "run", tmp_path / "fmus"
    proc, lines, reader = _start("downshift", "--output", out, "--fmu-dir", fmu_dir, "--no-plots", "--no-reference")
    code, lines, _ = _interrupt_when(proc, lines, reader, "building the FMUs")
    _one_interrupt_line(code, lines, "the FMU build and the co-simulation")
    kpis = json.loads((out / "kpis.json").read_text())
    assert kpis["run"]["status"] == "interrupted" and kpis["run"]["interrupted_during"].startswith("the FMU build")
    assert not (out / "run.json").exists() and not (out / "timeseries.csv").exists()
    import zipfile
    for fmu in fmu_dir.glob("*.fmu"):           # under the final names only whole FMUs
        assert zipfile.ZipFile(fmu).testzip() is None


def test_ctrl_c_in_the_reference_keeps_the_cosimulation(built_fmus, tmp_path):
    """Interrupted while the monolithic reference runs: the co-simulation's results and its KPIs stay
    (kpis.json interrupted, with the KPIs), the master's run.json as it finished."""
    fmu_dir = next(iter(built_fmus.values())).parent
    out = tmp_path / "run"
    proc, lines, reader = _start("downshift", "--output", out, "--fmu-dir", fmu_dir, "--fresh-reference",
                                 "--no-plots", "--step-size", "2e-4")
    code, lines, stdout = _interrupt_when(proc, lines, reader, "running the monolithic reference")
    _one_interrupt_line(code, lines, "the monolithic reference")
    kpis = json.loads((out / "kpis.json").read_text())
    master = json.loads((out / "run.json").read_text())["status"]
    assert master in ("completed", "terminated")          # the controller ends the shift: terminated
    assert kpis["run"]["status"] == "interrupted" and kpis["run"]["master_status"] == master
    assert kpis["kpis"] and "reference_wall_time_s" not in kpis["run"]
    assert not list(out.glob("*.png"))


def test_ctrl_c_in_build_fmu_is_one_line(tmp_path):
    """``python build_fmu.py`` interrupted while it builds: one line, exit 130, whole FMUs only."""
    import zipfile
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, str(root / "build_fmu.py"), "--out", str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and not list(tmp_path.glob("*.fmu")):
        time.sleep(0.05)                     # the first FMU is in place: the build goes on
    assert proc.poll() is None, proc.communicate()
    os.kill(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == f"build_fmu.py: interrupted by SIGINT; the FMUs built so far are in {tmp_path}"
    for fmu in tmp_path.glob("*.fmu"):
        assert zipfile.ZipFile(fmu).testzip() is None
