"""The FMI 2.0 Co-Simulation state machine of our FMUs (the C front end, fmu/shim/fmi2_states.h;
issue 13 item 9).

Each test drives a component FMU built by fmu.build (session fixture ``built_fmus``) through
FMPy's low-level ``FMU2Slave`` calls out of order and checks the status (fmi2Error, never
fmi2Fatal, for a call the state does not allow or a bad value reference), the logged message
(naming the call and the state) and that the refused call had no effect: the FMU then runs
bit for bit as one that never saw it.
"""
from __future__ import annotations

import os

import pytest
from fmpy.fmi1 import FMICallException

import fmu_runs as fr

OK, ERROR, FATAL = 0, 3, 4
STEP = 1e-4

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")


def call(inst: fr.FmpyInstance, function: str, *args) -> tuple[int, list[fr.LogRecord]]:
    """(status, messages logged during the call) of ``inst.fmu.<function>(*args)``."""
    n0 = len(inst.messages)
    try:
        getattr(inst.fmu, function)(*args)
        status = OK
    except FMICallException as exc:
        status = exc.status
    return status, inst.messages[n0:]


def assert_refused(inst, function: str, *args, names: tuple[str, ...]) -> None:
    """The call returns fmi2Error and logs one fmi2Error message (category logStatusError) that
    names the instance and every text of ``names``."""
    status, messages = call(inst, function, *args)
    assert status == ERROR, (function, status, [m.message for m in messages])
    errors = [m for m in messages if m.status == ERROR]
    assert len(errors) == 1, [m.message for m in messages]
    assert errors[0].category == "logStatusError"
    for text in (inst.fmu.instanceName, *names):
        assert text in errors[0].message, (text, errors[0].message)


def motor_run(inst, n: int = 5) -> list[float]:
    """n steps of the Motor at a fixed operating point: the outputs after each step."""
    out = []
    inst.set({"speed": 400.0, "acceleration": 0.0})
    for k in range(n):
        inst.fmu.doStep(k * STEP, STEP)
        out += inst.get(["torque", "torque_rate", "work"])
    return out


@pytest.fixture(scope="module")
def clean_motor_run(built_fmus) -> list[float]:
    with fr.FmpyInstance(built_fmus["Motor"], "clean") as inst:
        inst.initialize(0.0)
        return motor_run(inst)


def test_do_step_before_initialization_is_refused_and_changes_nothing(built_fmus, clean_motor_run):
    with fr.FmpyInstance(built_fmus["Motor"], "early") as inst:
        assert_refused(inst, "doStep", 0.0, STEP, names=("fmi2DoStep", "state instantiated", "stepComplete"))
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert_refused(inst, "doStep", 0.0, STEP, names=("fmi2DoStep", "state initializationMode"))
        inst.fmu.exitInitializationMode()
        assert motor_run(inst) == clean_motor_run


def test_calls_of_the_initialization_out_of_order_are_refused(built_fmus):
    with fr.FmpyInstance(built_fmus["Motor"], "order") as inst:
        assert_refused(inst, "exitInitializationMode", names=("fmi2ExitInitializationMode", "state instantiated"))
        assert_refused(inst, "terminate", names=("fmi2Terminate", "state instantiated"))
        # FMI 2.0 reads values from initialization mode on
        assert_refused(inst, "getReal", [inst.vr["torque"]], names=("fmi2GetReal", "state instantiated"))
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        assert_refused(inst, "setupExperiment", None, 0.0, names=("fmi2SetupExperiment", "state initializationMode"))
        assert_refused(inst, "enterInitializationMode", names=("fmi2EnterInitializationMode",
                                                               "state initializationMode"))
        inst.fmu.exitInitializationMode()
        assert_refused(inst, "cancelStep", names=("fmi2CancelStep", "stepInProgress"))


def test_do_step_and_set_real_after_terminate_are_refused(built_fmus, clean_motor_run):
    with fr.FmpyInstance(built_fmus["Motor"], "late") as inst:
        inst.initialize(0.0)
        done = motor_run(inst, 2)
        inst.fmu.terminate()
        assert_refused(inst, "doStep", 2 * STEP, STEP, names=("fmi2DoStep", "state terminated"))
        assert_refused(inst, "setReal", [inst.vr["speed"]], [1.0], names=("fmi2SetReal", "state terminated"))
        assert_refused(inst, "setReal", [inst.vr["rated_power"]], [1.0], names=("fmi2SetReal", "state terminated"))
        # reading stays allowed, and the refused calls changed nothing
        assert inst.get(["torque", "torque_rate", "work"]) == done[-3:] == clean_motor_run[3:6]
        assert inst.get(["speed"]) == [400.0]


