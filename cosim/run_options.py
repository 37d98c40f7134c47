"""The run's options, declared once: the run's own (:data:`RUN_OPTIONS`) beside each algorithm's
(:attr:`cosim.algorithm.Algorithm.options`), each an :class:`cosim.algorithm.Option`.

From these declarations, and nowhere else, come:

* the run settings of ``wc:RunSettings`` and their master defaults (:data:`SETTINGS`, read by
  :mod:`cosim.run_settings`): the options with ``setting`` (attribute ``attribute``, else the name);
* the keys of a sweep file's ``[run]`` table (:data:`SWEEP_KEYS`, :mod:`cosim_sweep.model`): the
  options with ``sweep``, the algorithm and its run settings;
* the keyword arguments of :class:`cosim.execution.Execution` and :func:`cosim.run` that are run
  options (:func:`execution_keywords`, checked by :func:`run_keywords`: an unknown one is a
  TypeError naming the nearest), and those ``wetclutch.cosimulation`` passes on
  (:func:`cosim.api.check_options`);
* the flags of the run options with a ``flag`` on ``cosim run``, ``cosim validate`` and
  ``wetclutch downshift``/``charging`` (:func:`add_run_options`; the algorithms' options are added by
  :func:`cosim.algorithm.registry.add_algorithm_options`) and the keyword arguments they pass on
  (:func:`given_on_command_line`); ``tests/test_options_declared_once.py`` checks that every flag of
  those commands that is a run option comes from here;
* the rows of those options in the :func:`cosim.run` table (:func:`run_table_rows`).

``RunOption.option`` is the name, kind, default, help and checks; ``cli`` the flag
(``--max-init-iterations``), whose help is ``option.help`` and ``default_help``; ``per_component``
the keyword of a repeatable flag's ``COMPONENT=VALUE`` form (``--tolerance TOL|COMPONENT=TOL``:
``tolerance`` and ``tolerances``); ``switch`` a flag without a value (``--estimate-error``);
``attribute`` the ``wc:RunSettings`` attribute of a run setting; ``sweep`` a key of a sweep file's
``[run]``; ``doc`` the text of its row in the :func:`cosim.run` table (None: it shares the row of
another, whose ``row`` names both); ``unset`` the keyword's value when not given; ``execution``
False for an option :func:`cosim.run` handles itself (``estimate_error``). The bounds of the Model
Exchange machinery are declared in :mod:`cosim.fmi.me_limits` (:data:`~cosim.fmi.me_limits.OPTIONS`)
and listed here from there.
"""
from __future__ import annotations

import argparse
import math
import difflib
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .algorithm.base import Option
from .algorithm.gauss_seidel import GaussSeidel
from .algorithm.registry import builtin_options
from .algorithm.initialization import INITIALIZATIONS as _STRATEGIES
from .fmi.me_limits import OPTIONS as ME_LIMIT_OPTIONS, MELimits

__all__ = ["RunOption", "RUN_OPTIONS", "SETTINGS", "ATTRIBUTES", "SWEEP_KEYS", "INITIALIZATIONS", "setting_option",
           "finite_float", "add_run_options", "given_on_command_line", "execution_keywords", "check_keywords",
           "run_keywords", "run_table_rows"]

#: the initialization strategies by name (cosim.algorithm.initialization)
INITIALIZATIONS = tuple(_STRATEGIES)


@dataclass(frozen=True)
class RunOption:
    """One option of the run (module docstring)."""

    option: Option
    doc: str | None
    cli: str | None = None
    attribute: str | None = None
    sweep: bool = False
    row: str | None = None
    #: the flag's help after ``option.help``, in parentheses (a command with a default of its own,
    #: :func:`add_run_options` ``defaults``, says that one instead)
    default_help: str | None = None
    #: the keyword's value when it is not given (None: "not given", the system file's or the master's default)
    unset: Any = None
    #: the keyword that takes the ``COMPONENT=VALUE`` form of a repeatable flag (``--tolerance``: ``tolerances``)
    per_component: str | None = None
    #: the flag is a switch (``--estimate-error``: yes when given)
    switch: bool = False
    #: a keyword of :class:`cosim.execution.Execution` (else :func:`cosim.run` handles it itself)
    execution: bool = True
    #: the argparse type of the flag (None: the option's own check; ``int``: checked later, by its owner)
    parse: Callable | None = None

    @property
    def name(self) -> str:
        return self.option.name

    @property
    def help(self) -> str:
        """The help text of its flag."""
        return self.option.help + (f" ({self.default_help})" if self.default_help else "")


