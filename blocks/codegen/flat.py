"""The model functions of a flattened system (and its stepper) traced into C.

:class:`FlatTracer` runs the methods a :class:`blocks.stepper.Stepper` calls on its
:class:`blocks.system.FlatSystem` (and kernel) on traced values and writes each as a C function
of ``fmu/standalone/runtime/wc_runtime.h``:

========================  ===============================================================
C function                traced Python
========================  ===============================================================
``wcm_setup``             ``Block.setup()`` of every leaf (parameters -> derived constants)
``wcm_initial``           ``Block.initial_memory()``, ``FlatSystem.initial_state()``
``wcm_outputs``           ``FlatSystem.evaluate`` (the component's output slots)
``wcm_rhs``               the stepper's right-hand side (``Stepper._model_rhs``)
``wcm_indicators``        the stepper's event indicators (``Stepper._model_indicators``)
``wcm_derivatives``       ``FlatSystem.derivatives``; ``wcm_system_indicators``: ``.event_indicators``
``wcm_event``             ``FlatSystem.handle_event`` for each event index
``wcm_sample``            ``FlatSystem.sample`` for each sampled leaf
``wcm_finished``          ``FlatSystem.finished``; ``wcm_period``: each sampled leaf's period
========================  ===============================================================

Instance fields (C expressions): the parameters ``w->p[i]`` (one per FMI parameter group),
the derived constants ``w->c[j]`` (every attribute ``setup()`` sets to a value depending on a
parameter, tuples and plain objects such as the controller's design model flattened), the
inputs ``w->u[i]``, the memory ``w->m[k]`` (each leaf's memory dict flattened: a number one
double, a tuple one per element at its longest, a string the index into that key's strings),
the time ``t`` and the states ``x[i]`` / ``y[i]``.
"""
from __future__ import annotations

import contextlib
import copy
import re
import sys
import types
from dataclasses import dataclass, field

from ..core import Block, BlockError
from .brentq import RTOL, brentq
from .emit import CFunction, c_string, decision_tree
from .helpers import Helpers
from .outline import Outliner
from .trace import GenerationError, Graph, Node, explore, tracing_modules

__all__ = ["FlatTracer"]


@dataclass
class _MemSlot:
    leaf: int
    key: str
    start: int
    length: int | None            # None: one number; else a tuple of this length
    strings: list = field(default_factory=list)


#: the exceptions a traced path may end with (the Python path raises them too: a C error there)
_RAISES = (BlockError, ArithmeticError, ValueError, RuntimeError)


def _brentq_core(code, globals_, a, b, cells, xtol, rtol, maxiter):
    f = types.FunctionType(code, globals_, None, None, tuple(types.CellType(c) for c in cells))
    return brentq(f, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter)


class _StrSlot:
    """A string-valued memory entry while tracing (the contact mode "C"/"free"/"B"): the double
    ``var`` holds the index into ``strings`` (in the order met: the initial value first)."""

    def __init__(self, var: Node, strings: list):
        self.var, self.strings = var, strings

    def _index(self, other) -> float:
        if not isinstance(other, str):
            raise GenerationError("a string memory value compared with a non-string")
        if other not in self.strings:
            self.strings.append(other)
        return float(self.strings.index(other))

    def __eq__(self, other):
        return self.var.graph.make("==", (self.var, self._index(other)), boolean=True)

    def __ne__(self, other):
        return self.var.graph.make("not", (self.__eq__(other),), boolean=True)

    __hash__ = None


def _is_plain_object(v) -> bool:
    return hasattr(v, "__dict__") and type(v).__module__.startswith("blocks.library.") and not callable(v)


def _contains_node(v) -> bool:
    if isinstance(v, Node):
        return True
    if isinstance(v, (tuple, list)):
        return any(_contains_node(e) for e in v)
    if _is_plain_object(v):
        return any(_contains_node(e) for e in vars(v).values())
    return False


