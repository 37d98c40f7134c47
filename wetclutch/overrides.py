"""The ``--set NAME=VALUE`` overrides of the ``wetclutch`` command: one model for both engines.

A NAME is one of

* ``KEY``, a key of the nominal set (``wetclutch parameters``): every block (monolithic) or
  component (co-simulated) that uses it, the controller's design model included;
* ``COMPONENT.PARAM``, one component of the co-simulated system (``ShiftController``,
  ``HydraulicUnit``, ``Gearset``, ``Vehicle``, ``Motor``), ``PARAM`` as its FMU names it (the
  nominal key; a block's own name where it has none). The monolithic engine sets the blocks that
  make that component (:data:`wetclutch.models.COMPONENT_BLOCKS`: ``HydraulicUnit`` is the ``hydraulics``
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

The overrides are resolved once (:func:`resolve`) into an :class:`Overrides` value that the
command hands on: the co-simulation takes its names (:attr:`Overrides.cosim`, then
:func:`wetclutch.cosimulation.component_parameters` for the system's FMUs), the monolithic run its
parameter set and leaf values (:func:`wetclutch.scenarios.build`), the reference cache its
monolithic meaning (:attr:`Overrides.canonical`); the KPIs the parameter set. Every check reads the
block definitions only (no FMU needs to be built) and raises :class:`blocks.ParameterError` with a
one-line message before a run starts.
"""
from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

from blocks import ParameterError, flatten, nominal_parameters, with_overrides
from fmu import components as fmu_components

from . import models

__all__ = ["Target", "Overrides", "resolve", "resolved", "for_cosim", "apply"]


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
    """The parameters of the scenario's monolithic leaves and, per co-simulated component
    (:data:`wetclutch.models.COMPONENT_BLOCKS`), the leaves each of its FMU parameters sets
    (:func:`fmu.components.parameters`: the FMU's parameters from its blocks, nothing built)."""
    nominal = nominal_parameters()
    targets = tuple(sorted(Target(rel, name, key)
                           for rel, name, key in _leaf_parameters(models.BUILDERS[scenario](nominal))))
    components: dict[str, dict[str, frozenset[Target]]] = {}
    for comp, prefixes in models.COMPONENT_BLOCKS[scenario].items():
        mine = [t for p in prefixes for t in targets if t.block == p or t.block.startswith(p + ".")]
        params: dict[str, frozenset[Target]] = {}
        for fmu_name, sets in fmu_components.parameters(comp, nominal).items():
            hits: set[Target] = set()
            for rel, name, key in sets:
                if key is not None:
                    hits.update(t for t in mine if t.key == key)
                else:
                    path = prefixes[0] + (f".{rel}" if rel else "")
                    hits.update(t for t in mine if t.key is None and t.name == name and t.block == path)
            params[fmu_name] = frozenset(hits)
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


@dataclass(frozen=True)
class Overrides(Mapping):
    """The ``--set`` overrides of one scenario, resolved once (:func:`resolve`) into what each
    consumer takes. As a mapping it is the overrides as given (name -> SI value, ``given``, for
    run.json and wherever a plain mapping of overrides is taken); :attr:`parameters`
    (the nominal set with the nominal keys overridden: the monolithic builders' and the KPIs'),
    :attr:`cosim` (the co-simulation's names), :attr:`blocks` (the monolithic leaves to set) and
    :attr:`canonical` (the monolithic meaning: the reference cache's key). A name one engine cannot
    express is refused by that engine's attribute (ParameterError, one line), not by the other's."""

    scenario: str
    given: dict[str, float]
    _parameters: dict[str, float]
    _cosim: dict[str, float] | None
    _blocks: dict[Target, float] | None
    _refusals: dict[str, str]

    def __getitem__(self, name: str) -> float:
        return self.given[name]

    def __iter__(self):
        return iter(self.given)

    def __len__(self) -> int:
        return len(self.given)

    @property
    def parameters(self) -> dict[str, float]:
        """The nominal set with the nominal keys overridden (a copy)."""
        return dict(self._parameters)

    def refusal(self, engine: str) -> str | None:
        """Why ``engine`` ("cosim", "monolithic") cannot apply these overrides (one line), or None."""
        return self._refusals.get(engine)

    @property
    def cosim(self) -> dict[str, float]:
        """Nominal keys as given (every component whose FMU has that parameter) and
        ``COMPONENT.PARAM`` for the qualified names (a block path translated to the FMU parameters
        that set exactly those blocks)."""
        if self._cosim is None:
            raise ParameterError(self._refusals["cosim"])
        return dict(self._cosim)

    @property
    def blocks(self) -> dict[Target, float]:
        """{leaf parameter: value} to set on the monolithic system after it is built (:func:`apply`)."""
        if self._blocks is None:
            raise ParameterError(self._refusals["monolithic"])
        return dict(self._blocks)

    @property
    def canonical(self) -> dict[str, float]:
        """The monolithic meaning as one flat dict (the nominal keys given, then ``block.parameter``
        of each leaf set): names that set the same blocks give the same dict."""
        out = {k: v for k, v in sorted(self.given.items()) if "." not in k}
        out.update({str(t): v for t, v in sorted(self.blocks.items())})
        return out


