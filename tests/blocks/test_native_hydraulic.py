"""The compiled hydraulic sub-step loop (blocks/native/hydraulic.c) against the Python path it
replaces (blocks/library/hydraulic_fast.py HydraulicKernel + blocks/stepper.py): the same
pieces, the same HydraulicUnit steps, events, restarts and errors, its argument checks, the
fallback, and its packing into the FMU."""
import logging
import os
import random
import shutil
import subprocess
import sys
import types
import zipfile
from importlib.machinery import EXTENSION_SUFFIXES

import numpy as np
import pytest

import blocks.native
from blocks import flatten
from blocks.library import hydraulic_fast
from blocks.library.hydraulic_fast import kernel_for
from blocks.library.hydraulics import hydraulic_unit
from blocks.stepper import Stepper, StepperError
from fmu.hydraulic_unit import HydraulicUnit

EXT = blocks.native.hydraulic()
needs_ext = pytest.mark.skipif(EXT is None, reason="blocks.native._hydraulic is not built "
                               "(python setup.py build_ext --inplace)")

#: (duty cycle [1], duration [s]): charging from rest (pack C lift-off, pack B touch-down with
#: two bounces), drain (pack B lift-off, return onto pack C with a bounce), then 60 % duty
#: (pack C lift-off again)
SEQUENCE = ((1.0, 0.25), (0.0, 0.3), (0.6, 0.15))
#: the expected event sequence: (index 0 pack_C / 1 pack_B, contact mode before it)
EVENTS = [(0, "C"), (1, "free"), (1, "B"), (1, "free"), (1, "B"), (1, "free"), (1, "B"),
          (0, "free"), (0, "C"), (0, "free"), (0, "C")]
OUTPUTS = ("chamber_pressure", "supply_pressure", "piston_position", "piston_velocity",
           "clutch_normal_force", "brake_normal_force")
#: typical magnitudes of the recorded columns (4 states, then OUTPUTS): absolute floors
SCALES = np.array([1e6, 1e-3, 1e-2, 1e6] + [1e6, 1e6, 1e-3, 1e-2, 1e4, 1e4])


# ------------------------------------------------------------------------------ the pieces
def _flat(averaged_names):
    flat = flatten(hydraulic_unit("H"), allow_external_inputs=True)
    return flat, [flat.signal_names.index(f"H.piston.{n}") for n in averaged_names]


def _random_state(kernel, mode, rng, n_avg):
    h = kernel._h
    x_c = {"C": -rng.random() * 2e-6, "free": rng.random() * 3.9e-3 + 5e-5, "B": h + rng.random() * 3e-6}[mode]
    if rng.random() < 0.2:          # near the end of the damping ramp and the switching surface
        x_c = rng.choice([-1, 1]) * kernel._delta * rng.uniform(0.5, 1.5) + (h if mode == "B" else 0.0)
    p_s = rng.uniform(1e6, 2.5e6) if rng.random() < 0.7 else kernel._p_k + rng.uniform(-40, 40) * kernel._w
    return ([rng.uniform(-1e4, 3e6), x_c, rng.uniform(-0.05, 0.05), p_s]
            + [rng.uniform(-1.0, 1.0) for _ in range(n_avg)])


def _close(a, b, rel=1e-13):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    assert np.all(np.abs(a - b) <= rel * np.maximum(np.abs(a), np.abs(b)) + 1e-300), (a, b)


