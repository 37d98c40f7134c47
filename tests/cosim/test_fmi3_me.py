"""FMI 3.0 Model Exchange FMUs in the master (cosim.fmi.slave.FMUSlave: cosim.fmi.fmi3_binding with
cosim.fmi.me_integration): the hand-written C FMI 3.0 ME FMUs (tests/cfmus3_me/) integrated by the master, against FMPy's own FMI 3.0 ME
simulation at rtol 1e-10 (|a - b| <= 1e-6 max(|b|, nominal) on the output grid, samples within
1e-6 s of an event left out, event times compared on their own), against the analytic solutions,
and against the master's run of their FMI 2.0 twins (tests/cfmus_me/): the same model, the same
solver and the same calls, so the same float64 values, bit for bit."""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

import cfmu3_me_build
import cfmu_me_build
from cfmu_me_build import away_from_events, bounce_times, close, compile_fmu, event_times, fmpy_me, staircase_exact
from cosim.api import run
from cosim.cli import main
from cosim.errors import SlaveError
from cosim.execution import Execution
from cosim.fmi.slave import FMUSlave
from cosim.fmi.fmu_description import describe_fmu
from cosim.ssp.system_model import SystemStructure
from cosim.fmi.worker import IsolatedMESlave

c_fmi3_me_fmus = cfmu3_me_build.c_fmi3_me_fmus     # the session fixtures
c_me_fmus = cfmu_me_build.c_me_fmus

#: an FMI 3.0 ME FMU with an input: the twin of tests/cfmus_me/feedthrough (y = k u, x' = u), on
#: the scaffold of tests/cfmus3_me/common/cfmu3_me.h
FEEDTHROUGH3_C = """/* Direct feedthrough, the FMI 3.0 twin of tests/cfmus_me/feedthrough: y = k u, x' = u. */
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e04}"
typedef struct { double u, y, x, der_x, k; } Model;
#define NX 1
#define NZ 0
#define X_VRS {3}
#define DX_VRS {4}
#define X_NOMINALS {1.0}
#define Z_VRS {}
#include "cfmu3_me.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT64, K_INPUT, u),
    SCALAR(2, T_FLOAT64, K_CALCULATED, y),
    SCALAR(3, T_FLOAT64, K_STATE, x),
    SCALAR(4, T_FLOAT64, K_CALCULATED, der_x),
    SCALAR(5, T_FLOAT64, K_PARAMETER, k),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) { m->u = 0.0; m->x = 0.0; m->k = 2.0; }
static void model_initial(Instance *x) { (void)x; }
static void model_evaluate(Instance *x) {
    Model *m = &x->d.m;
    m->y = m->k * m->u;
    m->der_x = m->u;
}
static int model_event(Instance *x) { (void)x; return 0; }
"""
FEEDTHROUGH3_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="feedthrough3" instantiationToken="{c2b7e0a4-3f19-4d6b-8e21-5a9d0c3f3e04}"
    description="direct feedthrough y = k u and the integral x' = u" generationTool="tests/cosim/test_fmi3_me.py"
    variableNamingConvention="structured">
  <ModelExchange modelIdentifier="feedthrough3" canGetAndSetFMUState="true" canSerializeFMUState="true"
      needsCompletedIntegratorStep="false"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="u" valueReference="1" causality="input" variability="continuous" start="0"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="x" valueReference="3" causality="output" variability="continuous" initial="exact" start="0" nominal="1"/>
    <Float64 name="der(x)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3"/>
    <Float64 name="k" valueReference="5" causality="parameter" variability="fixed" start="2"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <Output valueReference="3" dependencies="3"/>
    <ContinuousStateDerivative valueReference="4" dependencies="1"/>
    <InitialUnknown valueReference="2" dependencies="1 5"/>
    <InitialUnknown valueReference="4" dependencies="1"/>
  </ModelStructure>
