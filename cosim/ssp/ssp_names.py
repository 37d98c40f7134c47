"""The XML names of SSP 1.0 files as this master reads and writes them (:mod:`cosim.ssp.ssp_read`,
:mod:`cosim.ssp.ssp_write`, :mod:`cosim.ssp.ssd_values`, :mod:`cosim.run_settings`): namespaces, the
annotation types, the connector and parameter type elements."""
from __future__ import annotations

__all__ = ["NS", "OSP_ANNOTATION", "WC_ANNOTATION", "TYPES", "qname"]

#: namespace prefix -> URI (the prefixes FMPy's SSP reader uses, and ``wc`` for this master's annotations)
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "wc": "http://wetclutch.org/SSP/CosimAnnotations",
}
#: the type of the OSP annotations (``osp:StepSizeHint``, ``osp:Algorithm``) that libcosim reads
OSP_ANNOTATION = "com.opensimulationplatform"
#: the type of this master's own component annotations (``wc:Isolation``, ``wc:Solver``, one per
#: ssc:Annotation; libcosim ignores them)
WC_ANNOTATION = "org.wetclutch.cosim"
#: the type elements of a connector (``ssc:Real`` ...) and of a parameter (``ssv:Real`` ...)
TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


def qname(ns: str, tag: str) -> str:
    """``qname("ssd", "System")`` -> ``"{http://...SystemStructureDescription}System"`` (lxml's form)."""
    return f"{{{NS[ns]}}}{tag}"
