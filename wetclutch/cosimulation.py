"""The charging and downshift scenarios co-simulated: the SSP systems of ``systems/`` run by
the ``cosim`` master on the component FMUs, with the same KPI code as the monolithic run.

The FMUs are (re)built into ``build/fmus/`` when one is missing or when the sources they are
made of (``blocks/``, ``fmu/``) changed since they were built (a digest in
``build/fmus/.sources.sha256``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

import cosim
from blocks import ParameterError
from cosim.api import check_options
from fmu.build import all_names, ensure_built

from . import kpis, signals, systems
from . import overrides as override_model

#: the default configuration of the co-simulated downshift: what the system files carry
#: (:data:`wetclutch.systems.RUN_SETTINGS`, their base step; docs/accuracy.md says why)
DEFAULT_STEP = systems.BASE_STEP
DEFAULT_ALGORITHM = systems.RUN_SETTINGS["algorithm"]
DEFAULT_EXTRAPOLATION = systems.RUN_SETTINGS["extrapolation"]
#: [s] the end of the charging step test
CHARGING_STOP = 0.4


@dataclass
class CosimRun:
    """A co-simulated scenario: the master's result, the canonical table and the KPIs."""

    name: str
    result: "cosim.RunResult"
    table: dict[str, np.ndarray]
    kpis: dict
    parameters: dict[str, float]
    config: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------- the FMUs
def ensure_fmus(fmu_dir: str | Path = systems.FMU_DIR, log: Callable[[str], None] | None = None,
                fmi3: bool = False, standalone: bool = False) -> dict[str, Path]:
    """Build the FMUs the systems use into ``fmu_dir`` if one is missing or the sources changed
    (:func:`fmu.build.ensure_built`, under each folder's lock): our five and the vendor C vehicle
    as Co-Simulation FMUs, and the Model Exchange builds of ours (Gearset, Motor, Vehicle) into
    ``fmu_dir/me``; with ``fmi3``, also the five as FMI 3.0 FMUs into ``fmu_dir/fmi3``
    (:func:`fmu.fmi3.build.ensure_built_fmi3`). A folder of standalone FMUs (``build_fmu.py
    --standalone``, :func:`fmu.standalone.build.is_standalone_folder`) is kept standalone, in the
    same layout (:func:`fmu.standalone.build.ensure_built_standalone`), and so is any folder with
    ``standalone``. Returns the FMI 2.0 Co-Simulation ones {name: path}."""
    from fmu.standalone.build import ensure_built_standalone, is_standalone_folder
    if standalone or is_standalone_folder(fmu_dir):   # build_fmu.py --standalone's: kept standalone (issue 26)
        return ensure_built_standalone(fmu_dir, log, fmi3=fmi3)
    paths = ensure_built(fmu_dir, log)
    ensure_built(Path(fmu_dir) / systems.ME_SUBDIR, log, interface="me")
    if fmi3:
        from fmu.fmi3.build import ensure_built_fmi3
        if log is not None:
            log(f"FMI 3.0 FMUs: {Path(fmu_dir) / systems.FMI3_SUBDIR}")
        ensure_built_fmi3(Path(fmu_dir) / systems.FMI3_SUBDIR)
    return paths


def build_missing_fmu(path: str | Path, log: Callable[[str], None] | None = None) -> bool:
    """The ``cosim.fmu_builders`` entry point (:mod:`cosim.fmu_builders`): when ``path`` is one of
    our FMUs in ``build/fmus/`` of the checkout or in :data:`wetclutch.systems.FMU_DIR` (or their
    ``me/`` and ``fmi3/`` folders), build that folder's FMUs (:func:`ensure_fmus`) and return True;
    any other path: False."""
    path = Path(path).absolute()
    ours = set(all_names())         # fmu.build's: the component FMUs and the vendor C FMUs
    if path.suffix != ".fmu" or path.stem not in ours:
        return False
    bases = (systems.CHECKOUT_FMU_DIR.absolute(), systems.FMU_DIR.absolute())
    for base in dict.fromkeys((*bases, *map(systems.standalone_dir, bases))):
        standalone = base.name == systems.STANDALONE_DIRNAME
        for sub in ("", systems.ME_SUBDIR, systems.FMI3_SUBDIR):
            if path.parent.resolve() == (base / sub).resolve():
                if log is not None:
                    log(f"{path} is missing: building the FMUs into {base} (wetclutch, as `wetclutch downshift` "
                        f"does; `python build_fmu.py{' --standalone' if standalone else ''}` builds them by hand)")
                ensure_fmus(base, log, fmi3=sub == systems.FMI3_SUBDIR, standalone=standalone)
                return path.is_file()
    return False


