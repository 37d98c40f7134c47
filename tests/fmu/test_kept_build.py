"""fmu/kept_build.py: a pythonfmu FMU's C front end is compiled once per compiler and sources, and every
later build copies the kept library; what it copies is what the compiler makes, and a broken entry or an
unusable cache folder never breaks a build."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from fmu import kept_build, shim
from fmu.fmi3 import pack

FRONT_ENDS = {"fmi2": shim.compile_front_end, "fmi3": pack.compile_front_end}


@pytest.fixture
def counted_cc(tmp_path, monkeypatch):
    """$CC: the system's gcc behind a script that logs each compile (a call with -o); the log's path."""
    log = tmp_path / "compiles.log"
    cc = tmp_path / "cc-counted"
    cc.write_text(f'#!/bin/sh\ncase " $* " in *" -o "*) echo "$*" >> {log};; esac\nexec {shutil.which("gcc")} "$@"\n')
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.setenv(kept_build.CACHE_ENV, str(tmp_path / "cache"))
    return log


def _work(tmp_path: Path, name: str) -> Path:
    """A build's work folder (the builders pass one that exists)."""
    (tmp_path / name).mkdir()
    return tmp_path / name


def _compiles(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.is_file() else 0


@pytest.mark.parametrize("kind", FRONT_ENDS)
def test_the_front_end_is_compiled_once_for_every_build_folder(kind, counted_cc, tmp_path):
    """The second build's work folder gets a copy of the library the first build compiled."""
    compile_front_end = FRONT_ENDS[kind]
    first = compile_front_end(_work(tmp_path, "a"))
    assert _compiles(counted_cc) == 1 and kept_build.is_whole_elf(first, kept_build.ET_DYN)
    compiled = first.read_bytes()
    second = compile_front_end(_work(tmp_path, "b"))
    assert _compiles(counted_cc) == 1
    assert second.name == first.name and second.read_bytes() == compiled
    (entry,) = (tmp_path / "cache").glob(f"{kind}_front-*.so")
    assert entry.read_bytes() == compiled


def _library(tmp_path: Path, folder: str, source: Path) -> Path:
    """kept_file of a one-function library compiled from ``source`` with $CC into ``folder``."""
    compiler = shim.c_compiler()
    flags = ["-shared", "-fPIC", "-O1"]
    out = _work(tmp_path, folder) / "probe.so"

    def make(dest: Path) -> None:
        subprocess.run([*compiler, *flags, "-o", str(dest), str(source)], check=True)

    return kept_build.kept_file(out, "probe", compiler, flags, [source], make)


@pytest.fixture
def probe_source(tmp_path) -> Path:
    source = tmp_path / "probe.c"
    source.write_text("int probe(int x) { return 2 * x + 1; }\n")
    return source


def test_a_broken_entry_another_compiler_or_another_source_compiles_again(counted_cc, tmp_path, probe_source,
                                                                            monkeypatch):
    good = _library(tmp_path, "a", probe_source).read_bytes()
    (entry,) = (tmp_path / "cache").glob("probe-*.so")
    entry.write_bytes(good[: len(good) // 2])                   # cut short (a full disk, a killed copy)
    assert _library(tmp_path, "b", probe_source).read_bytes() == good
    assert _compiles(counted_cc) == 2 and entry.read_bytes() == good
    assert _library(tmp_path, "c", probe_source).read_bytes() == good and _compiles(counted_cc) == 2
    other = tmp_path / "cc-other"                               # the same gcc under another name: another identity
    other.write_text(f'#!/bin/sh\nexec {shutil.which("gcc")} "$@"\n')
    other.chmod(0o755)
    monkeypatch.setenv("CC", str(other))
    _library(tmp_path, "d", probe_source)
    monkeypatch.setenv("CC", str(counted_cc.with_name("cc-counted")))
    probe_source.write_text("int probe(int x) { return 3 * x + 1; }\n")
    _library(tmp_path, "e", probe_source)
    assert _compiles(counted_cc) == 3 and len(list((tmp_path / "cache").glob("probe-*.so"))) == 3


def test_an_unusable_cache_folder_still_gives_the_library(counted_cc, tmp_path, probe_source, monkeypatch):
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("a file where the cache folder would be")
    monkeypatch.setenv(kept_build.CACHE_ENV, str(blocked / "cache"))
    out = _library(tmp_path, "a", probe_source)
    assert kept_build.is_whole_elf(out, kept_build.ET_DYN) and _compiles(counted_cc) == 1
    assert blocked.read_text() == "a file where the cache folder would be"


def test_old_entries_beyond_the_kept_number_are_removed(counted_cc, tmp_path, probe_source):
    cache = tmp_path / "cache"
    cache.mkdir()
    old = time.time() - 2 * kept_build.MIN_AGE_S
    stale = []
    for i in range(kept_build.KEEP + 2):
        path = cache / f"probe-{i:032x}.so"
        path.write_bytes(b"an older compiler's library")
        os.utime(path, (old + i, old + i))
        stale.append(path)
    recent = cache / f"probe-{'f' * 32}.so"
    recent.write_bytes(b"used an hour ago")
    os.utime(recent, (time.time() - 3600,) * 2)
    other = cache / f"fmi3_front-{'0' * 32}.so"
    other.write_bytes(b"another stem")
    os.utime(other, (old, old))
    _library(tmp_path, "a", probe_source)
    left = sorted(p.name for p in cache.glob("probe-*.so"))
    # the new entry and the KEEP - 1 most recently used others (the recent one first); the older old ones gone
    assert len(left) == kept_build.KEEP and recent.name in left
    kept_old = kept_build.KEEP - 2
    assert [p.name in left for p in stale] == [False] * (len(stale) - kept_old) + [True] * kept_old
    assert other.exists()


def test_a_folder_others_can_write_to_is_not_used(counted_cc, tmp_path, probe_source, monkeypatch):
    """An entry is native code every later build packs: from a group- or world-writable folder none is
    taken (here the right entry under the right name, as someone else could plant one) and none is kept."""
    _library(tmp_path, "a", probe_source)
    (entry,) = (tmp_path / "cache").glob("probe-*.so")
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    shutil.copy(entry, shared / entry.name)
    monkeypatch.setenv(kept_build.CACHE_ENV, str(shared))
    _library(tmp_path, "b", probe_source)
    assert _compiles(counted_cc) == 2                           # compiled, not taken from there
    assert [p.name for p in shared.iterdir()] == [entry.name]   # and nothing kept there
    monkeypatch.setenv(kept_build.CACHE_ENV, str(tmp_path / "cache"))
    _library(tmp_path, "c", probe_source)
    assert _compiles(counted_cc) == 2                           # the private folder serves