def _o(name, kind, default, help, **kw) -> Option:
    return Option(name, kind, default, help, **kw)


#: the run's own options, in the order of the sweep file's [run] keys (the algorithm and its run
#: settings come after ``stop_time``)
RUN_OPTIONS: tuple[RunOption, ...] = (
    RunOption(_o("step_size", "float", None, "base step [s]", strict=True, metavar="H"),
              "base step [s]; default osp:FixedStepAlgorithm, else FMU DefaultExperiment",
              cli="--step-size", sweep=True,
              default_help="default: osp:FixedStepAlgorithm baseStepSize, else the smallest FMU DefaultExperiment "
                           "stepSize"),
    RunOption(_o("start_time", "float", None, "start time [s]", metavar="T0"),
              "[s]; default the system's, else the FMUs' DefaultExperiment", cli="--start-time", sweep=True,
              row="start_time, stop_time",
              default_help="default: the system's DefaultExperiment startTime, else the latest FMU DefaultExperiment "
                           "startTime, else 0"),
    RunOption(_o("stop_time", "float", None, "stop time [s]", metavar="T"),
              None, cli="--stop-time", sweep=True,
              default_help="default: the system's DefaultExperiment stopTime, else the earliest FMU DefaultExperiment "
                           "stopTime"),
    RunOption(_o("record_every", "integer", 1, "record every N base steps", minimum=1, metavar="N"),
              "observe every N base steps (default 1)", cli="--record-every", sweep=True, default_help="default 1",
              unset=1),
    RunOption(_o("initialization", "choice", "fixed-point", "fixed-point: propagate outputs to inputs until nothing "
                 "changes (default); libcosim: exactly as many passes as libcosim makes (for cross-checks)",
                 choices=INITIALIZATIONS, setting=True),
              '``"fixed-point"`` (default), ``"libcosim"``, an Initialization object',
              cli="--initialization", attribute="initialization", sweep=True),
    RunOption(_o("init_max_iterations", "integer", 100, "bound of the initialization fixed-point iteration",
                 minimum=1, metavar="N", setting=True),
              "fixed point: bound of its passes (default 100)", cli="--max-init-iterations",
              attribute="maxInitIterations", sweep=True, default_help="default 100"),
    RunOption(_o("init_tolerance", "float", 1e-10, "the initialization fixed point ends when no value changes by "
                 "more than TOL (1 + |v|), relative, dimensionless", metavar="TOL", setting=True),
              "fixed point: relative change that ends it (default 1e-10)", cli="--init-tolerance",
              attribute="initTolerance", sweep=True, default_help="default 1e-10"),
    RunOption(_o("check_finite", "choice", "yes", "stop on a NaN/Inf output", choices=("yes", "no")),
              "stop on a NaN/Inf output (default True)", sweep=True, unset=True),
    RunOption(_o("tolerance", "float", None, "relative tolerance passed to the FMUs' fmi2SetupExperiment: TOL for "
                 "every FMU, COMPONENT=TOL for one (repeatable, before TOL)", strict=True, setting=True,
                 metavar="TOL|COMPONENT=TOL"),
              "FMU relative tolerance, for all / ``{component: tol}``", cli="--tolerance", attribute="tolerance",
              sweep=True, row="tolerance, tolerances", per_component="tolerances",
              default_help="default: the component's tolerance annotation, else the FMU's DefaultExperiment "
                           "tolerance, else not defined"),
    RunOption(_o("estimate_error", "choice", "no", "run again at half the base step and report, per recorded "
                 "output, the largest difference relative to its range and the Richardson estimate of this run's "
                 "error (in the summary and run.json error_estimate)", choices=("yes", "no")),
              'run again at half the step: ``info["error_estimate"]``', cli="--estimate-error", sweep=True,
              switch=True, execution=False),
    RunOption(_o("me_max_step", "float", None, "largest internal step of the solver of Model Exchange components",
                 strict=True, metavar="SECONDS"),
              "largest internal step [s] of the Model Exchange components' solver\n"
              "(default: a fiftieth of the run, as FMPy)", cli="--me-max-step",
              default_help="default: a fiftieth of the run, as FMPy"),
    # the bounds of the Model Exchange machinery, declared in cosim.fmi.me_limits (whole numbers >= 1,
    # checked there with its messages)
    *(RunOption(_o(name, "integer", getattr(MELimits(), limit), text, minimum=1, metavar="N"), doc, cli=flag,
                parse=int)
      for (name, (limit, flag, text)), doc in zip(ME_LIMIT_OPTIONS.items(), (
          "the ME components' bounds (cosim.fmi.me_limits): calls of one event",
          "iteration (default 100), events per communication step (10000),",
          "internal solver steps per communication step (100000)"))),
)

