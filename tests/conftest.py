"""Session-wide fixtures: the monolithic reference runs and the built FMUs (build outputs,
made once per test session in a temporary folder, never kept in git).

The tests leave the user's files alone: the ``wetclutch`` build folder (FMUs, reference cache)
is a temporary folder for the session (``WETCLUTCH_BUILD_DIR``, set here before anything imports
``wetclutch``, and inherited by every command a test runs, as is the session's temporary folder,
``TMPDIR``; Python's bytecode under
PYTHONDONTWRITEBYTECODE and hypothesis's storage go to the tests' own cache, :mod:`user_cache`), and
the session fails when a file of the checkout (``build/``, ``results/``, the sources; not Python's
and pytest's own caches) was created, changed or removed while it ran (:mod:`checkout_guard`).
"""
import os
import shutil
import sys
import tempfile

# OpenBLAS (NumPy's and SciPy's wheels each bring one) starts a thread per further core at import, which
# spins for 2^28 cycles (about 0.1 s) waiting for work before it sleeps, and again after each threaded call:
# 0.2-0.25 s of CPU in each of the few hundred Python processes of a session that import NumPy and SciPy
# (each xdist worker, each `cosim` or `wetclutch` command a test starts, each isolated FMU's worker), on a
# 2-core machine taken from the other worker. 2^4 cycles instead, set before anything imports NumPy and
# inherited by every process the session starts: the thread count is unchanged, so the floats are too
# (the monolithic downshift's table has the same sha256 either way, f6bb80150d0179dd..., bench/blas_digest.py;
# the thread count itself would change it, wetclutch.reference_cache.blas_settings); the quick pass took
# 262 s of CPU instead of 310 s (2 min 29 s instead of 2 min 50 s, back to back)
os.environ.setdefault("OPENBLAS_THREAD_TIMEOUT", "4")

import user_cache  # noqa: E402

#: pytest-xdist's workers (``-n 2``) share the session's build folder of the controlling process (they
#: inherit its environment): the FMUs are built and the references run once per session, under the file
#: locks of fmu.build and wetclutch.reference_cache; only the controlling process checks the checkout and
#: removes the folder at the end
_WORKER = "PYTEST_XDIST_WORKER" in os.environ and "_WETCLUTCH_TEST_SESSION_BUILD" in os.environ
_SYSTEM_TMP = user_cache.system_tmp()
if _WORKER:
    _SESSION_BUILD = os.environ["_WETCLUTCH_TEST_SESSION_BUILD"]
else:
    _SESSION_BUILD = tempfile.mkdtemp(prefix="wetclutch-test-build-")
os.environ["WETCLUTCH_BUILD_DIR"] = os.environ["_WETCLUTCH_TEST_SESSION_BUILD"] = _SESSION_BUILD
# With PYTHONDONTWRITEBYTECODE set (no __pycache__ in the checkout), every process of the session (each
# xdist worker, each `cosim` or `wetclutch` command a test starts) compiled the project's modules again, and
# pytest rewrote every test module again: their bytecode is kept in a cache of the tests' own instead
# (PYTHONPYCACHEPREFIX; still nothing written into the checkout). It outlives the session: a prefix makes
# Python ignore every __pycache__, the installed packages' too, so a folder of the session's own had each
# session's workers compile numpy, scipy, pandas and FMPy again (about 10 s of CPU per worker). A bytecode
# file is used only while its source's modification time and size match, as in __pycache__.
if os.environ.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
    sys.pycache_prefix = os.environ.setdefault("PYTHONPYCACHEPREFIX", user_cache.folder(
        f"pycache-{sys.implementation.cache_tag}", os.path.join(_SESSION_BUILD, "pycache")))
    sys.dont_write_bytecode = False
# hypothesis keeps its example database and caches there too, not in .hypothesis/ of the checkout: among
# them the constants it reads from every module of the project when it collects, cached by the source's
# hash (in a folder of the session, each session's workers parsed the whole project again: 1.5 s of CPU each)
os.environ["HYPOTHESIS_STORAGE_DIRECTORY"] = user_cache.folder("hypothesis", os.path.join(_SESSION_BUILD, "hypothesis"))
# the monolithic reference runs, the generator's C of the standalone FMUs, the objects compiled from it and
# the pythonfmu FMUs' compiled C front ends are kept there too, by the digests the project keys them with
# (user_cache's docstring): each session ran the downshift's reference and generated every component's C
# again in its own folder (about 60 s of CPU of the quick pass), and each FMU build compiled its front end
from fmu.standalone.c_cache import CACHE_ENV as C_CACHE_ENV  # noqa: E402
from fmu.kept_build import CACHE_ENV as FRONT_END_CACHE_ENV  # noqa: E402
from fmu.standalone.object_cache import CACHE_ENV as OBJECT_CACHE_ENV  # noqa: E402

