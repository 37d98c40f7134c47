"""The generic compiled sub-step loop (blocks/native/stepper.c) against the Python loop of
blocks/stepper.py it replaces: the same results, statistics and step-size guesses bit for bit
for one-block kernels (Gearset, Vehicle, Motor, their FMUs), an analytic Jacobian, flattened
systems without a kernel (step averages, sampled blocks, events, restored states), the same
errors, callbacks' exceptions unchanged, and the fallback without the extension."""
import math
import random
import struct
import types

import pytest

import blocks.native
import blocks.stepper
from blocks import System, flatten, nominal_parameters
from blocks.kernels import LeafKernel, leaf_kernel
from blocks.library.gearset import Gearset
from blocks.library.motor import Motor
from blocks.library.vehicle import Vehicle
from blocks.stepper import Stepper, StepperError
from fmu.gearset import Gearset as GearsetFMU
from fmu.motor import Motor as MotorFMU
from fmu.vehicle import Vehicle as VehicleFMU
from test_framework import Ball, DiscreteFeedback, Integrator, Lag

EXT = blocks.native.stepper()
needs_ext = pytest.mark.skipif(EXT is None, reason="blocks.native._stepper is not built "
                               "(python setup.py build_ext --inplace)")
P = nominal_parameters()


def _flat(block):
    return flatten(block, allow_external_inputs=True)


def _slots(flat, names):
    return [flat.signal_names.index(f"{flat.name}.{n}") for n in names]


def _run(flat, stepper, inputs, h, steps):
    """One row per step: set the inputs of step k (``inputs(k)``: {name: value}), advance h,
    then every output (step averages in their slots) and the step-size guess."""
    rows = []
    for k in range(steps):
        if inputs is not None:
            flat.set_external_inputs(inputs(k))
        stepper.advance(h)
        rows.append(stepper.outputs() + [stepper.h_guess])
    return rows


def _both(make, inputs, h, steps, **options):
    """(rows, stats) of the Python loop and of the compiled one, each on a fresh system."""
    out = []
    for native in (False, True):
        flat, kernel, averaged = make()
        stepper = Stepper(flat, kernel=kernel, averaged=averaged, native=native, **options)
        assert (stepper._native is not None) == native
        if inputs is not None:
            flat.set_external_inputs(inputs(0))
        stepper.initialize(0.0)
        out.append((_run(flat, stepper, inputs, h, steps), stepper.stats.as_dict()))
    return out


def assert_identical(python, native):
    """The same rows bit for bit (== would take -0.0 for 0.0), the same statistics."""
    (rows_p, stats_p), (rows_n, stats_n) = python, native
    assert len(rows_p) == len(rows_n)
    for k, (a, b) in enumerate(zip(rows_p, rows_n)):
        assert _bits(a) == _bits(b), f"step {k}: {a} != {b}"
    assert stats_p == stats_n


def _bits(values):
    """The IEEE bits of floats (NaN compares equal to itself, -0.0 differs from 0.0)."""
    return [struct.pack("<d", v) for v in values]


# ------------------------------------------------------------------ one-block kernels
def _gearset_inputs(k):
    """The scenario of tests/blocks/test_kernels.py: clutch C released until it breaks away, the motor
    speeds up, C applied again until it locks."""
    t = k * 1e-4
    f_c = 6000.0 * max(0.0, 1.0 - t / 0.02) if t < 0.04 else 8000.0 * min(1.0, (t - 0.04) / 0.01)
    return {"motor_torque": 150.0, "clutch_normal_force": f_c, "brake_normal_force": 0.0,
            "output_speed": 94.43, "output_acceleration": 0.0}


def _gearset(averaged_names=()):
    def make():
        flat = _flat(Gearset("G", P))
        averaged = _slots(flat, averaged_names)
        return flat, leaf_kernel(flat, averaged), averaged
    return make


@needs_ext
@pytest.mark.parametrize("averaged", [(), ("clutch_torque", "output_torque")])
def test_gearset_breakaway_and_relock_bit_identical(averaged):
    python, native = _both(_gearset(averaged), _gearset_inputs, 1e-4, 700)
    assert native[1]["n_events"] == 2               # breakaway, lock
    assert_identical(python, native)


