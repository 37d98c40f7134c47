"""Symbolic tracing of the blocks' hot-path methods: plain-float Python code run on tracer
values that record an expression graph, every ``if`` on a traced value explored both ways.

* :class:`Node` is a traced double (or, from a comparison, a traced truth value). Arithmetic
  on it records the operation exactly as Python performs it (operand order, grouping; no
  reassociation, no folding), so C code emitted from the graph rounds as the Python code does.
  Nodes are hash-consed per :class:`Graph`: the same operation on the same operands is one node
  (common subexpressions, and the same node on every explored path).
* ``bool(node)`` (an ``if``, ``and``/``or``, ``min``/``max``, a conditional expression) asks the
  active :class:`Explorer`: the first run of a function takes every new decision as True, and
  :func:`explore` runs it again for every untried alternative, so every feasible path is seen
  once. A decision already taken on a path (the same condition node) is answered from the path.
* While tracing, the ``math`` module and the builtins ``float``/``int`` of the block modules are
  replaced by tracing versions (:func:`tracing_modules`): ``math.sqrt(node)`` records a call.
* An f-string of a node (an error message) formats to a placeholder that the C emitter turns
  into the same formatting at run time (:data:`PLACEHOLDER`).

Units: whatever the traced code computes; this module only records operations.
"""
from __future__ import annotations

import contextlib
import math
import re
import sys
from typing import Any, Callable

__all__ = ["Node", "Graph", "Explorer", "explore", "tracing_modules", "GenerationError", "PLACEHOLDER", "bits"]


class GenerationError(RuntimeError):
    """The traced code does something the generator cannot turn into C (the message says what)."""


#: an f-string field of a node inside an error message: \x01<node id>|<format spec>\x02
PLACEHOLDER = re.compile("\x01([0-9]+)\\|([^\x02]*)\x02")

_ACTIVE: list = []          # the (graph, explorer) of the trace running now


def _active():
    if not _ACTIVE:
        raise GenerationError("a traced value was used outside a trace")
    return _ACTIVE[-1]


class Graph:
    """The hash-consed nodes of one generated function (shared by all its paths)."""

    def __init__(self):
        self.nodes: list[Node] = []
        self._consed: dict[tuple, Node] = {}
        self._vars: dict[tuple, Node] = {}     # var(): the same nodes as make's, found quicker

    def make(self, op: str, args: tuple, boolean: bool = False) -> "Node":
        # the hot path of every trace (each pass of a traced loop re-makes its nodes): a plain loop,
        # not a generator expression
        key = [op, boolean]
        for a in args:
            t = type(a)
            if t is Node:
                key.append(a.id)
            elif t is float:             # bits inlined
                key.append(("float", a.hex() if a == a else "nan"))
            else:
                key.append((t.__name__, bits(a)))
        key = tuple(key)
        node = self._consed.get(key)
        if node is None:
            node = self._add(key, op, args, boolean)
        return node

    def _add(self, key: tuple, op: str, args: tuple, boolean: bool) -> "Node":
        node = Node(self, op, args, boolean, len(self.nodes))
        self.nodes.append(node)
        self._consed[key] = node
        return node

    def var(self, text: str, boolean: bool = False) -> "Node":
        """A value read from the instance or an argument: ``text`` is its C expression."""
        node = self._vars.get((text, boolean))
        if node is None:
            node = self._vars[(text, boolean)] = self.make("var", (text,), boolean)
        return node


def bits(v):
    """A number as a key that tells every double apart (-0.0 from 0.0; every NaN one key)."""
    if isinstance(v, float):
        return v.hex() if not math.isnan(v) else "nan"
    return v


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) or isinstance(v, bool)


def _binary(op: str, swap: bool, boolean: bool):
    """The method of a binary operator (``swap``: the reflected one) or, ``boolean``, a
    comparison: a node or a float operand looked up in the graph's table at once (the key
    :meth:`Graph.make` makes), anything else through :meth:`Node._bin` / :meth:`Node._cmp`."""
    slow = "_cmp" if boolean else "_bin"

    def method(self, o):
        t = type(o)
        if t is Node:
            k = o.id
        elif t is float:
            k = ("float", o.hex() if o == o else "nan")
        else:
            return getattr(self, slow)(op, o, swap)
        key = (op, boolean, k, self.id) if swap else (op, boolean, self.id, k)
        g = self.graph
        node = g._consed.get(key)
        if node is None:
            node = g._add(key, op, (o, self) if swap else (self, o), boolean)
        return node
    return method


