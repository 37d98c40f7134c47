"""Convergence order of the coupling on the two-mass oscillator split in two C FMUs.

Each FMU integrates its own mass exactly over a step for the held input, so the error against the
analytic solution is the coupling error alone: first order for Jacobi with hold and for
Gauss-Seidel, second order for Jacobi with linear extrapolation (to the middle of the step).
"""
import numpy as np
import pytest

from cfmu_build import oscillator_exact, oscillator_system

from cosim import run

STEPS = [0.04, 0.02, 0.01, 0.005]
T_COMPARE = 0.04            # compare on the grid of the coarsest step


def max_error(fmus, h, algorithm, extrapolation, exact):
    r = run(oscillator_system(fmus, base_step=h, stop_time=4.0), algorithm=algorithm,
            extrapolation=extrapolation, record=["M1.x", "M2.x"], record_every=int(round(T_COMPARE / h)))
    assert np.allclose(r.time, exact[0], atol=1e-12)
    return max(np.max(np.abs(r["M1.x"] - exact[1][:, 0])), np.max(np.abs(r["M2.x"] - exact[1][:, 2])))


@pytest.fixture(scope="module")
def exact():
    t = np.arange(0, 4.0 + 1e-9, T_COMPARE)
    return t, oscillator_exact(t)


@pytest.mark.parametrize("algorithm,extrapolation,order", [
    ("jacobi", "hold", 1.0),
    ("gauss-seidel", "hold", 1.0),
    ("jacobi", "linear", 2.0),
])
def test_convergence_order(c_fmus, exact, algorithm, extrapolation, order):
    errors = [max_error(c_fmus, h, algorithm, extrapolation, exact) for h in STEPS]
    slope = np.polyfit(np.log(STEPS), np.log(errors), 1)[0]
    print(f"{algorithm}/{extrapolation}: errors {['%.3e' % e for e in errors]}, slope {slope:.3f}")
    assert abs(slope - order) <= 0.2
    assert all(b < a for a, b in zip(errors, errors[1:]))


def test_exact_without_coupling(c_fmus):
    """With the coupling spring removed each FMU is exact to rounding: the error above is coupling."""
    s = oscillator_system(c_fmus, base_step=0.04, stop_time=4.0)
    s.set_parameter("M1.kc", 0.0)
    s.set_parameter("M2.kc", 0.0)
    r = run(s, record=["M1.x"])
    assert np.allclose(r["M1.x"], np.cos(r.time), atol=1e-12)
