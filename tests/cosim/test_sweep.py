"""Parameter sweeps (cosim_sweep): sweep files, designs, the Dask execution against serial runs,
a worker killed mid-sweep, resume after an interruption; the downshift KPI adapter of
wetclutch.robustness. The systems are the C test FMUs (the coupled oscillator, ~0.1 s a run)."""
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
import cosim_sweep as sw

pytestmark = pytest.mark.slow   # Dask clusters

ROOT = Path(__file__).resolve().parents[2]
KILL_ONCE_K = 1.5     # M1.k of the run whose worker dies on its first attempt (ok on the retry)
KILL_ALWAYS_K = 2.5   # M1.k of the run whose worker dies on every attempt (failed)


def kill_kpis(table):
    """A KPI function that kills its worker process for the marked runs (tests only)."""
    k = float(table["M1.k"][0])
    m = float(table["M2.m"][0])
    marker_dir = Path(os.environ["SWEEP_TEST_MARKERS"])
    if k == KILL_ALWAYS_K and m == 1.5:
        os._exit(1)
    if k == KILL_ONCE_K and m == 1.5:
        marker = marker_dir / "killed-once"
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
    return sw.final_values(table)


SWEEP_TOML = """
name = "osc"
system = "osc"
kpi = "{kpi}"
record = ["M1.x", "M2.x", "M1.v", "M1.k", "M2.m"]
[run]
step_size = 1e-3
stop_time = {stop}
[design]
kind = "grid"
[factors]
"M1.k" = {{ values = [0.5, 1.0, 1.5, 2.0, 2.5] }}
"M2.m" = {{ values = [-0.2, 0.0, 0.2, 0.4], relative = true }}
"""


