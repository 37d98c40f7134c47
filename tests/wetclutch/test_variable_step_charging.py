"""The variable-step master on the charging scenario (the HydraulicUnit alone, nothing exchanged): the
default hold error (the chord term of every step, the change before a sampled instant) bounds the error of
holding exchanged outputs, and nothing is held there: the run is step doubling alone, bit for bit (issue 28:
one policy, whose terms apply where their cause is)."""
import numpy as np

import cosim
from wetclutch.cosimulation import load_system


def test_the_charging_run_is_step_doubling_alone_by_default(built_fmus, tmp_path):
    folder = next(iter(built_fmus.values())).parent
    runs, stats = [], []
    for i, options in enumerate(({"step_tolerance": 1e-4}, {"step_tolerance": 1e-4, "hold_error": "no"})):
        r = cosim.run(load_system("charging", folder), algorithm="variable", stop_time=0.2, algorithm_options=options,
                      output_dir=tmp_path / str(i))
        assert r.status == "completed"
        runs.append(r)
        stats.append(r.info["algorithm_statistics"])
    assert runs[0].columns == runs[1].columns and np.array_equal(runs[0].table.data, runs[1].table.data)
    assert stats[0]["do_steps"] == stats[1]["do_steps"] and stats[0]["accepted_steps"] > 10
