"""Sizes, values, archives and files from untrusted input (issue 23 items 2, 5 and 6).

Each class of fault gets hostile files made here in ``tmp_path`` (modelDescription-only FMU zips
where a check-time refusal is enough, the C test FMUs with a renamed variable where a run is
needed) and at least two variants; every refusal is one line naming the file, component and
variable. Runs that could hang go through a subprocess with a time-out.
"""
import os
import pickle
import subprocess
import sys
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import pytest

import forked_cli
import cfmu3_build
import cosim
from cosim import SystemStructure, SystemStructureError, check_system
from cosim.cli import main
from cosim.errors import CosimError, SlaveError, UnsafeInputError
from cosim.fmi.fmi3_elements import ElementNames, element_names
from cosim.fmi.fmu_description import describe_fmu

ROOT = Path(__file__).resolve().parents[2]
ARRAYS3 = ROOT / "tests" / "cfmus3" / "arrays3"
c_fmi3_fmus = cfmu3_build.c_fmi3_fmus     # the session fixture


def _cli(*args, timeout=120):
    return forked_cli.run("cosim.cli", [*map(str, args)], cwd=ROOT, timeout=timeout)


def _one_line(text: str) -> str:
    """The one line of ``text``, besides the warning of a lone FMU's unconnected inputs
    (cosim.ssp.system_check.check_unconnected_inputs)."""
    lines = [line for line in text.strip().splitlines() if not line.startswith("WARNING: input not connected")]
    assert len(lines) == 1, text[-2000:]
    return lines[0]


def _md_fmu(path: Path, variables: str, version: str = "3.0") -> Path:
    """A modelDescription-only FMU (enough for describe_fmu and the system check)."""
    if version == "3.0":
        md = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName="m" '
              f'instantiationToken="{{0}}"><CoSimulation modelIdentifier="m"/><ModelVariables>\n'
              f'<Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>\n'
              f'{variables}</ModelVariables><ModelStructure/></fmiModelDescription>')
    else:
        md = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName="m" '
              f'guid="{{0}}"><CoSimulation modelIdentifier="m"/><ModelVariables>\n{variables}</ModelVariables>'
              f'<ModelStructure/></fmiModelDescription>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", md)
    return path


def _sized(n: str, dims: str = '<Dimension valueReference="1"/>') -> str:
    return (f'<UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="{n}"/>\n'
            f'<Float64 name="y" valueReference="2" causality="output">{dims}</Float64>\n')


def _system(fmu, name="S", **parameters):
    s = SystemStructure(name=name, start_time=0.0, stop_time=0.1, base_step=0.1)
    s.add_component("A", fmu, parameters=parameters)
    return s


# ---- item 2: sizes counted before anything is allocated ------------------------------------------------

@pytest.mark.parametrize("variables, text", [
    (_sized("1000000000"), "variable 'y' makes 1000000000 elements"),
    (_sized("3", '<Dimension start="10000"/><Dimension start="10000"/><Dimension start="10000"/>'),
     "variable 'y' makes 1000000000000 elements"),
    (_sized("6000") + '<Float64 name="z" valueReference="3" causality="output"><Dimension valueReference="1"/>'
     '<Dimension valueReference="1"/></Float64>\n', "variable 'z' makes 36000000 elements"),
])
def test_array_sizes_over_the_limit_are_refused_before_allocation(tmp_path, capsys, variables, text):
    fmu = _md_fmu(tmp_path / "big.fmu", variables)
    t0 = time.perf_counter()
    assert main(["info", str(fmu)]) == 1
    line = _one_line(capsys.readouterr().err)
    assert text in line and "more than the limit of 10000000" in line and "COSIM_MAX_ARRAY_ELEMENTS" in line
    (e,) = check_system(_system(fmu)).errors                  # cosim run / validate: the component named
    assert e.message.startswith("component 'A': ") and text in e.message
    assert time.perf_counter() - t0 < 10


