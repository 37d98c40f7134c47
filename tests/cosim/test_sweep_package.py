"""The sweep as a package (issue 15, items 2 and 5): Dask is the optional ``sweep`` extra (the base
install runs without it; ``cosim sweep`` without it says in one line how to get it; ``.[test]``
includes it, so no sweep test skips), the designs and the built-in KPIs are read-only registries,
no module of the package imports another module's private names. The system is the C
oscillator pair (~0.1 s a run)."""
from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cfmu_build import oscillator_system
import cosim_sweep as sw
from cosim_sweep import designs

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = Path(sw.__file__).parent          # cosim_sweep/, above the master
HINT = "pip install 'wetclutch-cosim[sweep]'"
#: what a process without the sweep extra cannot import (None in sys.modules: ImportError)
BLOCK_EXTRA = ("import sys\n"
               "for m in ('dask', 'dask.distributed', 'distributed', 'tqdm'):\n"
               "    sys.modules[m] = None\n")
SWEEP = """
system = "{system}"
kpi = "final_values"
record = ["M1.x"]
[run]
step_size = 1e-3
stop_time = 0.1
[factors]
"M1.k" = {{ values = [1.0, 2.0] }}
"""


@pytest.fixture(scope="module")
def osc_system(c_fmus, tmp_path_factory):
    d = tmp_path_factory.mktemp("package-system")
    oscillator_system(c_fmus, base_step=1e-3, stop_time=0.1).write_ssd(d / "osc")
    return d / "osc"


def python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)})


# ---------------------------------------------------------------------------- Dask optional
def test_cosim_run_imports_neither_dask_nor_tqdm(osc_system, tmp_path):
    """`cosim run` of a system: exit 0, with the sweep extra importable (it stays unimported) and
    without it."""
    run = (f"from cosim.cli import main\n"
           f"rc = main(['run', {str(osc_system)!r}, '--output', 'out-{{}}', '--no-progress', '--quiet'])\n")
    check = ("print(rc, sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'tqdm')"
             " and sys.modules[m] is not None))\n")
    present = python("import sys\n" + run.format("present") + check, tmp_path)
    assert present.returncode == 0, present.stderr
    assert present.stdout.split("\n")[-2] == "0 []"
    absent = python(BLOCK_EXTRA + run.format("absent") + check, tmp_path)
    assert absent.returncode == 0, absent.stderr
    assert absent.stdout.split("\n")[-2] == "0 []"
    assert (tmp_path / "out-absent" / "timeseries.parquet").is_file()


@pytest.mark.parametrize("entry", ["cosim_sweep.cli", "cosim.cli"])
def test_sweep_without_the_extra_is_one_line(osc_system, tmp_path, entry):
    """Without Dask: `cosim sweep` (and `python -m cosim_sweep`) exits 1 with one line naming
    the extra; nothing is run; `--dry-run` needs no Dask."""
    path = tmp_path / "study.toml"
    path.write_text(SWEEP.format(system=osc_system))
    argv = ["sweep", str(path)] if entry == "cosim.cli" else [str(path)]
    proc = python(BLOCK_EXTRA + f"from {entry} import main\nsys.exit(main({argv + ['--workers', '1']!r}))\n",
                  tmp_path)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 1 and len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("cosim sweep: error: a sweep needs dask") and lines[0].endswith(HINT)
    assert sw.ResultStore(tmp_path / "results" / "sweep-study").rows() == []
    dry = python(BLOCK_EXTRA + f"from {entry} import main\nsys.exit(main({argv + ['--dry-run']!r}))\n", tmp_path)
    assert dry.returncode == 0, dry.stderr
    assert dry.stdout.splitlines()[0].startswith("study: 2 runs (grid), 0 done")


