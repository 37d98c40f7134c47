"""The fault table (issue 8): crashing, hanging and failing FMUs, hostile archives and XML.

Every hostile artifact is built here, in fixtures, from the C test FMUs of tests/cfmus/
(``hostile`` crashes on request: crash_mode 1 segfault, 2 hang, 3 abort, 4 exit(3), 5 Inf; 6, which
logs from a thread of its own, is tests/cosim/test_cosim_native.py's).
Each test asserts the message the user gets and what is on disk afterwards. docs/reliability.md
has the same table in prose.
"""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import forked_cli
from cfmu_build import chain_system

from cosim import (CosimError, FMIStatusError, NonFiniteError, SlaveError, SystemStructure,
                   SystemStructureError, read_ssp, read_timeseries, run)
from cosim.files.safety import UnsafeInputError, parse_xml, safe_extract
from cosim.fmi.worker import WorkerCrashError, WorkerSlave, WorkerTimeoutError

FAULT_T = 0.02          # the faults happen in the step from 0.02 s
ROWS = 21               # rows on disk then: t = 0, 0.001, ..., 0.02


def hostile_system(fmus, crash_mode=0, fault_mode=0, stop_time=0.05):
    """A healthy integrator A and the hostile integrator C (not connected: A's results must survive)."""
    s = SystemStructure(name="hostile", start_time=0.0, stop_time=stop_time, base_step=1e-3)
    s.add_component("A", fmus["integrator"], parameters={"x0": 1.0})
    s.add_component("C", fmus["hostile"], parameters={"crash_mode": crash_mode, "fault_mode": fault_mode,
                                                       "fault_time": FAULT_T})
    return s


def assert_partial(out: Path, end=FAULT_T, rows=ROWS, component="C", status="failed"):
    table = read_timeseries(out)
    assert len(table) == rows and table.time[-1] == pytest.approx(end)
    assert np.allclose(table["A.x"], 1.0 + table.time)          # the healthy component's results
    assert len(read_timeseries(out / "timeseries.csv")) == rows
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == status and info["end_time"] == pytest.approx(end)
    if status == "failed":
        assert info["error"]["component"] == component
    return info


# ---- out-of-process FMUs: crashes and hangs ---------------------------------------------------------------

@pytest.mark.parametrize("crash_mode,cls,text", [
    (1, WorkerCrashError, "the FMU's worker process died of SIGSEGV (a crash in the FMU's code) during "
                          "fmi2DoStep at t = 0.02 s"),
    (3, WorkerCrashError, "died of SIGABRT (a crash in the FMU's code) during fmi2DoStep at t = 0.02 s"),
    (4, WorkerCrashError, "exited with status 3 during fmi2DoStep at t = 0.02 s"),
])
def test_crashing_fmu_in_a_worker(c_fmus, tmp_path, crash_mode, cls, text):
    with pytest.raises(cls) as info:
        run(hostile_system(c_fmus, crash_mode), isolate="C", output_dir=tmp_path, record=["A.x", "C.x"])
    e = info.value
    assert str(e).startswith("component 'C': ") and text in str(e)
    assert (e.component, e.function, e.time) == ("C", "fmi2DoStep", pytest.approx(FAULT_T))
    if crash_mode == 1:
        assert e.returncode == -11 and "Segmentation fault" in str(e)     # faulthandler's report
    info = assert_partial(tmp_path)
    assert info["error"]["type"] == cls.__name__ and info["isolated"] == {"C": 60.0}


def test_hanging_fmu_times_out(c_fmus, tmp_path):
    import time
    t0 = time.perf_counter()
    with pytest.raises(WorkerTimeoutError) as info:
        run(hostile_system(c_fmus, crash_mode=2), isolate="C", step_timeout=1.0, output_dir=tmp_path,
            record=["A.x", "C.x"])
    assert time.perf_counter() - t0 < 20
    msg = str(info.value)
    assert "component 'C': fmi2DoStep did not return within 1 s at t = 0.02 s" in msg
    assert "the FMU's worker process was killed" in msg
    assert_partial(tmp_path)


