"""FMI 3.0 Co-Simulation components in the compiled stepping loop (cosim.native) against the
Python loop: the same results bit for bit, the same errors, warnings, events and termination.

Every test runs a system with ``native=False`` (the reference) and ``native=True`` and compares
the recorded tables with ``numpy.array_equal`` on their bytes. The C FMI 3.0 test FMUs
(tests/cfmus3/) cover every numeric type with its conversion (Float32 rounding, the narrower
integers, Boolean, Int64/UInt64 bits, Enumeration), arrays, event handling in Event Mode and
terminateSimulation; statuses and flags they never return (fmi3Warning, an early return, a
failing fmi3GetFloat64) are injected by replacing a slave's prepared fmi3 function with a ctypes
callback around the real one, which both loops then call.
"""
import ctypes
import logging

import numpy as np
import pytest

import cfmu3_build
from cfmu_build import chain_system
from cosim import Execution, SystemStructure, run
from cosim.native import extension

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus     # the session fixture

pytestmark = pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))

NUMERIC = ["float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "boolean",
           "enumeration"]


def both(make, **options):
    """(Python result, native result) of the system ``make()``."""
    out = []
    for native in (False, True):
        r = run(make(), native=native, **options)
        assert r.info["engine"] == ("native" if native else "python"), r.info.get("engine_note")
        out.append(r)
    return out


def assert_same(py, nat):
    assert nat.columns == py.columns and nat.status == py.status
    assert nat.steps == py.steps and nat.end_time == py.end_time
    assert py.table.data.shape == nat.table.data.shape and py.table.data.tobytes() == nat.table.data.tobytes()
    for key in ("rows", "feedthrough_sweeps_made", "terminated_by", "steps"):
        assert nat.info[key] == py.info[key], key


def _numeric(component: str) -> list[str]:
    """The numeric outputs of a types3 component (String and Binary are recorded in Python only)."""
    return [f"{component}.y_{t}" for t in NUMERIC]


def _all_types(fmus):
    """A.y_<type> -> B.u_<type> for every numeric type, the 64-bit ones at the ends of their ranges;
    A's Float64 and Int32 inputs from events3 (x and the number of events), which change."""
    s = SystemStructure(name="all", start_time=0.0, stop_time=2.0, base_step=0.125)
    s.add_component("E", fmus["events3"], parameters={"u": 0.75})
    s.add_component("A", fmus["types3"], parameters={"u_uint64": 2 ** 64 - 2, "u_int64": -2 ** 63 + 1,
                                                     "u_float32": 1 / 3})
    s.add_component("B", fmus["types3"])
    for t in NUMERIC:
        s.connect(f"A.y_{t}", f"B.u_{t}")
    s.connect("E.x", "A.u_float64")
    s.connect("E.level", "A.u_int32")
    return s


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("feedthrough", ["none", "refresh"])
def test_every_numeric_type(c_fmi3_fmus, algorithm, feedthrough):
    py, nat = both(lambda: _all_types(c_fmi3_fmus), algorithm=algorithm, feedthrough=feedthrough,
                   record=_numeric("A") + _numeric("B"))
    assert_same(py, nat)
    assert nat["B.y_int32"].max() >= 2 and len(set(nat["B.y_float64"])) > 10     # the changing values passed
    assert nat["B.y_float32"][-1] == np.float32(1 / 3) and nat["B.y_uint64"][-1] == 2 ** 64 - 2


def _events_chain(fmus, fmi2_fmus):
    """events3 (Event Mode) -> gain3 -> arrays3 (one element of an array input) -> gain3 -> an FMI
    2.0 C gain (a mixed system)."""
    s = SystemStructure(name="chain3", start_time=0.0, stop_time=2.0, base_step=0.125)
    s.add_component("G", fmus["gain3"], parameters={"k": 3.0, "u": 1.0})
    s.add_component("A", fmus["arrays3"])
    s.add_component("H", fmus["gain3"], parameters={"k": 0.5})
    s.add_component("E", fmus["events3"], parameters={"u": 0.75})
    s.add_component("F", fmi2_fmus["gain"], parameters={"k": 4.0})
    s.connect("G.y", "A.u[2]")
    s.connect("A.sum", "H.u")
    s.connect("E.x", "G.u")
    s.connect("H.y", "F.u")
    return s


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_arrays_events_and_a_mixed_system(c_fmi3_fmus, c_fmus, algorithm):
    """Event handling after fmi3DoStep (eventHandlingNeeded: Event Mode, fmi3UpdateDiscreteStates,
    Step Mode) happens in the slave's own handler, called back from C: the same events, at the
    same times, with the same results."""
    records = []
    for native in (False, True):
        ex = Execution(_events_chain(c_fmi3_fmus, c_fmus), native=native, algorithm=algorithm, feedthrough="refresh",
                       record=["*"])
        r = ex.run()
        assert r.info["engine"] == ("native" if native else "python")
        records.append((r, [e["time"] for e in ex.slaves[3].record()["events"]]))
    (py, py_events), (nat, nat_events) = records
    assert_same(py, nat)
    assert nat_events == py_events and len(nat_events) == 3 and nat["E.level"][-1] == 3


