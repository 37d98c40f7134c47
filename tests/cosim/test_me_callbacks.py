"""CVODE's right-hand side and root function of a Model Exchange FMU in C (cosim/native/loop.c me_rhs,
me_root; cosim.fmi.me_integrator.C_CALLBACKS) against the Python callbacks (Integrator.f, Integrator.g):
the same FMU calls in the same order, so the same rows bit for bit and the same solver work (right-hand
side and root evaluations counted by CVODE), FMI 2.0 and 3.0, state events, step events
(CompletedIntegratorStep), inputs; a warning status inside them logged and stepped over as in Python.
The failures and signals inside them: tests/cosim/test_me_faults.py and test_me_native.py (now through
the C callbacks)."""
from __future__ import annotations

import ctypes
import logging
import os
import signal
import threading
import time

import numpy as np
import pytest

import cfmu3_me_build
import cfmu_me_build
from cosim import SystemStructure, run
from cosim.fmi import me_integrator
from cosim.fmi.me_limits import MELimits
from cosim.fmi.slave import FMUSlave
from cosim.native import extension

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixtures (c_fmus: tests/conftest.py)
c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus

pytestmark = pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))


def system(ball, harmonic, feedthrough, gain):
    """The ball (a state event per bounce) and the harmonic oscillator (CompletedIntegratorStep) alone,
    the feedthrough with its input from a CS gain of the ball's height."""
    s = SystemStructure(name="me", start_time=0.0, stop_time=3.0, base_step=0.01)
    s.add_component("B", ball)
    s.add_component("H", harmonic)
    s.add_component("G", gain)
    s.connect("B.h", "G.u")
    if feedthrough is not None:
        s.add_component("F", feedthrough)
        s.connect("G.y", "F.u")
    return s


def both_callbacks(make, monkeypatch, **options):
    """(run with the Python callbacks, run with the C callbacks), the compiled loop in both."""
    out = []
    for c in (False, True):
        monkeypatch.setattr(me_integrator, "C_CALLBACKS", c)
        made = []
        init = me_integrator.Integrator.__init__

        def spy(self, *args, **kwargs):
            init(self, *args, **kwargs)
            made.append(self._native is not None)
        monkeypatch.setattr(me_integrator.Integrator, "__init__", spy)
        out.append(run(make(), tolerance=1e-10, **options))
        monkeypatch.setattr(me_integrator.Integrator, "__init__", init)
        assert made and set(made) == {c}
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_c_callbacks_give_the_python_callbacks_rows_and_solver_work(version, c_me_fmus, c_fmi3_me_fmus, c_fmus,
                                                                    monkeypatch):
    if version == 2:
        make = lambda: system(c_me_fmus["bouncing_ball"], c_me_fmus["harmonic"], c_me_fmus["feedthrough"],  # noqa: E731
                              c_fmus["gain"])
    else:
        make = lambda: system(c_fmi3_me_fmus["bouncing_ball3"], c_fmi3_me_fmus["harmonic3"], None,  # noqa: E731
                              c_fmus["gain"])
    py, c = both_callbacks(make, monkeypatch, feedthrough="refresh")
    assert py.status == c.status == "completed"
    assert py.table.data.tobytes() == c.table.data.tobytes()
    assert py.info["model_exchange"] == c.info["model_exchange"]
    stats = c.info["model_exchange"]["B"]["statistics"]
    assert stats["rhs_evaluations"] > 100 and stats["root_evaluations"] > 100 and stats["events"]["state"] == 6


def test_a_warning_inside_the_right_hand_side_is_logged_and_stepped_over(c_me_fmus, c_fmus, monkeypatch, caplog):
    """fmi2GetDerivatives returning fmi2Warning (with its values) once: a warning in the log, the run goes
    on, the rows of the Python callbacks."""
    init = me_integrator.Integrator.__init__
    keep = []

    def warning_once(self, fmi, raw, *args, **kwargs):
        comp, functions = raw
        if args[7] == "H":
            functions, calls = dict(functions), [0]
            real = functions["fmi2GetDerivatives"]

            def get_dx(cmp, dx, n):
                st = real(cmp, dx, n)
                calls[0] += 1
                return 1 if calls[0] == 10 else st
            functions["fmi2GetDerivatives"] = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p,
                                                               ctypes.POINTER(ctypes.c_double), ctypes.c_size_t)(get_dx)
            keep.append(functions)
        init(self, fmi, (comp, functions), *args, **kwargs)
    monkeypatch.setattr(me_integrator.Integrator, "__init__", warning_once)
    out = []
    for c in (False, True):
        monkeypatch.setattr(me_integrator, "C_CALLBACKS", c)
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            r = run(system(c_me_fmus["bouncing_ball"], c_me_fmus["harmonic"], None, c_fmus["gain"]), tolerance=1e-10)
        assert r.status == "completed"
        assert [m for m in caplog.messages if "fmi2GetDerivatives" in m and "fmi2Warning" in m], caplog.messages
        out.append(r)
    assert out[0].table.data.tobytes() == out[1].table.data.tobytes()


def test_a_signal_handler_that_raises_inside_the_c_callbacks_ends_the_step_with_its_exception(c_me_fmus):
    """A Python signal handler runs inside the C right-hand side (PyErr_CheckSignals there): one that
    raises KeyboardInterrupt (outside a run's stop handlers) ends a step CVODE spends in C with that
    exception, as the Python callbacks would, not with a SystemError. The feedthrough with its input
    bound (CVODE to the step's end in one call), a 1 us largest step over 1000 s: it would take hours."""
    slave = FMUSlave("F", c_me_fmus["feedthrough"], interface="ModelExchange")
    d = slave.description
    slave.instantiate()
    try:
        slave.setup_experiment(0.0, 1000.0, tolerance=1e-8)
        slave.set_me_limits(MELimits(solver_steps_per_step=10 ** 12))
        slave.set_max_step(1e-6)
        slave.enter_initialization_mode()
        slave.bind({"Real": (np.array([d.variable("u").vr]), np.ones(1))},
                   {"Real": (np.array([d.variable("y").vr]), np.zeros(1))})
        slave.exit_initialization_mode()
        assert slave.strategy._solver._native is not None      # the C callbacks

        def interrupt(signum, frame):
            raise KeyboardInterrupt
        old = signal.signal(signal.SIGUSR1, interrupt)
        timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGUSR1))
        started = time.monotonic()
        try:
            timer.start()
            with pytest.raises(KeyboardInterrupt):
                slave.do_step(0.0, 1000.0)
        finally:
            timer.cancel()
            signal.signal(signal.SIGUSR1, old)
        assert time.monotonic() - started < 30
        assert extension()[0].take_callback_error() is None       # taken once
    finally:
        slave.terminate()
        slave.free()