@needs_ext
@pytest.mark.parametrize("averaged", [("clutch_normal_force", "brake_normal_force"), ("brake_normal_force",), ()])
@pytest.mark.parametrize("mode", ["C", "free", "B"])
def test_c_pieces_equal_the_python_kernel(mode, averaged):
    flat, avg = _flat(averaged)
    kernel = kernel_for(flat, avg)
    assert kernel.native_integrate is not None
    piston = flat.leaves[2].block
    piston.memory["contact"] = mode
    m = EXT.MODES[mode]
    rng = random.Random(hash((mode, averaged)) & 0xFFFF)
    for _ in range(300):
        flat.set_external_inputs({"duty_cycle": rng.choice([0.0, 1.0, rng.random(), 1.3])})
        kernel.prepare()
        k, w = kernel._constants, kernel._which
        y = _random_state(kernel, mode, rng, len(avg))
        _close(EXT._rhs(k, m, w, y), kernel.rhs(0.0, y))
        c_jac, py_jac = EXT._jacobian(k, m, w, y), kernel.jacobian(0.0, y)
        assert len(c_jac) == len(py_jac) == 4 + len(avg)
        for c_row, py_row in zip(c_jac, py_jac):
            _close(c_row, py_row)
        _close(EXT._indicators(k, m, w, y), kernel.event_indicators(0.0, y))
        h = 10 ** rng.uniform(-8, -3)
        r = [rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 8) for _ in y]
        _close(EXT._solve(k, m, w, y, h, r), kernel.solver(py_jac, h)(r))


def test_constants_layout_is_the_extensions():
    """prepare() builds the tuple in the documented order: each entry is the attribute named."""
    flat, avg = _flat(("clutch_normal_force",))
    kernel = kernel_for(flat, avg, native=False)
    assert kernel._constants == tuple(getattr(kernel, f"_{name}") for name in hydraulic_fast.CONSTANT_NAMES)
    if EXT is not None:
        assert EXT.CONSTANT_NAMES == hydraulic_fast.CONSTANT_NAMES


# ------------------------------------------------------------------------- the HydraulicUnit
def _unit(native: bool) -> HydraulicUnit:
    unit = HydraulicUnit(instance_name="x", resources=None)
    unit.stepper.set_kernel(kernel_for(unit.flat, unit.stepper.averaged, native=native))
    return unit


def _record_events(unit) -> list:
    """(t, index, mode before) of each event the unit's blocks handle."""
    events = []
    handle = unit.flat.handle_event
    piston = unit.flat.leaves[2].block

    def recording(t, x, index):
        events.append((t, index, piston.memory["contact"]))
        return handle(t, x, index)
    unit.flat.handle_event = recording
    return events


def _count_native_calls(unit) -> dict:
    """Wrap the kernel's native_integrate: {status: calls}."""
    kernel = unit.stepper._kernel
    calls: dict = {}
    native = kernel.native_integrate

    def counting(*args):
        out = native(*args)
        calls[out[0]] = calls.get(out[0], 0) + 1
        return out
    kernel.native_integrate = counting
    unit.stepper.set_kernel(kernel)
    return calls


def _vrs(unit):
    by_name = {v.name: vr for vr, v in unit.vars.items()}
    return by_name["duty_cycle"], [by_name[n] for n in OUTPUTS]


def _start(unit, duty: float) -> None:
    vr_duty, _ = _vrs(unit)
    unit.setup_experiment(0.0)
    unit.enter_initialization_mode()
    unit.set_real([vr_duty], [duty])
    unit.exit_initialization_mode()


def _steps(unit, h: float, duties) -> np.ndarray:
    """One row per step (set duty, doStep, get): the 4 states, then OUTPUTS."""
    vr_duty, vr_out = _vrs(unit)
    rows = []
    for duty in duties:
        unit.set_real([vr_duty], [duty])
        assert unit.do_step(unit.stepper.t, h)
        rows.append(list(unit.stepper.x) + unit.get_real(vr_out))
    return np.array(rows)


def _duties(h: float) -> list:
    return [d for d, span in SEQUENCE for _ in range(round(span / h))]


def assert_rows_agree(a: np.ndarray, b: np.ndarray, rel: float) -> None:
    assert a.shape == b.shape
    bad = np.abs(a - b) > rel * np.maximum(np.abs(a), np.abs(b)) + 1e-12 * SCALES
    assert not bad.any(), f"first disagreement at step {np.argwhere(bad)[0]}"