def test_the_element_limit_is_settable(tmp_path, monkeypatch):
    import cosim.fmi.fmi3_description as f3
    from cosim.fmi.fmu_description import DESCRIPTIONS
    fmu = _md_fmu(tmp_path / "m.fmu", _sized("1000"))
    assert len(describe_fmu(fmu).variables) == 1002           # time, n, y[1] ... y[1000]
    DESCRIPTIONS.clear()
    monkeypatch.setattr(f3, "MAX_ELEMENTS", 500)
    with pytest.raises(SlaveError, match="variable 'y' makes 1000 elements .*limit of 500"):
        describe_fmu(fmu)
    r = subprocess.run([sys.executable, "-c", "import cosim.fmi.fmi3_description as f; print(f.MAX_ELEMENTS)"],
                       env={**os.environ, "COSIM_MAX_ARRAY_ELEMENTS": "1234"}, capture_output=True, text=True,
                       timeout=60, cwd=ROOT)
    assert r.stdout.strip() == "1234"


@pytest.mark.parametrize("variables, text", [
    (_sized("0"), "variable 'y': its size 'n' = 0; an array size must be at least 1"),
    (_sized("-3"), "variable 'y': its size 'n' = -3; an array size must be at least 1"),
    (_sized("2.5"), "variable 'y': its size 'n' = '2.5' is not a whole number"),
    (_sized("3", '<Dimension start="0"/>'), "variable 'y': its Dimension start = 0"),
    (_sized("3", '<Dimension valueReference="99"/>'),
     "variable 'y': its Dimension names valueReference '99', which is no variable of the FMU"),
    (_sized("3", '<Dimension valueReference="2"/>'),
     "variable 'y': its Dimension names 'y', which is not a structural parameter or constant of an integer type"),
    (_sized("3", '<Dimension start="2" valueReference="1"/>'), "variable 'y': a Dimension needs either a start"),
])
def test_bad_dimensions_are_refused_naming_the_variable(tmp_path, capsys, variables, text):
    fmu = _md_fmu(tmp_path / "bad.fmu", variables)
    assert main(["info", str(fmu)]) == 1
    assert text in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("number, text", [("1000000000", "numberOfEventIndicators=1000000000 must be from 0 to "
                                                           "10000000"), ("-1", "numberOfEventIndicators=-1 must be"),
                                          ("1e3", "numberOfEventIndicators='1e3' is not a whole number")])
def test_fmi2_event_indicators_are_bounded(tmp_path, number, text):
    """FMI 2.0 numberOfEventIndicators sizes the Model Exchange slave's arrays."""
    fmu = _md_fmu(tmp_path / "me.fmu", FMI2_VARIABLES, "2.0")
    data = zipfile.ZipFile(fmu).read("modelDescription.xml").replace(
        b'<CoSimulation modelIdentifier="m"/>', b'<ModelExchange modelIdentifier="m"/>').replace(
        b'guid="{0}"', b'guid="{0}" numberOfEventIndicators="' + number.encode() + b'"')
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", data)
    with pytest.raises(SlaveError, match=text):
        describe_fmu(fmu)
    (e,) = check_system(_system(fmu)).errors
    assert e.component == "A" and text.split(" ")[0] in e.message


def test_elements_are_named_when_used_and_equal_the_eager_ones():
    """arrays3 (u[3], y[3], table[2,3] sized by n = 3): the lazy mapping gives the names, numbers,
    indices and start values the description had element by element."""
    d = describe_fmu(ARRAYS3 / "modelDescription.xml")
    v = d.variables
    names = ["time", "n", "scale", *element_names("u", (3,)), *element_names("y", (3,)),
             *element_names("table", (2, 3)), "sum"]
    assert list(v) == names and len(v) == len(names) == 16
    assert [x.name for x in v.values()] == names and [x.vr for x in v.values()] == list(range(16))
    assert [v[f"u[{i}]"].start for i in (1, 2, 3)] == ["1", "2", "3"]
    t = v["table[2,1]"]
    assert (t.index, t.shape, t.fmi_vr, t.causality) == (3, (2, 3), 5, "output")
    assert t == replace(v["table[1,1]"], name="table[2,1]", vr=v["table[1,1]"].vr + 3, index=3)
    for bad in ("u", "u[0]", "u[4]", "table[3]", "table[1,4]", "u[01]", "u[1,1]", "sum[1]", "nope"):
        assert bad not in v and v.get(bad) is None, bad
    assert all(v.by_number(x.vr) == x for x in v.values())
    assert dict(v.items()) == {x.name: x for x in v.values()}
    assert pickle.loads(pickle.dumps(d)).variables == v        # workers get the description pickled
    deps = v["sum"].depends_on
    assert isinstance(deps, ElementNames) and tuple(deps) == ("u[1]", "u[2]", "u[3]")
    assert "u[2]" in deps and "u[4]" not in deps and "y[1]" not in deps and deps[-1] == "u[3]"


