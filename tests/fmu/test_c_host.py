"""Our FMUs in a plain C FMI 2.0 host (tests/c_host/host.c), without Python in the host.

The host is compiled here with the system C compiler and run as a subprocess with a plain
environment: HOME, LANG and PATH=os.defpath only (no LD_PRELOAD, LD_LIBRARY_PATH,
PYTHONPATH, PYTHONHOME or a Python on PATH). The FMU's C front end (fmu/shim.py) must
find and start Python by itself. Its outputs must equal FMPy's (in this process, where the
front end reuses the running interpreter) to 1e-12.
"""
from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from fmu import shim
from fmu.build import COMPONENTS

import fmu_me_runs as mr

me_fmus = mr.me_fmus                                 # the session fixture

HOST_SOURCE = Path(__file__).resolve().parents[1] / "c_host" / "host.c"
N_STEPS = 100
TOL = 1e-12
#: VmRSS growth allowed over cycles 10..100 of instantiate-free [kB]. Measured about 870 kB
#: (~10 kB a cycle, linear); all of it is pythonfmu 0.7's fmi2Instantiate, which executes the
#: model script anew for every instance (the same growth without the front end, or in FMPy)
RSS_BOUND_KB = 2048

pytestmark = pytest.mark.skipif(not os.uname().sysname == "Linux", reason="the C front end is Linux only")

#: input magnitudes by unit: realistic operating points, so every FMU runs through real dynamics
SCALE = {"rad/s": 300.0, "rad/s2": 20.0, "N.m": 80.0, "N.m/s": 500.0, "N": 2000.0, "Pa": 1.5e6,
         "m": 1e-3, "m/s": 1e-2, "1": 0.6}


def plain_env(**extra: str) -> dict[str, str]:
    env = {"HOME": os.environ.get("HOME", "/"), "LANG": "C.UTF-8", "PATH": os.defpath}
    env.update(extra)
    return env


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run([*shim.c_compiler(), "-std=gnu11", "-O2", "-Wall", "-o", str(out), str(HOST_SOURCE), "-ldl"],
                   check=True, capture_output=True, text=True)
    return out


class Extracted:
    def __init__(self, path: Path, tmp: Path):
        self.fmu = path
        self.dir = Path(extract(str(path), unzipdir=str(tmp / path.stem)))
        self.md = read_model_description(str(path))
        self.ident = self.md.coSimulation.modelIdentifier
        vars_ = self.md.modelVariables
        self.inputs = [v for v in vars_ if v.causality == "input"]
        self.outputs = [v.valueReference for v in vars_ if v.causality == "output"]
        self.step = float(self.md.defaultExperiment.stepSize)


@pytest.fixture(scope="session")
def fmus(built_fmus, tmp_path_factory) -> dict[str, Extracted]:
    tmp = tmp_path_factory.mktemp("c_host_fmus")
    return {name: Extracted(path, tmp) for name, path in built_fmus.items()}


def input_values(fmu: Extracted, t: float, gain: float = 1.0) -> list[tuple[int, float]]:
    """Smooth inputs about a per-unit operating point, inside the declared min/max."""
    values = []
    for i, v in enumerate(fmu.inputs):
        x = gain * SCALE.get(v.unit or "1", 1.0) * (0.6 + 0.3 * math.sin(2 * math.pi * 40.0 * t + i))
        if v.min is not None:
            x = max(x, float(v.min))
        if v.max is not None:
            x = min(x, float(v.max))
        values.append((v.valueReference, x))
    return values


def script(fmu: Extracted, slots=(0,), gains=(1.0,), n_steps=N_STEPS) -> str:
    lines = []
    for s in slots:
        lines += [f"inst {s} {fmu.ident}{s} 0", f"setup {s} 0", f"enter {s}"]
    out = " ".join(map(str, fmu.outputs))
    for s, g in zip(slots, gains):
        lines.append(f"set {s} " + " ".join(f"{vr} {x!r}" for vr, x in input_values(fmu, 0.0, g)))
        lines += [f"exit {s}", f"get {s} {out}"]
    for k in range(n_steps):
        t = k * fmu.step
        for s, g in zip(slots, gains):
            if k:
                lines.append(f"set {s} " + " ".join(f"{vr} {x!r}" for vr, x in input_values(fmu, t, g)))
            lines += [f"step {s} {t!r} {fmu.step!r}", f"get {s} {out}"]
    lines += [f"free {s}" for s in slots]
    return "\n".join(lines) + "\n"


