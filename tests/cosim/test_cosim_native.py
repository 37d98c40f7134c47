"""The compiled stepping loop (cosim.native) against the Python loop: the same results bit for bit.

Every test runs a system twice, ``native=False`` (the reference) and ``native=True``, and compares
the recorded tables with ``numpy.array_equal`` (and the errors, statuses and files on disk).
Statuses the C test FMUs never return (fmi2Warning, a failing fmi2SetReal) are injected by
replacing a slave's prepared fmi2 function with a ctypes callback that wraps the real one: both
loops call the same function pointer.
"""
import ctypes
import json
import logging
import subprocess
import sys

import numpy as np
import pytest

from cfmu_build import (COMMON, FMI_HEADERS, chain_system, gain_loop_system,
                        oscillator_system, vehicle_system)

import fmpy
from cosim import Execution, FMIStatusError, NonFiniteError, SystemStructure, read_timeseries, run
from cosim.execution import NativeEngineError
from cosim.native import extension
from cosim.fmi.slave import FMUSlave

needs_native = pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))


def both(make, **options):
    """(Python result, native result) of the system ``make()`` run with ``options``."""
    out = []
    for native in (False, True):
        r = run(make(), native=native, **options)
        assert r.info["engine"] == ("native" if native else "python")
        out.append(r)
    return out


def identical(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal values (NaN equal to NaN) and the same bits."""
    return np.array_equal(a, b, equal_nan=True) and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_same(py, nat):
    assert nat.columns == py.columns and nat.status == py.status
    assert nat.steps == py.steps and nat.end_time == py.end_time
    assert identical(py.table.data, nat.table.data)
    for key in ("rows", "feedthrough_sweeps_made", "terminated_by", "steps"):
        assert nat.info[key] == py.info[key], key



# ---- the same results ------------------------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("feedthrough", ["none", "refresh"])
@needs_native
def test_chain_with_multiples_and_transformation(c_fmus, algorithm, feedthrough):
    """Step multiples (G every 2, then 3 and 4 base steps: period 12) and a LinearTransformation."""
    assert_same(*both(lambda: chain_system(c_fmus, stop_time=0.2), algorithm=algorithm, feedthrough=feedthrough))

    def odd():
        s = chain_system(c_fmus, stop_time=0.1)
        s.component("G").step_size_hint = 3e-3
        s.component("H").step_size_hint = 4e-3
        return s
    py, nat = both(odd, algorithm=algorithm, feedthrough=feedthrough, record=["A.x", "G.y", "B.x", "H.y"])
    assert_same(py, nat)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@needs_native
def test_record_every_and_interactive_stepping(c_fmus, algorithm):
    assert_same(*both(lambda: chain_system(c_fmus, stop_time=0.1), algorithm=algorithm, record_every=7))
    tables = []
    for native in (False, True):
        ex = Execution(chain_system(c_fmus, stop_time=0.05), algorithm=algorithm, record_every=4, native=native)
        ex.step(10)                       # a row at the bound of the call, as in the Python loop
        ex.step(3)
        tables.append(ex.run().table.data)
    assert identical(*tables) and len(tables[0]) == 16      # 0, 4, 8, 10, 12, 13, 16, ..., 48, 50


@needs_native
def test_more_rows_than_one_block(c_fmus):
    """12 000 rows: the recorder's block of 4096 rows fills three times."""
    py, nat = both(lambda: chain_system(c_fmus, stop_time=12.0))
    assert_same(py, nat)
    assert len(nat.time) == 12001


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("options", [{}, {"feedthrough_sweeps": 1}, {"feedthrough_tolerance": 1e-13},
                                     {"feedthrough_tolerance": 1e-3}, {"feedthrough_tolerance": 0.0}])
@needs_native
def test_feedthrough_refresh_on_an_algebraic_loop(c_fmus, algorithm, options):
    py, nat = both(lambda: gain_loop_system(c_fmus), algorithm=algorithm, feedthrough="refresh",
                   initialization="libcosim", **options)
    assert_same(py, nat)
    assert nat.info["feedthrough_sweeps_made"] > 0


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("feedthrough", ["none", "refresh"])
@needs_native
def test_oscillator_with_a_step_multiple(c_fmus, algorithm, feedthrough):
    def make():
        s = oscillator_system(c_fmus, 0.01, stop_time=2.0)
        s.component("M2").step_size_hint = 0.03
        return s
    assert_same(*both(make, algorithm=algorithm, feedthrough=feedthrough))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("feedthrough", ["none", "refresh"])
@needs_native
def test_vehicle_with_unit_conversions(c_fmus, algorithm, feedthrough):
    """rpm -> rad/s and km/h -> m/s converted by the declared units; the controller every 10 steps."""
    py, nat = both(lambda: vehicle_system(c_fmus, stop_time=0.5), algorithm=algorithm, feedthrough=feedthrough,
                   record=["*", "Cruise.shaft_speed", "Cruise.vehicle_speed"])
    assert_same(py, nat)
    assert any("converting" in n or "rpm" in n for n in nat.info["unit_conversions"])


@needs_native
def test_start_time_and_a_step_that_is_not_whole_nanoseconds(c_fmus):
    """t_k = t0 + k h in floating point (the base step 1/3 ms is not a whole number of nanoseconds)."""
    def make():
        s = chain_system(c_fmus, stop_time=0.3, base_step=1e-3 / 3)
        s.start_time = 0.25
        for c in s.components:
            c.step_size_hint = None
        return s
    py, nat = both(make, algorithm="gauss-seidel", feedthrough="refresh")
    assert_same(py, nat)
    assert nat.time[0] == 0.25


INTBOOL_C = r"""
/* Integer and Boolean ports: count = (count + n_in + inc) % 1000 at each step (no feedthrough),
 * flag = b_in xor (count odd) (feedthrough of b_in), y = 2 u + count (feedthrough of u). */
#define MODEL_GUID "{0b6a6f52-1f0e-4d0c-9a3e-5d2b7c9e1a01}"
#define NR 3
#define NI 4
#define NB 2
#define VR_FAULT_TIME 0
#define VR_FAULT_MODE 0
#include "cfmu.h"
static void model_defaults(Instance *c) { c->d.i[3] = 1; }
static void model_initial(Instance *c) { c->d.i[2] = 0; }
static void model_outputs(Instance *c) {
    c->d.b[1] = c->d.b[0] ^ (c->d.i[2] & 1);
    c->d.r[2] = 2.0 * c->d.r[1] + c->d.i[2];
}
static void model_step(Instance *c, double t, double h) {
    (void)t; (void)h; c->d.i[2] = (c->d.i[2] + c->d.i[1] + c->d.i[3]) % 1000;
}
static void model_nan(Instance *c) { c->d.r[2] = NAN; }
"""

INTBOOL_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="intbool" guid="{0b6a6f52-1f0e-4d0c-9a3e-5d2b7c9e1a01}"
    generationTool="tests/cosim/test_cosim_native.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="intbool" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <ScalarVariable name="fault_time" valueReference="0" causality="parameter" variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fault_mode" valueReference="0" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="n_in" valueReference="1" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="2" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="inc" valueReference="3" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="b_in" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="9" dependencies="8"/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="module")
