"""The ``sources/`` of a standalone FMU: everything a host needs to compile its binary (FMI 2.0
``<SourceFiles>``, FMI 3.0 ``sources/buildDescription.xml``), and what the shipped binaries are
compiled from (:mod:`fmu.standalone.build`):

* the FMI shell of the FMU's FMI version (``shell/fmi2_shell.c`` or ``shell/fmi3_shell.c``) with the
  state machine of that version that the pythonfmu FMUs' front end uses too
  (``fmu/shim/fmi2_states.h``, ``fmu/shim/fmi3_states.h``) and
  ``shell/shell_core.c`` (the semantics of ``fmu/component_slave.py``) with its header and the
  debug-logging categories ``fmu/shim/log_categories.h`` of both pythonfmu front ends;
* ``fmu_table.c``: the FMU's variables as the shell needs them (:func:`table_source`), written
  from the FMU's modelDescription.xml, the one source of the names, value references,
  causalities, variabilities and ranges;
* the generated component (``<Name>_model.c`` and the runtime it includes, from
  :func:`fmu.standalone.generate.generate`), and ``wc_component.h``;
* the FMI headers of the standard (as FMPy ships them).

The compile units (:attr:`SourceTree.units`) are the shell, the core, the table and the model;
the other files are included by them.
"""
from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

import fmpy

from fmu.standalone.description import Description
from fmu.tolerance import DEFAULT_RTOL, RANGE

HERE = Path(__file__).resolve().parent
SHELL = HERE / "shell"
#: the FMI state machine of each version, shared with the pythonfmu FMUs' front ends
FMI_STATES = {2: HERE.parent / "shim" / "fmi2_states.h", 3: HERE.parent / "shim" / "fmi3_states.h"}
#: the host's debug logging, shared with the pythonfmu front ends (included by shell_core.h)
LOG_CATEGORIES = HERE.parent / "shim" / "log_categories.h"
#: the contract with the generated component
CONTRACT = HERE / "include" / "wc_component.h"
#: the FMI headers of the standard (FMPy's copies)
HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
HEADER_NAMES = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: the shell's files of each FMI version: (compile units, included files)
SHELL_FILES = {2: (("fmi2_shell.c", "shell_core.c"), ("shell_core.h",)),
               3: (("fmi3_shell.c", "shell_core.c"), ("shell_core.h",))}
TABLE = "fmu_table.c"
#: the language of the sources (FMI 3.0 buildDescription; GNU extensions of gcc/clang are used)
LANGUAGE = "C99"

#: shell_core.h's kinds of variables
KINDS = {"parameter": "SH_PARAMETER", "tolerance": "SH_TOLERANCE", "input": "SH_INPUT", "output": "SH_OUTPUT",
         "state": "SH_STATE", "derivative": "SH_DERIVATIVE", "time": "SH_TIME", "indicator": "SH_INDICATOR"}
#: the FMI parameter of the integrator's tolerance (fmu/component_slave.py)
TOLERANCE = "solver_relative_tolerance"


@dataclass
class SourceTree:
    """A written ``sources/`` folder: its compile units and every file, relative to it; the
    component's compile unit and the files of the component (what that unit is made of)."""

    root: Path
    units: list[str]
    files: list[str]
    model_unit: str = ""
    model_files: tuple[str, ...] = ()


