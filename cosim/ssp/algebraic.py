"""Algebraic loops: cycles of connections and direct feedthrough inside FMUs, for the message of an
initialization that does not converge (:class:`cosim.execution.InitializationError`)."""
from __future__ import annotations

__all__ = ["algebraic_loops"]


def algebraic_loops(check) -> list[list[str]]:
    """Cycles of ``component.variable`` through connections and direct feedthrough (output depends on
    input inside an FMU). One cycle per strongly connected component."""
    graph: dict[str, set[str]] = {}
    for link in check.links:
        a = f"{link.src_component}.{link.src.name}"
        b = f"{link.dst_component}.{link.dst.name}"
        graph.setdefault(a, set()).add(b)
        d = check.descriptions[link.dst_component]
        for out in d.outputs:
            deps = out.depends_on
            if deps is None or link.dst.name in deps:
                graph.setdefault(b, set()).add(f"{link.dst_component}.{out.name}")
    # Tarjan, iterative (a chain of many components is deeper than Python's recursion limit):
    # ``work`` holds the vertices being visited with the iterator over their remaining successors.
    index, low, on, stack, sccs = {}, {}, set(), [], []
    for root in sorted(graph):
        if root in index:
            continue
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        work = [(root, iter(sorted(graph.get(root, ()))))]
        while work:
            v, successors = work[-1]
            for w in successors:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:                            # all successors of v done
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[v])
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
