"""A generated standalone component compiled into a shared library and driven from Python
through ctypes (the API of ``wc_component.h``): the test harness of the generated C, and a
quick way to try it (``CModel.build("Vehicle", workdir)``).

Values in the units of the variables, times in s. A call that returns WC_ERROR raises
:class:`CModelError` with the component's message.
"""
from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

from fmu.shim import c_compiler
from fmu.standalone.c_cache import generated_c
from fmu.standalone.object_cache import compiled

__all__ = ["CModel", "CModelError", "compile_component", "CFLAGS"]

#: how the component is compiled: C99, no contraction into FMAs (bit-identity with Python); -O1:
#: the big generated files (the ShiftController's, the HydraulicUnit's) compile in half the
#: time of -O2, with the same results
CFLAGS = ("-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter", "-ffp-contract=off",
          "-shared", "-fPIC")


class CModelError(RuntimeError):
    """A call of the compiled component returned WC_ERROR (the message is the component's)."""


def compile_component(name: str, workdir: str | Path, timeout: float = 120.0) -> Path:
    """Generate component ``name`` into ``workdir`` (the generator's C as :func:`fmu.standalone.c_cache.generated_c`
    keeps it for the same sources) and compile it to ``workdir/<name>.so`` (its object compiled once for the
    same compiler and C, :func:`fmu.standalone.object_cache.compiled`)."""
    workdir = Path(workdir)
    kept = generated_c(name)
    shutil.copytree(kept, workdir, dirs_exist_ok=True)
    lib = workdir / f"{name}.so"
    cc = c_compiler("a standalone component")

    def run(cmd: list[str], doing: str = f"compiling {workdir / f'{name}_model.c'}") -> None:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if done.returncode:
            raise CModelError(f"{doing} failed:\n{done.stderr[-4000:]}")
    files = [p.name for p in kept.iterdir() if p.is_file()]
    obj = compiled(cc, [f for f in CFLAGS if f != "-shared"], workdir, f"{name}_model.c", files, run)
    run([*cc, "-shared", "-o", str(lib), str(obj), "-lm"], f"linking {lib}")
    return lib


class _Info(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p),
                *((f, ctypes.c_int) for f in ("n_parameters", "n_inputs", "n_outputs", "n_states", "n_indicators")),
                ("parameter_names", ctypes.POINTER(ctypes.c_char_p)),
                ("parameter_units", ctypes.POINTER(ctypes.c_char_p)),
                ("parameter_defaults", ctypes.POINTER(ctypes.c_double)),
                ("parameter_min", ctypes.POINTER(ctypes.c_double)),
                ("parameter_max", ctypes.POINTER(ctypes.c_double)),
                ("parameter_tunable", ctypes.POINTER(ctypes.c_int)),
                ("input_names", ctypes.POINTER(ctypes.c_char_p)),
                ("input_units", ctypes.POINTER(ctypes.c_char_p)),
                ("input_starts", ctypes.POINTER(ctypes.c_double)),
                ("output_names", ctypes.POINTER(ctypes.c_char_p)),
                ("output_units", ctypes.POINTER(ctypes.c_char_p)),
                ("output_averaged", ctypes.POINTER(ctypes.c_int)),
                ("state_names", ctypes.POINTER(ctypes.c_char_p)),
                ("state_units", ctypes.POINTER(ctypes.c_char_p)),
                ("state_nominals", ctypes.POINTER(ctypes.c_double)),
                ("sample_period", ctypes.c_double),
                ("instance_size", ctypes.c_size_t)]


