"""The public entry point: :func:`run` (``cosim.run``)."""
from __future__ import annotations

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
    step_size               base step [s]; default osp:FixedStepAlgorithm, else FMU DefaultExperiment
    start_time, stop_time   [s]; default the system's, else the FMUs' DefaultExperiment
    tolerance, tolerances   FMU relative tolerance, for all / ``{component: tol}``
    me_max_step             largest internal step [s] of the Model Exchange components' solver
                            (default: a fiftieth of the run, as FMPy)
    me_max_event_iterations the ME components' bounds (cosim.fmi.me_limits): calls of one event
    me_max_events           iteration (default 100), events per communication step (10000),
    me_max_solver_steps     internal solver steps per communication step (100000)
    parameters              ``{"Component.variable": value}`` parameter and start values
    order                   Gauss-Seidel order, every component once (default topological)
    extrapolation           ``"hold"`` (default) or ``"linear"`` (to the middle of the step)
    feedthrough             ``"none"`` (plain exchange, default) or ``"refresh"`` (re-read outputs)
    feedthrough_tolerance   refresh: relative input change that ends the sweeps (default 1e-6)
    feedthrough_sweeps      refresh: at most this many sweeps per point (default 50)
    initialization          ``"fixed-point"`` (default), ``"libcosim"``, an Initialization object
    init_max_iterations     fixed point: bound of its passes (default 100)
    init_tolerance          fixed point: relative change that ends it (default 1e-10)
    record                  ``["Comp.var", "Comp.*", "*"]``; default every connected output
    record_every            observe every N base steps (default 1)
    output_dir              folder for timeseries.csv/.parquet and run.json; None: memory only
    keep_in_memory          keep the table in the result (default True)
    progress                ``f(fraction, t)`` about every 0.2 s of wall time
    native                  ``"auto"`` (default), True (compiled loop or NativeEngineError), False
    isolate, step_timeout   components in worker processes (``"all"``, names), call time-out [s]
    slave_factory           ``f(name, path, description) -> Slave`` instead of FMPy's
    check_finite            stop on a NaN/Inf output (default True)
    estimate_error          run again at half the step: ``info["error_estimate"]``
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
    if options.pop("estimate_error", False):        # and again at half the step: cosim.error_estimate
        from .error_estimate import run_with_estimate
        return run_with_estimate(system, raise_errors=raise_errors, **options)
    return Execution(system, **options).run(raise_errors=raise_errors)
