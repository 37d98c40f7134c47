"""Property tests (hypothesis) of the SSP reader/writer and the connection checker (issue 8).

* random valid systems round-trip: write_ssd, read_ssp, equal (and valid against the SSP schema);
* random corruptions of a valid .ssd (bytes and attributes) either read or raise a CosimError,
  never another exception; the ones that are invalid by construction raise;
* random systems over the C FMUs, valid or not, give check_system findings (never an exception),
  and the valid-by-construction ones have no errors.
"""
import string

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, given, settings, strategies as st  # noqa: E402


from cosim import CosimError, SystemStructure, check_system, read_ssp  # noqa: E402
from cosim.errors import SystemStructureError  # noqa: E402
from cosim.ssp.system_model import Connector, ParameterValue  # noqa: E402

SETTINGS = dict(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                     HealthCheck.too_slow])

ident = st.text(string.ascii_letters + string.digits + "_", min_size=1, max_size=12).filter(
    lambda s: not s[0].isdigit())
xml_text = st.text(st.characters(whitelist_categories=("L", "N", "P", "Zs", "S"),
                                 blacklist_characters="\x00"), max_size=20)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
positive = st.floats(min_value=1e-9, max_value=1e6, allow_nan=False)


@st.composite
def parameter_values(draw):
    t = draw(st.sampled_from(["Real", "Integer", "Boolean", "String"]))
    if t == "Real":
        return ParameterValue(draw(finite), "Real", draw(st.none() | st.sampled_from(["m", "s", "rpm", "N.m"])))
    if t == "Integer":
        return ParameterValue(draw(st.integers(-2 ** 31, 2 ** 31 - 1)), "Integer")
    if t == "Boolean":
        return ParameterValue(draw(st.booleans()), "Boolean")
    return ParameterValue(draw(xml_text), "String")


@st.composite
def systems(draw, base_dir):
    names = draw(st.lists(ident, min_size=1, max_size=5, unique=True))
    start = draw(st.none() | st.floats(min_value=0.0, max_value=1e6))
    stop = draw(st.none() | positive.map(lambda d: (start or 0.0) + d).filter(lambda t: t > (start or 0.0)))
    s = SystemStructure(name=draw(ident), description=draw(st.none() | xml_text), base_dir=base_dir,
                        start_time=start, stop_time=stop, base_step=draw(st.none() | positive))
    s.run_settings = draw(st.fixed_dictionaries({}, optional={      # wc:RunSettings (issue 19)
        "algorithm": st.sampled_from(["jacobi", "gauss-seidel"]), "extrapolation": st.sampled_from(["hold", "linear"]),
        "feedthrough": st.sampled_from(["none", "refresh"]), "order": st.just(list(names)),
        "feedthrough_tolerance": st.floats(0.0, 1.0), "feedthrough_sweeps": st.integers(1, 1000),
        "initialization": st.sampled_from(["fixed-point", "libcosim"]), "init_max_iterations": st.integers(1, 1000),
        "init_tolerance": st.floats(0.0, 1.0), "tolerance": positive}))
    for n in names:
        c = s.add_component(n, f"fmus/{draw(ident)}.fmu")
        c.base_dir = base_dir
        c.step_size_hint = draw(st.none() | positive)
        c.isolate = draw(st.none() | st.booleans())
        c.step_timeout = draw(st.none() | positive)
        c.tolerance = draw(st.none() | positive)
        for pname, pv in draw(st.dictionaries(ident, parameter_values(), max_size=4)).items():
            c.parameters[pname] = pv
    # connections with every end declared as a connector (as write_ssd would declare them)
    for _ in range(draw(st.integers(0, 6))):
        a, b = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        out, inp = "y_" + draw(ident), "u_" + draw(ident)
        ca, cb = s.component(a), s.component(b)
        if ca.connector(out) is None and cb.connector(out) is None:
            ca.connectors.append(Connector(out, "output", "Real", draw(st.none() | st.sampled_from(["m", "rpm"]))))
        if cb.connector(inp) is None and ca.connector(inp) is None:
            cb.connectors.append(Connector(inp, "input", "Real", None))
        assume(ca.connector(out) is not None and cb.connector(inp) is not None)
        tr = draw(st.none() | st.tuples(finite, finite))
        s.connect(f"{a}.{out}", f"{b}.{inp}", *(tr or (None, None)))
    return s


