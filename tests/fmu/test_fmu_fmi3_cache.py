"""The value cache of the FMI 3.0 C front end (fmu/fmi3/front/fmi3_front.c with
fmu/shim/value_cache.h, the cache of the FMI 2.0 front end; the model's side: fmu/value_cache.py).

fmi3SetFloat64 of inputs and fmi3GetFloat64 of up-to-date values are served by the front end
without entering Python; a set of a parameter, a step, an FMU state restored and a reset reach
the model and invalidate the cache. Each test runs the five FMI 3.0 FMUs in FMPy and checks what
the front end served (``fmuFrontEndCacheInfo``), that the model's Python code is not entered
(a profile hook sees every Python function the FMU's slave calls in this process), and that the
values are bit for bit those of the same calls with the cache switched off
(``FMU_VALUE_CACHE=0`` when the instance is made).
"""
from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fmi3_runs import STEP, Fmi3Instance, built
from fmpy import extract
from fmpy.fmi3 import FMU3Slave

import fmu_runs as fr

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory):
    """{name: path} of the five components built as FMI 3.0 FMUs (once per session, fmi3_runs.built)."""
    return built(tmp_path_factory)


# ----------------------------------------------------------------------------- helpers
@contextlib.contextmanager
def python_calls():
    """The Python functions of the model (the packages ``fmu`` and ``blocks`` as this process
    imported them: one interpreter, one module of each for every FMU in it) called inside the
    block: FMPy calls the front end on this thread and pythonfmu3 runs the slave on it, so a
    profile hook of the thread sees every function the model enters."""
    import blocks
    import fmu
    packages = tuple(os.path.dirname(package.__file__) + os.sep for package in (fmu, blocks))
    calls: list[str] = []

    def hook(frame, event, arg):
        if event == "call" and frame.f_code.co_filename.startswith(packages):
            calls.append(frame.f_code.co_name)

    old = sys.getprofile()
    sys.setprofile(hook)
    try:
        yield calls
    finally:
        sys.setprofile(old)


def delta(before: dict, after: dict) -> dict:
    keys = ("set_served", "set_forwarded", "get_served", "get_forwarded")
    return {k: after[k] - before[k] for k in keys}


def bits(values) -> bytes:
    return np.asarray(values, dtype=float).tobytes()


def dependencies(inst: Fmi3Instance) -> dict[str, set[str]]:
    """{output: the inputs it depends on directly} from the ModelStructure."""
    return {o.variable.name: {d.name for d in o.dependencies if d.causality == "input"}
            for o in inst.md.outputs}


def operating_point(inst: Fmi3Instance) -> dict[str, float]:
    """Inputs inside their declared ranges, different from the start values."""
    variables = {v.name: v for v in inst.md.modelVariables}
    return {n: 0.4 if variables[n].max is not None else 50.0 + 7.0 * i for i, n in enumerate(inst.names("input"))}


def started(path, cached: bool, values: dict | None = None) -> Fmi3Instance:
    """An instance initialized at t = 0 (with ``values`` set in initialization mode)."""
    inst = Fmi3Instance(path, cached)
    point = values or operating_point(inst)
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.fmu.setFloat64(inst.vrs(point), list(point.values()))
    inst.fmu.exitInitializationMode()
    return inst


def set_values(inst: Fmi3Instance, values: dict[str, float]) -> None:
    inst.fmu.setFloat64(inst.vrs(values), [float(v) for v in values.values()])


def get_values(inst: Fmi3Instance, names) -> list[float]:
    return inst.fmu.getFloat64(inst.vrs(names))


# ----------------------------------------------------------------------------- attach
@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_every_fmi3_fmu_attaches_its_inputs_and_outputs(name, fmi3_fmus):
    inst = Fmi3Instance(fmi3_fmus[name], cached=True)
    try:
        inputs, outputs = inst.names("input"), inst.names("output")
        info = inst.cache_info()
        assert info["attached"] == 1, info
        assert (info["variables"], info["inputs"]) == (len(inputs) + len(outputs), len(inputs))
        assert info["valid"] == 1 and info["pending"] == 0
        assert info["stale"] == len(outputs)          # nothing computed before initialization
    finally:
        inst.free(terminate=False)


