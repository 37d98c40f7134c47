"""Advance a flattened system over communication steps with its inputs held.

This is the integrator a co-simulation slave (an FMU) uses for its block: it
restarts from plain arrays at every step, so its whole state (continuous
states, block memory, time, step-size guess, last indicators, step averages)
can be saved and restored bit for bit.

Method: RODAS3 (Sandu et al. 1997), a 4-stage, stiffly accurate, L-stable
Rosenbrock method of order 3 with an embedded order-2 error estimate,
with adaptive sub-steps and a Jacobian by forward differences (or an analytic
one from a :class:`Kernel`, when the component provides one). Within a
communication step the inputs are constant, so the right-hand side is treated
as autonomous. The step works on plain lists of floats (a hand-written LU with
partial pivoting of the state block of the iteration matrix; the quadrature
states feed back nowhere, so their rows are solved explicitly): for the few
states of a component numpy's per-call overhead would cost more than the
arithmetic.

* **Sampled blocks** are sampled at their instants k * period; an instant
  must coincide with the start of a step (a host refuses a step that does not
  divide the period). Re-sampling at the same instant with new inputs (an
  initialization fixed point, a Gauss-Seidel iteration) starts again from the
  memory before the first sample at that instant.
* **State events** inside a step are located by a secant (Illinois) search
  on the sub-step length and handed to the block; crossings caused by a jump
  of the inputs between steps are detected at the start of the next step.
* **Step averages**: chosen outputs can be reported as their mean over the
  step just taken, integrated as quadrature states appended to the states
  (left out of the error norm), e.g. ringing pack forces that a sampled
  output would alias.
* **Compiled sub-steps**: a kernel may bring the whole sub-step loop in
  compiled code (``Kernel.native_integrate``, e.g. the hydraulic unit's,
  ``blocks/native/hydraulic.c``); any other stepper runs it in the generic
  compiled loop (``blocks/native/stepper.c``, where it is built), which calls
  back into Python only for the model (the right-hand side, the event
  indicators, an analytic Jacobian) and does the rest (difference Jacobian,
  LU, stages, error norm, step-size control) in C in the Python code's
  floating-point operation order. Either runs up to the end of the step or up
  to the sub-step that would cross an event indicator, which the Python loop
  then takes, so events are located and handled here on both paths and the
  results and step-size guess are bit for bit those of the Python loop (the
  statistics too with the generic loop; a kernel's own loop counts the
  announced sub-step's work twice). A kernel with its own ``solver`` and no
  ``native_integrate`` stays in Python: the C LU would not round as its
  solver does. ``native=False`` (or :data:`NATIVE` False at construction)
  runs everything in Python, the reference.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import native as extensions
from .core import BlockError, copy_memory
from .system import FlatSystem

#: the default of ``Stepper(native=None)``: compiled sub-steps where they are available
NATIVE = True


class StepperError(BlockError):
    """The integration of a step failed (step size underflow, too many events)."""


@dataclass
class StepperStats:
    n_steps: int = 0          # communication steps
    n_substeps: int = 0       # accepted sub-steps
    n_rejected: int = 0
    n_rhs: int = 0
    n_jacobians: int = 0
    n_events: int = 0

    def as_dict(self) -> dict:
        return dict(vars(self))


class Kernel:
    """What a flattened system may provide to integrate faster (duck-typed; see
    ``blocks/library/hydraulic_fast.py``), all on plain lists of floats:

    * ``prepare()``: called at the start of each step, before any other call: read the
      parameters' derived constants and the inputs, which are held over the step;
    * ``rhs(t, y)``: dx/dt of the n states followed by the averaged outputs, for
      ``y`` = states (+ quadrature states, ignored); must equal the flattened system's;
    * ``jacobian(t, y)`` (optional): d rhs / dx as n + n_averaged rows of n columns;
    * ``solver(J, h)`` (optional, with ``jacobian``): a function r -> k solving
      (I/(h/2) - J) k = r for this J (e.g. by elimination for the Jacobian's sparsity);
    * ``event_indicators(t, y)`` (optional): the flattened system's indicators.
    * ``native_integrate(t, y, t_end, h_guess, rtol, atol, max_substeps)`` (optional, None or
      absent: not used): the stepper's adaptive sub-step loop (:meth:`Stepper._integrate`'s
      Python loop: the same RODAS3, error norm, step-size control, rejection, underflow and
      sub-step limit) in compiled code, for the kernel's ``rhs``, ``jacobian``, ``solver`` and
      ``event_indicators`` and the block modes as they are at the call. ``y`` and ``atol`` are
      as in the stepper (states + quadrature states; one atol per state), ``h_guess`` the
      stepper's step-size guess (0: none). It returns ``(status, t, y, h, h_guess, n_substeps,
      n_rejected, n_rhs, n_jacobians)``: ``h_guess`` as the Python loop would leave it, the
      counts of this call, and status 0: reached ``t_end``; 1: the next sub-step, of size ``h``,
      would take an indicator from > 0 to <= 0: ``t``, ``y`` are its start and the stepper takes
      that sub-step itself (locating the event); 2: step size underflow at ``t`` (``h`` the
      rejected size); 3: more than ``max_substeps`` sub-steps at ``t``. Without it the stepper
      runs its generic compiled loop with ``rhs``, ``jacobian`` and ``event_indicators`` as
      callbacks (see the module docstring), unless the kernel has a ``solver``.
    """

    def prepare(self) -> None: ...

    def rhs(self, t: float, y: list) -> list: ...


class Stepper:
    """Integrates ``flat`` from step to step; see the module docstring.

    ``averaged`` lists signal slots reported as step averages. ``rtol`` and the
    per-state ``atol`` (default: the states' declared ``abs_tol``) control the
    sub-step size. ``kernel`` (a :class:`Kernel`) replaces the flattened system's
    right-hand side (and the difference-quotient Jacobian) inside the step, and with a
    ``native_integrate`` the Python sub-step loop except at events. ``native``: use compiled
    sub-steps where available (None: :data:`NATIVE`); see :attr:`native`.
    """

    def __init__(self, flat: FlatSystem, *, rtol: float = 1e-6, atol: Sequence[float] | None = None,
                 averaged: Sequence[int] = (), max_substeps: int = 100_000, max_events: int = 100,
                 kernel=None, native: bool | None = None):
        self.flat = flat
        self.rtol = float(rtol)
        n = flat.n_states
        self.atol = np.array(flat.state_abs_tolerances(1e-8) if atol is None else atol, dtype=float)
        if self.atol.shape != (n,):
            raise ValueError(f"atol has {self.atol.size} values for {n} states")
        self.averaged = list(averaged)
        #: typical magnitude of each state for the difference quotients: its declared
        #: nominal, else the size at which its absolute tolerance is 1e-6 relative
        self._atol = [float(a) for a in self.atol]
        self._scale = [float(spec.nominal) if spec.nominal else 1e6 * a for spec, a in
                       zip((sp for lf in flat.leaves for sp in lf.block.state_specs.values()), self._atol)]
        self.max_substeps = max_substeps
        self.max_events = max_events
        self.stats = StepperStats()
        self.t = 0.0
        self.x: list[float] = []
        self.h_guess = 0.0
        self.averages: list[float] = []
        self.g_last: list[float] = []
        self._sampled_at: float | None = None
        self._pre_sample_memory: dict | None = None
        self._periods = [(leaf, leaf.block.sample_period) for leaf in flat.sampled]
        self._use_native = NATIVE if native is None else bool(native)
        self.set_kernel(kernel)

    @property
    def native(self) -> bool:
        """Whether the sub-steps run compiled where they can (the kernel's ``native_integrate``,
        else the generic loop of ``blocks.native._stepper`` where it is built and applies); set it
        to switch from the next step on (e.g. to compare with the Python path in one process)."""
        return self._use_native

    @native.setter
    def native(self, on: bool) -> None:
        self._use_native = bool(on)
        self.set_kernel(self._kernel)

    def set_kernel(self, kernel) -> None:
        """Use ``kernel`` (see :class:`Kernel`) for the right-hand side, and for the Jacobian,
        the event indicators and the sub-step loop where it provides them; None: the flattened
        system."""
        self._kernel = kernel
        self._analytic = kernel is not None and callable(getattr(kernel, "jacobian", None))
        self._kernel_events = kernel is not None and callable(getattr(kernel, "event_indicators", None))
        self._kernel_solver = self._analytic and callable(getattr(kernel, "solver", None))
        #: the model as the sub-step loops call it: dx/dt (+ averaged outputs), indicators
        self._model_rhs = kernel.rhs if kernel is not None else self._system_rhs
        self._model_indicators = kernel.event_indicators if self._kernel_events else self._system_indicators
        self._native = self._compiled_loop(kernel)

    def _compiled_loop(self, kernel):
        """The compiled sub-step loop for ``kernel`` (the ``native_integrate`` signature of
        :class:`Kernel`), or None: the Python loop."""
        if not self._use_native or self.flat.n_states == 0:    # nothing to integrate
            return None
        own = getattr(kernel, "native_integrate", None) if kernel is not None else None
        if callable(own):
            return own
        module = None if self._kernel_solver else extensions.stepper()
        if module is None:
            return None
        flat = self.flat
        return functools.partial(module.integrate, self._model_rhs, kernel.jacobian if self._analytic else None,
                                 self._model_indicators if flat.n_events else None, flat.n_events, self._scale)

    # ------------------------------------------------------------ lifecycle
    def initialize(self, t0: float) -> None:
        """Initial state at ``t0`` from the blocks (parameters as currently set)."""
        for leaf in self.flat.leaves:
            leaf.block.memory = leaf.block.initial_memory()
        self.t = float(t0)
        self.x = self.flat.initial_state()
        self.h_guess = 0.0
        self._sampled_at = None
        self._pre_sample_memory = None
        sig = self.flat.evaluate(self.t, self.x)
        self.averages = [sig[s] for s in self.averaged]
        self.g_last = self.flat.event_indicators(self.t, self.x) if self.flat.n_events else []

    def due_at(self, t: float) -> list:
        """The sampled leaves with an instant at ``t``."""
        return [leaf for leaf, period in self._periods if _is_multiple(t, period)]

    def sample(self, t: float) -> None:
        """Sample the blocks due at ``t`` with the current inputs (again from the
        pre-sample memory if they were already sampled at this instant)."""
        if not self._periods:      # no sampled block (most components: at every refresh)
            return
        due = self.due_at(t)
        if not due:
            return
        if self._sampled_at == t:
            self.flat.set_memory(self._pre_sample_memory)
        else:
            self._pre_sample_memory = self.flat.get_memory()
            self._sampled_at = t
        self.flat.sample(t, self.x, due)

    def outputs(self) -> list[float]:
        """All signals at the current time, step averages in place of the averaged slots."""
        sig = self.flat.evaluate(self.t, self.x)
        for slot, value in zip(self.averaged, self.averages):
            sig[slot] = value
        return sig

    # ------------------------------------------------------------ stepping
    def advance(self, h: float) -> None:
        """Integrate from ``self.t`` to ``self.t + h`` with the inputs held."""
        if not (h > 0.0 and math.isfinite(h)):     # an infinite step would never end
            raise StepperError(f"step size {h!r} must be positive and finite")
        t0, t_end = self.t, self.t + h
        for leaf, period in self._periods:
            k_next = math.floor(t0 / period + 1e-9) + 1
            if k_next * period < t_end - 1e-9 * period:
                raise StepperError(f"block '{leaf.path}' samples every {period:g} s: the step "
                                   f"[{t0:.9g}, {t_end:.9g}] s contains the sample instant "
                                   f"{k_next * period:.9g} s; use a step that divides the period")
        self.sample(t0)  # again if already sampled: the inputs may have changed since
        if self._kernel is not None:
            self._kernel.prepare()      # the parameters and the inputs held over this step
        self._fire_crossed_by_inputs()
        n = self.flat.n_states
        t = t0
        if n == 0:
            # no continuous state: the outputs are constant over the step
            sig = self.flat.evaluate(t0, self.x)
            y = [sig[s] * h for s in self.averaged]
            t = t_end
        else:
            # the step averages are integrated as quadrature states appended to x
            y = [float(v) for v in self.x] + [0.0] * len(self.averaged)
        n_events = 0
        while t < t_end - 1e-15 * max(1.0, abs(t_end)):
            t, y, event = self._integrate(t, y, t_end)
            if event is not None:
                n_events += 1
                if n_events > self.max_events:
                    leaf, name = self.flat.event_name(event)
                    raise StepperError(f"more than {self.max_events} events in one step at t = {t:.9g} s "
                                       f"(last: {leaf.path} {name}): the model chatters")
                y = [float(v) for v in self.flat.handle_event(t, y[:n], event)] + y[n:]
                self.stats.n_events += 1
        self.t = t_end
        self.x = y[:n]
        self.averages = [float(v) / h for v in y[n:]]
        self.g_last = self._indicators(self.t, self.x) if self.flat.n_events else []
        self.stats.n_steps += 1

    def _fire_crossed_by_inputs(self) -> None:
        """Events whose indicators the new inputs (or a sample) took from > 0 to <= 0."""
        if not self.flat.n_events or not self.g_last:
            return
        g_before = list(self.g_last)
        for _ in range(self.max_events):
            g_now = self._indicators(self.t, self.x)
            crossed = [i for i, (a, b) in enumerate(zip(g_before, g_now)) if a > 0.0 >= b]
            if not crossed:
                return
            self.x = self.flat.handle_event(self.t, self.x, crossed[0])
            self.stats.n_events += 1
            g_before[crossed[0]] = 0.0
        raise StepperError(f"more than {self.max_events} events at t = {self.t:.9g} s: the model chatters")

    def _rhs(self, t: float, y: list) -> list:
        """dx/dt of the states and, appended, the averaged outputs (quadrature states), counted."""
        self.stats.n_rhs += 1
        return self._model_rhs(t, y)

    def _system_rhs(self, t: float, y: list) -> list:
        """The flattened system's right-hand side (without a kernel)."""
        dx = self.flat.derivatives(t, y[:self.flat.n_states])
        if self.averaged:
            sig = self.flat.signals
            dx = dx + [sig[s] for s in self.averaged]
        return dx

    def _jacobian(self, t: float, y: list, f0: list) -> list:
        """d(rhs)/dx over the states as rows (the quadrature states feed back nowhere, so
        their columns are zero and left out): the kernel's analytic Jacobian when there is
        one, else forward differences."""
        self.stats.n_jacobians += 1
        kernel = self._kernel
        if kernel is not None and self._analytic:
            return kernel.jacobian(t, y)
        n = self.flat.n_states
        m = len(y)
        J = [[0.0] * n for _ in range(m)]
        scale = self._scale
        for j in range(n):
            # sqrt(eps) relative to the state, or to its scale where it is near zero
            yj = y[j]
            dy = 1.49e-8 * max(abs(yj), scale[j])
            yp = list(y)
            yp[j] = yj + dy
            inv = 1.0 / (yp[j] - yj)
            fp = self._rhs(t, yp)
            for i in range(m):
                J[i][j] = (fp[i] - f0[i]) * inv
        return J

    def _factor(self, J: list, h: float):
        """A function solving (I/(h/2) - J) k = r: the kernel's, or an LU (partial pivoting,
        plain floats) of the state block and the quadrature rows solved explicitly (the
        iteration matrix is block lower triangular)."""
        if self._kernel_solver:
            return self._kernel.solver(J, h)
        lu = self._lu(J, h)
        solve = self._solve
        return lambda r: solve(lu, r)

    def _lu(self, J: list, h: float):
        n = self.flat.n_states
        c = 2.0 / h
        A = [[-v for v in J[i][:n]] for i in range(n)]
        for i in range(n):
            A[i][i] += c
        perm = list(range(n))
        for k in range(n):
            p = k
            big = abs(A[k][k])
            for i in range(k + 1, n):
                a = abs(A[i][k])
                if a > big:
                    p, big = i, a
            if p != k:
                A[k], A[p] = A[p], A[k]
                perm[k], perm[p] = perm[p], perm[k]
            rk = A[k]
            piv = rk[k]
            if piv == 0.0:
                piv = rk[k] = 1e-300
            inv = 1.0 / piv
            for i in range(k + 1, n):
                ri = A[i]
                factor = ri[k] * inv
                if factor != 0.0:
                    ri[k] = factor
                    for j in range(k + 1, n):
                        ri[j] -= factor * rk[j]
                else:
                    ri[k] = 0.0
        return A, perm, J[n:], 0.5 * h

    @staticmethod
    def _solve(lu, r: list) -> list:
        """Solve (I/(h/2) - J) k = r with the factors of :meth:`_factor`."""
        A, perm, B, g = lu
        n = len(A)
        z = [r[p] for p in perm]
        for i in range(1, n):
            ri = A[i]
            s = z[i]
            for j in range(i):
                s -= ri[j] * z[j]
            z[i] = s
        for i in range(n - 1, -1, -1):
            ri = A[i]
            s = z[i]
            for j in range(i + 1, n):
                s -= ri[j] * z[j]
            z[i] = s / ri[i]
        # quadrature rows: k_q / g - B k_x = r_q
        for row, rq in zip(B, r[n:]):
            s = rq
            for j in range(n):
                s += row[j] * z[j]
            z.append(g * s)
        return z

    def _rodas3(self, t, y, f0, solve, h):
        """One RODAS3 step of size h with ``solve`` from :meth:`_factor`: (y_new, error estimate)."""
        ih = 1.0 / h
        k1 = solve(f0)
        k2 = solve([f + (4.0 * ih) * a for f, a in zip(f0, k1)])
        y3 = [a + 2.0 * b for a, b in zip(y, k1)]
        f3 = self._rhs(t + h, y3)
        d12 = [(a - b) * ih for a, b in zip(k1, k2)]
        k3 = solve([f + d for f, d in zip(f3, d12)])
        y4 = [a + b for a, b in zip(y3, k3)]
        f4 = self._rhs(t + h, y4)
        c3 = (8.0 / 3.0) * ih
        k4 = solve([f + d - c3 * b for f, d, b in zip(f4, d12, k3)])
        return [a + b for a, b in zip(y4, k4)], k4

    def _error_norm(self, y, y_new, err):
        """RMS of the scaled error over the states (not the quadrature states)."""
        n = self.flat.n_states
        rtol = self.rtol
        s = 0.0
        for a, b, e, at in zip(y, y_new, err, self._atol):
            r = e / (at + rtol * max(abs(a), abs(b)))
            s += r * r
        return math.sqrt(s / n)

    def _indicators(self, t, y):
        return self._model_indicators(t, y)

    def _system_indicators(self, t, y):
        """The flattened system's event indicators at the states of y (without the kernel's)."""
        n = self.flat.n_states
        return self.flat.event_indicators(t, y[:n] if len(y) > n else y)

    def _integrate(self, t, x, t_end):
        """Adaptive sub-steps from t toward t_end; stop early at the first state event.
        Returns (t, x, event index or None).

        With a compiled loop (the kernel's ``native_integrate`` or the generic one, see
        :meth:`_compiled_loop`) the sub-steps run in compiled code up to t_end
        or up to the sub-step that would cross an event indicator; that one sub-step is then
        taken here in Python (:meth:`_substeps`), which locates the event, so events are
        located and handled by the same code on both paths (:meth:`advance` calls again for
        the rest of the step). The sub-step limit applies to one call, compiled and Python
        sub-steps together."""
        if self._native is None:
            return self._substeps(t, x, t_end)
        t, x, h, done = self._native_substeps(t, x, t_end)
        if h is None:
            return t_end, x, None
        return self._substeps(t, x, t_end, h=h, done=done, only_one=True)

    def _native_substeps(self, t, x, t_end):
        """The compiled sub-steps from t toward t_end: (t, x, h, sub-steps taken) with
        h None at t_end, else the size of the sub-step that crosses an indicator from (t, x).
        Counts the work in :attr:`stats` and keeps the step-size guess as the Python loop would;
        underflow and the sub-step limit raise :class:`StepperError` as there."""
        status, t, x, h, self.h_guess, n_sub, n_rej, n_rhs, n_jac = self._native(
            t, x, t_end, self.h_guess, self.rtol, self._atol, self.max_substeps)
        stats = self.stats
        stats.n_substeps += n_sub
        stats.n_rejected += n_rej
        stats.n_rhs += n_rhs
        stats.n_jacobians += n_jac
        if status == 0:
            return t, x, None, n_sub
        if status == 1:
            return t, x, h, n_sub
        if status == 2:
            raise _underflow(t, h)
        if status == 3:
            raise self._too_many_substeps(t)
        raise StepperError(f"the compiled sub-step loop returned the unknown status {status!r}")

    def _substeps(self, t, x, t_end, h=None, done=0, only_one=False):
        """The Python sub-step loop of :meth:`_integrate` from t toward t_end: the first
        sub-step tries ``h`` (default: the step-size guess, else the whole span), ``done``
        sub-steps of this call are already taken (for the limit), ``only_one``: return after
        one accepted sub-step. Returns (t, x, event index or None)."""
        span = t_end - t
        if h is None:
            h = self.h_guess if self.h_guess > 0.0 else span
        substeps = done
        isfinite = math.isfinite
        g0 = self._indicators(t, x) if self.flat.n_events else None
        while t < t_end - 1e-15 * max(1.0, abs(t_end)):
            h = min(h, t_end - t)
            if t + h > t_end - 1e-12 * span:
                h = t_end - t
            f0 = self._rhs(t, x)
            J = self._jacobian(t, x, f0)
            while True:
                lu = self._factor(J, h)
                y_new, err = self._rodas3(t, x, f0, lu, h)
                e = self._error_norm(x, y_new, err)
                finite = all(isfinite(v) for v in y_new)
                if e <= 1.0 and finite:
                    break
                self.stats.n_rejected += 1
                # a non-finite solution shrinks hard even where its error estimate is small
                h *= 0.2 if not (isfinite(e) and finite) else max(0.2, 0.9 * e ** (-1.0 / 3.0))
                if h < 1e-14 * max(1.0, abs(t)):
                    raise _underflow(t, h)
            substeps += 1
            if substeps > self.max_substeps:
                raise self._too_many_substeps(t)
            if g0 is not None:
                g1 = self._indicators(t + h, y_new)
                crossed = [i for i, (a, b) in enumerate(zip(g0, g1)) if a > 0.0 >= b]
                if crossed:
                    theta, y_e, i_e = self._locate(t, x, f0, J, h, g0, crossed, lu, y_new)
                    self.stats.n_substeps += 1
                    return t + theta * h, y_e, i_e
                g0 = g1
            self.stats.n_substeps += 1
            t, x = t + h, y_new
            self.h_guess = h * min(5.0, max(0.2, 0.9 * (max(e, 1e-10)) ** (-1.0 / 3.0)))
            h = self.h_guess
            if only_one:
                return t, x, None
        return t_end, x, None

    def _too_many_substeps(self, t: float) -> StepperError:
        """The error of a call of :meth:`_integrate` beyond ``max_substeps`` at sub-step start t [s]."""
        return StepperError(f"more than {self.max_substeps} sub-steps in one step at t = {t:.9g} s")

    def _locate(self, t, x, f0, J, h, g0, crossed, lu, y_full):
        """Earliest crossing among ``crossed`` by an Illinois search on the sub-step
        fraction theta; returns (theta, state just past the crossing, event index)."""
        best = None
        for i in crossed:
            lo, g_lo, hi = 0.0, g0[i], 1.0
            y_hi = y_full
            g_hi = self._indicators(t + h, y_hi)[i]
            side = 0
            for _ in range(60):
                if (hi - lo) * h <= 1e-13:  # the crossing time to 0.1 ps
                    break
                theta = hi - g_hi * (hi - lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
                if not lo < theta < hi:
                    theta = 0.5 * (lo + hi)
                y_th, _ = self._rodas3(t, x, f0, self._factor(J, theta * h), theta * h)
                g_th = self._indicators(t + theta * h, y_th)[i]
                if g_th > 0.0:
                    lo, g_lo = theta, g_th
                    if side == -1:
                        g_hi *= 0.5
                    side = -1
                else:
                    hi, g_hi, y_hi = theta, g_th, y_th
                    if side == 1:
                        g_lo *= 0.5
                    side = 1
            if best is None or hi < best[0]:
                best = (hi, y_hi, i)
        return best

    # ------------------------------------------------------------ state capture
    def get_state(self) -> dict:
        """Everything the next steps depend on, as plain values (deep copies: blocks.core.copy_memory)."""
        return {"t": self.t, "x": list(self.x), "h_guess": self.h_guess,
                "averages": list(self.averages), "g_last": list(self.g_last),
                "sampled_at": self._sampled_at,
                "pre_sample_memory": copy_memory(self._pre_sample_memory),
                "memory": self.flat.get_memory()}

    def set_state(self, state: dict) -> None:
        self.t = state["t"]
        self.x = list(state["x"])
        self.h_guess = state["h_guess"]
        self.averages = list(state["averages"])
        self.g_last = list(state["g_last"])
        self._sampled_at = state["sampled_at"]
        self._pre_sample_memory = copy_memory(state["pre_sample_memory"])
        self.flat.set_memory(state["memory"])


def _underflow(t: float, h: float) -> StepperError:
    """The error of a sub-step at t [s] rejected down to the size h [s] (below 1e-14 relative)."""
    return StepperError(f"step size underflow at t = {t:.9g} s (sub-step {h:.3g} s)")


def _is_multiple(t: float, period: float) -> bool:
    k = round(t / period)
    return abs(t - k * period) <= 1e-9 * period
