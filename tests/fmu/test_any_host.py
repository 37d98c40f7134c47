"""The any-host checks of issue 26, item 7 (tests/any_host.py), on the C FMUs of the repository: they
pass where they must, and each finds what it is for in an FMU made to fail it."""
from __future__ import annotations

import re
import shutil
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from any_host import fmu_check, fmu_python_references, python_references, run_without_python
import cfmu3_build
import cfmu_me_build
from fmu.cfmu import fmi_headers
from fmu.standalone.toolchain import build_fmu_binaries

import platform_hosts as ph

c_me_fmus = cfmu_me_build.c_me_fmus          # the session fixtures
c_fmi3_fmus = cfmu3_build.c_fmi3_fmus
CLEAN = {"warnings": [], "errors": []}


@pytest.fixture(scope="session")
def linux_host(tmp_path_factory) -> Path:
    return ph.build_host(2, "x86_64-linux", tmp_path_factory.mktemp("any_host"))


def test_fmu_check_passes_the_c_fmus_of_every_kind(c_fmus, c_me_fmus, c_fmi3_fmus):
    """FMI 2.0 Co-Simulation (the vendor vehicle), Model Exchange (harmonic), FMI 3.0 CS (gain3)."""
    for fmu in (c_fmus["vehicle_kmh"], c_me_fmus["harmonic"], c_fmi3_fmus["gain3"]):
        assert fmu_check(fmu) == CLEAN, fmu.name


def _rewrite(fmu: Path, out: Path, drop: str | None = None, edit=None) -> Path:
    """A copy of ``fmu`` without the entries matching ``drop``, its model description through ``edit``."""
    with zipfile.ZipFile(fmu) as old, zipfile.ZipFile(out, "w") as new:
        for info in old.infolist():
            if drop and re.search(drop, info.filename):
                continue
            data = old.read(info)
            if info.filename == "modelDescription.xml" and edit:
                data = edit(data.decode()).encode()
            new.writestr(info, data)
    return out


def test_fmu_check_finds_what_fmucheck_finds(c_fmus, tmp_path):
    fmu = c_fmus["vehicle_kmh"]
    no_binary = fmu_check(_rewrite(fmu, tmp_path / "a.fmu", drop=r"^binaries/"))
    assert no_binary["errors"] == ["CoSimulation: no binary binaries/linux64/vehicle_kmh.so"]
    bad_xml = fmu_check(_rewrite(fmu, tmp_path / "b.fmu", edit=lambda x: x.replace('unit="km/h"', 'unit="furlong"')))
    assert bad_xml["errors"] and all(e.startswith("validation: ") for e in bad_xml["errors"]), bad_xml
    # the injected fault of the vendor scaffolding (fault_mode 1: fmi2Error at fault_time) in the default run
    found = fmu_check(fmu, start_values={"fault_mode": 1, "fault_time": 0.5})
    assert any("CoSimulation: log 3:" in e for e in found["errors"]), found       # the FMU's message
    assert any("CoSimulation: simulation failed" in e for e in found["errors"]), found
    lonely = tmp_path / "lonely.c"
    lonely.write_text('#include "fmi2Functions.h"\nconst char *fmi2GetVersion(void) { return fmi2Version; }\n')
    lib = tmp_path / "vehicle_kmh.so"
    subprocess.run(["gcc", "-shared", "-fPIC", f"-I{fmi_headers()}", "-o", str(lib), str(lonely)], check=True)
    partial = _rewrite(fmu, tmp_path / "d.fmu", drop=r"^binaries/")
    with zipfile.ZipFile(partial, "a") as zf:
        zf.write(lib, "binaries/linux64/vehicle_kmh.so")
    assert re.search(r"does not export 33 FMI 2 function", " ".join(fmu_check(partial)["errors"]))


@pytest.mark.slow   # zig's cross-compiler (each target's C library built once per machine: the slow marker)
def test_the_c_host_runs_the_fmu_with_an_empty_environment_and_no_python(c_fmus, linux_host, tmp_path):
    fmu = c_fmus["vehicle_kmh"]
    md = read_model_description(str(fmu))
    unzipped = extract(str(fmu), unzipdir=str(tmp_path / "vehicle"))
    script = "inst 0 v 1\nsetup 0 0\nenter 0\nexit 0\n" + "".join(
        f"set 0 1 {300.0 + k!r}\nstep 0 {k * 1e-3!r} 0.001\nget 0 2 3 4\n" for k in range(50)) + "free 0\n"
    bare = run_without_python([str(linux_host), unzipped, "vehicle_kmh", md.guid], script)
    usual = subprocess.run([str(linux_host), unzipped, "vehicle_kmh", md.guid], input=script, capture_output=True,
                           text=True, timeout=120)
    assert bare.returncode == 0, bare.stderr
    lines = bare.stdout.splitlines()
    assert lines == usual.stdout.splitlines() and len([x for x in lines if x.startswith("get 0")]) == 50
    env = run_without_python(["/usr/bin/env"], "")
    assert env.stdout.split() == ["PATH=/nonexistent-no-python"]        # nothing else is inherited
    assert run_without_python(["/bin/sh", "-c", "command -v python3 python || echo none"], "").stdout.strip() == "none"


@pytest.mark.slow   # zig's cross-compiler (each target's C library built once per machine: the slow marker)
def test_no_libpython_and_no_py_symbol_in_the_c_fmus(c_fmus, c_fmi3_fmus, tmp_path):
    for fmu in (c_fmus["vehicle_kmh"], c_fmi3_fmus["gain3"]):
        built = build_fmu_binaries(shutil.copy(fmu, tmp_path / fmu.name))        # and every other platform
        assert len(built) >= 4 and fmu_python_references(tmp_path / fmu.name) == {}


def test_python_references_are_found_where_they_are(tmp_path):
    """The control: a library that calls into Python and links libpython is caught by every probe."""
    libdir, ldlibrary = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if not (Path(libdir) / ldlibrary).is_file() or shutil.which("gcc") is None:
        pytest.fail(f"no shared libpython ({libdir}/{ldlibrary}) or gcc to build the control library with")
    src = tmp_path / "embeds.c"
    src.write_text("extern int Py_IsInitialized(void);\nint probe(void) { return Py_IsInitialized(); }\n")
    lib = tmp_path / "embeds.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(lib), str(src), f"-L{libdir}",
                    f"-l{ldlibrary[3:].split('.so')[0]}", "-Wl,--no-as-needed"], check=True)
    found = python_references(lib)
    assert any(f.startswith("needs libpython") for f in found), found
    assert "imports Py_IsInitialized" in found and "nm: undefined Py_IsInitialized" in found
    assert any(f.startswith("ldd: libpython") for f in found), found


def test_the_pythonfmu_fmus_are_what_the_checks_catch(built_fmus):
    """The FMUs with Python inside: the C front end itself is clean (it loads libpython at run time),
    pythonfmu's library beside it imports the Python C API, and pythonfmu's Windows DLL needs python3.dll."""
    found = fmu_python_references(built_fmus["Motor"])
    assert "binaries/linux64/Motor.so" not in found
    library = found["binaries/linux64/Motor_pythonfmu.so"]
    assert any(f.startswith("imports Py") for f in library) and any(f.startswith("nm: undefined Py") for f in library)
    assert "needs python3.dll" in found["binaries/win64/Motor.dll"]