_KEPT = {"references": os.path.join(_SESSION_BUILD, "cache", "references"),
         "standalone-c": os.path.join(_SESSION_BUILD, "cache", "standalone-c"),
         "standalone-objects": os.path.join(_SESSION_BUILD, "cache", "standalone-objects"),
         "front-ends": os.path.join(_SESSION_BUILD, "cache", "front-ends")}
if not _WORKER:
    _kept_references = user_cache.folder("references", "")
    if _kept_references:        # wetclutch.reference_cache's folder of the session's build folder
        os.makedirs(os.path.dirname(_KEPT["references"]), exist_ok=True)
        os.symlink(_kept_references, _KEPT["references"])
    os.environ[C_CACHE_ENV] = user_cache.folder("standalone-c", _KEPT["standalone-c"])
    os.environ[OBJECT_CACHE_ENV] = user_cache.folder("standalone-objects", _KEPT["standalone-objects"])
    os.environ[FRONT_END_CACHE_ENV] = user_cache.folder("front-ends", _KEPT["front-ends"])
# what the tests, the code they call and the commands they start put in "the temporary folder" (FMPy's
# unpacked FMUs, a killed build's pythonfmu_* folder, Dask's scratch space, wine's server folder, the
# fmu_runs_* of a worker, whose atexit never runs) goes into a temporary folder of the session's own, removed
# at its end with the build folder: nothing is left in the system's one (the tests' own cache above and pytest's numbered
# basetemp, PYTEST_DEBUG_TEMPROOT, stay there)
if _WORKER:
    _SESSION_TMP = os.environ["_WETCLUTCH_TEST_SESSION_TMP"]
else:   # beside the build folder, not in it (a test copies the build folder while others write their temporaries)
    _SESSION_TMP = os.environ["_WETCLUTCH_TEST_SESSION_TMP"] = tempfile.mkdtemp(prefix="wetclutch-test-tmp-")
    os.environ[user_cache.SYSTEM_TMP_ENV] = _SYSTEM_TMP
    os.environ.setdefault("PYTEST_DEBUG_TEMPROOT", _SYSTEM_TMP)
os.environ["TMPDIR"] = tempfile.tempdir = _SESSION_TMP

import pytest  # noqa: E402
from cfmu_build import c_fmus  # noqa: F401,E402  (the C test FMUs, a session fixture for every test module)
from checkout_guard import CheckoutGuard  # noqa: E402
from standalone_build import standalone_fmus, standalone_probes  # noqa: F401,E402  (fmu/standalone's FMUs)

from wetclutch import reference_cache  # noqa: E402

_GUARD = CheckoutGuard()

#: what a test module costs beyond its tests' count, for the order below [s of CPU time]: the modules
#: whose few tests or session fixtures are expensive: the cross-compiles of test_platforms (``slow``:
#: about 25 s with zig's cache of each target's C library warm, which outlives the virtual environment:
#: fmu/standalone/zig_cache.py; about 3 min on a fresh machine), the standalone FMUs of every kind
#: (tests/standalone_build.py: about 2 s with the generated C and the objects kept, tests/user_cache.py; 78 s without)
EXPENSIVE_MODULES = {"tests/fmu/test_platforms.py": 25.0, "tests/fmu/test_standalone_fmus.py": 30.0}
#: the typical CPU time of a test and of a ``slow`` one (a whole downshift) [s], for the order below
TEST_COST_S, SLOW_TEST_COST_S = 0.1, 30.0


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """The most expensive test modules first (after ``-m`` has deselected): pytest-xdist's
    ``--dist loadfile`` hands the modules to its workers in this order (``--no-loadscope-reorder``,
    pyproject.toml; its default order, most tests first, left modules of a few long tests to the
    end, where one worker ran them while the other had nothing left). The tests of a module keep
    their order. A module's cost: :data:`TEST_COST_S` per test, :data:`SLOW_TEST_COST_S` per
    ``slow`` one, plus :data:`EXPENSIVE_MODULES`."""
    cost: dict[str, float] = {}
    first: dict[str, int] = {}
    for i, item in enumerate(items):
        module = item.nodeid.split("::", 1)[0]
        first.setdefault(module, i)
        cost[module] = cost.get(module, EXPENSIVE_MODULES.get(module, 0.0)) + \
            (SLOW_TEST_COST_S if item.get_closest_marker("slow") else TEST_COST_S)
    items.sort(key=lambda item: (-cost[m := item.nodeid.split("::", 1)[0]], first[m]))


def _no_inherited_ignore() -> None:
    """Undo an inherited ignore of SIGINT, SIGHUP and SIGTERM in the test process, so that the commands
    the signal tests start begin with the signals' defaults: a shell runs a background job with SIGINT
    ignored and nohup ignores SIGHUP, an ignore the children would inherit and, by design
    (:mod:`cosim.lifecycle` honours it), keep, so a test's Ctrl-C would never stop them. SIGINT gets
    Python's own handler; SIGHUP and SIGTERM a handler that does nothing, so the test process stays as
    immune as it was started, while its children (a handler does not survive exec) get the default."""
    import signal
    for signum in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM):
        if signal.getsignal(signum) == signal.SIG_IGN:
            signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT else lambda *_: None)


