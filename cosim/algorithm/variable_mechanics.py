"""The compiled mechanics of the variable-step master (:class:`cosim.algorithm.variable_step.VariableStep`):
how its sub-steps, FMU state saves and restores and attempts of step doubling run through the compiled
loop (:class:`cosim.native.plan.SubLoop`, loop.c ``Loop.sub``, ``save``, ``restore``, ``attempt``), with
the bookkeeping the Python path does (the doSteps, saves and restores counted per component, the
sampled components' last instants, the refresh counters), also when a call raises.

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
        """:meth:`_sub` through the compiled loop, with the same bookkeeping (also when it raises)."""
        args = self._sub_args(k, H)
        loop = self.native.loop
        try:
            ended = loop.sub(k, *args)
        finally:
            self._count(k, args[1], loop.called, loop.stepped)
            self.native.count_refresh()
        return None if ended < 0 else self.c.slaves[ended]

    def _sub_args(self, k: int, H: int, stepped=()) -> tuple:
        """The arguments of :meth:`_sub` from ``k`` over ``H`` for the compiled loop: (the gather's id,
        the flat (slave, end) pairs of the steps, the reading slaves, the refresh's base step or -1),
        as :meth:`_sub` computes them; ``stepped``: sampled components to take as stepped from ``k``."""
        due = tuple(i for i, m in self.sampled if k % m == 0)
        key = (due, tuple(i for i, m in self.sampled if (k + H) % m == 0))
        tables = self._stepping.get(key)
        if tables is None:
            stepping = tuple(sorted(self.continuous + due))
            tables = self._stepping[key] = (stepping, self.native.gather_of[stepping],
                                            tuple(sorted(self.continuous + key[1])))
        stepping, g, reads = tables
        steps = []
        for i in stepping:
            m = self.multiple[i]
            if m == 1:
                steps += (i, k + H)
            elif self.sampled_from.get(i) != k and i not in stepped:
                steps += (i, k + m)
        return g, tuple(steps), reads, k + H if self.refresh is not None else -1

    def _count(self, k: int, steps: tuple, called: int, stepped: int) -> None:
        """The bookkeeping of a compiled sub-step from ``k`` (flat ``steps``): the doSteps of the first
        ``called`` counted, the sampled components among the first ``stepped`` stepped from ``k``."""
        stats = self.stats.do_steps
        for n in range(called):
            i = steps[2 * n]
            stats[self.names[i]] += 1
            if n < stepped and self.multiple[i] > 1:
                self.sampled_from[i] = k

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
        """:meth:`_attempt` as one call into the compiled loop (``Loop.attempt``), with the bookkeeping of
        its three sub-steps and its restore (also when it raises)."""
        h2 = H // 2
        first = self._sub_args(k, H)
        # the coarse step steps the sampled components due at k; the halves from k then do not
        second = self._sub_args(k, h2, first[1][0::2])
        third = self._sub_args(k + h2, h2)
        loop = self.native.loop
        try:
            ended = loop.attempt(k, k + h2, first, second, third, stepping)
        finally:
            phase, c1, s1, c2, s2, c3, s3, _, restored = loop.counts()
            self._count(k, first[1], c1, s1)
            for i in stepping[:restored if phase >= 1 else 0]:
                self.stats.restores[self.names[i]] += 1
            if phase >= 2:
                self._count(k, second[1], c2, s2)
            if phase >= 3:
                self._count(k + h2, third[1], c3, s3)
            self.native.count_refresh()
        if ended >= 0:
            return self.c.slaves[ended], None, None
        return None, self.slots[2][("Y", "Real")][self.est], self.slots[1]

    def _save_native(self, stepping) -> dict:
        """:meth:`_save` in the compiled loop: the states held there, ``Y`` and ``U`` into slot 0."""
        native = self._held = self.native
        try:
            native.loop.save(stepping, 0)
        finally:
            for i in stepping[:native.loop.counts()[7]]:
                self.stats.saves[self.names[i]] += 1
        return self.slots[0]

    def _restore_native(self, stepping, y0) -> None:
        """:meth:`_restore` in the compiled loop (``y0`` recalled there when it is slot 0)."""
        loop = self._held.loop
        slot = 0 if y0 is self.slots[0] else -1
        try:
            loop.restore(stepping, slot)
        finally:
            for i in stepping[:loop.counts()[8]]:
                self.stats.restores[self.names[i]] += 1
        if slot < 0:
            self._restore_outputs(y0)

    def live(self, key: tuple) -> np.ndarray:
        """The master's buffer of a key of :meth:`_outputs` (``("Y", kind)`` or ``("U", kind)``)."""
        return getattr(self.c, key[0])[key[1]]
