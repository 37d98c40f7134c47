"""Key performance indicators of the wet-clutch shift study (MODEL.md sections 11 and 12).

Everything here works on a *time-series table* alone, so that the monolithic run and the
co-simulation are judged by the very same code: no block, FMI or solver code is imported.

A table is any mapping from column name to a 1-D array of equal length (a ``dict`` of numpy
arrays, a pandas ``DataFrame`` or a numpy structured array all work).  The columns carry the
canonical names and SI units of :data:`wetclutch.signals.SIGNALS` (the one table of the signals,
with their columns in both engines); a table whose columns carry other names (for example
``Gearset.motor_speed`` in a co-simulation result) is renamed with :func:`from_prefixed` first.

Conventions
-----------
* The first sample of the table is the shift command (MODEL.md: t = 0).  Every time the KPI
  functions return is measured from that first sample.
* The grid is uniform (0.1 ms nominal); the step is taken from the ``time`` column.  The jerk
  KPIs are evaluated on a 1e-4 s grid; a table on another grid is linearly resampled for them.
* Every returned value is plain, JSON-serialisable Python (``float``, ``int``, ``bool``,
  ``None``, ``dict``) and finite.  A KPI that cannot be computed (a phase never reached, the
  brake never locked, a non-finite input) is ``None``; it never raises.
* A missing column raises :class:`MissingColumnError` (a ``KeyError``) naming the column.

Public names: :data:`PHASES`, :data:`DOWNSHIFT_COLUMNS`,
:data:`CHARGING_COLUMNS`, :class:`MissingColumnError`, :func:`downshift_kpis`,
:func:`charging_kpis`, :func:`from_prefixed`, :func:`brake_lock_time`, :func:`evaluation_window_end`,
:func:`jerk_traces`,
:func:`butter_lowpass`, :func:`lfilter` (the jerk filter, as SciPy's, with numpy alone).
The definition of every KPI key is in ``docs/kpis.md``.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .native import jerk_loop

__all__ = [
    "PHASES",
    "DOWNSHIFT_COLUMNS",
    "CHARGING_COLUMNS",
    "JERK_STEP",
    "JERK_FILTER_ORDER",
    "JERK_FILTER_CUTOFF_HZ",
    "MissingColumnError",
    "downshift_kpis",
    "charging_kpis",
    "from_prefixed",
    "brake_lock_time",
    "evaluation_window_end",
    "jerk_traces",
    "butter_lowpass",
    "lfilter",
]

#: Phase code of the ``phase`` column -> phase letter of MODEL.md section 6.
PHASES: Dict[int, str] = {0: "a0", 1: "a", 2: "b", 3: "c", 4: "d"}
_PHASE_CODE = {letter: code for code, letter in PHASES.items()}

#: The signals :func:`downshift_kpis` reads (names of :data:`wetclutch.signals.SIGNALS`).
DOWNSHIFT_COLUMNS: Tuple[str, ...] = (
    "time", "duty_cycle", "phase", "chamber_pressure", "supply_pressure",
    "piston_position", "piston_velocity", "ref_motor_speed", "ref_piston_position",
    "ref_piston_velocity", "motor_speed", "ring_speed", "vehicle_acceleration",
    "brake_torque", "output_torque", "clutch_work", "brake_work", "motor_work",
    "road_load_work", "kinetic_energy", "clutch_locked", "brake_locked",
)

#: The signals :func:`charging_kpis` reads.
CHARGING_COLUMNS: Tuple[str, ...] = ("time", "piston_position", "chamber_pressure", "supply_pressure")

#: Grid step of the jerk KPIs [s] (MODEL.md 12.3).
JERK_STEP = 1.0e-4
#: Order and cut-off frequency [Hz] of the causal Butterworth low-pass of the primary jerk KPI.
JERK_FILTER_ORDER = 2
JERK_FILTER_CUTOFF_HZ = 10.0

_LOCKED = 0.5              # a flag column value >= 0.5 means LOCKED
_CONTACT_MARGIN = 5.0e-6   # m; 12.6: approach velocity taken at x_c >= h_p - 5 um
_LIFTOFF = 1.0e-6          # m; section 11: piston lift-off at x_c > 1 um
_WITH_LOCK_WINDOW = 0.1    # s; 12.3 (iii): filtered peak up to t_lock + 0.1 s
_PROJECTED = 1.0e-3        # |w_r| at the lock sample below this fraction of the sample before = projected 0


class MissingColumnError(KeyError):
    """A column the KPI computation needs is not in the table.

    ``columns`` holds the missing names.  ``str(error)`` is a readable message naming them.
    """

    def __init__(self, columns: Sequence[str], context: str = ""):
        self.columns = tuple(columns)
        names = ", ".join(repr(c) for c in self.columns)
        plural = "s" if len(self.columns) != 1 else ""
        msg = f"table has no column{plural} {names}"
        if context:
            msg += f" (needed by {context})"
        self.message = msg
        super().__init__(msg)

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return self.message


# --------------------------------------------------------------------------------------------
# table access
# --------------------------------------------------------------------------------------------

def _column_names(table: Any) -> Optional[set]:
    dtype = getattr(table, "dtype", None)
    if dtype is not None and getattr(dtype, "names", None):
        return set(dtype.names)
    if hasattr(table, "keys"):
        return set(table.keys())
    cols = getattr(table, "columns", None)
    if cols is not None:
        return set(cols)
    return None


def _has(table: Any, name: str) -> bool:
    names = _column_names(table)
    if names is not None:
        return name in names
    try:
        table[name]
    except (KeyError, IndexError, ValueError, TypeError):
        return False
    return True


def _require(table: Any, columns: Sequence[str], context: str) -> None:
    missing = [c for c in columns if not _has(table, c)]
    if missing:
        raise MissingColumnError(missing, context)


def _load(table: Any, columns: Sequence[str], context: str) -> Dict[str, np.ndarray]:
    """Check and convert the needed columns to float arrays of the length of ``time``."""
    _require(table, columns, context)
    out: Dict[str, np.ndarray] = {}
    for name in columns:
        arr = np.asarray(table[name], dtype=float)
        if arr.ndim != 1:
            raise ValueError(f"column {name!r} must be 1-D, has shape {arr.shape}")
        out[name] = arr
    n = out["time"].size
    for name, arr in out.items():
        if arr.size != n:
            raise ValueError(f"column {name!r} has {arr.size} samples, 'time' has {n}")
    if n < 2:
        raise ValueError(f"{context}: the table needs at least 2 samples, has {n}")
    if not np.all(np.isfinite(out["time"])) or np.any(np.diff(out["time"]) <= 0.0):
        raise ValueError(f"{context}: 'time' must be finite and strictly increasing")
    return out


def from_prefixed(table: Any, mapping: Mapping[str, Union[str, Sequence[str]]], *,
                  copy: bool = True) -> Dict[str, np.ndarray]:
    """Rename the columns of ``table`` to canonical names.

    ``mapping`` maps a canonical name to the source column name, or to a tuple/list of source
    names whose values are added (e.g. the kinetic energies of the Gearset and the Vehicle).
    ``time`` is copied unchanged when it is not in ``mapping`` and the table has it.  Only the
    mapped columns (and ``time``) are returned, as float arrays.  A missing source column
    raises :class:`MissingColumnError` naming it.

    ``copy=False``: ``table``'s float columns themselves, not copies (one two names read is copied).
    """
    out: Dict[str, np.ndarray] = {}
    given: set[int] = set()

    def column(name: str) -> np.ndarray:
        arr = np.asarray(table[name], dtype=float)
        if copy or id(arr) in given:
            return arr.copy()
        given.add(id(arr))
        return arr

    if "time" not in mapping and _has(table, "time"):
        out["time"] = column("time")
    for canonical, source in mapping.items():
        names = (source,) if isinstance(source, str) else tuple(source)
        if not names:
            raise ValueError(f"mapping for {canonical!r} names no source column")
        _require(table, names, f"from_prefixed for {canonical!r}")
        total = column(names[0])
        for name in names[1:]:
            total = total + np.asarray(table[name], dtype=float)
        out[canonical] = total
    return out


# --------------------------------------------------------------------------------------------
# numeric helpers
# --------------------------------------------------------------------------------------------

def _num(x: Any) -> Optional[float]:
    """Plain finite float, else None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _first_crossing(t: np.ndarray, y: np.ndarray, threshold: float, strict: bool = False) -> Optional[float]:
    """First time y reaches ``threshold`` (>=, or > when strict), linearly interpolated
    between the last sample below and the first sample at/above; None if never."""
    hit = (y > threshold) if strict else (y >= threshold)
    idx = np.flatnonzero(hit)
    if idx.size == 0:
        return None
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    frac = (threshold - y0) / (y1 - y0) if y1 != y0 else 1.0
    frac = min(max(frac, 0.0), 1.0)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _cell_weights(t: np.ndarray) -> np.ndarray:
    """Zero-order-hold cell width of each sample (uniform grid: all equal)."""
    w = np.empty_like(t)
    w[:-1] = np.diff(t)
    w[-1] = w[-2]
    return w


