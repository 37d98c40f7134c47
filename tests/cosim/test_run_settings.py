"""Issue 19: a system carries how it must be run (wc:RunSettings), the precedence of settings and
their origins in run.json, the warning of plain exchange by default, and --estimate-error against
the analytic solution of the split oscillator."""
import json
import shutil

import numpy as np
import pytest

from cfmu_build import chain_system, oscillator_exact, oscillator_system

from cosim import SystemStructure, SystemStructureError, read_ssp, run
from cosim.cli import main


def _digest(result):
    return [(c, np.asarray(result[c], dtype=np.float64).tobytes()) for c in result.columns]


# ---------------------------------------------------------------------------- item 1: the annotation
def test_run_settings_written_valid_and_read_back(c_fmus, tmp_path):
    s = chain_system(c_fmus)
    s.run_settings = {"algorithm": "gauss-seidel", "order": ["A", "G", "B", "H"], "extrapolation": "linear",
                      "feedthrough": "refresh", "feedthrough_tolerance": 1e-10, "feedthrough_sweeps": 7,
                      "initialization": "libcosim", "init_max_iterations": 12, "init_tolerance": 1e-12,
                      "tolerance": 1e-7}
    ssd = s.write_ssd(tmp_path / "chain")
    back = read_ssp(ssd, validate=True)
    assert back.warnings == []                           # valid against the SSP 1.0 schema
    assert back.run_settings == s.run_settings
    assert 'feedthroughTolerance="1e-10"' in ssd.read_text() and 'order="A,G,B,H"' in ssd.read_text()


@pytest.mark.parametrize("attr, text, message", [
    ('feedthrough="sometimes"', "feedthrough must be one of none, refresh, got 'sometimes'", None),
    ('feedthroughSweeps="0"', "feedthroughSweeps '0' must be a finite number >= 1", None),
    ('tolerance="INF"', "tolerance 'INF' must be a finite number > 0", None),
    ('baseStepSize="1e-3"', "unknown attribute", "osp:FixedStepAlgorithm baseStepSize"),
])
def test_bad_run_settings_refused_naming_file_and_attribute(c_fmus, tmp_path, attr, text, message):
    s = chain_system(c_fmus)
    s.run_settings = {"feedthrough": "refresh"}
    ssd = s.write_ssd(tmp_path / "chain")
    ssd.write_text(ssd.read_text().replace('feedthrough="refresh"', attr))
    with pytest.raises(SystemStructureError) as e:
        read_ssp(ssd)
    msg = str(e.value)
    assert "\n" not in msg and str(ssd) in msg and "wc:RunSettings" in msg and text in msg
    assert message is None or message in msg


def test_precedence_caller_over_system_file_over_default(c_fmus, tmp_path):
    s = chain_system(c_fmus)
    plain = run(s, record=["B.x", "G.y"])                  # no annotation: the master's defaults
    assert plain.info["settings"]["feedthrough"] == {"value": "none", "origin": "master default"}
    assert plain.info["settings"]["algorithm"] == {"value": "jacobi", "origin": "master default"}
    refreshed = run(s, feedthrough="refresh", record=["B.x", "G.y"])
    assert _digest(refreshed) != _digest(plain)           # the setting matters on this system
    s.run_settings = {"feedthrough": "refresh", "feedthrough_tolerance": 1e-9}
    ssd = s.write_ssd(tmp_path / "chain")
    from_file = run(ssd, record=["B.x", "G.y"], output_dir=tmp_path / "out")
    assert _digest(from_file) == _digest(run(s, feedthrough="refresh", feedthrough_tolerance=1e-9,
                                              record=["B.x", "G.y"]))
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["settings"]["feedthrough"] == {"value": "refresh", "origin": "system file"}
    assert info["settings"]["feedthrough_tolerance"] == {"value": 1e-9, "origin": "system file"}
    assert info["settings"]["base_step"] == {"value": 1e-3, "origin": "system file"}
    assert info["feedthrough"] == "refresh"
    # an explicit option, even one equal to the master's default, wins over the file
    given = run(ssd, feedthrough="none", record=["B.x", "G.y"])
    assert _digest(given) == _digest(plain)
    assert given.info["settings"]["feedthrough"] == {"value": "none", "origin": "caller"}


