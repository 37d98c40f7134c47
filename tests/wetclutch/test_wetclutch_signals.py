"""``wetclutch downshift`` stopped by a scheduler's SIGTERM: exit 143, the results up to it kept and
marked interrupted, never taken for a finished run."""
import json
import os
import signal
import subprocess
import sys
import time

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
