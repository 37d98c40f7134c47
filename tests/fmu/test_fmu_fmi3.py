"""The five components as FMI 3.0 Co-Simulation FMUs (fmu/fmi3/, issue 18 item 3).

* each passes FMPy's validation, with a complete modelDescription (the FMI 2.0 twin's units,
  ranges and output dependencies; continuous states with their derivatives; state get/set and
  serialization announced);
* run in FMPy (``FMU3Slave``) on the component-verification inputs of tests/fmu_runs.py
  (the recorded monolithic inputs, 0.1 ms steps, the FMI 2.0 protocol of ``run_fmpy``), each is
  **bit-identical** to its FMI 2.0 twin: every output at every step, and the serialized FMU
  states taken on the way; reading the states and derivatives on every step changes nothing;
* a get/set FMU state round trip (in memory and serialized into a fresh instance) repeats the
  run exactly; a refused value is logged naming the variable and not applied; calls the FMI 3.0
  state machine forbids are refused by the C front end;
* in a plain C host (tests/c_host_fmi3/host3.c, no Python in the host, no LD_PRELOAD) the front end
  starts Python itself, and the outputs are bit-identical to FMPy's; the start time reaches the
  model; a serialized state restores.
"""
from __future__ import annotations

import ctypes
import importlib
import math
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmi3_runs import STEP, Fmi3Instance, built, run_fmi3
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import fmu_runs as fr
from fmu.build import COMPONENTS


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory):
    """{name: path} of the five components built as FMI 3.0 FMUs (fmu.fmi3.build.ensure_built_fmi3)."""
    return built(tmp_path_factory)


def numbers(variable, attribute):
    """A numeric attribute of a model variable as a float (None when not given)."""
    value = getattr(variable, attribute)
    return None if value is None else float(value)


def state_variables(md) -> list[str]:
    """The continuous states and their derivatives of an FMI 3.0 modelDescription."""
    return [v.name for v in md.modelVariables if v.causality == "local"]


# ----------------------------------------------------------------------------- build
def test_build_fmi3_names_an_unknown_component_and_a_fresh_folder_is_kept(fmi3_fmus):
    from fmu.build import BuildError
    from fmu.fmi3.build import build_fmi3, ensure_built_fmi3
    folder = next(iter(fmi3_fmus.values())).parent
    with pytest.raises(BuildError, match="unknown component 'Clutch' for FMI 3.0"):
        build_fmi3("Clutch", folder)
    before = {name: path.stat().st_mtime_ns for name, path in fmi3_fmus.items()}
    assert ensure_built_fmi3(folder) == fmi3_fmus
    assert {name: path.stat().st_mtime_ns for name, path in fmi3_fmus.items()} == before


# ----------------------------------------------------------------------------- model description
@pytest.mark.parametrize("name", list(COMPONENTS))
def test_fmi3_fmu_validates_and_describes_the_fmi2_variables(name, fmi3_fmus, built_fmus):
    path = fmi3_fmus[name]
    assert validate_fmu(str(path)) == []
    md3, md2 = read_model_description(str(path)), read_model_description(str(built_fmus[name]))
    assert md3.fmiVersion == "3.0" and md3.coSimulation.modelIdentifier == name
    assert md3.coSimulation.canGetAndSetFMUstate and md3.coSimulation.canSerializeFMUstate
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    for n, v in v2.items():   # same value references, causalities, units, ranges, starts
        w = v3[n]
        assert (w.valueReference, w.causality, w.variability, w.type) == (v.valueReference, v.causality,
                                                                           v.variability, "Float64"), n
        assert w.unit == v.unit, n
        assert [numbers(w, a) for a in ("min", "max", "nominal", "start")] == [numbers(v, a) for a in (
            "min", "max", "nominal", "start")], n
    units = {u.name: u.baseUnit for u in md3.unitDefinitions}
    assert all(v.unit in units for v in md3.modelVariables), "every Float64 has a defined unit"
    deps2 = {u.variable.name: {d.name for d in u.dependencies} for u in md2.outputs}
    for u in md3.outputs:
        inputs = {d.name for d in u.dependencies if d.causality == "input"}
        assert inputs == deps2[u.variable.name], u.variable.name
    # the continuous states of the integrator, each with its derivative in the unit / s
    twin = getattr(importlib.import_module(f"fmu.{Path(COMPONENTS[name]).stem}"), name)
    flat_states = twin(instance_name="x", resources=None).flat.state_names()
    assert [d.variable.derivative.name for d in md3.derivatives] == flat_states
    assert state_variables(md3) == flat_states + [f"der({s})" for s in flat_states]
    for d in md3.derivatives:
        state, der = units[d.variable.derivative.unit], units[d.variable.unit]
        assert der.s == state.s - 1 and (der.kg, der.m, der.rad) == (state.kg, state.m, state.rad), d.variable.name


