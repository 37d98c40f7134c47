"""FMU binaries for every platform (issue 26, item 4), verified by running them where this machine can:
C FMUs of the repository (the vendor vehicle, test FMUs of FMI 2.0 and 3.0) cross-compiled by
:func:`fmu.standalone.toolchain.compile_binaries` for x86-64 Linux and Windows, aarch64 Linux and
both macOS architectures, and standalone FMUs of our components (the Vehicle, FMI 2.0 CS and ME; the
Gearset, FMI 3.0 CS and ME) built by ``build_fmu.py --standalone``'s path with every platform
(:func:`fmu.standalone.build.build_standalone`, ``platforms=ALL_PLATFORMS``), then

- the Windows DLL loaded and run by the C test host built for Windows, under wine,
- the aarch64 Linux library run by the C test host built for aarch64, under qemu-user,
- both compared with the same host script on x86-64 Linux: the whole output (every value printed
  with 17 digits, every status and log line) must be the same text, i.e. bit-identical results;
- the macOS binaries (no emulator here) read only: exports, architectures, code signature, the
  libraries they need;
- the standalone FMUs (issue 26, item 7): the checks of fmuCheck with no warning and no error
  (:func:`any_host.fmu_check`, CS and ME), no binary of any platform tied to Python, and a run in
  the C test host with an empty environment and no Python on the PATH (``env -i``).

The ShiftController and HydraulicUnit are not cross-compiled here (their generated C is tens of
thousands of lines: minutes per platform); docs/import-guide.md says how they were verified.

Builds and the wine session are made once per test session (fixtures below).
"""
from __future__ import annotations

import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu, supported_platforms
from fmpy.validation import validate_fmu

import cfmu3_build
import cfmu_me_build
from any_host import fmu_check, fmu_python_references, run_without_python
from cfmu3_build import FMI3_HEADER
from fmu.cfmu import COMMON_HEADER, VENDOR_DIR, fmi_headers
from fmu.standalone.build import ALL_PLATFORMS, build_standalone
from fmu.standalone import toolchain
from fmu.standalone.binary_check import BinaryCheckError, check_exports, describe
from fmu.standalone.toolchain import PLATFORMS, ToolchainError, add_binaries, build_fmu_binaries, compile_binaries

import platform_hosts as ph

ROOT = Path(__file__).resolve().parents[2]
#: the C FMUs built for every platform: name -> (FMI version, source folder, scaffolding header,
#: the parameters set before initialization, so that the model's real dynamics run)
FMUS = {"vehicle_kmh": (2, VENDOR_DIR / "vehicle_kmh", COMMON_HEADER, {}),
        "oscillator": (2, ROOT / "tests" / "cfmus" / "oscillator", COMMON_HEADER,
                       {"c": 0.3, "x0": 0.01, "v0": -0.2, "k": 40.0}),
        "gain3": (3, ROOT / "tests" / "cfmus3" / "gain3", FMI3_HEADER, {}),
        "events3": (3, ROOT / "tests" / "cfmus3" / "events3", FMI3_HEADER, {"threshold": 0.3})}
#: the standalone FMUs built for every platform: key -> (component, interface, FMI version)
STANDALONE = {"standalone-Vehicle-cs2": ("Vehicle", "cs", 2), "standalone-Vehicle-me2": ("Vehicle", "me", 2),
              "standalone-Gearset-cs3": ("Gearset", "cs", 3), "standalone-Gearset-me3": ("Gearset", "me", 3)}
#: the FMUs the C test hosts run (Co-Simulation)
HOSTED = [*FMUS, *(k for k, (_, interface, _) in STANDALONE.items() if interface == "cs")]
c_me_fmus = cfmu_me_build.c_me_fmus          # the session fixtures
c_fmi3_fmus = cfmu3_build.c_fmi3_fmus
N_STEPS = 200
#: the tests that cross-compile (zig builds each target's C library once per machine: minutes of CPU on a
#: fresh one) or run under wine or qemu: ``slow`` (the rule: the marker's description, pyproject.toml)
CROSS = pytest.mark.slow
#: what each platform's binary may need at run time: the C runtime of the system, nothing else
SYSTEM_LIBRARIES = {"ELF": {"libc.so.6", "libm.so.6"}, "MachO": {"/usr/lib/libSystem.B.dylib"}}


