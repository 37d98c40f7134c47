"""The warning of a run that uses plain exchange where it is known to be inaccurate.

With plain exchange (``feedthrough = "none"``) each component is fed, at a communication point,
the outputs its sources published at the end of their last step. An output that depends directly
on an input (its ModelStructure ``dependencies``, as the FMU declares them) was computed with that
input's value of the step before; a sampled component (a step multiple m > 1 from its step size
hint) with such an output publishes a sample computed from the inputs of its previous sample
instant, one whole period (m base steps) late. The feedthrough refresh removes both. When the run
uses plain exchange and neither the caller nor the system file asked for it (the setting's origin
is the master's default), each such component is named, once: one warning for all the components
with the same delay (a chain of 50 gains gives one warning naming them, not 50).
"""
from __future__ import annotations

import logging

from ..run_settings import ORIGIN_DEFAULT

__all__ = ["plain_exchange_warnings"]

#: the components a warning names before "and N more"
SHOWN = 8


def _warning(found: list[tuple[str, list[str]]], m: int, h: float) -> str:
    """The one warning for the components ``found`` ([(name, direct dependencies)]) of step
    multiple ``m`` (base step ``h`` [s])."""
    if len(found) == 1:
        (comp, direct), = found
        shown = ", ".join(direct[:4]) + (f" and {len(direct) - 4} more" if len(direct) > 4 else "")
        who = f"component '{comp}' has outputs that depend directly on its connected inputs ({shown})"
    else:
        names = ", ".join(f"'{c}' ({d[0]}{', ...' if len(d) > 1 else ''})" for c, d in found[:SHOWN])
        more = f" and {len(found) - SHOWN} more" if len(found) > SHOWN else ""
        who = (f"{len(found)} components have outputs that depend directly on their connected inputs: "
               f"{names}{more}")
    if m > 1:
        late = (f"{'it is' if len(found) == 1 else 'they are'} sampled every {m} base steps ({m * h:g} s), so "
                f"{'its' if len(found) == 1 else 'their'} samples reach the others one period late")
    else:
        late = "they reach the others one base step late"
    return (f"plain exchange (the master's default feedthrough = none): {who}; {late}. Run with feedthrough "
            f"refresh (--feedthrough refresh, or wc:RunSettings feedthrough=\"refresh\" in the system), "
            f"or state feedthrough none to accept it")


def plain_exchange_warnings(ex) -> list[str]:
    """The warnings for the prepared parts of the :class:`cosim.execution.Execution` ``ex``
    (``settings``, ``check``, ``multiples``, ``h`` [s]); empty unless the run uses plain exchange by
    the master's default. Each is also logged (logger ``cosim``) as a warning."""
    settings = ex.settings
    if settings.values["feedthrough"] != "none" or settings.origins["feedthrough"] != ORIGIN_DEFAULT:
        return []
    links = ex.check.links
    fed = {}                                     # component -> its connected inputs
    for link in links:
        fed.setdefault(link.dst_component, set()).add(link.dst.name)
    by_delay: dict[int, list[tuple[str, list[str]]]] = {}     # step multiple -> [(component, dependencies)]
    for comp in dict.fromkeys(link.src_component for link in links):
        direct = sorted({f"{link.src.name} <- {u}" for link in links if link.src_component == comp
                         for u in (link.src.depends_on or ()) if u in fed.get(comp, ())})
        if direct:
            by_delay.setdefault(ex.multiples.get(comp, 1), []).append((comp, direct))
    out = []
    for m, found in sorted(by_delay.items()):       # one warning per delay, naming every component
        out.append(_warning(found, m, ex.h))
    for w in out:
        logging.getLogger("cosim").warning("%s", w)
    return out
