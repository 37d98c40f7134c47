"""``cosim sweep FILE ...`` and ``python -m cosim_sweep FILE ...``."""
from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path
from typing import Sequence

from cosim.errors import CosimError
from .driver import default_output, run_sweep
from .guard import SweepInterrupted
from .errors import SweepError
from .store import ResultStore
from .sweep_file import read_sweep

__all__ = ["add_sweep_parser", "run_sweep_command", "main"]

EX_TEMPFAIL = 75     # runs stopped by a signal on their workers are left to do


def add_sweep_parser(subparsers) -> argparse.ArgumentParser:
    """The ``sweep`` subcommand (``cosim sweep FILE ...``)."""
    p = subparsers.add_parser("sweep", help="run a parameter sweep (TOML file) on a local pool or a Dask cluster",
                              description="Run the runs of a sweep file that are not in its results table yet "
                                          "(docs/sweeps.md). Results: OUTPUT/results.parquet. Needs the sweep "
                                          "extra: pip install 'wetclutch-cosim[sweep]'.")
    p.add_argument("sweep_file", type=Path, metavar="FILE", help="the sweep file (TOML)")
    p.add_argument("--output", "-o", type=Path, metavar="DIR",
                   help="results folder (default: the file's output, else results/sweep-<name>/)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="the Dask scheduler of a cluster (default: a local cluster of --workers processes)")
    p.add_argument("--workers", "-j", type=int, metavar="N", help="local worker processes (default: the CPU count)")
    p.add_argument("--retry-failed", action="store_true", help="run the runs recorded as failed again")
    p.add_argument("--dry-run", action="store_true", help="print the runs (done and to do) and stop")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_sweep_command)
    return p


def print_dry_run(sweep, out: Path) -> None:
    """The runs of ``sweep``, each with its state in the table at ``out`` (``todo`` when not in it)."""
    tasks = sweep.tasks(out)
    done = {}
    if (out / "parts").exists() or (out / "results.parquet").exists():
        store = ResultStore(out)
        store.check(tasks, move=False)        # a tampered table: its bad files left out, nothing moved
        done = store.done()
    print(f"{sweep.name}: {len(tasks)} runs ({sweep.design}), {sum(t['run_id'] in done for t in tasks)} done, "
          f"results in {out}")
    for t in tasks:
        state = done.get(t["run_id"], "todo")
        print(f"  {t['index']:5d} {t['run_id']} {state:6s} " + " ".join(f"{k}={v!r}" for k, v in t["factors"].items()))


def run_sweep_command(args) -> int:
    """``cosim sweep``: 0 when every run of the sweep is in the table (ok or failed), 1 on an
    error of the sweep file or system (or without the sweep extra), 128 + the signal when
    interrupted (SIGINT 130, SIGTERM 143, SIGHUP 129), 75 (EX_TEMPFAIL) when runs stopped by a
    signal on their workers are left to do."""
    logging.getLogger("distributed").setLevel(logging.WARNING)   # not the cluster's start/stop chatter
    # the local workers start as `python -c ...`: not with the working directory first on their sys.path
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        sweep = read_sweep(args.sweep_file)
        out = Path(args.output or default_output(sweep))
        if args.dry_run:
            print_dry_run(sweep, out)
            return 0
        rep = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                        retry_failed=args.retry_failed, progress=not args.no_progress)
    except KeyboardInterrupt as e:
        print(f"cosim sweep: {e if isinstance(e, SweepInterrupted) else 'interrupted'}; the finished runs are in "
              "the table, run the same command to resume", file=sys.stderr)
        return getattr(e, "exit_status", 130)
    except (SweepError, OSError, CosimError) as e:
        print(f"cosim sweep: error: {e}", file=sys.stderr)
        return 1
    print(rep)
    return 0 if rep.complete else EX_TEMPFAIL


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim_sweep FILE ...`` (the same as ``cosim sweep``)."""
    parser = argparse.ArgumentParser(prog="cosim")
    sub = parser.add_subparsers(dest="command", required=True)
    add_sweep_parser(sub)
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s: %(message)s")
    return args.func(args)
