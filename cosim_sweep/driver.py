"""Running a sweep: the runs not in the table yet are submitted to a Dask client, their rows
written by the driver as they arrive (docs/sweeps.md, "Execution").

Every run is one ``client.submit`` (``pure=False``); results are taken with ``as_completed`` and
each is written at once (:class:`ResultStore`), then compacted into ``results.parquet``. A worker
that dies is handled by Dask: its task is rescheduled, and with ``allowed-failures = 1`` a run
that kills its worker a second time is recorded as failed with the ``KilledWorker`` error. A run
that fails in the master is a failed row; it is not retried (the runs are deterministic).
"""
from __future__ import annotations

import contextlib
import json
import logging
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from cosim.output.outputs import holding_results_dir
from cosim.plugins import load_plugin
from cosim.output.result_files import write_whole
from .cluster import make_client, require_extra
from .guard import remove_stale_temporaries, stop_on_signals
from .identity import canonical
from .kpis import KPI_BUILTINS, KPI_GROUP
from .model import Sweep
from .progress import ProgressBar
from .rows import STATUS_INTERRUPTED, STATUS_OK, error_text, failed_row
from .run_point import execute_run
from .store import ResultStore
from .sweep_file import read_sweep

__all__ = ["SweepReport", "run_sweep", "default_output"]

log = logging.getLogger(__name__)


@dataclass
class SweepReport:
    """What a call of :func:`run_sweep` did."""

    output: Path
    total: int              # distinct runs of the sweep
    skipped: int            # already in the table at the start
    computed: int           # results received in this call
    ok: int                 # runs ok in the table at the end
    failed: int             # runs failed in the table at the end
    wall_time_s: float      # this call [s]
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        return self.ok + self.failed == self.total

    def __str__(self) -> str:
        s = (f"{self.ok + self.failed}/{self.total} runs in {self.output / 'results.parquet'}: {self.ok} ok, "
             f"{self.failed} failed ({self.computed} run now, {self.skipped} already done; {self.wall_time_s:.1f} s)")
        missing = self.total - self.ok - self.failed
        return s + ("; interrupted: run again to resume" if self.interrupted else
                    f"; {missing} stopped by a signal on their worker: run again to resume" if missing else "")


def default_output(sweep: Sweep) -> Path:
    """The results folder of a sweep: its ``output``, else ``results/sweep-<name>``."""
    return Path(sweep.output) if sweep.output else Path("results") / f"sweep-{sweep.name}"


def preflight(sweep: Sweep, tasks: Sequence[Mapping]) -> None:
    """Check the system and the parameters of the first run once, before anything is submitted."""
    from cosim.ssp.ssp_read import read_ssp
    from cosim.ssp.system_check import check_system
    if not tasks:
        return
    system = read_ssp(sweep.system)
    rep = check_system(system, overrides=dict(tasks[0]["parameters"]), base_step=sweep.run.get("step_size"))
    rep.raise_if_errors()
    if sweep.kpi:
        load_plugin(sweep.kpi, KPI_GROUP, builtins=KPI_BUILTINS, source=sweep.source, key="kpi")


def write_sweep_json(sweep: Sweep, tasks: Sequence[Mapping], out: Path) -> None:
    """``OUT/sweep.json``: the sweep's settings and every run's id and factor values."""
    write_whole(out / "sweep.json", json.dumps({
        "name": sweep.name, "source": sweep.source, "settings": canonical(sweep.settings()),
        "parameters": canonical(sweep.parameters), "design": sweep.design, "samples": sweep.samples,
        "seed": sweep.seed, "factors": [f.__dict__ for f in sweep.factors],
        "runs": [{"run_id": t["run_id"], "index": t["index"], "factors": canonical(t["factors"])} for t in tasks],
    }, indent=1, default=str) + "\n")