def test_command_line_overrides_the_file_and_says_so(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)
    s.run_settings = {"feedthrough": "refresh", "algorithm": "gauss-seidel"}
    ssd = s.write_ssd(tmp_path / "chain")
    assert main(["run", str(ssd), "--output", str(tmp_path / "out"), "--algorithm", "jacobi"]) == 0
    out = capsys.readouterr().out
    assert "settings: algorithm jacobi (command line), extrapolation hold, feedthrough refresh (system file)" in out
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["settings"]["algorithm"] == {"value": "jacobi", "origin": "command line"}
    assert info["settings"]["feedthrough"]["origin"] == "system file"


def test_validate_shows_the_settings_and_what_libcosim_cannot_honour(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)
    s.run_settings = {"feedthrough": "refresh", "algorithm": "jacobi"}
    ssd = s.write_ssd(tmp_path / "chain")
    assert main(["validate", str(ssd), "--write-fixed", str(tmp_path / "fixed")]) == 0
    out = capsys.readouterr().out
    assert "run settings: algorithm jacobi (system file), extrapolation hold, feedthrough refresh (system file)" in out
    assert "libcosim cannot honour: feedthrough = refresh" in out
    assert "algorithm = jacobi" not in out.split("libcosim cannot honour:")[1]
    assert read_ssp(tmp_path / "fixed").run_settings == s.run_settings
    assert main(["info", str(ssd)]) == 0
    assert "run settings: algorithm jacobi (system file)" in capsys.readouterr().out


# ---------------------------------------------------------------------------- item 2: the warning
def test_plain_exchange_by_default_warns_naming_the_component(c_fmus, tmp_path, capsys):
    s = chain_system(c_fmus)        # G (gain, y = k u, every 2 base steps) feeds B; H.y is not connected
    r = run(s, record=["B.x"], output_dir=tmp_path / "out")
    (w,) = r.info["accuracy_warnings"]
    assert "component 'G'" in w and "y <- u" in w and "sampled every 2 base steps" in w
    assert json.loads((tmp_path / "out" / "run.json").read_text())["accuracy_warnings"] == [w]
    # asked for: no warning, the same results (the system runs as it did)
    asked = run(s, record=["B.x"], feedthrough="none")
    assert asked.info["accuracy_warnings"] == [] and _digest(asked) == _digest(r)
    s.run_settings = {"feedthrough": "none"}
    assert run(s, record=["B.x"]).info["accuracy_warnings"] == []
    # the command line summary says it too
    assert main(["run", str(chain_system(c_fmus).write_ssd(tmp_path / "c2")), "--output", str(tmp_path / "o2")]) == 0
    text = capsys.readouterr()              # logged once on stderr, not again in the summary on stdout
    assert "plain exchange" not in text.out and text.err.count("WARNING: plain exchange") == 1
    assert "WARNING: plain exchange (the master's default feedthrough = none): component 'G'" in text.err


def test_no_warning_without_direct_feedthrough(c_fmus):
    r = run(oscillator_system(c_fmus, 0.04, stop_time=0.2))   # positions are states: no feedthrough
    assert r.info["accuracy_warnings"] == [] and r.info["settings"]["feedthrough"]["origin"] == "master default"


# ---------------------------------------------------------------------------- item 3: the estimate
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_estimate_matches_the_true_error_of_the_coarse_run(c_fmus, algorithm):
    h = 0.02
    r = run(oscillator_system(c_fmus, h), algorithm=algorithm, record=["M1.x", "M2.x"], estimate_error=True)
    exact = oscillator_exact(r.time)
    est = r.info["error_estimate"]
    assert est["base_step"] == h and est["half_step"] == h / 2 and est["instants_compared"] == len(r.time)
    for name, col in (("M1.x", 0), ("M2.x", 2)):
        true = np.max(np.abs(r[name] - exact[:, col]))
        e = est["outputs"][name]
        assert 0.5 * true <= e["estimated_error"] <= 2.0 * true, (name, e["estimated_error"], true)
        assert e["estimated_error"] == pytest.approx(2.0 * e["max_difference"])
        assert e["estimated_relative_error"] == pytest.approx(e["estimated_error"] / e["range"])


