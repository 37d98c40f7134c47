"""The compiled stepping loop of the master (optional CPython extension ``cosim.native._loop``).

What is compiled, and why
-------------------------
For cheap FMUs the master's cost per FMU step is Python: three ctypes calls (fmi2SetReal,
fmi2DoStep, fmi2GetReal, each ~0.7-1 us from Python), the gathers, the recorder's row and the
NaN/Inf check. ``_loop`` (``loop.c``) runs many base steps per Python call and calls the FMUs'
fmi2 functions through their C function pointers, so an FMU step costs what its three C calls
cost. It is the whole stepping loop of :class:`cosim.execution.Execution` for the in-process
FMUs: Jacobi and Gauss-Seidel (with its order), step multiples and their phases, hold
extrapolation, the linear transformations of the connections, the feedthrough refresh
(tolerance, bound of sweeps, skipping the components whose inputs did not change), the
recording rows and the NaN/Inf check of every Real output at every step.

The variable-step master (:class:`cosim.algorithm.variable_step.VariableStep`) keeps its policy
(estimate, accept/reject, step control, events) and its loop over the accepted points in Python;
each of its Jacobi steps (``VariableStep._sub``: the gather, the inputs set, the doSteps, the
outputs read, the feedthrough refresh) is one call into C (:class:`cosim.native.plan.SubLoop`,
``Loop.sub(k, H)``), and with rollback so are its FMU state saves and restores and each attempt of
step doubling (``Loop.save``, ``restore``, ``attempt``); the loop keeps their bookkeeping (doSteps,
saves, restores per component), read once when it returns.

It repeats the Python path operation by operation (:mod:`cosim.native.plan` writes its program
from the Python algorithm objects themselves), so results are bit for bit those of the Python
path, which stays the reference; the tests compare both with ``numpy.array_equal``.

When it runs
------------
``Execution(..., native="auto")`` (the default) uses it when the extension is importable and
its capability check (:func:`cosim.native.plan.unsupported`) accepts the run; ``native=True``
requires it (:class:`cosim.execution.NativeEngineError` says why not); ``native=False`` runs
Python. It runs exactly the algorithm classes of :data:`cosim.native.plan.ALGORITHMS` (Jacobi
and Gauss-Seidel, the variable step's Jacobi steps; a subclass or a plug-in runs in Python) with
hold extrapolation, exactly one :class:`cosim.observer.TimeSeriesObserver` (whose rows it writes)
beside observers that want no ``step`` events (the variable step: any observers, its loop is
Python's), and in-process :class:`cosim.fmi.slave.FMUSlave` s, FMI 2.0 or FMI 3.0 Co-Simulation
(:class:`cosim.fmi.fmi3_binding.FMI3Binding`: its per-type fmi3Set/Get<Type> plans with their conversions
and range checks, fmi3DoStep with its flags), and in-process Model Exchange ones, whose inputs and
outputs it sets and reads itself and whose step (the master's CVODE and its events) and states it
calls back in Python (:mod:`cosim.native.python_slaves`); not an isolated component in a worker
process, nor a slave whose class overrides a call the loop makes itself (a test or timing wrapper of
a Co-Simulation slave's step, of any slave's inputs or outputs); while the communication points in
nanoseconds fit 64-bit integers. ``run.json`` records the engine that ran and, when it was not native, why.

Statuses other than fmi2OK are handled by :class:`cosim.fmi.slave.FMUSlave`'s own handlers, called
back from C at the point where the Python path calls them, so errors, warnings, termination and
partial results are those of the Python path; for FMI 3.0 also terminateSimulation, an early
return and eventHandlingNeeded (``FMUSlave.step_status``: the binding's, then the
Co-Simulation strategy's event iteration).

The extension also holds CVODE's right-hand side and root function of a Model Exchange FMU in C
(``ME_RHS``, ``ME_ROOT``), which :mod:`cosim.fmi.me_integrator` gives the solver in both loops.

Building
--------
``setup.py`` declares the extension as optional: ``pip install .`` builds it where a C compiler
is present, ``python setup.py build_ext --inplace`` next to its source for an editable checkout.
Without it everything runs in Python (slower, same results).
"""
from __future__ import annotations

from types import ModuleType

__all__ = ["extension", "ENGINES", "PROGRAM_VERSION"]

#: the version of loop.c's interface: the layout of the program that :mod:`cosim.native.plan` writes and
#: loop.c reads, and of the ME callbacks' data (:mod:`cosim.fmi.me_integrator`); an extension built from
#: another version is not used
PROGRAM_VERSION = 6

#: values of Execution's ``native`` option and what ``cosim run --engine`` maps to them
ENGINES = {"auto": "auto", "native": True, "python": False}

_import_error: str | None = None


def extension() -> tuple[ModuleType | None, str | None]:
    """``(cosim.native._loop, None)``, or ``(None, why it is not available)``."""
    try:
        from . import _loop
    except ImportError as e:
        return None, (f"the extension cosim.native._loop is not built or does not load ({e}); build it with "
                      f"'python setup.py build_ext --inplace' (or pip install with a C compiler)")
    return _loop, None
