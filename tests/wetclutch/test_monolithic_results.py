"""The monolithic engine writes the files the co-simulation writes (issue 14 item 6):
timeseries.csv with the header as its first line, timeseries.parquet with the units in the field
metadata, run.json with the units, and kpis.json."""
import csv
import json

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
