"""The ODE solver of a Model Exchange slave: SUNDIALS CVODE through FMPy's own binding.

:class:`Integrator` is FMPy's :class:`fmpy.sundials.CVodeSolver` (the solver ``simulate_fmu``
uses for ME: CVODE, BDF, dense Newton, root finding on the event indicators, absolute
tolerance = relative tolerance x each state's nominal from fmi2GetNominalsOfContinuousStates)
driven through the FMU's raw fmi2 functions, with three additions:

* a failing FMI call inside the right-hand side or the root function is not lost in the ctypes
  callback: it is kept (``failure``) and CVODE is told to stop (return value -1);
* work statistics (internal steps, right-hand-side and root-function evaluations, Jacobian
  evaluations, error-test failures) summed over re-initializations (:meth:`statistics`);
* the maximum number of internal steps per call is :data:`MAX_STEPS_PER_CALL`.

Times are in seconds; state units are the FMU's.
"""
from __future__ import annotations

from ctypes import POINTER, byref, c_long, c_void_p

from fmpy.sundials import CVodeSolver
from fmpy.sundials.cvode import sundials_cvode

__all__ = ["Integrator", "MAX_STEPS_PER_CALL", "SOLVER_NAME"]

#: internal CVODE steps allowed per communication step (per call of CVode)
MAX_STEPS_PER_CALL = 1_000_000

#: how run records name the solver
SOLVER_NAME = "CVODE (SUNDIALS, BDF, dense Newton) via fmpy.sundials"

_COUNTERS = {"steps": "CVodeGetNumSteps", "rhs_evaluations": "CVodeGetNumRhsEvals",
             "root_evaluations": "CVodeGetNumGEvals", "error_test_failures": "CVodeGetNumErrTestFails",
             "jacobian_evaluations": "CVodeGetNumJacEvals"}
_GETTERS = {}
for _key, _fname in _COUNTERS.items():
    _fn = getattr(sundials_cvode, _fname)
    _fn.argtypes = [c_void_p, POINTER(c_long)]
    _fn.restype = int
    _GETTERS[_key] = _fn


class _NoInput:
    """FMPy's solver applies an input signal in its root function; the master sets the inputs itself."""

    def apply(self, t, *args, **kwargs) -> None:
        pass


class Integrator(CVodeSolver):
    """CVODE on one ME FMU instance.

    ``fmi``: a callable ``fmi(function_name, *args)`` that calls the FMU's fmi2 function and raises
    on a status worse than fmi2Warning; ``nx``, ``nz``: numbers of states and event indicators;
    ``t0`` [s]: start; ``rtol``: relative tolerance; ``max_step`` [s]: largest internal step.
    """

    def __init__(self, fmi, nx: int, nz: int, t0: float, rtol: float, max_step: float):
        self.failure: BaseException | None = None
        self.resets = 0
        self._totals = dict.fromkeys(_COUNTERS, 0)
        super().__init__(
            nx=nx, nz=nz,
            get_x=lambda p, n: fmi("fmi2GetContinuousStates", p, n),
            set_x=lambda p, n: fmi("fmi2SetContinuousStates", p, n),
            get_dx=lambda p, n: fmi("fmi2GetDerivatives", p, n),
            get_z=lambda p, n: fmi("fmi2GetEventIndicators", p, n),
            get_nominals=lambda p, n: fmi("fmi2GetNominalsOfContinuousStates", p, n),
            set_time=lambda t: fmi("fmi2SetTime", t),
            input=_NoInput(), startTime=t0, maxStep=max_step, relativeTolerance=rtol,
            maxNumSteps=MAX_STEPS_PER_CALL)

    def f(self, t, y, ydot, user_data):
        try:
            return super().f(t, y, ydot, user_data)
        except Exception as e:          # noqa: BLE001 -- re-raised by step()
            self.failure = e
            return -1

    def g(self, t, y, gout, user_data):
        try:
            return super().g(t, y, gout, user_data)
        except Exception as e:          # noqa: BLE001 -- re-raised by step()
            self.failure = e
            return -1

    def step(self, t: float, t_next: float) -> tuple[bool, object, float]:
        """Integrate from ``t`` toward ``t_next`` [s]: ``(root found, roots per indicator, time reached)``;
        the FMU's states are set to the result. Re-raises a failing FMI call of the callbacks."""
        self.failure = None
        try:
            out = super().step(t, t_next)
        except RuntimeError:
            if self.failure is not None:
                raise self.failure from None
            raise
        if self.failure is not None:
            raise self.failure
        return out

    def reset(self, time: float) -> None:
        """Re-initialize CVODE at ``time`` [s] from the FMU's states and nominals (after an event,
        an input change or a restored FMU state)."""
        self._accumulate()
        self.resets += 1
        super().reset(time)

    def _accumulate(self) -> None:
        n = c_long(0)
        for key, fn in _GETTERS.items():
            if fn(self.cvode_mem, byref(n)) == 0:
                self._totals[key] += n.value

    def statistics(self) -> dict[str, int]:
        """The solver's work so far: counters summed over all re-initializations, and ``resets``."""
        out = dict(self._totals)
        n = c_long(0)
        for key, fn in _GETTERS.items():
            if fn(self.cvode_mem, byref(n)) == 0:
                out[key] += n.value
        out["resets"] = self.resets
        return out
