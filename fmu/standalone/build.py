"""Build the standalone FMUs (``build_fmu.py --standalone``): the components as FMUs that need no
Python at run time, FMI 2.0 / 3.0, Co-Simulation / Model Exchange, with their C sources.

Each FMU holds

* ``modelDescription.xml``: the pythonfmu FMU's of the same component and interface, minus what
  is Python's (:mod:`fmu.standalone.description`), with FMI 2.0 ``<SourceFiles>``;
* ``sources/``: the FMI shell, the variable table, the generated component and the headers
  (:mod:`fmu.standalone.sources`), FMI 3.0 with ``buildDescription.xml``: a source-code FMU;
* ``binaries/<platform>/<id>.<ext>``: compiled from exactly those sources by :func:`compile_binaries`,
  the one place where binaries are made: the host's linux64 / x86_64-linux with the system C
  compiler, and with ``platforms`` (:data:`ALL_PLATFORMS`, ``build_fmu.py --standalone``'s default)
  the other platforms with the cross-compiling toolchain of ``fmu/standalone/toolchain.py``
  (:data:`NATIVE`, the host's only, is what :func:`ensure_built_standalone` and the tests build).

Folders as the pythonfmu builds use them (``wetclutch downshift --fmu-dir DIR`` finds them the same
way): Co-Simulation FMUs and the vendor C vehicle in DIR, the Model Exchange FMUs (Gearset, Motor,
Vehicle) in ``DIR/me``, FMI 3.0 Co-Simulation in ``DIR/fmi3``, FMI 3.0 Model Exchange in
``DIR/fmi3/me``; default DIR: ``build/fmus-standalone`` (:data:`DEFAULT_DIR`). The builds run under
the folder's lock (:data:`fmu.build.LOCK`), each FMU made in a private folder and moved into place
whole; :func:`ensure_built_standalone` rebuilds a folder whose stamp (:data:`STAMP`) is not the
digest of the sources (:func:`sources_digest`).

The component's C comes from the generator (:func:`fmu.standalone.generate.generate`) or, for
tests and for C written elsewhere, from a folder per component (``generated=``).
"""
from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Callable, Mapping

from fmu.build import COMPONENTS, LOCK, MODEL_EXCHANGE_COMPONENTS, VENDOR_FMUS, WORK_PREFIX, BuildError
from fmu.build import sources_digest as packages_digest
from fmu.cfmu import CFmuError, compile_c_fmu
from fmu.filelock import exclusive_lock
from fmu.standalone import c_cache
from fmu.standalone import description as descriptions
from fmu.standalone import object_cache
from fmu.standalone import sources

#: the default folder of the standalone FMUs: build/fmus-standalone (beside build/fmus)
DEFAULT_DIR = Path(os.environ.get("WETCLUTCH_BUILD_DIR") or Path(__file__).resolve().parents[2] / "build") \
    / "fmus-standalone"
#: the subfolder of each (interface, FMI version), as the pythonfmu builds use them
SUBDIRS = {("cs", 2): "", ("me", 2): "me", ("cs", 3): "fmi3", ("me", 3): "fmi3/me"}
#: the stamp of a folder of standalone FMUs (also what tells it from a pythonfmu folder)
STAMP = ".standalone.sha256"
#: the platform folder of the host's binary, per FMI version
HOST_PLATFORM = {2: "linux64", 3: "x86_64-linux"}
#: the environment variable that sets the optimization level of the host's binaries (``-O0``,
#: ``-O1``, ``-O2``; unset: ``-O2``). The test fixtures use ``-O1`` (tests/standalone_build.py): the
#: same results to the bit (no FMA contraction, no fast-math at any level) for a much shorter build
OPT_ENV = "WETCLUTCH_STANDALONE_OPT"
OPT_LEVELS = ("-O0", "-O1", "-O2")
#: the platforms a build may name: the toolchain's (x86_64-linux the host's, with the system compiler)
ALL_PLATFORMS = ("x86_64-linux", "x86_64-windows", "aarch64-linux", "x86_64-darwin", "aarch64-darwin")
#: the host's binary only (what the runs and the tests use; quick)
NATIVE = ("x86_64-linux",)
#: a compile that takes longer has hung [s]
COMPILE_TIMEOUT = 300.0


