"""The warning of a run that uses plain exchange where it is known to be inaccurate.

With plain exchange (``feedthrough = "none"``) each component is fed, at a communication point,
the outputs its sources published at the end of their last step. An output that depends directly
on an input (its ModelStructure ``dependencies``, as the FMU declares them) was computed with that
input's value of the step before; a sampled component (a step multiple m > 1 from its step size
hint) with such an output publishes a sample computed from the inputs of its previous sample
instant, one whole period (m base steps) late. The feedthrough refresh removes both. When the run
uses plain exchange and neither the caller nor the system file asked for it (the setting's origin
is the master's default), each such component is named, once.
"""
from __future__ import annotations

import logging

from .run_settings import ORIGIN_DEFAULT

__all__ = ["plain_exchange_warnings"]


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
    out = []
    for comp in dict.fromkeys(link.src_component for link in links):
        direct = sorted({f"{link.src.name} <- {u}" for link in links if link.src_component == comp
                         for u in (link.src.depends_on or ()) if u in fed.get(comp, ())})
        if not direct:
            continue
        m = ex.multiples.get(comp, 1)
        shown = ", ".join(direct[:4]) + (f" and {len(direct) - 4} more" if len(direct) > 4 else "")
        late = (f"it is sampled every {m} base steps ({m * ex.h:g} s), so its samples reach the others one "
                f"period late" if m > 1 else "they reach the others one base step late")
        out.append(f"plain exchange (the master's default feedthrough = none): component '{comp}' has outputs "
                   f"that depend directly on its connected inputs ({shown}); {late}. Run with feedthrough "
                   f"refresh (--feedthrough refresh, or wc:RunSettings feedthrough=\"refresh\" in the system), "
                   f"or state feedthrough none to accept it")
    for w in out:
        logging.getLogger("cosim").warning("%s", w)
    return out
