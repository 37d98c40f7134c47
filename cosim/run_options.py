"""The run's options, declared once: the run's own (:data:`RUN_OPTIONS`) beside each algorithm's
(:attr:`cosim.algorithm.Algorithm.options`), each an :class:`cosim.algorithm.Option`.

From these declarations, and nowhere else, come:

* the run settings of ``wc:RunSettings`` and their master defaults (:data:`SETTINGS`, read by
  :mod:`cosim.run_settings`): the options with ``setting`` (attribute ``attribute``, else the name);
* the keys of a sweep file's ``[run]`` table (:data:`SWEEP_KEYS`, :mod:`cosim_sweep.model`): the
  options with ``sweep``, the algorithm and its run settings;
* the ``cosim run`` flags of the run options with a ``flag`` (:func:`add_run_options`; the
  algorithms' options are added by :func:`cosim.algorithm.registry.add_algorithm_options`) and the
  keyword arguments ``cosim run`` passes on (:func:`given_on_command_line`);
* the rows of those options in the :func:`cosim.run` table (:func:`run_table_rows`).

``RunOption.option`` is the name, kind, default, help and checks; ``cli`` the flag
(``--max-init-iterations``; None: no flag of its own, e.g. ``--tolerance``, which takes
``COMPONENT=TOL`` too); ``attribute`` the ``wc:RunSettings`` attribute of a run setting; ``sweep``
a key of a sweep file's ``[run]``; ``doc`` the text of its row in the :func:`cosim.run` table
(None: it shares the row of another, whose ``row`` names both).
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

from .algorithm.base import Option
from .algorithm.gauss_seidel import GaussSeidel
from .algorithm.registry import builtin_options
from .algorithm.initialization import INITIALIZATIONS as _STRATEGIES

__all__ = ["RunOption", "RUN_OPTIONS", "SETTINGS", "ATTRIBUTES", "SWEEP_KEYS", "INITIALIZATIONS", "setting_option",
           "finite_float", "add_run_options", "given_on_command_line", "run_table_rows"]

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

    @property
    def name(self) -> str:
        return self.option.name


def _o(name, kind, default, help, **kw) -> Option:
    return Option(name, kind, default, help, **kw)


#: the run's own options, in the order of the sweep file's [run] keys (the algorithm and its run
#: settings come after ``stop_time``)
RUN_OPTIONS: tuple[RunOption, ...] = (
    RunOption(_o("step_size", "float", None, "base step [s] (default: osp:FixedStepAlgorithm baseStepSize, else "
                 "the smallest FMU DefaultExperiment stepSize)", strict=True, metavar="H"),
              "base step [s]; default osp:FixedStepAlgorithm, else FMU DefaultExperiment",
              cli="--step-size", sweep=True),
    RunOption(_o("start_time", "float", None, "start time [s] (default: the system's DefaultExperiment startTime, "
                 "else the latest FMU DefaultExperiment startTime, else 0)", metavar="T0"),
              "[s]; default the system's, else the FMUs' DefaultExperiment", cli="--start-time", sweep=True,
              row="start_time, stop_time"),
    RunOption(_o("stop_time", "float", None, "stop time [s] (default: the system's DefaultExperiment stopTime, else "
                 "the earliest FMU DefaultExperiment stopTime)", metavar="T"),
              None, cli="--stop-time", sweep=True),
    RunOption(_o("record_every", "integer", 1, "record every N base steps (default 1)", minimum=1, metavar="N"),
              "observe every N base steps (default 1)", cli="--record-every", sweep=True),
    RunOption(_o("initialization", "choice", "fixed-point", "fixed-point: propagate outputs to inputs until nothing "
                 "changes (default); libcosim: exactly as many passes as libcosim makes (for cross-checks)",
                 choices=INITIALIZATIONS, setting=True),
              '``"fixed-point"`` (default), ``"libcosim"``, an Initialization object',
              cli="--initialization", attribute="initialization", sweep=True),
    RunOption(_o("init_max_iterations", "integer", 100, "bound of the initialization fixed-point iteration "
                 "(default 100)", minimum=1, metavar="N", setting=True),
              "fixed point: bound of its passes (default 100)", cli="--max-init-iterations",
              attribute="maxInitIterations", sweep=True),
    RunOption(_o("init_tolerance", "float", 1e-10, "the initialization fixed point ends when no value changes by "
                 "more than TOL (1 + |v|) (relative, dimensionless; default 1e-10)", metavar="TOL", setting=True),
              "fixed point: relative change that ends it (default 1e-10)", cli="--init-tolerance",
              attribute="initTolerance", sweep=True),
    RunOption(_o("check_finite", "choice", "yes", "stop on a NaN/Inf output", choices=("yes", "no")),
              "stop on a NaN/Inf output (default True)", sweep=True),
    RunOption(_o("tolerance", "float", None, "relative tolerance of every FMU", strict=True, setting=True),
              "FMU relative tolerance, for all / ``{component: tol}``", attribute="tolerance", sweep=True,
              row="tolerance, tolerances"),
    RunOption(_o("estimate_error", "choice", "no", "run again at half the step", choices=("yes", "no")),
              'run again at half the step: ``info["error_estimate"]``', sweep=True),
    RunOption(_o("me_max_step", "float", None, "largest internal step of the solver of Model Exchange components "
                 "(default: a fiftieth of the run, as FMPy)", strict=True, metavar="SECONDS"),
              "largest internal step [s] of the Model Exchange components' solver\n"
              "(default: a fiftieth of the run, as FMPy)", cli="--me-max-step"),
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


def add_run_options(parser, names: tuple[str, ...] | None = None) -> None:
    """Add the flags of the run options that have one (``names``: only these) to an argparse parser;
    each defaults to None ("not given": the system file's, else the master's default), except
    ``record_every`` (1). Floats are checked finite (a step positive); integers and choices by the
    option's own check."""
    for ro in RUN_OPTIONS:
        if ro.cli is None or (names is not None and ro.name not in names):
            continue
        o = ro.option
        kind = finite_float(o.strict) if o.kind == "float" else _checked(o)
        default = o.default if ro.name == "record_every" else None
        parser.add_argument(ro.cli, dest=ro.name, type=kind, default=default,
                            metavar=o.metavar or ("|".join(o.choices) if o.choices else None), help=o.help)


def given_on_command_line(args) -> dict:
    """``{name: value}`` of the run options with a flag, as parsed into ``args`` (None: not given)."""
    return {ro.name: getattr(args, ro.name) for ro in RUN_OPTIONS if ro.cli is not None}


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
