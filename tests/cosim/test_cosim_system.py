"""SSP read/write and the connection checks before a run (issue 4, items 1 and 5)."""
import zipfile
from pathlib import Path

import pytest

from cfmu_build import chain_system, vehicle_system

from cosim import SystemStructureError, check_system, read_ssp
from cosim.ssp.ssp_names import NS
from cosim.ssp.system_model import SystemStructure

SSD_HEADER = ('<?xml version="1.0" encoding="UTF-8"?>\n'
              '<ssd:SystemStructureDescription version="1.0" name="handmade" '
              'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
              'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
              'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
              'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">\n')


def handmade(tmp_path: Path, fmus, system_binding: bool = True) -> Path:
    """An SSD written by hand as another tool would: .ssv file, inline set, system binding, annotations."""
    d = tmp_path / "handmade"
    (d / "resources").mkdir(parents=True)
    for n in ("integrator", "gain"):
        (d / "resources" / f"{n}.fmu").write_bytes(Path(fmus[n]).read_bytes())
    (d / "params.ssv").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssv:ParameterSet version="1.0" name="gains" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">'
        '<ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="4"/></ssv:Parameter></ssv:Parameters>'
        '</ssv:ParameterSet>\n')
    text = SSD_HEADER + """
  <ssd:System name="handmade">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="sys">
            <ssv:Parameters>
              <ssv:Parameter name="A.u"><ssv:Real value="2"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="A" source="resources/integrator.fmu">
        <ssd:Connectors>
          <ssd:Connector name="x" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="p">
                <ssv:Parameters>
                  <ssv:Parameter name="x0"><ssv:Real value="0.5"/></ssv:Parameter>
                  <ssv:Parameter name="fault_mode"><ssv:Integer value="0"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="G" source="resources/gain.fmu" type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="params.ssv"/>
        </ssd:ParameterBindings>
        <ssd:Annotations>
          <ssc:Annotation type="com.opensimulationplatform"><osp:StepSizeHint value="0.004"/></ssc:Annotation>
        </ssd:Annotations>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="A" startConnector="x" endElement="G" endConnector="u">
        <ssc:LinearTransformation factor="10" offset="1"/>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.1">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.002"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
    if not system_binding:
        a = text.index("    <ssd:ParameterBindings>\n      <ssd:ParameterBinding>\n        <ssd:ParameterValues>\n"
                       "          <ssv:ParameterSet version=\"1.0\" name=\"sys\">")
        b = text.index("    <ssd:Elements>")
        text = text[:a] + text[b:]
    (d / "SystemStructure.ssd").write_text(text)
    return d


def test_read_handmade_ssd(c_fmus, tmp_path):
    d = handmade(tmp_path, c_fmus)
    s = read_ssp(d, validate=True)
    # valid against FMPy's SSP 1.0 schema; the system-level binding is SSP but libcosim ignores it
    assert s.warnings == ["system-level parameter binding (system 'handmade', inline ParameterSet 'sys'): "
                          "libcosim ignores parameter bindings on the system; put them on the components"]
    assert [c.name for c in s.components] == ["A", "G"]
    a, g = s.components
    assert a.path == (d / "resources" / "integrator.fmu").resolve()
    assert a.parameters["x0"].value == "0.5" and a.parameters["fault_mode"].type == "Integer"
    assert a.parameters["u"].value == "2"           # from the system-level binding "A.u"
    assert g.parameters["k"].value == "4" and g.step_size_hint == 0.004
    assert g.connector("u").kind == "input"
    (con,) = s.connections
    assert (con.factor, con.offset) == (10.0, 1.0)
    assert (s.start_time, s.stop_time, s.base_step) == (0.0, 0.1, 0.002)
    rep = check_system(s)
    assert rep.ok, rep.errors
    assert rep.step_multiples == {"A": 1, "G": 2}
    (link,) = rep.links
    assert (link.factor, link.offset, link.origin) == (10.0, 1.0, "ssp")
    # also as an .ssd file and as a .ssp archive
    assert len(read_ssp(d / "SystemStructure.ssd").components) == 2
    ssp = tmp_path / "handmade.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        for f in d.rglob("*"):
            zf.write(f, f.relative_to(d).as_posix())
    s2 = read_ssp(ssp)
    assert s2.components[1].parameters["k"].value == "4"
    assert s2.components[0].path.is_file()


def test_write_and_read_back(c_fmus, tmp_path):
    s = chain_system(c_fmus)
    s.set_parameter("A.fault_mode", 0)
    s.set_parameter("B.u", 0.25)
    path = s.write_ssd(tmp_path / "out" / "sub")
    assert path.name == "SystemStructure.ssd"
    text = path.read_text()
    assert 'baseStepSize="0.001"' in text and "osp:StepSizeHint" in text
    assert "ssc:LinearTransformation" in text and 'source="../../' in text   # relative to the new folder
    s2 = read_ssp(path.parent, validate=True)
    assert s2.warnings == []
    assert [c.name for c in s2.components] == ["A", "G", "B", "H"]
    assert s2.component("G").step_size_hint == 2e-3
    assert s2.component("A").parameters["fault_mode"].type == "Integer"
    assert [str(c) for c in s2.connections] == [str(c) for c in s.connections]
    assert all(c.path == c0.path for c, c0 in zip(s2.components, s.components))
    # connectors are declared with the FMU's type and unit
    assert s2.component("A").connector("x").unit == "m"
    # a .ssp archive holds the FMUs
    ssp = s.write_ssp(tmp_path / "chain.ssp")
    with zipfile.ZipFile(ssp) as zf:
        names = zf.namelist()
    assert "SystemStructure.ssd" in names and "resources/integrator.fmu" in names
    s3 = read_ssp(ssp)
    assert s3.component("B").path.name == "integrator.fmu" and s3.component("B").path.is_file()
    assert check_system(s3).ok


def test_unsafe_archive_is_refused(tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_HEADER + "</ssd:SystemStructureDescription>")
        zf.writestr("../escape.txt", "x")
    with pytest.raises(SystemStructureError, match="leaves the extraction folder"):
        read_ssp(bad)


def test_missing_fmu_file(c_fmus, tmp_path):
    s = chain_system(c_fmus)
    s.component("B").source = str(tmp_path / "nowhere" / "b.fmu")
    rep = check_system(s)
    assert not rep.ok
    (e,) = rep.errors
    assert e.component == "B" and "FMU file not found" in e.message and "nowhere" in e.message
    with pytest.raises(SystemStructureError, match="component 'B'"):
        rep.raise_if_errors()


def _errors(s):
    rep = check_system(s)
    return rep, [str(e) for e in rep.errors]


def test_bad_endpoints(c_fmus):
    s = chain_system(c_fmus)
    s.connect("A.xx", "H.u")                  # no such variable
    s.connect("Z.x", "G.u")                   # no such component
    rep, errs = _errors(s)
    assert any("component 'A' has no variable 'xx'" in e and "did you mean 'x'" in e for e in errs)
    assert any("no component named 'Z'" in e for e in errs)
    assert {(e.component, e.variable) for e in rep.errors} >= {("A", "xx"), ("Z", "x")}


def test_causality_and_types(c_fmus):
    s = chain_system(c_fmus)
    s.connect("G.u", "H.u")                   # input to input
    s.connect("A.step_count", "B.x0")        # output to a parameter
    rep, errs = _errors(s)
    assert any("must connect an output to an input" in e and "G.u is input" in e for e in errs)
    assert any("B.x0 is parameter" in e for e in errs)
    s = chain_system(c_fmus)
    s.add_component("C", c_fmus["gain"])
    s.connect("A.step_count", "C.u")          # Integer output to Real input
    rep, errs = _errors(s)
    assert errs == ["connection A.step_count -> C.u: type mismatch: A.step_count is Integer, C.u is Real"]
    assert (rep.errors[0].component, rep.errors[0].variable) == ("C", "u")


def test_reversed_connection_is_taken_in_data_flow_direction(c_fmus):
    s = chain_system(c_fmus)
    s.connections[0] = type(s.connections[0])("G", "u", "A", "x")
    rep = check_system(s)
    assert rep.ok
    assert rep.links[0].name == "A.x -> G.u"
    assert any("runs from an input to an output" in str(w) for w in rep.warnings)


def test_input_connected_twice(c_fmus):
    s = chain_system(c_fmus)
    s.connect("B.x", "G.u")
    _, errs = _errors(s)
    assert errs == ["input G.u is connected twice (from A.x and B.x)"]


def test_units_convertible_incompatible_and_never_both(c_fmus):
    s = vehicle_system(c_fmus)
    rep = check_system(s)
    assert rep.ok
    conv = {link.name: (link.factor, link.offset, link.origin) for link in rep.links}
    assert conv["Vehicle.driveshaft_speed -> Cruise.shaft_speed"] == pytest.approx((0.10471975511965977, 0.0, "units"))
    assert conv["Vehicle.vehicle_speed -> Cruise.vehicle_speed"][:2] == pytest.approx((1 / 3.6, 0.0))
    assert conv["Cruise.torque -> Vehicle.driveshaft_torque"] == (1.0, 0.0, None)
    assert any("converting Vehicle.driveshaft_speed [rpm] -> Cruise.shaft_speed [rad/s]" in str(n) for n in rep.notes)
    assert [s_.xml for s_ in rep.suggestions] == [
        '<ssc:LinearTransformation factor="0.10471975511965977" offset="0.0"/>',
        '<ssc:LinearTransformation factor="0.2777777777777778" offset="0.0"/>']
    # with the transformation in the file it is applied as given, and the units are not converted too
    fixed = rep.fixed_system()
    fixed.connections[0].factor = 0.1
    rep2 = check_system(fixed)
    assert rep2.suggestions == []
    l0 = rep2.links[0]
    assert (l0.factor, l0.offset, l0.origin) == (0.1, 0.0, "ssp")
    assert any("applied as given" in str(n) for n in rep2.notes)
    # a speed into a length: refused, naming both ends
    s.add_component("I", c_fmus["oscillator"])
    s.connect("Vehicle.driveshaft_speed", "I.x_in")
    _, errs = _errors(s)
    assert len(errs) == 1
    assert "Vehicle.driveshaft_speed [rpm] -> I.x_in [m]: incompatible units" in errs[0]
    assert "different dimensions" in errs[0]


def test_parameter_bindings_checked(c_fmus):
    s = chain_system(c_fmus)
    s.set_parameter("G.kk", 1.0)
    s.set_parameter("A.x", 1.0)               # an output, initial calculated: not settable
    s.set_parameter("A.fault_mode", 1.5)      # not an integer
    rep, errs = _errors(s)
    assert any("names variable 'kk' which its FMU gain.fmu does not have (did you mean 'k'?)" in e for e in errs)
    assert any("variable 'x'" in e and "cannot be set" in e for e in errs)
    assert any("'fault_mode'" in e and "not an integer" in e for e in errs)
    assert {e.component for e in rep.errors} == {"G", "A"}
    rep = check_system(chain_system(c_fmus), overrides={"G.k": "2.5", "A.fault_mode": "3", "Q.k": "1"})
    assert [str(e) for e in rep.errors] == ["parameter Q.k: no component named 'Q'"]
    values = {(c, v.name): val for c, lst in rep.parameters.items() for v, val in lst}
    assert values[("G", "k")] == 2.5 and values[("A", "fault_mode")] == 3


def test_parameter_unit_converted(c_fmus):
    s = vehicle_system(c_fmus)
    from cosim.ssp.system_model import ParameterValue
    s.component("Vehicle").parameters["initial_vehicle_speed"] = ParameterValue("36", "Real", "km/h")
    rep = check_system(s)
    assert rep.ok
    values = {v.name: val for v, val in rep.parameters["Vehicle"]}
    assert values["initial_vehicle_speed"] == pytest.approx(10.0)


def test_step_size_hints_floor_like_libcosim(c_fmus):
    s = chain_system(c_fmus)
    s.component("G").step_size_hint = 2.9e-3
    rep = check_system(s)
    assert rep.step_multiples["G"] == 2
    assert any("not a multiple of the base step" in str(w) for w in rep.warnings)


def test_python_assembly_errors(c_fmus):
    s = SystemStructure()
    s.add_component("A", c_fmus["gain"])
    with pytest.raises(SystemStructureError, match="exists already"):
        s.add_component("A", c_fmus["gain"])
    with pytest.raises(SystemStructureError, match="COMPONENT.VARIABLE"):
        s.connect("A", "B.u")
    assert set(NS) >= {"ssd", "ssc", "ssv", "osp"}


def test_a_step_multiple_beyond_the_integer_range_is_an_error_naming_the_component(c_fmus):
    from cosim.ssp.system_check import step_multiple
    assert step_multiple(1e-3, 1e-4) == 10
    with pytest.raises(ValueError, match="more than"):
        step_multiple(1.0, 5e-324)
    s = SystemStructure(name="tiny", start_time=0.0, stop_time=1.0, base_step=5e-324)
    s.add_component("Slow", c_fmus["gain"], step_size_hint=1e-3)
    rep = check_system(s)
    assert any("component 'Slow'" in str(e) and "base steps" in str(e) for e in rep.errors)


# ---- a lone FMU as the system (issue 14 item 2) -----------------------------------------------------------

@pytest.mark.parametrize("file_name,component", [("probe.fmu", "probe"), ("My.Probe.FMU", "My_Probe")])
def test_a_lone_fmu_is_a_one_component_system(c_fmus, tmp_path, file_name, component):
    fmu = tmp_path / file_name
    fmu.write_bytes(c_fmus["tolerance_probe"].read_bytes())
    s = read_ssp(fmu, validate=True)
    assert [c.name for c in s.components] == [component]
    c = s.components[0]
    assert c.source == str(fmu.resolve()) and c.path == fmu.resolve()
    assert (s.name, s.connections, s.start_time, s.stop_time, s.base_step) == (component, [], None, None, None)
    assert s.source_file == fmu.resolve() and s.warnings == []
    assert check_system(s).ok


def test_a_lone_fmu_that_is_no_fmu(tmp_path):
    fmu = tmp_path / "fake.fmu"
    fmu.write_text("not a zip")
    rep = check_system(read_ssp(fmu))
    assert [str(e) for e in rep.errors] == [f"component 'fake': {fmu}: not an FMU: not a zip archive (or a "
                                            f"truncated or corrupt one)"]


# ---- the per-component solver tolerance (issue 14 item 5, wc:Solver) ---------------------------------------

def test_tolerance_annotation_written_and_read_back(c_fmus, tmp_path):
    from lxml import etree
    s = chain_system(c_fmus)
    s.component("G").tolerance = 1e-6
    s.component("B").tolerance = 2.5e-9
    s.component("B").isolate = True
    path = s.write_ssd(tmp_path / "tol")
    root = etree.parse(str(path)).getroot()
    solvers = root.findall(".//ssd:Component/ssd:Annotations/ssc:Annotation[@type='org.wetclutch.cosim']/wc:Solver", NS)
    assert [(el.getparent().getparent().getparent().get("name"), el.get("tolerance")) for el in solvers] == \
        [("G", "1e-06"), ("B", "2.5e-09")]
    back = read_ssp(path.parent, validate=True)
    assert back.warnings == []                                     # valid against the SSP schema
    assert [(c.name, c.tolerance, c.isolate) for c in back.components] == \
        [("A", None, None), ("G", 1e-6, None), ("B", 2.5e-9, True), ("H", None, None)]
