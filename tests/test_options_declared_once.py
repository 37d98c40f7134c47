"""Run options are declared once (issue 27, deliverable 2): the run's own in
``cosim/run_options.py``, each algorithm's on its class, and every command-line flag of ``cosim run``,
``cosim validate`` and ``wetclutch downshift``/``charging``/``robustness`` that is a run option, and every keyword of
``Execution``/``cosim.run`` that is one, derives from that one declaration."""
import argparse
import ast
import inspect
from pathlib import Path

import pytest

from cosim import cli as cosim_cli
from cosim.algorithm.registry import BUILTIN, add_algorithm_options, options_of
from cosim.execution import Execution
from cosim.run_options import RUN_OPTIONS, SETTINGS, SWEEP_KEYS, add_run_options, execution_keywords
from wetclutch import cli as wetclutch_cli

ROOT = Path(__file__).resolve().parents[1]
TOY = ROOT / "tests" / "plugins" / "toy_variable_grid.py"
#: the modules that add the declared flags (from the declarations)
DECLARATIONS = {ROOT / "cosim" / "run_options.py", ROOT / "cosim" / "algorithm" / "registry.py"}


def _declared() -> dict[str, object]:
    """Every declared option by name: the run's own (and their per-component keywords), the
    built-in algorithms' (one meaning per name: options_of refuses a name declared twice)."""
    names = [ro.name for ro in RUN_OPTIONS] + [ro.per_component for ro in RUN_OPTIONS if ro.per_component]
    assert len(names) == len(set(names)), f"a run option declared twice: {sorted(n for n in names if names.count(n) > 1)}"
    algorithm = options_of(BUILTIN.values())
    both = set(names) & set(algorithm)
    assert not both, f"declared both as a run option and by an algorithm: {sorted(both)}"
    return {**{n: "run" for n in names}, **{n: o for n, (o, _) in algorithm.items()}, "algorithm": "registry"}


def test_no_option_is_declared_twice():
    declared = _declared()
    flags = [ro.cli for ro in RUN_OPTIONS if ro.cli] + [o.flag for _, (o, _) in options_of(BUILTIN.values()).items()]
    assert len(flags) == len(set(flags)), f"a flag declared twice: {sorted(f for f in flags if flags.count(f) > 1)}"
    # what the declaration feeds: every run setting, sweep key and Execution keyword is declared
    assert set(SETTINGS) <= set(declared) and set(SWEEP_KEYS) <= set(declared)
    explicit = {n for n, p in inspect.signature(Execution.__init__).parameters.items()
                if p.kind is p.KEYWORD_ONLY}
    assert not explicit & set(execution_keywords()), "an Execution parameter written out beside its declaration"


def test_options_of_refuses_a_name_with_two_meanings():
    class Other(BUILTIN["jacobi"]):
        name = "other"
        options = (type(BUILTIN["jacobi"].options[0])("extrapolation", "text", "x", "another meaning"),)

    with pytest.raises(ValueError, match="an option name has one meaning"):
        options_of([BUILTIN["jacobi"], Other])


def _subparser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def not_derived(parser: argparse.ArgumentParser, declared: dict) -> list[str]:
    """The flags of ``parser`` that are a declared option (by destination or by flag) but were not
    added from the declaration (cosim.run_options.add_run_options, the registry's add_algorithm_options)."""
    flags = {ro.cli for ro in RUN_OPTIONS if ro.cli} | {"--" + n.replace("_", "-") for n in declared}
    return [", ".join(a.option_strings) for a in parser._actions
            if a.option_strings and (a.dest in declared or set(a.option_strings) & flags)
            and getattr(a, "declared_option", None) is None]


COMMANDS = [("cosim run", lambda: _subparser(cosim_cli.build_parser(f"{TOY}:ToyGrid"), "run")),
            ("cosim validate", lambda: _subparser(cosim_cli.build_parser(), "validate")),
            ("wetclutch downshift", lambda: _subparser(wetclutch_cli.build_parser(), "downshift")),
            ("wetclutch charging", lambda: _subparser(wetclutch_cli.build_parser(), "charging")),
            ("wetclutch robustness", lambda: _subparser(wetclutch_cli.build_parser(), "robustness"))]


@pytest.mark.parametrize("command,make", COMMANDS, ids=[c for c, _ in COMMANDS])
def test_every_run_option_flag_is_derived_from_the_declaration(command, make):
    parser = make()
    assert not not_derived(parser, _declared()), f"{command}: flags written by hand: {not_derived(parser, _declared())}"
    derived = [a for a in parser._actions if getattr(a, "declared_option", None) is not None]
    assert any("--step-size" in a.option_strings for a in derived), command


def test_the_rule_sees_a_flag_written_by_hand():
    parser = argparse.ArgumentParser()
    add_run_options(parser, ("start_time",))
    add_algorithm_options(parser)
    parser.add_argument("--step-size", type=float)
    parser.add_argument("--tol", dest="tolerance")
    assert not_derived(parser, _declared()) == ["--step-size", "--tol"]


