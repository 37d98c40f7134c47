"""Build the hand-written C FMUs of tests/cfmus_me/ into FMI 2.0 Model Exchange .fmu archives.

Each directory of tests/cfmus_me/ (except ``common``) holds one FMU, ``<name>.c`` and its
``modelDescription.xml``; the sources include ``common/cfmu_me.h`` (the ME scaffolding with the
FMI 2.0 ME state machine) and the FMI headers that FMPy ships (``<fmpy>/c-code``). They are
compiled with warnings as errors by :func:`compile_fmu`, which ``tests/cfmu3_build.py`` uses too.

The FMUs and their known solutions (the tests in tests/cosim/test_cfmus_me.py check them against
FMPy's own ME simulation):

- ``bouncing_ball``: a state event (h = 0); bounce k at T_1 = sqrt(2 h0/g),
  T_{k+1} = T_k + 2 e^k sqrt(2 g h0)/g
- ``staircase``: time events (``nextEventTime``) at t = k T, y = k dy, x = integral of y
- ``harmonic``: x'' = -w^2 x, x = x0 cos(w t) + v0/w sin(w t)
- ``feedthrough``: y = k u (direct feedthrough), x' = u
- ``stair_me``: time events at t = 1, 2, ... s raise counter from 1; the event that brings it
  to 10 (t = 9 s) asks to terminate (as the Reference FMUs' Stair); x' = 1

Use from a test module::

    from cfmu_me_build import c_me_fmus     # session-scoped fixture: {name: Path to .fmu}
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from session_builds import built_once

from fmu.cfmu import CFmuError, compile_c_fmu, platform_dir

CFMU_ME_DIR = Path(__file__).resolve().parent / "cfmus_me"
#: the ME scaffolding header the sources include
ME_HEADER = CFMU_ME_DIR / "common" / "cfmu_me.h"

_built: dict[str, Path] = {}


def compile_fmu(src_dir: str | os.PathLike, out: str | os.PathLike, header: Path, binaries: str) -> Path:
    """Compile ``src_dir/<name>.c`` with ``header`` into ``out`` (:func:`fmu.cfmu.compile_c_fmu`):
    the library in ``binaries/<binaries>/``, warnings as errors, -O0, because these FMUs are tiny
    and -O2 takes about three times as long to build (0.35 s against 1.2 s for gain3)."""
    return compile_c_fmu(src_dir, out, strict=True, header=header, binaries=binaries, optimize="-O0")


def sources(root: Path = CFMU_ME_DIR) -> dict[str, Path]:
    """{name: source folder} of the C FMUs in ``root`` (every folder but ``common``)."""
    return dict(sorted((p.name, p) for p in root.iterdir()
                       if p.is_dir() and p.name != "common" and (p / "modelDescription.xml").is_file()))


def build_fmu(name: str, out_dir: str | os.PathLike) -> Path:
    """Compile the C ME FMU ``name`` and zip it into <out_dir>/<name>.fmu."""
    try:
        return compile_fmu(sources()[name], Path(out_dir) / f"{name}.fmu", ME_HEADER, platform_dir()[0])
    except CFmuError as exc:
        raise RuntimeError(f"building the C ME FMU {name} failed: {exc}") from exc


def build_all(out_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Build every C ME FMU once per process; returns {name: path of the .fmu}."""
    if not _built:
        out_dir = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="cfmus-me-"))
        for name in sources():
            _built[name] = build_fmu(name, out_dir)
    return dict(_built)


@pytest.fixture(scope="session")
def c_me_fmus(tmp_path_factory) -> dict[str, Path]:
    """{name: Path to the compiled .fmu} for every FMU in tests/cfmus_me/ (built once per session, for all the workers)."""
    return built_once("cfmus_me", build_all, tmp_path_factory.getbasetemp() / "cfmus_me")


# ---- the known solutions (defaults = the FMUs' start values) ---------------------------------------------

def bounce_times(n: int, h0: float = 1.0, g: float = 9.81, e: float = 0.8):
    """The first ``n`` bounce times [s] of ``bouncing_ball`` dropped from rest at height h0 [m]."""
    import numpy as np
    v1 = np.sqrt(2.0 * g * h0)
    flights = [np.sqrt(2.0 * h0 / g)] + [2.0 * e**k * v1 / g for k in range(1, n)]
    return np.cumsum(flights)


