"""The jerk KPI's low-pass without scipy.signal (issue 14 item 9): the hand-written Butterworth
design and filter of wetclutch.kpis give what scipy.signal.butter and lfilter give on the same
data, and the command's modules no longer import scipy.signal or matplotlib to start."""
import subprocess
import sys

import numpy as np
import pytest

from wetclutch import kpis


@pytest.fixture(scope="module")
def signal():
    """scipy.signal, imported where a test uses it, not at collection (1.5 s of CPU in every pytest-xdist
    worker, most of which never run these tests)."""
    from scipy import signal
    return signal


@pytest.mark.parametrize("order,cutoff,fs", [(2, 10.0, 1e4), (2, 10.0, 1e3), (1, 50.0, 1e4), (4, 200.0, 1e4)])
def test_design_is_scipys(order, cutoff, fs, signal):
    b, a = kpis.butter_lowpass(order, cutoff, fs)
    b_ref, a_ref = signal.butter(order, cutoff, fs=fs)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=0)


def _relative_error(y, ref):
    return np.max(np.abs(y - ref)) / np.max(np.abs(ref))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_filter_is_lfilter_on_random_data(order, signal):
    rng = np.random.default_rng(14)
    x = np.cumsum(rng.normal(size=5000)) + 3.0 * np.sin(np.arange(5000) * 0.01)
    b, a = signal.butter(order, 10.0, fs=1e4)
    assert _relative_error(kpis.lfilter(b, a, x), signal.lfilter(b, a, x)) <= 1e-12


def test_jerk_traces_and_kpis_as_with_scipy(downshift_reference, signal):
    """The monolithic downshift's acceleration: the filtered trace to 1e-12 relative, the KPI
    of MODEL.md 12.3 (ii) from it the same."""
    table = downshift_reference.table
    t, acc = np.asarray(table["time"]), np.asarray(table["vehicle_acceleration"])
    traces = kpis.jerk_traces(t, acc)
    b, a = signal.butter(kpis.JERK_FILTER_ORDER, kpis.JERK_FILTER_CUTOFF_HZ, fs=1.0 / kpis.JERK_STEP)
    a_ref = signal.lfilter(b, a, traces["acceleration"] - traces["acceleration"][0]) + traces["acceleration"][0]
    assert _relative_error(traces["acceleration_filtered"], a_ref) <= 1e-12
    j_ref = np.gradient(a_ref, kpis.JERK_STEP)
    assert _relative_error(traces["jerk_filtered"], j_ref) <= 1e-12
    t_lock = kpis.brake_lock_time(table)
    peak_ref = float(np.max(np.abs(j_ref[traces["time"] < t_lock])))
    assert downshift_reference.kpis["peak_jerk_filtered_m_s3"] == pytest.approx(peak_ref, rel=1e-12)


@pytest.mark.parametrize("module", ["wetclutch.cli", "wetclutch.kpis", "wetclutch.report"])
def test_the_command_starts_without_scipy_signal_and_matplotlib(module):
    code = (f"import sys, {module}; "
            "print(sorted(m for m in ('scipy.signal', 'matplotlib.pyplot', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_compiled_filter_loop_is_the_python_loop_to_the_bit(seed, monkeypatch):
    """wetclutch.native._jerk (where built) against the Python loop it replaces: the same
    float64 bits, on data with signed zeros, steps and a slow drift."""
    if kpis._JERK is None:
        pytest.skip("wetclutch.native._jerk is not built (pip install -e . builds it)")
    rng = np.random.default_rng(seed)
    x = np.concatenate([np.zeros(50), -np.zeros(50), np.cumsum(rng.normal(size=20_000)), np.full(100, -0.0),
                        rng.normal(size=1000) * 1e-300])
    b, a = kpis.butter_lowpass(kpis.JERK_FILTER_ORDER, kpis.JERK_FILTER_CUTOFF_HZ, 1.0 / kpis.JERK_STEP)
    compiled = kpis.lfilter(b, a, x)
    monkeypatch.setattr(kpis, "_JERK", None)
    python = kpis.lfilter(b, a, x)
    assert compiled.dtype == python.dtype and compiled.shape == python.shape
    assert compiled.tobytes() == python.tobytes()
    monkeypatch.undo()
    strided = x[::3]                                  # a strided view: made contiguous first
    assert kpis.lfilter(b, a, strided).tobytes() == python_loop(b, a, strided).tobytes()


def python_loop(b, a, x):
    saved, kpis._JERK = kpis._JERK, None
    try:
        return kpis.lfilter(b, a, x)
    finally:
        kpis._JERK = saved
