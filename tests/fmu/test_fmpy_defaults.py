"""FMPy's defaults work on our FMUs (issue 24 item 4): ``fmpy.simulate_fmu(path)`` with no options
runs every FMU we build (FMI 2.0 Co-Simulation, Model Exchange, FMI 3.0 Co-Simulation, the vendor
C vehicle) from its DefaultExperiment to its stop time. FMPy takes the DefaultExperiment stepSize
as its communication step and doubles it until a run has at most 1000; the sampled
ShiftController's DefaultExperiment (fmu/sampling.py) keeps that step at its 1 ms period, which
its FMU requires (a step across a sample instant is refused)."""
import fmpy
import numpy as np
import pytest

from cosim.fmi.fmu_description import describe_fmu

KINDS = {"cs": "", "me": "me", "fmi3": "fmi3"}
NAMES = {"cs": ("ShiftController", "HydraulicUnit", "Gearset", "Vehicle", "Motor", "vehicle_kmh"),
         "me": ("Gearset", "Vehicle", "Motor"),
         "fmi3": ("ShiftController", "HydraulicUnit", "Gearset", "Vehicle", "Motor")}
CASES = [(kind, name) for kind, names in NAMES.items() for name in names]


def _path(built_fmus, kind, name):
    return built_fmus["Gearset"].parent / KINDS[kind] / f"{name}.fmu"


@pytest.mark.parametrize("kind,name", CASES, ids=[f"{k}-{n}" for k, n in CASES])
def test_fmpy_simulates_with_its_defaults(built_fmus, kind, name):
    path = _path(built_fmus, kind, name)
    d = describe_fmu(path)
    assert d.default_step is not None and d.default_stop is not None       # what a host needs to choose
    result = fmpy.simulate_fmu(str(path))
    assert result["time"][0] == d.default_start and result["time"][-1] == pytest.approx(d.default_stop)
    outputs = [v.name for v in d.outputs if v.kind == "Real"]
    assert outputs and all(np.isfinite(result[n]).all() for n in outputs)
    for period in d.sample_periods:         # FMPy's step, the spacing of its rows, divides the period
        h = float(np.diff(np.asarray(result["time"], dtype=float)).max())
        assert period / h == pytest.approx(round(period / h)) and h <= period * (1 + 1e-9)


def test_the_sampled_controller_steps_at_its_period_in_fmpy(built_fmus):
    """The controller's DefaultExperiment: its period, 1000 of them (FMPy keeps the step), and the
    FMI 2.0 and 3.0 twins give the same trajectory under FMPy's defaults."""
    runs = []
    for kind in ("cs", "fmi3"):
        path = _path(built_fmus, kind, "ShiftController")
        d = describe_fmu(path)
        assert d.default_step == d.sample_periods[0] == 1e-3 and d.default_stop / d.default_step <= 1000
        runs.append(fmpy.simulate_fmu(str(path)))
    assert len(runs[0]) == len(runs[1]) == 1001
    np.testing.assert_array_equal(runs[0]["duty_cycle"], runs[1]["duty_cycle"])
