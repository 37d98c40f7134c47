"""The master's arrays (:class:`Coupling`), the gathers of inputs and the feedthrough refresh.

The master's data live in a :class:`Coupling`: per variable kind (Real, Integer, Boolean) one array
``Y`` of the *published* output values of all slaves (each slave owns a contiguous slice, bound
to it with :meth:`cosim.fmi.slave.Slave.bind`, so ``read_outputs`` writes straight into it) and one
array ``U`` of the connected inputs (also one contiguous slice per slave). A connection is an index
pair ``U[dst] = factor * Y[src] + offset``; gathering a slave's inputs is one ``numpy.take`` per
kind (plus a multiply-add when a transformation applies, see :class:`Gather`). Nothing in a step
loops over variables in Python. The Coupling owns these buffers for the whole run: algorithms,
observers and the compiled loop read and write them in place and never reallocate them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..fmi.slave import KINDS, Slave
from .ordering import gauss_seidel_order

__all__ = ["Coupling", "Gather", "FeedthroughRefresh", "DEFAULT_REFRESH_TOLERANCE", "DEFAULT_REFRESH_SWEEPS"]

#: feedthrough refresh: relative change of the inputs below which the sweeps stop, and their bound.
#: 1e-6 is orders of magnitude below the coupling error of a fixed-step co-simulation (the
#: co-simulated downshift's KPIs agree to 1e-8 with 1e-12; docs/performance.md)
DEFAULT_REFRESH_TOLERANCE = 1e-6
DEFAULT_REFRESH_SWEEPS = 50


@dataclass
class _SlaveIO:
    index: int
    name: str
    multiple: int
    out_slices: dict[str, slice] = field(default_factory=dict)
    out_vrs: dict[str, np.ndarray] = field(default_factory=dict)
    in_slices: dict[str, slice] = field(default_factory=dict)
    in_vrs: dict[str, np.ndarray] = field(default_factory=dict)
    in_src: dict[str, np.ndarray] = field(default_factory=dict)     # indices into Y of each input
    in_link: dict[str, np.ndarray] = field(default_factory=dict)    # link number of each input


class Coupling:
    """The master's arrays and index maps (see the module docstring).

    ``links``: the checked connections (:class:`cosim.ssp.system_check.Link`), ``published``:
    ``{component: [Variable, ...]}`` of extra variables to read at each communication point
    (recorded variables that are not connection sources).
    """

    def __init__(self, slaves: Sequence[Slave], links, multiples: dict[str, int],
                 published: dict[str, list] | None = None):
        self.slaves = list(slaves)
        self.links = list(links)
        names = [s.name for s in self.slaves]
        self.index = {n: i for i, n in enumerate(names)}
        published = published or {}
        # -- output layout: per slave, per kind, the sources of links, then extra published variables
        outs: list[dict[str, list]] = [{k: [] for k in KINDS} for _ in self.slaves]
        for link in self.links:
            lst = outs[self.index[link.src_component]][link.kind]
            if link.src.vr not in [v.vr for v in lst]:
                lst.append(link.src)
        for comp, variables in published.items():
            for v in variables:
                if v.kind not in KINDS:
                    continue
                lst = outs[self.index[comp]][v.kind]
                if v.vr not in [x.vr for x in lst]:
                    lst.append(v)
        ins: list[dict[str, list]] = [{k: [] for k in KINDS} for _ in self.slaves]
        for li, link in enumerate(self.links):
            ins[self.index[link.dst_component]][link.kind].append(li)
        self.Y: dict[str, np.ndarray] = {}
        self.U: dict[str, np.ndarray] = {}
        self.io: list[_SlaveIO] = [_SlaveIO(i, s.name, int(multiples.get(s.name, 1)))
                                   for i, s in enumerate(self.slaves)]
        self.position: dict[tuple[str, str], tuple[str, int]] = {}   # (comp, var) -> (kind, index in Y)
        for kind, dtype in KINDS.items():
            ny = sum(len(o[kind]) for o in outs)
            nu = sum(len(i[kind]) for i in ins)
            self.Y[kind] = np.zeros(ny, dtype=dtype)
            self.U[kind] = np.zeros(nu, dtype=dtype)
            a = 0
            for io, o in zip(self.io, outs):
                b = a + len(o[kind])
                io.out_slices[kind] = slice(a, b)
                io.out_vrs[kind] = np.array([v.vr for v in o[kind]], dtype=np.uint32)
                for j, v in enumerate(o[kind]):
                    self.position[(io.name, v.name)] = (kind, a + j)
                a = b
            a = 0
            for io, i in zip(self.io, ins):
                b = a + len(i[kind])
                io.in_slices[kind] = slice(a, b)
                io.in_vrs[kind] = np.array([self.links[li].dst.vr for li in i[kind]], dtype=np.uint32)
                io.in_src[kind] = np.array([self.position[(self.links[li].src_component, self.links[li].src.name)][1]
                                            for li in i[kind]], dtype=np.intp)
                io.in_link[kind] = np.array(i[kind], dtype=np.intp)
                a = b
        nr = len(self.U["Real"])
        self.factor = np.ones(nr)
        self.offset = np.zeros(nr)
        for io in self.io:
            sl = io.in_slices["Real"]
            for j, li in enumerate(io.in_link["Real"]):
                self.factor[sl.start + j] = self.links[li].factor
                self.offset[sl.start + j] = self.links[li].offset
        self.transformed = bool(np.any(self.factor != 1.0) or np.any(self.offset != 0.0))
        # all inputs, in U order
        self.src_all = {k: np.concatenate([io.in_src[k] for io in self.io]) if self.io else np.zeros(0, np.intp)
                        for k in KINDS}
        # extrapolation state (per published Real output)
        n = len(self.Y["Real"])
        self.Yprev = np.zeros(n)
        self.slope = np.zeros(n)
        self.tpub = np.zeros(n)

    def bind(self) -> None:
        """Bind every slave to its slices of ``U`` and ``Y``."""
        for io, s in zip(self.io, self.slaves):
            inputs = {k: (io.in_vrs[k], self.U[k][io.in_slices[k]]) for k in KINDS if len(io.in_vrs[k])}
            outputs = {k: (io.out_vrs[k], self.Y[k][io.out_slices[k]]) for k in KINDS if len(io.out_vrs[k])}
            s.bind(inputs, outputs)

    def gather_all(self) -> None:
        """``U = factor * Y[src] + offset`` for every input (no extrapolation)."""
        for k in KINDS:
            if len(self.U[k]):
                np.take(self.Y[k], self.src_all[k], out=self.U[k])
        if self.transformed:
            U = self.U["Real"]
            np.multiply(U, self.factor, out=U)
            np.add(U, self.offset, out=U)

    def value(self, component: str, variable: str):
        """The published value of ``component.variable`` (a connection source or recorded variable)."""
        kind, i = self.position[(component, variable)]
        return self.Y[kind][i]

    def input_names(self, kind: str = "Real") -> list[str]:
        """Names ``component.input`` of ``U[kind]``, in order."""
        out = []
        for io in self.io:
            for li in io.in_link[kind]:
                link = self.links[li]
                out.append(f"{link.dst_component}.{link.dst.name}")
        return out


class Gather:
    """Inputs of a group of slaves: the slices of U they own, their sources and transformations."""

    def __init__(self, c: Coupling, ios: Sequence[_SlaveIO], base_step: float, extrapolate: set[int] | None):
        self.c = c
        self.parts = []     # (Y of the kind, U view, src indices)
        all_slaves = len(ios) == len(c.io)
        for k in KINDS:
            if all_slaves:
                if len(c.U[k]):
                    self.parts.append((c.Y[k], c.U[k], c.src_all[k]))
                continue
            for io in ios:
                sl = io.in_slices[k]
                if sl.stop > sl.start:
                    self.parts.append((c.Y[k], c.U[k][sl], io.in_src[k]))
        # transformation over the Real slices of the group
        self.tr = []
        if c.transformed:
            if all_slaves:
                self.tr.append((c.U["Real"], c.factor, c.offset))
            else:
                for io in ios:
                    sl = io.in_slices["Real"]
                    f, o = c.factor[sl], c.offset[sl]
                    if sl.stop > sl.start and (np.any(f != 1.0) or np.any(o != 0.0)):
                        self.tr.append((c.U["Real"][sl], f.copy(), o.copy()))
        # extrapolated Real inputs: positions in U, sources in Y, half step of the consumer
        self.ex = None
        if extrapolate:
            pos, src, half = [], [], []
            for io in ios:
                sl = io.in_slices["Real"]
                for j, li in enumerate(io.in_link["Real"]):
                    if int(li) in extrapolate:
                        pos.append(sl.start + j)
                        src.append(io.in_src["Real"][j])
                        half.append(0.5 * io.multiple * base_step)
            if pos:
                pos = np.array(pos, dtype=np.intp)
                self.ex = (pos, np.array(src, dtype=np.intp), np.array(half), c.factor[pos].copy(),
                           c.offset[pos].copy())

    def __call__(self, t: float) -> None:
        take = np.take
        for y, view, src in self.parts:
            take(y, src, out=view)
        for view, f, o in self.tr:
            np.multiply(view, f, out=view)
            np.add(view, o, out=view)
        if self.ex is not None:
            c = self.c
            pos, src, half, f, o = self.ex
            y = c.Y["Real"][src] + c.slope[src] * ((t + half) - c.tpub[src])
            c.U["Real"][pos] = y * f + o


class FeedthroughRefresh:
    """Direct-feedthrough outputs made consistent at a communication point.

    After the components whose step ends at ``t`` have published their outputs, each of those
    with an output that depends directly on a connected input (ModelStructure ``dependencies``)
    gets its inputs from the published values and its outputs are read again (FMI 2.0 allows
    fmi2SetReal/fmi2GetReal between steps; the outputs reflect the new inputs). Sweeps in a
    topological order of the feedthrough graph (Gauss-Seidel: a component sees the outputs
    refreshed before it in the same sweep), repeated until no input changes by more than ``tol``
    relative to its size (``|u_new - u_old| <= tol (1 + |u_old|)``) or ``max_sweeps`` were made:
    an algebraic loop (Gearset.output_torque -> Vehicle.driveshaft_acceleration ->
    Gearset.output_acceleration) is solved by fixed-point iteration. A sampled component due at
    ``t`` then samples y(t), as in the monolithic model, instead of its inputs of the step before.

    ``sweeps`` counts the sweeps made, ``calls`` the components refreshed (one fmi2Set + one
    fmi2Get per kind each).
    """

    def __init__(self, c: "Coupling", base_step: float, tol: float = DEFAULT_REFRESH_TOLERANCE,
                 max_sweeps: int = DEFAULT_REFRESH_SWEEPS, period: int = 1):
        if not tol >= 0.0:
            raise ValueError(f"the feedthrough tolerance must be >= 0, got {tol!r}")
        if int(max_sweeps) < 1:
            raise ValueError(f"the feedthrough sweeps must be at least 1, got {max_sweeps!r}")
        names = [io.name for io in c.io]
        deps: dict[str, set] = {n: set() for n in names}
        for link in c.links:
            d = getattr(link.src, "depends_on", None)
            if d:
                deps[link.src_component].update(d)
        edges = [(link.src_component, link.dst_component) for link in c.links
                 if link.dst.name in deps[link.dst_component]]
        order = [n for n in gauss_seidel_order(names, edges) if deps[n]]
        self.c, self.tol, self.max_sweeps = c, float(tol), int(max_sweeps)
        entries = []
        for n in order:
            io = c.io[c.index[n]]
            sl = io.in_slices["Real"]
            entries.append((io.multiple, c.slaves[io.index], Gather(c, [io], base_step, None),
                            c.U["Real"][sl]))
        # the entries due at each phase of the step-multiple period (k % multiple == 0)
        self.due = [[e[1:] for e in entries if p % e[0] == 0] for p in range(max(1, int(period)))]
        self.sweeps = 0
        self.calls = 0

    def __call__(self, k1: int, t1: float) -> None:
        due = self.due[k1 % len(self.due)]
        if not due:
            return
        tol = self.tol
        for sweep in range(self.max_sweeps):
            changed = False
            for s, gather, view in due:
                old = view.tolist()
                gather(t1)
                for a, b in zip(old, view.tolist()):
                    if abs(b - a) > tol * (1.0 + abs(a)):
                        break
                else:
                    continue    # its outputs were read with these inputs (at the end of its step)
                changed = True
                s.write_inputs()
                s.read_outputs()
                self.calls += 1
            self.sweeps += 1
            if not changed:
                return


