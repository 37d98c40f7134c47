"""The caches of the standalone builds serve what a build without them would make, and nothing stale:

* :mod:`fmu.standalone.zig_cache`: zig runs on a copy of its lib folder at a path that is the same
  for every virtual environment with the same ``ziglang``, and compiles in a folder named by the
  content of what it compiles: the same C from another folder compiles in the same place (zig's
  cache then has it), a changed header in another place, with the new value in the binary;
* :mod:`fmu.standalone.c_cache`: the generator runs once for the same sources, its kept C is byte
  for byte what it writes, other sources generate anew, and a generator that fails keeps nothing.
"""
from __future__ import annotations

import ctypes
import filecmp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmu.filelock import exclusive_lock
from fmu.standalone import c_cache, zig_cache
from fmu.standalone import generate as generator
from fmu.standalone.toolchain import ZIG_TARGETS, zig_cc

SOURCE = '#include "value.h"\n__attribute__((visibility("default"))) int value(void) { return VALUE; }\n'


def _write(parent: Path, value: int) -> Path:
    """``parent/src/value.c`` returning ``value`` (its header's)."""
    folder = parent / "src"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "value.h").write_text(f"#define VALUE {value}\n")
    (folder / "value.c").write_text(SOURCE)
    return folder / "value.c"


def _compile_and_call(source: Path, tmp_path: Path) -> tuple[Path, int]:
    """(the staged source, what ``value()`` returns) of ``source`` compiled by zig for this machine."""
    with zig_cache.staged([source], [source.parent]) as ((staged,), (include,), work):
        lib = work / "value.so"
        lib.unlink(missing_ok=True)
        subprocess.run([*zig_cc(), "-target", ZIG_TARGETS["x86_64-linux"], "-shared", "-fPIC", "-O1",
                        f"-I{include}", "-o", str(lib), str(staged)], check=True, capture_output=True,
                       text=True, timeout=300, cwd=work)
        kept = Path(tmp_path / f"value-{len(list(tmp_path.glob('value-*.so')))}.so")
        kept.write_bytes(lib.read_bytes())
    return staged, ctypes.CDLL(str(kept)).value()


@pytest.mark.slow   # zig's cross-compiler (each target's C library built once per machine: the slow marker)
def test_the_same_c_compiles_in_one_staged_folder_and_a_changed_header_anew(tmp_path):
    first, one = _compile_and_call(_write(tmp_path / "a", 1), tmp_path)
    again, one_again = _compile_and_call(_write(tmp_path / "b", 1), tmp_path)     # the same files elsewhere
    assert (one, one_again) == (1, 1) and again == first
    assert first.is_relative_to(zig_cache.cache_root()) and not first.is_relative_to(tmp_path)
    changed, two = _compile_and_call(_write(tmp_path / "b", 2), tmp_path)          # b's header changed
    assert two == 2 and changed != first
    assert _compile_and_call(_write(tmp_path / "c", 1), tmp_path) == (first, 1)   # and back: the first


def test_zig_runs_on_a_lib_folder_whose_path_is_the_same_for_every_environment(tmp_path, monkeypatch):
    assert zig_cc()[:2] == ["env", f"ZIG_LIB_DIR={zig_cache.lib_dir()}"]
    assert zig_cache.lib_dir().is_relative_to(zig_cache.cache_root())
    assert not zig_cache.lib_dir().is_relative_to(sys.prefix)         # not inside the virtual environment
    assert (zig_cache.lib_dir() / "libc" / "include" / "generic-glibc" / "math.h").is_file()
    package = tmp_path / "site-packages" / "ziglang" / "lib"            # a package's lib folder in small
    (package / "include").mkdir(parents=True)
    (package / "include" / "a.h").write_text("int a;\n")
    (package / "zig.h").write_text("int z;\n")
    monkeypatch.setattr(zig_cache, "_package_lib", lambda: package)
    monkeypatch.setenv("ZIG_GLOBAL_CACHE_DIR", str(tmp_path / "zig"))
    made = zig_cache.lib_dir.__wrapped__()                    # a new cache folder: the copy is made there
    assert made.parent == tmp_path / "zig" / "wetclutch" and made.name.startswith("lib-")
    assert sorted(str(p.relative_to(made)) for p in made.rglob("*")) == [zig_cache.COMPLETE, "include",
                                                                         "include/a.h", "zig.h"]
    assert made == zig_cache.lib_dir.__wrapped__()            # and found there again, not made twice
    (package / "lldb" / "__pycache__").mkdir(parents=True)      # pip's bytecode, which holds the install
    (package / "lldb" / "__pycache__" / "p.pyc").write_bytes(b"x" * 17)    # path: not another environment's
    assert made == zig_cache.lib_dir.__wrapped__()
    (package / "zig.h").unlink()                              # another ziglang installed: another folder
    (package / "zig.h").write_text("int z, y;\n")
    assert zig_cache.lib_dir.__wrapped__() != made and (made / "zig.h").read_text() == "int z;\n"


