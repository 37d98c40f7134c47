"""The relative tolerance of a component FMU's integrator (issue 14 item 5).

An FMU with continuous states has the fixed parameter ``solver_relative_tolerance`` [1]
(default :data:`DEFAULT_RTOL`, also declared as the DefaultExperiment tolerance). Which value
the integrator uses:

1. the parameter's value when the host set it (bound) before or after fmi2SetupExperiment,
2. else the tolerance of fmi2SetupExperiment when the host defined one (toleranceDefined),
   brought into :data:`RANGE` with a logged warning when outside it,
3. else the default.

A master that passes the DefaultExperiment tolerance therefore gives the same results, bit
for bit, as one that passes none.
"""
from __future__ import annotations

import math

#: the default relative tolerance of the integrator [1] (the DefaultExperiment tolerance)
DEFAULT_RTOL = 1e-6
#: the relative tolerances the integrator accepts [1]
RANGE = (1e-12, 1e-2)


def check_rtol(value: float) -> float:
    """``value`` as the parameter's new value; ValueError (naming the range) outside :data:`RANGE`."""
    value = float(value)
    if not (RANGE[0] <= value <= RANGE[1]):
        raise ValueError(f"solver_relative_tolerance = {value!r} is outside [{RANGE[0]:g}, {RANGE[1]:g}]")
    return value


def experiment_rtol(tolerance: float) -> tuple[float | None, str | None]:
    """(the relative tolerance to use, a warning or None) for the tolerance a host gave to
    fmi2SetupExperiment: within :data:`RANGE` as given, outside it the nearest bound, not a
    positive finite number: None (the integrator keeps its tolerance)."""
    tol = float(tolerance)
    if not (math.isfinite(tol) and tol > 0.0):
        return None, (f"fmi2SetupExperiment: tolerance {tol!r} is not a positive number; the integrator keeps "
                      f"its relative tolerance")
    used = min(max(tol, RANGE[0]), RANGE[1])
    if used != tol:
        return used, (f"fmi2SetupExperiment: tolerance {tol!r} is outside [{RANGE[0]:g}, {RANGE[1]:g}]; the "
                      f"integrator uses {used:g}")
    return used, None
