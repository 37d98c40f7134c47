"""An FMU state carries the parameter values it was taken under (fmu/component_slave.py: a restore
applies them again only where they differ from the current ones).

The ShiftController (the component with tunable parameters) steps from its state of the monolithic
run at 0.14 s through phase (b) on the monolithic run's inputs; the reaching gain of its free-travel
law (M-14) changes its outputs there. A state taken under one gain and restored after the gain was
set to another value must repeat the run under the saved gain bit for bit, also after
serialization, and the gain must read back as saved.
"""
from __future__ import annotations

import os

import pytest

import fmu_runs as fr

NAME, STEP, T0, T1 = "ShiftController", 1e-4, 0.14, 0.146
GAIN = "position_reaching_gain"

pytestmark = pytest.mark.skipif(os.uname().sysname != "Linux", reason="the C front end is Linux only")


def _drive(inst, reference, outs) -> list[bytes]:
    """Steps T0 -> T1 on the recorded inputs: the outputs (bytes of float64) at every t_k."""
    return fr.drive_recorded(inst, reference, NAME, STEP, round(T0 / STEP), round(T1 / STEP), outs)


def test_a_restored_state_runs_under_the_parameter_values_it_was_taken_under(built_fmus, downshift_reference):
    ref, outs = downshift_reference, fr.output_names(built_fmus[NAME])
    with fr.FmpyInstance(built_fmus[NAME], "parameters") as inst:
        u0 = fr.recorded_inputs(ref, NAME, STEP, 0, k0=round(T0 / STEP))
        inst.initialize(0.0, {n: v[0] for n, v in u0.items()})
        s = inst.fmu.deSerializeFMUstate(fr.state_at(built_fmus, ref, NAME, T0, STEP))
        inst.fmu.setFMUstate(s)
        inst.fmu.freeFMUstate(s)
        nominal = inst.get([GAIN])[0]
        saved = inst.fmu.getFMUstate()                       # taken under the nominal gain
        serialized = bytes(inst.fmu.serializeFMUstate(saved))
        first = _drive(inst, ref, outs)
        assert len(set(first)) > 1, "the outputs do not change over the window"

        inst.fmu.setFMUstate(saved)
        inst.set({GAIN: 2.0 * nominal})
        doubled = inst.fmu.getFMUstate()                     # taken under the doubled gain
        changed = _drive(inst, ref, outs)
        assert changed != first, f"{GAIN} does not change the outputs: the test would prove nothing"

        inst.fmu.setFMUstate(saved)    # the gain is doubled now: back to nominal
        assert inst.get([GAIN]) == [nominal]
        assert _drive(inst, ref, outs) == first
        inst.fmu.setFMUstate(doubled)  # and to the doubled gain again
        assert inst.get([GAIN]) == [2.0 * nominal]
        assert _drive(inst, ref, outs) == changed
        inst.fmu.setFMUstate(saved)
        inst.fmu.setFMUstate(saved)    # twice from the same state
        assert _drive(inst, ref, outs) == first

        inst.set({GAIN: 2.0 * nominal})                      # a deserialized state, under another gain
        restored = inst.fmu.deSerializeFMUstate(serialized)
        inst.fmu.setFMUstate(restored)
        inst.fmu.freeFMUstate(restored)
        assert inst.get([GAIN]) == [nominal]
        assert _drive(inst, ref, outs) == first
        for state in (saved, doubled):
            inst.fmu.freeFMUstate(state)
        assert not inst.errors()
