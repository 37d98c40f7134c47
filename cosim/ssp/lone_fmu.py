"""A lone FMU as a system: ``read_ssp("X.fmu")`` (``cosim run X.fmu``, as ``fmpy simulate`` and
``fmusim`` run one).

The system has one component named after the file's stem (``Motor.fmu`` -> ``Motor``; a ``.``,
which a component name may not hold, becomes ``_``), whose source is the resolved path of the
file, no connections and no experiment times: the run falls back to the FMU's
DefaultExperiment.
"""
from __future__ import annotations

import os
from pathlib import Path

from .system_model import Component, SystemStructure

__all__ = ["lone_fmu_system", "component_name"]


def component_name(path: str | os.PathLike) -> str:
    """The component name of a lone FMU: the file's stem with ``.`` replaced by ``_``."""
    return Path(path).stem.replace(".", "_")


def lone_fmu_system(path: str | os.PathLike) -> SystemStructure:
    """The one-component system of the FMU file ``path`` (see the module docstring)."""
    p = Path(path).resolve()
    name = component_name(p)
    system = SystemStructure(name=name, base_dir=p.parent, source_file=p)
    system.components.append(Component(name=name, source=str(p), base_dir=p.parent))
    return system