#: the display units of the FMI 3.0 exports: unit -> (display unit, its value for 1 of the unit, by hand)
DISPLAY_UNITS = {"rad/s": ("rpm", 60.0 / (2.0 * math.pi)), "m/s": ("km/h", 3.6), "Pa": ("bar", 1e-5)}


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_fmi3_fmu_declares_display_units(name, fmi3_fmus):
    """Angular speeds in rpm, speeds in km/h, pressures in bar: the Unit carries its DisplayUnit
    (FMI: value in the display unit = factor * value in the unit + offset) with the factor
    computed by hand, and every variable in that unit names it as its displayUnit; no other
    unit has one."""
    md = read_model_description(str(fmi3_fmus[name]))
    units = {u.name: u for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables}
    assert used & set(DISPLAY_UNITS), "every component has a speed or a pressure"
    for unit, u in units.items():
        shown = [(d.name, float(d.factor), float(d.offset or 0.0)) for d in u.displayUnits]
        if unit in DISPLAY_UNITS:
            display, factor = DISPLAY_UNITS[unit]
            assert shown == [(display, pytest.approx(factor, rel=1e-15), 0.0)], unit
        else:
            assert shown == [], unit
    wrong = {v.name: v.displayUnit for v in md.modelVariables
             if v.displayUnit != (DISPLAY_UNITS[v.unit][0] if v.unit in DISPLAY_UNITS else None)}
    assert not wrong


# ----------------------------------------------------------------------------- bit identity
@pytest.mark.parametrize("name", ["Vehicle", "Motor", "Gearset", "ShiftController", "HydraulicUnit"])
def test_fmi3_fmu_is_bit_identical_to_its_fmi2_twin(name, fmi3_fmus, built_fmus, downshift_reference):
    ref = downshift_reference
    run2 = fr.component_run(built_fmus, ref, name, STEP)        # FMI 2.0, recorded inputs (cached)
    n = len(run2.time) - 1
    outputs = list(run2.outputs)
    inputs = fr.recorded_inputs(ref, name, STEP, n)
    md3 = read_model_description(str(fmi3_fmus[name]))
    got, states = run_fmi3(fmi3_fmus[name], inputs, n, outputs, save_states_at=sorted(run2.states),
                           extra=[*state_variables(md3), "time"])
    expected = np.column_stack([run2.outputs[o] for o in outputs])
    assert got.shape == expected.shape
    differ = [o for j, o in enumerate(outputs) if not np.array_equal(got[:, j], expected[:, j])]
    assert not differ, f"{name}: FMI 3.0 outputs differ from FMI 2.0 for {', '.join(differ)}"
    # the model's serialized states are the same (the FMI 2.0 front end puts a short header of its
    # own, the instance's FMI state, in front of them)
    assert sorted(states) == sorted(run2.states)
    differ = [k for k, s in states.items() if not (run2.states[k].endswith(s) and len(run2.states[k]) - len(s) <= 16)]
    assert not differ, f"{name}: serialized FMU states differ from the FMI 2.0 ones at steps {differ[:5]}"