def test_estimate_error_on_the_command_line(c_fmus, tmp_path, capsys):
    ssd = oscillator_system(c_fmus, 0.02, stop_time=1.0).write_ssd(tmp_path / "osc")
    assert main(["run", str(ssd), "--output", str(tmp_path / "out"), "--estimate-error"]) == 0
    out = capsys.readouterr().out
    assert "error estimate (against a run at 0.01 s, Richardson factor 2): largest" in out
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert set(info["error_estimate"]["outputs"]) == {"M1.x", "M2.x"}
    assert info["status"] == "completed"


# ---------------------------------------------------------------------------- the downshift
@pytest.fixture(scope="module")
def downshift_checkout(built_fmus, tmp_path_factory):
    """The committed systems/downshift file beside a build/fmus/ of the built FMUs."""
    from wetclutch import systems
    root = tmp_path_factory.mktemp("checkout")
    (root / "build" / "fmus").mkdir(parents=True)
    for path in next(iter(built_fmus.values())).parent.glob("*.fmu"):
        shutil.copy(path, root / "build" / "fmus" / path.name)
    (root / "systems" / "downshift").mkdir(parents=True)
    shutil.copy(systems.SYSTEMS_DIR / "downshift" / "SystemStructure.ssd", root / "systems" / "downshift")
    return root / "systems" / "downshift"


def test_cosim_run_downshift_takes_the_feedthrough_from_the_system_file(downshift_checkout, tmp_path, capsys):
    assert main(["run", str(downshift_checkout), "--stop-time", "0.01", "--output", str(tmp_path / "out")]) == 0
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["settings"]["feedthrough"] == {"value": "refresh", "origin": "system file"}
    assert info["feedthrough"] == "refresh" and info["accuracy_warnings"] == []
    assert "feedthrough refresh (system file)" in capsys.readouterr().out


def test_sweep_base_point_equals_wetclutch_downshift(downshift_checkout, cosim_downshift, tmp_path):
    """A sweep with no [run] options but the step gives the KPIs of ``wetclutch downshift`` (1e-4 s)."""
    from cosim_sweep import execute_run, read_sweep
    (tmp_path / "s.toml").write_text(
        f'system = "{downshift_checkout}"\nkpi = "wetclutch.downshift"\nrecord = ["*"]\n'
        '[run]\nstep_size = 1e-4\n[design]\nkind = "grid"\ncentre = true\n'
        '[factors]\n"HydraulicUnit.bulk_modulus" = { values = [0.2], relative = true }\n')
    base = read_sweep(tmp_path / "s.toml").tasks()[0]
    row = execute_run(base)
    assert row["status"] == "ok", row["error"]
    for key in ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3"):
        assert row[key] == pytest.approx(cosim_downshift.kpis[key], rel=1e-9), key
    assert cosim_downshift.result.info["settings"]["feedthrough"]["origin"] == "system file"


def test_the_warning_for_many_components_is_one_naming_them(c_fmus, tmp_path, capsys):
    """A chain of 50 gains (each y = k u, fed by the one before): one plain-exchange warning that
    names the 48 components whose outputs depend on a connected input, not 48 (issue 24 item 6)."""
    s = SystemStructure(name="gains", start_time=0.0, stop_time=0.005, base_step=1e-3)
    for i in range(50):
        s.add_component(f"G{i}", c_fmus["gain"], parameters={"k": 1.0})
    for i in range(49):
        s.connect(f"G{i}.y", f"G{i + 1}.u")
    assert main(["run", str(s.write_ssd(tmp_path / "gains")), "--output", str(tmp_path / "o"), "--no-progress"]) == 0
    text = capsys.readouterr()
    assert (text.out + text.err).count("plain exchange") == 1
    (w,) = run(s).info["accuracy_warnings"]
    assert w.count("'G") == 8 and "48 components have outputs" in w and "'G1' (y <- u)" in w and "and 40 more" in w