@needs_ext
@pytest.mark.parametrize("h", [1e-4, 1e-3])
def test_unit_steps_natively_as_in_python(h):
    native, python = _unit(True), _unit(False)
    assert native.stepper._native is not None and python.stepper._native is None
    calls = _count_native_calls(native)
    ev_n, ev_p = _record_events(native), _record_events(python)
    duties = _duties(h)
    _start(native, duties[0])
    _start(python, duties[0])
    rows_n, rows_p = _steps(native, h, duties), _steps(python, h, duties)
    # the sequence goes through every contact change (independent of the integrator)
    assert [(i, mode) for _, i, mode in ev_p] == EVENTS
    assert [(i, mode) for _, i, mode in ev_n] == EVENTS
    np.testing.assert_allclose([t for t, _, _ in ev_n], [t for t, _, _ in ev_p], rtol=1e-9, atol=0.0)
    assert_rows_agree(rows_n, rows_p, 1e-9)
    assert rows_n[:, 4 + OUTPUTS.index("brake_normal_force")].max() > 1e4     # pack B was loaded
    # the native path did the work: each step ended in it, and it announced each event's
    # sub-step, which Python then took (its f0 + 2 stage right-hand sides and its Jacobian again)
    sn, sp = native.stepper.stats, python.stepper.stats
    assert calls == {0: len(duties), 1: len(EVENTS)}
    announced = calls[1]
    assert (sn.n_steps, sn.n_substeps, sn.n_rejected, sn.n_events) == \
        (sp.n_steps, sp.n_substeps, sp.n_rejected, sp.n_events)
    assert sn.n_substeps > 2 * len(duties)           # the pack ringing needs sub-steps
    assert sn.n_rhs == sp.n_rhs + 3 * announced
    assert sn.n_jacobians == sp.n_jacobians + announced
    assert native.stepper.h_guess == pytest.approx(python.stepper.h_guess, rel=1e-9)


@needs_ext
def test_restart_from_a_saved_state_continues_identically():
    h = 1e-4
    duties = _duties(h)
    middle = round(0.2098 / h)                      # between pack B's touch-down and its bounces
    unit = _unit(True)
    _start(unit, duties[0])
    _steps(unit, h, duties[:middle])
    saved = unit.stepper.get_state()
    assert saved["memory"]["HydraulicUnit.piston"]["contact"] in ("B", "free")
    first = _steps(unit, h, duties[middle:])
    unit.stepper.set_state(saved)
    again = _steps(unit, h, duties[middle:])
    assert np.array_equal(first, again)
    # the saved state also restarts the Python path, with the same results
    python = _unit(False)
    _start(python, duties[0])
    python.stepper.set_state(saved)
    assert_rows_agree(_steps(python, h, duties[middle:]), first, 1e-9)


def _stepper(native: bool, **options) -> Stepper:
    flat, avg = _flat(("clutch_normal_force", "brake_normal_force"))
    stepper = Stepper(flat, averaged=avg, kernel=kernel_for(flat, avg, native=native), **options)
    flat.set_external_inputs({"duty_cycle": 1.0})
    stepper.initialize(0.0)
    return stepper


def _failure(stepper, steps, h) -> str:
    with pytest.raises(StepperError) as info:
        for _ in range(steps):
            stepper.advance(h)
    return str(info.value)


@needs_ext
def test_step_size_underflow_is_reported_as_in_python():
    """A NaN duty cycle (the stepper does not check inputs; the FMU would refuse them) makes every
    sub-step non-finite: the step size shrinks to underflow."""
    messages = []
    for native in (True, False):
        stepper = _stepper(native)
        stepper.advance(1e-4)
        stepper.flat.set_external_inputs({"duty_cycle": float("nan")})
        messages.append(_failure(stepper, 1, 1e-4))
        assert stepper.stats.n_rejected > 10
    assert messages[0].startswith("step size underflow at t = 0.0001 s (sub-step ")
    assert messages[0] == messages[1]


@pytest.mark.parametrize("h", [0.0, -1e-4, float("inf"), float("nan")])
def test_a_step_must_be_positive_and_finite(h):
    with pytest.raises(StepperError, match="must be positive and finite"):
        _stepper(EXT is not None).advance(h)