</fmiModelDescription>
"""

#: per FMU: its FMI 2.0 twin, the stop time [s] and the variables compared
CASES = {"bouncing_ball3": ("bouncing_ball", 3.6, ["h", "v", "bounces"]),
         "harmonic3": ("harmonic", 10.0, ["x", "v", "amplitude"]),
         "staircase3": ("staircase", 2.0, ["x", "y", "steps"])}


def against_fmpy(result, ref, prefix, names, nominal=1.0):
    """Our grid values (columns ``prefix.name``) against FMPy's at the same times (FMPy's event
    samples and ours within 1e-6 s of an event left out)."""
    t_ref = ref["time"]
    single = np.ones(len(t_ref), dtype=bool)
    single[1:] &= np.diff(t_ref) != 0.0
    single[:-1] &= np.diff(t_ref) != 0.0
    t = result.time
    keep = away_from_events(t, event_times(ref))
    idx = np.searchsorted(t_ref[single], t[keep])
    assert np.allclose(t_ref[single][idx], t[keep], rtol=0, atol=1e-12)
    for n in names:
        assert close(result[f"{prefix}.{n}"][keep], ref[n][single][idx], nominal=nominal), n


def lone(fmu, stop, step=0.01, **kwargs):
    """A one-component system of ``fmu`` (component ``M``) and its Execution, run."""
    s = SystemStructure(name="one", start_time=0.0, stop_time=stop, base_step=step)
    s.add_component("M", fmu)
    ex = Execution(s, **kwargs)
    return ex, ex.run()


@pytest.mark.parametrize("name", list(CASES))
def test_lone_fmu_run_equals_fmpy_and_the_fmi2_twin(c_fmi3_me_fmus, c_me_fmus, name):
    twin, stop, names = CASES[name]
    fmu = c_fmi3_me_fmus[name]
    result = run(str(fmu), tolerance=1e-10, stop_time=stop, step_size=0.01, record=["*"])
    assert result.status == "completed" and len(np.unique(result.time)) == round(stop / 0.01) + 1
    against_fmpy(result, fmpy_me(fmu, 1e-10, stop_time=stop, output_interval=0.01), name, names)
    r2 = run(str(c_me_fmus[twin]), tolerance=1e-10, stop_time=stop, step_size=0.01, record=["*"])
    assert np.array_equal(result.time, r2.time)
    for n in names:
        assert np.array_equal(result[f"{name}.{n}"], r2[f"{twin}.{n}"]), n


def test_bounce_times_and_the_solver_record(c_fmi3_me_fmus, c_me_fmus, tmp_path):
    ex, result = lone(c_fmi3_me_fmus["bouncing_ball3"], 3.6, tolerance=1e-10, output_dir=tmp_path)
    assert isinstance(ex.slaves[0], FMUSlave) and ex.slaves[0].capabilities.interface == "ModelExchange"
    rec = json.loads((tmp_path / "run.json").read_text())["model_exchange"]["M"]
    bounces = np.array([e["time"] for e in rec["event_log"] if e["kind"] == "state"])
    assert len(bounces) == 10 and np.max(np.abs(bounces - bounce_times(10))) < 1e-8
    assert rec["statistics"]["events"]["state"] == 10 and rec["statistics"]["resets"] == 10
    ex2, _ = lone(c_me_fmus["bouncing_ball"], 3.6, tolerance=1e-10)
    assert rec["statistics"] == ex2.slaves[0].record()["statistics"]      # the same solver work
    assert rec["event_log"] == ex2.slaves[0].record()["event_log"]


def test_in_a_system_with_a_co_simulation_component(c_fmi3_me_fmus, c_me_fmus, c_fmus):
    """ball3.h -> G (CS gain, y = 2 u) and harmonic3.x -> K (CS gain): the ME values as alone and as the
    FMI 2.0 twins in the same system, the gains' outputs twice their inputs of the step before (Jacobi)."""
    def system(ball, harmonic):
        s = SystemStructure(name="mixed", start_time=0.0, stop_time=3.6, base_step=0.01)
        s.add_component("B", ball)
        s.add_component("H", harmonic)
        s.add_component("G", c_fmus["gain"])
        s.add_component("K", c_fmus["gain"])
        s.connect("B.h", "G.u")
        s.connect("H.x", "K.u")
        return s
    record = ["B.h", "B.v", "H.x", "G.y", "K.y"]
    r3 = Execution(system(c_fmi3_me_fmus["bouncing_ball3"], c_fmi3_me_fmus["harmonic3"]), tolerance=1e-10,
                   record=record).run()
    r2 = Execution(system(c_me_fmus["bouncing_ball"], c_me_fmus["harmonic"]), tolerance=1e-10, record=record).run()
    assert r3.status == "completed" and np.array_equal(r3.table.data, r2.table.data)
    assert np.array_equal(r3["G.y"][1:], 2.0 * r3["B.h"][:-1]) and np.array_equal(r3["K.y"][1:], 2.0 * r3["H.x"][:-1])
    ref = fmpy_me(c_fmi3_me_fmus["bouncing_ball3"], 1e-10, stop_time=3.6, output_interval=0.01)
    against_fmpy(r3, ref, "B", ["h", "v"])


