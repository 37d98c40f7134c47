"""Plug-ins named in a file or on a command line: one rule for every plug-in group.

The groups: ``cosim.kpis`` (a sweep's KPI function, :mod:`cosim_sweep`) and ``cosim.algorithms``
(a master algorithm class, :mod:`cosim.algorithm.registry`: ``--algorithm``, ``algorithm=``, a
sweep file, a system file's ``wc:RunSettings``). A name is one of three forms, and no other:

* a **built-in** name of the caller (``final_values``, ``jacobi``);
* an **entry point** of the group, by its name (``wetclutch.downshift``) or by its value
  (``wetclutch.robustness:downshift_sweep_kpis``): code that an installed distribution registered;
* an **explicit file** ``PATH.py:FUNCTION`` or ``PATH.py:CLASS`` (``PATH`` relative to the naming
  file's folder, or to the working directory on a command line, or absolute; a regular file),
  loaded under a private module name and never put on ``sys.path``.

Anything else (``subprocess:run``, ``os:system``, a module found on ``sys.path`` or in the
working directory) is refused with a :class:`PluginError` naming the file, the key and the forms.
:func:`drop_working_directory` removes the working directory that ``python -m cosim...`` puts
first on ``sys.path``. This module imports only ``os``, ``stat``, ``sys`` and ``cosim.errors`` at
its top, so that it can be imported before anything else.
"""
from __future__ import annotations

import os
import stat
import sys

from .errors import CosimError

__all__ = ["PluginError", "check_plugin", "load_plugin", "drop_working_directory", "LOADED"]

#: The plug-ins this process has loaded, by (group, spec, base folder): the module's one piece of
#: state, so that a sweep worker checks and loads a KPI once, not for every run. Per process;
#: ``LOADED.clear()`` forgets them (the files are then executed anew on the next load).
LOADED: dict = {}


class PluginError(CosimError, ValueError):
    """A plug-in named in a file is not one of the allowed forms, or cannot be loaded."""


def _where(source, key: str, spec: str) -> str:
    return (f"{source}: " if source else "") + f"{key} = {spec!r}"


def _split(spec: str):
    """``(target, attribute)`` of ``TARGET:ATTR`` (the last colon), or None."""
    target, sep, attr = spec.rpartition(":")
    if not sep or not target or not attr or not all(p.isidentifier() for p in attr.split(".")):
        return None
    return target, attr


def _entry_point(spec: str, group: str):
    from importlib.metadata import entry_points
    eps = list(entry_points(group=group))
    return next((ep for ep in eps if ep.name == spec), None) or next(
        (ep for ep in eps if ep.value.replace(" ", "") == spec.replace(" ", "")), None)


def check_plugin(spec: str, group: str, *, builtins=(), base_dir=None, source=None, key: str = "plugin",
                 form: str = "FUNCTION") -> str:
    """The canonical form of ``spec`` (an explicit file made absolute), imports nothing.

    ``builtins``: the caller's built-in names; ``base_dir``: the folder of the naming file (for a
    relative ``PATH.py``); ``source``, ``key``: the file and its key, ``form``: what the file
    names (``FUNCTION``, ``CLASS``), for the message. Raises
    :class:`PluginError` (one line) for anything but the three forms of the module docstring."""
    if not isinstance(spec, str):
        raise PluginError(f"{_where(source, key, spec)}: give a string")
    if spec in builtins or _entry_point(spec, group) is not None:
        return spec
    parts = _split(spec)
    if parts is not None and parts[0].endswith(".py"):
        path = os.path.expanduser(parts[0])
        if not os.path.isabs(path):
            path = os.path.join(os.fspath(base_dir) if base_dir is not None else os.getcwd(), path)
        path = os.path.abspath(path)
        try:
            mode = os.stat(path).st_mode
        except OSError as e:
            raise PluginError(f"{_where(source, key, spec)}: cannot read {path}: {e.strerror}") from None
        if not stat.S_ISREG(mode):
            raise PluginError(f"{_where(source, key, spec)}: {path} is not a regular file")
        return f"{path}:{parts[1]}"
    from importlib.metadata import entry_points
    names = sorted(ep.name for ep in entry_points(group=group))
    raise PluginError(
        f"{_where(source, key, spec)} is not allowed: give a built-in ({', '.join(sorted(builtins)) or 'none'}), "
        f"an entry point of the group {group!r} ({', '.join(names) or 'none installed'}; by name or "
        f"module:{form.lower()}), or a file PATH.py:{form} (relative to the file's folder or absolute)")


def load_plugin(spec: str, group: str, *, builtins=None, base_dir=None, source=None, key: str = "plugin",
                form: str = "FUNCTION"):
    """Resolve a plug-in named in a file: :func:`check_plugin`, then the object it names.

    ``builtins``: ``{name: object}`` of the caller. A built-in is returned as it is, an entry
    point is loaded (``EntryPoint.load``), an explicit file is executed as a module of a private
    name (``cosim_plugin_<hash>``, in ``sys.modules`` so that pickling works). Cached per process
    (a worker checks and loads once, not for every run)."""
    builtins = dict(builtins or {})
    if isinstance(spec, str) and spec in builtins:
        return builtins[spec]
    cache_key = (group, spec, None if base_dir is None else os.fspath(base_dir))
    if isinstance(spec, str) and cache_key in LOADED:
        return LOADED[cache_key]
    canonical = check_plugin(spec, group, builtins=builtins, base_dir=base_dir, source=source, key=key, form=form)
    ep = _entry_point(canonical, group)
    try:
        obj = ep.load() if ep is not None else _load_file(*_split(canonical))
    except Exception as e:
        raise PluginError(f"{_where(source, key, spec)}: {type(e).__name__}: {e}") from None
    LOADED[cache_key] = obj
    return obj


def _load_file(path: str, attr: str):
    import hashlib
    import importlib.util
    name = "cosim_plugin_" + hashlib.sha256(path.encode()).hexdigest()[:16]
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise AttributeError(f"{path} has no {attr!r}") from None
    return obj


def drop_working_directory() -> None:
    """Under ``python -m cosim...`` (or ``python -m cosim_<name>...``: a package of the master's
    family above it, as ``cosim_sweep``, which imports cosim before anything else): remove the
    working directory that Python put first on ``sys.path``, and set ``PYTHONSAFEPATH=1`` for the
    processes started from here (Dask's spawned workers), so that a ``.py`` in the working
    directory is never imported. Nothing otherwise (a program of the user's keeps its ``sys.path``)."""
    top = _main_module().split(".")[0]
    if top != "cosim" and not top.startswith("cosim_"):
        return
    if sys.path and (sys.path[0] in ("", ".") or os.path.realpath(sys.path[0]) == os.path.realpath(os.getcwd())):
        del sys.path[0]
    os.environ["PYTHONSAFEPATH"] = "1"


def _main_module() -> str:
    """The module of ``python [OPTIONS] -m MODULE`` in ``sys.orig_argv``, else ``""``."""
    argv = list(getattr(sys, "orig_argv", []))[1:]
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "-m":
            return argv[i + 1] if i + 1 < len(argv) else ""
        if a.startswith("-m"):
            return a[2:]
        if a in ("-X", "-W"):        # options with a value
            i += 2
            continue
        if a == "-c" or a == "-" or not a.startswith("-"):
            return ""                # a command, stdin or a script: the rest are its arguments
        i += 1
    return ""