def test_a_million_element_array_is_usable_in_info(tmp_path):
    fmu = _md_fmu(tmp_path / "m6.fmu", _sized("1000000") + '<Float64 name="u" valueReference="3" causality="input" '
                  'start="0.5"><Dimension valueReference="1"/></Float64>\n'
                  '<Float64 name="s" valueReference="4" causality="output"/>\n')
    t0 = time.perf_counter()
    r = _cli("info", fmu, timeout=120)
    took = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    assert "variables (2000003):" in r.stdout and "    y[1000000]" in r.stdout and "array u[1000000]" in r.stdout
    assert len(r.stdout.splitlines()) < 30 and took < 30      # 24 s before, about 1 s now
    d = describe_fmu(fmu)
    assert d.variables["u[1000000]"].vr == 2000001 and d.variables["u[1000000]"].start == "0.5"
    assert "y[1000001]" not in d.variables


def test_a_whole_array_binding_is_checked_once_and_feeds_every_element(c_fmi3_fmus):
    """arrays3 (u[3] input, start 1 2 3): a binding or override of the whole array u feeds all its
    elements (no unconnected-input warning, which would say they keep their start values); an
    element bound by itself feeds that element only; a bad value names its element."""
    from cosim.ssp.system_check import check_run

    def system(**parameters):
        s = SystemStructure(name="a", start_time=0.0, stop_time=1.0, base_step=0.5)
        s.add_component("A", c_fmi3_fmus["arrays3"], parameters=parameters)
        return s

    def unfed(s, overrides=None):
        return [str(w) for w in check_run(s, overrides)[0].warnings if "not connected" in str(w)]

    assert unfed(system()) == ["inputs not connected, kept at their start values for the whole run: A.u[1] = 1, "
                               "A.u[2] = 2, A.u[3] = 3"]
    assert unfed(system(u="4 5 6")) == [] and unfed(system(), {"A.u": 0.5}) == []
    assert unfed(system(**{"u[2]": 7.0})) == ["inputs not connected, kept at their start values for the whole run: "
                                              "A.u[1] = 1, A.u[3] = 3"]
    rep = check_system(system(), {"A.u": "4, 5 6"})
    (v, values), = [(v, x) for v, x in rep.parameters["A"] if v.name.startswith("u")]
    assert (v.name, v.vr, values.values) == ("u[1]", 3, [4.0, 5.0, 6.0])
    (e,) = check_system(system(), {"A.u": "4 x 6"}).errors
    assert (e.message, e.component, e.variable) == ("component 'A': parameter 'u[2]' (command line): could not convert "
                                                          "string to float: 'x'", "A", "u[2]")
    (e,) = check_system(system(), {"A.u": "inf"}).errors
    assert e.variable == "u[1]" and e.message.startswith("component 'A': parameter 'u[1]' (command line): ")
    r = cosim.run(system(), parameters={"A.u": "4 5 6", "A.u[3]": 1.0}, record=["A.y[1]", "A.y[3]", "A.sum"])
    assert (r["A.y[1]"][-1], r["A.y[3]"][-1], r["A.sum"][-1]) == (8.0, 2.0, 20.0)    # the later binding wins


