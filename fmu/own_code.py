"""An FMU runs the code it carries, or is not instantiated: :func:`verify`.

Each pythonfmu FMU carries this project's packages (:data:`PACKAGES`) in its ``resources/``
folder. pythonfmu (0.7) and pythonfmu3 (0.3) insert that folder at the front of ``sys.path``
just before they import the FMU's script (the C front ends add the recorded site directories
before that, so those come after it): in a process that has not imported these packages, the FMU
imports its own copies. A process that has imported one of them already keeps it: Python imports
a package once per process, so the FMU would run that other code (the project the master's own
process imported, the copies of another FMU, the script module of another FMU of the same
component, which pythonfmu takes the slave class from).

:func:`verify`, called by every slave's constructor with the FMU's resources folder, compares
each such module with the FMU's copy file by file (the same relative paths, their bytes): every
file of the FMU's copy (but ``__pycache__``) must be in the imported package's folder with the
same bytes, and no compiled extension may be there that the FMU's copy lacks in the same folder
(it would replace a Python fallback). Files the FMU does not carry (the build-only modules of
``fmu/``) do not count. Same content: the FMU runs (the normal case: FMUs built from the checkout
that runs them). Different: :class:`ForeignCodeError`, whose one-line message names the FMU, the
package, the first differing file, both locations and the way out; pythonfmu logs it (status
fatal) and fmi2Instantiate / fmi3Instantiate return NULL.

The verdict is cached per resources folder, module and imported location for the process; the
contents of an imported folder are read once (kept for later comparisons: a host such as FMPy's
``simulate_fmu`` removes the folder it unpacked an FMU into, while its modules stay imported).
What such a removed folder held but the process had not imported yet (``blocks.library.vehicle``
when FMPy's ``simulate_fmu`` ran ``Motor.fmu`` first, then ``Vehicle.fmu``) is imported from a copy
with the same files on ``sys.path``, the next FMU's (:class:`_GoneFolderFinder`, installed by the
first :func:`verify`), as it would have been from the removed folder; a copy with other files
refuses the import (:class:`ForeignCodeError`), and nothing else is taken instead (not the
project's modules, which setuptools' editable finder would give).
"""
from __future__ import annotations

import hashlib
import os
import sys
from importlib.machinery import EXTENSION_SUFFIXES, PathFinder

__all__ = ["PACKAGES", "ForeignCodeError", "verify"]

#: the packages of this project every component FMU carries in its resources (the order in which
#: :func:`fmu.build.sources_digest` hashes them)
PACKAGES = ("blocks", "siunits", "fmu")

#: why the FMU is refused, and the way out (a component of a co-simulation: its own worker process)
_WAY_OUT = ("Run the component in a process of its own that has not imported {package} "
            "(cosim run --isolate {component}), or rebuild the FMU from the sources this process runs "
            "(python build_fmu.py)")
#: the isolated worker of cosim imports siunits itself (cosim.fmi.units): there only a rebuild helps
_WAY_OUT_SIUNITS = ("Rebuild the FMU from the sources this process runs (python build_fmu.py): "
                    "siunits is imported by cosim itself, also in its isolated worker processes")


class ForeignCodeError(RuntimeError):
    """The process has imported a package (or script module) that differs from the FMU's copy."""


#: (resources folder, module name, imported location) -> None (same code) or the refusal's text
_VERDICTS: dict[tuple[str, str, str], str | None] = {}
#: real path of a package folder or script file -> {relative path: SHA-256 of its bytes}
_CONTENTS: dict[str, dict[str, bytes] | None] = {}


def verify(resources: str | None, slave_class: type, instance_name: str = "") -> None:
    """Raise :class:`ForeignCodeError` unless every package of :data:`PACKAGES` that the process has
    imported, and the script module that defined ``slave_class`` or one of its bases (a top-level
    module beside the packages in ``resources``), is the FMU's own copy in ``resources`` or has the
    same files. ``resources``: the FMU's resources folder (None: not an FMU, e.g. a slave made in a
    test: nothing to check); the model (``slave_class``'s name) and ``instance_name`` go into the
    message."""
    if not resources:
        return
    if _GoneFolderFinder not in sys.meta_path:      # after the path finder, before any other
        at = sys.meta_path.index(PathFinder) + 1 if PathFinder in sys.meta_path else len(sys.meta_path)
        sys.meta_path.insert(at, _GoneFolderFinder)
    modules = [(name, sys.modules[name]) for name in PACKAGES if name in sys.modules]
    modules += _script_modules(slave_class)
    for name, module in modules:
        loaded = getattr(module, "__file__", None)
        if loaded is None:
            continue
        if hasattr(module, "__path__"):              # a package: its folder
            loaded, own = os.path.dirname(loaded), os.path.join(resources, name)
        else:
            own = os.path.join(resources, os.path.basename(loaded))
        key = (resources, name, loaded)
        if key not in _VERDICTS:
            _VERDICTS[key] = _judge(own, name, loaded, slave_class.__name__, instance_name)
        if _VERDICTS[key]:
            raise ForeignCodeError(_VERDICTS[key])


def _script_modules(slave_class: type) -> list[tuple[str, object]]:
    """(name, module) of the top-level modules, not packages, that defined ``slave_class`` and its
    bases (pythonfmu imports an FMU's script as such a module, and takes the class from it)."""
    found = {}
    for cls in slave_class.__mro__:
        name = cls.__module__
        module = sys.modules.get(name)
        if "." in name or name in PACKAGES or name == "builtins" or module is None or hasattr(module, "__path__"):
            continue
        if getattr(module, cls.__qualname__, None) is cls:
            found[name] = module
    return list(found.items())


