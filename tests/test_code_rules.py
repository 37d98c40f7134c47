"""Rules of the code base that review alone does not keep: small modules, the layer rule, no
module reaching into another's private names or attributes, no import circles, no stack-frame
reads, and the master's rooms (few modules at the top of cosim/)."""
import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the project's packages: every top-level folder with an __init__.py
PACKAGES = tuple(sorted(p.parent.name for p in ROOT.glob("*/__init__.py")))
#: compiled extensions are private modules of their own package by convention (blocks.native._stepper)
EXTENSIONS = {"_hydraulic", "_stepper", "_loop", "_jerk"}
#: what each package may import of the project (the layer rule of docs/architecture.md); the sweep
#: runner is an application of the master (it may import cosim, never the reverse)
ALLOWED = {"siunits": set(), "blocks": {"siunits"}, "fmu": {"blocks", "siunits"}, "cosim": {"siunits"},
           "cosim_sweep": {"cosim", "siunits"}, "wetclutch": {"blocks", "fmu", "cosim", "cosim_sweep", "siunits"}}

SOURCES = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


@functools.cache
def _tree(path: Path) -> ast.Module:
    """The syntax tree of ``path``, parsed once for all the rules (they only read it)."""
    return ast.parse(path.read_text(), str(path))


def _imports(path: Path):
    """(module imported, names taken from it) of every import in ``path``, relative ones resolved."""
    tree = _tree(path)
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            yield base, [a.name for a in node.names]


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_modules_are_small(path):
    assert len(path.read_text().splitlines()) <= 600


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_private_names_of_another_module_and_the_layer_rule(path):
    own = path.relative_to(ROOT).parts[0]
    for module, names in _imports(path):
        top = module.split(".")[0]
        if top in PACKAGES and top != own:
            assert top in ALLOWED[own], f"{path.relative_to(ROOT)} imports {module}: {own} may not import {top}"
        if top in PACKAGES:
            private = [n for n in names if n.startswith("_") and n not in EXTENSIONS and n != "__version__"]
            assert not private, f"{path.relative_to(ROOT)} imports private names {private} of {module}"


def test_the_rules_see_every_package():
    assert {"blocks", "fmu", "cosim", "wetclutch", "siunits"} <= set(PACKAGES)
    assert set(PACKAGES) <= set(ALLOWED), f"the layer rule does not name {set(PACKAGES) - set(ALLOWED)}"


ARCHITECTURE = (ROOT / "docs" / "architecture.md").read_text()


@pytest.mark.parametrize("path", [p for p in SOURCES if p.name not in ("__init__.py", "__main__.py")],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_is_listed_in_the_architecture(path):
    """docs/architecture.md names every module (as ``name.py`` or, in a list of a package's
    modules, by its bare name)."""
    import re
    assert re.search(rf"\b{re.escape(path.stem)}(\.py)?\b", ARCHITECTURE), \
        f"docs/architecture.md does not list {path.relative_to(ROOT)}"


# ---- no import circles -------------------------------------------------------------------------

def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in SOURCES}