def run_host(host: Path, fmu: Extracted, text: str, env: dict | None = None, fmu_dir: Path | None = None):
    proc = subprocess.run([str(host), str(fmu_dir or fmu.dir), fmu.ident, fmu.md.guid], input=text,
                          capture_output=True, text=True, env=env or plain_env(), timeout=120)
    assert proc.returncode == 0, f"C host exited with {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout.splitlines()


def rows_of(lines: list[str], slot: int = 0) -> list[list[float]]:
    return [[float(x) for x in line.split()[2:]] for line in lines if line.startswith(f"get {slot} ")]


def fmpy_rows(fmu: Extracted, gain: float = 1.0, n_steps=N_STEPS) -> list[list[float]]:
    slave = FMU2Slave(guid=fmu.md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=fmu.ident,
                      instanceName=f"{fmu.ident}_fmpy")
    slave.instantiate(loggingOn=False)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        vrs, xs = zip(*input_values(fmu, 0.0, gain))
        slave.setReal(list(vrs), list(xs))
        slave.exitInitializationMode()
        rows = [slave.getReal(fmu.outputs)]
        for k in range(n_steps):
            t = k * fmu.step
            if k:
                vrs, xs = zip(*input_values(fmu, t, gain))
                slave.setReal(list(vrs), list(xs))
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=fmu.step)
            rows.append(slave.getReal(fmu.outputs))
        slave.terminate()
    finally:
        slave.freeInstance()
    return rows


def max_difference(a: list[list[float]], b: list[list[float]]) -> float:
    assert len(a) == len(b) and all(len(x) == len(y) for x, y in zip(a, b))
    worst = 0.0
    for x, y in zip(a, b):
        for u, v in zip(x, y):
            assert math.isfinite(u) and math.isfinite(v)
            worst = max(worst, abs(u - v) / max(1.0, abs(v)))
    return worst


_fmpy_cache: dict[tuple, list] = {}


def fmpy_reference(fmu: Extracted, gain: float = 1.0):
    key = (fmu.ident, gain)
    if key not in _fmpy_cache:
        _fmpy_cache[key] = fmpy_rows(fmu, gain)
    return _fmpy_cache[key]


# ----------------------------------------------------------------------------- layout
def test_front_end_is_packed_with_the_build_record(built_fmus):
    import zipfile
    for name, path in built_fmus.items():
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            assert f"binaries/linux64/{name}.so" in names and f"binaries/linux64/{name}_pythonfmu.so" in names
            record = dict(line.split("=", 1) for line in z.read("resources/python_env.txt").decode().splitlines()
                          if "=" in line and not line.startswith("#"))
            front = z.read(f"binaries/linux64/{name}.so")
        assert record["version"] == "3.%d" % sys.version_info.minor
        assert record["home"].split(":")[0] == sys.base_prefix
        assert record["require"] == "numpy,scipy" and record["sitedir"]
        assert b"_Py_NoneStruct" not in front and b"PyGILState_Ensure" not in front
        assert validate_fmu(str(path)) == [], name


# ----------------------------------------------------------------------------- C host vs FMPy
@pytest.mark.parametrize("name", list(COMPONENTS))
def test_c_host_matches_fmpy(name, fmus, c_host):
    fmu = fmus[name]
    lines = run_host(c_host, fmu, script(fmu))
    assert lines[0] == "inst 0 ok", lines[:5]
    assert not [line for line in lines if line.startswith(("status", "log"))], lines[:20]
    c_rows = rows_of(lines)
    assert len(c_rows) == N_STEPS + 1
    worst = max_difference(c_rows, fmpy_reference(fmu))
    print(f"{name}: max |C host - FMPy| / max(1, |FMPy|) = {worst:.3g}")
    assert worst <= TOL


