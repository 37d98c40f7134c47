"""Shared functions for the repeated subtrees of generated C (:class:`Helpers`), traced loops
rolled back into C loops.

:class:`blocks.codegen.emit.CFunction` writes every side of a decision of a function whose
outcomes all return as a function of its own, named by its C text with canonical names; a
subtree of the same text elsewhere (the code after an ``if`` that both sides reach with other
values, a traced loop's exits) calls the same function. A traced loop (unrolled by the trace)
is then a chain of functions of one text per pass: :meth:`Helpers.functions` writes it as one C
loop. Both keep every operation as it was, in its order: the C rounds as the traced Python.
"""
from __future__ import annotations

import re

from .trace import GenerationError

__all__ = ["Helpers"]


class Helpers:
    """The shared subtrees of one generated file: a subtree of a decision tree written as its own
    C function ``wcm_sub_<k>`` (the enclosing function's parameters and ``const double *p``, the
    values it needs from its callers) and called wherever a subtree of the same C text occurs.

    The text is the subtree's C with canonical names (the values computed before it ``p[i]`` in
    the order of first use, its own temporaries numbered from 0), so that two subtrees that do the
    same operations on different values (a traced loop's exits, the code after an ``if`` that
    both sides reach with other values) are one function.

    A traced loop is a chain of such functions, each the same text but for the next one's name
    (``return wcm_sub_<k+1>(..., next p)``): :meth:`functions` writes such a chain as one loop
    over that text (the next values copied into ``p``), which is what the Python code did."""

    #: a subtree of at most this many lines is written where it occurs (a call would not be shorter)
    SMALL = 4

    def __init__(self):
        self._index: dict[tuple, int] = {}
        self._params: dict[int, str] = {}
        self._lines: dict[int, list[str]] = {}

    def known(self, params: str, lines: list[str], labels: set) -> bool:
        return self._key(params, lines, labels) in self._index

    @staticmethod
    def _key(params, lines, labels):
        if len(labels) > 1:
            raise GenerationError("a subtree whose outcomes go to two labels")
        return params, tuple(labels), "\n".join(lines)

    def call(self, params: str, lines: list[str], labels: set) -> int:
        """The k of the function with ``lines`` (``labels``: the label its outcomes go to in the
        function it came from, if any: in its own function they return WC_OK)."""
        key = self._key(params, lines, labels)
        k = self._index.get(key)
        if k is None:
            k = self._index[key] = len(self._index)
            self._params[k] = params
            self._lines[k] = [_GOTO.sub("return WC_OK;", line) for line in lines]
        return k

    def functions(self) -> dict[int, tuple[str, str]]:
        """k -> (prototype, text) of every shared function, traced loops rolled (see the class);
        call :meth:`rewrite` on every other function's text afterwards."""
        self._merge_literals()
        callees = {k: [int(c) for c in dict.fromkeys(_CALL.findall("\n".join(lines)))]
                   for k, lines in self._lines.items()}
        # the spine: each function's callee with the longest chain of calls below it (a function
        # calls only functions made before it, so increasing k is an order of the calls)
        depth, spine = {}, {}
        for k in sorted(self._lines):
            below = [c for c in callees[k] if self._params[c] == self._params[k]]
            depth[k] = 1 + max((depth[c] for c in below), default=0)
            if below:
                spine[k] = max(below, key=lambda c: (depth[c], c))
        rolled: dict[int, list[str]] = {}
        seen: set[int] = set()
        for head in sorted(set(spine) - set(spine.values()), reverse=True):
            chain = [head]
            while chain[-1] in spine and chain[-1] not in seen:
                seen.add(chain[-1])
                chain.append(spine[chain[-1]])
            texts = [_abstract(self._next_text(a, b)) for a, b in zip(chain, chain[1:])]
            i = 0
            while i < len(texts):
                best = max(((self._repeats(texts, i, period), period) for period in range(1, _MAX_PERIOD + 1)),
                           key=lambda rp: (rp[0] * rp[1], -rp[1]))
                passes, period = best
                body = self._rolled(chain[i:i + passes * period + 1], texts[i:i + period]) if passes >= 2 else None
                if body is None:
                    i += 1
                    continue
                rolled[chain[i]] = body
                i += passes * period
        out = {}
        for k, lines in self._lines.items():
            signature = f"static int wcm_sub_{k}({self._params[k]}, const double *p)"
            body = ["    (void)p;", *lines]
            if k in rolled:
                signature, body = signature.replace("const double *p)", "const double *p0_)"), rolled[k]
            out[k] = (signature + ";", "\n".join([signature, "{", *body, "}", ""]))
        return out

    def _merge_literals(self) -> None:
        """Functions whose texts differ only in number literals (a traced loop's exits that
        return its Python counter) become one, those literals passed by the callers in ``p``."""
        groups: dict[tuple, list[int]] = {}
        for k, lines in self._lines.items():
            groups.setdefault((self._params[k], _abstract("\n".join(lines))[0]), []).append(k)
        self._merged: dict[int, tuple[int, list[str]]] = {}
        for (_, shape), members in groups.items():
            if len(members) < 2:
                continue
            literals = {k: _abstract("\n".join(self._lines[k]))[1] for k in members}
            varying = [i for i in range(len(literals[members[0]]))
                       if len({literals[k][i] for k in members}) > 1]
            first = min(members)
            n_p = 1 + max((int(i) for i in re.findall(r"\bp\[([0-9]+)\]", shape)), default=-1)
            values = list(literals[first])
            for j, i in enumerate(varying):
                values[i] = f"p[{n_p + j}]"
            self._lines[first] = _fill(shape, values).split("\n")
            for k in members:
                self._merged[k] = (first, [literals[k][i] for i in varying])
                if k != first:
                    del self._lines[k]
        for k in self._lines:
            self._lines[k] = self.rewrite("\n".join(self._lines[k])).split("\n")

    def rewrite(self, text: str) -> str:
        """``text`` with its calls of merged functions made calls of the one they became."""
        merged = getattr(self, "_merged", {})

        def call(m):
            k = int(m.group(1))
            if k not in merged:
                return m.group(0)
            first, extra = merged[k]
            values = ([] if m.group(3) == "0" else [m.group(3)[len("(const double[]){"):-1]]) + extra
            p = f"(const double[]){{{', '.join(values)}}}" if values else "0"
            return f"wcm_sub_{first}({m.group(2)}, {p})"

        return _CALL_SITE.sub(call, text)

    def _next_text(self, k, c) -> str:
        return "\n".join(self._lines[k]).replace(f"wcm_sub_{c}(", "wcm_sub_NEXT(")

    @staticmethod
    def _repeats(texts, i, period) -> int:
        """How many passes of ``period`` texts from ``i`` on repeat the first."""
        n = 1
        shapes = [t[0] for t in texts[i:i + period]]
        while (i + (n + 1) * period <= len(texts)
               and [t[0] for t in texts[i + n * period:i + (n + 1) * period]] == shapes):
            n += 1
        return n

    def _rolled(self, chain, parts) -> list[str] | None:
        """The body of ``chain[0]`` as a loop: each pass the texts ``parts`` (one period of the
        chain, the next function's call a jump to the next part, the last's to the next pass),
        ``(len(chain) - 1) / len(parts)`` passes, then the call of ``chain[-1]`` (None where a
        text does not have that form)."""
        passes = (len(chain) - 1) // len(parts)
        texts = []
        for q, (shape, literals) in enumerate(parts):
            values = []
            for i, v in enumerate(literals):
                seen = [_abstract(self._next_text(chain[q + n * len(parts)], chain[q + n * len(parts) + 1]))[1][i]
                        for n in range(passes)]
                values.append(_progression(seen))
                if values[-1] is None:
                    return None
            texts.append(_fill(shape, values))
        n_p = [1 + max((int(i) for i in re.findall(r"\bp\[([0-9]+)\]", text)), default=-1) for text in texts]
        body, args = [], None
        for q, text in enumerate(texts):
            jump = "continue;" if q == len(parts) - 1 else f"goto part{q + 1}_;"
            body.append(f"        part{q}_: {{" if q else "        {")
            for line in text.split("\n"):
                if "wcm_sub_NEXT(" not in line:
                    body.append("        " + line)
                    continue
                m = _NEXT.match(line)
                if m is None:
                    return None
                args = m.group(2)
                body.append(f"        {m.group(1)}{{ const double n_[] = {{{m.group(3)}}}; "
                            f"for (size_t i_ = 0; i_ < sizeof n_ / sizeof n_[0]; ++i_) pv_[i_] = n_[i_]; }} {jump}")
            body.append("        }")
        if args is None or min(n_p) == 0:
            return None
        size = max(n_p)
        return [f"    double pv_[{size}];",
                f"    for (int i_ = 0; i_ < {n_p[0]}; ++i_) pv_[i_] = p0_[i_];",
                f"    for (int pass_ = 0; pass_ < {passes}; ++pass_) {{   /* a traced loop: one pass each */",
                "        const double *p = pv_; (void)p;",
                *body,
                "    }",
                f"    return wcm_sub_{chain[-1]}({args}, pv_);"]


