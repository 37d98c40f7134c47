"""What a sweep file may make the machine do (issue 13, items 8, 3 and 5 on the sweep side).

A KPI is a built-in, a ``cosim.kpis`` entry point or an explicit ``PATH.py:FUNCTION``; nothing
else is imported, neither from the working directory (``python -m cosim_sweep`` in the sweep's
folder) nor from the standard library. A run stopped by a signal on its worker is not a result
(run again); the sweep stops on SIGTERM/SIGHUP as on Ctrl-C, resumable; no ``*.tmp`` is left.
The system is the C oscillator pair (~0.1 s a run)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import dask.distributed  # noqa: F401  (the sweep extra, part of .[test]: without it these tests fail, never skip)

from cfmu_build import oscillator_system
from cosim import plugins
import cosim_sweep as sw
from cosim.execution import RunResult

ROOT = Path(__file__).resolve().parents[2]

SWEEP = """
name = "osc"
system = "{system}"
kpi = "{kpi}"
record = {record}
[run]
step_size = 1e-3
stop_time = {stop}
[factors]
"M1.k" = {{ values = {values} }}
"""


@pytest.fixture(scope="module")
def osc_system(c_fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("trust-system")
    oscillator_system(c_fmus, base_step=1e-3, stop_time=4.0).write_ssd(d / "osc")
    return d / "osc"


def write(folder: Path, system: Path, kpi: str, record=("M1.x", "M2.x"), stop=0.2, values=(1.0, 2.0),
          name="sweep.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(SWEEP.format(system=system, kpi=kpi, record=list(record), stop=stop, values=list(values)))
    return path


def marker_script(path: Path, marker: Path) -> Path:
    """A program that, if it is ever run, leaves ``marker``."""
    path.write_text(f"#!/bin/sh\necho ran > {marker}\n")
    path.chmod(0o755)
    return path


def shadow_module(path: Path, marker: Path) -> Path:
    """A module that, if it is ever imported, leaves ``marker`` (and then fails)."""
    path.write_text(f"open({str(marker)!r}, 'w').write('imported')\nraise ImportError('shadow')\n")
    return path


def one_line_error(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


# ---------------------------------------------------------------------------- refused forms
@pytest.mark.parametrize("kpi", ["subprocess:run", "os:system", "json:loads", "cosim.execution:run", "mykpi:kpis"])
def test_kpi_outside_the_allowed_forms_is_refused(tmp_path, kpi):
    (tmp_path / "mykpi.py").write_text("def kpis(table):\n    return {}\n")
    path = write(tmp_path, tmp_path / "osc", kpi)
    with pytest.raises(sw.SweepError) as e:
        sw.read_sweep(path)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{path}: kpi = {kpi!r} is not allowed")
    assert "built-in (cosim_sweep:final_values, final_values)" in msg
    assert "'cosim.kpis'" in msg and "PATH.py:FUNCTION" in msg


def test_subprocess_run_attack_runs_nothing(osc_system, tmp_path, monkeypatch):
    """``kpi = "subprocess:run"`` called with the table runs ``time M1.x ...``: with a program
    ``M1.x`` on PATH that is the record list naming a script. Refused by the CLI (one line, exit 1)
    and by a worker given such a task (a failed row); the program never runs."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    marker = tmp_path / "ran"
    marker_script(bindir / "M1.x", marker)
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ['PATH']}"}
    path = write(tmp_path / "attack", osc_system, "subprocess:run")
    cmd = [sys.executable, "-m", "cosim_sweep", str(path), "--workers", "1", "--no-progress"]
    proc = subprocess.run(cmd, env=env, cwd=tmp_path / "attack", capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    line = one_line_error(proc.stderr)
    assert f"{path}: kpi = 'subprocess:run' is not allowed" in line
    assert not marker.exists()
    # a task that names it anyway (a crafted task on a worker): the same rule, a failed row
    task = sw.read_sweep(write(tmp_path / "ok", osc_system, "final_values")).tasks()[0]
    monkeypatch.setenv("PATH", env["PATH"])
    row = sw.execute_run({**task, "kpi": "subprocess:run"})
    assert row["status"] == "failed" and "is not allowed" in row["error"]
    assert not marker.exists()


def test_python_m_in_the_sweep_folder_imports_nothing_from_it(osc_system, tmp_path):
    """`python -m cosim_sweep` started in the sweep's folder: a kpi naming a module beside the sweep
    file is refused, and modules that the sweep and its Dask workers import later (dask, tqdm,
    multiprocessing) are not taken from there, under `python -m` and `cosim sweep`; the sweep runs."""
    folder = tmp_path / "study"
    folder.mkdir()
    markers = tmp_path / "markers"
    markers.mkdir()
    for name in ("mykpi", "dask", "tqdm", "multiprocessing", "numpy"):
        shadow_module(folder / f"{name}.py", markers / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    bad = write(folder, osc_system, "mykpi:kpis", name="bad.toml")
    proc = subprocess.run([sys.executable, "-m", "cosim_sweep", bad.name, "--workers", "1"], env=env, cwd=folder,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "kpi = 'mykpi:kpis' is not allowed" in one_line_error(proc.stderr)
    good = write(folder, osc_system, "cosim_sweep:final_values", name="good.toml")
    for out, cmd in (("out-m", [sys.executable, "-m", "cosim_sweep"]),
                     ("out-cli", [str(Path(sys.executable).parent / "cosim"), "sweep"])):
        proc = subprocess.run([*cmd, good.name, "--workers", "1", "-o", out], env=env, cwd=folder,
                              capture_output=True, text=True, timeout=180)
        assert proc.returncode == 0, proc.stderr
        assert sorted(p.name for p in markers.iterdir()) == []
        rows = sw.ResultStore(folder / out).rows()
        assert [r["status"] for r in rows] == ["ok", "ok"] and all(r["M1.x.final"] is not None for r in rows)


# ---------------------------------------------------------------------------- allowed forms
KPI_FILE = '''
import dataclasses


@dataclasses.dataclass
class Peak:              # a dataclass: the private module is in sys.modules
    value: float


def kpis(table):
    return {"peak_x1": Peak(float(max(table["M1.x"]))).value, "n": len(table["time"])}
'''


def test_explicit_file_kpi_on_the_workers(osc_system, tmp_path):
    """``kpi = "kpis/mine.py:kpis"``, relative to the sweep file's folder: loaded on the Dask
    workers from that file (not via sys.path); the KPIs are the function's."""
    folder = tmp_path / "study"
    (folder / "kpis").mkdir(parents=True)
    (folder / "kpis" / "mine.py").write_text(KPI_FILE)
    s = sw.read_sweep(write(folder, osc_system, "kpis/mine.py:kpis"))
    assert s.kpi == f"{folder / 'kpis' / 'mine.py'}:kpis"
    client, cluster = sw.make_client(workers=1)
    try:
        rep = sw.run_sweep(s, tmp_path / "out", client=client, progress=False)
    finally:
        client.close()
        cluster.close()
    assert rep.ok == 2 and rep.complete
    rows = sw.ResultStore(tmp_path / "out").rows()
    assert [r["n"] for r in rows] == [201, 201]
    assert rows[0]["peak_x1"] == pytest.approx(1.0) and all(r["peak_x1"] <= 1.0 + 1e-12 for r in rows)
    fn = plugins.load_plugin(s.kpi, sw.KPI_GROUP)
    assert fn.__module__.startswith("cosim_plugin_") and str(folder / "kpis") not in sys.path


def test_explicit_file_must_be_a_regular_file(tmp_path):
    os.mkfifo(tmp_path / "fifo.py")
    (tmp_path / "folder.py").mkdir()
    for kpi, why in (("fifo.py:kpis", "is not a regular file"), ("folder.py:kpis", "is not a regular file"),
                     ("missing.py:kpis", "cannot read")):
        with pytest.raises(sw.SweepError, match=why) as e:
            sw.read_sweep(write(tmp_path, tmp_path / "osc", kpi))
        assert str(e.value).startswith(f"{tmp_path / 'sweep.toml'}: kpi = {kpi!r}")


def test_explicit_file_without_the_function(tmp_path):
    (tmp_path / "mine.py").write_text("def other(table):\n    return {}\n")
    with pytest.raises(plugins.PluginError) as e:
        plugins.load_plugin("mine.py:kpis", sw.KPI_GROUP, base_dir=tmp_path, source="s.toml", key="kpi")
    assert str(e.value) == f"s.toml: kpi = 'mine.py:kpis': AttributeError: {tmp_path / 'mine.py'} has no 'kpis'"


@pytest.mark.parametrize("argv, dropped", [(["python", "-m", "cosim_sweep", "f.toml"], True),
                                           (["python", "-X", "dev", "-mcosim.cli", "run"], True),
                                           (["python", "-m", "pytest", "-m", "cosim"], False),
                                           (["python", "script.py", "-m", "cosim_sweep"], False),
                                           (["python", "-c", "pass", "-m", "cosim_sweep"], False)])
def test_working_directory_dropped_only_under_python_m_cosim(tmp_path, monkeypatch, argv, dropped):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "orig_argv", argv)
    monkeypatch.setattr(sys, "path", [str(tmp_path), "/elsewhere"])
    monkeypatch.delenv("PYTHONSAFEPATH", raising=False)
    plugins.drop_working_directory()
    assert sys.path == (["/elsewhere"] if dropped else [str(tmp_path), "/elsewhere"])
    assert (os.environ.get("PYTHONSAFEPATH") == "1") == dropped


def test_entry_point_kpi_by_name_and_by_value(osc_system, tmp_path, monkeypatch):
    """An installed distribution (a dist-info with entry_points.txt on sys.path) registers
    ``demo.final = demo_kpis:kpis`` in ``cosim.kpis``: a sweep names it either way."""
    site = tmp_path / "site"
    info = site / "demo_kpis-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: demo-kpis\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[cosim.kpis]\ndemo.final = demo_kpis:kpis\n")
    (site / "demo_kpis.py").write_text("def kpis(table):\n    return {'x1_end': float(table['M1.x'][-1])}\n")
    monkeypatch.syspath_prepend(str(site))
    for kpi in ("demo.final", "demo_kpis:kpis"):
        s = sw.read_sweep(write(tmp_path / kpi, osc_system, kpi))
        assert s.kpi == kpi
        row = sw.execute_run(s.tasks()[0])
        assert row["status"] == "ok", row["error"]
        assert row["x1_end"] == sw.execute_run({**s.tasks()[0], "kpi": "final_values"})["M1.x.final"]


# ---------------------------------------------------------------------------- signals
def fake_run(interrupt: dict):
    """A cosim.run that reports ``interrupted`` (SIGTERM) for the runs in ``interrupt``
    (``{M1.k: times}``), else completes: one row, x = k."""
    from cosim.observer.recorder import TimeSeries
    import numpy as np

    def run(system, parameters, record=None, output_dir=None, raise_errors=True, **options):
        k = parameters["M1.k"]
        if interrupt.get(k, 0) > 0:
            interrupt[k] -= 1
            return RunResult("interrupted", 0.0, 0.1, 100, None, None, info={"signal": "SIGTERM"})
        table = TimeSeries(["time", "M1.x"], np.array([[0.0, k], [0.2, k]]))
        return RunResult("completed", 0.0, 0.2, 200, table, None)
    return run


@pytest.fixture
def thread_client():
    from dask.distributed import Client
    c = Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None)
    yield c
    c.close()


