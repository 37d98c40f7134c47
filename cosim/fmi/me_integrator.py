"""The ODE solver of a Model Exchange slave: SUNDIALS CVODE through FMPy's own binding.

:class:`Integrator` is FMPy's :class:`fmpy.sundials.CVodeSolver` (the solver ``simulate_fmu``
uses for ME: CVODE, BDF, dense Newton, root finding on the event indicators, absolute
tolerance = relative tolerance x each state's nominal from GetNominalsOfContinuousStates)
on one FMU instance, with its hot path of its own:

* the right-hand side and the root function call the FMU's raw SetTime, SetContinuousStates,
  GetDerivatives and GetEventIndicators functions (ctypes functions taken once, named by the FMI
  version's :class:`MEFunctions`: :data:`FMI2_FUNCTIONS`, :data:`FMI3_FUNCTIONS`) and check
  their status only when it is not OK; a failing FMI call is not lost in the
  ctypes callback: it is kept (``failure``), CVODE is told to stop (return value -1), and
  :meth:`Integrator.step` / :meth:`Integrator.advance` raise it;
* a step neither reads the states from the FMU before CVODE runs (CVODE integrates from its own
  state; :meth:`Integrator.reset` loads it from the FMU) nor allocates anything: the root flags
  and the returned time live in buffers made once;
* :meth:`Integrator.advance` takes one internal CVODE step (``CV_ONE_STEP``, never past a stop
  time) and :meth:`Integrator.interpolate` sets the FMU's states to CVODE's interpolant at an
  earlier time of that step (``CVodeGetDky``): the ME slave of an FMU without inputs integrates
  across communication points with them (:mod:`cosim.fmi.me_integration`);
* work statistics (internal steps, right-hand-side and root-function evaluations, Jacobian
  evaluations, error-test failures) summed over re-initializations (:meth:`statistics`);
* guards (:mod:`cosim.fmi.me_limits`): the nominals are checked before CVODE is made; a NaN or
  infinite derivative or event indicator is refused in the callback, naming the component, the
  state (or indicator) and the time; a stop signal (:data:`cosim.stop.SIGNALLED`) is
  honoured in the callbacks and after each CVode call (:class:`cosim.stop.StopSignal`); the
  internal steps of one communication step are bounded (:meth:`Integrator.begin_step`, a
  SlaveError naming the bound and CVODE's last step).

Times are in seconds; state units are the FMU's.
"""
from __future__ import annotations

import math
from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_bool, c_double, c_int, c_int64, c_long, c_size_t, c_void_p,
                    cast)
from dataclasses import dataclass

import numpy as np
from fmpy.sundials import CVodeSolver
from fmpy.sundials.cvode import CV_ROOT_RETURN, CVode, CVodeGetRootInfo, CVodeReInit, sundials_cvode
from fmpy.sundials.libraries import sundials_core
from fmpy.sundials.nvector_serial import N_VDestroy_Serial, N_VNew_Serial, NV_DATA_S
from fmpy.sundials.sundials_nvector import N_Vector
from fmpy.sundials.sundials_context import SUNContext_PushErrHandler
from fmpy.sundials.sundials_types import SUNContext, sunrealtype

from ..errors import SlaveError
from ..run_state import CALL
from ..stop import SIGNALLED, StopSignal
from .me_limits import MELimits, check_nominals, limit_names, non_finite_message

__all__ = ["Integrator", "MEFunctions", "FMI2_FUNCTIONS", "FMI3_FUNCTIONS", "SOLVER_NAME",
           "STEP_DONE", "STEP_AT_STOP", "STEP_AT_ROOT", "untyped"]

#: how run records name the solver
SOLVER_NAME = "CVODE (SUNDIALS, BDF, dense Newton) via fmpy.sundials"

#: what :meth:`Integrator.advance` returns: an internal step done, the stop time reached, a root found
STEP_DONE, STEP_AT_STOP, STEP_AT_ROOT = 0, 1, 2

_CV_NORMAL, _CV_ONE_STEP = 1, 2


