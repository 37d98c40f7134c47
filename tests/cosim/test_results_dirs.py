"""Results folders and build locks: what two runs at once, a reused folder and kill -9 may not do."""
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time
from datetime import datetime

import pytest

from cosim.output.outputs import OutputDirError, claim_results_dir, new_results_dir
from fmu.filelock import exclusive_lock

STAMP = datetime(2026, 12, 17, 11, 22, 33)


def _make(args):
    parent, n = args
    return [str(new_results_dir(parent, "downshift", now=STAMP)) for _ in range(n)]


def test_default_folders_of_the_same_second_are_distinct(tmp_path):
    """Many processes asking for the default folder of the same second each get their own."""
    with mp.get_context("fork").Pool(4) as pool:
        made = [p for chunk in pool.map(_make, [(tmp_path, 5)] * 4) for p in chunk]
    assert len(made) == 20 and len(set(made)) == 20
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(os.path.basename(p) for p in made)
    assert (tmp_path / "downshift-20261217-112233").is_dir()
    assert (tmp_path / "downshift-20261217-112233-20").is_dir()


def test_a_folder_holding_results_is_refused_unless_overwrite(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "timeseries.csv").write_text("time\n0\n")
    (out / "run.json").write_text("{}")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputDirError, match=r"holds an earlier run's results \(timeseries.csv, run.json\).*--overwrite"):
        claim_results_dir(out)
    assert (out / "timeseries.csv").exists()
    claim_results_dir(out, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # only the old run's files went


def test_a_file_or_an_impossible_folder_is_one_clear_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputDirError, match="exists and is not a folder"):
        claim_results_dir(f)
    with pytest.raises(OutputDirError, match=r"results folder /proc/x"):
        claim_results_dir("/proc/x")
    claim_results_dir(tmp_path / "a" / "b")  # parents are made
    assert (tmp_path / "a" / "b").is_dir()


def _hold(lock, ready, release):
    with exclusive_lock(lock):
        ready.set()
        release.wait(10)


def test_lock_excludes_another_process_and_is_released_by_kill_9(tmp_path):
    lock = tmp_path / "build" / ".lock"
    child = subprocess.Popen([sys.executable, "-c",
                              "import sys, time; from fmu.filelock import exclusive_lock\n"
                              f"with exclusive_lock({str(lock)!r}):\n"
                              "    print('held', flush=True); time.sleep(60)"],
                             stdout=subprocess.PIPE, text=True, cwd=os.getcwd())
    try:
        assert child.stdout.readline().strip() == "held"
        import fcntl
        fd = os.open(lock, os.O_RDWR)
        with pytest.raises(BlockingIOError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # held by the child
        os.close(fd)
        child.send_signal(signal.SIGKILL)
        child.wait(10)
        t0 = time.monotonic()
        with exclusive_lock(lock):  # no stale lock: taken at once
            pass
        assert time.monotonic() - t0 < 1.0
    finally:
        if child.poll() is None:
            child.kill()
        child.stdout.close()


def test_waiting_for_the_lock_is_said_once(tmp_path):
    lock = tmp_path / ".lock"
    ctx = mp.get_context("fork")
    ready, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold, args=(lock, ready, release))
    holder.start()
    try:
        assert ready.wait(10)
        said = []
        import threading
        threading.Timer(0.5, release.set).start()
        with exclusive_lock(lock, wait_message=said.append, wait_after_s=0.1):
            pass
        assert len(said) == 1 and str(lock) in said[0]
    finally:
        release.set()
        holder.join(10)
