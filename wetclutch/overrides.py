"""The ``--set NAME=VALUE`` overrides of the ``wetclutch`` command: one model for both engines.

A NAME is one of

* ``KEY``, a key of the nominal set (``wetclutch parameters``): every block (monolithic) or
  component (co-simulated) that uses it, the controller's design model included;
* ``COMPONENT.PARAM``, one component of the co-simulated system (``ShiftController``,
  ``HydraulicUnit``, ``Gearset``, ``Vehicle``, ``Motor``), ``PARAM`` as its FMU names it (the
  nominal key; a block's own name where it has none). The monolithic engine sets the blocks that
  make that component (:data:`COMPONENT_BLOCKS`: ``HydraulicUnit`` is the ``hydraulics``
  subsystem, ``Gearset`` and ``Vehicle`` are one ``driveline`` block);
* ``BLOCK.PARAM``, a block or subsystem of the monolithic model (``controller``,
  ``hydraulics``, ``hydraulics.chamber``, ...), ``PARAM`` its nominal key or the block's own
  name. The co-simulation sets the FMU parameters that set exactly those blocks.

Both engines give a name the same meaning: ``HydraulicUnit.bulk_modulus`` and
``hydraulics.bulk_modulus`` change the plant's oil (chamber and supply line), not the
controller's design model; ``controller.bulk_modulus`` and ``ShiftController.bulk_modulus``
change the design model only. A name one engine cannot express is refused, naming why:
``hydraulics.chamber.bulk_modulus`` co-simulated (the HydraulicUnit FMU has one
``bulk_modulus`` for its chamber and supply line), ``Gearset.wheel_radius`` alone monolithic (one
driveline block holds the gearset's and the vehicle's, so ``Vehicle.wheel_radius`` must be set
to the same value too). Nominal keys apply first, qualified names after them.

Every check reads the block definitions only (no FMU needs to be built): :func:`for_monolithic`
and :func:`for_cosim` raise :class:`blocks.ParameterError` with a one-line message before a run
starts.
"""
from __future__ import annotations

import functools
import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from blocks import Block, ParameterError, flatten, nominal_parameters, with_overrides

from .models import BUILDERS

__all__ = ["COMPONENT_BLOCKS", "Target", "for_monolithic", "for_cosim", "apply", "canonical"]

#: scenario -> co-simulated component -> the monolithic blocks (paths in the scenario's system) that make it
COMPONENT_BLOCKS: dict[str, dict[str, tuple[str, ...]]] = {
    "downshift": {"ShiftController": ("controller",), "HydraulicUnit": ("hydraulics",),
                  "Gearset": ("driveline",), "Vehicle": ("driveline",), "Motor": ("motor",)},
    "charging": {"HydraulicUnit": ("hydraulics",)},
}


@dataclass(frozen=True, order=True)
class Target:
    """One parameter of one leaf block of a monolithic system: its path (relative to the
    system), the block's own name for it and its nominal key (None where it has none)."""

    block: str
    name: str
    key: str | None

    def __str__(self) -> str:
        return f"{self.block}.{self.name}"


@dataclass(frozen=True)
class _Catalog:
    scenario: str
    targets: tuple[Target, ...]
    #: component -> FMU parameter name -> the monolithic targets it stands for
    components: dict[str, dict[str, frozenset[Target]]]

    def blocks(self) -> list[str]:
        """Every block and subsystem path with a parameter."""
        paths = set()
        for t in self.targets:
            parts = t.block.split(".")
            paths.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
        return sorted(paths)

    def under(self, path: str) -> list[Target]:
        return [t for t in self.targets if t.block == path or t.block.startswith(path + ".")]


def _leaf_parameters(model) -> list[tuple[str, str, str | None]]:
    """(leaf path relative to the model, parameter name, nominal key) of every leaf parameter."""
    flat = flatten(model, allow_external_inputs=True)
    out = []
    for leaf in flat.leaves:
        rel = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
        out.extend((rel, name, spec.key) for name, spec in leaf.block.parameter_specs.items())
    return out


@functools.lru_cache(maxsize=None)
def _catalog(scenario: str) -> _Catalog:
    """The parameters of the scenario's monolithic leaves and, per co-simulated component (its
    blocks built as its FMU script in fmu/ builds them), the leaves each FMU parameter sets."""
    from fmu.build import COMPONENTS

    nominal = nominal_parameters()
    builder = BUILDERS[scenario]
    targets = tuple(sorted(Target(rel, name, key) for rel, name, key in _leaf_parameters(builder(nominal))))
    components: dict[str, dict[str, frozenset[Target]]] = {}
    for comp, prefixes in COMPONENT_BLOCKS[scenario].items():
        slave = getattr(importlib.import_module(f"fmu.{Path(COMPONENTS[comp]).stem}"), comp)
        model = slave.build(nominal)
        leaves = _leaf_parameters(model)
        single = isinstance(model, Block)
        mine = [t for p in prefixes for t in targets if t.block == p or t.block.startswith(p + ".")]
        params: dict[str, frozenset[Target]] = {}
        for rel, name, key in leaves:
            # the FMU's name of the parameter, as fmu.variables.parameter_groups names it
            # (its key, else the block's own name)
            fmu_name = key or (name if single else f"{rel}.{name}")
            if key is not None:
                hits = [t for t in mine if t.key == key]
            else:
                path = prefixes[0] + (f".{rel}" if rel and not single else "")
                hits = [t for t in mine if t.key is None and t.name == name and t.block == path]
            params[fmu_name] = params.get(fmu_name, frozenset()) | frozenset(hits)
        components[comp] = params
    return _Catalog(scenario, targets, components)