@pytest.fixture
def big3(tmp_path):
    """arrays3 rebuilt with n = 1 000 000 (u[n], y[n] = scale u, table[2, n], sum)."""
    sys.path.insert(0, str(ROOT / "tests"))
    from cfmu3_build import FMI3_HEADER, _platform_tuple
    from cfmu_me_build import compile_fmu
    n = 1_000_000
    src = tmp_path / "big3"
    src.mkdir()
    (src / "big3.c").write_text((ARRAYS3 / "arrays3.c").read_text().replace("#define MAX_N 8", f"#define MAX_N {n}")
                                .replace("m->n = 3;", f"m->n = {n};"))
    (src / "modelDescription.xml").write_text(
        (ARRAYS3 / "modelDescription.xml").read_text().replace('start="3" min="1" max="8"', f'start="{n}" min="1"')
        .replace(' start="1 2 3"', ' start="1"').replace('modelIdentifier="arrays3"', 'modelIdentifier="big3"'))
    return compile_fmu(src, tmp_path / "big3.fmu", FMI3_HEADER, _platform_tuple())


@pytest.mark.slow
def test_a_million_element_array_runs(big3, tmp_path):
    """y = scale u elementwise with u = 0.5 set as one value for the whole array, scale = 2:
    y[1e6] = 1 and sum(y) = 1e6 at every step."""
    out = tmp_path / "out"
    r = _cli("run", big3, "--record", "big3.sum", "--record", "big3.y[1000000]", "--param", "big3.u=0.5",
             "--stop-time", "0.2", "--output", out, "-q", "--no-progress", timeout=240)
    assert r.returncode == 0, r.stderr
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert rows[0] == 'time,big3.sum,"big3.y[1000000]"' and len(rows) == 4
    assert all(line.split(",")[1:] == ["1000000", "1"] for line in rows[1:])