def run_sweep(sweep: Sweep | str | os.PathLike, output: str | os.PathLike | None = None, *,
              scheduler: str | None = None, workers: int | None = None, client=None,
              retry_failed: bool = False, progress: bool = True, allowed_failures: int = 1,
              on_result: Callable[[dict], None] | None = None) -> SweepReport:
    """Run the runs of ``sweep`` that are not in the results table yet and append their rows.

    ``client``: an existing ``dask.distributed.Client`` (else one is made by :func:`make_client`
    from ``scheduler``/``workers`` and closed at the end). ``retry_failed``: run again the runs
    recorded as failed. ``on_result(row)`` is called after each row is written. On
    ``KeyboardInterrupt`` (SIGTERM and SIGHUP too: :class:`SweepInterrupted`) the runs in flight are
    cancelled, the table is compacted and the interrupt is raised again (a later call resumes). A
    run stopped by a signal on its worker (status ``interrupted``) is submitted once more, then left
    to a later call; it is never a row. Without Dask (or tqdm, with ``progress``):
    :class:`MissingExtraError` before anything is run.
    """
    with stop_on_signals(), contextlib.ExitStack() as held:
        if not isinstance(sweep, Sweep):
            sweep = read_sweep(sweep)
        out = Path(output) if output is not None else default_output(sweep)
        held.enter_context(holding_results_dir(out, what="sweep"))   # a second sweep or run is refused
        store = ResultStore(out)
        for f in remove_stale_temporaries(store.parts) + remove_stale_temporaries(out):
            log.info("removed %s, left by a sweep that did not finish", f)
        tasks = sweep.tasks(out)
        store.check(tasks)                 # a tampered part is set aside and its run computed again
        write_sweep_json(sweep, tasks, out)
        done = store.done(include_failed=not retry_failed)
        pending = [t for t in tasks if t["run_id"] not in done]
        skipped = len(tasks) - len(pending)
        t0 = time.perf_counter()
        computed = 0
        interrupted = False
        if pending:
            require_extra(progress)
            preflight(sweep, pending)
            own = client is None
            cluster = None
            if own:
                client, cluster = make_client(scheduler, workers, allowed_failures)
            bar = ProgressBar(len(tasks), skipped, progress, store.done())
            futures = []
            try:
                from dask.distributed import as_completed
                session = uuid.uuid4().hex[:8]
                by_key = {}

                def submit(t, attempt=""):
                    f = client.submit(execute_run, t, key=f"run-{t['run_id']}-{session}{attempt}", pure=False,
                                      retries=1)
                    by_key[f.key] = t
                    futures.append(f)
                    return f

                queue = as_completed([submit(t) for t in pending])
                for f in queue:
                    t = by_key[f.key]
                    row = row_of(f, t)
                    if row is None:
                        # it had finished, but its result was lost with its worker before it was read:
                        # the scheduler computes it again elsewhere; wait for it again
                        queue.add(f)
                        continue
                    f.release()
                    if row["status"] == STATUS_INTERRUPTED:     # not a result: once more, else a later call
                        log.warning("run %s: %s", t["run_id"], row["error"])
                        if not f.key.endswith("-again"):
                            queue.add(submit(t, "-again"))
                        continue
                    store.append(row)
                    computed += 1
                    bar.update(row["status"])
                    if on_result is not None:
                        on_result(row)
            except KeyboardInterrupt:
                interrupted = True
                raise
            finally:
                if interrupted or computed < len(pending):
                    try:
                        client.cancel(futures)
                    except Exception:
                        pass
                bar.close()
                if own:
                    client.close()
                    if cluster is not None:
                        cluster.close()
                store.compact()
        else:
            store.compact()
        return report(store, out, tasks, skipped, computed, t0, interrupted)


def row_of(future, task: Mapping) -> dict | None:
    """The result row of a future that ``as_completed`` returned: its run's row; a failed row for
    a task that failed (its worker died ``allowed-failures + 1`` times: ``KilledWorker``) or was
    cancelled; None when it is not done after all (a result lost with its worker is being
    computed again)."""
    if future.status == "finished":
        try:
            return future.result()
        except Exception:              # lost, failed or cancelled between the status and the read
            pass
    if future.status not in ("error", "cancelled"):
        return None
    try:
        exc = future.exception()
    except Exception as e:             # cancelled, lost scheduler
        exc = e
    return failed_row(task, "worker died or task failed: " + error_text(exc))


def report(store: ResultStore, out: Path, tasks: Sequence[Mapping], skipped: int, computed: int, t0: float,
           interrupted: bool) -> SweepReport:
    """The :class:`SweepReport` of a call that started at ``t0`` (``time.perf_counter``)."""
    wanted = {t["run_id"] for t in tasks}
    done = {k: v for k, v in store.done().items() if k in wanted}
    ok = sum(1 for v in done.values() if v == STATUS_OK)
    return SweepReport(out, len(tasks), skipped, computed, ok, len(done) - ok, time.perf_counter() - t0, interrupted)
