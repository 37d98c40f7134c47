"""The generated standalone C of each component (fmu/standalone/generate.py) against the
Python stepper it was generated from, step by step on the inputs recorded from the monolithic
downshift (tests/fmu_runs.py), with the calls a pythonfmu slave makes (ComponentSlave: inputs
set, refresh = sample + outputs, doStep = Stepper.advance).

Equality is bit for bit (x86-64, no FMA contraction): every output and state of every step,
through the events (stick/slip switches) and sample instants the recorded run contains. Also:
state save/restore (a memcpy of the instance) repeats the steps bit for bit, a bad parameter
gives the Python path's message, and Model Exchange derivatives/indicators equal the flattened
system's.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmu_runs import n_steps_of, recorded_inputs

import blocks.native
from blocks import Block, BlockError, flatten, nominal_parameters
from blocks.stepper import Stepper
from fmu.standalone.ctypes_model import CModel, CModelError, compile_component
from fmu.standalone.generate import component_class
from fmu.variables import parameter_groups

STEP = 1e-4

#: the components that are generated, with the end of the recorded downshift each test runs to [s]
#: (the whole downshift: the Gearset's stick/slip events, the controller's phases)
STOPS = {"Vehicle": 1.5, "Motor": 1.5, "Gearset": 1.5, "ShiftController": 1.5, "HydraulicUnit": 1.5}
#: the events the Python stepper must see in that run (the test's own check that it has any)
MIN_EVENTS = {"Gearset": 2, "HydraulicUnit": 30}
#: the ShiftController (every path of its phase logic) and the HydraulicUnit (the relief valve's
#: bracket loop and brentq traced pass by pass for its initial supply pressure) take 15 and 50 s
#: of CPU time to generate (12 000 and 3 000 lines of C once the traced loops are rolled)
SLOW = {"ShiftController", "HydraulicUnit"}


class PythonComponent:
    """The Python path as the pythonfmu slave drives it (fmu/component_slave.py)."""

    def __init__(self, name: str):
        cls = component_class(name)
        self.model = cls.build(nominal_parameters())
        self.flat = flatten(self.model, allow_external_inputs=True)
        single = isinstance(self.model, Block)
        names = list(self.model.output_specs) if single else list(self.model.exposed_outputs)
        self.slots = []
        for o in names:
            path = f"{self.model.name}.{o}"
            self.slots.append(self.flat.signal_names.index(self.flat.aliases.get(path, path)))
        averaged = [self.slots[names.index(a)] for a in cls.averaged_outputs]
        self.kernel = cls.kernel(self.flat, averaged)
        self.stepper = Stepper(self.flat, averaged=averaged, kernel=self.kernel)
        self.groups = parameter_groups(self.flat, single_block=single)
        self.stepper.initialize(0.0)

    def set_inputs(self, values):
        for name, v in values.items():
            self.flat.signals[self.flat.external_inputs[name]] = float(v)

    def refresh(self):
        self.stepper.sample(self.stepper.t)
        out = self.stepper.outputs()
        return [out[s] for s in self.slots]


def _run_both(reference, name, stop, c_model=None):
    py = PythonComponent(name)
    c = c_model or CModel(_LIBS[name])
    c.initialize(0.0)
    n = n_steps_of(reference, STEP, stop=stop)
    inputs = recorded_inputs(reference, name, STEP, n)
    rows_py, rows_c = [], []
    for k in range(n):
        u = {p: v[k] for p, v in inputs.items()}
        py.set_inputs(u)
        c.set_inputs(u)
        y_py, y_c = py.refresh(), c.refresh()
        rows_py.append(y_py + list(py.stepper.x))
        rows_c.append(y_c + c.states())
        py.stepper.advance(STEP)
        c.do_step(STEP)
    return np.array(rows_py), np.array(rows_c), py, c


_LIBS: dict = {}


@pytest.fixture(scope="module", params=[pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in STOPS])
def component(request, tmp_path_factory):
    name = request.param
    if name not in _LIBS:
        _LIBS[name] = compile_component(name, tmp_path_factory.mktemp(f"standalone-{name}"))
    return name


def test_generated_c_equals_the_python_stepper_bit_for_bit(component, downshift_reference):
    a, b, py, c = _run_both(downshift_reference, component, STOPS[component])
    assert a.shape == b.shape and a.shape[0] > 1000
    assert py.stepper.stats.n_events >= MIN_EVENTS.get(component, 0)
    if component == "ShiftController":     # every phase (a0)..(d), so every law, is compared
        assert set(a[:, 1]) == {0.0, 1.0, 2.0, 3.0, 4.0}
    # the window is not trivial: the states move
    assert np.ptp(a[:, -1]) > 0.0 or np.ptp(a[:, 0]) > 0.0
    if component == "HydraulicUnit" and blocks.native.hydraulic() is not None:
        # the Python side's sub-steps ran in the hand-kept blocks/native/hydraulic.c (the C is
        # generated from the Python kernel): this proves the two equal over the whole downshift
        assert py.kernel.native_integrate is not None
    bad = np.argwhere(~((a == b) | (np.isnan(a) & np.isnan(b))))
    assert bad.size == 0, (f"{component}: first difference at step {bad[0][0]}, column {bad[0][1]}: "
                           f"python {a[tuple(bad[0])]!r}, C {b[tuple(bad[0])]!r}")
    assert py.stepper.t == c.t


def test_state_save_and_restore_repeats_the_steps(component, downshift_reference):
    c = CModel(_LIBS[component])
    c.initialize(0.0)
    n = 400
    inputs = recorded_inputs(downshift_reference, component, STEP, n)

    def steps(k0, k1):
        rows = []
        for k in range(k0, k1):
            c.set_inputs({p: v[k] for p, v in inputs.items()})
            rows.append(c.refresh() + c.states())
            c.do_step(STEP)
        return rows

    steps(0, 200)
    saved = c.get_state()
    first = steps(200, n)
    c.set_state(saved)
    assert steps(200, n) == first


def test_a_bad_parameter_gives_the_python_message(component):
    py = PythonComponent(component)
    c = CModel(_LIBS[component])
    name, group = next((k, g) for k, g in py.groups.items() if g.specs[0].min is not None)
    bad = group.specs[0].min - 1.0 - abs(group.specs[0].min)
    with pytest.raises(BlockError) as expected:
        group.apply(group.check(bad))
    with pytest.raises(CModelError) as got:
        c.set_parameter(name, bad)
    assert str(got.value) == str(expected.value)
    with pytest.raises(CModelError) as got:
        c.set_parameter(name, math.nan)
    with pytest.raises(BlockError) as expected:
        group.check(math.nan)
    assert str(got.value) == str(expected.value)
    # a good value is applied like ParameterGroup.apply: the derived constants follow
    value = group.value() * 1.01 if group.value() else 0.5 * (group.specs[0].min + (group.specs[0].max or 1.0))
    group.apply(group.check(value))
    c.set_parameter(name, value)
    py.stepper.initialize(0.0)
    c.initialize(0.0)
    assert c.refresh() == py.refresh()
    assert c.states() == list(py.stepper.x)


#: the components with a Model Exchange form: no sampled block, no step averages (the ShiftController
#: is sampled); the HydraulicUnit's ME calls are those of its FMI 3.0 states and derivatives
CONTINUOUS = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in STOPS if n != "ShiftController"]


@pytest.mark.parametrize("component", CONTINUOUS, indirect=True)
def test_model_exchange_calls_equal_the_flattened_system(component):
    py = PythonComponent(component)
    assert not (py.flat.sampled or py.stepper.averaged), f"{component} has no Model Exchange form"
    c = CModel(_LIBS[component])
    c.initialize(0.0)
    rng = np.random.default_rng(26)
    for _ in range(20):
        x = [v * (1.0 + 0.1 * rng.standard_normal()) + rng.standard_normal() for v in py.stepper.x]
        u = {name: 100.0 * rng.standard_normal() for name in py.flat.external_inputs}
        py.set_inputs(u)
        c.set_inputs(u)
        c.me_set_time(0.25)
        c.me_set_states(x)
        assert c.me_derivatives() == list(py.flat.derivatives(0.25, x))
        if py.flat.n_events:
            assert c.me_indicators() == list(py.flat.event_indicators(0.25, x))


def test_model_exchange_event_iteration_as_the_model_exchange_slave(tmp_path_factory):
    """wc_me_handle_events / wc_me_completed_step do what fmu/model_exchange.py's
    new_discrete_states / completed_step do: the Gearset's clutch breaks away when its normal
    force drops to zero (an indicator crossed by an input), the state is reset onto the
    constraint, and the crossing is reported once."""
    if "Gearset" not in _LIBS:
        _LIBS["Gearset"] = compile_component("Gearset", tmp_path_factory.mktemp("standalone-Gearset"))
    py = PythonComponent("Gearset")
    c = CModel(_LIBS["Gearset"])
    u = {"motor_torque": 300.0, "clutch_normal_force": 5000.0, "brake_normal_force": 0.0,
         "output_speed": py.stepper.x[0], "output_acceleration": 0.0}
    for m in (py, c):
        m.set_inputs(u)
    py.stepper.initialize(0.0)
    c.initialize(0.0)
    u["clutch_normal_force"] = 0.0
    py.set_inputs(u)
    c.set_inputs(u)
    assert c.me_completed_step() is True            # crossed: the host must enter event mode
    # the Python slave's event iteration (ModelExchangeSlave.new_discrete_states)
    st, flat = py.stepper, py.flat
    before, x, changed = list(st.g_last), st.x, False
    while True:
        now = flat.event_indicators(st.t, x)
        crossed = [i for i, (a, b) in enumerate(zip(before, now)) if a > 0.0 >= b]
        if not crossed:
            break
        x = flat.handle_event(st.t, x, crossed[0])
        before[crossed[0]] = 0.0
        changed = True
    assert changed and c.me_handle_events() is True
    assert c.states() == list(x)
    assert c.me_indicators() == list(flat.event_indicators(st.t, x))
    assert py.flat.leaves[0].block.memory["clutch"] != 0        # the clutch slips now
    assert c.me_handle_events() is False and c.me_completed_step() is False


@pytest.mark.slow
def test_finished_follows_the_controllers_end_of_run(downshift_reference, tmp_path_factory):
    """With end_run = 1 the ShiftController asks to end the run (FlatSystem.finished) after the
    brake lock + end_after_lock, or at hard_stop_time: the generated wc_finished answers as the
    Python block does at every step (a tunable-free fixed parameter set before initialization)."""
    if "ShiftController" not in _LIBS:
        _LIBS["ShiftController"] = compile_component("ShiftController",
                                                     tmp_path_factory.mktemp("standalone-ShiftController"))
    py = PythonComponent("ShiftController")
    c = CModel(_LIBS["ShiftController"])
    for name, value in (("end_run", 1.0), ("hard_stop_time", 0.9)):
        group = py.groups[name]
        group.apply(group.check(value))
        c.set_parameter(name, value)
    py.stepper.initialize(0.0)
    c.initialize(0.0)
    n = n_steps_of(downshift_reference, STEP, stop=1.2)
    inputs = recorded_inputs(downshift_reference, "ShiftController", STEP, n)
    flags = []
    for k in range(n):
        u = {p: v[k] for p, v in inputs.items()}
        py.set_inputs(u)
        c.set_inputs(u)
        assert c.refresh() == py.refresh()
        flags.append(py.flat.finished(py.stepper.t))
        assert c.finished() == flags[-1], k
        py.stepper.advance(STEP)
        c.do_step(STEP)
    assert not flags[0] and flags[-1]          # the run asks to end within the window
