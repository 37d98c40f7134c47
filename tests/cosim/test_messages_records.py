"""Messages and records (issue 25 item 9): FMI 3.0 components are named with FMI 3.0 function
names in warnings and worker messages; the warnings of initialization go into run.json; ``cosim
run`` reports a system file's schema problems as ``cosim validate`` does.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap

import pytest

import cfmu3_build
from cfmu_build import gain_loop_system
from cosim import run
from cosim.cli import main
from cosim.errors import WorkerCrashError
from cosim.execution import Execution
from cosim.fmi.fmi_logging import function_name
from cosim.fmi.fmu_description import describe_fmu
from cosim.ssp.system_model import SystemStructure

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus          # the session fixture

LATE = textwrap.dedent('''
    from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability


    class Late(Fmi3Slave):
        """y = 2 is only given when leaving initialization mode (an FMU should give it before)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.y = 0.0
            self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                           variability=Fmi3Variability.continuous))
            self.register_variable(Float64("y", causality=Fmi3Causality.output,
                                           variability=Fmi3Variability.continuous))

        def exit_initialization_mode(self):
            self.y = 2.0

        def do_step(self, current_time, step_size):
            return True
''')


@pytest.fixture(scope="module")
def late_fmu(tmp_path_factory):
    pytest.importorskip("pythonfmu3")
    d = tmp_path_factory.mktemp("pythonfmu3-late")
    (d / "late.py").write_text(LATE)
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(d / "late.py"), "-d", str(d),
                    "--no-external-tool"], check=True, capture_output=True, timeout=120)
    return d / "Late.fmu"


def test_function_names_follow_the_fmi_version(c_fmus, c_fmi3_fmus):
    fmi2, fmi3 = describe_fmu(c_fmus["stair"]), describe_fmu(c_fmi3_fmus["stair3"])
    names = ["fmi2DoStep", "fmi2ExitInitializationMode", "fmi2Instantiate", "fmi2SetupExperiment",
             "fmi2GetFMUstate", "fmi2Set* (its inputs)", "loading its shared library"]
    assert [function_name(n, fmi2) for n in names] == names
    assert [function_name(n, fmi3) for n in names] == [
        "fmi3DoStep", "fmi3ExitInitializationMode", "fmi3InstantiateCoSimulation", "fmi3EnterInitializationMode",
        "fmi3GetFMUState", "fmi3Set* (its inputs)", "loading its shared library"]


def test_initialization_warning_of_an_fmi3_component_names_fmi3_and_goes_into_run_json(late_fmu, tmp_path, caplog):
    s = SystemStructure(name="late", start_time=0.0, stop_time=0.1, base_step=0.05)
    s.add_component("L", late_fmu)
    r = run(s, output_dir=tmp_path)
    said = "outputs changed on leaving initialization mode: L.y (0 -> 2, on fmi3ExitInitializationMode)"
    assert said in caplog.text and "fmi2" not in caplog.text
    info = json.loads((tmp_path / "run.json").read_text())
    assert [w for w in info["initialization_warnings"] if said in w] and r.status == "completed"
    assert not any("fmi2" in w for w in info["initialization_warnings"])


def test_a_clean_initialization_records_no_warning(c_fmus, tmp_path):
    s = SystemStructure(name="one", start_time=0.0, stop_time=0.1, base_step=0.05)
    s.add_component("A", c_fmus["integrator"])
    run(s, output_dir=tmp_path)
    assert json.loads((tmp_path / "run.json").read_text())["initialization_warnings"] == []


def test_worker_crash_of_an_fmi3_component_names_fmi3_dostep(c_fmi3_fmus):
    s = SystemStructure(name="one", start_time=0.0, stop_time=2.0, base_step=0.2)
    s.add_component("S", c_fmi3_fmus["stair3"])
    ex = Execution(s, isolate="all")
    ex.initialize()
    try:
        ex.step(2)
        os.kill(ex.slaves[0]._proc.pid, signal.SIGKILL)          # the worker this test started
        with pytest.raises(WorkerCrashError, match=r"component 'S': the FMU's worker process died of SIGKILL "
                           r"during fmi3DoStep at t = 0.4 s") as e:
            ex.step(1)
        assert e.value.function == "fmi3DoStep"
    finally:
        ex._finish()


def test_cosim_run_reports_schema_problems_as_validate_does(c_fmus, tmp_path, capsys):
    ssd = gain_loop_system(c_fmus).write_ssd(tmp_path / "sys")
    ssd.write_text(ssd.read_text().replace("<ssd:System ", '<ssd:System bogus="1" ', 1))
    problem = "attribute 'bogus': The attribute 'bogus' is not allowed."
    assert main(["validate", str(ssd.parent)]) == 0
    assert problem in capsys.readouterr().out
    assert main(["run", str(ssd.parent), "--output", str(tmp_path / "out")]) == 0
    assert problem in capsys.readouterr().err
    warnings = json.loads((tmp_path / "out" / "run.json").read_text())["warnings"]
    assert [w for w in warnings if w.startswith("schema: ") and problem in w]
