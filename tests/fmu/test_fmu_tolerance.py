"""The tolerance of fmi2SetupExperiment reaches our FMUs' integrator (fmu/tolerance.py; issue 14
item 5): used as the relative tolerance unless the host set ``solver_relative_tolerance``; the
DefaultExperiment declares the default tolerance, so that a master passing it gives the same
bits as one passing none (checked on the whole co-simulated downshift).
"""
from __future__ import annotations

import hashlib

import numpy as np
import pytest
from fmpy import read_model_description

import fmu_runs as fr

STEP = 1e-3
N_STEPS = 40
OUTPUTS = ["chamber_pressure", "piston_position", "piston_velocity", "supply_pressure"]


def hydraulic_run(path, tolerance=None, bound=None, bind_after_setup=False) -> tuple[bytes, list[fr.LogRecord]]:
    """The HydraulicUnit at full duty from rest, N_STEPS steps of STEP: (the outputs after each
    step as float64 bytes, the messages). ``tolerance``: given to fmi2SetupExperiment;
    ``bound``: solver_relative_tolerance set by the host, before fmi2SetupExperiment or, with
    ``bind_after_setup``, in initialization mode."""
    with fr.FmpyInstance(path, "tol") as inst:
        rtol = {"solver_relative_tolerance": bound} if bound is not None else {}
        if not bind_after_setup:
            inst.set(rtol)
        inst.fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.set({"duty_cycle": 1.0, **(rtol if bind_after_setup else {})})
        inst.fmu.exitInitializationMode()
        rows = []
        for k in range(N_STEPS):
            inst.fmu.doStep(k * STEP, STEP)
            rows.append(inst.get(OUTPUTS))
        return np.array(rows, dtype=np.float64).tobytes(), list(inst.messages)


@pytest.fixture(scope="module")
def hydraulic(built_fmus):
    return built_fmus["HydraulicUnit"]


@pytest.fixture(scope="module")
def untold(hydraulic) -> bytes:
    """The run without a tolerance (toleranceDefined = fmi2False)."""
    return hydraulic_run(hydraulic)[0]


def test_the_default_experiment_declares_the_solver_tolerance(built_fmus):
    for name, path in built_fmus.items():
        inst_md = read_model_description(str(path))
        params = {v.name: v for v in inst_md.modelVariables}
        tolerance = inst_md.defaultExperiment.tolerance
        if "solver_relative_tolerance" in params:
            assert tolerance is not None and float(tolerance) == float(params["solver_relative_tolerance"].start), name
        else:                       # no continuous states: nothing to integrate
            assert tolerance is None, name


def test_a_looser_tolerance_changes_the_results(hydraulic, untold):
    loose, _ = hydraulic_run(hydraulic, tolerance=1e-3)
    assert loose != untold
    # the default tolerance, given explicitly, is the same integrator: the same bits
    assert hydraulic_run(hydraulic, tolerance=1e-6)[0] == untold
    # and the loose run is the run with the parameter at 1e-3
    assert loose == hydraulic_run(hydraulic, bound=1e-3)[0]


@pytest.mark.parametrize("after", [False, True], ids=["bound-before-setup", "bound-in-initialization"])
def test_a_bound_solver_tolerance_ignores_the_experiment_tolerance(hydraulic, untold, after):
    assert hydraulic_run(hydraulic, tolerance=1e-3, bound=1e-6, bind_after_setup=after)[0] == untold
    assert (hydraulic_run(hydraulic, tolerance=1e-6, bound=1e-3, bind_after_setup=after)[0]
            == hydraulic_run(hydraulic, bound=1e-3)[0])


def test_a_tolerance_outside_the_range_is_brought_into_it_with_a_warning(hydraulic):
    run, messages = hydraulic_run(hydraulic, tolerance=0.5)
    assert run == hydraulic_run(hydraulic, bound=1e-2)[0]
    warnings = [m.message for m in messages if m.status == 1]
    assert any("tolerance 0.5" in m and "uses 0.01" in m for m in warnings), warnings


def _digest(table: dict[str, np.ndarray]) -> str:
    """SHA-256 of the result arrays as float64, in name order (not of any file)."""
    h = hashlib.sha256()
    for name in sorted(table):
        h.update(name.encode())
        h.update(np.ascontiguousarray(table[name], dtype=np.float64).tobytes())
    return h.hexdigest()


def test_the_downshift_is_bit_identical_with_the_default_experiment_tolerance(built_fmus, monkeypatch):
    """run_downshift_cosim() with every FMU given its DefaultExperiment tolerance at
    fmi2SetupExperiment, against the same run with no tolerance given to any."""
    from cosim.fmi.slave import FMUSlave
    from wetclutch.cosimulation import run_downshift_cosim

    setup = FMUSlave.setup_experiment
    given: dict[str, float | None] = {}

    def run(default: bool):
        def setup_experiment(self, start_time, stop_time=None, tolerance=None):
            given[self.name] = self.description.default_tolerance if default else None
            return setup(self, start_time, stop_time, given[self.name])
        monkeypatch.setattr(FMUSlave, "setup_experiment", setup_experiment)
        return run_downshift_cosim(fmu_dir=next(iter(built_fmus.values())).parent)

    told = run(default=True)
    assert {k: v for k, v in given.items() if v is not None} == {
        name: 1e-6 for name in ("HydraulicUnit", "Gearset", "Motor", "Vehicle")}
    untold_run = run(default=False)
    assert set(given.values()) == {None}
    assert len(told.table["motor_speed"]) > 1000
    assert _digest(told.table) == _digest(untold_run.table)
    assert told.kpis == untold_run.kpis