def cflags() -> tuple[str, ...]:
    """How every binary is compiled: no contraction into FMAs (the Python path rounds each
    operation), at the optimization level of :data:`OPT_ENV` (default ``-O2``)."""
    level = os.environ.get(OPT_ENV) or "-O2"
    if level not in OPT_LEVELS:
        raise BuildError(f"${OPT_ENV}={level!r}: choose one of {', '.join(OPT_LEVELS)}")
    return ("-std=gnu99", level, "-ffp-contract=off", "-fPIC", "-fvisibility=hidden")


def parse_platforms(text: str) -> tuple[str, ...]:
    """``all``, ``native`` or a comma-separated list of :data:`ALL_PLATFORMS` as a platform tuple
    (always with the host's x86_64-linux: every FMU is checked on it)."""
    if text == "all":
        return ALL_PLATFORMS
    if text == "native":
        return NATIVE
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in ALL_PLATFORMS]
    if unknown or not names:
        raise BuildError(f"--platforms {text!r}: unknown {', '.join(unknown) or 'empty list'} "
                         f"(choose all, native or from {', '.join(ALL_PLATFORMS)})")
    return tuple(dict.fromkeys([*NATIVE, *names]))


def slave_class(name: str):
    """The pythonfmu slave class of component ``name`` (fmu/<module>.py)."""
    if name not in COMPONENTS:
        raise BuildError(f"unknown component {name!r}; choose from {', '.join(COMPONENTS)}")
    module = importlib.import_module(f"fmu.{Path(COMPONENTS[name]).stem}")
    return getattr(module, name)


def names_for(interface: str) -> list[str]:
    """The components built with ``interface`` (Model Exchange: the continuous ones)."""
    return list(COMPONENTS) if interface == "cs" else list(MODEL_EXCHANGE_COMPONENTS)


# ---------------------------------------------------------------------------- freshness
def sources_digest(interface: str = "cs", fmi_version: int = 2, generated: Mapping[str, Path] | None = None,
                   packages: str | None = None) -> str:
    """SHA-256 (hex) of what the standalone FMUs of a folder are made of: the packages the
    generator and the descriptions read (:func:`fmu.build.sources_digest`, or ``packages`` when
    the caller has it: blocks, siunits, fmu with the shells), the FMI headers, the compiler and its
    flags, the interface and version, and the files of ``generated`` folders."""
    h = hashlib.sha256((packages or packages_digest()).encode())
    for name in sorted(sources.HEADERS.glob("fmi*.h")):
        h.update(name.read_bytes())
    h.update(" ".join([*_compiler(), *cflags(), "-shared", interface, str(fmi_version)]).encode())
    for comp, folder in sorted((generated or {}).items()):
        for path in sorted(Path(folder).glob("*")):
            if path.is_file():
                h.update(f"{comp}/{path.name}".encode())
                h.update(path.read_bytes())
    return h.hexdigest()


def folder(out: str | Path, interface: str, fmi_version: int) -> Path:
    """The folder of ``interface`` / ``fmi_version`` FMUs below the standalone folder ``out``."""
    return Path(out) / SUBDIRS[(interface, fmi_version)]


def is_standalone_folder(path: str | Path) -> bool:
    """Whether ``path`` holds standalone FMUs built here (its stamp)."""
    return (Path(path) / STAMP).is_file()


