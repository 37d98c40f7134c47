"""The downshift with FMI 3.0 components (issue 18 item 4): all five as FMI 3.0 FMUs, and a mixed
system (HydraulicUnit and Vehicle FMI 3.0, the others FMI 2.0) give every KPI of the FMI 2.0 run to
1e-9 relative (measured: bit-identical), and the full recorded table to the same."""
import numpy as np
import pytest

from wetclutch import systems

pytestmark = pytest.mark.slow   # two more co-simulated downshifts (about 10 s and 4 s)


@pytest.mark.parametrize("name", ["downshift-fmi3", "downshift-fmi3-mixed"])
def test_fmi3_downshift_gives_the_kpis_of_the_fmi2_run(cosim_system_runs, cosim_downshift, name):
    run = cosim_system_runs(name)
    fmi3 = set(systems.COMPONENT_NAMES if name == "downshift-fmi3" else systems.MIXED_FMI3)
    provenance = run.result.info["provenance"]["fmus"]
    assert {c for c, p in provenance.items() if p["fmi_version"] == "3.0"} == fmi3
    numeric = {k: v for k, v in cosim_downshift.kpis.items() if isinstance(v, float)}
    assert len(numeric) > 20
    for key, value in numeric.items():
        assert run.kpis[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    for col in cosim_downshift.table:
        assert np.allclose(run.table[col], cosim_downshift.table[col], rtol=1e-9, atol=1e-12), col