def test_switched_off_by_the_environment_variable(fmi3_fmus):
    inst = started(fmi3_fmus["Vehicle"], cached=False, values={"driveshaft_torque": 100.0})
    try:
        info = inst.cache_info()
        assert info["attached"] == 0 and "FMU_VALUE_CACHE=0" in info["reason"]
        with python_calls() as calls:
            get_values(inst, ["acceleration"])
        assert "get_float64" in calls                 # the check below sees the model when it is entered
    finally:
        inst.free()


# ----------------------------------------------------------------------------- fmi3GetFloat64 / fmi3SetFloat64
@pytest.mark.parametrize("name", ["Vehicle", "Gearset", "HydraulicUnit"])
def test_fmi3_get_of_cached_outputs_does_not_enter_python(name, fmi3_fmus):
    """After a step, the inputs set again unchanged and every output and input read: no Python
    function of the model runs, the front end served both calls, and the values are bit for bit
    those of the uncached FMU, which enters the model for them."""
    path = fmi3_fmus[name]
    cached, plain = started(path, cached=True), started(path, cached=False)
    try:
        point = operating_point(cached)
        names = cached.names("output") + cached.names("input")
        for inst in (cached, plain):
            inst.fmu.doStep(0.0, STEP)
        before = cached.cache_info()
        with python_calls() as calls:
            set_values(cached, point)
            y = get_values(cached, names)
        assert calls == []
        assert delta(before, cached.cache_info()) == {"set_served": 1, "set_forwarded": 0,
                                                      "get_served": 1, "get_forwarded": 0}
        with python_calls() as plain_calls:
            set_values(plain, point)
            y_plain = get_values(plain, names)
        assert {"set_float64", "get_float64"} <= set(plain_calls)
        assert bits(y) == bits(y_plain)
    finally:
        cached.free()
        plain.free()


@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_a_changed_input_makes_stale_exactly_its_dependent_outputs(name, fmi3_fmus):
    """The staleness is the ModelStructure's (its input dependencies): after each input
    changes, the stale outputs are those that list it, and a read of them enters the model."""
    inst = started(fmi3_fmus[name], cached=True)
    try:
        outputs, deps, point = inst.names("output"), dependencies(inst), operating_point(inst)
        get_values(inst, outputs)
        for n in inst.names("input"):
            before = inst.cache_info()
            set_values(inst, {n: point[n] * 0.9})
            info = inst.cache_info()
            assert delta(before, info)["set_served"] == 1 and info["pending"] == 1
            assert info["stale"] == sum(n in d for d in deps.values()), n
            with python_calls() as calls:
                get_values(inst, outputs)
            assert ("get_float64" in calls) == (info["stale"] > 0), n
            assert inst.cache_info()["stale"] == 0
            set_values(inst, {n: point[n]})
            get_values(inst, outputs)
    finally:
        inst.free()


# ----------------------------------------------------------------------------- what invalidates
@pytest.mark.parametrize("name", ["Gearset", "Vehicle", "ShiftController"])
def test_values_after_fmi3_set_fmu_state_are_fresh(name, fmi3_fmus):
    """The outputs are read (served by the cache) at 1 ms, where the state is taken, and after ten
    more steps; after fmi3SetFMUState the next read enters the model and gives the outputs of
    1 ms again, not those the cache held; the run from there repeats bit for bit, in the same
    instance, in a fresh one from the serialized state, and without the cache."""
    path = fmi3_fmus[name]
    k1 = 10

    def steps(inst, k0, n):
        point = operating_point(inst)
        rows = []
        for k in range(k0, k0 + n):
            set_values(inst, {i: v * (1.0 + 0.01 * k) for i, v in point.items()})
            rows.append(bits(get_values(inst, inst.names("output"))))
            inst.fmu.doStep(k * STEP, STEP)
        return rows

    results = {}
    for cached in (True, False):
        inst = started(path, cached)
        steps(inst, 0, k1)
        at_k1 = get_values(inst, inst.names("output"))
        state = inst.fmu.getFMUState()
        serialized = bytes(inst.fmu.serializeFMUState(state))
        first = steps(inst, k1, 10)
        later = get_values(inst, inst.names("output"))
        assert bits(later) != bits(at_k1)
        inst.fmu.setFMUState(state)
        inst.fmu.freeFMUState(state)
        before = inst.cache_info() if cached else None
        with python_calls() as calls:
            restored = get_values(inst, inst.names("output"))
        assert "get_float64" in calls
        if cached:
            assert delta(before, inst.cache_info())["get_forwarded"] == 1
        assert bits(restored) == bits(at_k1)
        assert steps(inst, k1, 10) == first
        inst.free()
        fresh = started(path, cached)
        copy = fresh.fmu.deserializeFMUState(serialized)
        fresh.fmu.setFMUState(copy)
        fresh.fmu.freeFMUState(copy)
        assert bits(get_values(fresh, fresh.names("output"))) == bits(at_k1)
        assert steps(fresh, k1, 10) == first
        fresh.free()
        results[cached] = first
    assert results[True] == results[False]