@needs_ext
def test_sub_step_limit_is_reported_as_in_python():
    messages = [_failure(_stepper(native, max_substeps=5), 10, 1e-3) for native in (True, False)]
    assert messages[0].startswith("more than 5 sub-steps in one step at t = ")
    assert messages[0] == messages[1]


@needs_ext
def test_sub_step_limit_counts_the_announced_sub_step():
    """The limit is per call of the stepper's _integrate: the compiled sub-steps and the one
    they announce count together, as in the Python loop. The third 0.1 ms step from rest
    (57 sub-steps, the pack C lift-off among them) under every limit up to 60: the lower
    ones stop it, on both paths alike and with the same message."""
    outcomes = []
    for limit in range(1, 61):
        per_path = []
        for native in (True, False):
            stepper = _stepper(native)
            stepper.advance(1e-4)
            stepper.advance(1e-4)
            stepper.max_substeps = limit
            try:
                stepper.advance(1e-4)
                message = None
            except StepperError as exc:
                message = str(exc)
            per_path.append((message, stepper.stats.n_events, stepper.stats.n_substeps, stepper.x))
        assert per_path[0] == per_path[1], limit
        outcomes.append(per_path[0])
    assert outcomes[0][0] is not None and outcomes[-1][0] is None
    assert outcomes[-1][1] == 1                     # the lift-off was located


# ----------------------------------------------------------------------------- bad arguments
def _good_args():
    flat, avg = _flat(("clutch_normal_force", "brake_normal_force"))
    kernel = kernel_for(flat, avg)
    return [kernel._constants, 1, (0, 1), 0.0, [0.0, -2e-7, 0.0, 2e6, 0.0, 0.0], 1e-4, 0.0, 1e-6,
            [1.0, 1e-11, 1e-9, 1.0], 100_000]


@needs_ext
@pytest.mark.parametrize("index, value, error, words", [
    (0, list(range(24)), TypeError, "constants must be a tuple"),
    (0, (1.0,) * 23, ValueError, "constants has 23 values, expected 24"),
    (0, (1.0,) * 23 + ("x",), TypeError, "constants[23] must be a float"),
    (1, 3, ValueError, "mode must be 0 (free), 1 (C) or 2 (B)"),
    (1, "C", TypeError, "mode must be an int"),
    (2, [0], TypeError, "which must be a tuple"),
    (2, (0, 2), ValueError, "which[1] must be 0 (F_C) or 1 (F_B)"),
    (2, (0,) * 9, ValueError, "which has 9 averaged outputs"),
    (3, float("nan"), ValueError, "t must be finite"),
    (4, [0.0] * 5, ValueError, "y has 5 values, expected 6"),
    (4, None, TypeError, "y must be a list or tuple"),
    (5, float("inf"), ValueError, "t_end must be finite"),
    (6, None, TypeError, "h_guess must be a float"),
    (7, "tight", TypeError, "rtol must be a float"),
    (7, -1e-6, ValueError, "rtol must be >= 0"),
    (8, [1.0] * 3, ValueError, "atol has 3 values, expected 4"),
    (8, [1.0, 1.0, float("nan"), 1.0], ValueError, "atol[2] must be finite"),
    (9, 1.5, TypeError, "max_substeps must be an int"),
    (9, -1, ValueError, "max_substeps must be >= 0"),
    (9, -10**30, ValueError, "max_substeps must be >= 0"),
    (2, (0, 10**30), ValueError, "which[1] must be 0 (F_C) or 1 (F_B)"),
    (2, (0, 1.0), TypeError, "which[1] must be an int"),
])
def test_integrate_refuses_bad_arguments(index, value, error, words):
    args = _good_args()
    args[index] = value
    with pytest.raises(error) as info:
        EXT.integrate(*args)
    assert words in str(info.value)


