"""The former module of the time-series recorder, kept as an import path (``wetclutch.results``
and the tests import it): the observers live in :mod:`cosim.observer`."""
from .observer.recorder import RecordingError, TimeSeries, TimeSeriesRecorder, read_timeseries

__all__ = ["TimeSeriesRecorder", "TimeSeries", "RecordingError", "read_timeseries"]