def _import_edges(name: str, path: Path):
    """``(module imported, line)`` of every import of a project module by module ``name``, at any
    level (module, function, method): ``from P import N`` names module P.N if that is one, else P."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name in MODULES:
                    yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            for a in node.names:
                if f"{base}.{a.name}" in MODULES:
                    yield f"{base}.{a.name}", node.lineno
                elif base in MODULES:
                    yield base, node.lineno


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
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
            if len(comp) > 1:
                out.append(sorted(comp))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    """No project module imports, at any level (a function-local import too), a module that
    imports it back through any chain: the import graph over every module is acyclic."""
    edges = {name: {(t, line) for t, line in _import_edges(name, path) if t != name}
             for name, path in MODULES.items()}
    graph = {name: {t for t, _ in e} for name, e in edges.items()}
    found = _cycles(graph)
    described = ["; ".join(f"{m} -> {t} (line {line})" for m in comp for t, line in sorted(edges[m]) if t in comp)
                 for comp in found]
    assert not found, "import circles: " + " | ".join(described)


# ---- no stack-frame reads ----------------------------------------------------------------------

#: (file, what) that may read stack frames: none (the run's call in progress is data:
#: cosim.run_state.CALL)
FRAME_READS_ALLOWED: set[tuple[str, str]] = set()

_FRAME_CALLS = {("sys", "_getframe"), ("inspect", "currentframe"), ("inspect", "stack"), ("inspect", "getouterframes"),
                ("inspect", "getinnerframes"), ("inspect", "trace"), ("traceback", "extract_stack")}
_FRAME_ATTRIBUTES = {"f_locals", "f_globals", "f_back", "tb_frame", "gi_frame", "cr_frame"}


def _frame_reads(path: Path, tree: ast.Module | None = None) -> set[tuple[str, str]]:
    """``(file, what)`` of every stack-frame read in ``path`` (or in ``tree``, named ``path``)."""
    rel = str(path.relative_to(ROOT))
    out = set()
    for node in ast.walk(_tree(path) if tree is None else tree):
        if isinstance(node, ast.Attribute):
            if isinstance(node.value, ast.Name) and (node.value.id, node.attr) in _FRAME_CALLS:
                out.add((rel, f"{node.value.id}.{node.attr}"))
            elif node.attr in _FRAME_ATTRIBUTES:
                out.add((rel, node.attr))
        elif isinstance(node, ast.ImportFrom) and node.module in ("sys", "inspect", "traceback"):
            out.update((rel, f"{node.module}.{a.name}") for a in node.names if (node.module, a.name) in _FRAME_CALLS)
    return out


def test_the_frame_rule_sees_frame_reads(tmp_path):
    probe = ROOT / "tests" / "data" / "result_digests.json"       # any file below ROOT: only its name is used
    code = "import sys, inspect\nf = sys._getframe(1)\nx = f.f_locals\ny = inspect.stack()\n"
    reads = {what for _, what in _frame_reads_of(code, probe)}
    assert reads == {"sys._getframe", "f_locals", "inspect.stack"}


def _frame_reads_of(code: str, path: Path) -> set[tuple[str, str]]:
    return _frame_reads(path, ast.parse(code, str(path)))


def test_no_stack_frame_reads():
    """Project code reads no stack frames (sys._getframe, inspect.currentframe/stack, f_locals, ...):
    what an error report needs is kept as data, so renaming a local variable changes nothing."""
    found = set().union(*(_frame_reads(p) for p in SOURCES))
    assert found - FRAME_READS_ALLOWED == set(), f"stack-frame reads: {sorted(found - FRAME_READS_ALLOWED)}"
    assert FRAME_READS_ALLOWED <= found, f"remove from FRAME_READS_ALLOWED (gone): {sorted(FRAME_READS_ALLOWED - found)}"


# ---- no reads of another module's private attributes -------------------------------------------

#: underscore names that are public API: namedtuple's methods, os._exit (documented)
PUBLIC_UNDERSCORE = {"_replace", "_asdict", "_fields", "_make", "_field_defaults", "_exit"}
#: (file, attribute) reads of a private attribute of another module's objects that are allowed:
#: * ctypes.CDLL._handle: the dlopen handle of a loaded library, which ctypes gives only so (the
#:   FMU front ends dlclose their library with it);
#: * fmu/fmi3/slave.py: pythonfmu's FMU-state hooks (pythonfmu's protocol names them
#:   _get_fmu_state/_set_fmu_state), forwarded to the FMI 2.0 component slave it wraps;
#: * the C generator (blocks/codegen/flat.py, fmu/standalone/generate.py) traces a component's
#:   Stepper and blocks: it puts tracer values into a block's parameter values and follows the
#:   stepper's model exactly as the sub-step loops call it (its kernel, rhs and indicators, whether
#:   the Jacobian is analytic or the kernel solves, the tolerances and scales), so that the C is
#:   the same computation; a public view of these on blocks.stepper.Stepper would be the way out;
#: * hydraulic_fast.py: the fast hydraulic unit reads the constants the hydraulic blocks derive
#:   (blocks/library/hydraulics.py), the single source of both paths' constants
PRIVATE_READS_ALLOWED = {
    ("fmu/fmi3/front_end.py", "_handle"), ("fmu/me_front_end.py", "_handle"), ("fmu/value_cache.py", "_handle"),
    ("fmu/fmi3/slave.py", "_get_fmu_state"), ("fmu/fmi3/slave.py", "_set_fmu_state"),
    *(("blocks/codegen/flat.py", a) for a in ("_parameter_values", "_kernel", "_model_rhs", "_model_indicators",
                                              "_analytic", "_kernel_solver")),
    *(("fmu/standalone/generate.py", a) for a in ("_analytic", "_kernel_solver", "_atol", "_scale")),
    *(("blocks/library/hydraulic_fast.py", a) for a in (
        "_g", "_dp_reg", "_p0", "_A_c", "_V0", "_beta", "_A_b", "_m", "_c", "_k", "_x0", "_h", "_k_non", "_c_non",
        "_delta", "_Q_p", "_c_s", "_p_k", "_w", "_gain")),
}


def _private_definitions(tree) -> set[str]:
    """The underscore names a module defines: functions, classes, names it assigns, attributes it
    assigns on self or cls."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) \
                and isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
            out.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
    return {n for n in out if n.startswith("_")}


