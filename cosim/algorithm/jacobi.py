"""Fixed-step Jacobi: every component stepping at ``t_k`` takes the outputs published at ``t_k``.

A component's outputs are read and published when the base time reaches the end of its step,
``(k + 1) % m == 0``, exactly as libcosim's fixed-step algorithm transfers them. With
``extrapolation="linear"`` each Real input gets the value that the line through the source's last
two published samples takes at the middle of the consumer's step, ``t_k + m h / 2``: the FMU holds
the input over the step, and the mean of a linear signal over the step is its midpoint value,
which makes the coupling second order.

The compiled loop (:mod:`cosim.native`) repeats :meth:`Jacobi.do_step` operation by operation from
``phases``; a change of the schedule here needs the same change in ``cosim/native/loop.c``
(``tests/cosim/test_cosim_native.py`` compares both bit for bit).
"""
from __future__ import annotations

from .base import AlgorithmSetup, FixedStepAlgorithm, Step
from .coupling import Gather

__all__ = ["Jacobi"]


class Jacobi(FixedStepAlgorithm):
    """Fixed-step Jacobi with step multiples and hold or linear input extrapolation."""

    name = "jacobi"
    consistent_at_termination = True

    def setup(self, setup: AlgorithmSetup) -> None:
        super().setup(setup)
        coupling = setup.coupling
        ex = set(i for i, link in enumerate(coupling.links) if link.kind == "Real") if self.linear else None
        self.phases = []
        for p in range(self.period):
            stepping = [io for io in coupling.io if p % io.multiple == 0]
            publishing = [io.index for io in coupling.io if (p + 1) % io.multiple == 0]
            gather = Gather(coupling, stepping, self.h, ex) if stepping else None
            steps = [(coupling.slaves[io.index], io.multiple) for io in stepping]
            reads = [(i, coupling.slaves[i].read_outputs) for i in publishing]
            self.phases.append((gather, steps, reads))

    def do_step(self, k: int) -> Step:
        """One base step from ``k`` (:meth:`cosim.algorithm.Algorithm.do_step`)."""
        gather, steps, reads = self.phases[k % self.period]
        if gather is not None:
            gather((self.grid_origin + k * self.grid_step) / self.grid_divisor)
        ended = self._advance(k, steps, reads)
        return Step(k + 1) if ended is None else Step(k, (ended,))

    def complete_step(self, k: int, slave) -> bool:
        """Step the components after ``slave`` in step ``k``'s list, then read and refresh as
        :meth:`do_step` does (``slave`` must step one base step: its end is ``time(k + 1)``)."""
        gather, steps, reads = self.phases[k % self.period]
        j = next((j for j, (s, m) in enumerate(steps) if s is slave), None)
        if j is None or steps[j][1] != 1:
            return False
        return self._advance(k, steps[j + 1:], reads) is None

    def _advance(self, k: int, steps, reads):
        """``steps`` ((slave, multiple) pairs, their inputs gathered) from ``time(k)``, then the
        ``reads`` and the refresh of the step's end; the slave that terminated, or None."""
        tn, hn, div = self.grid_origin, self.grid_step, self.grid_divisor
        t = (tn + k * hn) / div
        for s, m in steps:
            s.write_inputs()
            if not s.do_step(t, (tn + (k + m) * hn) / div - t):
                return s
        if self.linear:
            t1 = (tn + (k + 1) * hn) / div
            for i, read in reads:
                read()
                self.published(i, t1)
        else:
            for i, read in reads:
                read()
        if self.refresh is not None:
            self.refresh(k + 1, (tn + (k + 1) * hn) / div)
        return None


