"""How a run ends and where it writes (issue 13 items 1-5, issue 14 item 7): results folders,
--overwrite, SIGINT/SIGTERM/SIGHUP, an FMU calling exit() in process, slaves freed on every path,
one-line usage errors.

The signal and exit() tests run ``python -m cosim.cli run`` in a subprocess on systems of the C
test FMUs (tests/cfmu_build.py) and check what is on disk afterwards.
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

from cfmu_build import chain_system

from cosim import CosimError, FMUSlave, SystemStructure, SystemStructureError, read_timeseries, run
from cosim.cli import main
from cosim.execution import Execution, RunInterrupted

ROOT = Path(__file__).resolve().parents[2]


def hostile_system(fmus, crash_mode=0, fault_mode=0, stop_time=0.05):
    """A healthy integrator A and the hostile integrator C (crash in the step from 0.02 s)."""
    s = SystemStructure(name="hostile", start_time=0.0, stop_time=stop_time, base_step=1e-3)
    s.add_component("A", fmus["integrator"], parameters={"x0": 1.0})
    s.add_component("C", fmus["hostile"], parameters={"crash_mode": crash_mode, "fault_mode": fault_mode,
                                                       "fault_time": 0.02})
    return s


def _cli(*args, **kw):
    # no report.html: these runs are about signals and folders (the page: tests/cosim/test_report_page.py)
    return subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", "--no-report", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _leftovers(pid: int) -> list[str]:
    import tempfile
    return [p for p in os.listdir(tempfile.gettempdir()) if p.startswith(f"cosim-{pid}-")]


def _consistent(out: Path) -> dict:
    """run.json, the CSV and the Parquet agree on the rows and the last time."""
    info = json.loads((out / "run.json").read_text())
    table = read_timeseries(out)
    assert len(table) == info["rows"] == len(read_timeseries(out / "timeseries.csv"))
    assert table.time[-1] == info["end_time"]
    return info


# ---- signals ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("signame,engine", [("SIGTERM", "native"), ("SIGTERM", "python"), ("SIGINT", "native"),
                                            ("SIGHUP", "python")])
def test_signal_stops_the_run_and_keeps_its_rows(c_fmus, tmp_path, signame, engine):
    ssd = chain_system(c_fmus, stop_time=1e5).write_ssd(tmp_path / "chain")
    out = tmp_path / "out"
    proc = _cli(ssd, "--output", out, "--engine", engine, "--no-progress")
    csv = out / "timeseries.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not csv.exists() or csv.stat().st_size < 100_000):
        time.sleep(0.05)
    sig = getattr(signal, signame)
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:     # it did not stop: never leave a run to 1e5 s filling the disk
            proc.kill()
            proc.communicate()
    assert proc.returncode == 128 + sig, err
    info = _consistent(out)
    assert info["status"] == "interrupted" and info["signal"] == signame and info["error"] is None
    assert info["rows"] > 1000 and info["steps"] == info["rows"] - 1 and info["engine"] == engine
    assert f"interrupted by {signame} at t = " in err and str(out) in err
    table = read_timeseries(out)
    assert np.allclose(table["A.x"], 1.0 + table.time)
    assert not _leftovers(proc.pid)


class _Signalling(FMUSlave):
    """Sends a signal to its own process in one step and counts its frees."""

    freed: list = []

    def __init__(self, *a, signum=None, at_step=None, times=1):
        super().__init__(*a)
        self.signum, self.at_step, self.times, self.steps = signum, at_step, times, 0

    def do_step(self, t, h):
        if self.signum is not None and self.steps == self.at_step:
            for _ in range(self.times):
                os.kill(os.getpid(), self.signum)
                time.sleep(0.001)                   # the Python handler runs between the two
        self.steps += 1
        return super().do_step(t, h)

    def free(self):
        _Signalling.freed.append(self.name)
        super().free()


def test_signal_in_process_stops_before_the_next_step(c_fmus, tmp_path):
    _Signalling.freed = []
    before = signal.getsignal(signal.SIGTERM)

    def factory(name, path, description):
        return _Signalling(name, path, description, signum=signal.SIGTERM if name == "B" else None, at_step=10)

    with pytest.raises(RunInterrupted) as e:
        run(chain_system(c_fmus), slave_factory=factory, output_dir=tmp_path)
    result = e.value.result
    assert e.value.signal == "SIGTERM" and result.status == "interrupted" and result.info["signal"] == "SIGTERM"
    assert result.steps == 11 and result.end_time == pytest.approx(0.011)      # step 10 was finished
    assert _consistent(tmp_path)["status"] == "interrupted"
    assert sorted(_Signalling.freed) == ["A", "B", "G", "H"]
    assert signal.getsignal(signal.SIGTERM) is before                           # restored
    result = run(chain_system(c_fmus), slave_factory=factory, raise_errors=False)
    assert result.status == "interrupted" and result.info["signal"] == "SIGTERM"


def test_second_signal_acts_as_before(c_fmus, tmp_path):
    """A second SIGINT in the same step: the previous handler's KeyboardInterrupt, results kept."""
    _Signalling.freed = []

    def factory(name, path, description):
        return _Signalling(name, path, description, signum=signal.SIGINT if name == "B" else None, at_step=10,
                           times=2)

    with pytest.raises(KeyboardInterrupt) as e:
        run(chain_system(c_fmus), slave_factory=factory, output_dir=tmp_path)
    assert not isinstance(e.value, RunInterrupted)
    info = _consistent(tmp_path)
    assert info["status"] == "interrupted" and info["signal"] == "SIGINT" and info["end_time"] == 0.01
    assert sorted(_Signalling.freed) == ["A", "B", "G", "H"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# ---- an FMU that calls exit() in process --------------------------------------------------------------

@pytest.mark.parametrize("engine", ["native", "python"])
def test_fmu_calling_exit_is_reported(c_fmus, tmp_path, engine):
    ssd = hostile_system(c_fmus, crash_mode=4).write_ssd(tmp_path / "hostile")
    out = tmp_path / "out"
    proc = _cli(ssd, "--output", out, "--engine", engine, "--record", "A.x", "--record", "C.x")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert ("cosim: error: component 'C': its FMU called exit(3) in fmi2DoStep at t = 0.02 s (base step 20), "
            "which ends the whole process; run it in a worker process (--isolate C)") in err
    info = _consistent(out)
    assert info["status"] == "failed" and info["error"]["component"] == "C" and info["rows"] == 21
    assert np.allclose(read_timeseries(out)["A.x"], 1.0 + read_timeseries(out).time)
    assert not _leftovers(proc.pid)


# ---- slaves freed on every path ------------------------------------------------------------------------

def test_slaves_freed_when_prepare_or_the_run_fails(c_fmus, tmp_path):
    (tmp_path / "out" / "timeseries.csv").mkdir(parents=True)    # a folder where the CSV goes
    _Signalling.freed = []
    ex = Execution(chain_system(c_fmus), slave_factory=_Signalling, output_dir=tmp_path / "out")
    with pytest.raises(CosimError, match="cannot create"):
        ex.prepare()                        # the recorder cannot create its files
    assert sorted(_Signalling.freed) == ["A", "B", "G", "H"]
    _Signalling.freed = []
    result = run(hostile_system(c_fmus, fault_mode=1), slave_factory=_Signalling, raise_errors=False)
    assert result.status == "failed" and sorted(_Signalling.freed) == ["A", "C"]


# ---- results folders -----------------------------------------------------------------------------------

def test_default_folders_are_never_shared(c_fmus, tmp_path, monkeypatch, capsys):
    from datetime import datetime
    import cosim.output.outputs

    class Frozen(datetime):
        @classmethod
        def now(cls, tz=None):
            return datetime(2026, 1, 2, 3, 4, 5)

    monkeypatch.setattr(cosim.output.outputs, "datetime", Frozen)
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(ssd), "-q"]) == 0
    assert main(["run", str(ssd), "-q"]) == 0
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["chain-20260102-030405",
                                                                          "chain-20260102-030405-2"]
    for p in (tmp_path / "results").iterdir():
        assert _consistent(p)["status"] == "completed"


