"""Initialization strategies: how the outputs are propagated to the inputs in initialization mode.

The execution instantiates the FMUs, calls ``fmi2SetupExperiment``, sets parameters and start
values and enters initialization mode; then the strategy's :meth:`Initialization.propagate` runs,
with the slaves bound to the master's arrays; then the execution reads the outputs and exits
initialization mode (:func:`warn_changed_on_exit`). The warnings logged meanwhile (the master's,
the FMUs', the workers') are kept for ``run.json`` (:func:`captured_warnings`). A strategy owns nothing: it calls
``read_outputs``/``write_inputs`` of the slaves and ``gather_all`` of the coupling, and returns
the number of passes it made.

* :class:`FixedPoint` (``fixed-point``, the default): propagate until no input changes (Real
  relative ``|du| <= tol (1 + |u|)``, others exactly), at most ``max_iterations`` passes; else an
  :class:`InitializationError` naming the inputs still changing and the algebraic loops of
  direct-feedthrough connections.
* :class:`LibcosimPasses` (``libcosim``): exactly as many passes as libcosim's fixed-step algorithm
  makes (one per component and per connection with a transformation, which libcosim makes a
  function), accepted as they are (a warning if the inputs still changed), for cross-checks on
  systems with algebraic loops, which those passes do not converge.
"""
from __future__ import annotations

import logging
from contextlib import contextmanager
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..ssp.algebraic import algebraic_loops
from ..ssp.array_bindings import WholeArray
from ..errors import CosimError
from ..fmi.fmi_logging import function_name
from ..fmi.slave import KINDS

__all__ = ["Initialization", "FixedPoint", "LibcosimPasses", "InitializationError", "INITIALIZATIONS",
           "initialization_for", "set_parameters", "warn_changed_on_exit", "captured_warnings"]

log = logging.getLogger("cosim")


class InitializationError(CosimError):
    """The initialization fixed point did not converge."""


@dataclass
class Initialization:
    """A strategy; ``max_iterations`` bounds the passes, ``tolerance`` (relative, dimensionless)
    says when two passes agree."""

    max_iterations: int = 100
    tolerance: float = 1e-10
    name: ClassVar[str] = "initialization"

    def propagate(self, slaves, coupling, check, start_time: float) -> int:
        """Propagate outputs to inputs (initialization mode); return the passes made."""
        raise NotImplementedError

    def same(self, prev, U) -> bool:
        for k in KINDS:
            a, b = prev[k], U[k]
            if not len(a):
                continue
            if k == "Real":
                if not np.all(np.abs(a - b) <= self.tolerance * (1.0 + np.abs(b))):
                    return False
            elif not np.array_equal(a, b):
                return False
        return True

    def loop_error(self, prev, coupling, check, start_time: float) -> InitializationError:
        """The error of inputs that still change: which, and the algebraic loops that make them."""
        changing = []
        for k in KINDS:
            names = coupling.input_names(k)
            a, b = prev[k], coupling.U[k]
            for i, nm in enumerate(names):
                if k == "Real":
                    if not abs(a[i] - b[i]) <= self.tolerance * (1.0 + abs(b[i])):
                        changing.append((nm, float(a[i]), float(b[i])))
                elif a[i] != b[i]:
                    changing.append((nm, a[i], b[i]))
        loops = algebraic_loops(check)
        loop_text = "; ".join(" -> ".join(cyc + [cyc[0]]) for cyc in loops) if loops else "none found"
        ch = ", ".join(f"{n} ({x:.9g} -> {y:.9g})" for n, x, y in changing[:6])
        first = changing[0][0] if changing else None
        comp, _, var = (first or "").partition(".")
        return InitializationError(
            f"initialization did not converge in {self.max_iterations} iterations; still changing: "
            f"{ch or '?'}; algebraic loop(s) through direct feedthrough: {loop_text}",
            comp or None, var or None, start_time)


def _unset(coupling):
    """Per kind, input values that no output takes first (NaN, the kind's smallest integer)."""
    return {k: np.full(len(coupling.U[k]), np.nan if k == "Real" else np.iinfo(coupling.U[k].dtype).min,
                       dtype=coupling.U[k].dtype)
            for k in KINDS}