def _private_reads(tree) -> list[tuple[str, int, str]]:
    """``(attribute, line, code)`` of every read of an underscore attribute on an object other than
    self or cls (``obj._name``, ``getattr(obj, "_name")``)."""
    out = []
    for node in ast.walk(tree):
        name = obj = None
        if isinstance(node, ast.Attribute):
            name, obj = node.attr, node.value
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr") \
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str):
            name, obj = node.args[1].value, node.args[0]
        if name is None or not name.startswith("_") or name.startswith("__") or name.endswith("_") \
                or name in PUBLIC_UNDERSCORE or (isinstance(obj, ast.Name) and obj.id in ("self", "cls")):
            continue
        out.append((name, node.lineno, ast.unparse(node)))
    return out


def test_the_private_rule_sees_a_read():
    tree = ast.parse("x = other._state\ny = self._mine\nz = getattr(ex, '_native', None)\nw = t._replace(a=1)\n")
    assert [n for n, _, _ in _private_reads(tree)] == ["_state", "_native"]


def test_no_reads_of_another_modules_private_attributes():
    """``obj._name`` (obj not self or cls) only in the one module that defines ``_name`` (its
    classes cooperating); never an attribute of another module's or a library's objects."""
    trees = {p: _tree(p) for p in SOURCES}
    defined_in: dict[str, set[Path]] = {}
    for p, tree in trees.items():
        for n in _private_definitions(tree):
            defined_in.setdefault(n, set()).add(p)
    bad, used = [], set()
    for p, tree in trees.items():
        rel = str(p.relative_to(ROOT))
        for name, line, code in _private_reads(tree):
            if defined_in.get(name) == {p}:
                continue
            if (rel, name) in PRIVATE_READS_ALLOWED:
                used.add((rel, name))
                continue
            bad.append(f"{rel}:{line}: {code}")
    assert not bad, "reads of another module's private attributes: " + "; ".join(sorted(bad))
    assert used == PRIVATE_READS_ALLOWED, \
        f"remove from PRIVATE_READS_ALLOWED (gone): {sorted(PRIVATE_READS_ALLOWED - used)}"


# ---- the master's rooms ------------------------------------------------------------------------

#: at most this many modules at the top of cosim/: the rest lives in its rooms (docs/architecture.md)
MAX_TOP_LEVEL_MODULES = 15


def test_the_master_keeps_few_modules_at_its_top_level():
    top = sorted(p.name for p in (ROOT / "cosim").glob("*.py") if p.name not in ("__init__.py", "__main__.py"))
    assert len(top) <= MAX_TOP_LEVEL_MODULES, f"cosim/ has {len(top)} top-level modules: {', '.join(top)}"