# ----------------------------------------------------------------------------- FMU state
@pytest.mark.parametrize("name", ["Vehicle", "HydraulicUnit"])
def test_fmi3_fmu_state_round_trip_repeats_the_run(name, fmi3_fmus, downshift_reference):
    """Run 0.2 s, keep the state at 0.1 s; restoring it (in memory in the same instance, and
    serialized into a fresh one) repeats the second 0.1 s bit for bit."""
    path = fmi3_fmus[name]
    n, k1 = 2000, 1000
    inputs = fr.recorded_inputs(downshift_reference, name, STEP, n)
    outputs = fr.output_names(path)
    full, states = run_fmi3(path, inputs, n, outputs, save_states_at=[k1])
    inst = Fmi3Instance(path)
    fmu = inst.fmu
    names = list(inputs)
    in_vrs, out_vrs = inst.vrs(names), inst.vrs(outputs)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    state = None
    for k in range(n + 1):
        if k == k1:
            state = fmu.getFMUState()
        fmu.setFloat64(in_vrs, [float(inputs[i][k]) for i in names])
        if k < n:
            fmu.doStep(k * STEP, STEP)
    fmu.setFMUState(state)                      # back to 0.1 s in the same instance
    fmu.freeFMUState(state)
    again = []
    for k in range(k1, n + 1):
        fmu.setFloat64(in_vrs, [float(inputs[i][k]) for i in names])
        again.append(fmu.getFloat64(out_vrs))
        if k < n:
            fmu.doStep(k * STEP, STEP)
    inst.free()
    assert np.array_equal(np.array(again), full[k1:])
    tail_inputs = {i: np.asarray(inputs[i])[k1:] for i in names}
    fresh, _ = run_fmi3(path, tail_inputs, n - k1, outputs, warm=states[k1], k0=k1)
    assert np.array_equal(fresh, full[k1:])


# ----------------------------------------------------------------------------- errors, FMPy
def test_fmi3_fmu_refuses_a_parameter_out_of_range_and_keeps_its_value(fmi3_fmus):
    """fmi3Error with a message naming the variable (the front end turns the model's logged error
    into the call's status), the value unchanged, the instance still usable."""
    inst = Fmi3Instance(fmi3_fmus["Vehicle"])
    vr = inst.vr["vehicle_mass"]
    with pytest.raises(FMICallException) as refused:
        inst.fmu.setFloat64([vr], [1.0])            # below its min of 300 kg
    inst.fmu.enterInitializationMode()
    value = inst.fmu.getFloat64([vr])[0]
    inst.fmu.exitInitializationMode()
    inst.fmu.doStep(0.0, STEP)
    inst.free()
    assert refused.value.status == 3
    assert value == 15000.0
    errors = [m for s, m in inst.messages if s == 3]
    assert len(errors) == 1 and "vehicle_mass" in errors[0], inst.messages

def test_fmi3_slave_refuses_to_set_a_state_and_applies_the_input_beside_it(fmi3_fmus):
    """The continuous states are read-only. The front end refuses such a call whole (the state
    machine test); behind pythonfmu3's library alone the slave itself logs an error naming the
    state, leaves the state as it was and applies the input set with it (the acceleration changes)."""
    inst = Fmi3Instance(fmi3_fmus["Vehicle"])      # only for its model description and value references
    inst.free(terminate=False)
    state, torque = inst.vr["Vehicle.state.driveshaft_speed"], inst.vr["driveshaft_torque"]
    acceleration, time = inst.vr["driveshaft_acceleration"], inst.vr["time"]
    messages = []
    unzipped = extract(str(fmi3_fmus["Vehicle"]), tempfile.mkdtemp(prefix="fmi3_alone_"))
    try:
        fmu = FMU3Slave(guid=inst.md.guid, unzipDirectory=unzipped, instanceName="alone",
                        modelIdentifier=inst.md.coSimulation.modelIdentifier + "_pythonfmu3")
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message:
                        messages.append((status, message.decode())))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        before, a0 = fmu.getFloat64([state, acceleration])
        fmu.setFloat64([state, torque], [before + 10.0, 150.0])
        after, a1, t = fmu.getFloat64([state, acceleration, time])
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    assert after == before and t == 0.0
    assert a1 > a0           # 150 N m more on the driveshaft: it accelerates more
    errors = [m for s, m in messages if s == 3]
    assert len(errors) == 1 and "Vehicle.state.driveshaft_speed" in errors[0] and "read-only" in errors[0], messages


