"""The sweep: its factors, its design, its runs (the model of a sweep file, docs/sweeps.md)."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from cosim.plugins import PluginError, check_plugin
from .designs import DESIGNS, count_points, design_points
from .errors import SweepError
from .identity import run_id
from .kpis import KPI_BUILTINS, KPI_GROUP

__all__ = ["SweepError", "Factor", "Sweep", "DISTRIBUTIONS", "RUN_OPTIONS"]

DISTRIBUTIONS = ("uniform", "normal")
#: the [run] keys, options of cosim.run; one not given is the system's (cosim.run_settings)
RUN_OPTIONS = ("step_size", "start_time", "stop_time", "algorithm", "order", "extrapolation", "feedthrough",
               "feedthrough_tolerance", "feedthrough_sweeps", "record_every", "initialization", "init_max_iterations",
               "init_tolerance", "check_finite", "tolerance", "estimate_error")
FILE_KEYS = ("name", "system", "kpi", "record", "run", "parameters", "factors", "design", "output", "save_timeseries")
FACTOR_KEYS = ("values", "distribution", "low", "high", "mean", "std", "relative")
DESIGN_KEYS = ("kind", "samples", "seed", "centre")


@dataclass
class Factor:
    """A varied parameter: grid ``values`` or a ``distribution`` (uniform ``low``/``high``,
    normal ``mean``/``std``), in the parameter's unit. ``relative``: the values are deviations
    (dimensionless), the parameter is ``nominal * (1 + value)`` (nominal: the sweep's base
    parameters, else the system's parameter binding, else the FMU's start value)."""

    name: str
    values: list | None = None
    distribution: str | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    relative: bool = False

    @classmethod
    def from_dict(cls, name: str, d: Any) -> "Factor":
        if isinstance(d, list):
            d = {"values": d}
        if not isinstance(d, dict):
            raise SweepError(f"factor {name!r}: give a table ({{values = [...]}} or {{distribution = ...}})")
        unknown = set(d) - set(FACTOR_KEYS)
        if unknown:
            raise SweepError(f"factor {name!r}: unknown keys {sorted(unknown)}")
        if "." not in name:
            raise SweepError(f"factor {name!r}: name a component variable, COMPONENT.VARIABLE")
        f = cls(name, values=list(d["values"]) if "values" in d else None, distribution=d.get("distribution"),
                low=d.get("low"), high=d.get("high"), mean=d.get("mean"), std=d.get("std"),
                relative=bool(d.get("relative", False)))
        if (f.values is None) == (f.distribution is None):
            raise SweepError(f"factor {name!r}: give either values or a distribution")
        if f.values is not None and not f.values:
            raise SweepError(f"factor {name!r}: values is empty")
        if f.distribution is not None:
            if f.distribution not in DISTRIBUTIONS:
                raise SweepError(f"factor {name!r}: distribution must be one of {DISTRIBUTIONS}")
            need = ("low", "high") if f.distribution == "uniform" else ("mean", "std")
            missing = [k for k in need if getattr(f, k) is None]
            if missing:
                raise SweepError(f"factor {name!r}: a {f.distribution} distribution needs {', '.join(need)}")
        return f

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """``n`` values: from the distribution, or drawn from ``values``."""
        if self.values is not None:
            return [self.values[i] for i in rng.integers(0, len(self.values), n)]
        if self.distribution == "uniform":
            return [float(x) for x in rng.uniform(self.low, self.high, n)]
        return [float(x) for x in rng.normal(self.mean, self.std, n)]

    def levels(self) -> list:
        """The ``values`` (a design that needs levels refuses a distribution)."""
        if self.values is None:
            raise SweepError(f"factor {self.name!r}: this design needs values, not a distribution")
        return list(self.values)


@dataclass
class Sweep:
    """A parsed sweep (docs/sweeps.md for the file)."""

    system: str                                  # path of the system (.ssp, folder, .ssd), absolute
    kpi: str | None = None                       # built-in, entry point, "PATH.py:FUNCTION" (absolute)
    name: str = "sweep"
    record: list[str] | None = None
    run: dict = field(default_factory=dict)      # cosim.run options
    parameters: dict = field(default_factory=dict)
    factors: list[Factor] = field(default_factory=list)
    design: str = "grid"
    samples: int = 0
    seed: int | None = None
    centre: bool = False
    output: str | None = None
    save_timeseries: bool = False
    source: str | None = None                    # the sweep file

    @classmethod
    def from_dict(cls, d: Mapping, base_dir: str | os.PathLike = ".", source: str | None = None) -> "Sweep":
        """The sweep of a parsed file; relative paths are relative to ``base_dir``."""
        d = dict(d)
        unknown = set(d) - set(FILE_KEYS)
        if unknown:
            raise SweepError(f"unknown keys {sorted(unknown)} (known: {sorted(FILE_KEYS)})")
        if "system" not in d:
            raise SweepError("no system: give system = \"PATH\" (.ssp, folder or .ssd)")
        base = Path(base_dir)
        system = Path(d["system"])
        if not system.is_absolute():
            system = base / system
        run = dict(d.get("run", {}))
        bad = set(run) - set(RUN_OPTIONS)
        if bad:
            raise SweepError(f"[run]: unknown options {sorted(bad)} (known: {', '.join(RUN_OPTIONS)})")
        design = d.get("design", {})
        if isinstance(design, str):
            design = {"kind": design}
        bad = set(design) - set(DESIGN_KEYS)
        if bad:
            raise SweepError(f"[design]: unknown keys {sorted(bad)}")
        kind = design.get("kind", "grid")
        if kind not in DESIGNS:
            raise SweepError(f"[design] kind must be one of {tuple(DESIGNS)}, got {kind!r}")
        factors = [Factor.from_dict(k, v) for k, v in dict(d.get("factors", {})).items()]
        parameters = dict(d.get("parameters", {}))
        for k in parameters:
            if "." not in k:
                raise SweepError(f"[parameters] {k!r}: name a component variable, COMPONENT.VARIABLE")
        samples = design.get("samples", 0)
        if isinstance(samples, bool) or not (isinstance(samples, int) or isinstance(samples, float)
                                             and samples.is_integer()) or samples < 0:
            raise SweepError(f"[design] samples = {samples!r} must be a whole number >= 0")
        count_points(kind, factors, int(samples), bool(design.get("centre", False)))
        output = d.get("output")
        if output is not None and not Path(output).is_absolute():
            output = str(base / output)
        s = cls(system=str(system.resolve()), kpi=d.get("kpi"), name=str(d.get("name", Path(source or "sweep").stem)),
                record=list(d["record"]) if d.get("record") else None, run=run, parameters=parameters,
                factors=factors, design=kind, samples=int(design.get("samples", 0)), seed=design.get("seed"),
                centre=bool(design.get("centre", False)), output=output,
                save_timeseries=bool(d.get("save_timeseries", False)), source=source)
        if s.design == "random" and s.samples < 1:
            raise SweepError("[design] kind = \"random\" needs samples >= 1")
        if s.kpi is not None:
            try:
                s.kpi = check_plugin(s.kpi, KPI_GROUP, builtins=KPI_BUILTINS, base_dir=base, key="kpi")
            except PluginError as e:
                raise SweepError(str(e)) from None
        return s

    # ---- the runs
    def settings(self) -> dict:
        """What besides the parameters makes a run: part of its id."""
        return {"system": self.system, "run": self.run, "record": self.record, "kpi": self.kpi}

    def nominal(self, name: str, system=None) -> float:
        """The nominal value of a parameter (base parameters, system binding, FMU start value), in
        its unit; ``system``: the system read already (else it is read)."""
        if name in self.parameters:
            return float(self.parameters[name])
        from cosim.fmi.slave import describe_fmu
        from cosim.ssp.ssp_read import read_ssp
        system = system if system is not None else read_ssp(self.system)
        comp_name, _, var = name.partition(".")
        if not system.has_component(comp_name):
            raise SweepError(f"factor {name!r}: no component {comp_name!r} in the system")
        comp = system.component(comp_name)
        if var in comp.parameters:
            return float(comp.parameters[var].value)
        v = describe_fmu(comp.path).variables.get(var)
        if v is None:
            raise SweepError(f"factor {name!r}: component {comp_name!r} has no variable {var!r}")
        if v.start is None:
            raise SweepError(f"factor {name!r}: relative, but {name} has no start value; give it in [parameters]")
        return float(v.start)

    def points(self) -> list[dict]:
        """The factor values of each run, in order: a list of ``{factor: value}`` (absolute values;
        None: the system's own value, for a factor at base that has no nominal of the sweep)."""
        pts = design_points(self.design, self.factors, self.samples, self.seed, self.centre)
        system = None
        if any(f.relative for f in self.factors):
            from cosim.ssp.ssp_read import read_ssp
            system = read_ssp(self.system)
        nominal = {f.name: self.nominal(f.name, system) for f in self.factors if f.relative}
        out = []
        for p in pts:
            values = {}
            for f in self.factors:
                if f.name in p:
                    v = p[f.name]
                    values[f.name] = nominal[f.name] * (1.0 + float(v)) if f.relative else v
                elif f.relative or f.name in self.parameters:
                    values[f.name] = nominal[f.name] if f.relative else self.parameters[f.name]
                else:
                    values[f.name] = None      # the system's own value (one-at-a-time centre)
            out.append(values)
        return out

    def tasks(self, output_dir: str | os.PathLike | None = None) -> list[dict]:
        """One task per distinct run (duplicates of a point are dropped), each with its ``run_id``."""
        tasks, seen = [], set()
        settings = self.settings()
        for i, point in enumerate(self.points()):
            params = dict(self.parameters)
            params.update({k: v for k, v in point.items() if v is not None})
            rid = run_id(params, settings)
            if rid in seen:
                continue
            seen.add(rid)
            ts_dir = str(Path(output_dir) / "timeseries" / rid) if (self.save_timeseries and output_dir) else None
            tasks.append({"run_id": rid, "index": i, "system": self.system, "parameters": params,
                          "factors": point, "record": self.record, "kpi": self.kpi, "run": dict(self.run),
                          "output_dir": ts_dir})
        return tasks
