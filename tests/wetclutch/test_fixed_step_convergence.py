"""The fixed-step co-simulated downshift converges to the monolithic run as the step falls (issue 28):
from the system's 1e-4 s step down, each halving or more of the step leaves the friction work and
the filtered jerk no farther from the monolithic reference. (With the pack forces published as step
means they did not: 2e-5 s was worse than 5e-5 s, -0.43 % against +0.01 % friction work;
docs/accuracy.md, "Pack forces at the point".)"""
import pytest

from wetclutch import accuracy, cosimulation

pytestmark = pytest.mark.slow   # three whole downshifts, the finest about 150,000 doSteps

#: communication steps [s], coarse to fine (Jacobi, hold, feedthrough refresh: the system's defaults)
STEPS = (1e-4, 5e-5, 2e-5)
KPIS = ("friction_work_J", "peak_jerk_filtered_m_s3")


def test_kpi_errors_do_not_grow_as_the_step_falls(built_fmus, downshift_reference, cosim_downshift_to_window):
    fmu_dir = next(iter(built_fmus.values())).parent
    errors = {}
    for h in STEPS:
        if h == STEPS[0]:       # the system's own step: the session's run of it (tests/conftest.py)
            run = cosim_downshift_to_window
            assert run.result.info["base_step"] == h
        else:
            run = cosimulation.run_downshift_cosim(accuracy.END_AT_WINDOW, step_size=h, fmu_dir=fmu_dir)
        assert run.kpis["shift_completed"], h
        errors[h] = {k: abs(run.kpis[k] / downshift_reference.kpis[k] - 1.0) for k in KPIS}
    print(errors)
    for coarse, fine in zip(STEPS, STEPS[1:]):
        for k in KPIS:
            assert errors[fine][k] <= errors[coarse][k], (k, coarse, fine, errors)
    assert errors[STEPS[0]]["friction_work_J"] < 0.005       # issue 28's 0.5 % already at the system's step
