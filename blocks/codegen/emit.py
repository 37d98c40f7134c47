"""C code from the explored paths of a traced function (:mod:`blocks.codegen.trace`).

The paths of a function form a decision tree (each path: the conditions it met, in order, and
its outcome); :func:`decision_tree` builds it and :class:`CFunction` writes it as nested
``if``/``else`` blocks. A node is computed once per scope, into a ``const`` temporary, just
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
    the C lines of an outcome, using ``writer.value(v)`` for the C expression of a value."""

    def __init__(self, indent: str = "    ", result_sizes: dict | None = None):
        self.indent = indent
        #: "outline:<k>" -> the number of results of that outlined function
        self.result_sizes = result_sizes or {}
        self.lines: list[str] = []
        self._scope = _Scope()
        self._depth = 1

    def _line(self, text: str) -> None:
        self.lines.append(self.indent * self._depth + text)

    def value(self, v) -> str:
        """The C expression of ``v`` (a Node or a Python number) in the current scope, computing
        the nodes it needs into temporaries first."""
        if not isinstance(v, Node):
            return c_literal(v)
        if v.op == "var":
            return v.args[0]
        name = f"{'b' if v.boolean else 't'}{v.id}"
        if v.id in self._scope.done:
            return name
        # operands first (iteratively: traced loops make deep graphs)
        stack = [v]
        while stack:
            node = stack[-1]
            pending = [a for a in node.args if isinstance(a, Node) and a.op != "var"
                       and a.id not in self._scope.done]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            if node.id in self._scope.done:
                continue
            args = [self.value(a) for a in node.args]
            kind = "int" if node.boolean else "double"
            if node.op.startswith("outline:"):
                self._line(f"double o{node.id}[{self.result_sizes.get(node.op, 1)}];")
                call = f"wcm_outline_{node.op[8:]}(w, (const double[]){{{', '.join(args)}}}, o{node.id})"
                self._line(f"const int b{node.id} = {call}; (void)b{node.id};")
            elif node.op == "select" and not node.boolean:
                self._line(f"const double t{node.id} = {_form(node.op, args)};")
            elif node.op == "elem":
                self._line(f"const double t{node.id} = o{node.args[0].id}[{node.args[1]}];")
            else:
                self._line(f"const {kind} {'b' if node.boolean else 't'}{node.id} = {_form(node.op, args)};")
            self._scope.done.add(node.id)
        return name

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
        # a side that is an error leaf (it returns) needs no else: the other side follows at this
        # level (traced loops make long chains of such decisions)
        for side, other, test in ((tree.yes, tree.no, cond), (tree.no, tree.yes, f"!{cond}")):
            if isinstance(side, Leaf) and (side.status == "error" or self._all_return):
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
