"""The variable-step master with its Jacobi steps in the compiled loop (cosim.native.plan.SubLoop)
against the same master stepping in Python (``native=False``): the same results bit for bit and the
same statistics (accepted, rejected and discarded steps, FMU doSteps, saves, restores, events), on
the C test FMUs: the split oscillator with rejections, a sampled component inside events, the
feedthrough refresh, a step an FMU discards, a component that terminates the run, and FMI 3.0
components (events in Event Mode, arrays) beside an FMI 2.0 one; and that the native run saves and
restores the FMU states in C (no state call through the Python slave).

The downshift (its pythonfmu components, the sampled controller, the refresh) is compared in
tests/wetclutch/test_variable_step_native_downshift.py (slow)."""
import json

import pytest

import cfmu3_build
import cosim
from cfmu_build import chain_system, oscillator_system
from cosim import SystemStructure
from cosim.native import extension

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus     # the session fixture

pytestmark = pytest.mark.skipif(extension()[0] is None, reason=str(extension()[1]))


def both(make, tmp_path, **options):
    """(Python, native) of ``cosim.run(make(), algorithm="variable", ...)`` with their run.json."""
    out = []
    for native in (False, True):
        folder = tmp_path / ("native" if native else "python")
        r = cosim.run(make(), algorithm="variable", native=native, output_dir=folder, **options)
        assert r.info["engine"] == ("native" if native else "python"), r.info.get("engine_note")
        out.append((r, json.loads((folder / "run.json").read_text())))
    return out


def assert_same(pair):
    (py, py_json), (nat, nat_json) = pair
    assert nat.columns == py.columns and nat.status == py.status and nat.end_time == py.end_time
    assert py.table.data.shape == nat.table.data.shape and py.table.data.tobytes() == nat.table.data.tobytes()
    for key in ("rows", "feedthrough_sweeps_made", "terminated_by", "steps"):
        assert nat.info[key] == py.info[key], key
    assert nat_json["algorithm_statistics"] == py_json["algorithm_statistics"]
    assert (py_json["engine"], nat_json["engine"]) == ("python", "native")


def test_oscillator_with_rejections(c_fmus, tmp_path):
    pair = both(lambda: oscillator_system(c_fmus, base_step=1e-4, stop_time=2.0), tmp_path,
                algorithm_options={"step_tolerance": 1e-4, "initial_step": 0.2}, record=["M1.x", "M2.x", "M1.v"])
    assert_same(pair)
    st = pair[1][1]["algorithm_statistics"]
    assert st["rejected_steps"] > 0 and st["accepted_steps"] > 20 and st["state_restores"]["M1"] > 0


def test_sampled_component_inside_events(c_fmus, tmp_path):
    """A sampled gain (period 0.01 s) stepped once per instant, in doubled steps, repeated ones and
    inside events (accepted at the minimum step)."""
    def make():
        s = oscillator_system(c_fmus, base_step=1e-4, stop_time=0.5)
        s.add_component("G", c_fmus["gain"], parameters={"k": 3.0}, step_size_hint=0.01)
        s.connect("M1.x", "G.u")
        return s
    pair = both(make, tmp_path, record=["M1.x", "M2.x", "G.y"],
                algorithm_options={"step_tolerance": 1e-9, "min_step": 0.004, "accept_at_min_step": "yes",
                                   "initial_step": 0.01})
    assert_same(pair)
    st = pair[1][1]["algorithm_statistics"]
    assert st["do_steps"]["G"] == 50 and st["events"] and st["rejected_steps"] > 0


def test_feedthrough_refresh(c_fmus, tmp_path):
    def make():
        s = chain_system(c_fmus, stop_time=0.2, base_step=1e-3)
        s.components[1].step_size_hint = None                            # G steps with the others
        return s
    pair = both(make, tmp_path, step_size=1e-4, feedthrough="refresh", record=["A.x", "G.y", "B.x", "H.y"],
                algorithm_options={"step_tolerance": 1e-6, "initial_step": 0.1})
    assert_same(pair)
    assert pair[1][0].info["feedthrough_sweeps_made"] > 0 and pair[1][1]["algorithm_statistics"]["rejected_steps"]


@pytest.fixture(scope="module")
def discard_fmu(tmp_path_factory):
    from cfmu_discard_build import build_discard_fmu
    return build_discard_fmu(tmp_path_factory.mktemp("cfmu-discard"))


def test_discarded_steps(c_fmus, discard_fmu, tmp_path):
    """M2 discards every step longer than 0.02 s: the discard raised from C is the same rejection."""
    def make():
        s = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0)
        s.components[1].source = str(discard_fmu)
        return s
    pair = both(make, tmp_path, algorithm_options={"step_tolerance": 1e-2, "initial_step": 0.1},
                record=["M1.x", "M2.x"], parameters={"M2.h_max": 0.02})
    assert_same(pair)
    assert pair[1][1]["algorithm_statistics"]["discarded_steps"] > 0


def test_a_discard_at_the_minimum_step_is_the_same_error(c_fmus, discard_fmu):
    def run(native):
        s = oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0)
        s.components[1].source = str(discard_fmu)
        with pytest.raises(cosim.FMIStatusError, match="component 'M2': fmi2DoStep returned fmi2Discard") as info:
            cosim.run(s, algorithm="variable", native=native, parameters={"M2.h_max": 0.02},
                      algorithm_options={"step_tolerance": 1e-2, "initial_step": 0.1, "min_step": 0.05})
        return str(info.value)
    assert run(True) == run(False)


