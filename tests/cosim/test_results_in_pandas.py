"""The results load in pandas as the README says, with no options (pandas is installed by the
README's install command, the test extra: issue 24 item 6)."""
import numpy as np
from cfmu_build import chain_system

from cosim import run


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
