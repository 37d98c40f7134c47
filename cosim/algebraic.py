"""Algebraic loops: cycles of connections and direct feedthrough inside FMUs, for the message of an
initialization that does not converge (:class:`cosim.execution.InitializationError`)."""
from __future__ import annotations

import sys

__all__ = ["algebraic_loops"]


def algebraic_loops(check) -> list[list[str]]:
    """Cycles of ``component.variable`` through connections and direct feedthrough (output depends on
    input inside an FMU). One cycle per strongly connected component."""
    graph: dict[str, set[str]] = {}
    for l in check.links:
        a = f"{l.src_component}.{l.src.name}"
        b = f"{l.dst_component}.{l.dst.name}"
        graph.setdefault(a, set()).add(b)
        d = check.descriptions[l.dst_component]
        for out in d.outputs:
            deps = out.depends_on
            if deps is None or l.dst.name in deps:
                graph.setdefault(b, set()).add(f"{l.dst_component}.{out.name}")
    # Tarjan
    index, low, on, stack, sccs = {}, {}, set(), [], []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                sccs.append(set(comp))

    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 10000))
    try:
        for v in sorted(graph):
            if v not in index:
                strong(v)
    finally:
        sys.setrecursionlimit(old)
    cycles = []
    for scc in sccs:
        start = min(scc)
        parent = {start: None}
        queue = [start]
        end = None
        while queue and end is None:
            v = queue.pop(0)
            for w in sorted(graph.get(v, ())):
                if w == start:
                    end = v
                    break
                if w in scc and w not in parent:
                    parent[w] = v
                    queue.append(w)
        path = []
        v = end
        while v is not None:
            path.append(v)
            v = parent[v]
        cycles.append(path[::-1])
    return cycles
