"""``cosim`` and ``wetclutch`` agree on their exit status (2 usage, 1 failure, 128 + n for a
signal) and list it in ``--help`` (issue 24 item 6)."""
import os
import signal
import subprocess
import sys
import time

import pytest

import forked_cli
from cosim.lifecycle import EXIT_STATUS_HELP

CODES = ("  0 ", "  1 ", "  2 ", "  128 + n ")


def _run(args, **kw):
    """``python -m MODULE ARGS`` (``args``: the module, then its arguments) in a child process (a fork:
    tests/forked_cli.py; the Ctrl-C test starts a fresh one)."""
    return forked_cli.run(args[0], args[1:], timeout=300, **kw)


@pytest.mark.parametrize("prog", [["cosim.cli"], ["wetclutch.cli"], ["wetclutch.cli", "downshift"],
                                  ["wetclutch.cli", "charging"]], ids=" ".join)
def test_help_lists_the_exit_status(prog):
    proc = _run([*prog, "--help"])
    assert proc.returncode == 0
    assert EXIT_STATUS_HELP in proc.stdout
    assert all(code in proc.stdout for code in CODES)


def test_usage_errors_exit_2_in_both(tmp_path):
    for args in (["cosim.cli", "run", "x.ssd", "--step-size", "nan"], ["cosim.cli", "frobnicate"],
                 ["wetclutch.cli", "charging", "--set", "no_such_parameter=1"], ["wetclutch.cli", "frobnicate"]):
        proc = _run(args, cwd=tmp_path)
        assert proc.returncode == 2, (args, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_failures_exit_1_in_both(tmp_path, c_fmus):
    """A check that fails (cosim validate), a co-simulation that cannot start (wetclutch, an FMU
    folder that is a file: the build fails)."""
    assert _run(["cosim.cli", "validate", str(c_fmus["gain"])]).returncode == 1     # no step, no stop time
    (tmp_path / "file").write_text("x")
    proc = _run(["wetclutch.cli", "charging", "--no-reference", "--no-plots", "--quiet", "--fmu-dir",
                 str(tmp_path / "file" / "fmus"), "--output", str(tmp_path / "out")])
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr


def test_ctrl_c_of_the_monolithic_run_exits_130_in_one_line(tmp_path):
    """The monolithic solver has no stop handling of its own: Ctrl-C ends wetclutch with 130, as
    cosim, and one line instead of a traceback (``--fresh-reference``: the solver runs, the session's
    reference cache may hold the run)."""
    proc = subprocess.Popen([sys.executable, "-m", "wetclutch.cli", "downshift", "--engine", "monolithic",
                             "--fresh-reference", "--no-plots", "--output", str(tmp_path / "out")],
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        line = proc.stderr.readline()                 # "[downshift] running on the monolithic engine ..."
        assert "running on the monolithic engine" in line
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGINT)
        err = proc.stderr.read()
        # 130, or (a Ctrl-C while the interpreter itself handles it) ended by SIGINT: a shell shows 130 for both
        assert proc.wait(timeout=120) in (130, -signal.SIGINT)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err and "interrupted by SIGINT" in err