def _normal(value, type_):
    if type_ == "Real":
        return float(value)
    if type_ == "Integer":
        return int(value)
    if type_ == "Boolean":
        return value if isinstance(value, bool) else value in ("true", "1")
    return str(value)


def assert_same(a: SystemStructure, b: SystemStructure):
    assert (a.name, a.description, a.start_time, a.stop_time, a.base_step) == \
        (b.name, b.description, b.start_time, b.stop_time, b.base_step)
    assert a.run_settings == b.run_settings
    assert [c.name for c in a.components] == [c.name for c in b.components]
    for ca, cb in zip(a.components, b.components):
        assert ca.path == cb.path
        assert (ca.step_size_hint, ca.isolate, ca.step_timeout, ca.tolerance) == \
            (cb.step_size_hint, cb.isolate, cb.step_timeout, cb.tolerance)
        assert [(x.name, x.kind, x.type, x.unit) for x in ca.connectors] == \
            [(x.name, x.kind, x.type, x.unit) for x in cb.connectors]
        assert set(ca.parameters) == set(cb.parameters)
        for k, pv in ca.parameters.items():
            qv = cb.parameters[k]
            assert (pv.type, pv.unit) == (qv.type, qv.unit)
            assert _normal(pv.value, pv.type) == _normal(qv.value, qv.type)
    assert [(c.start, c.end, c.factor, c.offset) for c in a.connections] == \
        [(c.start, c.end, c.factor, c.offset) for c in b.connections]


@settings(**SETTINGS)
@given(data=st.data())
def test_valid_systems_round_trip(tmp_path, data):
    s = data.draw(systems(tmp_path))
    path = s.write_ssd(tmp_path / "rt")
    back = read_ssp(path, validate=True)
    assert [w for w in back.warnings if w.startswith("schema")] == []
    assert_same(s, back)
    # and once more: the written file is a fixed point
    assert_same(back, read_ssp(back.write_ssd(tmp_path / "rt2")))


# ---- invalid files ------------------------------------------------------------------------------------------

BASE = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
  xmlns:wc="http://wetclutch.org/SSP/CosimAnnotations" version="1.0" name="s">
  <ssd:System name="s">
    <ssd:Elements>
      <ssd:Component name="A" source="a.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real unit="m"/></ssd:Connector></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="k"><ssv:Real value="2.5"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:Annotations>
          <ssc:Annotation type="com.opensimulationplatform"><osp:StepSizeHint value="0.01"/></ssc:Annotation>
          <ssc:Annotation type="org.wetclutch.cosim"><wc:Isolation process="true" timeout="5"/></ssc:Annotation>
          <ssc:Annotation type="org.wetclutch.cosim"><wc:Solver tolerance="1e-6"/></ssc:Annotation>
        </ssd:Annotations>
      </ssd:Component>
      <ssd:Component name="B" source="b.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="A" startConnector="y" endElement="B" endConnector="u">
        <ssc:LinearTransformation factor="2" offset="1"/>
      </ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1">
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
      <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm>
    </ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

# (attribute occurrence in BASE, a value that must be refused)
NUMERIC = ['value="0.01"', 'timeout="5"', 'tolerance="1e-6"', 'factor="2"', 'offset="1"', 'startTime="0"',
           'stopTime="1"', 'baseStepSize="0.001"']


def _read(tmp_path, text: bytes | str):
    p = tmp_path / "SystemStructure.ssd"
    p.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return read_ssp(p)


def test_base_is_valid(tmp_path):
    s = _read(tmp_path, BASE)
    a = s.component("A")
    assert (a.isolate, a.step_timeout, a.step_size_hint, a.tolerance) == (True, 5.0, 0.01, 1e-6)
    assert s.connections[0].factor == 2.0 and s.base_step == 0.001


@settings(**SETTINGS)
@given(cut=st.integers(0, len(BASE) - 1), junk=st.binary(max_size=30), mode=st.sampled_from(["cut", "insert",
                                                                                               "replace"]))
def test_corrupted_bytes_raise_our_error(tmp_path, cut, junk, mode):
    data = BASE.encode()
    if mode == "cut":
        bad = data[:cut]
    elif mode == "insert":
        bad = data[:cut] + junk + data[cut:]
    else:
        bad = data[:cut] + junk + data[cut + len(junk):]
    try:
        _read(tmp_path, bad)
    except CosimError:
        pass                            # our own error; anything else fails the test


@settings(**SETTINGS)
@given(which=st.sampled_from(NUMERIC), value=xml_text.map(
    lambda v: v.replace('"', "").replace("&", "").replace("<", "")))
