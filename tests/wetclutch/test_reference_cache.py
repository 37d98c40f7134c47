"""The cache of the monolithic reference runs (wetclutch.reference_cache): a reference is run
once per model, parameters and libraries, taken from the cache afterwards, and run anew for
anything that changes it."""
import json
import os

import numpy as np
import pytest

from wetclutch import reference_cache, scenarios


@pytest.fixture
def counted(monkeypatch, charging_reference):
    """SCENARIOS['charging'] replaced by a counter returning the real reference run: the
    cache must give back that run, and call the solver only when it has to."""
    calls = []

    def run(overrides):
        calls.append(dict(overrides))
        return charging_reference

    monkeypatch.setitem(scenarios.SCENARIOS, "charging", run)
    return calls


def _same_run(a, b):
    assert a.kpis == b.kpis
    assert a.table.keys() == b.table.keys()
    for key in a.table:
        np.testing.assert_array_equal(a.table[key], b.table[key], err_msg=key)


def test_second_call_comes_from_the_cache(counted, charging_reference, tmp_path):
    run, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    assert not cached and counted == [{}]
    again, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    assert cached and counted == [{}]          # the solver did not run again
    _same_run(again, charging_reference)
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".lock", ".pickle"]   # no temporary file left


def test_other_overrides_and_fresh_run_anew(counted, tmp_path):
    reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    _, cached = reference_cache.load_or_run("charging", {"bulk_modulus": 1.2e8}, cache_dir=tmp_path)
    assert not cached and counted[-1] == {"bulk_modulus": 1.2e8}
    _, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path, fresh=True)
    assert not cached and len(counted) == 3
    assert reference_cache.reference_key("charging", {"bulk_modulus": 1.2e8}) != \
        reference_cache.reference_key("charging", {"bulk_modulus": 1.3e8})


def test_the_blas_settings_are_part_of_the_key(monkeypatch):
    """OpenBLAS's thread count (and core type) changes the monolithic run's floats: a reference computed under
    OPENBLAS_NUM_THREADS=1 is not the one of the default threads, nor of another processor count. Each variable
    OpenBLAS reads makes other settings; the key follows the settings."""
    default = reference_cache.blas_settings({}, 2)
    changed = [reference_cache.blas_settings({name: "1"}, 2) for name in reference_cache.BLAS_VARIABLES]
    assert len({repr(d) for d in [default, reference_cache.blas_settings({}, 7), *changed]}) == 2 + len(changed)
    assert reference_cache.blas_settings({"PATH": "/bin"}, 2) == default       # other variables: the same
    keys = set()
    for settings in [default, reference_cache.blas_settings({}, 7), *changed]:
        monkeypatch.setattr(reference_cache, "BLAS_SETTINGS", settings)
        keys.add(reference_cache.reference_key("charging", {}))
    assert len(keys) == 2 + len(changed)


def test_the_key_does_not_follow_a_variable_changed_after_numpy_was_loaded(monkeypatch):
    """OpenBLAS reads its variables when NumPy loads it: one changed later changes nothing of the threads in
    use, and so nothing of the key."""
    before = reference_cache.reference_key("charging", {})
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "3" if os.environ.get("OPENBLAS_NUM_THREADS") != "3" else "4")
    assert reference_cache.reference_key("charging", {}) == before


def test_a_changed_source_changes_the_key(monkeypatch, tmp_path):
    src = tmp_path / "blocks"
    src.mkdir()
    (src / "model.py").write_text("K = 1.0\n")
    monkeypatch.setattr(reference_cache, "_SOURCE_ROOTS", (src,))
    before = reference_cache.reference_key("charging", {})
    (src / "model.py").write_text("K = 2.0\n")
    assert reference_cache.reference_key("charging", {}) != before
    (src / "notes.txt").write_text("not a source")
    (src / "model.py").write_text("K = 1.0\n")
    assert reference_cache.reference_key("charging", {}) == before


def test_a_damaged_cache_file_is_run_anew_and_replaced(counted, charging_reference, tmp_path):
    reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    (path,) = tmp_path.glob("*.pickle")
    path.write_bytes(path.read_bytes()[:100])       # truncated
    messages = []
    run, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path, log=messages.append)
    assert not cached and len(counted) == 2
    assert any("cannot read the cached reference" in m and str(path) in m for m in messages)
    _, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    assert cached and len(counted) == 2


