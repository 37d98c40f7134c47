"""The maximum internal step of the Model Exchange solver (issue 17: ``--me-max-step``,
``cosim.run(me_max_step=...)``): it reaches CVODE in process and in the worker, bounds the step
count from below (steps >= span / max step) and is recorded in run.json; a bad value is one line."""
import json

import numpy as np
import pytest

import cfmu_me_build
import cosim
from cfmu_me_build import harmonic_exact
from cosim.cli import main

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixture


@pytest.mark.parametrize("isolate", [None, "all"])
def test_max_step_bounds_the_solver_steps(c_me_fmus, tmp_path, isolate):
    fmu = str(c_me_fmus["harmonic"])
    runs = {}
    for h in (None, 1e-3):
        out = tmp_path / f"run-{h}-{isolate}"
        r = cosim.run(fmu, step_size=0.1, stop_time=2.0, me_max_step=h, isolate=isolate, output_dir=out)
        record = json.loads((out / "run.json").read_text())["model_exchange"]["harmonic"]
        runs[h] = (r, record)
    default, bounded = runs[None][1], runs[1e-3][1]
    assert default["max_step"] == pytest.approx(2.0 / 50) and bounded["max_step"] == 1e-3
    assert bounded["statistics"]["steps"] >= 2.0 / 1e-3 - 1 > 2 * default["statistics"]["steps"]
    r = runs[1e-3][0]
    assert np.max(np.abs(r["harmonic.x"] - harmonic_exact(r.time)[0])) < 1e-3


def test_a_bad_max_step_is_one_line(c_me_fmus, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(c_me_fmus["harmonic"]), "--me-max-step", "0", "--output", str(tmp_path / "o")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--me-max-step" in err[-1] and "must be positive" in err[-1]
