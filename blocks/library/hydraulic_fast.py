"""A fused right-hand side with an analytic Jacobian for the flattened hydraulic unit.

:func:`blocks.library.hydraulics.hydraulic_unit` flattened has four states
x = (p_c, x_c, v, p_s) (chamber pressure, piston position and velocity, supply
pressure) and one input, the duty cycle. Through :class:`blocks.system.FlatSystem`
one right-hand side costs four block calls, the signal bookkeeping and the
Jacobian by differences four more evaluations; :class:`HydraulicKernel` computes
the same derivatives (the same formulas, on plain floats, in one function) and
their exact Jacobian, for :class:`blocks.stepper.Stepper` (the kernel hook).

The constants are read from the blocks at each step (:meth:`HydraulicKernel.prepare`),
so parameters changed between steps apply; the contact mode is read from the
piston's memory at each call, so events and restored states apply.

The step-averaged outputs may be any of the piston's pack forces
(``clutch_normal_force``, ``brake_normal_force``); :func:`kernel_for` returns None
for a system or a choice of averaged outputs it does not know, and the stepper
then works on the flattened system.

**Compiled sub-steps.** Where the extension :mod:`blocks.native._hydraulic` is built
(``blocks/native/hydraulic.c``), the kernel also offers ``native_integrate``: the
stepper's whole sub-step loop (RODAS3, error control, event detection) with these
formulas in C, bit-identical to the Python path on x86-64. ``native=False`` (or an
extension that is not built, or built from another constants layout) leaves
``native_integrate`` None and the stepper runs its Python loop with the methods below,
which stay the reference. The C code gets every constant from :meth:`HydraulicKernel.prepare`
(one tuple, :data:`CONSTANT_NAMES`) and the contact mode per call, so tuned parameters,
events and restored states apply to both paths alike.
"""
from __future__ import annotations

import math
import warnings

from .. import native as extensions
from .hydraulics import Chamber, OnOffValve, Piston, SupplyLine

__all__ = ["CONSTANT_NAMES", "HydraulicKernel", "kernel_for"]

#: the layout of the constants tuple that :meth:`HydraulicKernel.prepare` builds for the
#: compiled loop (each name is the kernel attribute ``_<name>``, the lift-off hysteresis the
#: piston's ``LIFT_OFF_HYSTERESIS``); the extension reports the layout it was compiled for
CONSTANT_NAMES = ("gin", "gout", "r", "p0v", "A_c", "V0", "beta", "A_b", "m", "c", "k", "x0", "h",
                  "k_non", "c_non", "delta", "lift_off_hysteresis", "Q_p", "c_s", "p_k", "w", "rs",
                  "p0s", "gain")


def kernel_for(flat, averaged=(), native: bool = True) -> "HydraulicKernel | None":
    """A :class:`HydraulicKernel` for ``flat`` if it is the hydraulic unit, else None;
    ``native``: use the compiled sub-step loop where it is built."""
    kinds = [type(leaf.block) for leaf in flat.leaves]
    if kinds != [OnOffValve, Chamber, Piston, SupplyLine]:
        return None
    try:
        return HydraulicKernel(flat, averaged, native=native)
    except ValueError:
        return None


def _native_module():
    """The compiled loop if it is built for this interpreter and for :data:`CONSTANT_NAMES`
    (a stale build from another layout is not used: a RuntimeWarning, Python instead), else None."""
    module = extensions.hydraulic()
    if module is None:
        return None
    if tuple(getattr(module, "CONSTANT_NAMES", ())) != CONSTANT_NAMES:
        warnings.warn(f"{module.__file__} was built for another constants layout than "
                      "blocks/library/hydraulic_fast.py: rebuild it (python setup.py build_ext "
                      "--inplace); integrating in Python", RuntimeWarning, stacklevel=3)
        return None
    return module


def _ss(d: float, r: float) -> tuple[float, float]:
    """The regularised signed root d (d^2 + r^2)^(-1/4) (as physics.signed_sqrt computes
    it) and its derivative (d^2/2 + r^2) (d^2 + r^2)^(-5/4)."""
    q = d * d + r * r
    root4 = math.sqrt(math.sqrt(q))
    value = d / root4
    return value, (0.5 * d * d + r * r) / (q * root4)