def ensure_built_standalone(out: str | Path = DEFAULT_DIR, log: Callable[[str], None] | None = None, *,
                            fmi3: bool = False, generated: Mapping[str, Path] | None = None) -> dict[str, Path]:
    """Build, where missing or older than their sources, the standalone FMUs the systems use into
    ``out``: the components and the vendor vehicle as FMI 2.0 Co-Simulation FMUs, the Model
    Exchange ones into ``out/me`` and, with ``fmi3``, the FMI 3.0 Co-Simulation ones into
    ``out/fmi3``. Returns the FMI 2.0 Co-Simulation ones {name: path}. ``generated`` (see
    :func:`build_standalone`) is remembered in each folder's stamp: a later call without it
    builds from the same folders of C."""
    kinds = [("cs", 2), ("me", 2)] + ([("cs", 3)] if fmi3 else [])
    result = {}
    packages = packages_digest()                 # once for every folder (it reads the packages' sources)
    for interface, version in kinds:
        target = folder(out, interface, version)
        target.mkdir(parents=True, exist_ok=True)
        names = names_for(interface) + (list(VENDOR_FMUS) if (interface, version) == ("cs", 2) else [])
        paths = {name: target / f"{name}.fmu" for name in names}
        with exclusive_lock(target / LOCK, wait_message=log):
            given = generated if generated is not None else stamp_origin(target)
            stamp = _stamp_text(sources_digest(interface, version, given, packages), given)
            fresh = (target / STAMP).is_file() and (target / STAMP).read_text() == stamp \
                and all(p.is_file() for p in paths.values())
            if not fresh:
                if log:
                    log(f"building the standalone FMUs into {target} (missing or older than their sources)")
                _build_locked(names, target, interface, version, given)
                _stamp(target, stamp)
        if (interface, version) == ("cs", 2):
            result = paths
    return result


def _stamp_text(digest: str, generated: Mapping[str, Path] | None) -> str:
    """The stamp: the digest, then the folders of C it was built from (``generated`` NAME DIR lines)."""
    lines = [digest] + [f"generated {name} {Path(d).resolve()}" for name, d in sorted((generated or {}).items())]
    return "\n".join(lines) + "\n"


def stamp_origin(target: Path) -> dict[str, Path] | None:
    """The folders of C a standalone folder's stamp names (None: the generator's)."""
    stamp = Path(target) / STAMP
    if not stamp.is_file():
        return None
    found = dict(line.split(" ", 2)[1:] for line in stamp.read_text().splitlines() if line.startswith("generated "))
    return {name: Path(d) for name, d in found.items()} or None


def _stamp(target: Path, text: str) -> None:
    tmp = target / f"{WORK_PREFIX}{os.getpid()}{STAMP}"
    tmp.write_text(text)
    os.replace(tmp, target / STAMP)


