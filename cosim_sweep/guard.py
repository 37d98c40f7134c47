"""What keeps a sweep's results folder whole (docs/sweeps.md): a stop signal handled as Ctrl-C,
Parquet files written under a temporary name and renamed, and the temporaries of dead sweeps
removed.

A temporary is ``NAME.<pid>.tmp`` in the folder of ``NAME``: the pid of the sweep (driver) that
writes it, so that a sweep removes the leftovers of a sweep that died (SIGKILL, a crash) and never
those of one still running.
"""
from __future__ import annotations

import contextlib
import os
import signal
from pathlib import Path

from cosim.output.result_files import replacing

__all__ = ["SweepInterrupted", "stop_on_signals", "write_parquet_atomic", "remove_stale_temporaries"]

#: the signals that stop a sweep as SIGINT (Ctrl-C) does
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by a signal (``signum``); a ``KeyboardInterrupt``, so it is handled as Ctrl-C."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_status(self) -> int:
        """128 + the signal, as a shell reports a process ended by it."""
        return 128 + self.signum


def _raise(signum, frame):
    raise SweepInterrupted(signum)


@contextlib.contextmanager
def stop_on_signals():
    """Within: SIGTERM and SIGHUP raise :class:`SweepInterrupted` (as SIGINT raises
    ``KeyboardInterrupt``); the earlier handlers are restored at the end. Nothing when not in the
    main thread (Python delivers signals only there)."""
    previous = {}
    try:
        for s in STOP_SIGNALS:
            previous[s] = signal.signal(s, _raise)
    except ValueError:                       # not the main thread
        pass
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def write_parquet_atomic(table, path: str | os.PathLike) -> Path:
    """Write a ``pyarrow.Table`` to ``path``: to ``path.<pid>.tmp`` (created exclusively, not
    through a link: :func:`cosim.output.result_files.replacing`), fsynced, renamed; the
    temporary is removed on any exception (an interrupt included), so a file under the final name
    is whole and none is left under the temporary one."""
    import pyarrow.parquet as pq
    path = Path(path)
    with replacing(path) as fh:          # created exclusively, never through a link
        pq.write_table(table, fh)
    return path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:                  # another user's process
        return True
    return True


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Remove the ``*.tmp`` files in ``folder`` left by a sweep that is no longer running (its pid
    is dead, or the name has no pid: an older version's ``NAME.tmp``). Returns them."""
    removed = []
    for f in Path(folder).glob("*.tmp"):
        pid = f.suffixes[-2][1:] if len(f.suffixes) >= 2 else ""
        if pid.isdigit() and _alive(int(pid)):
            continue
        f.unlink(missing_ok=True)
        removed.append(f)
    return removed
