"""Following the "Add a KPI" checklist of docs/architecture.md is a test: a toy KPI written as a
user writes one (tests/plugins/toy_kpi.py: a function of the canonical signals, and a sweep KPI
function naming it by file) appears in a sweep's results beside the downshift KPIs, with the value
the motor's law gives (constant power: T_m w_m = P_m while the torque is below its cap)."""
from pathlib import Path

import numpy as np
import pytest

import cosim_sweep as sw
from wetclutch import cosimulation, robustness

pytestmark = pytest.mark.slow   # a Dask cluster and two co-simulated starts of the downshift

TOY = Path(__file__).resolve().parents[1] / "plugins" / "toy_kpi.py"
STOP = 0.03             # s: the start of the shift (phase a0 and a), two runs
SWEEP_TOML = """
name = "toy-kpi"
system = "system/SystemStructure.ssd"
kpi = "{kpi}"
record = [{record}]
[run]
step_size = 1e-4
stop_time = {stop}
[design]
kind = "grid"
[factors]
"Motor.rated_power" = {{ values = [40.0e3, 36.0e3] }}
"""


def test_a_toy_kpi_from_a_file_appears_in_the_sweep_results(built_fmus, tmp_path):
    folder = tmp_path / "study"
    cosimulation.load_system("downshift", next(iter(built_fmus.values())).parent).write_ssd(folder / "system")
    record = ", ".join(f'"{n}"' for n in robustness.record_list())
    (folder / "sweep.toml").write_text(SWEEP_TOML.format(kpi=f"{TOY}:downshift_with_motor_power", record=record,
                                                         stop=STOP))
    sweep = sw.read_sweep(folder / "sweep.toml")
    client, cluster = sw.make_client(workers=1)
    try:
        report = sw.run_sweep(sweep, tmp_path / "out", client=client, progress=False)
    finally:
        client.close()
        cluster.close()
    assert report.ok == 2 and report.complete
    rows = sorted(sw.ResultStore(tmp_path / "out").rows(), key=lambda r: r["Motor.rated_power"])
    assert [r["Motor.rated_power"] for r in rows] == [36.0e3, 40.0e3]
    for row in rows:
        # the toy KPI: the motor at constant power (its speed keeps the torque below the 450 N.m cap)
        assert row["mean_motor_power_W"] == pytest.approx(row["Motor.rated_power"], rel=1e-9)
        # beside the downshift KPIs of the same table: the shift has not locked by STOP
        assert row["shift_completed"] is False and row["run_end_s"] == pytest.approx(STOP)


def test_the_toy_kpi_reads_the_canonical_signals_of_either_engine():
    """The same function of the canonical table for a hand-built table with a known answer
    (T_m w_m = 1 kW for 1 s, then 3 kW for 1 s: mean 2 kW)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("toy_kpi", TOY)
    toy = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(toy)
    t = np.linspace(0.0, 2.0, 2001)
    speed = np.full_like(t, 100.0)
    torque = np.where(t < 1.0, 10.0, 30.0)
    torque[1000] = 20.0                    # the step at t = 1 s, trapezoid-consistent
    assert toy.mean_motor_power({"time": t, "motor_torque": torque, "motor_speed": speed})["mean_motor_power_W"] == \
        pytest.approx(2000.0, rel=1e-12)
