"""tests/forked_cli.py runs a command as a fresh ``python -m`` process would: each case is run both
ways (a real interpreter, ``subprocess.run``, is the expectation) and must give the same exit status,
standard output and standard error."""
from __future__ import annotations

import atexit
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

import forked_cli

TESTS = Path(__file__).resolve().parent


def _env(**extra) -> dict:
    return {**os.environ, "PYTHONPATH": str(TESTS), **extra}


def _real(*args, cwd=None, env=None, timeout=60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "forked_cli_probe", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env or _env(), timeout=timeout, stdin=subprocess.DEVNULL)


def _forked(*args, cwd=None, env=None, timeout=60) -> subprocess.CompletedProcess:
    return forked_cli.run("forked_cli_probe", args, cwd=cwd, env=env or _env(), timeout=timeout)


def _same(real, forked, *, traceback_paths=False):
    assert forked.returncode == real.returncode, (real.stderr, forked.stderr)
    assert forked.stdout == real.stdout
    if traceback_paths:            # the frames above main differ (runpy's in the real process): compare the ends
        assert forked.stderr.splitlines()[-1] == real.stderr.splitlines()[-1]
        assert forked.stderr.startswith("Traceback (most recent call last):")
    else:
        assert forked.stderr == real.stderr


@pytest.mark.parametrize("case", [("return", 0), ("return", 3), ("return", 300), ("usage",), ("env", "PROBE_VALUE"),
                                  ("cwd",), ("stdin",), ("argv0",), ("tmp",), ("unicode",), ("big", 20000)],
                         ids=lambda c: " ".join(map(str, c)))
def test_a_command_ends_as_in_a_fresh_process(case, tmp_path):
    env = _env(PROBE_VALUE="from the test", TMPDIR=str(tmp_path))
    real, forked = _real(*case, cwd=tmp_path, env=env), _forked(*case, cwd=tmp_path, env=env)
    _same(real, forked)
    if case[0] == "big":
        assert len(forked.stdout.splitlines()) == len(forked.stderr.splitlines()) == 20000     # no deadlock


def test_an_uncaught_exception_is_printed_and_exits_1():
    real, forked = _real("raise"), _forked("raise")
    _same(real, forked, traceback_paths=True)
    assert real.returncode == 1 and forked.stderr.endswith("ValueError: the probe raised\n")


def test_an_uncaught_keyboard_interrupt_ends_the_child_by_sigint():
    real, forked = _real("interrupt"), _forked("interrupt")
    _same(real, forked, traceback_paths=True)
    assert forked.returncode == -2


def test_a_hang_is_killed_at_the_time_out():
    t0 = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired):
        _forked("hang", timeout=0.5)
    assert time.monotonic() - t0 < 5


def test_the_commands_exit_handlers_run_and_the_test_processes_do_not(tmp_path):
    mine, theirs = tmp_path / "mine.txt", tmp_path / "theirs.txt"
    atexit.register(theirs.write_text, "the test process's handler ran in the child\n")
    try:
        proc = _forked("atexit", mine)
    finally:
        atexit.unregister(theirs.write_text)
    assert proc.returncode == 0 and mine.read_text() == "written at exit\n"
    assert not theirs.exists()


def test_the_test_process_is_left_as_it_was(tmp_path):
    """The child's environment, working directory and streams are its own."""
    cwd, env = os.getcwd(), dict(os.environ)
    proc = _forked("env", "PROBE_VALUE", cwd=tmp_path, env=_env(PROBE_VALUE="child only"))
    assert proc.stdout == "child only\n"
    assert os.getcwd() == cwd and dict(os.environ) == env and "PROBE_VALUE" not in os.environ
    assert re.fullmatch(r"\S+python\S* -m forked_cli_probe env PROBE_VALUE", " ".join(proc.args))
