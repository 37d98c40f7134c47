"""Build the component FMUs with pythonfmu (the code behind ``build_fmu.py``).

Each FMU carries in its ``resources/`` everything of this project it needs
(:data:`PACKAGES`): the ``blocks`` package (with the nominal parameter set), the
``siunits`` units table it declares its units with, and the ``fmu`` adapter, copied
from wherever they are imported from (every component FMU of a build the same copies), so a
built FMU runs where Python 3 with numpy and scipy is installed, without this project. It
runs these copies, not the project's nor another FMU's: in a process that has not imported the
packages, pythonfmu puts the resources first on ``sys.path``; where the process has imported
them already, the FMU compares them with its copies at instantiation and refuses to run other
code (:mod:`fmu.own_code`).

The copy of ``blocks`` includes its compiled extensions (``blocks/native``, built by
``pip install .`` into site-packages or by ``python setup.py build_ext --inplace`` next to
their sources) for the interpreter that builds the FMUs, the one that runs them in-process.
Where an extension is missing (no compiler) or older than its source, the FMUs are built all
the same and run its Python fallback (same results, slower); the build logs a warning.

Interfaces (``interface``): ``"cs"`` (the default) builds the FMI 2.0 Co-Simulation FMUs;
``"me"`` builds the components of :data:`MODEL_EXCHANGE_COMPONENTS` as FMI 2.0 Model Exchange
FMUs (:mod:`fmu.model_exchange`, from a script written into the builder's folder that derives
the component's class and :class:`fmu.model_exchange.ModelExchangeSlave`), ``"both"`` as FMUs
with both interfaces; same variables, units and files names ``<name>.fmu``. A folder holds
the FMUs of one interface: its stamp names the interface (none: ``"cs"``), and building
another interface into it removes the stamp.

Besides the five component FMUs, the vendor C FMUs of ``fmu/vendor/`` are built with the
system C compiler (:mod:`fmu.cfmu`): ``vehicle_kmh.fmu``, the vehicle of the
``downshift-native-vehicle`` system.

Builds into one folder are safe to start together (several ``build_fmu.py`` or
``wetclutch`` runs): everything that writes there (the builds, the ``.sources.sha256`` stamp)
and the freshness check run under one ``flock`` on ``<folder>/.build.lock``
(:func:`fmu.filelock.exclusive_lock`, never stale after ``kill -9``); each FMU is built in a
private folder ``<folder>/.building-<pid>-*`` and moved into place with ``os.replace``, so an
FMU under its final name is always whole. A builder killed mid-build leaves its private
folder, which the next build removes.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib
import logging
import os
import shutil
import sys
import tempfile
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path
from typing import Callable

from fmu import own_code, shim
from fmu.cfmu import VENDOR_DIR, CFmuError, compile_c_fmu
from fmu.components import COMPONENTS as _TABLE
from fmu.filelock import exclusive_lock

#: FMU model name -> the thin script in fmu/ that pythonfmu builds (the table :data:`fmu.components.COMPONENTS`)
COMPONENTS = {name: c.script for name, c in _TABLE.items()}

#: the interfaces :func:`build` makes: Co-Simulation, Model Exchange, both
INTERFACES = ("cs", "me", "both")
#: the components that are also exported as Model Exchange FMUs (:data:`fmu.components.COMPONENTS`);
#: the others stay Co-Simulation, for the reason the table gives
MODEL_EXCHANGE_COMPONENTS = tuple(name for name, c in _TABLE.items() if c.model_exchange)
#: the modelDescription interfaces of each non-default interface
_ME_INTERFACES = {"me": ("ModelExchange",), "both": ("ModelExchange", "CoSimulation")}

#: vendor C FMU name -> its source folder (``<name>.c``, ``modelDescription.xml``)
VENDOR_FMUS = {"vehicle_kmh": VENDOR_DIR / "vehicle_kmh"}

#: the packages of this project packed into every component FMU (:data:`fmu.own_code.PACKAGES`, from
#: where this process imports them; hashed by :func:`sources_digest`)
PACKAGES = {name: Path(importlib.import_module(name).__file__).parent for name in own_code.PACKAGES}
#: what of ``fmu/`` only builds FMUs and is left out of their resources (names at any depth: fmi3/build.py,
#: the FMI 3.0 front end's sources fmi3/front and fmi3/pack.py too), so that the FMI 2.0 and 3.0 FMUs of
#: the same sources carry the same copy of ``fmu``
BUILD_ONLY = ("build.py", "components.py", "shim", "shim.py", "cfmu.py", "filelock.py", "vendor", "standalone",
              "front", "pack.py")

#: the stamp of a built folder: the digest of the sources its FMUs were built from
STAMP = ".sources.sha256"
#: the lock file that serializes the builds into a folder
LOCK = ".build.lock"
#: prefix of a builder's private folder inside the FMU folder
WORK_PREFIX = ".building-"
#: the files of a package that make what it computes (code, data, compiled sources, model descriptions)
SOURCE_SUFFIXES = (".py", ".toml", ".c", ".h", ".xml")

#: compiled extensions an FMU should carry: (package, module path in it, its C source there,
#: what runs without it)
EXTENSIONS = [("blocks", "native/_hydraulic", ("native/hydraulic.c", "native/rodas3.h"),
               "the HydraulicUnit integrates in Python (same results, several times slower)"),
              ("blocks", "native/_stepper", ("native/stepper.c", "native/rodas3.h"),
               "the other components integrate in Python (same results, two to three times slower)")]

log = logging.getLogger(__name__)


class BuildError(RuntimeError):
    """An FMU could not be built; the message names it."""


def copy_packages(staging: Path) -> dict[str, Path]:
    """{name: its copy in ``staging``} of :data:`PACKAGES`, without caches and :data:`BUILD_ONLY`:
    what every component FMU, FMI 2.0 and 3.0, carries (the same files: :mod:`fmu.own_code`)."""
    out = {}
    for name, source in PACKAGES.items():
        out[name] = staging / name
        shutil.copytree(source, out[name], ignore=shutil.ignore_patterns("__pycache__", "*.pyc", *BUILD_ONLY))
    return out


def _stage_packages(staging: Path) -> dict[str, Path]:
    """Copies of the packages an FMU needs (:func:`copy_packages`), for pythonfmu to pack."""
    out = copy_packages(staging)
    _check_extensions(out)
    return out


#: slack of the "older than its source" check [s]: ``build_ext --inplace`` copies the built
#: extension with its modification time truncated to whole seconds
_MTIME_SLACK = 2.0


def _check_extensions(staged: dict[str, Path]) -> None:
    """Log a warning for each compiled extension that is not among the staged files for this
    interpreter (any of its extension suffixes), or older than one of its C sources next to it."""
    for package, module, sources, without in EXTENSIONS:
        root = staged[package]
        candidates = (root / f"{module}{suffix}" for suffix in EXTENSION_SUFFIXES)
        found = [path for path in candidates if path.is_file()]
        if not found:
            log.warning("%s.%s is not built: %s. Build it with a C compiler: pip install . "
                        "(or python setup.py build_ext --inplace in a checkout)",
                        package, module.replace("/", "."), without)
            continue
        built = found[0].stat().st_mtime + _MTIME_SLACK
        newer = [c for c in (PACKAGES[package] / s for s in sources) if c.is_file() and built < c.stat().st_mtime]
        if newer:
            log.warning("%s is older than %s: the FMUs carry a stale build (python setup.py "
                        "build_ext --inplace)", found[0].name, ", ".join(map(str, newer)))



# ---------------------------------------------------------------------------- freshness
def _files_below(root: Path, suffixes: tuple[str, ...]) -> list[tuple[tuple[str, ...], str]]:
    """``(parts, path)`` of each regular file below ``root`` whose suffix is one of ``suffixes``:
    ``parts`` the path relative to ``root``'s parent, split; sorted as ``sorted(root.rglob("*"))``
    sorts them (by parts), with :func:`os.walk` (a few ms where pathlib's rglob took ~10 per call:
    the freshness check runs on every ``wetclutch downshift``)."""
    base = str(root.parent)
    found = []
    for folder, _, names in os.walk(root, followlinks=True):
        rel = tuple(os.path.relpath(folder, base).split(os.sep))
        for name in names:
            path = os.path.join(folder, name)
            if os.path.splitext(name)[1] in suffixes and os.path.isfile(path):
                found.append(((*rel, name), path))
    return sorted(found)


def hash_sources(h, roots) -> None:
    """Feed ``h`` (a hashlib object) with the path and bytes of each source file under ``roots``
    (files with a suffix in :data:`SOURCE_SUFFIXES`, in sorted order, paths relative to each
    root's parent)."""
    for root in map(Path, roots):
        _hash_files(h, _files_below(root, SOURCE_SUFFIXES))


def _hash_files(h, files) -> None:
    for parts, path in files:
        h.update("/".join(parts).encode())
        with open(path, "rb") as fh:
            h.update(fh.read())


#: the last :func:`sources_digest` of this process: (the files' stat signature, the digest)
_LAST_DIGEST: dict[str, tuple] = {}


def sources_digest() -> str:
    """SHA-256 (hex) over the files the FMUs are made of (the sources and data of
    :data:`PACKAGES`, the vendor C FMUs of ``fmu/`` among them), and the compiled extensions
    packed with them, their names and bytes (an FMU built before ``blocks.native`` was compiled
    runs the pure-Python path: it is rebuilt once it is; an extension compiled again into other
    bytes makes the FMUs other code than the process's, which :mod:`fmu.own_code` refuses: they
    are rebuilt).

    The packages are walked on every call; their files are read again only when one was added,
    removed, replaced or written since the last call of this process (its path, inode, size,
    modification and change times [ns]: a file rebuilt or edited between two calls is seen)."""
    found = [_files_below(root, (*SOURCE_SUFFIXES, ".so")) for root in PACKAGES.values()]
    signature = []
    for files in found:
        for _, path in files:
            st = os.stat(path)
            signature.append((path, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns))
    signature = tuple(signature)
    last = _LAST_DIGEST.get("packages")
    if last is not None and last[0] == signature:
        return last[1]
    h = hashlib.sha256()
    for files in found:
        _hash_files(h, [f for f in files if os.path.splitext(f[1])[1] in SOURCE_SUFFIXES])
    for files in found:
        _hash_files(h, [f for f in files if f[1].endswith(".so")])
    digest = h.hexdigest()
    _LAST_DIGEST["packages"] = (signature, digest)
    return digest


def all_names(interface: str = "cs") -> list[str]:
    """Every FMU :func:`build` makes for ``interface``: the components, then the vendor C FMUs
    (Co-Simulation); :data:`MODEL_EXCHANGE_COMPONENTS` (Model Exchange, both)."""
    _check_interface(interface)
    return [*COMPONENTS, *VENDOR_FMUS] if interface == "cs" else list(MODEL_EXCHANGE_COMPONENTS)


def _check_interface(interface: str) -> None:
    if interface not in INTERFACES:
        raise BuildError(f"unknown interface {interface!r}; choose from {', '.join(INTERFACES)}")


def _stamp_text(digest: str, interface: str) -> str:
    """The stamp of a folder of ``interface`` FMUs built from sources of ``digest``."""
    return digest if interface == "cs" else f"{digest} {interface}"


def fmu_paths(out_dir: str | Path, interface: str = "cs") -> dict[str, Path]:
    """{name: ``out_dir/<name>.fmu``} for every FMU of :func:`all_names`."""
    return {name: Path(out_dir) / f"{name}.fmu" for name in all_names(interface)}


def ensure_built(out_dir: str | Path, log: Callable[[str], None] | None = None,
                 interface: str = "cs") -> dict[str, Path]:
    """Build every FMU into ``out_dir`` if one is missing or the sources changed since the
    folder's stamp was written; return {name: path} (:func:`fmu_paths`). The check, the build
    and the stamp run under the folder's lock: of several processes started together one
    builds, the others wait and find the FMUs fresh. ``log`` is told when a build starts and
    when the lock is held by another process for more than a second."""
    out_dir = Path(out_dir)
    paths = fmu_paths(out_dir, interface)
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(exclusive_lock(out_dir / LOCK, wait_message=log))
        except OSError as exc:      # a folder this process may read but not write: fresh, or refused
            if _fresh(out_dir, _stamp_text(sources_digest(), interface), paths):
                return paths
            raise BuildError(f"the FMUs in {out_dir} are missing or older than their sources, and the "
                             f"folder cannot be written ({exc.strerror or exc})") from exc
        stamp = _stamp_text(sources_digest(), interface)
        if _fresh(out_dir, stamp, paths):
            return paths
        if log:
            log(f"building the FMUs into {out_dir} (missing or older than their sources)")
        _build_locked(all_names(interface), out_dir, interface)
        _write_stamp(out_dir, stamp)
    return paths


def _fresh(out_dir: Path, digest: str, paths: dict[str, Path]) -> bool:
    """The folder's stamp is ``digest`` and every FMU is there."""
    stamp = out_dir / STAMP
    return stamp.is_file() and stamp.read_text().strip() == digest and all(p.is_file() for p in paths.values())


# ---------------------------------------------------------------------------- building
def build(names: list[str] | None = None, out: str | Path = "build/fmus",
          log: Callable[[str], None] | None = None, interface: str = "cs") -> list[Path]:
    """Build the named FMUs (all by default: :func:`all_names`) with ``interface`` into ``out``
    under its lock; return their paths. Building all of them also writes the folder's stamp;
    building another interface than the stamp's removes it."""
    choices = all_names(interface)
    names = list(names or choices)
    unknown = [n for n in names if n not in COMPONENTS and n not in VENDOR_FMUS]
    if unknown:
        raise BuildError(f"unknown FMU name(s) {', '.join(unknown)}; choose from {', '.join(all_names())}")
    cs_only = [n for n in names if n not in choices]
    if cs_only:
        why = [f"the {n}: {_TABLE[n].cs_only_reason}" if n in _TABLE else f"{n} is a vendor C FMU" for n in cs_only]
        raise BuildError(f"{', '.join(cs_only)}: Co-Simulation only (--interface {interface} builds "
                         f"{', '.join(choices)}; {'; '.join(why)})")
    out = Path(out)
    with exclusive_lock(out / LOCK, wait_message=log):
        digest = sources_digest()
        stamp = out / STAMP
        if stamp.is_file() and stamp.read_text().strip().partition(" ")[2] != ("" if interface == "cs" else interface):
            stamp.unlink()          # the folder now holds FMUs of another interface
        built = _build_locked(names, out, interface)
        if set(names) == set(choices):
            _write_stamp(out, _stamp_text(digest, interface))
    return built


def _build_locked(names: list[str], out: Path, interface: str = "cs") -> list[Path]:
    """Build ``names`` into ``out`` (its lock held): in a private folder, each FMU moved into
    place by ``os.replace``. Private folders of earlier builders (killed mid-build) go first."""
    for stale in out.glob(WORK_PREFIX + "*"):
        if stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f"{WORK_PREFIX}{os.getpid()}-", dir=out))
    built = []
    try:
        staged = None
        for name in names:
            if name in VENDOR_FMUS:
                made = _build_vendor(name, work)
            else:
                staged = staged or _stage_packages(work / "staging")
                made = _build_component(name, staged, work, interface)
            final = out / f"{name}.fmu"
            os.replace(made, final)
            built.append(final)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return built