def test_terminate_simulation(c_fmi3_fmus):
    """stair3 asks to terminate in the step that ends at 9 s: both loops end there alike."""
    def make():
        s = SystemStructure(name="stair", start_time=0.0, stop_time=20.0, base_step=0.5)
        s.add_component("S", c_fmi3_fmus["stair3"])
        s.add_component("B", c_fmi3_fmus["types3"])
        s.connect("S.counter", "B.u_int32")
        return s
    py, nat = both(make, record=["S.counter"] + _numeric("B"))
    assert_same(py, nat)
    assert nat.status == "terminated" and nat.info["terminated_by"] == "S" and nat.end_time == 9.0


def test_an_input_out_of_its_range(c_fmi3_fmus):
    """An Int16 output into an Int8 input leaves the Int8 range during the run (A's fmi3GetInt16
    made to give 300 from its sixth call): the slave's own one-line error in both loops."""
    def make():
        s = SystemStructure(name="pair", start_time=0.0, stop_time=1.0, base_step=0.125)
        s.add_component("A", c_fmi3_fmus["types3"], parameters={"u_int16": 12})
        s.add_component("B", c_fmi3_fmus["types3"])
        s.connect("A.y_int16", "B.u_int8")
        return s

    def poke(values, n):
        if n >= 6:
            values[0] = 300
    (py, _), (nat, _) = _run_wrapped(make, lambda ex: (_wrap_batch(ex.slaves[0], "_reads", "Int16", None, poke),),
                                     record=_numeric("A") + _numeric("B"))
    assert nat.status == py.status == "failed" and str(nat.error) == str(py.error)
    assert "component 'B': input 'u_int8' (Int8) cannot take the value 300" in str(nat.error)
    assert py.table.data.tobytes() == nat.table.data.tobytes() and py.table.data.shape[0] > 2


# ---- injected statuses and flags -------------------------------------------------------------------------

_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                            ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_bool),
                            ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_double))
_CTYPES = {"Float64": ctypes.c_double, "Int16": ctypes.c_int16}


def _set_get(suffix: str):
    return ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                            ctypes.POINTER(_CTYPES[suffix]), ctypes.c_size_t)


def _wrap_do_step(slave, change):
    """fmi3DoStep replaced by one that calls the real one, then ``change(t, flags) -> status or None``
    (flags: eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime pointers)."""
    real = slave.binding._do_step_f

    @_DO_STEP
    def do_step(comp, t, h, no_set, ev, term, early, last):
        st = real(comp, t, h, no_set, ev, term, early, last)
        forced = change(t, (ev, term, early, last))
        return st if forced is None else forced
    slave.binding._do_step_f = do_step
    return do_step


def _wrap_batch(slave, table: str, suffix: str, status_at, poke=None):
    """The fmi3Set/Get<suffix> of ``write_inputs`` (table ``_writes``) or ``read_outputs``
    (``_reads``) replaced by one that calls the real one, then ``poke(values, call number)`` if
    given, and returns ``status_at(call number)`` when that is not None."""
    plans = getattr(slave.binding, table)
    j = next(j for j, p in enumerate(plans) if p[1].endswith(suffix))
    f, *rest = plans[j]
    calls = [0]

    @_set_get(suffix)
    def call(comp, vr, n, values, nvalues):
        st = f(comp, vr, n, values, nvalues)
        calls[0] += 1
        if poke is not None:
            poke(values, calls[0])
        forced = status_at(calls[0]) if status_at is not None else None
        return st if forced is None else forced
    plans[j] = (call, *rest)
    return call


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _run_wrapped(make, wrap, **options):
    """[(result, warnings logged)] of the Python and the native loop, the slaves changed by
    ``wrap(execution)`` after prepare."""
    out = []
    for native in (False, True):
        ex = Execution(make(), native=native, **options)
        ex.prepare()
        keep = wrap(ex)
        handler = _Collect()
        logger = logging.getLogger("cosim")
        logger.addHandler(handler)
        try:
            result = ex.run(raise_errors=False)
        finally:
            logger.removeHandler(handler)
        del keep
        assert result.info["engine"] == ("native" if native else "python")
        out.append((result, handler.messages))
    return out


