"""The monolithic reference runs of the ``wetclutch`` command, kept between runs.

A co-simulated ``wetclutch downshift`` (or ``charging``) compares its KPIs and trajectories
with the monolithic reference (:data:`wetclutch.scenarios.SCENARIOS`: SciPy Radau at the
tolerances of MODEL.md section 13: for the downshift 13.5 s of CPU time, several times the
co-simulation).
That run gives the same result every time for the same model, parameters and libraries, so
the command keeps it in ``build/cache/references/<key>.pickle`` (``build/``:
:data:`wetclutch.systems.BUILD_DIR`) and takes it from there the next time. The key is a
SHA-256 of the scenario, its ``--set`` overrides, the model's sources
(the ``.py``, ``.toml``, ``.c`` and ``.h`` files of ``blocks/`` and ``wetclutch/``) and the
versions of Python, NumPy and SciPy, and the BLAS settings (:data:`BLAS_SETTINGS`: the thread
count of OpenBLAS changes the order of its sums, its core type the kernels, and so the floats of
the solver's linear algebra): a change to any of them runs the reference anew. A cache
file that cannot be read (truncated, written by another version) is run anew and replaced.
Runs started together share the work: a reference is looked up, computed and stored under an
exclusive lock of its own (``.<scenario>-<key>.lock``, hidden, so that a cleaner that keeps the
newest entries of each name counts only the references; ``fmu.filelock``: released when its
process ends, also by ``kill -9``), so a second run that wants the same reference waits for the first and
reads what it stored; each file is written under a temporary name and moved into place with
``os.replace``, so a reader never sees half a file. The cache is a build output (``/build/``
is ignored by git); deleting it is always safe.

``wetclutch downshift --engine monolithic`` (and ``charging``) at the reference's solver settings
(``--rtol`` at its default) is the reference run itself: it is taken from the same cache, and a run it
solves is stored there; ``--fresh-reference`` solves it anew (and stores it) in both engines.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pickle
import platform
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy
import scipy

from fmu.filelock import exclusive_lock

from . import scenarios, systems
from fmu.build import hash_sources
from .overrides import Overrides, resolved

__all__ = ["CACHE_DIR", "reference_key", "load_or_run", "load_or_run_entry", "Entry"]

CACHE_DIR = systems.BUILD_DIR / "cache" / "references"
#: the packages whose sources the reference runs are made of
_SOURCE_ROOTS = (systems.PROJECT_ROOT / "blocks", systems.PROJECT_ROOT / "siunits", systems.PROJECT_ROOT / "wetclutch")


def reference_key(scenario: str, overrides: Overrides | Mapping[str, float], tight: bool = False) -> str:
    """The cache key of the reference run of ``scenario`` with ``overrides`` (SI values; resolved,
    :func:`wetclutch.overrides.resolved`), by what they mean to the monolithic model
    (:attr:`wetclutch.overrides.Overrides.canonical`: ``HydraulicUnit.bulk_modulus`` and
    ``hydraulics.bulk_modulus`` share a reference); ``tight``: the solver settings of
    :data:`wetclutch.scenarios.TIGHT`."""
    h = hashlib.sha256()
    h.update(json.dumps({"scenario": scenario, "overrides": resolved(scenario, overrides).canonical,
                         "python": platform.python_version(), "numpy": numpy.__version__,
                         "scipy": scipy.__version__, "blas": BLAS_SETTINGS,
                         **({"solver": scenarios.TIGHT} if tight else {})},
                        sort_keys=True).encode())
    hash_sources(h, _SOURCE_ROOTS)
    return h.hexdigest()


#: the environment variables by which OpenBLAS (NumPy's and SciPy's wheels) chooses its thread count and
#: its kernels
BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_CORETYPE")


def blas_settings(environ: Mapping[str, str], cpus: int | None) -> dict:
    """What decides OpenBLAS's threads and kernels in a process of environment ``environ`` that may run on
    ``cpus`` processors (its default thread count): the :data:`BLAS_VARIABLES` that are set, and ``cpus``.
    A monolithic run under ``OPENBLAS_NUM_THREADS=1`` computes other floats than one under the default
    (sha256 of the downshift's result arrays 4824d019... against 720bc643...), so the two are kept apart."""
    return {"cpus": cpus, **{k: environ[k] for k in BLAS_VARIABLES if k in environ}}


#: this process's :func:`blas_settings`, read when OpenBLAS read them: at NumPy's import, above (a variable
#: changed later changes nothing of the threads in use, so it must not change the key either)
BLAS_SETTINGS = blas_settings(os.environ, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                              else os.cpu_count())


@dataclass(frozen=True)
class Entry:
    """A reference run and where it came from: ``cached``, taken from the cache; ``path``, the cache
    file that holds it (None: not kept, the cache could not be used or written, as said in the log)."""

    run: "scenarios.ScenarioRun"
    cached: bool
    path: Path | None


def load_or_run(scenario: str, overrides: Overrides | Mapping[str, float] | None = None, *,
                cache_dir: str | Path | None = None, fresh: bool = False, tight: bool = False,
                log: Callable[[str], None] | None = None,
                progress: Callable[[float, float], None] | None = None) -> tuple["scenarios.ScenarioRun", bool]:
    """The reference run of ``scenario`` (a key of :data:`scenarios.SCENARIOS`) with
    ``overrides``: (run, True) from the cache, or (run, False) run now and stored (``fresh``:
    always run now; ``tight``: at :data:`wetclutch.scenarios.TIGHT`, the convergence studies'
    reference, cached under its own key). ``cache_dir``: default :data:`CACHE_DIR`; ``progress``:
    the scenario's progress callback ``(fraction, t)`` while it runs. Exceptions of the run itself
    (a failure, Ctrl-C) pass through; nothing is stored then. :func:`load_or_run_entry` says where
    the run is kept too."""
    entry = load_or_run_entry(scenario, overrides, cache_dir=cache_dir, fresh=fresh, tight=tight, log=log,
                              progress=progress)
    return entry.run, entry.cached


def load_or_run_entry(scenario: str, overrides: Overrides | Mapping[str, float] | None = None, *,
                      cache_dir: str | Path | None = None, fresh: bool = False, tight: bool = False,
                      log: Callable[[str], None] | None = None,
                      progress: Callable[[float, float], None] | None = None) -> Entry:
    """:func:`load_or_run` as an :class:`Entry`: the run, whether it came from the cache, and the file."""
    if scenario not in scenarios.SCENARIOS:
        raise ValueError(f"no scenario '{scenario}' (the scenarios are {', '.join(scenarios.SCENARIOS)})")
    overrides = resolved(scenario, overrides)
    folder = Path(CACHE_DIR if cache_dir is None else cache_dir)
    path = folder / f"{scenario}-{reference_key(scenario, overrides, tight)}.pickle"
    keywords = {**(scenarios.TIGHT if tight else {}), **({"progress": progress} if progress is not None else {})}
    # one process computes a reference at a time; another one that wants the same waits, then reads it
    wait = (lambda m: log(f"{m} (it computes the same reference)")) if log else None
    with contextlib.ExitStack() as held:
        try:
            held.enter_context(exclusive_lock(path.parent / f".{path.stem}.lock", wait_message=wait))
        except OSError as exc:
            if log:
                log(f"cannot use the reference cache {path.parent} ({exc.strerror or exc}); running the reference")
            return Entry(scenarios.SCENARIOS[scenario](overrides, **keywords), False, None)
        if not fresh and path.is_file():
            run = _load(path, scenario, log)
            if run is not None:
                return Entry(run, True, path)
        if log:
            log(f"running the monolithic reference (kept in {path.parent} for the next runs)")
        run = scenarios.SCENARIOS[scenario](overrides, **keywords)
        try:
            stored = _store(path, run, log)
        except KeyboardInterrupt as exc:       # a stop signal while it is written: nothing kept, the run is
            exc.result = run.result            # the caller's as an interrupted solve's rows are (all of them)
            raise
    return Entry(run, False, path if stored else None)


def _load(path: Path, scenario: str, log) -> "scenarios.ScenarioRun | None":
    """The run cached in ``path``, or None (reported) when it cannot be read."""
    try:
        with open(path, "rb") as f:
            run = pickle.load(f)
        if not (isinstance(run, scenarios.ScenarioRun) and run.name == scenario):
            return None
    except Exception as exc:  # a damaged or foreign file: run anew, replace it
        if log:
            log(f"cannot read the cached reference {path} ({type(exc).__name__}: {exc}); running it anew")
        return None
    if log:
        log(f"the monolithic run from the reference cache ({path}; solved in {run.result.stats.wall_time_s:.1f} s); "
            f"--fresh-reference solves it again")
    return run


def _store(path: Path, run, log) -> bool:
    """Write ``run`` to ``path`` atomically (a temporary file, then renamed): True; a cache that
    cannot be written is reported and skipped (False): the run itself is not lost."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(run, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError as exc:
        if log:
            log(f"cannot keep the reference in {path.parent} ({exc}); it is run again next time")
        return False
    return True
