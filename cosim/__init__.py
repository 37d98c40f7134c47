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

from .fmi.slave import CosimError, FMIStatusError, FMUDescription, FMUSlave, Slave, SlaveError, Variable, describe_fmu
from .errors import SystemStructureError
from .ssp.ssp_read import read_ssp
from .ssp.system_check import SystemCheck, check_system
from .ssp.system_model import Component, Connection, Connector, ParameterValue, SystemStructure
from .algorithm import Algorithm, AlgorithmSetup, Coupling, GaussSeidel, Jacobi, Option, gauss_seidel_order
from .execution import Execution, InitializationError, NativeEngineError, NonFiniteError, RunInterrupted, RunResult
from .api import run
from .observer import (Observer, ProgressObserver, RecordingError, RunEvent, RunRecordObserver, TimeSeries,
                       TimeSeriesObserver, TimeSeriesRecorder, read_timeseries)

__all__ = [
    "CosimError", "SlaveError", "FMIStatusError", "SystemStructureError", "InitializationError", "NonFiniteError",
    "NativeEngineError", "RecordingError",
    "FMUDescription", "Variable", "describe_fmu", "Slave", "FMUSlave",
    "SystemStructure", "Component", "Connection", "Connector", "ParameterValue", "SystemCheck", "check_system",
    "read_ssp", "Coupling", "Algorithm", "AlgorithmSetup", "Option", "Jacobi", "GaussSeidel", "gauss_seidel_order",
    "Execution", "RunResult", "RunInterrupted", "run", "TimeSeries", "TimeSeriesRecorder", "read_timeseries",
    "Observer", "RunEvent", "TimeSeriesObserver", "ProgressObserver", "RunRecordObserver",
]