def test_staircase_event_rows_before_and_after(c_fmi3_me_fmus, c_me_fmus):
    """Time events at k 0.25 s on a 0.05 s grid: two rows at each (y = k - 1 before, k after), the
    rows of the FMI 2.0 twin."""
    record = ["M.x", "M.y", "M.steps"]
    _, result = lone(c_fmi3_me_fmus["staircase3"], 1.0, 0.05, tolerance=1e-10, record=record)
    t = result.time
    assert len(t) == 21 + 4
    at = np.flatnonzero(np.diff(t) == 0.0)
    assert np.allclose(t[at], [0.25, 0.5, 0.75, 1.0], rtol=0, atol=1e-12)
    k = np.round(t[at] / 0.25)
    assert np.array_equal(result["M.y"][at], k - 1) and np.array_equal(result["M.y"][at + 1], k)
    assert np.array_equal(result["M.steps"][at], k - 1) and np.array_equal(result["M.steps"][at + 1], k)
    single = np.ones(len(t), dtype=bool)
    single[at] = False
    y, x = staircase_exact(t[single])
    assert np.array_equal(result["M.y"][single], y) and np.allclose(result["M.x"][single], x, rtol=1e-9, atol=1e-12)
    _, twin = lone(c_me_fmus["staircase"], 1.0, 0.05, tolerance=1e-10, record=record)
    assert np.array_equal(result.table.data, twin.table.data)


def _roll_back(slave):
    """Steps to 0.4 s, saves, steps over the first bounce (T1 = 0.4515 s), restores, steps again."""
    slave.instantiate()
    slave.setup_experiment(0.0, 1.0, tolerance=1e-10)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.bind({}, {})
    vrs = [slave.description.variable(n).vr for n in ("h", "v", "bounces")]
    for k in range(4):
        assert slave.do_step(0.1 * k, 0.1)
    saved = slave.get_state()
    assert slave.do_step(0.4, 0.1) and slave.do_step(0.5, 0.1)
    first, log1 = slave.get_values("Real", vrs[:2]) + slave.get_values("Integer", vrs[2:]), slave.record()["event_log"]
    slave.set_state(saved)
    restored = slave.get_values("Real", vrs[:2]) + slave.get_values("Integer", vrs[2:])
    n_restored = len(slave.record()["event_log"])
    assert slave.do_step(0.4, 0.1) and slave.do_step(0.5, 0.1)
    second = slave.get_values("Real", vrs[:2]) + slave.get_values("Integer", vrs[2:])
    slave.free_state(saved)
    out = (first, log1, restored, n_restored, second, slave.record())
    slave.terminate()
    slave.free()
    return out


def test_state_roll_back_in_process_and_isolated(c_fmi3_me_fmus):
    fmu = c_fmi3_me_fmus["bouncing_ball3"]
    local = _roll_back(FMUSlave("M", fmu, interface="ModelExchange"))
    first, log1, restored, n_restored, second, rec = local
    assert restored == pytest.approx([1.0 - 0.5 * 9.81 * 0.4 ** 2, -9.81 * 0.4, 0], rel=1e-8)
    assert n_restored == 0 and len(log1) == 1 and abs(log1[0]["time"] - bounce_times(1)[0]) < 1e-8
    assert first[2] == second[2] == 1 and second == pytest.approx(first, rel=1e-8, abs=1e-9)
    assert _roll_back(IsolatedMESlave("M", fmu, describe_fmu(fmu), timeout=20)) == local