def intbool_fmu(tmp_path_factory):
    """A C FMU with Integer and Boolean inputs and outputs (built here from cfmu.h)."""
    import zipfile
    tmp = tmp_path_factory.mktemp("intbool")
    (tmp / "intbool.c").write_text(INTBOOL_C)
    lib = tmp / ("intbool" + fmpy.sharedLibraryExtension)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", f"-I{FMI_HEADERS}", f"-I{COMMON}", "-o", str(lib),
                    str(tmp / "intbool.c"), "-lm"], check=True, capture_output=True)
    fmu = tmp / "intbool.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", INTBOOL_XML)
        zf.write(lib, f"binaries/{fmpy.platform}/{lib.name}")
    return fmu


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("feedthrough", ["none", "refresh"])
@needs_native
def test_integer_and_boolean_connections(c_fmus, intbool_fmu, algorithm, feedthrough):
    def make():
        s = SystemStructure(name="intbool", start_time=0.0, stop_time=0.2, base_step=1e-3)
        s.add_component("I", c_fmus["integrator"], parameters={"x0": 1.0})
        s.add_component("A", intbool_fmu, parameters={"inc": 1})
        s.add_component("B", intbool_fmu, parameters={"inc": 3}, step_size_hint=2e-3)
        s.connect("I.x", "A.u")
        s.connect("A.count", "B.n_in")
        s.connect("B.count", "A.n_in")
        s.connect("A.flag", "B.b_in")
        s.connect("A.y", "B.u", factor=0.5, offset=-1.0)
        return s
    py, nat = both(make, algorithm=algorithm, feedthrough=feedthrough, record=["*", "I.step_count", "B.b_in"])
    assert_same(py, nat)
    assert len(set(nat["B.count"])) > 10 and set(nat["B.flag"]) == {0.0, 1.0}
    assert nat.table.types["I.step_count"] == "Integer" and nat.table.types["A.flag"] == "Boolean"


