"""The first minute of a new user (issue 14 items 2-5) and run.json's provenance (issue 13):
``cosim run X.fmu``, what is recorded by default, the DefaultExperiment fallbacks for start, stop,
step and tolerance, ``--tolerance`` (all FMUs, per component), the component annotation, and
package versions, GUIDs and sha256 in run.json.

tests/cfmus/tolerance_probe reports the arguments of its fmi2SetupExperiment as outputs and
declares DefaultExperiment startTime 0, stopTime 1.5 s, stepSize 0.01 s, tolerance 1e-5.
"""
import hashlib
import json
import re
import zipfile

import numpy as np
import pytest

from cfmu_build import chain_system

from cosim import SystemStructure, describe_fmu, read_timeseries, run
from cosim.cli import main

PROBE_OUTPUTS = ["tolerance", "start_time", "stop_time", "tolerance_defined", "stop_time_defined"]


def test_lone_fmu_runs_on_its_default_experiment(c_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(c_fmus["tolerance_probe"]), "--output", str(out)]) == 0
    stdout = capsys.readouterr().out
    d = "DefaultExperiment of FMU tolerance_probe"
    assert f"experiment: start 0 s ({d}), stop 1.5 s ({d}), base step 0.01 s ({d}), 150 steps" in stdout
    assert "tolerance: 1e-05 (DefaultExperiment of the FMU)" in stdout
    assert ("recording 5 variables (every output: nothing is connected): "
            + ", ".join(f"tolerance_probe.{v}" for v in PROBE_OUTPUTS)) in stdout
    table = read_timeseries(out)
    assert table.columns == ["time"] + [f"tolerance_probe.{v}" for v in PROBE_OUTPUTS]
    assert len(table) == 151 and table.time[-1] == 1.5
    assert np.all(table["tolerance_probe.tolerance"] == 1e-5)
    assert np.all(table["tolerance_probe.tolerance_defined"] == 1)
    assert np.all(table["tolerance_probe.stop_time"] == 1.5)
    info = json.loads((out / "run.json").read_text())
    assert info["experiment_origins"] == {"start": d, "stop": d, "step": d}
    assert info["tolerances"] == {"tolerance_probe": {"tolerance": 1e-5, "origin": "DefaultExperiment of the FMU"}}


def test_tolerance_from_the_command_line(c_fmus, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(c_fmus["tolerance_probe"]), "--output", str(out), "--tolerance", "1e-7",
                 "--stop-time", "0.1"]) == 0
    assert "tolerance: 1e-07 (command line)" in capsys.readouterr().out
    table = read_timeseries(out)
    assert np.all(table["tolerance_probe.tolerance"] == 1e-7) and np.all(table["tolerance_probe.stop_time"] == 0.1)
    info = json.loads((out / "run.json").read_text())
    assert info["tolerances"]["tolerance_probe"] == {"tolerance": 1e-7, "origin": "command line"}
    assert info["experiment_origins"]["stop"] == "command line"


def test_tolerance_per_component_annotation_and_default(c_fmus, tmp_path, capsys):
    s = SystemStructure(name="probes", start_time=0.0, stop_time=0.02, base_step=0.01)
    for name in ("P", "Q", "R"):
        s.add_component(name, c_fmus["tolerance_probe"])
    s.components[1].tolerance = 1e-4                           # the system's own annotation
    ssd = s.write_ssd(tmp_path / "probes")
    out = tmp_path / "out"
    assert main(["run", str(ssd), "--output", str(out), "--tolerance", "P=1e-8"]) == 0
    assert ("tolerance: P 1e-08 (command line for P), Q 0.0001 (annotation of component Q in system file), R 1e-05 (DefaultExperiment of the FMU)"
            in capsys.readouterr().out)
    table = read_timeseries(out)
    assert [table[f"{c}.tolerance"][-1] for c in "PQR"] == [1e-8, 1e-4, 1e-5]
    info = json.loads((out / "run.json").read_text())
    assert [info["tolerances"][c]["origin"] for c in "PR"] == ["command line for P", "DefaultExperiment of the FMU"]
    assert info["tolerances"]["Q"]["origin"].startswith("annotation of component Q")
    # the command line's value for all FMUs comes before the annotation, a per-component one before it
    r = run(ssd, tolerance=1e-3, tolerances={"R": 1e-9})
    assert [r[f"{c}.tolerance"][-1] for c in "PQR"] == [1e-3, 1e-3, 1e-9]


