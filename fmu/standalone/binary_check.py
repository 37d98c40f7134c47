"""What a compiled FMU binary exports, imports and needs, read from the file itself (ELF, PE and
Mach-O, thin or universal, through ``lief`` from PyPI): so a binary built for another platform is
checked here without running it, and the FMI functions that every host resolves are the ones the
standard's header declares.

``fmi_functions(version, interfaces)`` comes from the FMI headers FMPy ships (``<fmpy>/c-code``),
the one source of the function names; :func:`check_exports` raises :class:`BinaryCheckError` naming
the file and the functions missing or exported beyond the standard's.
"""
from __future__ import annotations

import re
from functools import cache
from pathlib import Path

#: symbols a Mach-O linker exports from every dylib (the image's own header and its handle); they are
#: not functions of ours and a host never resolves them
MACHO_LINKER_SYMBOLS = frozenset({"__mh_dylib_header", "___dso_handle"})
#: the sections of fmi2Functions.h / fmi3Functions.h, by the interface they belong to
SECTIONS = {"Common Functions": "common", "Functions for FMI2 for Model Exchange": "ModelExchange",
            "Functions for FMI2 for Co-Simulation": "CoSimulation", "Functions for Model Exchange": "ModelExchange",
            "Functions for Co-Simulation": "CoSimulation", "Functions for Scheduled Execution": "ScheduledExecution"}

SECTIONS_OF = {2: ("common", "ModelExchange", "CoSimulation"),
               3: ("common", "ModelExchange", "CoSimulation", "ScheduledExecution")}


class BinaryCheckError(RuntimeError):
    """A binary is not what a host needs; the message names the file and what is wrong."""


def _lief():
    try:
        import lief
    except ImportError as exc:
        raise BinaryCheckError(f"reading FMU binaries needs the PyPI package lief ({exc}): pip install lief") from exc
    lief.logging.disable()
    return lief


@cache
def fmi_functions(version: int, interface: str) -> frozenset[str]:
    """The functions of FMI ``version`` (2 or 3) of one section of its header: ``"common"``,
    ``"CoSimulation"``, ``"ModelExchange"`` or ``"ScheduledExecution"`` (FMI 3.0 only)."""
    import fmpy
    header = Path(fmpy.__file__).resolve().parent / "c-code" / f"fmi{version}Functions.h"
    if not header.is_file():
        raise BinaryCheckError(f"FMPy's FMI {version} header is missing ({header})")
    names: dict[str, set[str]] = {}
    section, previous = None, ""
    for line in header.read_text().splitlines():
        if previous.startswith("/****") and line.strip() in SECTIONS:
            section = SECTIONS[line.strip()]
        previous = line
        m = re.match(rf"\s*FMI{version}_Export\s+\w+\s+(fmi{version}\w+)\s*;", line)
        if m and section:
            names.setdefault(section, set()).add(m.group(1))
    if interface not in names:
        raise BinaryCheckError(f"FMI {version} has no interface {interface!r} (known: {sorted(names)})")
    return frozenset(names[interface])


def _slices(path: Path):
    """The parsed binaries of ``path`` (one, or every architecture of a universal Mach-O)."""
    lief = _lief()
    if lief.is_macho(str(path)):
        fat = lief.MachO.parse(str(path))
        if fat is None:
            raise BinaryCheckError(f"{path}: not a readable Mach-O file")
        return [fat.at(i) for i in range(fat.size)]
    binary = lief.parse(str(path))
    if binary is None:
        raise BinaryCheckError(f"{path}: not a readable ELF, PE or Mach-O file")
    return [binary]


def _format(binary) -> str:
    return type(binary).__module__.split(".")[-1]           # "ELF", "PE" or "MachO"


def architecture(binary) -> str:
    """``x86_64`` or ``aarch64`` (else the format's own name of the machine)."""
    kind = _format(binary)
    machine = str(binary.header.machine_type if kind == "ELF" else binary.header.machine if kind == "PE"
                  else binary.header.cpu_type).split(".")[-1]
    return {"X86_64": "x86_64", "AMD64": "x86_64", "AARCH64": "aarch64", "ARM64": "aarch64"}.get(machine, machine)


def describe(path: str | Path) -> list[dict]:
    """Per architecture slice of ``path``: ``format`` (ELF, PE, MachO), ``arch``, ``exports`` and
    ``imports`` (function names, without Mach-O's leading underscore), ``libraries`` (the shared
    libraries it needs) and ``signed`` (Mach-O: has a code signature, which macOS on arm64 requires)."""
    out = []
    for b in _slices(Path(path)):
        kind = _format(b)
        if kind == "ELF":
            exports = {s.name for s in b.dynamic_symbols if s.exported}
            imports = {s.name for s in b.dynamic_symbols if s.name and s.shndx == 0}     # undefined
            libraries, signed = list(b.libraries), None
        elif kind == "PE":
            exports = {e.name for e in b.get_export().entries} if b.has_exports else set()
            imports = {e.name for lib in b.imports for e in lib.entries if e.name}
            libraries, signed = [lib.name for lib in b.imports], None
        else:
            exports = {s.name for s in b.exported_symbols} - MACHO_LINKER_SYMBOLS
            exports = {n[1:] if n.startswith("_") else n for n in exports}
            imports = {s.name[1:] if s.name.startswith("_") else s.name for s in b.imported_symbols}
            libraries = [lib.name for lib in b.libraries if str(lib.command).endswith("LOAD_DYLIB")]
            signed = b.has_code_signature
        out.append({"format": kind, "arch": architecture(b), "exports": exports, "imports": imports,
                    "libraries": libraries, "signed": signed})
    return out


def check_exports(path: str | Path, fmi_version: int, interfaces=("CoSimulation",),
                  archs: tuple[str, ...] | None = None) -> list[dict]:
    """Check that every slice of ``path`` exports exactly the FMI functions a host resolves: all
    common functions and those of ``interfaces`` present, nothing exported but FMI ``fmi_version``
    functions (the rest of the code is hidden), an arm64 Mach-O signed, and the slices'
    architectures ``archs`` (when given).
    Returns :func:`describe`'s list; raises :class:`BinaryCheckError` naming the file and the names."""
    path = Path(path)
    required = set(fmi_functions(fmi_version, "common"))
    for interface in interfaces:
        required |= fmi_functions(fmi_version, interface)
    standard = set().union(*(fmi_functions(fmi_version, i) for i in SECTIONS_OF[fmi_version]))
    slices = describe(path)
    found = tuple(s["arch"] for s in slices)
    if archs is not None and sorted(found) != sorted(archs):
        raise BinaryCheckError(f"{path}: architectures {found}, expected {tuple(archs)}")
    for s in slices:
        missing = sorted(required - s["exports"])
        extra = sorted(s["exports"] - standard)
        what = f"{path} ({s['format']} {s['arch']})"
        if missing:
            raise BinaryCheckError(f"{what} does not export {len(missing)} FMI {fmi_version} function(s): "
                                   f"{', '.join(missing)}")
        if extra:
            raise BinaryCheckError(f"{what} exports symbols that are no FMI {fmi_version} "
                                   f"functions: {', '.join(extra[:20])}")
        if s["format"] == "MachO" and s["arch"] == "aarch64" and not s["signed"]:
            raise BinaryCheckError(f"{what} has no code signature: macOS on arm64 refuses to load it")
    return slices