def pytest_sessionstart(session):
    _no_inherited_ignore()
    if not _WORKER:
        _GUARD.snapshot()


def pytest_sessionfinish(session, exitstatus):
    if _WORKER:
        return
    changed = _GUARD.changes()
    kept = [os.path.realpath(_KEPT["references"]), os.environ[C_CACHE_ENV], os.environ[OBJECT_CACHE_ENV],
            os.environ[FRONT_END_CACHE_ENV]]
    for folder in (_SESSION_BUILD, _SESSION_TMP):
        shutil.rmtree(folder, ignore_errors=True)
    for folder in kept:
        if not folder.startswith(_SESSION_BUILD):
            user_cache.prune(folder)
    if changed:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        text = (f"the tests changed {len(changed)} file(s) of the checkout (tests write only below their "
                f"temporary folders):\n  " + "\n  ".join(changed[:20]))
        if reporter is not None:
            reporter.write_sep("=", "the checkout was changed", red=True)
            reporter.write_line(f"ERROR: {text}", red=True, bold=True)
        else:
            print(f"ERROR: {text}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


@pytest.fixture(scope="session")
def downshift_reference():
    """The monolithic downshift at the reference tolerances (17-37 s), run once per session:
    through the ``wetclutch`` command's reference cache in the session's build folder, so the
    ``wetclutch downshift`` runs of the tests (in this process or in subprocesses, which
    inherit WETCLUTCH_BUILD_DIR) take this run from there instead of running it again."""
    return reference_cache.load_or_run("downshift")[0]


@pytest.fixture(scope="session")
def charging_reference():
    """The monolithic full-duty charging step test (shared the same way)."""
    return reference_cache.load_or_run("charging")[0]


@pytest.fixture(scope="session")
def built_fmus():
    """The five component FMUs built by fmu.build (with the source digest that tells the
    wetclutch runs they are fresh; the vendor vehicle_kmh.fmu beside them, the Model Exchange
    builds in me/, the FMI 3.0 builds in fmi3/): {model name: path}."""
    from fmu.build import COMPONENTS, ensure_built
    from fmu.fmi3.build import ensure_built_fmi3
    from wetclutch import systems
    from wetclutch.cosimulation import ensure_fmus
    if os.environ.get("PYTEST_XDIST_WORKER", "gw0") != "gw0":
        # the other workers build the folders in the other order: two workers build two folders at once
        # (each folder under its own lock), and ensure_fmus below finds them fresh
        ensure_built_fmi3(systems.FMU_DIR / systems.FMI3_SUBDIR)
        ensure_built(systems.FMU_DIR / systems.ME_SUBDIR, interface="me")
    # the session's build folder (WETCLUTCH_BUILD_DIR above): the wetclutch runs of the tests find them there
    return {name: path for name, path in ensure_fmus(systems.FMU_DIR, fmi3=True).items() if name in COMPONENTS}


@pytest.fixture(scope="session")
def cosim_system_runs(built_fmus):
    """``run(system)``: the co-simulated downshift of the system file ``system`` (``downshift``,
    ``downshift-me-vehicle``, ``downshift-fmi3``, ...) on the session's FMUs, in the system's own
    configuration (:func:`wetclutch.cosimulation.run_downshift_cosim` with nothing but ``system`` and
    ``fmu_dir``), run once per session for all the workers (:func:`fmu_runs.shared`): the tests that
    compare against the same system's run share it."""
    from fmu_runs import shared
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = next(iter(built_fmus.values())).parent

    def run(system: str = "downshift"):
        return shared(("cosim_system_run", system, str(fmu_dir)),
                      lambda: run_downshift_cosim(system=system, fmu_dir=fmu_dir))
    return run


@pytest.fixture(scope="session")
def cosim_downshift(cosim_system_runs):
    """The co-simulated downshift in its default configuration (Jacobi, hold, 1e-4 s), run once per
    session for all the workers."""
    return cosim_system_runs("downshift")


@pytest.fixture(scope="session")
def cosim_downshift_to_window(built_fmus):
    """The same downshift ended by the controller at the end of the KPI window
    (``ShiftController.end_run`` = 1, :data:`wetclutch.accuracy.END_AT_WINDOW`), run once per session
    for all the workers: the fixed-step run at the system's step that the convergence and
    variable-step studies compare with."""
    from fmu_runs import shared
    from wetclutch.accuracy import END_AT_WINDOW
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = next(iter(built_fmus.values())).parent
    return shared(("cosim_downshift_to_window", str(fmu_dir)),
                  lambda: run_downshift_cosim(END_AT_WINDOW, fmu_dir=fmu_dir))
