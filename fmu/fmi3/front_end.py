"""The slave's side of the FMI 3.0 C front end (``fmu/fmi3/front/fmi3_front.c``).

pythonfmu3 drops the start time and tolerance of ``fmi3EnterInitializationMode``; the front end
keeps them for the instance whose call is in the model, and :func:`experiment` asks it for
them. The front end is the host's loaded ``<resources>/../binaries/x86_64-linux/<model>.so``,
opened with RTLD_NOLOAD (a copy that is not loaded is never loaded) and closed again at once;
without it (pythonfmu3's own library, a host that copied the library elsewhere) there is no
answer and the run starts at t = 0 s with the integrator's own tolerance.
"""
from __future__ import annotations

import _ctypes
import ctypes
import os
from pathlib import Path

#: the FMI 3.0 platform folder of the FMU's binaries
PLATFORM_DIR = "binaries/x86_64-linux"


def experiment(resources: str | None, model_identifier: str) -> tuple[float, float | None] | None:
    """(start time [s], tolerance [1] or None) of the fmi3EnterInitializationMode being
    called, or None without a front end."""
    if not resources or not hasattr(os, "RTLD_NOLOAD"):
        return None
    path = Path(resources).parent / PLATFORM_DIR / f"{model_identifier}.so"
    try:
        library = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    except OSError:
        return None
    try:
        ask = getattr(library, "fmuFmi3FrontEndExperiment", None)
        if ask is None:
            return None
        ask.restype = ctypes.c_int
        ask.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double)]
        start, defined, tolerance = ctypes.c_double(), ctypes.c_int(), ctypes.c_double()
        if not ask(ctypes.byref(start), ctypes.byref(defined), ctypes.byref(tolerance)):
            return None
        return start.value, (tolerance.value if defined.value else None)
    finally:
        _ctypes.dlclose(library._handle)
