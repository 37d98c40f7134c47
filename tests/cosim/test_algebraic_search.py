"""cosim.ssp.algebraic.algebraic_loops: the loop search is iterative (no recursion limit) and gives the
cycles the recursive Tarjan search gave, in the same order.

The reference is the recursive search as it was (kept here as the oracle, with its recursion
limit raised for the small graphs it is given)."""
import sys
from types import SimpleNamespace

from hypothesis import given, settings, strategies as st

from cosim.ssp.algebraic import algebraic_loops


def recursive_reference(graph: dict[str, set[str]]) -> list[list[str]]:
    """The recursive search of cosim/ssp/algebraic.py before it was made iterative (same graph input)."""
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

    for v in sorted(graph):
        if v not in index:
            strong(v)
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


def check_of(edges: list[tuple[int, int]], feedthrough: dict[int, bool], n: int):
    """A SystemCheck-like object: components C0..Cn-1 with input u and output y; connection
    Ci.y -> Cj.u per edge; y depends directly on u where ``feedthrough[i]`` (else on nothing).
    Returns (check, graph) with the graph algebraic_loops builds from it."""
    var = {name: SimpleNamespace(name=name) for name in ("u", "y")}
    links = [SimpleNamespace(src_component=f"C{i}", src=var["y"], dst_component=f"C{j}", dst=var["u"])
             for i, j in edges]
    descriptions = {f"C{i}": SimpleNamespace(outputs=[SimpleNamespace(name="y", depends_on=("u",) if feedthrough.get(i)
                                                                       else ())]) for i in range(n)}
    graph: dict[str, set[str]] = {}
    for i, j in edges:
        graph.setdefault(f"C{i}.y", set()).add(f"C{j}.u")
        if feedthrough.get(j):
            graph.setdefault(f"C{j}.u", set()).add(f"C{j}.y")
    return SimpleNamespace(links=links, descriptions=descriptions), graph


def test_a_ring_of_20000_feedthrough_components_is_one_loop():
    """C0 -> C1 -> ... -> C19999 -> C0, each with y depending on u: one loop through all 40,000
    variables; the recursive search exceeded the recursion limit here (RecursionError)."""
    n = 20_000
    edges = [(i, (i + 1) % n) for i in range(n)]
    check, _ = check_of(edges, {i: True for i in range(n)}, n)
    limit = sys.getrecursionlimit()
    loops = algebraic_loops(check)
    assert sys.getrecursionlimit() == limit
    # the cycle starts at the smallest name, "C0.u", and follows the ring
    expected = [v for i in range(n) for v in (f"C{i}.u", f"C{i}.y")]
    assert loops == [expected]


def test_a_chain_of_20000_components_without_a_loop_has_none():
    n = 20_000
    check, _ = check_of([(i, i + 1) for i in range(n - 1)], {i: True for i in range(n)}, n)
    assert algebraic_loops(check) == []


def test_two_loops_and_a_component_without_feedthrough():
    """C0 <-> C1 (both feedthrough) is a loop; C2 <-> C3 is none as C3 has no feedthrough."""
    check, _ = check_of([(0, 1), (1, 0), (2, 3), (3, 2)], {0: True, 1: True, 2: True}, 4)
    assert algebraic_loops(check) == [["C0.u", "C0.y", "C1.u", "C1.y"]]


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 9).flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=25),
    st.dictionaries(st.integers(0, n - 1), st.booleans()))))
def test_same_cycles_in_the_same_order_as_the_recursive_search(case):
    n, edges, feedthrough = case
    check, graph = check_of(edges, feedthrough, n)
    assert algebraic_loops(check) == recursive_reference(graph)