def test_the_generator_runs_once_for_the_same_sources(tmp_path, monkeypatch):
    monkeypatch.setenv(c_cache.CACHE_ENV, str(tmp_path / "cache"))
    calls = []
    real = generator.generate
    monkeypatch.setattr(generator, "generate", lambda name, out: (calls.append(name), real(name, out))[1])
    kept = c_cache.generated_c("Vehicle")
    assert c_cache.generated_c("Vehicle") == kept and calls == ["Vehicle"]
    real("Vehicle", tmp_path / "direct")
    names = sorted(p.name for p in (tmp_path / "direct").iterdir())
    assert names == sorted(p.name for p in kept.iterdir()) and "Vehicle_model.c" in names
    assert all(filecmp.cmp(kept / n, tmp_path / "direct" / n, shallow=False) for n in names)
    monkeypatch.setattr(c_cache, "sources_digest", lambda: "other sources")
    monkeypatch.setattr(generator, "generate", lambda name, out: (calls.append(name), _fake(name, out)))
    other = c_cache.generated_c("Vehicle")
    assert other != kept and calls == ["Vehicle", "Vehicle"] and (other / "Vehicle_model.c").read_text() == "/* */"


def _fake(name, out):
    Path(out).mkdir(parents=True)
    (Path(out) / f"{name}_model.c").write_text("/* */")


def test_a_generator_that_fails_keeps_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv(c_cache.CACHE_ENV, str(tmp_path / "cache"))

    def half(name, out):
        Path(out).mkdir(parents=True)
        (Path(out) / f"{name}_model.c").write_text("/* half */")
        raise RuntimeError("the trace failed")
    monkeypatch.setattr(generator, "generate", half)
    with pytest.raises(RuntimeError, match="the trace failed"):
        c_cache.generated_c("Motor")
    assert [p.name for p in (tmp_path / "cache").iterdir()] == [".Motor.lock"]      # no entry, no half folder


def test_a_component_keeps_its_most_recently_used_entries_only(tmp_path, monkeypatch):
    monkeypatch.setenv(c_cache.CACHE_ENV, str(tmp_path / "cache"))
    calls = []
    monkeypatch.setattr(generator, "generate", lambda name, out: (calls.append(name), _fake(name, out)))
    made = []
    for i in range(c_cache.KEEP + 3):                       # the sources change KEEP + 3 times
        monkeypatch.setattr(c_cache, "sources_digest", lambda i=i: f"sources {i}")
        made.append(c_cache.generated_c("Motor"))
        os.utime(made[-1], (1000.0 + i, 1000.0 + i))        # used in this order, a second apart

    def entries():
        return sorted(p for p in (tmp_path / "cache").iterdir() if p.is_dir())
    assert entries() == sorted(made[-c_cache.KEEP:]) and len(calls) == c_cache.KEEP + 3
    monkeypatch.setattr(c_cache, "sources_digest", lambda i=c_cache.KEEP: f"sources {i}")
    assert c_cache.generated_c("Motor") == made[c_cache.KEEP] and len(calls) == c_cache.KEEP + 3   # found
    monkeypatch.setattr(c_cache, "sources_digest", lambda: "sources new")
    newest = c_cache.generated_c("Motor")
    assert entries() == sorted([newest, made[c_cache.KEEP], made[-1]])   # the new one, then the two used last
    assert all((p / "Motor_model.c").is_file() for p in entries())
    recent = time.time() - c_cache.MIN_AGE_S / 2                          # looked up by another process lately
    os.utime(made[-1], (recent, recent))
    monkeypatch.setattr(c_cache, "sources_digest", lambda: "sources newer")
    newer = c_cache.generated_c("Motor")
    assert entries() == sorted([newer, newest, made[c_cache.KEEP], made[-1]])   # beyond KEEP, but not old yet


def test_staged_folders_beyond_the_budget_go_least_recently_used_first_unless_in_use(tmp_path):
    src = tmp_path / "src"
    for i, name in enumerate(["old", "locked", "recent", "current"]):
        (src / name / "in").mkdir(parents=True)
        (src / name / "in" / "a.c").write_bytes(b"x" * 1000)
        (src / name / "used").touch()
        os.utime(src / name / "used", (1000.0 + i, 1000.0 + i))
    (src / "old" / "used").unlink()                           # never marked (an older layout): first to go
    with exclusive_lock(src / ".locks" / "locked.lock"):
        held = subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; "
                               "from fmu.standalone.zig_cache import prune; "
                               "print(sorted(p.name for p in prune(Path(sys.argv[1]), Path(sys.argv[1]) / 'current', "
                               "max_bytes=1500)))", str(src)], capture_output=True, text=True, check=True)
    assert held.stdout.split() == ["['old',", "'recent']"]   # 'locked' is held by this process: skipped
    assert sorted(p.name for p in src.iterdir()) == [".locks", "current", "locked"]
    assert zig_cache.prune(src, src / "current", max_bytes=1500) == [src / "locked"]   # free now: removed
    assert zig_cache.prune(src, src / "current", max_bytes=0) == []                     # the one in use stays