@pytest.fixture(scope="module")
def osc_dir(c_fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    oscillator_system(c_fmus, base_step=1e-3, stop_time=4.0).write_ssd(d / "osc")
    return d


def write_sweep(folder: Path, name="sweep.toml", kpi="cosim_sweep:final_values", stop=2.0) -> Path:
    path = folder / name
    path.write_text(SWEEP_TOML.format(kpi=kpi, stop=stop))
    return path


@pytest.fixture(scope="module")
def client():
    """One loopback LocalCluster of 2 single-threaded worker processes for the module."""
    c, cluster = sw.make_client(workers=2)
    yield c
    c.close()
    cluster.close()


# ---------------------------------------------------------------------------- sweep file, designs
def test_grid_design_and_ids(osc_dir):
    s = sw.read_sweep(write_sweep(osc_dir))
    tasks = s.tasks()
    assert len(tasks) == 20 and len({t["run_id"] for t in tasks}) == 20
    # relative factor: nominal from the system's binding (M2.m = 1.5)
    assert sorted({t["parameters"]["M2.m"] for t in tasks}) == pytest.approx([1.2, 1.5, 1.8, 2.1])
    assert [t["run_id"] for t in sw.read_sweep(write_sweep(osc_dir)).tasks()] == [t["run_id"] for t in tasks]
    s.run["step_size"] = 2e-3      # the run settings are part of the id
    assert not {t["run_id"] for t in s.tasks()} & {t["run_id"] for t in tasks}


def test_random_and_one_at_a_time_designs(osc_dir):
    base = {"system": str(osc_dir / "osc"), "run": {"stop_time": 1.0},
            "factors": {"M1.k": {"distribution": "uniform", "low": 0.5, "high": 1.5},
                        "M2.k": {"distribution": "normal", "mean": 2.0, "std": 0.1}}}
    s = sw.Sweep.from_dict({**base, "design": {"kind": "random", "samples": 30, "seed": 7, "centre": True}})
    pts = s.points()
    assert len(pts) == 31 and pts[0] == {"M1.k": None, "M2.k": None}
    assert all(0.5 <= p["M1.k"] <= 1.5 for p in pts[1:])
    assert pts == sw.Sweep.from_dict({**base, "design": {"kind": "random", "samples": 30, "seed": 7,
                                                         "centre": True}}).points()
    oat = sw.Sweep.from_dict({"system": str(osc_dir / "osc"), "design": "one-at-a-time",
                              "factors": {"M1.k": {"values": [-0.1, 0.1], "relative": True},
                                          "M2.k": {"values": [-0.1, 0.1], "relative": True}}})
    pts = oat.points()
    assert len(pts) == 5 and pts[0] == {"M1.k": 1.0, "M2.k": 2.0}
    assert pts[1] == {"M1.k": pytest.approx(0.9), "M2.k": 2.0}
    with pytest.raises(sw.SweepError, match="needs values"):
        sw.Sweep.from_dict({**base, "design": "grid"}).points()
    with pytest.raises(sw.SweepError, match="unknown keys"):
        sw.Sweep.from_dict({**base, "bogus": 1})
    with pytest.raises(sw.SweepError, match="module:function"):
        sw.Sweep.from_dict({**base, "kpi": "nofunction"})


def test_failed_run_is_a_row(osc_dir, client, tmp_path):
    """A run that fails in the master (a bad parameter) is recorded as failed with its error."""
    s = sw.read_sweep(write_sweep(osc_dir, stop=0.1))
    s.factors = [sw.Factor("M1.k", values=[1.0, "oops"])]
    tasks = s.tasks(tmp_path)
    row = sw.execute_run(tasks[1])
    assert row["status"] == "failed" and row["error"]


# ---------------------------------------------------------------------------- Dask vs serial
def test_dask_sweep_equals_serial(osc_dir, client, tmp_path):
    """20 runs on a loopback LocalCluster of 2 workers give KPIs identical to the same runs in process."""
    s = sw.read_sweep(write_sweep(osc_dir))
    rep = sw.run_sweep(s, tmp_path / "out", client=client, progress=False)
    assert rep.complete and rep.ok == 20 and rep.computed == 20
    rows = {r["run_id"]: r for r in sw.ResultStore(tmp_path / "out").rows()}
    assert len(rows) == 20
    workers = {r["worker"] for r in rows.values()}
    assert len(workers) == 2          # both workers took part
    for task in s.tasks():
        serial = sw.execute_run(task)
        got = rows[task["run_id"]]
        kpi_keys = [k for k in serial if k not in sw.BASE_COLUMNS]
        assert kpi_keys and {k: got[k] for k in kpi_keys} == {k: serial[k] for k in kpi_keys}
    # nothing left to do
    again = sw.run_sweep(s, tmp_path / "out", client=client, progress=False)
    assert again.computed == 0 and again.skipped == 20


# ---------------------------------------------------------------------------- a worker killed
def test_a_local_cluster_leaves_this_process_environment_alone():
    """Starting (and closing) a sweep's LocalCluster changes no variable of this process's
    environment: Dask's default sets OMP_NUM_THREADS=1 and the BLAS thread counts here, after which
    a monolithic run in a subprocess computed other floats (found by the Ctrl-C test of wetclutch)."""
    import os
    keys = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_")
    before = {k: os.environ.get(k) for k in keys}
    c, cluster = sw.make_client(workers=1)
    try:
        assert {k: os.environ.get(k) for k in keys} == before
        assert c.submit(lambda: __import__("os").environ.get("OMP_NUM_THREADS")).result() == before["OMP_NUM_THREADS"]
    finally:
        c.close()
        cluster.close()
    assert {k: os.environ.get(k) for k in keys} == before


def test_worker_killed_mid_sweep(osc_dir, client, tmp_path, monkeypatch):
    """A run that kills its worker once is retried and ok; one that kills it every time is
    failed (KilledWorker); every run is in the table exactly once."""
    markers = tmp_path / "markers"
    markers.mkdir()
    monkeypatch.setenv("SWEEP_TEST_MARKERS", str(markers))
    # the module's workers were started before the variable was set: a cluster of its own
    c, cluster = sw.make_client(workers=2)
    try:
        s = sw.read_sweep(write_sweep(osc_dir, kpi=f"{Path(__file__).resolve()}:kill_kpis"))   # an explicit file
        rep = sw.run_sweep(s, tmp_path / "out", client=c, progress=False)
    finally:
        c.close()
        cluster.close()
    assert (markers / "killed-once").exists()
    rows = sw.ResultStore(tmp_path / "out").rows()
    assert len(rows) == 20 and len({r["run_id"] for r in rows}) == 20
    assert sorted(r["index"] for r in rows) == list(range(20))
    failed = [r for r in rows if r["status"] == "failed"]
    assert [(r["M1.k"], r["M2.m"]) for r in failed] == [(KILL_ALWAYS_K, 1.5)]
    assert "KilledWorker" in failed[0]["error"]
    once = [r for r in rows if (r["M1.k"], r["M2.m"]) == (KILL_ONCE_K, 1.5)]
    assert once[0]["status"] == "ok"
    assert rep.ok == 19 and rep.failed == 1 and rep.complete


# ---------------------------------------------------------------------------- resume
def test_resume_after_interrupt(osc_dir, client, tmp_path):
    s = sw.read_sweep(write_sweep(osc_dir))
    out = tmp_path / "out"
    seen = []

    def stop_after_six(row):
        seen.append(row["run_id"])
        if len(seen) == 6:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(s, out, client=client, progress=False, on_result=stop_after_six)
    first = {r["run_id"]: r for r in sw.ResultStore(out).rows()}
    assert set(first) == set(seen) and len(first) == 6
    computed = []
    rep = sw.run_sweep(s, out, client=client, progress=False, on_result=lambda r: computed.append(r["run_id"]))
    assert rep.skipped == 6 and rep.computed == 14 and rep.complete
    assert not set(computed) & set(first)            # nothing done twice
    rows = {r["run_id"]: r for r in sw.ResultStore(out).rows()}
    assert len(rows) == 20
    for rid, r in first.items():                     # the first rows are kept as they were
        assert rows[rid] == r


def test_cli_interrupt_and_resume(osc_dir, tmp_path):
    """`python -m cosim_sweep FILE` interrupted by SIGINT, then run again: only the missing runs."""
    path = write_sweep(osc_dir, name="slow.toml", stop=12.0)    # ~0.6 s a run
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "cosim_sweep", str(path), "-o", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list((out / "parts").glob("*.parquet"))) < 3:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    first = sw.ResultStore(out).done()
    assert 3 <= len(first) < 20
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"({20 - len(first)} run now, {len(first)} already done" in done.stdout
    assert len(sw.ResultStore(out).rows()) == 20


# ---------------------------------------------------------------------------- the downshift adapter
def test_downshift_sweep_kpis_match_the_cosimulation(cosim_downshift):
    from wetclutch.robustness import downshift_sweep_kpis
    table = cosim_downshift.result.table.to_dict()
    assert downshift_sweep_kpis(table) == cosim_downshift.kpis
