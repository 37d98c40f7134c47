"""Running systems of C FMUs: results, algorithms, initialization, errors, recording (issue 4)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from cfmu_build import chain_system, gain_loop_system, vehicle_system

from cosim import (CosimError, Execution, FMIStatusError, FMUSlave, InitializationError, NonFiniteError,
                   SystemStructure, SystemStructureError, read_timeseries, run)
from cosim.fmi.slave import Slave


def integrator(fmus, **params):
    s = SystemStructure(name="one", start_time=0.0, stop_time=1.0, base_step=1e-3)
    s.add_component("A", fmus["integrator"], parameters=params)
    return s


def test_integrator_analytic(c_fmus, tmp_path):
    r = run(integrator(c_fmus, x0=1.0, u=2.0), record=["A.x", "A.step_count"], output_dir=tmp_path)
    assert r.status == "completed" and r.steps == 1000
    t = r.time
    assert len(t) == 1001 and t[-1] == 1.0                      # integer time: ends exactly at 1.0
    assert np.allclose(r["A.x"], 1.0 + 2.0 * t, rtol=1e-12, atol=0)
    assert np.array_equal(r["A.step_count"], np.arange(1001))
    back = read_timeseries(tmp_path)
    assert np.array_equal(back.data, r.table.data)
    assert back.units["A.x"] == "m" and back.units["time"] == "s"
    import pyarrow.parquet as pq
    schema = pq.read_schema(tmp_path / "timeseries.parquet")
    assert str(schema.field("A.step_count").type) == "int64"
    csv = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert csv[0] == "time,A.x,A.step_count"                  # the header first (pandas.read_csv)
    assert read_timeseries(tmp_path / "timeseries.csv").data.shape == (1001, 3)
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "completed" and info["steps"] == 1000 and info["error"] is None
    assert info["units"] == {"time": "s", "A.x": "m", "A.step_count": ""}


def _chain_expected(alg, n, h=1e-3):
    """A.x = 1 + t; G.y = 3 A.x; B' = 2 G.y + 0.5 (held), Jacobi or Gauss-Seidel in file order."""
    A = 1.0 + h * np.arange(n + 1)
    B = np.zeros(n + 1)
    G = np.zeros(n + 1)
    G[0] = 3.0 * A[0]
    for k in range(n):
        if alg == "jacobi":
            G[k + 1] = 3.0 * A[k]
            B[k + 1] = B[k] + h * (2.0 * G[k] + 0.5)
        else:
            G[k + 1] = 3.0 * A[k + 1]
            B[k + 1] = B[k] + h * (2.0 * G[k + 1] + 0.5)
    return A, G, B


@pytest.mark.parametrize("alg", ["jacobi", "gauss-seidel"])
def test_chain_discrete_solution(c_fmus, alg):
    s = chain_system(c_fmus, stop_time=0.05)
    s.component("G").step_size_hint = None
    r = run(s, algorithm=alg, record=["A.x", "G.y", "B.x"])
    A, G, B = _chain_expected(alg, 50)
    assert np.allclose(r["A.x"], A, rtol=1e-13)
    assert np.allclose(r["G.y"], G, rtol=1e-13)
    assert np.allclose(r["B.x"], B, rtol=1e-12)


def test_gauss_seidel_default_and_given_order(c_fmus):
    s = chain_system(c_fmus, stop_time=0.05)
    s.component("G").step_size_hint = None
    s.components.reverse()                        # file order H, B, G, A: still stepped A, G, B, H
    ex = Execution(s, algorithm="gauss-seidel", record=["B.x"])
    ex.prepare()
    assert ex.order == ["A", "G", "B", "H"]
    assert ex.algorithm.describe() == "gauss-seidel, order A, G, B, H"
    r = ex.run()
    assert np.allclose(r["B.x"], _chain_expected("gs", 50)[2], rtol=1e-12)
    r2 = run(s, algorithm="gauss-seidel", order=["B", "G", "A", "H"], record=["B.x"])
    assert np.allclose(r2["B.x"], _chain_expected("jacobi", 50)[2], rtol=1e-12)   # all fed a step late
    with pytest.raises(SystemStructureError, match="every component once"):
        run(s, algorithm="gauss-seidel", order=["A", "G", "B"])
    with pytest.raises(SystemStructureError, match="unknown component"):
        run(s, algorithm="gauss-seidel", order=["A", "G", "B", "X"])


