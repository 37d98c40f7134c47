"""The public entry point: :func:`run` (``cosim.run``)."""
from __future__ import annotations

from .run_options import run_table_rows

__all__ = ["run"]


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
    me_max_event_iterations the ME components' bounds (cosim.fmi.me_limits): calls of one event
    me_max_events           iteration (default 100), events per communication step (10000),
    me_max_solver_steps     internal solver steps per communication step (100000)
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


# the rows of the run's own options come from their declarations (cosim.run_options)
run.__doc__ = run.__doc__.replace("    {RUN_OPTIONS}\n", "".join(f"    {line}\n" for line in run_table_rows()))
