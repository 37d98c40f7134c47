"""Results of FMI 3.0 runs (issue 18 item 2): one column per array element named
``comp.var[i,j]`` and always CSV-quoted, native Parquet types (uint64 stays uint64, int8, float32,
bool), 64-bit integers exact end to end (in memory, CSV, Parquet and read back), and FMI 2.0
results unchanged in type."""
import csv

import numpy as np
import pyarrow.parquet as pq

import cfmu3_build
import cosim
from cosim.observer.recorder import read_timeseries

c_fmi3_fmus = cfmu3_build.c_fmi3_fmus     # the session fixture

EXTREMES = {"u_uint64": 2 ** 64 - 2, "u_int64": -2 ** 63, "u_uint32": 2 ** 32 - 1, "u_int8": -128,
            "u_float32": 0.1, "u_boolean": False}


def test_64_bit_integers_are_exact_everywhere(c_fmi3_fmus, tmp_path):
    out = tmp_path / "types"
    r = cosim.run(str(c_fmi3_fmus["types3"]), step_size=0.5, stop_time=1.0, output_dir=out,
                  parameters={f"types3.{k}": v for k, v in EXTREMES.items()})
    assert r["types3.y_uint64"].dtype == np.uint64 and r["types3.y_uint64"].tolist() == [2 ** 64 - 2] * 3
    assert r["types3.y_int64"].tolist() == [-2 ** 63] * 3 and r["types3.y_uint32"].tolist() == [2 ** 32 - 1] * 3
    with open(out / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[-1]["types3.y_uint64"] == str(2 ** 64 - 2) and rows[-1]["types3.y_int64"] == str(-2 ** 63)
    assert rows[-1]["types3.y_int8"] == "-128" and rows[-1]["types3.y_boolean"] == "0"
    assert float(rows[-1]["types3.y_float32"]) == float(np.float32(0.1))
    table = pq.read_table(out / "timeseries.parquet")
    types = {f.name: str(f.type) for f in table.schema}
    assert (types["types3.y_uint64"], types["types3.y_int64"], types["types3.y_uint32"]) == ("uint64", "int64",
                                                                                             "uint32")
    assert (types["types3.y_int8"], types["types3.y_float32"], types["types3.y_boolean"]) == ("int8", "float", "bool")
    assert table.column("types3.y_uint64").to_pylist() == [2 ** 64 - 2] * 3
    back = read_timeseries(out)
    assert back["types3.y_uint64"].tolist() == [2 ** 64 - 2] * 3 and back["types3.y_int64"].tolist() == [-2 ** 63] * 3


def test_array_elements_are_columns_with_quoted_names(c_fmi3_fmus, tmp_path):
    out = tmp_path / "arrays"
    r = cosim.run(str(c_fmi3_fmus["arrays3"]), step_size=0.5, stop_time=1.0, output_dir=out)
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header.startswith('time,"arrays3.y[1]","arrays3.y[2]","arrays3.y[3]","arrays3.table[1,1]"')
    assert header.endswith(',"arrays3.table[2,3]",arrays3.sum')
    with open(out / "timeseries.csv", newline="") as fh:
        names = next(csv.reader(fh))
    assert names == ["time"] + [c for c in r.columns if c != "time"]
    assert read_timeseries(out)["arrays3.table[2,3]"].tolist() == [6.0] * 3


def test_fmi2_columns_keep_their_types(c_fmus, tmp_path):
    from cfmu_build import chain_system
    out = tmp_path / "chain"
    cosim.run(chain_system(c_fmus), output_dir=out, record=["A.x", "A.step_count"])
    types = {f.name: str(f.type) for f in pq.read_table(out / "timeseries.parquet").schema}
    assert types == {"time": "double", "A.x": "double", "A.step_count": "int64"}


def test_string_and_binary_are_recorded_as_text_and_hex(c_fmi3_fmus, tmp_path):
    out = tmp_path / "text"
    text = 'a "quoted", text\twith ä'
    r = cosim.run(str(c_fmi3_fmus["types3"]), step_size=0.5, stop_time=1.0, output_dir=out,
                  parameters={"types3.u_string": text, "types3.u_binary": "00ff00"})
    assert r["types3.y_string"].tolist() == [text] * 3 and r["types3.y_binary"].tolist() == [b"\x00\xff\x00"] * 3
    with open(out / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [row["types3.y_string"] for row in rows] == [text] * 3
    assert [row["types3.y_binary"] for row in rows] == ["00ff00"] * 3
    table = pq.read_table(out / "timeseries.parquet")
    assert str(table.schema.field("types3.y_string").type) == "string"
    assert str(table.schema.field("types3.y_binary").type) == "binary"
    back = read_timeseries(out)
    assert back["types3.y_binary"].tolist() == [b"\x00\xff\x00"] * 3 and back["types3.y_string"][0] == text
    (out / "timeseries.parquet").unlink()            # the CSV alone: numbers and text read back
    back = read_timeseries(out)
    assert back["types3.y_string"].tolist() == [text] * 3 and back["types3.y_binary"].tolist() == ["00ff00"] * 3
    assert back["types3.y_int8"].tolist() == [-128.0] * 3
    assert "String or Binary variables are recorded" in r.info["engine_note"]