def _split(overrides: Mapping[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    """(nominal keys, qualified names); an unknown nominal key is refused."""
    global_ = {k: float(v) for k, v in overrides.items() if "." not in k}
    unknown = sorted(k for k in global_ if k not in nominal_parameters())
    if unknown:
        raise ParameterError(f"--set {unknown[0]}: not a key of the nominal set (see 'wetclutch parameters'); "
                             "COMPONENT.NAME or BLOCK.NAME sets one component or block only")
    return global_, {k: float(v) for k, v in overrides.items() if "." in k}


def _which(cat: _Catalog, name: str) -> tuple[str, str, str]:
    """('component' or 'block', prefix, parameter) of a qualified name, or a one-line refusal
    listing the valid prefixes."""
    prefix, _, param = name.rpartition(".")
    if prefix in cat.components:
        return "component", prefix, param
    if cat.under(prefix):
        return "block", prefix, param
    raise ParameterError(f"--set {name}: no component or block '{prefix}' in the {cat.scenario} scenario "
                         f"(components: {', '.join(cat.components)}; monolithic blocks: {', '.join(cat.blocks())})")


def _component_param(cat: _Catalog, name: str, comp: str, param: str) -> frozenset[Target]:
    params = cat.components[comp]
    if param not in params:
        raise ParameterError(f"--set {name}: component '{comp}' has no parameter '{param}' "
                             f"(its parameters: {', '.join(sorted(params))})")
    return params[param]


def _block_targets(cat: _Catalog, name: str, path: str, param: str) -> list[Target]:
    hits = [t for t in cat.under(path) if param in (t.key, t.name)]
    if not hits:
        raise ParameterError(f"--set {name}: no block under '{path}' has a parameter '{param}'")
    return hits


def for_monolithic(scenario: str, overrides: Mapping[str, float]) -> tuple[dict[str, float], dict[Target, float]]:
    """The overrides as the monolithic engine applies them: (the nominal set with the nominal
    keys overridden, {leaf parameter: value} to set after the blocks are built)."""
    global_, qualified = _split(overrides)
    params = with_overrides(nominal_parameters(), global_)
    if not qualified:
        return params, {}
    cat = _catalog(scenario)
    values: dict[Target, float] = {}
    by_component: dict[tuple[str, str], float] = {}
    for name, value in qualified.items():
        kind, prefix, param = _which(cat, name)
        if kind == "component":
            targets = _component_param(cat, name, prefix, param)
            if not targets:
                raise ParameterError(f"--set {name}: no monolithic equivalent: no block of the monolithic "
                                     f"{scenario} has the {prefix} FMU's parameter {param}")
            by_component[(prefix, param)] = value
        else:
            targets = _block_targets(cat, name, prefix, param)
        values.update({t: value for t in targets})
    # one monolithic block for several components (the driveline: Gearset and Vehicle): a shared
    # parameter is set on all of them, to one value, or on none
    for (comp, param), value in by_component.items():
        for target in cat.components[comp][param]:
            for other, params_ in cat.components.items():
                for oparam, otargets in params_.items():
                    if (other, oparam) == (comp, param) or target not in otargets:
                        continue
                    if by_component.get((other, oparam)) != value:
                        raise ParameterError(
                            f"--set {comp}.{param}: the monolithic model has one block '{target.block}' for "
                            f"{comp} and {other}, with one {target.name}: set {other}.{oparam} to the same value "
                            f"too, or the nominal key {target.key or target.name}")
    return params, values


def for_cosim(scenario: str, overrides: Mapping[str, float]) -> dict[str, float]:
    """The overrides as the co-simulation applies them: nominal keys as given (every component
    whose FMU has that parameter) and ``COMPONENT.PARAM`` for the qualified names (a block path
    translated to the FMU parameters that set exactly those blocks)."""
    global_, qualified = _split(overrides)
    out = dict(global_)
    if not qualified:
        return out
    cat = _catalog(scenario)
    for name, value in qualified.items():
        kind, prefix, param = _which(cat, name)
        if kind == "component":
            _component_param(cat, name, prefix, param)
            out[name] = value
            continue
        wanted = set(_block_targets(cat, name, prefix, param))
        found: set[Target] = set()
        for comp, params_ in cat.components.items():
            for fparam, targets in params_.items():
                if not targets & wanted:
                    continue
                if not targets <= wanted:
                    extra = ", ".join(sorted(str(t) for t in targets - wanted))
                    raise ParameterError(f"--set {name}: no co-simulated equivalent: the {comp} FMU's {fparam} also "
                                         f"sets {extra} (set {comp}.{fparam} for all of them)")
                out[f"{comp}.{fparam}"] = value
                found |= targets
        if found != wanted:
            missing = ", ".join(sorted(str(t) for t in wanted - found))
            raise ParameterError(f"--set {name}: no co-simulated equivalent: {missing} is in no FMU of the "
                                 f"{scenario} system")
    return out


def apply(system, values: Mapping[Target, float]) -> None:
    """Set the leaf parameters of :func:`for_monolithic` on the built ``system``."""
    leaves = {lf.path[len(system.name) + 1:]: lf.block for lf in flatten(system, allow_external_inputs=True).leaves}
    for target, value in values.items():
        leaves[target.block].set_parameter(target.name, value)


def canonical(scenario: str, overrides: Mapping[str, float]) -> dict[str, float]:
    """The monolithic meaning of ``overrides`` as one flat dict (the nominal keys given, then
    ``block.parameter`` of each leaf set): names that set the same blocks give the same dict."""
    _, values = for_monolithic(scenario, overrides)
    out = {k: float(v) for k, v in sorted(overrides.items()) if "." not in k}
    out.update({str(t): v for t, v in sorted(values.items())})
    return out
