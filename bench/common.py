"""Shared helpers of the benchmarks: building the FMUs, timing, tables.

This machine is shared and noisy: every figure is the minimum over ``--repeat`` runs and
the tables print ratios of quantities measured in the same process, one after the other.
"""
from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))      # cfmu_build: the C test FMUs
BUILD = ROOT / "build" / "bench"


def c_gain() -> Path:
    """The C gain of tests/cfmus (y = k u), compiled into build/bench/."""
    import cfmu_build
    out = BUILD / "gain.fmu"
    if not out.is_file():
        cfmu_build.build_fmu("gain", BUILD)
    return out


def py_gain() -> Path:
    """bench/pygain/PyGain.py built with pythonfmu (and the C front end of fmu/shim.py)."""
    out = BUILD / "PyGain.fmu"
    src = Path(__file__).resolve().parent / "pygain" / "PyGain.py"
    if not out.is_file() or out.stat().st_mtime < src.stat().st_mtime:
        from pythonfmu import FmuBuilder
        from fmu import shim
        BUILD.mkdir(parents=True, exist_ok=True)
        path = FmuBuilder.build_FMU(src, dest=out)
        shim.pack(path)
    return out


def our_fmus() -> dict[str, Path]:
    """The five component FMUs (built into build/fmus/ when stale)."""
    from wetclutch.cosimulation import ensure_fmus
    return ensure_fmus(ROOT / "build" / "fmus", log=lambda m: print(m, file=sys.stderr))


def best_of(repeat: int, fn):
    """(minimum wall time, last result) of ``repeat`` calls of ``fn() -> (seconds, result)``."""
    best, res = float("inf"), None
    for _ in range(repeat):
        dt, res = fn()
        best = min(best, dt)
    return best, res


def machine() -> str:
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.node()}: {cpu}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
            f"load average {load:.2f}")


def table(headers: list[str], rows: list[list], title: str = "") -> str:
    cells = [[h for h in headers]] + [[c if isinstance(c, str) else f"{c:.3g}" if isinstance(c, float) else str(c)
                                       for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ([f"\n{title}"] if title else []) + [
        "| " + " | ".join(c.ljust(w) for c, w in zip(cells[0], widths)) + " |",
        "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    lines += ["| " + " | ".join(c.rjust(w) for c, w in zip(r, widths)) + " |" for r in cells[1:]]
    return "\n".join(lines)


def now() -> float:
    return time.perf_counter()
