"""The elements of FMI 3.0 array variables, named when they are used.

The master works on scalar :class:`~cosim.fmi.fmu_description.Variable` s, FMI 3.0 arrays element by
element in the structured names ``name[i]``, ``name[i,j]`` (indices from 1, row-major). An FMU
may declare arrays of a million elements (up to :data:`cosim.fmi.fmi3_description.MAX_ELEMENTS` in
all), so neither the elements nor their names are made in advance:

* :class:`ElementVariables`, an FMI 3.0 description's ``variables``: a read-only mapping from
  element name to Variable that keeps one template per FMI variable and makes an element's
  Variable when it is looked up (constant time: the name is parsed, :func:`element_position`) or
  iterated;
* :class:`ElementNames`, an output's ``depends_on``: the names of all elements of the inputs it
  depends on, with a constant-time ``in``.
"""
from __future__ import annotations

import bisect
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from itertools import product

from .description_types import Variable

__all__ = ["element_names", "iter_element_names", "element_name", "element_position", "ElementNames",
           "ElementVariables"]


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """The structured names of the elements of array ``name`` of ``shape``, row-major, indices from
    1 (``[name]`` for a scalar)."""
    return list(iter_element_names(name, shape))


def iter_element_names(name: str, shape: tuple[int, ...]) -> Iterator[str]:
    """:func:`element_names`, one at a time."""
    if not shape:
        yield name
        return
    for ix in product(*(range(1, n + 1) for n in shape)):
        yield f"{name}[{','.join(map(str, ix))}]"


def element_name(name: str, shape: tuple[int, ...], k: int) -> str:
    """The structured name of the element at flat row-major position ``k`` of array ``name`` of
    ``shape`` (``name`` itself for a scalar)."""
    return f"{name}[{','.join(str(x + 1) for x in _unravel(k, shape))}]" if shape else name


_ELEMENT = re.compile(r"(.+)\[([1-9][0-9]*(?:,[1-9][0-9]*)*)\]")


def element_position(name: str, shapes: dict[str, tuple[int, ...]]) -> tuple[str, int] | None:
    """``(array, flat row-major index)`` of the element ``name`` (``y[2,3]``) of one of the arrays
    ``shapes`` (array name -> shape), None if it names no element of them."""
    m = _ELEMENT.fullmatch(name)
    if m is None or m.group(1) not in shapes:
        return None
    shape = shapes[m.group(1)]
    ix = [int(i) for i in m.group(2).split(",")]
    if len(ix) != len(shape) or any(i > n for i, n in zip(ix, shape)):
        return None
    k = 0
    for i, n in zip(ix, shape):
        k = k * n + (i - 1)
    return m.group(1), k


class ElementNames(Sequence):
    """The element names of variables ``(name, shape)``, in order, made when they are read: an
    output's ``depends_on`` names every element of each array input it depends on, which for
    arrays of a million elements must not be a tuple per output element. ``in`` takes constant
    time; equal to a tuple of the same names."""

    def __init__(self, variables: Iterable[tuple[str, tuple[int, ...]]] = ()):
        self.variables = tuple((n, tuple(shape)) for n, shape in variables)
        self._shapes = {n: shape for n, shape in self.variables if shape}
        self._scalars = {n for n, shape in self.variables if not shape}
        self._len = sum(math.prod(shape) for _, shape in self.variables)

    def __len__(self) -> int:
        return self._len

    def __iter__(self) -> Iterator[str]:
        for n, shape in self.variables:
            yield from iter_element_names(n, shape)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return list(self)[i]
        i = range(self._len)[i]
        for n, shape in self.variables:
            size = math.prod(shape)
            if i < size:
                return element_name(n, shape, i)
            i -= size
        raise IndexError(i)

    def __contains__(self, name) -> bool:
        return name in self._scalars or (isinstance(name, str) and element_position(name, self._shapes) is not None)

    def __eq__(self, other) -> bool:
        if isinstance(other, (ElementNames, tuple, list)):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other))
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.variables)

    def __repr__(self) -> str:
        return f"ElementNames({', '.join(f'{n}{list(s) if s else chr(32)}'.strip() for n, s in self.variables)})"

    def summary(self) -> str:
        """The names as ``u[1] ... u[3]`` per array (for messages and ``cosim info``)."""
        return ", ".join(n if not s else f"{n}[{','.join('1' for _ in s)}] ... {n}[{','.join(map(str, s))}]"
                         for n, s in self.variables)


def _unravel(i: int, shape: tuple[int, ...]) -> list[int]:
    out = []
    for n in reversed(shape):
        i, r = divmod(i, n)
        out.append(r)
    return out[::-1]


