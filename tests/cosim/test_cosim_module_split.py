"""The system and slave modules split by job: the error types live in cosim.errors, the leaf modules import nothing they should not, no module
imports another's private names, and the module-level caches are explicit registries."""
import ast
import importlib.util
import shutil
from pathlib import Path

import pytest

import cosim.errors as errors

#: the modules of the system and slave split
SPLIT = ["cosim.ssp.system_model", "cosim.ssp.ssp_names", "cosim.ssp.ssp_read", "cosim.ssp.ssp_write",
         "cosim.ssp.system_check", "cosim.ssp.ssd_values", "cosim.ssp.lone_fmu", "cosim.files.safety", "cosim.fmi.slave",
         "cosim.fmi.fmu_description", "cosim.fmi.fmi_logging", "cosim.fmi.worker", "cosim.files.tempdirs", "cosim.fmi.units",
         "cosim.errors", "cosim.ssp.algebraic"]


def source(module: str) -> Path:
    """The file of the project module ``module`` (dotted), wherever its package puts it."""
    return Path(importlib.util.find_spec(module).origin)


def test_error_hierarchy():
    assert issubclass(errors.UnsafeSystemFileError, errors.SystemStructureError)
    assert issubclass(errors.UnsafeSystemFileError, errors.UnsafeInputError)
    assert issubclass(errors.WorkerCrashError, errors.WorkerError)
    assert issubclass(errors.WorkerError, errors.FMIStatusError)
    assert issubclass(errors.FMIStatusError, errors.SlaveError)
    for name in errors.__all__:
        assert issubclass(getattr(errors, name), errors.CosimError)
    e = errors.WorkerTimeoutError("component 'A': fmi2DoStep timed out", "A", "fmi2DoStep", 0.5)
    assert e.fatal and e.status == 4 and e.at_time(1.0) is e


def imported_modules(module: str) -> set[str]:
    """The cosim modules that ``module`` imports, at any level (module, function, method)."""
    package = module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(source(module).read_text())):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([base] if base else []))
            if base.startswith("cosim"):
                out.add(base)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("cosim"))
    return out


def test_the_error_and_safety_modules_are_leaves():
    """cosim.errors imports nothing of the master, cosim.files.safety only cosim.errors: the
    safety <-> slave import cycle is gone."""
    assert imported_modules("cosim.errors") == set()
    assert imported_modules("cosim.files.safety") == {"cosim.errors"}


def private_uses(path: Path) -> list[str]:
    """Imports of underscore names and attribute uses ``x._name`` on anything but ``self``/``cls``
    """
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            found += [f"{path.name}:{node.lineno}: import {a.name}" for a in node.names
                      if a.name.startswith("_")]
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            v = node.value
            if isinstance(v, ast.Name) and v.id in ("self", "cls"):
                continue
            found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize("module", SPLIT)
def test_no_private_names_of_other_modules(module):
    assert private_uses(source(module)) == []


@pytest.mark.parametrize("module", SPLIT)
def test_module_size(module):
    assert len(source(module).read_text().splitlines()) <= 600


def test_description_cache_reads_a_changed_file_again(c_fmus, tmp_path):  # noqa: F811
    from cosim.fmi.fmu_description import DESCRIPTIONS, describe_fmu
    target = tmp_path / "x.fmu"
    shutil.copy(c_fmus["gain"], target)
    first = describe_fmu(target)
    assert describe_fmu(target) is first                      # unchanged: from the cache
    shutil.copy(c_fmus["integrator"], target)                 # replaced in place (other size)
    second = describe_fmu(target)
    assert second is not first and second.model_name != first.model_name
    assert second.model_name == describe_fmu(c_fmus["integrator"]).model_name
    DESCRIPTIONS.clear()
    assert describe_fmu(target) is not second and describe_fmu(target).guid == second.guid


def test_log_router_routes_by_id_and_prints_the_unknown(capsys):
    from cosim.fmi.fmi_logging import LogRouter
    router = LogRouter()
    got = []
    a = router.register(lambda *m: got.append(("a",) + m))
    b = router.register(lambda *m: got.append(("b",) + m))
    assert a != b
    router.dispatch(b, b"inst", 1, b"cat", b"hello")
    assert got == [("b", 1, b"cat", b"hello")]
    router.unregister(b)
    router.dispatch(b, b"inst", 3, None, b"lost")
    assert got == [("b", 1, b"cat", b"hello")]
    assert capsys.readouterr().out == "[fmi2Error] lost\n"
    c = router.register(lambda *m: None)
    assert c not in (a, b)                                    # ids are never reused


def test_a_raising_log_callback_does_not_raise_through_c():
    from cosim.fmi.fmi_logging import LogRouter
    router = LogRouter()

    def boom(*m):
        raise RuntimeError("no")
    env = router.register(boom)
    router.dispatch(env, b"inst", 0, None, b"x")              # swallowed: it is called from C


def test_fmu_slave_unzip_dir_holds_the_extracted_fmu(c_fmus):  # noqa: F811
    from cosim.fmi.slave import FMUSlave
    s = FMUSlave("G", c_fmus["gain"])
    try:
        assert (Path(s.unzip_dir) / "modelDescription.xml").is_file()
    finally:
        s.free()


def test_loop_handles_are_the_functions_and_buffers_the_compiled_loop_calls(c_fmus):  # noqa: F811
    """FMUSlave.loop_handles (the public view cosim.native needs): calling its fmi2SetReal,
    fmi2DoStep and fmi2GetReal by hand moves the bound buffers as write_inputs/do_step/read_outputs
    do: the gain FMU (k = 2) gives y = 2 u."""
    import numpy as np
    from cosim.fmi.slave import FMUSlave
    s = FMUSlave("G", c_fmus["gain"])
    try:
        s.instantiate()
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        s.exit_initialization_mode()
        u, y = np.array([1.25]), np.zeros(1)
        s.bind({"Real": (np.array([1], dtype=np.uint32), u)}, {"Real": (np.array([2], dtype=np.uint32), y)})
        comp, do_step, writers, readers = s.loop_handles()
        (set_real, vr, n, ptr, kind, vrs, buf), = writers
        assert (kind, vrs, n, buf is u) == ("Real", (1,), 1, True)
        assert set_real(comp, vr, n, ptr) == 0
        assert do_step(comp, 0.0, 1e-3, 1) == 0
        (get_real, vr, n, ptr, kind, vrs, buf), = readers
        assert buf is y and get_real(comp, vr, n, ptr) == 0
        assert y[0] == 2.5 == s.get_values("Real", [2])[0]
    finally:
        s.terminate()
        s.free()
