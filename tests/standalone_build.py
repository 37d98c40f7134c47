"""Session fixtures of the standalone FMUs (fmu/standalone/), imported by tests/conftest.py:

* ``standalone_probes``: the one-state test component of tests/standalone_probe/ (hand-written C)
  as a standalone FMU of each kind {"cs2", "me2", "cs3", "me3"} (FMI 2.0 / 3.0, CS / ME);
* ``standalone_fmus``: our five components as standalone FMUs in one folder laid out as
  build/fmus (CS and the vendor vehicle in it, ``me/``, ``fmi3/``, ``fmi3/me/``), from the
  generated C (fmu/standalone/generate.py), or from ``$WETCLUTCH_STANDALONE_C/<Component>/`` where
  that folder has it (C generated elsewhere, e.g. in another checkout:
  ``python -m fmu.standalone.generate <Component> DIR/<Component>``).

The tests build the host's binaries at ``-O1`` (:data:`fmu.standalone.build.OPT_ENV`, set here for
the session and the processes it starts, unless already set): the compiler's CPU time of the five
components of every kind drops from 53 s to 37 s, and the downshift's results stay the same to the
bit (all 87 recorded columns of downshift, downshift-me-vehicle and downshift-fmi3 compared once by
hand; tests/fmu/test_standalone_opt_level.py checks it on the Vehicle and the Gearset). Most of
``standalone_fmus``' time is the generator's (about 30 s for the HydraulicUnit), run once per
component and sources (:mod:`fmu.standalone.c_cache`, its folder named for the session and
the commands it starts by ``$WETCLUTCH_STANDALONE_C_CACHE``, set by tests/conftest.py to the tests'
cache kept between sessions, tests/user_cache.py: the workers, the components' tests, the
cross-compiles and ``build_fmu.py --standalone`` in a folder of its own take the C from there, and
the next session too while the sources are the same), and the host's objects likewise
(:mod:`fmu.standalone.object_cache`, ``$WETCLUTCH_STANDALONE_OBJECT_CACHE``): about 2 s for the whole
fixture with both kept, 14 s with the C kept, 78 s with it generated (was 179 s; one shared, loaded
2-core machine). It is built once per test session, not once per
pytest-xdist worker: in the session's build folder (``$WETCLUTCH_BUILD_DIR``, which the workers
share, tests/conftest.py), by the first worker that asks, under a lock the others wait on.
"""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from fmu.filelock import exclusive_lock
from fmu.standalone.c_cache import CACHE_ENV
from fmu.standalone.build import OPT_ENV, build_standalone, ensure_built_standalone, folder

#: the folder of generated C to use instead of the generator (one subfolder per component)
GENERATED_ENV = "WETCLUTCH_STANDALONE_C"
#: the optimization level of the tests' standalone binaries (module docstring)
TEST_OPT_LEVEL = "-O1"
os.environ.setdefault(OPT_ENV, TEST_OPT_LEVEL)
os.environ.setdefault(CACHE_ENV, str(Path(os.environ["WETCLUTCH_BUILD_DIR"]) / "cache" / "standalone-c"))
#: the kinds of standalone FMU: name -> (interface, FMI version)
KINDS = {"cs2": ("cs", 2), "me2": ("me", 2), "cs3": ("cs", 3), "me3": ("me", 3)}


@pytest.fixture(scope="session")
def standalone_probes(tmp_path_factory) -> dict[str, Path]:
    from standalone_probe import C_SOURCES, Charge
    out = tmp_path_factory.mktemp("standalone_probes")
    return {kind: build_standalone(["Charge"], out / kind, interface, version,
                                   generated={"Charge": C_SOURCES[0].parent}, slaves={"Charge": Charge})[0]
            for kind, (interface, version) in KINDS.items()}


@pytest.fixture(scope="session")
def standalone_fmus() -> Path:
    """The folder of the standalone FMUs of the five components (every kind); the tests only read it."""
    from fmu.build import COMPONENTS
    given = Path(os.environ[GENERATED_ENV]) if os.environ.get(GENERATED_ENV) else None
    generated = {d.name: d for d in given.iterdir() if d.is_dir()} if given else None
    if set(COMPONENTS) - set(generated or ()) and importlib.util.find_spec("fmu.standalone.generate") is None:
        # only in a checkout without the generator (branch std-fmu before its merge with std-gen)
        pytest.skip("the C generator fmu/standalone/generate.py is not in this checkout, and "
                    f"${GENERATED_ENV} has not the C of every component")
    out = Path(os.environ["WETCLUTCH_BUILD_DIR"]) / "test-standalone-fmus"
    done = out / ".complete"        # every kind built (a worker that failed half-way leaves none)
    with exclusive_lock(out.with_name(out.name + ".lock")):
        if not done.is_file():
            ensure_built_standalone(out, fmi3=True, generated=generated)
            build_standalone(None, folder(out, "me", 3), "me", 3, generated=generated)
            done.write_text("")
    return out