class FlatTracer:
    """Traces ``stepper`` (with its flattened system and kernel) into C; ``groups``: for every
    leaf block and parameter name the index of its FMI parameter, ``{(leaf index, name): i}``;
    ``output_slots``: the signal slot of each component output."""

    def __init__(self, stepper, groups: dict, output_slots: list[int]):
        self.stepper = stepper
        self.flat = stepper.flat
        self.groups = groups
        self.output_slots = output_slots
        self.graph = Graph()
        self.leaves = self.flat.leaves
        self.consts: list[tuple[int, tuple]] = []      # (leaf, attribute path) per w->c[j]
        self.boolean_consts: set[int] = set()
        self.mem: list[_MemSlot] = []
        self.functions: list[str] = []
        self.outliner = Outliner(self.graph)
        self.outlined = library_functions()
        self.helpers = Helpers()

    # ------------------------------------------------------------ installing traced values
    @contextlib.contextmanager
    def _installed(self, *, constants: bool = True):
        """The blocks with traced parameters (and derived constants, when ``constants``); the
        real values are restored afterwards."""
        g = self.graph
        saved = [(lf.block, dict(vars(lf.block))) for lf in self.leaves]
        signals = list(self.flat.signals)
        try:
            for li, lf in enumerate(self.leaves):
                lf.block._parameter_values = {p: g.var(f"w->p[{self.groups[(li, p)]}]")
                                              for p in lf.block.parameter_specs}
            if constants:
                for j, (li, path) in enumerate(self.consts):
                    self._set_path(self.leaves[li].block, path,
                                   g.var(f"(w->c[{j}] != 0.0)", True) if j in self.boolean_consts
                                   else g.var(f"w->c[{j}]"))
            for i, slot in enumerate(self.flat.external_inputs.values()):
                self.flat.signals[slot] = g.var(f"w->u[{i}]")
            with tracing_modules(outliner=self.outliner, outlined=self.outlined, catch=_RAISES), \
                    self._traced_brentq():
                yield
        finally:
            for block, attrs in saved:
                block.__dict__.clear()
                block.__dict__.update(attrs)
            self.flat.signals[:] = signals

    @contextlib.contextmanager
    def _traced_brentq(self):
        """scipy.optimize.brentq as an outlined call of :func:`blocks.codegen.brentq.brentq` (the
        function's closure, e.g. the flow it is solved for, passed as arguments)."""
        import scipy.optimize
        core = self.outliner.wrap(_brentq_core, _RAISES)

        def traced(f, a, b, xtol=2e-12, rtol=RTOL, maxiter=100):
            cells = tuple(c.cell_contents for c in (f.__closure__ or ()))
            return core(f.__code__, f.__globals__, a, b, cells, xtol, rtol, maxiter)

        real = scipy.optimize.brentq
        scipy.optimize.brentq = traced
        try:
            yield
        finally:
            scipy.optimize.brentq = real

    @staticmethod
    def _set_path(obj, path, value):
        """obj.a[0].b = value for path ("a", 0, "b"), copying tuples and objects on the way."""
        head, rest = path[0], path[1:]
        if isinstance(obj, tuple):
            items = list(obj)
            items[head] = value if not rest else FlatTracer._set_path(items[head], rest, value)
            return tuple(items)
        if isinstance(obj, list):
            obj = list(obj)
            obj[head] = value if not rest else FlatTracer._set_path(obj[head], rest, value)
            return obj
        if rest:
            inner = getattr(obj, head)
            if _is_plain_object(inner):
                inner = copy.copy(inner)
            setattr(obj, head, FlatTracer._set_path(inner, rest, value))
        else:
            setattr(obj, head, value)
        return obj

    def _install_memory(self):
        """Each leaf's memory as traced values of w->m."""
        g = self.graph
        by_leaf: dict[int, dict] = {}
        for s in self.mem:
            if s.strings:
                value = _StrSlot(g.var(f"w->m[{s.start}]"), s.strings)
            else:
                value = (g.var(f"w->m[{s.start}]") if s.length is None
                         else tuple(g.var(f"w->m[{s.start + i}]") for i in range(s.length)))
            by_leaf.setdefault(s.leaf, {})[s.key] = value
        for li, lf in enumerate(self.leaves):
            lf.block.memory = dict(by_leaf.get(li, {}))

    # ------------------------------------------------------------ setup
    def trace_setup(self) -> None:
        """Trace every leaf's setup(): the derived constants' layout and ``wcm_setup``."""
        lines: list[str] = []
        with self._installed(constants=False):
            for li, lf in enumerate(self.leaves):
                block = lf.block
                before = dict(vars(block))

                def run(block=block, before=before):
                    block.__dict__.clear()
                    block.__dict__.update(before)
                    block.setup()
                    return {k: v for k, v in vars(block).items() if _contains_node(v)}

                paths = explore(self.graph, run, catch=(BlockError,))
                leaf_paths: set[tuple] = set()
                for _, status, result in paths:
                    if status == "ok":
                        for name, v in result.items():
                            for path, item in _flatten((name,), v):
                                if isinstance(item, Node):
                                    leaf_paths.add(path)
                first = len(self.consts)
                for path in sorted(leaf_paths, key=_path_key):
                    self.consts.append((li, path))
                index = {path: first + k for k, path in enumerate(sorted(leaf_paths, key=_path_key))}

                def leaf(writer, outcome, index=index):
                    if outcome.status == "error":
                        return self._error_lines(writer, outcome.result)
                    values = {}
                    for name, v in outcome.result.items():
                        for path, item in _flatten((name,), v):
                            if path in index:
                                values[index[path]] = item
                    return self._assign(writer, [(f"w->c[{j}]", v) for j, v in sorted(values.items())])

                for path, j in index.items():
                    for _, status, result in paths:
                        if status == "ok":
                            item = _get_path(result, path)
                            if isinstance(item, Node) and item.boolean:
                                self.boolean_consts.add(j)
                body = self._writer().emit(decision_tree(paths), leaf)
                lines += [f"    {{   /* {lf.path}: {type(block).__name__}.setup() */"]
                lines += ["    " + b for b in body] + ["    }"]
        self._function("static int wcm_setup(wc_instance *w, char *msg, size_t n)", lines + ["    return WC_OK;"])

    # ------------------------------------------------------------ memory layout
    def layout_memory(self) -> None:
        """The memory slots from the leaves' initial memory (tuples at their longest length
        written anywhere, found by :meth:`trace_all`)."""
        pos = 0
        for li, lf in enumerate(self.leaves):
            for key, v in lf.block.initial_memory().items():
                length = None if isinstance(v, (int, float, str, Node)) else len(v)
                strings = [v] if isinstance(v, str) else []
                self.mem.append(_MemSlot(li, key, pos, length, strings))
                pos += 1 if length is None else length

    def _grow(self, li: int, key: str, v) -> bool:
        """Widen the slot of (leaf, key) for the written value v; True if the layout changed."""
        slot = next((s for s in self.mem if s.leaf == li and s.key == key), None)
        if slot is None:
            raise GenerationError(f"block '{self.leaves[li].path}' writes the memory key '{key}' that its "
                                  "initial_memory() does not have")
        if isinstance(v, str):
            if v not in slot.strings:
                slot.strings.append(v)
            return False
        if isinstance(v, (tuple, list)):
            if slot.length is None:
                raise GenerationError(f"memory '{key}' of '{self.leaves[li].path}' is a number and a tuple")
            if len(v) > slot.length:
                slot.length = len(v)
                pos = 0
                for s in self.mem:
                    s.start = pos
                    pos += 1 if s.length is None else s.length
                return True
        return False

    @property
    def n_memory(self) -> int:
        return sum(1 if s.length is None else s.length for s in self.mem)

    def _memory_writes(self, memories) -> list[tuple[str, object]]:
        out = []
        for s in self.mem:
            v = memories[s.leaf].get(s.key, 0.0)
            if isinstance(v, _StrSlot):
                if v.var.args[0] != f"w->m[{s.start}]":
                    out.append((f"w->m[{s.start}]", v.var))
                continue
            if isinstance(v, str):
                out.append((f"w->m[{s.start}]", float(s.strings.index(v))))
            elif s.length is None:
                out.append((f"w->m[{s.start}]", v))
            else:
                items = list(v) + [0.0] * (s.length - len(v))
                out += [(f"w->m[{s.start + i}]", e) for i, e in enumerate(items)]
        return [(lhs, v) for lhs, v in out if not (isinstance(v, Node) and v.op == "var" and v.args[0] == lhs)]

    # ------------------------------------------------------------ the hot path
    def _trace(self, body):
        """Explore ``body`` with traced memory; paths' results: (body's value, memory dicts)."""
        def run():
            self._install_memory()
            value = body()
            return value, [dict(lf.block.memory) for lf in self.leaves]
        with self._installed():
            return explore(self.graph, run, catch=_RAISES + (IndexError,))

    def _check_growth(self, paths) -> bool:
        grew = False
        for _, status, result in paths:
            if status == "ok":
                for li, memory in enumerate(result[1]):
                    for key, v in memory.items():
                        grew |= self._grow(li, key, v)
        return grew

    def trace_all(self) -> None:
        """Trace every hot-path function (again while the memory layout grows)."""
        for _ in range(10):
            specs = self._hot_specs()
            traced = [(spec, self._trace(spec[2])) for spec in specs]
            if not any(self._check_growth(paths) for _, paths in traced):
                break
        else:
            raise GenerationError("the memory layout does not settle")
        cases: dict[str, list[str]] = {"event": [], "sample": [], "period": []}
        initial: list[str] = []
        for (signature, kind, _, extra), paths in traced:
            text = self._hot_function(signature, kind, paths, extra)
            if kind.startswith("initial_"):
                initial += text
            elif kind in cases:
                cases[kind] += [f"    case {extra}: {{", *("    " + line for line in text), "    }"]
            else:
                self.functions.append(text)
        dispatch = {
            "event": (_SIGNATURES["event"], "k", "return wc_fail(msg, n, \"no such event\");"),
            "sample": (_SIGNATURES["sample"], "j", "return wc_fail(msg, n, \"no such sampled block\");"),
            "period": (_SIGNATURES["period"], "j", "return 0.0;"),
        }
        self._function(_SIGNATURES["initial"], initial + ["    return WC_OK;"])
        for kind, (signature, var, default) in dispatch.items():
            body = ([f"    switch ({var}) {{", *cases[kind], "    default: break;", "    }"] if cases[kind] else [])
            self._function(signature, body + ["    " + default], unused=(var, "t", "x", "xn"))

    def _hot_specs(self):
        flat, st = self.flat, self.stepper
        g = self.graph
        n, n_avg = flat.n_states, len(st.averaged)
        t = g.var("t")
        x = [g.var(f"x[{i}]") for i in range(n)]
        y = [g.var(f"y[{i}]") for i in range(n + n_avg)]
        kernel = st._kernel

        def prepared(fn):
            def body():
                if kernel is not None:
                    kernel.prepare()
                return fn()
            return body

        specs = [
            ("static int wcm_outputs(wc_instance *w, double t, const double *x, double *y, char *msg, size_t n)",
             "vector:y", lambda: [flat.evaluate(t, x)[s] for s in self.output_slots], None),
            ("static int wcm_rhs(wc_instance *w, double t, const double *y, double *f, char *msg, size_t n)",
             "vector:f", prepared(lambda: list(st._model_rhs(t, y) if n else [])), None),
            ("static int wcm_indicators(wc_instance *w, double t, const double *x, double *g, char *msg, size_t n)",
             "vector:g", prepared(lambda: list(st._model_indicators(t, x)) if flat.n_events else []), None),
            ("static int wcm_derivatives(wc_instance *w, double t, const double *x, double *dx, char *msg, "
             "size_t n)", "vector:dx", lambda: list(flat.derivatives(t, x)), None),
            ("static int wcm_system_indicators(wc_instance *w, double t, const double *x, double *g, char *msg, "
             "size_t n)", "vector:g", lambda: list(flat.event_indicators(t, x)) if flat.n_events else [], None),
        ]
        # Stepper.initialize: every leaf's initial memory, then every leaf's initial state (each
        # its own block of wcm_initial: a loop in one multiplies no paths of the others)
        for li, lf in enumerate(self.leaves):
            specs.append((None, "initial_memory",
                          (lambda lf=lf: lf.block.__setattr__("memory", lf.block.initial_memory())), li))
        for li, lf in enumerate(self.leaves):
            specs.append((None, "initial_state", (lambda lf=lf: list(lf.block.initial_state())), li))
        for k in range(flat.n_events):
            specs.append((None, "event", (lambda k=k: [v for v in flat.handle_event(t, list(x), k)]), k))
        for j, lf in enumerate(flat.sampled):
            specs.append((None, "sample", (lambda lf=lf: flat.sample(t, x, [lf])), j))
        if st._analytic:
            specs.append(("static int wcm_jacobian(wc_instance *w, double t, const double *y, double *J, char *msg, "
                          "size_t n)", "matrix:J", prepared(lambda: kernel.jacobian(t, y)), None))
        if st._kernel_solver:
            jv = [[g.var(f"J[{i * n + j}]") for j in range(n)] for i in range(n + n_avg)]
            h = g.var("h")
            r = [g.var(f"r[{i}]") for i in range(n + n_avg)]
            specs.append(("static int wcm_solve(wc_instance *w, const double *J, double h, const double *r, "
                          "double *k, char *msg, size_t n)", "vector:k",
                          prepared(lambda: list(kernel.solver(jv, h)(r))), None))
        specs.append(("static int wcm_finished(const wc_instance *w, double t)", "finished",
                      lambda: bool(flat.finished(t)), None))
        for j, lf in enumerate(flat.sampled):
            specs.append((None, "period", (lambda lf=lf: lf.block.sample_period), j))
        return specs

    def _hot_function(self, signature, kind, paths, extra) -> str:
        def leaf(writer, outcome):
            if outcome.status == "error":
                if kind in ("finished", "period"):
                    raise GenerationError(f"{kind} raised: {outcome.result}")
                return self._error_lines(writer, outcome.result)
            value, memories = outcome.result
            if kind == "finished":
                return [f"return {writer.value(value)} ? 1 : 0;"] if isinstance(value, Node) \
                    else [f"return {int(bool(value))};"]
            if kind == "period":
                return [f"return {writer.value(value)};"]
            assigns = self._memory_writes(memories)
            if kind == "initial_state":
                start = self.leaves[extra].state_slice.start
                assigns = [(f"x0[{start + i}]", v) for i, v in enumerate(value)]
            if kind.startswith("initial_"):
                return self._assign(writer, assigns) + [f"goto wcm_{kind}_{extra};"]
            elif kind == "matrix:J":
                n_x = self.flat.n_states
                assigns = [(f"J[{i * n_x + j}]", v) for i, row in enumerate(value) for j, v in enumerate(row)] + assigns
            elif kind.startswith("vector:"):
                name = kind.split(":")[1]
                assigns = [(f"{name}[{i}]", v) for i, v in enumerate(value)] + assigns
            elif kind == "event":
                assigns = [(f"xn[{i}]", v) for i, v in enumerate(value)] + assigns
            return self._assign(writer, assigns) + ["return WC_OK;"]

        own = signature or _SIGNATURES["initial" if kind.startswith("initial_") else kind]
        writer = self._writer(None if kind == "period" else own)
        body = writer.emit(decision_tree(paths), leaf, all_return=True)
        if kind.startswith("initial_"):
            return ["    {", *("    " + line for line in body), "    }", f"wcm_{kind}_{extra}: ;"]
        if kind in ("event", "sample", "period"):
            return body
        return self._function(signature, body, collect=False)

    # ------------------------------------------------------------ outlined functions
    def _writer(self, signature: str | None = None) -> CFunction:
        """A writer of a function; ``signature`` (of a function returning int whose outcomes all
        return): its subtrees are shared functions of :attr:`helpers` with its parameters."""
        if signature is None:
            return CFunction(result_sizes=self._sizes)
        params = signature[signature.index("(") + 1:signature.rindex(")")]
        args = ", ".join(p.strip().split()[-1].lstrip("*") for p in params.split(","))
        return CFunction(result_sizes=self._sizes, helpers=self.helpers, params=params, args=args)

    @property
    def _sizes(self) -> dict:
        return {f"outline:{s.k}": max(1, s.shape or 1) for s in self.outliner.specs}

    def outlined_functions(self) -> list[str]:
        """The C of every outlined call the model functions use (prototypes first: they call
        each other); call after all other functions are written."""
        protos, bodies = [], []
        texts = {}
        for spec in self.outliner.specs:
            signature = f"static int wcm_outline_{spec.k}(const wc_instance *w, const double *a, double *r)"

            def leaf(writer, outcome, spec=spec):
                result = outcome.result
                if result[0] == "raise":
                    return [f"return {1 + spec.raises.index(result[1])};"]
                values = [result[1]] if spec.shape is None else list(result[1])
                return self._assign(writer, [(f"r[{i}]", v) for i, v in enumerate(values)]) + ["return 0;"]

            body = self._writer(signature).emit(decision_tree(spec.paths), leaf, all_return=True)
            name = getattr(spec.fn, "__qualname__", "?")
            texts[spec.k] = (signature + ";", "\n".join([f"/* {spec.fn.__module__}.{name} */", signature, "{",
                                                       "    (void)w; (void)a; (void)r;", *body, "}", ""]))
        for k, (proto, text) in self.helpers.functions().items():
            texts[("sub", k)] = (proto, text)
        texts = {k: (proto, self.helpers.rewrite(text)) for k, (proto, text) in texts.items()}
        self.functions[:] = [self.helpers.rewrite(text) for text in self.functions]
        texts = {(key if isinstance(key, tuple) else ("outline", key)): v for key, v in texts.items()}
        used: set[tuple] = set()
        todo = "\n".join(self.functions)
        while True:
            found = {(kind, int(k)) for kind, k in re.findall(r"wcm_(outline|sub)_([0-9]+)\(", todo)} - used
            if not found:
                break
            used |= found
            todo = "\n".join(texts[k][1] for k in found)
        for k in sorted(used):
            protos.append(texts[k][0])
            bodies.append(texts[k][1])
        return protos + [""] + bodies

    # ------------------------------------------------------------ emission helpers
    @staticmethod
    def _assign(writer, pairs) -> list[str]:
        temps = [(lhs, writer.value(v)) for lhs, v in pairs]
        return [f"{lhs} = {expr};" for lhs, expr in temps]

    def _error_lines(self, writer, message: str) -> list[str]:
        template, ids = writer.message(message)
        args = [writer.value(self.graph.nodes[int(a[1:])]) for a in ids]
        if not args:
            return [f"return wc_fail(msg, n, {c_string(message)});"]
        return [f"{{ const double a_[] = {{{', '.join(args)}}};",
                f"  return wc_errorf(msg, n, {c_string(template)}, {len(args)}, a_); }}"]

    def _function(self, signature, body, collect=True, unused=()) -> str:
        names = ["w", "msg", "n", "t", "x", "y", "f", "g", "dx", "x0", "J", "h", "r", "k", *unused]
        params = [p.strip().split()[-1].lstrip("*") for p in signature[signature.index("(") + 1:-1].split(",")]
        voids = " ".join(f"(void){p};" for p in dict.fromkeys(names) if p in params)
        text = "\n".join([signature, "{", "    " + voids, *body, "}", ""])
        if collect:
            self.functions.append(text)
        return text