@needs_ext
@pytest.mark.parametrize("h", [1e-4, 1e-3])
@pytest.mark.parametrize("block, inputs", [
    (lambda: Vehicle("V", P), lambda k: {"driveshaft_torque": 400.0 + 300.0 * math.sin(k / 15.0)}),
    (lambda: Motor("M", P), lambda k: {"speed": 50.0 + 2.0 * k, "acceleration": 200.0 * math.cos(k / 10.0)}),
])
def test_vehicle_and_motor_bit_identical(block, inputs, h):
    def make():
        flat = _flat(block())
        return flat, leaf_kernel(flat), []
    python, native = _both(make, inputs, h, 300)
    assert_identical(python, native)


class _AnalyticBall(LeafKernel):
    """The Ball's one-block kernel with its exact Jacobian d(v, -g)/d(h, v)."""

    def jacobian(self, t, y):
        return [[0.0, 1.0], [0.0, 0.0]]


@needs_ext
def test_an_analytic_jacobian_is_called_back():
    def make():
        flat = _flat(Ball("B"))
        return flat, _AnalyticBall(flat), []
    python, native = _both(make, None, 5e-3, 220)
    assert native[1]["n_events"] == 2 and native[1]["n_jacobians"] > 0
    assert_identical(python, native)


# ----------------------------------------------------------------------------- FMUs
def _fmu_rows(cls, native, inputs, h, steps):
    fmu = cls(instance_name="x", resources=None)
    fmu.stepper.native = native
    assert (fmu.stepper._native is not None) == native
    vrs = {v.name: vr for vr, v in fmu.vars.items()}
    outs = [vr for vr, _ in fmu.variables.slots("output")]
    fmu.setup_experiment(0.0)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    rows = []
    for k in range(steps):
        values = inputs(k)
        fmu.set_real([vrs[n] for n in values], list(values.values()))
        assert fmu.do_step(k * h, h)
        rows.append(fmu.get_real(outs))
    return rows, fmu.stepper.stats.as_dict()


@needs_ext
@pytest.mark.parametrize("cls, inputs, h", [
    (GearsetFMU, _gearset_inputs, 1e-4),
    (VehicleFMU, lambda k: {"driveshaft_torque": 250.0 * (k % 7)}, 1e-3),
    (MotorFMU, lambda k: {"speed": 10.0 * k, "acceleration": 100.0}, 1e-4),
])
def test_the_component_fmus_step_natively_and_bit_identically(cls, inputs, h):
    steps = 700 if cls is GearsetFMU else 200
    assert_identical(_fmu_rows(cls, False, inputs, h, steps), _fmu_rows(cls, True, inputs, h, steps))


# ---------------------------------------------------------- systems without a kernel
def _ball_and_lag():
    """A bouncing ball (events) whose height a first-order lag follows; both step-averaged."""
    flat = flatten(System("S", [Ball("ball"), Lag("lag")], [("ball.height", "lag.u")]))
    return flat, None, _slots(flat, ("ball.height", "lag.y"))


def _sampled_feedback():
    """An integrator under a sampled feedback (every 0.02 s), and a lag of it, averaged."""
    flat = flatten(System("S", [Integrator("i"), DiscreteFeedback("fb", sample_period=0.02), Lag("lag")],
                          [("i.y", "fb.u"), ("fb.y", "i.u"), ("i.y", "lag.u")]))
    return flat, None, _slots(flat, ("lag.y",))


def _motor_and_vehicle():
    """The motor driving the vehicle's driveshaft directly (two library blocks), averaged torque."""
    flat = _flat(System("S", [Motor("M", P), Vehicle("V", P)],
                        [("M.torque", "V.driveshaft_torque"), ("V.driveshaft_speed", "M.speed"),
                         ("V.driveshaft_acceleration", "M.acceleration")]))
    return flat, None, _slots(flat, ("M.torque", "V.acceleration"))


@needs_ext
@pytest.mark.parametrize("make, h, steps, events", [(_ball_and_lag, 5e-3, 220, 2),
                                                    (_sampled_feedback, 0.01, 150, 0),
                                                    (_motor_and_vehicle, 1e-3, 300, 0)])