@dataclass(frozen=True)
class MEFunctions:
    """The names of the Model Exchange functions of one FMI version (same arguments in FMI 2.0 and
    3.0), and the ctypes type of the Boolean flags of CompletedIntegratorStep."""

    set_time: str
    set_states: str
    get_derivatives: str
    get_event_indicators: str
    get_states: str
    get_nominals: str
    completed_step: str
    enter_event_mode: str
    enter_continuous_time_mode: str
    boolean: type


#: FMI 2.0's Model Exchange functions (fmi2Boolean is an int)
FMI2_FUNCTIONS = MEFunctions("fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetEventIndicators",
                             "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
                             "fmi2CompletedIntegratorStep", "fmi2EnterEventMode", "fmi2EnterContinuousTimeMode", c_int)
#: FMI 3.0's Model Exchange functions (fmi3Boolean is a C bool)
FMI3_FUNCTIONS = MEFunctions("fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
                             "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
                             "fmi3CompletedIntegratorStep", "fmi3EnterEventMode", "fmi3EnterContinuousTimeMode", c_bool)

_COUNTERS = {"steps": "CVodeGetNumSteps", "rhs_evaluations": "CVodeGetNumRhsEvals",
             "root_evaluations": "CVodeGetNumGEvals", "error_test_failures": "CVodeGetNumErrTestFails",
             "jacobian_evaluations": "CVodeGetNumJacEvals"}
_GETTERS = {}
for _key, _fname in _COUNTERS.items():
    _fn = getattr(sundials_cvode, _fname)
    _fn.argtypes = [c_void_p, POINTER(c_long)]
    _fn.restype = int
    _GETTERS[_key] = _fn
_SET_STOP_TIME = sundials_cvode.CVodeSetStopTime
_SET_STOP_TIME.argtypes = [c_void_p, sunrealtype]
_SET_STOP_TIME.restype = c_int
_GET_DKY = sundials_cvode.CVodeGetDky
_GET_DKY.argtypes = [c_void_p, sunrealtype, c_int, N_Vector]
_GET_DKY.restype = c_int
_SET_MAX_STEPS = sundials_cvode.CVodeSetMaxNumSteps
_SET_MAX_STEPS.argtypes = [c_void_p, c_long]
_SET_MAX_STEPS.restype = c_int
_GET_LAST_STEP = sundials_cvode.CVodeGetLastStep
_GET_LAST_STEP.argtypes = [c_void_p, POINTER(sunrealtype)]
_GET_LAST_STEP.restype = c_int
_CV_TOO_MUCH_WORK = -1
_CLEAR_ERR_HANDLERS = sundials_core.SUNContext_ClearErrHandlers
_CLEAR_ERR_HANDLERS.argtypes = [SUNContext]
_CLEAR_ERR_HANDLERS.restype = c_int
_SET_USER_DATA = sundials_cvode.CVodeSetUserData
_SET_USER_DATA.argtypes = [c_void_p, c_void_p]
_SET_USER_DATA.restype = c_int

#: CVODE's right-hand side and root function in C (cosim/native/loop.c me_rhs, me_root) when the compiled
#: extension is there; False: the Python callbacks :meth:`Integrator.f`, :meth:`Integrator.g` (the same
#: FMU calls in the same order: the same results; without the extension they are the ones used)
C_CALLBACKS = True


class _CCallbacks(Structure):
    """The user data of loop.c's me_rhs and me_root (its MECallbacks, field by field): the instance, the
    FMU's SetTime, SetContinuousStates, GetDerivatives and GetEventIndicators, SUNDIALS'
    N_VGetArrayPointer, the integrator's handler of what is not OK, and the sizes."""

    _fields_ = [("comp", c_void_p), ("set_time", c_void_p), ("set_x", c_void_p), ("get_dx", c_void_p),
                ("get_z", c_void_p), ("array", c_void_p), ("handler", c_void_p), ("nx", c_int64), ("nz", c_int64),
                ("discrete", c_int64)]


#: the handler's prototype: (which, status, t [s], values, n) -> 0 go on, -1 stop (loop.c me_handler_fn)
_HANDLER = CFUNCTYPE(c_int, c_int64, c_int64, c_double, c_void_p, c_int64)


