"""Run the built component FMUs standalone, in FMPy and in libcosim, on inputs recorded
from the monolithic downshift (shared by tests/fmu/test_fmu_export.py and
tests/fmu/test_fmu_components.py).

Use from a test module::

    from fmu_runs import component_run, recorded_inputs, ...

Runs are cached by their arguments (:func:`shared`: in this module, and in the session's build
folder for pytest-xdist's other workers), so a run that both test modules use is made once per
test session. They use the session fixtures ``downshift_reference`` and
``built_fmus`` of tests/conftest.py (passed in by the caller); nothing here builds an
FMU or reruns the monolithic downshift.

Protocol of a standalone run (what a co-simulation master does, zero-order hold):
at each communication point t_k = k h the recorded inputs u(t_k) are set, then (in the
default ``read="after_inputs"`` order) the outputs y(t_k) are read, then
``fmi2DoStep(t_k, h)``. Direct-feedthrough outputs thus see the inputs at t_k, and a
sampled block (the ShiftController) samples the inputs set at its instant. With
``read="after_step"`` the outputs are read right after each step, before the next inputs
are set: the order in which libcosim's observers see them, used for the FMPy/libcosim
comparison.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import pickle
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

#: grid of the monolithic result [s]
REFERENCE_STEP = 1e-4
#: start of the monolithic result column names
PREFIX = "downshift."

#: FMU input -> monolithic column feeding it (recorded inputs)
INPUTS: dict[str, dict[str, str]] = {
    "HydraulicUnit": {"duty_cycle": "controller.duty_cycle"},
    "Gearset": {"motor_torque": "motor.torque",
                "clutch_normal_force": "hydraulics.clutch_normal_force",
                "brake_normal_force": "hydraulics.brake_normal_force",
                "output_speed": "driveline.output_speed",
                "output_acceleration": "driveline.output_acceleration"},
    "Motor": {"speed": "driveline.motor_speed", "acceleration": "driveline.motor_acceleration"},
    "Vehicle": {"driveshaft_torque": "driveline.output_torque"},
    "ShiftController": {name: f"controller.{name}" for name in (
        "motor_speed", "motor_acceleration", "output_speed", "output_acceleration", "motor_torque",
        "motor_torque_rate", "piston_position", "piston_velocity", "chamber_pressure",
        "supply_pressure")},
}

#: FMU output -> the monolithic column it must reproduce (component verification).
#: The Gearset's output_torque is checked against J2 omega_o_dot + T_fo, computed by the test.
OUTPUTS: dict[str, dict[str, str]] = {
    "HydraulicUnit": {name: f"hydraulics.{name}" for name in (
        "chamber_pressure", "supply_pressure", "piston_position", "piston_velocity",
        "clutch_normal_force", "brake_normal_force")},
    "Gearset": {"motor_speed": "driveline.motor_speed", "output_torque": "driveline.output_torque",
                "motor_acceleration": "driveline.motor_acceleration", "ring_speed": "driveline.ring_speed",
                "clutch_torque": "driveline.clutch_torque", "brake_torque": "driveline.brake_torque"},
    "Motor": {"torque": "motor.torque", "torque_rate": "motor.torque_rate", "work": "motor.work"},
    "Vehicle": {"driveshaft_speed": "driveline.output_speed",
                "driveshaft_acceleration": "driveline.output_acceleration",
                "vehicle_speed": "driveline.vehicle_speed",
                "acceleration": "driveline.vehicle_acceleration",
                "road_load_work": "driveline.road_load_work"},
    "ShiftController": {name: f"controller.{name}" for name in (
        "duty_cycle", "phase", "ref_motor_speed", "ref_motor_acceleration", "ref_piston_position",
        "ref_piston_velocity", "sliding_variable")},
}

FMU_NAMES = tuple(INPUTS)


# ----------------------------------------------------------------------------- recorded data
def column(reference, name: str) -> np.ndarray:
    """A monolithic result column by its name below ``downshift.``."""
    return np.asarray(reference.result[PREFIX + name], dtype=float)


def grid_index(t: float) -> int:
    """Row of the monolithic 0.1 ms grid at time ``t`` (which must lie on it)."""
    i = round(t / REFERENCE_STEP)
    assert abs(i * REFERENCE_STEP - t) < 1e-9 * REFERENCE_STEP + 1e-15, t
    return i


def n_reference_rows(reference) -> int:
    return len(reference.result.time)


def recorded_inputs(reference, name: str, step: float, n_steps: int, k0: int = 0) -> dict[str, np.ndarray]:
    """The monolithic values of the FMU's inputs at t_k = (k0 + k) step, k = 0..n_steps
    (right-continuous rows: the value at the start of each communication step)."""
    stride = grid_index(step)
    start = k0 * stride
    rows = slice(start, start + n_steps * stride + 1, stride)
    out = {}
    for port, col in INPUTS[name].items():
        values = column(reference, col)[rows]
        assert values.size == n_steps + 1, (name, port, values.size, n_steps)
        out[port] = values
    return out


def drive_recorded(inst, reference, name: str, step: float, k_from: int, k_to: int, outs) -> list[bytes]:
    """Steps the instance ``inst`` (an FMPy slave behind ``inst.fmu``) from t = k_from step to
    t = k_to step [s] on the monolithic inputs of ``name``: at each t_k it sets the recorded inputs,
    reads the outputs ``outs`` and steps; returns those rows (bytes of the float64 outputs)."""
    u = recorded_inputs(reference, name, step, k_to - k_from, k0=k_from)
    names = list(u)
    in_vrs, out_vrs = inst.vrs(names), inst.vrs(outs)
    rows = []
    for j, k in enumerate(range(k_from, k_to + 1)):
        inst.fmu.setReal(in_vrs, [float(u[n][j]) for n in names])
        rows.append(np.array(inst.fmu.getReal(out_vrs)).tobytes())
        if k < k_to:
            inst.fmu.doStep(k * step, step)
    return rows


def recorded_outputs(reference, name: str, step: float, n_steps: int, k0: int = 0) -> dict[str, np.ndarray]:
    stride = grid_index(step)
    rows = slice(k0 * stride, (k0 + n_steps) * stride + 1, stride)
    return {port: column(reference, col)[rows] for port, col in OUTPUTS[name].items()}


def event_mask(times: np.ndarray, events: Sequence[float], step: float) -> np.ndarray:
    """True where a sample lies within one communication step of an event."""
    keep = np.ones(times.shape, dtype=bool)
    for te in events:
        keep &= np.abs(times - te) > step * (1.0 + 1e-9)
    return ~keep


def switch_times(times: np.ndarray, signal: np.ndarray) -> list[float]:
    """Times of the rows at which a piecewise-constant signal (a mode flag) changes."""
    idx = np.nonzero(np.diff(signal) != 0.0)[0]
    return [float(times[i + 1]) for i in idx] + [float(times[i]) for i in idx]


def crossing_times(times: np.ndarray, signal: np.ndarray, level: float) -> list[float]:
    """Both rows around each crossing of ``level`` by ``signal``."""
    s = np.sign(signal - level)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    return [float(times[i]) for i in idx] + [float(times[i + 1]) for i in idx]


# ----------------------------------------------------------------------------- FMPy
@dataclass
class LogRecord:
    status: int
    category: str
    message: str


class FmpyInstance:
    """One FMU instance in FMPy with its log messages captured (logging on)."""

    _extracted: dict[str, str] = {}

    def __init__(self, path: str | Path, instance_name: str = "instance"):
        path = str(path)
        self.model_description = read_model_description(path)
        if path not in FmpyInstance._extracted:
            unzip_dir = tempfile.mkdtemp(prefix="fmu_runs_")
            atexit.register(shutil.rmtree, unzip_dir, True)
            FmpyInstance._extracted[path] = extract(path, unzip_dir)
        self.messages: list[LogRecord] = []

        def logger(env, instance, status, category, message):
            self.messages.append(LogRecord(status, category.decode(errors="replace"),
                                           message.decode(errors="replace")))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        md = self.model_description
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.variables = {v.name: v for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=FmpyInstance._extracted[path],
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self._freed = False

    # convenience
    def vrs(self, names: Sequence[str]) -> list[int]:
        return [self.vr[n] for n in names]

    def set(self, values: Mapping[str, float]) -> None:
        self.fmu.setReal(self.vrs(list(values)), [float(v) for v in values.values()])

    def get(self, names: Sequence[str]) -> list[float]:
        return self.fmu.getReal(self.vrs(names))

    def initialize(self, start_time: float = 0.0, values: Mapping[str, float] | None = None) -> None:
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        if values:
            self.set(values)
        self.fmu.exitInitializationMode()

    def errors(self) -> list[LogRecord]:
        return [m for m in self.messages if m.status >= 3]

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            try:
                self.fmu.terminate()
            except FMICallException:
                pass
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


@dataclass
class Run:
    """A standalone run: time of each row, outputs by name, serialized states by step index."""

    time: np.ndarray
    outputs: dict[str, np.ndarray]
    states: dict[int, bytes] = field(default_factory=dict)
    messages: list[LogRecord] = field(default_factory=list)


def run_fmpy(path, inputs: Mapping[str, np.ndarray], step: float, n_steps: int, outputs: Sequence[str], *,
             k0: int = 0, start_values: Mapping[str, float] | None = None, read: str = "after_inputs",
             save_states_at: Sequence[int] = (), warm_start: "tuple[bytes, float] | None" = None,
             time_points: Sequence[float] | None = None) -> Run:
    """Step the FMU at ``path`` n_steps times with the zero-order-held ``inputs`` (arrays of
    n_steps + 1 values at t_k = (k0 + k) step); see the module docstring for the order of the
    calls. With ``read="after_inputs"`` row k holds the outputs at t_k after the inputs at t_k
    were set (k = 0..n_steps); with ``read="after_step"`` row k holds the outputs read right
    after the step to t_{k+1} (k = 0..n_steps-1), and ``time`` says so. ``save_states_at``:
    step indices k at which the serialized FMU state (before the inputs at t_k are set) is
    kept. ``warm_start``: (serialized state, its time) to start from instead of initializing
    (the FMU is initialized and the state then restored). ``time_points``: the n_steps + 1
    communication points as doubles (default (k0 + k) step); each step is then
    doStep(t_k, t_{k+1} - t_k), as libcosim computes it from integer nanoseconds."""
    names = list(inputs)
    arrays = [np.asarray(inputs[n], dtype=float) for n in names]
    for n, a in zip(names, arrays):
        assert a.size == n_steps + 1, (n, a.size, n_steps)
    t = [(k0 + k) * step for k in range(n_steps + 1)] if time_points is None else [float(v) for v in time_points]
    assert len(t) == n_steps + 1
    h = [step] * n_steps if time_points is None else [b - a for a, b in zip(t, t[1:])]
    with FmpyInstance(path) as inst:
        in_vrs = inst.vrs(names)
        out_vrs = inst.vrs(outputs)
        first = dict(zip(names, (float(a[0]) for a in arrays)))
        inst.initialize(t[0], {**(start_values or {}), **first})
        if warm_start is not None:
            state = inst.fmu.deSerializeFMUstate(warm_start[0])
            inst.fmu.setFMUstate(state)
            inst.fmu.freeFMUstate(state)
        fmu = inst.fmu
        rows = []
        states = {}
        columns = [a.tolist() for a in arrays]
        for k in range(n_steps + 1):
            if k in save_states_at:
                s = fmu.getFMUstate()
                states[k] = bytes(fmu.serializeFMUstate(s))
                fmu.freeFMUstate(s)
            fmu.setReal(in_vrs, [c[k] for c in columns])
            if read == "after_inputs":
                rows.append(fmu.getReal(out_vrs))
            if k == n_steps:
                break
            fmu.doStep(t[k], h[k])
            if read == "after_step":
                rows.append(fmu.getReal(out_vrs))
        messages = list(inst.messages)
    data = np.array(rows, dtype=float).reshape(len(rows), len(outputs))
    times = np.array(t if read == "after_inputs" else t[1:])
    return Run(times, {n: data[:, j] for j, n in enumerate(outputs)}, states, messages)


# ----------------------------------------------------------------------------- libcosim
def libcosim_time_points(step_ns: int, n_steps: int) -> list[float]:
    """The communication points libcosim passes to fmi2DoStep: integer nanoseconds converted
    to seconds as double(n) / 1e9 (std::chrono::duration_cast); the step size it passes is
    the difference of two such points (cosim::to_double_duration), not step_ns * 1e-9."""
    return [(k * step_ns) / 1e9 for k in range(n_steps + 1)]


def run_libcosim(path, inputs: Mapping[str, np.ndarray], step_ns: int, n_steps: int,
                 outputs: Sequence[str]) -> Run:
    """The same protocol in libcosim: the inputs at t_0 as initial values, then before each
    step k the inputs at t_k through an override manipulator; the outputs after each step
    from a last-value observer (row k: after the step to t_{k+1})."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = list(inputs)
    arrays = [np.asarray(inputs[n], dtype=float).tolist() for n in names]
    execution = CosimExecution.from_step_size(step_ns)
    slave = CosimLocalSlave(fmu_path=str(path), instance_name=md.modelName)
    index = execution.add_local_slave(slave)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    in_vrs = [vr[n] for n in names]
    out_vrs = [vr[n] for n in outputs]
    for r, a in zip(in_vrs, arrays):
        execution.real_initial_value(index, r, a[0])
    rows = []
    for k in range(n_steps):
        manipulator.slave_real_values(index, in_vrs, [a[k] for a in arrays])
        if not execution.step(1):
            raise RuntimeError(f"libcosim step {k} of {path} failed: {execution.status()}")
        rows.append(observer.last_real_values(index, out_vrs))
    execution.stop()
    del execution, slave, manipulator, observer
    data = np.array(rows, dtype=float).reshape(len(rows), len(outputs))
    times = np.arange(1, n_steps + 1) * (step_ns * 1e-9)
    return Run(times, {n: data[:, j] for j, n in enumerate(outputs)})


