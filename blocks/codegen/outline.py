"""Outlined calls of traced code: a function of the component library traced once on its own
and called from the traced code as one node (:class:`Outliner`), so that a branch or a loop
inside it multiplies none of its callers' paths; written by :mod:`blocks.codegen.flat` as a C
function ``wcm_outline_<k>``.

Units: whatever the traced code computes; this module only records calls.
"""
from __future__ import annotations

from typing import Callable

from .trace import PLACEHOLDER, Graph, Node, bits, explore

__all__ = ["Outliner", "Outlined"]

class Outlined:
    """One specialization of an outlined function: traced once on its own (argument i is the
    C value ``a[i]``), emitted as ``wcm_outline_<k>``; the caller's graph gets a call node
    (status: 0, or 1 + the index of the exception class raised) and one element node per result."""

    def __init__(self, k: int, fn: Callable, keep: list):
        self.k, self.fn, self.keep = k, fn, keep
        self.paths: list = []
        self.shape = None                 # None: a number; int n: a tuple of n numbers
        self.raises: list[type] = []
        self.paths_ok = True
        self.messages: list[str] = []


class _Call:
    """One call of an outlined function (:meth:`Outliner.wrap`): its specialization, its nodes
    (the arguments, the call, its status tests and results, each made when first needed)."""

    __slots__ = ("spec", "actual", "args", "node", "eqs", "result")

    def __init__(self, spec, actual, args):
        self.spec, self.actual, self.node, self.eqs, self.result = spec, actual, None, [], None
        self.args = args          # kept: the key names its objects by their id


def _call_key(v):
    """The part of a call's key for one argument that is not a node or a number: as
    :meth:`Outliner._specialize` sees it (tuples and lists element by element, other objects
    by their id), with each node's id."""
    if isinstance(v, Node):
        return v.id
    if isinstance(v, (tuple, list)):
        return (type(v), tuple(_call_key(e) for e in v))
    if isinstance(v, (int, float, str, bool)) or v is None:
        return ("c", type(v).__name__, bits(v))
    return ("o", id(v))


class Outliner:
    """Replaces functions by outlined calls while tracing (:meth:`wrap`); ``specs`` lists the
    traced specializations, in the order they were made."""

    def __init__(self, graph: Graph):
        self.graph = graph
        self.specs: list[Outlined] = []
        self._cache: dict[tuple, Outlined | None] = {}
        self._calls: dict[tuple, _Call] = {}
        self._count = 0

    def wrap(self, fn: Callable, catch: tuple) -> Callable:
        calls = self._calls

        def call(*args):
            # the same call again (every re-run of a path repeats its calls): its specialization
            # and nodes from the first time, found by the nodes' ids and the numbers' bits
            fast = [fn]
            traced = False
            for a in args:
                t = type(a)
                if t is Node:
                    fast.append(a.id)
                    traced = True
                elif t is float:
                    fast.append(("float", a.hex() if a == a else "nan"))
                elif t is int or t is bool or t is str or a is None:
                    fast.append((t, a))
                else:
                    fast.append(_call_key(a))
                    traced = traced or _contains(a)
            if not traced:
                return fn(*args)
            fast = tuple(fast)
            entry = calls.get(fast)
            if entry is None:
                key, inner, actual = self._specialize(fn, args)
                spec = self._cache.get(key, False)
                if spec is False:
                    spec = self._trace(fn, key, inner, args, catch)
                entry = calls[fast] = _Call(spec, actual, args)
            spec = entry.spec
            if spec is None:              # not outlinable (its results): run inline
                return fn(*args)
            if not spec.paths_ok:         # it always raises
                raise spec.raises[0](PLACEHOLDER.sub("?", spec.messages[0]))
            g = self.graph
            node = entry.node
            if node is None:
                node = entry.node = g.make(f"outline:{spec.k}", tuple(entry.actual), boolean=True)
            # the nodes made in the order the first run made them: each status test, then the results
            eqs = entry.eqs
            for code, exc_type in enumerate(spec.raises, 1):
                if code > len(eqs):
                    eqs.append(node == code)
                if eqs[code - 1]:
                    raise exc_type(PLACEHOLDER.sub("?", spec.messages[code - 1]))
            if entry.result is None:
                entry.result = (g.make("elem", (node, 0)) if spec.shape is None
                                else tuple(g.make("elem", (node, i)) for i in range(spec.shape)))
            return entry.result
        call.__wrapped__ = fn
        return call

    def _specialize(self, fn, args):
        """(cache key, the arguments with every node replaced by a[i], the nodes)."""
        actual: list = []
        keep: list = []

        def walk(v):
            if isinstance(v, Node):
                actual.append(v)
                return ("n",), self.graph.var(f"a[{len(actual) - 1}]")
            if isinstance(v, (tuple, list)):
                parts = [walk(e) for e in v]
                rebuilt = tuple(p[1] for p in parts)
                return (type(v).__name__,) + tuple(p[0] for p in parts), (rebuilt if isinstance(v, tuple)
                                                                          else list(rebuilt))
            if isinstance(v, (int, float, str, bool)) or v is None:
                return ("c", type(v).__name__, bits(v)), v
            keep.append(v)
            return ("o", id(v)), v

        parts = [walk(a) for a in args]
        return (fn, tuple(p[0] for p in parts)), [p[1] for p in parts], actual

    def _trace(self, fn, key, inner, args, catch):
        spec = Outlined(self._count, fn, [a for a in args if not isinstance(a, (Node, tuple, list))])
        self._count += 1

        def run():
            try:
                return ("ok", fn(*inner))
            except catch as exc:
                return ("raise", type(exc), str(exc))

        paths = explore(self.graph, run)
        shapes = set()
        for _, _, result in paths:
            if result[0] == "ok":
                value = result[1]
                if isinstance(value, tuple) and all(isinstance(e, (Node, int, float)) for e in value):
                    shapes.add(len(value))
                elif isinstance(value, (Node, int, float)):
                    shapes.add(None)
                else:
                    shapes.add("other")
            elif result[1] not in spec.raises:
                spec.raises.append(result[1])
                spec.messages.append(result[2])
        if len(shapes) > 1 or "other" in shapes or (not shapes and len(spec.raises) != 1):
            self._cache[key] = None
            return None
        spec.paths_ok = bool(shapes)
        spec.shape = shapes.pop() if shapes else None
        spec.paths = paths
        self.specs.append(spec)
        self._cache[key] = spec
        return spec


def _contains(v) -> bool:
    if isinstance(v, Node):
        return True
    if isinstance(v, (tuple, list)):
        return any(_contains(e) for e in v)
    return False
