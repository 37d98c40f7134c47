"""The FMUs' freshness digest (fmu/build.py) walks the packages with os.walk: the files, their
order and so the digest are those of the pathlib walk it replaced (sorted ``rglob("*")``), so a
folder built before the change is not rebuilt for it."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from fmu.build import PACKAGES, SOURCE_SUFFIXES, _files_below, hash_sources


def _pathlib_digest(roots) -> str:
    h = hashlib.sha256()
    for root in map(Path, roots):
        for path in sorted(p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file()):
            h.update(str(path.relative_to(root.parent)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def test_the_walk_is_the_sorted_rglob(tmp_path):
    root = tmp_path / "pkg"
    for name in ("a.py", "a/b.py", "a-b.py", "a/c/d.h", "a/c.toml", ".hidden.py", "x.txt", "Z.c", "a/c/e.xml",
                 "b.so", "deep/er/still/f.py"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(name)
    (root / "folder.py").mkdir()                          # a folder with a source suffix is not a file
    expected = sorted(p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and p.is_file())
    got = _files_below(root, SOURCE_SUFFIXES)
    assert [Path(path) for _, path in got] == expected
    assert ["/".join(parts) for parts, _ in got] == [str(p.relative_to(tmp_path)) for p in expected]
    h = hashlib.sha256()
    hash_sources(h, [root])
    assert h.hexdigest() == _pathlib_digest([root])


def test_the_packages_digest_is_the_pathlib_one():
    h = hashlib.sha256()
    hash_sources(h, PACKAGES.values())
    assert h.hexdigest() == _pathlib_digest(PACKAGES.values())


def test_the_digest_sees_a_file_changed_between_two_calls(tmp_path, monkeypatch):
    """sources_digest reads the files again only when their stat changed: a file rewritten with
    the same size, one added and one removed between two calls of one process are each seen."""
    import fmu.build as build
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "a.py").write_text("x = 1\n")
    (root / "b.c").write_text("int b;\n")
    monkeypatch.setattr(build, "PACKAGES", {"pkg": root})
    monkeypatch.setattr(build, "_LAST_DIGEST", {})

    def fresh() -> str:                      # the digest as the memo-less walk computes it
        h = hashlib.sha256()
        hash_sources(h, [root])
        for parts, path in _files_below(root, (".so",)):
            h.update("/".join(parts).encode())
            h.update(Path(path).read_bytes())
        return h.hexdigest()

    first = build.sources_digest()
    assert first == fresh() and build.sources_digest() == first
    (root / "a.py").write_text("x = 2\n")     # same size, new bytes
    second = build.sources_digest()
    assert second != first and second == fresh()
    (root / "c.h").write_text("")
    third = build.sources_digest()
    assert third not in (first, second) and third == fresh()
    (root / "_ext.cpython.so").write_bytes(b"\0")
    fourth = build.sources_digest()
    assert fourth != third and fourth == fresh()
    ext = root / "_ext.cpython.so"
    ext.write_bytes(b"\1")                           # compiled again into other bytes (fmu.own_code compares them)
    os.utime(ext, ns=(ext.stat().st_atime_ns, ext.stat().st_mtime_ns + 10**9))   # a stat the memo tells apart
    assert build.sources_digest() not in (third, fourth) and build.sources_digest() == fresh()
    (root / "c.h").unlink()
    (root / "_ext.cpython.so").unlink()
    assert build.sources_digest() == second
