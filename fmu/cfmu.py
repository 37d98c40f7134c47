"""Compile a hand-written C FMU (one ``<name>.c`` and its ``modelDescription.xml``) into an
FMI 2.0 Co-Simulation ``.fmu`` archive.

Used by :mod:`fmu.build` for the vendor FMUs of ``fmu/vendor/`` (the C vehicle of the
``downshift-native-vehicle`` system) and by ``tests/cfmu_build.py`` for the test FMUs. The C
sources include ``cfmu.h`` (``fmu/vendor/cfmu.h``) and the FMI 2.0 headers that FMPy ships
(``<fmpy>/c-code``); the compiler is the one the FMUs' front end uses (:func:`fmu.shim.c_compiler`).
"""
from __future__ import annotations

import os
import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmu.shim import ShimError, c_compiler

#: the vendor FMUs' sources (one folder each) and the scaffolding header they share
VENDOR_DIR = Path(__file__).resolve().parent / "vendor"
COMMON_HEADER = VENDOR_DIR / "cfmu.h"


class CFmuError(RuntimeError):
    """A C FMU could not be compiled or packed; the message says why (the caller names the FMU)."""


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 C headers (FMPy's ``c-code``)."""
    try:
        import fmpy
    except ImportError as exc:
        raise CFmuError(f"the FMI 2.0 C headers come with FMPy, which does not import ({exc})") from exc
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        raise CFmuError(f"FMPy's FMI 2.0 C headers are missing ({headers / 'fmi2Functions.h'})")
    return headers


def platform_dir() -> tuple[str, str]:
    """(the FMU's ``binaries/`` subfolder, the shared-library suffix) of this platform."""
    import fmpy
    return fmpy.platform, fmpy.sharedLibraryExtension


def compile_c_fmu(src_dir: str | os.PathLike, out: str | os.PathLike, *, strict: bool = False,
                  header: Path = COMMON_HEADER, binaries: str | None = None, optimize: str = "-O2") -> Path:
    """Compile ``src_dir/<name>.c`` (``name`` = the folder's name) with ``header`` and zip it with
    ``src_dir/modelDescription.xml`` into the file ``out``; return ``out``.

    ========  =================================================================================
    strict    warnings are errors (the test FMUs)
    header    the scaffolding header the source includes (default ``cfmu.h``, FMI 2.0 CS; the
              test FMUs of Model Exchange and FMI 3.0 have their own)
    binaries  the subfolder of ``binaries/`` (default this platform's FMI 2.0 name; FMI 3.0
              FMUs use ``x86_64-linux``)
    optimize  the compiler's optimization flag
    ========  =================================================================================

    The archive holds ``binaries/<binaries>/<name>.so``, the model description and the C
    sources under ``sources/`` (with the header and the other headers of its folder, so that the
    sources compile as they are)."""
    src_dir, out, header = Path(src_dir), Path(out), Path(header)
    name = src_dir.name
    source, description = src_dir / f"{name}.c", src_dir / "modelDescription.xml"
    for path in (source, description, header):
        if not path.is_file():
            raise CFmuError(f"{path} is missing")
    try:
        compiler = c_compiler(f"the C FMU {name}")
    except ShimError as exc:       # its message names the FMU
        raise CFmuError(str(exc)) from exc
    plat, suffix = platform_dir()
    plat = binaries or plat
    with tempfile.TemporaryDirectory(prefix=f"cfmu-{name}-") as tmp:
        lib = Path(tmp) / f"{name}{suffix}"
        cmd = [*compiler, "-shared", "-fPIC", optimize, "-Wall", *(["-Werror"] if strict else []),
               f"-I{fmi_headers()}", f"-I{header.parent}", "-o", str(lib), str(source), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not lib.is_file():
            raise CFmuError(f"the compiler failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(description, "modelDescription.xml")
            zf.write(lib, f"binaries/{plat}/{lib.name}")
            zf.write(source, f"sources/{source.name}")
            for h in sorted({header, *header.parent.glob("*.h")}):     # the header and those it includes
                zf.write(h, f"sources/{h.name}")
    return out