def test_systems_without_a_kernel_bit_identical(make, h, steps, events):
    python, native = _both(make, None, h, steps)
    assert native[1]["n_events"] == events
    assert native[1]["n_substeps"] >= steps
    assert_identical(python, native)


@needs_ext
def test_a_restored_state_continues_bit_identically():
    flat, _, averaged = _ball_and_lag()
    stepper = Stepper(flat, averaged=averaged)
    assert stepper._native is not None
    stepper.initialize(0.0)
    _run(flat, stepper, None, 5e-3, 100)
    saved = stepper.get_state()
    first = _run(flat, stepper, None, 5e-3, 120)
    stepper.set_state(saved)
    assert _run(flat, stepper, None, 5e-3, 120) == first
    # the Python loop from the same saved state: the same steps
    flat_p, _, averaged_p = _ball_and_lag()
    python = Stepper(flat_p, averaged=averaged_p, native=False)
    python.initialize(0.0)
    python.set_state(saved)
    assert _run(flat_p, python, None, 5e-3, 120) == first
    assert stepper.stats.n_events >= 2


# ---------------------------------------------------------------------------- errors
def _failure(native, make, prepare, h, steps, **options):
    """(exception type, message, stats) of a run that must fail."""
    flat, kernel, averaged = make()
    stepper = Stepper(flat, kernel=kernel, averaged=averaged, native=native, **options)
    stepper.initialize(0.0)
    prepare(flat, stepper)
    with pytest.raises(Exception) as info:
        for _ in range(steps):
            stepper.advance(h)
    return type(info.value), str(info.value)


def _vehicle():
    flat = _flat(Vehicle("V", P))
    return flat, leaf_kernel(flat), []


@needs_ext
def test_step_size_underflow_as_in_python():
    """A NaN input (the FMU would refuse it, the stepper does not check) makes every sub-step
    non-finite: the step size shrinks to underflow."""
    def nan_torque(flat, stepper):
        stepper.advance(1e-3)
        flat.set_external_inputs({"driveshaft_torque": float("nan")})
    outcomes = [_failure(native, _vehicle, nan_torque, 1e-3, 1) for native in (False, True)]
    assert outcomes[0] == outcomes[1]
    assert outcomes[1][0] is StepperError and outcomes[1][1].startswith("step size underflow at t = 0.001 s")


@needs_ext
@pytest.mark.parametrize("limit", [1, 2, 3, 5])
def test_sub_step_limit_as_in_python(limit):
    outcomes = [_failure(native, _ball_and_lag, lambda f, s: None, 0.5, 3, max_substeps=limit)
                for native in (False, True)]
    assert outcomes[0] == outcomes[1]
    assert outcomes[1][0] is StepperError
    assert outcomes[1][1].startswith(f"more than {limit} sub-steps in one step at t = ")


@needs_ext
def test_a_zero_error_scale_divides_by_zero_as_in_python():
    """atol 0 at a state that stays 0 (a lag at rest): Python's error norm divides by zero."""
    def make():
        flat = flatten(System("S", [Lag("lag")], inputs={"u": "lag.u"}), allow_external_inputs=True)
        flat.set_external_inputs({"u": 0.0})
        return flat, None, []
    outcomes = [_failure(native, make, lambda f, s: None, 1e-3, 1, atol=[0.0]) for native in (False, True)]
    assert outcomes[0] == outcomes[1] == (ZeroDivisionError, "float division by zero")


class ModelFailure(Exception):
    """Raised by a model callback."""


class _Failing(LeafKernel):
    """The Vehicle's kernel, failing in ``where`` at its n-th call."""

    def __init__(self, flat, where, n):
        super().__init__(flat)
        self._where, self._n, self._calls = where, n, 0

    def _count(self, where):
        if where == self._where:
            self._calls += 1
            if self._calls == self._n:
                raise ModelFailure(f"{where} failed at call {self._n}")

    def rhs(self, t, y):
        self._count("rhs")
        return super().rhs(t, y)

    def event_indicators(self, t, y):
        self._count("event_indicators")
        return [1.0]

    def jacobian(self, t, y):
        """Any Jacobian will do for these tests (the same on both paths)."""
        self._count("jacobian")
        return [[0.0, 1e-3], [0.0, -1e-2]]