_BY_NAME = {o.name: o for o in RUN_OPTIONS}
#: the built-in algorithms' options that are run settings (declared on the algorithms), in
#: Gauss-Seidel's order of declaration (it declares every fixed-step one)
_ALGORITHM_SETTINGS = {o.name: o for o in sorted((o for o in builtin_options().values() if o.setting),
                                                 key=lambda o: GaussSeidel.options.index(o)
                                                 if o in GaussSeidel.options else len(GaussSeidel.options))}
_ALGORITHM_ATTRIBUTES = {"feedthrough_tolerance": "feedthroughTolerance", "feedthrough_sweeps": "feedthroughSweeps"}

#: Python name -> (attribute of wc:RunSettings, master default), in the order of run.json's settings
SETTINGS: dict[str, tuple[str, object]] = {
    "algorithm": ("algorithm", "jacobi"),
    **{name: (_ALGORITHM_ATTRIBUTES.get(name, name), o.default) for name, o in _ALGORITHM_SETTINGS.items()},
    **{o.name: (o.attribute, o.option.default) for o in RUN_OPTIONS if o.attribute is not None},
}
#: wc:RunSettings attribute -> Python name
ATTRIBUTES = {attr: key for key, (attr, _) in SETTINGS.items()}

#: the keys of a sweep file's [run] table: the options of cosim.run a sweep may set
SWEEP_KEYS: tuple[str, ...] = (
    tuple(o.name for o in RUN_OPTIONS[:3]) + ("algorithm",) + tuple(_ALGORITHM_SETTINGS)
    + tuple(o.name for o in RUN_OPTIONS[3:] if o.sweep))


def setting_option(key: str) -> Option | None:
    """The declaration of the run setting ``key`` (None for ``algorithm``, checked by the registry)."""
    if key in _ALGORITHM_SETTINGS:
        return _ALGORITHM_SETTINGS[key]
    o = _BY_NAME.get(key)
    return o.option if o is not None and o.attribute is not None else None


def finite_float(positive: bool):
    """An argparse type: a finite float (``positive``: > 0)."""
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        if positive and not x > 0.0:
            raise argparse.ArgumentTypeError(f"{text!r} must be positive")
        return x
    return parse


