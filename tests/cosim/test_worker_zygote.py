"""cosim/fmi/worker_zygote.py: the workers of isolated FMUs are forked by one clean process per master
and environment (never by the master), see the environment of their start, and end with the master;
a fork of the master has a zygote of its own. (What the workers do, crash and time-out reports
included, is tests/cosim/test_faults.py's and test_me_isolated.py's.)"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import forked_cli
from cfmu_build import chain_system

from cosim.fmi import worker_zygote
from cosim.fmi.worker import WorkerSlave

ROOT = Path(__file__).resolve().parents[2]


def _parent(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def _environ(pid: int) -> dict[str, str]:
    items = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(item.decode().split("=", 1) for item in items if b"=" in item)


def test_the_workers_of_a_process_are_forked_by_one_zygote(c_fmus):
    workers = [WorkerSlave(f"G{i}", c_fmus["gain"]) for i in range(3)]
    try:
        parents = {_parent(w.pid) for w in workers}
        assert len(parents) == 1 and os.getpid() not in parents
        (zygote,) = parents
        assert Path(f"/proc/{zygote}/cmdline").read_bytes().split(b"\0")[1:4] == [b"-P", b"-m",
                                                                                 b"cosim.fmi.worker_zygote"]
        assert _parent(zygote) == os.getpid()
    finally:
        for w in workers:
            w.free()
    assert [w._proc.returncode for w in workers] == [0, 0, 0]        # each served its FMU and exited
    assert worker_zygote.shutdown() >= 1                            # idle now: it ends
    deadline = time.monotonic() + 10
    while Path(f"/proc/{zygote}").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not Path(f"/proc/{zygote}").exists()                     # and is reaped


def test_a_worker_sees_the_environment_of_its_start(c_fmus, monkeypatch):
    first = WorkerSlave("A", c_fmus["gain"])
    monkeypatch.setenv("WETCLUTCH_ZYGOTE_PROBE", "set after the first worker")
    second = WorkerSlave("B", c_fmus["gain"])
    try:
        assert _environ(second.pid)["WETCLUTCH_ZYGOTE_PROBE"] == "set after the first worker"
        assert "WETCLUTCH_ZYGOTE_PROBE" not in _environ(first.pid)
        assert _parent(first.pid) != _parent(second.pid)
    finally:
        first.free()
        second.free()


def test_a_forked_master_has_a_zygote_of_its_own(c_fmus, tmp_path):
    """A `cosim run --isolate all` in a fork of this process (which has a zygote) runs on its own one;
    this process's zygote serves on."""
    before = WorkerSlave("A", c_fmus["gain"])
    zygote = _parent(before.pid)
    try:
        ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
        proc = forked_cli.run("cosim.cli", ["run", ssd, "--isolate", "all", "--output", tmp_path / "out", "-q",
                                            "--no-progress", "--no-report"], timeout=120)
        assert proc.returncode == 0, proc.stderr
        after = WorkerSlave("B", c_fmus["gain"])
        assert _parent(after.pid) == zygote
        after.free()
    finally:
        before.free()


def test_a_killed_master_takes_its_zygote_and_workers_along(c_fmus, tmp_path):
    code = f"""
        import os, signal
        from cosim.fmi.worker import WorkerSlave
        w = WorkerSlave("G", {str(c_fmus["gain"])!r})
        ppid = open(f"/proc/{{w.pid}}/stat").read().rsplit(")", 1)[1].split()[1]
        print(w.pid, ppid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=60,
                       cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == -signal.SIGKILL, r.stderr
    pids = [int(p) for p in r.stdout.split()]
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(Path(f"/proc/{p}").exists() and "Z" not in _state(p) for p in pids):
        time.sleep(0.05)
    assert not [p for p in pids if Path(f"/proc/{p}").exists() and "Z" not in _state(p)]


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


def test_a_reply_nobody_read_is_not_taken_for_the_next_one(c_fmus):
    """A caller interrupted between its request and the reply (Ctrl-C) leaves the reply unread: the next
    request skips it, so its workers and the zygote serve on."""
    import socket
    first = WorkerSlave("A", c_fmus["gain"])
    zygote = next(z for z in worker_zygote._zygotes.values() if first.pid in z.live)
    socket.send_fds(zygote.sock, [f"{next(zygote._numbers)} wait {first.pid} 0".encode()], [])   # never read
    second = WorkerSlave("B", c_fmus["gain"])
    try:
        assert _parent(second.pid) == _parent(first.pid) == zygote.proc.pid
        assert first._proc.poll() is None and second._proc.poll() is None          # both alive and answering
    finally:
        first.free()
        second.free()
    assert (first._proc.returncode, second._proc.returncode) == (0, 0)