def test_fmpy_reuses_its_own_interpreter(fmus):
    """In a Python host the front end starts no second Python."""
    fmu = fmus["Vehicle"]
    slave = FMU2Slave(guid=fmu.md.guid, unzipDirectory=str(fmu.dir), modelIdentifier=fmu.ident,
                      instanceName="reuse")
    slave.instantiate(loggingOn=False)
    try:  # while FMPy holds the library, CDLL of the same file is the same loaded object
        front = ctypes.CDLL(str(fmu.dir / "binaries" / "linux64" / f"{fmu.ident}.so"))
        front.fmuFrontEndInfo.restype = ctypes.c_char_p
        info = front.fmuFrontEndInfo().decode()
    finally:
        slave.freeInstance()
    assert info.startswith("reusing the running Python"), info
    mapped = {line.split()[-1] for line in open("/proc/self/maps") if "libpython" in line}
    assert len(mapped) <= 1, mapped


# ----------------------------------------------------------------------------- instances
def test_two_instances_in_one_process(fmus, c_host):
    """Two instances of one FMU, stepped interleaved with different inputs, are independent."""
    fmu = fmus["HydraulicUnit"]
    lines = run_host(c_host, fmu, script(fmu, slots=(0, 1), gains=(1.0, 0.5)))
    assert lines[:2] == ["inst 0 ok", "inst 1 ok"]
    assert not [line for line in lines if line.startswith(("status", "log"))], lines[:20]
    assert max_difference(rows_of(lines, 0), fmpy_reference(fmu, 1.0)) <= TOL
    assert max_difference(rows_of(lines, 1), fmpy_reference(fmu, 0.5)) <= TOL
    assert rows_of(lines, 0)[-1] != rows_of(lines, 1)[-1]


def test_instantiate_free_cycles_do_not_leak(fmus, c_host):
    fmu = fmus["Vehicle"]
    out = " ".join(map(str, fmu.outputs))
    vrs = " ".join(f"{vr} {x!r}" for vr, x in input_values(fmu, 0.0))
    lines = []
    for cycle in range(1, 101):
        lines += [f"inst 0 v{cycle} 0", "setup 0 0", "enter 0", f"set 0 {vrs}", "exit 0",
                  f"step 0 0.0 {fmu.step!r}", f"get 0 {out}", "term 0", "free 0"]
        if cycle in (1, 10, 100):
            lines.append("rss")
    result = run_host(c_host, fmu, "\n".join(lines) + "\n")
    assert result.count("inst 0 ok") == 100
    assert not [line for line in result if line.startswith(("status", "log"))], result[:20]
    rows = rows_of(result)
    assert all(r == rows[0] for r in rows)
    rss = [int(line.split()[1]) for line in result if line.startswith("rss ")]
    print(f"VmRSS after 1, 10, 100 cycles: {rss} kB; growth 10->100: {rss[2] - rss[1]} kB")
    assert rss[2] - rss[1] <= RSS_BOUND_KB


# ----------------------------------------------------------------------------- errors
def test_refusals_are_reported_as_fmi2_error_with_a_message(fmus, c_host):
    """Out-of-range parameter at fmi2SetReal and a NaN input at fmi2DoStep: fmi2Error (3)
    and a logged message, also with logging off (loggingOn = 0)."""
    fmu = fmus["Vehicle"]
    param = next(v for v in fmu.md.modelVariables if v.causality == "parameter" and v.max is not None)
    inp = fmu.inputs[0].valueReference
    text = "\n".join([
        "inst 0 v 0", "setup 0 0", "enter 0",
        f"set 0 {param.valueReference} {float(param.max) * 10 + 1!r}",
        "exit 0", f"set 0 {inp} nan", f"step 0 0.0 {fmu.step!r}", "free 0"]) + "\n"
    lines = run_host(c_host, fmu, text)
    assert "status set 0 3" in lines and "status step 0 3" in lines, lines
    logs = [line for line in lines if line.startswith("log v 3 ")]
    assert any(param.name in line for line in logs) and any("not finite" in line for line in logs), logs
    assert not [line for line in lines if "wrong componentEnvironment" in line]


def test_no_python_fails_instantiate_with_what_was_searched(fmus, c_host):
    fmu = fmus["Motor"]
    missing = "/nonexistent/libpython3.11.so.1.0"
    lines = run_host(c_host, fmu, "inst 0 m 0\n", env=plain_env(FMU_LIBPYTHON=missing))
    assert "inst 0 null" in lines
    message = next(line for line in lines if line.startswith("log m 3 "))
    assert "no usable Python" in message and missing in message and "FMU_LIBPYTHON" in message


