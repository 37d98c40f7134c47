"""The monolithic engine writes the files the co-simulation writes (issue 14 item 6):
timeseries.csv with the header as its first line, timeseries.parquet with the units in the field
metadata, run.json with the units, and kpis.json."""
import csv
import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest

from cosim.observer.recorder import read_timeseries
from wetclutch import cli


@pytest.fixture(scope="module")
def monolithic_charging(tmp_path_factory):
    out = tmp_path_factory.mktemp("mono") / "charging"
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--no-plots", "--output", str(out)]) == 0
    return out


def test_csv_is_read_by_a_plain_csv_reader(monolithic_charging):
    """csv.DictReader with no options (what pandas.read_csv(path) and spreadsheets do): the
    first line is the header, every row is numbers."""
    with open(monolithic_charging / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0])[:2] == ["time", "charging.duty.y"]
    assert "charging.hydraulics.chamber.pressure" in rows[0]
    t = np.array([float(r["time"]) for r in rows])
    assert t[0] == 0.0 and np.allclose(np.diff(t), 1e-4) and t[-1] == pytest.approx(0.4)
    assert float(rows[-1]["charging.hydraulics.chamber.pressure"]) == pytest.approx(2.0e6, rel=0.05)


def test_parquet_holds_the_same_table_with_units(monolithic_charging):
    table = pq.read_table(monolithic_charging / "timeseries.parquet")
    with open(monolithic_charging / "timeseries.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert table.column_names == header
    units = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
    assert units["time"] == "s" and units["charging.hydraulics.chamber.pressure"] == "Pa"
    assert units["charging.hydraulics.piston.position"] == "m"
    csv_data = np.loadtxt(monolithic_charging / "timeseries.csv", delimiter=",", skiprows=1)
    pq_data = np.column_stack([table.column(c).to_numpy() for c in header])
    np.testing.assert_array_equal(pq_data, csv_data)      # %.17g round-trips


def test_run_json_and_kpis(monolithic_charging):
    run = json.loads((monolithic_charging / "run.json").read_text())
    assert run["status"] == "ok" and run["engine"] == "monolithic" and run["scenario"] == "charging"
    assert run["rows"] == 4001 and run["end_time"] == pytest.approx(0.4)
    assert run["units"]["charging.hydraulics.supply.pressure"] == "Pa"
    assert run["provenance"]["packages"]["numpy"] == np.__version__
    assert run["solver"]["n_rhs"] > 0
    kpis = json.loads((monolithic_charging / "kpis.json").read_text())
    assert kpis["run"]["status"] == "ok" and kpis["kpis"]["piston_travel_time_s"] > 0


def test_the_master_reader_reads_both_files_the_same(monolithic_charging):
    from_parquet = read_timeseries(monolithic_charging)
    from_csv = read_timeseries(monolithic_charging / "timeseries.csv")
    assert from_parquet.columns == from_csv.columns
    np.testing.assert_array_equal(from_parquet.data, from_csv.data)
    assert from_csv.units["charging.hydraulics.chamber.pressure"] == "Pa"    # from run.json


def test_same_files_as_the_cosimulation(built_fmus, monolithic_charging, tmp_path):
    out = tmp_path / "cosim"
    fmu_dir = str(next(iter(built_fmus.values())).parent)
    assert cli.main(["charging", "--quiet", "--no-plots", "--no-reference", "--fmu-dir", fmu_dir,
                     "--output", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {p.name for p in monolithic_charging.iterdir()}
    assert {"timeseries.csv", "timeseries.parquet", "run.json", "kpis.json"} <= names


# ---- the monolithic run through the reference cache (issue 24 item 2) ------------------------------------

def _files_of_a_run(folder):
    """Every file of a run by name: the JSON files parsed, without what says when the run started and where
    it came from (``started``, ``reference_cache``); report.html without those rows of its settings table,
    its folder's name and the figure's random element id; the others as bytes."""
    files = {}
    for path in sorted(folder.iterdir()):
        if path.suffix == ".json":
            payload = json.loads(path.read_text())
            for record in (payload, payload.get("run", {})):
                for key in ("started", "reference_cache"):
                    record.pop(key, None)
            files[path.name] = payload
        elif path.suffix == ".html":
            text = path.read_text().replace(str(folder), "FOLDER")
            text = re.sub(r"<tr><td>(started|reference_cache)</td><td>[^<]*</td></tr>", "", text)
            files[path.name] = re.sub(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", "ID", text)
        else:
            files[path.name] = path.read_bytes()
    return files


def test_a_run_from_the_cache_writes_what_the_solve_wrote(tmp_path, monkeypatch, capsys):
    """``--fresh-reference`` solves (said on stderr) and stores the run; the next run takes it from the
    cache, says so on stderr and in its last line, and writes the solve's files: the time series and the
    plots to the byte, run.json and kpis.json (the KPIs, the solver's statistics, ``wall_time_s``: the
    solve's) but for when it started and ``reference_cache``, report.html but for its folder."""
    from wetclutch import reference_cache
    monkeypatch.setattr(reference_cache, "CACHE_DIR", tmp_path / "cache")     # the solve stored here
    solved, taken = tmp_path / "solved", tmp_path / "taken"
    assert cli.main(["charging", "--engine", "monolithic", "--fresh-reference", "--output", str(solved)]) == 0
    out, err = capsys.readouterr()
    # solved (a progress line comes only every 2 s of wall time, which a fast machine's solve may not take)
    assert f"[charging] running the monolithic reference (kept in {tmp_path / 'cache'} for the next runs)" \
        in err.splitlines() and "from the reference cache" not in err + out
    assert cli.main(["charging", "--engine", "monolithic", "--output", str(taken)]) == 0
    out, err = capsys.readouterr()
    (cache_file,) = (tmp_path / "cache").glob("*.pickle")
    wall = json.loads((solved / "kpis.json").read_text())["run"]["wall_time_s"]
    assert f"[charging] the monolithic run from the reference cache ({cache_file}; solved in {wall:.1f} s); " \
           f"--fresh-reference solves it again" in err.splitlines()
    assert " %  t = " not in err
    assert out.splitlines()[-1] == (f"run time {wall:.1f} s (the solve's; this run taken from the reference cache); "
                                    f"results in {taken}")
    runs = [json.loads((f / "kpis.json").read_text())["run"] for f in (solved, taken)]
    assert [r["reference_cache"] for r in runs] == ["stored", "hit"]
    assert [r["reference_cache_file"] for r in runs] == [str(cache_file)] * 2
    assert json.loads((taken / "run.json").read_text())["reference_cache"] == "hit"
    assert any(name.endswith(".png") for name in _files_of_a_run(taken)) and (taken / "report.html").is_file()
    assert _files_of_a_run(taken) == _files_of_a_run(solved)


def test_another_tolerance_is_solved_and_not_kept(tmp_path, monkeypatch, capsys, charging_reference):
    """``--rtol`` other than the reference's: the scenario runs at it, the cache is neither read nor
    written (``reference_cache: off``); ``--quiet`` prints nothing on stderr."""
    from wetclutch import reference_cache, scenarios
    monkeypatch.setattr(reference_cache, "CACHE_DIR", tmp_path / "cache")
    calls = []
    monkeypatch.setitem(scenarios.SCENARIOS, "charging", lambda overrides, **kw: calls.append(kw) or charging_reference)
    out = tmp_path / "run"
    assert cli.main(["charging", "--engine", "monolithic", "--quiet", "--no-plots", "--rtol", "1e-7",
                     "--output", str(out)]) == 0
    assert calls == [{"rtol": 1e-7, "progress": None}] and not (tmp_path / "cache").exists()
    assert capsys.readouterr().err == ""
    info = json.loads((out / "kpis.json").read_text())["run"]
    assert info["reference_cache"] == "off" and info["rtol"] == 1e-7 and "reference_cache_file" not in info


class _CtrlCAt10ms:
    """The progress callback of the command (cli._Progress) replaced by a Ctrl-C once the run is 10 ms in
    (it is called after each interval between time events: the downshift's controller samples every 1 ms)."""

    def __init__(self, label):
        pass

    def __call__(self, fraction, t):
        if t >= 0.01:
            raise KeyboardInterrupt


def test_a_solve_interrupted_stores_nothing(tmp_path, monkeypatch, downshift_reference):
    """Ctrl-C in a solve that goes into the cache: the rows up to it are written as before (the solve's
    first rows), the cache gets no file; with ``--fresh-reference`` the entry it held stays as it was
    (nothing half-written replaces it)."""
    import pickle
    from wetclutch import reference_cache
    cache = tmp_path / "cache"
    monkeypatch.setattr(reference_cache, "CACHE_DIR", cache)
    monkeypatch.setattr(cli, "_Progress", _CtrlCAt10ms)
    kept = cache / f"downshift-{reference_cache.reference_key('downshift', {})}.pickle"
    for extra in ([], ["--fresh-reference"]):
        out = tmp_path / f"run{len(extra)}"
        assert cli.main(["downshift", "--engine", "monolithic", "--no-plots", "--output", str(out), *extra]) == 130
        info = json.loads((out / "kpis.json").read_text())["run"]
        assert info["status"] == "interrupted" and info["interrupted_during"] == "the monolithic run"
        record = json.loads((out / "run.json").read_text())
        assert record["status"] == "interrupted" and 0.009 < record["end_time"] < 0.02
        table, ref = read_timeseries(out), downshift_reference.result
        n = len(table)
        assert record["rows"] == n and 10 < n < len(ref) and np.array_equal(table.time, ref.time[:n])
        for name in ("downshift.hydraulics.chamber.pressure", "downshift.driveline.motor_speed"):
            assert np.allclose(table[name], ref[name][:n], rtol=1e-9, atol=1e-9)
        if not extra:
            assert [p.name for p in cache.iterdir() if not p.name.startswith(".")] == []    # the lock only
            kept.write_bytes(pickle.dumps(downshift_reference))    # an entry, for the --fresh-reference run
    assert kept.read_bytes() == pickle.dumps(downshift_reference)
    assert [p.name for p in cache.iterdir() if not p.name.startswith(".")] == [kept.name]
