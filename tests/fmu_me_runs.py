"""Run our Model Exchange FMUs in FMPy (shared by tests/test_fmu_me*.py).

* the session fixtures ``me_fmus`` and ``both_fmus`` (assign them in a test module to use them):
  Gearset, Motor and Vehicle built by fmu.build with ``interface="me"`` / ``"both"``;
* :class:`MeInstance`: one instance through FMPy's low-level ``FMU2Model`` calls, logging on,
  the messages captured (as :class:`fmu_runs.FmpyInstance` does for Co-Simulation).
* :func:`me_component_run`: FMPy's own Model Exchange simulation (``simulate_fmu(...,
  fmi_type='ModelExchange')``, CVODE) of a component on the inputs recorded from the monolithic
  downshift, with the Co-Simulation protocol of ``tests/fmu_runs.py``: zero-order hold, the
  inputs at t_k from t_k on (an input event at each t_k), the outputs at t_k read after them.
"""
from __future__ import annotations

import atexit
import os
import ctypes
import shutil
import tempfile
from math import isclose
from pathlib import Path
from unittest import mock
from typing import Sequence

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy import simulation as fmpy_simulation
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

import fmu_runs as fr

#: relative tolerance of FMPy's CVODE in the component runs (absolute: rtol x nominal)
RTOL = 1e-8


@pytest.fixture(scope="session")
def me_fmus(built_fmus) -> dict[str, Path]:
    """Gearset, Motor and Vehicle built as Model Exchange FMUs: {name: path}; the ones the
    session fixture ``built_fmus`` has built into its ``me/`` folder (not built twice; the
    tests only read them)."""
    from fmu.build import ensure_built
    from wetclutch import systems
    return ensure_built(next(iter(built_fmus.values())).parent / systems.ME_SUBDIR, interface="me")


@pytest.fixture(scope="session")
def both_fmus() -> dict[str, Path]:
    """The same with both interfaces, in the session's build folder (``WETCLUTCH_BUILD_DIR``, shared
    by pytest-xdist's workers: built once, under fmu.build's lock)."""
    from fmu.build import ensure_built
    return ensure_built(Path(os.environ["WETCLUTCH_BUILD_DIR"]) / "test-fmus-both", interface="both")


class MeInstance:
    """One Model Exchange instance of the FMU at ``path`` in FMPy (logging on)."""

    _extracted: dict[str, str] = {}

    def __init__(self, path: str | Path, instance_name: str = "me", co_simulation: bool = False):
        """``co_simulation``: instantiate as Co-Simulation instead (FMPy's ``FMU2Slave``), with the
        modelIdentifier of whichever interface the modelDescription has."""
        path = str(path)
        md = self.model_description = read_model_description(path)
        if path not in MeInstance._extracted:
            unzip_dir = tempfile.mkdtemp(prefix="fmu_me_runs_")
            atexit.register(shutil.rmtree, unzip_dir, True)
            MeInstance._extracted[path] = extract(path, unzip_dir)
        self.messages: list[fr.LogRecord] = []

        def logger(env, instance, status, category, message):
            self.messages.append(fr.LogRecord(status, category.decode(errors="replace"),
                                              message.decode(errors="replace")))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.nx = len(md.derivatives)
        self.nz = md.numberOfEventIndicators
        identifier = (md.modelExchange or md.coSimulation).modelIdentifier
        cls = FMU2Slave if co_simulation else FMU2Model
        self.fmu = cls(guid=md.guid, unzipDirectory=MeInstance._extracted[path], modelIdentifier=identifier,
                       instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self._freed = False

    def set(self, values: dict[str, float]) -> None:
        self.fmu.setReal([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names: Sequence[str]) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def buffer(self, n: int):
        """A C array of n doubles (at least one)."""
        return (ctypes.c_double * max(n, 1))()

    def states(self) -> list[float]:
        x = self.buffer(self.nx)
        self.fmu.getContinuousStates(x, self.nx)
        return list(x[:self.nx])

    def derivatives(self) -> list[float]:
        dx = self.buffer(self.nx)
        self.fmu.getDerivatives(dx, self.nx)
        return list(dx[:self.nx])

    def indicators(self) -> list[float]:
        z = self.buffer(self.nz)
        self.fmu.getEventIndicators(z, self.nz)
        return list(z[:self.nz])

    def set_states(self, x: Sequence[float]) -> None:
        self.fmu.setContinuousStates((ctypes.c_double * self.nx)(*x), self.nx)

    def initialize(self, values: dict[str, float] | None = None) -> None:
        """Setup, initialization (with ``values``), the event iteration at t = 0 and
        continuous-time mode."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if values:
            self.set(values)
        self.fmu.exitInitializationMode()
        while self.fmu.newDiscreteStates()[0]:
            pass
        self.fmu.enterContinuousTimeMode()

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


def zoh_table(times: np.ndarray, inputs: dict[str, np.ndarray]) -> np.ndarray:
    """FMPy's input table of a zero-order hold: value k from t_k up to t_k+1, where value
    k + 1 starts (a repeated time is an input event in FMPy)."""
    t = np.repeat(times, 2)[1:]
    columns = [np.repeat(np.asarray(v, dtype=float), 2)[:-1] for v in inputs.values()]
    return np.array(list(zip(t, *columns)), dtype=[("time", float)] + [(n, float) for n in inputs])


def rows_after_events(result: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The row of ``result`` at each of ``times`` after the event there (the last row of
    that time: FMPy records before and after an event)."""
    idx = np.searchsorted(result["time"], times * (1.0 + 1e-12) + 1e-15, side="right") - 1
    assert np.allclose(result["time"][idx], times, rtol=0.0, atol=1e-12), "an output row is missing"
    return result[idx]


def _next_event(self, time):
    """FMPy's ``Input.nextEvent`` (the first input event time after ``time`` that is not close to
    it, else inf) found by bisection in the sorted event times: FMPy scans them from the first at
    every call, which is quadratic in the number of input events (a zero-order hold has one per
    step: about 30 s of the 15,000-step downshift went there). The same value, bit for bit."""
    if self.t is None:
        return float("Inf")
    events = self.t_events
    i = int(np.searchsorted(events, time, side="right"))       # the first event time > time
    while i < len(events) and isclose(events[i], time):
        i += 1
    return events[i] if i < len(events) else float("Inf")


def me_component_run(path, reference, name: str, step: float, outputs: Sequence[str]) -> fr.Run:
    """FMPy's Model Exchange run of the FMU at ``path`` (component ``name``) over the whole
    monolithic run on its recorded inputs held over ``step``: ``outputs`` at t_k = k step.

    One run per FMU and step in a session: it records every output of the FMU (recording does
    not change FMPy's integration) and is cached (:func:`fmu_runs.shared`), so the tests that look
    at other outputs of the same run share it."""
    def compute() -> fr.Run:
        n = fr.n_steps_of(reference, step)
        times = np.arange(n + 1) * step
        inputs = fr.recorded_inputs(reference, name, step, n)
        recorded = fr.output_names(path)
        with mock.patch.object(fmpy_simulation.Input, "nextEvent", _next_event):
            result = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=float(times[-1]),
                                  output_interval=step, input=zoh_table(times, inputs),
                                  relative_tolerance=RTOL, output=recorded)
        rows = rows_after_events(result, times)
        return fr.Run(times, {q: np.asarray(rows[q], dtype=float) for q in recorded})
    run = fr.shared(("me", str(path), name, step), compute)
    return fr.Run(run.time, {q: run.outputs[q] for q in outputs})
