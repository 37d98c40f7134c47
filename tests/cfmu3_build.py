"""Build the hand-written C FMUs of tests/cfmus3/ into FMI 3.0 Co-Simulation .fmu archives.

Each directory of tests/cfmus3/ (except ``common``) holds one FMU, ``<name>.c`` and its
``modelDescription.xml``; the sources include ``common/cfmu3.h`` (the FMI 3.0 CS scaffolding with
its state machine) and the FMI 3.0 headers that FMPy ships (``<fmpy>/c-code``). They are compiled
by :func:`cfmu_me_build.compile_fmu` into ``binaries/x86_64-linux/`` (FMI 3.0's platform tuple).

The FMUs (tests/cosim/test_cfmus_fmi3.py checks them in FMPy):

- ``gain3``: y = k u (Float64, k = 2; u, y in m, y displayed in mm)
- ``arrays3``: the structural parameter n (UInt64, 3, at most 8) sizes u[n] (start 1 2 3),
  y[n] = scale u (scale = 2), table[2, n] = [u; y] (row major) and sum = sum(y)
- ``types3``: y_<type> = u_<type> for every FMI 3.0 type (value references 1..14 and 101..114)
- ``events3``: x += u h per step (u = 1); x >= threshold (0.5) at the end of a step asks for event
  handling (``eventHandlingNeeded``); the event does level += 1, x -= threshold
- ``stair3``: counter (Int32, 1 + the whole seconds); the step that brings it to 10 (ending at
  t = 9 s) returns terminateSimulation with lastSuccessfulTime = its end (the Reference FMUs' Stair)

Use from a test module::

    from cfmu3_build import c_fmi3_fmus     # session-scoped fixture: {name: Path to .fmu}
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from session_builds import built_once

from cfmu_me_build import compile_fmu, sources
from fmu.cfmu import CFmuError

CFMU3_DIR = Path(__file__).resolve().parent / "cfmus3"
#: the FMI 3.0 scaffolding header the sources include
FMI3_HEADER = CFMU3_DIR / "common" / "cfmu3.h"


def _platform_tuple() -> str:
    """The FMI 3.0 ``binaries/`` subfolder of this platform (e.g. ``x86_64-linux``)."""
    from fmpy import platform_tuple
    return platform_tuple


_built: dict[str, Path] = {}


def build_fmu(name: str, out_dir: str | os.PathLike) -> Path:
    """Compile the C FMI 3.0 FMU ``name`` and zip it into <out_dir>/<name>.fmu."""
    try:
        return compile_fmu(sources(CFMU3_DIR)[name], Path(out_dir) / f"{name}.fmu", FMI3_HEADER, _platform_tuple())
    except CFmuError as exc:
        raise RuntimeError(f"building the C FMI 3.0 FMU {name} failed: {exc}") from exc


def build_all(out_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Build every C FMI 3.0 FMU once per process; returns {name: path of the .fmu}."""
    if not _built:
        out_dir = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="cfmus3-"))
        for name in sources(CFMU3_DIR):
            _built[name] = build_fmu(name, out_dir)
    return dict(_built)


@pytest.fixture(scope="session")
def c_fmi3_fmus(tmp_path_factory) -> dict[str, Path]:
    """{name: Path to the compiled .fmu} for every FMU in tests/cfmus3/ (built once per session, for all the workers)."""
    return built_once("cfmus3", build_all, tmp_path_factory.getbasetemp() / "cfmus3")
