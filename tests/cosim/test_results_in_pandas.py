"""The results load in pandas as the README says, with no options (pandas is installed by the
README's install command, the test extra: issue 24 item 6)."""
import numpy as np
import pytest
from cfmu_build import chain_system

from cosim import run
from cosim.observer.column_types import (ARROW_TYPES, BIT_TYPES, VALUE_TYPES, arrow_array, arrow_type, column_values,
                                         numpy_values, source_view)

#: the integer and Boolean kinds (their columns hold whole numbers)
INTEGERS = {k for k, v in ARROW_TYPES.items() if v.startswith(("int", "uint", "bool"))}


def test_pandas_reads_the_results_with_no_options(c_fmus, tmp_path):
    import pandas     # here, not at collection: 0.8 s of CPU in every pytest-xdist worker
    result = run(chain_system(c_fmus), record=["A.x", "B.x", "G.y"], output_dir=tmp_path / "run")
    csv = pandas.read_csv(tmp_path / "run" / "timeseries.csv")
    parquet = pandas.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert list(csv.columns) == list(parquet.columns) == ["time", "A.x", "B.x", "G.y"]
    for column in csv.columns:
        np.testing.assert_array_equal(csv[column].to_numpy(), np.asarray(result[column]))
        np.testing.assert_array_equal(parquet[column].to_numpy(), np.asarray(result[column]))
    np.testing.assert_allclose(csv["A.x"], 1.0 + csv["time"])          # the chain's x = 1 + t


def test_writing_the_results_does_not_import_pandas(c_fmus, tmp_path):
    """A run writes its Parquet without pandas (pyarrow.array imports it to ask about each argument:
    0.4 s of CPU in every command), and reading the results back needs none either."""
    import subprocess
    import sys
    system = chain_system(c_fmus).write_ssd(tmp_path / "chain")
    code = ("import sys, cosim; r = cosim.run(sys.argv[1], output_dir=sys.argv[2]); "
            "t = cosim.read_timeseries(sys.argv[2]); assert len(t.time) == r.info['rows'] > 10; "
            "print('pandas' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code, str(system), str(tmp_path / "run")], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.split() == ["False"], proc.stderr


@pytest.mark.parametrize("kind", sorted(set(ARROW_TYPES) - set(VALUE_TYPES)))
def test_the_parquet_columns_are_what_pyarrow_gives(kind):
    """column_types.arrow_array and numpy_values (the recorder's, without pandas) against pyarrow.array
    and to_numpy for every numeric and Boolean type: the same type and values, NaN kept, a sliced chunk
    read from its offset; an integer outside the column's range refused as pyarrow.array refuses it."""
    import pyarrow as pa
    target = arrow_type(kind)
    numbers = [0, 1, 3, 0, 1, 2, 1, 0, 7, 1, 0, 1]
    if kind in BIT_TYPES:
        column = source_view(np.array(numbers, dtype=BIT_TYPES[kind]))
    else:
        column = np.array(numbers + ([] if kind in INTEGERS else [np.nan, -2.5]), dtype=float)
    values = column_values(column, kind)
    ours, theirs = arrow_array(values, target), pa.array(values, type=target)
    assert ours.type == theirs.type == target and ours.null_count == theirs.null_count == 0
    assert ours.to_pylist() == theirs.to_pylist() or kind not in INTEGERS
    got, expected = numpy_values(ours), theirs.to_numpy(zero_copy_only=False)
    assert got.dtype == expected.dtype
    np.testing.assert_array_equal(got, expected)
    chunked = pa.chunked_array([theirs.slice(3, 5), theirs.slice(9)])
    np.testing.assert_array_equal(numpy_values(chunked), chunked.to_numpy())
    if kind in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32"):
        big = np.array([2 ** 33], dtype=np.int64)
        with pytest.raises(pa.ArrowInvalid) as expected_error:
            pa.array(big, type=target)
        with pytest.raises(pa.ArrowInvalid, match=str(expected_error.value).split(":")[0]):
            arrow_array(big, target)
