"""The downshift with the Vehicle as a Model Exchange FMU (``downshift-me-vehicle``: pythonfmu, integrated
by the master's CVODE inside the algebraic loop with the Gearset, the feedthrough refresh) in the
compiled loop, its step through Python (cosim.native.python_slaves), against the Python loop: the same
table bit for bit, the same solver record and event log, the same KPIs (issue 28 item 4)."""
import pytest

from wetclutch import cosimulation
from cosim.native import extension

pytestmark = [pytest.mark.slow, pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))]


def test_me_vehicle_downshift_native_equals_python(built_fmus, cosim_system_runs):
    """The session's run of the system (its default engine, which is the compiled loop) against a Python-loop run."""
    fmu_dir = next(iter(built_fmus.values())).parent
    runs = {False: cosimulation.run_downshift_cosim(system="downshift-me-vehicle", fmu_dir=fmu_dir, native=False),
            True: cosim_system_runs("downshift-me-vehicle")}
    py, nat = runs[False].result, runs[True].result
    assert (py.info["engine"], nat.info["engine"]) == ("python", "native"), nat.info.get("engine_note")
    assert nat.columns == py.columns and nat.status == py.status == "completed"
    assert nat.table.data.tobytes() == py.table.data.tobytes()
    assert nat.info["model_exchange"] == py.info["model_exchange"]
    assert nat.info["model_exchange"]["Vehicle"]["statistics"]["events"]["input"] > 0
    assert nat.info["feedthrough_sweeps_made"] == py.info["feedthrough_sweeps_made"] > 0
    assert runs[True].kpis == runs[False].kpis
