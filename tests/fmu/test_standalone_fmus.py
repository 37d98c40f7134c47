"""The standalone FMUs of our five components (fmu/standalone/, the generated C in the FMI shells)
against the pythonfmu FMUs of the same components:

* the modelDescription: the pythonfmu FMU's, built by fmu/build.py and fmu/fmi3/build.py (the
  session's FMUs), minus what is Python's (guid/instantiationToken, generationTool and date,
  needsExecutionTool, FMI 2.0 SourceFiles), for FMI 2.0 CS and ME and FMI 3.0 CS; FMI 3.0 ME is
  the FMI 3.0 CS description with a ModelExchange element and the event indicators added;
* fmpy validate and simulate (its DefaultExperiment) of every kind;
* bad input (an out-of-range parameter, a fixed parameter while stepping, a NaN input, a step
  across the ShiftController's sample instant, a step at the wrong time): the same status and
  the same message as the pythonfmu FMU's;
* Model Exchange in FMPy's CVODE: the pythonfmu FMU's results bit for bit;
* the FMU state serialized mid-run continues bit for bit in a new instance; FMPy's source build;
* (slow) each component driven by the inputs recorded from the monolithic downshift, in FMPy:
  the outputs of the standalone FMU equal the pythonfmu FMU's bit for bit.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu.build import COMPONENTS, MODEL_EXCHANGE_COMPONENTS
from fmu.standalone.build import folder
from fmu.standalone.description import describe

import fmu_runs as fr

#: the FMU kinds of each component: (interface, FMI version)
KINDS = [(name, iface, v) for name in COMPONENTS for iface, v in (("cs", 2), ("cs", 3))] + \
        [(name, iface, v) for name in MODEL_EXCHANGE_COMPONENTS for iface, v in (("me", 2), ("me", 3))]
#: the attributes that are the build's, not the interface's
BUILD_ATTRIBUTES = ("guid", "instantiationToken", "generationTool", "generationDateAndTime", "needsExecutionTool")


def canonical(element) -> tuple:
    """An element as a comparable tree: tag, attributes (without the build's), children."""
    attrs = tuple(sorted((k, v) for k, v in element.attrib.items() if k not in BUILD_ATTRIBUTES))
    children = tuple(canonical(c) for c in element if c.tag != "SourceFiles")
    return element.tag, attrs, children


def description_of(path: Path):
    with zipfile.ZipFile(path) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def pythonfmu_path(built_fmus, name: str, interface: str, version: int) -> Path:
    return folder(next(iter(built_fmus.values())).parent, interface, version) / f"{name}.fmu"


@pytest.mark.parametrize("name,interface,version", [k for k in KINDS if k[1:] != ("me", 3)],
                         ids=lambda v: str(v))
def test_description_is_the_pythonfmu_fmus(built_fmus, me_fmus, name, interface, version):
    """The standalone description (as built, without its C) is the built pythonfmu FMU's."""
    from fmu.standalone.build import slave_class
    ours = describe(slave_class(name), interface, version).root
    theirs = description_of(pythonfmu_path(built_fmus, name, interface, version))
    assert canonical(ours) == canonical(theirs)
    for tag in ("ModelExchange", "CoSimulation"):
        element = ours.find(tag)
        if element is not None and element.get("needsExecutionTool") is not None:
            assert element.get("needsExecutionTool") == "false"


@pytest.mark.parametrize("name", MODEL_EXCHANGE_COMPONENTS)
def test_fmi3_model_exchange_description_is_the_co_simulation_one_with_indicators(name):
    from fmu.standalone.build import slave_class
    cs, me = describe(slave_class(name), "cs", 3).root, describe(slave_class(name), "me", 3).root
    assert me.find("CoSimulation") is None and me.find("ModelExchange").get("modelIdentifier") == name
    cs_vars, me_vars = list(cs.find("ModelVariables")), list(me.find("ModelVariables"))
    assert [canonical(v) for v in me_vars[:len(cs_vars)]] == [canonical(v) for v in cs_vars]
    indicators = me_vars[len(cs_vars):]
    events = [e.get("valueReference") for e in me.find("ModelStructure") if e.tag == "EventIndicator"]
    assert events == [v.get("valueReference") for v in indicators]
    assert all(v.get("name").startswith("event_indicator.") and v.get("causality") == "local" for v in indicators)
    assert len(indicators) == slave_class(name)(instance_name="x", resources=None).flat.n_events
    others = [canonical(e) for e in me.find("ModelStructure") if e.tag != "EventIndicator"]
    assert others == [canonical(e) for e in cs.find("ModelStructure")]


@pytest.mark.parametrize("name,interface,version", KINDS, ids=lambda v: str(v))
def test_validates_and_simulates(standalone_fmus, name, interface, version):
    path = folder(standalone_fmus, interface, version) / f"{name}.fmu"
    assert validate_fmu(str(path)) == []
    result = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange" if interface == "me" else "CoSimulation",
                               stop_time=0.05)
    assert result["time"][-1] == pytest.approx(0.05)
    for column in result.dtype.names:
        assert np.all(np.isfinite(result[column])), column