class ElementVariables(Mapping):
    """The Variables of an FMI 3.0 description by element name (module docstring), in the order of
    the modelDescription. :meth:`add` appends an FMI variable (a scalar or an array); an element's
    ``vr`` is its number in the description (elements of one array are consecutive), ``index`` its
    flat position in the array. ``in`` and lookups take constant time; iterating makes every
    element (what a caller that reads all of them would do anyway), holding none of them."""

    def __init__(self) -> None:
        self._entries: list[tuple[Variable, int, int, list]] = []     # (template, first number, size, starts)
        self._by_name: dict[str, int] = {}                               # FMI variable name -> entry
        self._shapes: dict[str, tuple[int, ...]] = {}                    # array name -> shape
        self._firsts: list[int] = []
        self._len = 0

    def add(self, name: str, shape: tuple[int, ...], starts: list, **fields) -> None:
        """Append the FMI variable ``name`` of ``shape`` (``()``: a scalar) with one start value (or
        None) per element in ``starts``; ``fields``: the other :class:`Variable` fields."""
        size = math.prod(shape)
        template = Variable(name=name, vr=self._len, start=starts[0] if starts else None, index=0, shape=shape,
                            **fields)
        self._by_name[name] = len(self._entries)
        if shape:
            self._shapes[name] = shape
        self._entries.append((template, self._len, size, starts))
        self._firsts.append(self._len)
        self._len += size

    def _element(self, entry: int, k: int, name: str | None = None) -> Variable:
        template, first, _, starts = self._entries[entry]
        if not template.shape:
            return template
        if name is None:
            name = element_name(template.name, template.shape, k)
        t = template          # positional, in the field order of Variable (dataclasses.replace is 10 times slower)
        return Variable(name, first + k, t.type, t.causality, t.variability, t.initial, starts[k] if starts else None,
                        t.unit, t.description, t.depends_on, t.fmi_vr, k, t.shape, t.relative_quantity,
                        t.display_unit)

    def __getitem__(self, name: str) -> Variable:
        e = self._by_name.get(name)
        if e is not None and not self._entries[e][0].shape:
            return self._entries[e][0]
        pos = element_position(name, self._shapes) if isinstance(name, str) else None
        if pos is None:
            raise KeyError(name)
        return self._element(self._by_name[pos[0]], pos[1], name)

    def __contains__(self, name) -> bool:
        e = self._by_name.get(name)
        if e is not None:
            return not self._entries[e][0].shape
        return isinstance(name, str) and element_position(name, self._shapes) is not None

    def __iter__(self) -> Iterator[str]:
        for template, _, _, _ in self._entries:
            yield from iter_element_names(template.name, template.shape)

    def __len__(self) -> int:
        return self._len

    def values(self):
        return _Values(self)

    def items(self):
        return _Items(self)

    def elements(self) -> Iterator[Variable]:
        """Every element's Variable, in order."""
        for e, (template, _, size, _) in enumerate(self._entries):
            if not template.shape:
                yield template
                continue
            for k, name in enumerate(iter_element_names(template.name, template.shape)):
                yield self._element(e, k, name)

    def by_number(self, vr: int) -> Variable:
        """The Variable of element number ``vr`` (IndexError if there is none)."""
        e, k = self._locate(vr)
        return self._element(e, k)

    def locate(self, vr: int) -> tuple[Variable, int]:
        """``(template, flat index)`` of element number ``vr``, without making its Variable."""
        e, k = self._locate(vr)
        return self._entries[e][0], k

    def _locate(self, vr: int) -> tuple[int, int]:
        if not 0 <= vr < self._len:
            raise IndexError(vr)
        e = bisect.bisect_right(self._firsts, vr) - 1
        return e, vr - self._firsts[e]

    def variables(self) -> Iterator[tuple[Variable, int]]:
        """``(template, size)`` of each FMI variable: the template is element 0 under the array's
        name (a scalar's Variable itself)."""
        for template, _, size, _ in self._entries:
            yield template, size

    def starts(self, name: str) -> list:
        """The start value (a string or None) of each element of the FMI variable ``name``."""
        return self._entries[self._by_name[name]][3]

    def browse_names(self) -> list[str]:
        """The names to suggest from (``close_matches``): the scalars and, per array, its name and
        its first and last element."""
        out = []
        for template, _, _, _ in self._entries:
            out.append(template.name)
            if template.shape:
                out += [f"{template.name}[{','.join('1' for _ in template.shape)}]",
                        f"{template.name}[{','.join(map(str, template.shape))}]"]
        return out

    def __eq__(self, other) -> bool:
        if not isinstance(other, Mapping):
            return NotImplemented
        return len(self) == len(other) and all(other.get(k) == v for k, v in self.items())

    __hash__ = None

    def __repr__(self) -> str:
        return f"ElementVariables({len(self._entries)} variables, {self._len} elements)"


class _Values:
    """``ElementVariables.values()``: iterates the elements in order without looking them up by name."""

    def __init__(self, owner: ElementVariables):
        self._owner = owner

    def __iter__(self) -> Iterator[Variable]:
        return self._owner.elements()

    def __len__(self) -> int:
        return len(self._owner)

    def __contains__(self, v) -> bool:
        return isinstance(v, Variable) and self._owner.get(v.name) == v


class _Items(_Values):
    def __iter__(self):
        return ((v.name, v) for v in self._owner.elements())

    def __contains__(self, item) -> bool:
        return isinstance(item, tuple) and len(item) == 2 and self._owner.get(item[0]) == item[1]
