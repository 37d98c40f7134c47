"""Build the hand-written C FMUs of tests/cfmus/ into FMI 2.0 Co-Simulation .fmu archives.

Each directory of tests/cfmus/ (except ``common``) holds one FMU: ``<name>.c`` and its
``modelDescription.xml``; the vendor FMUs of fmu/vendor/ (``vehicle_kmh``, which
fmu.build also builds for the ``downshift-native-vehicle`` system) are built with them.
They are compiled by :func:`fmu.cfmu.compile_c_fmu` (warnings as errors) against the FMI
2.0 headers that FMPy ships (``<fmpy>/c-code``) and ``fmu/vendor/cfmu.h``.

Use from a test module::

    from cfmu_build import c_fmus          # session-scoped fixture: {name: Path to .fmu}

    def test_something(c_fmus):
        fmu = c_fmus["integrator"]

The FMUs are compiled once per test session (the fixture may be imported into many modules;
the build itself is cached in this module).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from session_builds import built_once

from fmu.build import VENDOR_FMUS
from fmu.cfmu import COMMON_HEADER, CFmuError, compile_c_fmu, fmi_headers

CFMU_DIR = Path(__file__).resolve().parent / "cfmus"
FMI_HEADERS = fmi_headers()
#: the folder of cfmu.h (the scaffolding the C FMUs include)
COMMON = COMMON_HEADER.parent

_built: dict[str, Path] = {}


def sources() -> dict[str, Path]:
    """{name: source folder} of the C FMUs: tests/cfmus/* and the vendor FMUs."""
    found = {p.name: p for p in CFMU_DIR.iterdir()
             if p.is_dir() and p.name != "common" and (p / "modelDescription.xml").is_file()}
    return dict(sorted({**found, **VENDOR_FMUS}.items()))


def names() -> list[str]:
    """The C FMUs the tests use."""
    return list(sources())


def build_fmu(name: str, out_dir: str | os.PathLike) -> Path:
    """Compile the C FMU ``name`` and zip it into <out_dir>/<name>.fmu."""
    try:
        return compile_c_fmu(sources()[name], Path(out_dir) / f"{name}.fmu", strict=True)
    except CFmuError as exc:
        raise RuntimeError(f"building the C FMU {name} failed: {exc}") from exc


def build_all(out_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Build every C FMU once per process; returns {name: path of the .fmu}."""
    if _built:
        return dict(_built)
    if shutil.which("gcc") is None:
        raise RuntimeError("gcc is needed to build the C test FMUs")
    if out_dir is None:
        out_dir = tempfile.mkdtemp(prefix="cfmus-")
    for name in names():
        _built[name] = build_fmu(name, out_dir)
    return dict(_built)


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory) -> dict[str, Path]:
    """{name: Path to the compiled .fmu} for every FMU in tests/cfmus/ (built once per session, for all the workers)."""
    if _built:
        return dict(_built)
    return built_once("cfmus", build_all, tmp_path_factory.getbasetemp() / "cfmus")


# ---- example systems of C FMUs (SystemStructure objects; write them with .write_ssd) ----------------------

def gain_loop_system(fmus: dict[str, Path]):
    """G1.u = G2.y + 1, G2.u = G1.y: an algebraic loop, y1 = k1 (k2 y1 + 1) = 4 for k1 = 2,
    k2 = 0.25 (the fixed-point iteration contracts by k1 k2 = 0.5 per sweep)."""
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name="loop", start_time=0.0, stop_time=0.003, base_step=1e-3)
    s.add_component("G1", fmus["gain"], parameters={"k": 2.0})
    s.add_component("G2", fmus["gain"], parameters={"k": 0.25})
    s.connect("G2.y", "G1.u", offset=1.0)
    s.connect("G1.y", "G2.u")
    return s


def chain_system(fmus: dict[str, Path], stop_time: float = 0.05, base_step: float = 1e-3):
    """Integrator A (x0 = 1, u = 1: x = 1 + t) -> Gain G (k = 3, every 2 base steps) -> Integrator B
    through a LinearTransformation (factor 2, offset 0.5), and B.x fed back into a second gain H."""
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name="chain", start_time=0.0, stop_time=stop_time, base_step=base_step)
    s.add_component("A", fmus["integrator"], parameters={"x0": 1.0})
    s.add_component("G", fmus["gain"], parameters={"k": 3.0}, step_size_hint=2 * base_step)
    s.add_component("B", fmus["integrator"])
    s.add_component("H", fmus["gain"], parameters={"k": -0.5})
    s.connect("A.x", "G.u")
    s.connect("G.y", "B.u", factor=2.0, offset=0.5)
    s.connect("B.x", "H.u")
    return s


def oscillator_system(fmus: dict[str, Path], base_step: float, stop_time: float = 4.0):
    """Two masses coupled by a spring, one FMU each (M1: m=1, k=1, x0=1; M2: m=1.5, k=2; kc=1)."""
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name="oscillator", start_time=0.0, stop_time=stop_time, base_step=base_step)
    s.add_component("M1", fmus["oscillator"], parameters={"m": 1.0, "k": 1.0, "kc": 1.0, "x0": 1.0})
    s.add_component("M2", fmus["oscillator"], parameters={"m": 1.5, "k": 2.0, "kc": 1.0})
    s.connect("M1.x", "M2.x_in")
    s.connect("M2.x", "M1.x_in")
    return s


def oscillator_exact(t, m1=1.0, k1=1.0, m2=1.5, k2=2.0, kc=1.0, x10=1.0):
    """Exact [x1, v1, x2, v2] of the coupled oscillator at the times ``t``, from rest at x1 = ``x10``,
    x2 = 0: its two modes (M x'' = -K x; y = M^(1/2) x has y'' = -S y, S = M^(-1/2) K M^(-1/2) symmetric,
    S = Q diag(w^2) Q^T, so y(t) = Q diag(cos w t) Q^T y(0)), evaluated for all the times at once. (One
    scipy.linalg.expm of the state matrix per time agrees to 1e-13 over 20 s but cost 0.1-0.5 ms per time,
    most of it waking OpenBLAS's threads, and the variable-step tests ask for thousands of times.)"""
    import numpy as np
    t = np.atleast_1d(np.asarray(t, dtype=float))
    root_m = np.sqrt([m1, m2])
    s = np.array([[k1 + kc, -kc], [-kc, k2 + kc]]) / np.outer(root_m, root_m)
    w2, q = np.linalg.eigh(s)
    w = np.sqrt(w2)
    c = q.T @ (root_m * np.array([x10, 0.0]))          # the modal amplitudes of y(0); y'(0) = 0
    wt = np.outer(t, w)
    x = (np.cos(wt) * c) @ q.T / root_m
    v = (-np.sin(wt) * (w * c)) @ q.T / root_m
    return np.column_stack([x[:, 0], v[:, 0], x[:, 1], v[:, 1]])


def vehicle_system(fmus: dict[str, Path], stop_time: float = 1.0, base_step: float = 1e-3,
                   controller_step: float | None = 1e-2):
    """The C vehicle (rpm, km/h outputs) under the SI speed controller Cruise (no transformations in
    the file: the master converts by the declared units)."""
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name="vehicle", start_time=0.0, stop_time=stop_time, base_step=base_step)
    s.add_component("Vehicle", fmus["vehicle_kmh"])
    s.add_component("Cruise", fmus["cruise"], step_size_hint=controller_step)
    s.connect("Vehicle.driveshaft_speed", "Cruise.shaft_speed")
    s.connect("Vehicle.vehicle_speed", "Cruise.vehicle_speed")
    s.connect("Cruise.torque", "Vehicle.driveshaft_torque")
    return s


# ---- libcosim (libcosimpy) as the reference master ---------------------------------------------------------

def libcosim_run(ssp: str | os.PathLike, base_step: float, n_steps: int, variables: list[str]):
    """Run an SSP folder in libcosim; returns ({"C.v": (times [s], values)}, ok, status).

    Samples are read with ``cosim_observer_slave_get_real_samples`` directly (libcosimpy's
    wrapper drops the last sample when step 0 is included).
    """
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy._internal import libcosimc, wrap_function

    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(base_step * 1e9))
    ex = CosimExecution.from_ssp_file(str(ssp), step_ns)
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = {}
    for name, idx in index.items():
        for v in ex.slave_variables(idx):
            refs[(name, v.name.decode())] = (idx, v.reference)
    for item in variables:
        comp, var = item.split(".", 1)
        idx, vr = refs[(comp, var)]
        obs.start_time_series(idx, vr, CosimVariableType.REAL)
    ok = ex.simulate_until(n_steps * step_ns)
    status = ex.status()
    get = wrap_function(libcosimc(), "cosim_observer_slave_get_real_samples",
                        argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                  POINTER(c_double), POINTER(c_int64), POINTER(c_int64)],
                        restype=c_int64)
    out = {}
    n = n_steps + 1
    for item in variables:
        comp, var = item.split(".", 1)
        idx, vr = refs[(comp, var)]
        values, steps, times = (c_double * n)(), (c_int64 * n)(), (c_int64 * n)()
        got = get(obs.ptr(), idx, vr, 0, n, values, steps, times)
        assert got >= 0, f"libcosim samples of {item}: error {got}"
        out[item] = ([times[i] * 1e-9 for i in range(got)], [values[i] for i in range(got)])
    return out, ok, status
