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


def _loop(x):
    """A loop whose count depends on the traced ``x`` (as the relief valve's bracket loop) and
    whose result carries the Python loop counter (as the phase-(c) iteration's)."""
    lo, count = 0.5 * x, 0
    hi = lo + 1.0
    while hi * hi < x:
        hi = lo + 2.0 * (hi - lo)
        count += 1
        if hi > 1e12:
            raise ValueError("no bracket")
    return (hi - x) / 3.0 + count


def test_a_traced_loop_is_one_c_loop_that_computes_what_python_does(tmp_path):
    """The trace unrolls the loop (one path per pass); the emitted C must roll it back into one
    loop (helpers.py: a chain of shared functions of one text, the counter a progression) and
    return Python's value bit for bit, on every pass count and on the error."""
    import ctypes
    import re
    import subprocess
    import sys

    from blocks.codegen.emit import CFunction, decision_tree
    from blocks.codegen.helpers import Helpers
    from blocks.codegen.trace import Graph, explore
    from fmu.standalone.ctypes_model import CFLAGS, c_compiler

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 20000))    # as fmu/standalone/generate.py
    graph = Graph()
    x = graph.var("x[0]")
    paths = explore(graph, lambda: _loop(x), catch=(ValueError,))
    assert len(paths) > 400                          # unrolled up to trace.MAX_DECISIONS

    def leaf(writer, outcome):
        if outcome.status == "error":
            return ["return 1;"]
        return [f"y[0] = {writer.value(outcome.result)};", "return 0;"]

    helpers = Helpers()
    writer = CFunction(helpers=helpers, params="const double *x, double *y", args="x, y")
    body = writer.emit(decision_tree(paths), leaf, all_return=True)
    functions = helpers.functions()
    body = [helpers.rewrite(line) for line in body]
    used, todo = set(), "\n".join(body)
    while found := {int(k) for k in re.findall(r"wcm_sub_([0-9]+)\(", todo)} - used:
        used |= found
        todo = "\n".join(functions[k][1] for k in found)
    source = "\n".join(["#include <math.h>", "#include <stddef.h>", "#define WC_OK 0",
                        *(functions[k][0] for k in sorted(used)), *(functions[k][1] for k in sorted(used)),
                        "int traced(const double *x, double *y)", "{", *body, "}", ""])
    assert source.count("for (int pass_ = 0;") >= 1
    assert len(source.splitlines()) < 200, "the unrolled loop was not rolled"
    (tmp_path / "loop.c").write_text(source)
    lib = tmp_path / "loop.so"
    done = subprocess.run([*c_compiler("a test"), *CFLAGS, "-o", str(lib), str(tmp_path / "loop.c"), "-lm"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    fn = ctypes.CDLL(str(lib)).traced
    fn.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)]
    for value in [-3.0, 0.0, 0.5, 1.0, 2.25, 7.0, 1e3, 123456.789, 3e9, 5e11, 2e12, 1e23, 3e24]:
        y = (ctypes.c_double * 1)()
        status = fn((ctypes.c_double * 1)(value), y)
        try:
            expected = _loop(value)
        except ValueError:
            assert status == 1, value
            continue
        assert status == 0 and y[0] == expected, (value, y[0], expected)
