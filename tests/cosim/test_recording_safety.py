"""Recording safety (issue 13 items 4 and 10, issue 14 item 6): what ``timeseries.csv`` and
``timeseries.parquet`` hold after a SIGKILL, a full disk, or a normal run, and that the CSV is a plain
table (header first) that the usual readers read without options.

The flush policy asserted here is the one stated in cosim/observers.py: the CSV gets the rows every
256 rows (or at the first row more than ``flush_seconds`` after its last write); the Parquet is
written as ``timeseries.parquet.part`` and renamed at close.
"""
import csv
import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest


from cosim import SystemStructure, read_timeseries, run
from cosim.errors import CosimError
from cosim.observer import recorder as observers
from cosim.observer.recorder import RecordingError, TimeSeriesRecorder

ROOT = Path(__file__).resolve().parents[2]


def recorder(out, columns=("A.x", "A.y"), units=("m", ""), types=("Real", "Real"), **kw):
    """A recorder of ``columns`` read from one array (returned with it)."""
    Y = np.zeros(len(columns))
    rec = TimeSeriesRecorder(list(columns), [(Y, i) for i in range(len(columns))], list(units), list(types),
                             out, **kw)
    return rec, Y


def csv_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a CSV, asserting that it ends on a complete line."""
    text = path.read_text()
    assert text.endswith("\n"), f"{path} ends inside a line: {text[-40:]!r}"
    lines = list(csv.reader(text.splitlines()))
    return lines[0], lines[1:]


# ---- issue 14 item 6: the header is the first line ------------------------------------------------------

def test_csv_first_line_is_the_quoted_header_and_units_are_a_mapping(tmp_path):
    cols = ["A.x", "B.v[1,2]", 'C."q"']
    rec, Y = recorder(tmp_path, cols, ["m", "", ""], ["Real", "Integer", "Boolean"])
    for k in range(3):
        Y[:] = (0.5 * k, k, k % 2)
        rec.record(k * 0.25)
    rec.close()
    first = (tmp_path / "timeseries.csv").read_text().splitlines()[0]
    assert first == 'time,A.x,"B.v[1,2]","C.""q"""'
    with open(tmp_path / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["time"]) for r in rows] == [0.0, 0.25, 0.5]
    assert [float(r["A.x"]) for r in rows] == [0.0, 0.5, 1.0]
    assert [r["B.v[1,2]"] for r in rows] == ["0", "1", "2"] and [r['C."q"'] for r in rows] == ["0", "1", "0"]
    assert rec.units == {"time": "s", "A.x": "m", "B.v[1,2]": "", 'C."q"': ""}
    schema = pq.read_schema(tmp_path / "timeseries.parquet")
    assert [schema.field(c).metadata[b"unit"] for c in ["time"] + cols] == [b"s", b"m", b"", b""]
    back = read_timeseries(tmp_path / "timeseries.csv")
    assert back.columns == ["time"] + cols and np.array_equal(back["B.v[1,2]"], [0, 1, 2])


def test_numpy_genfromtxt_with_names_reads_the_csv(tmp_path):
    rec, Y = recorder(tmp_path)
    for k in range(4):
        Y[:] = (k, -2.0 * k)
        rec.record(k * 0.1)
    rec.close()
    data = np.genfromtxt(tmp_path / "timeseries.csv", delimiter=",", names=True)
    assert data.dtype.names == ("time", "Ax", "Ay")              # genfromtxt drops the dots
    assert np.array_equal(data["Ay"], [0.0, -2.0, -4.0, -6.0]) and data["time"][-1] == 0.30000000000000004


def test_read_timeseries_reads_an_older_csv_with_a_units_comment(tmp_path):
    (tmp_path / "timeseries.csv").write_text("# units: s,m\r\ntime,A.x\r\n0,1\n0.5,2\n")
    t = read_timeseries(tmp_path)
    assert t.columns == ["time", "A.x"] and t.units == {"time": "s", "A.x": "m"}
    assert np.array_equal(t.data, [[0, 1], [0.5, 2]])


