"""The FMI 2.0 Model Exchange state machine of our ME FMUs (the C front end's Model Exchange
functions, fmu/shim/fmi2_front.c and fmi2_states.h; issue 17 item 4).

Each test drives a Model Exchange FMU built by fmu.build through FMPy's low-level
``FMU2Model`` calls: a call the state does not allow, a wrong array size, a function of the
other interface is refused with fmi2Error and one logged message naming the call and the state
(or the interface), and has no effect: the FMU then computes bit for bit as one that never saw
it. Also the FMU state (get/set, serialized) of a Model Exchange instance, and the event
handling of the Gearset (an indicator crossing at a completed integrator step asks for an
event, fmi2NewDiscreteStates handles it).
"""
from __future__ import annotations

import ctypes
import os

import pytest
from fmpy.fmi1 import FMICallException

import fmu_me_runs as mr
import fmu_runs as fr
from test_fmu_me import both_fmus, me_fmus  # noqa: F401 - the fixtures

OK, ERROR = 0, 3

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")


def call(inst, function: str, *args) -> tuple[int, list[fr.LogRecord]]:
    n0 = len(inst.messages)
    try:
        getattr(inst.fmu, function)(*args)
        status = OK
    except FMICallException as exc:
        status = exc.status
    return status, inst.messages[n0:]


def assert_refused(inst, function: str, *args, names: tuple[str, ...]) -> None:
    """fmi2Error and one logged fmi2Error message naming the instance and every text of ``names``."""
    status, messages = call(inst, function, *args)
    assert status == ERROR, (function, status, [m.message for m in messages])
    errors = [m for m in messages if m.status == ERROR]
    assert len(errors) == 1, [m.message for m in messages]
    for text in (inst.fmu.instanceName, *names):
        assert text in errors[0].message, (text, errors[0].message)


def raw(inst, function: str, *args) -> int:
    """The status of ``fmi2<function>`` called directly (array sizes FMPy's wrappers would fix)."""
    return getattr(inst.fmu, f"fmi2{function}")(inst.fmu.component, *args)


def vehicle_run(inst) -> list[float]:
    """Explicit Euler over 20 steps of 1 ms at 400 N.m, driven by the host: states and
    derivatives after each step."""
    out = []
    inst.set({"driveshaft_torque": 400.0})
    x = list(inst.fmu.getContinuousStates(inst.nx))
    for k in range(1, 21):
        dx = inst.fmu.getDerivatives(inst.nx)
        x = [a + 1e-3 * b for a, b in zip(x, dx)]
        inst.fmu.setTime(k * 1e-3)
        inst.fmu.setContinuousStates(x, inst.nx)
        inst.fmu.completedIntegratorStep()
        out += list(x) + list(inst.fmu.getDerivatives(inst.nx)) + inst.get(["vehicle_speed", "acceleration"])
    return out


@pytest.fixture(scope="module")
def clean_vehicle_run(me_fmus) -> list[float]:
    with mr.MeInstance(me_fmus["Vehicle"], "clean") as inst:
        inst.initialize()
        return vehicle_run(inst)


def test_the_host_driven_vehicle_integrates_its_derivatives(me_fmus, clean_vehicle_run):
    """The derivatives are the Vehicle's: alpha = (T - T_fo) / J2 [rad/s2], and the reported
    acceleration is alpha r_w / i0 (the run is not trivially constant)."""
    with mr.MeInstance(me_fmus["Vehicle"], "check") as inst:
        inst.initialize()
        inst.set({"driveshaft_torque": 400.0})
        alpha = inst.fmu.getDerivatives(inst.nx)[0]
        (a,) = inst.get(["acceleration"])
        r, i0 = inst.get(["wheel_radius", "final_drive_ratio"])
        assert a == pytest.approx(alpha * r / i0, rel=1e-14) and alpha > 0.0
    speeds = clean_vehicle_run[0::6]
    assert speeds[-1] > speeds[0]


def test_model_exchange_calls_out_of_order_are_refused_and_change_nothing(me_fmus, clean_vehicle_run):
    with mr.MeInstance(me_fmus["Vehicle"], "order") as inst:
        assert_refused(inst, "getDerivatives", inst.nx, names=("fmi2GetDerivatives", "state instantiated"))
        assert_refused(inst, "setTime", 0.1, names=("fmi2SetTime", "state instantiated", "eventMode"))
        assert_refused(inst, "enterEventMode", names=("fmi2EnterEventMode", "state instantiated"))
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert_refused(inst, "newDiscreteStates", names=("fmi2NewDiscreteStates", "state initializationMode"))
        assert_refused(inst, "enterContinuousTimeMode",
                       names=("fmi2EnterContinuousTimeMode", "state initializationMode", "eventMode"))
        inst.fmu.exitInitializationMode()
        # event mode: no states may be set, no integrator step completed
        assert_refused(inst, "setContinuousStates", [1.0] * inst.nx, inst.nx,
                       names=("fmi2SetContinuousStates", "state eventMode", "continuousTimeMode"))
        assert_refused(inst, "completedIntegratorStep", names=("fmi2CompletedIntegratorStep", "state eventMode"))
        assert not inst.fmu.newDiscreteStates()[0]
        inst.fmu.enterContinuousTimeMode()
        assert_refused(inst, "newDiscreteStates", names=("fmi2NewDiscreteStates", "state continuousTimeMode"))
        assert_refused(inst, "enterContinuousTimeMode", names=("fmi2EnterContinuousTimeMode",
                                                               "state continuousTimeMode"))
        # a Co-Simulation function
        assert_refused(inst, "doStep", 0.0, 1e-3, names=("fmi2DoStep", "Co-Simulation function", "Model Exchange"))
        assert vehicle_run(inst) == clean_vehicle_run