@dataclass
class FixedPoint(Initialization):
    name: ClassVar[str] = "fixed-point"

    def propagate(self, slaves, coupling, check, start_time: float) -> int:
        c, prev = coupling, _unset(coupling)
        for it in range(1, self.max_iterations + 1):
            for s in slaves:
                s.read_outputs()
            c.gather_all()
            if it > 1 and self.same(prev, c.U):
                return it
            if it == self.max_iterations:
                break                      # keep prev: loop_error compares it with U
            for k in KINDS:
                prev[k][:] = c.U[k]
            for s in slaves:
                s.write_inputs()
        raise self.loop_error(prev, c, check, start_time)


@dataclass
class LibcosimPasses(Initialization):
    name: ClassVar[str] = "libcosim"

    def propagate(self, slaves, coupling, check, start_time: float) -> int:
        c, prev = coupling, _unset(coupling)
        # as libcosim: one pass per simulator and per function (each connection with a
        # LinearTransformation) of get, transfer, set; no check
        passes = len(slaves) + sum(1 for link in check.links if link.origin == "ssp")
        it = 0
        for it in range(1, passes + 1):
            for s in slaves:
                s.read_outputs()
            for k in KINDS:
                prev[k][:] = c.U[k]
            c.gather_all()
            for s in slaves:
                s.write_inputs()
        if it > 1 and not self.same(prev, c.U):
            log.warning("initialization (libcosim passes): the inputs still changed in the last of %d passes; %s",
                        it, self.loop_error(prev, c, check, start_time).message.split("; ", 1)[1])
        return it


#: the strategies by the name of the ``initialization`` setting
INITIALIZATIONS = {cls.name: cls for cls in (FixedPoint, LibcosimPasses)}


def initialization_for(name: str, max_iterations: int, tolerance: float) -> Initialization:
    """The strategy of the ``initialization`` setting ``name``."""
    return INITIALIZATIONS[name](max_iterations=max_iterations, tolerance=tolerance)


def set_parameters(slaves, parameters: dict) -> None:
    """Set each slave's checked parameter values (``parameters``: component name -> [(Variable,
    value)], :attr:`SystemCheck.parameters`; an FMI 3.0 array bound whole: its element 0 and a
    :class:`cosim.ssp.array_bindings.WholeArray` of the values of its consecutive elements), one call
    per variable kind, before initialization mode."""
    for s in slaves:
        by_kind: dict[str, tuple[list, list]] = {}
        for var, value in parameters.get(s.name, []):
            vrs, vals = by_kind.setdefault(var.kind, ([], []))
            if isinstance(value, WholeArray):
                vrs.extend(range(var.vr, var.vr + len(value)))
                vals.extend(value.values)
            else:
                vrs.append(var.vr)
                vals.append(value)
        for kind, (vrs, vals) in by_kind.items():
            s.set_values(kind, vrs, vals)


def warn_changed_on_exit(coupling, before) -> None:
    """Outputs that changed on leaving initialization mode (fmi2ExitInitializationMode, FMI 3.0
    fmi3ExitInitializationMode, as each component's FMI version names it): inputs computed from
    them during initialization are one step stale (libcosim behaves the same); say so."""
    names = {(kind, i): (comp, var) for (comp, var), (kind, i) in coupling.position.items()}
    exits = {s.name: function_name("fmi2ExitInitializationMode", getattr(s, "description", None))
             for s in coupling.slaves}
    changed = []
    for k in KINDS:
        for i in np.flatnonzero(before[k] != coupling.Y[k]):
            comp, var = names.get((k, int(i)), ("?", "?"))
            changed.append(f"{comp}.{var} ({before[k][i]:.6g} -> {coupling.Y[k][i]:.6g}, on "
                           f"{exits.get(comp, 'ExitInitializationMode')})")
    if changed:
        log.warning("outputs changed on leaving initialization mode: %s; the inputs fed from them were "
                    "computed in initialization mode and are used for the first step (an FMU should give "
                    "its outputs in initialization mode)", ", ".join(changed[:8]))


@contextmanager
def captured_warnings(limit: int = 100):
    """While inside, the warnings logged under the ``cosim`` logger (the master's, the FMUs' log
    (``cosim.fmu.NAME``: prefixed ``component 'NAME': ``), the workers') are also kept as text in
    the yielded list, at most ``limit`` of them."""
    kept: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if len(kept) < limit:
                comp = record.name[len("cosim.fmu."):] if record.name.startswith("cosim.fmu.") else None
                kept.append((f"component '{comp}': " if comp else "") + record.getMessage())

    handler, logger = Keep(logging.WARNING), logging.getLogger("cosim")
    logger.addHandler(handler)
    try:
        yield kept
    finally:
        logger.removeHandler(handler)