class Node:
    """A traced value (see the module docstring). ``op``: "var", "const" (never: Python numbers
    stay operands), an operator ("+", "-", "*", "/", "neg", "pow", "<", "<=", "==", "not"), or
    "call:<libm function>"; ``args``: Nodes or Python numbers; ``boolean``: a truth value."""

    __slots__ = ("graph", "op", "args", "boolean", "id")

    def __init__(self, graph, op, args, boolean, id_):
        self.graph, self.op, self.args, self.boolean, self.id = graph, op, args, boolean, id_

    # ------------------------------------------------------------ arithmetic
    def _bin(self, op, other, swap=False):
        if isinstance(other, (Node, float)):
            pass
        elif _num(other):
            other = float(other) if isinstance(other, bool) else other
        else:
            return NotImplemented
        args = (other, self) if swap else (self, other)
        return self.graph.make(op, args)

    __add__ = _binary("+", False, False)
    __radd__ = _binary("+", True, False)
    __sub__ = _binary("-", False, False)
    __rsub__ = _binary("-", True, False)
    __mul__ = _binary("*", False, False)
    __rmul__ = _binary("*", True, False)
    __truediv__ = _binary("/", False, False)
    __rtruediv__ = _binary("/", True, False)
    __pow__ = _binary("pow", False, False)
    __rpow__ = _binary("pow", True, False)
    def __neg__(self): return self.graph.make("neg", (self,))
    def __pos__(self): return self
    def __abs__(self): return self.graph.make("call:fabs", (self,))

    # ------------------------------------------------------------ comparisons
    def _cmp(self, op, other, swap=False):
        if not (isinstance(other, Node) or _num(other)):
            return NotImplemented
        a, b = (other, self) if swap else (self, other)
        return self.graph.make(op, (a, b), boolean=True)

    __lt__ = _binary("<", False, True)
    __le__ = _binary("<=", False, True)
    __gt__ = _binary("<", True, True)      # a > b is b < a, NaN included
    __ge__ = _binary("<=", True, True)

    def __eq__(self, o):
        if isinstance(o, str):
            raise GenerationError("a traced number compared with a string")
        return self._cmp("==", o)

    def __ne__(self, o):
        eq = self.__eq__(o)
        return NotImplemented if eq is NotImplemented else self.graph.make("not", (eq,), boolean=True)

    __hash__ = object.__hash__

    def __bool__(self):
        if self.boolean:
            if not _ACTIVE:
                _active()
            ex = _ACTIVE[-1][1]
            known = ex._known.get(self.id)        # a decision taken before on this path
            return ex.decide(self) if known is None else known
        return _active()[1].decide(self.graph.make("not", (self.graph.make("==", (self, 0.0), True),), True))

    # ------------------------------------------------------------ conversions
    def __float__(self):
        raise GenerationError("float() of a traced value outside the traced modules")

    def __index__(self):
        raise GenerationError("a traced value used as an index or int")

    def __format__(self, spec):
        return f"\x01{self.id}|{spec}\x02"

    def __repr__(self):
        if _ACTIVE:
            return self.__format__("")
        return f"Node({self.op}, #{self.id})"

    __str__ = __repr__


# ---------------------------------------------------------------------------- paths
class Explorer:
    """The decisions of one run: ``prefix`` answers the first decisions, every later new one is
    True; :attr:`decisions` lists (condition node, answer) in the order they were asked."""

    def __init__(self, prefix: tuple):
        self.prefix = prefix
        self.decisions: list[tuple[Node, bool]] = []
        self.answers: list[bool] = []          # the answers of :attr:`decisions`
        self._known: dict[int, bool] = {}

    def decide(self, cond: Node) -> bool:
        if cond.op == "not":
            return not self.decide(cond.args[0])
        known = self._known.get(cond.id)
        if known is not None:
            return known
        i = len(self.decisions)
        if i >= MAX_DECISIONS:
            raise PathLimit(f"generated code: a traced loop ran past {MAX_DECISIONS} decisions")
        answer = self.prefix[i] if i < len(self.prefix) else True
        self.decisions.append((cond, answer))
        self.answers.append(answer)
        self._known[cond.id] = answer
        return answer


#: the most paths one function may have (a guard against an explosion of the path count)
MAX_PATHS = 20000
#: the most decisions one path may take: a loop whose end the trace cannot decide (its bound is
#: a traced value) is followed this far; beyond, the path ends in an error of the generated code
#: (the block's own loops end far earlier: the relief valve's bracket doubling within about 50
#: iterations, brentq and the phase-(c) iteration within their iteration limits)
MAX_DECISIONS = 1000


class PathLimit(ArithmeticError):
    """A path ran past :data:`MAX_DECISIONS` (its outcome is an error of the generated code)."""


def explore(graph: Graph, fn: Callable[[], Any], catch: tuple = ()) -> list[tuple[list, str, Any]]:
    """Run ``fn`` on every path: [(decisions, "ok" or "error", result or message)].
    ``catch``: exception types that end a path with their message (the blocks' errors)."""
    out = []
    todo = [()]
    while todo:
        prefix = todo.pop()
        ex = Explorer(prefix)
        _ACTIVE.append((graph, ex))
        try:
            try:
                result = ("ok", fn())
            except PathLimit as exc:
                result = ("error", str(exc))
            except catch as exc:
                result = ("error", str(exc))
        finally:
            _ACTIVE.pop()
        out.append((ex.decisions, *result))
        answers = tuple(ex.answers)
        for i in range(len(prefix), len(ex.decisions)):
            todo.append(answers[:i] + (False,))
        if len(out) > MAX_PATHS:
            raise GenerationError(f"more than {MAX_PATHS} paths")
    return out


