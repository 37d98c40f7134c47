"""Build a component as an FMI 3.0 Co-Simulation FMU with pythonfmu3: :func:`build_fmi3`.

The FMU's ``resources/`` carry what the FMI 2.0 FMU carries (the same copies of the packages of
:data:`fmu.build.PACKAGES`, without :data:`fmu.build.BUILD_ONLY`), pythonfmu's Python files (the
FMI 2.0 slave the FMI 3.0 slave forwards to is a ``pythonfmu.Fmi2Slave``), pythonfmu3 (packed by
its builder) and the FMU script this module writes::

    class Vehicle(ComponentFmi3, Fmi3Slave):
        twin = fmu.vehicle.Vehicle

Its binary ``binaries/x86_64-linux/<model>.so`` is the FMI 3.0 C front end (:mod:`fmu.fmi3.pack`):
it loads in any host, finds and starts a Python, and forwards to pythonfmu3's library
``<model>_pythonfmu3.so`` beside it.

Builds into one folder take turns on the folder's lock (:data:`fmu.build.LOCK`); each FMU is
built in a private folder and moved into place whole. :func:`ensure_built_fmi3` rebuilds the
folder when its stamp (:data:`fmu.build.STAMP`) is not :func:`sources_digest`. The file names
are those of the FMI 2.0 FMUs (``<name>.fmu``): build the FMI 3.0 FMUs into a folder of their own.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pythonfmu

from fmu.build import COMPONENTS, LOCK, STAMP, WORK_PREFIX, BuildError, copy_packages
from fmu.build import sources_digest as fmi2_sources_digest
from fmu.filelock import exclusive_lock
from fmu.fmi3 import pack

#: what of pythonfmu's package the FMU leaves out (its FMI 2.0 binaries, C++ sources and tests)
PYTHONFMU_EXCLUDED = ("resources", "pythonfmu-export", "tests", "__pycache__", "*.pyc")

SCRIPT = '''"""FMI 3.0 Co-Simulation FMU {name} (written by fmu/fmi3/build.py): the FMI 2.0 slave
fmu.{module}.{name} behind pythonfmu3."""
from pythonfmu3 import Fmi3Slave

from fmu.fmi3.slave import ComponentFmi3
from fmu.{module} import {name} as Fmi2Twin


class {name}(ComponentFmi3, Fmi3Slave):
    twin = Fmi2Twin
'''


def script_name(name: str) -> str:
    """The FMU script's file name (its module name is unique among the FMU's resources)."""
    return f"{Path(COMPONENTS[name]).stem}_fmi3.py"


def _stage(staging: Path) -> list[Path]:
    """Copies of the packages the FMU needs (those of the FMI 2.0 FMUs, :func:`fmu.build.copy_packages`,
    and pythonfmu's), for pythonfmu3 to pack."""
    out = list(copy_packages(staging).values())
    dest = staging / "pythonfmu"
    shutil.copytree(Path(pythonfmu.__file__).parent, dest, ignore=shutil.ignore_patterns(*PYTHONFMU_EXCLUDED))
    return [*out, dest]


def build_fmi3(name: str, out_dir: str | os.PathLike) -> Path:
    """Build component ``name`` (a key of :data:`fmu.build.COMPONENTS`) as an FMI 3.0 CS FMU
    ``out_dir/<name>.fmu`` under the folder's lock; return its path. Raises
    :class:`fmu.build.BuildError` naming it."""
    if name not in COMPONENTS:
        raise BuildError(f"unknown component {name!r} for FMI 3.0; choose from {', '.join(COMPONENTS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with exclusive_lock(out / LOCK):
        return _build_locked([name], out)[0]


def ensure_built_fmi3(out_dir: str | os.PathLike) -> dict[str, Path]:
    """The five components as FMI 3.0 FMUs in ``out_dir`` ({name: path}), all built again when
    one is missing or the folder's stamp is not :func:`sources_digest` (checked under the lock)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / f"{name}.fmu" for name in COMPONENTS}
    with exclusive_lock(out / LOCK):
        digest, stamp = sources_digest(), out / STAMP
        if not (stamp.is_file() and stamp.read_text().strip() == digest and all(p.is_file() for p in paths.values())):
            _build_locked(list(COMPONENTS), out)
            tmp = out / f"{WORK_PREFIX}{os.getpid()}{STAMP}"
            tmp.write_text(digest + "\n")
            os.replace(tmp, stamp)
    return paths


def sources_digest() -> str:
    """SHA-256 (hex) of what the FMI 3.0 FMUs are made of: :func:`fmu.build.sources_digest` (the
    packed packages, the front end's source among them) and the versions of pythonfmu3 and pythonfmu."""
    import pythonfmu3

    h = hashlib.sha256(fmi2_sources_digest().encode())
    h.update(f"pythonfmu3 {pythonfmu3.__version__}; pythonfmu {pythonfmu.__version__}".encode())
    return h.hexdigest()


def _build_locked(names: list[str], out: Path) -> list[Path]:
    """Build ``names`` into ``out`` (its lock held) in a private folder, each moved into place whole."""
    from pythonfmu3 import FmuBuilder

    work = Path(tempfile.mkdtemp(prefix=f"{WORK_PREFIX}{os.getpid()}-fmi3-", dir=out))
    built = []
    try:
        staged = _stage(work / "staging")
        front = pack.compile_front_end(work)
        for name in names:
            script = work / "staging" / script_name(name)
            script.write_text(SCRIPT.format(name=name, module=Path(COMPONENTS[name]).stem))
            try:
                made = FmuBuilder.build_FMU(script, dest=work / "fmu", project_files=staged)
                pack.pack(made, front)
            except Exception as exc:  # pythonfmu3 raises plain exceptions of many kinds
                raise BuildError(f"building {name} as FMI 3.0 from fmu/{COMPONENTS[name]} failed: "
                                 f"{type(exc).__name__}: {exc}") from exc
            final = out / f"{name}.fmu"
            os.replace(made, final)
            built.append(final)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return built