def test_non_numeric_attributes_raise(tmp_path, which, value):
    assume(not _is_number(value))
    name = which.split("=")[0]
    bad = BASE.replace(which, f'{name}="{value}"', 1)
    with pytest.raises(SystemStructureError, match=name):
        _read(tmp_path, bad)


@pytest.mark.parametrize("which", NUMERIC)
@pytest.mark.parametrize("value", ["INF", "-inf", "nan", "1e999"])
def test_non_finite_numbers_raise_naming_file_and_attribute(tmp_path, which, value):
    """Issue 14 item 7: today's OverflowError deep in a run is a one-line error when reading."""
    name = which.split("=")[0]
    with pytest.raises(SystemStructureError) as info:
        _read(tmp_path, BASE.replace(which, f'{name}="{value}"', 1))
    msg = str(info.value)
    assert f"{name}={value!r}" in msg and "\n" not in msg
    assert msg.startswith(f"{tmp_path / 'SystemStructure.ssd'}: ")


@pytest.mark.parametrize("old,new,text", [
    ('stopTime="1"', 'stopTime="-1"', "DefaultExperiment: stopTime='-1' is not after startTime='0'"),
    ('stopTime="1"', 'stopTime="0"', "DefaultExperiment: stopTime='0' is not after startTime='0'"),
    ('baseStepSize="0.001"', 'baseStepSize="0"', "osp:FixedStepAlgorithm: attribute baseStepSize='0' must be a "
                                                 "positive finite number of seconds"),
    ('baseStepSize="0.001"', 'baseStepSize="-1e-3"', "osp:FixedStepAlgorithm: attribute baseStepSize='-1e-3' must "
                                                    "be a positive"),
    ('<osp:StepSizeHint value="0.01"/>', '<osp:StepSizeHint value="-0.01"/>',
     "component 'A' osp:StepSizeHint: attribute value='-0.01' must be a positive"),
])
def test_bad_experiment_times_and_steps_raise(tmp_path, old, new, text):
    with pytest.raises(SystemStructureError) as info:
        _read(tmp_path, BASE.replace(old, new, 1))
    assert str(info.value).startswith(f"{tmp_path / 'SystemStructure.ssd'}: {text}")


def test_a_negative_start_time_is_allowed(tmp_path):
    """FMI and SSP allow an experiment that starts before 0."""
    system = _read(tmp_path, BASE.replace('startTime="0"', 'startTime="-0.5"', 1))
    assert system.start_time == -0.5


def test_fixed_step_master_step_size_checked(tmp_path):
    text = BASE.replace('baseStepSize="0.001"', 'other="1"').replace(
        "<ssd:Connections>", '<ssd:SimulationInformation><ssd:FixedStepMaster description="m" stepSize="INF"/>'
                             '</ssd:SimulationInformation><ssd:Connections>', 1)
    with pytest.raises(SystemStructureError, match=r"FixedStepMaster: attribute stepSize='INF' is not a finite"):
        _read(tmp_path, text)


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


INVALID = [
    ('<ssd:Component name="B" source="b.fmu"/>', '<ssd:Component name="A" source="b.fmu"/>', "appears twice"),
    ('<ssd:Component name="B" source="b.fmu"/>', '<ssd:Component name="B"/>', "needs name and source"),
    ('<ssd:Component name="B" source="b.fmu"/>', '<ssd:Component name="B" source="b.fmu" type="x/y"/>',
     "not supported"),
    ('process="true"', 'process="maybe"', "is not true or false"),
    ('timeout="5"', 'timeout="-1"', "must be a positive number"),
    ('tolerance="1e-6"', 'tolerance="0"', r"component 'A' wc:Solver: tolerance='0' must be a positive finite number"),
    ('tolerance="1e-6"', 'tolerance="-1e-6"', r"component 'A' wc:Solver: tolerance='-1e-6' must be a positive"),
    ('startElement="A" ', "", "connections to the system's own connectors"),
    ("<ssd:System ", "<ssd:Systems ", "no ssd:System element"),
    ("<ssd:SystemStructureDescription", "<ssd:Other", "root element"),
    ('<ssd:Component name="B" source="b.fmu"/>', '<ssd:System name="n"/>', "nested"),
]


