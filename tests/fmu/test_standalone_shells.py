"""The FMI shells of the standalone FMUs (fmu/standalone/shell/) on the one-state test component
of tests/standalone_probe (hand-written C): dx/dt = rate u, y = gain x, z = gain u, so every
result has an analytic value (x(t) = x0 + rate u t with u held).

FMI 2.0 and 3.0, Co-Simulation and Model Exchange: fmpy validate and simulate, the FMU state
(get/set, serialize/deserialize, into another instance), the errors of the pythonfmu FMUs (an
out-of-range parameter, a NaN input, a fixed parameter while stepping, the solver tolerance), the
end of the run (fmi2Discard and fmi2Terminated), the range warning, no Python in the binary, a
plain C host under ``env -i`` and the source build of FMPy (``build_platform_binary``).
"""
from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

from fmu import shim

RATE, GAIN, X0 = 2.0, 3.0, 1.0
HOST_SOURCE = Path(__file__).resolve().parents[1] / "c_host" / "host.c"
HOST3_SOURCE = Path(__file__).resolve().parents[1] / "c_host_fmi3" / "host3.c"


@pytest.mark.parametrize("kind", ["cs2", "me2", "cs3", "me3"])
def test_validates_and_simulates_to_the_analytic_solution(standalone_probes, kind):
    path = str(standalone_probes[kind])
    assert validate_fmu(path) == []
    fmi_type = "ModelExchange" if kind.startswith("me") else "CoSimulation"
    result = fmpy.simulate_fmu(path, stop_time=0.5, output_interval=0.01, fmi_type=fmi_type, output=["y", "z"],
                               start_values={"u": 0.25})
    t = result["time"]
    np.testing.assert_allclose(result["y"], GAIN * (X0 + RATE * 0.25 * t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result["z"], GAIN * 0.25, rtol=0, atol=0)


class Probe:
    """One instance of a probe FMU in FMPy with its log messages ([(status, category, text)])."""

    def __init__(self, path: Path, tmp: Path, kind: str, name: str = "probe"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path), str(tmp / f"{kind}-{name}"))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        self.fmi3 = kind.endswith("3")
        ident = (self.md.coSimulation or self.md.modelExchange).modelIdentifier
        cs = kind.startswith("cs")
        if self.fmi3:
            token = self.md.instantiationToken
            self.fmu = (FMU3Slave if cs else FMU3Model)(guid=token, unzipDirectory=self.dir, modelIdentifier=ident,
                                                        instanceName=name)
            self.fmu.instantiate(logMessage=lambda env, status, category, message:
                                 self.messages.append((int(status), category.decode(), message.decode())))
        else:
            self.fmu = (FMU2Slave if cs else FMU2Model)(guid=self.md.guid, unzipDirectory=self.dir,
                                                        modelIdentifier=ident, instanceName=name)
            self._callbacks = fmi2CallbackFunctions()
            self._callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, inst, status, category, message:
                self.messages.append((int(status), category.decode(), message.decode())))
            self.fmu.instantiate(callbacks=self._callbacks)

    def set(self, **values):
        vrs, vals = [self.vr[k] for k in values], [float(v) for v in values.values()]
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vrs, vals)

    def get(self, *names):
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([self.vr[n] for n in names])

    def start(self, t0=0.0, tolerance=None):
        if self.fmi3:
            self.fmu.enterInitializationMode(tolerance=tolerance, startTime=t0)
        else:
            self.fmu.setupExperiment(tolerance=tolerance, startTime=t0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        return self.fmu.doStep(t, h)

    def texts(self, status_at_least=0):
        return [m for s, _, m in self.messages if s >= status_at_least]


@pytest.fixture
def probe(standalone_probes, tmp_path):
    made = []

    def make(kind, name="probe"):
        p = Probe(standalone_probes[kind], tmp_path, kind, name)
        made.append(p)
        return p

    yield make
    for p in made:
        p.fmu.freeInstance()


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_fmu_state_round_trip_serialized_and_into_another_instance(probe, kind):
    a = probe(kind, "a")
    a.set(u=0.5)
    a.start()
    h = 1e-3
    for k in range(100):
        a.step(k * h, h)
    state = a.fmu.getFMUState() if a.fmi3 else a.fmu.getFMUstate()
    serialize = a.fmu.serializeFMUState if a.fmi3 else a.fmu.serializeFMUstate
    blob = serialize(state)
    a.set(u=-1.0)
    for k in range(100, 150):
        a.step(k * h, h)
    after = a.get("y", "z")
    (a.fmu.setFMUState if a.fmi3 else a.fmu.setFMUstate)(state)
    assert a.get("u") == [0.5]
    assert math.isclose(a.get("y")[0], GAIN * (X0 + RATE * 0.5 * 0.1), rel_tol=1e-12)   # 100 rounded steps
    a.set(u=-1.0)
    for k in range(100, 150):
        a.step(k * h, h)
    assert a.get("y", "z") == after                      # bit for bit
    b = probe(kind, "b")                                  # a fresh instance takes the deserialized state
    deserialize = b.fmu.deserializeFMUState if b.fmi3 else b.fmu.deSerializeFMUstate
    restored = deserialize(blob)
    (b.fmu.setFMUState if b.fmi3 else b.fmu.setFMUstate)(restored)
    b.set(u=-1.0)
    for k in range(100, 150):
        b.step(k * h, h)
    assert b.get("y", "z") == after
    assert len(blob) > 12


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_fmu_state_refusals_name_the_call_and_keep_the_instance(probe, kind):
    """The FMU state code both shells share (shell_core.c): bytes that are not a state of this FMU
    (another magic, a state of another FMI version, a short buffer, an impossible instance state)
    are refused with fmiError naming the call, and the instance goes on."""
    a = probe(kind, "a")
    a.start()
    a.step(0.0, 1e-3)
    word = "FMUState" if a.fmi3 else "FMUstate"
    deserialize = a.fmu.deserializeFMUState if a.fmi3 else a.fmu.deSerializeFMUstate
    blob = (a.fmu.serializeFMUState if a.fmi3 else a.fmu.serializeFMUstate)(
        (a.fmu.getFMUState if a.fmi3 else a.fmu.getFMUstate)())
    other = (b"FMS1" if a.fmi3 else b"FMS3") + blob[4:]       # the other version's magic
    two_states = blob[:4] + (3).to_bytes(4, "little") + blob[8:]
    call = "fmi3DeserializeFMUState" if a.fmi3 else "fmi2DeSerializeFMUstate"
    for bad in (other, blob[:-1], two_states, b"\0" * len(blob)):
        a.messages.clear()
        with pytest.raises(FMICallException):
            deserialize(bad)
        assert a.texts(3) == [f"a: {call} refused: the bytes are not an FMU state serialized by this FMU"]
    a.messages.clear()
    foreign = (ctypes.c_double * 8)()                         # memory that is not a state
    with pytest.raises(FMICallException):
        (a.fmu.setFMUState if a.fmi3 else a.fmu.setFMUstate)(ctypes.c_void_p(ctypes.addressof(foreign)))
    assert a.texts(3) == [f"a: fmi{3 if a.fmi3 else 2}Set{word} refused: the {word} is not an FMU state of this FMU"]
    (a.fmu.setFMUState if a.fmi3 else a.fmu.setFMUstate)(deserialize(blob))    # a good one still works
    a.step(1e-3, 1e-3)
    assert math.isfinite(a.get("y")[0])


@pytest.mark.parametrize("kind", ["me2", "me3"])
def test_model_exchange_arrays_of_the_wrong_size_are_refused(probe, kind):
    p = probe(kind, "m")
    p.start()
    x = (ctypes.c_double * 4)()
    call = "fmi3GetContinuousStates" if p.fmi3 else "fmi2GetContinuousStates"
    for n, text in ((2, "2 values given, but the FMU has 1 continuous states"),
                    (1, "the array of 1 continuous states is NULL")):
        p.messages.clear()
        with pytest.raises(FMICallException):
            p.fmu.getContinuousStates(x if n == 2 else None, n)
        assert p.texts(3) == [f"m: {call} refused: {text}"]
    p.fmu.getContinuousStates(x, 1)
    assert x[0] == X0


@pytest.mark.parametrize("kind", ["cs2", "cs3", "me2", "me3"])
def test_out_of_range_parameter_is_refused_naming_it(probe, kind):
    p = probe(kind)
    with pytest.raises(FMICallException):
        p.set(rate=11.0)
    assert any("'rate'" in m and "11.0" in m for m in p.texts(3)), p.messages
    p.set(rate=4.0)                                      # the instance goes on
    p.start()
    assert p.get("rate") == [4.0]


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_nan_input_fails_the_step_naming_it(probe, kind):
    p = probe(kind)
    p.start()
    p.set(u=float("nan"))
    with pytest.raises(FMICallException):
        p.step(0.0, 1e-3)
    assert any("input(s) u not finite at t = 0 s" in m for m in p.texts(3)), p.messages


@pytest.mark.parametrize("kind", ["me2", "me3"])
def test_nan_input_fails_the_derivatives_naming_it(probe, kind):
    p = probe(kind)
    p.start()
    p.set(u=float("nan"))
    dx = (ctypes.c_double * 1)()
    with pytest.raises(FMICallException):
        p.fmu.getContinuousStateDerivatives(dx, 1) if p.fmi3 else p.fmu.getDerivatives(dx, 1)
    assert any("input(s) u not finite" in m for m in p.texts(3)), p.messages


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_fixed_parameter_while_stepping_and_tolerance_range(probe, kind):
    p = probe(kind)
    with pytest.raises(FMICallException):
        p.set(solver_relative_tolerance=1.0)
    assert any("solver_relative_tolerance = 1.0 is outside [1e-12, 0.01]" in m for m in p.texts(3)), p.messages
    p.start()
    with pytest.raises(FMICallException):
        p.set(gain=1.0)
    assert any("'gain'" in m for m in p.texts(3))
    p.set(rate=1.0)                                      # tunable: taken while stepping
    p.step(0.0, 0.1)
    assert math.isclose(p.get("y")[0], GAIN * (X0 + 1.0 * 0.5 * 0.1), rel_tol=1e-14)


def test_setup_experiment_tolerance_outside_its_range_is_a_warning(probe):
    p = probe("cs2")
    p.fmu.setDebugLogging(True, [])
    p.fmu.setupExperiment(tolerance=1.0, startTime=0.0)
    assert [m for s, _, m in p.messages if s == 1] == [
        "probe: fmi2SetupExperiment: tolerance 1.0 is outside [1e-12, 0.01]; the integrator uses 0.01"]
    p.fmu.enterInitializationMode()
    assert p.get("solver_relative_tolerance") == [0.01]  # the tolerance used, as the pythonfmu FMU answers


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_the_run_ends_where_the_model_says_so(probe, kind):
    p = probe(kind)
    p.fmu.setDebugLogging(True, [])
    p.set(t_stop=0.3)
    p.start()
    for k in range(3):
        p.step(0.1 * k, 0.1)
    with pytest.raises(FMICallException) as info:
        p.step(0.3, 0.1)
    assert info.value.status == 2                        # Discard: the step is not taken
    assert ("logTerminated", "probe: the model has finished at t = 0.3 s") in [(c, m) for _, c, m in p.messages]
    if not p.fmi3:
        assert p.fmu.getBooleanStatus(3) == 1            # fmi2Terminated
    assert math.isclose(p.get("y")[0], GAIN * (X0 + RATE * 0.5 * 0.3), rel_tol=1e-14)


@pytest.mark.parametrize("categories, shown", [(None, False), ([], True), (["logStatusWarning"], True),
                                               (["logEvents"], False), (["logEvents", "logAll"], True)])
@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_debug_logging_passes_the_categories_the_host_asked_for(standalone_probes, tmp_path, kind, categories,
                                                                shown):
    """fmu/shim/log_categories.h (the front ends' and the shells' one copy): the range warning
    (category logStatusWarning) reaches the host when logging is on for no category in particular,
    for its own or for logAll; not when logging is off or on for another; errors always do."""
    p = Probe(standalone_probes[kind], tmp_path, kind)
    if categories is not None:
        p.fmu.setDebugLogging(True, categories)
    p.start()
    p.set(u=5.0)                                         # z = 15 > 10
    p.step(0.0, 0.1)
    assert any("left its declared range" in m for s, _, m in p.messages if s == 1) == shown
    with pytest.raises(FMICallException):
        p.set(rate=11.0)                                 # an error is logged whatever the categories
    assert any("'rate'" in m for m in p.texts(3))
    p.fmu.freeInstance()


@pytest.mark.parametrize("kind", ["cs2", "cs3"])
def test_an_output_leaving_its_range_is_warned_once(standalone_probes, tmp_path, kind):
    p = Probe(standalone_probes[kind], tmp_path, kind)
    p.fmu.setDebugLogging(True, [])
    p.start()
    p.set(u=5.0)                                         # z = 15 > 10
    p.step(0.0, 0.1)
    p.step(0.1, 0.1)
    warnings = [m for s, _, m in p.messages if s == 1]
    assert len(warnings) == 1 and "output 'z' = 15 1 left its declared range [-10, 10] 1 at t = 0.1 s" in warnings[0]
    p.fmu.freeInstance()


@pytest.mark.parametrize("kind", ["cs2", "me2", "cs3", "me3"])
def test_no_python_in_the_binary(standalone_probes, tmp_path, kind):
    root = Path(extract(str(standalone_probes[kind]), str(tmp_path / kind)))
    (binary,) = (root / "binaries").glob("*/*.so")
    ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, timeout=30).stdout
    assert "python" not in ldd.lower()
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True, timeout=30)
    assert nm.returncode == 0
    assert not [s for s in nm.stdout.split() if s.startswith("Py")]