# ----------------------------------------------------------------------------- cached runs
_cache: dict[tuple, object] = {}


def shared(key: tuple, compute: Callable[[], object]) -> object:
    """``compute()`` once per test session for ``key`` (a tuple of str, int and float): kept in
    this process, and pickled into the session's build folder (``WETCLUTCH_BUILD_DIR``, made by
    tests/conftest.py for the session) under a lock of its own, so pytest-xdist's workers make
    each run once between them. Outside a test session (no build folder): this process only."""
    if key in _cache:
        return _cache[key]
    folder = os.environ.get("WETCLUTCH_BUILD_DIR")
    if not folder:
        _cache[key] = compute()
        return _cache[key]
    from fmu.filelock import exclusive_lock
    path = Path(folder) / "test-runs" / hashlib.sha256(repr(key).encode()).hexdigest()[:32]
    with exclusive_lock(path.with_suffix(".lock")):
        if path.with_suffix(".pickle").is_file():
            value = pickle.loads(path.with_suffix(".pickle").read_bytes())
        else:
            value = compute()
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
            os.replace(tmp, path.with_suffix(".pickle"))
    _cache[key] = value
    return value

#: full standalone runs keep the serialized FMU state every STATE_EVERY [s] (probe states
#: for the feedthrough tests, warm starts for windows)
STATE_EVERY = 0.01