class Built:
    """One C FMU built for every platform: the unpacked folder and the .fmu with all binaries."""

    def __init__(self, name: str, out: Path):
        self.fmi_version, src, header, self.parameters = FMUS[name]
        self.name, self.dir = name, out / name
        self.dir.mkdir(parents=True)
        shutil.copy(src / "modelDescription.xml", self.dir)
        self.binaries = compile_binaries([src / f"{name}.c"], [fmi_headers(), header.parent], name,
                                         self.fmi_version, self.dir)
        self.fmu = out / f"{name}.fmu"
        with zipfile.ZipFile(self.fmu, "w") as zf:            # the model description and the sources
            zf.write(src / "modelDescription.xml", "modelDescription.xml")
            zf.write(src / f"{name}.c", f"sources/{name}.c")
        add_binaries(self.fmu, self.binaries)
        self._describe()

    def _describe(self) -> None:
        self.md = read_model_description(str(self.fmu))
        self.token = self.md.guid if self.fmi_version == 2 else self.md.instantiationToken
        self.interfaces = tuple(kind for attr, kind in (("coSimulation", "CoSimulation"),
                                                        ("modelExchange", "ModelExchange")) if getattr(self.md, attr))

    def script(self) -> str:
        """The host commands: parameters, initialization, N_STEPS steps with smooth inputs, the outputs
        after each; FMI 3.0 also saves the state halfway, runs on, restores and repeats the step after the saved one."""
        by_name = {v.name: v for v in self.md.modelVariables}
        inputs = [v for v in self.md.modelVariables if v.causality == "input" and v.type in ("Real", "Float64")]
        outputs = " ".join(str(v.valueReference) for v in self.md.modelVariables
                           if v.causality == "output" and v.type in ("Real", "Float64"))
        h = float(self.md.defaultExperiment.stepSize or 1e-3)
        params = " ".join(f"{by_name[n].valueReference} {x!r}" for n, x in self.parameters.items())

        def value(i, v, t):            # smooth, and within the input's declared minimum
            x = (1 + i) * 40.0 * math.sin(7.0 * t + i)
            return x if v.min is None else float(v.min) + abs(x)

        def inputs_at(t):
            return " ".join(f"{v.valueReference} {value(i, v, t)!r}" for i, v in enumerate(inputs))
        if self.fmi_version == 2:
            lines = ["inst 0 m 1", "setup 0 0", "enter 0", *([f"set 0 {params}"] if params else []), "exit 0"]
            for k in range(N_STEPS):
                lines += [f"set 0 {inputs_at(k * h)}"] if inputs else []
                lines += [f"step 0 {k * h!r} {h!r}", f"get 0 {outputs}"]
            return "\n".join(lines + ["term 0", "free 0"]) + "\n"
        lines = ["inst platforms", "enter 0", *([f"set {params}"] if params else []), "exit"]
        for k in range(N_STEPS):
            lines += [f"set {inputs_at(k * h)}"] if inputs else []
            lines += [f"step {k * h!r} {h!r}", f"get {outputs}"] + (["save"] if k == N_STEPS // 2 else [])
        lines += ["restore", f"step {(N_STEPS // 2 + 1) * h!r} {h!r}", f"get {outputs}", "term", "free"]
        return "\n".join(lines) + "\n"


class StandaloneBuilt(Built):
    """A standalone FMU of a component built with the binaries of every platform, unpacked."""

    def __init__(self, key: str, out: Path):
        self.name, interface, self.fmi_version = STANDALONE[key]
        self.parameters = {}
        self.fmu = build_standalone([self.name], out / key, interface, self.fmi_version, platforms=ALL_PLATFORMS)[0]
        self.dir = Path(extract(str(self.fmu), unzipdir=str(out / key / "unpacked")))
        with zipfile.ZipFile(self.fmu) as zf:
            self.binaries = {n: self.dir / n for n in zf.namelist() if n.startswith("binaries/") and not n.endswith("/")}
        self._describe()


@pytest.fixture(scope="session")
def platform_fmus(tmp_path_factory) -> dict[str, Built]:
    out = tmp_path_factory.mktemp("platform_fmus")
    return {name: Built(name, out) for name in FMUS}


@pytest.fixture(scope="session")
def standalone_platform_fmus(tmp_path_factory) -> dict[str, Built]:
    out = tmp_path_factory.mktemp("standalone_platform_fmus")
    return {key: StandaloneBuilt(key, out) for key in STANDALONE}


@pytest.fixture
def built(request):
    """``built(key)``: the FMU ``key`` of :data:`FMUS` or :data:`STANDALONE` (only its fixture is made)."""
    def get(key: str) -> Built:
        return request.getfixturevalue("standalone_platform_fmus" if key in STANDALONE else "platform_fmus")[key]
    return get


@pytest.fixture(scope="session")
def hosts(tmp_path_factory) -> dict[tuple[int, str], Path]:
    """{(FMI version, platform): the C host built for it} for x86-64 Linux, Windows and aarch64 Linux."""
    out = tmp_path_factory.mktemp("platform_hosts")
    return {(v, p): ph.build_host(v, p, out) for v in (2, 3) for p in ("x86_64-linux", "x86_64-windows", "aarch64-linux")}


@pytest.fixture(scope="session")
def wine_boot(tmp_path_factory):
    yield from ph.wine_session(tmp_path_factory)


@pytest.fixture(autouse=True, scope="session")
def _wine_starts_early(request):
    """wine's prefix is initialized in the background from the module's first test on, while the
    FMUs and hosts are built (when a test of the session runs under wine)."""
    if any("wine" in getattr(item, "fixturenames", ()) for item in request.session.items):
        request.getfixturevalue("wine_boot")


@pytest.fixture(scope="session")
def wine(wine_boot):
    return wine_boot.get()


_LINUX_RUNS: dict[str, list[str]] = {}


def linux_run(key: str, b: Built, hosts) -> list[str]:
    """The reference: the FMU's script in the x86-64 Linux host on its x86-64 Linux binary (once a session)."""
    if key not in _LINUX_RUNS:
        proc = subprocess.run([str(hosts[b.fmi_version, "x86_64-linux"]), str(b.dir), b.name, b.token],
                              input=b.script(), capture_output=True, text=True, timeout=120)
        _LINUX_RUNS[key] = ph.output_lines(proc, f"the Linux host on {key}")
    return _LINUX_RUNS[key]


@CROSS
@pytest.mark.parametrize("key", HOSTED)
def test_the_linux_reference_runs_real_dynamics(key, built, hosts):
    """The comparison means something: every FMU ran all its steps with no error and its outputs vary."""
    b = built(key)
    lines = linux_run(key, b, hosts)
    gets = [line for line in lines if line.startswith("get")]
    assert len(gets) == N_STEPS + (1 if b.fmi_version == 3 else 0), key
    assert not [line for line in lines if line.startswith("status")], (key, lines[:5])
    assert len({line for line in gets}) > N_STEPS // 2, f"{key}: the outputs hardly change"


@CROSS
@pytest.mark.parametrize("key", HOSTED)
def test_windows_dll_in_a_windows_host_under_wine_equals_linux(key, built, hosts, wine):
    b = built(key)
    proc = wine.run(hosts[b.fmi_version, "x86_64-windows"], [ph.windows_path(b.dir), b.name, b.token], b.script())
    assert ph.output_lines(proc, f"the Windows host under wine on {key}") == linux_run(key, b, hosts)


@CROSS
@pytest.mark.parametrize("key", HOSTED)
def test_aarch64_library_in_an_aarch64_host_under_qemu_equals_linux(key, built, hosts):
    b = built(key)
    proc = ph.run_aarch64(hosts[b.fmi_version, "aarch64-linux"], [str(b.dir), b.name, b.token], b.script())
    assert ph.output_lines(proc, f"the aarch64 host under qemu on {key}") == linux_run(key, b, hosts)


@CROSS
@pytest.mark.parametrize("key", [*FMUS, *STANDALONE])
def test_every_binary_exports_the_fmi_functions_and_needs_only_the_system(key, built):
    """Read from the files (the macOS binaries are checked this way only: no macOS here)."""
    b = built(key)
    folders = {p.split("/")[1] for p in b.binaries}
    assert folders == ({"linux64", "win64", "aarch64-linux", "darwin64"} if b.fmi_version == 2 else set(PLATFORMS))
    archs = []
    for inside, path in b.binaries.items():
        for s in check_exports(path, b.fmi_version, b.interfaces):
            archs.append((inside.split("/")[1], s["format"], s["arch"]))
            if s["format"] == "PE":
                assert {lib.lower() for lib in s["libraries"]} <= {"kernel32.dll"} | {
                    lib.lower() for lib in s["libraries"] if lib.lower().startswith("api-ms-win-crt-")}, s["libraries"]
            else:
                assert set(s["libraries"]) <= SYSTEM_LIBRARIES[s["format"]], (inside, s["libraries"])
            if s["format"] == "MachO" and s["arch"] == "aarch64":
                assert s["signed"], inside
    darwin = [a for a in archs if a[1] == "MachO"]
    assert sorted(a[2] for a in darwin) == ["aarch64", "x86_64"]
    if b.fmi_version == 2:
        assert {a[0] for a in darwin} == {"darwin64"}          # one universal file
    assert ("win64" if b.fmi_version == 2 else "x86_64-windows", "PE", "x86_64") in archs


@CROSS
def test_the_fmu_with_every_binary_validates_and_runs_in_fmpy(platform_fmus):
    b = platform_fmus["oscillator"]
    assert set(supported_platforms(str(b.fmu))) >= {"c-code", "darwin64", "linux64", "win64"}
    assert validate_fmu(str(b.fmu)) == []
    result = simulate_fmu(str(b.fmu), stop_time=1.0, start_values=b.parameters)
    assert len(result) > 10 and max(abs(result["x"])) > 0


@CROSS
def test_a_function_too_few_or_a_symbol_too_many_is_refused(tmp_path):
    helper = tmp_path / "helper.c"
    helper.write_text('#ifdef _WIN32\n__declspec(dllexport)\n#else\n__attribute__((visibility("default")))\n#endif\n'
                      'int helper(void) { return 1; }\n')
    vehicle = VENDOR_DIR / "vehicle_kmh" / "vehicle_kmh.c"
    for platform in ("x86_64-linux", "x86_64-windows", "aarch64-darwin"):
        with pytest.raises(BinaryCheckError, match=rf"vehicle_kmh.*{platform.split('-')[1][:3]}.*exports symbols "
                                                   r"that are no FMI 2 functions: helper$"):
            compile_binaries([vehicle, helper], [fmi_headers(), VENDOR_DIR], "vehicle_kmh", 2, tmp_path / "leaky",
                             platforms=[platform])
    lonely = tmp_path / "lonely.c"
    lonely.write_text('#include "fmi2Functions.h"\nconst char *fmi2GetVersion(void) { return fmi2Version; }\n')
    with pytest.raises(BinaryCheckError, match=r"lonely.so \(ELF x86_64\) does not export 33 FMI 2 function.*fmi2DoStep"):
        compile_binaries([lonely], [fmi_headers()], "lonely", 2, tmp_path / "out", platforms=["x86_64-linux"])
    with pytest.raises(BinaryCheckError, match=r"does not export 64 FMI 3 function.*fmi3DoStep"):
        check_exports(platform_path := tmp_path / "out" / "binaries" / "linux64" / "lonely.so", 3)
    assert describe(platform_path)[0]["exports"] == {"fmi2GetVersion"}


@CROSS
def test_clear_errors_without_the_toolchain_or_with_bad_input(tmp_path, monkeypatch):
    with pytest.raises(ToolchainError, match="the source .*missing.c is missing"):
        compile_binaries([tmp_path / "missing.c"], [], "m", 2, tmp_path)
    (tmp_path / "m.c").write_text("int x;\n")
    with pytest.raises(ToolchainError, match="unknown platform.*'riscv64-linux'"):
        compile_binaries([tmp_path / "m.c"], [], "m", 2, tmp_path, platforms=["riscv64-linux"])
    (tmp_path / "bad.c").write_text("this is not C\n")
    with pytest.raises(ToolchainError, match=r"the FMU bad: compiling for x86_64-windows failed \(.*-target x86_64-windows-gnu"):
        compile_binaries([tmp_path / "bad.c"], [], "bad", 2, tmp_path, platforms=["x86_64-windows"])
    monkeypatch.setattr(toolchain.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ToolchainError, match="needs the PyPI package ziglang.*pip install ziglang"):
        compile_binaries([tmp_path / "m.c"], [], "m", 2, tmp_path)


@CROSS
def test_add_binaries_replaces_in_one_rename_and_leaves_the_fmu_whole_on_failure(platform_fmus, tmp_path):
    b = platform_fmus["gain3"]
    fmu = shutil.copy(b.fmu, tmp_path / "gain3.fmu")
    before = zipfile.ZipFile(fmu).namelist()
    new = tmp_path / "other.so"
    new.write_bytes(b"replaced")
    add_binaries(fmu, {"binaries/x86_64-linux/gain3.so": new})
    with zipfile.ZipFile(fmu) as zf:
        assert sorted(zf.namelist()) == sorted(before) and zf.read("binaries/x86_64-linux/gain3.so") == b"replaced"
        assert zf.read("modelDescription.xml") == (b.dir / "modelDescription.xml").read_bytes()
    data = Path(fmu).read_bytes()
    with pytest.raises(FileNotFoundError):
        add_binaries(fmu, {"binaries/x86_64-linux/gain3.so": tmp_path / "absent.so"})
    assert Path(fmu).read_bytes() == data and sorted(p.name for p in tmp_path.iterdir()) == ["gain3.fmu", "other.so"]
    with pytest.raises(ToolchainError, match="is not an FMU"):
        add_binaries(new, {})



@CROSS
@pytest.mark.parametrize("kind", ["cs", "me", "fmi3"])
def test_build_fmu_binaries_adds_every_platform_to_an_fmu_from_its_own_sources(kind, c_fmus, c_me_fmus, c_fmi3_fmus,
                                                                                 tmp_path):
    """The one call for an FMU that carries its C sources: the FMU built with the system compiler gets
    the binaries of every platform, and its own platform's new binary gives the same results in FMPy."""
    original = {"cs": c_fmus["oscillator"], "me": c_me_fmus["harmonic"], "fmi3": c_fmi3_fmus["events3"]}[kind]
    fmu = Path(shutil.copy(original, tmp_path / original.name))
    sizes = build_fmu_binaries(fmu)
    folders = {p.split("/")[1] for p in sizes}
    assert folders == ({"x86_64-linux", "x86_64-windows", "aarch64-linux", "x86_64-darwin", "aarch64-darwin"}
                       if kind == "fmi3" else {"linux64", "win64", "aarch64-linux", "darwin64"})
    with zipfile.ZipFile(fmu) as new, zipfile.ZipFile(original) as old:
        assert set(old.namelist()) <= set(new.namelist())
        assert [n for n in new.namelist() if not n.startswith("binaries/")] == \
            [n for n in old.namelist() if not n.startswith("binaries/")]
    options = {"fmi_type": "ModelExchange", "solver": "Euler"} if kind == "me" else {}
    ours, theirs = simulate_fmu(str(fmu), **options), simulate_fmu(str(original), **options)
    assert len(ours) > 10 and ours.dtype.names == theirs.dtype.names
    for name in ours.dtype.names:
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)


