"""The value cache of the FMI 2.0 FMUs' C front end (fmu/shim/fmi2_front.c with
fmu/shim/value_cache.h, which the FMI 3.0 front end shares: tests/fmu/test_fmu_fmi3_cache.py;
the model's side: fmu/value_cache.py).

fmi2SetReal of inputs and fmi2GetReal of up-to-date values are served by the front end
without entering Python; everything else reaches the model as before. Each test runs the
five FMUs built by fmu.build (session fixture ``built_fmus``) in FMPy and checks what the
front end served (``fmuFrontEndCacheInfo``) and that the values are bit for bit those of the
same calls with the cache switched off (``FMU_VALUE_CACHE=0`` when the instance is made).
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

import fmu_runs as fr

ENV = "FMU_VALUE_CACHE"
FMI_ERROR = 3
STEP = 1e-4

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")


# ----------------------------------------------------------------------------- helpers
@contextlib.contextmanager
def cache_switched(on: bool):
    """The cache on or off for the instances made inside (the front end reads FMU_VALUE_CACHE
    when the model attaches, in fmi2Instantiate)."""
    old = os.environ.get(ENV)
    os.environ[ENV] = "1" if on else "0"
    try:
        yield
    finally:
        if old is None:
            del os.environ[ENV]
        else:
            os.environ[ENV] = old


def instance(path, cached: bool = True, name: str = "cache") -> fr.FmpyInstance:
    with cache_switched(cached):
        return fr.FmpyInstance(path, name)


def cache_info(fmu: FMU2Slave) -> dict:
    """fmuFrontEndCacheInfo of the instance: the counters as ints, ``reason`` as text."""
    fn = fmu.dll.fmuFrontEndCacheInfo
    fn.restype, fn.argtypes = ctypes.c_char_p, [ctypes.c_void_p]
    head, _, reason = fn(fmu.component).decode().partition(" reason=")
    info: dict = {key: int(value) for key, value in (item.split("=", 1) for item in head.split())}
    if reason:
        info["reason"] = reason
    return info


def delta(before: dict, after: dict) -> dict:
    """What the counters did between two cache_info readings."""
    keys = ("set_served", "set_forwarded", "get_served", "get_forwarded")
    return {k: after[k] - before[k] for k in keys}


def ports(inst: fr.FmpyInstance) -> tuple[list[str], list[str]]:
    md = inst.model_description
    return ([v.name for v in md.modelVariables if v.causality == "input"],
            [v.name for v in md.modelVariables if v.causality == "output"])


def dependencies(inst: fr.FmpyInstance) -> dict[str, set[str]]:
    """{output: the inputs it depends on directly} from the ModelStructure."""
    return {o.variable.name: {d.name for d in o.dependencies} for o in inst.model_description.outputs}


def bits(values) -> bytes:
    return np.asarray(values, dtype=float).tobytes()


def operating_point(inst: fr.FmpyInstance) -> dict[str, float]:
    """Inputs inside their declared ranges, different from the start values."""
    inputs, _ = ports(inst)
    out = {}
    for i, n in enumerate(inputs):
        v = inst.variables[n]
        out[n] = 0.4 if v.max is not None else 50.0 + 7.0 * i
    return out


def started(path, cached: bool = True, values: dict | None = None) -> fr.FmpyInstance:
    """An instance initialized at t = 0 (with ``values`` set in initialization mode)."""
    inst = instance(path, cached)
    inst.initialize(0.0, values or operating_point(inst))
    return inst


# ----------------------------------------------------------------------------- attach
@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_every_fmu_attaches_its_inputs_and_outputs(name, built_fmus):
    with instance(built_fmus[name]) as inst:
        inputs, outputs = ports(inst)
        info = cache_info(inst.fmu)
        assert info["attached"] == 1, info
        assert (info["variables"], info["inputs"]) == (len(inputs) + len(outputs), len(inputs))
        assert info["valid"] == 1 and info["pending"] == 0
        assert info["stale"] == len(outputs)          # nothing computed before initialization


def test_switched_off_by_the_environment_variable(built_fmus):
    with instance(built_fmus["Vehicle"], cached=False) as inst:
        info = cache_info(inst.fmu)
        assert info["attached"] == 0 and "FMU_VALUE_CACHE=0" in info["reason"]
        inst.initialize(0.0, {"driveshaft_torque": 100.0})
        inst.get(["acceleration"])
        assert cache_info(inst.fmu)["attached"] == 0


# ----------------------------------------------------------------------------- fmi2SetReal / fmi2GetReal
@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_a_changed_input_makes_stale_exactly_its_dependent_outputs(name, built_fmus):
    """The staleness is the ModelStructure's: after each input changes, the number of stale
    outputs is the number of outputs that list it (the ShiftController's list every input: it
    samples them), and a read of them goes to the model."""
    with started(built_fmus[name]) as inst:
        inputs, outputs = ports(inst)
        deps = dependencies(inst)
        point = operating_point(inst)
        inst.get(outputs)
        for n in inputs:
            before = cache_info(inst.fmu)
            inst.set({n: point[n] * 0.9})
            info = cache_info(inst.fmu)
            assert delta(before, info)["set_served"] == 1
            assert info["pending"] == 1
            assert info["stale"] == sum(n in d for d in deps.values()), n
            inst.get(outputs)
            after = cache_info(inst.fmu)
            expect = "get_forwarded" if info["stale"] else "get_served"
            assert delta(info, after)[expect] == 1, n
            assert after["stale"] == 0
            assert after["pending"] == (0 if info["stale"] else 1)   # the model takes it when called
            inst.set({n: point[n]})
            inst.get(outputs)


@pytest.mark.parametrize("name, torque", [("Vehicle", "driveshaft_torque"), ("Gearset", "motor_torque")])
def test_a_set_input_reaches_the_feedthrough_outputs(name, torque, built_fmus):
    """Set an input, read the outputs: only outputs that depend on it change (the driving
    torque changes some), bit for bit as without the cache."""
    path = built_fmus[name]
    with started(path) as cached, started(path, cached=False) as plain:
        inputs, outputs = ports(cached)
        deps = dependencies(cached)
        point = operating_point(cached)
        for inst in (cached, plain):
            inst.get(outputs)
        for n in inputs:
            y0 = cached.get(outputs)
            values = {**point, n: point[n] * 1.25}
            for inst in (cached, plain):
                inst.set(values)
            y1 = cached.get(outputs)
            assert bits(y1) == bits(plain.get(outputs)), n
            changed = {o for o, a, b in zip(outputs, y0, y1) if a != b}
            assert changed <= {o for o, d in deps.items() if n in d}, (n, changed)
            assert changed or n != torque
            for inst in (cached, plain):
                inst.set(point)


def test_setting_the_same_value_again_is_served_in_c(built_fmus):
    with started(built_fmus["Vehicle"]) as inst:
        _, outputs = ports(inst)
        inst.set({"driveshaft_torque": 321.0})
        first = inst.get(outputs)                     # the model recomputes
        before = cache_info(inst.fmu)
        inst.set({"driveshaft_torque": 321.0})
        info = cache_info(inst.fmu)
        assert info["pending"] == 0 and info["stale"] == 0
        second = inst.get(outputs)
        assert delta(before, cache_info(inst.fmu)) == {"set_served": 1, "set_forwarded": 0,
                                                       "get_served": 1, "get_forwarded": 0}
        assert bits(first) == bits(second)


def test_negative_zero_and_nan_count_as_changes(built_fmus):
    """The comparison is bitwise: -0.0 after 0.0 and a NaN reach the model (a NaN input fails
    the next step with fmi2Error, as without the cache)."""
    with started(built_fmus["Vehicle"], values={"driveshaft_torque": 0.0}) as inst:
        inst.get(["acceleration"])
        inst.set({"driveshaft_torque": -0.0})
        assert cache_info(inst.fmu)["pending"] == 1
        inst.get(["acceleration"])
        inst.set({"driveshaft_torque": float("nan")})
        assert cache_info(inst.fmu)["pending"] == 1
        with pytest.raises(FMICallException) as exc:
            inst.fmu.doStep(0.0, STEP)
        assert exc.value.status == FMI_ERROR
        assert any("not finite" in m.message for m in inst.errors())


def test_inputs_and_outputs_after_do_step_are_served_in_c(built_fmus):
    path = built_fmus["Vehicle"]
    with started(path) as cached, started(path, cached=False) as plain:
        inputs, outputs = ports(cached)
        for k in range(5):
            for inst in (cached, plain):
                inst.set({"driveshaft_torque": 200.0 + 10.0 * k})
                inst.fmu.doStep(k * STEP, STEP)
            before = cache_info(cached.fmu)
            y = cached.get(outputs + inputs)
            assert delta(before, cache_info(cached.fmu))["get_served"] == 1
            assert bits(y) == bits(plain.get(outputs + inputs))


def test_outputs_that_do_not_depend_on_a_changed_input_are_served(built_fmus):
    """Gearset: after output_speed changes, the torques (no dependency on it) come from the
    cache, the motor speed (depends on it) from the model, both as without the cache."""
    path = built_fmus["Gearset"]
    with started(path) as cached, started(path, cached=False) as plain:
        _, outputs = ports(cached)
        deps = dependencies(cached)
        independent = [o for o in outputs if "output_speed" not in deps[o]]
        dependent = [o for o in outputs if "output_speed" in deps[o]]
        assert independent and dependent
        for inst in (cached, plain):
            inst.fmu.doStep(0.0, STEP)
            inst.get(outputs)
            inst.set({"output_speed": 123.0})
        before = cache_info(cached.fmu)
        y_ind = cached.get(independent)
        info = cache_info(cached.fmu)
        y_dep = cached.get(dependent)
        assert delta(before, info)["get_served"] == 1
        assert delta(info, cache_info(cached.fmu))["get_forwarded"] == 1
        assert bits(y_ind) == bits(plain.get(independent))
        assert bits(y_dep) == bits(plain.get(dependent))


# ----------------------------------------------------------------------------- parameters, refusals
def test_a_parameter_set_in_initialization_reaches_the_outputs(built_fmus):
    """Parameters are not cached: fmi2SetReal of one goes to the model (with the inputs set
    before it), and the outputs read next are computed with it."""
    path = built_fmus["Vehicle"]
    rows = {}
    for cached in (True, False):
        with instance(path, cached) as inst:
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()
            inst.set({"driveshaft_torque": 500.0})
            a0 = inst.get(["acceleration"])
            inst.set({"road_load_torque": 1500.0})
            a1 = inst.get(["acceleration"])
            inst.fmu.exitInitializationMode()
            assert a1 != a0
            rows[cached] = bits(a0 + a1 + inst.get(["acceleration", "road_load_torque"]))
            if cached:
                assert cache_info(inst.fmu)["set_forwarded"] == 1      # the parameter only
    assert rows[True] == rows[False]


def test_a_tunable_parameter_set_while_stepping_reaches_the_outputs(built_fmus, downshift_reference):
    """ShiftController on the downshift's recorded inputs, at the sample instant 0.05 s (phase
    (a), the speed law acts): a new speed_reaching_gain changes the outputs read next, as
    without the cache."""
    path = built_fmus["ShiftController"]
    n = 500
    u = fr.recorded_inputs(downshift_reference, "ShiftController", STEP, n)
    rows = {}
    for cached in (True, False):
        with started(path, cached, {name: v[0] for name, v in u.items()}) as inst:
            _, outputs = ports(inst)
            for k in range(n + 1):
                inst.set({name: v[k] for name, v in u.items()})
                if k < n:
                    inst.fmu.doStep(k * STEP, STEP)
            y0 = inst.get(outputs)
            inst.set({"speed_reaching_gain": 400.0})
            y1 = inst.get(outputs)
            assert y1 != y0
            rows[cached] = bits(y0 + y1)
    assert rows[True] == rows[False]


def test_a_refused_set_real_logs_and_returns_fmi2Error(built_fmus):
    """A parameter out of range, an output, an unknown value reference: refused with an
    fmi2Error message and status, as without the cache; the inputs set before (pending in the
    cache) still reach the model, those of a refused call do not."""
    path = built_fmus["Vehicle"]
    rows = {}
    for cached in (True, False):
        with started(path, cached) as inst:
            inst.fmu.doStep(0.0, STEP)
            inst.set({"driveshaft_torque": 900.0})                 # pending with the cache
            for vrs, values, text in (([inst.vr["vehicle_mass"]], [-1.0], "'vehicle_mass'"),
                                      ([inst.vr["acceleration"]], [1.0], "is an output"),
                                      ([inst.vr["driveshaft_torque"], 9999], [950.0, 1.0], "value reference 9999")):
                n0 = len(inst.messages)
                with pytest.raises(FMICallException) as exc:
                    inst.fmu.setReal(vrs, values)
                assert exc.value.status == FMI_ERROR
                assert any(m.status == FMI_ERROR and text in m.message for m in inst.messages[n0:]), text
            rows[cached] = bits(inst.get(["acceleration", "driveshaft_acceleration", "driveshaft_torque",
                                          "vehicle_mass"]))
            # the front end refuses the whole mixed call before any value is applied
            assert inst.get(["driveshaft_torque"]) == [900.0]
    assert rows[True] == rows[False]


# ----------------------------------------------------------------------------- FMU state, reset
@pytest.mark.parametrize("name", ["Gearset", "Vehicle", "ShiftController"])
def test_fmu_state_taken_with_pending_inputs_restores_exactly(name, built_fmus):
    """Inputs set (pending in the cache), fmi2GetFMUstate, ten steps on other inputs;
    fmi2SetFMUstate and the same ten steps again: the same outputs bit for bit, also from a
    serialized copy in a fresh instance, and the same as without the cache."""
    path = built_fmus[name]

    def continuation(inst, k0):
        inputs, outputs = ports(inst)
        point = operating_point(inst)
        rows = []
        for k in range(k0, k0 + 10):
            inst.set({n: v * (1.0 + 0.01 * k) for n, v in point.items()})
            rows.append(bits(inst.get(outputs)))
            inst.fmu.doStep(k * STEP, STEP)
        return rows

    results = {}
    for cached in (True, False):
        with started(path, cached) as inst:
            continuation(inst, 0)
            inst.set({n: v * 0.7 for n, v in operating_point(inst).items()})
            if cached:
                assert cache_info(inst.fmu)["pending"] == 1
            state = inst.fmu.getFMUstate()
            serialized = bytes(inst.fmu.serializeFMUstate(state))
            first = continuation(inst, 10)
            inst.fmu.setFMUstate(state)
            inst.fmu.freeFMUstate(state)
            again = continuation(inst, 10)
            assert again == first
        with started(path, cached) as fresh:
            copy = fresh.fmu.deSerializeFMUstate(serialized)
            fresh.fmu.setFMUstate(copy)
            fresh.fmu.freeFMUstate(copy)
            assert continuation(fresh, 10) == first
        results[cached] = first
    assert results[True] == results[False]


def test_reset_attaches_anew(built_fmus):
    """fmi2Reset (pythonfmu builds a new Python object): the new model attaches its own cache;
    inputs pending before the reset are gone, as the reset discards them without the cache."""
    path = built_fmus["Vehicle"]
    rows = {}
    for cached in (True, False):
        with started(path, cached) as inst:
            inst.fmu.doStep(0.0, STEP)
            inst.set({"driveshaft_torque": 777.0})
            inst.fmu.reset()
            if cached:
                info = cache_info(inst.fmu)
                assert info["attached"] == 1 and info["set_served"] == 0 and info["pending"] == 0
            inst.fmu.setupExperiment(startTime=0.0)
            inst.fmu.enterInitializationMode()     # FMI 2.0: values are read from here on
            got = [inst.get(["driveshaft_torque"])]
            assert got[0] == [float(inst.variables["driveshaft_torque"].start)]
            inst.set({"driveshaft_torque": 100.0})
            inst.fmu.exitInitializationMode()
            for k in range(5):
                inst.fmu.doStep(k * STEP, STEP)
                got.append(inst.get(["driveshaft_speed", "acceleration"]))
            rows[cached] = bits(sum(got, []))
    assert rows[True] == rows[False]


# ----------------------------------------------------------------------------- whole runs
def refresh_run(path, inputs: dict[str, np.ndarray], n_steps: int, cached: bool) -> tuple[list[bytes], dict]:
    """A master's pattern on recorded inputs: at each t_k set the inputs and read the outputs,
    set them again with a change below any tolerance and read, set them back and read, once
    more the same (the feedthrough refresh), doStep, and read the outputs after the step; the
    rows of every read and the cache counters."""
    with instance(path, cached) as inst:
        names = list(inputs)
        _, outputs = ports(inst)
        in_vrs, out_vrs = inst.vrs(names), inst.vrs(outputs)
        columns = [np.asarray(inputs[n], dtype=float).tolist() for n in names]
        inst.initialize(0.0, {n: c[0] for n, c in zip(names, columns)})
        fmu, rows = inst.fmu, []
        for k in range(n_steps):
            u = [c[k] for c in columns]
            for values in (u, [v * (1.0 + 1e-15) for v in u], u, u):
                fmu.setReal(in_vrs, values)
                rows.append(bits(fmu.getReal(out_vrs)))
            fmu.doStep(k * STEP, STEP)
            rows.append(bits(fmu.getReal(out_vrs)))
        return rows, cache_info(fmu)


@pytest.mark.parametrize("name", fr.FMU_NAMES)
def test_uncached_runs_are_bit_identical(name, built_fmus, downshift_reference):
    """400 steps of the downshift's recorded inputs in a master's pattern: the same outputs bit
    for bit with the cache and without it; with it every fmi2SetReal and the reads after a
    repeated value or a step are served in C."""
    n = 400
    inputs = fr.recorded_inputs(downshift_reference, name, STEP, n)
    rows_cached, info = refresh_run(built_fmus[name], inputs, n, True)
    rows_plain, plain = refresh_run(built_fmus[name], inputs, n, False)
    assert plain["attached"] == 0
    assert rows_cached == rows_plain
    assert info["set_served"] == 4 * n + 1 and info["set_forwarded"] == 0   # + the initial values
    assert info["get_served"] >= 2 * n                # the repeated set's and the after-step reads


def _gearset_unzipped(built_fmus, downshift_reference, prefix):
    """50 steps of the Gearset's recorded inputs, their reads through the cached front end, and
    the FMU unzipped anew (for a host that loads it its own way): (n, inputs, reads, model
    description, folder)."""
    path = built_fmus["Gearset"]
    n = 50
    inputs = fr.recorded_inputs(downshift_reference, "Gearset", STEP, n)
    expected, _ = refresh_run(path, inputs, n, True)
    md = read_model_description(str(path))
    return n, inputs, expected, md, extract(str(path), tempfile.mkdtemp(prefix=prefix))


def test_pythonfmu_library_alone_runs_uncached(built_fmus, downshift_reference):
    """Without the front end (pythonfmu's library loaded directly) the model finds no cache to
    attach to, runs as before and loads no front end."""
    n, inputs, expected, md, unzipped = _gearset_unzipped(built_fmus, downshift_reference, "cache_alone_")
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, instanceName="alone",
                        modelIdentifier=md.coSimulation.modelIdentifier + "_pythonfmu")
        assert bits(direct_run(fmu, md, inputs, n)) == bits(expected_reads(expected, n))
        front_end = str(Path(unzipped) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so")
        assert front_end not in Path("/proc/self/maps").read_text()
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


def test_front_end_copied_elsewhere_runs_uncached(built_fmus, downshift_reference):
    """A host that loads the front end from a copy outside the FMU's folder: the model does
    not find it at resources/../binaries/linux64 (and loads nothing there), runs uncached and
    as before."""
    n, inputs, expected, md, unzipped = _gearset_unzipped(built_fmus, downshift_reference, "cache_fmu_")
    elsewhere = tempfile.mkdtemp(prefix="cache_copy_")
    try:
        shutil.copytree(Path(unzipped) / "binaries", Path(elsewhere) / "binaries")
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=elsewhere, instanceName="copied",
                        modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.unzipDirectory = unzipped                 # fmi2Instantiate's resources: the FMU's
        got = direct_run(fmu, md, inputs, n)
        assert cache_info(fmu)["attached"] == 0
        assert bits(got) == bits(expected_reads(expected, n))
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
        shutil.rmtree(elsewhere, ignore_errors=True)


def direct_run(fmu: FMU2Slave, md, inputs: dict[str, np.ndarray], n_steps: int) -> list[float]:
    """refresh_run's calls on an FMPy instance made by hand: the first read of each step and
    the last read."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = list(inputs)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    in_vrs, out_vrs = [vr[n] for n in names], [vr[n] for n in outputs]
    columns = [np.asarray(inputs[n], dtype=float).tolist() for n in names]
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal(in_vrs, [c[0] for c in columns])
    fmu.exitInitializationMode()
    got = []
    for k in range(n_steps):
        fmu.setReal(in_vrs, [c[k] for c in columns])
        got += fmu.getReal(out_vrs)
        fmu.doStep(k * STEP, STEP)
    return got + fmu.getReal(out_vrs)


def expected_reads(rows: list[bytes], n_steps: int) -> list[float]:
    """The reads of refresh_run that direct_run makes: the first of each step and the last."""
    picked = [rows[5 * k] for k in range(n_steps)] + [rows[-1]]
    return np.frombuffer(b"".join(picked), dtype=float).tolist()