def test_the_commands_take_what_the_declaration_says():
    """A run option and an algorithm's option appear on the commands as declared: the flags and
    dests of cosim run are those of the declaration (cosim validate: its step and times)."""
    run = COMMANDS[0][1]()
    dests = {a.dest for a in run._actions if getattr(a, "declared_option", None) is not None}
    run_flags = {ro.name for ro in RUN_OPTIONS if ro.cli}
    assert run_flags | set(options_of(BUILTIN.values())) | {"algorithm"} <= dests
    assert "toy_first" in dests            # the toy plug-in's own option, from its class
    validate = COMMANDS[1][1]()
    assert {a.dest for a in validate._actions if getattr(a, "declared_option", None)} == set(cosim_cli.VALIDATE_OPTIONS)


def _hand_written_flags(path: Path, flags: set[str], root: Path = ROOT) -> list[str]:
    """``add_argument("--flag", ...)`` calls in ``path`` whose flag is a declared one."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "add_argument"
                and node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value in flags):
            out.append(f"{path.relative_to(root)}:{node.lineno}: {node.args[0].value}")
    return out


def test_the_source_rule_sees_a_flag_written_by_hand(tmp_path):
    (tmp_path / "x.py").write_text('p.add_argument("--step-size", type=float)\np.add_argument("--rtol")\n')
    assert [h.split(": ")[1] for h in _hand_written_flags(tmp_path / "x.py", {"--step-size"}, tmp_path)] == ["--step-size"]


def test_no_module_writes_a_declared_flag_by_hand():
    flags = {ro.cli for ro in RUN_OPTIONS if ro.cli} | {o.flag for _, (o, _) in options_of(BUILTIN.values()).items()}
    flags |= {"--" + n.replace("_", "-") for n in execution_keywords()} | {"--algorithm"}
    sources = [p for pkg in ("cosim", "cosim_sweep", "wetclutch") for p in (ROOT / pkg).rglob("*.py")
               if p not in DECLARATIONS]
    found = [hit for p in sources for hit in _hand_written_flags(p, flags)]
    assert not found, f"flags of declared run options written by hand: {found}"


def test_an_unknown_run_keyword_is_refused_naming_the_nearest():
    with pytest.raises(TypeError, match=r"Execution\(\) got an unexpected keyword argument 'stepsize' "
                                        r"\(did you mean 'step_size'\?\)"):
        Execution("no/such/system", stepsize=1e-3)       # before the system is read


def test_run_downshift_cosim_checks_its_keywords_before_building(monkeypatch):
    from wetclutch import cosimulation

    def forbidden(*args, **kwargs):
        raise AssertionError("the FMUs were built")

    monkeypatch.setattr(cosimulation, "ensure_fmus", forbidden)
    with pytest.raises(TypeError, match=r"'extrapolaton' \(did you mean 'extrapolation'\?\)"):
        cosimulation.run_downshift_cosim(extrapolaton="linear")
    with pytest.raises(TypeError, match="parameters is given by run_downshift_cosim itself"):
        cosimulation.run_downshift_cosim(parameters={})
    with pytest.raises(TypeError, match="'stop_tme'"):
        cosimulation.run_charging_cosim(stop_tme=0.1)


def test_an_algorithms_new_option_reaches_both_commands(monkeypatch):
    """An Option added to a built-in algorithm's list is a flag of cosim run and wetclutch downshift
    and reaches the run as that algorithm's option, with no other edit."""
    variable = BUILTIN["variable"]
    extra = type(variable.options[0])("toy_extra", "float", None, "a toy option [s]", metavar="X")
    monkeypatch.setattr(variable, "options", variable.options + (extra,))
    run = COMMANDS[0][1]()
    assert any(a.option_strings == ["--toy-extra"] and a.declared_option is extra for a in run._actions)
    args = wetclutch_cli.build_parser().parse_args(["downshift", "--algorithm", "variable", "--toy-extra", "2e-3"])
    config = wetclutch_cli._cosim_config(args)
    assert config["algorithm_options"] == {"toy_extra": 2e-3} and config["algorithm"] == "variable"
    assert config["step_size"] == wetclutch_cli.cosimulation.DEFAULT_STEP and config["system"] == "downshift"


def test_wetclutch_downshift_without_flags_leaves_the_run_settings_to_the_system_file():
    """`wetclutch downshift` with no flag passes no run setting but its base step (None: the system
    file's, so run.json names their origin "system file", not "caller"); a flag given is passed."""
    keywords = execution_keywords()
    config = wetclutch_cli._cosim_config(wetclutch_cli.build_parser().parse_args(["downshift"]))
    given = {name: value for name, value in config.items() if name in keywords and value is not None}
    assert given == {"step_size": wetclutch_cli.cosimulation.DEFAULT_STEP}
    config = wetclutch_cli._cosim_config(wetclutch_cli.build_parser().parse_args(
        ["downshift", "--extrapolation", "linear", "--feedthrough", "none"]))
    assert (config["extrapolation"], config["feedthrough"]) == ("linear", "none")