def test_units_converted_on_the_way(c_fmus):
    s = vehicle_system(c_fmus, stop_time=0.05, controller_step=None)
    r = run(s, record=["Vehicle.driveshaft_speed", "Vehicle.vehicle_speed", "Cruise.shaft_speed",
                       "Cruise.vehicle_speed", "Cruise.torque"])
    # a consumer's input read back after its step is the producer's output of the step before, converted
    assert np.allclose(r["Cruise.shaft_speed"][1:], r["Vehicle.driveshaft_speed"][:-1] * np.pi / 30, rtol=1e-14)
    assert np.allclose(r["Cruise.vehicle_speed"][1:], r["Vehicle.vehicle_speed"][:-1] / 3.6, rtol=1e-14)
    assert r["Vehicle.vehicle_speed"][0] == pytest.approx(25.0)


def gain_loop(fmus, k1, k2):
    s = SystemStructure(name="loop", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("G1", fmus["gain"], parameters={"k": k1, "u": 1.0})
    s.add_component("G2", fmus["gain"], parameters={"k": k2})
    s.connect("G1.y", "G2.u")
    s.connect("G2.y", "G1.u")
    return s


def test_initialization_fixed_point(c_fmus):
    ex = Execution(gain_loop(c_fmus, 0.5, 0.5), record=["G1.y", "G2.y"])
    r = ex.run()
    assert 10 < ex.init_iterations < 100
    assert abs(r["G1.y"][0]) < 1e-9 and abs(r["G2.y"][0]) < 1e-9
    # a chain converges in as many iterations as it is deep (+1 to see it unchanged)
    ex = Execution(chain_system(c_fmus))
    ex.run()
    assert ex.init_iterations == 3          # A.x -> G.u -> G.y -> B.u, B.x -> H.u: two levels + 1


def test_initialization_loop_that_diverges(c_fmus, tmp_path):
    with pytest.raises(InitializationError) as info:
        run(gain_loop(c_fmus, 2.0, 2.0), init_max_iterations=20, output_dir=tmp_path)
    msg = str(info.value)
    assert "did not converge in 20 iterations" in msg
    assert "G1.u -> G1.y -> G2.u -> G2.y -> G1.u" in msg
    assert "G1.u (" in msg and "G2.u (" in msg
    assert info.value.time == 0.0 and info.value.component in ("G1", "G2")
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("mode,status", [(1, "fmi2Error"), (2, "fmi2Fatal"), (3, "fmi2Discard")])
def test_fmi_error_stops_the_run_with_partial_results(c_fmus, tmp_path, mode, status):
    s = chain_system(c_fmus, stop_time=0.05)
    s.set_parameter("B.fault_mode", mode)
    s.set_parameter("B.fault_time", 0.02)
    with pytest.raises(FMIStatusError) as info:
        run(s, output_dir=tmp_path, record=["A.x", "B.x"])
    e = info.value
    msg = str(e)
    assert f"component 'B': fmi2DoStep returned {status} at t = 0.02 s (base step 20)" in msg
    assert "inputs: u=" in msg                      # the variables fed into the failed step
    assert "injected" in msg                        # the FMU's own log message
    assert (e.component, e.time, e.function) == ("B", pytest.approx(0.02), "fmi2DoStep")
    if mode == 3:
        assert "did not report fmi2Terminated" in msg
    table = read_timeseries(tmp_path)              # Parquet, closed properly after the failure
    assert table.time[-1] == pytest.approx(0.02) and len(table) == 21
    assert len(read_timeseries(tmp_path / "timeseries.csv")) == 21
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed" and info["end_time"] == pytest.approx(0.02)
    assert info["error"]["component"] == "B" and info["error"]["type"] == "FMIStatusError"


def test_error_returned_instead_of_raised(c_fmus):
    s = chain_system(c_fmus, stop_time=0.05)
    s.set_parameter("A.fault_mode", 1)
    s.set_parameter("A.fault_time", 0.01)
    r = run(s, raise_errors=False)
    assert r.status == "failed" and isinstance(r.error, CosimError) and len(r.time) == 11


def test_terminate_ends_cleanly(c_fmus, tmp_path):
    s = chain_system(c_fmus, stop_time=0.05)
    s.set_parameter("H.fault_mode", 4)
    s.set_parameter("H.fault_time", 0.03)
    r = run(s, output_dir=tmp_path, record_every=7)
    assert r.status == "terminated" and r.error is None
    assert r.end_time == pytest.approx(0.03)
    assert np.allclose(r.time, [0, 0.007, 0.014, 0.021, 0.028, 0.03])   # the end is recorded too
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "terminated" and info["terminated_by"] == "H"


def test_non_finite_output_stops_the_run(c_fmus, tmp_path):
    s = chain_system(c_fmus, stop_time=0.05)
    s.set_parameter("A.fault_mode", 5)
    s.set_parameter("A.fault_time", 0.015)
    with pytest.raises(NonFiniteError, match=r"component 'A': output 'x' is nan at t = 0.016 s") as info:
        run(s, output_dir=tmp_path)
    assert (info.value.component, info.value.variable) == ("A", "x")
    assert read_timeseries(tmp_path).time[-1] == pytest.approx(0.016)


def test_errors_before_the_run(c_fmus, tmp_path):
    s = chain_system(c_fmus)
    s.component("G").source = str(tmp_path / "missing.fmu")
    with pytest.raises(SystemStructureError, match=r"component 'G': FMU file not found: .*missing.fmu"):
        run(s, output_dir=tmp_path / "a")
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["component"] == "G"
    s = chain_system(c_fmus)
    s.set_parameter("H.gain", 2.0)
    with pytest.raises(SystemStructureError, match=r"component 'H': parameter binding .*names variable 'gain'") as e:
        run(s)
    assert (e.value.component, e.value.variable) == ("H", "gain")
    with pytest.raises(SystemStructureError, match="no stop time"):
        s = gain_loop_system(c_fmus)          # the gain FMU has no DefaultExperiment
        s.stop_time = None
        run(s)


def test_parameters_override_bindings(c_fmus):
    r = run(integrator(c_fmus, x0=1.0), parameters={"A.x0": "5", "A.u": 0.5}, record=["A.x"])
    assert r["A.x"][0] == 5.0 and r["A.x"][-1] == pytest.approx(5.5)


def test_recording_choices(c_fmus):
    s = vehicle_system(c_fmus, stop_time=0.02)
    r = run(s, record=["Vehicle.*", "Vehicle.omega", "Cruise.shaft_speed"], record_every=5)
    assert r.columns == ["time", "Vehicle.driveshaft_speed", "Vehicle.vehicle_speed", "Vehicle.acceleration",
                         "Vehicle.driveshaft_acceleration", "Vehicle.omega", "Cruise.shaft_speed"]
    assert np.allclose(r.time, [0, 0.005, 0.01, 0.015, 0.02])
    assert np.allclose(r["Vehicle.omega"] * 30 / np.pi, r["Vehicle.driveshaft_speed"], rtol=1e-14)
    r = run(s, record=["*"])
    assert len(r.columns) == 6
    with pytest.raises(SystemStructureError, match="has no variable 'speed'"):
        run(s, record=["Vehicle.speed"])


def test_interactive_stepping(c_fmus):
    ex = Execution(integrator(c_fmus, u=1.0), record=["A.x"])
    ex.step(10)
    assert ex.k == 10 and ex.coupling.value("A", "x") == pytest.approx(0.01)
    result = ex.run()
    assert result.steps == 1000 and len(result.time) == 1001


class CopyingSlave(Slave):
    """A slave that owns its buffers and copies to and from the master's arrays, as one behind a
    process boundary would; it forwards everything to an in-process FMUSlave."""

    def __init__(self, name, path, description):
        self.inner = FMUSlave(name, path, description)
        self.name, self.description = name, description
        self.calls = 0

    def instantiate(self, logging_on=False):
        self.inner.instantiate(logging_on)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.inner.setup_experiment(start_time, stop_time, tolerance)

    def enter_initialization_mode(self):
        self.inner.enter_initialization_mode()

    def exit_initialization_mode(self):
        self.inner.exit_initialization_mode()

    def set_values(self, kind, vrs, values):
        self.inner.set_values(kind, list(vrs), list(values))

    def get_values(self, kind, vrs):
        return self.inner.get_values(kind, list(vrs))

    def bind(self, inputs, outputs):
        self.master_in = {k: buf for k, (vrs, buf) in inputs.items()}
        self.master_out = {k: buf for k, (vrs, buf) in outputs.items()}
        self.own_in = {k: np.zeros_like(buf) for k, buf in self.master_in.items()}
        self.own_out = {k: np.zeros_like(buf) for k, buf in self.master_out.items()}
        self.inner.bind({k: (vrs, self.own_in[k]) for k, (vrs, _) in inputs.items()},
                        {k: (vrs, self.own_out[k]) for k, (vrs, _) in outputs.items()})

    def write_inputs(self):
        for k, buf in self.master_in.items():
            self.own_in[k][:] = buf            # "send"
        self.inner.write_inputs()

    def do_step(self, t, h):
        self.calls += 1
        return self.inner.do_step(t, h)

    def read_outputs(self):
        self.inner.read_outputs()
        for k, buf in self.master_out.items():
            buf[:] = self.own_out[k]           # "receive"

    def terminate(self):
        self.inner.terminate()

    def free(self):
        self.inner.free()


def test_slave_interface_can_be_replaced(c_fmus):
    made = []

    def factory(name, path, description):
        made.append(CopyingSlave(name, path, description))
        return made[-1]

    for alg in ("jacobi", "gauss-seidel"):
        s = chain_system(c_fmus, stop_time=0.05)
        direct = run(s, algorithm=alg, record=["A.x", "G.y", "B.x", "H.y"])
        proxied = run(s, algorithm=alg, record=["A.x", "G.y", "B.x", "H.y"], slave_factory=factory)
        assert np.array_equal(direct.table.data, proxied.table.data)
    assert made[0].calls == 50 and made[1].calls == 25          # G steps every 2 base steps


def test_fmu_slave_batch_access_and_state(c_fmus):
    s = FMUSlave("V", c_fmus["vehicle_kmh"])
    try:
        s.instantiate()
        s.setup_experiment(0.0)
        s.set_values("Real", [1, 6], [300.0, 12000.0])
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        assert s.get_values("Real", [3, 6]) == [pytest.approx(25.0), 12000.0]
        state = s.get_state()
        Y = np.zeros(2)
        s.bind({}, {"Real": (np.array([11, 3], dtype=np.uint32), Y)})
        assert s.do_step(0.0, 0.5)
        s.read_outputs()
        after = Y.copy()
        s.set_state(state)
        s.read_outputs()
        assert Y[1] == pytest.approx(25.0) and after[1] > 25.0
        s.free_state(state)
        with pytest.raises(FMIStatusError, match=r"fmi2SetReal returned fmi2Error for variable vr 99"):
            s.set_values("Real", [99], [1.0])
    finally:
        s.free()


def test_cosim_imports_no_blocks_fmu_or_wetclutch():
    code = ("import sys, cosim, cosim.cli, cosim.execution, cosim.observer.recorder, cosim.fmi.units\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('blocks', 'fmu', 'wetclutch')]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_recorder_writes_as_it_goes(tmp_path):
    from cosim.observer.recorder import TimeSeriesRecorder
    Y = np.zeros(2)
    N = np.zeros(1, dtype=np.int32)
    rec = TimeSeriesRecorder(["A.y", "A.z", "A.n"], [(Y, 0), (Y, 1), (N, 0)], ["m", "", ""],
                             ["Real", "Real", "Integer"], tmp_path, block_rows=4)
    for k in range(10):
        Y[:] = (k, 2 * k)
        N[0] = k
        rec.record(k * 0.1)
    lines = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert len(lines) == 1 + 8                    # the header and two blocks of 4 on disk before close
    assert lines[-1] == "0.70000000000000007,7,14,7"
    rec.close()
    t = read_timeseries(tmp_path)
    assert len(t) == 10 and np.array_equal(t["A.z"], 2 * np.arange(10)) and t.units["A.y"] == "m"
    assert np.array_equal(rec.table()["A.n"], np.arange(10))
