"""Whole FMI 3.0 arrays in the checks before a run, handled per array, not per element.

An FMI 3.0 array may have a million elements (:mod:`cosim.fmi.fmi3_elements`). A binding of a
whole array (``u = "1 2 3"``, ``"1,2,3"``, or one value for every element) is checked once against
the array (its elements share type, causality, variability and unit), each distinct value text
parsed once; the check gives the values of all elements as one :class:`WholeArray`, which
:func:`cosim.algorithm.initialization.set_parameters` sets with one call. The inputs that nothing
feeds are found per array as well (:func:`unfed_inputs`): a binding, override or connection of the
whole array feeds every element, and only the elements named one by one are looked at.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

from ..fmi.fmi3_elements import element_name, element_position, iter_element_names

__all__ = ["WholeArray", "bindings", "parse_elements", "unfed_inputs"]


@dataclass(frozen=True)
class WholeArray:
    """The value of every element of an FMI 3.0 array bound whole, in row-major order; in
    :attr:`cosim.ssp.system_check.SystemCheck.parameters` beside the array's element 0 (its
    first element number: the others follow it)."""

    values: list

    def __len__(self) -> int:
        return len(self.values)


def bindings(d, comp: str, given: dict[str, Any], refuse: Callable[[str, str, str], None]
             ) -> Iterator[tuple[str, Any, list | None]]:
    """``(name, ParameterValue, parts)`` of each binding of component ``comp`` (description ``d``):
    ``parts`` None for a scalar or an element; for a whole FMI 3.0 array (``u = "1 2 3"`` or
    ``"1,2,3"``: one value per element, or one value for all), the value of each element (or the
    one for all), and ``name`` its element 0. A wrong number of values: ``refuse(message, comp, array name)``."""
    for name, pv in given.items():
        shape = d.arrays.get(name)
        if shape is None or name in d.variables:
            yield name, pv, None
            continue
        size = math.prod(shape)
        parts = (str(pv.value).replace(",", " ").split() if isinstance(pv.value, str) else
                 list(pv.value) if isinstance(pv.value, (list, tuple)) else [pv.value])
        if len(parts) not in (1, size):
            refuse(f"component '{comp}': parameter '{name}': {len(parts)} values for the {size} elements of the "
                   f"array {name}[{','.join(map(str, shape))}]", comp, name)
            continue
        yield next(iter_element_names(name, shape)), pv, parts


def parse_elements(parts: list, var, parse: Callable[[Any, Any], Any]) -> WholeArray:
    """The :class:`WholeArray` of ``parts`` (one value or text per element of the array whose
    element 0 is ``var``, or one for all), each distinct one parsed once by ``parse(value, var)``; its
    ValueError or TypeError is raised with ``.element``, the name of the first element at fault."""
    size = math.prod(var.shape)
    if len(parts) == 1:                           # one value for every element
        try:
            return WholeArray([parse(parts[0], var)] * size)
        except (TypeError, ValueError) as e:
            e.element = var.name
            raise
    parsed: dict = {}
    out = []
    for k, part in enumerate(parts):
        key = (type(part), part)
        try:
            value = parsed[key]
        except KeyError:
            try:
                value = parsed[key] = parse(part, var)
            except (TypeError, ValueError) as e:
                e.element = element_name(var.name.rpartition("[")[0], var.shape, k)
                raise
        except TypeError:                         # an unhashable value
            value = parse(part, var)
        out.append(value)
    return WholeArray(out)


def unfed_inputs(comp, d, fed: Iterable[str]) -> tuple[list, int]:
    """The inputs of component ``comp`` (description ``d``) that nothing in ``fed`` (variable
    names: connections, bindings, overrides) feeds: ``(the first 12 as Variables, how many in
    all)``; an FMI 3.0 array is fed whole by its name, element by element by theirs."""
    fed = set(fed)
    per_variable = getattr(d.variables, "variables", None)
    if per_variable is None:                       # FMI 2.0: a plain mapping
        left = [v for v in d.inputs if v.name not in fed]
        return left[:12], len(left)
    left, count = [], 0
    for v, size in per_variable():
        if v.causality != "input" or v.name in fed:
            continue
        if not v.shape:
            count += 1
            if len(left) < 12:
                left.append(v)
            continue
        shapes = {v.name: v.shape}
        done = {pos[1] for pos in (element_position(n, shapes) for n in fed) if pos is not None}
        count += size - len(done)
        k = 0
        while len(left) < 12 and k < size:
            if k not in done:
                left.append(d.variables[element_name(v.name, v.shape, k)])
            k += 1
    return left, count