@pytest.mark.slow
@pytest.mark.parametrize("name", COMPONENTS)
def test_recorded_downshift_inputs_give_the_pythonfmu_outputs_bit_for_bit(built_fmus, standalone_fmus,
                                                                          downshift_reference, name):
    step = 1e-3 if name == "ShiftController" else 1e-4
    n = fr.n_steps_of(downshift_reference, step)
    inputs = fr.recorded_inputs(downshift_reference, name, step, n)
    outputs = fr.output_names(built_fmus[name])
    theirs = fr.run_fmpy(built_fmus[name], inputs, step, n, outputs)
    ours = fr.run_fmpy(standalone_fmus / f"{name}.fmu", inputs, step, n, outputs)
    for column in outputs:
        assert np.array_equal(ours.outputs[column], theirs.outputs[column]), column


def _errors_of(path: Path, action) -> tuple[int, list[str]]:
    """(the status of the failing call, the error messages) of ``action(instance)`` in FMPy."""
    with fr.FmpyInstance(path, "probe") as inst:
        try:
            action(inst)
            status = 0
        except FMICallException as exc:
            status = exc.status
        return status, [m.message for m in inst.errors()]


#: bad input of each kind, as the pythonfmu FMUs refuse it: (component, what is done)
BAD_INPUT = {
    "out-of-range parameter": ("Vehicle", lambda inst: inst.set({"vehicle_mass": -1.0})),
    "fixed parameter while stepping": ("Vehicle", lambda inst: (inst.initialize(), inst.set({"vehicle_mass": 1e4}))),
    "NaN input": ("Gearset", lambda inst: (inst.initialize(), inst.set({"motor_torque": float("nan")}),
                                           inst.fmu.doStep(0.0, 1e-4))),
    "step across a sample instant": ("ShiftController", lambda inst: (inst.initialize(), inst.fmu.doStep(0.0, 1.5e-3))),
    "doStep at the wrong time": ("Motor", lambda inst: (inst.initialize(), inst.fmu.doStep(0.5, 1e-4))),
}


@pytest.mark.parametrize("case", BAD_INPUT)
def test_bad_input_gives_the_pythonfmu_fmus_error(built_fmus, standalone_fmus, case):
    """The same status (fmi2Error) and the same message, naming the variable or the block."""
    name, action = BAD_INPUT[case]
    theirs = _errors_of(built_fmus[name], action)
    ours = _errors_of(standalone_fmus / f"{name}.fmu", action)
    assert theirs[0] == 3 and theirs[1], theirs
    assert ours == theirs


def synthetic_inputs(path: Path, n: int, step: float) -> dict[str, np.ndarray]:
    """Smooth inputs about an operating point of each unit, inside the declared ranges."""
    scale = {"rad/s": 300.0, "rad/s2": 20.0, "N.m": 80.0, "N.m/s": 500.0, "N": 2000.0, "Pa": 1.5e6, "m": 1e-3,
             "m/s": 1e-2, "1": 0.6}
    t = np.arange(n + 1) * step
    out = {}
    for i, v in enumerate(x for x in fmpy.read_model_description(str(path)).modelVariables if x.causality == "input"):
        values = scale.get(v.unit or "1", 1.0) * (0.6 + 0.3 * np.sin(2 * np.pi * 40.0 * t + i))
        out[v.name] = np.clip(values, float(v.min) if v.min is not None else -np.inf,
                              float(v.max) if v.max is not None else np.inf)
    return out


