"""KPI functions of a sweep: the built-in one, the entry-point group, and flattening what a KPI
function returns into the columns of the results table.

A KPI function receives the run's table, a ``dict`` of numpy arrays (``"time"`` [s] and the
master's column names ``"Component.variable"``, in the variables' units), and returns a dict
(nested dicts are flattened with ``.``). Which functions a sweep file may name: cosim.plugins."""
from __future__ import annotations

import json
import math
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from cosim.plugins import load_plugin
from .identity import canonical

__all__ = ["KPI_GROUP", "KPI_BUILTINS", "final_values", "flatten", "load_kpi"]

KPI_GROUP = "cosim.kpis"             # the entry-point group of KPI functions


def final_values(table: Mapping[str, np.ndarray]) -> dict:
    """A generic KPI function: the last, minimum and maximum value of every column (``end_time``:
    the last time [s])."""
    out = {}
    for name, values in table.items():
        if name == "time":
            out["end_time"] = float(values[-1])
            continue
        a = np.asarray(values, dtype=float)
        out[name] = {"final": float(a[-1]), "min": float(np.min(a)), "max": float(np.max(a))}
    return out


#: the built-in KPI functions (a sweep file's kpi: these, a cosim.kpis entry point or PATH.py:FUNCTION)
KPI_BUILTINS: Mapping[str, Callable] = MappingProxyType({"final_values": final_values,
                                                         "cosim_sweep:final_values": final_values})


def load_kpi(spec: str, source: str | None = None) -> Callable:
    """The KPI function named ``spec`` (a checked, canonical name: :meth:`Sweep.from_dict` made an
    explicit file absolute). Raises ``cosim.plugins.PluginError`` for a name of another form."""
    return load_plugin(spec, KPI_GROUP, builtins=KPI_BUILTINS, source=source, key="kpi")


def flatten(d: Mapping, prefix: str = "") -> dict:
    """Nested dicts -> ``a.b`` keys; numpy scalars -> Python; non-finite floats -> None; lists -> JSON."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
            continue
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        elif isinstance(v, (list, tuple, np.ndarray)):
            v = json.dumps(canonical(list(np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)))
        elif v is not None and not isinstance(v, (bool, int, float, str)):
            v = str(v)
        out[key] = v
    return out