def test_without_tqdm_only_the_progress_bar_needs_it(osc_system, tmp_path, monkeypatch):
    """tqdm missing: a sweep with a progress bar is refused in one line naming it; without
    the bar nothing needs it (the check is made before anything is submitted)."""
    path = tmp_path / "study.toml"
    path.write_text(SWEEP.format(system=osc_system))
    monkeypatch.setitem(sys.modules, "tqdm", None)
    with pytest.raises(sw.MissingExtraError) as e:
        sw.run_sweep(sw.read_sweep(path), tmp_path / "out", client=object(), progress=True)
    assert str(e.value).startswith("a sweep needs tqdm") and str(e.value).endswith(HINT)
    sw.cluster.require_extra(progress=False)


def test_the_test_extra_includes_the_sweep_extra():
    """pyproject.toml: Dask and tqdm are not in the base dependencies but in the `sweep` extra,
    which `test` includes (so `pip install -e .[test]` runs every sweep test, none skips)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = {d.split("[")[0].split(">")[0].split("=")[0].strip() for d in project["dependencies"]}
    assert not names & {"dask", "distributed", "tqdm"}
    extras = project["optional-dependencies"]
    sweep_extra = {d.split("[")[0].split(">")[0].strip() for d in extras["sweep"]}
    assert {"dask", "tqdm"} <= sweep_extra and any(d.startswith("dask[distributed]") for d in extras["sweep"])
    assert f"{project['name']}[sweep]" in extras["test"]


# ---------------------------------------------------------------------------- one job each, no shared state
def test_registries_are_read_only():
    """The designs and the built-in KPI functions are fixed tables, not module-level state a
    caller could change for every later sweep of the process."""
    with pytest.raises(TypeError):
        sw.KPI_BUILTINS["mine"] = len
    with pytest.raises(TypeError):
        designs.DESIGNS["mine"] = designs.Design(designs.grid)
    assert tuple(designs.DESIGNS) == ("grid", "random", "one-at-a-time")


def test_designs_against_their_definitions():
    """grid: the full factorial in order; one-at-a-time: the base point once (also with
    centre = true), then each factor through its levels; random: numpy default_rng(seed) draws,
    factor after factor."""
    import numpy as np
    a, b = sw.Factor("A.a", values=[1, 2, 3]), sw.Factor("B.b", values=[10, 20])
    assert designs.design_points("grid", [a, b]) == [{"A.a": x, "B.b": y} for x in (1, 2, 3) for y in (10, 20)]
    assert designs.design_points("grid", [a], centre=True) == [{}, {"A.a": 1}, {"A.a": 2}, {"A.a": 3}]
    oat = [{}, {"A.a": 1}, {"A.a": 2}, {"A.a": 3}, {"B.b": 10}, {"B.b": 20}]
    assert designs.design_points("one-at-a-time", [a, b]) == oat
    assert designs.design_points("one-at-a-time", [a, b], centre=True) == oat
    u = sw.Factor("C.c", distribution="uniform", low=0.0, high=2.0)
    rng = np.random.default_rng(5)
    expected_a = [[1, 2, 3][i] for i in rng.integers(0, 3, 4)]
    expected_u = list(rng.uniform(0.0, 2.0, 4))
    pts = designs.design_points("random", [a, u], samples=4, seed=5)
    assert [p["A.a"] for p in pts] == expected_a and [p["C.c"] for p in pts] == expected_u


def private_imports(path: Path) -> list[str]:
    """``module:name`` of every ``from X import _name`` (X not the module's own package ``__init__``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            found += [f"{node.module}:{a.name}" for a in node.names if a.name.startswith("_")]
    return found


def test_modules_are_small_and_import_no_private_names():
    modules = sorted(PACKAGE.glob("*.py"))
    assert {m.name for m in modules} >= {"__init__.py", "__main__.py", "model.py", "designs.py", "sweep_file.py",
                                         "run_point.py", "driver.py", "store.py", "cli.py", "guard.py"}
    assert not (ROOT / "cosim" / "sweep.py").exists() and not (ROOT / "cosim" / "sweep_guard.py").exists()
    for m in modules:
        assert len(m.read_text().splitlines()) <= 600, m
        assert private_imports(m) == [], m
