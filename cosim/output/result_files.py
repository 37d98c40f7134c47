"""The files a run writes into its results folder: never through a link, and all of them named.

Every result file is written one of two ways, and both note its name for the folder's manifest:

* **whole** (:func:`replacing`, :func:`write_whole`: ``run.json``, ``step_schedule.txt``,
  ``kpis.json``, plots): into ``NAME.<pid>.tmp`` created exclusively (``O_CREAT | O_EXCL |
  O_NOFOLLOW``), fsynced, then renamed onto ``NAME`` with ``os.replace``. A rename replaces a
  link or file planted under ``NAME`` (the link itself, never its target) and a reader sees the
  old file or the new one, never half of one.
* **streamed** (:func:`create_exclusive`: ``timeseries.csv`` and ``timeseries.parquet.part``, which
  hold the rows so far while the run goes): whatever is under the name is removed first (an unlink
  removes a link, not its target), then the file is created exclusively and without following a
  link, so a link planted between the two makes the creation fail instead of writing through it.

The manifest (:func:`written`) is what this process wrote into a folder; ``run.json`` lists it
(``files``), and :func:`cosim.output.outputs.claim_results_dir` with ``overwrite`` removes exactly those
names (:func:`manifest_of`). :func:`refresh_manifest` rewrites ``run.json``'s list after files
written after it (the ``wetclutch`` command's ``kpis.json`` and plots).
"""
from __future__ import annotations

import contextlib
import json
import os
import stat
from pathlib import Path
from typing import Iterator

__all__ = ["create_exclusive", "replacing", "write_whole", "note_written", "note_renamed", "note_removed", "written",
           "forget", "manifest_of", "refresh_manifest", "plain_name", "NOFOLLOW"]

#: open flags that refuse to follow a link in the last part of the path
NOFOLLOW = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)

#: the names this process wrote, by folder (its real path)
_WRITTEN: dict[str, set[str]] = {}


def _key(folder: str | os.PathLike) -> str:
    return os.path.realpath(folder)


def note_written(path: str | os.PathLike) -> None:
    """Add ``path``'s name to the manifest of its folder."""
    path = Path(path)
    _WRITTEN.setdefault(_key(path.parent), set()).add(path.name)


def note_removed(path: str | os.PathLike) -> None:
    """``path`` is gone from its folder (a ``.part`` removed after a failed write)."""
    path = Path(path)
    _WRITTEN.get(_key(path.parent), set()).discard(path.name)


def note_renamed(src: str | os.PathLike, dst: str | os.PathLike) -> None:
    """``src`` was renamed to ``dst`` (the ``.part`` of a streamed file, when it is whole)."""
    note_removed(src)
    note_written(dst)


def written(folder: str | os.PathLike) -> list[str]:
    """The names this process wrote into ``folder``, sorted."""
    return sorted(_WRITTEN.get(_key(folder), ()))


def forget(folder: str | os.PathLike) -> None:
    """Start the manifest of ``folder`` afresh (a new run claimed it)."""
    _WRITTEN.pop(_key(folder), None)


def plain_name(name) -> bool:
    """Whether ``name`` is a plain file name (no folder part, not ``.``/``..``, no NUL)."""
    return (isinstance(name, str) and name not in ("", ".", "..") and "/" not in name and "\0" not in name
            and os.sep not in name)


def create_exclusive(path: str | os.PathLike):
    """Create ``path`` for writing (binary, unbuffered) exclusively and without following a link,
    after unlinking whatever is under the name. Noted in the manifest. OSError as ``os.open``
    raises it (e.g. EEXIST for a folder of that name or a link planted in between)."""
    path = Path(path)
    try:
        os.unlink(path)
    except (FileNotFoundError, IsADirectoryError):
        pass                              # a folder: os.open below fails with EEXIST and names it
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | NOFOLLOW, 0o644)
    note_written(path)
    return os.fdopen(fd, "wb", buffering=0)


@contextlib.contextmanager
def replacing(path: str | os.PathLike) -> Iterator:
    """``with replacing(path) as fh:`` write ``fh`` (binary); at the end it is fsynced and renamed
    onto ``path`` (module docstring). On any exception the temporary is removed and nothing is
    renamed."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        os.unlink(tmp)                    # a leftover of a dead process with our pid
    except FileNotFoundError:
        pass
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | NOFOLLOW, 0o644)
    try:
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    note_written(path)


def write_whole(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` whole (:func:`replacing`); returns ``path``."""
    with replacing(path) as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
    return Path(path)


def manifest_of(folder: str | os.PathLike) -> list[str] | None:
    """The plain names that ``folder/run.json`` lists as written by its run (``files``), or None
    when there is no readable run.json with a list (written by an older version, or tampered):
    only plain names are returned, so a manifest can never name anything outside the folder."""
    path = Path(folder) / "run.json"
    try:
        fd = os.open(path, os.O_RDONLY | NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                return None
            info = json.loads(fh.read(64 * 1024 ** 2))
    except (OSError, ValueError):
        return None
    files = info.get("files") if isinstance(info, dict) else None
    if not isinstance(files, list):
        return None
    return [n for n in files if plain_name(n)]


def refresh_manifest(folder: str | os.PathLike) -> None:
    """Rewrite ``folder/run.json`` (whole) with ``files`` = what this process wrote there, for
    files written after it. Nothing when there is no run.json of this process's."""
    folder = Path(folder)
    if "run.json" not in written(folder):
        return
    try:
        info = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return
    if isinstance(info, dict) and info.get("files") != written(folder):
        info["files"] = written(folder)
        write_whole(folder / "run.json", json.dumps(info, indent=2, default=str) + "\n")