def test_interrupted_run_is_retried_not_failed(osc_system, tmp_path, monkeypatch, thread_client):
    """A run whose RunResult is ``interrupted`` is not a row: submitted once more (ok the second
    time), or, interrupted again, left for the next call, which runs only it."""
    import cosim.api
    interrupt = {1.0: 1, 2.0: 5}
    monkeypatch.setattr(cosim.api, "run", fake_run(interrupt))
    s = sw.read_sweep(write(tmp_path, osc_system, "cosim_sweep:final_values", record=("M1.x",), values=(1.0, 2.0, 3.0)))
    rep = sw.run_sweep(s, tmp_path / "out", client=thread_client, progress=False)
    rows = {r["M1.k"]: r for r in sw.ResultStore(tmp_path / "out").rows()}
    assert sorted(rows) == [1.0, 3.0] and all(r["status"] == "ok" for r in rows.values())
    assert rows[1.0]["M1.x.final"] == 1.0
    assert not rep.complete and (rep.ok, rep.failed, rep.computed) == (2, 0, 2) and interrupt == {1.0: 0, 2.0: 3}
    assert "1 stopped by a signal on their worker: run again to resume" in str(rep)
    interrupt[2.0] = 0
    again = sw.run_sweep(s, tmp_path / "out", client=thread_client, progress=False)
    assert again.complete and (again.skipped, again.computed) == (2, 1)


