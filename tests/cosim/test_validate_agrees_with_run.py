"""``cosim validate`` finds what ``cosim run`` refuses before its first step, with the same check
(:func:`cosim.ssp.system_check.check_run`), and an input left unconnected is a warning naming it
(issue 24 item 3)."""
import json

import pytest

import forked_cli
from cfmu_build import chain_system

from cosim.cli import main
from cosim.fmi.fmu_description import describe_fmu
from cosim.ssp.system_check import check_run


def _both(capsys, system, *extra, output):
    """(exit status, stdout + stderr) of ``cosim validate`` and of ``cosim run`` on ``system``."""
    out = []
    for argv in (["validate", str(system), *extra],
                 ["run", str(system), *extra, "--output", str(output), "--quiet", "--no-progress"]):
        rc = main(argv)
        text = capsys.readouterr()
        out.append((rc, text.out + text.err))
    return out


def test_an_unconnected_input_is_a_warning_naming_it(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)
    s.add_component("Spare", c_fmus["gain"], parameters={"k": 2.0})     # its input u: nobody feeds it
    ssd = s.write_ssd(tmp_path / "chain")
    rep, _ = check_run(s)
    left = [str(w) for w in rep.warnings if "not connected" in str(w)]
    # one warning: A.u (start 1: the chain's constant input) and Spare.u; B.u and H.u are connected
    assert left == ["inputs not connected, kept at their start values for the whole run: A.u = 1, Spare.u = 0"]
    (v_rc, v_text), (r_rc, r_text) = _both(capsys, ssd, output=tmp_path / "run")
    assert v_rc == 0 and r_rc == 0
    for text in (v_text, r_text):
        assert text.count("not connected") == 1 and "Spare.u = 0" in text and "B.u =" not in text


def test_a_bound_or_overridden_input_is_not_unconnected(c_fmus):
    s = chain_system(c_fmus)
    s.component("A").parameters["u"] = s.component("A").parameters["x0"]        # a binding in the file
    assert not [w for w in check_run(s)[0].warnings if "not connected" in str(w)]
    assert not [w for w in check_run(chain_system(c_fmus), {"A.u": 2.0})[0].warnings if "not connected" in str(w)]


def test_an_fmu_without_default_experiment_is_refused_by_both(c_fmus, tmp_path, capsys):
    """The gain FMU has no DefaultExperiment: validate said "valid", run refused it."""
    (v_rc, v_text), (r_rc, r_text) = _both(capsys, c_fmus["gain"], output=tmp_path / "run")
    assert v_rc == r_rc == 1
    for text in (v_text, r_text):
        assert "no base step" in text and "no stop time" in text
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())
    (v_rc, _), (r_rc, _) = _both(capsys, c_fmus["gain"], "--step-size", "0.01", "--stop-time", "0.05",
                                 output=tmp_path / "run2")
    assert v_rc == r_rc == 0


def test_a_stop_before_the_start_is_refused_by_both(c_fmus, tmp_path, capsys):
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    (v_rc, v_text), (r_rc, r_text) = _both(capsys, ssd, "--start-time", "1", "--stop-time", "0.5",
                                           output=tmp_path / "run")
    assert v_rc == r_rc == 1
    assert "must be after the start time" in v_text and "must be after the start time" in r_text


@pytest.fixture(scope="module")
def downshift_ssd(built_fmus, tmp_path_factory):
    from wetclutch.cosimulation import load_system
    fmu_dir = next(iter(built_fmus.values())).parent
    return load_system("downshift", fmu_dir).write_ssd(tmp_path_factory.mktemp("ds") / "downshift")


def test_the_controller_declares_its_sample_period(built_fmus):
    """The sampled ShiftController declares the period it refuses steps across (its parameter's
    value); the continuous components declare none."""
    d = describe_fmu(built_fmus["ShiftController"])
    assert d.sample_periods == (float(d.variables["sample_period"].start),) == (1e-3,)
    assert all(describe_fmu(built_fmus[n]).sample_periods == () for n in ("HydraulicUnit", "Gearset", "Vehicle"))
    fmi3 = built_fmus["ShiftController"].parent / "fmi3" / "ShiftController.fmu"
    assert describe_fmu(fmi3).sample_periods == (1e-3,)


def test_a_step_that_does_not_divide_the_controller_period_is_refused_before_the_run(downshift_ssd, tmp_path,
                                                                                     capsys):
    """0.15 ms: the controller would step every 6 base steps = 0.9 ms and failed at t = 0.9 ms."""
    (v_rc, v_text), (r_rc, r_text) = _both(capsys, downshift_ssd, "--step-size", "0.00015",
                                           output=tmp_path / "run")
    assert v_rc == r_rc == 1
    for text in (v_text, r_text):
        assert "component 'ShiftController': its FMU samples every 0.001 s" in text
        assert "0.0009 s, which does not divide 0.001 s" in text and "e.g. 0.000125 s" in text
    assert "fmi2DoStep" not in r_text                              # refused before the first step
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())
    assert main(["validate", str(downshift_ssd), "--step-size", "0.000125"]) == 0
    assert main(["validate", str(downshift_ssd), "--step-size", "0.002"]) == 1   # longer than the period


def test_a_dividing_step_runs(downshift_ssd, tmp_path):
    """The step the check proposes runs past the controller's first sample instants."""
    out = tmp_path / "run"
    proc = forked_cli.run("cosim.cli", ["run", str(downshift_ssd), "--step-size", "0.000125", "--stop-time", "0.01",
                                        "--output", str(out), "--quiet", "--no-progress"], timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "completed"
