"""Other tools' FMUs run in our master as they run in FMPy (issue 25 items 4 and 5).

* A pythonfmu3 Model Exchange FMU (built here): pythonfmu3 never writes the flags of
  fmi3UpdateDiscreteStates, so the event iteration must start from the standard's defaults (all
  false), as FMPy's fresh arguments do; its DefaultExperiment has no stepSize, so the base step
  is chosen by FMPy's rule (``fmpy.util.auto_interval``) and said so in the summary and run.json.
* A pythonfmu (FMI 2.0) FMU whose Integer, Boolean and String variables keep pythonfmu's default
  ``variability="continuous"`` (invalid for non-Real variables): FMPy's validation refuses it,
  FMPy runs it without validating; ours accepts it with a warning (in run.json), and still
  refuses a description with any other problem.

The expectations are the exact solution (x = x0 exp(-k t)), FMPy's results, and counting.
"""
import json
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from cosim import run
from cosim.errors import SlaveError
from cosim.experiment import ORIGIN_FMPY_STEP
from cosim.fmi.fmu_description import describe_fmu

pytest.importorskip("pythonfmu3")
pytest.importorskip("pythonfmu")

DECAY = textwrap.dedent('''
    from pythonfmu3 import (DefaultExperiment, Float64, Fmi3Causality, Fmi3Initial, Fmi3SlaveBase,
                            Fmi3Variability, ModelExchange)


    class Decay(Fmi3SlaveBase, ModelExchange):
        """dx/dt = -k x, x(0) = 1: x = exp(-k t)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.time = 0.0
            self.k = 2.0
            self.x = 1.0
            self.derx = 0.0
            self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0)   # no stepSize
            self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                           variability=Fmi3Variability.continuous))
            self.register_variable(Float64("x", causality=Fmi3Causality.output, start=1,
                                           variability=Fmi3Variability.continuous, initial=Fmi3Initial.exact))
            self.register_variable(Float64("derx", causality=Fmi3Causality.local,
                                           variability=Fmi3Variability.continuous, derivative=1))
            self.register_variable(Float64("k", causality=Fmi3Causality.parameter,
                                           variability=Fmi3Variability.fixed))

        def get_continuous_state_derivatives(self):
            self.derx = -self.k * self.x
            return [self.derx]
''')

COUNTER = textwrap.dedent('''
    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real, String


    class counter(Fmi2Slave):
        """n counts the steps, flag is n odd, x the time; no variability given (pythonfmu's default)."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.n, self.flag, self.label, self.x = 0, False, "steps", 0.0
            self.register_variable(Integer("n", causality=Fmi2Causality.output))
            self.register_variable(Boolean("flag", causality=Fmi2Causality.output))
            self.register_variable(String("label", causality=Fmi2Causality.output))
            self.register_variable(Real("x", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            self.n += 1
            self.x = t + h
            self.flag = self.n % 2 == 1
            return True
''')


def _build(tool: str, script: str, name: str, d):
    (d / f"{name}.py").write_text(script)
    subprocess.run([sys.executable, "-m", tool, "build", "-f", str(d / f"{name}.py"), "-d", str(d)]
                   + (["--no-external-tool"] if tool == "pythonfmu3" else []),
                   check=True, capture_output=True, timeout=120)
    return d / f"{name}.fmu"


@pytest.fixture(scope="module")
def decay_fmu(tmp_path_factory):
    return _build("pythonfmu3", DECAY, "Decay", tmp_path_factory.mktemp("pythonfmu3-me"))


@pytest.fixture(scope="module")
def counter_fmu(tmp_path_factory):
    return _build("pythonfmu", COUNTER, "counter", tmp_path_factory.mktemp("pythonfmu-continuous"))


def test_pythonfmu3_me_fmu_runs_as_in_fmpy(decay_fmu, tmp_path):
    import fmpy
    d = describe_fmu(decay_fmu)
    assert list(d.interfaces) == ["ModelExchange"] and d.default_step is None and d.default_stop == 2.0
    r = run(decay_fmu, output_dir=tmp_path, tolerance=1e-8)
    assert r.status == "completed" and r.time[-1] == pytest.approx(2.0)
    assert np.allclose(r["Decay.x"], np.exp(-2.0 * r.time), rtol=1e-5, atol=1e-9)
    ref = fmpy.simulate_fmu(str(decay_fmu), fmi_type="ModelExchange", relative_tolerance=1e-8)
    assert np.allclose(np.interp(ref["time"], r.time, r["Decay.x"]), ref["x"], rtol=1e-4, atol=1e-7)


def test_fmu_without_a_default_step_gets_fmpys_step(decay_fmu, tmp_path, capsys):
    from fmpy.util import auto_interval
    expected = float(auto_interval(2.0))               # FMPy's sampling of a 2 s run
    assert expected == 0.004                           # 500 steps: the rule's 500 to 1000
    r = run(decay_fmu, output_dir=tmp_path / "a")
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["base_step"] == expected and info["steps"] == 500 and len(r.time) == 501
    assert info["settings"]["base_step"] == {"value": expected, "origin": ORIGIN_FMPY_STEP}
    assert info["experiment_origins"]["step"] == ORIGIN_FMPY_STEP
    # the command line says so in its summary; a given step still wins
    from cosim.cli import main
    assert main(["run", str(decay_fmu), "--output", str(tmp_path / "b")]) == 0
    assert f"base step 0.004 s ({ORIGIN_FMPY_STEP}), 500 steps" in capsys.readouterr().out
    assert run(decay_fmu, step_size=0.1).info["settings"]["base_step"]["value"] == 0.1


def test_continuous_integer_boolean_string_accepted_with_a_warning(counter_fmu, tmp_path):
    import fmpy
    from fmpy.model_description import ValidationError
    with pytest.raises(ValidationError, match='"n" .* must have variability != "continuous"'):
        fmpy.read_model_description(str(counter_fmu), validate=True)
    ref = fmpy.simulate_fmu(str(counter_fmu), stop_time=1.0, output_interval=0.1, validate=False)
    d = describe_fmu(counter_fmu)
    assert {n: d.variables[n].variability for n in ("n", "flag", "label", "x")} == \
        {"n": "discrete", "flag": "discrete", "label": "discrete", "x": "continuous"}
    r = run(counter_fmu, stop_time=1.0, step_size=0.1, output_dir=tmp_path)
    k = np.arange(11)
    assert r.status == "completed" and list(r["counter.n"]) == list(k) and list(ref["n"]) == list(k)
    assert list(r["counter.flag"]) == list(k % 2) == [int(f) for f in ref["flag"]]
    assert np.allclose(r["counter.x"], ref["x"], rtol=0, atol=1e-12)
    warnings = json.loads((tmp_path / "run.json").read_text())["warnings"]
    assert len(warnings) == 1 and "component 'counter': counter.fmu: variable(s) 'n' (Integer), 'flag' (Boolean), " \
        "'label' (String) declare variability=\"continuous\"" in warnings[0]


def test_other_description_problems_still_refused(counter_fmu, tmp_path):
    xml = zipfile.ZipFile(counter_fmu).read("modelDescription.xml").decode()
    bad = tmp_path / "modelDescription.xml"
    bad.write_text(xml.replace("<Real/>", '<Real unit="furlong"/>', 1))
    with pytest.raises(SlaveError, match=r'The unit "furlong" of variable "x" .* is not defined'):
        describe_fmu(bad)