class HydraulicKernel:
    """See the module docstring; the interface is :class:`blocks.stepper.Kernel`.

    ``native``: offer the compiled sub-step loop as ``native_integrate`` if the extension is
    available (else, and with ``native=False``, ``native_integrate`` is None)."""

    def __init__(self, flat, averaged=(), native: bool = True):
        self.flat = flat
        self.valve, self.chamber, self.piston, self.supply = (leaf.block for leaf in flat.leaves)
        names = flat.signal_names
        leaf_path = flat.leaves[2].path
        force_slots = {names.index(f"{leaf_path}.clutch_normal_force"): 0,
                       names.index(f"{leaf_path}.brake_normal_force"): 1}
        self._avg = []
        for slot in averaged:
            if slot not in force_slots:
                raise ValueError(f"averaged signal {names[slot]} is not a pack force")
            self._avg.append(force_slots[slot])
        # the duty cycle is the valve's first input
        self._duty_slot = flat.leaves[0].input_slots[0]
        if flat.n_states != 4 or flat.n_events != 2:
            raise ValueError("not the hydraulic unit's layout")
        self._which = tuple(self._avg)
        self._native = _native_module() if native else None
        if self._native is not None and len(self._which) > self._native.MAX_AVERAGED:
            self._native = None    # more averaged outputs than the C arrays hold (repeated slots)
        self._modes = self._native.MODES if self._native is not None else None
        #: the compiled sub-step loop (:meth:`_native_integrate`), or None: see the module docstring
        self.native_integrate = self._native_integrate if self._native is not None else None
        self.prepare()

    def prepare(self) -> None:
        """Read the constants from the blocks and the duty cycle (clipped to [0, 1]) from the
        signals, held over the step: the single source of the constants of both paths (the
        attributes for the Python methods, the tuple ``_constants`` for the compiled loop)."""
        v, c, p, s = self.valve, self.chamber, self.piston, self.supply
        tau = self.flat.signals[self._duty_slot]
        tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
        self._tau = tau
        self._gin = tau * v._g
        self._gout = (1.0 - tau) * v._g
        self._r = v._dp_reg
        self._p0v = v._p0
        self._A_c, self._V0, self._beta = c._A_c, c._V0, c._beta
        self._A_b, self._m, self._c, self._k, self._x0 = p._A_b, p._m, p._c, p._k, p._x0
        self._h, self._k_non, self._c_non, self._delta = p._h, p._k_non, p._c_non, p._delta
        self._Q_p, self._c_s, self._p_k, self._w = s._Q_p, s._c_s, s._p_k, s._w
        self._rs, self._p0s, self._gain = s._dp_reg, s._p0, s._gain
        self._lift_off_hysteresis = p.LIFT_OFF_HYSTERESIS
        # the same constants for the compiled loop, in the order of CONSTANT_NAMES
        self._constants = (self._gin, self._gout, self._r, self._p0v, self._A_c, self._V0, self._beta,
                           self._A_b, self._m, self._c, self._k, self._x0, self._h, self._k_non,
                           self._c_non, self._delta, self._lift_off_hysteresis, self._Q_p, self._c_s,
                           self._p_k, self._w, self._rs, self._p0s, self._gain)

    # ---------------------------------------------------------------- pieces
    def _forces(self, x_c: float, v: float):
        """(F_C, F_B, dF_C/dx_c, dF_C/dv, dF_B/dx_c, dF_B/dv) in the piston's contact mode."""
        mode = self.piston.memory["contact"]
        if mode == "C":
            pen = -x_c
            ramp = pen / self._delta
            dramp = -1.0 / self._delta
            if ramp > 1.0:
                ramp, dramp = 1.0, 0.0
            f = self._k_non * pen - self._c_non * ramp * v
            if f > 0.0:
                return f, 0.0, -self._k_non - self._c_non * dramp * v, -self._c_non * ramp, 0.0, 0.0
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        if mode == "B":
            pen = x_c - self._h
            ramp = pen / self._delta
            dramp = 1.0 / self._delta
            if ramp > 1.0:
                ramp, dramp = 1.0, 0.0
            f = self._k_non * pen + self._c_non * ramp * v
            if f > 0.0:
                return 0.0, f, 0.0, 0.0, self._k_non + self._c_non * dramp * v, self._c_non * ramp
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0

    def _relief(self, p_s: float) -> tuple[float, float]:
        """Q_s(p_s) as SupplyLine.relief_flow_at computes it, and dQ_s/dp_s."""
        w = self._w
        xr = p_s - self._p_k
        z = xr / w
        if z > 30.0:
            sp, dsp = xr, 1.0
        elif z < -30.0:
            e = math.exp(z)
            sp, dsp = w * e, e
        else:
            e = math.exp(z)
            sp, dsp = w * math.log1p(e), e / (1.0 + e)
        ss, dss = _ss(p_s - self._p0s, self._rs)
        return self._c_s * sp * ss, self._c_s * (dsp * ss + sp * dss)

    # ---------------------------------------------------------------- the kernel
    def rhs(self, t: float, y) -> list:
        p_c, x_c, v, p_s = y[0], y[1], y[2], y[3]
        r = self._r
        # the valve (physics.signed_sqrt, inlined)
        d_in = p_s - p_c
        q_in = self._gin * (d_in / math.sqrt(math.sqrt(d_in * d_in + r * r)))
        d_out = p_c - self._p0v
        q_out = self._gout * (d_out / math.sqrt(math.sqrt(d_out * d_out + r * r)))
        q_c = q_in - q_out
        a = self._A_c
        dp_c = self._beta / (self._V0 + a * x_c) * (q_c - a * v)
        f_c, f_b = self._forces(x_c, v)[:2]
        force = p_c * self._A_b - self._c * v - self._k * (self._x0 + x_c) + f_c - f_b
        q_s = self._relief(p_s)[0]
        dp_s = self._gain * (self._Q_p - q_in - q_s)
        out = [dp_c, v, force / self._m, dp_s]
        if self._avg:
            fs = (f_c, f_b)
            out += [fs[i] for i in self._avg]
        return out

    def jacobian(self, t: float, y) -> list:
        p_c, x_c, v, p_s = y[0], y[1], y[2], y[3]
        r = self._r
        ss_in, dss_in = _ss(p_s - p_c, r)
        ss_out, dss_out = _ss(p_c - self._p0v, r)
        q_in = self._gin * ss_in
        dqin = self._gin * dss_in          # d q_in / d p_s = - d q_in / d p_c
        q_c = q_in - self._gout * ss_out
        dqc_dpc = -dqin - self._gout * dss_out
        a = self._A_c
        vol = self._V0 + a * x_c
        cb = self._beta / vol
        row_c = [cb * dqc_dpc, -cb * a / vol * (q_c - a * v), -cb * a, cb * dqin]
        f_c, f_b, dfc_x, dfc_v, dfb_x, dfb_v = self._forces(x_c, v)
        im = 1.0 / self._m
        row_v = [self._A_b * im, (-self._k + dfc_x - dfb_x) * im, (-self._c + dfc_v - dfb_v) * im, 0.0]
        dqs = self._relief(p_s)[1]
        g = self._gain
        row_s = [g * dqin, 0.0, 0.0, g * (-dqin - dqs)]
        rows = [row_c, [0.0, 0.0, 1.0, 0.0], row_v, row_s]
        if self._avg:
            frows = ([0.0, dfc_x, dfc_v, 0.0], [0.0, dfb_x, dfb_v, 0.0])
            rows += [list(frows[i]) for i in self._avg]
        return rows

    def solver(self, J, h: float):
        """Solve (I/(h/2) - J) k = r for the sparsity of this Jacobian (row 1 is dx_c/dt = v,
        p_s couples to p_c only, the quadrature rows to x_c and v only), by block elimination:
        k_x, k_p_s and k_v in terms of k_p_c, then k_p_c. The pivots are c = 2/h, c - J33,
        c - J22 - J21/c and the Schur complement of p_c, positive wherever the flow falls with
        the pressure drop, the damping and stiffness are >= 0 (they are by the parameter
        ranges), so no pivoting is needed."""
        c = 2.0 / h
        ic = 1.0 / c
        g = 0.5 * h
        (j00, j01, j02, j03), _, (j20, j21, j22, _z), (j30, _a, _b, j33) = J[0], J[1], J[2], J[3]
        id3 = 1.0 / (c - j33)
        id2 = 1.0 / (c - j22 - j21 * ic)
        e = j01 * ic + j02
        id0 = 1.0 / (c - j00 - j03 * j30 * id3 - e * j20 * id2)
        quad = J[4:]

        def solve(r):
            r0, r1, r2, r3 = r[0], r[1], r[2], r[3]
            s2 = r2 + j21 * r1 * ic
            k0 = (r0 + j01 * r1 * ic + e * s2 * id2 + j03 * r3 * id3) * id0
            k2 = (s2 + j20 * k0) * id2
            k1 = (r1 + k2) * ic
            k3 = (r3 + j30 * k0) * id3
            out = [k0, k1, k2, k3]
            for row, rq in zip(quad, r[4:]):
                out.append(g * (rq + row[1] * k1 + row[2] * k2))
            return out
        return solve

    def event_indicators(self, t: float, y) -> list:
        return list(self.piston.event_indicators(t, y[1:3], None))

    # ---------------------------------------------------------------- compiled
    def _native_integrate(self, t: float, y: list, t_end: float, h_guess: float, rtol: float,
                          atol, max_substeps: int) -> tuple:
        """The stepper's sub-step loop in C (:class:`blocks.stepper.Kernel`), with the constants
        of the last :meth:`prepare` and the piston's current contact mode."""
        return self._native.integrate(self._constants, self._modes[self.piston.memory["contact"]],
                                      self._which, t, y, t_end, h_guess, rtol, atol, max_substeps)
