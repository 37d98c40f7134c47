"""A command run as ``python -m MODULE ARGS`` would run it, in a forked child of the test process.

:func:`run` gives what ``subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
text=True, timeout=...)`` gives (a :class:`subprocess.CompletedProcess` with the exit status, the
standard output and error; :class:`subprocess.TimeoutExpired` after killing a child that hangs),
without starting Python again: the child is a fork of the test process, which has imported the
command's modules already, so a run costs what the command does, not 0.3-0.6 s of interpreter start
and imports (about 0.35 s of CPU for ``cosim``). It runs ``MODULE.main(args)`` (the entry point
of ``python -m MODULE`` and of the console script) and ends as that process would:

* its exit status: what ``main`` returns or ``SystemExit`` says (argparse's 2, ``--help``'s 0);
  an exception nobody caught is printed as Python prints it and gives 1; a ``KeyboardInterrupt``
  nobody caught ends the child by SIGINT (``returncode == -2``), as Python ends;
* standard input is ``/dev/null``; standard output and error are pipes of their own (block-buffered
  and line-buffered text in UTF-8, as a Python child's on a pipe), read by the parent as the child
  writes (no deadlock on a large output);
* ``cwd`` and ``env`` as subprocess takes them (``env`` replaces the whole environment;
  ``tempfile``'s cached folder is forgotten, so ``TMPDIR`` counts); ``sys.argv[0]`` is the module's
  name (``-m`` sets its file's path; the commands name themselves by their parser's ``prog``);
* the exit handlers of the test process (``atexit``) do not run in the child, only those the command
  registers (and the master's temporaries registry, :data:`cosim.files.tempdirs.TEMP`, which removes
  the child's own entries only); the test process's logging handlers and fault handler are not the
  child's.

What a fork cannot show is what a fresh interpreter does: the command's imports, ``sys.path`` and
the working directory at start, a console script's wrapper, signals sent to a process group before
the command has set its handlers. Tests of those start a real process (``subprocess``), and so do
the tests of signals, of an FMU ending the process and of its fault handler.
"""
from __future__ import annotations

import atexit
import contextlib
import faulthandler
import gc
import importlib
import io
import logging
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
import traceback

__all__ = ["run"]


def run(module: str, args, *, cwd=None, env=None, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m module *args`` as a forked child (module docstring); ``args`` are made str.

    ========  =====================================================================
    module    the command's module, e.g. ``"cosim.cli"`` (its ``main(argv) -> int``)
    args      the command line after the module name
    cwd       the child's working directory (None: the test's)
    env       the child's whole environment (None: the test's)
    timeout   seconds before the child is killed (SIGKILL) and TimeoutExpired raised
    ========  =====================================================================
    """
    args = [str(a) for a in args]
    main = importlib.import_module(module).main     # imported here, once: the children start warm
    cmd = [sys.executable, "-m", module, *args]
    out_r, out_w = os.pipe()
    err_r, err_w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    gc.freeze()                # the child's collections leave the test process's objects (and pages) alone
    try:
        pid = os.fork()
        if pid == 0:           # the child: never returns
            os.close(out_r)
            os.close(err_r)
            _child(main, module, args, out_w, err_w, cwd, env)
    finally:
        gc.unfreeze()
        os.close(out_w)
        os.close(err_w)
    try:
        return _collect(pid, cmd, out_r, err_r, timeout)
    except BaseException:      # interrupted (Ctrl-C, a test's time-out): the child goes, as subprocess.run does
        with contextlib.suppress(ProcessLookupError, ChildProcessError):
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        for fd in (out_r, err_r):
            with contextlib.suppress(OSError):
                os.close(fd)
        raise


def _child(main, module, args, out_w, err_w, cwd, env) -> None:
    code = 70
    try:
        atexit._clear()                           # the test process's handlers are not the child's
        faulthandler.cancel_dump_traceback_later()
        faulthandler.disable()
        for signum in (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR1, signal.SIGALRM):
            signal.signal(signum, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(out_w, 1)
        os.dup2(err_w, 2)
        for fd in (null, out_w, err_w):
            os.close(fd)
        sys.stdin = io.TextIOWrapper(io.FileIO(0, "r", closefd=False), encoding="utf-8")
        sys.stdout = io.TextIOWrapper(io.BufferedWriter(io.FileIO(1, "w", closefd=False)), encoding="utf-8")
        sys.stderr = io.TextIOWrapper(io.BufferedWriter(io.FileIO(2, "w", closefd=False)), encoding="utf-8",
                                      errors="backslashreplace", line_buffering=True)
        if env is not None:
            os.environ.clear()
            os.environ.update(env)
        tempfile.tempdir = None
        if cwd is not None:
            os.chdir(cwd)
        sys.argv = [module, *args]
        logging.root.handlers[:] = []
        logging.root.setLevel(logging.WARNING)
        if os.environ.get("PYTHONFAULTHANDLER"):
            faulthandler.enable(sys.stderr)
        temp = sys.modules.get("cosim.files.tempdirs")
        if temp is not None:
            atexit.register(temp.TEMP.remove_all)        # only the child's entries (it knows its pid)
        code = _exit_status(main, args)
        atexit._run_exitfuncs()
        try:
            sys.stdout.flush()
        except (BrokenPipeError, OSError):
            code = 120                                # as Python: a failed flush at exit
        sys.stderr.flush()
    except BaseException:
        try:
            traceback.print_exc()
            sys.stderr.flush()
        except BaseException:
            pass
    finally:
        os._exit(code)


def _exit_status(main, args) -> int:
    """What ``sys.exit(main(args))`` makes the exit status of a Python process."""
    try:
        result = main(args)
    except SystemExit as e:
        result = e.code
    except KeyboardInterrupt:
        traceback.print_exc()
        sys.stdout.flush()
        sys.stderr.flush()
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
        return 130                                    # not reached: SIGINT ends the child
    except Exception:
        traceback.print_exc()
        return 1
    if result is None:
        return 0
    if isinstance(result, int):
        return result & 0xFF
    print(result, file=sys.stderr)
    return 1


def _collect(pid: int, cmd, out_r: int, err_r: int, timeout: float) -> subprocess.CompletedProcess:
    """Read the child's two pipes until both close, then its exit status; TimeoutExpired at ``timeout``."""
    chunks = {out_r: [], err_r: []}
    deadline = time.monotonic() + timeout
    with selectors.DefaultSelector() as sel:
        for fd in chunks:
            sel.register(fd, selectors.EVENT_READ)
        open_fds = set(chunks)
        while open_fds:
            left = deadline - time.monotonic()
            if left <= 0:      # the caller kills the child and closes the pipes
                raise subprocess.TimeoutExpired(cmd, timeout, b"".join(chunks[out_r]), b"".join(chunks[err_r]))
            for key, _ in sel.select(min(left, 1.0)):
                data = os.read(key.fd, 65536)
                if data:
                    chunks[key.fd].append(data)
                else:
                    sel.unregister(key.fd)
                    open_fds.discard(key.fd)
    for fd in chunks:
        os.close(fd)
    _, status = os.waitpid(pid, 0)
    text = [b"".join(chunks[fd]).decode("utf-8", "replace").replace("\r\n", "\n") for fd in (out_r, err_r)]
    return subprocess.CompletedProcess(cmd, os.waitstatus_to_exitcode(status), text[0], text[1])
