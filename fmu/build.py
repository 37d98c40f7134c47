"""Build the component FMUs with pythonfmu (the code behind ``build_fmu.py``).

Each FMU carries in its ``resources/`` everything of this project it needs:
the ``blocks`` package (with the nominal parameter set) and the ``fmu``
adapter, copied from wherever they are imported from, so a built FMU runs
where Python 3 with numpy and scipy is installed, without this project.

The copy of ``blocks`` includes its compiled extensions (``blocks/native``, built by
``pip install .`` into site-packages or by ``python setup.py build_ext --inplace`` next to
their sources) for the interpreter that builds the FMUs, the one that runs them in-process.
Where an extension is missing (no compiler) or older than its source, the FMUs are built all
the same and run its Python fallback (same results, slower); the build logs a warning.
"""
from __future__ import annotations

import logging
import shutil
import tempfile
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path

import blocks

import fmu
from fmu import shim

#: FMU model name -> the thin script in fmu/ that pythonfmu builds
COMPONENTS = {
    "HydraulicUnit": "hydraulic_unit.py",
    "Gearset": "gearset.py",
    "ShiftController": "shift_controller.py",
    "Motor": "motor.py",
    "Vehicle": "vehicle.py",
}

PACKAGES = {"blocks": Path(blocks.__file__).parent, "fmu": Path(fmu.__file__).parent}

#: compiled extensions an FMU should carry: (package, module path in it, its C source there,
#: what runs without it)
EXTENSIONS = [("blocks", "native/_hydraulic", ("native/hydraulic.c", "native/rodas3.h"),
               "the HydraulicUnit integrates in Python (same results, several times slower)"),
              ("blocks", "native/_stepper", ("native/stepper.c", "native/rodas3.h"),
               "the other components integrate in Python (same results, two to three times slower)")]

log = logging.getLogger(__name__)


class BuildError(RuntimeError):
    """An FMU could not be built; the message names it."""


def _stage_packages(staging: Path) -> dict[str, Path]:
    """Copies of the packages an FMU needs, without caches, for pythonfmu to pack."""
    out = {}
    for name, source in PACKAGES.items():
        dest = staging / name
        shutil.copytree(source, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "build.py", "shim", "shim.py"))
        out[name] = dest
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


def build(names: list[str] | None = None, out: str | Path = "build/fmus") -> list[Path]:
    """Build the named FMUs (all by default) into ``out``; return their paths."""
    from pythonfmu import FmuBuilder

    names = list(names or COMPONENTS)
    unknown = [n for n in names if n not in COMPONENTS]
    if unknown:
        raise BuildError(f"unknown FMU name(s) {', '.join(unknown)}; choose from {', '.join(COMPONENTS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="wetclutch_fmu_") as tmp:
        staged = _stage_packages(Path(tmp))
        for name in names:
            script = staged["fmu"] / COMPONENTS[name]
            try:
                path = FmuBuilder.build_FMU(script, dest=out / f"{name}.fmu",
                                            project_files=[staged["blocks"], staged["fmu"]])
                shim.pack(path)  # C front end: loads in any FMI host (fmu/shim.py)
            except Exception as exc:  # pythonfmu raises plain exceptions of many kinds
                raise BuildError(f"building {name} from fmu/{COMPONENTS[name]} failed: "
                                 f"{type(exc).__name__}: {exc}") from exc
            built.append(Path(path))
    return built
