"""C code from the explored paths of a traced function (:mod:`blocks.codegen.trace`).

The paths of a function form a decision tree (each path: the conditions it met, in order, and
its outcome); :func:`decision_tree` builds it and :class:`CFunction` writes it as ``if``
blocks: in a function whose outcomes all return, one side of a decision in braces and the other
after it at the same level, each side a shared function of :mod:`blocks.codegen.helpers` where
it is not small (the same subtree elsewhere calls the same function); otherwise nested
``if``/``else``. A node is computed once per scope, into a ``const`` temporary, just
before its first use there, with its operands in Python's order and grouping (every binary
operation parenthesized): with floating-point contraction off, the C code rounds as the traced
Python code does, operation for operation. An outcome is written by a callback (the leaf
writer): the values it assigns are computed into temporaries first and assigned afterwards,
so an outcome that reads and writes the same instance field reads the old value, as Python.

An error outcome (a :class:`blocks.core.BlockError` on that path) becomes
``return wc_errorf(msg, n, template, nargs, args)``: the message with every traced number in
it (an f-string field) formatted at run time as Python formats it (see ``wc_runtime.c``).
"""
from __future__ import annotations

import math
from typing import Callable

from .helpers import Helpers
from .trace import PLACEHOLDER, GenerationError, Node

__all__ = ["decision_tree", "CFunction", "c_literal", "c_string"]


class Leaf:
    """The outcome of one path: ``status`` "ok" or "error", ``result`` (value or message)."""

    __slots__ = ("status", "result")

    def __init__(self, status, result):
        self.status, self.result = status, result


class Branch:
    __slots__ = ("cond", "yes", "no")

    def __init__(self, cond):
        self.cond, self.yes, self.no = cond, None, None


def decision_tree(paths):
    """The decision tree of ``paths`` ([(decisions, status, result)] from :func:`trace.explore`)."""
    root = None
    for decisions, status, result in paths:
        if not decisions:
            if root is not None:
                raise GenerationError("two paths without decisions")
            root = Leaf(status, result)
            continue
        if root is None:
            root = Branch(decisions[0][0])
        node = root
        for i, (cond, answer) in enumerate(decisions):
            if not isinstance(node, Branch) or node.cond is not cond:
                raise GenerationError("paths disagree on a decision (the traced code is not deterministic)")
            last = i == len(decisions) - 1
            child = node.yes if answer else node.no
            if last:
                if child is not None:
                    raise GenerationError("a path was explored twice")
                child = Leaf(status, result)
            elif child is None:
                child = Branch(decisions[i + 1][0])
            if answer:
                node.yes = child
            else:
                node.no = child
            node = child
    return root


def c_literal(v) -> str:
    """A Python number as a C double literal that parses to the same double."""
    if isinstance(v, bool):
        return "1.0" if v else "0.0"
    v = float(v)
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "INFINITY" if v > 0 else "(-INFINITY)"
    text = repr(v)
    return f"({text})" if text.startswith("-") else text


def c_string(s: str) -> str:
    """``s`` as a C string literal (UTF-8 bytes, octal escapes outside printable ASCII)."""
    out = []
    for b in s.encode("utf-8"):
        c = chr(b)
        if c in '"\\':
            out.append("\\" + c)
        elif 32 <= b < 127:
            out.append(c)
        else:
            out.append(f"\\{b:03o}")
    return '"' + "".join(out) + '"'


_BINARY = {"+": "+", "-": "-", "*": "*", "/": "/", "<": "<", "<=": "<=", "==": "=="}


class _Scope:
    def __init__(self, parent=None):
        self.done = set(parent.done) if parent else set()


