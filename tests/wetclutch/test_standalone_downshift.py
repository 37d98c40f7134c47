"""Issue 26 item 5: the co-simulated downshift on the standalone FMUs (fmu/standalone/, no Python
in the FMUs) equals the one on the pythonfmu FMUs: every recorded column within 1e-9 of the
pythonfmu run relative to the column's range (bit-identical where the operation order allows),
for the FMI 2.0 Co-Simulation system, the Model Exchange vehicle (``downshift-me-vehicle``) and
FMI 3.0 (``downshift-fmi3``), and ``systems/downshift-standalone``. The runs go through the API of ``wetclutch downshift --fmu-dir DIR``
(:func:`wetclutch.cosimulation.run_downshift_cosim` with ``fmu_dir``), the standalone folder
built by the session fixture ``standalone_fmus``; and once through the command itself.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import forked_cli
from wetclutch.cosimulation import load_system, run_downshift_cosim

#: the largest difference of a recorded column, relative to its range
TOLERANCE = 1e-9


def assert_same_columns(ours, theirs) -> float:
    """Every column of both recorded tables within TOLERANCE of its range; the worst relative
    difference."""
    assert ours.result.status == theirs.result.status == "completed"
    assert ours.result.columns == theirs.result.columns
    np.testing.assert_array_equal(ours.result.time, theirs.result.time)
    worst = 0.0
    for column in theirs.result.columns:
        a, b = np.asarray(ours.result[column], float), np.asarray(theirs.result[column], float)
        scale = max(float(np.ptp(b)), float(np.max(np.abs(b))) * 1e-12, 1e-300)
        diff = float(np.max(np.abs(a - b))) / scale if a.size else 0.0
        assert diff <= TOLERANCE, f"{column}: {diff:.3g} of its range"
        worst = max(worst, diff)
    return worst


@pytest.mark.slow
@pytest.mark.parametrize("system,standalone_system", [("downshift", "downshift"),
                                                      ("downshift-me-vehicle", "downshift-me-vehicle"),
                                                      ("downshift-fmi3", "downshift-fmi3"),
                                                      ("downshift", "downshift-standalone")])
def test_standalone_downshift_equals_the_pythonfmu_one(cosim_system_runs, standalone_fmus, system, standalone_system):
    """``system`` on the pythonfmu FMUs (the session's run of it, shared with the other tests of that
    system: tests/conftest.py) and ``standalone_system`` (the same, or systems/downshift-standalone) on
    the standalone ones."""
    structure = load_system(standalone_system, standalone_fmus)     # what the run below loads
    assert all(Path(c.source).resolve().is_relative_to(standalone_fmus.resolve()) for c in structure.components)
    theirs = cosim_system_runs(system)
    ours = run_downshift_cosim(system=standalone_system, fmu_dir=standalone_fmus)
    worst = assert_same_columns(ours, theirs)
    print(f"{standalone_system}: the largest difference of a column is {worst:.3g} of its range")


@pytest.mark.slow
def test_wetclutch_downshift_command_runs_the_standalone_fmus(standalone_fmus, tmp_path):
    out = tmp_path / "run"
    proc = forked_cli.run("wetclutch.cli", ["downshift", "--fmu-dir", str(standalone_fmus),
                                            "--output", str(out), "--no-reference", "--no-plots", "--quiet"], timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "building" not in proc.stderr                          # the standalone FMUs were fresh: none rebuilt
