"""Give a pythonfmu FMU a C front end so it loads in any FMI 2.0 host on Linux.

pythonfmu's ``binaries/linux64/<id>.so`` has undefined references to libpython, so a
host that is not itself Python fails to load it (``undefined symbol: _Py_NoneStruct``).
:func:`pack` compiles ``fmu/shim/fmi2_front.c`` with the system C compiler and rewrites
a built FMU:

* ``binaries/linux64/<id>.so``: the front end (no libpython dependency); on the first
  ``fmi2Instantiate`` it reuses the process's interpreter or loads and initializes a
  libpython, then forwards every ``fmi2*`` call but those its value cache answers
  (``fmi2SetReal`` of inputs, ``fmi2GetReal`` of up-to-date values: the model's slave
  attaches to it, :mod:`fmu.value_cache`),
* ``binaries/linux64/<id>_pythonfmu.so``: pythonfmu's own library, unchanged,
* ``resources/python_env.txt``: the building interpreter's libpython, home
  (``sys.base_prefix``), version, the ``sys.path`` entries that hold the required
  modules (numpy, scipy) and those modules, one ``key=value`` a line,
* ``resources/fmi_variables.txt``: the FMU's variables from its modelDescription.xml,
  ``<type> <valueReference> <causality> <variability> <name>`` a line, against which the
  front end checks fmi2Get/Set<Type> (``fmu/shim/fmi2_states.h``: the FMI 2.0 state machine);
  for an FMU with Model Exchange also ``interfaces <its interfaces>`` (without that line the
  front end instantiates Co-Simulation only).

Other platforms' binaries are left as pythonfmu built them.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from fmu.kept_build import kept_file
from fmu.value_cache import FMI2_PLATFORM_DIR as PLATFORM_DIR

SOURCE = Path(__file__).resolve().parent / "shim" / "fmi2_front.c"
#: the headers it includes from its folder
HEADERS = (SOURCE.parent / "fmi2_states.h", SOURCE.parent / "python_loader.h", SOURCE.parent / "value_cache.h",
           SOURCE.parent / "log_categories.h")
ENV_FILE = "resources/python_env.txt"
VARIABLES_FILE = "resources/fmi_variables.txt"
INNER_SUFFIX = "_pythonfmu.so"
#: modules the FMUs need in the host's Python (checked by the front end at start-up)
REQUIRED_MODULES = ("numpy", "scipy")


class ShimError(RuntimeError):
    """The front end could not be compiled or packed; the message says why."""


def c_compiler(purpose: str = "the FMU front end binaries/linux64/<id>.so") -> list[str]:
    """The system C compiler: $CC, else the one Python was built with, else cc/gcc/clang.
    ``purpose`` (what is compiled) goes into the error when there is none."""
    candidates = [os.environ.get("CC", ""), (sysconfig.get_config_var("CC") or "").split(" ")[0],
                  "cc", "gcc", "clang"]
    for cand in candidates:
        if cand and shutil.which(cand.split()[0]):
            return cand.split()
    raise ShimError(f"no C compiler found (tried $CC, cc, gcc, clang): {purpose} is compiled at "
                    "build time; install gcc (Debian: apt-get install gcc) or set CC")


def compile_front_end(out_dir: str | os.PathLike) -> Path:
    """The front end compiled into ``out_dir`` as ``fmi2_front-<source digest>.so`` (unless that file is
    there: a builder that packs several FMUs compiles once into its work folder, which it owns and
    removes), taken from the builds' cache when the same compiler compiled the same sources before
    (:func:`fmu.kept_build.kept_file`)."""
    if sys.platform != "linux":
        raise ShimError(f"the C front end is built for Linux only, not {sys.platform}")
    h = hashlib.sha256()
    for path in (SOURCE, *HEADERS):
        h.update(path.read_bytes())
    out = Path(out_dir) / f"fmi2_front-{h.hexdigest()[:16]}.so"
    if out.is_file():
        return out
    return compile_kept_front_end(out, "fmi2_front", "the FMU front end", c_compiler(), SOURCE, [SOURCE, *HEADERS])


#: the compiler flags and libraries of the C front ends (FMI 2.0 and 3.0)
FRONT_END_FLAGS = ("-std=gnu11", "-O2", "-Wall", "-Wno-format-truncation", "-shared", "-fPIC", "-fvisibility=hidden")
FRONT_END_LIBS = ("-ldl", "-lpthread")


def compile_kept_front_end(out: Path, stem: str, what: str, compiler: list[str], source: Path, sources,
                           include_dirs=()) -> Path:
    """``out``: ``source`` compiled as a shared object with :data:`FRONT_END_FLAGS` (and ``-I`` each of
    ``include_dirs``), or copied from the builds' cache when the same compiler compiled the same
    ``sources`` (every file it is made of) before (:func:`fmu.kept_build.kept_file`, entries of ``stem``).
    ``what`` names it in the error when the compile fails (:class:`ShimError`)."""
    def compile_to(dest: Path) -> None:
        tmp = dest.with_name(f".{dest.name}.{os.getpid()}")
        cmd = [*compiler, *FRONT_END_FLAGS, *(f"-I{d}" for d in include_dirs), "-o", str(tmp), str(source),
               *FRONT_END_LIBS]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not tmp.is_file():
            tmp.unlink(missing_ok=True)
            raise ShimError(f"compiling {what} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
        os.replace(tmp, dest)

    return kept_file(out, stem, compiler, [*FRONT_END_FLAGS, *FRONT_END_LIBS], sources, compile_to)


def libpython() -> str:
    """The shared libpython of this interpreter ('' when it is statically linked and none is found)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    if sysconfig.get_config_var("Py_ENABLE_SHARED"):
        for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
            if name and (Path(libdir) / name).is_file():
                return str(Path(libdir) / name)
    # a statically linked interpreter: the distribution's shared build of the same version
    # (Debian: libpython3.X), if installed
    import ctypes.util
    found = ctypes.util.find_library(f"python{sys.version_info.major}.{sys.version_info.minor}")
    if found:
        multiarch = sysconfig.get_config_var("MULTIARCH") or ""
        for d in (libdir, f"/usr/lib/{multiarch}", "/usr/lib64", "/usr/lib", "/usr/local/lib"):
            if d and (Path(d) / found).is_file():
                return str(Path(d) / found)
        return found  # a soname the dynamic loader resolves
    return ""