def n_steps_of(reference, step: float, k0: int = 0, stop: float | None = None) -> int:
    """Communication steps of ``step`` from k0 step to ``stop`` (default: the end of the run)."""
    stride = grid_index(step)
    last = n_reference_rows(reference) - 1 if stop is None else grid_index(stop)
    return (last - k0 * stride) // stride


def output_names(path) -> list[str]:
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def component_run(built_fmus, reference, name: str, step: float) -> Run:
    """The standalone FMPy run of FMU ``name`` over the whole monolithic run on its recorded
    inputs (cached): every output of the FMU at t_k = k step, and the serialized state at
    every multiple of STATE_EVERY (taken before the inputs at that time are set)."""
    n = n_steps_of(reference, step)
    every = round(STATE_EVERY / step)
    return shared(("full", str(built_fmus[name]), name, step),
                  lambda: run_fmpy(built_fmus[name], recorded_inputs(reference, name, step, n), step, n,
                                   output_names(built_fmus[name]), save_states_at=range(0, n + 1, every)))


def state_at(built_fmus, reference, name: str, t: float, step: float = 1e-4) -> bytes:
    """The serialized state of FMU ``name`` at ``t`` (a multiple of STATE_EVERY) from its full run."""
    run = component_run(built_fmus, reference, name, step)
    return run.states[round(t / step)]


