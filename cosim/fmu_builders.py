"""FMUs built on demand: a component whose FMU file is missing asks the installed builders.

A distribution that knows how to make FMUs registers a function in the entry-point group
``cosim.fmu_builders``: ``builder(path: Path, log: Callable[[str], None]) -> bool`` makes the FMU
``path`` when it is one of its own (and says so through ``log``), and returns whether it did; any
other path it leaves alone and returns False. :func:`build_missing` is called by the system check
(:func:`cosim.ssp.system_check.check_system`, so ``cosim validate`` and ``cosim run`` alike) for each
component whose file does not exist, before it is described. The builders are installed code,
like the ``cosim.kpis`` plug-ins: a system file names a path only, and a path no builder claims
stays "FMU file not found". This project's ``wetclutch`` registers
:func:`wetclutch.cosimulation.build_missing_fmu` (the FMUs of ``build/fmus/``, its ``me/`` and
``fmi3/``), so ``cosim run systems/downshift-fmi3`` works on a fresh clone.
"""
from __future__ import annotations

import logging
from pathlib import Path

from .errors import SlaveError

__all__ = ["GROUP", "build_missing"]

#: the entry-point group of the FMU builders
GROUP = "cosim.fmu_builders"

log = logging.getLogger("cosim")


def build_missing(path: str | Path) -> str | None:
    """Ask each builder of :data:`GROUP` to make the missing FMU ``path``; the name of the one that
    made it, or None. SlaveError (naming the FMU and the builder) when a builder fails."""
    from importlib.metadata import entry_points
    path = Path(path)
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        try:
            made = ep.load()(path, log.info)
        except Exception as e:       # a builder's failure (no compiler, ...) ends in one line
            raise SlaveError(f"FMU file not found: {path}; building it with {ep.name} ({GROUP}) failed: {e}") from e
        if made and path.is_file():
            return ep.name
    return None
