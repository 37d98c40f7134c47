"""The variable-step master on the charging test (the HydraulicUnit alone, nothing exchanged) against the
tight monolithic reference (:data:`wetclutch.scenarios.TIGHT`: its rows every 1e-5 s), issue 28 item 2.

Nothing is exchanged, so the values at the communication points are the FMU's own integration whatever the
step; what the steps decide is how well the rows, read between the points by linear interpolation (as the
KPIs' crossings and any plot read them), follow the run. Step doubling alone estimates nothing there (the
coarse step and its halves integrate the same unforced FMU) and the steps grow to the largest: the error
between the rows stays at 10 ... 20 % of the chamber pressure at every tolerance. By default the chord term
bounds every Real output's interpolation error when nothing is exchanged (cosim/algorithm/variable_step.py,
"Hold error"), and the error falls with the tolerance and with the minimum step (docs/accuracy.md)."""
import numpy as np
import pytest

from wetclutch import reference_cache
from wetclutch.cosimulation import run_charging_cosim

#: the recorded signals compared with the reference between the rows
SIGNALS = ("piston_position", "chamber_pressure", "supply_pressure")
TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)
#: minimum steps [s] at TOL 1e-5, falling to the default (None: two grid steps, 2e-5 s)
MIN_STEPS = (1e-3, 4e-4, 1e-4, 4e-5, None)
KPIS = ("liftoff_time_s", "piston_travel_time_s", "pressure_rise_time_s")


@pytest.fixture(scope="module")
def reference():
    """The tight monolithic charging test (cached in the session's build folder, shared by the workers)."""
    return reference_cache.load_or_run("charging", tight=True)[0]


def _run(built_fmus, **options):
    folder = next(iter(built_fmus.values())).parent
    return run_charging_cosim(fmu_dir=folder, algorithm="variable", algorithm_options=options)


def _between_rows(run, reference) -> np.ndarray:
    """Per signal of :data:`SIGNALS`: the largest error of the rows, linearly interpolated at the reference's
    rows, relative to the signal's largest magnitude."""
    ref, t = reference.table, run.table["time"]
    return np.array([np.max(np.abs(np.interp(ref["time"], t, run.table[s]) - ref[s])) / np.max(np.abs(ref[s]))
                     for s in SIGNALS])


def _bound(tol: float, reference) -> np.ndarray:
    """The tolerance in :func:`_between_rows`' measure: TOL times each output's scale max(1, largest |y|)."""
    peak = np.array([np.max(np.abs(reference.table[s])) for s in SIGNALS])
    return tol * np.maximum(1.0, peak) / peak


def test_the_rows_converge_as_the_tolerance_falls(built_fmus, reference):
    runs = [_run(built_fmus, step_tolerance=tol) for tol in TOLERANCES]
    errors = [_between_rows(r, reference) for r in runs]
    print("between the rows, per tolerance:", [e.tolist() for e in errors])
    for a, b in zip(errors, errors[1:]):
        assert np.all(b <= a * (1 + 1e-9)), errors
    assert np.all(errors[-1] <= _bound(TOLERANCES[-1], reference)), errors[-1]
    # the KPIs (crossings interpolated between the rows) at the finest tolerance: within 0.05 %
    ref_kpis = reference.kpis
    kpi_errors = {k: runs[-1].kpis[k] / ref_kpis[k] - 1 for k in KPIS}
    assert all(abs(e) < 5e-4 for e in kpi_errors.values()), kpi_errors
    # step doubling alone: the steps grow to the largest, the rows do not follow the run
    alone = _between_rows(_run(built_fmus, step_tolerance=TOLERANCES[-1], hold_error="no"), reference)
    assert alone[1] > 1e3 * errors[-1][1], (alone, errors[-1])


def test_the_rows_do_not_get_worse_as_the_minimum_step_falls(built_fmus, reference):
    """At TOL 1e-5 the error between the rows does not grow as the minimum step falls, except within the
    tolerance itself (below it the minimum step no longer binds, and the answer is the tolerance's)."""
    tol = TOLERANCES[-1]
    errors = [_between_rows(_run(built_fmus, step_tolerance=tol, **({"min_step": h} if h else {})), reference)
              for h in MIN_STEPS]
    print(f"between the rows, minimum steps {MIN_STEPS}:", [e.tolist() for e in errors])
    floor = _bound(tol, reference)
    for a, b in zip(errors, errors[1:]):
        assert np.all(b <= np.maximum(a * (1 + 1e-9), floor)), errors
    assert np.all(errors[-1] < 0.1 * errors[0])
