"""Compiled parts of the block framework (optional CPython extensions).

What is compiled, and why
-------------------------
``_hydraulic`` (``hydraulic.c``): the adaptive RODAS3 sub-step loop of
:class:`blocks.stepper.Stepper` together with the hydraulic unit's fused right-hand side,
analytic Jacobian, block-elimination solver and the piston's event indicators
(:class:`blocks.library.hydraulic_fast.HydraulicKernel`). The hydraulic unit is stiff (the
disk packs ring at about 10.7 kHz), so its FMU takes several sub-steps per 0.1 ms
communication step; in plain Python each costs about 30 us of interpreter overhead on
4-6 element lists, in C well under a microsecond. The C code repeats the Python
formulas in the same floating-point operation order, so both paths agree to rounding
(bit for bit on x86-64); the Python path stays the reference and the fallback.

Only the sub-steps are compiled: event location, event handling (the piston's contact
modes), sampling and the step averages' bookkeeping stay in Python, so the C code needs
nothing of the block framework and the stepper's state capture is unchanged.

Building
--------
``setup.py`` declares the extension as optional: ``pip install .`` builds it where a C
compiler is present, ``python setup.py build_ext --inplace`` builds it next to its source
for an editable checkout. Without it everything runs in Python (slower, same results).
"""
from __future__ import annotations

from types import ModuleType

__all__ = ["hydraulic"]


def hydraulic() -> ModuleType | None:
    """The compiled hydraulic-unit integrator ``blocks.native._hydraulic``, or None when it
    is not built or does not load in this interpreter (e.g. built for another Python)."""
    try:
        from . import _hydraulic
    except ImportError:
        return None
    return _hydraulic
