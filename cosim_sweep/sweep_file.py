"""Reading and writing a sweep file (TOML, docs/sweeps.md)."""
from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Mapping

from .errors import SweepError
from .model import Sweep

__all__ = ["read_sweep", "write_sweep"]


def read_sweep(path: str | os.PathLike) -> Sweep:
    """Read a sweep file (TOML); paths in it are relative to its folder. Errors: one line
    starting with the file."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SweepError(f"no sweep file {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: {e}") from None
    try:
        return Sweep.from_dict(data, base_dir=path.resolve().parent, source=str(path.resolve()))
    except SweepError as e:
        raise SweepError(f"{path}: {e}") from None


def toml_value(v) -> str:
    """``v`` (bool, number, string, list, table) as a TOML value; None entries of a table are left out."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items() if x is not None) + " }"
    raise SweepError(f"cannot write {v!r} to TOML")


def write_sweep(sweep: Sweep, path: str | os.PathLike) -> Path:
    """Write a sweep as a sweep file (the system path absolute; read it back with :func:`read_sweep`)."""
    lines = [f"name = {toml_value(sweep.name)}", f"system = {toml_value(sweep.system)}"]
    if sweep.kpi:
        lines.append(f"kpi = {toml_value(sweep.kpi)}")
    if sweep.record:
        lines.append("record = [\n" + "".join(f"  {toml_value(r)},\n" for r in sweep.record) + "]")
    if sweep.save_timeseries:
        lines.append("save_timeseries = true")
    if sweep.output:
        lines.append(f"output = {toml_value(sweep.output)}")
    lines += ["", "[run]"] + [f"{k} = {toml_value(v)}" for k, v in sweep.run.items() if v is not None]
    lines += ["", "[parameters]"] + [f"{json.dumps(k)} = {toml_value(v)}" for k, v in sweep.parameters.items()]
    lines += ["", "[design]", f"kind = {toml_value(sweep.design)}"]
    if sweep.samples:
        lines.append(f"samples = {sweep.samples}")
    if sweep.seed is not None:
        lines.append(f"seed = {int(sweep.seed)}")
    lines.append(f"centre = {toml_value(sweep.centre)}")
    lines += ["", "[factors]"]
    for f in sweep.factors:
        d = {"values": f.values, "distribution": f.distribution, "low": f.low, "high": f.high, "mean": f.mean,
             "std": f.std, "relative": f.relative or None}
        lines.append(f"{json.dumps(f.name)} = {toml_value(d)}")
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path