def test_wrong_array_sizes_are_refused_naming_the_sizes(me_fmus, clean_vehicle_run):
    with mr.MeInstance(me_fmus["Vehicle"], "sizes") as inst:
        inst.initialize()
        buffer = (ctypes.c_double * 8)()
        n0 = len(inst.messages)
        assert raw(inst, "GetDerivatives", buffer, inst.nx + 1) == ERROR
        assert raw(inst, "SetContinuousStates", buffer, inst.nx - 1) == ERROR
        assert raw(inst, "GetEventIndicators", buffer, 1) == ERROR
        texts = [m.message for m in inst.messages[n0:]]
        assert len(texts) == 3
        assert f"{inst.nx + 1} values given, but the FMU has {inst.nx} continuous states" in texts[0]
        assert "fmi2SetContinuousStates" in texts[1] and "0 event indicators" in texts[2]
        assert vehicle_run(inst) == clean_vehicle_run


def test_the_interfaces_are_kept_apart(me_fmus, both_fmus, built_fmus):
    """An ME-only FMU cannot be instantiated for Co-Simulation nor a CS-only one for Model
    Exchange (fmi2Instantiate returns NULL, logging why); an FMU with both runs either, and a
    Co-Simulation instance of it refuses the Model Exchange functions."""
    with pytest.raises(Exception, match="instantiate"):
        fr.FmpyInstance(me_fmus["Vehicle"], "cs_of_me")
    with pytest.raises(Exception, match="instantiate"):
        mr.MeInstance(built_fmus["Vehicle"], "me_of_cs")
    with fr.FmpyInstance(both_fmus["Vehicle"], "cs_of_both") as cs:
        cs.initialize(0.0)
        status = cs.fmu.fmi2SetTime(cs.fmu.component, 0.1)
        assert status == ERROR
        assert "Model Exchange function" in cs.messages[-1].message
        cs.fmu.doStep(0.0, 1e-3)
    with mr.MeInstance(both_fmus["Vehicle"], "me_of_both") as me:
        me.initialize()
        assert len(me.fmu.getDerivatives(me.nx)) == 2


def test_the_fmu_state_of_a_model_exchange_instance_restores_the_run(me_fmus, clean_vehicle_run):
    """Taken in continuous-time mode, set after the run went on (and after a serialization
    round trip): the instance is back in that mode at that time and state, and computes the
    rest of the run bit for bit."""
    with mr.MeInstance(me_fmus["Vehicle"], "state") as inst:
        inst.initialize()
        state = inst.fmu.getFMUstate()
        first = vehicle_run(inst)
        data = inst.fmu.serializeFMUstate(state)
        inst.fmu.freeFMUstate(state)
        inst.fmu.enterEventMode()                       # another mode: restored below
        restored = inst.fmu.deSerializeFMUstate(data)
        inst.fmu.setFMUstate(restored)
        inst.fmu.freeFMUstate(restored)
        assert vehicle_run(inst) == first == clean_vehicle_run


def test_a_gearset_crossing_at_a_completed_step_asks_for_an_event_that_locks(me_fmus):
    """The Gearset in first-gear slip with the brake applied and the ring shaft (the brake)
    slowing through zero: the integrator step that takes its zero-slip indicator from > 0 to
    <= 0 returns enterEventMode, and fmi2NewDiscreteStates locks the brake and reports the
    continuous states changed."""
    with mr.MeInstance(me_fmus["Gearset"], "events") as inst:
        inst.initialize()
        names = [v.name for v in inst.model_description.modelVariables]
        assert "brake_locked" in names
        inst.set({"motor_torque": 0.0, "clutch_normal_force": 0.0, "brake_normal_force": 5000.0,
                  "output_speed": 100.0, "output_acceleration": 0.0})
        inst.fmu.enterEventMode()
        inst.fmu.newDiscreteStates()
        inst.fmu.enterContinuousTimeMode()
        t, x = 0.0, list(inst.fmu.getContinuousStates(inst.nx))
        for _ in range(20000):
            z0 = list(inst.fmu.getEventIndicators(inst.nz))
            dx = inst.fmu.getDerivatives(inst.nx)
            t, x = t + 1e-5, [a + 1e-5 * b for a, b in zip(x, dx)]
            inst.fmu.setTime(t)
            inst.fmu.setContinuousStates(x, inst.nx)
            enter, _ = inst.fmu.completedIntegratorStep()
            if enter:
                break
        else:
            pytest.fail("no event in 0.2 s")
        z1 = list(inst.fmu.getEventIndicators(inst.nz))
        assert any(a > 0.0 >= b for a, b in zip(z0, z1)), (z0, z1)
        assert inst.get(["brake_locked"]) == [0.0]
        inst.fmu.enterEventMode()
        needed, terminate, _, changed, _, _ = inst.fmu.newDiscreteStates()
        assert not needed and not terminate and changed
        assert inst.get(["brake_locked"]) == [1.0]
        inst.fmu.enterContinuousTimeMode()
        enter, _ = inst.fmu.completedIntegratorStep()
        assert not enter
