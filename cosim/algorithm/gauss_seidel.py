"""Fixed-step Gauss-Seidel: the components step one after the other in ``order``.

Each reads its outputs right after its step, so those after it are fed the values just produced.
With ``extrapolation="linear"`` only the feedback connections (from a component at or after the
consumer in the order, whose newest value is a step old) are extrapolated. The default order is
:func:`cosim.algorithm.ordering.gauss_seidel_order`.

The compiled loop (:mod:`cosim.native`) repeats :meth:`GaussSeidel.do_step` operation by operation
from ``schedule``; a change here needs the same change in ``cosim/native/loop.c``.
"""
from __future__ import annotations

from ..errors import SystemStructureError
from .base import ORDER, AlgorithmSetup, FixedStepAlgorithm, Step
from .coupling import Gather
from .ordering import gauss_seidel_order

__all__ = ["GaussSeidel"]


class GaussSeidel(FixedStepAlgorithm):
    """Fixed-step Gauss-Seidel in a given order, with step multiples; linear extrapolation (if
    asked) on the feedback connections only."""

    name = "gauss-seidel"
    options = (ORDER,) + FixedStepAlgorithm.options
    #: the order the components step in (set up; None before)
    order: list[str] | None = None

    def setup(self, setup: AlgorithmSetup) -> None:
        super().setup(setup)
        coupling = setup.coupling
        names = setup.names
        order = self.option_values["order"]
        if order:
            unknown = [n for n in order if n not in names]
            if unknown:
                raise SystemStructureError(f"--order names unknown component(s) {', '.join(unknown)} "
                                           f"(components: {', '.join(names)})", unknown[0])
            missing = [n for n in names if n not in order]
            if missing or len(set(order)) != len(order):
                raise SystemStructureError(f"--order must name every component once; missing: "
                                           f"{', '.join(missing) or 'none'}")
        self.order = list(order) if order else gauss_seidel_order(names, setup.edges)
        rank = {n: r for r, n in enumerate(self.order)}
        ex = None
        if self.linear:
            ex = set(i for i, link in enumerate(coupling.links)
                     if link.kind == "Real" and rank[link.src_component] >= rank[link.dst_component])
        self.schedule = []
        for n in self.order:
            io = coupling.io[coupling.index[n]]
            self.schedule.append((io.index, io.multiple, coupling.slaves[io.index],
                                  Gather(coupling, [io], self.h, ex)))

    def do_step(self, k: int) -> Step:
        """One base step from ``k`` (:meth:`cosim.algorithm.Algorithm.do_step`)."""
        ended = self._advance(k, self.schedule)
        return Step(k + 1) if ended is None else Step(k, (ended,))

    def complete_step(self, k: int, slave) -> bool:
        """Publish ``slave``'s outputs as :meth:`do_step` does after its step (it must step one base
        step: its end is ``time(k + 1)``), then step the components after it in the order."""
        j = next((j for j, entry in enumerate(self.schedule) if entry[2] is slave), None)
        if j is None or self.schedule[j][1] != 1:
            return False
        i = self.schedule[j][0]
        slave.read_outputs()
        if self.linear:
            self.published(i, self.time(k + 1))
        return self._advance(k, self.schedule[j + 1:]) is None

    def _advance(self, k: int, schedule):
        """Step the components of ``schedule`` due at base step ``k`` in their order, then the
        refresh of the step's end; the slave that terminated, or None."""
        tn, hn, div = self.grid_origin, self.grid_step, self.grid_divisor
        t = (tn + k * hn) / div
        linear = self.linear
        for i, m, s, gather in schedule:
            if k % m:
                continue
            gather(t)
            s.write_inputs()
            t1 = (tn + (k + m) * hn) / div
            if not s.do_step(t, t1 - t):
                return s
            if m == 1 or self.refresh is None:
                s.read_outputs()
                if linear:
                    self.published(i, t1)
        if self.refresh is not None:
            # a component with a step multiple publishes at the end of its step, as in Jacobi: read
            # right after doStep, a sampled (ZOH) component would give f(y(t_k), t_{k+m}), and that
            # value would be used over [t_k, t_{k+m})
            t1 = (tn + (k + 1) * hn) / div
            for i, m, s, gather in self.schedule:
                if m > 1 and (k + 1) % m == 0:
                    s.read_outputs()
                    if linear:
                        self.published(i, t1)
            self.refresh(k + 1, t1)
        return None

    def report(self) -> dict:
        return dict(super().report(), order=self.order)

    def describe(self) -> str:
        return f"gauss-seidel, order {', '.join(self.order)}"


