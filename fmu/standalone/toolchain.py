"""Cross-compile an FMU's C sources into the shared libraries of the platforms people use, with the C
toolchain of the ``ziglang`` package from PyPI (``python -m ziglang cc``: clang with the C libraries
and linkers of every target, so one Linux machine builds them all), and put them into an FMU.

The platforms, by their FMI 3.0 platform tuple, and the ``binaries/`` folders:

==============  ==============================  ==================  ===============  ======
platform        zig target                      FMI 2.0             FMI 3.0          suffix
==============  ==============================  ==================  ===============  ======
x86_64-linux    x86_64-linux-gnu.2.17           linux64             x86_64-linux     .so
x86_64-windows  x86_64-windows-gnu (UCRT)       win64               x86_64-windows   .dll
aarch64-linux   aarch64-linux-gnu.2.17          aarch64-linux       aarch64-linux    .so
x86_64-darwin   x86_64-macos.10.15              darwin64 (fat)      x86_64-darwin    .dylib
aarch64-darwin  aarch64-macos.11.0              darwin64 (fat)      aarch64-darwin   .dylib
==============  ==============================  ==================  ===============  ======

FMI 2.0 names x86 platforms only; for the others its 2.0.5 clarification says to use the FMI 3.0
platform tuples (``aarch64-linux``). On macOS both architectures load ``darwin64``, so under FMI 2.0
that one file is a universal (fat) Mach-O of both (as the Reference FMUs do). Linux binaries link
against glibc 2.17 (they load on every distribution since 2014), macOS ones against the first
release of each architecture's baseline; the arm64 Mach-O carries the ad-hoc code signature that
macOS requires. Floating-point contraction is off, so every platform computes the same IEEE
operations in the same order (the C test hosts print bit-identical results on x86-64 Linux, under
wine and under qemu: tests/fmu/test_platforms.py). Each binary is compiled with
``-fvisibility=hidden``: only the functions the FMI header declares with ``FMIx_Export`` are
exported, and :func:`fmu.standalone.binary_check.check_exports` checks that for every binary built.

The first build for a target compiles that target's C library into zig's cache (``~/.cache/zig``;
minutes for Windows' mingw-w64, seconds for the others); later builds take about a second each, and
a build of C compiled before (the same files, flags and target) takes zig's cached library: zig runs
with a lib folder and on source and output folders whose paths do not change from one build or
virtual environment to the next (:mod:`fmu.standalone.zig_cache`; zig keys its cache on paths).
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

from fmu.cfmu import fmi_headers
from fmu.standalone import zig_cache
from fmu.standalone.binary_check import BinaryCheckError, check_exports

#: platform tuple -> zig's target triple (with the oldest C library / OS release it links against)
ZIG_TARGETS = {"x86_64-linux": "x86_64-linux-gnu.2.17", "x86_64-windows": "x86_64-windows-gnu",
               "aarch64-linux": "aarch64-linux-gnu.2.17", "x86_64-darwin": "x86_64-macos.10.15",
               "aarch64-darwin": "aarch64-macos.11.0"}
PLATFORMS = tuple(ZIG_TARGETS)
#: FMI 2.0's folder of each platform (the standard's x86 names; the 3.0 tuple for the others)
FMI2_FOLDERS = {"x86_64-linux": "linux64", "x86_64-windows": "win64", "aarch64-linux": "aarch64-linux",
                "x86_64-darwin": "darwin64", "aarch64-darwin": "darwin64"}
SUFFIXES = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}
#: the flags of every build: optimize; no fused multiply-add where the source has a * b + c (clang fuses
#: them on aarch64 by default, and the results then differ from x86-64's in the last bit); strip the
#: local symbols; hide what the FMI header does not export
FLAGS = ["-shared", "-O2", "-ffp-contract=off", "-s", "-fvisibility=hidden", "-Wall"]
TIMEOUT_S = 900       # a first build for Windows compiles mingw-w64's C runtime (about 4 min here)
#: Mach-O cpu types (mach/machine.h) and the alignment (log2) of their slice in a universal binary
MACHO_CPU = {0x01000007: ("x86_64", 12), 0x0100000C: ("aarch64", 14)}


class ToolchainError(RuntimeError):
    """The cross-compiler is missing or failed; the message says which FMU, platform and command."""


def zig_cc() -> list[str]:
    """The command of zig's C compiler (``python -m ziglang cc``, with the lib folder of
    :func:`fmu.standalone.zig_cache.zig_env`), or :class:`ToolchainError` when the ``ziglang``
    package is not installed."""
    if importlib.util.find_spec("ziglang") is None:
        raise ToolchainError(f"cross-compiling FMU binaries needs the PyPI package ziglang, which {sys.executable} "
                             "does not have: pip install ziglang (or pip install -e . in this project)")
    return [*zig_cache.zig_env(), sys.executable, "-m", "ziglang", "cc"]


def binary_path(model_identifier: str, fmi_version: int, platform: str) -> str:
    """The path inside the FMU of the binary for ``platform`` (``binaries/<folder>/<id><suffix>``)."""
    if platform not in ZIG_TARGETS:
        raise ToolchainError(f"unknown platform {platform!r} (known: {', '.join(PLATFORMS)})")
    if fmi_version not in (2, 3):
        raise ToolchainError(f"FMI version {fmi_version!r} is not 2 or 3")
    folder = FMI2_FOLDERS[platform] if fmi_version == 2 else platform
    return f"binaries/{folder}/{model_identifier}{SUFFIXES[platform.split('-')[1]]}"


def _compile(cc: list[str], sources: list[Path], include_dirs: list[Path], platform: str, out: Path,
             extra_flags: list[str], what: str) -> None:
    target = ZIG_TARGETS[platform]
    flags = [*FLAGS, *([] if "windows" in platform else ["-fPIC"]),
             *([f"-Wl,-install_name,@rpath/{out.name}"] if "darwin" in platform else [])]
    cmd = [*cc, "-target", target, *flags, *extra_flags, *(f"-I{d}" for d in include_dirs),
           "-o", str(out), *map(str, sources), *(["-lm"] if "linux" in platform else [])]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=out.parent)
    except subprocess.TimeoutExpired as exc:
        raise ToolchainError(f"{what}: compiling for {platform} took over {TIMEOUT_S} s ({' '.join(cmd)})") from exc
    if proc.returncode != 0 or not out.is_file():
        raise ToolchainError(f"{what}: compiling for {platform} failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")


def write_universal(slices: list[Path], out: Path) -> Path:
    """Write the thin Mach-O files ``slices`` as one universal (fat) Mach-O ``out``, as ``lipo -create``."""
    blobs = [p.read_bytes() for p in slices]
    header = [(int.from_bytes(b[4:8], "little"), int.from_bytes(b[8:12], "little")) for b in blobs]
    for p, b, (cpu, _) in zip(slices, blobs, header):
        if b[:4] != b"\xcf\xfa\xed\xfe" or cpu not in MACHO_CPU:
            raise ToolchainError(f"{p} is not a 64-bit x86_64 or arm64 Mach-O file")
    table, offset = [], 4096
    for b, (cpu, sub) in zip(blobs, header):
        align = MACHO_CPU[cpu][1]
        offset = -(-offset // (1 << align)) << align
        table.append((cpu, sub, offset, len(b), align))
        offset += len(b)
    data = bytearray(offset)
    data[:8] = (0xCAFEBABE).to_bytes(4, "big") + len(blobs).to_bytes(4, "big")
    for i, (entry, b) in enumerate(zip(table, blobs)):
        data[8 + 20 * i:28 + 20 * i] = b"".join(v.to_bytes(4, "big") for v in entry)
        data[entry[2]:entry[2] + len(b)] = b
    out.write_bytes(bytes(data))
    return out


def compile_binaries(sources, include_dirs, model_identifier: str, fmi_version: int, out_dir,
                     platforms=PLATFORMS, interfaces=("CoSimulation",), extra_flags=()) -> dict[str, Path]:
    """Cross-compile the C sources of one FMU for ``platforms`` into ``out_dir/binaries/...`` and check
    each binary's exported functions; return {FMU archive path (``binaries/.../<id>.<ext>``): file}.

    ==================  ==================================================================================
    sources             the C files to compile and link into the one shared library
    include_dirs        folders of the headers they include (the FMI headers among them)
    model_identifier    the FMU's modelIdentifier: the library's file name without suffix
    fmi_version         2 or 3: which ``binaries/`` folder names (and which functions must be exported)
    out_dir             the folder that receives ``binaries/`` (an unpacked FMU, or a staging folder)
    platforms           platform tuples of :data:`PLATFORMS` (default: all five; under FMI 2.0 the darwin
                        ones given together make the universal ``darwin64``, one alone a thin one)
    interfaces          the FMU's interface types (``CoSimulation``, ``ModelExchange``, ``ScheduledExecution``)
                        whose functions every binary must export
    extra_flags         more compiler flags (e.g. ``-DNDEBUG``, ``-Werror``)
    ==================  ==================================================================================

    Raises :class:`ToolchainError` (no ziglang, a compiler error: the message has the command and
    its output) or :class:`~fmu.standalone.binary_check.BinaryCheckError` (a binary exports too little
    or too much)."""
    sources = [Path(s).resolve() for s in sources]
    include_dirs = [Path(d).resolve() for d in include_dirs]
    what = f"the FMU {model_identifier}"
    for s in sources:
        if not s.is_file():
            raise ToolchainError(f"{what}: the source {s} is missing")
    unknown = [p for p in platforms if p not in ZIG_TARGETS]
    if unknown or not platforms:
        raise ToolchainError(f"{what}: unknown platform(s) {unknown or platforms} (known: {', '.join(PLATFORMS)})")
    cc, out_dir, built = zig_cc(), Path(out_dir), {}
    with zig_cache.staged(sources, include_dirs) as (sources, include_dirs, tmp):
        for platform in platforms:
            inside = binary_path(model_identifier, fmi_version, platform)
            work = Path(tmp) / platform
            work.mkdir(exist_ok=True)
            lib = work / Path(inside).name
            lib.unlink(missing_ok=True)
            _compile(cc, sources, include_dirs, platform, lib, list(extra_flags), what)
            built.setdefault(inside, []).append((platform, lib))
        result = {}
        for inside, libs in built.items():
            dest = out_dir / inside
            dest.parent.mkdir(parents=True, exist_ok=True)
            if len(libs) > 1:                      # FMI 2.0 darwin64: both architectures in one file
                write_universal([lib for _, lib in libs], dest)
            else:
                shutil.copyfile(libs[0][1], dest)
            try:
                check_exports(dest, fmi_version, interfaces, archs=tuple(p.split("-")[0] for p, _ in libs))
            except BinaryCheckError as exc:
                raise BinaryCheckError(f"{what}: {exc}") from exc
            result[inside] = dest
    return result


def add_binaries(fmu: str | os.PathLike, binaries: dict[str, Path]) -> Path:
    """Put ``binaries`` ({archive path: file}, as :func:`compile_binaries` returns) into the FMU archive
    ``fmu``, replacing entries of the same path; the archive is rewritten beside itself and replaces
    the old one in one rename, so a reader never sees a half-written FMU. Returns ``fmu``."""
    fmu = Path(fmu)
    if not zipfile.is_zipfile(fmu):
        raise ToolchainError(f"{fmu} is not an FMU (zip) archive")
    fd, tmp = tempfile.mkstemp(prefix=f".{fmu.name}.", suffix=".part", dir=fmu.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(fmu) as old, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as new:
            for info in old.infolist():
                if info.filename not in binaries:
                    new.writestr(info, old.read(info))
            for inside, path in sorted(binaries.items()):
                new.write(path, inside)
        os.replace(tmp, fmu)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return fmu


def build_fmu_binaries(fmu: str | os.PathLike, platforms=PLATFORMS, extra_flags=()) -> dict[str, Path]:
    """Compile the C sources that the FMU archive ``fmu`` carries (``sources/``) for ``platforms`` and
    put the binaries into it (:func:`add_binaries`); return {archive path: size in bytes}.

    The source files, preprocessor definitions, include folders and C standard are the FMU's own:
    FMI 2.0 ``<SourceFiles>``, FMI 3.0 ``sources/buildDescription.xml`` (as FMPy reads them), else
    every ``sources/*.c``; the FMI headers are FMPy's. Each modelIdentifier of the FMU's interfaces
    gets one library exporting the functions of the interfaces that name it."""
    fmu = Path(fmu)
    md = read_model_description(str(fmu))
    version = int(md.fmiVersion.split(".")[0])
    interfaces: dict[str, list[str]] = {}
    for attr, name in (("coSimulation", "CoSimulation"), ("modelExchange", "ModelExchange"),
                       ("scheduledExecution", "ScheduledExecution")):
        if getattr(md, attr, None) is not None:
            interfaces.setdefault(getattr(md, attr).modelIdentifier, []).append(name)
    built: dict[str, Path] = {}
    with tempfile.TemporaryDirectory(prefix=f"binaries-{fmu.stem}-") as tmp:
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(tmp, [n for n in zf.namelist() if n.startswith("sources/")])
        src = Path(tmp) / "sources"
        for identifier, kinds in interfaces.items():
            config = next((c for c in md.buildConfigurations if c.modelIdentifier == identifier),
                          md.buildConfigurations[0] if md.buildConfigurations else None)
            files = config.sourceFileSets[0] if config and config.sourceFileSets else None
            sources = [src / f for f in files.sourceFiles] if files else sorted(src.glob("*.c"))
            if not sources:
                raise ToolchainError(f"{fmu}: no C sources in sources/ to build {identifier} from")
            flags = [*(f"-D{d.name}={d.value}" if d.value is not None else f"-D{d.name}"
                       for d in (files.preprocessorDefinitions if files else [])),
                     *([f"-std={files.language.lower()}"] if files and files.language else []), *extra_flags]
            includes = [src, *(src / d for d in (files.includeDirectories if files else [])), fmi_headers()]
            built.update(compile_binaries(sources, includes, identifier, version, Path(tmp) / "out", platforms,
                                          kinds, flags))
        add_binaries(fmu, built)
        return {inside: path.stat().st_size for inside, path in built.items()}
