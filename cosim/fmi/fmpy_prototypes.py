"""FMPy's FMU classes with the C prototypes of their FMI functions worked out once per process.

When FMPy makes an FMU object it declares the C prototype of every FMI function its class wraps
(``fmpy.fmi1._FMU._loadFunctions``: ``inspect.signature`` of each method whose name starts with
the version's prefix, the argument names and types and the result type set on the library's
ctypes function): 34 signatures for an FMI 2.0 Co-Simulation FMU, about 3 ms, the same table for
every FMU of the class. :func:`fmpy_class` gives a subclass of FMPy's class (same name, so FMPy's
own prefix choice by class name holds) that runs FMPy's ``_loadFunctions`` for the first instance
in the process, keeps what it declared (per function: the C symbol, the argument names, the
argument types, the result type) and gives the functions of every later instance's library the
same prototypes, taken from that table instead of worked out again. A library that lacks a
function fails as under FMPy (ctypes' AttributeError naming the symbol).

The table is FMPy's own output, per class and per process: an FMPy upgrade changes it with the
methods it is derived from.
"""
from __future__ import annotations

import threading

__all__ = ["fmpy_class"]

#: FMPy class -> ((method name, C symbol, argument names, argument types, result type), ...)
_PROTOTYPES: dict[type, tuple[tuple, ...]] = {}
#: FMPy class -> its subclass of :func:`fmpy_class`
_CLASSES: dict[type, type] = {}
_LOCK = threading.Lock()


class _DeclaredOnce:
    """Mixin before an FMPy FMU class: its ``_loadFunctions`` from the class's table (module docstring)."""

    _fmpy_class: type

    def _loadFunctions(self) -> None:
        table = _PROTOTYPES.get(self._fmpy_class)
        if table is None:
            super()._loadFunctions()
            _PROTOTYPES[self._fmpy_class] = tuple(
                (name, f.__name__, tuple(f.argnames), f.argtypes, f.restype) for name, f in self._functions.items())
            return
        library, functions = self.dll, self._functions
        for name, symbol, argnames, argtypes, restype in table:
            f = getattr(library, symbol)
            f.argnames = list(argnames)
            f.argtypes = argtypes
            f.restype = restype
            functions[name] = f


def fmpy_class(base: type) -> type:
    """The subclass of FMPy's FMU class ``base`` (e.g. ``fmpy.fmi2.FMU2Slave``) that declares its C
    prototypes from the table of its first instance (module docstring); one class per ``base``."""
    cls = _CLASSES.get(base)
    if cls is None:
        with _LOCK:
            cls = _CLASSES.get(base)
            if cls is None:
                cls = _CLASSES[base] = type(base.__name__, (_DeclaredOnce, base),
                                            {"__module__": __name__, "_fmpy_class": base,
                                             "__doc__": f"{base.__module__}.{base.__name__}, its C prototypes "
                                                        f"declared once per process (cosim.fmi.fmpy_prototypes)"})
    return cls