@pytest.mark.parametrize("call", ["doStep before initialization", "set an output", "get a state variable type"])
def test_fmi3_front_end_refuses_calls_the_state_machine_forbids(call, fmi3_fmus):
    inst = Fmi3Instance(fmi3_fmus["Vehicle"])
    fmu = inst.fmu
    try:
        with pytest.raises(FMICallException) as refused:
            if call == "doStep before initialization":
                fmu.doStep(0.0, STEP)
            elif call == "set an output":
                fmu.setFloat64([inst.vr["vehicle_speed"]], [1.0])
            else:
                fmu.getInt32([inst.vr["vehicle_speed"]])
        expected = {"doStep before initialization": ("fmi3DoStep", "Instantiated"),
                    "set an output": ("fmi3SetFloat64", "vehicle_speed"),
                    "get a state variable type": ("fmi3GetInt32", "Int32")}[call]
        assert refused.value.status == 3
        assert [m for s, m in inst.messages if s == 3 and all(e in m for e in expected)], inst.messages
    finally:
        inst.free(terminate=False)


def test_fmpy_simulates_the_fmi3_vehicle_as_the_fmi2_one(fmi3_fmus, built_fmus):
    """fmpy.simulate_fmu on both Vehicles with the same constant torque: the same outputs, the
    analytic speed; the state and its derivative are the speed and acceleration outputs."""
    outputs = ["driveshaft_speed", "vehicle_speed", "acceleration", "driveshaft_acceleration", "road_load_work"]
    kwargs = dict(stop_time=0.05, step_size=STEP, output_interval=1e-3, start_values={"driveshaft_torque": 150.0})
    r3 = simulate_fmu(str(fmi3_fmus["Vehicle"]), output=[*outputs, "Vehicle.state.driveshaft_speed",
                                                         "der(Vehicle.state.driveshaft_speed)"], **kwargs)
    r2 = simulate_fmu(str(built_fmus["Vehicle"]), output=outputs, **kwargs)
    for col in outputs:
        assert np.array_equal(r3[col], r2[col]), col
    assert np.array_equal(r3["Vehicle.state.driveshaft_speed"], r3["driveshaft_speed"])
    assert np.array_equal(r3["der(Vehicle.state.driveshaft_speed)"], r3["driveshaft_acceleration"])
    # the analytic speed: omega_o(t) = omega_0 + (T - T_f / i0) / J2 t (constant torque)
    m, r, i0, tf, v0 = 15000.0, 0.478, 6.5, 760.0, 6.944444444444445
    j2, w0 = m * r * r / i0 ** 2, v0 * i0 / r
    assert r3["driveshaft_speed"][-1] == pytest.approx(w0 + (150.0 - tf / i0) / j2 * 0.05, rel=1e-9)


# ----------------------------------------------------------------------------- C host (the front end)
HOST_SOURCE = Path(__file__).resolve().parents[1] / "c_host_fmi3" / "host3.c"
C_STEPS = 500   # 0.05 s of the component-verification inputs


@pytest.fixture(scope="session")
def c_host3(tmp_path_factory) -> Path:
    from fmu.shim import c_compiler
    out = tmp_path_factory.mktemp("c_host3") / "host3"
    subprocess.run([*c_compiler(), "-std=gnu11", "-O2", "-Wall", "-o", str(out), str(HOST_SOURCE), "-ldl"],
                   check=True, capture_output=True, text=True)
    return out


