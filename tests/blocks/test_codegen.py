"""The pieces of the C generator (blocks/codegen) that the component tests do not reach alone."""
from __future__ import annotations

import math
import random

import pytest
from scipy.optimize import brentq as scipy_brentq

from blocks import flatten, nominal_parameters
from blocks.codegen.brentq import brentq
from blocks.library.hydraulics import hydraulic_unit


def test_the_branch_free_brentq_returns_scipys_root_bit_for_bit():
    """What the generated C of a traced brentq computes is this function's arithmetic: it must be
    SciPy's, root for root, including where it stops (xtol) and when it does not converge."""
    functions = [lambda x: x ** 3 - 2, lambda x: math.cos(x) - x, lambda x: math.exp(x) - 5,
                 lambda x: x - 0.2 * math.sin(50 * x) - 0.3, lambda x: math.atan(x - 0.7) * 1e3,
                 lambda x: (x - 1.1) ** 5]
    rng = random.Random(26)
    outcomes = set()
    for _ in range(600):
        f = rng.choice(functions)
        a, b = rng.uniform(-3.0, 0.2), rng.uniform(1.8, 6.0)
        kwargs = {"xtol": rng.choice([1e-9, 2e-12, 1e-3, 1e-14]), "maxiter": rng.choice([100, 200, 12])}
        results = []
        for fn in (scipy_brentq, brentq):
            try:
                results.append(fn(f, a, b, **kwargs))
            except (RuntimeError, ValueError) as exc:
                results.append(type(exc))
        assert results[0] == results[1], (a, b, kwargs)
        outcomes.add(results[0] if isinstance(results[0], type) else float)
    assert outcomes == {float, RuntimeError}      # converged and not converged cases both met


def test_the_branch_free_brentq_finds_the_supply_pressure_as_scipy_does():
    flat = flatten(hydraulic_unit("h", nominal_parameters()), allow_external_inputs=True)
    supply = flat.leaves[3].block
    q = supply.pump_delivery
    lo = supply._p0
    hi = max(supply._p_k, supply._p0) + 10.0 * supply._w + 1.0
    while supply.relief_flow_at(hi) < q:
        hi = lo + 2.0 * (hi - lo)

    def f(p):
        return supply.relief_flow_at(p) - q

    assert brentq(f, lo, hi, xtol=1e-9, maxiter=200) == scipy_brentq(f, lo, hi, xtol=1e-9, maxiter=200)
    with pytest.raises(ValueError):
        brentq(f, hi, 2 * hi)
