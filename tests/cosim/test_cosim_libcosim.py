"""The master's Jacobi results against libcosim's on the same SSP files (to 1e-9 relative)."""
import numpy as np
import pytest

from cfmu_build import chain_system, libcosim_run, oscillator_system, vehicle_system

from cosim import check_system, run

pytest.importorskip("libcosimpy")


def _compare(ours, theirs, rtol=1e-9):
    """Every libcosim sample against our row at the same time; returns the number compared."""
    n = 0
    t_ours = ours.time
    for name, (times, values) in theirs.items():
        assert len(times) > 1, name
        idx = np.searchsorted(t_ours, np.array(times) - 1e-12)
        assert np.allclose(t_ours[idx], times, rtol=0, atol=1e-12), name
        a = ours[name][idx]
        b = np.array(values)
        assert np.all(np.abs(a - b) <= rtol * np.maximum(np.abs(a), np.abs(b)) + 1e-300), \
            (name, np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
        n += len(b)
    return n


def test_chain_with_step_multiple_and_transformation(c_fmus, tmp_path):
    system = chain_system(c_fmus, stop_time=0.05)
    system.write_ssd(tmp_path / "chain")
    variables = ["A.x", "G.y", "B.x", "H.y"]
    ours = run(tmp_path / "chain", record=variables)
    theirs, ok, _ = libcosim_run(tmp_path / "chain", 1e-3, 50, variables)
    assert ok
    assert len(theirs["G.y"][0]) == 26          # G steps every 2 base steps: t = 0, 2, ..., 50 ms
    assert _compare(ours, theirs) > 150
    assert ours["A.x"][-1] == pytest.approx(1.05, rel=1e-12)   # x = x0 + u t


@pytest.mark.parametrize("multiple", [1, 3])
def test_coupled_oscillator(c_fmus, tmp_path, multiple):
    system = oscillator_system(c_fmus, base_step=0.01, stop_time=3.0)
    system.component("M2").step_size_hint = multiple * 0.01
    system.write_ssd(tmp_path / "osc")
    variables = ["M1.x", "M1.v", "M2.x", "M2.v"]
    ours = run(tmp_path / "osc", record=variables)
    theirs, ok, _ = libcosim_run(tmp_path / "osc", 0.01, 300, variables)
    assert ok
    assert _compare(ours, theirs) >= 4 * 300 // multiple


def test_vehicle_units_as_explicit_transformations(c_fmus, tmp_path):
    """Our master converts rpm and km/h by the declared units; libcosim does not convert units, so the
    same meaning there needs the transformations in the file (``cosim validate --write-fixed``)."""
    system = vehicle_system(c_fmus, stop_time=1.0)
    system.write_ssd(tmp_path / "plain")
    rep = check_system(system)
    assert len(rep.suggestions) == 2
    rep.fixed_system().write_ssd(tmp_path / "fixed")
    variables = ["Vehicle.driveshaft_speed", "Vehicle.vehicle_speed", "Cruise.torque"]
    auto = run(tmp_path / "plain", record=variables)
    explicit = run(tmp_path / "fixed", record=variables)
    assert np.array_equal(auto.table.data, explicit.table.data)     # never both: no double conversion
    theirs, ok, _ = libcosim_run(tmp_path / "fixed", 1e-3, 1000, variables)
    assert ok
    assert _compare(auto, theirs) > 1000
    # and without the transformations libcosim means something else
    wrong, ok, _ = libcosim_run(tmp_path / "plain", 1e-3, 1000, ["Cruise.torque"])
    assert abs(wrong["Cruise.torque"][1][-1] - auto["Cruise.torque"][-1]) > 1.0


def test_terminate_ends_both_at_the_same_time(c_fmus, tmp_path):
    system = chain_system(c_fmus, stop_time=0.05)
    system.set_parameter("A.fault_mode", 4)
    system.set_parameter("A.fault_time", 0.02)
    system.write_ssd(tmp_path / "term")
    ours = run(tmp_path / "term", record=["A.x", "B.x"])
    assert ours.status == "terminated"
    assert ours.end_time == pytest.approx(0.02)
    theirs, ok, status = libcosim_run(tmp_path / "term", 1e-3, 50, ["A.x", "B.x"])
    assert status.current_time == 20_000_000
    assert ours.time[-1] == pytest.approx(0.02)
    _compare(ours, theirs)


def test_handmade_ssd_with_ssv_and_inline_parameters(c_fmus, tmp_path):
    from test_cosim_system import handmade
    d = handmade(tmp_path, c_fmus, system_binding=False)
    ours = run(d, record=["A.x", "G.y"])
    theirs, ok, _ = libcosim_run(d, 0.002, 50, ["A.x", "G.y"])
    assert ok
    assert ours["G.y"][0] == 24.0            # (10 * 0.5 + 1) * 4: inline x0, .ssv k, the transformation
    assert _compare(ours, theirs) > 70