# ---------------------------------------------------------------------------- building
def build_standalone(names: list[str] | None = None, out: str | Path = DEFAULT_DIR, interface: str = "cs",
                     fmi_version: int = 2, log: Callable[[str], None] | None = None,
                     generated: Mapping[str, Path] | None = None, slaves: Mapping[str, type] | None = None,
                     platforms: tuple[str, ...] = NATIVE) -> list[Path]:
    """Build the named components (default: all of ``interface``) as standalone FMUs into the
    folder ``out`` itself (not a subfolder) under its lock; return their paths. ``generated``:
    {name: folder of its generated C} instead of the generator; ``slaves``: {name: pythonfmu
    slave class} for components that are not ours (tests); ``platforms``: the binaries each FMU
    carries (:data:`NATIVE` or more of :data:`ALL_PLATFORMS`)."""
    if interface not in ("cs", "me"):
        raise BuildError(f"--standalone builds --interface cs or me, not {interface!r}")
    if fmi_version not in (2, 3):
        raise BuildError(f"FMI version {fmi_version!r}: choose 2 or 3")
    default = names_for(interface) + (list(VENDOR_FMUS) if (interface, fmi_version) == ("cs", 2) else [])
    choices = default + list(slaves or {})
    names = list(names or default)
    unknown = [n for n in names if n not in choices]
    if unknown:
        raise BuildError(f"{', '.join(unknown)}: not built standalone with --interface {interface} "
                         f"(choose from {', '.join(choices)}; Model Exchange: the continuous components)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(out / LOCK, wait_message=log):
        (out / STAMP).unlink(missing_ok=True)        # a partial build: the folder is not fresh
        built = _build_locked(names, out, interface, fmi_version, generated, slaves, platforms)
        if set(names) >= set(default):
            _stamp(out, _stamp_text(sources_digest(interface, fmi_version, generated), generated))
    return built


def _build_locked(names, out: Path, interface: str, fmi_version: int, generated=None, slaves=None,
                  platforms: tuple[str, ...] = NATIVE) -> list[Path]:
    for stale in out.glob(WORK_PREFIX + "*"):
        shutil.rmtree(stale, ignore_errors=True) if stale.is_dir() else stale.unlink(missing_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f"{WORK_PREFIX}{os.getpid()}-standalone-", dir=out))
    made, unchecked = {}, []
    try:
        for name in names:
            if name in VENDOR_FMUS:       # already C: as the pythonfmu folder has it
                try:
                    made[name] = compile_c_fmu(VENDOR_FMUS[name], work / f"{name}.fmu")
                except CFmuError as exc:
                    raise BuildError(f"building {name} from {VENDOR_FMUS[name]} failed: {exc}") from exc
                _add_platforms(made[name], name, platforms)
            else:
                cls = (slaves or {}).get(name) or slave_class(name)
                component = Path(generated[name]) if generated and name in generated else None
                made[name] = build_fmu(cls, work / name, interface, fmi_version, component, platforms, check=False)
                unchecked.append((work / name / "fmu", cls.__name__))
        check_binaries(unchecked)         # every FMU of the folder checked before any is moved into place
        built = []
        for name, path in made.items():
            os.replace(path, out / f"{name}.fmu")
            built.append(out / f"{name}.fmu")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return built


def build_fmu(cls, work: Path, interface: str = "cs", fmi_version: int = 2, component: Path | None = None,
              platforms: tuple[str, ...] = NATIVE, check: bool = True) -> Path:
    """One standalone FMU of the component whose pythonfmu slave class is ``cls``, made in the
    private folder ``work``; returns the .fmu in it. ``component``: the folder of its C (a
    ``<name>_model.c`` or one .c file and what it includes; default: the generator's output);
    ``platforms``: its binaries (:func:`compile_binaries`); ``check``: its host binary instantiated
    (:func:`check_binary`; False: the caller checks ``work/fmu``, the FMU unpacked, and the model
    identifier, :func:`check_binaries`)."""
    name = cls.__name__
    try:
        desc = descriptions.describe(cls, interface, fmi_version)
    except Exception as exc:  # the slave's construction: a block or parameter error
        raise BuildError(f"building {name} standalone: its interface could not be made: "
                         f"{type(exc).__name__}: {exc}") from exc
    component = component or _generate(name)
    unit = _model_unit(name, component)
    tree_root = work / "fmu"
    try:
        tree = sources.write_sources(desc, component, unit, tree_root / "sources")
    except (OSError, ValueError) as exc:
        raise BuildError(f"building {name} standalone: {exc}") from exc
    if fmi_version == 2:
        descriptions.add_source_files(desc.root, tree.units)
    (tree_root / "modelDescription.xml").write_bytes(desc.xml())
    compile_binaries(tree, tree_root / "binaries", desc.model_identifier, fmi_version, desc.interfaces, platforms,
                     check)
    return _zip(tree_root, work / f"{name}.fmu")


def _generate(name: str) -> Path:
    """The folder of the generator's C of component ``name`` (fmu/standalone/generate.py), generated
    once for the same sources and kept (:func:`fmu.standalone.c_cache.generated_c`: the HydraulicUnit's
    takes about 30 s, and every kind and every process of a test session uses the same)."""
    try:
        return c_cache.generated_c(name)
    except ImportError as exc:
        raise BuildError(f"building {name} standalone: the C generator fmu.standalone.generate is not "
                         f"importable ({exc})") from exc
    except Exception as exc:  # the generator's own errors name the block
        raise BuildError(f"generating the C of {name} failed: {type(exc).__name__}: {exc}") from exc


