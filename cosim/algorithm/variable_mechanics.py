"""The compiled mechanics of the variable-step master (:class:`cosim.algorithm.variable_step.VariableStep`):
how its sub-steps, FMU state saves and restores and attempts of step doubling run through the compiled
loop (:class:`cosim.native.plan.SubLoop`, loop.c ``Loop.sub``, ``save``, ``restore``, ``attempt``).
The loop makes each sub-step's tables itself (what ``VariableStep._sub`` steps and reads, from the
step multiples) and keeps the bookkeeping the Python path does per call (the doSteps, saves and
restores per component, the sampled components' last instants, the refresh counters), also when a
call raises; the execution brings it into the statistics when the loop returns
(:meth:`cosim.native.plan.SubLoop.settle`), so a call costs no Python work beyond its arguments.

The contract with the policy (the estimate, accept/reject, the step controller, events, all
Python's in variable_step.py): every FMU call goes through ``_sub``, ``_save``, ``_restore`` or
``_attempt``, whose results are the Python path's bit for bit; ``_save`` returns the copies of ``Y``
and ``U`` (``y0``), and ``_attempt`` the estimated outputs after the coarse step and the outputs at
the mid point, in a compiled run views of the snapshot slots 0, 2 and 1 (``VariableStep.slots``),
valid until the next save or attempt (copy what must live longer). A policy that needs another
sequence of FMU calls per attempt builds it from ``_sub``/``_restore``, which work in both paths.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CompiledMechanics"]


class CompiledMechanics:
    """VariableStep's attempt of step doubling and the compiled branch of its mechanics (module
    docstring); ``self.native`` is the execution's :class:`cosim.native.plan.SubLoop` while its loop
    runs, ``self._held`` the one that holds the saved FMU states."""

    def _sub_native(self, k: int, H: int):
        """:meth:`_sub` through the compiled loop (which counts its doSteps)."""
        ended = self.native.loop.sub(k, H)
        return None if ended < 0 else self.c.slaves[ended]

    def _attempt(self, k: int, H: int, stepping, y0):
        """The mechanics of an attempt of step doubling: the step over ``H``, the states and outputs
        ``y0`` of ``k`` restored, the two steps over ``H/2``. Returns (the slave that terminated or None,
        the estimated outputs after the coarse step, the outputs (:meth:`_outputs`) at the mid point);
        in a compiled run the last two are the snapshot slots 2 and 1, valid until the next attempt."""
        if self._held is not None:
            return self._attempt_native(k, H, stepping)
        done = self._sub(k, H)
        if done is not None:
            return done, None, None
        coarse = self.c.Y["Real"][self.est].copy()
        self._restore(stepping, y0)
        done = self._sub(k, H // 2)
        if done is not None:
            return done, None, None
        mid = self._outputs()
        done = self._sub(k + H // 2, H // 2)
        return done, coarse, mid

    def _attempt_native(self, k: int, H: int, stepping):
        """:meth:`_attempt` as one call into the compiled loop (``Loop.attempt``: its three sub-steps and
        its restore, counted there)."""
        ended = self.native.loop.attempt(k, H, stepping)
        if ended >= 0:
            return self.c.slaves[ended], None, None
        return None, self.slots[2][("Y", "Real")][self.est], self.slots[1]

    def _save_native(self, stepping) -> dict:
        """:meth:`_save` in the compiled loop: the states held there, ``Y`` and ``U`` into slot 0."""
        self._held = self.native
        self.native.loop.save(stepping, 0)
        return self.slots[0]

    def _restore_native(self, stepping, y0) -> None:
        """:meth:`_restore` in the compiled loop (``y0`` recalled there when it is slot 0)."""
        slot = 0 if y0 is self.slots[0] else -1
        self._held.loop.restore(stepping, slot)
        if slot < 0:
            self._restore_outputs(y0)

    def live(self, key: tuple) -> np.ndarray:
        """The master's buffer of a key of :meth:`_outputs` (``("Y", kind)`` or ``("U", kind)``)."""
        return getattr(self.c, key[0])[key[1]]
