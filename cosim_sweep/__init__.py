"""Parameter sweeps: many independent runs of one system, on a local Dask cluster or a remote one.

A sweep is described by a TOML file (docs/sweeps.md)::

    name = "oscillator"
    system = "oscillator/SystemStructure.ssd"   # relative to the sweep file
    kpi = "final_values"                       # built-in, cosim.kpis entry point or PATH.py:FUNCTION
    record = ["M1.x", "M2.x"]

    [run]                                       # options of cosim.run
    step_size = 1e-3
    stop_time = 4.0

    [parameters]                                # every run
    "M1.x0" = 1.0

    [design]
    kind = "grid"                               # grid | random | one-at-a-time
    samples = 50                                # random: number of draws
    seed = 1                                    # random
    centre = false                              # also run the base point

    [factors]
    "M1.k" = { values = [0.5, 1.0, 2.0] }
    "M2.m" = { distribution = "uniform", low = -0.2, high = 0.2, relative = true }
    "M2.k" = { distribution = "normal", mean = 2.0, std = 0.1 }

The modules, one job each:

============== ===========================================================================
``model``      the sweep: :class:`Factor`, :class:`Sweep` (its points and tasks)
``errors``     :class:`SweepError`
``designs``    grid, random, one-at-a-time: the factor values of each run
``sweep_file`` reading and writing the TOML file
``identity``   the stable id of a run (a hash of its parameters and the run settings)
``kpis``       the built-in KPI function, the ``cosim.kpis`` group, flattening a KPI dict
``rows``       a run's row of the results table: its columns and statuses
``run_point``  one run on a worker (:func:`execute_run`)
``store``      the results folder (:class:`ResultStore`)
``audit``      what a resumed sweep checks of its table before it trusts a row
``guard``      what keeps the folder whole: atomic Parquet writes, stop signals, stale temporaries
``cluster``    the Dask client (the optional ``sweep`` extra: ``pip install 'wetclutch-cosim[sweep]'``)
``progress``   the progress bar
``driver``     :func:`run_sweep`: submit, collect, write, resume
``cli``        ``cosim sweep`` and ``python -m cosim_sweep``
============== ===========================================================================

Dask and tqdm are imported only when runs are submitted (``cosim run`` never imports them);
without them a sweep stops with one line naming the extra. This package imports no application
code: the KPI function is named in the sweep file.
"""
from __future__ import annotations

import cosim  # noqa: F401  (first: under python -m cosim_sweep it drops the working directory from sys.path)

from .cli import add_sweep_parser, main, run_sweep_command
from .cluster import EXTRA_HINT, MissingExtraError, make_client
from .designs import DESIGNS
from .driver import SweepReport, default_output, run_sweep
from .guard import SweepInterrupted
from .identity import run_id
from .kpis import KPI_BUILTINS, KPI_GROUP, final_values, flatten
from .errors import SweepError
from .model import DISTRIBUTIONS, RUN_OPTIONS, Factor, Sweep
from .rows import BASE_COLUMNS, STATUS_FAILED, STATUS_INTERRUPTED, STATUS_OK, failed_row
from .run_point import execute_run
from .store import ResultStore
from .sweep_file import read_sweep, write_sweep

__all__ = ["Factor", "Sweep", "SweepError", "SweepReport", "SweepInterrupted", "MissingExtraError", "ResultStore",
           "read_sweep", "write_sweep", "run_sweep", "default_output", "execute_run", "failed_row", "final_values",
           "flatten", "run_id", "make_client", "add_sweep_parser", "run_sweep_command", "main",
           "DESIGNS", "DISTRIBUTIONS", "RUN_OPTIONS", "KPI_GROUP", "KPI_BUILTINS", "BASE_COLUMNS", "EXTRA_HINT",
           "STATUS_OK", "STATUS_FAILED", "STATUS_INTERRUPTED"]
