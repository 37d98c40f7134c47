"""The public entry point: :func:`run` (``cosim.run``)."""
from __future__ import annotations

import functools

from .run_options import check_keywords, run_table_rows

__all__ = ["run", "check_options"]

#: the keywords :func:`run` handles itself
_OWN = ("raise_errors", "estimate_error")


def run(system, *, algorithm=None, observers=(), **options):
    """Run a co-simulation and return its :class:`cosim.execution.RunResult`.

    ======================  ======================================================================
    Parameter               Meaning (None: the system file's ``wc:RunSettings``, else the default)
    ======================  ======================================================================
    system                  a SystemStructure, or a path: ``.ssp``, folder, ``.ssd``, lone ``.fmu``
    algorithm               ``"jacobi"`` (default), ``"gauss-seidel"``, a plug-in (``"PATH.py:Class"``,
                            an entry point of ``cosim.algorithms``), an Algorithm class or instance
    observers               extra :class:`cosim.observer.Observer` s, called with ``notify(event)``
    algorithm_options       ``{name: value}`` of a plug-in algorithm's own options
    {RUN_OPTIONS}
    parameters              ``{"Component.variable": value}`` parameter and start values
    record                  ``["Comp.var", "Comp.*", "*"]``; default every connected output
    output_dir              folder for timeseries.csv/.parquet and run.json; None: memory only
    keep_in_memory          keep the table in the result (default True)
    progress                ``f(fraction, t)`` about every 0.2 s of wall time
    native                  ``"auto"`` (default), True (compiled loop or NativeEngineError), False
    isolate, step_timeout   components in worker processes (``"all"``, names), call time-out [s]
    slave_factory           ``f(name, path, description) -> Slave`` instead of FMPy's
    raise_errors            raise the run's error (default True), else return it in the result
    given_by                origin recorded for the given settings (default ``"caller"``)
    ======================  ======================================================================

    Example::

        result = cosim.run("systems/downshift", algorithm="gauss-seidel", stop_time=0.5)
        result.time, result["Vehicle.vehicle_speed"], result.info["settings"]
    """
    from .execution import Execution
    raise_errors = options.pop("raise_errors", True)
    options.update(algorithm=algorithm, observers=observers)
    if options.pop("estimate_error", False):        # and again at half the step: cosim.algorithm.error_estimate
        from .algorithm.error_estimate import run_with_estimate
        return run_with_estimate(system, raise_errors=raise_errors, **options)
    return Execution(system, **options).run(raise_errors=raise_errors)


def check_options(options, where: str = "cosim.run()", exclude: tuple[str, ...] = ()) -> None:
    """TypeError naming a keyword of ``options`` that :func:`run` does not take (or one of
    ``exclude``, which the caller passes itself), and the nearest one it takes: a caller that passes
    :func:`run`'s options on (``wetclutch.cosimulation``) checks them before anything is built."""
    explicit = _keyword_only()
    check_keywords({k: v for k, v in options.items() if k not in exclude}, where,
                   also=tuple(k for k in explicit + _OWN if k not in exclude))
    given = [k for k in options if k in exclude]
    if given:
        raise TypeError(f"{where}: {', '.join(given)} is given by {where.rstrip('()')} itself")


@functools.lru_cache(maxsize=1)
def _keyword_only() -> tuple[str, ...]:
    """The keyword-only parameters of :class:`cosim.execution.Execution` (its signature read once)."""
    import inspect
    from .execution import Execution
    return tuple(name for name, p in inspect.signature(Execution.__init__).parameters.items()
                 if p.kind is p.KEYWORD_ONLY)


# the rows of the run's own options come from their declarations (cosim.run_options)
run.__doc__ = run.__doc__.replace("    {RUN_OPTIONS}\n", "".join(f"    {line}\n" for line in run_table_rows()))
