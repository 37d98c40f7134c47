"""Build the C test FMU of tests/cfmus_discard/: ``oscillator_discard``, the oscillator of
tests/cfmus/oscillator that returns fmi2Discard (without fmi2Terminated) for any step longer than
its parameter ``h_max`` [s], leaving its state unchanged (the variable-step master's tests of a
discarded step). Compiled by :func:`fmu.cfmu.compile_c_fmu` (warnings as errors) as
tests/cfmu_build.py compiles the others.
"""
from __future__ import annotations

import os
from pathlib import Path

from fmu.cfmu import CFmuError, compile_c_fmu

SOURCE = Path(__file__).resolve().parent / "cfmus_discard" / "oscillator_discard"


def build_discard_fmu(out_dir: str | os.PathLike) -> Path:
    """Compile oscillator_discard into <out_dir>/oscillator_discard.fmu."""
    try:
        return compile_c_fmu(SOURCE, Path(out_dir) / "oscillator_discard.fmu", strict=True)
    except CFmuError as exc:
        raise RuntimeError(f"building the C FMU oscillator_discard failed: {exc}") from exc