def test_read_timeseries_takes_the_units_of_a_csv_from_run_json(tmp_path):
    (tmp_path / "timeseries.csv").write_text("time,A.x\n0,1\n")
    (tmp_path / "run.json").write_text(json.dumps({"status": "failed", "units": {"time": "s", "A.x": "rad/s"}}))
    assert read_timeseries(tmp_path).units == {"time": "s", "A.x": "rad/s"}


def test_read_timeseries_drops_a_last_line_cut_by_a_crash(tmp_path):
    (tmp_path / "timeseries.csv").write_text("time,A.x\n0,1\n0.001,2\n0.002,3.")   # cut inside 3.25
    t = read_timeseries(tmp_path)
    assert len(t) == 2 and t.time[-1] == 0.001


# ---- issue 13 item 4: crash safety ------------------------------------------------------------------------

def test_parquet_sits_under_a_temporary_name_until_close(tmp_path):
    (tmp_path / "timeseries.parquet").write_bytes(b"an earlier run's file")
    rec, Y = recorder(tmp_path, block_rows=4)
    for k in range(10):
        Y[:] = (k, k)
        rec.record(k * 0.1)
    assert not (tmp_path / "timeseries.parquet").exists()        # the earlier run's file is gone
    assert (tmp_path / "timeseries.parquet.part").is_file()
    rec.close()
    assert not (tmp_path / "timeseries.parquet.part").exists()
    assert pq.read_table(tmp_path / "timeseries.parquet").column("A.x").to_pylist() == list(range(10))


def test_csv_is_written_on_time_but_parquet_row_groups_stay_whole(tmp_path, monkeypatch):
    clock = iter(np.arange(0.0, 100.0, 2.0))      # 2 s between two readings: past flush_seconds each time

    class Clock:
        perf_counter = staticmethod(lambda: float(next(clock)))
    monkeypatch.setattr(observers, "_time", Clock)
    rec, Y = recorder(tmp_path, block_rows=4, flush_seconds=1.0)
    for k in range(10):
        Y[:] = (k, k)
        rec.record(k * 0.1)
        assert len(csv_rows(tmp_path / "timeseries.csv")[1]) == k + 1    # each row on disk at once
    rec.close()
    assert [pq.ParquetFile(tmp_path / "timeseries.parquet").metadata.row_group(i).num_rows
            for i in range(3)] == [4, 4, 2]


CHILD = """
import sys, time
import numpy as np
from cosim.observer.recorder import TimeSeriesRecorder
Y = np.zeros(2)
rec = TimeSeriesRecorder(["A.x", "A.y"], [(Y, 0), (Y, 1)], ["m", ""], ["Real", "Real"], sys.argv[1],
                         flush_seconds=3600.0)
for k in range(int(sys.argv[2])):
    Y[:] = (k, -k)
    rec.record(k * 0.001)
print("recorded", flush=True)
time.sleep(600)
"""


def test_sigkill_keeps_the_csv_up_to_its_last_flush_and_no_parquet(tmp_path):
    out = tmp_path / "run"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(out), str(3 * 256 + 10)], cwd=ROOT,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline() == "recorded\n"
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    header, rows = csv_rows(out / "timeseries.csv")
    assert header == ["time", "A.x", "A.y"] and len(rows) == 3 * 256          # three flushes of 256 rows
    assert [float(r[1]) for r in rows] == list(range(768)) and rows[-1] == ["0.76700000000000002", "767", "-767"]
    assert not (out / "timeseries.parquet").exists() and (out / "timeseries.parquet.part").exists()
    assert len(read_timeseries(out)) == 768                                   # falls back to the CSV


# ---- issue 13 item 10: disk full -------------------------------------------------------------------------

@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 KiB tmpfs (skipped where mounting is not allowed)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=True)


