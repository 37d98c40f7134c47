"""The master as plug-ins (issue 15): an algorithm in a file of its own or an entry point runs from
``cosim run --algorithm`` with its own options, a refused spec is one line, the compiled loop's
capability check refuses what it cannot run, observers get one callback, and ``cosim.run``
documents every parameter."""
import json
import re
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import cosim
from cfmu_build import chain_system
from cosim.algorithm import Jacobi, algorithm_class
from cosim.cli import main
from cosim.execution import Execution, NativeEngineError
from cosim.native import extension
from cosim.observer import Observer

TOY = Path(__file__).resolve().parents[1] / "plugins" / "toy_algorithm.py"
GROUP = "cosim.algorithms"


def _ssd(c_fmus, tmp_path):
    return chain_system(c_fmus).write_ssd(tmp_path / "chain")


def test_toy_algorithm_in_its_own_file_runs_from_the_command_line(c_fmus, tmp_path, monkeypatch, capsys):
    ssd = _ssd(c_fmus, tmp_path)
    out = tmp_path / "out"
    monkeypatch.chdir(TOY.parent.parent)             # PATH relative to the working directory
    assert main(["run", str(ssd), "--algorithm", "plugins/toy_algorithm.py:Toy", "--toy-label", "from-cli",
                 "--output", str(out), "-q", "--no-progress"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["algorithm"] == f"{TOY}:Toy" and info["algorithm_options"] == {"toy_label": "from-cli"}
    assert info["status"] == "completed" and info["engine"] == "python"
    toy = algorithm_class(f"{TOY}:Toy")
    n = info["steps"]
    assert n == 50
    assert toy.calls == ([("setup", "from-cli", n), ("initialize",)] + [("do_step", k) for k in range(n)]
                         + [("finish",)])
    # it is Jacobi, so it gives Jacobi's results bit for bit
    ref = cosim.run(chain_system(c_fmus), algorithm="jacobi", native=False)
    got = cosim.read_timeseries(out)
    assert got.columns == ref.columns and np.array_equal(got.data, ref.table.data)


def test_entry_point_algorithm(c_fmus, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(TOY.parent))
    ep = metadata.EntryPoint(name="toy-ep", value="toy_algorithm:Toy", group=GROUP)
    real = metadata.entry_points

    def entry_points(**selection):
        return metadata.EntryPoints([ep]) if selection.get("group") == GROUP else real(**selection)
    monkeypatch.setattr(metadata, "entry_points", entry_points)
    result = cosim.run(chain_system(c_fmus), algorithm="toy-ep", algorithm_options={"toy_label": "ep"})
    assert result.status == "completed" and result.info["algorithm"] == "toy-ep"
    assert sys.modules["toy_algorithm"].Toy.calls[0] == ("setup", "ep", result.steps)
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "jacobi, gauss-seidel, variable, toy-ep" in " ".join(capsys.readouterr().out.split())


def test_a_refused_algorithm_is_one_line(c_fmus, tmp_path, capsys):
    ssd = _ssd(c_fmus, tmp_path)
    assert main(["run", str(ssd), "--algorithm", "os:system", "--output", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("cosim: error: --algorithm = 'os:system' is not allowed: give a built-in")
    assert not (tmp_path / "out").exists()                  # nothing ran, no folder left
    with pytest.raises(cosim.CosimError, match="is not a subclass of cosim.algorithm.Algorithm"):
        cosim.run(chain_system(c_fmus), algorithm=f"{TOY}:Option")


def test_unknown_algorithm_options_are_refused(c_fmus):
    with pytest.raises(ValueError, match=r"algorithm jacobi: unknown option\(s\) toy_label"):
        cosim.run(chain_system(c_fmus), algorithm="jacobi", algorithm_options={"toy_label": "x"})
    with pytest.raises(ValueError, match=r"feedthrough_sweeps 0 must be a finite number >= 1"):
        Jacobi(feedthrough_sweeps=0)


@pytest.mark.skipif(extension()[0] is None, reason="the extension cosim.native._loop is not built")
def test_the_compiled_loop_refuses_the_toy_by_its_capability_check(c_fmus):
    toy = algorithm_class(f"{TOY}:Toy")
    with pytest.raises(NativeEngineError, match=r"it runs the algorithms jacobi, gauss-seidel, variable, not toy \("):
        cosim.run(chain_system(c_fmus), algorithm=toy, native=True)
    auto = cosim.run(chain_system(c_fmus), algorithm=toy)
    assert auto.info["engine"] == "python" and "not toy" in auto.info["engine_note"]
    jacobi = cosim.run(chain_system(c_fmus), algorithm=Jacobi())     # by class: Jacobi itself runs compiled
    assert jacobi.info["engine"] == "native"
    assert np.array_equal(auto.table.data, jacobi.table.data)


class _Seen(Observer):
    """Every event, as (kind, step)."""

    def __init__(self):
        self.events = []

    def notify(self, event):
        self.events.append((event.kind, event.step))


class _Quiet(_Seen):
    every_step = False


def test_observers_get_one_callback_and_the_compiled_loop_states_which_it_runs(c_fmus):
    seen = _Seen()
    result = cosim.run(chain_system(c_fmus), observers=[seen], record_every=10)
    assert seen.events == ([("prepared", 0), ("initialized", 0)] + [("step", k) for k in (10, 20, 30, 40, 50)]
                           + [("progress", 50), ("finished", 50)])
    assert result.info["rows"] == 6
    if extension()[0] is not None:
        assert result.info["engine"] == "python"
        assert result.info["engine_note"] == "the observer(s) _Seen want every communication point, which the " \
                                             "loop does not give"
        quiet = _Quiet()
        assert cosim.run(chain_system(c_fmus), observers=[quiet]).info["engine"] == "native"
        assert quiet.events == [("prepared", 0), ("initialized", 0), ("progress", 50), ("finished", 50)]


class _NoGrid(Jacobi):
    name = "no-grid"
    uniform_grid = False


class _NeedsGrid(_Quiet):
    uniform_grid = True


def test_observers_that_need_a_uniform_grid_are_refused_with_an_algorithm_without_one(c_fmus):
    assert cosim.run(chain_system(c_fmus), algorithm=_NoGrid).status == "completed"
    with pytest.raises(ValueError, match="algorithm no-grid has no uniform time grid; record_every = 2 needs one"):
        cosim.run(chain_system(c_fmus), algorithm=_NoGrid, record_every=2)
    with pytest.raises(ValueError, match="algorithm no-grid has no uniform time grid; _NeedsGrid needs one"):
        cosim.run(chain_system(c_fmus), algorithm=_NoGrid, observers=[_NeedsGrid()])


def test_both_commands_take_the_algorithms_and_their_options_from_the_registry():
    from cosim.cli import build_parser as cosim_parser
    from wetclutch.cli import build_parser as wetclutch_parser
    spec = f"{TOY}:Toy"
    a = cosim_parser(spec).parse_args(["run", "S", "--algorithm", spec, "--toy-label", "x",
                                       "--feedthrough-sweeps", "3"])
    b = wetclutch_parser(spec).parse_args(["downshift", "--algorithm", spec, "--toy-label", "x",
                                           "--feedthrough-sweeps", "3"])
    for args in (a, b):
        assert (args.algorithm, args.toy_label, args.feedthrough_sweeps) == (spec, "x", 3)
    with pytest.raises(SystemExit):
        wetclutch_parser().parse_args(["downshift", "--toy-label", "x"])     # not without the toy


def test_cosim_run_documents_every_parameter_in_one_table():
    import inspect
    doc = inspect.getdoc(cosim.run)
    lines = doc.splitlines()
    rules = [i for i, line in enumerate(lines) if line.startswith("=====")]
    rows = lines[rules[1] + 1:rules[2]]                    # between the second and the third rule
    documented = {n.strip() for line in rows if line[:1].strip() for n in line[:24].split(",") if n.strip()}
    from cosim.run_options import execution_keywords          # Execution's **options (the declared run options)
    explicit = {n for n, p in inspect.signature(Execution).parameters.items() if p.kind is not p.VAR_KEYWORD}
    parameters = explicit | set(execution_keywords()) | {"system", "estimate_error", "raise_errors"}
    assert documented == parameters
    assert all(len(line) <= 100 for line in doc.splitlines())
    assert re.search(r"algorithm\s+``\"jacobi\"``", doc)


def test_a_system_file_names_no_python_file(c_fmus, tmp_path):
    system = chain_system(c_fmus)
    system.run_settings["algorithm"] = f"{TOY}:Toy"
    with pytest.raises(ValueError, match=r"wc:RunSettings algorithm = .*toy_algorithm.py:Toy': a system file names "
                                         r"an algorithm by a built-in name \(jacobi, gauss-seidel, variable\) or an entry point"):
        cosim.run(system)
    ssd = system.write_ssd(tmp_path / "chain")
    with pytest.raises(cosim.SystemStructureError, match=rf"{re.escape(str(ssd))}: wc:RunSettings algorithm = "):
        cosim.read_ssp(ssd)


def test_an_initialization_strategy_is_an_object_of_its_own(c_fmus):
    from cosim.algorithm.initialization import FixedPoint, LibcosimPasses
    system = chain_system(c_fmus)
    links = cosim.check_system(system).links
    passes = len(system.components) + sum(1 for link in links if link.origin == "ssp")   # libcosim's count
    result = cosim.run(system, initialization=LibcosimPasses())
    assert result.info["initialization"] == "libcosim" and result.info["initialization_iterations"] == passes
    with pytest.raises(cosim.InitializationError, match="did not converge in 1 iterations"):
        cosim.run(chain_system(c_fmus), initialization=FixedPoint(max_iterations=1))


# ---- a non-uniform algorithm by the checklist (docs/architecture.md "Add a master algorithm") ----------

GRID_TOY = TOY.parent / "toy_variable_grid.py"


def _ramp_system(c_fmus):
    """Integrator A (x0 = 1, u = 1 unconnected: x = 1 + t exactly) -> gain G (k = 3), 0.1 s of 1 ms."""
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name="ramp", start_time=0.0, stop_time=0.1, base_step=1e-3)
    s.add_component("A", c_fmus["integrator"], parameters={"x0": 1.0})
    s.add_component("G", c_fmus["gain"], parameters={"k": 3.0})
    s.connect("A.x", "G.u")
    return s


def test_toy_variable_grid_algorithm_runs_from_a_file(c_fmus, tmp_path, monkeypatch):
    ssd = _ramp_system(c_fmus).write_ssd(tmp_path / "ramp")
    out = tmp_path / "out"
    monkeypatch.chdir(TOY.parent.parent)
    assert main(["run", str(ssd), "--algorithm", "plugins/toy_variable_grid.py:ToyGrid", "--toy-first", "2",
                 "--record", "A.x", "--record", "G.y", "--output", str(out), "-q", "--no-progress", "--no-report",
                 "--estimate-error"]) == 0
    info = json.loads((out / "run.json").read_text())
    toy = algorithm_class(f"{GRID_TOY}:ToyGrid")
    # steps of 2, 3, 4, ... base steps up to 100 (cut at the stop): called at its points only
    ends, k, h = [0], 0, 2
    while k < 100:
        k = min(k + h, 100)
        ends.append(k)
        h += 1
    assert info["status"] == "completed" and info["steps"] == 100
    assert info["algorithm_statistics"] == {"steps": len(ends) - 1, "largest_step_base_steps": 13}
    got = cosim.read_timeseries(out)
    t = np.array(ends) * 1e-3
    assert np.allclose(got.time, t, rtol=0, atol=1e-12) and info["rows"] == len(ends)
    assert np.allclose(got["step_size"], np.diff(t, prepend=0.0), rtol=0, atol=1e-12)
    assert np.allclose(got["A.x"], 1.0 + t, rtol=0, atol=1e-12)                   # exact for a ramp
    assert np.allclose(got["G.y"][1:], 3.0 * (1.0 + t[:-1]), rtol=0, atol=1e-12)  # Jacobi: held input
    # its result file, in run.json's manifest; the estimate's run at half the step came from the algorithm
    assert (out / "toy_steps.txt").read_text().split() == [str(b - a) for a, b in zip(ends, ends[1:])]
    assert "toy_steps.txt" in info["files"]
    assert info["error_estimate"]["half_step"] == 5e-4 and info["error_estimate"]["instants_compared"] >= 2
    assert toy.calls[0] == 0 and len(toy.calls) > len(ends) - 1       # the last run was the one at half the step


def test_the_toy_variable_grid_algorithm_refuses_record_every(c_fmus):
    toy = algorithm_class(f"{GRID_TOY}:ToyGrid")
    with pytest.raises(ValueError, match="algorithm toy-grid has no uniform time grid; record_every = 2 needs one"):
        cosim.run(_ramp_system(c_fmus), algorithm=toy, record_every=2)