def test_isolation_by_annotation_and_cli(c_fmus, tmp_path):
    """wc:Isolation in the .ssd isolates C with its time-out; the CLI reports and exits 1."""
    s = hostile_system(c_fmus, crash_mode=2)
    s.component("C").isolate = True
    s.component("C").step_timeout = 0.5
    ssd = s.write_ssd(tmp_path / "sys")
    text = ssd.read_text()
    assert 'type="org.wetclutch.cosim"' in text and 'process="true"' in text and 'timeout="0.5"' in text
    back = read_ssp(ssd)
    assert (back.component("C").isolate, back.component("C").step_timeout) == (True, 0.5)
    assert back.component("A").isolate is None
    out = tmp_path / "out"
    proc = forked_cli.run("cosim.cli", ["run", str(ssd), "--output", str(out),
                                        "--record", "A.x", "--record", "C.x", "--no-progress", "-v", "--no-report"], timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "isolated (worker processes): C (time-out 0.5 s)" in proc.stdout
    assert "cosim: error: component 'C': fmi2DoStep did not return within 0.5 s at t = 0.02 s" in proc.stderr
    assert f"results up to t = 0.02 s are in {out}" in proc.stderr
    assert_partial(out)
    # --isolate none overrides the annotation; --isolate with an unknown name is refused
    proc = forked_cli.run("cosim.cli", ["run", str(ssd), "--isolate", "X", "--no-progress"], timeout=60)
    assert proc.returncode == 1 and "--isolate names unknown component(s) X" in proc.stderr


def test_segfault_via_cli_isolate_all(c_fmus, tmp_path):
    ssd = hostile_system(c_fmus, crash_mode=1).write_ssd(tmp_path / "sys")
    out = tmp_path / "out"
    proc = forked_cli.run("cosim.cli", ["run", str(ssd), "--isolate", "all",
                                        "--step-timeout", "30", "--output", str(out), "--record", "A.x", "--no-progress", "--no-report"], timeout=60)
    assert proc.returncode == 1
    assert "component 'C': the FMU's worker process died of SIGSEGV" in proc.stderr
    assert_partial(out)


def test_worker_results_equal_in_process(c_fmus):
    """The worker is transparent: bit-identical results (Jacobi and Gauss-Seidel with refresh)."""
    s = chain_system(c_fmus, stop_time=0.03)
    rec = ["A.x", "G.y", "B.x", "H.y"]
    for kw in ({}, {"algorithm": "gauss-seidel", "feedthrough": "refresh"}):
        a = run(s, record=rec, **kw)
        b = run(s, record=rec, isolate="all", **kw)
        assert np.array_equal(a.table.data, b.table.data)


def test_worker_state_and_values(c_fmus):
    w = WorkerSlave("W", c_fmus["integrator"], timeout=10)
    try:
        w.instantiate()
        w.setup_experiment(0.0, 1.0)
        w.set_values("Real", [3], [2.0])                      # x0
        w.enter_initialization_mode()
        w.exit_initialization_mode()
        w.bind({}, {})
        assert w.get_values("Real", [2]) == [2.0]
        state = w.get_state()
        assert w.do_step(0.0, 0.5) and w.get_values("Real", [2]) == [2.5]
        w.set_state(state)
        assert w.get_values("Real", [2]) == [2.0]
        w.free_state(state)
        w.terminate()
    finally:
        w.free()
    assert w._proc.returncode == 0


# ---- FMI status errors and non-finite outputs (in-process and isolated) ---------------------------------

@pytest.mark.parametrize("isolate", [None, "C"])
@pytest.mark.parametrize("fault_mode,status", [(1, "fmi2Error"), (2, "fmi2Fatal"), (3, "fmi2Discard")])
def test_fmi_status_errors(c_fmus, tmp_path, isolate, fault_mode, status):
    with pytest.raises(FMIStatusError) as info:
        run(hostile_system(c_fmus, fault_mode=fault_mode), isolate=isolate, output_dir=tmp_path,
            record=["A.x", "C.x"])
    msg = str(info.value)
    assert f"component 'C': fmi2DoStep returned {status} at t = 0.02 s (base step 20)" in msg
    assert "injected" in msg                                # the FMU's own log message
    assert assert_partial(tmp_path)["error"]["type"] == "FMIStatusError"


@pytest.mark.parametrize("isolate", [None, "C"])
@pytest.mark.parametrize("crash_mode,fault_mode,value", [(0, 5, "nan"), (5, 0, "inf")])
def test_non_finite_output(c_fmus, tmp_path, isolate, crash_mode, fault_mode, value):
    with pytest.raises(NonFiniteError, match=rf"component 'C': output 'x' is {value} at t = 0.021 s") as info:
        run(hostile_system(c_fmus, crash_mode, fault_mode), isolate=isolate, output_dir=tmp_path,
            record=["A.x", "C.x"])
    assert (info.value.component, info.value.variable) == ("C", "x")
    table = read_timeseries(tmp_path)
    assert table.time[-1] == pytest.approx(0.021) and not np.isfinite(table["C.x"][-1])


def test_non_finite_output_is_caught_between_recording_instants(c_fmus, tmp_path):
    """Every output the master reads (connected or recorded) is checked at every step, also
    between two recording instants: the run stops at the step that produced the NaN."""
    with pytest.raises(NonFiniteError, match=r"component 'C': output 'x' is nan at t = 0.021 s"):
        run(hostile_system(c_fmus, 0, 5), output_dir=tmp_path, record=["A.x", "C.x"], record_every=10)


# ---- hostile archives -----------------------------------------------------------------------------------

def rezip(src: Path, dst: Path, replace: dict | None = None, extra=(), drop=()) -> Path:
    """A copy of the archive ``src``: members replaced ({name: bytes}), added ((ZipInfo or name, bytes))."""
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename in drop:
                continue
            zout.writestr(info, replace.get(info.filename, zin.read(info)))
        for name, data in extra:
            zout.writestr(name, data)
    return dst


def symlink_info(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (0o120777 << 16)
    return info


@pytest.fixture
def hostile_fmus(c_fmus, tmp_path):
    src = c_fmus["integrator"]
    md = zipfile.ZipFile(src).read("modelDescription.xml").decode()
    d = tmp_path / "fmus"
    d.mkdir()
    data = src.read_bytes()
    (d / "truncated.fmu").write_bytes(data[:len(data) // 2])
    corrupt = bytearray(data)
    with zipfile.ZipFile(src) as z:
        info = z.getinfo("binaries/linux64/integrator.so")
        start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra) + 100
    corrupt[start:start + 64] = bytes(64)
    (d / "corrupt.fmu").write_bytes(bytes(corrupt))
    bomb = '<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">' \
           '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>'
    return {
        "zip_slip": rezip(src, d / "zipslip.fmu", extra=[("../../evil.txt", b"pwned")]),
        "absolute": rezip(src, d / "absolute.fmu", extra=[("/tmp/evil-absolute.txt", b"pwned")]),
        "symlink": rezip(src, d / "symlink.fmu", extra=[(symlink_info("resources/passwd"), b"/etc/passwd")]),
        "truncated": d / "truncated.fmu",
        "corrupt": d / "corrupt.fmu",
        "entities": rezip(src, d / "entities.fmu", replace={"modelDescription.xml": md.replace(
            "<fmiModelDescription", bomb + '<fmiModelDescription description="&lol3;"', 1).replace(
            ' description="der(x)', ' x-description="der(x)', 1).encode()}),
        "duplicate_vr": rezip(src, d / "duplicate.fmu", replace={"modelDescription.xml": md.replace(
            'name="x0" valueReference="3"', 'name="x0" valueReference="1"').encode()}),
        "no_interface": rezip(src, d / "none.fmu", replace={"modelDescription.xml": md.replace(
            "<CoSimulation", "<NoInterface").encode()}),
        "fmi3": rezip(src, d / "fmi3.fmu", replace={"modelDescription.xml": md.replace(
            'fmiVersion="2.0"', 'fmiVersion="3.0"').encode()}),
        "fmi4": rezip(src, d / "fmi4.fmu", replace={"modelDescription.xml": md.replace(
            'fmiVersion="2.0"', 'fmiVersion="4.0"').encode()}),
        "guid": rezip(src, d / "guid.fmu", replace={"modelDescription.xml": md.replace(
            "{8c4e810f-3df3-4a00-8276-176fa3c9f000}", "{00000000-0000-0000-0000-000000000000}").encode()}),
        "not_zip": _write(d / "notzip.fmu", b"this is not an FMU"),
    }


def _write(p: Path, data: bytes) -> Path:
    p.write_bytes(data)
    return p


def one_component(path, tmp_path):
    s = SystemStructure(name="one", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("A", path)
    return s


@pytest.mark.parametrize("case,text", [
    ("zip_slip", "member '../../evil.txt' has a '..' part (it leaves the extraction folder); refused"),
    ("absolute", "member '/tmp/evil-absolute.txt' has an absolute path; refused"),
    ("symlink", "member 'resources/passwd' is a symbolic link; links are refused"),
    ("truncated", "not an FMU: not a zip archive (or a truncated or corrupt one)"),
    ("corrupt", "not a valid zip archive (truncated or corrupt"),
    ("entities", "the XML declares DOCTYPE; DTDs and entity declarations are refused"),
    ("duplicate_vr", "duplicate value reference: Real variables 'u', 'x0' all have valueReference 1, and 2 of "
                     "them have start values"),
    ("no_interface", "the FMU has neither a Co-Simulation nor a Model Exchange interface"),
    ("fmi3", "the modelDescription has no instantiationToken"),     # an FMI 2.0 one that says 3.0
    ("fmi4", "FMI version '4.0' is not supported (FMI 2.0 and 3.0 only)"),
    ("guid", "GUID mismatch: the FMU's binary does not accept the modelDescription's guid"),
    ("not_zip", "not an FMU: not a zip archive"),
])
def test_hostile_fmu_refused(hostile_fmus, tmp_path, case, text):
    out = tmp_path / "out"
    with pytest.raises(CosimError) as info:
        run(one_component(hostile_fmus[case], tmp_path), output_dir=out)
    e = info.value
    assert text in str(e), str(e)
    assert "component 'A'" in str(e) and e.component == "A"
    assert isinstance(e, (SystemStructureError, SlaveError, UnsafeInputError))
    meta = json.loads((out / "run.json").read_text())          # the failure is on disk
    assert meta["status"] == "failed" and text in meta["error"]["message"]
    assert not (tmp_path / "evil.txt").exists() and not Path("/tmp/evil-absolute.txt").exists()


def test_corrupt_archive_found_when_extracting(hostile_fmus, tmp_path):
    """The corrupt member is found by its CRC when extracted (the listing is intact)."""
    with pytest.raises(UnsafeInputError, match="Bad CRC-32|Error -3|invalid"):
        safe_extract(hostile_fmus["corrupt"], tmp_path / "x")


def test_archive_size_limit(c_fmus, tmp_path, monkeypatch):
    import cosim.files.safety as safety
    monkeypatch.setattr(safety, "MAX_ARCHIVE_BYTES", 10_000)
    with pytest.raises(UnsafeInputError, match=r"more than 10000 bytes uncompressed"):
        safe_extract(c_fmus["integrator"], tmp_path / "x")
    monkeypatch.setattr(safety, "MAX_MEMBERS", 2)
    with pytest.raises(UnsafeInputError, match=r"4 members, more than the limit of 2"):
        safe_extract(c_fmus["integrator"], tmp_path / "y")


# ---- hostile SSP files ---------------------------------------------------------------------------------

@pytest.fixture
def ssd_dir(c_fmus, tmp_path):
    s = chain_system(c_fmus, stop_time=0.01)
    path = s.write_ssd(tmp_path / "good")
    return path


BILLION_LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
                  + "".join(f' <!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">\n'
                            for i in range(1, 10))
                  + ']>\n')


def test_entity_expansion_ssd(ssd_dir, tmp_path):
    text = ssd_dir.read_text()
    body = text.split("?>", 1)[1]
    bad = tmp_path / "bad" / "SystemStructure.ssd"
    bad.parent.mkdir()
    bad.write_text(BILLION_LAUGHS + body.replace('name="chain"', 'name="&lol9;"', 1))
    with pytest.raises(UnsafeInputError, match="the XML declares DOCTYPE; DTDs and entity declarations are refused"):
        read_ssp(bad)
    proc = forked_cli.run("cosim.cli", ["run", str(bad), "--output", str(tmp_path / "o")], timeout=60)
    assert proc.returncode == 1 and "DTDs and entity declarations are refused" in proc.stderr
    # the same in UTF-16 and as an external entity (XXE)
    bad.write_bytes((BILLION_LAUGHS + body).encode("utf-16"))
    with pytest.raises(UnsafeInputError, match="DOCTYPE"):
        read_ssp(bad)
    xxe = '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    bad.write_text(xxe + body.replace('name="chain"', 'name="&x;"', 1))
    with pytest.raises(UnsafeInputError, match="DOCTYPE"):
        read_ssp(bad)


def test_entities_in_ssv_refused(ssd_dir, tmp_path):
    ssv = ssd_dir.parent / "params.ssv"
    ssv.write_text(BILLION_LAUGHS + '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
                   'SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters>'
                   '<ssv:Parameter name="&lol9;"><ssv:Real value="1"/></ssv:Parameter></ssv:Parameters>'
                   '</ssv:ParameterSet>')
    text = ssd_dir.read_text().replace(
        "<ssd:ParameterBindings>", '<ssd:ParameterBindings><ssd:ParameterBinding source="params.ssv"/>', 1)
    ssd_dir.write_text(text)
    with pytest.raises(UnsafeInputError, match="params.ssv: the XML declares DOCTYPE"):
        read_ssp(ssd_dir)


def test_hostile_ssp_archives(ssd_dir, c_fmus, tmp_path):
    s = read_ssp(ssd_dir)
    good = s.write_ssp(tmp_path / "good.ssp")
    assert len(read_ssp(good).components) == 4
    slip = rezip(good, tmp_path / "slip.ssp", extra=[("../evil-ssp.txt", b"x")])
    with pytest.raises(UnsafeInputError, match=r"member '../evil-ssp.txt' has a '..' part"):
        read_ssp(slip)
    link = rezip(good, tmp_path / "link.ssp", extra=[(symlink_info("resources/x.fmu"), b"/etc/passwd")])
    with pytest.raises(UnsafeInputError, match="is a symbolic link"):
        read_ssp(link)
    data = good.read_bytes()
    (tmp_path / "trunc.ssp").write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(UnsafeInputError, match=r"not a valid zip archive \(truncated or corrupt"):
        read_ssp(tmp_path / "trunc.ssp")
    assert not (tmp_path / "evil-ssp.txt").exists()
    proc = forked_cli.run("cosim.cli", ["run", str(tmp_path / "trunc.ssp"), "--output",
                                        str(tmp_path / "o")], timeout=60)
    assert proc.returncode == 1 and "truncated or corrupt" in proc.stderr


def test_safe_parser_never_expands(tmp_path):
    """The parser itself (after the screen) loads no DTD and resolves no entity."""
    from lxml import etree
    from cosim.files.safety import xml_parser
    root = etree.fromstring(b'<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><r>&x;</r>', xml_parser())
    assert "root" not in (root.text or "") and not any("root:" in (e.text or "") for e in root.iter())
    with pytest.raises(UnsafeInputError):
        parse_xml(b'<!DOCTYPE r [<!ENTITY x "y">]><r>&x;</r>')
    assert parse_xml(b"<r a='1'/>").get("a") == "1"


def test_libcosim_reads_the_isolation_annotation(c_fmus, tmp_path):
    """libcosim ignores the org.wetclutch.cosim annotations (the file stays portable)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    s = chain_system(c_fmus, stop_time=0.01)
    s.component("B").isolate = True
    s.component("B").step_timeout = 5.0
    s.component("G").tolerance = 1e-6                             # wc:Solver: ignored by libcosim too
    path = s.write_ssd(tmp_path / "iso")
    ex = CosimExecution.from_ssp_file(str(path.parent), int(1e6))
    assert sorted(i.name.decode() for i in ex.slave_infos()) == ["A", "B", "G", "H"]
    assert ex.simulate_until(int(1e7))
    assert read_ssp(path, validate=True).warnings == []           # valid against the SSP schema


# ---- special files (issue 13 item 6): refused before anything reads them ---------------------------------

def bounded(code: str, tmp_path, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter, at most ``timeout`` s and 4 GiB of address space: a read
    of /dev/zero or an open of a FIFO that hangs fails the test fast instead of taking the machine."""
    import resource
    import textwrap

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4 * 1024 ** 3, 4 * 1024 ** 3))

    root = Path(__file__).resolve().parents[2]
    env = {**__import__("os").environ, "PYTHONPATH": str(root)}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit, env=env, cwd=tmp_path)