def c_string(text: str) -> str:
    """``text`` as a C string literal (UTF-8; quotes, backslashes and non-printables escaped)."""
    out = []
    for byte in text.encode():
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127 and ch != "?":
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def c_double(value) -> str:
    """A C double literal that reads back exactly (NAN for none)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "NAN"
    value = float(value)
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(value)


def _variables(desc: Description) -> list[dict]:
    """Each Float64/Real variable of the description: vr, name, causality, variability, kind,
    model name, indicator index, min, max, unit."""
    root = desc.root
    fmi2 = desc.fmi_version == 2
    elements = list(root.find("ModelVariables"))
    out = []
    states = iter(desc.state_names)
    model_of_state = {}       # FMI 2.0: index (1-based), FMI 3.0: value reference -> model name
    n_indicator = 0
    for position, sv in enumerate(elements, start=1):
        real = sv.find("Real") if fmi2 else sv
        if real is None or (not fmi2 and sv.tag != "Float64"):
            raise ValueError(f"modelDescription.xml: variable {sv.get('name')!r} is not a Real/Float64")
        name, causality = sv.get("name"), sv.get("causality", "local")
        vr = int(sv.get("valueReference"))
        model, index = name, 0
        if causality == "parameter":
            kind = "tolerance" if name == TOLERANCE else "parameter"
        elif causality in ("input", "output"):
            kind = causality
        elif causality == "independent":
            kind, model = "time", None
        elif real.get("derivative") is not None:
            kind, model = "derivative", model_of_state[int(real.get("derivative"))]
        elif not fmi2 and name.startswith("event_indicator"):
            kind, model, index = "indicator", None, n_indicator
            n_indicator += 1
        else:
            kind, model = "state", next(states)
            model_of_state[position if fmi2 else vr] = model
        out.append({"vr": vr, "name": name, "causality": causality,
                    "variability": sv.get("variability", "continuous"), "kind": kind, "model": model,
                    "index": index, "min": real.get("min"), "max": real.get("max"), "unit": real.get("unit", "")})
    return out


def table_source(desc: Description) -> str:
    """The C of ``SH_TABLE`` (shell_core.h) for the FMU described by ``desc``."""
    variables = _variables(desc)
    tolerance = next((v for v in variables if v["kind"] == "tolerance"), None)
    default_rtol = DEFAULT_RTOL
    if tolerance is not None:
        sv = next(e for e in desc.root.find("ModelVariables") if e.get("name") == TOLERANCE)
        start = (sv.find("Real") if desc.fmi_version == 2 else sv).get("start")
        default_rtol = float(start) if start is not None else DEFAULT_RTOL
    rows = []
    for v in variables:
        model = c_string(v["model"]) if v["model"] is not None else "NULL"
        rows.append(f"    {{{v['vr']}u, {KINDS[v['kind']]}, {c_string(v['name'])}, {model}, {v['index']}, "
                    f"{c_string(v['causality'])}, {c_string(v['variability'])}, {c_double(v['min'])}, "
                    f"{c_double(v['max'])}, {c_string(v['unit'])}}},")
    interfaces = desc.interfaces
    return "\n".join([
        f"/* {TABLE} -- the variables of the standalone FMU {desc.model_identifier} (written by",
        " * fmu/standalone/sources.py from its modelDescription.xml; shell_core.h says what each field is). */",
        "#include <math.h>",
        "",
        '#include "shell_core.h"',
        "",
        "static const sh_variable variables[] = {",
        *rows,
        "};",
        "",
        "const sh_table SH_TABLE = {",
        f"    {c_string(desc.model_identifier)}, {c_string(desc.token)}, {desc.fmi_version},",
        f"    {int('ModelExchange' in interfaces)}, {int('CoSimulation' in interfaces)},",
        f"    sizeof variables / sizeof variables[0], variables, {c_double(default_rtol)}, "
        f"{c_double(RANGE[0])}, {c_double(RANGE[1])},",
        "};",
        "",
    ])


def write_sources(desc: Description, component_dir: Path, model_unit: str, dest: Path) -> SourceTree:
    """Write the ``sources/`` folder ``dest`` of the FMU described by ``desc``: the shell, the
    table, the FMI headers, ``wc_component.h`` and every file of the generated component in
    ``component_dir`` (``model_unit``, its one compile unit, among them)."""
    dest.mkdir(parents=True, exist_ok=True)
    units, included = SHELL_FILES[desc.fmi_version]
    files: list[str] = []

    def copy(source: Path, name: str | None = None) -> None:
        name = name or source.name
        if name in files:
            raise ValueError(f"two files named {name} for sources/ ({source})")
        shutil.copyfile(source, dest / name)
        files.append(name)

    for name in (*units, *included):
        copy(SHELL / name)
    copy(LOG_CATEGORIES)
    copy(FMI_STATES[desc.fmi_version])
    for name in HEADER_NAMES[desc.fmi_version]:
        copy(HEADERS / name)
    component_files = sorted(p for p in Path(component_dir).iterdir() if p.is_file() and p.suffix in (".c", ".h"))
    if model_unit not in [p.name for p in component_files]:
        raise ValueError(f"the generated component in {component_dir} has no {model_unit}")
    for path in component_files:
        if path.name == CONTRACT.name:
            continue          # the contract is this checkout's, below
        copy(path)
    copy(CONTRACT)
    (dest / TABLE).write_text(table_source(desc))
    files.append(TABLE)
    model_files = tuple(sorted({p.name for p in component_files} | {CONTRACT.name}))
    tree = SourceTree(dest, [*units, TABLE, model_unit], sorted(files), model_unit, model_files)
    if desc.fmi_version == 3:
        (dest / "buildDescription.xml").write_bytes(build_description(desc, tree.units))
        tree.files.append("buildDescription.xml")
    return tree


def build_description(desc: Description, units: list[str]) -> bytes:
    """FMI 3.0 ``sources/buildDescription.xml``: one build configuration of the compile units."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    config = SubElement(root, "BuildConfiguration", modelIdentifier=desc.model_identifier,
                        description="every platform: the compile units below, libm")
    files = SubElement(config, "SourceFileSet", language=LANGUAGE)
    for name in units:
        SubElement(files, "SourceFile", name=name)
    SubElement(config, "Library", name="m", description="the C math library (not needed on Windows)")
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"
