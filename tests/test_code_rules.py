"""Rules of the code base that review alone does not keep: small modules, the layer rule, and no
module reaching into another's private names."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("blocks", "fmu", "cosim", "wetclutch", "siunits")
#: compiled extensions are private modules of their own package by convention (blocks.native._stepper)
EXTENSIONS = {"_hydraulic", "_stepper", "_loop"}
#: what each package may import of the project (the layer rule of docs/architecture.md)
ALLOWED = {"siunits": set(), "blocks": {"siunits"}, "fmu": {"blocks", "siunits"}, "cosim": {"siunits"},
           "wetclutch": {"blocks", "fmu", "cosim", "siunits"}}

SOURCES = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _imports(path: Path):
    """(module imported, names taken from it) of every import in ``path``, relative ones resolved."""
    tree = ast.parse(path.read_text(), str(path))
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
    assert {p.relative_to(ROOT).parts[0] for p in SOURCES} == set(PACKAGES)


ARCHITECTURE = (ROOT / "docs" / "architecture.md").read_text()


@pytest.mark.parametrize("path", [p for p in SOURCES if p.name not in ("__init__.py", "__main__.py")],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_is_listed_in_the_architecture(path):
    """docs/architecture.md names every module (as ``name.py`` or, in a list of a package's
    modules, by its bare name)."""
    import re
    assert re.search(rf"\b{re.escape(path.stem)}(\.py)?\b", ARCHITECTURE), \
        f"docs/architecture.md does not list {path.relative_to(ROOT)}"


#: what reads a caller's stack frames (the run's call in progress is data: cosim.run_state)
FRAME_READS = ("_getframe", "currentframe", "f_locals", "f_back", "getouterframes", "stack")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_stack_frame_reads(path):
    """No module finds out where a run is by reading stack frames (a renamed local variable would
    change an error report): ``sys._getframe``, ``inspect.currentframe``/``stack``, a frame's
    ``f_locals``/``f_back``."""
    tree = ast.parse(path.read_text(), str(path))
    found = [f"line {node.lineno}: {node.attr}" for node in ast.walk(tree)
             if isinstance(node, ast.Attribute) and node.attr in FRAME_READS
             and not (node.attr == "stack" and not (isinstance(node.value, ast.Name) and node.value.id == "inspect"))]
    assert not found, f"{path.relative_to(ROOT)} reads stack frames: {found}"