def run_c_host(host: Path, path: Path, commands: list[str], tmp: Path) -> list[str]:
    """The C host on the extracted FMU, in a plain environment: HOME, LANG and PATH=os.defpath
    only (no LD_PRELOAD, LD_LIBRARY_PATH, PYTHONPATH, PYTHONHOME or Python on PATH)."""
    md = read_model_description(str(path))
    unzipped = extract(str(path), str(tmp / path.stem))
    env = {"HOME": os.environ.get("HOME", "/"), "LANG": "C.UTF-8", "PATH": os.defpath}
    proc = subprocess.run([str(host), unzipped, md.coSimulation.modelIdentifier, md.guid], env=env, timeout=300,
                          input="\n".join(commands) + "\n", capture_output=True, text=True)
    assert proc.returncode == 0, f"C host exited with {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout.splitlines()


def gets(lines: list[str]) -> list[list[float]]:
    return [[float(x) for x in line.split()[1:]] for line in lines if line.startswith("get")]


def test_fmi3_front_end_is_packed_without_libpython(fmi3_fmus):
    for name, path in fmi3_fmus.items():
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            front = z.read(f"binaries/x86_64-linux/{name}.so")
            inner = z.read(f"binaries/x86_64-linux/{name}_pythonfmu3.so")
        assert {"resources/python_env.txt", "resources/fmi3_variables.txt"} <= names, name
        assert b"PyGILState_Ensure" not in front and b"PyGILState_Ensure" in inner, name


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_c_host_runs_the_fmi3_fmu_bit_identical_to_fmpy(name, fmi3_fmus, built_fmus, c_host3, downshift_reference,
                                                        tmp_path):
    """fmi3InstantiateCoSimulation, EnterInitializationMode, SetFloat64, GetFloat64, DoStep,
    Terminate and FreeInstance from a plain C host: the outputs are those of FMPy's FMI 3.0 run
    and of the FMI 2.0 twin, bit for bit."""
    path = fmi3_fmus[name]
    inputs = fr.recorded_inputs(downshift_reference, name, STEP, C_STEPS)
    outputs = fr.output_names(path)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    columns = {vr[n]: np.asarray(a, dtype=float) for n, a in inputs.items()}

    def set_line(k):
        return "set " + " ".join(f"{r} {float(a[k])!r}" for r, a in columns.items())

    get_line = "get " + " ".join(str(vr[o]) for o in outputs)
    commands = ["inst c", "enter 0", set_line(0), "exit"]
    for k in range(C_STEPS + 1):
        commands += [set_line(k), get_line]
        if k < C_STEPS:
            commands.append(f"step {k * STEP!r} {STEP!r}")
    lines = run_c_host(c_host3, path, [*commands, "term", "free"], tmp_path)
    assert lines[1] == "inst ok" and "initialized Python" in lines[0], lines[:3]
    assert not [line for line in lines if line.startswith(("status", "step", "log 3"))], lines[:20]
    expected, _ = run_fmi3(path, inputs, C_STEPS, outputs)
    assert np.array_equal(np.array(gets(lines)), expected)
    twin = fr.run_fmpy(built_fmus[name], inputs, STEP, C_STEPS, outputs)
    assert np.array_equal(np.array(gets(lines)), np.column_stack([twin.outputs[o] for o in outputs]))


