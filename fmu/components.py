"""The component FMUs this project builds, in one table: :data:`COMPONENTS`.

Each row names the FMU (its model name, the class of that name in its thin script), the script
in ``fmu/`` that pythonfmu builds and whether the component is also exported as a Model Exchange
FMU. :mod:`fmu.build` (FMI 2.0 Co-Simulation and Model Exchange), :mod:`fmu.fmi3.build` (FMI 3.0)
and the application (its systems, its ``--set`` names) read this table; :func:`parameters` says,
from the block definitions alone (nothing built), which FMI parameters a component has and which
block parameters each one sets, by the naming rule of :func:`fmu.variables.parameter_groups` that
the FMU itself registers them with.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from blocks import Block, flatten

from fmu.variables import parameter_groups

__all__ = ["ComponentFmu", "COMPONENTS", "parameters"]


@dataclass(frozen=True)
class ComponentFmu:
    """One component FMU: ``name`` (its model name and its slave class), ``script`` (the thin
    script in ``fmu/`` pythonfmu builds), ``model_exchange`` (also built as an FMI 2.0 Model
    Exchange FMU, ``--interface me``) and why not where it is not (``cs_only_reason``)."""

    name: str
    script: str
    model_exchange: bool
    cs_only_reason: str = ""

    @property
    def module(self) -> str:
        """The script's module (``fmu.hydraulic_unit``)."""
        return f"fmu.{Path(self.script).stem}"

    def slave_class(self) -> type:
        """The script's :class:`fmu.component_slave.ComponentSlave` subclass."""
        return getattr(importlib.import_module(self.module), self.name)


#: FMU model name -> the component; the order of the builds
COMPONENTS: dict[str, ComponentFmu] = {c.name: c for c in (
    ComponentFmu("HydraulicUnit", "hydraulic_unit.py", False,
                 "it integrates its stiff pack contacts (3e10 N/m) with its own solver inside each step "
                 "(a Model Exchange form is neither built nor tested)"),
    ComponentFmu("Gearset", "gearset.py", True),
    ComponentFmu("ShiftController", "shift_controller.py", False, "it is a sampled controller"),
    ComponentFmu("Motor", "motor.py", True),
    ComponentFmu("Vehicle", "vehicle.py", True),
)}


def parameters(name: str, nominal: Mapping[str, float]) -> dict[str, list[tuple[str, str, str | None]]]:
    """{FMI parameter name: [(leaf path below the component's model ("" for a one-block model),
    the block's own parameter name, its nominal key or None)]} of component ``name`` built from the
    parameter set ``nominal``, in the order the FMU registers them."""
    model = COMPONENTS[name].slave_class().build(nominal)
    flat = flatten(model, allow_external_inputs=True)
    paths = {id(leaf.block): (leaf.path.split(".", 1)[1] if "." in leaf.path else "") for leaf in flat.leaves}
    return {fmi_name: [(paths[id(block)], p, block.parameter_specs[p].key) for block, p in group.targets]
            for fmi_name, group in parameter_groups(flat, single_block=isinstance(model, Block)).items()}