def _sweep(tmp_path, design: str, factors: str, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(f'system = "x.ssd"\n[design]\n{design}\n[factors]\n{factors}')
    return p


THOUSAND = "[" + ", ".join(str(float(i)) for i in range(1000)) + "]"


@pytest.mark.parametrize("design, factors, text", [
    ('kind = "grid"', "".join(f'"A.{x}" = {{values = {THOUSAND}}}\n' for x in "abc"),
     "[design] kind = 'grid' makes 1e+09 runs (1000 x 1000 x 1000), more than the limit of 1000000"),
    ('kind = "random"\nsamples = 1e12', '"A.a" = {distribution = "uniform", low = 0, high = 1}\n',
     "[design] kind = 'random' makes 1e+12 runs (samples = 1000000000000)"),
    ('kind = "random"\nsamples = inf', '"A.a" = {distribution = "uniform", low = 0, high = 1}\n',
     "[design] samples = inf must be a whole number >= 0"),
    ('kind = "random"\nsamples = -4', '"A.a" = {distribution = "uniform", low = 0, high = 1}\n',
     "[design] samples = -4 must be a whole number >= 0"),
])
def test_sweep_designs_are_counted_before_they_are_made(tmp_path, capsys, design, factors, text):
    p = _sweep(tmp_path, design, factors)
    t0 = time.perf_counter()
    assert main(["sweep", str(p), "--dry-run"]) == 1
    line = _one_line(capsys.readouterr().err)
    assert text in line and str(p.name) in line and time.perf_counter() - t0 < 10


def test_the_sweep_limit_is_settable_and_counts_exactly(tmp_path, monkeypatch):
    from cosim_sweep import designs, read_sweep
    from cosim_sweep.errors import SweepError
    p = _sweep(tmp_path, 'kind = "one-at-a-time"', '"A.a" = [1.0, 2.0, 3.0]\n"A.b" = [4.0, 5.0]\n')
    s = read_sweep(p)
    assert designs.count_points(s.design, s.factors, s.samples, s.centre) == len(s.points()) == 6
    g = _sweep(tmp_path, 'kind = "grid"\ncentre = true', '"A.a" = [1.0, 2.0, 3.0]\n"A.b" = [4.0, 5.0]\n', "g.toml")
    assert len(read_sweep(g).points()) == designs.count_points("grid", read_sweep(g).factors, 0, True) == 7
    monkeypatch.setattr(designs, "MAX_POINTS", 6)
    read_sweep(p)                                            # exactly at the limit
    with pytest.raises(SweepError, match="makes 7 runs .*limit of 6"):
        read_sweep(g)


# ---- item 5: values checked where they enter --------------------------------------------------------------

FMI2_VARIABLES = (
    '<ScalarVariable name="n" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/>'
    '</ScalarVariable>\n<ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed">'
    '<Real start="1"/></ScalarVariable>\n')


@pytest.mark.parametrize("name, value, text", [
    ("n", 4294967301, "4294967301 is out of the range [-2147483648, 2147483647] of Integer"),
    ("n", "4294967301", "4294967301 is out of the range [-2147483648, 2147483647] of Integer"),
    ("n", "-2147483649", "-2147483649 is out of the range"),
    ("n", "1e10", "10000000000 is out of the range"),
    ("n", 2.5, "2.5 is not an integer"),
    ("k", float("nan"), "nan is not a finite number"),
    ("k", "inf", "'inf' is not a finite number"),
    ("k", "-1e400", "'-1e400' is not a finite number"),
])
def test_fmi2_parameter_values_are_checked_at_check_time(tmp_path, name, value, text):
    fmu = _md_fmu(tmp_path / "p2.fmu", FMI2_VARIABLES, "2.0")
    given = {"overrides": {f"A.{name}": value}} if isinstance(value, str) else {}     # text: as --param gives it
    (e,) = check_system(_system(fmu, **({} if given else {name: value})), **given).errors
    assert e.message.startswith(f"component 'A': parameter '{name}'") and text in e.message
    assert (e.component, e.variable) == ("A", name)
    assert check_system(_system(fmu, n=-2147483648, k=-1e300)).errors == []      # the extremes are fine


def test_validate_and_run_refuse_a_wrapped_integer(tmp_path, capsys, c_fmus):
    ssd = _system(c_fmus["integrator"], fault_mode=4294967301).write_ssd(tmp_path / "s")
    assert main(["validate", str(ssd)]) == 1
    out = capsys.readouterr()
    assert "parameter 'fault_mode'" in out.out + out.err and "4294967301 is out of the range" in out.out + out.err
    assert main(["run", str(ssd), "--output", str(tmp_path / "o"), "-q"]) == 1
    line = _one_line(capsys.readouterr().err)
    assert "parameter 'fault_mode'" in line and "4294967301 is out of the range" in line


@pytest.mark.parametrize("variables, name, value, text", [
    ('<Float64 name="x" valueReference="1" causality="parameter" variability="fixed" start="0"/>\n', "x", "nan",
     "'nan' is not a finite number (Float64"),
    ('<Float32 name="x" valueReference="1" causality="parameter" variability="fixed" start="0"/>\n', "x", "1e39",
     "'1e39' is out of the range of Float32"),
    ('<Float64 name="x" valueReference="1" causality="parameter" variability="fixed" start="0">'
     '<Dimension start="3"/></Float64>\n', "x", "1 inf 2", "parameter 'x[2]'"),
])
def test_fmi3_float_parameters_must_be_finite(tmp_path, variables, name, value, text):
    fmu = _md_fmu(tmp_path / "p3.fmu", variables)
    (e,) = check_system(_system(fmu), overrides={f"A.{name}": value}).errors
    assert e.component == "A" and text in e.message


def _renamed(src: Path, out: Path, old: bytes, new: bytes) -> Path:
    """A copy of a C FMU with one variable renamed in its modelDescription (the binary is unchanged)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                assert old in data
                data = data.replace(old, new)
            zout.writestr(item, data)
    return out


def test_recorded_names_that_collide_are_refused(c_fmus, tmp_path):
    from cosim.ssp.system_model import Component
    bc = _renamed(c_fmus["gain"], tmp_path / "bc.fmu", b'name="y"', b'name="b.c"')
    c = _renamed(c_fmus["gain"], tmp_path / "c.fmu", b'name="y"', b'name="c"')
    s = SystemStructure(name="clash", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("A", bc)
    s.components.append(Component("A.b", str(c), [], {}, None, s.base_dir))    # as an .ssd may name it
    with pytest.raises(SystemStructureError) as e:
        cosim.run(s, output_dir=tmp_path / "o")
    assert ("both component 'A' variable 'b.c' and component 'A.b' variable 'c'" in e.value.message
            and "column 'A.b.c'" in e.value.message)
    s.components[1] = Component("B", str(c), [], {}, None, s.base_dir)          # no clash: it runs
    r = cosim.run(s)
    assert r.columns == ["time", "A.b.c", "B.c"]


@pytest.mark.parametrize("name, shown", [(b"y&#10;z", r"'y\\nz'"), (b"y&#13;", r"'y\\r'"), (b"y&#9;", r"'y\\t'")])
def test_output_names_a_csv_header_cannot_hold_are_refused(c_fmus, tmp_path, capsys, name, shown):
    fmu = _renamed(c_fmus["gain"], tmp_path / "nl.fmu", b'name="y"', b'name="' + name + b'"')
    s = SystemStructure(name="nl", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("A", fmu)
    with pytest.raises(SystemStructureError, match=r"cannot record component 'A' variable " + shown
                       + ": the name has the control character"):
        cosim.run(s)
    assert main(["run", str(fmu), "--output", str(tmp_path / "o"), "-q", "--stop-time", "0.01",
                 "--step-size", "0.001"]) == 1
    assert "control character" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("value", ["ab\udcff", "\udce2\udc82"])
def test_a_string_parameter_that_is_not_utf8_is_refused(tmp_path, value):
    """A command-line byte that is not UTF-8 reaches Python as a lone surrogate (surrogateescape)."""
    fmu = _md_fmu(tmp_path / "s.fmu", '<String name="s" valueReference="1" causality="parameter" '
                  'variability="fixed"><Start value="x"/></String>\n')
    (e,) = check_system(_system(fmu), overrides={"A.s": value}).errors
    assert e.message.startswith("component 'A': parameter 's' (command line): ") and "is not UTF-8 text" in e.message
    assert check_system(_system(fmu), overrides={"A.s": "grün"}).errors == []


@pytest.mark.parametrize("raw, where", [(b"ok\xff", "at byte 2"), (b"\xe2\x82", "at byte 0")])
def test_a_string_that_is_not_utf8_names_component_and_variable(raw, where):
    from cosim.fmi.slave import utf8_text
    assert utf8_text("grün".encode(), "A", "s", "fmi2GetString") == "grün" and utf8_text(None, "A", "s", "f") is None
    with pytest.raises(SlaveError) as e:
        utf8_text(raw, "A", "label", "fmi3GetString")
    assert (e.value.component, e.value.variable) == ("A", "label")
    assert e.value.message.startswith("component 'A': fmi3GetString gave String variable 'label' bytes that are "
                                      "not UTF-8") and where in e.value.message


# ---- item 6: archives and files --------------------------------------------------------------------------

def _with_method(path: Path, method: int) -> Path:
    """An FMU zip whose member's compression method field says ``method`` (local and central header)."""
    data = bytearray(path.read_bytes())
    for sig, off in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):
        i = data.find(sig)
        while i >= 0:
            data[i + off:i + off + 2] = method.to_bytes(2, "little")
            i = data.find(sig, i + 4)
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("method", [93, 99, 7])
def test_an_unknown_compression_method_is_one_line(tmp_path, capsys, method):
    fmu = _with_method(_md_fmu(tmp_path / "m.fmu", _sized("3")), method)
    assert main(["info", str(fmu)]) == 1
    line = _one_line(capsys.readouterr().err)
    assert f"member 'modelDescription.xml' is compressed with method {method}, which cannot be read" in line
    (e,) = check_system(_system(fmu)).errors
    assert e.message.startswith("component 'A': ") and "compressed with method" in e.message
    from cosim.ssp.ssp_read import read_ssp
    ssp = _with_method(_ssp(tmp_path / "p", "x.ssp"), method)       # an .ssp archive alike
    with pytest.raises(UnsafeInputError, match=f"is compressed with method {method}, which cannot be read"):
        read_ssp(ssp)