def _gains(fmus):
    s = SystemStructure(name="gains3", start_time=0.0, stop_time=1.0, base_step=0.125)
    s.add_component("G", fmus["gain3"], parameters={"k": 2.0, "u": 1.5})
    s.add_component("H", fmus["gain3"], parameters={"k": 0.5})
    s.connect("G.y", "H.u")
    return s


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_warnings_let_the_run_go_on(c_fmi3_fmus, algorithm):
    def wrap(ex):
        g, h = ex.slaves
        return (_wrap_do_step(g, lambda t, flags: 1 if 0.25 <= t < 0.5 else None),
                _wrap_batch(h, "_writes", "Float64", lambda n: 1 if n in (3, 4) else None),
                _wrap_batch(h, "_reads", "Float64", lambda n: 1 if n == 6 else None))
    (py, py_log), (nat, nat_log) = _run_wrapped(lambda: _gains(c_fmi3_fmus), wrap, algorithm=algorithm,
                                                record=["*"])
    assert_same(py, nat)
    assert nat.status == "completed" and nat_log == py_log
    assert "fmi3DoStep returned fmi3Warning at t = 0.25 s" in nat_log
    assert "fmi3SetFloat64 returned fmi3Warning" in nat_log and "fmi3GetFloat64 returned fmi3Warning" in nat_log


def _early_return(t, flags):
    if t == 0.5:
        flags[2][0] = True
        flags[3][0] = t + 0.0625
    return None


@pytest.mark.parametrize("change, message", [
    (_early_return, "component 'H': fmi3DoStep returned fmi3Discard [time]; the step from t = 0.5 s by h = 0.125 s "
                    "returned early at t = 0.5625 s although early return was not allowed"),
    (lambda t, flags: 3 if t == 0.375 else None, "component 'H': fmi3DoStep returned fmi3Error"),
])
def test_an_early_return_and_an_error_from_do_step(c_fmi3_fmus, change, message):
    (py, _), (nat, _) = _run_wrapped(lambda: _gains(c_fmi3_fmus), lambda ex: (_wrap_do_step(ex.slaves[1], change),),
                                     record=["*"])
    assert nat.status == py.status == "failed" and str(nat.error) == str(py.error)
    assert message.replace(" [time]", "") in str(nat.error).replace(" at t = 0.5 s (base step 4)", "")
    assert py.table.data.tobytes() == nat.table.data.tobytes()


def test_an_error_from_get_float64(c_fmi3_fmus):
    (py, _), (nat, _) = _run_wrapped(lambda: _gains(c_fmi3_fmus),
                                     lambda ex: (_wrap_batch(ex.slaves[0], "_reads", "Float64", lambda n: 3 if n >= 4 else None),),
                                     record=["*"])
    assert nat.status == py.status == "failed" and str(nat.error) == str(py.error)
    assert "component 'G': fmi3GetFloat64 returned fmi3Error for variable y" in str(nat.error)


def test_native_true_runs_fmi3(c_fmi3_fmus, c_fmus):
    """FMI 3.0 components no longer send the run to Python; a subclass of the slave still does."""
    from cosim.fmi.slave import FMUSlave

    class Timed(FMUSlave):
        def do_step(self, t, h):
            return super().do_step(t, h)
    assert run(_gains(c_fmi3_fmus), native=True).info["engine"] == "native"
    r = run(_gains(c_fmi3_fmus), slave_factory=Timed)
    assert r.info["engine"] == "python" and "Timed overrides FMUSlave.do_step" in r.info["engine_note"]
    assert run(chain_system(c_fmus, stop_time=0.01)).info["engine"] == "native"


# ---- the application: the FMI 3.0 downshift ---------------------------------------------------------------

def _fmi3_downshift(built_fmus, stop_time, algorithm):
    from wetclutch import cosimulation
    fmu_dir = next(iter(built_fmus.values())).parent
    make = lambda: cosimulation.load_system("downshift-fmi3", fmu_dir)   # noqa: E731
    params = cosimulation.component_parameters(make(), {})
    return both(make, step_size=1e-4, stop_time=stop_time, algorithm=algorithm, feedthrough="refresh",
                parameters=params, record=["*"])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_downshift_fmus(built_fmus, algorithm):
    """30 ms of the FMI 3.0 downshift (pythonfmu3 FMUs, the controller every 10 base steps, the
    feedthrough refresh) in both loops."""
    py, nat = _fmi3_downshift(built_fmus, 0.03, algorithm)
    assert_same(py, nat)
    assert nat.info["feedthrough_sweeps_made"] > 300


@pytest.mark.slow
def test_whole_fmi3_downshift(built_fmus):
    """The whole FMI 3.0 downshift, Jacobi: the compiled loop gives the Python loop's results bit for bit."""
    py, nat = _fmi3_downshift(built_fmus, None, "jacobi")
    assert_same(py, nat)
    assert nat.status == "completed" and nat.steps > 10000
