"""Compiled parts of the block framework (optional CPython extensions).

What is compiled, and why
-------------------------
``_hydraulic`` (``hydraulic.c``): the adaptive RODAS3 sub-step loop of
:class:`blocks.stepper.Stepper` together with the hydraulic unit's fused right-hand side,
analytic Jacobian, block-elimination solver and the piston's event indicators
(:class:`blocks.library.hydraulic_fast.HydraulicKernel`). The hydraulic unit is stiff (the
disk packs ring at about 10.7 kHz), so its FMU takes several sub-steps per 0.1 ms
communication step; in plain Python each costs about 30 us of interpreter overhead on
4-6 element lists, in C well under a microsecond.

``_stepper`` (``stepper.c``): the same sub-step loop for any model, calling back into Python
only for the model: the right-hand side and the event indicators (a kernel's, e.g.
:class:`blocks.kernels.LeafKernel`, or the flattened system's) and an analytic Jacobian where
the kernel has one; the Jacobian by forward differences, the LU with partial pivoting, the
RODAS3 stages, the error norm and the step-size control are C. The Gearset, Vehicle and Motor
take about one sub-step per communication step, whose Python machinery (Jacobian loop, LU,
four solves, stage list comprehensions) cost more than their model. A kernel with its own
``solver`` (the hydraulic unit's block elimination, when ``_hydraulic`` is not used) keeps the
Python loop: the LU would not round as its solver does. The counts it returns are those of the
Python loop (the work of a sub-step it hands back to Python for an event is left to Python to
count); ``_hydraulic``'s include that work (the stepper's statistics then count it twice).

Both share the loop (``rodas3.h``) and repeat the Python formulas in the same floating-point
operation order, so they agree with the Python path bit for bit (x86-64); the Python path stays
the reference and the fallback. Only the sub-steps are compiled: event location, event handling,
sampling and the step averages' bookkeeping stay in Python, so the C code needs nothing of the
block framework and the stepper's state capture is unchanged.

Building
--------
``setup.py`` declares the extensions as optional: ``pip install .`` builds them where a C
compiler is present, ``python setup.py build_ext --inplace`` builds them next to their sources
for an editable checkout (after a change of ``rodas3.h`` alone add ``--force``: setup.py does
not know the header). Without them everything runs in Python (slower, same results).
"""
from __future__ import annotations

import warnings
from types import ModuleType

__all__ = ["hydraulic", "stepper", "STEPPER_API"]

#: the calling convention of ``_stepper.integrate`` that :mod:`blocks.stepper` uses (the
#: extension's ``API``); a build of another one is not used
STEPPER_API = 1


def hydraulic() -> ModuleType | None:
    """The compiled hydraulic-unit integrator ``blocks.native._hydraulic``, or None when it
    is not built or does not load in this interpreter (e.g. built for another Python)."""
    try:
        from . import _hydraulic
    except ImportError:
        return None
    return _hydraulic


def stepper() -> ModuleType | None:
    """The compiled generic sub-step loop ``blocks.native._stepper``, or None when it is not
    built, does not load in this interpreter, or is a stale build of another calling convention
    (a RuntimeWarning: rebuild it)."""
    try:
        from . import _stepper
    except ImportError:
        return None
    if getattr(_stepper, "API", None) != STEPPER_API:
        warnings.warn(f"{_stepper.__file__} was built for another calling convention than "
                      "blocks/stepper.py: rebuild it (python setup.py build_ext --inplace); "
                      "integrating in Python", RuntimeWarning, stacklevel=2)
        return None
    return _stepper
