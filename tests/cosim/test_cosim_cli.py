"""The ``cosim`` command (cosim.cli.main)."""
import json
import subprocess
import sys

import pytest

from cfmu_build import chain_system, vehicle_system

from cosim import read_ssp, read_timeseries
from cosim.cli import main


def test_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "info" in out and "validate" in out and "run" in out
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    for opt in ("--stop-time", "--step-size", "--algorithm", "--order", "--extrapolation", "--param", "--output"):
        assert opt in out


def test_info(c_fmus, capsys):
    assert main(["info", str(c_fmus["vehicle_kmh"])]) == 0
    out = capsys.readouterr().out
    assert "vehicle_kmh" in out and "driveshaft_speed" in out and "rpm" in out and "km/h" in out
    assert "[depends on driveshaft_torque]" in out
    assert main(["info", str(c_fmus["gain"]), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {v["name"] for v in info["variables"]} >= {"u", "y", "k"}
    assert main(["info", "/nonexistent.fmu"]) == 1
    assert "FMU file not found" in capsys.readouterr().err


def test_validate_reports_unit_mismatch_with_fix(c_fmus, tmp_path, capsys):
    vehicle_system(c_fmus).write_ssd(tmp_path / "veh")
    assert main(["validate", str(tmp_path / "veh")]) == 0
    out = capsys.readouterr().out
    assert ("unit mismatch: Vehicle.driveshaft_speed [rpm] -> Cruise.shaft_speed [rad/s]: add "
            '<ssc:LinearTransformation factor="0.10471975511965977" offset="0.0"/> to this ssd:Connection') in out
    assert "Vehicle.vehicle_speed [km/h] -> Cruise.vehicle_speed [m/s]" in out
    assert "every 10 base steps" in out and out.strip().endswith("valid")
    assert main(["validate", str(tmp_path / "veh"), "--write-fixed", str(tmp_path / "fixed")]) == 0
    fixed = read_ssp(tmp_path / "fixed")
    assert [c.factor for c in fixed.connections] == [pytest.approx(0.10471975511965977),
                                                     pytest.approx(1 / 3.6), None]
    capsys.readouterr()
    assert main(["validate", str(tmp_path / "fixed")]) == 0
    assert "unit mismatch" not in capsys.readouterr().out


def test_validate_errors(c_fmus, tmp_path, capsys):
    s = vehicle_system(c_fmus)
    s.add_component("O", c_fmus["oscillator"])
    s.connect("Vehicle.vehicle_speed", "O.x_in")
    s.set_parameter("Cruise.kpp", 1.0)
    s.write_ssd(tmp_path / "bad")
    assert main(["validate", str(tmp_path / "bad")]) == 1
    out = capsys.readouterr().out
    assert "error: connection Vehicle.vehicle_speed [km/h] -> O.x_in [m]: incompatible units" in out
    assert "names variable 'kpp'" in out and "did you mean 'kp'" in out
    assert "2 error(s)" in out


def test_run(c_fmus, tmp_path, capsys):
    chain_system(c_fmus).write_ssd(tmp_path / "chain")
    out_dir = tmp_path / "res"
    rc = main(["run", str(tmp_path / "chain"), "--stop-time", "0.02", "--algorithm", "gauss-seidel",
               "--param", "A.x0=2", "--output", str(out_dir), "--verbose"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "order: A, G, B, H" in out and "step multiples: G x2" in out
    assert "completed at t = 0.02 s" in out
    table = read_timeseries(out_dir)
    assert table.columns == ["time", "A.x", "G.y", "B.x"] and table["A.x"][0] == 2.0
    assert (out_dir / "timeseries.csv").is_file() and json.loads((out_dir / "run.json").read_text())["order"]
    rc = main(["run", str(tmp_path / "chain"), "--stop-time", "0.02", "--step-size", "0.002",
               "--extrapolation", "linear", "--record", "H.y", "--record-every", "2", "--output", str(out_dir),
               "--overwrite"])
    assert rc == 0
    table = read_timeseries(out_dir)
    assert table.columns == ["time", "H.y"] and len(table) == 6


def test_run_failure_names_component_variable_time(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)
    s.write_ssd(tmp_path / "chain")
    rc = main(["run", str(tmp_path / "chain"), "--param", "G.fault_mode=2", "--param", "G.fault_time=0.01",
               "--output", str(tmp_path / "res"), "--quiet"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "component 'G': fmi2DoStep returned fmi2Fatal at t = 0.01 s" in err and "inputs: u=" in err
    assert "results up to t = 0.01 s are in" in err
    assert read_timeseries(tmp_path / "res").time[-1] == pytest.approx(0.01)
    rc = main(["run", str(tmp_path / "chain"), "--param", "G.nope=1", "--output", str(tmp_path / "r2")])
    assert rc == 1
    assert "component 'G': parameter binding (command line) names variable 'nope'" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing")]) == 1


def test_console_entry_point_module(c_fmus, tmp_path):
    chain_system(c_fmus).write_ssd(tmp_path / "chain")
    p = subprocess.run([sys.executable, "-m", "cosim.cli", "validate", str(tmp_path / "chain")],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "valid" in p.stdout


def test_progress_bar_after_a_delay():
    import io
    from cosim.cli import TerminalProgress
    s = io.StringIO()
    p = TerminalProgress(delay=60.0, stream=s)
    p(0.5, 1.0)
    assert s.getvalue() == ""                    # short runs show nothing
    p.delay = 0.0
    for f in (0.1, 0.15, 0.5, 1.0):
        p(f, f)
    assert s.getvalue().count("progress:") == 3 and "100%" in s.getvalue()
