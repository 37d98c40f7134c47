"""The variable-step master's answer does not get worse as the minimum step falls (issue 28 item 2), on the
split oscillator against its analytic solution: at a tolerance the minimum step binds (the steps sit at
it as events, steps of half the minimum step taken without an estimate) the error falls with the
minimum step, and once it no longer binds the run is the same."""
import numpy as np

import cosim
from cfmu_build import oscillator_exact, oscillator_system

#: minimum steps [s], falling: the first bind at TOL 1e-5 (the steps there are about 0.016 s), the last not
MIN_STEPS = (0.32, 0.16, 0.08, 0.04, 0.02, 2e-4)


def _error_and_stats(fmus, **options):
    r = cosim.run(oscillator_system(fmus, base_step=1e-4, stop_time=4.0), algorithm="variable",
                  algorithm_options=options, record=["M1.x", "M2.x"])
    exact = oscillator_exact(r.time)
    err = max(np.max(np.abs(r["M1.x"] - exact[:, 0])), np.max(np.abs(r["M2.x"] - exact[:, 2])))
    return err, r.info["algorithm_statistics"]


def test_the_error_does_not_grow_as_the_minimum_step_falls(c_fmus):
    runs = [_error_and_stats(c_fmus, step_tolerance=1e-5, min_step=h) for h in MIN_STEPS]
    errors = [e for e, _ in runs]
    print(f"min steps {MIN_STEPS}: errors {['%.4e' % e for e in errors]}, events "
          f"{[len(st['events']) for _, st in runs]}")
    assert all(b <= a * (1 + 1e-9) for a, b in zip(errors, errors[1:])), errors
    assert runs[0][1]["events"] and not runs[-1][1]["events"]         # it bound at first, not at the end
    assert errors[-1] < 0.3 * errors[0]
