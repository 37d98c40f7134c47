"""The modules of ``fmu/`` on their own (issue 15 items 2 and 5): the value cache's side of the
memory it shares with the C front end, read and written as ``struct Shared`` of
``fmu/shim/value_cache.h`` lays it out; the front end compiled into a folder the caller owns
(no process-wide cache, nothing left in the temporary folder)."""
from __future__ import annotations

import ctypes
import math
import os
import re
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fmu import shim
from fmu.value_cache import NO_CACHE, FrontEndCache

ROOT = Path(__file__).resolve().parents[2]


def _shared_fields() -> list[str]:
    """The int32 fields of ``struct Shared`` in fmu/shim/value_cache.h, in order (before the doubles)."""
    text = (ROOT / "fmu" / "shim" / "value_cache.h").read_text()
    body = re.search(r"typedef struct \{(.*?)\} Shared;", text, re.S).group(1)
    return re.findall(r"int32_t (\w+);", body)


def test_the_cache_layout_is_that_of_the_c_front_end():
    assert _shared_fields() == ["abi", "pending", "pushed", "outputs_fresh"]


def _memory(n_values: int):
    """Zeroed memory as the front end allocates it: the four int32 flags, then the doubles."""
    return (ctypes.c_char * (16 + 8 * n_values))()


def _flags(memory) -> dict[str, int]:
    return dict(zip(_shared_fields(), struct.unpack_from("=4i", memory, 0), strict=True))


def test_push_writes_the_inputs_then_the_outputs_by_their_slots():
    memory = _memory(4)
    cache = FrontEndCache(ctypes.addressof(memory), input_slots=[2, 0], output_slots=[3, 1])
    signals = [10.0, 11.0, 12.0, 13.0]
    outputs = [20.0, 21.0, 22.0, 23.0]
    cache.push(signals, outputs)
    assert struct.unpack_from("=4d", memory, 16) == (12.0, 10.0, 23.0, 21.0)
    assert _flags(memory) == {"abi": 0, "pending": 0, "pushed": 1, "outputs_fresh": 1}


def test_push_without_outputs_writes_the_inputs_and_marks_the_outputs_stale():
    memory = _memory(3)
    cache = FrontEndCache(ctypes.addressof(memory), input_slots=[1], output_slots=[0, 2])
    cache.push([1.0, 2.0, 3.0], [7.0, 8.0, 9.0])
    cache.push([4.0, 5.0, 6.0], None)
    assert struct.unpack_from("=3d", memory, 16) == (5.0, 7.0, 9.0)
    assert _flags(memory)["outputs_fresh"] == 0 and _flags(memory)["pushed"] == 1


def test_pull_takes_the_inputs_the_front_end_stored_once():
    memory = _memory(3)
    cache = FrontEndCache(ctypes.addressof(memory), input_slots=[2, 0], output_slots=[1])
    signals = [1.0, 2.0, 3.0]
    assert cache.pull(signals) is False and signals == [1.0, 2.0, 3.0]
    struct.pack_into("=2d", memory, 16, -0.0, 40.0)      # what the front end's fmi2SetReal stores
    struct.pack_into("=i", memory, 4, 1)                  # pending
    assert cache.pull(signals) is True
    assert signals == [40.0, 2.0, 0.0] and math.copysign(1.0, signals[2]) == -1.0
    assert _flags(memory)["pending"] == 0
    assert cache.pull(signals) is False


def test_without_a_front_end_the_slave_gets_the_null_cache():
    assert FrontEndCache.attach(None, "Motor", [(1, 0)], [(2, 1)], {2: {1}}) is NO_CACHE
    assert FrontEndCache.attach("/nonexistent/resources", "Motor", [(1, 0)], [(2, 1)], {2: {1}}) is NO_CACHE
    signals = [1.0]
    assert NO_CACHE.pull(signals) is False and signals == [1.0]


@pytest.mark.skipif(sys.platform != "linux", reason="the C front end is built for Linux only")
def test_the_front_end_is_compiled_once_into_the_callers_folder(tmp_path):
    first = shim.compile_front_end(tmp_path)
    stamp = first.stat().st_mtime_ns
    again = shim.compile_front_end(tmp_path)
    assert again == first and first.parent == tmp_path and again.stat().st_mtime_ns == stamp
    assert [p.name for p in tmp_path.iterdir()] == [first.name]


@pytest.mark.skipif(sys.platform != "linux", reason="the C front end is built for Linux only")
def test_packing_leaves_nothing_in_the_temporary_folder(built_fmus, tmp_path):
    """shim.pack without a compiled front end compiles one for the call and removes it at once
    (not at the process's exit): the temporary folder is as empty after it as before."""
    fmu = tmp_path / "Motor.fmu"
    fmu.write_bytes(built_fmus["Motor"].read_bytes())
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    code = "import os, sys; from fmu import shim; shim.pack(sys.argv[1]); print(sorted(os.listdir(sys.argv[2])))"
    proc = subprocess.run([sys.executable, "-c", code, str(fmu), str(tmp)], capture_output=True, text=True,
                          env={**os.environ, "TMPDIR": str(tmp)}, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    with zipfile.ZipFile(fmu) as packed:
        assert packed.read("binaries/linux64/Motor.so") == shim.compile_front_end(tmp_path).read_bytes()
