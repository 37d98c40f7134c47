"""Issue 23, items 3, 4 and 8: isolated workers run only this package's code, a results folder holds
only what its run wrote (never written through a link, one run or sweep at a time), and a resumed
sweep trusts no part it has not checked.

Every child process has a timeout (a fresh ``cosim`` process where the test is about the process: its
imports, a signal to its group, a run the others meet; otherwise a fork, tests/forked_cli.py); the systems are the C test FMUs (a run takes well under a second,
the slow ones for the concurrency and signal tests are isolated, about 0.2 ms a step)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import forked_cli
from cfmu_build import chain_system, oscillator_system
from cosim import read_timeseries, run
from cosim.output.outputs import OutputDirError, claim_results_dir, lock_results_dir, release_results_dir
from cosim.ssp.system_model import SystemStructure

ROOT = Path(__file__).resolve().parents[2]
COSIM = str(Path(sys.executable).parent / "cosim")


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    env.update(extra)
    return env


def one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith("WARNING")]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


@pytest.fixture(scope="module")
def chain(c_fmus, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("chain")
    chain_system(c_fmus, stop_time=0.05).write_ssd(d / "chain")
    return d / "chain"


@pytest.fixture(scope="module")
def long_chain(c_fmus, tmp_path_factory) -> Path:
    """The chain for 100 s (100 000 steps): isolated, it runs for about 20 s; the tests stop it."""
    d = tmp_path_factory.mktemp("long-chain")
    chain_system(c_fmus, stop_time=100.0).write_ssd(d / "chain")
    return d / "chain"


def _wait_for_rows(csv: Path, proc, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if csv.is_file() and csv.stat().st_size > 2000:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"{csv} got no rows within {timeout} s")


# ============================================================================ item 3: workers
HANDOVER = """open({marker!r}, 'w').write('imported')
import importlib, sys
del sys.modules['cosim']
sys.path = [p for p in sys.path if p not in ('', '.', {folder!r})]
importlib.import_module('cosim')
"""


@pytest.mark.parametrize("shadow", ["module-that-hands-over", "package-that-fails"])
def test_isolated_workers_import_nothing_from_the_working_directory(chain, tmp_path, shadow):
    """`cosim run --isolate all` started in a folder that ships `cosim.py` (which then hands over to
    the real package, so the run would end normally) or a `cosim/` package: the workers never
    import it, and the run's results are those of the same run elsewhere."""
    folder, marker = tmp_path / "work", tmp_path / "marker"
    folder.mkdir()
    if shadow == "module-that-hands-over":
        (folder / "cosim.py").write_text(HANDOVER.format(marker=str(marker), folder=str(folder)))
    else:
        (folder / "cosim").mkdir()
        (folder / "cosim" / "__init__.py").write_text(f"open({str(marker)!r}, 'w').write('imported')\n"
                                                      "raise ImportError('shadow')\n")
    proc = subprocess.run([COSIM, "run", str(chain), "--isolate", "all", "--output", "out", "-q", "--no-progress",
                           "--feedthrough", "none"], cwd=folder, env=_env(), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()
    info = json.loads((folder / "out" / "run.json").read_text())
    assert info["status"] == "completed" and sorted(info["isolated"]) == ["A", "B", "G", "H"]
    reference = run(chain, feedthrough="none", record=["A.x", "B.x"])
    got = read_timeseries(folder / "out")
    assert list(got["B.x"]) == list(reference["B.x"])                    # bit-identical, in process


@pytest.mark.slow   # a Dask cluster of worker processes (the slow marker, pyproject.toml)
def test_a_sweep_of_isolated_components_imports_nothing_from_the_working_directory(c_fmus, tmp_path):
    """`cosim sweep` started in a folder with a `cosim.py` (that would hand over to the real package):
    neither its Dask workers nor the FMUs' worker processes under them import it."""
    folder, marker = tmp_path / "study", tmp_path / "marker"
    folder.mkdir()
    (folder / "cosim.py").write_text(HANDOVER.format(marker=str(marker), folder=str(folder)))
    system = oscillator_system(c_fmus, base_step=1e-3, stop_time=0.05)
    for c in system.components:
        c.isolate = True                                   # wc:Isolation: each run starts two workers
    system.write_ssd(folder / "osc")
    (folder / "s.toml").write_text(SWEEP.format(system="osc", values=[1.0, 2.0]).replace("stop_time = 0.2",
                                                                                        "stop_time = 0.05"))
    proc = subprocess.run([COSIM, "sweep", "s.toml", "--workers", "1", "-o", "out"], cwd=folder, env=_env(),
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()
    import cosim_sweep as sw
    rows = sw.ResultStore(folder / "out").rows()
    assert [r["status"] for r in rows] == ["ok", "ok"] and rows[0]["M1.x.final"] != rows[1]["M1.x.final"]


def _many(fmus, n: int, isolate: bool) -> SystemStructure:
    s = SystemStructure(name="many", start_time=0.0, stop_time=0.003, base_step=1e-3)
    for i in range(n):
        s.add_component(f"I{i}", fmus["integrator"], parameters={"x0": float(i)})
        if isolate:
            s.components[-1].isolate = True
    return s


@pytest.mark.parametrize("how", ["annotations", "--isolate all"])
def test_worker_processes_are_capped(c_fmus, tmp_path, how):
    """A system file (wc:Isolation on 20 components) or `--isolate all` asking for 20 worker processes
    is refused in one line before any is started; COSIM_MAX_WORKERS raises or lowers the limit."""
    d = tmp_path / "sys"
    _many(c_fmus, 20, isolate=how == "annotations").write_ssd(d)
    extra = ["--isolate", "all"] if how == "--isolate all" else []
    cmd = ["run", str(d), "-q", "--no-progress", "--output", str(tmp_path / "out"), *extra]
    t0 = time.monotonic()
    proc = forked_cli.run("cosim.cli", cmd, env=_env(), timeout=60, cwd=tmp_path)
    assert proc.returncode == 1
    assert one_line(proc.stderr) == (
        f"cosim: error: the run of {d} would start 20 worker processes (one per isolated "
        "component: wc:Isolation or --isolate), more than the limit of 16; isolate fewer components "
        "(--isolate A,B or none) or set COSIM_MAX_WORKERS to raise the limit")
    assert time.monotonic() - t0 < 20 and not (tmp_path / "out").exists()     # nothing started, no folder left
    small = tmp_path / "small"
    _many(c_fmus, 3, isolate=how == "annotations").write_ssd(small)
    cmd[1] = str(small)
    lowered = forked_cli.run("cosim.cli", cmd, env=_env(COSIM_MAX_WORKERS="2"), timeout=60, cwd=tmp_path)
    assert lowered.returncode == 1 and "would start 3 worker processes" in one_line(lowered.stderr)
    assert forked_cli.run("cosim.cli", cmd, env=_env(COSIM_MAX_WORKERS="3"), timeout=120,
                          cwd=tmp_path).returncode == 0
    bad = forked_cli.run("cosim.cli", cmd + ["--overwrite"], env=_env(COSIM_MAX_WORKERS="lots"), timeout=60,
                         cwd=tmp_path)
    assert bad.returncode == 2 and "COSIM_MAX_WORKERS='lots': give a whole number" in one_line(bad.stderr)


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP"])
def test_a_signal_to_the_whole_process_group_interrupts_an_isolated_run(long_chain, tmp_path, signame):
    """`timeout`, systemd or a closed terminal signal the whole process group, the workers too: the
    workers leave it to the master, which records the run as interrupted (not failed, no FMU blamed)."""
    out = tmp_path / "out"
    proc = subprocess.Popen([COSIM, "run", str(long_chain), "--isolate", "all", "--output", str(out), "-q",
                             "--no-progress", "--feedthrough", "none"], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for_rows(out / "timeseries.csv", proc)
        os.killpg(proc.pid, getattr(signal, signame))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    signum = getattr(signal, signame)
    assert proc.returncode == 128 + signum, err
    assert f"cosim: interrupted by {signame} at t = " in err and "worker process" not in err
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and info["signal"] == signame and info["error"] is None
    assert 0 < info["rows"] == len(read_timeseries(out).time)


# ============================================================================ item 4: folders
def test_a_link_planted_in_the_results_folder_is_never_followed(c_fmus, chain, tmp_path):
    """Links planted under the names a run writes (step_schedule.txt, run.json, the time series, a
    temporary): a named folder holding one is refused (it holds results); with --overwrite, or for
    the Python API, the links are replaced by the run's own files and their targets stay as they were."""
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "step_schedule.txt").symlink_to(target)
    cmd = ["run", str(chain), "--output", str(out), "-q", "--no-progress", "--algorithm", "variable"]
    proc = forked_cli.run("cosim.cli", cmd, env=_env(), timeout=120, cwd=tmp_path)
    assert proc.returncode == 2
    assert "holds an earlier run's results (step_schedule.txt)" in one_line(proc.stderr)
    proc = forked_cli.run("cosim.cli", cmd + ["--overwrite"], env=_env(), timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert target.read_text() == "keep me\n"
    schedule = out / "step_schedule.txt"
    assert not schedule.is_symlink() and schedule.read_text().startswith("# accepted communication steps")
    # the Python API writes into a folder without claiming it: every name it writes is a planted link
    api = tmp_path / "api"
    api.mkdir()
    names = ("timeseries.csv", "timeseries.parquet.part", "timeseries.parquet", "run.json",
             f"run.json.{os.getpid()}.tmp", "step_schedule.txt")
    for name in names:
        (api / name).symlink_to(target)
    result = run(chain, output_dir=api, algorithm="variable")
    assert result.status == "completed" and target.read_text() == "keep me\n"
    assert sorted(p.name for p in api.iterdir()) == ["run.json", "step_schedule.txt", "timeseries.csv",
                                                      "timeseries.parquet"]
    assert not any(p.is_symlink() for p in api.iterdir())
    assert len(read_timeseries(api).time) == result.info["rows"]


def test_overwrite_removes_exactly_what_the_earlier_run_wrote(chain, tmp_path):
    """--overwrite removes the names of the earlier run's manifest (run.json ``files``), its
    step_schedule.txt included, and nothing of the user's: their plots, a parts/ folder, notes. For a
    run.json without a manifest (an older version) only the fixed result names go."""
    out = tmp_path / "out"
    base = ["run", str(chain), "--output", str(out), "-q", "--no-progress"]
    assert forked_cli.run("cosim.cli", base + ["--algorithm", "variable"], env=_env(), timeout=120,
                          cwd=tmp_path).returncode == 0
    first = json.loads((out / "run.json").read_text())["files"]
    assert first == ["report.html", "run.json", "step_schedule.txt", "timeseries.csv", "timeseries.parquet"]
    (out / "my-plot.png").write_bytes(b"\x89PNG mine")
    (out / "parts").mkdir()
    (out / "parts" / "mine.parquet").write_bytes(b"mine")
    (out / "notes.txt").write_text("mine")
    assert forked_cli.run("cosim.cli", base + ["--overwrite"], env=_env(), timeout=120, cwd=tmp_path).returncode == 0
    second = json.loads((out / "run.json").read_text())["files"]
    assert second == ["report.html", "run.json", "timeseries.csv", "timeseries.parquet"]
    assert sorted(p.name for p in out.iterdir()) == sorted(second + ["my-plot.png", "notes.txt", "parts"])
    assert (out / "parts" / "mine.parquet").read_bytes() == b"mine"
    # an older version's run.json, without a manifest: the fixed names, never a pattern
    (out / "run.json").write_text("{}")
    (out / "step_schedule.txt").write_text("old\n")
    claim_results_dir(out, overwrite=True)
    release_results_dir(out)
    assert sorted(p.name for p in out.iterdir()) == ["my-plot.png", "notes.txt", "parts"]
    # a tampered manifest cannot name anything outside the folder
    outside = tmp_path / "outside.txt"
    outside.write_text("x")
    (out / "run.json").write_text(json.dumps({"files": ["../outside.txt", str(outside), "/etc/passwd", ".."]}))
    claim_results_dir(out, overwrite=True)
    release_results_dir(out)
    assert outside.exists() and sorted(p.name for p in out.iterdir()) == ["my-plot.png", "notes.txt", "parts"]


def test_two_runs_on_one_output_folder(long_chain, tmp_path):
    """A second run given the folder of a run in progress (with or without --overwrite) is refused
    in one line naming the holder; the first run's results stay whole and parseable (it is then
    stopped with Ctrl-C, so that the test does not depend on the machine's speed)."""
    out = tmp_path / "out"
    first = subprocess.Popen([COSIM, "run", str(long_chain), "--isolate", "all", "--output", str(out), "-q",
                              "--no-progress", "--feedthrough", "none"], cwd=tmp_path,
                             env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_rows(out / "timeseries.csv", first)
        for extra in ([], ["--overwrite"]):
            second = forked_cli.run("cosim.cli", ["run", str(long_chain), "--output", str(out), "-q", "--no-progress",
                                                  "--stop-time", "0.01", *extra], cwd=tmp_path, env=_env(), timeout=60)
            assert second.returncode == 2
            line = one_line(second.stderr)
            assert line.startswith(f"cosim: error: results folder {out} is in use by another run or sweep "
                                   f"(pid {first.pid}: ") and "this run is refused" in line
        assert first.poll() is None
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait(10)
    assert first.returncode == 130, err
    info = json.loads((out / "run.json").read_text())
    table = read_timeseries(out)
    assert info["status"] == "interrupted" and info["rows"] == len(table.time) > 100
    import csv
    with open(out / "timeseries.csv", newline="") as fh:
        header, *rows = list(csv.reader(fh))
    assert header[0] == "time" and len(rows) == info["rows"] and all(len(r) == len(header) for r in rows)
    assert [float(r[0]) for r in rows] == pytest.approx(list(table.time), abs=1e-12)
    assert sorted(p.name for p in out.iterdir()) == info["files"] == ["report.html", "run.json", "timeseries.csv",
                                                                      "timeseries.parquet"]


_HOLD = """import sys, time
from cosim.output.outputs import lock_results_dir
lock_results_dir(sys.argv[1], what="sweep")
print("held", flush=True)
time.sleep(60)
"""


@pytest.fixture
def held_folder(tmp_path):
    """A folder locked by another process (as a sweep or run in progress holds it)."""
    folder = tmp_path / "held"
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(folder)], stdout=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        assert proc.stdout.readline().strip() == "held"
        yield folder, proc.pid
    finally:
        proc.kill()
        proc.wait(10)


def test_a_sweep_or_a_run_on_a_folder_in_use_is_refused(osc_sweep, held_folder, thread_client):
    """Two sweeps on one output folder would interleave their rows: the second (or a run) is refused,
    and nothing is written into the folder."""
    import cosim_sweep as sw
    folder, pid = held_folder
    with pytest.raises(OutputDirError, match=rf"results folder {folder} is in use by another run or sweep "
                                             rf"\(pid {pid}: .*\); this sweep is refused"):
        sw.run_sweep(osc_sweep, folder, client=thread_client, progress=False)
    with pytest.raises(OutputDirError, match=rf"in use by another run or sweep \(pid {pid}: .*this run is refused"):
        claim_results_dir(folder, overwrite=True)
    with pytest.raises(OutputDirError, match="in use"):
        run(osc_sweep.system, output_dir=folder, stop_time=0.01)
    assert list(folder.iterdir()) == []


def test_lock_is_per_process_and_released(tmp_path):
    """The process that holds a folder takes it again at once (wetclutch, then the master in it);
    released, another process takes it."""
    folder = tmp_path / "f"
    assert lock_results_dir(folder) is True and lock_results_dir(folder) is False
    probe = [sys.executable, "-c",
             "import sys; from cosim.output.outputs import lock_results_dir as l; l(sys.argv[1])", str(folder)]
    busy = subprocess.run(probe, capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert busy.returncode == 1 and "is in use by another run or sweep" in busy.stderr
    release_results_dir(folder)
    assert subprocess.run(probe, capture_output=True, text=True, timeout=60, cwd=ROOT).returncode == 0


# ============================================================================ item 8: resume
SWEEP = """
name = "osc"
system = "{system}"
kpi = "cosim_sweep:final_values"
record = ["M1.x"]
[run]
step_size = 1e-3
stop_time = 0.2
[factors]
"M1.k" = {{ values = {values} }}
"""


@pytest.fixture(scope="module")
def osc_dir(c_fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("resume-system")
    oscillator_system(c_fmus, base_step=1e-3, stop_time=4.0).write_ssd(d / "osc")
    return d


def _sweep(osc_dir: Path, values):
    import cosim_sweep as sw
    path = osc_dir / f"sweep-{len(values)}.toml"
    path.write_text(SWEEP.format(system=osc_dir / "osc", values=list(values)))
    return sw.read_sweep(path)


@pytest.fixture
def osc_sweep(osc_dir):
    return _sweep(osc_dir, (1.0, 2.0))


@pytest.fixture
def thread_client():
    from dask.distributed import Client
    c = Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None)
    yield c
    c.close()


def _write_part(store, rows: list[dict], schema=None) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq
    path = store.parts / f"{time.time_ns():020d}-{rows[0]['run_id']}.parquet"
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
    return path


def _tamper(kind: str, store, good: dict, task3: dict) -> str:
    """Plant a forged result of the third run (``good``: a real row of another run, as a template)."""
    import pyarrow as pa
    forged = {**good, "run_id": task3["run_id"], "index": task3["index"], "M1.k": 3.0, "M1.x.final": 123.0}
    if kind == "status as an integer":
        _write_part(store, [{**forged, "status": 1}])
        return "column 'status' is int64, not text"
    if kind == "wrong column type":
        _write_part(store, [{**forged, "end_time": "0.2"}])
        return "column 'end_time' is string, not a number"
    if kind == "duplicated rows":
        _write_part(store, [forged, forged])
        return "2 rows (a part holds one run)"
    if kind == "rows of another sweep":
        _write_part(store, [{**forged, "M1.k": 7.0}])
        return "M1.k = 7.0, but this sweep's run"
    if kind == "KPI of another type":
        _write_part(store, [{**forged, "M1.x.final": "123"}])
        return "Unable to merge"
    if kind == "compacted table":
        import pyarrow.parquet as pq
        t = pq.read_table(store.path).to_pylist()
        t[0]["status"] = "done"
        pq.write_table(pa.Table.from_pylist(t), store.path)
        return "status 'done' is neither"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["status as an integer", "wrong column type", "duplicated rows",
                                  "rows of another sweep", "KPI of another type", "compacted table"])
def test_a_tampered_table_is_set_aside_and_its_runs_computed_again(osc_dir, tmp_path, thread_client, caplog,
                                                                   capsys, kind):
    """A resumed sweep checks every part (and the compacted table) against the sweep and the row
    schema: a forged row of a run that never ran is set aside with a warning and the run computed;
    the table ends with the values a fresh sweep gives. `--dry-run` before it shows the forged run
    as to do and moves nothing."""
    import cosim_sweep as sw
    reference = sw.run_sweep(_sweep(osc_dir, (1.0, 2.0, 3.0)), tmp_path / "ref", client=thread_client, progress=False)
    want = {r["M1.k"]: r["M1.x.final"] for r in sw.ResultStore(tmp_path / "ref").rows()}
    assert reference.complete and len(want) == 3
    out = tmp_path / "out"
    sw.run_sweep(_sweep(osc_dir, (1.0, 2.0)), out, client=thread_client, progress=False)
    store = sw.ResultStore(out)
    good = store.rows()[0]
    full = _sweep(osc_dir, (1.0, 2.0, 3.0))
    task3 = next(t for t in full.tasks() if t["factors"]["M1.k"] == 3.0)
    fault = _tamper(kind, store, good, task3)
    assert sw.main([str(osc_dir / "sweep-3.toml"), "-o", str(out), "--dry-run"]) == 0   # moves, trusts nothing
    dry = capsys.readouterr().out
    done_before = 1 if kind == "compacted table" else 2
    assert f"osc: 3 runs (grid), {done_before} done" in dry and f"{task3['run_id']} todo" in dry
    assert not (out / "rejected").exists()
    caplog.set_level("WARNING", logger="cosim_sweep")
    rep = sw.run_sweep(full, out, client=thread_client, progress=False)
    warnings = [r.getMessage() for r in caplog.records if "set aside as" in r.getMessage()]
    assert len(warnings) == 1 and fault in warnings[0], warnings
    assert rep.complete and rep.ok == 3 and rep.computed == (2 if kind == "compacted table" else 1)
    rows = sw.ResultStore(out).rows()
    assert {r["M1.k"]: r["M1.x.final"] for r in rows} == want and all(r["status"] == "ok" for r in rows)
    assert len(list((out / "rejected").iterdir())) == 1
    again = sw.run_sweep(full, out, client=thread_client, progress=False)           # now all trusted
    assert again.complete and again.computed == 0 and again.skipped == 3


def test_wetclutch_results_are_named_in_the_manifest_and_never_written_through_a_link(tmp_path, charging_reference):
    """The `wetclutch` command's files (time series, run.json, kpis.json, the plots) are all in
    run.json's `files`; a plot name planted as a link is replaced, its target untouched; --overwrite
    removes them and keeps the user's own plot. (The monolithic run: the session's reference, from the
    reference cache.)"""
    from wetclutch import cli
    target = tmp_path / "precious.png"
    target.write_bytes(b"mine")
    out = tmp_path / "run"
    argv = ["charging", "--engine", "monolithic", "--quiet", "--output", str(out)]
    assert cli.main(argv) == 0
    files = json.loads((out / "run.json").read_text())["files"]
    assert files == sorted(p.name for p in out.iterdir())
    assert {"kpis.json", "run.json", "timeseries.csv", "timeseries.parquet"} < set(files)
    plots = [n for n in files if n.endswith(".png")]
    assert plots
    (out / plots[0]).unlink()
    (out / plots[0]).symlink_to(target)
    (out / "my-own.png").write_bytes(b"own")
    assert cli.main(argv + ["--overwrite"]) == 0
    assert target.read_bytes() == b"mine" and (out / "my-own.png").read_bytes() == b"own"
    assert not (out / plots[0]).is_symlink() and (out / plots[0]).read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "run.json").read_text())["files"] == files
    assert sorted(p.name for p in out.iterdir()) == sorted(files + ["my-own.png"])


def test_a_link_planted_in_a_sweep_folder_is_never_followed(osc_dir, tmp_path, thread_client):
    """A sweep folder whose `parts` is a link to another folder is refused before anything is written
    there; a `sweep.json` or `results.parquet` planted as a link is replaced, its target untouched."""
    import cosim_sweep as sw
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "parts").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(OSError, match="parts is a symbolic link"):
        sw.run_sweep(_sweep(osc_dir, (1.0,)), out, client=thread_client, progress=False)
    assert list(elsewhere.iterdir()) == []
    (out / "parts").unlink()
    target = tmp_path / "precious.txt"
    target.write_text("keep me\n")
    (out / "sweep.json").symlink_to(target)
    (out / "results.parquet").symlink_to(target)
    rep = sw.run_sweep(_sweep(osc_dir, (1.0, 2.0)), out, client=thread_client, progress=False)
    assert rep.complete and rep.computed == 2 and target.read_text() == "keep me\n"
    assert not (out / "sweep.json").is_symlink() and json.loads((out / "sweep.json").read_text())["name"] == "osc"
    assert not (out / "results.parquet").is_symlink() and [p.is_symlink() for p in (out / "rejected").iterdir()] == [True]
    assert [r["status"] for r in sw.ResultStore(out).rows()] == ["ok", "ok"]


def test_a_python_run_into_a_used_folder_holds_only_its_own_files(chain, tmp_path):
    """`cosim.run(output_dir=...)` twice into one folder (nothing claims it): the second run removes
    what the first listed (its step_schedule.txt), keeps the user's files, and lists only its own."""
    out = tmp_path / "out"
    first = run(chain, output_dir=out, algorithm="variable")
    assert first.info["files"] == ["run.json", "step_schedule.txt", "timeseries.csv", "timeseries.parquet"]
    (out / "mine.png").write_bytes(b"mine")
    second = run(chain, output_dir=out)
    assert second.info["files"] == json.loads((out / "run.json").read_text())["files"] == [
        "run.json", "timeseries.csv", "timeseries.parquet"]
    assert sorted(p.name for p in out.iterdir()) == ["mine.png", "run.json", "timeseries.csv", "timeseries.parquet"]
