"""The optimization level of the standalone FMUs' binaries ($WETCLUTCH_STANDALONE_OPT: the tests
build at -O1, build_fmu.py at -O2; tests/standalone_build.py) does not change a result: the
Vehicle (FMI 2.0 CS) and the Gearset (FMI 3.0 CS) built at -O0, -O1 and -O2 give the same outputs
to the bit over a second with inputs that vary; a level not offered is a one-line error."""
from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu.build import BuildError
from fmu.standalone.build import OPT_ENV, build_standalone

#: component -> (FMI version, input table columns {name: f(t)})
CASES = {"Vehicle": (2, {"driveshaft_torque": lambda t: 300.0 * np.sin(9.0 * t)}),
         "Gearset": (3, {"motor_torque": lambda t: 150.0 * np.sin(5.0 * t), "output_speed": lambda t: 90.0 + t,
                         "output_acceleration": lambda t: 1.0 + 0.0 * t,
                         "clutch_normal_force": lambda t: 2000.0 * t})}


@pytest.mark.parametrize("name", CASES)
def test_every_optimization_level_gives_the_same_bits(name, tmp_path, monkeypatch):
    version, columns = CASES[name]
    t = np.arange(0.0, 1.0, 1e-3)
    table = np.rec.fromarrays([t, *(f(t) for f in columns.values())], names=["time", *columns])
    results, binaries = {}, set()
    for level in ("-O0", "-O1", "-O2"):
        monkeypatch.setenv(OPT_ENV, level)
        fmu = build_standalone([name], tmp_path / level, "cs", version)[0]
        results[level] = simulate_fmu(str(fmu), stop_time=1.0, output_interval=1e-3, input=table)
        with zipfile.ZipFile(fmu) as zf:
            binaries.add(zf.read(next(n for n in zf.namelist() if n.startswith("binaries/"))))
    assert len(binaries) == 3                       # the level took effect: three different binaries
    reference = results["-O2"]
    assert len(reference) > 900 and np.ptp(reference[reference.dtype.names[1]]) > 0
    for level, result in results.items():
        assert result.dtype.names == reference.dtype.names
        for column in reference.dtype.names:
            np.testing.assert_array_equal(result[column], reference[column], err_msg=f"{level} {column}")


def test_a_level_not_offered_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setenv(OPT_ENV, "-Ofast")
    with pytest.raises(BuildError, match=r"^\$WETCLUTCH_STANDALONE_OPT='-Ofast': choose one of -O0, -O1, -O2$"):
        build_standalone(["Vehicle"], tmp_path, "cs", 2)
