"""The generator's C of each component, generated once for the sources it is generated from and
kept: :func:`generated_c`.

The C of a component (:func:`fmu.standalone.generate.generate`: the trace of its blocks, seconds
to half a minute of CPU) is the same for every kind of FMU (FMI 2.0 / 3.0, CS / ME) and every
platform, and depends on nothing but the packages the generator reads (blocks, siunits, fmu:
:func:`fmu.build.sources_digest`) and the Python that runs it. It is kept in
``<cache>/<component>-<digest>/`` of those, so that the builds of every process that has the
same sources take it from there: the four ``build_fmu.py --standalone`` commands of the kinds,
and in a test session every pytest-xdist worker and every command a test runs, generate each
component once. ``<cache>``: ``$WETCLUTCH_STANDALONE_C_CACHE``, else ``cache/standalone-c`` of
the build folder (``$WETCLUTCH_BUILD_DIR``, default ``build/``; the tests' session folder). An
entry is written under a lock (:func:`fmu.filelock.exclusive_lock`: two processes wanting it
generate it once) into a private folder renamed into place whole; an entry whose sources changed
is never looked up again (its digest differs): when a component's C is generated, its entries
beyond the :data:`KEEP` most recently used and unused for :data:`MIN_AGE_S` are removed (an entry
folder's time is set at each lookup; nothing is added to it, as its files are the FMUs'
``sources/``; the age spares an entry that another process, with other sources, has just looked up
and is still copying from). The cache folder may be removed at any time.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from fmu.build import sources_digest
from fmu.filelock import exclusive_lock
from fmu.kept_build import MIN_AGE_S, kept_folder, touch  # MIN_AGE_S: how long an entry beyond KEEP is kept [s]

__all__ = ["CACHE_ENV", "KEEP", "MIN_AGE_S", "cache_dir", "generated_c", "kept_folder", "touch"]

#: the environment variable naming the cache folder (module docstring)
CACHE_ENV = "WETCLUTCH_STANDALONE_C_CACHE"
#: how many entries of one component are kept (the newest one and those of other sources still
#: in use, e.g. another checkout sharing the folder through :data:`CACHE_ENV`)
KEEP = 3


def cache_dir() -> Path:
    """The folder of the kept C (module docstring)."""
    return kept_folder(CACHE_ENV, "standalone-c")


def _digest(name: str) -> str:
    """What the C of ``name`` is generated from: the packages, Python and numpy (the trace's arithmetic)."""
    text = f"{name} {sources_digest()} {sys.version} numpy {importlib.metadata.version('numpy')}"
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def generated_c(name: str) -> Path:
    """The folder of the generator's C of component ``name`` (``<name>_model.c`` and the runtime
    files it includes): the kept one, else generated now and kept. The generator's errors are raised
    as they come (the callers name the component)."""
    dest = cache_dir() / f"{name}-{_digest(name)}"
    if (dest / f"{name}_model.c").is_file():
        touch(dest)
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(dest.parent / f".{name}.lock"):
        if (dest / f"{name}_model.c").is_file():        # another process generated it meanwhile
            return dest
        from fmu.standalone.generate import generate
        tmp = Path(tempfile.mkdtemp(prefix=f".{name}-", dir=dest.parent))
        try:
            generate(name, tmp / "c")
            shutil.rmtree(dest, ignore_errors=True)      # a folder left without its model file
            os.rename(tmp / "c", dest)
            touch(dest)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        _prune(name, dest)
    return dest


def _is_entry_of(name: str, folder: str) -> bool:
    """Whether ``folder`` is the name of an entry of component ``name``: ``<name>-<24 hex digits>``."""
    digest = folder[len(name) + 1:]
    return folder.startswith(f"{name}-") and len(digest) == 24 and all(c in "0123456789abcdef" for c in digest)


def _prune(name: str, dest: Path) -> None:
    """Remove the entries of component ``name`` beyond the :data:`KEEP` most recently used that were
    not looked up for :data:`MIN_AGE_S` (under the component's lock, which the caller holds)."""
    def last_use(entry: Path) -> float:
        try:
            return entry.stat().st_mtime
        except OSError:
            return 0.0
    entries = (e for e in dest.parent.iterdir() if e != dest and e.is_dir() and _is_entry_of(name, e.name))
    others = sorted(entries, key=last_use, reverse=True)
    now = time.time()
    for entry in others[KEEP - 1:]:
        if now - last_use(entry) > MIN_AGE_S:
            shutil.rmtree(entry, ignore_errors=True)