def window_run(built_fmus, reference, name: str, step: float, start: float, stop: float,
               warm_step: float) -> Run:
    """A standalone run of FMU ``name`` at ``step`` over [start, stop] (cached), started from
    the FMU's own state at ``start`` in its full run at ``warm_step`` (from its initial state
    when ``start`` is 0)."""
    def compute():
        k0 = round(start / step)
        n = n_steps_of(reference, step, k0, stop)
        warm = None if start == 0.0 else (state_at(built_fmus, reference, name, start, warm_step), start)
        return run_fmpy(built_fmus[name], recorded_inputs(reference, name, step, n, k0), step, n,
                        output_names(built_fmus[name]), k0=k0, warm_start=warm)
    return shared(("window", str(built_fmus[name]), name, step, start, stop, warm_step), compute)


def cross_check_runs(built_fmus, reference, name: str, step: float, stop: float | None = None) -> tuple[Run, Run]:
    """(FMPy run, libcosim run) of FMU ``name`` on the recorded inputs from t = 0 to ``stop``,
    outputs read after each step (libcosim's order), with the same communication points
    (those libcosim derives from integer nanoseconds); cached."""
    n = n_steps_of(reference, step, 0, stop)

    def compute():
        outs = output_names(built_fmus[name])
        inputs = recorded_inputs(reference, name, step, n)
        step_ns = round(step * 1e9)
        assert abs(step_ns * 1e-9 - step) < 1e-15
        fmpy_run = run_fmpy(built_fmus[name], inputs, step, n, outs, read="after_step",
                            time_points=libcosim_time_points(step_ns, n))
        cosim_run = run_libcosim(built_fmus[name], inputs, step_ns, n, outs)
        return fmpy_run, cosim_run
    return shared(("cross", str(built_fmus[name]), name, step, n), compute)