@pytest.fixture
def fifo(tmp_path):
    import os
    p = tmp_path / "pipe.fmu"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("kind", ["fifo", "dev_zero"])
def test_special_file_as_fmu_source(c_fmus, tmp_path, fifo, kind):
    source = fifo if kind == "fifo" else Path("/dev/zero")
    what = "a FIFO (named pipe)" if kind == "fifo" else "a character device"
    s = SystemStructure(name="special", start_time=0.0, stop_time=0.01, base_step=1e-3)
    s.add_component("A", c_fmus["integrator"])
    s.add_component("Z", source)
    folder = s.write_ssd(tmp_path / "sys").parent
    r = bounded(f"""
        from cosim import CosimError, check_system, read_ssp, run
        s = read_ssp({str(folder)!r})
        print("check:", "; ".join(str(e) for e in check_system(s).errors))
        try:
            run(s, output_dir={str(tmp_path / "out")!r})
        except CosimError as e:
            print("run:", e)
        """, tmp_path)
    expected = f"component 'Z': {source} is {what}, not a regular file; refused as an FMU before reading it"
    lines = r.stdout.splitlines()
    assert r.returncode == 0 and len(lines) == 2, r.stdout + r.stderr
    assert lines[0].startswith(f"check: {expected}") and lines[1].startswith("run: ") and expected in lines[1]
    meta = json.loads((tmp_path / "out" / "run.json").read_text())
    assert meta["status"] == "failed" and expected in meta["error"]["message"]