def test_fallback_search_when_the_recorded_python_is_gone(fmus, c_host, tmp_path):
    """The recorded libpython moved away: the front end finds libpython3.X.so.1.0 through the
    dynamic loader (here Debian's libpython3.11, home /usr) or fails with the list searched."""
    fmu = fmus["Motor"]
    copy = tmp_path / "Motor"
    shutil.copytree(fmu.dir, copy)
    record = copy / "resources" / "python_env.txt"
    text = "".join(("libpython=/moved/away/libpython.so.1.0\n" if line.startswith("libpython=") else line)
                   for line in record.read_text().splitlines(keepends=True))
    record.write_text(text)
    lines = run_host(c_host, fmu, script(fmu, n_steps=3).replace("inst 0 Motor0 0", "inst 0 m 1"), fmu_dir=copy)
    import ctypes.util
    if ctypes.util.find_library("python3.%d" % sys.version_info.minor) is None:
        assert "inst 0 null" in lines and any("/moved/away/libpython.so.1.0" in line for line in lines)
        return
    assert "inst 0 ok" in lines, lines[:5]
    assert any("FMU front end: initialized Python" in line for line in lines), lines[:3]
    assert max_difference(rows_of(lines), fmpy_rows(fmu, n_steps=3)) <= TOL


# ----------------------------------------------------------------------------- Model Exchange
def test_c_host_runs_a_model_exchange_fmu_like_fmpy(me_fmus, c_host, tmp_path):
    """The Model Exchange Vehicle in the C host: an out-of-order call refused with a message,
    the initialization and event iteration, then at prescribed times and states the
    derivatives and outputs, equal to FMPy's for the same calls (to 1e-12)."""
    path = me_fmus["Vehicle"]
    unzipped = Path(extract(str(path), unzipdir=str(tmp_path / "vehicle_me")))
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    points = [(0.01 * k, [94.0 + 3.0 * k, 2.0 * k]) for k in range(1, 11)]
    lines = ["mein 0 vehicle_me 0", "der 0 2", "setup 0 0", "enter 0", f"set 0 {vr['driveshaft_torque']} 400.0",
             "exit 0", "nds 0", "cont 0", "xget 0 2"]
    for t, x in points:
        lines += [f"time 0 {t!r}", "states 0 " + " ".join(map(repr, x)), "der 0 2",
                  "get 0 " + " ".join(map(str, outputs)), "cis 0"]
    lines += ["event 0", "nds 0", "free 0"]
    proc = subprocess.run([str(c_host), str(unzipped), md.modelExchange.modelIdentifier, md.guid],
                          input="\n".join(lines) + "\n", capture_output=True, text=True, env=plain_env(), timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout.splitlines()
    assert out[0] == "inst 0 ok"
    assert any(line.startswith("log vehicle_me 3 logStatusError") and "fmi2GetDerivatives refused" in line
               for line in out), out[:6]
    assert [line for line in out if line.startswith("status")] == ["status der 0 3"]
    assert [line for line in out if line.startswith("cis")] == ["cis 0 0 0"] * len(points)
    assert [line.split()[2:6] for line in out if line.startswith("nds")] == [["0", "0", "0", "0"]] * 2

    with mr.MeInstance(path, "fmpy_me") as inst:
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set({"driveshaft_torque": 400.0})
        inst.fmu.exitInitializationMode()
        inst.fmu.newDiscreteStates()
        inst.fmu.enterContinuousTimeMode()
        expected = {"xget": [inst.states()], "der": [], "get": []}
        for t, x in points:
            inst.fmu.setTime(t)
            inst.set_states(x)
            expected["der"].append(inst.derivatives())
            expected["get"].append(inst.fmu.getReal(outputs))
            inst.fmu.completedIntegratorStep()
    for kind, rows in expected.items():
        got = [[float(v) for v in line.split()[2:]] for line in out if line.startswith(f"{kind} 0 ")]
        if kind == "der":
            assert all(math.isnan(v) for v in got.pop(0))      # the refused call
        assert max_difference(got, rows) <= TOL, kind
