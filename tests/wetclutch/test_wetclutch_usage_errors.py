"""Usage errors of the wetclutch command (issues 13 and 14): one line on stderr, exit code 2,
before anything runs or is written; results folders claimed by one run only."""
import datetime as dt
import json

import pytest

from wetclutch import cli, cosimulation, reference_cache, scenarios


@pytest.fixture
def nothing_runs(monkeypatch, tmp_path):
    """Work in an empty folder; any engine call fails the test (the monolithic run taken from the
    reference cache too)."""
    monkeypatch.chdir(tmp_path)

    def forbidden(*args, **kwargs):
        raise AssertionError("a run started")

    for name in ("run_downshift_cosim", "run_charging_cosim"):
        monkeypatch.setattr(cosimulation, name, forbidden)
    monkeypatch.setitem(scenarios.SCENARIOS, "downshift", forbidden)
    monkeypatch.setitem(scenarios.SCENARIOS, "charging", forbidden)
    monkeypatch.setattr(reference_cache, "load_or_run_entry", forbidden)
    return tmp_path


def _one_line_usage_error(capsys, argv, *expected):
    with pytest.raises(SystemExit) as exc:
        code = cli.main(argv)
        raise SystemExit(code)
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for text in expected:
        assert text in err, err
    return err


@pytest.mark.parametrize("value", ["inf", "nan", "-inf", "0", "-1e-4", "1e400"])
def test_step_size_must_be_finite_and_positive(nothing_runs, capsys, value):
    _one_line_usage_error(capsys, ["downshift", f"--step-size={value}"], "--step-size", value)
    assert not (nothing_runs / "results").exists()


@pytest.mark.parametrize("option", ["--rtol", "--step-size"])
def test_charging_options_too(nothing_runs, capsys, option):
    _one_line_usage_error(capsys, ["charging", option, "nan"], option)


def test_accuracy_steps(nothing_runs, capsys):
    _one_line_usage_error(capsys, ["accuracy", "--steps", "1e-3,inf"], "--steps", "inf")


def test_output_in_proc_is_refused(nothing_runs, capsys):
    _one_line_usage_error(capsys, ["downshift", "--output", "/proc/x"], "results folder /proc/x")


def test_output_naming_a_file_is_refused(nothing_runs, capsys):
    (nothing_runs / "notes.txt").write_text("mine\n")
    _one_line_usage_error(capsys, ["charging", "--engine", "monolithic", "--output", "notes.txt"],
                          "notes.txt", "not a folder")
    assert (nothing_runs / "notes.txt").read_text() == "mine\n"


def test_unknown_set_names_list_the_prefixes(nothing_runs, capsys):
    err = _one_line_usage_error(capsys, ["downshift", "--set", "Hydraulics.bulk_modulus=1.2e8"],
                                "--set Hydraulics.bulk_modulus", "ShiftController, HydraulicUnit",
                                "controller", "hydraulics.chamber")
    assert "Traceback" not in err
    _one_line_usage_error(capsys, ["downshift", "--engine", "monolithic", "--set", "HydraulicUnit.no_such=1"],
                          "component 'HydraulicUnit' has no parameter 'no_such'")
    _one_line_usage_error(capsys, ["charging", "--set", "no_such_key=1"], "--set no_such_key")
    assert not (nothing_runs / "results").exists()


def test_a_name_one_engine_cannot_express(nothing_runs, capsys):
    # the HydraulicUnit FMU has one bulk_modulus for the chamber and the supply line
    _one_line_usage_error(capsys, ["downshift", "--set", "hydraulics.chamber.bulk_modulus=1.2e8"],
                          "no co-simulated equivalent", "HydraulicUnit.bulk_modulus")
    # the monolithic reference has one driveline block for the Gearset and the Vehicle
    _one_line_usage_error(capsys, ["downshift", "--set", "Gearset.wheel_radius=0.3"],
                          "set Vehicle.wheel_radius to the same value too")
    # without the reference, the co-simulation alone runs it
    with pytest.raises(AssertionError, match="a run started"):
        cli.main(["downshift", "--no-reference", "--set", "Gearset.wheel_radius=0.3"])


@pytest.mark.parametrize("extra", [[], ["--no-reference"], ["--engine", "monolithic"]])
def test_an_out_of_range_value_is_refused_before_the_run(nothing_runs, capsys, extra):
    _one_line_usage_error(capsys, ["charging", "--set", "HydraulicUnit.pump_speed=-5", *extra],
                          "parameter 'pump_speed' = -5", "below its minimum")
    assert not (nothing_runs / "results").exists()


def test_a_folder_with_results_needs_overwrite(tmp_path, capsys, charging_reference):
    """(The monolithic run: the session's reference, from the reference cache.)"""
    out = tmp_path / "run"
    out.mkdir()
    (out / "timeseries.csv").write_text("time,old\n0,1\n")
    (out / "notes.txt").write_text("mine\n")
    argv = ["charging", "--engine", "monolithic", "--quiet", "--no-plots", "--output", str(out)]
    _one_line_usage_error(capsys, argv, "holds an earlier run's results", "--overwrite")
    assert (out / "timeseries.csv").read_text() == "time,old\n0,1\n"
    assert cli.main(argv + ["--overwrite"]) == 0
    assert (out / "timeseries.csv").read_text().startswith("time,charging.duty.y,")
    assert (out / "notes.txt").read_text() == "mine\n"          # not a result file: left alone


def test_default_folders_of_one_second_are_distinct(tmp_path, capsys, monkeypatch, charging_reference):
    """Runs started in the same second get results/charging-<stamp> and -<stamp>-2: the folders
    of the next seconds exist already (another run's), so a run that took one would show here.
    (The monolithic runs: the session's reference, from the reference cache.)"""
    monkeypatch.chdir(tmp_path)
    now = dt.datetime.now()
    taken = [tmp_path / "results" / f"charging-{now + dt.timedelta(seconds=s):%Y%m%d-%H%M%S}" for s in range(5)]
    for folder in taken:
        folder.mkdir(parents=True)
    for _ in range(2):
        assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--no-plots"]) == 0
    assert all(not any(f.iterdir()) for f in taken)               # nobody wrote into another's folder
    runs = sorted(p for p in (tmp_path / "results").iterdir() if any(p.iterdir()))
    assert len(runs) == 2 and all(p.name.rsplit("-", 1)[1] in ("2", "3") for p in runs), runs
    for p in runs:
        assert json.loads((p / "kpis.json").read_text())["run"]["status"] == "ok"