_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_NUMBER = re.compile(r"(?<![\w.\[])(?:[0-9]+\.[0-9]*(?:e[-+]?[0-9]+)?|[0-9]+e[-+]?[0-9]+)(?![\w.])")
_CALL_SITE = re.compile(r"wcm_sub_([0-9]+)\(([^()]*?), (\(const double\[\]\)\{[^{}]*\}|0)\)")


def _abstract(text: str) -> tuple[str, tuple[str, ...]]:
    """(``text`` with its number literals outside strings replaced by ``\x00``, the literals)."""
    literals: list[str] = []
    out = []
    pos = 0
    for m in _STRING.finditer(text + ""):
        out.append(_NUMBER.sub(lambda n: literals.append(n.group(0)) or "\x00", text[pos:m.start()]))
        out.append(m.group(0))
        pos = m.end()
    out.append(_NUMBER.sub(lambda n: literals.append(n.group(0)) or "\x00", text[pos:]))
    return "".join(out), tuple(literals)


def _fill(shape: str, values) -> str:
    parts = shape.split("\x00")
    return "".join(p + (values[i] if i < len(values) else "") for i, p in enumerate(parts))


def _progression(seen: list[str]) -> str | None:
    """The C expression of a literal that has the values ``seen`` in successive passes of a
    rolled loop (the pass ``pass_``): the literal if constant, an exact integer progression
    (a Python loop counter), else None."""
    if len(set(seen)) == 1:
        return seen[0]
    values = [float(v) for v in seen]
    if not all(v.is_integer() and abs(v) < 2 ** 31 for v in values):
        return None
    step = values[1] - values[0]
    if any(b - a != step for a, b in zip(values, values[1:])):
        return None
    return f"((double)({int(values[0])} + {int(step)} * pass_))"


#: the longest period (functions per pass) of a traced loop that :meth:`Helpers.functions` rolls
_MAX_PERIOD = 12
_CALL = re.compile(r"wcm_sub_([0-9]+)\(")
_NEXT = re.compile(r"^(\s*)return wcm_sub_NEXT\((.*), \(const double\[\]\)\{(.*)\}\);$")


_GOTO = re.compile(r"^\s*goto (\w+);$")
