"""The default Gauss-Seidel order: the fewest feedback connections, ties in file order."""
from __future__ import annotations

from typing import Sequence

__all__ = ["gauss_seidel_order", "feedback_count"]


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
