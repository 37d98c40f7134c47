"""Build the component FMUs with pythonfmu (the code behind ``build_fmu.py``).

Each FMU carries in its ``resources/`` everything of this project it needs:
the ``blocks`` package (with the nominal parameter set) and the ``fmu``
adapter, copied from wherever they are imported from, so a built FMU runs
where Python 3 with numpy and scipy is installed, without this project.
"""
from __future__ import annotations

import shutil
import tempfile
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


class BuildError(RuntimeError):
    """An FMU could not be built; the message names it."""


def _stage_packages(staging: Path) -> dict[str, Path]:
    """Copies of the packages an FMU needs, without caches, for pythonfmu to pack."""
    out = {}
    for name, source in PACKAGES.items():
        dest = staging / name
        shutil.copytree(source, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "build.py", "shim", "shim.py"))
        out[name] = dest
    return out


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
