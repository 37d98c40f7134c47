"""A pythonfmu FMU runs the code it carries (fmu/own_code.py), or refuses to be instantiated.

The FMU under test is a copy of the built Vehicle FMU whose packaged ``blocks`` has one changed
file: ``blocks/library/vehicle.py`` doubles the road-load torque. The observable is the
acceleration at t = 0 with no driveshaft torque, a = -(T_f / i0) / J2 * r_w / i0 = -T_f / (m_v r_w)
[m/s2] (MODEL.md 3), from the parameters' start values in the modelDescription: the FMU running
its own code gives twice that.

* (a) in a fresh Python process that has the project installed but not imported, the changed
  FMU runs its own code, FMI 2.0 and FMI 3.0 (pythonfmu puts the FMU's resources first on
  ``sys.path``);
* (b) in a process that has imported the project's ``blocks``, or after an FMU of other sources
  brought its copies, instantiation fails with one message naming the FMU, the package, the
  differing file, both locations and the way out (FMI 2.0 Co-Simulation and Model Exchange, FMI 3.0);
* (c) the unchanged FMU in a process that has imported the project runs as before, and so does the
  same FMU unpacked twice in one process (FMPy removes the first folder); the way out works: in
  cosim's isolated worker process the changed FMU runs its own code;
* (d) in the C test host under ``env -i``, the changed FMU runs its own code although a folder
  with the project's ``blocks`` is added to Python's path by the front end ($FMU_PYTHONPATH):
  the resources folder comes first;
* the comparison itself on copies of the project's ``siunits`` (no FMU).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from any_host import run_without_python
from fmu import shim
from fmu.build import PACKAGES
from fmu.own_code import ForeignCodeError, verify

#: the changed line of blocks/library/vehicle.py in the FMU's copy (the road load doubled)
ORIGINAL = b"self._T_fo = self.road_load_torque / self.final_drive_ratio"
CHANGED = b"self._T_fo = 2.0 * self.road_load_torque / self.final_drive_ratio"
CHANGED_FILE = "resources/blocks/library/vehicle.py"
HOST_SOURCE = Path(__file__).resolve().parents[1] / "c_host" / "host.c"

#: runs FMUs in a fresh process: argv = actions, "import:<module>" or "run:<fmu>"; prints one JSON
#: line per run: the acceleration at t = 0 or the error, the FMU's log, where blocks came from
RUNNER = r"""
import importlib, json, sys
from fmpy import simulate_fmu
print(json.dumps({"blocks_before": "blocks" in sys.modules}))
for action in sys.argv[1:]:
    kind, _, arg = action.partition(":")
    if kind == "import":
        importlib.import_module(arg)
        continue
    if kind == "tryimport":
        try:
            print(json.dumps({"module": importlib.import_module(arg).__file__}))
        except ImportError as exc:
            print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}))
        continue
    log = []
    row = {}
    try:
        r = simulate_fmu(arg, stop_time=1e-3, step_size=1e-3, output_interval=1e-3, output=["acceleration"],
                         logger=lambda *a: log.append(a[-1].decode(errors="replace")))
        row["acceleration"] = float(r["acceleration"][0])
    except Exception as exc:
        row["error"] = str(exc)
    row["log"] = log
    row["blocks"] = getattr(sys.modules.get("blocks"), "__file__", None)
    print(json.dumps(row))
"""


def changed_copy(source: Path, dest: Path) -> Path:
    """A copy of the FMU ``source`` at ``dest`` with :data:`CHANGED` in its ``blocks``."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == CHANGED_FILE:
                assert data.count(ORIGINAL) == 1, "the line to change is not in the FMU's vehicle.py"
                data = data.replace(ORIGINAL, CHANGED)
            zout.writestr(item, data)
    return dest


def road_load_deceleration(fmu: Path) -> float:
    """-T_f / (m_v r_w) [m/s2] from the start values of the FMU's parameters."""
    start = {v.name: float(v.start) for v in read_model_description(str(fmu)).modelVariables
             if v.causality == "parameter"}
    return -start["road_load_torque"] / (start["vehicle_mass"] * start["wheel_radius"])


