"""The compiled helpers declared in setup.py are built where the tests run.

They are optional extensions (setup.py): a failed compilation leaves the pure-Python paths,
and the tests of the compiled code would skip. This test makes such a silent fallback fail
(set WETCLUTCH_PURE_PYTHON=1 on a machine without a C compiler to accept it).
"""
import ast
import importlib
import os
from pathlib import Path

import pytest

SETUP = Path(__file__).resolve().parents[2] / "setup.py"


def declared_extensions() -> list[str]:
    """The module names of setup.py's NATIVE table whose sources exist."""
    tree = ast.parse(SETUP.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "NATIVE" for t in node.targets):
            table = ast.literal_eval(node.value)
            return [name for name, sources in table.items()
                    if all((SETUP.parent / s).is_file() for s in sources)]
    raise AssertionError(f"{SETUP} has no NATIVE table")


@pytest.mark.skipif(os.environ.get("WETCLUTCH_PURE_PYTHON") == "1", reason="WETCLUTCH_PURE_PYTHON=1")
@pytest.mark.parametrize("module", declared_extensions())
def test_extension_is_built(module):
    try:
        importlib.import_module(module)
    except ImportError as e:
        pytest.fail(f"{module} is not built ({e}): run `pip install -e .` or "
                    f"`python setup.py build_ext --inplace` with a C compiler")