def _checked(option: Option):
    def parse(text: str):
        try:
            return option.check(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    return parse


def _flag_type(ro: RunOption):
    o = ro.option
    if ro.parse is not None:
        return ro.parse
    if ro.per_component is not None:
        return str                     # TOL or COMPONENT=TOL, split by given_on_command_line
    return finite_float(o.strict) if o.kind == "float" else _checked(o)


def add_run_options(parser, names: tuple[str, ...] | None = None, *, defaults: Mapping[str, Any] | None = None,
                    prefix: str = "") -> list[str]:
    """Add the flags of the run options that have one (``names``: only these, in the order of
    :data:`RUN_OPTIONS`) to an argparse parser; each defaults to None ("not given": the system
    file's, else the master's default), except ``record_every`` (1) and the ``defaults`` of the
    command (``wetclutch``'s step), which its help then names. Floats are checked finite (a step
    positive); integers and choices by the option's own check; ``prefix`` starts each help text
    (``cosim: ``). Returns the names of the options added."""
    defaults = dict(defaults or {})
    unknown = sorted(set(names or ()) - {ro.name for ro in RUN_OPTIONS if ro.cli} | set(defaults) - set(names or ()))
    if unknown:
        raise ValueError(f"add_run_options: {', '.join(unknown)}: not a run option with a flag, or not added")
    added = []
    for ro in RUN_OPTIONS:
        if ro.cli is None or (names is not None and ro.name not in names):
            continue
        o = ro.option
        if ro.switch:
            action = parser.add_argument(ro.cli, dest=ro.name, action="store_true", help=prefix + ro.help)
        else:
            given = ro.name in defaults
            text = f"{o.help} (default: {defaults[ro.name]:g})" if given else ro.help
            action = parser.add_argument(ro.cli, dest=ro.name, type=_flag_type(ro),
                                         default=defaults[ro.name] if given else ro.unset,
                                         action="append" if ro.per_component else "store",
                                         metavar=o.metavar or ("|".join(o.choices) if o.choices else None),
                                         help=prefix + text)
        action.declared_option = ro.option      # derived from the declaration (tests/test_options_declared_once.py)
        added.append(ro.name)
    return added


def _per_component(ro: RunOption, items) -> tuple[Any, dict[str, Any]]:
    """``--tolerance TOL`` (every component) and ``--tolerance COMPONENT=TOL`` (repeatable): the
    value for all (None: not given) and ``{component: value}``; ValueError naming the flag."""
    every, per = None, {}
    check = finite_float(ro.option.strict)
    for item in items or ():
        name, sep, value = item.rpartition("=")
        try:
            x = check(value.strip())
        except argparse.ArgumentTypeError as e:
            raise ValueError(f"{ro.cli} {item!r}: {e}") from None
        if sep:
            per[name.strip()] = x
        else:
            every = x
    return every, per


def given_on_command_line(args, names: tuple[str, ...] | None = None) -> dict:
    """``{keyword: value}`` of the run options with a flag (``names``: only these) that
    :class:`cosim.execution.Execution` takes, as parsed into ``args`` (None: not given); a
    ``COMPONENT=VALUE`` form split into its keyword (``tolerances``). ValueError for a bad one."""
    out = {}
    for ro in RUN_OPTIONS:
        if ro.cli is None or not ro.execution or (names is not None and ro.name not in names):
            continue
        if ro.per_component is not None:
            out[ro.name], out[ro.per_component] = _per_component(ro, getattr(args, ro.name))
        else:
            out[ro.name] = getattr(args, ro.name)
    return out


def execution_keywords() -> dict[str, Any]:
    """``{keyword: value when not given}`` of every run option :class:`cosim.execution.Execution`
    takes: the run's own (:data:`RUN_OPTIONS`, their ``per_component`` keywords) and the
    algorithms' run settings."""
    out: dict[str, Any] = {}
    for ro in RUN_OPTIONS:
        if ro.execution:
            out[ro.name] = ro.unset
            if ro.per_component is not None:
                out[ro.per_component] = None
    out.update({name: None for name in _ALGORITHM_SETTINGS})
    return out


def check_keywords(given: Mapping[str, Any], where: str, also: tuple[str, ...] = ()) -> None:
    """TypeError naming the first keyword of ``given`` that is neither a run option
    (:func:`execution_keywords`) nor one of ``also``, and the nearest known one."""
    known = [*execution_keywords(), *also]
    for key in given:
        if key not in known:
            near = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise TypeError(f"{where} got an unexpected keyword argument {key!r}{hint}; its run options are "
                            f"declared in cosim.run_options (known: {', '.join(known)})")


def run_keywords(given: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Every keyword of :func:`execution_keywords`: the ``given`` ones (checked by
    :func:`check_keywords`), the others their value when not given."""
    check_keywords(given, where)
    return {**execution_keywords(), **given}


def run_table_rows(width: int = 24) -> list[str]:
    """The lines of the run options in the :func:`cosim.run` table (``width``: its first column):
    one row per option with a ``doc``, under its ``row`` names (``start_time, stop_time``), then
    the algorithms' run settings (their :class:`~cosim.algorithm.Option` ``doc``)."""
    rows = [(ro.row or ro.name, ro.doc) for ro in RUN_OPTIONS if ro.doc is not None]
    rows += [(o.name, o.doc) for o in _ALGORITHM_SETTINGS.values() if o.doc is not None]
    lines = []
    for names, doc in rows:
        first, *rest = doc.split("\n")
        lines.append(f"{names:<{width}}{first}")
        lines += [" " * width + x for x in rest]
    return lines