@pytest.mark.parametrize("name", COMPONENTS)
def test_fmu_state_serialized_mid_run_continues_bit_for_bit_in_a_new_instance(standalone_fmus, name):
    path = standalone_fmus / f"{name}.fmu"
    step = 1e-3 if name == "ShiftController" else 1e-4
    n, k = 60, 30
    inputs = synthetic_inputs(path, n, step)
    outputs = fr.output_names(path)
    whole = fr.run_fmpy(path, inputs, step, n, outputs, save_states_at=[k])
    tail = fr.run_fmpy(path, {c: v[k:] for c, v in inputs.items()}, step, n - k, outputs, k0=k,
                       warm_start=(whole.states[k], k * step))
    for column in outputs:
        assert np.array_equal(tail.outputs[column], whole.outputs[column][k:]), column


@pytest.mark.parametrize("name,interface,version", [("Gearset", "cs", 2), ("Vehicle", "me", 3)], ids=str)
def test_fmpy_source_build_gives_the_shipped_results(standalone_fmus, tmp_path, name, interface, version):
    """sources/ of a component FMU built by FMPy (CMake, the host's compiler) into a binary of its
    own: the results of the shipped binary, bit for bit (the Gearset with its stick/slip events)."""
    from fmpy import extract
    from fmpy.build import build_platform_binary
    path = folder(standalone_fmus, interface, version) / f"{name}.fmu"
    fmi_type = "ModelExchange" if interface == "me" else "CoSimulation"
    shipped = fmpy.simulate_fmu(str(path), fmi_type=fmi_type, stop_time=0.05)
    root = Path(extract(str(path), str(tmp_path / "unpacked")))
    for binary in (root / "binaries").glob("*/*"):
        binary.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(str(root), build_dir=str(tmp_path / "cmake"))
    rebuilt = fmpy.simulate_fmu(str(root), fmi_type=fmi_type, stop_time=0.05)
    for column in shipped.dtype.names:
        assert np.array_equal(shipped[column], rebuilt[column]), column


@pytest.mark.parametrize("name", MODEL_EXCHANGE_COMPONENTS)
def test_model_exchange_in_fmpy_gives_the_pythonfmu_results_bit_for_bit(me_fmus, standalone_fmus, name):
    """FMPy's CVODE over the FMI 2.0 Model Exchange FMU, with the same inputs: the standalone FMU
    answers every call as the pythonfmu FMU does, so the whole run is the same, bit for bit."""
    path = folder(standalone_fmus, "me", 2) / f"{name}.fmu"
    inputs = synthetic_inputs(path, 200, 1e-4)
    signals = np.zeros(201, dtype=[("time", float)] + [(n, float) for n in inputs])
    signals["time"] = np.arange(201) * 1e-4
    for n, values in inputs.items():
        signals[n] = values
    args = dict(fmi_type="ModelExchange", stop_time=0.02, output_interval=1e-4, input=signals)
    theirs = fmpy.simulate_fmu(str(me_fmus[name]), **args)
    ours = fmpy.simulate_fmu(str(path), **args)
    for column in theirs.dtype.names:
        assert np.array_equal(ours[column], theirs[column]), column


@pytest.mark.parametrize("name,interface,version", KINDS, ids=lambda v: str(v))
def test_no_python_in_the_binary(standalone_fmus, tmp_path, name, interface, version):
    """ldd names no libpython, no Py* symbol is undefined: the FMU needs nothing but a C runtime."""
    import subprocess
    with zipfile.ZipFile(folder(standalone_fmus, interface, version) / f"{name}.fmu") as z:
        (inside,) = [n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so")]
        binary = Path(z.extract(inside, tmp_path))
    ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, timeout=30)
    assert ldd.returncode == 0 and "python" not in ldd.stdout.lower(), ldd.stdout
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True, timeout=30)
    assert nm.returncode == 0 and not [s for s in nm.stdout.split() if s.startswith("Py")], nm.stdout
