"""cosim: a co-simulation master over FMPy (FMI 2.0 Co-Simulation and Model Exchange), with SSP 1.0 systems.

It runs FMUs from any vendor (it imports nothing of ``blocks``, ``fmu`` or ``wetclutch``)::

    from cosim import read_ssp, run
    result = run("systems/chain.ssp", stop_time=1.0, step_size=1e-3, algorithm="jacobi",
                 output_dir="results/chain")
    result["Vehicle.vehicle_speed"], result.time

See docs/cosim.md and docs/architecture.md (every module): ``api`` (:func:`run`, its parameters in
one table), ``ssp`` (the system: SSP read/write, checks), ``fmi`` (FMU instances: slaves, their
FMI-version bindings and interface strategies, workers, descriptions), ``algorithm`` (the
Algorithm interface, Jacobi, Gauss-Seidel, ordering, the registry of names and plug-ins,
initialization), ``observer`` (the Observer interface, recorder, progress, run.json), ``output``
(the RunResult, results folders and files, report.html), ``files`` (safe archives, temporaries),
``execution`` (the run: checks, stepping, stop conditions),
``experiment`` (start, stop, step, tolerances and their fallbacks), ``lifecycle`` (signals, an FMU
calling exit()), ``provenance`` (run.json's content),
``native`` (the compiled stepping loop), ``cli`` (the ``cosim`` command).
"""
from .plugins import drop_working_directory as _drop_working_directory

_drop_working_directory()   # python -m cosim...: nothing is imported from the working directory

import importlib as _importlib

#: the public names by the module that defines them, each imported when it is first used (PEP 562): a command
#: (``python -m cosim.cli --help``, an isolated component's ``python -m cosim.fmi.worker_server``) imports the
#: modules it needs, not the whole master (the execution, the SSP reader, the observers, the algorithms)
_MODULES = {
    ".fmi.slave": "CosimError SlaveError FMIStatusError FMUDescription Variable describe_fmu Slave FMUSlave",
    ".errors": "SystemStructureError",
    ".execution": "InitializationError NonFiniteError NativeEngineError Execution RunResult RunInterrupted",
    ".observer": "RecordingError TimeSeries TimeSeriesRecorder read_timeseries Observer RunEvent TimeSeriesObserver "
                 "ProgressObserver RunRecordObserver",
    ".ssp.system_model": "SystemStructure Component Connection Connector ParameterValue",
    ".ssp.system_check": "SystemCheck check_system",
    ".ssp.ssp_read": "read_ssp",
    ".algorithm": "Coupling Algorithm AlgorithmSetup Option Jacobi GaussSeidel gauss_seidel_order",
    ".api": "run",
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names.split()}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(module, __name__), name)
    globals()[name] = value          # the next use is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