@needs_ext
def test_integrate_checks_the_number_of_arguments():
    with pytest.raises(TypeError, match=r"integrate\(constants, .*\) takes 10 positional arguments \(9 given\)"):
        EXT.integrate(*_good_args()[:9])
    status, t, y, h, h_guess, *counts = EXT.integrate(*_good_args())
    assert status == 0 and t == 1e-4 and len(y) == 6 and h_guess > 0.0 and min(counts) >= 0
    # as the Python loop: a step-size guess <= 0 or NaN means none, a huge limit none either
    for no_guess in (0.0, -1.0, float("nan")):
        args = _good_args()
        args[6], args[9] = no_guess, 10**30
        assert EXT.integrate(*args) == (status, t, y, h, h_guess, *counts)


# ---------------------------------------------------------------------------- the fallback
def test_without_the_extension_the_python_path_runs(monkeypatch):
    monkeypatch.setattr(blocks.native, "hydraulic", lambda: None)
    unit = HydraulicUnit(instance_name="x", resources=None)
    assert unit.stepper._kernel is not None and unit.stepper._kernel.native_integrate is None
    assert unit.stepper._native is None
    _start(unit, 1.0)
    rows = _steps(unit, 1e-4, [1.0] * 20)
    assert rows[-1, 1] > 1e-7                       # lifted off pack C and moving toward B


def test_an_extension_of_another_layout_is_not_used(monkeypatch):
    stale = types.SimpleNamespace(CONSTANT_NAMES=("gin", "gout"), __file__="stale/_hydraulic.so")
    monkeypatch.setattr(blocks.native, "hydraulic", lambda: stale)
    flat, avg = _flat(())
    with pytest.warns(RuntimeWarning, match="another constants layout"):
        kernel = kernel_for(flat, avg)
    assert kernel.native_integrate is None


# ---------------------------------------------------------------------------- FMU packing
def _extension_names(names) -> list:
    return [n for n in names if any(n == f"resources/blocks/native/_hydraulic{s}" for s in EXTENSION_SUFFIXES)]


@needs_ext
def test_the_fmu_carries_and_loads_the_extension(tmp_path):
    from fmu.build import build
    (path,) = build(["HydraulicUnit"], out=tmp_path / "fmus")
    with zipfile.ZipFile(path) as z:
        assert _extension_names(z.namelist())
        z.extractall(tmp_path / "unzipped")
    resources = tmp_path / "unzipped" / "resources"
    # a fresh interpreter that imports blocks from the FMU only (not from this checkout)
    code = (f"import sys; sys.path.insert(0, {str(resources)!r})\n"
            "import blocks, blocks.native\n"
            "from fmu.hydraulic_unit import HydraulicUnit\n"
            "u = HydraulicUnit(instance_name='x', resources=None)\n"
            "print(blocks.__file__); print(blocks.native.hydraulic().__file__)\n"
            "print(u.stepper._native is not None)\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                         text=True, check=True).stdout.split("\n")
    assert out[0].startswith(str(resources)) and out[1].startswith(str(resources)), out
    assert out[2] == "True"


def test_building_without_the_extension_warns(tmp_path, caplog):
    from fmu import build as fmu_build
    staged = tmp_path / "blocks"
    shutil.copytree(fmu_build.PACKAGES["blocks"], staged,
                    ignore=shutil.ignore_patterns("__pycache__", "_hydraulic*"))
    with caplog.at_level(logging.WARNING, logger="fmu.build"):
        fmu_build._check_extensions({"blocks": staged})
    assert "blocks.native._hydraulic is not built: the HydraulicUnit integrates in Python" in caplog.text


def test_the_fmus_are_rebuilt_when_the_c_source_changes(tmp_path, monkeypatch):
    from fmu import build as fmu_build
    from fmu.build import sources_digest
    copy = {name: tmp_path / name for name in fmu_build.PACKAGES}
    for name, source in fmu_build.PACKAGES.items():
        shutil.copytree(source, copy[name], ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(fmu_build, "PACKAGES", copy)
    before = sources_digest()
    c_source = copy["blocks"] / "native" / "hydraulic.c"
    c_source.write_text(c_source.read_text() + "\n/* changed */\n")
    assert sources_digest() != before
