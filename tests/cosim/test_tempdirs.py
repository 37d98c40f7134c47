"""The master's temporaries (issue 13 item 5): named cosim-<pid>-..., removed on every exit path
the process has, and the ones of dead processes removed by the next process.

The end-to-end cases run the master in a subprocess with TMPDIR pointing to a folder of the test,
so that what it leaves behind (or not) can be listed.
"""
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from cfmu_build import chain_system

from cosim.files.tempdirs import PATTERN, TempRegistry

ROOT = Path(__file__).resolve().parents[2]


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def master(code: str, tmpdir: Path, timeout: float = 60.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, TMPDIR=str(tmpdir), PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'tests'}")
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True,
                          text=True, timeout=timeout)


def entries(tmpdir: Path) -> list[str]:
    return sorted(p.name for p in tmpdir.iterdir() if p.name.startswith("cosim"))


# ---- the registry ----------------------------------------------------------------------------------------

def test_names_carry_the_pid_and_remove_forgets(tmp_path):
    reg = TempRegistry(tmp_path)
    d = Path(reg.mkdtemp("Gear box.1"))
    fd, f = reg.mkstemp("md", suffix=".xml")
    os.close(fd)
    assert d.name.startswith(f"cosim-{os.getpid()}-Gear_box_1-") and d.is_dir()
    assert Path(f).name.startswith(f"cosim-{os.getpid()}-md-") and f.endswith(".xml")
    assert PATTERN.match(d.name).group(1) == str(os.getpid())
    assert set(reg.entries()) == {str(d), f}
    reg.remove(d)
    assert not d.exists() and reg.entries() == [f]
    reg.remove_all()
    assert not Path(f).exists() and reg.entries() == []


def test_sweep_removes_only_our_names_of_dead_processes(tmp_path):
    dead, live = dead_pid(), os.getppid()
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("x")
    names = {
        f"cosim-{dead}-ssp-abc": "dir", f"cosim-{dead}-md-abc.xml": "file",                  # removed
        f"cosim-{live}-ssp-abc": "dir", "cosim-ssp-abc": "dir", f"cosim-{dead}": "dir",      # kept
        f"other-{dead}-ssp-abc": "dir", f"cosim-{dead}-link-abc": "link",
    }
    root = tmp_path / "tmp"
    root.mkdir()
    for name, kind in names.items():
        p = root / name
        if kind == "dir":
            p.mkdir()
            (p / "modelDescription.xml").write_text("x")
        elif kind == "file":
            p.write_text("x")
        else:
            p.symlink_to(outside)
    removed = TempRegistry(root).sweep_dead()
    assert sorted(p.name for p in removed) == sorted([f"cosim-{dead}-md-abc.xml", f"cosim-{dead}-ssp-abc"])
    assert sorted(p.name for p in root.iterdir()) == sorted(set(names) - {p.name for p in removed})
    assert (outside / "keep.txt").exists()           # a link is never followed


def test_the_first_temporary_of_a_process_sweeps(tmp_path):
    dead = dead_pid()
    (tmp_path / f"cosim-{dead}-A-xyz").mkdir()
    reg = TempRegistry(tmp_path)
    d = reg.mkdtemp("B")
    assert [p.name for p in tmp_path.iterdir()] == [Path(d).name]


# ---- end to end: what a run leaves in the temporary folder ------------------------------------------------

def test_a_failed_run_leaves_nothing(c_fmus, tmp_path):
    """A run that fails (fmi2Error from C at t = 0.02 s), with one component isolated and the system
    read from an .ssp archive: extraction folders, model description copies, worker logs all go."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    s = chain_system(c_fmus, stop_time=0.05)
    s.add_component("C", c_fmus["integrator"], parameters={"fault_mode": 1, "fault_time": 0.02})
    ssp = s.write_ssp(tmp_path / "chain.ssp")
    r = master(f"""
        from cosim import read_ssp, run, CosimError
        try:
            run(read_ssp({str(ssp)!r}), isolate="C,G", output_dir={str(tmp_path / "out")!r})
        except CosimError as e:
            print("failed:", e)
        """, tmp)
    assert "failed: component 'C': fmi2DoStep returned fmi2Error" in r.stdout, r.stdout + r.stderr
    assert entries(tmp) == []


def test_a_killed_run_is_cleaned_up_by_the_next(c_fmus, tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    ssp = chain_system(c_fmus).write_ssp(tmp_path / "chain.ssp")
    r = master(f"""
        import os, signal
        from cosim import read_ssp
        from cosim.fmi.slave import FMUSlave
        from cosim.fmi.worker import WorkerSlave
        s = read_ssp({str(ssp)!r})
        a = FMUSlave("A", s.component("A").path)
        w = WorkerSlave("G", s.component("G").path)
        print(w.pid, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
        """, tmp)
    assert r.returncode == -signal.SIGKILL, r.stderr
    left = entries(tmp)
    kinds = {PATTERN.match(n).group(0).split("-")[2] for n in left}
    assert {"ssp", "A", "G", "worker_G"} <= kinds, left          # what a SIGKILL leaves
    worker = int(r.stdout.split()[0])
    for _ in range(100):                                           # the worker dies with its master
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    r2 = master("""
        from cosim.files.tempdirs import TEMP
        print(TEMP.mkdtemp("next"))
        """, tmp)
    assert r2.returncode == 0, r2.stderr
    assert entries(tmp) == []            # the dead ones swept at the start, its own removed at exit


def test_an_ssp_without_a_system_is_removed_at_once(tmp_path):
    """The extraction folder of an archive that fails to read goes at once, not at exit."""
    import zipfile
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    ssp = tmp_path / "empty.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("resources/readme.txt", "no system here")
    r = master(f"""
        import os
        from cosim import SystemStructureError, read_ssp
        try:
            read_ssp({str(ssp)!r})
        except SystemStructureError as e:
            print(e)
        print(sorted(os.listdir({str(tmp)!r})))
        """, tmp)
    assert r.stdout.splitlines() == [f"{ssp}: the archive has no SystemStructure.ssd", "[]"], r.stdout + r.stderr