@pytest.mark.parametrize("kind", ["fifo", "dev_zero"])
def test_special_file_as_the_system(tmp_path, fifo, kind):
    source = str(fifo if kind == "fifo" else "/dev/zero")
    what = "a FIFO (named pipe)" if kind == "fifo" else "a character device"
    r = bounded(f"""
        import sys
        from cosim.cli import main
        sys.exit(main(["run", {source!r}, "--output", "out"]))
        """, tmp_path)
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().splitlines() == [f"cosim: error: {source} is {what}, not a regular file; refused as a "
                                             f"system before reading it (only regular files and folders are read)"]
    from cosim.errors import UnsafeSystemFileError
    import re
    with pytest.raises(UnsafeSystemFileError, match=re.escape(f"{source} is {what}")):   # and no hang in process
        read_ssp(source)


def test_special_file_as_parameter_file_or_archive(ssd_dir, fifo, tmp_path):
    text = ssd_dir.read_text().replace("<ssd:ParameterBindings>", f'<ssd:ParameterBindings><ssd:ParameterBinding '
                                       f'source="{fifo}"/>', 1)
    assert text != ssd_dir.read_text()
    ssd_dir.write_text(text)
    with pytest.raises(UnsafeInputError, match=r"pipe.fmu is a FIFO \(named pipe\), not a regular file; refused "
                                               r"as a parameter file \(component '\w+'\)"):
        read_ssp(ssd_dir)
    with pytest.raises(UnsafeInputError, match="is a FIFO"):
        safe_extract(fifo, tmp_path / "x")
    with pytest.raises(UnsafeInputError, match="is a FIFO"):
        parse_xml(fifo)