# ---- faults ----------------------------------------------------------------------------------------------

def _faulty(fmus, component, mode, fault_time=0.02, **hints):
    s = chain_system(fmus, stop_time=0.05)
    s.set_parameter(f"{component}.fault_mode", mode)
    s.set_parameter(f"{component}.fault_time", fault_time)
    for name, hint in hints.items():
        s.component(name).step_size_hint = hint
    return s


def _failed_runs(make, tmp_path, error, **options):
    """Both engines on ``make()`` into tmp_path/python and tmp_path/native; the errors they raise
    must be the same, as must be the files on disk."""
    errors = []
    for engine in ("python", "native"):
        with pytest.raises(error) as info:
            run(make(), native=engine == "native", output_dir=tmp_path / engine, **options)
        errors.append(info.value)
    py, nat = errors
    assert str(nat) == str(py) and (nat.component, nat.variable, nat.time) == (py.component, py.variable, py.time)
    _same_on_disk(tmp_path)
    return nat


def _same_on_disk(tmp_path):
    for name in ("timeseries.parquet", "timeseries.csv"):
        a, b = (read_timeseries(tmp_path / engine / name) for engine in ("python", "native"))
        assert a.columns == b.columns and identical(a.data, b.data), name
    a, b = (json.loads((tmp_path / engine / "run.json").read_text()) for engine in ("python", "native"))
    assert (a["engine"], b["engine"]) == ("python", "native")
    for key in ("status", "error", "end_time", "steps", "rows", "terminated_by", "feedthrough_sweeps_made"):
        assert a[key] == b[key], key


@pytest.mark.parametrize("record_every", [1, 10])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@needs_native
def test_nan_stops_at_the_step_that_made_it(c_fmus, tmp_path, record_every, algorithm):
    e = _failed_runs(lambda: _faulty(c_fmus, "A", 5, 0.015), tmp_path, NonFiniteError, algorithm=algorithm,
                     record_every=record_every)
    assert str(e) == "component 'A': output 'x' is nan at t = 0.016 s"
    times = read_timeseries(tmp_path / "native").time
    assert times[-1] == pytest.approx(0.016 if record_every == 1 else 0.01)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@needs_native
def test_nan_through_the_feedthrough_refresh(c_fmus, tmp_path, algorithm):
    """A.x becomes NaN in the step from 0.015 s, with the refresh at every communication point."""
    e = _failed_runs(lambda: _faulty(c_fmus, "A", 5, 0.015), tmp_path, NonFiniteError, algorithm=algorithm,
                     feedthrough="refresh")
    assert str(e) == "component 'A': output 'x' is nan at t = 0.016 s"
    assert read_timeseries(tmp_path / "native").time[-1] == pytest.approx(0.016)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("mode,status", [(1, "fmi2Error"), (2, "fmi2Fatal"), (3, "fmi2Discard")])
@needs_native
def test_fmi_errors_from_do_step(c_fmus, tmp_path, algorithm, mode, status):
    e = _failed_runs(lambda: _faulty(c_fmus, "B", mode), tmp_path, FMIStatusError, algorithm=algorithm)
    assert f"component 'B': fmi2DoStep returned {status} at t = 0.02 s (base step 20)" in str(e)
    assert "inputs: u=" in str(e) and "injected" in str(e)
    assert e.function == "fmi2DoStep" and len(read_timeseries(tmp_path / "native")) == 21


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("component", ["A", "G", "H"])
@needs_native
def test_termination(c_fmus, tmp_path, algorithm, component):
    """fmi2Discard + fmi2Terminated: the run ends cleanly at the start of the refused step."""
    results = []
    for engine in ("python", "native"):
        results.append(run(_faulty(c_fmus, component, 4, 0.031), native=engine == "native", algorithm=algorithm,
                           output_dir=tmp_path / engine, record_every=7, feedthrough="refresh"))
    assert_same(*results)
    assert results[1].status == "terminated" and results[1].info["terminated_by"] == component
    _same_on_disk(tmp_path)


def _wrap_do_step(slave: FMUSlave, status_at):
    """Replace the slave's fmi2DoStep by one that returns ``status_at(t)`` (when not None) after
    the real step."""
    real = slave.binding.do_step_f

    @ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
    def do_step(comp, t, h, flag):
        st = real(comp, t, h, flag)
        forced = status_at(t)
        return st if forced is None else forced
    slave.binding.do_step_f = do_step
    return do_step