def fill(rec, Y, rows=100_000):
    """Record random rows at t = k ms until the recorder raises; the error."""
    rng = np.random.default_rng(1)
    with pytest.raises(RecordingError) as info:
        for k in range(rows):
            Y[:] = rng.random(len(Y))
            rec.record(k * 1e-3)
        rec.close()
    rec.close()                                          # after the failure: nothing more, no error
    return info.value


def assert_whole_csv(path: Path, ncols: int) -> float:
    """The CSV holds whole rows at t = 0, 1 ms, ...; its last time."""
    header, rows = csv_rows(path)
    assert len(header) == ncols and rows and all(len(r) == ncols for r in rows)
    assert np.allclose([float(r[0]) for r in rows], np.arange(len(rows)) * 1e-3, rtol=1e-12, atol=0)
    return float(rows[-1][0])


def test_full_disk_stops_with_one_error_and_a_whole_csv(tiny_disk):
    rec, Y = recorder(tiny_disk, ["A.x", "A.y", "A.z"], ["m", "", ""], ["Real"] * 3)
    e = fill(rec, Y)
    assert isinstance(e, CosimError)
    last = assert_whole_csv(tiny_disk / "timeseries.csv", 4)
    assert e.time == pytest.approx(last + 1e-3)                      # the first row not on disk
    assert str(e) == (f"cannot write {tiny_disk / 'timeseries.csv'} at t = {last + 1e-3:.9g} s: No space left "
                      f"on device; {tiny_disk / 'timeseries.csv'} holds the rows up to t = {last:.9g} s, "
                      f"no timeseries.parquet was written")
    assert sorted(p.name for p in tiny_disk.iterdir()) == ["timeseries.csv"]
    assert len(read_timeseries(tiny_disk)) == round(last / 1e-3) + 1


def test_full_disk_while_writing_the_parquet(tiny_disk):
    rec, Y = recorder(tiny_disk, ["A.x", "A.y", "A.z", "A.w"], [""] * 4, ["Real"] * 4, block_rows=512,
                      formats=("parquet",))
    e = fill(rec, Y)
    assert str(e).startswith(f"cannot write {tiny_disk / 'timeseries.parquet.part'} at t = ")
    assert str(e).endswith(": No space left on device; no timeseries.parquet was written")
    assert e.time == pytest.approx(round(e.time / 0.512) * 0.512)         # the first row of a row group
    assert list(tiny_disk.iterdir()) == []