@needs_ext
@pytest.mark.parametrize("where, n", [("rhs", 1), ("rhs", 4), ("rhs", 9), ("jacobian", 2),
                                      ("event_indicators", 2)])
def test_an_exception_in_a_callback_propagates_unchanged(where, n, monkeypatch):
    """Raised at the n-th call of a callback (inside the compiled loop on the native path):
    the same exception, raised where the model raised it, at the same time."""
    outcomes = []
    for native in (False, True):
        flat = _flat(Vehicle("V", P))
        monkeypatch.setattr(flat, "n_events", 1)        # so that the indicators are called
        kernel = _Failing(flat, where, n)
        if where != "jacobian":
            kernel.jacobian = None                      # differences
        stepper = Stepper(flat, kernel=kernel, native=native)
        assert (stepper._native is not None) == native
        flat.set_external_inputs({"driveshaft_torque": 300.0})
        stepper.initialize(0.0)
        with pytest.raises(ModelFailure) as info:
            for _ in range(5):
                stepper.advance(1e-3)
        outcomes.append((str(info.value), stepper.t))
        assert info.traceback[-1].name == "_count"      # raised where the model raised it
        assert any(entry.name == "_native_substeps" for entry in info.traceback) == native
    assert outcomes[0] == outcomes[1]


@needs_ext
@pytest.mark.parametrize("result, error, words", [
    (lambda y: [0.0], ValueError, "rhs(t, y) has 1 values, expected 2"),
    (lambda y: 3.0, TypeError, "rhs(t, y) is a float, not a sequence of floats"),
    (lambda y: [0.0, "x"], TypeError, "rhs(t, y)[1] is a str, not a float"),
])
def test_a_bad_right_hand_side_is_named(result, error, words):
    with pytest.raises(error) as info:
        EXT.integrate(lambda t, y: result(y), None, None, 0, [1.0, 1.0], 0.0, [0.0, 0.0], 1e-3, 0.0,
                      1e-6, [1e-8, 1e-8], 100)
    assert words in str(info.value)


class _Clears:
    """A number whose conversion to float empties the list that holds it (Python code running
    in the middle of the C code's reading of that list)."""

    def __init__(self, owner: list):
        self.owner = owner

    def __float__(self):
        self.owner.clear()
        return 0.0


@needs_ext
def test_a_list_emptied_while_it_is_read_is_an_error_not_a_crash():
    """The items are held, and the length checked, across each conversion: a list changed by a
    conversion raises RuntimeError (reading on through the freed item array crashed)."""
    y = [0.0] * 2000
    y[0] = _Clears(y)
    with pytest.raises(RuntimeError, match="y changed size while its values were read"):
        EXT.integrate(lambda t, y: [0.0] * len(y), None, None, 0, [1.0], 0.0, y, 1e-3, 0.0, 1e-6, [1e-8], 10)

    def rhs(t, y):
        out = [0.0] * len(y)
        out[0] = _Clears(out)
        return out
    with pytest.raises(RuntimeError, match=r"rhs\(t, y\) changed size while its values were read"):
        EXT.integrate(rhs, None, None, 0, [1.0], 0.0, [1.0] + [0.0] * 2000, 1e-3, 0.0, 1e-6, [1e-8], 10)

    def jacobian(t, y):
        rows = [[0.0] * len(y) for _ in y]
        rows[0][0] = _Clears(rows)
        return rows
    with pytest.raises(RuntimeError, match="changed size while its rows were read"):
        EXT.integrate(lambda t, y: [0.0] * len(y), jacobian, None, 0, [1.0, 1.0, 1.0], 0.0, [1.0] * 3, 1e-3,
                      0.0, 1e-6, [1e-8] * 3, 10)


