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


#: the arguments after the instance of the functions :func:`raw` calls
ARRAY_ARGS = [ctypes.POINTER(ctypes.c_double), ctypes.c_size_t]


def raw(inst, function: str, argtypes, *args) -> int:
    """The status of the FMU's C function ``fmi2<function>`` called directly, not through FMPy's
    wrapper (which raises on an error, or knows no such function of the interface)."""
    f = getattr(inst.fmu.dll, f"fmi2{function}")
    f.argtypes, f.restype = [ctypes.c_void_p, *argtypes], ctypes.c_int
    return f(inst.fmu.component, *args)


def vehicle_run(inst) -> list[float]:
    """Explicit Euler over 20 steps of 1 ms at 400 N.m, driven by the host: states and
    derivatives after each step."""
    out = []
    inst.set({"driveshaft_torque": 400.0})
    x = list(inst.states())
    for k in range(1, 21):
        dx = inst.derivatives()
        x = [a + 1e-3 * b for a, b in zip(x, dx)]
        inst.fmu.setTime(k * 1e-3)
        inst.set_states(x)
        inst.fmu.completedIntegratorStep()
        out += list(x) + list(inst.derivatives()) + inst.get(["vehicle_speed", "acceleration"])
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
        alpha = inst.derivatives()[0]
        (a,) = inst.get(["acceleration"])
        r, i0 = inst.get(["wheel_radius", "final_drive_ratio"])
        assert a == pytest.approx(alpha * r / i0, rel=1e-14) and alpha > 0.0
    speeds = clean_vehicle_run[0::6]
    assert speeds[-1] > speeds[0]


def test_model_exchange_calls_out_of_order_are_refused_and_change_nothing(me_fmus, clean_vehicle_run):
    with mr.MeInstance(me_fmus["Vehicle"], "order") as inst:
        assert_refused(inst, "getDerivatives", inst.buffer(inst.nx), inst.nx, names=("fmi2GetDerivatives", "state instantiated"))
        assert_refused(inst, "setTime", 0.1, names=("fmi2SetTime", "state instantiated", "eventMode"))
        assert_refused(inst, "enterEventMode", names=("fmi2EnterEventMode", "state instantiated"))
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert_refused(inst, "newDiscreteStates", names=("fmi2NewDiscreteStates", "state initializationMode"))
        assert_refused(inst, "enterContinuousTimeMode",
                       names=("fmi2EnterContinuousTimeMode", "state initializationMode", "eventMode"))
        inst.fmu.exitInitializationMode()
        # event mode: no states may be set, no integrator step completed
        assert_refused(inst, "setContinuousStates", inst.buffer(inst.nx), inst.nx,
                       names=("fmi2SetContinuousStates", "state eventMode", "continuousTimeMode"))
        assert_refused(inst, "completedIntegratorStep", names=("fmi2CompletedIntegratorStep", "state eventMode"))
        assert not inst.fmu.newDiscreteStates()[0]
        inst.fmu.enterContinuousTimeMode()
        assert_refused(inst, "newDiscreteStates", names=("fmi2NewDiscreteStates", "state continuousTimeMode"))
        assert_refused(inst, "enterContinuousTimeMode", names=("fmi2EnterContinuousTimeMode",
                                                               "state continuousTimeMode"))
        # a Co-Simulation function
        n0 = len(inst.messages)
        assert raw(inst, "DoStep", [ctypes.c_double, ctypes.c_double, ctypes.c_int], 0.0, 1e-3, 1) == ERROR
        (message,) = [m.message for m in inst.messages[n0:]]
        assert "fmi2DoStep refused" in message and "a Co-Simulation function" in message, message
        assert vehicle_run(inst) == clean_vehicle_run


def test_wrong_array_sizes_are_refused_naming_the_sizes(me_fmus, clean_vehicle_run):
    with mr.MeInstance(me_fmus["Vehicle"], "sizes") as inst:
        inst.initialize()
        buffer = (ctypes.c_double * 8)()
        n0 = len(inst.messages)
        assert raw(inst, "GetDerivatives", ARRAY_ARGS, buffer, inst.nx + 1) == ERROR
        assert raw(inst, "SetContinuousStates", ARRAY_ARGS, buffer, inst.nx - 1) == ERROR
        assert raw(inst, "GetEventIndicators", ARRAY_ARGS, buffer, 1) == ERROR
        texts = [m.message for m in inst.messages[n0:]]
        assert len(texts) == 3
        assert f"{inst.nx + 1} values given, but the FMU has {inst.nx} continuous states" in texts[0]
        assert "fmi2SetContinuousStates" in texts[1] and "0 event indicators" in texts[2]
        assert vehicle_run(inst) == clean_vehicle_run