def site_dirs(modules=REQUIRED_MODULES) -> list[str]:
    """The sys.path entries of this interpreter from which the required modules import."""
    dirs = []
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ImportError as exc:
            raise ShimError(f"the building Python cannot import {name} ({exc}); the FMUs need it") from exc
        pkg = Path(mod.__file__).resolve().parent
        entry = next((p for p in sys.path if p and Path(p).resolve() == pkg.parent), str(pkg.parent))
        if entry not in dirs:
            dirs.append(entry)
    return dirs


def python_env() -> dict[str, object]:
    """What the front end needs to know about the building interpreter."""
    home = sys.base_prefix
    if sys.base_exec_prefix != sys.base_prefix:
        home = f"{sys.base_prefix}:{sys.base_exec_prefix}"
    return {"version": f"{sys.version_info.major}.{sys.version_info.minor}", "libpython": libpython(),
            "home": home, "sitedir": site_dirs(), "require": ",".join(REQUIRED_MODULES)}


def env_text(env: dict[str, object] | None = None) -> str:
    env = python_env() if env is None else env
    lines = ["# The Python that built this FMU, read by binaries/linux64/<id>.so (the FMU's C front end).",
             "# Override at run time with FMU_LIBPYTHON, FMU_PYTHONHOME and FMU_PYTHONPATH."]
    for key in ("version", "libpython", "home", "require"):
        lines.append(f"{key}={env[key]}")
    lines += [f"sitedir={d}" for d in env["sitedir"]]
    return "\n".join(lines) + "\n"


