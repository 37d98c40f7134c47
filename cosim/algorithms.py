"""Fixed-step co-simulation algorithms: Jacobi and Gauss-Seidel, step multiples, input extrapolation.

The master's data live in a :class:`Coupling`: per variable kind (Real, Integer, Boolean) one array
``Y`` of the *published* output values of all slaves (each slave owns a contiguous slice, bound
to it with :meth:`cosim.slave.Slave.bind`, so ``read_outputs`` writes straight into it) and one
array ``U`` of the connected inputs (also one contiguous slice per slave). A connection is an index
pair ``U[dst] = factor * Y[src] + offset``; gathering a slave's inputs is one ``numpy.take`` per
kind (plus a multiply-add when a transformation applies). Nothing in a step loops over variables
in Python.

Time is an integer count of base steps ``k``; a component with step multiple ``m`` steps at the
base steps ``k`` with ``k % m == 0`` over ``m`` base steps. The communication point of ``k`` is
computed as libcosim does, from integer nanoseconds, ``t_k = (t0_ns + k h_ns) / 1e9``, and a step
from ``t_k`` to ``t_{k+m}`` is passed as ``t_{k+m} - t_k`` (``t0 + k h`` when the base step is not
a whole number of nanoseconds).

* **Jacobi** (:class:`Jacobi`): all components stepping at ``k`` take the outputs published at
  ``t_k`` (or an extrapolation of them); a component's outputs are read and published when the
  base time reaches the end of its step, ``(k + 1) % m == 0``, exactly as libcosim's fixed-step
  algorithm transfers them. With ``extrapolation="linear"`` each Real input gets the value that
  the line through the source's last two published samples takes at the middle of the consumer's
  step, ``t_k + m h / 2``: the FMU holds the input over the step, and the mean of a linear signal
  over the step is its midpoint value, which makes the coupling second order.
* **Gauss-Seidel** (:class:`GaussSeidel`): the components step one after the other in ``order``;
  each reads its outputs right after its step, so those after it are fed the values just produced.
  With ``extrapolation="linear"`` only the feedback connections (from a component at or after the
  consumer in the order, whose newest value is a step old) are extrapolated.

:func:`gauss_seidel_order` gives the default order: a topological order of the connection graph
with the fewest feedback connections cut, ties broken by file order.

The compiled stepping loop (:mod:`cosim.native`) runs these algorithms from the objects built
here: :mod:`cosim.native.plan` translates ``Jacobi._phases``, ``GaussSeidel._entries``,
``_FeedthroughRefresh._due`` and each :class:`_Gather`'s ``parts``/``tr`` into its program, and
``cosim/native/loop.c`` repeats :meth:`Jacobi.step`, :meth:`GaussSeidel.step` and
:meth:`_FeedthroughRefresh.__call__` operation by operation. A change of the schedule here needs
the same change there (``tests/test_cosim_native.py`` compares both bit for bit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .slave import KINDS, Slave

__all__ = ["Coupling", "Algorithm", "Jacobi", "GaussSeidel", "gauss_seidel_order", "feedback_count",
           "ALGORITHMS", "EXTRAPOLATIONS"]

ALGORITHMS = ("jacobi", "gauss-seidel")
EXTRAPOLATIONS = ("hold", "linear")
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

    ``links``: the checked connections (:class:`cosim.system.Link`), ``published``:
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


class _Gather:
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


class _FeedthroughRefresh:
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
        edges = [(l.src_component, l.dst_component) for l in c.links if l.dst.name in deps[l.dst_component]]
        order = [n for n in gauss_seidel_order(names, edges) if deps[n]]
        self.c, self.tol, self.max_sweeps = c, float(tol), int(max_sweeps)
        entries = []
        for n in order:
            io = c.io[c.index[n]]
            sl = io.in_slices["Real"]
            entries.append((io.multiple, c.slaves[io.index], _Gather(c, [io], base_step, None),
                            c.U["Real"][sl]))
        # the entries due at each phase of the step-multiple period (k % multiple == 0)
        self._due = [[e[1:] for e in entries if p % e[0] == 0] for p in range(max(1, int(period)))]
        self.sweeps = 0
        self.calls = 0

    def __call__(self, k1: int, t1: float) -> None:
        due = self._due[k1 % len(self._due)]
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


class Algorithm:
    """Base of the fixed-step algorithms: ``step(k)`` advances base step ``k`` to ``k + 1``.

    ``step`` returns None normally, or the slave that reported it has terminated (the step was
    not completed; the run ends at ``t_k``).
    """

    name = "algorithm"

    def __init__(self, coupling: Coupling, start_time: float, base_step: float, extrapolation: str = "hold",
                 refresh: bool = True, refresh_tolerance: float = DEFAULT_REFRESH_TOLERANCE,
                 refresh_sweeps: int = DEFAULT_REFRESH_SWEEPS):
        if extrapolation not in EXTRAPOLATIONS:
            raise ValueError(f"extrapolation must be one of {EXTRAPOLATIONS}, got {extrapolation!r}")
        self.c = coupling
        self.t0 = float(start_time)
        self.h = float(base_step)
        # communication points as libcosim computes them: integer nanoseconds / 1e9, and each step
        # size the difference of two such points; float t0 + k h where the step is not whole ns
        h_ns, t0_ns = self.h * 1e9, self.t0 * 1e9
        if abs(h_ns - round(h_ns)) <= 1e-6 * max(1.0, h_ns) and abs(t0_ns - round(t0_ns)) <= 1e-6 * max(1.0, abs(t0_ns)) \
                and round(h_ns) > 0:
            self._tn, self._hn, self._div = int(round(t0_ns)), int(round(h_ns)), 1e9
        else:
            self._tn, self._hn, self._div = self.t0, self.h, 1.0
        self.extrapolation = extrapolation
        self.linear = extrapolation == "linear"
        self.multiples = [io.multiple for io in coupling.io]
        self.period = 1
        for m in self.multiples:
            self.period = self.period * m // math.gcd(self.period, m)
        # publishing bookkeeping for linear extrapolation
        self._pub = [(io.out_slices["Real"], io.out_slices["Real"].stop > io.out_slices["Real"].start)
                     for io in coupling.io]
        self.refresh = _FeedthroughRefresh(coupling, self.h, refresh_tolerance, refresh_sweeps,
                                           self.period) if refresh else None

    def time(self, k: int) -> float:
        """The time of base step ``k`` (see __init__)."""
        return (self._tn + k * self._hn) / self._div

    def published(self, i: int, t: float) -> None:
        """Bookkeeping after slave ``i`` published its Real outputs at ``t`` (linear extrapolation)."""
        sl, nonempty = self._pub[i]
        if not nonempty:
            return
        c = self.c
        dt = t - c.tpub[sl.start]
        if dt > 0:
            np.subtract(c.Y["Real"][sl], c.Yprev[sl], out=c.slope[sl])
            c.slope[sl] /= dt
        c.Yprev[sl] = c.Y["Real"][sl]
        c.tpub[sl] = t

    def start(self) -> None:
        """Called once after initialization, with the initial outputs in Y."""
        c = self.c
        c.Yprev[:] = c.Y["Real"]
        c.slope[:] = 0.0
        c.tpub[:] = self.t0

    def step(self, k: int):
        raise NotImplementedError

    def describe(self) -> str:
        return self.name


class Jacobi(Algorithm):
    """Fixed-step Jacobi with step multiples and hold or linear input extrapolation."""

    name = "jacobi"

    def __init__(self, coupling: Coupling, start_time: float, base_step: float, extrapolation: str = "hold",
                 refresh: bool = True, **refresh_options):
        super().__init__(coupling, start_time, base_step, extrapolation, refresh, **refresh_options)
        ex = set(i for i, l in enumerate(coupling.links) if l.kind == "Real") if self.linear else None
        self._phases = []
        for p in range(self.period):
            stepping = [io for io in coupling.io if p % io.multiple == 0]
            publishing = [io.index for io in coupling.io if (p + 1) % io.multiple == 0]
            gather = _Gather(coupling, stepping, self.h, ex) if stepping else None
            steps = [(coupling.slaves[io.index], io.multiple) for io in stepping]
            reads = [(i, coupling.slaves[i].read_outputs) for i in publishing]
            self._phases.append((gather, steps, reads))

    def step(self, k: int):
        gather, steps, reads = self._phases[k % self.period]
        tn, hn, div = self._tn, self._hn, self._div
        t = (tn + k * hn) / div
        if gather is not None:
            gather(t)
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


class GaussSeidel(Algorithm):
    """Fixed-step Gauss-Seidel in a given order, with step multiples; linear extrapolation (if
    asked) on the feedback connections only."""

    name = "gauss-seidel"

    def __init__(self, coupling: Coupling, start_time: float, base_step: float, order: Sequence[str],
                 extrapolation: str = "hold", refresh: bool = True, **refresh_options):
        super().__init__(coupling, start_time, base_step, extrapolation, refresh, **refresh_options)
        names = [io.name for io in coupling.io]
        if sorted(order) != sorted(names):
            missing = set(names) - set(order)
            extra = set(order) - set(names)
            raise ValueError("the Gauss-Seidel order must name every component once"
                             + (f"; missing: {', '.join(sorted(missing))}" if missing else "")
                             + (f"; unknown: {', '.join(sorted(extra))}" if extra else ""))
        self.order = list(order)
        rank = {n: r for r, n in enumerate(self.order)}
        ex = None
        if self.linear:
            ex = set(i for i, l in enumerate(coupling.links)
                     if l.kind == "Real" and rank[l.src_component] >= rank[l.dst_component])
        self._entries = []
        for n in self.order:
            io = coupling.io[coupling.index[n]]
            self._entries.append((io.index, io.multiple, coupling.slaves[io.index],
                                  _Gather(coupling, [io], self.h, ex)))

    def step(self, k: int):
        tn, hn, div = self._tn, self._hn, self._div
        t = (tn + k * hn) / div
        linear = self.linear
        for i, m, s, gather in self._entries:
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
            for i, m, s, gather in self._entries:
                if m > 1 and (k + 1) % m == 0:
                    s.read_outputs()
                    if linear:
                        self.published(i, t1)
            self.refresh(k + 1, t1)
        return None

    def describe(self) -> str:
        return f"gauss-seidel, order {', '.join(self.order)}"


# ---- ordering ------------------------------------------------------------------------------------------

def feedback_count(order: Sequence[str], edges: Sequence[tuple[str, str]]) -> int:
    """Number of connections ``(src, dst)`` that run backwards (or to themselves) in ``order``."""
    rank = {n: i for i, n in enumerate(order)}
    return sum(1 for a, b in edges if rank[a] >= rank[b])


def gauss_seidel_order(names: Sequence[str], edges: Sequence[tuple[str, str]], exact_limit: int = 16) -> list[str]:
    """The default Gauss-Seidel order.

    ``names``: components in file order; ``edges``: one ``(source component, destination
    component)`` per connection. Returns an order with the fewest connections running backwards
    (feedback, cut by the one-step delay), and among those the first in file order (the
    lexicographically smallest sequence of file positions); for an acyclic graph that is the
    topological order that keeps file order wherever it can. Exact (dynamic programming over
    subsets) up to ``exact_limit`` components; beyond, a greedy heuristic (Eades-Lin-Smyth).
    """
    n = len(names)
    idx = {nm: i for i, nm in enumerate(names)}
    w = [[0] * n for _ in range(n)]
    for a, b in edges:
        if a != b:
            w[idx[a]][idx[b]] += 1
    if n <= 1:
        return list(names)
    if n > exact_limit:
        return _greedy_order(names, w)
    full = (1 << n) - 1
    # f[mask] = fewest backward connections among the components of ``mask`` placed after all others:
    # placing v first among ``mask`` cuts the connections from v to the components already placed
    # (those not in mask) ... computed with costs relative to the placed set.
    INF = float("inf")
    f = [INF] * (1 << n)
    f[0] = 0
    # cost_to_placed[v][mask]: connections from v into the complement of mask (already placed)
    out_w = [[w[v][u] for u in range(n)] for v in range(n)]
    for mask in range(1, full + 1):
        placed = full ^ mask
        best = INF
        m = mask
        while m:
            low = m & -m
            v = low.bit_length() - 1
            m ^= low
            cost = 0
            p = placed
            row = out_w[v]
            while p:
                lowp = p & -p
                cost += row[lowp.bit_length() - 1]
                p ^= lowp
            val = cost + f[mask ^ low]
            if val < best:
                best = val
        f[mask] = best
    order = []
    mask = full
    while mask:
        placed = full ^ mask
        for v in range(n):
            if not mask >> v & 1:
                continue
            cost = sum(out_w[v][u] for u in range(n) if placed >> u & 1)
            if cost + f[mask ^ (1 << v)] == f[mask]:
                order.append(names[v])
                mask ^= 1 << v
                break
    return order


def _greedy_order(names, w) -> list[str]:
    n = len(names)
    remaining = set(range(n))
    left, right = [], []

    def outdeg(v):
        return sum(w[v][u] for u in remaining if u != v)

    def indeg(v):
        return sum(w[u][v] for u in remaining if u != v)

    while remaining:
        changed = True
        while changed:
            changed = False
            for v in sorted(remaining):
                if indeg(v) == 0:
                    left.append(v)
                    remaining.discard(v)
                    changed = True
                    break
            else:
                for v in sorted(remaining, reverse=True):
                    if outdeg(v) == 0:
                        right.insert(0, v)
                        remaining.discard(v)
                        changed = True
                        break
        if remaining:
            v = max(sorted(remaining), key=lambda x: outdeg(x) - indeg(x))
            left.append(v)
            remaining.discard(v)
    return [names[i] for i in left + right]