def test_the_interfaces_are_kept_apart(me_fmus, both_fmus, built_fmus):
    """An ME-only FMU cannot be instantiated for Co-Simulation nor a CS-only one for Model
    Exchange (fmi2Instantiate returns NULL, logging why); an FMU with both runs either, and a
    Co-Simulation instance of it refuses the Model Exchange functions."""
    for path, co_simulation, missing in ((me_fmus["Vehicle"], True, "Co-Simulation"),
                                         (built_fmus["Vehicle"], False, "Model Exchange")):
        inst = mr.MeInstance.__new__(mr.MeInstance)     # kept: its messages outlive the failed __init__
        with pytest.raises(Exception, match="[Ii]nstantiate"):
            inst.__init__(path, "wrong", co_simulation=co_simulation)
        assert any(f"this FMU has no {missing} interface" in m.message for m in inst.messages), inst.messages
    with fr.FmpyInstance(both_fmus["Vehicle"], "cs_of_both") as cs:
        cs.initialize(0.0)
        assert raw(cs, "SetTime", [ctypes.c_double], 0.1) == ERROR
        assert "Model Exchange function" in cs.messages[-1].message
        cs.fmu.doStep(0.0, 1e-3)
    with mr.MeInstance(both_fmus["Vehicle"], "me_of_both") as me:
        me.initialize()
        assert len(me.derivatives()) == 2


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


def test_gearset_events_input_event_and_an_indicator_crossing_at_a_completed_step(me_fmus):
    """The Gearset starts in second gear (clutch C locked, held by its normal force). An input
    event releases the clutch: fmi2NewDiscreteStates lets it break away. The applied brake B
    then slows the ring shaft through zero: the integrator step that takes the brake's zero-slip
    indicator from > 0 to <= 0 returns enterEventMode, and fmi2NewDiscreteStates locks the brake
    (first gear), reporting the continuous states changed."""
    held = {"motor_torque": 0.0, "clutch_normal_force": 20000.0, "brake_normal_force": 0.0,
            "output_speed": 100.0, "output_acceleration": 0.0}
    with mr.MeInstance(me_fmus["Gearset"], "events") as inst:
        inst.initialize(held)
        assert inst.get(["clutch_locked", "brake_locked"]) == [1.0, 0.0]
        inst.fmu.enterEventMode()
        inst.set({"clutch_normal_force": 0.0, "brake_normal_force": 20000.0})
        needed, terminate, _, changed, _, _ = inst.fmu.newDiscreteStates()
        assert not needed and not terminate and changed
        assert inst.get(["clutch_locked", "brake_locked"]) == [0.0, 0.0]
        inst.fmu.enterContinuousTimeMode()
        t, x = 0.0, inst.states()
        for _ in range(10000):
            z0 = inst.indicators()
            dx = inst.derivatives()
            t, x = t + 1e-4, [a + 1e-4 * b for a, b in zip(x, dx)]
            inst.fmu.setTime(t)
            inst.set_states(x)
            enter, _ = inst.fmu.completedIntegratorStep()
            if enter:
                break
        else:
            pytest.fail("no event in 1 s")
        z1 = inst.indicators()
        assert [i for i, (a, b) in enumerate(zip(z0, z1)) if a > 0.0 >= b] == [2], (z0, z1)  # brake_zero_slip
        assert inst.get(["brake_locked"]) == [0.0]
        inst.fmu.enterEventMode()
        needed, terminate, _, changed, _, _ = inst.fmu.newDiscreteStates()
        assert not needed and not terminate and changed
        assert inst.get(["clutch_locked", "brake_locked"]) == [0.0, 1.0]
        inst.fmu.enterContinuousTimeMode()
        enter, _ = inst.fmu.completedIntegratorStep()
        assert not enter
