"""The variable table of a component FMU: what each Real value reference is beyond what
pythonfmu's ``Real`` holds (kind, signal slot or parameter group, unit, range).

One table per slave (:attr:`fmu.component_slave.ComponentSlave.variables`), the one source
of these facts for the slave (fmi2Get/SetReal dispatch), the C front end's value cache (its
layout, :mod:`fmu.value_cache`) and the modelDescription writer (units, ranges, ModelStructure,
:mod:`fmu.model_description`).

FMI parameter names (:func:`parameter_groups`): a block parameter with a nominal-set key is the
FMI parameter of that key, shared by every block of the system that uses it; one without a key
is named by the parameter (a one-block FMU) or by ``<path below the root>.<parameter>``.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, NamedTuple

from blocks import Block, BlockError, System


@dataclass(frozen=True)
class Range:
    """Declared bounds and nominal value of a variable, in its unit (None: not declared)."""

    min: float | None
    max: float | None
    nominal: float | None


class Variable(NamedTuple):
    """One Real of the FMU as the slave knows it."""

    kind: str            # "parameter", "solver" (the integrator's tolerance), "input", "output",
                         # or, Model Exchange (fmu/model_exchange.py), "state" and "derivative"
    target: Any          # the signal slot (input, output), the ParameterGroup (parameter), None (solver),
                         # the index of the continuous state (state, derivative)
    unit: str            # unit string of blocks.units, "1" for a dimensionless value
    range: Range | None


class VariableTable(dict):
    """{value reference: :class:`Variable`} in registration order (the order of pythonfmu's ``vars``)."""

    def slots(self, kind: str) -> list[tuple[int, int]]:
        """[(value reference, signal slot)] of the inputs or the outputs, in registration order."""
        if kind not in ("input", "output"):
            raise ValueError(f"only inputs and outputs have signal slots, not {kind!r}")
        return [(vr, v.target) for vr, v in self.items() if v.kind == kind]


class ParameterGroup:
    """One FMI parameter: the (block, parameter name) pairs that share a nominal key."""

    def __init__(self, name: str):
        self.name = name
        self.targets: list[tuple[Block, str]] = []

    @property
    def specs(self):
        return [block.parameter_specs[p] for block, p in self.targets]

    def value(self) -> float:
        block, p = self.targets[0]
        return getattr(block, p)

    def check(self, value: float) -> float:
        for block, p in self.targets:
            value = block.parameter_specs[p].check(block.name, value)
        return value

    def apply(self, value: float) -> None:
        """Set the value on every block, or on none: a block that refuses it (its
        derived constants would be unphysical) rolls the others back."""
        done = []
        try:
            for block, p in self.targets:
                old = getattr(block, p)
                block.set_parameter(p, value)
                done.append((block, p, old))
        except BlockError:
            for block, p, old in reversed(done):
                block.set_parameter(p, old)
            raise


def parameter_groups(flat, single_block: bool) -> dict[str, ParameterGroup]:
    """{FMI parameter name: group} of the flattened model's block parameters (the naming rule of
    the module docstring), in the order of the leaves and their declarations."""
    groups: dict[str, ParameterGroup] = {}
    for leaf in flat.leaves:
        rel = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
        for pname, spec in leaf.block.parameter_specs.items():
            name = spec.key or (pname if single_block else f"{rel}.{pname}")
            groups.setdefault(name, ParameterGroup(name)).targets.append((leaf.block, pname))
    return groups


def merged_range(specs: Iterable) -> Range:
    """The range every one of several declarations admits (the largest min, the smallest max)
    and the first declared nominal."""
    specs = list(specs)
    mins = [s.min for s in specs if s.min is not None]
    maxs = [s.max for s in specs if s.max is not None]
    noms = [s.nominal for s in specs if s.nominal is not None]
    return Range(max(mins) if mins else None, min(maxs) if maxs else None, noms[0] if noms else None)


def input_spec(system: System, name: str):
    """The declaration of an exposed input of a system: that of the first block input it drives."""
    child, port = system.exposed_inputs[name][0]
    node = system.children[child]
    return node.input_specs[port] if isinstance(node, Block) else input_spec(node, port)


def output_spec(system: System, name: str):
    """The declaration of an exposed output of a system: that of the block output it is."""
    child, port = system.exposed_outputs[name]
    node = system.children[child]
    return node.output_specs[port] if isinstance(node, Block) else output_spec(node, port)
