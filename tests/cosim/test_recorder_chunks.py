"""The recorder keeps each row once (cosim.observer.recorder: blocks are windows of chunks kept for
the table): the table holds every row recorded, in order, whatever the chunk size against the
rows, the same rows as the files on disk, and a run of one chunk's rows is a view, not a copy."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.observer import recorder as recorder_module
from cosim.observer.recorder import TimeSeriesRecorder, read_timeseries


def _record(rec, Y, N, rows: int, first: int = 0) -> None:
    for k in range(first, first + rows):
        Y[:] = (k, 2.0 * k)
        N[0] = k
        rec.record(k * 0.1)


@pytest.mark.parametrize("expected", [None, 1, 7, 10, 11, 12, 40])
@pytest.mark.parametrize("output", [False, True])
def test_the_table_is_every_row_once_in_order(tmp_path, expected, output):
    Y, N = np.zeros(2), np.zeros(1, dtype=np.int32)
    rec = TimeSeriesRecorder(["A.y", "A.z", "A.n"], [(Y, 0), (Y, 1), (N, 0)], ["m", "", ""],
                             ["Real", "Real", "Integer"], tmp_path if output else None, block_rows=4,
                             expected_rows=expected)
    _record(rec, Y, N, 6)
    middle = rec.table()                              # mid-run: the rows so far, unchanged by later rows
    assert np.array_equal(middle["A.n"], np.arange(6)) and rec.last_time == pytest.approx(0.5)
    _record(rec, Y, N, 9, first=6)
    rec.close()
    t = rec.table()
    assert len(t) == 15 and rec.rows == 15
    assert np.array_equal(t.time, np.arange(15) * 0.1)
    assert np.array_equal(t["A.z"], 2.0 * np.arange(15)) and np.array_equal(t["A.n"], np.arange(15))
    assert np.array_equal(middle["A.z"], 2.0 * np.arange(6))
    if output:                                       # the files hold the same rows
        on_disk = read_timeseries(tmp_path)
        assert np.array_equal(on_disk["A.z"], t["A.z"]) and np.array_equal(on_disk.time, t.time)


def test_one_chunk_of_rows_is_its_table_without_a_copy():
    Y, N = np.zeros(2), np.zeros(1, dtype=np.int32)
    rec = TimeSeriesRecorder(["A.y", "A.z", "A.n"], [(Y, 0), (Y, 1), (N, 0)], block_rows=4, expected_rows=15)
    _record(rec, Y, N, 15)
    rec.close()
    data = rec.table().data
    assert data.shape == (15, 4) and data.flags["C_CONTIGUOUS"]
    assert data.base is not None and np.shares_memory(data, rec._chunks[0][0])
    assert np.array_equal(data[:, 3], np.arange(15))


def test_more_rows_than_expected_go_on_in_a_new_chunk():
    """Expected 5 rows (two blocks of 4: a chunk of 8), 21 recorded: three chunks, one table."""
    Y, N = np.zeros(2), np.zeros(1, dtype=np.int32)
    rec = TimeSeriesRecorder(["A.y", "A.z", "A.n"], [(Y, 0), (Y, 1), (N, 0)], block_rows=4, expected_rows=5)
    _record(rec, Y, N, 21)
    assert len(rec._chunks) == 2
    rec.close()
    assert np.array_equal(rec.table()["A.n"], np.arange(21))


def test_a_chunk_is_bounded_in_bytes(monkeypatch):
    monkeypatch.setattr(recorder_module, "CHUNK_BYTES", 8 * 4 * 4 * 3)    # three blocks of 4 rows of 4 columns
    assert recorder_module._chunk_rows(4, 10 ** 9, 4) == 12
    assert recorder_module._chunk_rows(4, None, 4) == 4 and recorder_module._chunk_rows(4, 9, 4) == 12
    assert recorder_module._chunk_rows(4, 1, 10 ** 9) == 4                # at least one block


def test_without_keeping_the_table_is_the_rows_not_yet_written(tmp_path):
    Y, N = np.zeros(2), np.zeros(1, dtype=np.int32)
    rec = TimeSeriesRecorder(["A.y", "A.z", "A.n"], [(Y, 0), (Y, 1), (N, 0)], output_dir=tmp_path, block_rows=4,
                             keep_in_memory=False, expected_rows=100)
    _record(rec, Y, N, 10)
    assert np.array_equal(rec.table()["A.n"], [8, 9])
    rec.close()
    assert len(rec.table()) == 0
    assert np.array_equal(read_timeseries(tmp_path)["A.n"], np.arange(10))