def load_system(name: str, fmu_dir: str | Path | None = None) -> "cosim.SystemStructure":
    """Read ``systems/<name>``; with ``fmu_dir``, our components' sources point there instead."""
    path = systems.SYSTEMS_DIR / name
    if not (path / "SystemStructure.ssd").is_file():
        raise FileNotFoundError(f"no system '{name}': {path / 'SystemStructure.ssd'} does not exist "
                                f"(the systems are {', '.join(systems.NAMES)})")
    system = cosim.read_ssp(path)
    if fmu_dir is not None:
        default = systems.CHECKOUT_FMU_DIR.resolve()
        for comp in system.components:
            source = (path / comp.source).resolve()
            inside = default == source.parent or default in source.parents
            candidate = Path(fmu_dir) / (source.relative_to(default) if inside else source.name)
            if candidate.is_file():
                comp.source = str(candidate.resolve())
    return system


# ---------------------------------------------------------------------------- parameters
def component_parameters(system: "cosim.SystemStructure", overrides: Mapping[str, float]) -> dict[str, float]:
    """The co-simulation's override names (:attr:`wetclutch.overrides.Overrides.cosim`) as the
    master parameters of ``system``'s FMUs: ``COMPONENT.NAME`` for one component, a nominal key for
    every component whose FMU has a parameter of that name; ParameterError (one line) for a
    component or variable the system's FMUs do not have."""
    out: dict[str, float] = {}
    for key, value in overrides.items():
        if "." in key:
            comp, _, var = key.partition(".")
            if not system.has_component(comp):
                raise ParameterError(f"--set {key}: no component '{comp}' in the {system.name} system "
                                     f"(components: {', '.join(c.name for c in system.components)})")
            variables = cosim.describe_fmu(system.component(comp).path).variables
            if var not in variables:
                raise ParameterError(f"--set {key}: component '{comp}' has no variable '{var}'")
            out[key] = float(value)
            continue
        users = [c.name for c in system.components
                 if key in cosim.describe_fmu(c.path).variables]
        if not users:
            raise ParameterError(f"--set {key}: no component of the {system.name} system has a parameter '{key}'")
        out.update({f"{u}.{key}": float(value) for u in users})
    return out


# ---------------------------------------------------------------------------- runs
def record_list(structure, columns: Mapping) -> list[str]:
    """The columns to record that the system's FMUs have (a vendor's vehicle may lack some)."""
    have = {c.name: cosim.describe_fmu(c.path).variables for c in structure.components}
    return [n for n in signals.recorded(columns) if n.split(".", 1)[1] in have.get(n.split(".", 1)[0], {})]


def _canonical(result, structure, columns: Mapping, parameters: Mapping[str, float]) -> dict[str, np.ndarray]:
    """The canonical KPI table: each recorded column converted to SI by its FMU's declared
    unit (a vendor's rpm or km/h), and the vehicle's energy terms reconstructed from its
    speed with the nominal vehicle data when its FMU does not report them."""
    raw = {"time": np.array(result.time, dtype=float)}      # each column once, contiguous, the table's own
    variables = {c.name: cosim.describe_fmu(c.path).variables for c in structure.components}   # each FMU once
    for name in result.columns:
        if name == "time" or "." not in name:      # the master's own columns (time, step_size)
            continue
        comp, var = name.split(".", 1)
        unit = variables[comp][var].unit
        factor, offset = (unit.factor, unit.offset) if unit is not None and unit.known else (1.0, 0.0)
        value = np.asarray(result[name], dtype=float)      # value * factor + offset, in one new array
        si = np.multiply(value, factor) if factor != 1.0 else value     # (x * 1.0 is x, to the bit)
        raw[name] = np.add(si, offset, out=si if si is not value else None)
    if "Vehicle.kinetic_energy" not in raw and "Vehicle.driveshaft_speed" in raw:
        p = parameters
        j2 = p["vehicle_mass"] * p["wheel_radius"] ** 2 / p["final_drive_ratio"] ** 2
        w = raw["Vehicle.driveshaft_speed"]
        raw["Vehicle.kinetic_energy"] = 0.5 * j2 * w * w
        trapezoids = np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(raw["time"]))
        raw["Vehicle.road_load_work"] = (np.concatenate([[0.0], trapezoids])
                                         * p["road_load_torque"] / p["final_drive_ratio"])
    return kpis.from_prefixed(raw, columns, copy=False)