def test_a_missing_emulator_fails_under_ci_and_skips_elsewhere(monkeypatch):
    monkeypatch.setattr(ph.shutil, "which", lambda name, path=None: None)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match=r"qemu-aarch64 is not installed: apt-get install -y qemu-user"):
        ph.tool("qemu-aarch64")
    monkeypatch.setenv("CI", "")
    with pytest.raises(pytest.skip.Exception, match=r"wine is not installed: apt-get install -y wine wine64"):
        ph.tool("wine")


@CROSS
def test_build_fmu_binaries_compiles_the_files_the_model_description_names(c_fmus, tmp_path):
    """FMI 2.0 <SourceFiles>: the named files only (a stray sources/*.c that does not compile is left
    alone). FMI 3.0's sources/buildDescription.xml comes through the same FMPy reader."""
    original = c_fmus["oscillator"]
    fmu = tmp_path / "oscillator.fmu"
    with zipfile.ZipFile(original) as old, zipfile.ZipFile(fmu, "w") as new:
        for info in old.infolist():
            data = old.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'canSerializeFMUstate="true"/>', b'canSerializeFMUstate="true">'
                                    b'<SourceFiles><File name="oscillator.c"/></SourceFiles></CoSimulation>')
            new.writestr(info, data)
        new.writestr("sources/stray.c", "this is not C\n")
    assert read_model_description(str(fmu)).buildConfigurations[0].sourceFileSets[0].sourceFiles == ["oscillator.c"]
    assert len(build_fmu_binaries(fmu, platforms=["x86_64-linux", "x86_64-windows"])) == 2
    with zipfile.ZipFile(fmu) as zf:
        assert {"binaries/linux64/oscillator.so", "binaries/win64/oscillator.dll", "sources/stray.c"} <= set(zf.namelist())