def _compiled_callbacks():
    """The extension with me_rhs and me_root (cosim.native._loop), or None (not built, built from another
    version of loop.c, whose callbacks' data may be laid out otherwise, or C_CALLBACKS off)."""
    if not C_CALLBACKS:
        return None
    from ..native import PROGRAM_VERSION, extension
    module, _ = extension()
    if module is None or getattr(module, "PROGRAM_VERSION", None) != PROGRAM_VERSION:
        return None
    return module if hasattr(module, "ME_RHS") else None


def untyped(function):
    """The C function of the ctypes ``function`` as a prototype without argument types and returning
    int, for calls with ctypes objects made once (no conversion of the arguments per call: half the
    cost of a call of a few pointers). Every argument must be a ctypes object of the C type."""
    raw = CFUNCTYPE(c_int)(cast(function, c_void_p).value)
    raw.argtypes = None
    return raw


class _NoInput:
    """FMPy's solver applies an input signal in its root function; the master sets the inputs itself."""

    def apply(self, t, *args, **kwargs) -> None:
        pass


class Integrator(CVodeSolver):
    """CVODE on one ME FMU instance.

    ``fmi``: a callable ``fmi(function_name, *args)`` that calls the FMU's function and raises
    on a status worse than Warning; ``raw``: ``(component, functions)``, the instance handle and
    the FMU's ctypes functions by name (for the hot path, whose non-OK statuses go to
    ``check(function_name, status)``, which raises or logs like ``fmi``); ``nx``, ``nz``: numbers
    of states and event indicators; ``t0`` [s]: start; ``rtol``: relative tolerance;
    ``max_step`` [s]: largest internal step; ``names``: the FMI version's function names;
    ``component`` and ``states``: the names the refusals give; ``limits``: the bound of internal
    steps per communication step.
    """

    def __init__(self, fmi, raw, check, nx: int, nz: int, t0: float, rtol: float, max_step: float,
                 names: MEFunctions, component: str = "?", states: tuple[str, ...] = (),
                 limits: MELimits = MELimits()):
        self.failure: BaseException | None = None
        self.component, self.states = component, states
        self._max_steps = limits.solver_steps_per_step
        self._left, self._step_span = self._max_steps, (t0, t0)   # begin_step: steps left, the step [s]
        self._set_max = self._max_steps                        # CVODE's mxstep as last set
        self._nst, self._last_h = c_long(0), sunrealtype(0.0)
        if nx:                   # FMPy's CVodeSolver fails on them with "Call to CVode failed."
            nominals = (c_double * nx)()
            fmi(names.get_nominals, nominals, nx)
            check_nominals(component, states, list(nominals), t0, names.get_nominals)
        self.resets = 0
        self._totals = dict.fromkeys(_COUNTERS, 0)
        comp, functions = raw
        self._comp, self._check, self.names = comp, check, names
        self._set_time = functions[names.set_time]
        self._set_x = functions[names.set_states]
        self._get_dx = functions[names.get_derivatives]
        self._get_z = functions[names.get_event_indicators]
        native = self._native = _compiled_callbacks()
        if native is not None:        # FMPy hands CVODE CVRhsFn(self.f), CVRootFn(self.g): here C functions
            self.f, self.g = native.ME_RHS, native.ME_ROOT
        super().__init__(
            nx=nx, nz=nz,
            get_x=lambda p, n: fmi(names.get_states, p, n),
            set_x=lambda p, n: fmi(names.set_states, p, n),
            get_dx=lambda p, n: fmi(names.get_derivatives, p, n),
            get_z=lambda p, n: fmi(names.get_event_indicators, p, n),
            get_nominals=lambda p, n: fmi(names.get_nominals, p, n),
            set_time=lambda t: fmi(names.set_time, t),
            input=_NoInput(), startTime=t0, maxStep=max_step, relativeTolerance=rtol,
            maxNumSteps=self._max_steps)
        # only FMPy's handler (error_info, raised as one line), not SUNDIALS' default printing to stderr
        _CLEAR_ERR_HANDLERS(self.sunctx)
        SUNContext_PushErrHandler(self.sunctx, self.ehfun_, None)
        self.roots = np.zeros(max(nz, 1), dtype=np.int32)       # the root flags of the last root return
        self._roots_ptr = self.roots.ctypes.data_as(POINTER(c_int))
        self._tret = sunrealtype(0.0)
        self._tret_ref = byref(self._tret)
        self._dky = N_VNew_Serial(self.nx, self.sunctx)
        self._pdky = NV_DATA_S(self._dky)
        # interpolate's two calls, with their arguments made once
        self._dky_f, self._set_x_f = untyped(_GET_DKY), untyped(self._set_x)
        self._dky_args = (c_void_p(self.cvode_mem), c_int(0), self._dky)
        self._nst_f, self._nst_args = untyped(_GETTERS["steps"]), (c_void_p(self.cvode_mem), byref(self._nst))
        self._set_x_args = (c_void_p(comp), cast(self._pdky, c_void_p), c_size_t(self.nx))
        # reset's calls with their arguments made once: CVODE's counters, the FMU's states and nominals
        self._count = c_long(0)
        self._counters = [(key, untyped(fn), (c_void_p(self.cvode_mem), byref(self._count)))
                          for key, fn in _GETTERS.items()]
        self._reset_calls = [(names.get_states, untyped(functions[names.get_states]),
                              (c_void_p(comp), cast(self.px, c_void_p), c_size_t(self.nx))),
                             (names.get_nominals, untyped(functions[names.get_nominals]),
                              (c_void_p(comp), cast(self.pabstol, c_void_p), c_size_t(self.nx)))]
        if native is not None:
            self._use_c_callbacks(comp)

    def _use_c_callbacks(self, comp) -> None:
        """CVODE's user data for the C right-hand side and root function (loop.c me_rhs, me_root)."""
        self._handler = _HANDLER(self._callback_status)
        functions = (self._set_time, self._set_x, self._get_dx, self._get_z, sundials_core.N_VGetArrayPointer,
                     self._handler)
        self._cdata = _CCallbacks(comp, *[cast(f, c_void_p).value for f in functions], self.nx, self.nz,
                                  int(self.discrete))
        flag = _SET_USER_DATA(self.cvode_mem, cast(byref(self._cdata), c_void_p))
        if flag != 0:
            raise RuntimeError(f"CVodeSetUserData failed (code {flag})")

    def _callback_status(self, which: int, status: int, t: float, values, n: int) -> int:
        """What is not OK in the C callbacks (loop.c): the status of a call (``which`` 0-3: SetTime,
        SetContinuousStates, GetDerivatives, GetEventIndicators) or non-finite values among the ``n``
        derivatives (4) or event indicators (5) at ``values``, at ``t`` [s]; handled as :meth:`f` and
        :meth:`g` do: 0 go on (a warning), -1 stop CVODE with the error kept in :attr:`failure`."""
        try:
            names = self.names
            if which < 4:
                self._check((names.set_time, names.set_states, names.get_derivatives,
                             names.get_event_indicators)[which], status)
            elif which == 4:
                self._refuse_non_finite(list((c_double * n).from_address(values)), "the derivative of state",
                                        names.get_derivatives, t)
            else:
                self._refuse_non_finite(list((c_double * n).from_address(values)), "event indicator",
                                        names.get_event_indicators, t)
            return 0
        except BaseException as e:      # noqa: BLE001 -- re-raised by _cvode (also a KeyboardInterrupt)
            self.failure = e
            return -1

    # ---- the callbacks (ctypes, from CVODE)
    def f(self, t, y, ydot, user_data):
        try:
            if SIGNALLED.signum is not None:
                raise StopSignal(SIGNALLED.signum)
            comp = self._comp
            st = self._set_time(comp, t)
            if st:
                self._check(self.names.set_time, st)
            if self.discrete:
                np.ctypeslib.as_array(NV_DATA_S(ydot), (1,))[0] = 0.0
                return 0
            nx = self.nx
            st = self._set_x(comp, NV_DATA_S(y), nx)
            if st:
                self._check(self.names.set_states, st)
            dx = NV_DATA_S(ydot)
            st = self._get_dx(comp, dx, nx)
            if st:
                self._check(self.names.get_derivatives, st)
            total = sum(dx[:nx])
            if total - total != 0.0:            # a NaN or an infinity among them (or the sum overflowed)
                self._refuse_non_finite(dx[:nx], "the derivative of state", self.names.get_derivatives, t)
            return 0
        except BaseException as e:      # noqa: BLE001 -- re-raised by _cvode (also a KeyboardInterrupt)
            self.failure = e
            return -1

    def g(self, t, y, gout, user_data):
        try:
            if SIGNALLED.signum is not None:
                raise StopSignal(SIGNALLED.signum)
            comp = self._comp
            st = self._set_time(comp, t)
            if st:
                self._check(self.names.set_time, st)
            if not self.discrete:
                st = self._set_x(comp, NV_DATA_S(y), self.nx)
                if st:
                    self._check(self.names.set_states, st)
            nz = self.nz
            st = self._get_z(comp, gout, nz)
            if st:
                self._check(self.names.get_event_indicators, st)
            total = sum(gout[:nz])
            if total - total != 0.0:
                self._refuse_non_finite(gout[:nz], "event indicator", self.names.get_event_indicators, t)
            return 0
        except BaseException as e:      # noqa: BLE001 -- re-raised by _cvode (also a KeyboardInterrupt)
            self.failure = e
            return -1

    def _refuse_non_finite(self, values: list[float], what: str, function: str, t: float) -> None:
        """SlaveError for the first non-finite value of ``values`` (none: a sum that overflowed, no error)."""
        for i, v in enumerate(values):
            if not math.isfinite(v):
                if what.startswith("the derivative"):
                    state = self.states[i] if i < len(self.states) else f"#{i}"
                    what, variable = f"{what} '{state}'", state
                else:
                    what, variable = f"{what} {i} (of {len(values)})", None
                raise SlaveError(non_finite_message(self.component, what, v, t, function), self.component, variable)

    # ---- integration
    def begin_step(self, t: float, t_end: float) -> None:
        """A communication step from ``t`` to ``t_end`` [s] begins: its internal steps are counted
        from here against the bound (``limits.solver_steps_per_step``)."""
        self._left = self._max_steps
        self._step_span = (t, t_end)

    def _steps_since_reset(self) -> int:
        """CVODE's count of internal steps since the last (re-)initialization."""
        self._nst_f(*self._nst_args)
        return self._nst.value

    def _too_much_work(self) -> SlaveError:
        _GET_LAST_STEP(self.cvode_mem, byref(self._last_h))
        t, t_end = self._step_span
        flag = limit_names()["solver_steps_per_step"]
        return SlaveError(f"component '{self.component}': more than {self._max_steps} solver steps in the "
                          f"communication step from t = {t:.9g} s to {t_end:.9g} s (CVODE at t = "
                          f"{self._tret.value:.9g} s, last internal step {self._last_h.value:.3g} s); the model "
                          f"may oscillate fast or be discontinuous without an event indicator ({flag} raises "
                          f"the bound)", self.component)

    def _cvode(self, t_out: float, task: int) -> int:
        """One CVode call (``task`` CV_NORMAL or CV_ONE_STEP) within what the communication step has
        left of its internal steps: a CV_ONE_STEP call takes one, a CV_NORMAL call is counted by CVODE."""
        self.failure = None
        left = self._left
        if left <= 0:
            raise self._too_much_work()
        if task == _CV_ONE_STEP:
            self._left = left - 1
            flag = CVode(self.cvode_mem, t_out, self.x, self._tret_ref, task)
        else:
            if left != self._set_max:       # what this communication step has left, for this call
                _SET_MAX_STEPS(self.cvode_mem, left)
                self._set_max = left
            before = self._steps_since_reset()
            flag = CVode(self.cvode_mem, t_out, self.x, self._tret_ref, task)
            self._left = left - (self._steps_since_reset() - before)
        if self.failure is not None:
            raise self.failure
        if flag < 0 and self._native is not None:
            error = self._native.take_callback_error()      # a signal handler's, inside the C callbacks
            if error is not None:
                raise error
        if SIGNALLED.signum is not None:
            raise StopSignal(SIGNALLED.signum)
        if flag == _CV_TOO_MUCH_WORK:
            raise self._too_much_work()
        if flag < 0:
            raise RuntimeError("CVode error (code %s) in module %s, function %s: %s" % self.error_info)
        if flag == CV_ROOT_RETURN:
            CVodeGetRootInfo(self.cvode_mem, self._roots_ptr)
        return flag

    def load_states(self) -> None:
        """Set the FMU's states to CVODE's last returned solution (at :meth:`advance`'s time)."""
        if not self.discrete:
            st = self._set_x(self._comp, self.px, self.nx)
            if st:
                self._check(self.names.set_states, st)

    def step(self, t: float, t_next: float) -> tuple[bool, np.ndarray, float]:
        """Integrate from ``t`` toward ``t_next`` [s]: ``(root found, root flags per indicator, time
        reached)``; the FMU's states are set to the result (the flags are a buffer: valid until the
        next step). Re-raises a failing FMI call of the callbacks."""
        flag = self._cvode(t_next, _CV_NORMAL)
        self.load_states()
        return flag > 0, self.roots, self._tret.value

    def advance(self, t_out: float, t_stop: float) -> tuple[int, float]:
        """One internal CVODE step, never past ``t_stop`` [s]: ``(STEP_DONE, STEP_AT_STOP or
        STEP_AT_ROOT, time reached)``; the FMU's states are not set (:meth:`load_states`,
        :meth:`interpolate`); at a root, :attr:`roots` has the flags. ``t_out`` [s], the next time
        an output is wanted, sizes CVODE's first step after a (re-)initialization, as a call that
        stops there (FMPy's loop) would."""
        _SET_STOP_TIME(self.cvode_mem, t_stop)
        return self._cvode(t_out, _CV_ONE_STEP), self._tret.value

    def interpolate(self, t: float) -> None:
        """Set the FMU's states to CVODE's interpolant at ``t`` [s], within the last internal step."""
        if self.discrete:
            return
        mem, k, dky = self._dky_args
        flag = self._dky_f(mem, c_double(t), k, dky)
        if flag < 0:
            raise RuntimeError(f"CVodeGetDky at t = {t!r} s failed (code {flag}): the time is outside "
                               f"the last internal step")
        st = self._set_x_f(*self._set_x_args)
        if st:
            self._check(self.names.set_states, st)

    def reset(self, time: float) -> None:
        """Re-initialize CVODE at ``time`` [s] from the FMU's states and nominals (after an event,
        an input change or a restored FMU state): FMPy's ``CVodeSolver.reset`` with its calls' arguments
        made once (GetContinuousStates, GetNominalsOfContinuousStates with their status checked, the
        absolute tolerances, CVodeReInit)."""
        self._accumulate()
        self.resets += 1
        if not self.discrete:
            for name, f, args in self._reset_calls:
                CALL.now = (self.component, name)
                st = f(*args)
                if st:
                    self._check(name, st)
            self.npabstol *= self.reltol
        CVodeReInit(self.cvode_mem, time, self.x)

    def _accumulate(self) -> None:
        """CVODE's counters since the last (re-)initialization added to the totals."""
        totals, count = self._totals, self._count
        for key, f, args in self._counters:
            if f(*args) == 0:
                totals[key] += count.value

    def statistics(self) -> dict[str, int]:
        """The solver's work so far: counters summed over all re-initializations, and ``resets``."""
        out = dict(self._totals)
        n = c_long(0)
        for key, fn in _GETTERS.items():
            if fn(self.cvode_mem, byref(n)) == 0:
                out[key] += n.value
        out["resets"] = self.resets
        return out

    def __del__(self):
        dky = getattr(self, "_dky", None)
        if dky is not None:
            N_VDestroy_Serial(dky)
            self._dky = None
        if hasattr(self, "cvode_mem"):       # not when refused before CVODE was made (check_nominals)
            super().__del__()