def test_output_folder_with_results_needs_overwrite(c_fmus, tmp_path, capsys):
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    out = tmp_path / "out"
    assert main(["run", str(ssd), "--output", str(out), "-q"]) == 0
    capsys.readouterr()                     # the first run's warnings (plain exchange by default)
    assert main(["run", str(ssd), "--output", str(out), "--stop-time", "0.01", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [f"cosim: error: results folder {out} holds an earlier run's results "
                                        "(timeseries.csv, timeseries.parquet, run.json, report.html); choose another folder "
                                        "or pass --overwrite to replace them"]
    assert _consistent(out)["rows"] == 51                      # the earlier run is untouched
    assert main(["run", str(ssd), "--output", str(out), "--stop-time", "0.01", "--overwrite", "-q"]) == 0
    assert _consistent(out)["rows"] == 11


# ---- usage errors: one line, exit 2 ----------------------------------------------------------------------

@pytest.mark.parametrize("extra,text", [
    (["--step-size", "inf"], "argument --step-size: 'inf' is not finite"),
    (["--step-size", "nan"], "argument --step-size: 'nan' is not finite"),
    (["--step-size", "0"], "argument --step-size: '0' must be positive"),
    (["--step-size=-1e-3"], "argument --step-size: '-1e-3' must be positive"),
    (["--stop-time", "inf"], "argument --stop-time: 'inf' is not finite"),
    (["--tolerance", "0"], "--tolerance '0': '0' must be positive"),
    (["--tolerance", "X=1e-6"], "--tolerance names unknown component 'X' (components: A, G, B, H)"),
    (["--output", "/proc/x"], "results folder /proc/x: "),
    (["--output", "FILE"], "exists and is not a folder"),
])
def test_usage_errors_are_one_line(c_fmus, tmp_path, capsys, extra, text):
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    (tmp_path / "file").write_text("x")
    extra = [str(tmp_path / "file") if x == "FILE" else x for x in extra]
    with pytest.raises(SystemExit) as e:        # argparse's errors exit; the others return
        sys.exit(main(["run", str(ssd), "--output", str(tmp_path / "o"), *extra]))
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and text in err[0]
    assert not (tmp_path / "o").exists()            # no empty results folder left behind


def test_non_finite_times_in_a_system_are_refused(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)
    s.stop_time = float("inf")
    with pytest.raises(SystemStructureError, match=r"stop time inf \(system file\) is not finite"):
        run(s)
    with pytest.raises(ValueError, match=r"step size inf \(given\) is not finite"):
        run(chain_system(c_fmus), step_size=float("inf"))
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "inf")
    text = ssd.read_text()
    assert 'stopTime="0.05"' in text
    ssd.write_text(text.replace('stopTime="0.05"', 'stopTime="INF"'))
    assert main(["run", str(ssd), "--output", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cosim: error: ") and "stopTime" in err[0]


# ---- a standard output closed by its reader (cosim info X.fmu | head -1) -------------------------------------

@pytest.mark.parametrize("command", [("cosim.cli", "info", "FMU"), ("cosim.cli", "info", "--json", "FMU"),
                                     ("cosim.cli", "validate", "SYSTEM"), ("wetclutch.cli", "parameters")])
def test_a_closed_stdout_ends_the_command_quietly(c_fmus, tmp_path, command):
    """The reader is gone before the command writes (its pipe closed at once): no BrokenPipeError
    traceback, nothing on stderr, exit 141 (128 + SIGPIPE, as a program killed by it)."""
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    module, *args = [str(c_fmus["gain"]) if a == "FMU" else str(ssd) if a == "SYSTEM" else a for a in command]
    proc = subprocess.Popen([sys.executable, "-m", module, *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=60) == 141 and err == ""


def test_run_command_ends_an_interrupted_command_in_one_line(capsys):
    """Outside a run's loop a stop signal raises Interrupted; run_command prints one line naming it
    and returns 128 + the signal; a run's RunInterrupted (signal by name) gives its own signal."""
    from cosim.lifecycle import Interrupted, run_command

    def interrupted_by(signum):
        def main():
            os.kill(os.getpid(), signum)       # raise_on_signals turns it into Interrupted
            time.sleep(5)
            return 0
        return main

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    assert run_command("prog", interrupted_by(signal.SIGTERM)) == 143
    assert run_command("prog", interrupted_by(signal.SIGHUP)) == 129
    assert {s: signal.getsignal(s) for s in before} == before          # restored
    assert capsys.readouterr().err.splitlines() == ["prog: interrupted by SIGTERM", "prog: interrupted by SIGHUP"]

    from types import SimpleNamespace

    def raises(exc):
        def main():
            raise exc
        return main
    stopped = RunInterrupted(SimpleNamespace(info={"signal": "SIGTERM"}, end_time=0.5))
    assert run_command("prog", raises(stopped)) == 143
    assert run_command("prog", raises(Interrupted(signal.SIGINT))) == 130
    assert capsys.readouterr().err.splitlines() == ["prog: interrupted by SIGTERM", "prog: interrupted by SIGINT"]
