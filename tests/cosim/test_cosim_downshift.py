"""The master on the project's five component FMUs (pythonfmu, built by fmu.build via the
``built_fmus`` fixture of conftest.py) and on the same system with the vendor C vehicle swapped in.

* Jacobi results equal libcosim's on the same SSP (50 ms of the downshift at 0.1 ms, the controller
  at 1 ms) to 1e-9; libcosim initializes with N propagation passes, which do not converge the
  output-acceleration loop between Gearset and Vehicle, so the comparison uses
  ``initialization="libcosim"``.
* Changing one ``source`` to the C vehicle (rpm, km/h) runs with the rpm output converted on its
  way into the Gearset (the ShiftController reads the output speed from the Gearset, in rad/s),
  and gives the same downshift; libcosim gives the same on that file with the conversions written
  out.
"""
from pathlib import Path

import numpy as np
import pytest

from cfmu_build import libcosim_run

from cosim import check_system, read_ssp, run
from cosim.ssp.system_model import SystemStructure
from wetclutch.systems import downshift_structure

pytestmark = pytest.mark.slow   # the downshift through our master and libcosim

RECORD = ["Vehicle.driveshaft_speed", "Vehicle.vehicle_speed", "Gearset.output_torque", "Gearset.motor_speed",
          "Gearset.motor_acceleration", "HydraulicUnit.chamber_pressure", "HydraulicUnit.clutch_normal_force",
          "ShiftController.duty_cycle", "Motor.torque"]
STOP, H = 0.05, 1e-4


def downshift(fmus, vehicle=None) -> SystemStructure:
    """The co-simulated downshift of ARCHITECTURE.md (the application's system definition),
    shortened to STOP."""
    s = downshift_structure(Path(fmus["Gearset"]).parent, vehicle)
    s.stop_time = STOP
    return s


def rel_diff(ours, theirs):
    worst = 0.0
    for name, (t, v) in theirs.items():
        idx = np.searchsorted(ours.time, np.array(t) - 1e-12)
        a, b = ours[name][idx], np.array(v)
        worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300))))
    return worst


@pytest.fixture(scope="module")
def downshift_dir(built_fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("downshift")
    downshift(built_fmus).write_ssd(d)
    return d


def test_our_fmus_equal_libcosim(downshift_dir):
    rep = check_system(read_ssp(downshift_dir))
    assert rep.ok and rep.step_multiples["ShiftController"] == 10 and not rep.suggestions
    ours = run(downshift_dir, record=RECORD, initialization="libcosim", feedthrough="none")
    theirs, ok, _ = libcosim_run(downshift_dir, H, int(round(STOP / H)), RECORD)
    assert ok
    assert len(theirs["ShiftController.duty_cycle"][0]) == 51
    assert rel_diff(ours, theirs) < 1e-9
    # our default initialization converges the algebraic loop; libcosim's passes stop short of it
    fixed_point = run(downshift_dir, record=["Gearset.output_torque"], stop_time=1e-3)
    assert 0 < abs(fixed_point["Gearset.output_torque"][0] - ours["Gearset.output_torque"][0]) < 0.01


def test_vendor_vehicle_swapped_in_by_one_source(built_fmus, c_fmus, downshift_dir, tmp_path_factory):
    text = (downshift_dir / "SystemStructure.ssd").read_text()
    old = read_ssp(downshift_dir).component("Vehicle").source
    assert text.count(f'source="{old}"') == 1
    vendor = tmp_path_factory.mktemp("vendor")       # beside downshift_dir: the relative sources hold
    (vendor / "SystemStructure.ssd").write_text(text.replace(f'source="{old}"', f'source="{c_fmus["vehicle_kmh"]}"'))
    swapped = read_ssp(vendor)
    rep = check_system(swapped)
    assert rep.ok, rep.errors
    assert sorted(link.name for link in rep.links if link.origin == "units") == [
        "Vehicle.driveshaft_speed -> Gearset.output_speed"]   # the controller reads the Gearset's rad/s
    ours = run(downshift_dir, record=RECORD)
    swapped_run = run(swapped, record=RECORD)
    for name in RECORD:
        a, b = ours[name], swapped_run[name]
        if name == "Vehicle.driveshaft_speed":
            b = b * np.pi / 30          # rpm
        elif name == "Vehicle.vehicle_speed":
            b = b / 3.6                 # km/h
        assert np.allclose(a, b, rtol=1e-12, atol=1e-9 * np.max(np.abs(a))), name
    # libcosim on the same file with the conversions as explicit transformations
    fixed = rep.fixed_system().write_ssd(tmp_path_factory.mktemp("vendor-fixed")).parent
    explicit = run(fixed, record=RECORD)
    assert np.array_equal(explicit.table.data, swapped_run.table.data)     # never both
    # (libcosim makes each transformation a function, which adds an initialization pass)
    mine = run(fixed, record=RECORD, initialization="libcosim", feedthrough="none")
    theirs, ok, _ = libcosim_run(fixed, H, int(round(STOP / H)), RECORD)
    assert ok and rel_diff(mine, theirs) < 1e-9