def _build_component(name: str, staged: dict[str, Path], work: Path, interface: str = "cs") -> Path:
    from pythonfmu import FmuBuilder

    script = _cs_script(name, staged, work) if interface == "cs" else _model_exchange_script(name, work, interface)
    try:
        path = FmuBuilder.build_FMU(script, dest=work / f"{name}.fmu",
                                    project_files=list(staged.values()))
        return shim.pack(path, shim.compile_front_end(work))  # C front end (fmu/shim.py), compiled once into work
    except Exception as exc:  # pythonfmu raises plain exceptions of many kinds
        interrupt = _interrupt_behind(exc)
        if interrupt is not None:    # Ctrl-C while pythonfmu wrote the zip: closing it then fails (ValueError)
            raise interrupt from None
        raise BuildError(f"building {name} from fmu/{COMPONENTS[name]} failed: "
                         f"{type(exc).__name__}: {exc}") from exc
    finally:
        _forget_script(script)


def _forget_script(script: Path) -> None:
    """Undo what pythonfmu's builder leaves in this process: the script imported as a top-level
    module from the builder's folder, and that folder first on ``sys.path``. An FMU of the component
    instantiated later in this process would get its class from that module (pythonfmu takes it
    from ``sys.modules``), whose file is gone with the builder's folder: :mod:`fmu.own_code` could
    not compare it and would refuse the FMU."""
    module = sys.modules.get(script.stem)
    if module is not None and Path(getattr(module, "__file__", None) or "/").parent == script.parent:
        del sys.modules[script.stem]
    while str(script.parent) in sys.path:
        sys.path.remove(str(script.parent))