def test_c_host_start_time_and_fmu_state(fmi3_fmus, c_host3, tmp_path):
    """The start time of fmi3EnterInitializationMode reaches the model (pythonfmu3 alone drops
    it: the step at 0.5 s would be refused); a state saved, serialized and restored repeats a step."""
    path = fmi3_fmus["Vehicle"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    torque, speed, time = vr["driveshaft_torque"], vr["driveshaft_speed"], vr["time"]
    lines = run_c_host(c_host3, path, [
        "inst c", "enter 0.5", f"set {torque} 150", "exit", f"get {time} {speed}", "step 0.5 0.001", "save",
        "step 0.501 0.001", f"get {time} {speed}", "restore", f"get {time}", "step 0.501 0.001",
        f"get {time} {speed}", "term", "free"], tmp_path)
    assert not [line for line in lines if line.startswith(("status", "step", "log 3"))], lines
    (t0, w0), (t2, w2), (t1,), (t2b, w2b) = gets(lines)
    assert (t0, t1, t2) == (0.5, 0.501, 0.502)
    assert (t2b, w2b) == (t2, w2)
    m, r, i0, tf = 15000.0, 0.478, 6.5, 760.0
    assert w2 == pytest.approx(w0 + (150.0 - tf / i0) / (m * r * r / i0 ** 2) * 0.002, rel=1e-9)


def test_fmi3_fmu_asks_to_terminate_when_the_model_has_finished(fmi3_fmus):
    """The ShiftController with end_run = 1 ends the run at hard_stop_time: the first fmi3DoStep
    from there returns fmi3Discard with terminateSimulation and the last successful time at its
    start (fmi3DoStep called directly: FMPy raises on fmi3Discard and drops the flags)."""
    inst = Fmi3Instance(fmi3_fmus["ShiftController"])
    fmu = inst.fmu
    fmu.setFloat64([inst.vr["hard_stop_time"], inst.vr["end_run"]], [0.005, 1.0])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    results = []
    for k in range(7):
        event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        status = fmu.dll.fmi3DoStep(fmu.component, ctypes.c_double(k * 1e-3), ctypes.c_double(1e-3),
                                    ctypes.c_bool(True), ctypes.byref(event), ctypes.byref(terminate),
                                    ctypes.byref(early), ctypes.byref(last))
        results.append((status, terminate.value, event.value or early.value, last.value))
        if terminate.value:
            break
    inst.free()
    assert [r[:3] for r in results] == [(0, False, False)] * 5 + [(2, True, False)]
    assert [r[3] for r in results] == pytest.approx([0.001, 0.002, 0.003, 0.004, 0.005, 0.005], abs=1e-15)
    assert [m for s, m in inst.messages if "has finished at t = 0.005" in m], inst.messages


def test_fmi3_reset_starts_the_instance_anew(fmi3_fmus):
    """fmi3Reset: back to Instantiated with the start values (a parameter set before is
    forgotten), and the same run again gives the same outputs."""
    inst = Fmi3Instance(fmi3_fmus["Vehicle"])
    fmu = inst.fmu
    torque, speed, mass = (inst.vr[n] for n in ("driveshaft_torque", "driveshaft_speed", "vehicle_mass"))
    runs = []
    for mass_before_run in (20000.0, None, None):
        if mass_before_run is not None:
            fmu.setFloat64([mass], [mass_before_run])
        fmu.enterInitializationMode()
        fmu.setFloat64([torque], [150.0])
        fmu.exitInitializationMode()
        for k in range(10):
            fmu.doStep(k * STEP, STEP)
        runs.append(fmu.getFloat64([speed, mass]))
        fmu.reset()
    inst.free(terminate=False)
    assert runs[0][1] == 20000.0 and runs[1][1] == runs[2][1] == 15000.0
    assert runs[1] == runs[2] and runs[0][0] != runs[1][0]


def test_build_fmu_script_builds_fmi3(tmp_path, capsys):
    """``python build_fmu.py --fmi-version 3 NAME`` builds an FMI 3.0 FMU; ME with FMI 3.0 is refused."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("build_fmu_script", Path(__file__).resolve().parents[2] / "build_fmu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--fmi-version", "3", "--out", str(tmp_path), "Motor"]) == 0
    with zipfile.ZipFile(tmp_path / "Motor.fmu") as zf:
        assert 'fmiVersion="3.0"' in zf.read("modelDescription.xml").decode()
    with pytest.raises(SystemExit) as info:
        script.main(["--fmi-version", "3", "--interface", "me"])
    assert info.value.code == 2 and "Co-Simulation FMUs only" in capsys.readouterr().err
