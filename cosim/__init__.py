"""cosim: a fixed-step FMI 2.0 Co-Simulation master over FMPy, with SSP 1.0 system descriptions.

It runs FMUs from any vendor (it imports nothing of ``blocks``, ``fmu`` or ``wetclutch``)::

    from cosim import read_ssp, run
    result = run("systems/chain.ssp", stop_time=1.0, step_size=1e-3, algorithm="jacobi",
                 output_dir="results/chain")
    result["Vehicle.vehicle_speed"], result.time

See docs/cosim.md and the modules: ``system`` (SSP read/write, checks), ``slave`` (FMU instances),
``algorithms`` (Jacobi, Gauss-Seidel, ordering), ``execution`` (initialization, stepping),
``experiment`` (start, stop, step, tolerances and their fallbacks), ``lifecycle`` (signals, an FMU
calling exit()), ``provenance`` (run.json), ``observers`` (CSV/Parquet recording), ``units``,
``native`` (the compiled stepping loop), ``cli`` (the ``cosim`` command).
"""
from .plugins import drop_working_directory as _drop_working_directory

_drop_working_directory()   # python -m cosim...: nothing is imported from the working directory

from .slave import CosimError, FMIStatusError, FMUDescription, FMUSlave, Slave, SlaveError, Variable, describe_fmu
from .system import (Component, Connection, Connector, ParameterValue, SystemCheck, SystemStructure,
                     SystemStructureError, check_system, read_ssp)
from .algorithms import Coupling, GaussSeidel, Jacobi, gauss_seidel_order
from .execution import (Execution, InitializationError, NativeEngineError, NonFiniteError, RunInterrupted, RunResult,
                        run)
from .observers import RecordingError, TimeSeries, TimeSeriesRecorder, read_timeseries

__all__ = [
    "CosimError", "SlaveError", "FMIStatusError", "SystemStructureError", "InitializationError", "NonFiniteError",
    "NativeEngineError", "RecordingError",
    "FMUDescription", "Variable", "describe_fmu", "Slave", "FMUSlave",
    "SystemStructure", "Component", "Connection", "Connector", "ParameterValue", "SystemCheck", "check_system",
    "read_ssp", "Coupling", "Jacobi", "GaussSeidel", "gauss_seidel_order",
    "Execution", "RunResult", "RunInterrupted", "run", "TimeSeries", "TimeSeriesRecorder", "read_timeseries",
]