def _rms(values: np.ndarray, mask: np.ndarray, weights: np.ndarray) -> Optional[float]:
    if not np.any(mask):
        return None
    w = weights[mask]
    return _num(math.sqrt(float(np.sum(w * values[mask] ** 2) / np.sum(w))))


def _mean(values: np.ndarray, mask: np.ndarray, weights: np.ndarray) -> Optional[float]:
    if not np.any(mask):
        return None
    w = weights[mask]
    return _num(float(np.sum(w * values[mask]) / np.sum(w)))


def _max_abs(values: np.ndarray, mask: np.ndarray) -> Optional[float]:
    if not np.any(mask):
        return None
    return _num(np.max(np.abs(values[mask])))


def _change_indices(flag: np.ndarray) -> np.ndarray:
    """Indices i (>= 1) of the first sample of a new LOCKED/SLIPPING state."""
    state = flag >= _LOCKED
    return np.flatnonzero(state[1:] != state[:-1]) + 1


def brake_lock_time(table: Any) -> Optional[float]:
    """Brake lock time t_lock [s, absolute time of the table], or None if the brake never locks.

    t_lock is the time of the first sample with ``brake_locked >= 0.5``, refined inside the
    interval [t[i-1], t[i]] before that sample, i, to the zero crossing of ``ring_speed``:

    * if the locked sample holds the projected speed w_r[i] ~ 0 (|w_r[i]| <= 1e-3 |w_r[i-1]|, a hybrid stick/slip
      plant projects the velocities at lock), interpolation would only return t[i]; the slipping trend of
      (t[i-2], w_r[i-2]), (t[i-1], w_r[i-1]) is extrapolated linearly to zero (to before t[i-1] where the two have
      opposite signs: a co-simulated gearset locks on its own view of the speed, an input held over the step);
    * else, if the ring speed changes sign in the interval (w_r[i-1] > 0 > w_r[i], e.g. a
      smooth tanh friction law), by linear interpolation between the two samples;
    * otherwise (no crossing in that interval) t[i].
    The result is clipped to [t[i-1], t[i]].
    """
    cols = _load(table, ("time", "brake_locked", "ring_speed"), "brake_lock_time")
    return _lock_time(cols["time"], cols["brake_locked"], cols["ring_speed"])[0]