@pytest.mark.parametrize("signum", [signal.SIGHUP, signal.SIGTERM])
def test_sweep_stops_on_sighup_and_sigterm_as_on_ctrl_c(osc_system, tmp_path, monkeypatch, thread_client, signum):
    import cosim.api
    monkeypatch.setattr(cosim.api, "run", fake_run({}))
    received = []
    previous = signal.signal(signum, lambda s, f: received.append(s))   # the test's own, restored after
    try:
        s = sw.read_sweep(write(tmp_path, osc_system, "cosim_sweep:final_values", values=[float(i) for i in range(8)]))
        seen = []

        def signal_after_three(row):
            seen.append(row["run_id"])
            if len(seen) == 3:
                os.kill(os.getpid(), signum)

        with pytest.raises(KeyboardInterrupt) as e:
            sw.run_sweep(s, tmp_path / "out", client=thread_client, progress=False, on_result=signal_after_three)
        assert e.value.exit_status == 128 + signum and received == []
        os.kill(os.getpid(), signum)             # the handler before the sweep is back
        assert received == [signum]
    finally:
        signal.signal(signum, previous)
    assert set(sw.ResultStore(tmp_path / "out").done()) == set(seen)
    rep = sw.run_sweep(s, tmp_path / "out", client=thread_client, progress=False)
    assert rep.complete and rep.skipped == len(seen) and rep.computed == 8 - len(seen)