#: the keywords of cosim.run the runners give themselves
_THEIRS = ("parameters", "output_dir", "record", "progress")


def run_downshift_cosim(overrides: "override_model.Overrides | Mapping[str, float] | None" = None, *,
                        system: str = "downshift", fmu_dir: str | Path | None = None,
                        output_dir: str | Path | None = None,
                        progress: Callable[[float, float], None] | None = None,
                        log: Callable[[str], None] | None = None, **run_options) -> CosimRun:
    """The downshift co-simulated through ``cosim`` (to the system's stop time, the controller
    holding the new gear after the shift; the KPIs over the window up to lock + 0.15 s; with
    ``ShiftController.end_run=1`` in ``overrides`` the controller ends the run there).
    ``run_options`` are keywords of :func:`cosim.run`, its run options as declared in
    :mod:`cosim.run_options` and the algorithms' :class:`~cosim.algorithm.Option` s (``step_size``,
    ``algorithm``, ``extrapolation``, ``feedthrough``, ``order``, ...; one not given, or None, is
    the system file's) and its others (``algorithm_options``, ``native``, ...); an unknown one is a
    TypeError naming the nearest, before anything is built."""
    check_options(run_options, "run_downshift_cosim()", exclude=_THEIRS)
    overrides = override_model.resolved("downshift", overrides)
    from fmu.standalone.build import is_standalone_folder
    fmu_dir = fmu_dir or systems.FMU_DIR
    standalone = systems.uses_standalone(system)
    if standalone and not is_standalone_folder(fmu_dir):   # the standalone folder beside the FMU folder
        fmu_dir = systems.standalone_dir(fmu_dir)
    fmus = ensure_fmus(fmu_dir, log, fmi3=systems.uses_fmi3(system), standalone=standalone)
    structure = load_system(system, Path(next(iter(fmus.values()))).parent)
    params = component_parameters(structure, overrides.cosim)
    columns = signals.cosim_columns("downshift")
    result = cosim.run(structure, parameters=params, output_dir=output_dir, record=record_list(structure, columns),
                       progress=progress, **run_options)
    nominal = overrides.parameters
    table = _canonical(result, structure, columns, nominal)
    values = kpis.downshift_kpis(table, free_travel=nominal["free_travel"], after_lock=nominal["end_after_lock"],
                                 sample_period=nominal["sample_period"])
    info = result.info
    config = {"system": system, "step_size": info["base_step"], "algorithm": info["algorithm"],
              "extrapolation": info["extrapolation"], "feedthrough": info["feedthrough"],
              "order": list(run_options["order"]) if run_options.get("order") else None}
    return CosimRun("downshift", result, table, values, nominal, config)


def run_charging_cosim(overrides: "override_model.Overrides | Mapping[str, float] | None" = None, *,
                       fmu_dir: str | Path | None = None, output_dir: str | Path | None = None,
                       progress: Callable[[float, float], None] | None = None,
                       log: Callable[[str], None] | None = None, **run_options) -> CosimRun:
    """The bench step test through the master (the hydraulic unit alone, duty 1), to ``stop_time``
    0.4 s unless ``run_options`` (keywords of :func:`cosim.run`, as :func:`run_downshift_cosim`) say."""
    check_options(run_options, "run_charging_cosim()", exclude=_THEIRS)
    run_options.setdefault("stop_time", CHARGING_STOP)
    overrides = override_model.resolved("charging", overrides)
    fmus = ensure_fmus(fmu_dir or systems.FMU_DIR, log)
    structure = load_system("charging", Path(next(iter(fmus.values()))).parent)
    params = component_parameters(structure, overrides.cosim)
    columns = signals.cosim_columns("charging")
    result = cosim.run(structure, parameters=params, output_dir=output_dir, record=record_list(structure, columns),
                       progress=progress, **run_options)
    nominal = overrides.parameters
    table = _canonical(result, structure, columns, nominal)
    values = kpis.charging_kpis(table, free_travel=nominal["free_travel"],
                                steady_pressure=nominal["system_pressure"])
    return CosimRun("charging", result, table, values, nominal, {"system": "charging",
                                                                 "step_size": result.info["base_step"]})