def run_fresh(cwd: Path, *actions: str) -> tuple[dict, list[dict]]:
    """Run :data:`RUNNER` with ``actions`` in a fresh Python (the test's interpreter, the project
    installed, nothing imported); (its first line, the rows of its runs)."""
    proc = subprocess.run([sys.executable, "-c", RUNNER, *actions], cwd=cwd, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    return lines[0], lines[1:]


@pytest.fixture(scope="module")
def vehicles(built_fmus, tmp_path_factory) -> dict[str, Path]:
    """The built Vehicle FMUs, FMI 2.0 and 3.0, and their changed copies in a temporary folder."""
    from wetclutch.systems import FMI3_SUBDIR, ME_SUBDIR
    tmp = tmp_path_factory.mktemp("own_code")
    fmi2 = built_fmus["Vehicle"]
    found = {"fmi2": fmi2, "fmi3": fmi2.parent / FMI3_SUBDIR / "Vehicle.fmu", "me": fmi2.parent / ME_SUBDIR / "Vehicle.fmu"}
    for kind in list(found):
        found[f"{kind}_changed"] = changed_copy(found[kind], tmp / kind / "Vehicle.fmu")
    return {**found, "tmp": tmp}


def refusal(row: dict) -> str:
    """The one log message of the refused instantiation (the row has no result)."""
    assert "acceleration" not in row and "error" in row, row
    found = [m for m in row["log"] if "ForeignCodeError" in m]
    assert len(found) == 1, row["log"]
    return found[0]


# ----------------------------------------------------------------------------- (a) own code, fresh process
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_changed_fmu_runs_its_own_code_in_a_fresh_process(vehicles, version):
    first, (row,) = run_fresh(vehicles["tmp"], f"run:{vehicles[version + '_changed']}")
    assert first == {"blocks_before": False}
    assert row["acceleration"] == pytest.approx(2.0 * road_load_deceleration(vehicles[version]), rel=1e-12), row
    assert Path(row["blocks"]).parts[-3:-1] == ("resources", "blocks")
    assert not Path(row["blocks"]).is_relative_to(PACKAGES["blocks"].parent)


# ----------------------------------------------------------------------------- (b) refused
@pytest.mark.parametrize("version", ["fmi2", "fmi3", "me"])
def test_the_changed_fmu_is_refused_where_the_project_is_imported(vehicles, version):
    _, (row,) = run_fresh(vehicles["tmp"], "import:blocks.library.vehicle", f"run:{vehicles[version + '_changed']}")
    message = refusal(row)
    project = PACKAGES["blocks"]
    for part in ("FMU Vehicle", "another blocks than the FMU carries", f"imported from {project}",
                 f"{project / 'library' / 'vehicle.py'}", "resources/blocks/library/vehicle.py",
                 "cosim run --isolate Vehicle", "rebuild the FMU"):
        assert part in message, (part, message)


def test_an_fmu_of_other_sources_after_ours_in_one_process_is_refused(vehicles):
    """The second FMU would run the first one's copies: refused, naming the first one's folder."""
    _, (first, second) = run_fresh(vehicles["tmp"], f"run:{vehicles['fmi2']}", f"run:{vehicles['fmi2_changed']}")
    assert first["acceleration"] == pytest.approx(road_load_deceleration(vehicles["fmi2"]), rel=1e-12)
    message = refusal(second)
    assert "blocks was imported from /" in message and "/resources/blocks, whose library/vehicle.py" in message
    assert str(PACKAGES["blocks"]) not in message


# ----------------------------------------------------------------------------- (c) as before
@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_the_unchanged_fmu_runs_where_the_project_is_imported(vehicles, version):
    _, rows = run_fresh(vehicles["tmp"], "import:blocks.library.vehicle", f"run:{vehicles[version]}",
                        f"run:{vehicles[version]}")
    for row in rows:
        assert row["acceleration"] == pytest.approx(road_load_deceleration(vehicles[version]), rel=1e-12), row
        assert row["blocks"] == str(PACKAGES["blocks"] / "__init__.py")


def test_the_same_fmu_unpacked_twice_in_one_process_runs(vehicles):
    """FMPy removes the folder of the first run; its modules stay, compared by their kept contents."""
    _, rows = run_fresh(vehicles["tmp"], *[f"run:{vehicles['fmi2_changed']}"] * 2, f"run:{vehicles['fmi3_changed']}")
    expected = 2.0 * road_load_deceleration(vehicles["fmi2"])
    assert [row.get("acceleration") for row in rows] == [pytest.approx(expected, rel=1e-12)] * 3, rows
    assert not Path(rows[0]["blocks"]).exists()


def test_an_isolated_worker_is_the_way_out(vehicles):
    """This process has imported the project: in process the changed FMU is refused (the master's
    error carries the FMU's message); in cosim's worker process it runs its own code."""
    from cosim.errors import SlaveError
    from cosim.fmi.fmu_description import describe_fmu
    from cosim.fmi.interface_choice import local_slave
    from cosim.fmi.worker import WorkerSlave

    path = vehicles["fmi2_changed"]
    description = describe_fmu(path)
    vr = {name: v.vr for name, v in description.variables.items()}
    slave = local_slave("vehicle", path, description)
    try:
        with pytest.raises(SlaveError, match="cosim run --isolate vehicle"):
            slave.instantiate()
    finally:
        slave.free()
    worker = WorkerSlave("vehicle", path, description)
    try:
        worker.instantiate()
        worker.setup_experiment(0.0)
        worker.enter_initialization_mode()
        worker.set_values("Real", [vr["driveshaft_torque"]], [0.0])
        worker.exit_initialization_mode()
        (got,) = worker.get_values("Real", [vr["acceleration"]])
    finally:
        worker.free()
    assert got == pytest.approx(2.0 * road_load_deceleration(path), rel=1e-12)


def test_a_removed_folder_gives_what_it_had_not_imported_from_the_next_fmus_copy(vehicles, built_fmus):
    """FMPy removes Motor's folder; blocks.library.vehicle, which Motor did not import, comes from the
    Vehicle FMU's copy of the same files (it was a ModuleNotFoundError); a copy with other files is
    refused."""
    _, rows = run_fresh(vehicles["tmp"], f"run:{built_fmus['Motor']}", f"run:{vehicles['fmi2_changed']}")
    assert "error" not in rows[0], rows[0]
    assert "library/vehicle.py" in refusal(rows[1])
    _, rows = run_fresh(vehicles["tmp"], f"run:{built_fmus['Motor']}", f"run:{vehicles['fmi2']}")
    assert rows[1]["acceleration"] == pytest.approx(road_load_deceleration(vehicles["fmi2"]), rel=1e-12), rows[1]
    assert not Path(rows[1]["blocks"]).exists()             # Motor's copy, removed


def test_a_removed_folder_with_no_copy_on_the_path_gives_no_module_not_the_projects(vehicles, built_fmus):
    """After FMPy removed Motor's folder, a module of its blocks that Motor did not import, with no
    other FMU's copy on sys.path, is not found: setuptools' editable finder (this interpreter has
    the project installed) would give the checkout's fmu/gearset.py inside the FMU's package."""
    _, rows = run_fresh(vehicles["tmp"], f"run:{built_fmus['Motor']}", "tryimport:fmu.gearset")
    assert "error" not in rows[0], rows[0]
    assert rows[1]["error"].startswith("ModuleNotFoundError: No module named 'fmu.gearset'"), rows[1]
    assert "no longer exists" in rows[1]["error"]


# ----------------------------------------------------------------------------- (d) C host
def test_the_changed_fmu_runs_its_own_code_in_the_c_host(vehicles, tmp_path):
    host = tmp_path / "host"
    subprocess.run([*shim.c_compiler(), "-std=gnu11", "-O2", "-o", str(host), str(HOST_SOURCE), "-ldl"],
                   check=True, capture_output=True, text=True)
    fmu = vehicles["fmi2_changed"]
    unzipped = Path(extract(str(fmu), unzipdir=str(tmp_path / "fmu")))
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    # a folder with the project's blocks, which the front end adds to Python's path ($FMU_PYTHONPATH)
    site = tmp_path / "site"
    shutil.copytree(PACKAGES["blocks"], site / "blocks", ignore=shutil.ignore_patterns("__pycache__"))
    script = (f"inst 0 Vehicle 0\nsetup 0 0\nenter 0\nset 0 {vr['driveshaft_torque']} 0\nexit 0\n"
              f"get 0 {vr['acceleration']}\nfree 0\n")
    cmd = [str(host), str(unzipped), md.coSimulation.modelIdentifier, md.guid]
    proc = run_without_python([shutil.which("env"), f"FMU_PYTHONPATH={site}", *cmd], script)
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0 and lines[0] == "inst 0 ok", (proc.stdout, proc.stderr[-2000:])
    (got,) = [float(line.split()[2]) for line in lines if line.startswith("get 0 ")]
    assert got == pytest.approx(2.0 * road_load_deceleration(fmu), rel=1e-12)


# ----------------------------------------------------------------------------- the comparison
class _Slave:
    """A slave class of a module that the resources folders below do not hold (nothing to compare)."""


def _resources_with_siunits(tmp_path: Path) -> Path:
    resources = tmp_path / "resources"
    shutil.copytree(PACKAGES["siunits"], resources / "siunits", ignore=shutil.ignore_patterns("__pycache__"))
    return resources


def test_copies_with_the_same_files_pass(tmp_path):
    resources = _resources_with_siunits(tmp_path)
    (resources / "siunits" / "table.py").unlink()      # files the FMU does not carry do not count
    verify(str(resources), _Slave, "x")
    verify(None, _Slave)                               # not an FMU: nothing to compare


def test_a_changed_file_is_named_with_both_locations(tmp_path):
    resources = _resources_with_siunits(tmp_path)
    table = resources / "siunits" / "table.py"
    table.write_bytes(table.read_bytes() + b"\n")
    with pytest.raises(ForeignCodeError) as info:
        verify(str(resources), _Slave, "gear")
    message = str(info.value)
    assert f"whose table.py ({PACKAGES['siunits'] / 'table.py'}) differs from the FMU's ({table})" in message
    assert "(instance gear)" in message and "Rebuild the FMU" in message and "\n" not in message


def test_a_file_the_imported_package_lacks_is_a_difference(tmp_path):
    resources = _resources_with_siunits(tmp_path)
    (resources / "siunits" / "extra.py").write_text("X = 1\n")
    with pytest.raises(ForeignCodeError, match=r"which lacks the FMU's extra\.py"):
        verify(str(resources), _Slave)