def test_stop_start_and_step_fall_back_to_the_fmus(c_fmus):
    s = chain_system(c_fmus)                    # integrators declare stopTime 1, stepSize 1e-3
    s.start_time = s.stop_time = s.base_step = None
    r = run(s, record=["A.x"])
    assert r.status == "completed" and r.time[-1] == 1.0 and r.steps == 1000
    assert r.info["experiment_origins"]["stop"] == "DefaultExperiment of FMU A"
    assert r.info["experiment_origins"]["start"] == "DefaultExperiment of FMU A"
    assert r.info["tolerances"]["A"] == {"tolerance": None, "origin": "not defined"}


def test_unconnected_system_records_every_output(c_fmus):
    s = SystemStructure(name="two", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("A", c_fmus["integrator"])
    s.add_component("G", c_fmus["gain"])
    r = run(s)
    expected = [f"A.{v.name}" for v in describe_fmu(c_fmus["integrator"]).outputs] + \
               [f"G.{v.name}" for v in describe_fmu(c_fmus["gain"]).outputs]
    assert r.columns == ["time"] + expected and len(expected) >= 3


def test_run_json_provenance(c_fmus, tmp_path):
    run(chain_system(c_fmus), output_dir=tmp_path)
    prov = json.loads((tmp_path / "run.json").read_text())["provenance"]
    import fmpy
    import numpy
    import platform
    assert prov["packages"]["python"] == platform.python_version()
    assert prov["packages"]["numpy"] == numpy.__version__ and prov["packages"]["fmpy"] == fmpy.__version__
    assert set(prov["packages"]) == {"python", "numpy", "scipy", "fmpy", "pyarrow", "lxml", "wetclutch-cosim"}
    for comp, fmu in (("A", "integrator"), ("G", "gain")):
        entry = prov["fmus"][comp]
        path = c_fmus[fmu]
        assert entry["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        md = zipfile.ZipFile(path).read("modelDescription.xml").decode()
        assert f'guid="{entry["guid"]}"' in md and entry["path"] == str(path.resolve())


def test_help_tells_the_defaults(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    for text in ("--tolerance TOL|COMPONENT=TOL", "--overwrite", "--allow-external-sources", "lone FMU",
                 "else the FMUs' DefaultExperiment (the latest startTime, the earliest stopTime, the smallest "
                 "stepSize; each FMU's own tolerance)", "exit 128 + signal"):
        assert text in out


def test_allow_external_sources_reaches_the_reader(c_fmus, tmp_path, capsys):
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    text = re.sub(r'source="([^"]+\.fmu)"', lambda m: f'source="{(ssd.parent / m[1]).resolve()}"', ssd.read_text())
    ssp = tmp_path / "outside.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:         # absolute sources: outside the archive
        zf.writestr("SystemStructure.ssd", text)
    assert main(["validate", str(ssp)]) == 1
    assert "outside" in capsys.readouterr().err
    assert main(["validate", str(ssp), "--allow-external-sources"]) == 0
    assert main(["run", str(ssp), "--output", str(tmp_path / "a"), "-q"]) == 1
    assert "--allow-external-sources" in capsys.readouterr().err
    assert main(["run", str(ssp), "--output", str(tmp_path / "b"), "-q", "--allow-external-sources"]) == 0


def test_validate_shows_the_fallbacks(c_fmus, capsys):
    assert main(["validate", str(c_fmus["tolerance_probe"])]) == 0
    d = "DefaultExperiment of FMU tolerance_probe"
    assert f"  experiment: start 0 s ({d}), stop 1.5 s ({d}), base step 0.01 s ({d})\n" in capsys.readouterr().out