def resolve(scenario: str, overrides: Mapping[str, float]) -> Overrides:
    """``overrides`` (``--set`` names -> SI values) of ``scenario`` resolved for both engines;
    ParameterError (one line) for a name neither engine knows."""
    global_, qualified = _split(overrides)
    params = with_overrides(nominal_parameters(), global_)
    given = {str(k): float(v) for k, v in overrides.items()}
    if not qualified:
        return Overrides(scenario, given, params, dict(global_), {}, {})
    cat = _catalog(scenario)
    names = {name: (*_which(cat, name), value) for name, value in qualified.items()}
    for name, (kind, prefix, param, _) in names.items():     # unknown parameters: refused by both
        (_component_param if kind == "component" else _block_targets)(cat, name, prefix, param)
    refusals, cosim, blocks = {}, None, None
    try:
        cosim = {**global_, **_cosim_names(cat, names)}
    except ParameterError as exc:
        refusals["cosim"] = str(exc)
    try:
        blocks = _monolithic_targets(cat, names)
    except ParameterError as exc:
        refusals["monolithic"] = str(exc)
    return Overrides(scenario, given, params, cosim, blocks, refusals)


def resolved(scenario: str, overrides: "Overrides | Mapping[str, float] | None") -> Overrides:
    """``overrides`` as resolved for ``scenario``: an :class:`Overrides` as it is, a mapping
    resolved (:func:`resolve`)."""
    if isinstance(overrides, Overrides):
        if overrides.scenario != scenario:
            raise ValueError(f"overrides resolved for the {overrides.scenario} scenario, not {scenario}")
        return overrides
    return resolve(scenario, overrides or {})


def _monolithic_targets(cat: _Catalog, names: dict) -> dict[Target, float]:
    """{leaf parameter: value} of the qualified ``names`` ({name: (kind, prefix, parameter, value)})."""
    values: dict[Target, float] = {}
    by_component: dict[tuple[str, str], float] = {}
    for name, (kind, prefix, param, value) in names.items():
        if kind == "component":
            targets = _component_param(cat, name, prefix, param)
            if not targets:
                raise ParameterError(f"--set {name}: no monolithic equivalent: no block of the monolithic "
                                     f"{cat.scenario} has the {prefix} FMU's parameter {param}")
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
    return values


def _cosim_names(cat: _Catalog, names: dict) -> dict[str, float]:
    """{COMPONENT.PARAM: value} of the qualified ``names`` ({name: (kind, prefix, parameter, value)})."""
    out: dict[str, float] = {}
    for name, (kind, prefix, param, value) in names.items():
        if kind == "component":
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
                                 f"{cat.scenario} system")
    return out


def for_cosim(scenario: str, overrides: Mapping[str, float]) -> dict[str, float]:
    """The overrides as the co-simulation applies them (:attr:`Overrides.cosim`)."""
    return resolved(scenario, overrides).cosim


def apply(system, values: Mapping[Target, float]) -> None:
    """Set the leaf parameters of :attr:`Overrides.blocks` on the built ``system``."""
    leaves = {lf.path[len(system.name) + 1:]: lf.block for lf in flatten(system, allow_external_inputs=True).leaves}
    for target, value in values.items():
        leaves[target.block].set_parameter(target.name, value)
