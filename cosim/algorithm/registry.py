"""The registry of master algorithms: command-line names to :class:`~cosim.algorithm.base.Algorithm`
classes, and the options each declares.

An algorithm is named (``--algorithm``, ``algorithm=`` in Python, a sweep file, a system file's
``wc:RunSettings algorithm``) in one of the forms of :mod:`cosim.plugins`, and in no other:

* a built-in name (:data:`BUILTIN`: ``jacobi``, ``gauss-seidel``);
* an entry point of the group ``cosim.algorithms`` (by its name or ``module:Class``), registered
  by an installed distribution::

      [project.entry-points."cosim.algorithms"]
      my-scheme = "mypackage.scheme:MyScheme"

* an explicit file ``PATH.py:Class`` (relative to the naming file's folder, or the working
  directory on the command line), loaded under a private module name.

``cosim run`` and ``wetclutch downshift`` build their ``--algorithm`` choices and the options of
the algorithms from here (:func:`add_algorithm_options`): a new algorithm's options appear on
both commands without an edit of either.
"""
from __future__ import annotations

import argparse
from typing import Iterable

from ..plugins import PluginError, check_plugin, load_plugin
from .base import Algorithm, Option
from .gauss_seidel import GaussSeidel
from .jacobi import Jacobi
from .variable_step import VariableStep

__all__ = ["BUILTIN", "GROUP", "algorithm_class", "check_algorithm", "algorithm_names", "builtin_options",
           "add_algorithm_options", "options_of", "algorithm_in_argv"]

#: the entry-point group of algorithm plug-ins
GROUP = "cosim.algorithms"
#: the built-in algorithms by command-line name
BUILTIN: dict[str, type[Algorithm]] = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "variable": VariableStep}
_ALIASES = {"gs": "gauss-seidel", "gaussseidel": "gauss-seidel", "gauss_seidel": "gauss-seidel"}


def _builtin_name(spec: str) -> str | None:
    text = spec.strip().lower()
    text = _ALIASES.get(text, text)
    return text if text in BUILTIN else None


def check_algorithm(spec, *, base_dir=None, source=None, key: str = "algorithm", files: bool = True) -> str:
    """The canonical name of an algorithm (a built-in's name, an entry point, an absolute
    ``PATH.py:Class``); imports nothing. :class:`PluginError` (one line) for any other form, and
    for a file unless ``files`` (a system file names built-ins and entry points only: it must not
    make the master import Python code that travels with it)."""
    if isinstance(spec, str) and _builtin_name(spec):
        return _builtin_name(spec)
    if not files and isinstance(spec, str) and spec.rpartition(":")[0].endswith(".py"):
        raise PluginError(f"{source + ': ' if source else ''}{key} = {spec!r}: a system file names an algorithm by a "
                          f"built-in name ({', '.join(BUILTIN)}) or an entry point of {GROUP}; a file "
                          f"PATH.py:CLASS is given on the command line or in Python")
    return check_plugin(spec, GROUP, builtins=BUILTIN, base_dir=base_dir, source=source, key=key, form="CLASS")


def algorithm_class(spec, *, base_dir=None, source=None, key: str = "algorithm") -> type[Algorithm]:
    """The :class:`Algorithm` subclass that ``spec`` names (module docstring); a class passed in is
    returned as it is. PluginError when it names something else than an Algorithm class."""
    if isinstance(spec, type) and issubclass(spec, Algorithm):
        return spec
    name = check_algorithm(spec, base_dir=base_dir, source=source, key=key)
    if name in BUILTIN:
        return BUILTIN[name]
    cls = load_plugin(name, GROUP, base_dir=base_dir, source=source, key=key, form="CLASS")
    if not (isinstance(cls, type) and issubclass(cls, Algorithm)):
        where = f"{source}: " if source else ""
        raise PluginError(f"{where}{key} = {spec!r} is not a subclass of cosim.algorithm.Algorithm "
                          f"(it is {type(cls).__name__} {getattr(cls, '__name__', cls)!r})")
    return cls


def algorithm_names() -> list[str]:
    """The built-in names and the names of the installed entry points of :data:`GROUP`."""
    from importlib.metadata import entry_points
    return list(BUILTIN) + sorted(ep.name for ep in entry_points(group=GROUP) if ep.name not in BUILTIN)


def options_of(classes: Iterable[type[Algorithm]]) -> dict[str, tuple[Option, list[str]]]:
    """``{option name: (Option, [algorithm names declaring it])}`` in order of first declaration."""
    out: dict[str, tuple[Option, list[str]]] = {}
    for cls in classes:
        for o in cls.options:
            entry = out.setdefault(o.name, (o, []))
            if entry[0] != o:
                raise ValueError(f"algorithm {cls.name}: option {o.name} differs from the one of "
                                 f"{', '.join(entry[1])} (an option name has one meaning)")
            entry[1].append(cls.name)
    return out


def builtin_options() -> dict[str, Option]:
    """The options of the built-in algorithms, by name."""
    return {name: o for name, (o, _) in options_of(BUILTIN.values()).items()}


def algorithm_in_argv(argv: list[str]) -> str | None:
    """The value of ``--algorithm`` in a command line (``--algorithm X`` or ``--algorithm=X``)."""
    value = None
    for i, a in enumerate(argv):
        if a == "--algorithm" and i + 1 < len(argv):
            value = argv[i + 1]
        elif a.startswith("--algorithm="):
            value = a.split("=", 1)[1]
    return value


def _arg_type(option: Option):
    def parse(text: str):
        try:
            return option.check(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    return parse


def add_algorithm_options(parser, *, default=None, extra=None, prefix: str = "") -> list[type[Algorithm]]:
    """Add ``--algorithm`` and the options of the built-in algorithms (and of the plug-in ``extra``
    names, when it loads) to an argparse ``parser``; every option defaults to None ("not given":
    the system file's, else the algorithm's default). ``prefix`` starts each help text (``cosim: ``).
    Returns the classes whose options were added."""
    classes = list(BUILTIN.values())
    if extra and not _builtin_name(extra):
        try:
            cls = algorithm_class(extra, key="--algorithm")
        except PluginError:
            cls = None               # refused again, in one line, when the run resolves it
        if cls is not None and cls not in classes:
            classes.append(cls)
    names = algorithm_names()
    chooser = parser.add_argument("--algorithm", metavar="|".join(names) + "|PATH.py:CLASS", default=default,
                        help=f"{prefix}co-simulation algorithm: {', '.join(names)} (built-in, or an entry point of "
                             f"the group {GROUP}), or a class in a file PATH.py:CLASS (default: "
                             f"{default or 'the system file wc:RunSettings, else jacobi'})")
    chooser.declared_option = "algorithm"      # the run setting of the registry's names
    for name, (o, owners) in options_of(classes).items():
        default_text = ", ".join(o.default) if isinstance(o.default, (list, tuple)) else o.default
        which = "" if set(owners) >= set(BUILTIN) else f"{', '.join(owners)}: "
        default = ("" if o.default is None and not o.setting else
                   f" (default: the system file's wc:RunSettings, else {default_text})" if o.setting else
                   f" (default {default_text})")
        action = parser.add_argument(o.flag, dest=name, type=_arg_type(o), default=None,
                                     metavar=o.metavar or ("|".join(o.choices) if o.choices else None),
                                     help=f"{prefix}{which}{o.help}{default}")
        action.declared_option = o      # derived from the declaration (tests/test_options_declared_once.py)
    return classes
