"""Where zig's C compiler runs, so that its cache (``$ZIG_GLOBAL_CACHE_DIR``, default
``~/.cache/zig``) serves every build of the same C, whatever virtual environment and temporary
folder the build comes from.

Zig keys its cache on paths. The C libraries it builds for a target (Windows' mingw-w64 runtime:
about 70 s of CPU; glibc's and macOS' stubs, compiler_rt) are keyed on the path of its ``lib``
folder, which is inside the virtual environment's ``ziglang`` package: every new virtual
environment (each CI run, .ci/run makes a fresh one; each clone or worktree) built them all again,
about 3 min of CPU. A compiled file is keyed on the paths of its sources, its headers and its
output folder, which were the temporary folders of each build: the same generated C of a component
was compiled again by every build of it, for every platform.

* :func:`lib_dir`: the ``ziglang`` package's ``lib`` folder copied (hard links where the file
  system allows, else copies) to ``<zig cache>/wetclutch/lib-<version>-<digest>`` (named by the
  package's version and its files' names and sizes, not its ``__pycache__``: pip's bytecode there
  differs in size from one environment to the next), given to zig as ``ZIG_LIB_DIR``
  (:func:`zig_env`); every environment with the same ``ziglang`` shares it.
* :func:`staged`: the folders a compile reads (its sources' and its include folders) copied to
  ``<zig cache>/wetclutch/src/<digest>/in/<i>/<folder name>`` (named by their files' names and
  contents), with the output folders there: the same C compiles at the same paths, so zig's cache has it. Zig still
  checks every file the compile read (their contents when their times differ): a changed file is
  compiled again. One process at a time compiles in a staged folder (a file lock, kept in
  ``src/.locks/``, outside the folder it guards, so that removing the folder cannot free it).
  Staged folders are pruned least recently used first when a new one is made and they hold more
  than :data:`MAX_SRC_BYTES` together (a changed generator leaves the C it made before behind); a
  folder in use (its lock held) is never removed.

Both are only paths: without a writable zig cache folder the compile runs where it is, uncached.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from fmu.filelock import exclusive_lock

__all__ = ["cache_root", "lib_dir", "zig_env", "staged", "prune"]

#: the marker of a finished copy of zig's lib folder
COMPLETE = ".wetclutch-complete"
#: left out of the lib folder's name: the bytecode pip compiles at install (lib/lldb's pretty printers),
#: whose size holds the install path, so that every virtual environment got a copy of its own (and
#: zig built its C libraries again: about 3 min of CPU); zig never reads it
_BYTECODE = "__pycache__"


def cache_root() -> Path:
    """``<zig's global cache>/wetclutch``: ``$ZIG_GLOBAL_CACHE_DIR``, else ``$XDG_CACHE_HOME/zig``,
    else ``~/.cache/zig`` (where zig itself keeps its cache)."""
    zig = os.environ.get("ZIG_GLOBAL_CACHE_DIR") or \
        Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "zig"
    return Path(zig) / "wetclutch"


def _package_lib() -> Path | None:
    spec = importlib.util.find_spec("ziglang")
    if spec is None or not spec.submodule_search_locations:
        return None
    lib = Path(list(spec.submodule_search_locations)[0]) / "lib"
    return lib if lib.is_dir() else None


def _copy_tree(src: Path, dest: Path) -> None:
    """``src`` as hard links in ``dest`` (copies where a link cannot be made)."""
    for folder, dirs, files in os.walk(src):
        here = dest / Path(folder).relative_to(src)
        here.mkdir(parents=True, exist_ok=True)
        for name in files:
            try:
                os.link(Path(folder) / name, here / name)
            except OSError:
                shutil.copy2(Path(folder) / name, here / name)


@functools.cache
def lib_dir() -> Path | None:
    """The stable copy of the ``ziglang`` package's lib folder (module docstring), made on first use;
    None when there is no package or no writable cache folder (zig then uses its own)."""
    src = _package_lib()
    if src is None:
        return None
    h = hashlib.sha256(importlib.metadata.version("ziglang").encode())
    for folder, _, files in sorted(os.walk(src)):
        if _BYTECODE in Path(folder).relative_to(src).parts:
            continue
        for name in sorted(files):
            st = os.stat(Path(folder) / name)
            h.update(f"{Path(folder, name).relative_to(src)} {st.st_size}\n".encode())   # not its time: the
            # same wheel installed into another environment has the same files at other times
    dest = cache_root() / f"lib-{importlib.metadata.version('ziglang')}-{h.hexdigest()[:16]}"
    if (dest / COMPLETE).is_file():
        return dest
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".lib-", dir=dest.parent))
        try:
            _copy_tree(src, tmp)
            (tmp / COMPLETE).write_text("")
            os.rename(tmp, dest)
        except OSError:
            if not (dest / COMPLETE).is_file():    # not another process's copy made meanwhile
                raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    except OSError:
        return None
    return dest


def zig_env() -> list[str]:
    """The ``env NAME=VALUE`` prefix of a zig command: its lib folder at :func:`lib_dir` (empty
    when there is none)."""
    lib = lib_dir()
    return ["env", f"ZIG_LIB_DIR={lib}"] if lib is not None else []


def _roots(folders: list[Path]) -> list[Path]:
    """The distinct folders of ``folders`` that are not inside another of them, in their order."""
    unique = list(dict.fromkeys(folders))
    return [f for f in unique if not any(f != g and f.is_relative_to(g) for g in unique)]


#: the most a compile's folders may hold to be staged [bytes] (more: compiled in place, uncached)
MAX_STAGED_BYTES = 64 * 2 ** 20


def _digest(roots: list[Path]) -> str:
    """SHA-256 of the roots' files (names, contents); OSError when they hold more than
    :data:`MAX_STAGED_BYTES` (e.g. a source in a big folder: not worth a copy)."""
    h, total = hashlib.sha256(), 0
    for i, root in enumerate(roots):
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            total += path.stat().st_size
            if total > MAX_STAGED_BYTES:
                raise OSError(f"more than {MAX_STAGED_BYTES} bytes in {', '.join(map(str, roots))}")
            h.update(f"{i} {root.name}/{path.relative_to(root)} {path.stat().st_size}\n".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


#: the most the staged folders may hold together before the least recently used are removed [bytes]
MAX_SRC_BYTES = 2 * 2 ** 30


def _size(folder: Path) -> int:
    """Bytes of the files below ``folder`` (0 for files gone meanwhile)."""
    total = 0
    for parent, _, files in os.walk(folder):
        for name in files:
            with contextlib.suppress(OSError):
                total += os.lstat(os.path.join(parent, name)).st_size
    return total


def prune(src: Path, keep: Path, max_bytes: int = MAX_SRC_BYTES) -> list[Path]:
    """Remove the least recently used staged folders of ``src`` (by the time of their ``used``
    file, touched at each use) but ``keep`` while all of them hold more than ``max_bytes``; a folder
    whose lock another process holds is skipped. Returns the folders removed."""
    entries = [e for e in src.iterdir() if e.is_dir() and not e.name.startswith(".")]
    sizes = {e: _size(e) for e in entries}
    total, removed = sum(sizes.values()), []

    def last_use(entry: Path) -> float:
        with contextlib.suppress(OSError):
            return (entry / "used").stat().st_mtime
        return 0.0
    for entry in sorted((e for e in entries if e != keep), key=last_use):
        if total <= max_bytes:
            break
        try:
            with exclusive_lock(src / ".locks" / f"{entry.name}.lock", blocking=False):
                shutil.rmtree(entry, ignore_errors=True)
        except BlockingIOError:
            continue
        total -= sizes[entry]
        removed.append(entry)
    return removed


def _stage(roots: list[Path], stack: contextlib.ExitStack) -> Path:
    """The staged folder of ``roots`` (module docstring), made now if there is none, its lock held
    on ``stack``; OSError when the cache cannot hold it."""
    src = cache_root() / "src"
    digest = _digest(roots)[:32]
    stack.enter_context(exclusive_lock(src / ".locks" / f"{digest}.lock"))
    home = src / digest
    if not (home / "in").is_dir():
        home.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".in-", dir=home))
        try:
            for i, root in enumerate(roots):
                shutil.copytree(root, tmp / str(i) / root.name)
            os.rename(tmp, home / "in")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        prune(src, keep=home)
    (home / "used").touch()
    (home / "out").mkdir(exist_ok=True)
    return home


@contextlib.contextmanager
def staged(sources: list[Path], include_dirs: list[Path]) -> Iterator[tuple[list[Path], list[Path], Path]]:
    """``(sources, include_dirs, work)`` to compile with: the given files and folders copied to a
    folder named by their content (module docstring), and a work folder beside them for the
    outputs, held under a lock inside the block (the outputs stay there for the next compile of
    the same files: copy what the block needs out of it). Without a writable cache folder: the
    given paths and a temporary work folder."""
    roots = _roots([*include_dirs, *(s.parent for s in sources)])
    with contextlib.ExitStack() as stack:
        try:
            home = _stage(roots, stack)
        except OSError:
            stack.close()                 # the lock, if it was taken
            home = None
        if home is None:
            with tempfile.TemporaryDirectory(prefix="zigcc-") as work:
                yield sources, include_dirs, Path(work)
            return

        def moved(path: Path) -> Path:
            i, root = next((i, r) for i, r in enumerate(roots) if path == r or path.is_relative_to(r))
            return home / "in" / str(i) / root.name / path.relative_to(root)
        yield [moved(s) for s in sources], [moved(d) for d in include_dirs], home / "out"
