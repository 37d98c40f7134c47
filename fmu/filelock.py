"""An exclusive lock between processes on one machine (``fcntl.flock``), for build outputs.

The FMU builds in ``build/fmus/`` (with their ``.sources.sha256`` stamp) and the reference cache in
``build/cache/references/`` are shared by every run on the machine: two runs started together must
not build, stamp or replace the same file at once. :func:`exclusive_lock` holds ``flock(LOCK_EX)`` on
a lock file for the duration of a ``with`` block. The kernel drops the lock when the holder's file
descriptor closes, also when the process is killed (``kill -9``), so a lock is never stale; the
lock file itself stays (it is empty and harmless).

Writers still write to a temporary name in the same folder and ``os.replace`` it into place, so
a reader that takes no lock never sees a half-written file.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import time
from pathlib import Path
from typing import Iterator

__all__ = ["exclusive_lock"]


@contextlib.contextmanager
def exclusive_lock(lock_path: str | os.PathLike, *, wait_message=None, wait_after_s: float = 1.0,
                   blocking: bool = True) -> Iterator[Path]:
    """Hold an exclusive ``flock`` on ``lock_path`` (created with its folder) inside the block.

    ==============  ====================================================================
    lock_path       the lock file, e.g. ``build/fmus/.lock``
    wait_message    optional callable(str): told once when the lock is held by another
                    process for longer than ``wait_after_s`` (e.g. to print "waiting for ...")
    wait_after_s    seconds to wait quietly before ``wait_message`` is called
    blocking        False: raise :class:`BlockingIOError` at once when another process holds it
    ==============  ====================================================================
    """
    path = Path(lock_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if not blocking:
                raise
            deadline = time.monotonic() + wait_after_s
            told = False
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if not told and wait_message is not None and time.monotonic() >= deadline:
                        wait_message(f"waiting for another process that holds {path}")
                        told = True
                    time.sleep(0.05)
        yield path
    finally:
        os.close(fd)  # releases the lock
