"""An FMU that runs in any host (issue 26, item 7): test helpers for the standalone FMUs.

- :func:`run_without_python`: a command (the C test host) under ``env -i`` with ``PATH`` naming an
  empty folder: no environment at all, no Python to be found.
- :func:`python_references`: what ties a binary to Python: ``ldd`` lines naming libpython, undefined
  ``Py*`` symbols (``nm -D --undefined-only``), and for binaries of other platforms the same read from
  the file (:func:`fmu.standalone.binary_check.describe`). Empty for an FMU that needs only C;
  :func:`fmu_python_references` over every binary of an FMU.
- :func:`fmu_check`: the compliance check a standalone FMU must pass with 0 warnings and 0 errors
  (``assert fmu_check(path) == {"warnings": [], "errors": []}``).

fmuCheck (the FMU Compliance Checker) and the Reference FMUs' fmusim cannot be had here: neither is
on PyPI, Debian or npm (their only binaries are GitHub release downloads, which this machine cannot
fetch), and no source package of them is available (fmuCheck also needs the FMI Library, which
no registry here has; it is discontinued and never supported FMI 3.0). :func:`fmu_check` does what
fmuCheck does with the tools that are here: FMPy's validation of the model description (schema,
variables, model structure, units, start values), the export of every function the FMI standard
requires of the declared interfaces from the binary of this platform, and a simulation of every
interface type with the default experiment (Co-Simulation: fixed communication steps; Model
Exchange: explicit Euler, as fmuCheck) in which every log message of status warning or worse and
every failed call is counted.
"""
from __future__ import annotations

import subprocess
import tempfile
import zipfile
from pathlib import Path

from fmpy import platform, platform_tuple, read_model_description, sharedLibraryExtension, simulate_fmu
from fmpy.validation import validate_fmu

from fmu.standalone.binary_check import BinaryCheckError, check_exports, describe

#: PATH under env -i: an empty folder, so that no Python (nor anything else) is found on it
EMPTY_PATH = "/nonexistent-no-python"
INTERFACES = {"coSimulation": "CoSimulation", "modelExchange": "ModelExchange",
              "scheduledExecution": "ScheduledExecution"}


def run_without_python(cmd: list[str], text: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``cmd`` (its program by absolute path) with an empty environment and ``text`` as input."""
    return subprocess.run(["env", "-i", f"PATH={EMPTY_PATH}", *cmd], input=text, capture_output=True,
                          text=True, timeout=timeout)


def python_references(binary: str | Path) -> list[str]:
    """What in ``binary`` needs Python: libpython among its libraries (``ldd`` for a binary of this
    machine), ``Py*`` among its undefined symbols (``nm``), for any platform the same from the file."""
    binary = Path(binary)
    found = []
    for s in describe(binary):
        found += [f"needs {lib}" for lib in s["libraries"] if "python" in lib.lower()]
        found += [f"imports {name}" for name in sorted(s["imports"]) if name.startswith(("Py", "_Py"))]
    if binary.suffix == ".so" and describe(binary)[0]["arch"] == "x86_64":
        ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, timeout=60).stdout
        found += [f"ldd: {line.strip()}" for line in ldd.splitlines() if "libpython" in line]
        nm = subprocess.run(["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True,
                            timeout=60).stdout
        found += [f"nm: undefined {line.split()[-1]}" for line in nm.splitlines()
                  if line.split() and line.split()[-1].startswith(("Py", "_Py"))]
    return found


def fmu_python_references(fmu: str | Path) -> dict[str, list[str]]:
    """{archive path: :func:`python_references`} of every binary in the FMU archive ``fmu`` that has any
    (a standalone FMU: empty)."""
    found = {}
    with zipfile.ZipFile(fmu) as zf, tempfile.TemporaryDirectory() as tmp:
        for name in zf.namelist():
            if name.startswith("binaries/") and not name.endswith("/"):
                refs = python_references(zf.extract(name, tmp))
                if refs:
                    found[name] = refs
    return found


def _interfaces(md) -> dict[str, str]:
    """{interface type: modelIdentifier} of the model description ``md``."""
    return {name: getattr(md, attr).modelIdentifier for attr, name in INTERFACES.items() if getattr(md, attr)}


def fmu_check(path: str | Path, start_values: dict | None = None) -> dict:
    """Check the FMU ``path`` as fmuCheck does (module docstring), its simulations with ``start_values``
    ({name: value}, default none: the FMU's own); return ``{"warnings": [...], "errors": [...]}``,
    one message per finding (a compliant FMU: both empty)."""
    path = Path(path)
    found = {"warnings": [], "errors": [f"validation: {p}" for p in validate_fmu(str(path))]}
    if found["errors"]:
        return found
    md = read_model_description(str(path))
    version = int(md.fmiVersion.split(".")[0])
    folder = platform if version == 2 else platform_tuple
    for interface, identifier in _interfaces(md).items():
        inside = f"binaries/{folder}/{identifier}{sharedLibraryExtension}"
        with zipfile.ZipFile(path) as zf, tempfile.TemporaryDirectory() as tmp:
            if inside not in zf.namelist():
                found["errors"].append(f"{interface}: no binary {inside}")
                continue
            try:
                check_exports(zf.extract(inside, tmp), version, (interface,))
            except BinaryCheckError as exc:
                found["errors"].append(f"{interface}: {exc}")
                continue

        def logger(*args, interface=interface):
            status = args[2] if version < 3 else args[1]     # FMI 2.0: (env, instance, status, ...)
            if status >= 1:
                found["warnings" if status == 1 else "errors"].append(f"{interface}: log {status}: {args[-1]!r}")
        try:
            result = simulate_fmu(str(path), fmi_type=interface, solver="Euler", logger=logger,
                                  start_values=start_values or {})
            if len(result) < 2:
                found["errors"].append(f"{interface}: the simulation recorded {len(result)} row(s)")
        except Exception as exc:                      # any failed call: the check's finding, not a crash
            found["errors"].append(f"{interface}: simulation failed: {type(exc).__name__}: {exc}")
    return found