def test_a_fixed_parameter_set_while_stepping_is_refused_naming_it(built_fmus):
    with fr.FmpyInstance(built_fmus["HydraulicUnit"], "fixed") as inst:
        inst.initialize(0.0)
        fixed = next(v for v in inst.model_description.modelVariables
                     if v.causality == "parameter" and v.variability == "fixed")
        before = inst.get([fixed.name])
        assert_refused(inst, "setReal", [inst.vr[fixed.name]], [float(fixed.start) * 1.01],
                       names=("fmi2SetReal", f"'{fixed.name}'", "state stepComplete",
                              "only in instantiated and initializationMode"))
        assert inst.get([fixed.name]) == before


@pytest.mark.parametrize("name", ["Motor", "ShiftController"])
def test_an_unknown_value_reference_is_an_error_not_fatal(name, built_fmus):
    with fr.FmpyInstance(built_fmus[name], "unknown") as inst:
        inst.initialize(0.0)
        bad = max(inst.vr.values()) + 1
        assert_refused(inst, "getReal", [bad], names=("fmi2GetReal", f"value reference {bad}"))
        assert_refused(inst, "setReal", [bad], [1.0], names=("fmi2SetReal", f"value reference {bad}"))
        # the FMUs have Real variables only
        assert_refused(inst, "getInteger", [0], names=("fmi2GetInteger", "no Integer variable"))
        assert_refused(inst, "getBoolean", [0], names=("fmi2GetBoolean", "no Boolean variable"))
        inst.fmu.doStep(0.0, 1e-3)                     # the instance goes on
        assert all(isinstance(x, float) for x in inst.get([v.name for v in inst.model_description.modelVariables]))


def test_a_failed_step_leaves_the_error_state_only_by_a_saved_state_or_reset(built_fmus, clean_motor_run):
    """A NaN input fails the step (fmi2Error): the instance is in state error, where doStep is
    refused; fmi2SetFMUstate of a state taken before returns it to stepComplete (FMI 2.0) and
    the run continues bit for bit; fmi2Reset returns it to instantiated."""
    with fr.FmpyInstance(built_fmus["Motor"], "recover") as inst:
        inst.initialize(0.0)
        saved = inst.fmu.getFMUstate()
        inst.set({"speed": float("nan")})
        status, _ = call(inst, "doStep", 0.0, STEP)
        assert status == ERROR
        assert_refused(inst, "doStep", 0.0, STEP, names=("fmi2DoStep", "state error"))
        assert_refused(inst, "terminate", names=("fmi2Terminate", "state error"))
        inst.fmu.setFMUstate(saved)
        inst.fmu.freeFMUstate(saved)
        assert motor_run(inst) == clean_motor_run
        inst.fmu.reset()
        assert_refused(inst, "doStep", 5 * STEP, STEP, names=("fmi2DoStep", "state instantiated"))


def test_a_serialized_state_carries_the_fmi_state(built_fmus, clean_motor_run):
    """A state serialized while stepping, deserialized and set after fmi2Terminate, allows
    doStep again (the instance is back in stepComplete); bytes that are not such a state are
    refused."""
    with fr.FmpyInstance(built_fmus["Motor"], "serial") as inst:
        inst.initialize(0.0)
        first = motor_run(inst, 2)
        s = inst.fmu.getFMUstate()
        data = inst.fmu.serializeFMUstate(s)
        inst.fmu.freeFMUstate(s)
        inst.fmu.terminate()
        restored = inst.fmu.deSerializeFMUstate(data)
        inst.fmu.setFMUstate(restored)
        inst.fmu.freeFMUstate(restored)
        rest = []
        for k in range(2, 5):
            inst.fmu.doStep(k * STEP, STEP)
            rest += inst.get(["torque", "torque_rate", "work"])
        assert first + rest == clean_motor_run
        assert_refused(inst, "deSerializeFMUstate", bytes(data[12:]),
                       names=("fmi2DeSerializeFMUstate", "not an FMU state serialized by this FMU"))