def test_variable_step_master_rolls_the_fmi3_me_component_back(c_fmi3_me_fmus, c_me_fmus, c_fmus):
    """The variable-step master (step doubling: every step saved and restored once, rejected steps
    repeated) with the ball and a CS gain: the rows, the step schedule and the ball's event log are
    those of the FMI 2.0 twin's run, and the bounces are where they are alone."""
    def system(ball):
        s = SystemStructure(name="ball", start_time=0.0, stop_time=2.0, base_step=0.001)
        s.add_component("B", ball)
        s.add_component("G", c_fmus["gain"])
        s.connect("B.v", "G.u")
        return s
    kw = dict(tolerance=1e-10, record=["B.h", "B.v", "G.y"], algorithm="variable",
              algorithm_options={"step_tolerance": 1e-4})
    ex3 = Execution(system(c_fmi3_me_fmus["bouncing_ball3"]), **kw)
    r3 = ex3.run()
    ex2 = Execution(system(c_me_fmus["bouncing_ball"]), **kw)
    r2 = ex2.run()
    assert r3.status == "completed" and np.array_equal(r3.table.data, r2.table.data)
    stats = ex3.algorithm.statistics()
    assert stats == ex2.algorithm.statistics() and stats["state_restores"]["B"] > 0
    log = ex3.slaves[0].record()["event_log"]
    assert log == ex2.slaves[0].record()["event_log"]
    bounces = np.array([e["time"] for e in log])
    assert len(bounces) == 3 and np.max(np.abs(bounces - bounce_times(3))) < 1e-8


@pytest.mark.parametrize("name", ["bouncing_ball3", "staircase3"])
def test_isolated_run_equals_the_in_process_run(c_fmi3_me_fmus, name, tmp_path):
    fmu = c_fmi3_me_fmus[name]
    ex_a, a = lone(fmu, 2.0, 0.05, tolerance=1e-10, record=["*"])
    ex_b, b = lone(fmu, 2.0, 0.05, tolerance=1e-10, record=["*"], isolate="M", output_dir=tmp_path)
    assert isinstance(ex_b.slaves[0], IsolatedMESlave)
    assert b.status == "completed" and np.array_equal(a.table.data, b.table.data)
    rec = json.loads((tmp_path / "run.json").read_text())
    assert rec["model_exchange"]["M"] == json.loads(json.dumps(ex_a.slaves[0].record()))


