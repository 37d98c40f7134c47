"""Choosing the FMI interface of a component (cosim.fmi.interface_choice): an FMU with both
interfaces runs as Co-Simulation by default; SSP's ``implementation`` attribute and
``cosim run --interface`` choose; ``cosim info`` shows both interfaces."""
from __future__ import annotations

import json
import zipfile

import pytest

import cfmu_me_build
from cfmu_me_build import close, harmonic_exact
from cosim.cli import main
from cosim.errors import SlaveError, SystemStructureError
from cosim.execution import Execution
from cosim.fmi.fmu_description import describe_fmu
from cosim.fmi.slave import FMUSlave
from cosim.ssp.ssp_read import read_ssp
from cosim.ssp.system_model import SystemStructure

c_me_fmus = cfmu_me_build.c_me_fmus     # the session fixture


@pytest.fixture
def both(c_me_fmus, tmp_path):
    """The harmonic ME FMU with a CoSimulation element added to its modelDescription (its binary
    has no Co-Simulation functions, so running it as Co-Simulation fails when FMPy loads the library)."""
    src = c_me_fmus["harmonic"]
    dst = tmp_path / "both.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<ModelExchange", b'<CoSimulation modelIdentifier="harmonic"/>\n  <ModelExchange')
            zout.writestr(item, data)
    return dst


def system_of(fmu, implementation=None, stop=1.0):
    s = SystemStructure(name="one", start_time=0.0, stop_time=stop, base_step=0.01)
    s.add_component("M", fmu).implementation = implementation
    return s


def test_description_has_both_interfaces_and_defaults_to_co_simulation(both):
    d = describe_fmu(both)
    assert d.interface == "CoSimulation" and list(d.interfaces) == ["CoSimulation", "ModelExchange"]
    me = d.for_interface("ModelExchange")
    assert me.interface == "ModelExchange" and me.can_get_set_state and me.can_handle_variable_step
    assert not d.can_get_set_state         # the CoSimulation element added declares nothing
    with pytest.raises(SlaveError, match="has no CoSimulation interface"):
        describe_fmu(cfmu_me_build.build_fmu("staircase", both.parent)).for_interface("CoSimulation")


def test_both_runs_as_co_simulation_by_default_and_as_me_when_asked(both):
    with pytest.raises(SlaveError, match="component 'M': cannot load FMU .*undefined symbol: fmi2CancelStep"):
        Execution(system_of(both)).run()
    with pytest.raises(SlaveError, match="component 'M': cannot load FMU .*undefined symbol: fmi2CancelStep"):
        Execution(system_of(both, "any")).run()
    ex = Execution(system_of(both, "ModelExchange"), tolerance=1e-8, record=["M.x"])
    result = ex.run()
    assert isinstance(ex.slaves[0], FMUSlave) and ex.slaves[0].capabilities.interface == "ModelExchange" and ex.slave_factory.interfaces == {"M": "ModelExchange"}
    assert close(result["M.x"], harmonic_exact(result.time)[0], rel=1e-5)


def test_implementation_asked_for_that_the_fmu_lacks_is_refused(c_me_fmus):
    with pytest.raises(SlaveError, match="component 'M': implementation CoSimulation is asked for, but the FMU "
                                         ".*harmonic.fmu has only ModelExchange"):
        Execution(system_of(c_me_fmus["harmonic"], "CoSimulation")).run()


def test_ssp_implementation_attribute_round_trip_and_check(both, tmp_path):
    s = system_of(both, "ModelExchange")
    s.write_ssd(tmp_path / "SystemStructure.ssd")
    text = (tmp_path / "SystemStructure.ssd").read_text()
    assert 'implementation="ModelExchange"' in text
    back = read_ssp(tmp_path / "SystemStructure.ssd")
    assert back.components[0].implementation == "ModelExchange"
    (tmp_path / "SystemStructure.ssd").write_text(text.replace('"ModelExchange"', '"ME"'))
    with pytest.raises(SystemStructureError, match="component 'M': implementation 'ME' is not one of "
                                                   "ModelExchange, CoSimulation, any"):
        read_ssp(tmp_path / "SystemStructure.ssd")


def test_cli_interface_option(both, tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(both), "--interface", "both=me", "--step-size", "0.01", "--stop-time", "1",
                 "--tolerance", "1e-8", "--output", str(out), "--quiet", "--no-progress"]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "completed" and meta["engine"] == "native"     # its step through Python
    assert meta["model_exchange"]["both"]["interface"] == "ModelExchange"
    assert main(["run", str(both), "--interface", "cs", "--step-size", "0.01", "--stop-time", "1",
                 "--output", str(tmp_path / "cs"), "--quiet", "--no-progress"]) == 1
    assert main(["run", str(both), "--interface", "nobody=me", "--step-size", "0.01",
                 "--output", str(tmp_path / "x"), "--quiet", "--no-progress"]) == 1


def test_cosim_info_shows_both_interfaces(both, capsys):
    assert main(["info", str(both)]) == 0
    text = capsys.readouterr().out
    assert "(FMI 2.0 Co-Simulation and Model Exchange; runs as Co-Simulation by default)" in text
    assert "  Co-Simulation: model identifier harmonic; capabilities: none" in text
    assert "  Model Exchange: model identifier harmonic; capabilities: get/set state;" in text
    assert "2 continuous states (x, v), 0 event indicators; needs fmi2CompletedIntegratorStep" in text
    assert main(["info", str(both), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert list(info["interfaces"]) == ["CoSimulation", "ModelExchange"]
    assert info["interfaces"]["ModelExchange"]["states"] == ["x", "v"]
