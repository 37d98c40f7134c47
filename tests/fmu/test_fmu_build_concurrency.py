"""Concurrent and interrupted FMU builds into one folder (fmu/build.py, issue 13 item 1).

Several ``build_fmu.py`` or ``ensure_built`` processes started together on an empty folder
all succeed and leave whole FMUs (builds, stamp and freshness check under one flock; each
FMU built in a private folder and moved into place with ``os.replace``); a builder killed
with SIGKILL mid-build leaves no broken ``X.fmu`` under its final name and no lock that
blocks the next build. Every run here is a separate process in a tmp folder.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu.build import LOCK, STAMP, WORK_PREFIX, all_names, sources_digest

ROOT = Path(__file__).resolve().parents[2]
ENSURE = "import sys; from fmu.build import ensure_built; ensure_built(sys.argv[1], log=print)"

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the FMU front end is Linux only")


def start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def check_whole(folder: Path, names=None) -> None:
    """Every FMU of ``names`` (default: all) is in ``folder``, a whole zip that FMPy reads, and no
    builder's private folder or temporary file is left."""
    for name in names or all_names():
        path = folder / f"{name}.fmu"
        assert path.is_file(), f"{path} is missing"
        with zipfile.ZipFile(path) as zf:
            assert zf.testzip() is None, f"{path} has a corrupt member"
        assert read_model_description(str(path)).modelName
    assert not list(folder.glob(WORK_PREFIX + "*")), sorted(p.name for p in folder.iterdir())
    assert not list(folder.glob("*.tmp")), sorted(p.name for p in folder.iterdir())


@pytest.mark.slow   # three whole builds of every FMU: about 5 s of CPU (the slow marker, pyproject.toml)
def test_three_build_fmu_scripts_started_together_all_succeed(tmp_path):
    out = tmp_path / "fmus"
    procs = [start(["build_fmu.py", "--out", str(out)]) for _ in range(3)]
    results = [p.communicate(timeout=600) for p in procs]
    for p, (stdout, stderr) in zip(procs, results):
        assert p.returncode == 0, stderr
        assert all(f"built {out / f'{name}.fmu'}" in stdout for name in all_names()), stdout
    check_whole(out)
    assert (out / STAMP).read_text().strip() == sources_digest()


def test_three_ensure_built_started_together_build_once(tmp_path):
    out = tmp_path / "fmus"
    procs = [start(["-c", ENSURE, str(out)]) for _ in range(3)]
    outputs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [e for _, e in outputs]
    # one of them built; the other two waited for its lock and found the FMUs fresh
    assert sum("building the FMUs into" in o for o, _ in outputs) == 1, outputs
    check_whole(out)


def _wait_mid_build(folder: Path, proc: subprocess.Popen) -> None:
    """Until the builder is writing an FMU in its private folder (at most a minute)."""
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if list(folder.glob(f"{WORK_PREFIX}*/*.fmu")):
            return
        time.sleep(0.005)
    pytest.fail("the builder did not start writing an FMU within a minute")


@pytest.mark.slow   # two whole builds and one killed: about 5 s of CPU (the slow marker, pyproject.toml)
def test_a_builder_killed_mid_build_leaves_no_broken_fmu_and_no_stale_lock(tmp_path):
    out = tmp_path / "fmus"
    # a first build, then a changed stamp: the FMUs are there and the next builder rebuilds them
    assert subprocess.run([sys.executable, "-c", ENSURE, str(out)], cwd=ROOT, capture_output=True).returncode == 0
    (out / STAMP).write_text("outdated\n")
    proc = start(["-c", ENSURE, str(out)])
    _wait_mid_build(out, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert list(out.glob(WORK_PREFIX + "*")), "killed mid-build: its private folder is left"
    for name in all_names():      # what is under a final name is whole (the old build or a new one)
        with zipfile.ZipFile(out / f"{name}.fmu") as zf:
            assert zf.testzip() is None
    # the lock died with the builder: the next build takes it at once, rebuilds and cleans up
    again = subprocess.run([sys.executable, "-c", ENSURE, str(out)], cwd=ROOT, capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0, again.stderr
    assert "waiting for another process" not in again.stdout
    assert "building the FMUs into" in again.stdout
    check_whole(out)
    assert (out / STAMP).read_text().strip() == sources_digest()
    assert (out / LOCK).is_file()


def test_build_fmu_reports_an_unwritable_folder_in_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = subprocess.run([sys.executable, "build_fmu.py", "--out", str(blocker / "fmus")], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert str(blocker / "fmus") in proc.stderr


# ----------------------------------------------------------------------------- the vendor C FMU
@pytest.mark.slow   # whole builds of every kind: about 5 s of CPU (the slow marker, pyproject.toml)
def test_ensure_built_provides_every_fmu_the_systems_name(tmp_path):
    """The systems on pythonfmu FMUs (downshift-native-vehicle, downshift-me-vehicle and the FMI 3.0 ones among them)
    find every FMU they name in the folder that wetclutch's ensure_fmus fills (ensure_built for the
    Co-Simulation FMUs, for the Model Exchange ones in me/, the FMI 3.0 ones in fmi3/); the vendor
    vehicle is a C FMU with its rpm and km/h ports."""
    from wetclutch import systems
    from wetclutch.cosimulation import ensure_fmus

    paths = ensure_fmus(tmp_path / "fmus", fmi3=True)
    assert paths["vehicle_kmh"] == tmp_path / "fmus" / systems.NATIVE_VEHICLE_FMU
    for name in systems.NAMES:
        if systems.uses_standalone(name):
            continue    # its FMUs are the standalone folder's (tests/wetclutch/test_standalone_downshift.py)
        for component in systems.structure(name, tmp_path / "fmus").components:
            assert Path(component.source).is_file(), (name, component.source)
    md = read_model_description(str(paths["vehicle_kmh"]))
    units = {v.name: v.declaredType.unit if v.declaredType else v.unit for v in md.modelVariables}
    assert units["driveshaft_speed"] == "rpm" and units["vehicle_speed"] == "km/h"
    with zipfile.ZipFile(paths["vehicle_kmh"]) as zf:
        assert "binaries/linux64/vehicle_kmh.so" in zf.namelist()


def test_without_a_c_compiler_the_build_says_so_in_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(tmp_path / "empty")          # no cc, gcc or clang to be found
    proc = subprocess.run([sys.executable, "build_fmu.py", "--out", str(tmp_path / "fmus"), "vehicle_kmh"],
                          cwd=ROOT, capture_output=True, text=True, env=env)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert "vehicle_kmh" in proc.stderr and "no C compiler found" in proc.stderr and "install gcc" in proc.stderr
    assert not (tmp_path / "fmus" / "vehicle_kmh.fmu").exists()


def test_ensure_built_into_a_folder_that_cannot_be_made_says_why(tmp_path):
    from fmu.build import BuildError, ensure_built

    (tmp_path / "file").write_text("")
    with pytest.raises(BuildError, match=r"missing or older than their sources, and the folder cannot be written"):
        ensure_built(tmp_path / "file" / "fmus")
