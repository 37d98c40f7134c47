"""A generic :class:`blocks.stepper.Kernel` for a flattened system of one block.

A component FMU is often one block (the Gearset, the Motor, the Vehicle) whose inputs
are all set from outside. Through :class:`blocks.system.FlatSystem` every right-hand
side evaluates all the block's outputs first (``derivatives`` needs them for the
connections of a multi-block system), and every event-indicator evaluation does it
again; for one block with external inputs nothing reads those outputs. :class:`LeafKernel`
calls the block's ``derivatives`` and ``event_indicators`` directly with the inputs held
over the step, so a right-hand side costs one block call instead of two plus the signal
bookkeeping. The values are the flattened system's, bit for bit (the same block methods
on the same arguments); the Jacobian stays the stepper's difference quotient (of these
same right-hand sides).
"""
from __future__ import annotations

from typing import Sequence

from .system import FlatSystem

__all__ = ["LeafKernel", "leaf_kernel"]


def leaf_kernel(flat: FlatSystem, averaged: Sequence[int] = ()) -> "LeafKernel | None":
    """A :class:`LeafKernel` for ``flat`` if it is one block with continuous states whose
    inputs are all external inputs or constants (no unit-converted or connected ones), else None."""
    if len(flat.leaves) != 1 or flat.n_states == 0:
        return None
    leaf = flat.leaves[0]
    free = set(flat.external_inputs.values()) | set(flat.constant_slots())
    if any(slot not in free for slot in leaf.input_slots):
        return None
    outputs = {slot: j for j, slot in enumerate(leaf.output_slots)}
    if any(slot not in outputs for slot in averaged):
        return None
    return LeafKernel(flat, [outputs[slot] for slot in averaged])


class LeafKernel:
    """See the module docstring; the interface is :class:`blocks.stepper.Kernel`.

    ``averaged_outputs``: indices into the block's outputs of the step-averaged signals
    (their values are appended to the derivatives as quadrature rates).
    """

    def __init__(self, flat: FlatSystem, averaged_outputs: Sequence[int] = ()):
        self.flat = flat
        self.leaf = flat.leaves[0]
        self.block = self.leaf.block
        self.n = flat.n_states
        self.averaged_outputs = list(averaged_outputs)
        self._u: tuple = ()
        self.prepare()

    def prepare(self) -> None:
        """The inputs held over the coming step."""
        self._u = tuple(self.leaf.get_inputs(self.flat.signals))

    def rhs(self, t: float, y: list) -> list:
        n = self.n
        x = y[:n] if len(y) > n else y
        dx = list(self.block.derivatives(t, x, self._u))
        if self.averaged_outputs:
            out = self.block.outputs(t, x, self._u)
            dx += [out[j] for j in self.averaged_outputs]
        return dx

    def event_indicators(self, t: float, y: list) -> list:
        n = self.n
        return list(self.block.event_indicators(t, y[:n] if len(y) > n else y, self._u))