def _wrap_set_real(slave: FMUSlave, status_at):
    """Replace the slave's batched fmi2SetReal of its inputs by one that returns ``status_at(t)``
    (t: the FMU's time, fmi2LastSuccessfulTime) after the real call."""
    f, vr, n, ptr, kind, vrs, buf = slave.binding.writers[0]
    from fmpy.fmi2 import fmi2LastSuccessfulTime

    def clock():
        t = ctypes.c_double()
        slave.binding.f["fmi2GetRealStatus"](slave.binding.comp, fmi2LastSuccessfulTime, ctypes.byref(t))
        return t.value

    @ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                      ctypes.POINTER(ctypes.c_double))
    def set_real(comp, refs, count, values):
        st = f(comp, refs, count, values)
        forced = status_at(clock())
        return st if forced is None else forced
    slave.binding.writers[0] = (set_real, vr, n, ptr, kind, vrs, buf)
    return set_real


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _run_wrapped(make, native, wrap, **options):
    """(result, warnings logged) of a run whose slaves ``wrap(execution)`` changed after prepare."""
    ex = Execution(make(), native=native, **options)
    ex.prepare()
    keep = wrap(ex)
    handler = _Collect()
    logger = logging.getLogger("cosim")       # a handler of its own: the CLI tests stop propagation
    logger.addHandler(handler)
    try:
        result = ex.run(raise_errors=False)
    finally:
        logger.removeHandler(handler)
    del keep
    assert result.info["engine"] == ("native" if native else "python")
    return result, handler.messages


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@needs_native
def test_warnings_let_the_run_go_on(c_fmus, algorithm):
    """fmi2Warning from fmi2DoStep and fmi2SetReal is logged and the run goes on, in both loops."""
    def wrap(ex):
        g, h = ex.slaves[1], ex.slaves[3]
        return (_wrap_do_step(g, lambda t: 1 if 0.01 <= t < 0.02 else None),
                _wrap_set_real(h, lambda t: 1 if 0.005 <= t < 0.008 else None))
    runs = [_run_wrapped(lambda: chain_system(c_fmus, stop_time=0.05), native, wrap,
                         algorithm=algorithm, feedthrough="refresh") for native in (False, True)]
    (py, py_log), (nat, nat_log) = runs
    assert_same(py, nat)
    assert nat.status == "completed" and nat_log == py_log
    assert "fmi2DoStep returned fmi2Warning at t = 0.01 s" in nat_log
    assert "fmi2SetReal returned fmi2Warning" in nat_log


@needs_native
def test_an_error_from_set_real(c_fmus):
    def wrap(ex):
        return (_wrap_set_real(ex.slaves[3], lambda t: 3 if t >= 0.02 else None),)
    (py, _), (nat, _) = [_run_wrapped(lambda: chain_system(c_fmus, stop_time=0.05), native, wrap)
                         for native in (False, True)]
    assert_same(py, nat)
    assert str(nat.error) == str(py.error) and nat.status == "failed"
    assert "component 'H': fmi2SetReal returned fmi2Error for variable u at t = 0.02 s (base step 20)" in str(nat.error)


THREADLOG_RUN = """
import logging, sys
from cosim import SystemStructure, run
logging.basicConfig(level=logging.DEBUG, format="%(message)s")
s = SystemStructure(name="t", start_time=0.0, stop_time=0.01, base_step=1e-3)
s.add_component("T", sys.argv[1], parameters={"crash_mode": 6})
r = run(s, native=True, record=["T.x"])
print("engine", r.info["engine"], "status", r.status, "steps", r.steps)
"""


