"""The master's temporary folders and files, named with the pid of the process that owns them.

Every extraction folder (an FMU unzipped for loading, an ``.ssp`` archive), screened
``modelDescription.xml`` copy and worker stderr log lives in the system's temporary folder under
the name ``cosim-<pid>-<kind>-<random>`` (:data:`PATTERN`). :data:`TEMP`, the process's
:class:`TempRegistry`, creates them, removes each one when its owner is done with it
(:meth:`TempRegistry.remove`) and the rest at interpreter exit (atexit: normal end, an
exception, SIGINT, or SIGTERM/SIGHUP where the CLI turns them into an orderly exit).

What survives a process that could not clean up (SIGKILL, a segfault, the kernel's OOM killer)
is removed by the next process that creates a temporary: the first :meth:`TempRegistry.mkdtemp`
or :meth:`TempRegistry.mkstemp` of a process sweeps (:meth:`TempRegistry.sweep_dead`) the
entries of :data:`PATTERN` whose pid is not a live process (``os.kill(pid, 0)`` raises
``ProcessLookupError``) and which belong to this user. Names of any other form, entries of other
users and symbolic links are never touched; a pid that is alive (even if reused by an unrelated
process) keeps its entries.
"""
from __future__ import annotations

import atexit
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path

__all__ = ["TempRegistry", "TEMP", "PATTERN"]

#: the names of the master's temporaries: cosim-<pid>-<kind>-<random>[suffix]
PATTERN = re.compile(r"cosim-(\d+)-[A-Za-z0-9_]+-")


def _kind(text: str) -> str:
    """A name part without '-' (the pattern's separator) or path characters, at most 40 characters."""
    return "".join(c if c.isalnum() or c == "_" else "_" for c in text)[:40] or "x"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True                   # a process of another user (or a pid we cannot judge): keep
    return True


class TempRegistry:
    """The temporaries of one process (see the module docstring).

    ``root``: the folder they are created in (default: :func:`tempfile.gettempdir`). An entry
    registered by a process is removed only by that process (a forked child does not remove its
    parent's entries at its exit).
    """

    def __init__(self, root: str | os.PathLike | None = None):
        self._root = Path(root) if root is not None else None
        self._entries: dict[str, int] = {}          # path -> pid of the process that owns it
        self._swept_by: int | None = None
        self._atexit = False

    @property
    def root(self) -> Path:
        return self._root if self._root is not None else Path(tempfile.gettempdir())

    def prefix(self, kind: str) -> str:
        """``cosim-<pid>-<kind>-`` for this process."""
        return f"cosim-{os.getpid()}-{_kind(kind)}-"

    def mkdtemp(self, kind: str) -> str:
        """A new empty folder ``cosim-<pid>-<kind>-XXXX``, removed at exit unless removed before."""
        self._start()
        return self.register(tempfile.mkdtemp(prefix=self.prefix(kind), dir=self.root))

    def mkstemp(self, kind: str, suffix: str = "") -> tuple[int, str]:
        """A new file ``cosim-<pid>-<kind>-XXXX<suffix>`` opened for writing: ``(fd, path)``."""
        self._start()
        fd, path = tempfile.mkstemp(prefix=self.prefix(kind), suffix=suffix, dir=self.root)
        return fd, self.register(path)

    def register(self, path: str | os.PathLike) -> str:
        """Remove ``path`` (a folder or file) at this process's exit; returns it as a string."""
        path = str(path)
        self._entries[path] = os.getpid()
        if not self._atexit:
            atexit.register(self.remove_all)
            self._atexit = True
        return path

    def remove(self, path: str | os.PathLike) -> None:
        """Remove ``path`` now (missing is fine) and forget it."""
        path = str(path)
        self._entries.pop(path, None)
        _remove(Path(path))

    def remove_all(self) -> None:
        """Remove every entry of this process (what atexit calls)."""
        me = os.getpid()
        for path, pid in list(self._entries.items()):
            if pid == me:
                self.remove(path)

    def entries(self) -> list[str]:
        """The paths this process will remove at exit."""
        me = os.getpid()
        return [p for p, pid in self._entries.items() if pid == me]

    def sweep_dead(self) -> list[Path]:
        """Remove the entries of :data:`PATTERN` in :attr:`root` left by dead processes of this user;
        returns what was removed."""
        removed = []
        uid = os.getuid() if hasattr(os, "getuid") else None
        try:
            names = os.listdir(self.root)
        except OSError:
            return removed
        for name in names:
            m = PATTERN.match(name)
            if m is None:
                continue
            pid = int(m.group(1))
            if pid == os.getpid() or _alive(pid):
                continue
            p = self.root / name
            try:
                st = p.lstat()
            except OSError:
                continue
            if stat.S_ISLNK(st.st_mode) or (uid is not None and st.st_uid != uid):
                continue
            if stat.S_ISDIR(st.st_mode) or stat.S_ISREG(st.st_mode):
                _remove(p)
                removed.append(p)
        return removed

    def _start(self) -> None:
        if self._swept_by != os.getpid():
            self._swept_by = os.getpid()
            self.sweep_dead()


def _remove(p: Path) -> None:
    try:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink()
    except OSError:
        pass


#: the registry of this process
TEMP = TempRegistry()