def test_termination(c_fmus, tmp_path):
    """The Stair FMU terminates the run in the step that crosses t = 9 s (fmi2Discard with fmi2Terminated),
    a step made in C; the run ends at that step's start (the variable step is not consistent past it)."""
    def make():
        s = oscillator_system(c_fmus, base_step=1e-3, stop_time=12.0)
        s.add_component("S", c_fmus["stair"])
        return s
    pair = both(make, tmp_path, record=["M1.x", "S.counter"], algorithm_options={"step_tolerance": 1e-3})
    assert_same(pair)
    nat = pair[1][0]
    assert nat.status == "terminated" and nat.info["terminated_by"] == "S" and 8.0 < nat.end_time < 9.0


def test_fmi3_components_with_events(c_fmi3_fmus, c_fmus, tmp_path):
    """events3 (integrate and fire, Event Mode) -> gain3 -> arrays3 -> gain3 -> an FMI 2.0 gain: the
    fmi3 calls, their flags and the event iteration of the slave's handler, called back from C."""
    def make():
        s = SystemStructure(name="chain3", start_time=0.0, stop_time=2.0, base_step=1e-3)
        s.add_component("E", c_fmi3_fmus["events3"], parameters={"u": 0.75})
        s.add_component("G", c_fmi3_fmus["gain3"], parameters={"k": 3.0})
        s.add_component("A", c_fmi3_fmus["arrays3"])
        s.add_component("H", c_fmi3_fmus["gain3"], parameters={"k": 0.5})
        s.add_component("F", c_fmus["gain"], parameters={"k": 4.0})
        s.connect("E.x", "G.u")
        s.connect("G.y", "A.u[2]")
        s.connect("A.sum", "H.u")
        s.connect("H.y", "F.u")
        return s
    pair = both(make, tmp_path, record=["E.x", "E.level", "A.sum", "F.y"],
                algorithm_options={"step_tolerance": 1e-3, "initial_step": 0.1})
    assert_same(pair)
    nat, st = pair[1][0], pair[1][1]["algorithm_statistics"]
    assert nat["E.level"][-1] >= 2 and st["rejected_steps"] > 0


def test_states_saved_and_restored_in_the_compiled_loop(c_fmus, tmp_path, monkeypatch):
    """With rollback the native run keeps the FMU states in C (Loop.save/restore/attempt): no state call
    goes through the Python slave, the Python run makes one per save and restore, and both agree bit for
    bit, statistics included."""
    from cosim.fmi.slave import FMUSlave
    calls = {"get": 0, "set": 0}

    def counted(name, method):
        def wrapper(self, *args):
            calls[name] += 1
            return method(self, *args)
        return wrapper
    monkeypatch.setattr(FMUSlave, "get_state", counted("get", FMUSlave.get_state))
    monkeypatch.setattr(FMUSlave, "set_state", counted("set", FMUSlave.set_state))
    seen = []

    def make():
        seen.append(dict(calls))            # the state calls of the run before (none before the first)
        calls.update(get=0, set=0)
        return oscillator_system(c_fmus, base_step=1e-4, stop_time=2.0)
    pair = both(make, tmp_path, algorithm_options={"step_tolerance": 1e-4, "initial_step": 0.2},
                record=["M1.x", "M2.x"])
    assert_same(pair)
    st = pair[1][1]["algorithm_statistics"]
    saves, restores = sum(st["state_saves"].values()), sum(st["state_restores"].values())
    assert saves > 0 and restores > 0 and st["rejected_steps"] > 0
    assert seen[1] == {"get": saves, "set": restores} and calls == {"get": 0, "set": 0}


def test_the_loop_counts_what_the_python_path_counts_and_refuses_bad_base_steps(c_fmus, tmp_path, monkeypatch):
    """The compiled loop's own tallies (doSteps begun, states saved and restored per slave) are the Python
    run's statistics; a sub-step or an attempt with a bad base step or length is refused before any FMU call."""
    from cosim.native import plan
    loops = []
    made = plan.SubLoop.__init__

    def keep(self, execution):
        made(self, execution)
        loops.append(self)
    monkeypatch.setattr(plan.SubLoop, "__init__", keep)
    pair = both(lambda: oscillator_system(c_fmus, base_step=1e-4, stop_time=1.0), tmp_path,
                algorithm_options={"step_tolerance": 1e-4, "initial_step": 0.2}, record=["M1.x"])
    assert_same(pair)
    st, loop = pair[0][1]["algorithm_statistics"], loops[0].loop
    names = list(st["do_steps"])
    assert loop.tallies() == tuple(tuple(st[key][n] for n in names) for key in ("do_steps", "state_saves",
                                                                                 "state_restores"))
    assert st["rejected_steps"] > 0
    for call in (lambda: loop.sub(-1, 2), lambda: loop.sub(0, 0), lambda: loop.attempt(0, 1, (0,)),
                 lambda: loop.attempt(0, 2, (7,))):
        with pytest.raises(ValueError):
            call()
    assert loop.tallies()[0] == tuple(st["do_steps"][n] for n in names)