#: the FMI type of each variable element (an Enumeration is read and set as an Integer)
_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}


def variables_text(description: bytes) -> str:
    """The lines of ``resources/fmi_variables.txt`` for a modelDescription.xml (its bytes)."""
    root = ElementTree.fromstring(description)
    lines = ["# The FMU's variables, read by binaries/linux64/<id>.so (the FMU's C front end):",
             "# type valueReference causality variability name"]
    interfaces = [tag for tag in INTERFACES if root.find(tag) is not None]
    if interfaces != ["CoSimulation"]:      # Co-Simulation only: no line (what the front end assumes)
        lines.append("interfaces " + " ".join(interfaces))
    for sv in root.iter("ScalarVariable"):
        kind = next((_TYPES[child.tag] for child in sv if child.tag in _TYPES), None)
        if kind is None:
            raise ShimError(f"modelDescription.xml: variable {sv.get('name')!r} has no type element")
        lines.append(f"{kind} {int(sv.get('valueReference'))} {sv.get('causality', 'local')} "
                     f"{sv.get('variability', 'continuous')} {sv.get('name')}")
    return "\n".join(lines) + "\n"


#: the interface elements of a modelDescription, in FMI 2.0 order
INTERFACES = ("ModelExchange", "CoSimulation")


def model_identifier(archive: zipfile.ZipFile) -> str:
    """The modelIdentifier of the FMU's interfaces (one library for both)."""
    root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    found = {root.find(tag).get("modelIdentifier") for tag in INTERFACES if root.find(tag) is not None}
    if len(found) != 1 or not next(iter(found)):
        raise ShimError("modelDescription.xml has no single modelIdentifier of its CoSimulation and "
                        f"ModelExchange elements (found {sorted(map(str, found)) or 'none'})")
    return found.pop()


def pack(fmu_path: str | os.PathLike, front_end: str | os.PathLike | None = None) -> Path:
    """Put the C front end into a pythonfmu FMU (in place); return its path. ``front_end``: a
    compiled one (:func:`compile_front_end`), else it is compiled into a temporary folder for
    this call.

    Packing an FMU that already has the front end replaces it and keeps pythonfmu's library.
    """
    fmu_path = Path(fmu_path)
    with contextlib.ExitStack() as stack:
        if front_end is None:
            front_end = compile_front_end(stack.enter_context(tempfile.TemporaryDirectory(prefix="fmu_front_end_")))
        return _pack(fmu_path, Path(front_end))


def _pack(fmu_path: Path, front: Path) -> Path:
    text = env_text()
    with zipfile.ZipFile(fmu_path) as src:
        ident = model_identifier(src)
        lib, inner = f"{PLATFORM_DIR}/{ident}.so", f"{PLATFORM_DIR}/{ident}{INNER_SUFFIX}"
        names = src.namelist()
        if inner in names:
            original = src.getinfo(inner)
        elif lib in names:
            original = src.getinfo(lib)
        else:
            raise ShimError(f"{fmu_path.name} has no {lib} to wrap")
        pythonfmu_lib = src.read(original)
        inner_info = zipfile.ZipInfo(inner, original.date_time)
        inner_info.external_attr, inner_info.compress_type = original.external_attr, zipfile.ZIP_DEFLATED
        variables = variables_text(src.read("modelDescription.xml"))
        tmp = fmu_path.with_name(fmu_path.name + ".tmp")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                if item.filename in (lib, inner, ENV_FILE, VARIABLES_FILE):
                    continue
                dst.writestr(item, src.read(item))
            dst.write(front, lib)
            dst.writestr(inner_info, pythonfmu_lib)
            dst.writestr(ENV_FILE, text)
            dst.writestr(VARIABLES_FILE, variables)
    os.replace(tmp, fmu_path)
    return fmu_path