def test_refuse_special_names_what_the_path_is(tmp_path, fifo):
    import socket
    from cosim.files.safety import refuse_special
    sock_path = tmp_path / "s.sock"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    try:
        for path, kind in ((sock_path, "a socket"), (fifo, "a FIFO (named pipe)"), ("/dev/null", "a character device")):
            with pytest.raises(UnsafeInputError) as info:
                refuse_special(path, "an FMU")
            assert str(info.value) == (f"{path} is {kind}, not a regular file; refused as an FMU before reading it "
                                       f"(only regular files and folders are read)")
    finally:
        sock.close()
    (tmp_path / "f").write_text("x")
    for ok in (tmp_path / "f", tmp_path, tmp_path / "missing"):     # regular, folder, missing: the caller's
        refuse_special(ok)


# ---- an .ssp archive may load only what it holds (issue 13 item 7) -------------------------------------------

def ssp_with_source(good: Path, target: Path, source: str, component: str = "A") -> Path:
    """``good`` with the source of ``component`` replaced by ``source``."""
    ssd = zipfile.ZipFile(good).read("SystemStructure.ssd").decode()
    old = f'name="{component}" source="'
    i = ssd.index(old) + len(old)
    j = ssd.index('"', i)
    return rezip(good, target, replace={"SystemStructure.ssd": (ssd[:i] + source + ssd[j:]).encode()})


