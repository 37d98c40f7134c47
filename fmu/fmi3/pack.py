"""Give a pythonfmu3 FMU the FMI 3.0 C front end (``fmu/fmi3/front/fmi3_front.c``), so it loads
in any FMI 3.0 host on Linux, without LD_PRELOAD (build side, not packed into the FMUs).

:func:`pack` rewrites a built FMU:

* ``binaries/x86_64-linux/<id>.so``: the front end (no libpython dependency; it finds, loads
  and starts a Python as the FMI 2.0 front end does, then forwards the fmi3 calls),
* ``binaries/x86_64-linux/<id>_pythonfmu3.so``: pythonfmu3's own library, unchanged,
* ``resources/python_env.txt``: the building interpreter (:func:`fmu.shim.env_text`, the record
  the FMI 2.0 front end reads too),
* ``resources/fmi3_variables.txt``: the FMU's variables from its modelDescription.xml,
  ``<type> <valueReference> <causality> <variability> <name>`` a line, against which the front
  end checks fmi3GetFloat64/fmi3SetFloat64.
"""
from __future__ import annotations

import hashlib
import os
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pythonfmu3

from fmu.fmi3.front_end import PLATFORM_DIR
from fmu.shim import ShimError, c_compiler, compile_kept_front_end, env_text

SOURCE = Path(__file__).resolve().parent / "front" / "fmi3_front.c"
#: the parts shared with the FMI 2.0 front end and the standalone shells (included by fmi3_front.c)
SHARED = tuple(Path(__file__).resolve().parents[1] / "shim" / name
               for name in ("python_loader.h", "value_cache.h", "log_categories.h", "fmi3_states.h"))
#: the FMI 3.0 headers of the standard, as pythonfmu3 ships them
HEADERS = Path(pythonfmu3.__file__).resolve().parent / "pythonfmu-export" / "src" / "fmi"
INNER_SUFFIX = "_pythonfmu3.so"
ENV_FILE = "resources/python_env.txt"
VARIABLES_FILE = "resources/fmi3_variables.txt"
#: the FMI 3.0 variable elements
TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
         "Boolean", "String", "Binary", "Enumeration", "Clock")


def compile_front_end(out_dir: str | os.PathLike) -> Path:
    """The front end compiled into ``out_dir`` as ``fmi3_front-<source digest>.so`` (unless there), taken
    from the builds' cache when the same compiler compiled the same sources before
    (:func:`fmu.kept_build.kept_file`)."""
    if sys.platform != "linux":
        raise ShimError(f"the FMI 3.0 C front end is built for Linux only, not {sys.platform}")
    headers = sorted(HEADERS.glob("*.h"))
    h = hashlib.sha256(SOURCE.read_bytes() + b"".join(path.read_bytes() for path in SHARED))
    for header in headers:
        h.update(header.read_bytes())
    out = Path(out_dir) / f"fmi3_front-{h.hexdigest()[:16]}.so"
    if out.is_file():
        return out
    compiler = c_compiler("the FMI 3.0 front end binaries/x86_64-linux/<id>.so")
    return compile_kept_front_end(out, "fmi3_front", "the FMI 3.0 front end", compiler, SOURCE,
                                  [SOURCE, *SHARED, *headers], include_dirs=[HEADERS])


def variables_text(description: bytes) -> str:
    """The lines of ``resources/fmi3_variables.txt`` for an FMI 3.0 modelDescription.xml (its bytes)."""
    root = ElementTree.fromstring(description)
    lines = ["# The FMU's variables, read by binaries/x86_64-linux/<id>.so (the FMU's C front end):",
             "# type valueReference causality variability name"]
    for v in root.find("ModelVariables"):
        if v.tag not in TYPES:
            raise ShimError(f"modelDescription.xml: variable {v.get('name')!r} has an unknown type {v.tag}")
        default_variability = "continuous" if v.tag in ("Float32", "Float64") else "discrete"
        lines.append(f"{v.tag} {int(v.get('valueReference'))} {v.get('causality', 'local')} "
                     f"{v.get('variability', default_variability)} {v.get('name')}")
    return "\n".join(lines) + "\n"


def pack(fmu_path: str | os.PathLike, front_end: str | os.PathLike) -> Path:
    """Put the compiled front end (:func:`compile_front_end`) into a pythonfmu3 FMU, in place."""
    fmu_path = Path(fmu_path)
    with zipfile.ZipFile(fmu_path) as src:
        description = src.read("modelDescription.xml")
        root = ElementTree.fromstring(description)
        ident = root.find("CoSimulation").get("modelIdentifier")
        lib, inner = f"{PLATFORM_DIR}/{ident}.so", f"{PLATFORM_DIR}/{ident}{INNER_SUFFIX}"
        names = src.namelist()
        original = src.getinfo(inner if inner in names else lib)
        library = src.read(original)
        inner_info = zipfile.ZipInfo(inner, original.date_time)
        inner_info.external_attr, inner_info.compress_type = original.external_attr, zipfile.ZIP_DEFLATED
        tmp = fmu_path.with_name(fmu_path.name + ".tmp")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                if item.filename not in (lib, inner, ENV_FILE, VARIABLES_FILE):
                    dst.writestr(item, src.read(item))
            dst.write(front_end, lib)
            dst.writestr(inner_info, library)
            dst.writestr(ENV_FILE, env_text())
            dst.writestr(VARIABLES_FILE, variables_text(description))
    os.replace(tmp, fmu_path)
    return fmu_path