#: the signatures of the model functions that dispatch over cases (events, sampled blocks) or
#: hold one block per leaf (the initial memory and state)
_SIGNATURES = {
    "event": "static int wcm_event(wc_instance *w, int k, double t, const double *x, double *xn, char *msg, size_t n)",
    "sample": "static int wcm_sample(wc_instance *w, int j, double t, const double *x, char *msg, size_t n)",
    "period": "static double wcm_period(const wc_instance *w, int j)",
    "initial": "static int wcm_initial(wc_instance *w, double *x0, char *msg, size_t n)",
}


def library_functions() -> tuple:
    """What is outlined (a C function of its own, called where the Python code calls it): every
    module-level function of the component library (``blocks.library.*``) and every method of
    its plain classes (the controller's design model), so that a branch inside one multiplies
    no paths of its callers (and a loop inside one is a chain of its own)."""
    out = []
    for name, module in list(sys.modules.items()):
        if not name.startswith("blocks.library.") or module is None:
            continue
        for v in vars(module).values():
            if isinstance(v, types.FunctionType) and v.__module__ == name:
                out.append(v)
            elif (isinstance(v, type) and v.__module__ == name and not issubclass(v, (Block, BaseException))):
                out += [f for k, f in vars(v).items() if isinstance(f, types.FunctionType) and not k.startswith("__")]
    return tuple(out)


def _flatten(path, v):
    """(path, item) of every number or node inside v (tuples, lists, plain objects)."""
    if isinstance(v, (tuple, list)):
        for i, e in enumerate(v):
            yield from _flatten(path + (i,), e)
    elif _is_plain_object(v):
        for k, e in vars(v).items():
            yield from _flatten(path + (k,), e)
    else:
        yield path, v


def _get_path(result: dict, path):
    v = result.get(path[0])
    for p in path[1:]:
        if v is None:
            return None
        v = v[p] if isinstance(v, (tuple, list)) else getattr(v, p, None)
    return v


def _path_key(path):
    return tuple((0, p) if isinstance(p, int) else (1, p) for p in path)
