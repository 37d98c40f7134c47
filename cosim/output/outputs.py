"""Results folders: claimed by one run only, never mixed with an earlier run's files.

Three rules, shared by ``cosim run``, ``cosim sweep`` and the ``wetclutch`` command:

* :func:`new_results_dir` makes a *default* folder ``PARENT/STEM-YYYYMMDD-HHMMSS`` by an exclusive
  ``mkdir`` (atomic on POSIX file systems): two runs started in the same second get ``...-HHMMSS``
  and ``...-HHMMSS-2``, never the same folder.
* :func:`claim_results_dir` takes a folder the *user* named: created when missing; refused when it
  is a file, or when it already holds results (a name of :data:`RESULT_FILES`, or a ``run.json``)
  unless ``overwrite``, which removes exactly what the earlier run wrote: the names of its
  ``run.json`` manifest (``files``, :mod:`cosim.output.result_files`), or for a run without one (killed,
  or an older version) the names of :data:`RESULT_FILES`. Other files in the folder are left alone.
* A folder in use is locked: both take ``flock(LOCK_EX | LOCK_NB)`` on the folder itself (no lock
  file is left in it; :func:`lock_results_dir`) before they look into it, and hold it until
  :func:`release_results_dir` or the process ends (the kernel drops it, also after ``kill -9``);
  a second run or sweep on the folder is refused in one line naming the holder's pid. The lock is
  per process: a process that holds it (the ``wetclutch`` command, then the master in it) takes
  it again without waiting. The master takes its ``output_dir`` with :func:`take_results_dir`:
  from Python, where nothing claimed it, the earlier run's files are removed as ``overwrite`` does.
"""
from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
from datetime import datetime
from pathlib import Path
from typing import Iterator

from ..errors import CosimError
from .result_files import forget, manifest_of

__all__ = ["RESULT_FILES", "OutputDirError", "new_results_dir", "claim_results_dir",
           "lock_results_dir", "release_results_dir", "holding_results_dir", "take_results_dir", "remove_if_unused"]

#: The names of the files a run writes into its results folder whatever its options (exact names,
#: no patterns): a folder holding one holds results; removed by ``overwrite`` when there is no manifest.
RESULT_FILES = ("timeseries.csv", "timeseries.parquet", "timeseries.parquet.part", "run.json", "kpis.json",
                "step_schedule.txt", "report.html")
#: the locks this process holds: folder (real path) -> file descriptor
_HELD: dict[str, int] = {}


class OutputDirError(CosimError):
    """The results folder cannot be used (a file, unwritable, or holding an earlier run's results)."""


def remove_if_unused(path: str | os.PathLike) -> bool:
    """Remove the results folder ``path`` when it is empty (a run that wrote nothing), releasing
    its lock; True when it was removed."""
    path = Path(path)
    try:
        with os.scandir(path) as entries:
            if any(entries):
                return False
        release_results_dir(path)
        path.rmdir()
    except OSError:
        return False
    return True


def _describe_os_error(path: Path, exc: OSError) -> str:
    return f"results folder {path}: {exc.strerror or exc}"