def _interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt (a stop signal) that ``exc`` was raised while handling, if any."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__context__
    return None


def _cs_script(name: str, staged: dict[str, Path], work: Path) -> Path:
    """The thin script of ``name`` copied out of the staged ``fmu`` package: pythonfmu leaves out of a
    project folder the file of the script's name when the script is in that folder, and every
    component FMU is to carry the same copy of ``fmu`` (:mod:`fmu.own_code` compares them)."""
    script = work / "scripts" / COMPONENTS[name]
    script.parent.mkdir(exist_ok=True)
    shutil.copy2(staged["fmu"] / COMPONENTS[name], script)
    return script


def _model_exchange_script(name: str, work: Path, interface: str) -> Path:
    """The script pythonfmu builds ``name`` with ``interface`` ("me", "both") from: a class of the
    component's name deriving :class:`fmu.model_exchange.ModelExchangeSlave` and its own."""
    stem = Path(COMPONENTS[name]).stem
    script = work / "scripts" / f"{stem}_{interface}.py"
    script.parent.mkdir(exist_ok=True)
    kinds = " and ".join(_ME_INTERFACES[interface])
    script.write_text(f'''"""{name} as an FMI 2.0 FMU with {kinds} (written by fmu/build.py)."""
import sys

from fmu.model_exchange import ModelExchangeSlave
from fmu.{stem} import {name} as _Component

# pythonfmu 0.7 runs this file again in the module's namespace at every fmi2Instantiate and
# then releases a reference to that namespace which it never took (Py_DECREF of the borrowed
# PyModule_GetDict in its findClass): without this line, run each time too, the namespace is
# freed after a few instances. (The Co-Simulation scripts survive by chance: the classes of
# those runs leak and keep it.)
sys.modules[__name__].__dict__.setdefault("_namespace_references", []).append(globals())


class {name}(ModelExchangeSlave, _Component):
    interfaces = {_ME_INTERFACES[interface]!r}
''')
    return script


def _build_vendor(name: str, work: Path) -> Path:
    try:
        return compile_c_fmu(VENDOR_FMUS[name], work / f"{name}.fmu")
    except CFmuError as exc:
        raise BuildError(f"building {name} from {VENDOR_FMUS[name]} failed: {exc}") from exc


def _write_stamp(out: Path, digest: str) -> None:
    tmp = out / f"{WORK_PREFIX}{os.getpid()}{STAMP}"
    tmp.write_text(digest + "\n")
    os.replace(tmp, out / STAMP)
