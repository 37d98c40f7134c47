"""How a run ends when something outside its loop ends it: a signal, or an FMU calling ``exit()``.

* :func:`stop_on_signals`: while a run goes, SIGINT, SIGTERM and SIGHUP do not end the process;
  they ask the stepping loop (Python or compiled) to stop before its next base step. The run then
  records that instant, closes its files and writes ``run.json`` with status ``interrupted`` and the
  signal's name. A second such signal acts as the handler installed before (SIGINT: a
  ``KeyboardInterrupt``; SIGTERM/SIGHUP by default, and under :func:`raise_on_signals` too: the
  process ends at once), for a run that does not reach its next step. Code that can run long
  inside one step (the Model Exchange solver and its event handling, :mod:`cosim.fmi.me_integrator`)
  looks at :data:`SIGNALLED` and raises :class:`StopSignal`; the run then ends at the start of
  that step (the rows recorded so far, ``run.json`` status ``interrupted``). A signal that was
  ignored before (``nohup``) stays ignored. Handlers are
  installed only in the main thread (Python runs signal handlers there only) and the previous ones
  are restored afterwards. An in-process FMU that hangs inside a call never returns to the loop:
  only SIGKILL ends it, or ``--isolate`` with ``--step-timeout``.
* :func:`raise_on_signals` and :func:`run_command`, for a command's phases outside a run's
  stepping loop (reading, building, a reference run, writing results): SIGINT, SIGTERM and SIGHUP
  raise :class:`Interrupted` (a ``KeyboardInterrupt`` naming the signal), so each phase ends
  through its ``except KeyboardInterrupt`` and keeps what it finished; a ``KeyboardInterrupt``
  nobody handled ends the command with one line ``PROG: interrupted by SIGINT`` and 128 + the
  signal, and a standard output closed by the reader (``cosim info X.fmu | head -1``) ends it
  quietly with 141 (as SIGPIPE would), never with a traceback.
* :func:`exit_guard`: an in-process FMU that calls ``exit()`` would end the master at once, with
  the FMU's exit status and without a word. While the guard is set, an ``on_exit`` hook of the
  compiled extension (:mod:`cosim.native`) calls back before the process ends; the callback names
  the component and the FMI call (:func:`call_in_progress`, from the run's record: the call in
  progress is kept as data, :class:`cosim.run_state.CallInProgress`), closes the recorder, writes
  ``run.json`` and ends the process with status 1. Without the compiled extension there is no guard.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Callable

from .stop import SIGNALLED, StopRequest, StopSignal

__all__ = ["STOP_SIGNALS", "StopRequest", "StopSignal", "SIGNALLED", "stop_on_signals", "exit_guard",
           "call_in_progress", "exit_report", "exit_code", "Interrupted", "signal_of", "raise_on_signals",
           "run_command", "EXIT_OK", "EXIT_FAILURE", "EXIT_USAGE", "EXIT_STATUS_HELP"]

#: the signals that stop a run between two base steps
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

def _native():
    from .native import extension
    module, _ = extension()
    return module if module is not None and hasattr(module, "request_stop") else None


#: the exit status of the ``cosim`` and ``wetclutch`` commands (EXIT_STATUS_HELP lists them in --help)
EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2
EXIT_STATUS_HELP = """\
exit status (cosim and wetclutch alike):
  0        success
  1        a failed check, build or run (the message names component, variable and
           time; whatever was computed is kept, marked failed)
  2        a usage error: one line on stderr, before anything runs
  128 + n  stopped by signal n with the results up to it kept: 130 SIGINT (Ctrl-C),
           143 SIGTERM, 129 SIGHUP
  75       cosim sweep only: runs stopped on their workers are left to do (resume)"""


def exit_code(signum: int) -> int:
    """The shell's exit status of a process ended by ``signum``: 128 + signum (SIGINT: 130)."""
    return 128 + int(signum)


@contextmanager
def stop_on_signals(request: StopRequest):
    """While inside, SIGINT/SIGTERM/SIGHUP set ``request.signum`` (see the module docstring)."""
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    native = _native()
    previous: dict[int, object] = {}

    def restore() -> None:
        while previous:
            sig, old = previous.popitem()
            signal.signal(sig, old)

    def handler(signum, frame):
        if request.signum is None:
            request.signum = SIGNALLED.signum = signum
            if native is not None:
                native.request_stop(True)
            return
        old = previous.get(signum, signal.SIG_DFL)
        restore()
        if old is _raise_interrupted and signum != signal.SIGINT:
            signal.signal(signum, signal.SIG_DFL)     # a command's trap: the step may hang in C
            old = signal.SIG_DFL
        if callable(old):
            old(signum, frame)
        elif old != signal.SIG_IGN:
            os.kill(os.getpid(), signum)      # the default action: end the process

    SIGNALLED.signum = None
    try:
        for sig in STOP_SIGNALS:
            old = signal.getsignal(sig)
            if old is None or old == signal.SIG_IGN:
                continue                      # not set from Python, or ignored (nohup): leave it
            previous[sig] = signal.signal(sig, handler)
        yield request
    finally:
        restore()
        if native is not None:        # first: an ME run's C callbacks must not see a stop with no signal
            native.request_stop(False)
        SIGNALLED.signum = None


