"""The generic one-block kernel (blocks/kernels.py) against the flattened system it replaces."""
import itertools

import pytest

from blocks import System, flatten, nominal_parameters
from blocks.kernels import LeafKernel, leaf_kernel
from blocks.library.gearset import Gearset
from blocks.library.motor import Motor
from blocks.library.vehicle import Vehicle
from blocks.stepper import Stepper

P = nominal_parameters()


def _flat(block):
    return flatten(block, allow_external_inputs=True)


@pytest.mark.parametrize("make", [lambda: Gearset("G", P), lambda: Motor("M", P), lambda: Vehicle("V", P)])
def test_rhs_and_indicators_equal_the_flattened_system(make):
    flat = _flat(make())
    kernel = leaf_kernel(flat)
    assert isinstance(kernel, LeafKernel)
    x0 = flat.initial_state()
    slots = list(flat.external_inputs.values())
    for i, scale in enumerate((0.3, 1.0, 2.5)):
        for j, slot in enumerate(slots):
            flat.signals[slot] = scale * (50.0 + 17.0 * j) * (-1) ** (i + j)
        kernel.prepare()
        x = [v * scale + 0.1 * i for v in x0]
        assert kernel.rhs(0.01, x) == flat.derivatives(0.01, x)
        if flat.n_events:
            assert kernel.event_indicators(0.01, x) == flat.event_indicators(0.01, x)


def test_not_for_systems_of_several_blocks():
    s = System("S", [Motor("M", P), Vehicle("V", P)], [("M.torque", "V.driveshaft_torque")],
               inputs={"speed": "M.speed", "acceleration": "M.acceleration"})
    assert leaf_kernel(flatten(s, allow_external_inputs=True)) is None


def _gearset_run(with_kernel: bool):
    """A Gearset in 2nd gear: clutch C released until it breaks away, the motor speeds up, C
    applied again until it locks."""
    flat = _flat(Gearset("G", P))
    st = Stepper(flat, rtol=1e-6, kernel=leaf_kernel(flat) if with_kernel else None)
    ext = flat.external_inputs
    st.initialize(0.0)
    out = []
    for k in range(700):
        t = k * 1e-4
        f_c = 6000.0 * max(0.0, 1.0 - t / 0.02) if t < 0.04 else 8000.0 * min(1.0, (t - 0.04) / 0.01)
        for name, value in (("motor_torque", 150.0), ("clutch_normal_force", f_c), ("brake_normal_force", 0.0),
                            ("output_speed", 94.43), ("output_acceleration", 0.0)):
            flat.signals[ext[name]] = value
        st.advance(1e-4)
        out.append(st.outputs())
    return out, st.stats


def test_gearset_steps_bit_identically_with_the_kernel():
    ref, stats_ref = _gearset_run(False)
    fast, stats_fast = _gearset_run(True)
    assert stats_fast.n_events == stats_ref.n_events == 2      # breakaway, lock
    assert all(a == b for a, b in itertools.zip_longest(ref, fast))
