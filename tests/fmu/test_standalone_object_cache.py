"""The kept objects of the standalone builds (:mod:`fmu.standalone.object_cache`) are what the
compiler makes, are compiled anew for any other compiler, flag or source byte, are never used
cut short, two processes compiling at once both get them, compiled once, and a cache folder that
cannot be used is no error.

Every compile goes through a wrapper of the system compiler that logs each ``-c`` it runs (across
processes: the log is a file), so "compiled once" is counted, not inferred from the cache's files.
"""
from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmu.build import BuildError
from fmu.standalone import build, object_cache

SOURCE = '#include "value.h"\n__attribute__((visibility("default"))) int value(void) { return VALUE; }\n'


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    """A cache folder of the test's own."""
    monkeypatch.setenv(object_cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def _compiler(path: Path, log: Path, version: str = "", barrier: Path | None = None) -> list[str]:
    """A C compiler at ``path``: the system's, logging each compile into ``log``; with ``version``, its
    ``--version`` says that instead; with ``barrier``, a compile first waits (up to 60 s) until that file
    has two lines."""
    real = shlex.join(build._compiler())
    fake = f'[ "$1" = --version ] && {{ echo {shlex.quote(version)}; exit 0; }}\n' if version else ""
    wait = (f'i=0; while [ "$(cat {shlex.quote(str(barrier))} 2>/dev/null | wc -l)" -lt 2 ] && [ $i -lt 1200 ]; '
            f'do sleep 0.05; i=$((i+1)); done' if barrier else ":")
    path.write_text(f'#!/bin/sh\n{fake}case " $* " in *" -c "*) echo "$*" >> {shlex.quote(str(log))}; '
                    f'{wait};; esac\nexec {real} "$@"\n')
    path.chmod(0o755)
    return [str(path)]


def _compiles(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.is_file() else 0


def _tree(folder: Path, value: int) -> Path:
    """``folder`` holding value.c, which returns its header's ``VALUE``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "value.h").write_text(f"#define VALUE {value}\n")
    (folder / "value.c").write_text(SOURCE)
    return folder


def _object(cc: list[str], root: Path) -> Path:
    return object_cache.compiled(cc, build.cflags(), root, "value.c", ["value.c", "value.h"],
                                 lambda cmd: build._run(cmd, "value", "compiling value.c"))


def test_an_object_is_compiled_once_and_is_what_the_compiler_makes_in_any_folder(tmp_path, cache):
    cc = _compiler(tmp_path / "cc", tmp_path / "log")
    kept = _object(cc, _tree(tmp_path / "a", 7))
    assert kept.parent == cache and kept.name.startswith("value-") and _compiles(tmp_path / "log") == 1
    assert _object(cc, _tree(tmp_path / "b", 7)) == kept and _compiles(tmp_path / "log") == 1   # elsewhere: kept
    direct = tmp_path / "direct.o"                 # the compiler itself, on b's files, with nothing kept
    subprocess.run([*build._compiler(), *build.cflags(), "-c", f"-I{tmp_path / 'b'}", "-o", str(direct),
                    str(tmp_path / "b" / "value.c")], check=True)
    assert kept.read_bytes() == direct.read_bytes()
    assert sorted(p.name for p in cache.iterdir()) == [".value.lock", kept.name]     # no temporary left


def test_a_changed_source_byte_flag_or_compiler_identity_compiles_anew(tmp_path, cache, monkeypatch):
    log = tmp_path / "log"
    cc = _compiler(tmp_path / "cc", log)
    monkeypatch.setenv(build.OPT_ENV, "-O1")
    first = _object(cc, _tree(tmp_path / "a", 7))
    changed = [_object(cc, _tree(tmp_path / "b", 8))]                      # one byte of the header
    for level in ("-O0", "-O2"):                                           # the optimization level
        monkeypatch.setenv(build.OPT_ENV, level)
        changed.append(_object(cc, tmp_path / "a"))
    monkeypatch.setenv(build.OPT_ENV, "-O1")
    changed.append(_object(_compiler(tmp_path / "other-cc", log), tmp_path / "a"))   # the same compiler elsewhere
    newer = _compiler(tmp_path / "cc", log, version="cc (a newer one) 99.1")          # at the same path
    object_cache.compiler_identity.cache_clear()                                      # (asked once per process)
    changed.append(_object(newer, tmp_path / "a"))
    assert len({first, *changed}) == 6 and _compiles(log) == 6
    _compiler(tmp_path / "cc", log)                                        # the first compiler again
    object_cache.compiler_identity.cache_clear()
    assert _object(cc, _tree(tmp_path / "c", 7)) == first and _compiles(log) == 6     # found: kept


def test_a_damaged_entry_is_not_used(tmp_path, cache):
    log = tmp_path / "log"
    cc = _compiler(tmp_path / "cc", log)
    kept = _object(cc, _tree(tmp_path / "a", 7))
    whole = kept.read_bytes()
    for damaged in (whole[:len(whole) // 2], whole[:-1], b"\0" * len(whole), b""):   # cut short, zeroed, empty
        kept.write_bytes(damaged)
        assert not object_cache.is_object(kept)
        assert _object(cc, tmp_path / "a") == kept and kept.read_bytes() == whole    # compiled again over it
    assert _compiles(log) == 5 and object_cache.is_object(kept)


def test_a_compile_that_leaves_no_whole_object_keeps_nothing(tmp_path, cache):
    root = _tree(tmp_path / "a", 7)

    def half(cmd):          # a "successful" compile that writes an object cut short
        subprocess.run(cmd, check=True)
        out = Path(cmd[cmd.index("-o") + 1])
        out.write_bytes(out.read_bytes()[:200])
    with pytest.raises(BuildError, match="no whole object file"):
        object_cache.compiled(build._compiler(), build.cflags(), root, "value.c", ["value.h"], half)
    assert [p.name for p in cache.iterdir()] == [".value.lock"]            # no entry, no temporary


#: one process's lookup: it writes a line into the file argv[3] as it reaches the stem's lock
_COMPILE = ("import sys; from pathlib import Path; from fmu.standalone import build, object_cache as oc; "
            "lock = oc.exclusive_lock\n"
            "def reached(*a, **k):\n    open(sys.argv[3], 'a').write('at the lock\\n'); return lock(*a, **k)\n"
            "oc.exclusive_lock = reached\n"
            "print(oc.compiled(sys.argv[1:2], build.cflags(), Path(sys.argv[2]), 'value.c', "
            "['value.h'], lambda cmd: build._run(cmd, 'value', 'compiling')))")


def test_two_processes_compiling_at_once_both_get_it_compiled_once(tmp_path, cache):
    """The first compile waits until both processes have reached the lock: without it, the second
    would compile too (2 compiles), whatever the machine's speed."""
    log, barrier = tmp_path / "log", tmp_path / "barrier"
    cc = _compiler(tmp_path / "cc", log, barrier=barrier)
    env = {**os.environ, object_cache.CACHE_ENV: str(cache)}
    procs = [subprocess.Popen([sys.executable, "-c", _COMPILE, *cc, str(_tree(tmp_path / name, 7)), str(barrier)],
                              env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for name in "ab"]
    done = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in done]
    paths = {Path(out.strip()) for out, _ in done}
    assert len(paths) == 1 and object_cache.is_object(paths.pop()) and _compiles(log) == 1
    assert not [p for p in cache.iterdir() if p.name.endswith(".tmp")]


def test_a_cache_folder_that_cannot_be_used_compiles_into_the_process_own(tmp_path, monkeypatch):
    """The cache's folder is a file (as a read-only or full one, it cannot be written): no error, the
    object is compiled into this process's own folder, and once."""
    log = tmp_path / "log"
    cc = _compiler(tmp_path / "cc", log)
    (tmp_path / "not-a-folder").write_text("")
    monkeypatch.setenv(object_cache.CACHE_ENV, str(tmp_path / "not-a-folder" / "cache"))
    own = _object(cc, _tree(tmp_path / "a", 7))
    assert object_cache.is_object(own) and not own.is_relative_to(tmp_path) and _compiles(log) == 1
    assert _object(cc, tmp_path / "a") == own and _compiles(log) == 1


def test_a_standalone_fmu_built_from_kept_objects_is_byte_for_byte_a_fresh_build(tmp_path, cache, monkeypatch):
    from standalone_probe import C_SOURCES, Charge
    log = tmp_path / "log"
    monkeypatch.setenv("CC", _compiler(tmp_path / "cc", log)[0])

    def fmu(work: str) -> bytes:
        return build.build_fmu(Charge, tmp_path / work, "cs", 2, C_SOURCES[0].parent, check=False).read_bytes()
    cold = fmu("cold")
    units = len(list((tmp_path / "cold" / "fmu" / "sources").glob("*.c")))
    assert units >= 2 and _compiles(log) == units                         # the component's and the shell's
    assert fmu("warm") == cold and _compiles(log) == units                # nothing compiled: the same bytes
    monkeypatch.setenv(object_cache.CACHE_ENV, str(tmp_path / "other"))
    assert fmu("fresh") == cold and _compiles(log) == 2 * units           # what an empty cache builds


def test_old_entries_of_a_stem_beyond_the_kept_ones_are_removed_when_it_compiles(tmp_path, cache):
    cache.mkdir()
    now = time.time()
    young = [f"value-{i:032x}.o" for i in range(object_cache.KEEP - 2)]     # used i minutes ago
    old = [f"value-{i:032x}.o" for i in range(100, 103)]                    # used 2, 3 and 4 days ago
    for name, age_s in [*((n, 60.0 * i) for i, n in enumerate(young)), *((n, 86400.0 * (2 + i)) for i, n in
                                                                         enumerate(old))]:
        (cache / name).write_bytes(b"an object")
        os.utime(cache / name, (now - age_s,) * 2)
    another = f"value-x-{0:032x}.o"                                         # another stem's, 100 days old
    (cache / another).write_bytes(b"an object")
    os.utime(cache / another, (now - 100 * 86400.0,) * 2)
    (cache / f".value-{1:032x}.o.123.tmp").write_bytes(b"a killed compile's")
    (cache / f".value-x-{1:032x}.o.456.tmp").write_bytes(b"another stem's compile, running")
    made = _object(build._compiler(), _tree(tmp_path / "a", 7))
    left = sorted(p.name for p in cache.iterdir() if not p.name.endswith(".lock"))
    # the new entry and the KEEP - 1 used last (however old: the 2 days old one) are kept; the older go
    assert left == sorted([made.name, *young, old[0], another, f".value-x-{1:032x}.o.456.tmp"])
    more = [f"value-{i:032x}.o" for i in range(200, 205)]                   # more used lately than KEEP holds
    for name in more:
        (cache / name).write_bytes(b"an object")
    newer = _object(build._compiler(), _tree(tmp_path / "b", 8))
    left = sorted(p.name for p in cache.iterdir() if not p.name.endswith(".lock"))
    # beyond KEEP only the one unused for MIN_AGE_S goes: the ones used within it may be another process's
    assert left == sorted([newer.name, made.name, *young, *more, another, f".value-x-{1:032x}.o.456.tmp"])