class Interrupted(KeyboardInterrupt):
    """A stop signal ``signum`` raised as Ctrl-C is (:func:`raise_on_signals`)."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)


def signal_of(exc: BaseException | None) -> int:
    """The signal behind a ``KeyboardInterrupt`` ``exc``: its ``signum`` (:class:`Interrupted`, a
    sweep's) or ``signal`` name (:class:`cosim.RunInterrupted`), also as the cause or context of
    another exception; SIGINT for a plain one."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(getattr(exc, "signum", None), int):
            return exc.signum
        if isinstance(getattr(exc, "signal", None), str) and exc.signal in signal.Signals.__members__:
            return int(signal.Signals[exc.signal])
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return int(signal.SIGINT)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextmanager
def raise_on_signals():
    """While inside (main thread): SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted`; a run's
    :func:`stop_on_signals` inside takes them over for its stepping loop. A signal ignored before
    (``nohup``) stays ignored; the previous handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    try:
        for sig in STOP_SIGNALS:
            old = signal.getsignal(sig)
            if old is not None and old != signal.SIG_IGN:
                previous[sig] = signal.signal(sig, _raise_interrupted)
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def run_command(prog: str, main: Callable[[], int]) -> int:
    """``main()`` as the command ``prog``: its exit status; a ``KeyboardInterrupt`` it did not handle
    gives one line ``PROG: interrupted by SIGINT`` on stderr and 128 + the signal; a standard output
    closed by its reader gives 141, quietly (stdout is pointed to /dev/null, so that the flush at
    exit does not fail again)."""
    try:
        with raise_on_signals():
            code = main()
            sys.stdout.flush()
        return code
    except KeyboardInterrupt as exc:
        signum = signal_of(exc)
        print(f"{prog}: interrupted by {signal.Signals(signum).name}", file=sys.stderr, flush=True)
        return exit_code(signum)
    except BrokenPipeError:
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return exit_code(signal.SIGPIPE)


@contextmanager
def exit_guard(callback: Callable[[int], None]):
    """While inside (main thread, compiled extension present), ``callback(status)`` runs when the
    process ends through ``exit(status)`` (see the module docstring). Yields whether it is set."""
    native = _native()
    if native is None or threading.current_thread() is not threading.main_thread():
        yield False
        return
    native.set_exit_callback(callback)
    try:
        yield True
    finally:
        native.set_exit_callback(None)


def call_in_progress(record) -> tuple[str | None, str | None, int | None]:
    """``(component, FMI call (as its FMI version names it), base step)`` the run of ``record``
    (:class:`cosim.run_state.RunRecord`) is in, for a callback from inside an FMU call (None where
    unknown), from the data kept as the run goes: the call in progress (``record.call``: the last
    call a slave's call wrapper started, or the compiled loop's ``busy_slave``/``busy_op`` and its
    base step) and the record's ``step`` (None during initialization)."""
    component, call, step = record.call.current()
    if step is None and record.status not in ("created", "prepared"):
        step = record.step
    return component, call, step


def exit_report(record, status: int) -> None:
    """The exit guard's callback for a run (its record): an FMU called ``exit(status)`` inside a call
    (the process is ending). Print which component and call on stderr, close the recorder, write
    ``run.json`` (status ``failed``), remove the master's temporaries and end the process with status 1."""
    from .errors import CosimError
    comp, call, k = call_in_progress(record)
    t = record.grid.time(k) if k is not None and record.grid is not None else record.start_time
    where = f" in {call}" if call else ""
    when = f" at t = {t:.9g} s (base step {k})" if k is not None else " during initialization"
    msg = (f"component '{comp or '?'}': its FMU called exit({status}){where}{when}, which ends the whole "
           f"process; run it in a worker process (--isolate {comp or 'COMPONENT'}) to keep the master")
    print(f"cosim: error: {msg}", file=sys.stderr, flush=True)
    record.status = "failed"
    record.error = CosimError(msg, comp, None, t)
    try:
        if record.pending_rows is not None:
            record.pending_rows()                    # the rows of the compiled loop's current call
        if record.recorder is not None:
            record.recorder.close()
        out = record.output_dir
        if out is not None:
            from .observer.run_record import write_run_json
            from .provenance import run_record
            write_run_json(out, run_record(record, t))
            print(f"cosim: results up to t = {t:.9g} s are in {out}", file=sys.stderr, flush=True)
    finally:
        from .files.tempdirs import TEMP
        TEMP.remove_all()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(1)