def test_a_step_makes_the_outputs_new_and_serves_them_after_it(fmi3_fmus):
    """fmi3DoStep reaches the model; the outputs read after it are the new ones, served."""
    inst = started(fmi3_fmus["Vehicle"], cached=True, values={"driveshaft_torque": 400.0})
    try:
        y0 = get_values(inst, ["driveshaft_speed", "road_load_work"])
        inst.fmu.doStep(0.0, STEP)
        before = inst.cache_info()
        y1 = get_values(inst, ["driveshaft_speed", "road_load_work"])
        assert delta(before, inst.cache_info())["get_served"] == 1
        assert y1[0] > y0[0] and y1[1] > y0[1]
    finally:
        inst.free()


def test_a_tunable_parameter_set_while_stepping_reaches_the_outputs(fmi3_fmus, downshift_reference):
    """ShiftController on the downshift's recorded inputs at 0.05 s: fmi3SetFloat64 of
    speed_reaching_gain goes to the model (parameters are not cached) and changes the outputs
    read next, as without the cache."""
    path = fmi3_fmus["ShiftController"]
    n = 500
    u = fr.recorded_inputs(downshift_reference, "ShiftController", STEP, n)
    rows = {}
    for cached in (True, False):
        inst = started(path, cached, {name: v[0] for name, v in u.items()})
        outputs = inst.names("output")
        for k in range(n + 1):
            set_values(inst, {name: v[k] for name, v in u.items()})
            if k < n:
                inst.fmu.doStep(k * STEP, STEP)
        y0 = get_values(inst, outputs)
        before = inst.cache_info() if cached else None
        set_values(inst, {"speed_reaching_gain": 400.0})
        y1 = get_values(inst, outputs)
        if cached:
            assert delta(before, inst.cache_info()) == {"set_served": 0, "set_forwarded": 1,
                                                        "get_served": 0, "get_forwarded": 1}
        assert y1 != y0
        rows[cached] = bits(y0 + y1)
        inst.free()
    assert rows[True] == rows[False]


def test_fmi3_reset_attaches_anew(fmi3_fmus):
    """fmi3Reset (pythonfmu3 builds a new Python object): the new model attaches its own cache;
    an input pending before the reset is gone, as the reset discards it without the cache."""
    path = fmi3_fmus["Vehicle"]
    rows = {}
    for cached in (True, False):
        inst = started(path, cached)
        inst.fmu.doStep(0.0, STEP)
        set_values(inst, {"driveshaft_torque": 777.0})
        inst.fmu.reset()
        if cached:
            info = inst.cache_info()
            assert info["attached"] == 1 and info["set_served"] == 0 and info["pending"] == 0
        inst.fmu.enterInitializationMode(startTime=0.0)
        got = [get_values(inst, ["driveshaft_torque"])]
        start = next(v.start for v in inst.md.modelVariables if v.name == "driveshaft_torque")
        assert got[0] == [float(start)]
        set_values(inst, {"driveshaft_torque": 100.0})
        inst.fmu.exitInitializationMode()
        for k in range(5):
            inst.fmu.doStep(k * STEP, STEP)
            got.append(get_values(inst, ["driveshaft_speed", "acceleration"]))
        rows[cached] = bits(sum(got, []))
        inst.free()
    assert rows[True] == rows[False]