@pytest.mark.parametrize("how", ["relative", "absolute", "file_url"])
def test_ssp_source_outside_the_archive_refused(ssd_dir, c_fmus, tmp_path, how):
    good = read_ssp(ssd_dir).write_ssp(tmp_path / "good.ssp")
    outside = tmp_path / "x" / "Motor.fmu"
    outside.parent.mkdir()
    outside.write_bytes(c_fmus["integrator"].read_bytes())
    source = {"relative": "../../../../../../../../.." + str(outside), "absolute": str(outside),
              "file_url": "file://" + str(outside)}[how]
    bad = ssp_with_source(good, tmp_path / "bad.ssp", source)
    with pytest.raises(UnsafeInputError) as info:
        read_ssp(bad)
    e = info.value
    assert isinstance(e, SystemStructureError) and e.component == "A"
    assert str(e) == (f"{bad}: component 'A': source {source!r} resolves to {outside}, outside the archive; refused "
                      f"(an .ssp archive may load only the files it holds; --allow-external-sources / "
                      f"allow_external_sources=True permits it)")
    allowed = read_ssp(bad, allow_external_sources=True)
    assert allowed.component("A").path == outside
    out = tmp_path / "out"
    run(allowed, output_dir=out)                                  # and it runs, when allowed
    assert json.loads((out / "run.json").read_text())["status"] == "completed"


