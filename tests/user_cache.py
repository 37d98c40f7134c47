"""The test session's own cache folder, kept from one session to the next, never inside the
checkout nor among the user's files: ``<the system's temporary folder>/wetclutch-tests-<uid>``
(:func:`system_tmp`: emptied with the temporary folder, e.g. at a reboot). tests/conftest.py
keeps there what Python and hypothesis would otherwise keep in the checkout (``__pycache__``,
``.hypothesis/``) and would have to make again in every session: the bytecode when
``PYTHONDONTWRITEBYTECODE`` keeps it out of the checkout, and hypothesis's storage (its example
database and the constants it reads from the project's modules, each cached by the source's hash);
and what the project itself keeps by the digest of what it is made from, which a session made again
each time in its own folder: the monolithic reference runs (:mod:`wetclutch.reference_cache`, keyed
by the model's sources and the versions of Python, NumPy and SciPy: 20-30 s of CPU for the downshift)
the generator's C of the standalone FMUs (:mod:`fmu.standalone.c_cache`, keyed by the packages'
sources, Python and NumPy: about 30 s for the HydraulicUnit) and the host's objects compiled from it
(:mod:`fmu.standalone.object_cache`, keyed by the compiler and the files: about 12 s of the quick pass), and
the pythonfmu FMUs' compiled C front ends (:mod:`fmu.kept_build`, keyed the same way: about 0.7 s for each
FMU build of the session). A changed source gives a new key, so a
kept entry is exactly what the session would have made; :func:`prune` removes the old keys' entries.
"""
from __future__ import annotations

import os
import shutil
import stat
import tempfile
import time

#: the system's temporary folder as the session found it (tests/conftest.py sets it for the session and the
#: processes it starts, then points TMPDIR at a folder of the session's own, removed at its end)
SYSTEM_TMP_ENV = "_WETCLUTCH_TESTS_SYSTEM_TMPDIR"


def system_tmp() -> str:
    """The system's temporary folder: :data:`SYSTEM_TMP_ENV`, else :func:`tempfile.gettempdir`."""
    return os.environ.get(SYSTEM_TMP_ENV) or tempfile.gettempdir()


def folder(name: str, fallback: str) -> str:
    """The cache's subfolder ``name``, created private to the user; ``fallback`` (a folder of the
    session's own) when it cannot be made or is not the user's own (its files would be run or read by
    the tests)."""
    base = os.path.join(system_tmp(), f"wetclutch-tests-{os.getuid()}")
    path = os.path.join(base, name)
    try:
        for folder_path in (base, path):
            os.makedirs(folder_path, mode=0o700, exist_ok=True)
        sts = [os.lstat(base), os.lstat(path)]
    except OSError:
        return fallback
    if any(st.st_uid != os.getuid() or st.st_mode & 0o022 or not stat.S_ISDIR(st.st_mode) for st in sts):
        return fallback        # another user's (or a link planted in the shared temporary folder)
    return path


#: :func:`prune` keeps this many entries of each name (the newest; e.g. the references of the sources of
#: several worktrees and branches), and every entry younger than :data:`PRUNE_AGE_S`
PRUNE_KEEP, PRUNE_AGE_S = 8, 86400.0


def prune(path: str) -> list[str]:
    """Remove the old entries of the cache folder ``path`` (returned): of the entries named
    ``<name>-<digest>[.suffix]`` (not the hidden lock files), all but the :data:`PRUNE_KEEP` newest of
    each ``<name>``, when older than :data:`PRUNE_AGE_S` (an older session's sources; another session
    still running has made or used its own within the day)."""
    try:
        entries = [e for e in os.scandir(path) if not e.name.startswith(".") and "-" in e.name]
    except OSError:
        return []
    by_name: dict[str, list] = {}
    for entry in entries:
        by_name.setdefault(entry.name.rsplit("-", 1)[0], []).append(entry)
    removed, now = [], time.time()
    for group in by_name.values():
        group.sort(key=lambda e: e.stat(follow_symlinks=False).st_mtime, reverse=True)
        for entry in group[PRUNE_KEEP:]:
            if now - entry.stat(follow_symlinks=False).st_mtime > PRUNE_AGE_S:
                if entry.is_dir(follow_symlinks=False):
                    shutil.rmtree(entry.path, ignore_errors=True)
                else:
                    os.unlink(entry.path)
                removed.append(entry.name)
    return removed