def _lock_time(t: np.ndarray, locked: np.ndarray, ring: np.ndarray) -> Tuple[Optional[float], Optional[int]]:
    idx = np.flatnonzero(locked >= _LOCKED)
    if idx.size == 0:
        return None, None
    i = int(idx[0])
    if i == 0:
        return float(t[0]), 0
    t0, t1 = float(t[i - 1]), float(t[i])
    r0, r1 = float(ring[i - 1]), float(ring[i])
    t_lock = t1
    if r0 != 0.0 and abs(r1) <= _PROJECTED * abs(r0):
        # locked sample holds the projected ring speed ~ 0: extrapolate the slipping trend
        if i >= 2:
            slope = (r0 - float(ring[i - 2])) / (t0 - float(t[i - 2]))
            if slope != 0.0 and ((r0 > 0.0) == (slope < 0.0) or r0 * float(ring[i - 2]) < 0.0):
                t_lock = t0 - r0 / slope     # moving toward zero, or crossed before t0 (then clipped to t0)
    elif r0 * r1 < 0.0:
        t_lock = t0 + r0 / (r0 - r1) * (t1 - t0)
    t_lock = min(max(t_lock, t0), t1)
    return t_lock, i


def _jerk_grid(t: np.ndarray, a: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """The acceleration on a uniform JERK_STEP grid from t[0] (resampled only if needed)."""
    steps = np.diff(t)
    if np.all(np.abs(steps - JERK_STEP) <= 1e-6 * JERK_STEP):
        return t, a
    n = int(math.floor((t[-1] - t[0]) / JERK_STEP + 1e-6)) + 1
    tg = t[0] + JERK_STEP * np.arange(n)
    return tg, np.interp(tg, t, a)


def butter_lowpass(order: int, cutoff_hz: float, fs_hz: float) -> Tuple[np.ndarray, np.ndarray]:
    """(b, a) of the digital Butterworth low-pass of ``order`` with its -3 dB point at
    ``cutoff_hz`` [Hz] for the sampling rate ``fs_hz`` [Hz]: ``scipy.signal.butter(order,
    cutoff_hz, fs=fs_hz)``, computed as SciPy computes it (the analog prototype's poles, the
    pre-warped cut-off, the bilinear transform, the polynomials by ``numpy.poly``) without
    importing scipy.signal (1.9 s of the command's start; tests/wetclutch/test_jerk_filter.py checks it
    against SciPy)."""
    m = np.arange(-order + 1, order, 2)
    poles = -np.exp(1j * np.pi * m / (2 * order))          # analog prototype, cut-off 1 rad/s
    fs = 2.0                                                 # SciPy's normalised design rate
    warped = 2.0 * fs * math.tan(math.pi * (2.0 * cutoff_hz / fs_hz) / fs)
    poles = warped * poles
    gain = warped ** order
    fs2 = 2.0 * fs
    z_poles = (fs2 + poles) / (fs2 - poles)
    z_gain = gain * np.real(1.0 / np.prod(fs2 - poles))
    return z_gain * np.poly(-np.ones(order)), np.real(np.poly(z_poles))


def lfilter(b: Sequence[float], a: Sequence[float], x: Sequence[float]) -> np.ndarray:
    """``scipy.signal.lfilter(b, a, x)`` for a 1-D ``x`` from rest: the direct form II
    transposed, in the same order of operations (``a[0]`` normalised to 1)."""
    a0 = float(a[0])
    b = [float(v) / a0 for v in b]
    a = [float(v) / a0 for v in a]
    n = max(len(a), len(b))
    b += [0.0] * (n - len(b))
    a += [0.0] * (n - len(a))
    z = [0.0] * n
    b0, bs, as_ = b[0], b[1:], a[1:]
    if n == 3 and _JERK is not None:    # the jerk filter's 2nd order in C (wetclutch.native): the same operations
        out = np.empty(len(x))
        _JERK.lfilter2(b0, *bs, *as_, np.ascontiguousarray(x, dtype=float), out)
        return out
    xs = np.asarray(x, dtype=float).tolist()
    if n == 3:                       # the jerk filter's 2nd order, unrolled: the same operations
        return np.array(_lfilter2(b0, bs, as_, xs), dtype=float)
    out = np.empty(len(x))
    for i, xi in enumerate(xs):
        yi = z[0] + b0 * xi
        for k in range(n - 1):
            z[k] = z[k + 1] + xi * bs[k] - yi * as_[k]
        out[i] = yi
    return out


#: :func:`lfilter`'s 2nd-order loop in C (:mod:`wetclutch.native`), None where it is not built
_JERK = jerk_loop()


def _lfilter2(b0: float, bs: list[float], as_: list[float], xs: list[float]) -> list[float]:
    """:func:`lfilter`'s loop for three coefficients, in its order of operations (``z[2]`` stays 0.0)."""
    b1, b2 = bs
    a1, a2 = as_
    z0 = z1 = z2 = 0.0
    out = []
    for xi in xs:
        yi = z0 + b0 * xi
        z0 = z1 + xi * b1 - yi * a1
        z1 = z2 + xi * b2 - yi * a2
        out.append(yi)
    return out


def _filtered_jerk(a: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """MODEL.md 12.3 (ii), exactly: causal 2nd-order Butterworth at 10 Hz, fs = 1e4, started
    at rest on a[0], then the central-difference derivative."""
    b, a_ = butter_lowpass(JERK_FILTER_ORDER, JERK_FILTER_CUTOFF_HZ, 1.0 / JERK_STEP)
    a_f = lfilter(b, a_, a - a[0]) + a[0]
    return a_f, np.gradient(a_f, JERK_STEP)


def jerk_traces(time: Sequence[float], vehicle_acceleration: Sequence[float]) -> Dict[str, np.ndarray]:
    """The jerk signals of MODEL.md 12.3 on the 1e-4 s grid (for plots).

    Returns ``time``, ``acceleration`` (resampled if the input grid is not 1e-4 s),
    ``jerk_raw`` (numpy.gradient of the acceleration), ``acceleration_filtered`` and
    ``jerk_filtered`` (the 10 Hz Butterworth definition of 12.3 (ii)).
    """
    t = np.asarray(time, dtype=float)
    a = np.asarray(vehicle_acceleration, dtype=float)
    if t.ndim != 1 or t.shape != a.shape or t.size < 2:
        raise ValueError("time and vehicle_acceleration must be 1-D of equal length >= 2")
    tg, ag = _jerk_grid(t, a)
    a_f, j_f = _filtered_jerk(ag)
    return {"time": tg, "acceleration": ag, "jerk_raw": np.gradient(ag, JERK_STEP),
            "acceleration_filtered": a_f, "jerk_filtered": j_f}


# --------------------------------------------------------------------------------------------
# downshift KPIs (MODEL.md section 12)
# --------------------------------------------------------------------------------------------

def evaluation_window_end(t_lock: Optional[float], after_lock: Optional[float],
                          sample_period: float) -> float:
    """End [s] of the KPI evaluation window: the controller sample at or after the lock,
    ceil(t_lock / T_s) T_s, plus ``after_lock`` [s] (MODEL.md 6: "end of the simulation:
    brake lock + 0.15 s", measured from the sample that sees the lock); infinite (the whole
    run) without a lock or without ``after_lock``."""
    if t_lock is None or after_lock is None:
        return math.inf
    return math.ceil(t_lock / sample_period - 1e-6) * sample_period + after_lock


def downshift_kpis(table: Any, free_travel: float = 4.0e-3, after_lock: Optional[float] = None,
                   sample_period: float = 1.0e-3) -> Dict[str, Any]:
    """All KPIs of MODEL.md section 12 for a 2->1 downshift run, in SI units.

    ``free_travel`` is h_p [m] (piston position at brake contact).  See ``docs/kpis.md`` for
    every key.  If the brake never locks, the quantities defined "up to t_lock" / "before lock"
    are evaluated over the whole run (flagged by ``shift_completed = False`` and
    ``evaluation_end_s``) and the quantities *at* lock are None.

    ``after_lock`` [s] (the controller's ``end_after_lock``) and ``sample_period`` [s] (its
    T_s) bound the evaluation window: the samples after :func:`evaluation_window_end` are left
    out, so a run that goes on to its stop time holding the new gear gives the KPIs of one
    that ends there (``run_end_s`` is still the last sample of the run). None: the whole run.
    """
    c = _load(table, DOWNSHIFT_COLUMNS, "downshift_kpis")
    t_end = float(c["time"][-1])
    t_lock, _ = _lock_time(c["time"], c["brake_locked"], c["ring_speed"])
    t_window = evaluation_window_end(t_lock, after_lock, sample_period)
    if t_window < t_end:      # the samples up to the window's end: a first part (time increases)
        kept = int(np.count_nonzero(c["time"] <= t_window + 1e-9 * sample_period))
        c = {name: values[:kept] for name, values in c.items()}
    t = c["time"]
    t_cmd = float(t[0])
    n = t.size
    w = _cell_weights(t)

    def rel(x: Optional[float]) -> Optional[float]:
        return None if x is None else _num(x - t_cmd)

    # ---- 12.1 phases and lock --------------------------------------------------------------
    phase = np.rint(c["phase"])
    phase_start: Dict[str, Optional[float]] = {}
    for code, letter in PHASES.items():
        hit = np.flatnonzero(phase == code)
        phase_start[letter] = float(t[hit[0]]) if hit.size else None
    t_lock, i_lock = _lock_time(t, c["brake_locked"], c["ring_speed"])
    locked = t_lock is not None
    t_h = t_lock if locked else t_end                     # evaluation horizon
    before = (t < t_lock) if locked else np.ones(n, bool)  # "before lock"
    up_to = (t <= t_lock) if locked else np.ones(n, bool)  # "[0, t_lock]"
    in_phase = {letter: (phase == code) for code, letter in PHASES.items()}

    # ---- 12.2 friction work up to t_lock ------------------------------------------------------
    w_cl = _num(np.interp(t_h, t, c["clutch_work"]) - c["clutch_work"][0])
    w_br = _num(np.interp(t_h, t, c["brake_work"]) - c["brake_work"][0])
    w_sum = None if (w_cl is None or w_br is None) else _num(w_cl + w_br)

    # ---- 12.3 jerk -----------------------------------------------------------------------------
    acc = c["vehicle_acceleration"]
    tg, ag = _jerk_grid(t, acc)
    tol = 1e-6 * JERK_STEP
    j_raw = np.gradient(ag, JERK_STEP)
    keep = np.ones(tg.size, bool)
    for flag in (c["clutch_locked"], c["brake_locked"]):
        for i in _change_indices(flag):
            lo, hi = t[i - 1], t[min(i + 1, n - 1)]    # the change sample +- 1 sample
            keep &= ~((tg >= lo - tol) & (tg <= hi + tol))
    g_before = (tg < t_lock) if locked else np.ones(tg.size, bool)
    peak_raw = _max_abs(j_raw, g_before & keep)
    _, j_f = _filtered_jerk(ag)
    peak_f = _max_abs(j_f, g_before)
    peak_f_lock = _max_abs(j_f, tg <= t_lock + _WITH_LOCK_WINDOW + tol) if locked else None
    if locked and i_lock >= 1:
        accel_step = _num(acc[i_lock] - acc[i_lock - 1])
        brake_before = _num(c["brake_torque"][i_lock - 1])
    else:
        accel_step = None
        brake_before = None
    brake_after = _num(c["brake_torque"][i_lock]) if locked else None

    # ---- 12.4 torque hole ------------------------------------------------------------------------
    t_out = c["output_torque"]
    mask_b = in_phase["b"]
    hole = _num(t_out[0] - np.min(t_out[mask_b])) if np.any(mask_b) else None
    min_out = _num(np.min(t_out[up_to]))

    # ---- 12.5 tracking errors ------------------------------------------------------------------
    e_w = c["ref_motor_speed"] - c["motor_speed"]
    rms_a = _rms(e_w, in_phase["a"] & before, w)
    rms_bx = _rms(c["ref_piston_position"] - c["piston_position"], mask_b & before, w)
    rms_bv = _rms(c["ref_piston_velocity"] - c["piston_velocity"], mask_b & before, w)
    t_c0 = phase_start["c"]
    if t_c0 is None:
        rms_c = None
    else:
        if locked:
            end_c = t_lock
        elif phase_start["d"] is not None:
            end_c = phase_start["d"]
        else:
            end_c = math.inf
        mask_c = (t >= t_c0) & ((t < end_c) if math.isfinite(end_c) else True)
        rms_c = _rms(e_w, np.asarray(mask_c, bool), w)

    # ---- 12.6 piston velocity at contact ---------------------------------------------------
    x, v = c["piston_position"], c["piston_velocity"]
    t_contact = _first_crossing(t, x, free_travel - _CONTACT_MARGIN)
    v_contact = _num(np.interp(t_contact, t, v)) if t_contact is not None else None
    peak_v_b = _max_abs(v, mask_b & before)

    # ---- 12.7 sanity checks ----------------------------------------------------------------------
    def delta(name: str) -> float:
        return float(c[name][-1] - c[name][0])

    e_kin0 = float(c["kinetic_energy"][0])
    residual = _num(abs(delta("kinetic_energy") - (delta("motor_work") - delta("road_load_work")
                                                 - delta("clutch_work") - delta("brake_work"))))
    residual_rel = _num(residual / abs(e_kin0)) if (residual is not None and e_kin0 != 0.0) else None
    duty = c["duty_cycle"]
    mean_duty = {letter: _mean(duty, in_phase[letter], w) for letter in PHASES.values()}
    p_c_lock = _num(np.interp(t_lock, t, c["chamber_pressure"])) if locked else None

    cl_end = c["clutch_locked"][-1] >= _LOCKED
    br_end = c["brake_locked"][-1] >= _LOCKED
    final_gear = 1 if (br_end and not cl_end) else 2 if (cl_end and not br_end) else 0
    tie_up = bool(np.any((c["clutch_locked"] >= _LOCKED) & (c["brake_locked"] >= _LOCKED)))

    return {
        "shift_duration_s": rel(t_lock),
        "shift_completed": bool(locked and final_gear == 1),
        "final_gear": int(final_gear),
        "evaluation_end_s": rel(t_h),
        "run_end_s": rel(t_end),
        "window_end_s": rel(float(t[-1])),
        "phase_start_s": {k: rel(v_) for k, v_ in phase_start.items()},
        "clutch_friction_work_J": w_cl,
        "brake_friction_work_J": w_br,
        "friction_work_J": w_sum,
        "peak_jerk_raw_m_s3": peak_raw,
        "peak_jerk_filtered_m_s3": peak_f,
        "peak_jerk_with_lock_m_s3": peak_f_lock,
        "accel_step_at_lock_m_s2": accel_step,
        "torque_hole_depth_Nm": hole,
        "min_output_torque_Nm": min_out,
        "rms_error_a_rad_s": rms_a,
        "rms_error_b_position_m": rms_bx,
        "rms_error_b_velocity_m_s": rms_bv,
        "rms_error_c_rad_s": rms_c,
        "piston_contact_time_s": rel(t_contact),
        "piston_velocity_at_contact_m_s": v_contact,
        "peak_piston_velocity_b_m_s": peak_v_b,
        "energy_residual_J": residual,
        "energy_residual_relative": residual_rel,
        "initial_kinetic_energy_J": _num(e_kin0),
        "min_supply_pressure_Pa": _num(np.min(c["supply_pressure"])),
        "mean_duty_per_phase": mean_duty,
        "brake_torque_before_lock_Nm": brake_before,
        "brake_torque_after_lock_Nm": brake_after,
        "chamber_pressure_at_lock_Pa": p_c_lock,
        "tie_up": tie_up,
    }


# --------------------------------------------------------------------------------------------
# charging step test (MODEL.md section 11)
# --------------------------------------------------------------------------------------------

def charging_kpis(table: Any, free_travel: float = 4.0e-3, steady_pressure: float = 2.0e6) -> Dict[str, Any]:
    """Calibration metrics of the full-duty step test (MODEL.md section 11), in SI units.

    Needs only ``time``, ``piston_position``, ``chamber_pressure`` and ``supply_pressure``.
    Crossing times are linearly interpolated between samples and measured from the first
    sample (the duty step); a crossing never reached is None.
    """
    c = _load(table, CHARGING_COLUMNS, "charging_kpis")
    t, x, p_c, p_s = c["time"], c["piston_position"], c["chamber_pressure"], c["supply_pressure"]
    t0 = float(t[0])

    def rel(v: Optional[float]) -> Optional[float]:
        return None if v is None else _num(v - t0)

    t_lift = _first_crossing(t, x, _LIFTOFF, strict=True)
    t_c = _first_crossing(t, x, free_travel)
    t_d = _first_crossing(t, p_c, 0.98 * steady_pressure)
    free_dur = _num(t_c - t_lift) if (t_c is not None and t_lift is not None) else None
    mean_p_free = None
    if t_c is not None and t_lift is not None:
        m = (t >= t_lift) & (t <= t_c)
        mean_p_free = _mean(p_c, m, _cell_weights(t))
    return {
        "liftoff_time_s": rel(t_lift),
        "piston_travel_time_s": rel(t_c),
        "free_travel_duration_s": free_dur,
        "pressure_rise_time_s": rel(t_d),
        "stable_pressure_Pa": _num(p_c[-1]),
        "min_supply_pressure_Pa": _num(np.min(p_s)),
        "mean_pressure_free_travel_Pa": mean_p_free,
    }
