"""Observers of a run: the interface (:class:`Observer`, one callback ``notify(RunEvent)``), the
time-series recorder, the progress display and the ``run.json`` record.

``base`` (the interface and its events), ``recorder`` (the CSV/Parquet writer and reader),
``timeseries`` (:class:`TimeSeriesObserver`), ``progress`` (:class:`ProgressObserver`),
``run_record`` (:class:`RunRecordObserver`).
"""
from .base import EVENTS, Observer, RunEvent
from .progress import ProgressObserver
from .recorder import RecordingError, TimeSeries, TimeSeriesRecorder, read_timeseries
from .run_record import RunRecordObserver
from .timeseries import TimeSeriesObserver

__all__ = ["Observer", "RunEvent", "EVENTS", "TimeSeriesObserver", "ProgressObserver", "RunRecordObserver",
           "TimeSeriesRecorder", "TimeSeries", "RecordingError", "read_timeseries"]
