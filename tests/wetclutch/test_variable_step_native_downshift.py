"""The variable-step downshift with its Jacobi steps in the compiled loop (cosim.native.plan.SubLoop)
against the same run stepping in Python (``native=False``): its pythonfmu components, the sampled
ShiftController, the feedthrough refresh and rejections give the same table bit for bit and
the same statistics (issue 28 item 4). The settings are the accuracy study's
(wetclutch.accuracy: base step, minimum step, accepted at the minimum step)."""
import pytest

from wetclutch import cosimulation
from wetclutch.accuracy import VARIABLE_MIN_STEP, VARIABLE_RESOLUTION
from cosim.native import extension

pytestmark = [pytest.mark.slow, pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))]


def test_variable_step_downshift_native_equals_python(built_fmus):
    fmu_dir = next(iter(built_fmus.values())).parent
    runs = {}
    for native in (False, True):
        runs[native] = cosimulation.run_downshift_cosim(
            step_size=VARIABLE_RESOLUTION, fmu_dir=fmu_dir, algorithm="variable", native=native,
            algorithm_options={"step_tolerance": 1e-3, "accept_at_min_step": "yes", "min_step": VARIABLE_MIN_STEP})
    py, nat = runs[False].result, runs[True].result
    assert (py.info["engine"], nat.info["engine"]) == ("python", "native"), nat.info.get("engine_note")
    assert nat.columns == py.columns and nat.status == py.status == "completed"
    assert nat.table.data.tobytes() == py.table.data.tobytes()
    assert nat.info["algorithm_statistics"] == py.info["algorithm_statistics"]
    assert nat.info["feedthrough_sweeps_made"] == py.info["feedthrough_sweeps_made"] > 0
    st = nat.info["algorithm_statistics"]
    assert st["rejected_steps"] > 0 and st["do_steps"]["ShiftController"] > 0
    assert runs[True].kpis == runs[False].kpis
