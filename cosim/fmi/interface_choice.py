"""Which FMI interface a component runs with, and the slave factory that follows the choice.

A component runs as Co-Simulation if its FMU has that interface, else as Model Exchange
(an :class:`cosim.fmi.slave.FMUSlave` with the strategy :class:`cosim.fmi.me_integration.ModelExchangeIntegration`),
for FMI 2.0 and 3.0 alike. SSP 1.0's ``implementation`` attribute on the Component
(:attr:`cosim.ssp.system_model.Component.implementation`: ``ModelExchange``, ``CoSimulation`` or
``any``) chooses, and ``cosim run --interface`` sets it per component (:func:`apply_interfaces`).

:class:`InterfaceFactory` wraps the run's slave factory (in process or isolated,
:mod:`cosim.fmi.worker`): components that run as ME get a Model Exchange :class:`~cosim.fmi.slave.FMUSlave`, in
this process, or, when the run isolates them (``--isolate``, ``wc:Isolation``), in their worker
process (the run's factory gets the description of the interface chosen and makes a
:class:`~cosim.fmi.worker.IsolatedMESlave`).
"""
from __future__ import annotations

from typing import Callable, Mapping

from ..errors import SlaveError, SystemStructureError
from .slave import FMUSlave, Slave
from ..ssp.system_model import IMPLEMENTATIONS

__all__ = ["interface_for", "InterfaceFactory", "apply_interfaces", "parse_interfaces", "ALIASES", "local_slave"]

#: the command line's names of the interfaces
ALIASES = {"cs": "CoSimulation", "me": "ModelExchange", "any": "any",
           **{name.lower(): name for name in IMPLEMENTATIONS}}


def interface_for(name: str, implementation: str | None, description) -> str:
    """The interface ("CoSimulation" or "ModelExchange") component ``name`` runs with:
    ``implementation`` (None or "any": Co-Simulation if the FMU has it, else Model Exchange).
    SlaveError if the FMU lacks the interface asked for."""
    have = description.interfaces or {description.interface: None}
    if implementation in (None, "any"):
        return "CoSimulation" if "CoSimulation" in have else "ModelExchange"
    if implementation not in have:
        raise SlaveError(f"component '{name}': implementation {implementation} is asked for, but the FMU "
                         f"{description.path} has only {' and '.join(have)}", name)
    return implementation


def local_slave(name: str, path, description) -> Slave:
    """The in-process slave of component ``name`` for ``description`` (whose ``interface`` is the one
    it runs with): an :class:`~cosim.fmi.slave.FMUSlave`, the binding of the FMU's FMI version driven
    by the strategy of that interface; the worker process (``--isolate``) uses it too."""
    return FMUSlave(name, path, description)


class InterfaceFactory:
    """``f(name, path, description) -> Slave``: a Model Exchange FMUSlave for the components that run as ME and
    are not isolated, else what ``base`` (the run's factory) makes for the description of the
    interface chosen. ``implementations``: ``{component: implementation}``."""

    def __init__(self, base: Callable[..., Slave], implementations: Mapping[str, str | None]):
        self.base = base
        self.implementations = dict(implementations)
        self.isolated = getattr(base, "isolated", {})
        self.interfaces: dict[str, str] = {}        # the interface each created slave runs with

    def __call__(self, name: str, path, description) -> Slave:
        interface = interface_for(name, self.implementations.get(name), description)
        self.interfaces[name] = interface
        if interface == "CoSimulation":
            return self.base(name, path, description)
        description = description.for_interface(interface)
        if name in self.isolated:            # its worker process hosts the ME slave (cosim.fmi.worker)
            return self.base(name, path, description)
        return local_slave(name, path, description)


def parse_interfaces(text: str, names: list[str]) -> dict[str, str]:
    """``--interface`` text: ``me``/``cs``/``any`` (all components) or ``C=me,D=cs`` ->
    ``{component: implementation}``; SystemStructureError naming a bad item."""
    out: dict[str, str] = {}
    for item in (x.strip() for x in text.split(",")):
        if not item:
            continue
        comp, sep, value = item.rpartition("=")
        targets = [comp.strip()] if sep else list(names)
        impl = ALIASES.get(value.strip().lower())
        if impl is None:
            raise SystemStructureError(f"--interface {item!r}: the interface must be one of me, cs, any")
        for c in targets:
            if c not in names:
                raise SystemStructureError(f"--interface names unknown component '{c}' "
                                           f"(components: {', '.join(names)})", c)
            out[c] = impl
    return out


def apply_interfaces(system, text: str | None) -> None:
    """Set the components' ``implementation`` from ``--interface`` text (None: leave them)."""
    if not text:
        return
    chosen = parse_interfaces(text, [c.name for c in system.components])
    for c in system.components:
        if c.name in chosen:
            c.implementation = chosen[c.name]
