"""cosim.fmi.fmpy_prototypes: FMPy's FMU classes declaring their C prototypes once per process
give every FMU's library functions exactly the prototypes FMPy's own class declares, for FMI 2.0
and 3.0, Co-Simulation and Model Exchange, and the FMU runs with them."""
from __future__ import annotations

import ctypes

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

import cfmu3_build
import cfmu3_me_build
import cfmu_me_build
from cosim.fmi import fmpy_prototypes
from cosim.fmi.fmpy_prototypes import fmpy_class

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus                # the session fixtures
c_me_fmus = cfmu_me_build.c_me_fmus
c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus

CASES = [("c_fmus", "gain", FMU2Slave), ("c_me_fmus", "harmonic", FMU2Model),
         ("c_fmi3_fmus", "gain3", FMU3Slave), ("c_fmi3_me_fmus", "harmonic3", FMU3Model)]


def _load(cls, fmu, tmp_path, tag):
    md = read_model_description(str(fmu))
    interface = md.coSimulation or md.modelExchange
    return cls(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path / tag)),
               modelIdentifier=interface.modelIdentifier, instanceName=tag)


def _prototypes(fmu) -> dict:
    return {name: (f.__name__, list(f.argnames), tuple(f.argtypes), f.restype) for name, f in fmu._functions.items()}


@pytest.mark.parametrize("fixture, name, base", CASES, ids=[c[2].__name__ for c in CASES])
def test_each_instance_gets_fmpys_own_prototypes(request, tmp_path, fixture, name, base):
    fmu = request.getfixturevalue(fixture)[name]
    plain = _load(base, fmu, tmp_path, "plain")
    cls = fmpy_class(base)
    assert cls is fmpy_class(base) and issubclass(cls, base) and cls.__name__ == base.__name__
    loaded = [_load(cls, fmu, tmp_path, f"cached{i}") for i in range(3)]   # the first may make the table
    assert base in fmpy_prototypes._PROTOTYPES
    expected = _prototypes(plain)
    assert len(expected) > 20 and all(n.startswith("fmi" + base.__name__[3]) for n in expected)
    for f in loaded:
        assert _prototypes(f) == expected
        for fname, cfun in f._functions.items():         # the instance's own library, not another's
            assert ctypes.cast(cfun, ctypes.c_void_p).value == \
                ctypes.cast(getattr(f.dll, cfun.__name__), ctypes.c_void_p).value
    assert ctypes.cast(loaded[1]._functions[next(iter(expected))], ctypes.c_void_p).value != \
        ctypes.cast(loaded[2]._functions[next(iter(expected))], ctypes.c_void_p).value
    for f in (plain, *loaded):
        f.freeLibrary()


def test_a_gain_loaded_from_the_table_runs(c_fmus, tmp_path):
    """y = k u of the C gain (k = 2), through FMPy's calls on prototypes of the table."""
    cls = fmpy_class(FMU2Slave)
    for tag in ("first", "second"):
        s = _load(cls, c_fmus["gain"], tmp_path, tag)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        s.setReal([1], [1.25])
        s.doStep(0.0, 1e-3)
        assert s.getReal([2]) == [2.5]
        s.terminate()
        s.freeInstance()
        s.freeLibrary()


def test_a_library_lacking_a_function_fails_as_under_fmpy(c_fmus, tmp_path, monkeypatch):
    cls = fmpy_class(FMU2Slave)
    _load(cls, c_fmus["gain"], tmp_path, "first").freeLibrary()
    table = fmpy_prototypes._PROTOTYPES[FMU2Slave]
    monkeypatch.setitem(fmpy_prototypes._PROTOTYPES, FMU2Slave, (*table, ("fmi2Missing", "fmi2Missing", (), (), None)))
    with pytest.raises(AttributeError, match="fmi2Missing"):
        _load(cls, c_fmus["gain"], tmp_path, "second")
