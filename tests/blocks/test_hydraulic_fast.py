"""The fused hydraulic-unit kernel (blocks/library/hydraulic_fast.py) against the flattened
block system it replaces inside the HydraulicUnit FMU: same right-hand side, exact Jacobian,
a linear solve that solves the Rosenbrock system."""
import random

import numpy as np
import pytest

from blocks import flatten
from blocks.library.hydraulic_fast import kernel_for
from blocks.library.hydraulics import hydraulic_unit


@pytest.fixture(scope="module")
def unit():
    flat = flatten(hydraulic_unit("H"), allow_external_inputs=True)
    avg = [flat.signal_names.index("H.piston.clutch_normal_force"),
           flat.signal_names.index("H.piston.brake_normal_force")]
    kernel = kernel_for(flat, avg)
    assert kernel is not None
    return flat, avg, kernel


def _states(flat, mode, rng):
    h = flat.leaves[2].block._h
    x_c = {"C": -rng.random() * 2e-6, "free": rng.random() * 3.9e-3 + 5e-5, "B": h + rng.random() * 3e-6}[mode]
    return [rng.uniform(0.0, 3e6), x_c, rng.uniform(-0.05, 0.05), rng.uniform(1e6, 2.5e6)]


def _flat_rhs(flat, avg, x):
    dx = flat.derivatives(0.0, list(x))
    return dx + [flat.signals[s] for s in avg]


@pytest.mark.parametrize("mode", ["C", "free", "B"])
def test_kernel_rhs_equals_the_block_system(unit, mode):
    flat, avg, kernel = unit
    rng = random.Random(1)
    flat.leaves[2].block.memory["contact"] = mode
    for _ in range(100):
        flat.set_external_inputs({"duty_cycle": rng.choice([0.0, 1.0, rng.random()])})
        kernel.prepare()
        x = _states(flat, mode, rng)
        assert kernel.rhs(0.0, x + [0.0, 0.0]) == _flat_rhs(flat, avg, x)
        assert kernel.event_indicators(0.0, x + [0.0, 0.0]) == list(flat.event_indicators(0.0, x))


@pytest.mark.parametrize("mode", ["C", "free", "B"])
def test_kernel_jacobian_matches_central_differences(unit, mode):
    flat, avg, kernel = unit
    rng = random.Random(2)
    flat.leaves[2].block.memory["contact"] = mode
    scale = [1.0, 1e-10, 1e-7, 1.0]            # perturbations: Pa, m, m/s, Pa (below the 1 kPa smoothing widths)
    for _ in range(40):
        flat.set_external_inputs({"duty_cycle": rng.random()})
        kernel.prepare()
        x = _states(flat, mode, rng)
        if mode != "free":                       # stay inside the damping ramp's smooth part
            x[1] += (-1 if mode == "C" else 1) * 2e-7
        J = np.array(kernel.jacobian(0.0, x + [0.0, 0.0]))
        for j in range(4):
            xp, xm = list(x), list(x)
            xp[j] += scale[j]
            xm[j] -= scale[j]
            fd = (np.array(_flat_rhs(flat, avg, xp)) - np.array(_flat_rhs(flat, avg, xm))) / (2 * scale[j])
            row_scale = np.maximum(np.abs(J).max(axis=1), 1e-300)
            assert np.all(np.abs(J[:, j] - fd) <= 1e-5 * row_scale + 1e-6 * np.abs(fd)), (mode, j)


def test_kernel_solver_solves_the_rosenbrock_system(unit):
    flat, avg, kernel = unit
    rng = random.Random(3)
    for mode in ("C", "free", "B"):
        flat.leaves[2].block.memory["contact"] = mode
        for _ in range(50):
            flat.set_external_inputs({"duty_cycle": rng.random()})
            kernel.prepare()
            y = _states(flat, mode, rng) + [0.0, 0.0]
            J = kernel.jacobian(0.0, y)
            h = 10 ** rng.uniform(-8, -3)
            M = np.eye(6) * 2 / h
            M[:, :4] -= np.array(J)
            r = np.array([rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 8) for _ in range(6)])
            k = np.array(kernel.solver(J, h)(list(r)))
            backward = np.abs(M @ k - r) / (np.abs(M) @ np.abs(k) + np.abs(r))
            assert backward.max() < 1e-12