def _judge(own: str, name: str, loaded: str, model: str, instance_name: str) -> str | None:
    """None when the module ``name`` imported from ``loaded`` (a package's folder, a module's file)
    is the FMU's copy ``own`` or has its files (or the FMU carries none); else the refusal's text."""
    if not os.path.exists(own):
        return None                                 # the FMU carries no copy: nothing to run instead
    own_real, loaded_real = os.path.realpath(own), os.path.realpath(loaded)
    if own_real == loaded_real:
        _contents(loaded_real)                      # kept: the folder may be gone when compared later
        return None
    theirs, mine = _contents(loaded_real), _read(own_real)
    if theirs is None:
        detail = f"{name} was imported from {loaded}, whose files are no longer there"
    else:
        first = _first_difference(mine, theirs)
        if first is None:
            return None
        detail = f"{name} was imported from {loaded}, " + _difference_text(first, own, loaded, mine, theirs)
    resources = os.path.dirname(own)
    where = " ".join(filter(None, ("FMU", model, f"(instance {instance_name})" if instance_name else "")))
    way_out = (_WAY_OUT_SIUNITS if name == "siunits" else _WAY_OUT).format(
        package=name, component=instance_name or model or "COMPONENT")
    return (f"{where} with resources {resources} is not instantiated: this process has already imported "
            f"another {name} than the FMU carries, and the FMU would run that code instead of its own: "
            f"{detail}. {way_out}.")


def _difference_text(first: str, own: str, loaded: str, mine: dict, theirs: dict) -> str:
    """How the imported ``loaded`` differs from the FMU's ``own`` in the file ``first`` (of
    :func:`_first_difference`), with both locations."""
    if not os.path.isdir(own):
        return f"which differs from the FMU's {own}"
    here, there = os.path.join(own, first), os.path.join(loaded, first)
    if first not in theirs:
        return f"which lacks the FMU's {first} ({here})"
    if first not in mine:
        return f"which has {first} ({there}), a compiled extension the FMU lacks"
    return f"whose {first} ({there}) differs from the FMU's ({here})"


def _contents(real: str) -> dict[str, bytes] | None:
    """The files of an imported package folder (or script file), read once per process
    (None: gone)."""
    if real not in _CONTENTS:
        _CONTENTS[real] = _read(real) if os.path.exists(real) else None
    return _CONTENTS[real]


def _read(root: str) -> dict[str, bytes]:
    """{path relative to ``root`` ('/'-separated; a file: its name): SHA-256 of its bytes} of
    every file below the folder ``root`` but those of ``__pycache__``."""
    if os.path.isfile(root):
        return {os.path.basename(root): _digest(root)}
    found = {}
    for folder, dirs, names in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        rel = os.path.relpath(folder, root)
        for file in names:
            path = os.path.join(folder, file)
            if os.path.isfile(path):
                found[file if rel == "." else f"{rel}/{file}".replace(os.sep, "/")] = _digest(path)
    return found


def _digest(path: str) -> bytes:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).digest()


def _first_difference(mine: dict[str, bytes], theirs: dict[str, bytes]) -> str | None:
    """The first (sorted) file of ``mine`` that ``theirs`` lacks or holds with other bytes, else
    the first compiled extension of ``theirs`` in a folder of ``mine`` that ``mine`` lacks; None:
    the same code."""
    for rel in sorted(mine):
        if theirs.get(rel) != mine[rel]:
            return rel
    folders = {os.path.dirname(rel) for rel in mine}
    for rel in sorted(theirs):
        if rel not in mine and rel.endswith(tuple(EXTENSION_SUFFIXES)) and os.path.dirname(rel) in folders:
            return rel
    return None


class _GoneFolderFinder:
    """The finder of the modules of an imported package of :data:`PACKAGES` whose folder is gone:
    from the first folder ``<entry>/<package>`` of ``sys.path`` (the FMU being imported) when its
    files are those the gone folder held (:data:`_CONTENTS`); other files: :class:`ForeignCodeError`;
    none: :class:`ModuleNotFoundError` at once, so that no later finder (setuptools' editable
    finder maps the direct children of the project's packages to its checkout) mixes other code
    into the package."""

    @staticmethod
    def find_spec(fullname: str, path=None, target=None):
        top = fullname.partition(".")[0]
        package = sys.modules.get(top)
        if top not in PACKAGES or not path or getattr(package, "__file__", None) is None \
                or any(os.path.isdir(p) for p in path):
            return None
        gone = os.path.dirname(package.__file__)
        kept = _CONTENTS.get(os.path.realpath(gone))
        copy = next((os.path.join(e, top) for e in sys.path if e and os.path.isdir(os.path.join(e, top))), None)
        if not kept or copy is None:
            raise ModuleNotFoundError(f"No module named {fullname!r}: its package {top} was imported from {gone}, "
                                      f"which no longer exists, and no copy of the same files is on sys.path",
                                      name=fullname)
        refusal = _judge(copy, top, gone, "", "")     # the FMU being imported: pythonfmu put it first
        if refusal:
            raise ForeignCodeError(refusal)
        return PathFinder.find_spec(fullname, [os.path.join(copy, os.path.relpath(p, gone)) for p in path])
