"""The Dask client of a sweep. Dask (and tqdm, the progress bar) are the optional ``sweep`` extra
of the package: imported only here and in :mod:`.progress`, when runs are submitted."""
from __future__ import annotations

import logging
import os

from .errors import SweepError

__all__ = ["EXTRA_HINT", "MissingExtraError", "require_extra", "make_client"]

log = logging.getLogger(__name__)

#: how to install what a sweep needs beyond the base install
EXTRA_HINT = "pip install 'wetclutch-cosim[sweep]'"


class MissingExtraError(SweepError):
    """Dask or tqdm is not installed (the message says which, and :data:`EXTRA_HINT`)."""


def require_extra(progress: bool = True) -> None:
    """Raise :class:`MissingExtraError` unless ``dask.distributed`` (and, with ``progress``, tqdm)
    can be imported."""
    modules = ("dask.distributed", "tqdm") if progress else ("dask.distributed",)
    for module in modules:
        try:
            __import__(module)
        except ImportError as e:
            raise MissingExtraError(f"a sweep needs {module.split('.')[0]}, which is not installed ({e}): "
                                    f"{EXTRA_HINT}") from None


def make_client(scheduler: str | None = None, workers: int | None = None, allowed_failures: int = 1):
    """A ``dask.distributed.Client``: on ``scheduler`` (``tcp://HOST:PORT``) when given, else on a
    new ``LocalCluster`` of ``workers`` single-threaded processes on the loopback interface, with
    ``allowed_failures`` deaths of a worker under one task before it is failed (``KilledWorker``).
    Returns ``(client, cluster or None)``."""
    require_extra(progress=False)
    import dask
    from dask.distributed import Client, LocalCluster
    if scheduler:
        client = Client(scheduler)
        try:
            af = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
            if af != allowed_failures:
                log.warning("the scheduler has allowed-failures = %s (a run whose worker dies is retried %s "
                            "times); start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=%s for %s",
                            af, af, allowed_failures, allowed_failures)
        except Exception:   # the scheduler may refuse run_on_scheduler
            pass
        return client, None
    with dask.config.set({"distributed.scheduler.allowed-failures": int(allowed_failures),
                          # one task per worker thread: only the run in progress is blamed when a worker dies
                          "distributed.scheduler.worker-saturation": 1.0,
                          # Dask sets these (OMP_NUM_THREADS=1 and the other BLAS thread counts) in *this*
                          # process's environment before it spawns a worker, and leaves them there: every
                          # later subprocess (a monolithic run, an FMU worker) then ran with other BLAS
                          # kernels and its floats differed in the 8th digit. Without them the sweep's runs
                          # also compute exactly as the same run outside a sweep.
                          "distributed.nanny.pre-spawn-environ": {}}):
        cluster = LocalCluster(n_workers=int(workers or os.cpu_count() or 1), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = Client(cluster)
    return client, cluster