@pytest.mark.parametrize("old,new,text", INVALID)
def test_invalid_structures_raise(tmp_path, old, new, text):
    bad = BASE.replace(old, new, 1)
    if new.startswith("<ssd:Other"):
        bad = bad.replace("</ssd:SystemStructureDescription>", "</ssd:Other>")
    if new.startswith("<ssd:Systems"):
        bad = bad.replace("</ssd:System>", "</ssd:Systems>")
    assert bad != BASE
    with pytest.raises(SystemStructureError, match=text):
        _read(tmp_path, bad)


@settings(**SETTINGS)
@given(data=st.data())
def test_random_attribute_values_never_crash(tmp_path, data):
    """Any attribute replaced by any (XML-safe) text: read, or our error."""
    import re
    attrs = list(re.finditer(r'(\w+(?::\w+)?)="([^"]*)"', BASE))
    m = data.draw(st.sampled_from(attrs))
    value = data.draw(xml_text).replace('"', "").replace("&", "").replace("<", "")
    bad = BASE[:m.start(2)] + value + BASE[m.end(2):]
    try:
        _read(tmp_path, bad)
    except CosimError:
        pass


# ---- the connection checker ----------------------------------------------------------------------------

ENDS = {"gain": {"out": ["y"], "in": ["u"]}, "integrator": {"out": ["x", "step_count"], "in": ["u"]}}


@st.composite
def c_systems(draw, fmus, valid: bool):
    kinds = draw(st.lists(st.sampled_from(["gain", "integrator"]), min_size=1, max_size=5))
    s = SystemStructure(name="p", start_time=0.0, stop_time=0.01, base_step=draw(st.sampled_from([1e-3, 2e-3])))
    for i, k in enumerate(kinds):
        s.add_component(f"C{i}", fmus[k], step_size_hint=draw(st.none() | st.sampled_from([1e-3, 2e-3, 4e-3])))
    fed = set()
    for _ in range(draw(st.integers(0, 8))):
        a, b = draw(st.integers(0, len(kinds) - 1)), draw(st.integers(0, len(kinds) - 1))
        ka, kb = kinds[a], kinds[b]
        if valid:
            if (b, "u") in fed:
                continue
            out = "y" if ka == "gain" else "x"
            if kb == "integrator" and ka == "integrator":
                tr = (draw(finite), draw(finite))          # m -> m/s only with an explicit transformation
                s.connect(f"C{a}.{out}", f"C{b}.u", *tr)
            else:
                s.connect(f"C{a}.{out}", f"C{b}.u")
            fed.add((b, "u"))
        else:
            va = draw(st.sampled_from(ENDS[ka]["out"] + ENDS[ka]["in"] + ["k", "nope", "fault_mode"]))
            vb = draw(st.sampled_from(ENDS[kb]["in"] + ENDS[kb]["out"] + ["x0", "zz"]))
            ea = draw(st.sampled_from([f"C{a}", f"C{a}", "Missing"]))
            tr = draw(st.none() | st.tuples(finite, finite))
            s.connect(f"{ea}.{va}", f"C{b}.{vb}", *(tr or (None, None)))
    params = {}
    if valid:
        for i, k in enumerate(kinds):
            if draw(st.booleans()):
                params[f"C{i}.{'k' if k == 'gain' else 'x0'}"] = draw(finite)
    else:
        for _ in range(draw(st.integers(0, 3))):
            params[f"{draw(st.sampled_from(['C0', 'X']))}.{draw(st.sampled_from(['k', 'x0', 'y', 'u', 'q']))}"] = \
                draw(st.one_of(finite, st.text(max_size=5), st.booleans(), st.integers()))
    return s, params


@settings(**SETTINGS)
@given(data=st.data())
def test_checker_accepts_valid_systems(c_fmus, data):
    s, params = data.draw(c_systems(c_fmus, True))
    rep = check_system(s, overrides=params)
    assert rep.ok, [str(e) for e in rep.errors]
    assert len(rep.links) == len(s.connections)


@settings(**SETTINGS)
@given(data=st.data(), base=st.none() | st.floats(allow_nan=True, allow_infinity=True))
def test_checker_never_crashes(c_fmus, data, base):
    s, params = data.draw(c_systems(c_fmus, False))
    rep = check_system(s, overrides=params, base_step=base)
    try:
        rep.raise_if_errors()
    except SystemStructureError as e:
        assert str(e).startswith("system 'p' is not valid")
    for link in rep.links:          # what it accepts is consistent
        assert link.src.causality == "output" and link.dst.causality == "input"
        assert link.src.kind == link.dst.kind
        assert link.connection in s.connections
