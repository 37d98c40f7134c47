"""The standalone FMUs of our five components (fmu/standalone/, the generated C in the FMI shells)
against the pythonfmu FMUs of the same components:

* the modelDescription: the pythonfmu FMU's, built by fmu/build.py and fmu/fmi3/build.py (the
  session's FMUs), minus what is Python's (guid/instantiationToken, generationTool and date,
  needsExecutionTool, FMI 2.0 SourceFiles), for FMI 2.0 CS and ME and FMI 3.0 CS; FMI 3.0 ME is
  the FMI 3.0 CS description with a ModelExchange element and the event indicators added;
* fmpy validate and simulate (its DefaultExperiment) of every kind;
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
