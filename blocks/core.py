"""Block framework core: parameters, ports, continuous states, sampled blocks, events.

A block is a Python class that declares its interface as class attributes::

    class Motor(Block):
        rated_power = Parameter("W", 40e3, min=0.0, description="constant power P_m")
        speed = Input("rad/s", description="motor speed, positive forward")
        torque = Output("N.m", depends_on=("speed",), description="motor torque")

        def outputs(self, t, x, u):
            (speed,) = u
            return (min(self.torque_max, self.rated_power / speed),)

Declaration order fixes the order of the sequences a block's methods receive
and return:

* ``x``: continuous states, in the order of the :class:`State` declarations;
* ``u``: inputs, in the order of the :class:`Input` declarations;
* ``outputs(t, x, u)`` returns the outputs in the order of the :class:`Output`
  declarations; an output may use the inputs named in its ``depends_on``
  (direct feedthrough) and nothing else of ``u``;
* ``derivatives(t, x, u)`` returns dx/dt in state order.

A state and an output may share a name (a chamber's ``pressure``): declare
the states on a small base class and the outputs on the block class, since one
class attribute can hold only one declaration; the groups are collected
separately over the class hierarchy.

Discrete memory (hybrid modes, sampled-block state, phase logic) lives in the
dict ``self.memory``, created by :meth:`Block.initial_memory`. It holds only
plain values (numbers, strings, None, and tuples or lists of them) so that the whole block state is the
pair (continuous state array, memory dict) and can be copied, saved and
restored by a host (an FMU's get/set state).

State events: :meth:`Block.event_indicators` returns one float per declared
event name; an event occurs when an indicator crosses from > 0 to <= 0. The
solver locates the crossing and calls :meth:`Block.on_event`, which may change
``self.memory`` and return corrected states. A block keeps its indicators
positive while nothing is to happen, so that one direction suffices.

Sampled blocks (:class:`SampledBlock`) act only at t_k = k * period: the host
calls :meth:`SampledBlock.sample` with the inputs at t_k, and the outputs hold
(zero-order hold) until the next sample; they have no direct feedthrough.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Iterable, Mapping, Sequence

from .errors import BlockError, ParameterError
from .parameters import catalog_entry
from .units import Unit, UnitError, parse_unit


class _Variable:
    """Common part of parameters, ports and states: a name, a unit, a description."""

    kind = "variable"

    def __init__(self, unit: str, *, description: str = "", min: float | None = None,
                 max: float | None = None, nominal: float | None = None):
        try:
            self.unit: Unit = parse_unit(unit)
        except UnitError as exc:
            raise BlockError(f"{self.kind} declared with a bad unit: {exc}") from None
        self.description = description
        self.min = min
        self.max = max
        self.nominal = nominal
        self.name = ""  # set by Block.__init_subclass__

    def __set_name__(self, owner, name):
        self.name = name

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, unit={self.unit.name!r})"


class Parameter(_Variable):
    """A block parameter with SI unit, default, range and description.

    With ``key`` the parameter is the catalog entry of that name
    (``blocks/data/nominal.toml``, :mod:`blocks.parameters`): unit, range and description come
    from the catalog, and the value from the parameter mapping a block is built with; give no
    ``unit``, ``default`` or ``description`` then. ``min``/``max`` with a key narrow the
    catalog's range for this block, inside it and only with a ``reason`` (stated in the code);
    widening it is a :class:`BlockError` at the declaration.

    Without ``key``: a block's own option, with ``unit``, ``default`` and optional range.
    ``tunable`` says the value may change during a run (exported as a tunable FMI parameter);
    the others are fixed once the run starts.
    """

    kind = "parameter"

    def __init__(self, unit: str | None = None, default: float | None = None, *, key: str | None = None,
                 min: float | None = None, max: float | None = None, reason: str = "",
                 description: str = "", tunable: bool = False, nominal: float | None = None):
        if key is None:
            if unit is None:
                raise BlockError("parameter declared without a unit (and without a catalog key)")
            if reason:
                raise BlockError("parameter without a catalog key declared with a range reason: "
                                 "a reason explains a narrowed catalog range")
            super().__init__(unit, description=description, min=min, max=max, nominal=nominal)
        else:
            entry = catalog_entry(key)
            given = [n for n, v in (("unit", unit), ("default", default), ("description", description))
                     if v not in (None, "")]
            if given:
                raise BlockError(f"parameter with catalog key '{key}' declared with {', '.join(given)}: "
                                 f"these come from the catalog")
            lo, hi = _narrowed(entry, min, max, reason)
            symbol = f", {entry.symbol}" if entry.symbol != "-" else ""
            super().__init__(entry.unit, description=f"{entry.description} [{entry.unit}]{symbol}",
                             min=lo, max=hi, nominal=nominal)
        self.default = default
        self.key = key
        self.reason = reason
        self.tunable = tunable

    def __get__(self, instance, owner):
        if instance is None:
            return self
        return instance._parameter_values[self.name]

    def __set__(self, instance, value):
        instance.set_parameter(self.name, value)

    def check(self, block_name: str, value: Any) -> float:
        """Return ``value`` as float, or raise :class:`ParameterError` naming block and parameter."""
        where = f"block '{block_name}': parameter '{self.name}'"
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{where} = {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParameterError(f"{where} = {v} is not finite")
        unit = self.unit.name
        if self.min is not None and v < self.min:
            raise ParameterError(f"{where} = {v:g} {unit} is below its minimum {self.min:g} {unit}")
        if self.max is not None and v > self.max:
            raise ParameterError(f"{where} = {v:g} {unit} is above its maximum {self.max:g} {unit}")
        return v


def _narrowed(entry, lo: float | None, hi: float | None, reason: str) -> tuple[float, float]:
    """The range of a parameter with catalog ``entry``: the catalog's, or narrowed by ``lo``/``hi``
    (inside the catalog's range, with a ``reason``); else a :class:`BlockError` naming the key."""
    where = f"parameter with catalog key '{entry.key}'"
    if (lo is not None or hi is not None) and not reason.strip():
        raise BlockError(f"{where}: a narrowed range needs a reason")
    if lo is not None and not entry.min <= lo <= entry.max:
        raise BlockError(f"{where}: min {lo:g} {entry.unit} lies outside the catalog's range "
                         f"[{entry.min:g}, {entry.max:g}]: a block may narrow a range, never widen it")
    if hi is not None and not entry.min <= hi <= entry.max:
        raise BlockError(f"{where}: max {hi:g} {entry.unit} lies outside the catalog's range "
                         f"[{entry.min:g}, {entry.max:g}]: a block may narrow a range, never widen it")
    lo = entry.min if lo is None else lo
    hi = entry.max if hi is None else hi
    if lo > hi:
        raise BlockError(f"{where}: min {lo:g} is above max {hi:g}")
    return lo, hi


class Input(_Variable):
    """An input port. ``default`` is used when the input is left unconnected;
    an unconnected input without a default is an error when a system is built."""

    kind = "input"

    def __init__(self, unit: str, *, default: float | None = None, description: str = "",
                 min: float | None = None, max: float | None = None, nominal: float | None = None):
        super().__init__(unit, description=description, min=min, max=max, nominal=nominal)
        self.default = default


class Output(_Variable):
    """An output port; ``depends_on`` lists the inputs it depends on directly
    (direct feedthrough). An output that depends on states only has none."""

    kind = "output"

    def __init__(self, unit: str, *, depends_on: Iterable[str] = (), description: str = "",
                 min: float | None = None, max: float | None = None, nominal: float | None = None):
        super().__init__(unit, description=description, min=min, max=max, nominal=nominal)
        self.depends_on = tuple(depends_on)


class State(_Variable):
    """A continuous state. ``abs_tol`` is the absolute tolerance a solver should
    use for it (in its unit); ``start`` is a default initial value that
    :meth:`Block.initial_state` may replace by a computed one."""

    kind = "state"

    def __init__(self, unit: str, *, start: float = 0.0, abs_tol: float | None = None,
                 description: str = "", nominal: float | None = None):
        super().__init__(unit, description=description, nominal=nominal)
        self.start = start
        self.abs_tol = abs_tol


class Block:
    """Base class of all blocks; see the module docstring for the contract."""

    parameter_specs: dict[str, Parameter] = {}
    input_specs: dict[str, Input] = {}
    output_specs: dict[str, Output] = {}
    state_specs: dict[str, State] = {}
    #: names of the state events, in the order of :meth:`event_indicators`
    events: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        groups = {Parameter: {}, Input: {}, Output: {}, State: {}}
        for klass in reversed(cls.__mro__):
            for name, value in vars(klass).items():
                for kind, group in groups.items():
                    if isinstance(value, kind):
                        group.pop(name, None)
                        group[name] = value
        cls.parameter_specs = groups[Parameter]
        cls.input_specs = groups[Input]
        cls.output_specs = groups[Output]
        cls.state_specs = groups[State]
        for out in cls.output_specs.values():
            unknown = [n for n in out.depends_on if n not in cls.input_specs]
            if unknown:
                raise BlockError(f"block class {cls.__name__}: output '{out.name}' depends on "
                                 f"unknown input(s) {', '.join(unknown)}")

    def __init__(self, name: str, parameters: Mapping[str, Any] | None = None, **overrides: Any):
        """Create a block named ``name``.

        Parameter values come, by priority: ``overrides`` (keyword arguments by
        parameter name), then ``parameters`` (a mapping by nominal-set key, e.g.
        the loaded nominal set, or else by parameter name), then the declared default.
        """
        if not name or not str(name).replace("_", "a").replace("-", "a").isalnum():
            raise BlockError(f"block name {name!r} must be a non-empty identifier")
        self.name = str(name)
        self._parameter_values: dict[str, float] = {}
        source = dict(parameters or {})
        unknown = [k for k in overrides if k not in self.parameter_specs]
        if unknown:
            raise ParameterError(f"block '{self.name}' ({type(self).__name__}) has no parameter "
                                 f"{', '.join(repr(k) for k in unknown)}; it has: {', '.join(self.parameter_specs)}")
        for pname, spec in self.parameter_specs.items():
            if pname in overrides:
                value = overrides[pname]
            elif spec.key is not None and spec.key in source:
                value = source[spec.key]
            elif pname in source:
                value = source[pname]
            elif spec.default is not None:
                value = spec.default
            else:
                raise ParameterError(f"block '{self.name}': parameter '{pname}' has no value "
                                     f"(nominal key {spec.key!r} not given and no default)")
            self._parameter_values[pname] = spec.check(self.name, value)
        self.setup()
        self.memory: dict[str, Any] = self.initial_memory()

    # ----------------------------------------------------------------- parameters
    def set_parameter(self, name: str, value: Any) -> None:
        """Set one parameter (range-checked) and recompute derived constants."""
        spec = self.parameter_specs.get(name)
        if spec is None:
            raise ParameterError(f"block '{self.name}' ({type(self).__name__}) has no parameter "
                                 f"'{name}'; it has: {', '.join(self.parameter_specs)}")
        old = self._parameter_values[name]
        self._parameter_values[name] = spec.check(self.name, value)
        try:
            self.setup()
        except BlockError:
            self._parameter_values[name] = old
            self.setup()
            raise

    def parameter_values(self) -> dict[str, float]:
        return dict(self._parameter_values)

    def setup(self) -> None:
        """Compute derived constants from the parameters (called after every change)."""

    # ------------------------------------------------------------------ behaviour
    def initial_state(self) -> list[float]:
        """Initial continuous state; default: the declared ``start`` values."""
        return [s.start for s in self.state_specs.values()]

    def initial_memory(self) -> dict[str, Any]:
        """Initial discrete memory (modes, sampled state); default: empty."""
        return {}

    def outputs(self, t: float, x: Sequence[float], u: Sequence[float]) -> Sequence[float]:
        """Outputs in declaration order."""
        return ()

    def derivatives(self, t: float, x: Sequence[float], u: Sequence[float]) -> Sequence[float]:
        """dx/dt in state order."""
        return ()

    def event_indicators(self, t: float, x: Sequence[float], u: Sequence[float]) -> Sequence[float]:
        """One value per name in :attr:`events`; an event is a crossing from > 0 to <= 0."""
        return ()

    def on_event(self, t: float, x: Sequence[float], u: Sequence[float], event: str) -> Sequence[float] | None:
        """Handle event ``event`` at time ``t``; may update ``self.memory``.
        Return the corrected continuous state, or None to keep ``x``."""
        return None

    def time_events(self) -> Sequence[float]:
        """Times [s] at which the block switches by itself (a step): a solver ends
        an integration interval there and calls :meth:`on_time_event`."""
        return ()

    def on_time_event(self, t: float) -> None:
        """Switch at the time event ``t``: update ``self.memory`` (outputs must
        read the switched value from memory, not compare ``t`` themselves, so the
        interval before the switch never sees it)."""

    def finished(self, t: float) -> bool:
        """True when the block asks the run to end (checked by hosts between steps)."""
        return False

    # ------------------------------------------------------------- state capture
    def get_memory(self) -> dict[str, Any]:
        """A deep copy of the discrete memory (for save/restore by a host)."""
        return copy_memory(self.memory)

    def set_memory(self, memory: Mapping[str, Any]) -> None:
        self.memory = copy_memory(dict(memory))

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"


_ATOMS = frozenset((float, int, bool, str, type(None)))


def copy_memory(value: Any) -> Any:
    """A deep copy of a block's memory: dicts, lists and tuples copied, numbers, strings and
    None shared (immutable), anything else by :func:`copy.deepcopy`. Memory holds plain
    values, so this is a deep copy at a fraction of deepcopy's cost (no memo): a sampled
    block's memory is saved and restored at every re-sampling of an instant."""
    kind = type(value)
    if kind in _ATOMS:
        return value
    if kind is dict:
        return {k: copy_memory(v) for k, v in value.items()}
    if kind is list:
        return [copy_memory(v) for v in value]
    if kind is tuple:
        return tuple([copy_memory(v) for v in value])
    return copy.deepcopy(value)


class SampledBlock(Block):
    """A discrete-time block: :meth:`sample` runs at t_k = k * ``sample_period``
    and sets the held outputs; :meth:`outputs` returns them (zero-order hold).

    Subclasses declare a ``sample_period`` Parameter (seconds)."""

    sample_period = Parameter("s", 1e-3, min=1e-9, description="sample period of the block")

    def sample(self, t: float, u: Sequence[float]) -> None:
        """Read the inputs at sample instant ``t`` and update ``self.memory``,
        including the held outputs."""
        raise NotImplementedError

    def outputs(self, t, x, u):
        return self.memory["held_outputs"]

    def initial_memory(self):
        return {"held_outputs": tuple(0.0 for _ in self.output_specs)}