@needs_native
def test_an_fmu_logging_from_its_own_thread_does_not_deadlock(c_fmus):
    """The compiled loop releases the GIL while the FMUs step (as ctypes does around each call):
    an FMU whose doStep waits for a thread of its own that calls the host's logger (FMPy's
    logger is a Python callback) runs, instead of waiting forever for the GIL."""
    done = subprocess.run([sys.executable, "-c", THREADLOG_RUN, str(c_fmus["hostile"])],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "engine native status completed steps 10" in done.stdout
    assert done.stderr.count("from a thread of the FMU") == 10


def test_loop_refuses_to_run_without_its_program():
    """Loop.run on a Loop that was never initialized, or whose program was refused, raises
    instead of dividing by zero or following null pointers."""
    from cosim.native import _loop
    rows = np.zeros((4, 1))
    blank = _loop.Loop.__new__(_loop.Loop)
    with pytest.raises(RuntimeError, match="program was not read"):
        blank.run(0, 1, 1, 1, False, rows.ctypes.data, 4)
    refused = _loop.Loop.__new__(_loop.Loop)
    with pytest.raises((TypeError, ValueError)):
        refused.__init__(np.zeros(3, dtype=np.int64), np.zeros(4), lambda *a: True)
    with pytest.raises(RuntimeError, match="program was not read"):
        refused.run(0, 1, 1, 1, False, rows.ctypes.data, 4)


# ---- choosing the engine ---------------------------------------------------------------------------------

@needs_native
def test_native_true_with_an_isolated_component_says_why_not(c_fmus, tmp_path):
    with pytest.raises(NativeEngineError, match=r"cannot run this system: component 'G' runs in its own worker "
                                                r"process \(isolated\)"):
        run(chain_system(c_fmus, stop_time=0.01), native=True, isolate="G", output_dir=tmp_path)
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "failed"
    r = run(chain_system(c_fmus, stop_time=0.01), isolate="G")            # auto: Python
    assert r.info["engine"] == "python" and "isolated" in r.info["engine_note"]
    with pytest.raises(NativeEngineError, match="linear extrapolation runs in Python only"):
        run(chain_system(c_fmus, stop_time=0.01), native=True, extrapolation="linear")


@needs_native
def test_wrapped_slaves_run_in_python(c_fmus):
    class Timed(FMUSlave):
        def do_step(self, t, h):
            return super().do_step(t, h)
    r = run(chain_system(c_fmus, stop_time=0.01), slave_factory=Timed)
    assert r.info["engine"] == "python" and "Timed overrides FMUSlave.do_step" in r.info["engine_note"]
    assert run(chain_system(c_fmus, stop_time=0.01)).info["engine"] == "native"
    assert run(chain_system(c_fmus, stop_time=0.01), native=False).info["engine_note"] == "native=False"
    with pytest.raises(ValueError, match="native must be True, False or 'auto'"):
        Execution(chain_system(c_fmus), native="yes")


@pytest.mark.parametrize("engine", ["native", "python"])
@needs_native
def test_cli_engine(c_fmus, tmp_path, capsys, engine):
    from cosim.cli import main
    chain_system(c_fmus).write_ssd(tmp_path / "chain")
    assert main(["run", str(tmp_path / "chain"), "--engine", engine, "--output", str(tmp_path / "r"),
                 "--verbose"]) == 0
    assert f"stepping loop: {engine}" in capsys.readouterr().out
    assert json.loads((tmp_path / "r" / "run.json").read_text())["engine"] == engine
    assert main(["run", str(tmp_path / "chain"), "--engine", "native", "--isolate", "G",
                 "--output", str(tmp_path / "r2")]) == 1
    assert "cannot run this system: component 'G' runs in its own worker process" in capsys.readouterr().err


# ---- the application: the five pythonfmu FMUs of the downshift ----------------------------------------

@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@needs_native
def test_downshift_fmus(built_fmus, algorithm):
    """30 ms of the co-simulated downshift (pythonfmu FMUs, the ShiftController every 10 base steps,
    the feedthrough refresh of the application) in both loops."""
    from wetclutch import cosimulation
    fmu_dir = next(iter(built_fmus.values())).parent
    make = lambda: cosimulation.load_system("downshift", fmu_dir)   # noqa: E731
    params = cosimulation.component_parameters(make(), {})
    py, nat = both(make, step_size=1e-4, stop_time=0.03, algorithm=algorithm, feedthrough="refresh",
                   parameters=params, record=["*"])
    assert_same(py, nat)
    assert nat.info["feedthrough_sweeps_made"] > 300


def test_without_the_extension(c_fmus, monkeypatch):
    """auto runs Python and says why; native=True refuses, naming the missing extension."""
    import cosim.native.plan as plan
    monkeypatch.setattr(plan, "extension", lambda: (None, "the extension cosim.native._loop is not built"))
    r = run(chain_system(c_fmus, stop_time=0.01))
    assert r.info["engine"] == "python" and r.info["engine_note"] == "the extension cosim.native._loop is not built"
    with pytest.raises(NativeEngineError, match="cannot run this system: the extension cosim.native._loop is not"):
        run(chain_system(c_fmus, stop_time=0.01), native=True)
