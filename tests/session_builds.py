"""The C test FMUs built once per test session, not once per pytest-xdist worker.

:func:`built_once` builds a set of FMUs into a folder of the session's build folder
(``$WETCLUTCH_BUILD_DIR``, which tests/conftest.py makes and the workers share), under a lock, by
the first worker that asks; the others wait on the lock and take the FMUs it built (each worker
compiled every C FMU again before: about 5 s of CPU per worker). The tests only read these FMUs.
Outside a test session (no build folder) the FMUs are built into ``fallback``.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Callable

from fmu.filelock import exclusive_lock


def built_once(kind: str, build: Callable[[Path], dict[str, Path]], fallback: Path) -> dict[str, Path]:
    """``build(folder)`` -> {name: path of the .fmu} once per session for ``kind`` (a folder name)."""
    session = os.environ.get("WETCLUTCH_BUILD_DIR")
    if not session:
        return build(Path(fallback))
    folder = Path(session) / "test-c-fmus" / kind
    index = folder / "built.json"       # written last: a worker that failed half-way leaves none
    with exclusive_lock(folder.with_name(kind + ".lock")):
        if index.is_file():
            return {name: Path(p) for name, p in json.loads(index.read_text()).items()}
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        fmus = build(folder)
        index.write_text(json.dumps({name: str(p) for name, p in fmus.items()}))
    return fmus