@needs_ext
@pytest.mark.parametrize("index, value, error, words", [
    (0, None, TypeError, "rhs must be callable"),
    (1, 1.0, TypeError, "jacobian must be callable or None"),
    (3, 2, ValueError, "n_events must be > 0 with event_indicators, 0 without"),
    (4, [], ValueError, "expected 1 <= len(scale) <= len(y)"),
    (6, (0.0,), ValueError, "expected 1 <= len(scale) <= len(y)"),
    (6, None, TypeError, "y must be a list or tuple"),
    (5, float("nan"), ValueError, "t must be finite"),
    (9, -1.0, ValueError, "rtol must be >= 0"),
    (10, [1.0], ValueError, "atol has 1 values, expected 2"),
    (11, -1, ValueError, "max_substeps must be >= 0"),
])
def test_integrate_refuses_bad_arguments(index, value, error, words):
    args = [lambda t, y: [y[1], -1.0], None, None, 0, [1.0, 1.0], 0.0, [0.0, 0.0], 1e-3, 0.0, 1e-6,
            [1e-8, 1e-8], 100]
    assert EXT.integrate(*args)[0] == 0
    args[index] = value
    with pytest.raises(error) as info:
        EXT.integrate(*args)
    assert words in str(info.value)


# ------------------------------------------------------------------------ the LU alone
@needs_ext
@pytest.mark.parametrize("n, m", [(1, 1), (2, 4), (3, 3), (5, 7)])
def test_lu_and_solve_equal_the_python_ones(n, m):
    """Random (partly singular, partly zero) Jacobians with quadrature rows, against
    Stepper._lu and ._solve, bit for bit."""
    flat, _, averaged = _ball_and_lag()
    stepper = Stepper(flat, native=False)
    stepper.flat = types.SimpleNamespace(n_states=n)     # _lu reads only the size
    rng = random.Random(n * 100 + m)
    for _ in range(200):
        J = [[rng.choice([0.0, rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 6)]) for _ in range(n)]
             for _ in range(m)]
        h = 10 ** rng.uniform(-8, -1)
        if rng.random() < 0.2:                           # a zero pivot
            J[0][0] = 2.0 / h
        r = [rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 8) for _ in range(m)]
        assert _bits(EXT._solve(J, n, h, r)) == _bits(stepper._solve(stepper._lu(J, h), r))



# ---------------------------------------------------------------------------- fallback
def test_without_the_extension_the_python_loop_runs(monkeypatch):
    monkeypatch.setattr(blocks.native, "stepper", lambda: None)
    fmu = GearsetFMU(instance_name="x", resources=None)
    assert fmu.stepper.native and fmu.stepper._native is None
    flat, kernel, _ = _gearset()()
    stepper = Stepper(flat, kernel=kernel)
    assert stepper._native is None
    flat.set_external_inputs(_gearset_inputs(0))
    stepper.initialize(0.0)
    rows = _run(flat, stepper, _gearset_inputs, 1e-4, 300)
    assert stepper.stats.n_events == 1 and len(rows) == 300


def test_a_build_of_another_calling_convention_is_not_used(monkeypatch):
    stale = types.SimpleNamespace(API=0, __file__="stale/_stepper.so")
    monkeypatch.setattr(blocks.native, "_stepper", stale, raising=False)
    with pytest.warns(RuntimeWarning, match="another calling convention"):
        assert blocks.native.stepper() is None


def test_the_switch():
    """native=False, the module default and the property; a kernel with its own solver keeps
    the Python loop (the C LU would round otherwise)."""
    flat, kernel, _ = _gearset()()
    assert Stepper(flat, kernel=kernel, native=False)._native is None
    stepper = Stepper(flat, kernel=kernel)
    assert stepper.native
    stepper.native = False
    assert stepper._native is None
    stepper.native = True
    assert (stepper._native is not None) == (EXT is not None)
    default = blocks.stepper.NATIVE
    try:
        blocks.stepper.NATIVE = False
        assert not Stepper(flat, kernel=kernel).native
    finally:
        blocks.stepper.NATIVE = default
    with_solver = _AnalyticBall(_flat(Ball("B")))
    with_solver.solver = lambda J, h: None
    assert Stepper(with_solver.flat, kernel=with_solver)._native is None
