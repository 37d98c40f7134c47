"""Gauss-Seidel ordering and the step-multiple schedule."""
import itertools

import numpy as np
import pytest

from cfmu_build import chain_system, gain_loop_system

from cosim import Execution, gauss_seidel_order, run
from cosim.algorithm import feedback_count


def test_acyclic_is_topological_with_file_order_ties():
    names = ["D", "C", "B", "A"]
    edges = [("A", "B"), ("B", "C"), ("A", "D")]
    assert gauss_seidel_order(names, edges) == ["A", "D", "B", "C"]
    assert gauss_seidel_order(["X", "Y", "Z"], []) == ["X", "Y", "Z"]


def _brute(names, edges):
    best = None
    for perm in itertools.permutations(range(len(names))):
        order = [names[i] for i in perm]
        key = (feedback_count(order, edges), perm)
        if best is None or key < best[0]:
            best = (key, order)
    return best[1]


@pytest.mark.parametrize("seed", range(6))
def test_fewest_feedback_edges_exact(seed):
    rng = np.random.default_rng(seed)
    names = [f"N{i}" for i in range(6)]
    edges = [(names[a], names[b]) for a, b in rng.integers(0, 6, size=(12, 2)) if a != b]
    order = gauss_seidel_order(names, edges)
    assert order == _brute(names, edges)


def test_downshift_graph():
    """The connection table of ARCHITECTURE.md (one edge per signal)."""
    names = ["ShiftController", "HydraulicUnit", "Gearset", "Vehicle", "Motor"]
    sig = {("ShiftController", "HydraulicUnit"): 1, ("HydraulicUnit", "Gearset"): 2,
           ("HydraulicUnit", "ShiftController"): 4, ("Gearset", "ShiftController"): 2, ("Gearset", "Motor"): 2,
           ("Motor", "Gearset"): 1, ("Motor", "ShiftController"): 2, ("Gearset", "Vehicle"): 1,
           ("Vehicle", "Gearset"): 2, ("Vehicle", "ShiftController"): 2}
    edges = [e for e, n in sig.items() for _ in range(n)]
    order = gauss_seidel_order(names, edges)
    assert feedback_count(order, edges) == 3
    assert order == _brute(names, edges) == ["HydraulicUnit", "Vehicle", "Gearset", "Motor", "ShiftController"]
    assert feedback_count(names, edges) == 13     # the order ARCHITECTURE.md names


def test_large_graph_uses_the_heuristic():
    names = [f"C{i}" for i in range(30)]
    edges = [(names[i], names[i + 1]) for i in range(29)] + [(names[29], names[0])]
    order = gauss_seidel_order(names, edges)
    assert sorted(order) == sorted(names) and feedback_count(order, edges) == 1


def test_step_multiple_schedule(c_fmus):
    s = chain_system(c_fmus, stop_time=0.012)
    s.component("G").step_size_hint = 3e-3
    s.component("H").step_size_hint = 4e-3
    ex = Execution(s, record=["A.x", "G.y", "H.y"], feedthrough="none")
    ex.prepare()
    assert ex.algorithm.period == 12
    r = ex.run()
    # G steps at 0, 3, 6, 9 ms, each time fed A.x of that instant; its output is published at the end
    g = r["G.y"]
    a = r["A.x"]
    for k in range(13):
        last = (k // 3) * 3                      # latest G communication point <= k
        expected = 3.0 * a[last - 3] if last >= 3 else 3.0 * a[0]
        assert g[k] == pytest.approx(expected, rel=1e-14), k


def test_gauss_seidel_with_multiples_feeds_fresh_values(c_fmus):
    s = chain_system(c_fmus, stop_time=0.01)
    r = run(s, algorithm="gauss-seidel", record=["A.x", "G.y"], feedthrough="none")
    # G (every 2 steps) follows A in the order: it takes A.x just produced at t + h, publishes at once
    assert r["G.y"][1] == pytest.approx(3.0 * r["A.x"][1])
    assert r["G.y"][2] == pytest.approx(3.0 * r["A.x"][1])
    assert r["G.y"][3] == pytest.approx(3.0 * r["A.x"][3])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_feedthrough_refresh_gives_the_outputs_of_the_instant(c_fmus, algorithm):
    """With the refresh, a direct-feedthrough output published at a communication
    point is computed from the inputs of that point, and held until the component's next one."""
    s = chain_system(c_fmus, stop_time=0.012)
    s.component("G").step_size_hint = 3e-3
    r = run(s, algorithm=algorithm, record=["A.x", "G.y"], feedthrough="refresh")
    g, a = r["G.y"], r["A.x"]
    for k in range(13):
        last = (k // 3) * 3
        assert g[k] == pytest.approx(3.0 * a[last], rel=1e-14), k


def test_feedthrough_refresh_solves_an_algebraic_loop_to_its_tolerance(c_fmus):
    """libcosim's initialization leaves the loop unsolved; the refresh at the first communication
    point iterates it to the tolerance, or stops after the bound of sweeps."""
    def y1(**kw):
        r = run(gain_loop_system(c_fmus), record=["G1.y"], feedthrough="refresh", initialization="libcosim", **kw)
        return r["G1.y"]
    assert abs(y1(feedthrough_sweeps=1)[0] - 4.0) > 0.1          # initialization did not solve it
    assert y1(feedthrough_tolerance=1e-13)[1] == pytest.approx(4.0, rel=1e-11)
    loose = y1(feedthrough_tolerance=1e-3)[1]
    assert 1e-6 < abs(loose - 4.0) < 1e-2                        # stopped at the tolerance, not exact
    # one sweep: one contraction by 0.5 from the unsolved initial value
    first, one = y1(feedthrough_sweeps=1)[:2]
    assert one - 4.0 == pytest.approx(0.5 * (first - 4.0), rel=1e-9)
