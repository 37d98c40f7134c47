"""The host's compiled objects of the standalone builds, kept by what they are compiled from:
:func:`compiled`.

Each compile unit of an FMU's ``sources/`` (:func:`fmu.standalone.build.compile_binaries`) is
compiled into an object kept as ``<cache>/<unit stem>-<key>.o``, where ``<key>`` (:func:`key`) is
the SHA-256 of the compiler's identity (:func:`fmu.kept_build.compiler_identity`: its command, the resolved path of
its executable, its ``--version`` and ``-dumpmachine`` output and the C library's version, whose
headers it reads; asked once per process), the flags, the unit's name and the names and bytes of
the files the unit is made of. The same C compiles once: for the kinds of FMU that share a unit
(the generated component is one object for its FMI 2.0 and 3.0, CS and ME FMUs), for every
``build_fmu.py --standalone`` and, in a test session, for every worker, every command a test starts
and the next session. A changed compiler, flag or source byte gives another key. The compiler's
command holds the build's private folders, which is why ccache could not serve it; the object does
not (no debug information): the same files compile to the same bytes in any folder.

``<cache>``: ``$WETCLUTCH_STANDALONE_OBJECT_CACHE``, else ``cache/standalone-objects`` of the build
folder (``$WETCLUTCH_BUILD_DIR``, default ``build/``), as :mod:`fmu.standalone.c_cache` keeps the
generated C. A unit is compiled under the lock of its stem (:func:`fmu.filelock.exclusive_lock`,
``<cache>/.<stem>.lock``: two processes wanting one object compile it once) into a hidden
temporary name, checked to be a whole ELF relocatable object (:func:`is_object`) and renamed into
place; an entry that is not one (cut short, not an object) is never used: it is compiled again over
it. A cache folder that cannot be used (read-only, a full disk) is no error: the objects are then
compiled into a folder of the process's own, as if there were no cache.
An entry's time is set at each lookup; when a unit is compiled, the entries of its stem beyond the
:data:`KEEP` most recently used and unused for :data:`MIN_AGE_S` are removed, with the temporary
files a killed compile left. The cache folder may be removed at any time.
"""
from __future__ import annotations

import atexit
import functools
import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

from fmu.build import BuildError
from fmu.filelock import exclusive_lock
from fmu.kept_build import ET_REL, MIN_AGE_S, compiler_identity, is_whole_elf, kept_folder, touch

__all__ = ["CACHE_ENV", "KEEP", "MIN_AGE_S", "cache_dir", "compiled", "compiler_identity", "is_object", "key"]

#: the environment variable naming the cache folder (module docstring)
CACHE_ENV = "WETCLUTCH_STANDALONE_OBJECT_CACHE"
#: how many entries of one unit stem are kept however old: a shell's unit is keyed by all the FMU's
#: sources (the unit's files, fmu.standalone.build), so a stem has an entry per component, kind and flags
KEEP = 32


def cache_dir() -> Path:
    """The folder of the kept objects (module docstring)."""
    return kept_folder(CACHE_ENV, "standalone-objects")


def key(command: Sequence[str], flags: Sequence[str], root: Path, unit: str, files: Sequence[str]) -> str:
    """The SHA-256 (hex) of what ``unit`` of the folder ``root`` compiles from with ``command`` and
    ``flags``: the compiler's identity, the flags, the unit and each of ``files`` (names relative to
    ``root``: the unit and everything it includes from there), its name, size and bytes."""
    h = hashlib.sha256(f"{compiler_identity(tuple(command))}\0{' '.join(flags)}\0{unit}\0".encode())
    for name in sorted(set(files) | {unit}):
        data = (root / name).read_bytes()
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def is_object(path: Path) -> bool:
    """Whether ``path`` is a whole ELF relocatable object (:func:`fmu.kept_build.is_whole_elf`)."""
    return is_whole_elf(path, ET_REL)


def compiled(command: Sequence[str], flags: Sequence[str], root: Path, unit: str, files: Sequence[str],
             run: Callable[[list[str]], None]) -> Path:
    """The object of compile unit ``unit`` of the folder ``root`` (see :func:`key`): the kept one,
    else compiled now by ``run(cmd)`` (which raises when the compile fails) and kept."""
    stem = Path(unit).stem
    folder = cache_dir()
    dest = folder / f"{stem}-{key(command, flags, root, unit, files)[:32]}.o"
    compile_to = functools.partial(_compile, [*command, *flags, "-c", f"-I{root}"], root / unit, run)
    touch(dest)                                      # first: a prune in another process keeps it now
    if is_object(dest):
        return dest
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with exclusive_lock(folder / f".{stem}.lock"):
            if not is_object(dest):                   # else another process compiled it meanwhile
                compile_to(dest)
                _prune(folder, stem, dest)
        return dest
    except OSError:     # a folder that cannot be made, locked or written (read-only, full disk): the build
        own = _own_folder() / dest.name               # goes on with this process's own objects, as without it
        if not is_object(own):
            compile_to(own)
        return own


def _compile(cmd: list[str], source: Path, run: Callable[[list[str]], None], dest: Path) -> None:
    """Compile ``source`` by ``run(cmd + [-o tmp, source])`` into a hidden temporary name beside ``dest``,
    check it is a whole object and rename it to ``dest`` (nothing is left under either name on failure)."""
    tmp = dest.parent / f".{dest.name}.{os.getpid()}.tmp"
    try:
        run([*cmd, "-o", str(tmp), str(source)])
        if not is_object(tmp):
            raise BuildError(f"compiling {source.name} with {cmd[0]} made no whole object file")
        os.replace(tmp, dest)
    finally:
        tmp.unlink(missing_ok=True)


@functools.cache
def _own_folder() -> Path:
    """This process's own folder of objects when the cache's cannot be used (removed at its exit)."""
    path = Path(tempfile.mkdtemp(prefix="wetclutch-standalone-objects-"))
    atexit.register(shutil.rmtree, path, True)
    return path


def _prune(folder: Path, stem: str, dest: Path) -> None:
    """Remove the entries of ``stem`` beyond the :data:`KEEP` most recently used that were not
    looked up for :data:`MIN_AGE_S`, and its temporary files (under the stem's lock, which the
    caller holds: no other process is writing one)."""
    entries, now = [], time.time()
    for path in folder.iterdir():
        name = path.name
        if name.startswith(".") and name.endswith(".tmp") and _is_entry_of(stem, name[1:].rsplit(".", 2)[0]):
            path.unlink(missing_ok=True)               # left by a killed compile
        elif path != dest and _is_entry_of(stem, name):
            try:
                entries.append((path.stat().st_mtime, path))
            except OSError:
                pass
    for used, path in sorted(entries, reverse=True)[KEEP - 1:]:
        if now - used > MIN_AGE_S:
            path.unlink(missing_ok=True)


def _is_entry_of(stem: str, name: str) -> bool:
    """Whether ``name`` is an entry of unit stem ``stem``: ``<stem>-<32 hex digits>.o``."""
    digest = name[len(stem) + 1:-2]
    return name.startswith(f"{stem}-") and name.endswith(".o") and len(digest) == 32 \
        and all(c in "0123456789abcdef" for c in digest)
