"""FMI 3.0 Co-Simulation FMUs in the master (issue 18, import): the C FMI 3.0 test FMUs of
tests/cfmus3/ run by the master equal FMPy's FMI 3.0 simulation of the same FMU at the same step
(to 1e-12), String and Binary go through by value, a chain of them and a mixed FMI 2.0 / 3.0 system
give the hand-computed results, and the type rules of cosim.ssp.type_rules hold (narrowing warned and
range-checked, different kinds and clocks refused)."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

import cfmu3_build
import cosim
from cosim.errors import CosimError
from cosim.fmi.fmu_description import describe_fmu
from cosim.fmi.interface_choice import local_slave
from cosim.ssp.system_model import SystemStructure
from cosim.ssp.system_check import check_system

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus     # the session fixture

NUMERIC = ["float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "boolean",
           "enumeration"]


def _ours(fmu, step, stop, parameters=None, record=("*",)):
    return cosim.run(str(fmu), step_size=step, stop_time=stop, parameters=parameters or {}, record=list(record))


def _fmpy_after_events(r, names):
    """FMPy's rows with event mode: the last row of each time (after the event's handling)."""
    t = r["time"]
    keep = np.append(t[1:] != t[:-1], True)
    return t[keep], {n: r[n][keep] for n in names}


def test_gain_equals_fmpy(c_fmi3_fmus):
    fmu = c_fmi3_fmus["gain3"]
    ref = simulate_fmu(str(fmu), output_interval=0.125, stop_time=1.0, start_values={"k": 3.0, "u": 1.5})
    ours = _ours(fmu, 0.125, 1.0, {"gain3.k": 3.0, "gain3.u": 1.5})
    assert np.array_equal(ours.time, ref["time"])
    assert np.allclose(ours["gain3.y"], ref["y"], rtol=1e-12, atol=0) and ours["gain3.y"][-1] == 4.5


def test_arrays_equal_fmpy_element_by_element(c_fmi3_fmus):
    fmu = c_fmi3_fmus["arrays3"]
    ref = simulate_fmu(str(fmu), output_interval=0.25, stop_time=1.0, start_values={"scale": 0.5})
    ours = _ours(fmu, 0.25, 1.0, {"arrays3.scale": 0.5})
    assert np.array_equal(ours.time, ref["time"])
    for i in range(3):
        assert np.allclose(ours[f"arrays3.y[{i + 1}]"], ref["y"][:, i], rtol=1e-12, atol=0)
        for row in range(2):
            assert np.allclose(ours[f"arrays3.table[{row + 1},{i + 1}]"], ref["table"][:, row, i], rtol=1e-12, atol=0)
    assert np.allclose(ours["arrays3.sum"], ref["sum"], rtol=1e-12, atol=0) and ours["arrays3.sum"][-1] == 3.0


def test_one_array_element_set_keeps_the_others(c_fmi3_fmus):
    ours = _ours(c_fmi3_fmus["arrays3"], 0.5, 1.0, {"arrays3.u[2]": 7})
    assert [ours[f"arrays3.y[{i}]"][-1] for i in (1, 2, 3)] == [2.0, 14.0, 6.0]     # scale 2, u = 1 7 3


def test_every_numeric_type_equals_fmpy(c_fmi3_fmus):
    fmu = c_fmi3_fmus["types3"]
    starts = {"u_float32": 0.1, "u_int8": 127, "u_uint32": 7, "u_int64": 2 ** 53 - 1, "u_boolean": False,
              "u_enumeration": 1}
    ref = simulate_fmu(str(fmu), output_interval=0.5, stop_time=1.0, start_values=starts)
    ours = _ours(fmu, 0.5, 1.0, {f"types3.{k}": v for k, v in starts.items()})
    for t in NUMERIC:
        a, b = ours[f"types3.y_{t}"], np.asarray(ref[f"y_{t}"], dtype=float)
        assert np.allclose(a, b, rtol=1e-12, atol=0), t
    assert ours["types3.y_float32"][-1] == float(np.float32(0.1))          # rounded to float32, as FMPy


def test_string_and_binary_by_value(c_fmi3_fmus):
    d = describe_fmu(c_fmi3_fmus["types3"])
    s = local_slave("T", d.path, d)
    try:
        s.instantiate()
        s.setup_experiment(0.0, 1.0)
        s.set_values("String", [d.variables["u_string"].vr], ["ä ö, Ünïcode"])
        s.set_values("Binary", [d.variables["u_binary"].vr], ["00ff00"])      # hex text, as --param gives it
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        assert s.do_step(0.0, 0.5)
        assert s.get_values("String", [d.variables["y_string"].vr]) == ["ä ö, Ünïcode"]
        assert s.get_values("Binary", [d.variables["y_binary"].vr]) == [b"\x00\xff\x00"]
        s.set_values("Binary", [d.variables["u_binary"].vr], [b""])
        assert s.do_step(0.5, 0.5)
        assert s.get_values("Binary", [d.variables["y_binary"].vr]) == [b""]
        s.terminate()
    finally:
        s.free()


def test_events_equal_fmpy_after_each_event(c_fmi3_fmus):
    fmu = c_fmi3_fmus["events3"]
    ref = simulate_fmu(str(fmu), output_interval=0.125, stop_time=2.0, start_values={"u": 0.75}, use_event_mode=True)
    t, cols = _fmpy_after_events(ref, ["x", "level"])
    ours = _ours(fmu, 0.125, 2.0, {"events3.u": 0.75})
    assert np.array_equal(ours.time, t)
    assert np.allclose(ours["events3.x"], cols["x"], rtol=1e-12, atol=1e-15)
    assert np.array_equal(ours["events3.level"], cols["level"]) and ours["events3.level"][-1] == 3


def test_an_fmi3_co_simulation_fmus_events_are_filed_under_co_simulation(c_fmi3_fmus):
    """run.json files the events an FMI 3.0 Co-Simulation FMU in event mode asked for under
    ``co_simulation`` (it is no Model Exchange component): one per step of its level, at the end
    of that step, each ended by one fmi3UpdateDiscreteStates call."""
    ours = _ours(c_fmi3_fmus["events3"], 0.125, 2.0, {"events3.u": 0.75})
    level = np.asarray(ours["events3.level"])
    fired = np.asarray(ours.time)[1:][np.diff(level) > 0]
    assert len(fired) == 3
    assert ours.info["model_exchange"] == {}
    events = ours.info["co_simulation"]["events3"]
    assert events["interface"] == "CoSimulation"
    assert [e["time"] for e in events["events"]] == pytest.approx(fired.tolist(), abs=1e-12)
    assert {(e["kind"], e["iterations"]) for e in events["events"]} == {("event handling", 1)}


def _chain(fmus, k=3.0):
    """G (gain3, FMI 3.0: y = k u) -> A (arrays3, FMI 3.0: u[2] <- G.y, sum = 2 (1 + G.y + 3)) -> H (gain3: u <- A.sum)."""
    s = SystemStructure(name="chain3", start_time=0.0, stop_time=0.5, base_step=0.1)
    s.add_component("G", fmus["gain3"], parameters={"k": k, "u": 1.0})
    s.add_component("A", fmus["arrays3"])
    s.add_component("H", fmus["gain3"], parameters={"k": 0.5})
    s.connect("G.y", "A.u[2]")
    s.connect("A.sum", "H.u")
    return s


def test_a_chain_of_fmi3_fmus_gives_the_hand_computed_result(c_fmi3_fmus):
    r = cosim.run(_chain(c_fmi3_fmus), record=["G.y", "A.sum", "H.y", "A.table[1,2]"])
    # initialization propagates through the chain: G.y = 3, A.sum = 2 (1 + 3 + 3) = 14, H.y = 7
    assert r["G.y"].tolist() == [3.0] * 6 and r["A.sum"].tolist() == [14.0] * 6
    assert r["H.y"].tolist() == [7.0] * 6 and r["A.table[1,2]"].tolist() == [3.0] * 6


def test_fmi2_and_fmi3_components_mix(c_fmi3_fmus, c_fmus):
    s = SystemStructure(name="mixed", start_time=0.0, stop_time=0.3, base_step=0.1)
    s.add_component("G3", c_fmi3_fmus["gain3"], parameters={"k": 2.0, "u": 1.25})
    s.add_component("G2", c_fmus["gain"], parameters={"k": 4.0})          # FMI 2.0 C gain
    s.add_component("A", c_fmi3_fmus["arrays3"])
    s.connect("G3.y", "G2.u")
    s.connect("G2.y", "A.u[3]")
    r = cosim.run(s, record=["G2.y", "A.y[3]", "A.sum"])
    assert r["G2.y"][-1] == 10.0 and r["A.y[3]"][-1] == 20.0 and r["A.sum"][-1] == 2 * (1 + 2 + 10)


def _types_pair(fmus, src, dst):
    s = SystemStructure(name="pair", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("A", fmus["types3"])
    s.add_component("B", fmus["types3"])
    s.connect(f"A.y_{src}", f"B.u_{dst}")
    return s


def test_every_kind_passes_between_fmi3_fmus(c_fmi3_fmus):
    s = SystemStructure(name="all", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("A", c_fmi3_fmus["types3"], parameters={"u_uint64": 2 ** 64 - 2, "u_int64": -2 ** 63 + 1})
    s.add_component("B", c_fmi3_fmus["types3"])
    for t in NUMERIC:
        s.connect(f"A.y_{t}", f"B.u_{t}")
    r = cosim.run(s, record=[f"B.y_{t}" for t in NUMERIC], output_dir=None)
    run_b = _ours(c_fmi3_fmus["types3"], 0.5, 1.0)
    for t in NUMERIC:
        if t not in ("uint64", "int64"):
            assert np.array_equal(r[f"B.y_{t}"], run_b[f"types3.y_{t}"]), t
    assert check_system(s).errors == []


def test_narrowing_is_warned_and_range_checked(c_fmi3_fmus):
    s = _types_pair(c_fmi3_fmus, "int16", "int8")          # A.y_int16 = -32768 does not fit Int8
    rep = check_system(s)
    assert any("Int16 into Int8" in p.message for p in rep.warnings)
    with pytest.raises(CosimError, match=r"input 'u_int8' \(Int8\) cannot take the value -32768"):
        cosim.run(s)
    assert any("rounded to Float32" in p.message for p in check_system(_types_pair(c_fmi3_fmus, "float64",
                                                                                   "float32")).warnings)


@pytest.mark.parametrize("src, dst", [("uint64", "int32"), ("int64", "float64"), ("string", "string"),
                                      ("binary", "binary"), ("uint32", "int32")])
def test_different_kinds_and_strings_are_refused(c_fmi3_fmus, src, dst):
    errors = check_system(_types_pair(c_fmi3_fmus, src, dst)).errors
    assert len(errors) == 1 and f"B.u_{dst}" in errors[0].message or "not supported" in errors[0].message


def test_a_structural_parameter_that_sizes_arrays_cannot_change(c_fmi3_fmus):
    s = SystemStructure(name="resize", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("A", c_fmi3_fmus["arrays3"], parameters={"n": 4})
    (e,) = check_system(s).errors
    assert "structural parameter 'n'" in e.message and "table, u, y" in e.message


def test_out_of_range_parameter_is_one_line(c_fmi3_fmus):
    s = SystemStructure(name="range", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("A", c_fmi3_fmus["types3"], parameters={"u_uint8": 256, "u_binary": "xyz"})
    msgs = sorted(p.message for p in check_system(s).errors)
    assert len(msgs) == 2 and "256 is out of the range [0, 255] of UInt8" in msgs[1]
    assert "'xyz' is not hexadecimal binary data" in msgs[0]


@pytest.fixture
def clocked(c_fmi3_fmus, tmp_path):
    """gain3 with a time-based input Clock added to its modelDescription (the binary is unchanged)."""
    import zipfile
    out = tmp_path / "clocked3.fmu"
    with zipfile.ZipFile(c_fmi3_fmus["gain3"]) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"</ModelVariables>", b'  <Clock name="tick" valueReference="99" '
                                    b'causality="input" variability="discrete" intervalVariability="constant" '
                                    b'intervalDecimal="0.1"/>\n  </ModelVariables>')
            zout.writestr(item, data)
    return out


def test_a_clocked_fmu_is_refused_naming_its_clock(clocked, capsys):
    from cosim.cli import main
    s = SystemStructure(name="clocked", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("C", clocked)
    (e,) = check_system(s).errors
    assert "component 'C'" in e.message and "has clocks (tick)" in e.message and "not supported" in e.message
    assert main(["run", str(clocked), "--output", str(clocked.parent / "out")]) == 1     # an invalid system
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has clocks (tick)" in err[0]
    assert main(["info", str(clocked)]) == 0
    assert "clocks: tick" in capsys.readouterr().out


def test_info_shows_arrays_and_structural_parameters(c_fmi3_fmus, capsys):
    import json
    from cosim.cli import main
    assert main(["info", str(c_fmi3_fmus["arrays3"]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["arrays"]["table"] == {"shape": [2, 3], "sized_by": ["n"]}
    assert out["structural_parameters"] == {"n": "3"} and out["clocks"] == []
    assert [v["name"] for v in out["variables"] if v["causality"] == "input"] == ["u[1]", "u[2]", "u[3]"]


def test_ssp_file_with_fmi3_elements_round_trips(c_fmi3_fmus, c_fmus, tmp_path):
    """SSP 1.0 mapping: per-element connectors in FMI 3.0's structured names, ssc:Real for Float64,
    ssc:Integer for the integers; the file passes the SSP schema and runs as the structure does."""
    from cosim.ssp.ssp_read import read_ssp
    s = _chain(c_fmi3_fmus)
    s.add_component("B", c_fmi3_fmus["types3"])
    s.connect("A.y[1]", "B.u_float32")
    s.add_component("B2", c_fmi3_fmus["types3"])
    s.connect("B.y_uint64", "B2.u_uint64")
    ssd = s.write_ssd(tmp_path / "chain3")
    folder = ssd.parent
    text = ssd.read_text()
    assert '<ssd:Connector name="u[2]" kind="input">' in text and "<ssc:Float64" not in text
    assert '<ssd:Connector name="u_uint64" kind="input">\n            <ssc:Integer/>' in text
    back = read_ssp(folder, validate=True)
    a, b = cosim.run(back, record=["H.y", "B.y_float32"]), cosim.run(s, record=["H.y", "B.y_float32"])
    assert np.array_equal(a["H.y"], b["H.y"]) and a["B.y_float32"][-1] == 2.0
    assert any("Float64 into Float32" in p.message for p in check_system(back).warnings)


def _with_units(src, out, unit, relative):
    """gain3 with its u and y in ``unit`` (K or degC, defined in UnitDefinitions), relativeQuantity."""
    import zipfile
    units = (b'<UnitDefinitions><Unit name="K"><BaseUnit K="1"/></Unit>'
             b'<Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit></UnitDefinitions>')
    rel = b' relativeQuantity="true"' if relative else b""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                a, b = data.index(b"<UnitDefinitions>"), data.index(b"</UnitDefinitions>") + len(b"</UnitDefinitions>")
                data = (data[:a] + units + data[b:]).replace(b' displayUnit="mm"', b"")
                data = data.replace(b'unit="m"', b'unit="' + unit + b'"' + rel)
            zout.writestr(item, data)
    return out


@pytest.mark.parametrize("relative, offset", [(False, -273.15), (True, 0.0)])
def test_relative_quantities_convert_without_offset(c_fmi3_fmus, tmp_path, relative, offset):
    k = _with_units(c_fmi3_fmus["gain3"], tmp_path / "k.fmu", b"K", relative)
    c = _with_units(c_fmi3_fmus["gain3"], tmp_path / "c.fmu", b"degC", relative)
    s = SystemStructure(name="temperatures", start_time=0.0, stop_time=0.2, base_step=0.1)
    s.add_component("A", k, parameters={"k": 1.0, "u": 300.0})
    s.add_component("B", c, parameters={"k": 1.0})
    s.connect("A.y", "B.u")
    rep = check_system(s)
    assert rep.errors == [] and describe_fmu(k).variables["y"].relative_quantity is relative
    (link,) = rep.links
    assert (link.factor, link.offset) == ((1.0, offset) if not relative else (1.0, 0.0))
    r = cosim.run(s, record=["B.y"])
    assert r["B.y"][-1] == pytest.approx(300.0 + offset, abs=1e-12)


def _with_events(fmus):
    s = _chain(fmus)
    s.stop_time = 2.0
    s.add_component("E", fmus["events3"], parameters={"u": 0.75})
    return s


def test_fmi3_components_run_isolated_as_in_process(c_fmi3_fmus):
    s = _with_events(c_fmi3_fmus)
    a = cosim.run(s, record=["H.y", "E.x", "E.level"])
    b = cosim.run(s, record=["H.y", "E.x", "E.level"], isolate="all")
    for col in ("H.y", "E.x", "E.level"):
        assert np.array_equal(a[col], b[col]), col
    assert a["E.level"][-1] == 2 and np.allclose(a["E.x"], 0.75 * a.time - 0.5 * a["E.level"], atol=1e-12)


def test_the_variable_step_master_rolls_fmi3_components_back(c_fmi3_fmus):
    """FMI 3.0 state (fmi3Get/SetFMUState) lets the variable-step master repeat steps; the event
    FMU gives the fixed-step result at the points it shares with it."""
    s = _with_events(c_fmi3_fmus)
    r = cosim.run(s, record=["E.x", "E.level"], algorithm="variable",
                  algorithm_options={"step_tolerance": 1e-4, "max_step": 0.5})
    stats = r.info["algorithm_statistics"]
    assert stats["rollback"] and stats["without_state"] == []
    assert stats["state_restores"]["E"] >= 1 and set(stats["state_saves"]) == {"G", "A", "H", "E"}
    # x grows by u h between events, an event takes 0.5 off: x(t) = 0.75 t - 0.5 level at every point
    assert np.allclose(r["E.x"], 0.75 * r.time - 0.5 * r["E.level"], atol=1e-12)


def test_a_whole_array_is_set_from_one_value_list(c_fmi3_fmus):
    r = _ours(c_fmi3_fmus["arrays3"], 0.5, 1.0, {"arrays3.u": "4, 5 6"})
    assert [r[f"arrays3.y[{i}]"][-1] for i in (1, 2, 3)] == [8.0, 10.0, 12.0]
    r = _ours(c_fmi3_fmus["arrays3"], 0.5, 1.0, {"arrays3.u": 0.5})         # one value for every element
    assert r["arrays3.sum"][-1] == 3.0
    s = SystemStructure(name="count", start_time=0.0, stop_time=1.0, base_step=0.5)
    s.add_component("A", c_fmi3_fmus["arrays3"], parameters={"u": "1 2"})
    (e,) = check_system(s).errors
    assert e.message == "component 'A': parameter 'u': 2 values for the 3 elements of the array u[3]"