def _model_unit(name: str, component: Path) -> str:
    """The one compile unit of a component folder: ``<name>_model.c``, else its only .c file."""
    if (component / f"{name}_model.c").is_file():
        return f"{name}_model.c"
    units = sorted(p.name for p in component.glob("*.c"))
    if len(units) != 1:
        raise BuildError(f"the C of {name} in {component}: no {name}_model.c and {len(units)} .c files "
                         "(one compile unit expected)")
    return units[0]


# ---------------------------------------------------------------------------- binaries
def compile_binaries(tree: sources.SourceTree, binaries: Path, model_identifier: str, fmi_version: int,
                     interfaces: tuple[str, ...] = ("CoSimulation",), platforms: tuple[str, ...] = NATIVE,
                     check: bool = True) -> list[Path]:
    """Compile the sources ``tree`` (its compile units ``tree.units``, headers in ``tree.root``)
    into ``binaries/<platform>/<model_identifier>.<ext>``: the one place where the FMUs' binaries
    are made. The host's (linux64 / x86_64-linux) with the system C compiler, checked: it
    instantiates (:func:`check_binary`); the other ``platforms`` with the cross-compiling toolchain
    (:func:`fmu.standalone.toolchain.compile_binaries`: ``-O2 -ffp-contract=off``, the Python
    path's rounding, and ``-std=gnu99`` as here), each checked for the exports of ``interfaces``.
    ``binaries.parent`` holds the unpacked FMU (its modelDescription.xml written; ``check`` False:
    the host's binary is left to the caller to check). A missing
    ``ziglang`` package or a failed cross-compile: :class:`BuildError`."""
    platform = HOST_PLATFORM[fmi_version]
    target = binaries / platform / f"{model_identifier}.so"
    target.parent.mkdir(parents=True, exist_ok=True)
    what = f"{model_identifier} ({platform})"
    objects = [_object(tree, unit, what) for unit in tree.units]
    _run([*_compiler(), "-shared", "-o", str(target), *map(str, objects), "-lm"], what, "linking")
    if check:
        check_binary(binaries.parent, model_identifier)
    others = [p for p in platforms if p not in NATIVE]
    if not others:
        return [target]
    from fmu.standalone import toolchain
    from fmu.standalone.binary_check import BinaryCheckError
    try:
        made = toolchain.compile_binaries([tree.root / u for u in tree.units], [tree.root], model_identifier,
                                          fmi_version, binaries.parent, others, interfaces, ["-std=gnu99"])
    except (toolchain.ToolchainError, BinaryCheckError) as exc:
        raise BuildError(f"{model_identifier}: the binaries for {', '.join(others)}: {str(exc).splitlines()[0]}"
                         ) from exc
    return [target, *made.values()]


def _add_platforms(fmu: Path, name: str, platforms: tuple[str, ...]) -> None:
    """The binaries of ``platforms`` but the host's, compiled from the C sources the FMU archive
    ``fmu`` carries (the vendor vehicle: :func:`fmu.standalone.toolchain.build_fmu_binaries`)."""
    others = [p for p in platforms if p not in NATIVE]
    if not others:
        return
    from fmu.standalone import toolchain
    from fmu.standalone.binary_check import BinaryCheckError
    try:
        toolchain.build_fmu_binaries(fmu, others, ["-ffp-contract=off"])
    except (toolchain.ToolchainError, BinaryCheckError) as exc:
        raise BuildError(f"{name}: the binaries for {', '.join(others)}: {str(exc).splitlines()[0]}") from exc