class CModel:
    """One instance of a compiled component (``lib``: its shared library)."""

    def __init__(self, lib: str | Path):
        self.lib = ctypes.CDLL(str(lib))
        self.info = _Info.in_dll(self.lib, "WC_INFO")
        i = self.info

        def dec(p, k):
            return [p[j].decode() for j in range(k)]

        self.parameter_names = dec(i.parameter_names, i.n_parameters)
        self.input_names = dec(i.input_names, i.n_inputs)
        self.output_names = dec(i.output_names, i.n_outputs)
        self.state_names = dec(i.state_names, i.n_states)
        self.buffer = ctypes.create_string_buffer(i.instance_size)
        self.w = ctypes.cast(self.buffer, ctypes.c_void_p)
        L = self.lib
        for fn in ("wc_get_parameter", "wc_get_input", "wc_get_output", "wc_time", "wc_get_tolerance",
                   "wc_sample_period"):
            getattr(L, fn).restype = ctypes.c_double
        L.wc_set_input.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
        L.wc_set_tolerance.argtypes = [ctypes.c_void_p, ctypes.c_double]
        L.wc_set_parameter.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_char_p,
                                       ctypes.c_size_t]
        L.wc_initialize.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]
        L.wc_do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]
        L.wc_me_set_time.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self._msg = ctypes.create_string_buffer(1024)
        L.wc_reset(self.w)

    def _check(self, status: int) -> None:
        if status != 0:
            raise CModelError(self._msg.value.decode())

    # -- the API of wc_component.h
    def set_parameter(self, name: str, value: float) -> None:
        self._check(self.lib.wc_set_parameter(self.w, self.parameter_names.index(name), value, self._msg, 1024))

    def parameter(self, name: str) -> float:
        return self.lib.wc_get_parameter(self.w, self.parameter_names.index(name))

    def set_tolerance(self, rtol: float) -> None:
        self.lib.wc_set_tolerance(self.w, rtol)

    def initialize(self, t0: float = 0.0) -> None:
        self._check(self.lib.wc_initialize(self.w, t0, self._msg, 1024))

    def set_inputs(self, values: dict[str, float]) -> None:
        for name, v in values.items():
            self.lib.wc_set_input(self.w, self.input_names.index(name), float(v))

    def refresh(self) -> list[float]:
        """wc_refresh, then every output."""
        self._check(self.lib.wc_refresh(self.w, self._msg, 1024))
        return [self.lib.wc_get_output(self.w, i) for i in range(self.info.n_outputs)]

    def do_step(self, h: float) -> None:
        self._check(self.lib.wc_do_step(self.w, h, self._msg, 1024))

    @property
    def t(self) -> float:
        return self.lib.wc_time(self.w)

    def finished(self) -> bool:
        return bool(self.lib.wc_finished(self.w))

    def states(self) -> list[float]:
        x = (ctypes.c_double * max(1, self.info.n_states))()
        self.lib.wc_me_get_states(self.w, x)
        return list(x)[:self.info.n_states]

    def get_state(self) -> bytes:
        """The whole instance (the FMU state)."""
        return self.buffer.raw

    def set_state(self, raw: bytes) -> None:
        ctypes.memmove(self.buffer, raw, len(raw))

    # -- Model Exchange
    def me_set_time(self, t: float) -> None:
        self.lib.wc_me_set_time(self.w, t)

    def me_set_states(self, x) -> None:
        self.lib.wc_me_set_states(self.w, (ctypes.c_double * len(x))(*x))

    def me_derivatives(self) -> list[float]:
        dx = (ctypes.c_double * max(1, self.info.n_states))()
        self._check(self.lib.wc_me_derivatives(self.w, dx, self._msg, 1024))
        return list(dx)[:self.info.n_states]

    def me_indicators(self) -> list[float]:
        g = (ctypes.c_double * max(1, self.info.n_indicators))()
        self._check(self.lib.wc_me_event_indicators(self.w, g, self._msg, 1024))
        return list(g)[:self.info.n_indicators]

    def me_handle_events(self) -> bool:
        changed = ctypes.c_int(0)
        self._check(self.lib.wc_me_handle_events(self.w, ctypes.byref(changed), self._msg, 1024))
        return bool(changed.value)

    def me_completed_step(self) -> bool:
        enter = ctypes.c_int(0)
        self._check(self.lib.wc_me_completed_step(self.w, ctypes.byref(enter), self._msg, 1024))
        return bool(enter.value)
