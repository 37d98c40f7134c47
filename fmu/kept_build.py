"""What the builds keep from one run to the next, by what it is made from.

The parts every kept build output shares: where it is kept (:func:`kept_folder`), what names the C
compiler that made a compiled one (:func:`compiler_identity`), an entry marked used (:func:`touch`)
and checked to be a whole ELF file (:func:`is_whole_elf`); and one kind of entry, a whole file made by
one build step and copied out of the cache by the next builds (:func:`kept_file`): the C front ends
of the pythonfmu FMUs (:func:`fmu.shim.compile_front_end`, :func:`fmu.fmi3.pack.compile_front_end`),
about 0.7 s of CPU each, which every build compiled again into its own work folder. The standalone
builds keep their generated C (:mod:`fmu.standalone.c_cache`) and objects
(:mod:`fmu.standalone.object_cache`) on the same parts.

:func:`kept_file` keeps ``<cache>/<stem>-<key>.<suffix>`` (``<cache>``: :func:`cache_dir`), where
``<key>`` is the SHA-256 of what the file is made from: the compiler's identity, the command's flags
and the names and bytes of the sources. An entry is copied in under a hidden temporary name and renamed
into place (a copy cut short is never an entry) and used only when it is a whole ELF shared object;
two processes wanting one that is not there both compile it (each into its own output first), the
last rename wins. The key holds the linker the compiler runs and :data:`LINK_VARIABLES` too. The
folder is used only when it is the user's own and nobody else can write to it (an entry is native
code that every later build packs into its FMUs); it is made private (0700). After a file is kept,
the entries of its stem beyond the :data:`KEEP` most recently used and unused for :data:`MIN_AGE_S`
are removed. A cache folder that cannot be used (read-only, a
full disk) is no error: the file is then made as without the cache. The folder may be removed at any
time.
"""
from __future__ import annotations

import functools
import hashlib
import os
import platform
import shutil
import stat
import struct
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

__all__ = ["CACHE_ENV", "KEEP", "MIN_AGE_S", "ET_REL", "ET_DYN", "SEARCH_VARIABLES", "cache_dir", "compiler_identity",
           "LINK_VARIABLES", "is_whole_elf", "kept_file", "kept_folder", "touch"]

#: the environment variable naming the folder of the kept files of :func:`kept_file` (module docstring)
CACHE_ENV = "WETCLUTCH_FRONT_END_CACHE"
#: how many entries of one stem :func:`kept_file` keeps however old (another checkout's, another compiler's)
KEEP = 4
#: how long an entry beyond the kept number stays after its last lookup [s] (another process may be
#: copying from it)
MIN_AGE_S = 24 * 3600.0
#: the ELF types of a relocatable object and of a shared object (``e_type``)
ET_REL, ET_DYN = 1, 3
#: the environment variables by which GCC finds headers and its programs (what the command line does not say)
SEARCH_VARIABLES = ("CPATH", "C_INCLUDE_PATH", "GCC_EXEC_PREFIX", "COMPILER_PATH")
#: those by which the linker finds libraries or writes a run path into a shared object (:func:`kept_file`)
LINK_VARIABLES = ("LIBRARY_PATH", "LD_RUN_PATH")


def kept_folder(env: str, name: str) -> Path:
    """A folder of what the builds keep: ``$env``, else ``cache/<name>`` of the build folder
    (``$WETCLUTCH_BUILD_DIR``, default ``build/`` of the project)."""
    if os.environ.get(env):
        return Path(os.environ[env])
    build = os.environ.get("WETCLUTCH_BUILD_DIR") or Path(__file__).resolve().parents[1] / "build"
    return Path(build) / "cache" / name


def cache_dir() -> Path:
    """The folder of :func:`kept_file`'s entries: ``$WETCLUTCH_FRONT_END_CACHE``, else ``cache/front-ends``
    of the build folder."""
    return kept_folder(CACHE_ENV, "front-ends")


def touch(entry: Path) -> None:
    """Mark an entry (a folder of C, an object file) used now: its time; a read-only cache folder stays
    unmarked, a missing entry is no error."""
    try:
        os.utime(entry)
    except OSError:
        pass


@functools.cache
def compiler_identity(command: tuple[str, ...]) -> str:
    """What names the C compiler ``command`` beyond its name: the resolved path of its executable, its
    ``--version``, ``-dumpmachine`` and ``-print-prog-name=as`` output (exit status beside each), that
    assembler's ``--version``, the :data:`SEARCH_VARIABLES` and the C library's version."""
    exe = shutil.which(command[0])
    parts = [" ".join(command), os.path.realpath(exe) if exe else command[0]]
    for option in ("--version", "-dumpmachine", "-print-prog-name=as"):
        parts.append(f"{option} {_output([*command, option])}")
    assembler = parts[-1].split(" ", 2)[-1]          # the assembler it runs (binutils: it writes the object)
    parts.append(f"as --version {_output([shutil.which(assembler) or assembler, '--version'])}")
    parts += [f"{name}={os.environ.get(name, '')}" for name in SEARCH_VARIABLES]
    parts.append(" ".join(platform.libc_ver()))
    return "\n".join(parts)


