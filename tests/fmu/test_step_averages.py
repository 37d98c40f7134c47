"""Step averages of the FMU adapter (``ComponentSlave.averaged_outputs``): an output declared so is
published as its mean over the communication step just taken, and depends on no input directly.
No component of the downshift uses them since issue 28 (the HydraulicUnit publishes its pack
forces at the point: docs/accuracy.md, "Pack forces at the point"); the adapter keeps them for
components whose consumers integrate a fast signal over the step. Checked in process on the
HydraulicUnit with its pack forces declared averaged, against the trapezoid means of the same
unit's point forces on a 200 times finer step, over the piston's touch-down on pack B (two bounces
of about 50 us, the 10.7 kHz pack transient)."""
import numpy as np

from fmu.hydraulic_unit import HydraulicUnit

FORCES = ("clutch_normal_force", "brake_normal_force")
COARSE = 1e-3        # communication step of the averaging unit [s]
FINE = COARSE / 200  # step of the point unit over the compared window [s]
#: full duty from rest: the piston leaves pack C at about 0.15 s and touches pack B at about 0.21 s
DUTY = 1.0
WINDOW = (0.200, 0.215)   # [s], multiples of COARSE


class AveragedHydraulicUnit(HydraulicUnit):
    averaged_outputs = FORCES


def _started(cls):
    unit = cls(instance_name="x", resources=None)
    unit.setup_experiment(0.0)
    unit.enter_initialization_mode()
    unit.set_real([_vr(unit, "duty_cycle")], [DUTY])
    unit.exit_initialization_mode()
    return unit


def _vr(unit, name: str) -> int:
    return next(vr for vr, v in unit.vars.items() if v.name == name)


def _forces_after_steps(unit, h: float, n: int) -> np.ndarray:
    """n doSteps of h [s] at the held duty; the forces read after each: n rows x 2 [N]."""
    vrs = [_vr(unit, f) for f in FORCES]
    rows = []
    for _ in range(n):
        assert unit.do_step(unit.stepper.t, h)
        rows.append(unit.get_real(vrs))
    return np.array(rows)


def test_an_averaged_output_is_the_mean_over_the_step_just_taken():
    averaging, point = _started(AveragedHydraulicUnit), _started(HydraulicUnit)
    assert averaging.output_dependencies("brake_normal_force") == set()
    warm = round(WINDOW[0] / COARSE)
    _forces_after_steps(averaging, COARSE, warm)
    _forces_after_steps(point, COARSE, warm)
    n = round((WINDOW[1] - WINDOW[0]) / COARSE)
    means = _forces_after_steps(averaging, COARSE, n)
    k = round(COARSE / FINE)
    vrs = [_vr(point, f) for f in FORCES]
    fine = np.vstack([point.get_real(vrs), _forces_after_steps(point, FINE, n * k)])
    expected = np.array([np.trapezoid(fine[i * k:(i + 1) * k + 1], dx=FINE, axis=0) / COARSE for i in range(n)])
    peak = np.max(np.abs(fine))                            # [N], of both forces: pack C is off in the window
    assert np.max(fine[:, 1]) > 1e4                        # pack B was loaded in the window
    assert np.max(np.abs(means - expected) / peak) < 1e-3
    # and the mean is not the value at the point where the transient is resolved
    at_point = fine[k::k]
    assert np.max(np.abs(at_point - expected) / peak) > 1e-2