@CROSS
@pytest.mark.parametrize("key", STANDALONE)
def test_the_standalone_fmu_passes_fmu_check_and_no_binary_needs_python(key, standalone_platform_fmus):
    """Issue 26, item 7, on the FMU with every platform's binary: fmuCheck's checks (the model
    description, the exports, a simulation of its interface) with 0 warnings and 0 errors; no binary
    of any platform needs libpython or a Py* symbol."""
    b = standalone_platform_fmus[key]
    assert fmu_check(b.fmu) == {"warnings": [], "errors": []}
    assert len(b.binaries) == (4 if b.fmi_version == 2 else 5) and fmu_python_references(b.fmu) == {}


@CROSS
@pytest.mark.parametrize("key", [k for k in HOSTED if k in STANDALONE])
def test_the_standalone_fmu_runs_in_the_c_host_with_an_empty_environment(key, built, hosts):
    """``env -i`` with no Python on the PATH: the same output as in the usual environment."""
    b = built(key)
    bare = run_without_python([str(hosts[b.fmi_version, "x86_64-linux"]), str(b.dir), b.name, b.token], b.script())
    assert ph.output_lines(bare, f"the Linux host under env -i on {key}") == linux_run(key, b, hosts)


def test_build_fmu_platforms_and_a_missing_toolchain_give_one_line_errors(tmp_path, monkeypatch, capsys):
    """``build_fmu.py --standalone --platforms``: an unknown platform and a missing ziglang package
    are one-line errors; ``native`` builds the host's binary only (no cross-compiler needed)."""
    import build_fmu
    from standalone_probe import C_SOURCES, Charge
    from fmu.build import BuildError
    with pytest.raises(SystemExit):
        build_fmu.main(["--platforms", "native", "Vehicle"])          # the pythonfmu FMUs: x86-64 Linux only
    assert "error: --platforms: with --standalone only" in capsys.readouterr().err
    assert build_fmu.main(["--standalone", "--platforms", "x86_64-linux,riscv64-linux", "--out", str(tmp_path),
                           "Vehicle"]) == 1
    assert capsys.readouterr().err.strip() == ("build_fmu.py: --platforms 'x86_64-linux,riscv64-linux': unknown "
                                               "riscv64-linux (choose all, native or from x86_64-linux, x86_64-windows, "
                                               "aarch64-linux, x86_64-darwin, aarch64-darwin)")
    monkeypatch.setattr(toolchain.importlib.util, "find_spec", lambda name: None)
    probe = {"generated": {"Charge": C_SOURCES[0].parent}, "slaves": {"Charge": Charge}}
    native = build_standalone(["Charge"], tmp_path / "native", **probe)[0]
    with zipfile.ZipFile(native) as zf:
        assert [n for n in zf.namelist() if n.startswith("binaries/")] == ["binaries/linux64/Charge.so"]
    with pytest.raises(BuildError) as info:
        build_standalone(["Charge"], tmp_path / "all", platforms=ALL_PLATFORMS, **probe)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("Charge: the binaries for x86_64-windows, aarch64-linux, x86_64-darwin, "
                                      "aarch64-darwin: cross-compiling FMU binaries needs the PyPI package ziglang")