def test_cli_sigterm_keeps_the_runs_and_resumes(osc_system, tmp_path):
    """`python -m cosim_sweep` under SIGTERM: exit 143, the finished runs in the table, no
    temporary left; run again: only the missing runs."""
    path = write(tmp_path, osc_system, "cosim_sweep:final_values", stop=12.0, values=[0.5 + 0.1 * i for i in range(12)])
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cosim_sweep", str(path), "-o", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "parts").glob("*.parquet"))) < 3:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "stopped by SIGTERM" in err
    assert list(out.rglob("*.tmp")) == []
    first = sw.ResultStore(out).done()
    assert 3 <= len(first) < 12
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"({12 - len(first)} run now, {len(first)} already done" in done.stdout


# ---------------------------------------------------------------------------- temporaries
def test_interrupted_part_write_leaves_no_temporary(tmp_path, monkeypatch):
    import pyarrow.parquet as pq
    store = sw.ResultStore(tmp_path / "out")
    real = pq.write_table

    def write_then_interrupt(table, where, *a, **k):
        real(table, where, *a, **k)
        raise KeyboardInterrupt

    monkeypatch.setattr(pq, "write_table", write_then_interrupt)
    row = {"run_id": "0123456789abcdef", "index": 0, "status": "ok"}
    with pytest.raises(KeyboardInterrupt):
        store.append(row)
    with pytest.raises(KeyboardInterrupt):
        store.compact()
    assert list((tmp_path / "out").rglob("*.tmp")) == []


def test_resumed_sweep_removes_stale_temporaries(tmp_path):
    """The ``*.tmp`` of a sweep that died (its pid gone; an older version's, without a pid) are
    removed by the next sweep; the one of a sweep still running is kept."""
    s = sw.read_sweep(write(tmp_path, tmp_path / "osc", "cosim_sweep:final_values"))
    out = tmp_path / "out"
    parts = out / "parts"
    parts.mkdir(parents=True)
    dead = subprocess.Popen(["true"])
    dead.wait()
    live = subprocess.Popen(["sleep", "60"])
    try:
        stale = [parts / "00000000000000000001-aaaa.parquet.tmp",
                 parts / f"00000000000000000002-bbbb.parquet.{dead.pid}.tmp", out / f"results.parquet.{dead.pid}.tmp"]
        kept = parts / f"00000000000000000003-cccc.parquet.{live.pid}.tmp"
        for f in stale + [kept]:
            f.write_bytes(b"PAR1")
        s.factors = []                       # nothing to run: only the folder's upkeep
        s.design = "grid"
        sw.ResultStore(out).append({"run_id": s.tasks()[0]["run_id"], "index": 0, "status": "ok"})
        sw.run_sweep(s, out, progress=False)
        assert [f for f in stale if f.exists()] == [] and kept.exists()
    finally:
        live.kill()
        live.wait()