def _object(tree: sources.SourceTree, unit: str, what: str) -> Path:
    """The object file of compile unit ``unit`` of ``tree``, compiled once for the same compiler, flags
    and files (:func:`fmu.standalone.object_cache.compiled`; the component's unit depends on the
    component's files only: one object for all the FMUs of a component, FMI 2.0 and 3.0, CS and ME)."""
    files = tree.model_files if unit == tree.model_unit else tree.files
    return object_cache.compiled(_compiler(), cflags(), tree.root, unit, files,
                                 lambda cmd: _run(cmd, what, f"compiling {unit}"))


def _run(cmd: list[str], what: str, doing: str) -> None:
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
    except subprocess.TimeoutExpired as exc:
        raise BuildError(f"{doing} for {what} took more than {COMPILE_TIMEOUT:g} s") from exc
    if done.returncode != 0:
        raise BuildError(f"{doing} for {what} failed ({' '.join(cmd)}):\n{done.stderr.strip()[-4000:]}")


#: the child process that instantiates built FMUs (unpacked at argv[1:]) through FMPy and frees them, one
#: after the other: :data:`_PROBE_OK` after each that does, its reason and exit status 3 at the first that does not
_PROBE_OK = "wetclutch-probe: instantiated"
_PROBE = """
import sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Model, FMU3Slave

def probe(root):
    md = read_model_description(root)
    messages = []
    me = md.coSimulation is None
    ident = (md.modelExchange if me else md.coSimulation).modelIdentifier
    if md.fmiVersion == "2.0":
        fmu = (FMU2Model if me else FMU2Slave)(guid=md.guid, unzipDirectory=root, modelIdentifier=ident)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message:
                                                  messages.append(message.decode(errors="replace")))
        try:
            fmu.instantiate(callbacks=callbacks)
        except Exception:
            return "; ".join(messages) or "fmi2Instantiate returned NULL"
    else:
        fmu = (FMU3Model if me else FMU3Slave)(guid=md.instantiationToken, unzipDirectory=root, modelIdentifier=ident)
        try:
            fmu.instantiate(logMessage=lambda env, status, category, message:
                            messages.append(message.decode(errors="replace")))
        except Exception:
            return "; ".join(messages) or "the instantiation returned NULL"
    fmu.freeInstance()

for root in sys.argv[1:]:
    why = probe(root)
    if why is not None:
        print(why); sys.exit(3)
    print(__OK__, flush=True)
""".replace("__OK__", repr(_PROBE_OK))


def check_binary(root: Path, model_identifier: str) -> None:
    """BuildError unless the host's binary of the FMU unpacked at ``root`` instantiates (in a
    child process, through FMPy: a crash is reported, not suffered), which it does only when its
    variable table fits its component (names, kinds)."""
    check_binaries([(root, model_identifier)])


def check_binaries(fmus: list[tuple[Path, str]]) -> None:
    """:func:`check_binary` of each ``(root, model_identifier)`` in one child process (FMPy's import, most
    of a check's time, once for a whole folder of FMUs); the error names the first that does not fit."""
    if not fmus:
        return
    done = subprocess.run([sys.executable, "-c", _PROBE, *(str(root) for root, _ in fmus)], capture_output=True,
                          text=True, timeout=120 * len(fmus))
    if done.returncode != 0:
        lines = done.stdout.splitlines()
        passed = sum(1 for line in lines if line == _PROBE_OK)
        rest = "\n".join(line for line in lines if line != _PROBE_OK).strip()
        why = rest or done.stderr.strip()[-2000:] or f"exit status {done.returncode}"
        name = fmus[min(passed, len(fmus) - 1)][1]
        raise BuildError(f"the binary of {name} does not fit its modelDescription: {why}")


def _compiler() -> list[str]:
    from fmu.shim import ShimError, c_compiler
    try:
        return c_compiler("the standalone FMU binaries")
    except ShimError as exc:
        raise BuildError(str(exc)) from exc


def _zip(root: Path, dest: Path) -> Path:
    """``root`` zipped as an FMU (entries sorted, fixed dates: the same files, the same bytes)."""
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(root).as_posix(), (2026, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, path.read_bytes())
    return dest