def bouncing_ball_exact(t, n: int = 10, h0: float = 1.0, g: float = 9.81, e: float = 0.8):
    """(h [m], v [m/s]) of ``bouncing_ball`` at the times ``t`` [s] up to its ``n``-th bounce
    after the last one (the value after the bounce at a bounce time)."""
    import numpy as np
    t = np.asarray(t, dtype=float)
    starts = np.concatenate([[0.0], bounce_times(n, h0, g, e)])
    k = np.searchsorted(starts, t, side="right") - 1
    v_start = np.where(k == 0, 0.0, e**k * np.sqrt(2.0 * g * h0))
    h_start = np.where(k == 0, h0, 0.0)
    s = t - starts[k]
    return h_start + v_start * s - 0.5 * g * s * s, v_start - g * s


def staircase_exact(t, period: float = 0.25, dy: float = 1.0):
    """(y, x [s]) of ``staircase`` at the times ``t`` [s] (the value after the step at a step time)."""
    import numpy as np
    t = np.asarray(t, dtype=float)
    k = np.floor(t / period + 1e-9)
    return k * dy, dy * (period * k * (k - 1) / 2 + k * (t - k * period))


def harmonic_exact(t, w: float = 2.0, x0: float = 1.0, v0: float = 0.0):
    """(x [m], v [m/s], amplitude [m]) of ``harmonic`` at the times ``t`` [s]."""
    import numpy as np
    t = np.asarray(t, dtype=float)
    x = x0 * np.cos(w * t) + v0 / w * np.sin(w * t)
    v = -x0 * w * np.sin(w * t) + v0 * np.cos(w * t)
    return x, v, np.full_like(t, np.hypot(x0, v0 / w))


# ---- FMPy's own ME simulation as the reference ------------------------------------------------------------

def fmpy_me(fmu: str | os.PathLike, rtol: float, **kwargs):
    """FMPy's ME simulation of ``fmu`` (CVODE BDF, atol = rtol x nominal, events recorded twice:
    before and after); ``kwargs`` go to :func:`fmpy.simulate_fmu`."""
    import fmpy
    return fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                             relative_tolerance=rtol, record_events=True, **kwargs)


def event_times(result):
    """The times [s] of the events of a result recorded with events (samples of equal time)."""
    import numpy as np
    t = result["time"]
    return t[1:][np.diff(t) == 0.0]


def close(a, b, nominal: float = 1.0, rel: float = 1e-6) -> bool:
    """|a - b| <= rel max(|b|, nominal) at every sample (the ME issue's acceptance measure)."""
    import numpy as np
    a, b = np.asarray(a), np.asarray(b)
    return bool(np.all(np.abs(a - b) <= rel * np.maximum(np.abs(b), nominal)))


def away_from_events(t, events, margin: float = 1e-6):
    """Mask of the samples ``t`` [s] more than ``margin`` [s] from every event time."""
    import numpy as np
    t = np.asarray(t, dtype=float)
    if len(events) == 0:
        return np.ones(t.shape, dtype=bool)
    return np.min(np.abs(t[:, None] - np.asarray(events)[None, :]), axis=1) > margin


# ---- the hostile ME FMU (tests/cfmus_me_hostile/hostile_me, tests/cosim/test_me_faults.py) -------------------

#: the hostile ME FMU's folder; its faults are selected by the parameter ``mode`` (see hostile_me.c)
HOSTILE_ME_DIR = Path(__file__).resolve().parent / "cfmus_me_hostile" / "hostile_me"
#: the variants built besides it: name -> the nominal of its state x (GetNominalsOfContinuousStates)
HOSTILE_ME_NOMINALS = {"hostile_me_negative_nominal": "-1.0", "hostile_me_zero_nominal": "0.0"}


@pytest.fixture(scope="session")
def hostile_me_fmus(tmp_path_factory) -> dict[str, Path]:
    """{name: Path}: ``hostile_me`` and its variants of :data:`HOSTILE_ME_NOMINALS` (a copy of the
    source with ``HOSTILE_NOMINAL`` defined first; same model identifier and guid), built once per
    session for all the workers."""
    def build(out: Path) -> dict[str, Path]:
        binaries = platform_dir()[0]
        fmus = {"hostile_me": compile_fmu(HOSTILE_ME_DIR, out / "hostile_me.fmu", ME_HEADER, binaries)}
        for name, nominal in HOSTILE_ME_NOMINALS.items():
            src = out / name / "hostile_me"
            src.mkdir(parents=True)
            code = (HOSTILE_ME_DIR / "hostile_me.c").read_text()
            (src / "hostile_me.c").write_text(f"#define HOSTILE_NOMINAL {nominal}\n{code}")
            (src / "modelDescription.xml").write_text((HOSTILE_ME_DIR / "modelDescription.xml").read_text())
            fmus[name] = compile_fmu(src, out / f"{name}.fmu", ME_HEADER, binaries)
        return fmus
    return built_once("cfmus_me_hostile", build, tmp_path_factory.mktemp("cfmus_me_hostile"))