def _output(cmd: list[str]) -> str:
    """``cmd``'s exit status and standard output (or the exception's name when it could not run)."""
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return type(exc).__name__
    return f"{done.returncode} {done.stdout.strip()}"


def is_whole_elf(path: Path, e_type: int) -> bool:
    """Whether ``path`` is a whole ELF file of type ``e_type`` (:data:`ET_REL`, :data:`ET_DYN`): its
    header's magic and type, and its section header table (which the assembler and the linker write
    last) within the file."""
    try:
        with open(path, "rb") as f:
            head = f.read(64)
            size = os.fstat(f.fileno()).st_size
    except OSError:
        return False
    if len(head) < 64 or head[:4] != b"\x7fELF" or head[4] not in (1, 2) or head[5] not in (1, 2):
        return False
    order = "<" if head[5] == 1 else ">"
    wide = head[4] == 2                                # ELF64 (else ELF32): where e_shoff and e_shnum are
    (kind,) = struct.unpack_from(order + "H", head, 16)
    (shoff,) = struct.unpack_from(order + ("Q" if wide else "I"), head, 40 if wide else 32)
    shentsize, shnum = struct.unpack_from(order + "HH", head, 58 if wide else 46)
    return kind == e_type and shnum > 0 and shoff > 0 and shoff + shnum * shentsize <= size


def kept_file(out: Path, stem: str, command: Sequence[str], flags: Sequence[str], sources: Sequence[Path],
              make: Callable[[Path], None]) -> Path:
    """``out``, a shared object compiled from ``sources`` by ``command`` with ``flags``: copied from the
    kept entry of ``stem`` (module docstring), else made by ``make(out)`` (which raises when it fails)
    and kept. Returns ``out``."""
    linker = _output([*command, "-print-prog-name=ld"])       # a shared object is linked, too
    h = hashlib.sha256(f"{compiler_identity(tuple(command))}\0{linker}\0{' '.join(flags)}\0".encode())
    for name in LINK_VARIABLES:
        h.update(f"{name}={os.environ.get(name, '')}\0".encode())
    for path in sources:
        data = Path(path).read_bytes()
        h.update(f"{Path(path).name}\0{len(data)}\0".encode())
        h.update(data)
    folder = cache_dir()
    entry = folder / f"{stem}-{h.hexdigest()[:32]}{out.suffix}"
    touch(entry)                                     # first: a prune in another process keeps it now
    if _trusted(folder) and is_whole_elf(entry, ET_DYN) and _copy(entry, out):
        return out
    make(out)
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if _trusted(folder) and _copy(out, entry):
            _prune(folder, stem, entry, out.suffix)
    except OSError:                                  # a folder that cannot be made: the file is made, not kept
        pass
    return out


def _trusted(folder: Path) -> bool:
    """Whether the files of ``folder`` may go into the FMUs: it is a folder of this user's that nobody
    else can write to (an entry is native code every later build packs)."""
    try:
        st = os.stat(folder)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o022


def _copy(source: Path, dest: Path) -> bool:
    """Copy ``source`` to ``dest`` through a hidden temporary name beside it; whether it is there now."""
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    try:
        shutil.copyfile(source, tmp)
        os.replace(tmp, dest)
        return True
    except OSError:
        return False
    finally:
        tmp.unlink(missing_ok=True)


def _prune(folder: Path, stem: str, entry: Path, suffix: str) -> None:
    """Remove the entries of ``stem`` beyond the :data:`KEEP` most recently used that were not looked up
    for :data:`MIN_AGE_S`, and the temporary files of copies that were killed half-way and are as old."""
    now, entries = time.time(), []
    for path in folder.iterdir():
        name = path.name
        digest = name[len(stem) + 1:len(name) - len(suffix)]
        try:
            used = path.stat().st_mtime
        except OSError:
            continue
        if name.startswith(f".{stem}-") and name.endswith(".tmp") and now - used > MIN_AGE_S:
            path.unlink(missing_ok=True)
        elif path != entry and name.startswith(f"{stem}-") and name.endswith(suffix) and len(digest) == 32 \
                and all(c in "0123456789abcdef" for c in digest):
            entries.append((used, path))
    for used, path in sorted(entries, reverse=True)[KEEP - 1:]:
        if now - used > MIN_AGE_S:
            path.unlink(missing_ok=True)
