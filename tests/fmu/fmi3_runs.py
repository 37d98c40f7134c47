"""Run the FMI 3.0 component FMUs (fmu/fmi3) in FMPy: shared by tests/fmu/test_fmu_fmi3.py,
tests/fmu/test_fmu_fmi3_cache.py and bench/fmi3_vs_fmi2.py.

:func:`built` gives the five FMUs of a test session, built once into the session's base
folder (each test module's ``fmi3_fmus`` fixture calls it: the second finds them fresh).
:class:`Fmi3Instance` is one FMI 3.0 Co-Simulation instance with its log captured;
:func:`run_fmi3` is the FMI 3.0 twin of :func:`fmu_runs.run_fmpy` on recorded inputs.
"""
from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

STEP = 1e-4   # the communication step of the component verification [s]
#: the front end's switch of the value cache, read when the model attaches (at instantiation)
CACHE_ENV = "FMU_VALUE_CACHE"


def built(tmp_path_factory) -> dict[str, Path]:
    """{name: path} of the five components as FMI 3.0 FMUs in the session's base folder."""
    from fmu.fmi3.build import ensure_built_fmi3
    return ensure_built_fmi3(tmp_path_factory.getbasetemp() / "fmus_fmi3")


@contextlib.contextmanager
def cache_switched(on: bool | None):
    """$FMU_VALUE_CACHE as ``on`` says for the instances made inside (None: as it is)."""
    old = os.environ.get(CACHE_ENV)
    if on is not None:
        os.environ[CACHE_ENV] = "1" if on else "0"
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(CACHE_ENV, None)
        else:
            os.environ[CACHE_ENV] = old


class Fmi3Instance:
    """An FMI 3.0 CS instance in FMPy with its log messages captured; ``cached``: the value
    cache on (True), off (False) or as $FMU_VALUE_CACHE says (None)."""

    def __init__(self, path, cached: bool | None = None):
        self.md = read_model_description(str(path))
        self._dir = tempfile.mkdtemp(prefix="fmi3_test_")
        self.messages: list[tuple[int, str]] = []
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzipped = extract(str(path), self._dir)
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="fmi3")
        with cache_switched(cached):
            self.fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message:
                                 self.messages.append((status, message.decode())))

    def vrs(self, names):
        return [self.vr[n] for n in names]

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == causality]

    def cache_info(self) -> dict:
        """fmuFrontEndCacheInfo of the instance: the counters as ints, ``reason`` as text."""
        fn = self.fmu.dll.fmuFrontEndCacheInfo
        fn.restype, fn.argtypes = ctypes.c_char_p, [ctypes.c_void_p]
        head, _, reason = fn(self.fmu.component).decode().partition(" reason=")
        info: dict = {key: int(value) for key, value in (item.split("=", 1) for item in head.split())}
        if reason:
            info["reason"] = reason
        return info

    def free(self, terminate: bool = True):
        if terminate:
            self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self._dir, ignore_errors=True)


def run_fmi3(path, inputs, n_steps, outputs, *, save_states_at=(), extra=(), warm=None, k0=0, cached=None):
    """The FMI 3.0 twin of :func:`fmu_runs.run_fmpy` (read after the inputs): the inputs at t_k
    set, the outputs (and ``extra`` variables, read after them) got, then fmi3DoStep(t_k, h).
    ``warm``: a serialized state restored after the initialization; ``cached``: as
    :class:`Fmi3Instance`. Returns (outputs [n+1, m], {k: serialized state})."""
    inst = Fmi3Instance(path, cached)
    fmu = inst.fmu
    names = list(inputs)
    columns = [np.asarray(inputs[n], dtype=float).tolist() for n in names]
    in_vrs, out_vrs, extra_vrs = inst.vrs(names), inst.vrs(outputs), inst.vrs(extra)
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64(in_vrs, [c[0] for c in columns])
    fmu.exitInitializationMode()
    if warm is not None:
        state = fmu.deserializeFMUState(warm)
        fmu.setFMUState(state)
        fmu.freeFMUState(state)
    rows, states = [], {}
    for k in range(n_steps + 1):
        if k in save_states_at:
            s = fmu.getFMUState()
            states[k] = bytes(fmu.serializeFMUState(s))
            fmu.freeFMUState(s)
        fmu.setFloat64(in_vrs, [c[k] for c in columns])
        rows.append(fmu.getFloat64(out_vrs))
        if extra_vrs:
            fmu.getFloat64(extra_vrs)
        if k == n_steps:
            break
        _, terminate, _, _ = fmu.doStep((k0 + k) * STEP, STEP)
        assert not terminate, f"{path}: terminateSimulation at step {k}"
    inst.free()
    return np.array(rows, dtype=float), states