def test_the_progress_callback_reaches_the_run_and_the_entry_names_its_file(monkeypatch, charging_reference,
                                                                             tmp_path):
    """``progress`` is passed to the scenario (the monolithic engine's progress lines), not when None (a
    scenario without one still runs); the entry names the file that holds the run, or None when the cache
    cannot be used (a folder that is a file)."""
    calls = []

    def run(overrides, **kw):
        calls.append(kw)
        return charging_reference

    monkeypatch.setitem(scenarios.SCENARIOS, "charging", run)
    entry = reference_cache.load_or_run_entry("charging", cache_dir=tmp_path, progress=print)
    assert calls == [{"progress": print}] and not entry.cached
    assert entry.path == tmp_path / f"charging-{reference_cache.reference_key('charging', {})}.pickle"
    assert entry.path.is_file()
    again = reference_cache.load_or_run_entry("charging", cache_dir=tmp_path, progress=print)
    assert again.cached and again.path == entry.path and len(calls) == 1
    _, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path, fresh=True)
    assert not cached and calls[-1] == {}
    (tmp_path / "file").write_text("")
    messages = []
    lost = reference_cache.load_or_run_entry("charging", cache_dir=tmp_path / "file", log=messages.append)
    assert lost.run is charging_reference and not lost.cached and lost.path is None
    assert any("cannot use the reference cache" in m for m in messages)


def test_a_stop_while_the_run_is_stored_keeps_nothing_and_hands_the_run_on(counted, charging_reference, monkeypatch,
                                                                             tmp_path):
    """Ctrl-C while the solved run is written into the cache: no entry (not even half a file), and the
    KeyboardInterrupt carries the whole run's result, which the monolithic engine writes as its rows."""
    import pickle

    def cut(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(pickle, "dump", cut)
    with pytest.raises(KeyboardInterrupt) as stop:
        reference_cache.load_or_run_entry("charging", cache_dir=tmp_path)
    assert stop.value.result is charging_reference.result
    assert [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")] == []


def test_an_unknown_scenario_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no scenario 'upshift'.*downshift"):
        reference_cache.load_or_run("upshift", {}, cache_dir=tmp_path)


def test_cli_reports_where_its_reference_came_from(built_fmus, counted, monkeypatch, tmp_path):
    from wetclutch import cli
    monkeypatch.setattr(reference_cache, "CACHE_DIR", tmp_path / "cache")
    fmu_dir = str(next(iter(built_fmus.values())).parent)
    for i, expected in enumerate([False, True]):
        out = tmp_path / f"run{i}"
        assert cli.main(["charging", "--quiet", "--no-plots", "--fmu-dir", fmu_dir, "--output", str(out)]) == 0
        info = json.loads((out / "kpis.json").read_text())["run"]
        assert info["reference_from_cache"] is expected
    assert len(counted) == 1


_SLOW_REFERENCE = """
import json, sys, time
from pathlib import Path
from wetclutch import reference_cache, scenarios

def slow(overrides):
    with open(sys.argv[2], "a") as f:
        f.write("computed\\n")
    time.sleep(1.5)
    return scenarios.ScenarioRun("charging", None, {}, {"value": 1.0}, {}, dict(overrides))

scenarios.SCENARIOS["charging"] = slow
run, cached = reference_cache.load_or_run("charging", {}, cache_dir=sys.argv[1])
print(json.dumps({"cached": cached, "kpis": run.kpis}))
"""


def test_two_runs_wanting_the_same_reference_compute_it_once(tmp_path):
    """Started together, the second waits for the first (the reference's lock) and takes what it
    stored: one computation, one pickle, no temporary file left."""
    import subprocess
    import sys
    script = tmp_path / "slow.py"
    script.write_text(_SLOW_REFERENCE)
    cache, calls = tmp_path / "cache", tmp_path / "calls.txt"
    procs = [subprocess.Popen([sys.executable, str(script), str(cache), str(calls)], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [json.loads(p.communicate(timeout=120)[0]) for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    assert calls.read_text() == "computed\n"
    assert sorted(r["cached"] for r in results) == [False, True]
    assert all(r["kpis"] == {"value": 1.0} for r in results)
    assert sorted(p.suffix for p in cache.iterdir()) == [".lock", ".pickle"]


def test_the_tight_reference_is_run_at_its_settings_and_kept_apart(monkeypatch, charging_reference, tmp_path):
    """``tight=True``: the scenario is run at scenarios.TIGHT's solver settings and cached under a key of its
    own, beside the default reference (issue 28 item 2: the convergence tests' reference)."""
    calls = []

    def run(overrides, **solver):
        calls.append(solver)
        return charging_reference

    monkeypatch.setitem(scenarios.SCENARIOS, "charging", run)
    reference_cache.load_or_run("charging", {}, cache_dir=tmp_path)
    _, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path, tight=True)
    assert not cached and calls == [{}, scenarios.TIGHT]
    _, cached = reference_cache.load_or_run("charging", {}, cache_dir=tmp_path, tight=True)
    assert cached and len(calls) == 2
    assert reference_cache.reference_key("charging", {}, tight=True) != reference_cache.reference_key("charging", {})