# ---------------------------------------------------------------------------- the modules
def _call(name: str, real: Callable, boolean: bool = False) -> Callable:
    def traced(*args):
        if any(isinstance(a, Node) for a in args):
            graph = next(a.graph for a in args if isinstance(a, Node))
            return graph.make(f"call:{name}", tuple(args), boolean)
        return real(*args)
    traced.__name__ = name
    return traced


class _TracingMath:
    """``math`` for traced code: the libm functions record calls on nodes."""

    pi = math.pi
    e = math.e
    inf = math.inf
    nan = math.nan

    def __getattr__(self, name):
        raise GenerationError(f"math.{name} is not supported by the C generator")


for _name in ("sqrt", "exp", "log", "log1p", "expm1", "sin", "cos", "tan", "atan", "atan2", "tanh",
              "sinh", "cosh", "asin", "acos", "hypot", "copysign", "fabs", "cbrt"):
    if hasattr(math, _name):
        setattr(_TracingMath, _name, staticmethod(_call(_name, getattr(math, _name))))
_TracingMath.isfinite = staticmethod(_call("isfinite", math.isfinite, boolean=True))
_TracingMath.isnan = staticmethod(_call("isnan", math.isnan, boolean=True))
_TracingMath.pow = staticmethod(_call("pow", math.pow))


def _traced_float(v=0.0):
    return v if isinstance(v, Node) else float(v)


def _traced_int(v=0, *args):
    if isinstance(v, Node):
        return v.graph.make("call:trunc", (v,))
    return int(v, *args)


@contextlib.contextmanager
def tracing_modules(prefixes=("blocks.library.", "blocks.system", "blocks.kernels", "blocks.stepper"),
                    outliner=None, outlined: tuple = (), catch: tuple = ()):
    """Replace ``math`` and the builtins ``float``/``int`` in the modules named ``prefix*``, and
    the functions and methods ``outlined`` (module-level functions: in every such module that
    holds them; methods: on their class) by the calls of ``outliner`` (a
    :class:`blocks.codegen.outline.Outliner`) (exceptions ``catch``
    become the call's status)."""
    fake = _TracingMath()
    saved = []
    wrapped = {id(f): outliner.wrap(f, catch) for f in outlined} if outliner else {}
    for name, module in list(sys.modules.items()):
        if module is None or not any(name.startswith(p) for p in prefixes):
            continue
        ns = vars(module)
        saved.append((ns, {k: ns.get(k, _MISSING) for k in ("math", "float", "int")}))
        if ns.get("math") is math:
            ns["math"] = fake
        ns["float"] = _traced_float
        ns["int"] = _traced_int
        for k, v in list(ns.items()):
            if callable(v) and id(v) in wrapped and k not in ("math", "float", "int"):
                saved[-1][1][k] = v
                ns[k] = wrapped[id(v)]
            elif isinstance(v, type) and v.__module__ == name:
                for attr, f in list(vars(v).items()):
                    if id(f) in wrapped:
                        saved.append((v, {attr: f}))
                        setattr(v, attr, wrapped[id(f)])
    try:
        yield
    finally:
        for ns, old in saved:
            for k, v in old.items():
                if isinstance(ns, type):
                    setattr(ns, k, v)
                elif v is _MISSING:
                    ns.pop(k, None)
                else:
                    ns[k] = v


_MISSING = object()


# ---------------------------------------------------------------------------- branch-free helpers
def select(cond, a, b):
    """``a if cond else b`` without a decision when ``cond`` is traced (C: ``cond ? a : b``;
    both sides are computed, so they must be free of side effects)."""
    if not isinstance(cond, Node):
        return a if cond else b
    if not isinstance(a, Node) and not isinstance(b, Node) and bits(a) == bits(b):
        return a
    return cond.graph.make("select", (cond, a, b))


def both(a, b):
    """``a and b`` of truth values without a decision (C: ``a && b``; both evaluated)."""
    if not isinstance(a, Node) and not isinstance(b, Node):
        return bool(a) and bool(b)
    if not isinstance(a, Node):
        return b if a else False
    if not isinstance(b, Node):
        return a if b else False
    return a.graph.make("and", (a, b), boolean=True)


def either(a, b):
    """``a or b`` of truth values without a decision (C: ``a || b``)."""
    if not isinstance(a, Node) and not isinstance(b, Node):
        return bool(a) or bool(b)
    if not isinstance(a, Node):
        return True if a else b
    if not isinstance(b, Node):
        return True if b else a
    return a.graph.make("or", (a, b), boolean=True)

