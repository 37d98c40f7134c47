"""How a run is run: its settings, the system file's ``wc:RunSettings`` annotation, and where each came from.

A setting is taken from the first source that gives it: the caller (a ``cosim run`` option, a
Python API argument, a sweep file's ``[run]`` table; ``None`` means "not given"), the system
file's annotation, the master's default:

=======================  ========================  ===========================================
setting (Python name)    attribute of wc:RunSettings  master default
=======================  ========================  ===========================================
algorithm                algorithm                 ``jacobi`` (or ``gauss-seidel``)
order                    order                     None: the topological order (``A,B,C``)
extrapolation            extrapolation             ``hold`` (or ``linear``)
feedthrough              feedthrough               ``none``: plain exchange (or ``refresh``)
feedthrough_tolerance    feedthroughTolerance      1e-6 (relative, dimensionless)
feedthrough_sweeps       feedthroughSweeps         50
initialization           initialization            ``fixed-point`` (or ``libcosim``)
init_max_iterations      maxInitIterations         100
init_tolerance           initTolerance             1e-10 (relative, dimensionless)
tolerance                tolerance                 None: each FMU's own (see :mod:`cosim.experiment`)
=======================  ========================  ===========================================

The annotation sits on the system's ``ssd:DefaultExperiment``, beside libcosim's
``osp:FixedStepAlgorithm`` (which holds the base step [s]; it is not repeated here)::

    <ssc:Annotation type="org.wetclutch.cosim">
      <wc:RunSettings algorithm="jacobi" feedthrough="refresh" feedthroughTolerance="1e-06"/>
    </ssc:Annotation>

In Python it is ``SystemStructure.run_settings`` (``{"feedthrough": "refresh", ...}``, Python names).
Origins are ``ORIGIN_SYSTEM`` ("system file"), ``ORIGIN_DEFAULT`` ("master default") or the
caller's label ("command line", "sweep file", "caller").
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from .algorithm.base import check_choice, check_number
from .algorithm.registry import builtin_options, check_algorithm

__all__ = ["SETTINGS", "ATTRIBUTES", "RunSettings", "check_setting", "resolve_run_settings", "read_run_settings",
           "write_run_settings", "ORIGIN_SYSTEM", "ORIGIN_DEFAULT", "LIBCOSIM", "libcosim_cannot_honour"]

ORIGIN_SYSTEM = "system file"
ORIGIN_DEFAULT = "master default"
INITIALIZATIONS = ("fixed-point", "libcosim")

#: the options of the built-in algorithms that are run settings (declared on the algorithms)
_OPTIONS = {name: o for name, o in builtin_options().items() if o.setting}
_ATTRIBUTE = {"feedthrough_tolerance": "feedthroughTolerance", "feedthrough_sweeps": "feedthroughSweeps"}

#: Python name -> (attribute of wc:RunSettings, master default)
SETTINGS: dict[str, tuple[str, Any]] = {
    "algorithm": ("algorithm", "jacobi"),
    **{name: (_ATTRIBUTE.get(name, name), _OPTIONS[name].default)
       for name in ("order", "extrapolation", "feedthrough", "feedthrough_tolerance", "feedthrough_sweeps")},
    "initialization": ("initialization", "fixed-point"),
    "init_max_iterations": ("maxInitIterations", 100),
    "init_tolerance": ("initTolerance", 1e-10),
    "tolerance": ("tolerance", None),
}
ATTRIBUTES = {attr: key for key, (attr, _) in SETTINGS.items()}
#: what libcosim's fixed-step algorithm does, for the settings it has no way to be told
LIBCOSIM = {"algorithm": "jacobi", "extrapolation": "hold", "feedthrough": "none", "initialization": "libcosim",
            "order": None, "tolerance": None}


def check_setting(key: str, value: Any, where: str, from_system: bool = False) -> Any:
    """``value`` of setting ``key`` checked and normalized (ValueError naming ``where``); an
    algorithm is a built-in or an entry point, or (not ``from_system``) a ``PATH.py:Class``."""
    if key == "algorithm":
        return check_algorithm(value, key=where, files=not from_system)
    if key in _OPTIONS:
        return _OPTIONS[key].check(value, where)
    if key == "initialization":
        return check_choice(value, INITIALIZATIONS, where)
    if key == "init_max_iterations":
        return check_number(value, where, integer=True, minimum=1)
    if key == "tolerance":
        return check_number(value, where, strict=True)
    if key in SETTINGS:
        return check_number(value, where)
    raise ValueError(f"{where}: unknown run setting (known: {', '.join(SETTINGS)})")


@dataclass
class RunSettings:
    """The resolved settings: ``values[key]`` and ``origins[key]`` for every key of :data:`SETTINGS`."""

    values: dict[str, Any] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)

    def record(self) -> dict[str, dict]:
        """``{key: {"value": ..., "origin": ...}}`` (run.json's ``settings``)."""
        return {k: {"value": self.values[k], "origin": self.origins[k]} for k in self.values}


def resolve_run_settings(system, given: Mapping[str, Any], given_by: str = "caller") -> RunSettings:
    """Each setting from ``given`` (None: not given; origin ``given_by``), else
    ``system.run_settings`` (origin "system file"), else the master's default. ValueError for a bad value,
    naming where it came from."""
    out = RunSettings()
    annotated = getattr(system, "run_settings", None) or {}
    source = getattr(system, "source_file", None)
    for key, (attr, default) in SETTINGS.items():
        if given.get(key) is not None:
            value, origin, where = given[key], given_by, f"{key} ({given_by})"
        elif annotated.get(key) is not None:
            value, origin, where = annotated[key], ORIGIN_SYSTEM, f"{source or 'system'}: wc:RunSettings {attr}"
        else:
            out.values[key], out.origins[key] = default, ORIGIN_DEFAULT
            continue
        out.values[key], out.origins[key] = check_setting(key, value, where, origin == ORIGIN_SYSTEM), origin
    return out


def read_run_settings(root, system, ssd) -> None:
    """``wc:RunSettings`` of an org.wetclutch.cosim annotation on ``ssd:DefaultExperiment`` (or on
    ``ssd:System``) into ``system.run_settings``; a bad or unknown attribute is a SystemStructureError
    naming the file and the attribute."""
    from .errors import SystemStructureError
    from .ssp.ssp_names import NS, WC_ANNOTATION
    for owner in ("ssd:DefaultExperiment", "ssd:System"):
        for ann in root.findall(f"{owner}/ssd:Annotations/ssc:Annotation", NS):
            el = ann.find("wc:RunSettings", NS) if ann.get("type") == WC_ANNOTATION else None
            if el is None:
                continue
            for attr, text in el.attrib.items():
                where = f"{ssd}: wc:RunSettings {attr}"
                if attr not in ATTRIBUTES:
                    hint = " (the base step is osp:FixedStepAlgorithm baseStepSize)" if attr == "baseStepSize" else ""
                    raise SystemStructureError(f"{where}: unknown attribute (known: {', '.join(ATTRIBUTES)}){hint}")
                try:
                    system.run_settings[ATTRIBUTES[attr]] = check_setting(ATTRIBUTES[attr], text, where, True)
                except ValueError as e:
                    raise SystemStructureError(str(e)) from None


def _text(value) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(value)
    return repr(float(value)) if isinstance(value, float) else str(value)


def write_run_settings(de, settings: Mapping[str, Any]) -> None:
    """Append the ``wc:RunSettings`` annotation of ``settings`` (checked) to the lxml element ``de``
    (an ``ssd:DefaultExperiment``), into its ``ssd:Annotations``."""
    from lxml import etree
    from .ssp.ssp_names import NS, WC_ANNOTATION
    attrib = {SETTINGS[k][0]: _text(check_setting(k, v, f"run_settings[{k!r}]"))
              for k, v in settings.items() if v is not None}
    if not attrib:
        return
    anns = de.find("ssd:Annotations", NS)
    if anns is None:
        anns = etree.SubElement(de, f"{{{NS['ssd']}}}Annotations")
    ann = etree.SubElement(anns, f"{{{NS['ssc']}}}Annotation", type=WC_ANNOTATION)
    etree.SubElement(ann, f"{{{NS['wc']}}}RunSettings", nsmap={"wc": NS["wc"]}, attrib=attrib)


def libcosim_cannot_honour(settings: Mapping[str, Any]) -> list[str]:
    """The system's settings that libcosim has no way to honour, one line each."""
    out = []
    for key, value in settings.items():
        if value is not None and key in LIBCOSIM and value != LIBCOSIM[key]:
            out.append(f"{key} = {_text(value)} (libcosim runs {LIBCOSIM[key] or 'its own'}"
                       f"{' order' if key == 'order' else ''}{' tolerance' if key == 'tolerance' else ''})")
        elif value is not None and key not in LIBCOSIM:
            out.append(f"{key} = {_text(value)} (libcosim has no such setting)")
    return out


def settings_text(settings: RunSettings) -> str:
    """One line: ``algorithm jacobi, feedthrough refresh (system file), ...``; the master's defaults
    are shown without their origin; settings that do not apply (order without Gauss-Seidel, the
    refresh's tolerance and sweeps without it, an undefined tolerance) are left out."""
    v, parts = settings.values, []
    for key in SETTINGS:
        if v[key] is None or (key == "order" and v["algorithm"] != "gauss-seidel") or \
                (key.startswith("feedthrough_") and v["feedthrough"] != "refresh"):
            continue
        origin = settings.origins[key]
        parts.append(f"{key.replace('_', ' ')} {_text(v[key]) if not isinstance(v[key], float) else f'{v[key]:g}'}"
                     + ("" if origin == ORIGIN_DEFAULT else f" ({origin})"))
    return ", ".join(parts)
