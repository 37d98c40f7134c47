"""``scipy.optimize.brentq`` for traced code: the C of SciPy (``scipy/optimize/Zeros/brentq.c``)
written over again in Python, operation for operation, with its branches as selections
(:func:`blocks.codegen.trace.select`): a traced call is a chain of convergence tests, not one
path per combination of its steps. Used while tracing only (a block's ``steady_pressure`` finds
its initial state with brentq); ``tests/blocks/test_codegen.py`` checks that it returns SciPy's
root bit for bit.
"""
from __future__ import annotations

import math

from .trace import both, either, select

__all__ = ["brentq", "RTOL"]

#: SciPy's default and smallest rtol, 4 * machine epsilon
RTOL = 4.0 * 2.220446049250313e-16


def brentq(f, a, b, xtol=2e-12, rtol=RTOL, maxiter=100, args=(), full_output=False, disp=True):
    """The root of ``f`` in [a, b] as SciPy's brentq computes it (xtol, rtol, maxiter as there)."""
    if full_output or args:
        raise ValueError("brentq for traced code: no args, no full_output")
    if xtol <= 0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < RTOL:
        raise ValueError(f"rtol too small ({rtol:g} < {RTOL:g})")
    xpre, xcur = a, b
    xblk = fblk = spre = scur = 0.0
    fpre = f(xpre)
    fcur = f(xcur)
    if fpre * fcur > 0:
        raise ValueError("f(a) and f(b) must have different signs")
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    fabs = abs
    for _ in range(maxiter):
        new = fpre * fcur < 0
        xblk = select(new, xpre, xblk)
        fblk = select(new, fpre, fblk)
        spre, scur = select(new, xcur - xpre, spre), select(new, xcur - xpre, scur)
        swap = fabs(fblk) < fabs(fcur)
        xpre, xcur, xblk = select(swap, xcur, xpre), select(swap, xblk, xcur), select(swap, xcur, xblk)
        fpre, fcur, fblk = select(swap, fcur, fpre), select(swap, fblk, fcur), select(swap, fcur, fblk)
        delta = (xtol + rtol * fabs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if either(fcur == 0, fabs(sbis) < delta):
            return xcur
        interpolate = xpre == xblk
        stry_i = _div(-fcur * (xcur - xpre), fcur - fpre)
        dpre = _div(fpre - fcur, xpre - xcur)
        dblk = _div(fblk - fcur, xblk - xcur)
        stry_e = _div(-fcur * (fblk * dblk - fpre * dpre), dblk * dpre * (fblk - fpre))
        stry = select(interpolate, stry_i, stry_e)
        lim_a, lim_b = fabs(spre), 3 * fabs(sbis) - delta
        short = both(both(fabs(spre) > delta, fabs(fcur) < fabs(fpre)),
                     2 * fabs(stry) < select(lim_a < lim_b, lim_a, lim_b))
        spre, scur = select(short, scur, sbis), select(short, stry, sbis)
        xpre, fpre = xcur, fcur
        xcur = xcur + select(fabs(scur) > delta, scur, select(sbis > 0, delta, -delta))
        fcur = f(xcur)
    if disp:
        raise RuntimeError(f"Failed to converge after {maxiter} iterations, value is {xcur}")
    return xcur


def _div(a, b):
    """a / b with IEEE results where Python raises (a side of a selection that is not taken)."""
    try:
        return a / b
    except ZeroDivisionError:
        if a == 0.0 or math.isnan(a):
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