@pytest.mark.parametrize("depth, refused", [(2000, True), (65, True), (64, False)])
def test_a_member_too_many_folders_deep_is_one_line(tmp_path, depth, refused):
    from cosim.files.safety import check_archive, safe_extract
    fmu = _md_fmu(tmp_path / "deep.fmu", _sized("3"))
    with zipfile.ZipFile(fmu, "a") as z:
        z.writestr("resources/" + "d/" * (depth - 1) + "f.txt", "x")
    if not refused:
        assert len(check_archive(fmu)) == 2 and (safe_extract(fmu, tmp_path / "x") / "resources").is_dir()
        return
    r = _cli("info", fmu, timeout=60)
    line = _one_line(r.stderr)
    assert r.returncode == 1 and f"has {depth} folders above it, more than the limit of 64" in line
    assert "COSIM_MAX_ARCHIVE_DEPTH" in line and len(line) < 400 and "Traceback" not in r.stderr


def _ssp(tmp_path: Path, name: str) -> Path:
    """An SSP archive (a one-component system of a modelDescription-only FMU) named ``name``."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "sys" / "resources").mkdir(parents=True)
    fmu = _md_fmu(tmp_path / "sys" / "resources" / "m.fmu", _sized("3"))
    folder = _system(fmu, "hidden").write_ssd(tmp_path / "sys").parent
    assert 'source="resources/m.fmu"' in (folder / "SystemStructure.ssd").read_text()
    out = tmp_path / name
    with zipfile.ZipFile(out, "w") as z:
        z.write(folder / "SystemStructure.ssd", "SystemStructure.ssd")
        z.write(fmu, "resources/m.fmu")
    return out


@pytest.mark.parametrize("name", ["plain.ssd", "UPPER.SSD"])
def test_an_ssd_that_is_a_zip_archive_is_refused(tmp_path, capsys, name):
    from cosim.ssp.ssp_read import read_ssp
    path = _ssp(tmp_path, name)
    with pytest.raises(UnsafeInputError, match="a .ssd file is XML, but this one is a zip archive"):
        read_ssp(path)
    assert main(["run", str(path), "--output", str(tmp_path / "o")]) == 1
    assert "is a zip archive; refused" in _one_line(capsys.readouterr().err)
    (tmp_path / "same.ssp").write_bytes(path.read_bytes())
    assert read_ssp(tmp_path / "same.ssp").name == "hidden"      # as an .ssp it is read


def test_the_extraction_budget_is_per_run(tmp_path, monkeypatch):
    import cosim.files.safety as safety
    fmu = _md_fmu(tmp_path / "m.fmu", _sized("3"))
    size = sum(i.file_size for i in safety.check_archive(fmu))
    monkeypatch.setattr(safety, "MAX_ARCHIVE_BYTES", int(2.5 * size))
    s = _system(fmu)
    s.add_component("B", fmu)
    assert check_system(s).errors == []                      # two copies fit
    s.add_component("C", fmu)
    (e,) = check_system(s).errors                            # the third does not, though each archive fits
    assert "the archives this run extracts (A, B, C) add up to more than" in e.message and "per run" in e.message
    assert e.component == "C"
    assert safety.check_extraction_budget([("A", fmu), ("F", tmp_path)]) == size    # a folder counts nothing
    ssp = _ssp(tmp_path / "p", "two.ssp")                       # an .ssp counts too: its FMU, then each copy
    monkeypatch.setattr(safety, "MAX_ARCHIVE_BYTES", sum(i.file_size for i in safety.check_archive(ssp, max_total=10 ** 9)) + size + 1)
    assert safety.check_extraction_budget([(None, ssp), ("A", fmu)]) == safety.MAX_ARCHIVE_BYTES - 1
    with pytest.raises(UnsafeInputError, match=r"\(the system archive two.ssp, A, B\) add up"):
        safety.check_extraction_budget([(None, ssp), ("A", fmu), ("B", fmu)])


def test_a_step_schedule_is_read_only_from_a_bounded_regular_file(tmp_path, monkeypatch):
    from cosim.algorithm import step_control
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    probe = ("import sys\nfrom cosim.algorithm.step_control import read_schedule\nfor p in sys.argv[1:]:\n"
             "    try:\n        read_schedule(p)\n    except ValueError as e:\n        print(e)\n")
    r = subprocess.run([sys.executable, "-c", probe, "/dev/zero", str(fifo)], capture_output=True, text=True,
                       timeout=60, cwd=ROOT)           # a FIFO opened for reading would block: in a subprocess
    zero, pipe = r.stdout.strip().splitlines()
    assert zero.startswith("--step-schedule /dev/zero is a character device, not a regular file; refused")
    assert pipe.startswith(f"--step-schedule {fifo} is a FIFO (named pipe)")
    big = tmp_path / "big.txt"
    big.write_text("1000000\n" * 100)
    assert step_control.read_schedule(big) == [1000000] * 100
    monkeypatch.setattr(step_control, "MAX_SCHEDULE_BYTES", 799)
    with pytest.raises(ValueError, match=r"more than 799 bytes \(limit; set COSIM_MAX_SCHEDULE_BYTES"):
        step_control.read_schedule(big)
    (tmp_path / "bin").write_bytes(b"\xff\xfe1\n")
    with pytest.raises(ValueError, match="not a text file"):
        step_control.read_schedule(tmp_path / "bin")


@pytest.mark.parametrize("extra, code, text", [
    (["--algorithm", "variable", "--min-step", "1e300"], 1, "--min-step 1e+300 s is longer than the run (0.05 s)"),
    (["--step-timeout", "inf"], 2, "argument --step-timeout: 'inf' is not finite"),
    (["--step-timeout", "1e300"], 2, "argument --step-timeout: '1e300' is more than 1e+06 s"),
    (["--algorithm", "variable", "--step-schedule", "/dev/zero"], 2, "/dev/zero is a character device"),
])
def test_numbers_that_overflow_are_one_line(c_fmus, tmp_path, extra, code, text):
    from cfmu_build import chain_system
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    r = _cli("run", ssd, "--output", tmp_path / "o", "-q", "--no-progress", "--feedthrough", "none", *extra,
             timeout=120)
    assert r.returncode == code, r.stderr
    line = _one_line(r.stderr)
    assert line.startswith("cosim: error: ") and text in line and "OverflowError" not in line


def test_huge_steps_and_time_outs_in_files_and_the_api(c_fmus, tmp_path):
    from cfmu_build import chain_system
    from cosim.ssp.ssp_read import read_ssp
    r = cosim.run(chain_system(c_fmus), algorithm="variable", algorithm_options={"max_step": 1e300,
                                                                                 "initial_step": 1e300})
    assert r.time[-1] == pytest.approx(0.05)                 # a step longer than the run is the run
    ssd = chain_system(c_fmus).write_ssd(tmp_path / "iso")
    text = ssd.read_text()
    anchor = '<ssd:Component name="A"'
    i = text.index(anchor)
    j = text.index(">", i) + 1
    iso = ('<ssd:Annotations><ssc:Annotation type="org.wetclutch.cosim"><wc:Isolation '
           'xmlns:wc="http://wetclutch.org/SSP/CosimAnnotations" process="true" timeout="1e300"/>'
           '</ssc:Annotation></ssd:Annotations>')
    ssd.write_text(text[:j] + iso + text[j:])
    with pytest.raises(SystemStructureError, match=r"timeout='1e300' must be a positive number of seconds, at most"):
        read_ssp(ssd)
    with pytest.raises(ValueError, match="at most 1e"):
        cosim.run(chain_system(c_fmus), isolate="all", step_timeout=float("inf"))
    s = chain_system(c_fmus)
    s.components[0].isolate, s.components[0].step_timeout = True, 1e300
    with pytest.raises(CosimError, match=r"component 'A': the time-out 1e\+300 s must be positive"):
        cosim.run(s)