def test_plain_c_host_without_python(standalone_probes, tmp_path):
    """tests/c_host/host.c (dlopen, no Python) runs the FMI 2.0 CS probe under env -i."""
    host = tmp_path / "host"
    subprocess.run([*shim.c_compiler(), "-std=gnu11", "-O2", "-o", str(host), str(HOST_SOURCE), "-ldl"], check=True,
                   capture_output=True, text=True, timeout=120)
    path = standalone_probes["cs2"]
    root = extract(str(path), str(tmp_path / "fmu"))
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    script = "\n".join(["inst 0 probe 0", "setup 0 0", "enter 0", f"set 0 {vr['u']} 0.25", "exit 0",
                        *(f"step 0 {k * 0.01!r} 0.01" for k in range(10)), f"get 0 {vr['y']} {vr['z']}", "free 0"])
    proc = subprocess.run(["env", "-i", str(host), root, "Charge", md.guid], input=script + "\n", capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (line,) = [s for s in proc.stdout.splitlines() if s.startswith("get 0 ")]
    y, z = map(float, line.split()[2:])
    assert math.isclose(y, GAIN * (X0 + RATE * 0.25 * 0.1), rel_tol=1e-14) and z == GAIN * 0.25


@pytest.mark.parametrize("kind", ["cs2", "me2", "cs3", "me3"])
def test_fmpy_source_build_gives_the_shipped_results(standalone_probes, tmp_path, kind):
    """The FMU's sources/ built by FMPy (build_platform_binary: CMake and the host's compiler)
    into a binary of its own: the same results, bit for bit, as the shipped binary."""
    from fmpy.build import build_platform_binary
    path = standalone_probes[kind]
    fmi_type = "ModelExchange" if kind.startswith("me") else "CoSimulation"
    args = dict(stop_time=0.3, output_interval=0.01, fmi_type=fmi_type, output=["y", "z"], start_values={"u": 0.3})
    shipped = fmpy.simulate_fmu(str(path), **args)
    root = Path(extract(str(path), str(tmp_path / "unpacked")))
    for binary in (root / "binaries").glob("*/*"):
        binary.unlink()
    build = tmp_path / "cmake"
    build.mkdir()
    if shutil.which("cmake") is None:
        pytest.fail("cmake is not installed (pip install cmake: FMPy's source build needs it)")
    build_platform_binary(str(root), build_dir=str(build))
    assert list((root / "binaries").glob("*/*.so"))
    rebuilt = fmpy.simulate_fmu(str(root), **args)
    for name in ("y", "z"):
        assert np.array_equal(shipped[name], rebuilt[name])


def test_plain_fmi3_c_host_without_python(standalone_probes, tmp_path):
    """tests/c_host_fmi3/host3.c runs the FMI 3.0 CS probe under env -i, with an FMU state round trip."""
    host = tmp_path / "host3"
    subprocess.run([*shim.c_compiler(), "-std=gnu11", "-O2", "-o", str(host), str(HOST3_SOURCE), "-ldl"], check=True,
                   capture_output=True, text=True, timeout=120)
    path = standalone_probes["cs3"]
    root = extract(str(path), str(tmp_path / "fmu"))
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    steps = [f"step {k * 0.01!r} 0.01" for k in range(10)]
    script = "\n".join(["inst probe", "enter 0", f"set {vr['u']} 0.25", "exit", *steps[:5], "save", *steps[5:],
                        f"get {vr['y']} {vr['time']}", "restore", *steps[5:], f"get {vr['y']} {vr['time']}", "free"])
    proc = subprocess.run(["env", "-i", str(host), root, "Charge", md.instantiationToken], input=script + "\n",
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "status" not in proc.stdout, proc.stdout
    first, second = [s for s in proc.stdout.splitlines() if s.startswith("get ")]
    y, t = map(float, first.split()[1:])
    assert math.isclose(y, GAIN * (X0 + RATE * 0.25 * 0.1), rel_tol=1e-14) and math.isclose(t, 0.1, rel_tol=1e-14)
    assert second == first                                # after the restored state: the same, bit for bit


def test_libcosim_runs_it_as_fmpy_does(standalone_probes):
    import fmu_runs as fr
    n = 200
    inputs = {"u": 0.2 + 0.1 * np.sin(np.arange(n + 1) * 0.05)}
    ours = fr.run_libcosim(standalone_probes["cs2"], inputs, 1_000_000, n, ["y", "z"])
    fmpy_run = fr.run_fmpy(standalone_probes["cs2"], inputs, 1e-3, n, ["y", "z"], read="after_step",
                           time_points=fr.libcosim_time_points(1_000_000, n))
    for name in ("y", "z"):
        np.testing.assert_array_equal(ours.outputs[name], fmpy_run.outputs[name])


def test_a_component_that_does_not_fit_the_description_is_refused_at_the_build(tmp_path):
    """C whose output is named otherwise than the block's: the build says which variable, and no FMU is left."""
    from standalone_probe import C_SOURCES, Charge

    from fmu.build import BuildError
    from fmu.standalone.build import build_standalone
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "charge.c").write_text(C_SOURCES[0].read_text().replace('{"z", "y"}', '{"w", "y"}'))
    with pytest.raises(BuildError, match="variable 'z' is not among the outputs of the component Charge"):
        build_standalone(["Charge"], tmp_path / "out", generated={"Charge": broken}, slaves={"Charge": Charge})
    assert not list((tmp_path / "out").glob("*.fmu"))


def test_the_binaries_of_a_folder_are_checked_in_one_process_that_finds_the_one_that_does_not_fit(tmp_path):
    """check_binaries (the build's check of a whole folder, one child process): FMUs that fit pass, and
    one that does not is found wherever it is in the list, with the reason of check_binary."""
    from standalone_probe import C_SOURCES, Charge

    from fmu.build import BuildError
    from fmu.standalone.build import build_fmu, check_binaries
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "charge.c").write_text(C_SOURCES[0].read_text().replace('{"z", "y"}', '{"w", "y"}'))
    roots = {}
    for kind, folder in (("good", C_SOURCES[0].parent), ("bad", broken)):
        build_fmu(Charge, tmp_path / kind, component=folder, check=False)
        roots[kind] = (tmp_path / kind / "fmu", "Charge")
    check_binaries([roots["good"], roots["good"]])
    for order in (["good", "bad"], ["bad", "good"]):
        with pytest.raises(BuildError, match="the binary of Charge does not fit its modelDescription: .*variable 'z' "
                                             "is not among the outputs of the component Charge"):
            check_binaries([roots[k] for k in order])
