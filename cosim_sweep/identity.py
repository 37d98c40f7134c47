"""The stable id of a run: a hash of its parameters and of the sweep's run settings, so that a
sweep started again knows which runs are in its table already."""
from __future__ import annotations

import hashlib
import json
from typing import Any, Mapping

import numpy as np

__all__ = ["canonical", "run_id"]


def canonical(value: Any) -> Any:
    """``value`` with numpy scalars made Python numbers and dict keys sorted (for JSON and hashing)."""
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    return value


def run_id(parameters: Mapping, settings: Mapping | None = None) -> str:
    """The stable id of a run: SHA-256 (16 hex digits) of its parameters and the run settings."""
    text = json.dumps({"parameters": canonical(dict(parameters)), "settings": canonical(dict(settings or {}))},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]