def test_cosim_info_shows_an_fmi3_model_exchange_fmu(c_fmi3_me_fmus, capsys):
    fmu = str(c_fmi3_me_fmus["bouncing_ball3"])
    assert main(["info", fmu]) == 0
    text = capsys.readouterr().out
    assert "(FMI 3.0 Model Exchange; runs as Model Exchange by default)" in text
    assert "  Model Exchange: model identifier bouncing_ball3; capabilities: get/set state;" in text
    assert "2 continuous states (h, v), 1 event indicators" in text
    assert main(["info", fmu, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["interfaces"]["ModelExchange"]["states"] == ["h", "v"]
    assert info["interfaces"]["ModelExchange"]["event_indicators"] == 1


@pytest.fixture
def both3(c_fmi3_me_fmus, tmp_path):
    """harmonic3 with a CoSimulation element added to its modelDescription (its binary refuses
    fmi3InstantiateCoSimulation: "this FMU has only a Model Exchange interface")."""
    dst = tmp_path / "both3.fmu"
    with zipfile.ZipFile(c_fmi3_me_fmus["harmonic3"]) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'needsCompletedIntegratorStep="true"/>',
                                    b'needsCompletedIntegratorStep="true"/>\n  <CoSimulation modelIdentifier="harmonic3"/>')
            zout.writestr(item, data)
    return dst


def test_both_interfaces_run_as_co_simulation_by_default_and_as_me_when_asked(both3, c_fmi3_me_fmus):
    d = describe_fmu(both3)
    assert d.interface == "CoSimulation" and list(d.interfaces) == ["CoSimulation", "ModelExchange"]
    assert d.for_interface("ModelExchange").can_get_set_state and not d.can_get_set_state
    s = SystemStructure(name="one", start_time=0.0, stop_time=1.0, base_step=0.01)
    s.add_component("M", both3)
    with pytest.raises(SlaveError, match="component 'M': fmi3InstantiateCoSimulation failed"):
        Execution(s).run()
    s.components[0].implementation = "ModelExchange"
    ex = Execution(s, tolerance=1e-8, record=["M.x", "M.v"])
    result = ex.run()
    assert isinstance(ex.slaves[0], FMUSlave) and ex.slaves[0].capabilities.interface == "ModelExchange" and ex.slave_factory.interfaces == {"M": "ModelExchange"}
    _, alone = lone(c_fmi3_me_fmus["harmonic3"], 1.0, tolerance=1e-8, record=["M.x", "M.v"])
    assert np.array_equal(result.table.data, alone.table.data)


def test_scheduled_execution_only_is_refused(c_fmi3_me_fmus, tmp_path):
    dst = tmp_path / "se.fmu"
    with zipfile.ZipFile(c_fmi3_me_fmus["staircase3"]) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<ModelExchange", b"<ScheduledExecution")
            zout.writestr(item, data)
    with pytest.raises(SlaveError, match="an FMI 3.0 FMU with Scheduled Execution only"):
        describe_fmu(dst)


@pytest.fixture(scope="module")
def feedthrough3(tmp_path_factory):
    src = tmp_path_factory.mktemp("feedthrough3") / "feedthrough3"
    src.mkdir()
    (src / "feedthrough3.c").write_text(FEEDTHROUGH3_C)
    (src / "modelDescription.xml").write_text(FEEDTHROUGH3_XML)
    from fmpy import platform_tuple
    return compile_fmu(src, src.parent / "feedthrough3.fmu", cfmu3_me_build.FMI3_ME_HEADER, platform_tuple)


def _loop(feedthrough, gain):
    """ME feedthrough F (y = 2 u, x' = u) and CS gain G (y = 2 u) in an algebraic loop:
    G.u = F.y, F.u = 1 - 0.125 G.y, so F.u = 2/3, F.y = 4/3, G.y = 8/3."""
    s = SystemStructure(name="loop", start_time=0.0, stop_time=1.0, base_step=0.01)
    s.add_component("F", feedthrough)
    s.add_component("G", gain)
    s.connect("F.y", "G.u")
    s.connect("G.y", "F.u", factor=-0.125, offset=1.0)
    return s


def test_an_fmu_with_inputs_in_an_algebraic_loop_with_a_cs_gain(feedthrough3, c_me_fmus, c_fmus):
    """The path with inputs (the solver stopped at each point, input events): the initialization
    fixed point reaches the loop's solution, and every value and the solver record are the FMI 2.0
    twin's."""
    kw = dict(tolerance=1e-10, record=["F.y", "F.x", "G.y"])
    ex3 = Execution(_loop(feedthrough3, c_fmus["gain"]), **kw)
    r3 = ex3.run()
    assert isinstance(ex3.slaves[0], FMUSlave) and ex3.slaves[0].capabilities.interface == "ModelExchange" and ex3.init_iterations > 2
    assert r3["F.y"] == pytest.approx(np.full(len(r3.time), 4 / 3), rel=1e-6)
    assert r3["G.y"] == pytest.approx(np.full(len(r3.time), 8 / 3), rel=1e-6)
    assert close(r3["F.x"], 2 / 3 * r3.time)
    ex2 = Execution(_loop(c_me_fmus["feedthrough"], c_fmus["gain"]), **kw)
    r2 = ex2.run()
    assert np.array_equal(r3.table.data, r2.table.data)
    rec3, rec2 = ex3.slaves[0].record(), ex2.slaves[0].record()
    assert rec3["statistics"] == rec2["statistics"] and rec3["statistics"]["events"]["input"] > 0


def test_an_fmu_with_inputs_through_the_refresh_and_the_variable_step_master_isolated(feedthrough3, c_fmi3_me_fmus,
                                                                                     c_me_fmus, c_fmus):
    """H (harmonic3) -> G (CS gain) -> F (feedthrough3), F.y -> K: with the feedthrough refresh and the
    variable-step master (F rolled back with every repeated step), in process and with every
    component isolated: the FMI 2.0 twins' rows, step schedule and F's record."""
    def chain(harmonic, feedthrough):
        s = SystemStructure(name="chain", start_time=0.0, stop_time=1.0, base_step=0.01)
        s.add_component("H", harmonic)
        s.add_component("G", c_fmus["gain"])
        s.add_component("F", feedthrough)
        s.add_component("K", c_fmus["gain"])
        s.connect("H.x", "G.u")
        s.connect("G.y", "F.u")
        s.connect("F.y", "K.u")
        return s
    # on the base step's grid (not the tolerance's, 32 times finer: there each point's input change is below
    # the refresh tolerance, which then leaves F.y a step behind by up to that tolerance, above 1e-6 here)
    kw = dict(tolerance=1e-10, feedthrough="refresh", record=["H.x", "F.y", "F.x", "K.y"], algorithm="variable",
              algorithm_options={"step_tolerance": 1e-6, "resolution": "base"})
    ex3 = Execution(chain(c_fmi3_me_fmus["harmonic3"], feedthrough3), **kw)
    r3 = ex3.run()
    ex2 = Execution(chain(c_me_fmus["harmonic"], c_me_fmus["feedthrough"]), **kw)
    r2 = ex2.run()
    assert r3.status == "completed" and np.array_equal(r3.table.data, r2.table.data)
    assert close(r3["F.y"], 4.0 * np.cos(2.0 * r3.time))
    stats = ex3.algorithm.statistics()
    assert stats == ex2.algorithm.statistics() and stats["state_restores"]["F"] > 0
    assert ex3.slaves[2].record() == ex2.slaves[2].record()
    ex_iso = Execution(chain(c_fmi3_me_fmus["harmonic3"], feedthrough3), isolate="all", **kw)
    iso = ex_iso.run()
    assert isinstance(ex_iso.slaves[2], IsolatedMESlave) and np.array_equal(iso.table.data, r3.table.data)
    assert ex_iso.slaves[2].record() == ex3.slaves[2].record()


def _terminating_staircase(tmp_path, root, name, header, binaries, old, new):
    """The staircase ``name`` of ``root`` rebuilt with ``new`` after its line ``old`` (the step count)."""
    src = tmp_path / name
    src.mkdir()
    original = cfmu_me_build.sources(root)[name]
    code = (original / f"{name}.c").read_text()
    assert old in code
    (src / f"{name}.c").write_text(code.replace(old, old + new))
    (src / "modelDescription.xml").write_text((original / "modelDescription.xml").read_text())
    return compile_fmu(src, tmp_path / f"{name}.fmu", header, binaries)


def test_terminate_simulation_from_the_event_iteration_ends_the_run_cleanly(c_fmi3_me_fmus, c_me_fmus, tmp_path):
    """The staircases rebuilt to set terminateSimulation in the event iteration at their third step
    (0.75 s): the run ends there, status terminated, as the FMI 2.0 twin's does."""
    from fmpy import platform_tuple
    fmu3 = _terminating_staircase(tmp_path, cfmu3_me_build.CFMU3_ME_DIR, "staircase3", cfmu3_me_build.FMI3_ME_HEADER,
                                  platform_tuple, "        m->steps += 1;\n", "        if (m->steps == 3) x->d.terminate = 1;\n")
    fmu2 = _terminating_staircase(tmp_path, cfmu_me_build.CFMU_ME_DIR, "staircase", cfmu_me_build.ME_HEADER,
                                  cfmu_me_build.platform_dir()[0], "        c->d.STEPS += 1;\n",
                                  "        if (c->d.STEPS == 3) c->d.terminate = 1;\n")
    ex3, r3 = lone(fmu3, 2.0, 0.05, tolerance=1e-10, record=["M.y", "M.x"])
    ex2, r2 = lone(fmu2, 2.0, 0.05, tolerance=1e-10, record=["M.y", "M.x"])
    assert r3.status == r2.status == "terminated" and r3.end_time == r2.end_time < 0.75 + 1e-12
    assert np.array_equal(r3.table.data, r2.table.data)
    assert [e["time"] for e in ex3.slaves[0].record()["event_log"]] == pytest.approx([0.25, 0.5, 0.75], abs=1e-12)


def test_an_event_iteration_that_does_not_end_is_an_error_naming_component_and_time(c_fmi3_me_fmus, tmp_path):
    """staircase3 on a copy of the scaffold whose fmi3UpdateDiscreteStates always asks for another update."""
    from fmpy import platform_tuple
    header = cfmu3_me_build.FMI3_ME_HEADER
    text = header.read_text()
    include = '"../../cfmus3/common/cfmu3_not_provided.h"'
    assert include in text and "*needUpdate = fmi3False;" in text
    text = text.replace(include, f'"{(header.parent / include.strip(chr(34))).resolve()}"')
    (tmp_path / "cfmu3_me.h").write_text(text.replace("*needUpdate = fmi3False;", "*needUpdate = fmi3True;"))
    src = cfmu_me_build.sources(cfmu3_me_build.CFMU3_ME_DIR)["staircase3"]
    fmu = compile_fmu(src, tmp_path / "staircase3.fmu", tmp_path / "cfmu3_me.h", platform_tuple)
    with pytest.raises(SlaveError, match=r"component 'M': the event iteration at t = 0 s did not end after 100 "
                                         r"fmi3UpdateDiscreteStates calls"):
        lone(fmu, 1.0, 0.05, tolerance=1e-10)