def test_full_disk_ends_a_run_as_failed_with_the_error_in_run_json(c_fmus, tiny_disk):
    s = SystemStructure(name="one", start_time=0.0, stop_time=20.0, base_step=1e-3)
    s.add_component("A", c_fmus["integrator"], parameters={"x0": 1.0, "u": 1.0})
    with pytest.raises(RecordingError, match=r"^cannot write .*timeseries.csv at t = .* No space left on device"):
        run(s, record=["A.x"], output_dir=tiny_disk)
    info = json.loads((tiny_disk / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["type"] == "RecordingError"
    last = assert_whole_csv(tiny_disk / "timeseries.csv", 2)
    assert info["error"]["time"] == pytest.approx(last + 1e-3) and not (tiny_disk / "timeseries.parquet").exists()
    assert info["files"] == sorted(p.name for p in tiny_disk.iterdir()) == ["run.json", "timeseries.csv"]


@pytest.fixture
def csv_disk_full(monkeypatch):
    """``arm(path)``: from then on, writes to ``path`` write half their bytes, then fail with ENOSPC."""
    real_write, armed = os.write, {}

    def write(fd, data):
        if armed.get("path") == os.readlink(f"/proc/self/fd/{fd}"):
            if not armed.get("partial"):
                armed["partial"] = True
                return real_write(fd, bytes(data[:len(data) // 2]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)
    monkeypatch.setattr(os, "write", write)
    return lambda path: armed.update(path=str(path))


def test_injected_enospc_in_a_csv_write_cuts_back_to_the_last_whole_row(tmp_path, csv_disk_full):
    rec, Y = recorder(tmp_path)
    for k in range(300):
        Y[:] = (k, k)
        rec.record(k * 1e-3)
    csv_disk_full(tmp_path / "timeseries.csv")
    with pytest.raises(RecordingError, match=r"at t = 0\.256 s: No space left on device; .* up to t = 0\.255 s") as e:
        for k in range(300, 600):
            rec.record(k * 1e-3)
    assert e.value.time == pytest.approx(0.256)     # the write of rows 256-511 failed half-way
    assert assert_whole_csv(tmp_path / "timeseries.csv", 3) == pytest.approx(0.255)
    rec.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["timeseries.csv"]


def test_injected_enospc_at_close_keeps_the_written_rows(tmp_path, csv_disk_full):
    rec, Y = recorder(tmp_path)
    for k in range(300):
        rec.record(k * 1e-3)
    csv_disk_full(tmp_path / "timeseries.csv")
    with pytest.raises(RecordingError, match=r"at t = 0\.256 s: .* up to t = 0\.255 s, no timeseries.parquet"):
        rec.close()
    assert assert_whole_csv(tmp_path / "timeseries.csv", 3) == pytest.approx(0.255)
    assert not (tmp_path / "timeseries.parquet").exists() and not (tmp_path / "timeseries.parquet.part").exists()


def test_injected_enospc_in_a_parquet_row_group(tmp_path, monkeypatch):
    def full(self, table, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(pq.ParquetWriter, "write_table", full)
    rec, Y = recorder(tmp_path, block_rows=8)
    with pytest.raises(RecordingError, match=r"timeseries\.parquet\.part at t = 0 s: No space left on device; "
                                             r".*timeseries\.csv holds the rows up to t = 0\.007 s") as e:
        for k in range(20):
            rec.record(k * 1e-3)
    assert e.value.time == 0.0
    assert assert_whole_csv(tmp_path / "timeseries.csv", 3) == pytest.approx(0.007)
    rec.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["timeseries.csv"]


def test_injected_enospc_in_the_parquet_footer_at_close(tmp_path, monkeypatch):
    real_close, calls = pq.ParquetWriter.close, []

    def full_once(self):
        calls.append(1)
        if len(calls) == 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_close(self)
    monkeypatch.setattr(pq.ParquetWriter, "close", full_once)
    rec, Y = recorder(tmp_path)
    for k in range(10):
        rec.record(k * 1e-3)
    with pytest.raises(RecordingError, match=r"timeseries\.parquet\.part at t = 0\.009 s: No space left on device; "
                                             r".*timeseries\.csv holds the rows up to t = 0\.009 s, no timeseries"):
        rec.close()
    assert assert_whole_csv(tmp_path / "timeseries.csv", 3) == pytest.approx(0.009)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["timeseries.csv"]


def test_an_output_dir_that_is_a_file_is_one_line_error(tmp_path):
    (tmp_path / "taken").write_text("x")
    with pytest.raises(RecordingError, match=rf"^cannot create {tmp_path / 'taken'}: File exists$"):
        recorder(tmp_path / "taken")


SEGV = """
import sys
from cosim import SystemStructure, run
s = SystemStructure(name="h", start_time=0.0, stop_time=1.0, base_step=1e-3)
s.add_component("A", sys.argv[1], parameters={"x0": 1.0})
s.add_component("C", sys.argv[2], parameters={"crash_mode": 1, "fault_time": 0.5})
run(s, record=["A.x"], output_dir=sys.argv[3], native=sys.argv[4] == "native")
"""


@pytest.mark.parametrize("engine", ["python", "native"])
def test_segfault_in_process_keeps_the_csv_up_to_its_last_write(c_fmus, tmp_path, engine):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-c", SEGV, str(c_fmus["integrator"]), str(c_fmus["hostile"]), str(out),
                        engine], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == -signal.SIGSEGV, r.stderr
    last = assert_whole_csv(out / "timeseries.csv", 2)
    assert 0.255 <= last < 0.5                       # the rows of the writes every 256 rows before the crash
    assert sorted(p.name for p in out.iterdir()) == ["timeseries.csv", "timeseries.parquet.part"]