def new_results_dir(parent: str | os.PathLike, stem: str, *, now: datetime | None = None) -> Path:
    """Create and return a fresh default results folder ``parent/stem-YYYYMMDD-HHMMSS[-N]``.

    ==========  ==========================================================================
    parent      the folder that holds the runs (created when missing), e.g. ``results``
    stem        the run's name (system or scenario), e.g. ``downshift``
    now         the time stamp to use (default: now, local time)
    ==========  ==========================================================================

    The folder is created with an exclusive ``mkdir``: when it exists already (another run of the
    same second), ``-2``, ``-3``, ... are tried.
    """
    parent = Path(parent)
    base = f"{stem}-{(now or datetime.now()).strftime('%Y%m%d-%H%M%S')}"
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputDirError(_describe_os_error(parent, exc)) from None
    for n in range(1, 10_000):
        path = parent / (base if n == 1 else f"{base}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputDirError(_describe_os_error(path, exc)) from None
        lock_results_dir(path)
        forget(path)
        return path
    raise OutputDirError(f"results folder {parent / base}: 10,000 folders of that name exist already")


def lock_results_dir(path: str | os.PathLike, *, what: str = "run") -> bool:
    """Lock the results folder ``path`` (made when missing) for this process: ``flock`` on the
    folder itself, so no lock file is left in it. True when it took the lock, False when this
    process held it already. Raises :class:`OutputDirError` (one line naming the folder and the
    holder's pid) when another process holds it. ``what`` (``run``, ``sweep``) is for the message."""
    key = os.path.realpath(path)
    if key in _HELD:
        return False
    import fcntl
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise OutputDirError(_describe_os_error(Path(path), exc)) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _holder(fd)
        os.close(fd)
        raise OutputDirError(f"results folder {path} is in use by another run or sweep{holder}; this {what} "
                             f"is refused: wait for it to end or choose another folder") from None
    except OSError as exc:
        os.close(fd)
        raise OutputDirError(_describe_os_error(Path(path), exc)) from None
    _HELD[key] = fd
    return True


def _holder(fd: int) -> str:
    """`` (pid N: its command)`` of the process that holds the flock of the folder ``fd``, from
    ``/proc/locks`` (Linux); ``""`` where unknown."""
    st = os.fstat(fd)
    dev = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    try:
        with open("/proc/locks") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return ""
    for line in lines:
        parts = line.split()
        if len(parts) >= 6 and parts[1] == "FLOCK" and parts[5] == dev and parts[4].isdigit():
            pid = int(parts[4])
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    args = [a.decode(errors="replace") for a in fh.read().split(b"\0") if a]
                cmd = " ".join(os.path.basename(a) if i < 2 else a for i, a in enumerate(args))
                cmd = "".join(c if c.isprintable() else " " for c in " ".join(cmd.split()))     # one line
            except OSError:
                cmd = ""
            cmd = cmd if len(cmd) <= 80 else cmd[:77] + "..."
            return f" (pid {pid}" + (f": {cmd})" if cmd else ")")
    return ""


@contextlib.contextmanager
def holding_results_dir(path: str | os.PathLike, *, what: str = "run") -> Iterator[Path]:
    """Within: the results folder ``path`` locked (:func:`lock_results_dir`), released at the end
    if it was taken here."""
    took = lock_results_dir(path, what=what)
    try:
        yield Path(path)
    finally:
        if took:
            release_results_dir(path)


def release_results_dir(path: str | os.PathLike) -> None:
    """Release the lock of :func:`lock_results_dir` (nothing when this process does not hold it)."""
    fd = _HELD.pop(os.path.realpath(path), None)
    if fd is not None:
        os.close(fd)


_TEMPORARY = re.compile(r"^(?P<name>.+)\.(?P<pid>\d+)\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _result_entries(path: Path) -> list[str]:
    """The names of an earlier run's files in ``path``: its manifest's names (else
    :data:`RESULT_FILES`) that exist, and their temporaries ``NAME.<pid>.tmp`` left by a dead process."""
    manifest = manifest_of(path)
    names = set(manifest if manifest is not None else RESULT_FILES)
    if manifest is not None:
        names.add("run.json")
    found = []
    with os.scandir(path) as entries:
        for e in entries:
            m = _TEMPORARY.match(e.name)
            if e.name in names or (m and m["name"] in names and not _alive(int(m["pid"]))):
                found.append(e.name)
    order = {n: i for i, n in enumerate(RESULT_FILES)}
    return sorted(found, key=lambda n: (order.get(n, len(order)), n))


def claim_results_dir(path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Make ``path`` the results folder of a new run, locked for this process, and return it.

    =========  ===========================================================================
    path       the folder the user named (created with its parents when missing)
    overwrite  remove the earlier run's files (module docstring) instead of refusing
    =========  ===========================================================================

    Raises :class:`OutputDirError` (one line naming the folder) when ``path`` is a file, cannot be
    created, is in use by another run or sweep, or holds results and ``overwrite`` is false.
    An entry is removed as the entry it is (a link, not its target); a folder is never removed.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"results folder {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputDirError(_describe_os_error(path, exc)) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputDirError(f"results folder {path}: not writable ({errno.errorcode.get(errno.EACCES)})")
    took = lock_results_dir(path)
    try:
        old = _result_entries(path)
        if old and not overwrite:
            names = ", ".join(old[:4]) + (", ..." if len(old) > 4 else "")
            raise OutputDirError(f"results folder {path} holds an earlier run's results ({names}); "
                                 "choose another folder or pass --overwrite to replace them")
        _remove(path, old)
    except BaseException:
        if took:
            release_results_dir(path)
        raise
    forget(path)
    return path


def take_results_dir(path: str | os.PathLike) -> bool:
    """The master's hold on its ``output_dir`` (:class:`cosim.execution.Execution`): the folder
    locked; when this process did not hold it yet (``cosim.run(output_dir=...)`` from Python, not
    claimed), the earlier run's files are removed as ``overwrite`` does, so the folder holds only
    this run's. True when the lock was taken here (the caller releases it)."""
    took = lock_results_dir(path)
    if took:
        try:
            _remove(Path(path), _result_entries(Path(path)))
        except BaseException:
            release_results_dir(path)
            raise
        forget(path)
    return took


def _remove(path: Path, names: list[str]) -> None:
    """Remove the entries ``names`` of ``path`` (as entries: a link, not its target; never a folder)."""
    for name in names:
        entry = path / name
        try:
            if stat.S_ISDIR(entry.lstat().st_mode):
                continue              # a run writes files only: a folder of that name is not its
            entry.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise OutputDirError(f"results folder {path}: cannot remove the earlier {name}: "
                                 f"{exc.strerror or exc}") from None