# ----------------------------------------------------------------------------- whole runs
def refresh_run(path, inputs: dict[str, np.ndarray], n_steps: int, cached: bool) -> tuple[list[bytes], dict]:
    """A master's pattern on recorded inputs: at each t_k set the inputs and read the outputs,
    set them again with a change below any tolerance and read, set them back and read, once
    more the same (the feedthrough refresh), fmi3DoStep, and read the outputs after the step;
    the rows of every read and the cache counters."""
    names = list(inputs)
    columns = [np.asarray(inputs[n], dtype=float).tolist() for n in names]
    inst = started(path, cached, {n: c[0] for n, c in zip(names, columns)})
    fmu, rows = inst.fmu, []
    in_vrs, out_vrs = inst.vrs(names), inst.vrs(inst.names("output"))
    for k in range(n_steps):
        u = [c[k] for c in columns]
        for values in (u, [v * (1.0 + 1e-15) for v in u], u, u):
            fmu.setFloat64(in_vrs, values)
            rows.append(bits(fmu.getFloat64(out_vrs)))
        fmu.doStep(k * STEP, STEP)
        rows.append(bits(fmu.getFloat64(out_vrs)))
    info = inst.cache_info()
    inst.free()
    return rows, info


@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_cached_and_uncached_fmi3_runs_are_bit_identical(name, fmi3_fmus, downshift_reference):
    """400 steps of the downshift's recorded inputs in a master's pattern: the same outputs bit
    for bit with the cache and without it; with it every fmi3SetFloat64 and the reads after a
    repeated value or a step are served in C."""
    n = 400
    inputs = fr.recorded_inputs(downshift_reference, name, STEP, n)
    rows_cached, info = refresh_run(fmi3_fmus[name], inputs, n, True)
    rows_plain, plain = refresh_run(fmi3_fmus[name], inputs, n, False)
    assert plain["attached"] == 0
    assert rows_cached == rows_plain
    assert info["set_served"] == 4 * n + 1 and info["set_forwarded"] == 0   # + the initial values
    assert info["get_served"] >= 2 * n                # the repeated set's and the after-step reads


def test_pythonfmu3_library_alone_runs_uncached(fmi3_fmus, downshift_reference):
    """Without the front end (pythonfmu3's library loaded directly) the model finds no cache to
    attach to, runs as with it, bit for bit, and loads no front end."""
    path = fmi3_fmus["Gearset"]
    n = 50
    inputs = fr.recorded_inputs(downshift_reference, "Gearset", STEP, n)
    expected, _ = refresh_run(path, inputs, n, True)
    inst = Fmi3Instance(path)                      # only for its model description and value references
    inst.free(terminate=False)
    unzipped = extract(str(path), tempfile.mkdtemp(prefix="fmi3_alone_"))
    try:
        ident = inst.md.coSimulation.modelIdentifier
        fmu = FMU3Slave(guid=inst.md.guid, unzipDirectory=unzipped, modelIdentifier=ident + "_pythonfmu3",
                        instanceName="alone")
        fmu.instantiate()
        names = list(inputs)
        columns = [np.asarray(inputs[i], dtype=float).tolist() for i in names]
        in_vrs, out_vrs = inst.vrs(names), inst.vrs(inst.names("output"))
        fmu.enterInitializationMode(startTime=0.0)
        fmu.setFloat64(in_vrs, [c[0] for c in columns])
        fmu.exitInitializationMode()
        rows = []
        for k in range(n):
            u = [c[k] for c in columns]
            for values in (u, [v * (1.0 + 1e-15) for v in u], u, u):
                fmu.setFloat64(in_vrs, values)
                rows.append(bits(fmu.getFloat64(out_vrs)))
            fmu.doStep(k * STEP, STEP)
            rows.append(bits(fmu.getFloat64(out_vrs)))
        front_end = str(Path(unzipped) / "binaries" / "x86_64-linux" / f"{ident}.so")
        assert front_end not in Path("/proc/self/maps").read_text()
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    assert rows == expected