class CFunction:
    """Writes one function body from its decision tree; ``leaf(writer, leaf_outcome)`` returns
    the C lines of an outcome, using ``writer.value(v)`` for the C expression of a value.

    ``helpers``, ``params`` (the function's parameter list) and ``args`` (the same as call
    arguments): where given, every subtree of a function whose outcomes all return (or go to
    their label) is written as a shared function of :class:`Helpers` (see there), unless small."""

    def __init__(self, indent: str = "    ", result_sizes: dict | None = None, helpers: Helpers | None = None,
                 params: str = "", args: str = "", _parent: "CFunction | None" = None):
        self.indent = indent
        #: "outline:<k>" -> the number of results of that outlined function
        self.result_sizes = result_sizes or {}
        self.helpers, self.params, self.args = helpers, params, args
        self.lines: list[str] = []
        self._scope = _Scope()
        self._depth = 1
        self._parent = _parent
        self._names: dict[int, str] = {}          # canonical names (a subtree's writer)
        self._pnames: dict[int, str] = {}         # node id -> "p[i]" (values from the callers)
        self.pargs: list[str] = []                # the caller's expression of each p[i]
        #: the node ids the callers have (each caller's scope and parameters when this subtree's
        #: writer was made: a caller does not compute while its subtree is written)
        self._callers: set[int] = set()
        if _parent is not None:
            self._callers = set(_parent._callers)
            self._callers |= _parent._scope.done
            self._callers.update(_parent._pnames)
        #: the labels the outcomes written here go to (``goto``: the blocks of ``wcm_initial``)
        self.labels: set[str] = set()

    def _line(self, text: str) -> None:
        if text.startswith("goto "):
            self.labels.add(text[5:-1])
        self.lines.append(self.indent * self._depth + text)

    # ------------------------------------------------------------ names
    def _suffix(self, node) -> str:
        if self._parent is None:
            return str(node.id)
        name = self._names.get(node.id)
        if name is None:
            name = self._names[node.id] = str(len(self._names))
        return name

    def _from_callers(self, v) -> bool:
        """``v`` was computed by a caller of this subtree's function (it becomes a ``p[i]``); an
        outlined call's result element counts when the call was."""
        callers = self._callers
        return v.id in callers or (v.op == "elem" and v.args[0].id in callers)

    def has(self, v) -> bool:
        """``v`` is computed here (in the current scope) or by a caller of this subtree."""
        return v.id in self._scope.done or v.id in self._pnames or self._from_callers(v)

    def _param(self, v) -> str:
        name = self._pnames.get(v.id)
        if name is None:
            outer = self._parent.value(v)     # an element of the callers' result array: read there
            name = self._pnames[v.id] = f"p[{len(self.pargs)}]"
            self.pargs.append(outer)
        return name

    def value(self, v) -> str:
        """The C expression of ``v`` (a Node or a Python number) in the current scope, computing
        the nodes it needs into temporaries first."""
        if not isinstance(v, Node):
            return c_literal(v)
        if v.op == "var":
            return v.args[0]
        if v.id in self._scope.done:
            return f"{'b' if v.boolean else 't'}{self._suffix(v)}"
        if self._from_callers(v) or v.id in self._pnames:
            return self._param(v)
        # operands first (iteratively: traced loops make deep graphs)
        stack = [v]
        while stack:
            node = stack[-1]
            pending = [a for a in node.args if isinstance(a, Node) and a.op != "var" and not self.has(a)]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            if node.id in self._scope.done:
                continue
            name = self._suffix(node)
            if node.op == "elem":
                self._line(f"const double t{name} = o{self._suffix(node.args[0])}[{node.args[1]}];")
                self._scope.done.add(node.id)
                continue
            args = [self.value(a) for a in node.args]
            kind = "int" if node.boolean else "double"
            if node.op.startswith("outline:"):
                self._line(f"double o{name}[{self.result_sizes.get(node.op, 1)}];")
                call = f"wcm_outline_{node.op[8:]}(w, (const double[]){{{', '.join(args)}}}, o{name})"
                self._line(f"const int b{name} = {call}; (void)b{name};")
            elif node.op == "select" and not node.boolean:
                self._line(f"const double t{name} = {_form(node.op, args)};")
            else:
                self._line(f"const {kind} {'b' if node.boolean else 't'}{name} = {_form(node.op, args)};")
            self._scope.done.add(node.id)
        return self.value(v)

    def message(self, text: str) -> tuple[str, list[str]]:
        """(C template, C argument expressions) of an error message with placeholders."""
        args: list[str] = []
        graph_nodes = {}

        def field(m):
            node_id, spec = int(m.group(1)), m.group(2)
            graph_nodes.setdefault(node_id, len(args))
            args.append(f"@{node_id}")
            return f"\x01{len(args) - 1}|{spec}\x02"

        template = PLACEHOLDER.sub(field, text)
        return template, args

    def emit(self, tree, leaf: Callable, all_return: bool = False) -> list[str]:
        """The lines of ``tree``; ``all_return``: every outcome's lines end in a return (else
        only an error's)."""
        self._all_return = all_return
        self._emit(tree, leaf)
        return self.lines

    def _emit(self, tree, leaf) -> None:
        if isinstance(tree, Leaf):
            for line in leaf(self, tree):
                self._line(line)
            return
        if tree.yes is None or tree.no is None:
            raise GenerationError("a decision with an unexplored side")
        cond = self.value(tree.cond)
        outer = self._scope
        if self._all_return:
            # every side ends in a return: no else, the other side follows at this level (traced
            # loops make long chains of decisions); each side a shared function where it is one
            self._line(f"if ({cond}) {{")
            self._depth += 1
            self._scope = _Scope(outer)
            self._side(tree.yes, leaf)
            self._depth -= 1
            self._scope = outer
            self._line("}")
            self._side(tree.no, leaf)
            return
        # a side that is an error leaf (it returns) needs no else: the other side follows at this
        # level
        for side, other, test in ((tree.yes, tree.no, cond), (tree.no, tree.yes, f"!{cond}")):
            if isinstance(side, Leaf) and side.status == "error":
                self._line(f"if ({test}) {{")
                self._depth += 1
                self._scope = _Scope(outer)
                self._emit(side, leaf)
                self._depth -= 1
                self._scope = outer
                self._line("}")
                self._emit(other, leaf)
                return
        self._line(f"if ({cond}) {{")
        self._depth += 1
        self._scope = _Scope(outer)
        self._emit(tree.yes, leaf)
        self._depth -= 1
        self._line("} else {")
        self._depth += 1
        self._scope = _Scope(outer)
        self._emit(tree.no, leaf)
        self._depth -= 1
        self._scope = outer
        self._line("}")

    def _side(self, tree, leaf) -> None:
        """One side of a decision of an all-return function: a call of its shared function, or
        (small, or no helpers) its lines here."""
        if self.helpers is None:
            self._emit(tree, leaf)
            return
        sub = CFunction(self.indent, self.result_sizes, self.helpers, self.params, self.args, _parent=self)
        sub.emit(tree, leaf, all_return=True)
        if len(sub.lines) <= Helpers.SMALL and not self.helpers.known(self.params, sub.lines, sub.labels):
            self._emit(tree, leaf)
            return
        k = self.helpers.call(self.params, sub.lines, sub.labels)
        p = f"(const double[]){{{', '.join(sub.pargs)}}}" if sub.pargs else "0"
        call = f"wcm_sub_{k}({self.args}, {p})"
        if not sub.labels:
            self._line(f"return {call};")
        elif self._parent is not None:           # a shared function: its outcomes return WC_OK
            self.labels |= sub.labels
            self._line(f"return {call};")
        else:
            self._line(f"{{ const int s_ = {call}; if (s_ != WC_OK) return s_; }}")
            self._line(f"goto {next(iter(sub.labels))};")


def _form(op: str, args: list[str]) -> str:
    if op in _BINARY:
        return f"({args[0]} {_BINARY[op]} {args[1]})"
    if op == "neg":
        return f"(-{args[0]})"
    if op == "not":
        return f"(!{args[0]})"
    if op == "and":
        return f"({args[0]} && {args[1]})"
    if op == "or":
        return f"({args[0]} || {args[1]})"
    if op == "select":
        return f"({args[0]} ? {args[1]} : {args[2]})"
    if op == "pow":
        return f"pow({args[0]}, {args[1]})"
    if op.startswith("call:"):
        return f"{op[5:]}({', '.join(args)})"
    raise GenerationError(f"no C form for the operation {op!r}")