def test_ssp_parameter_file_outside_the_archive_refused(ssd_dir, tmp_path):
    good = read_ssp(ssd_dir).write_ssp(tmp_path / "good.ssp")
    ssv = tmp_path / "host.ssv"
    ssv.write_text('<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
                   'SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters/></ssv:ParameterSet>')
    ssd = zipfile.ZipFile(good).read("SystemStructure.ssd").decode()
    text = ssd.replace("<ssd:ParameterBindings>", f'<ssd:ParameterBindings><ssd:ParameterBinding source="{ssv}"/>', 1)
    bad = rezip(good, tmp_path / "bad.ssp", replace={"SystemStructure.ssd": text.encode()})
    with pytest.raises(UnsafeInputError, match=r"parameter file: source '.*host.ssv' resolves to .*, outside the "
                                               r"archive; refused"):
        read_ssp(bad)
    assert read_ssp(bad, allow_external_sources=True).components


def test_folder_systems_keep_sources_outside(ssd_dir, c_fmus, tmp_path):
    """A folder system or a loose .ssd may point anywhere (the project's systems use ../../build/fmus)."""
    s = read_ssp(ssd_dir)
    assert all(ssd_dir.parent.resolve() not in c.path.parents for c in s.components)
    assert read_ssp(ssd_dir.parent).component("A").path == c_fmus["integrator"].resolve()
