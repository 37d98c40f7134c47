"""Build the hand-written C FMUs of tests/cfmus3_me/ into FMI 3.0 Model Exchange .fmu archives.

Each directory of tests/cfmus3_me/ (except ``common``) holds one FMU, ``<name>.c`` and its
``modelDescription.xml``; the sources include ``common/cfmu3_me.h`` (the FMI 3.0 ME scaffolding
with its state machine) and the FMI 3.0 headers that FMPy ships (``<fmpy>/c-code``). They are
compiled by :func:`cfmu_me_build.compile_fmu` into ``binaries/x86_64-linux/`` (FMI 3.0's platform
tuple), like the FMI 3.0 Co-Simulation ones of ``tests/cfmu3_build.py``.

The FMUs are the FMI 3.0 twins of the FMI 2.0 ME ones of ``tests/cfmus_me/`` (same models, same
start values: ``cfmu_me_build.bounce_times``, ``harmonic_exact`` and ``staircase_exact`` are their
known solutions; tests/cosim/test_cfmus3_me.py checks them in FMPy):

- ``bouncing_ball3``: states h, v (value references 1, 3; derivatives 2, 4), event indicator z = h
  (value reference 8; 1 at rest), g = 9.81 (5), e = 0.8 (6), v_min = 0.1 (7), bounces (Int32, 9),
  resting (Boolean, 10)
- ``harmonic3``: states x, v (1, 3; derivatives 2, 4), w = 2 (5), amplitude (6); needs
  fmi3CompletedIntegratorStep
- ``staircase3``: state x (1; derivative 2), y = k dy (3) raised at the time events t = k T
  (``nextEventTime``), T = 0.25 (4), dy = 1 (5), steps = k (Int32, 6)
- ``stair3_me``: state x = t (1; derivative 2), counter (Int32, 3) raised from 1 at t = 1, 2, ... s;
  the event that brings it to 10 (t = 9 s) asks to terminate

Use from a test module::

    from cfmu3_me_build import c_fmi3_me_fmus     # session-scoped fixture: {name: Path to .fmu}
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from session_builds import built_once

from cfmu_me_build import compile_fmu, sources
from fmu.cfmu import CFmuError

CFMU3_ME_DIR = Path(__file__).resolve().parent / "cfmus3_me"
#: the FMI 3.0 ME scaffolding header the sources include
FMI3_ME_HEADER = CFMU3_ME_DIR / "common" / "cfmu3_me.h"

_built: dict[str, Path] = {}


def build_fmu(name: str, out_dir: str | os.PathLike) -> Path:
    """Compile the C FMI 3.0 ME FMU ``name`` and zip it into <out_dir>/<name>.fmu."""
    try:
        from fmpy import platform_tuple     # FMI 3.0's name of this platform's binaries/ folder
        return compile_fmu(sources(CFMU3_ME_DIR)[name], Path(out_dir) / f"{name}.fmu", FMI3_ME_HEADER, platform_tuple)
    except CFmuError as exc:
        raise RuntimeError(f"building the C FMI 3.0 ME FMU {name} failed: {exc}") from exc


def build_all(out_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Build every C FMI 3.0 ME FMU once per process; returns {name: path of the .fmu}."""
    if not _built:
        out_dir = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="cfmus3-me-"))
        for name in sources(CFMU3_ME_DIR):
            _built[name] = build_fmu(name, out_dir)
    return dict(_built)


@pytest.fixture(scope="session")
def c_fmi3_me_fmus(tmp_path_factory) -> dict[str, Path]:
    """{name: Path to the compiled .fmu} for every FMU in tests/cfmus3_me/ (built once per session, for all the workers)."""
    return built_once("cfmus3_me", build_all, tmp_path_factory.getbasetemp() / "cfmus3_me")
