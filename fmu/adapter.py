"""Turn a block (or a system of blocks) into an FMI 2.0 Co-Simulation slave with pythonfmu.

A component FMU is a thin subclass of :class:`ComponentSlave` that says how to
build its model and which outputs are step averages::

    class HydraulicUnit(ComponentSlave):
        description = "..."
        averaged_outputs = ("clutch_normal_force", "brake_normal_force")

        @staticmethod
        def build(parameters):
            return hydraulic_unit("HydraulicUnit", parameters)

What the adapter adds to pythonfmu (here, and in fmu/tolerance.py, fmu/unit_definitions.py):

* **Variables from the block's declarations**: every parameter becomes an FMI
  parameter named by its nominal-set key (one FMI parameter for all blocks of
  the system that use the key), with unit, min/max and description, fixed or
  tunable as declared; the system's inputs and outputs become FMI inputs and
  outputs with units and descriptions.
* **Outputs recomputed on read**: after inputs were set, the next read
  evaluates the block again, so direct-feedthrough outputs are true (an
  initialization fixed point and Gauss-Seidel see the right values); a sampled
  block due at the current instant samples the new inputs (its outputs depend
  on its inputs at its sample instants).
* **Integration** over each step by :class:`blocks.stepper.Stepper` (RODAS3 with
  located events) restarted from plain arrays, so the **whole state** (states,
  block memory, phase logic, references, stick/slip modes, step-size guess)
  is captured by ``fmi2GetFMUstate`` and serialized as JSON.
* **A complete modelDescription**: ``UnitDefinitions`` with SI base-unit
  exponents, a unit on every Real, min/max/nominal, descriptions,
  ``ModelStructure`` outputs with their exact ``dependencies`` from the declared
  direct feedthrough, ``InitialUnknowns``, ``DefaultExperiment`` (with the tolerance),
  ``canGetAndSetFMUstate``/``canSerializeFMUstate``.
* **A value cache in the C front end** (:class:`_FrontEndCache`): inputs set and
  up-to-date values read are served by the FMU's front end without entering Python;
  every entry point first takes the inputs stored there and afterwards writes its
  values back (``$FMU_VALUE_CACHE=0`` switches it off).
* **Errors as FMI statuses**: a parameter outside its range is refused at
  ``fmi2SetReal`` (fmi2Error, the message names it); a NaN or infinite input, a
  step that does not fit a sampled block's period, or a failed integration
  make ``fmi2DoStep`` return fmi2Error with a log message.
"""
from __future__ import annotations

import _ctypes
import ctypes
import functools
import math
import operator
import os
import struct
from pathlib import Path
from typing import Any, ClassVar, Iterable, Sequence
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from blocks import Block, BlockError, System, flatten, load_parameter_set, nominal_parameters, parse_unit
from blocks.stepper import Stepper

from fmu.tolerance import DEFAULT_RTOL, RANGE, check_rtol, experiment_rtol
from fmu.unit_definitions import insert_unit_definitions

GENERATION_NOTE = "Built from the wetclutch-cosim block library with pythonfmu"


class _ParameterGroup:
    """One FMI parameter: the (block, parameter name) pairs that share a nominal key."""

    def __init__(self, name: str):
        self.name = name
        self.targets: list[tuple[Block, str]] = []

    @property
    def specs(self):
        return [block.parameter_specs[p] for block, p in self.targets]

    def value(self) -> float:
        block, p = self.targets[0]
        return getattr(block, p)

    def check(self, value: float) -> float:
        for block, p in self.targets:
            value = block.parameter_specs[p].check(block.name, value)
        return value

    def apply(self, value: float) -> None:
        """Set the value on every block, or on none: a block that refuses it (its
        derived constants would be unphysical) rolls the others back."""
        done = []
        try:
            for block, p in self.targets:
                old = getattr(block, p)
                block.set_parameter(p, value)
                done.append((block, p, old))
        except BlockError:
            for block, p, old in reversed(done):
                block.set_parameter(p, old)
            raise


class _NoCache:
    """No front-end cache (pythonfmu's own library, a host that copied the library elsewhere,
    an older front end, ``$FMU_VALUE_CACHE=0``): every call reaches the model, as before."""

    @staticmethod
    def pull(signals: list) -> bool:
        return False

    @staticmethod
    def push(signals: list, outputs: list | None) -> None:
        pass


_NO_CACHE = _NoCache()


class _FrontEndCache:
    """The value cache of the FMU's C front end (``fmu/shim/fmi2_front.c``, section "the
    value cache"): memory the front end owns, one double per input and output, from which it
    serves fmi2SetReal of inputs and fmi2GetReal of up-to-date values without calling Python.

    The model's side: :meth:`pull` at the start of each entry point takes the inputs the
    front end stored since (they are newer than the model's); :meth:`push` at its end writes
    back the inputs and, when they are up to date, the outputs, which makes the cache valid
    again. Layout: ``struct Shared`` of the C source, four int32 (abi, pending, pushed,
    outputs_fresh), then the doubles, the inputs' first; the flags are read and written
    through a memoryview, the doubles with precompiled :class:`struct.Struct` s (one C call
    for all of them; no numpy, no ctypes call).
    """

    ABI = 1
    _PENDING, _PUSHED, _FRESH = 1, 2, 3   # int32 fields after abi
    _HEADER_BYTES = 16

    def __init__(self, address: int, inputs: list[tuple[int, int]], outputs: list[tuple[int, int]]):
        n = len(inputs) + len(outputs)
        if [i for i, _ in inputs + outputs] != list(range(n)):
            raise ValueError("the cache holds the inputs, then the outputs, in order")
        self._flags = memoryview((ctypes.c_int32 * 4).from_address(address)).cast("B").cast("i")
        self._values = memoryview((ctypes.c_double * n).from_address(address + self._HEADER_BYTES)).cast("B")
        self._input_slots = [slot for _, slot in inputs]
        self._input_values = _values_getter(self._input_slots)
        self._output_values = _values_getter([slot for _, slot in outputs])
        self._inputs_struct = struct.Struct(f"={len(inputs)}d")
        self._all_struct = struct.Struct(f"={n}d")

    @classmethod
    def attach(cls, slave: "ComponentSlave") -> "_FrontEndCache | _NoCache":
        """Attach to the front end constructing ``slave`` (inside its fmi2Instantiate or fmi2Reset),
        or the null cache when there is none.

        The front end is the host's loaded ``resources/../binaries/linux64/<model identifier>.so``,
        opened with RTLD_NOLOAD (a copy that is not loaded is never loaded a second time) and
        closed again at once: the host's dlclose must still unload it, as without the cache."""
        if not slave.resources or not hasattr(os, "RTLD_NOLOAD"):
            return _NO_CACHE
        path = Path(slave.resources).parent / "binaries" / "linux64" / f"{slave.modelName}.so"
        try:
            library = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:            # not loaded from there: pythonfmu's own library, or a copy elsewhere
            return _NO_CACHE
        try:
            return cls._call_attach(library, *cls._table(slave)) or _NO_CACHE
        except Exception:
            # the cache only saves time: it must never fail the instantiation. A front end that
            # attached a cache the model then does not use is never pushed to, so it stays
            # invalid and passes every call on.
            return _NO_CACHE
        finally:
            _ctypes.dlclose(library._handle)

    @classmethod
    def _call_attach(cls, library, inputs, outputs, deps) -> "_FrontEndCache | None":
        try:
            attach = library.fmuFrontEndCacheAttach
        except AttributeError:     # a front end from before the cache
            return None
        attach.restype = ctypes.c_void_p
        attach.argtypes = [ctypes.c_int32, ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint32),
                           ctypes.POINTER(ctypes.c_int32), ctypes.c_size_t, ctypes.POINTER(ctypes.c_int32)]
        order = inputs + outputs
        vrs = (ctypes.c_uint32 * len(order))(*(vr for vr, _ in order))
        is_input = (ctypes.c_int32 * len(order))(*([1] * len(inputs) + [0] * len(outputs)))
        flat_deps = (ctypes.c_int32 * (2 * len(deps)))(*(i for pair in deps for i in pair))
        address = attach(cls.ABI, len(order), vrs, is_input, len(deps), flat_deps)
        if not address:   # not made by this front end, switched off or refused: fmuFrontEndCacheInfo says why
            return None
        return cls(address, [(i, slot) for i, (_, slot) in enumerate(inputs)],
                   [(len(inputs) + j, slot) for j, (_, slot) in enumerate(outputs)])

    @staticmethod
    def _table(slave: "ComponentSlave"):
        """([(vr, signal slot)] of the inputs, the same of the outputs, [(output index, input
        index)] into inputs + outputs): the ModelStructure dependencies, from output_dependencies."""
        inputs = [(vr, k[1]) for vr, k in slave._kinds.items() if k[0] == "input"]
        outputs = [(vr, k[1]) for vr, k in slave._kinds.items() if k[0] == "output"]
        index = {slave.vars[vr].name: i for i, (vr, _) in enumerate(inputs)}
        deps = [(len(inputs) + j, index[name]) for j, (vr, _) in enumerate(outputs)
                for name in sorted(slave.output_dependencies(slave.vars[vr].name))]
        return inputs, outputs, deps

    def pull(self, signals: list) -> bool:
        """Take the inputs the front end stored since the last call; True when there were any."""
        if not self._flags[self._PENDING]:
            return False
        for slot, value in zip(self._input_slots, self._inputs_struct.unpack_from(self._values)):
            signals[slot] = value
        self._flags[self._PENDING] = 0
        return True

    def push(self, signals: list, outputs: list | None) -> None:
        """Write back the inputs and, unless None (not up to date), the outputs' signal list."""
        if outputs is None:
            self._inputs_struct.pack_into(self._values, 0, *self._input_values(signals))
        else:
            self._all_struct.pack_into(self._values, 0, *self._input_values(signals), *self._output_values(outputs))
        flags = self._flags
        flags[self._FRESH] = outputs is not None
        flags[self._PUSHED] = 1


def _synced(method):
    """An entry point that pythonfmu calls: the model first takes the inputs the front end's
    value cache holds for it, and afterwards writes its values back (not when it raised: the
    cache then stays invalid and the next calls reach the model)."""

    @functools.wraps(method)
    def entry(self, *args, **kwargs):
        if self._cache.pull(self.flat.signals):
            self._dirty = True
        result = method(self, *args, **kwargs)
        fresh = not (self._dirty or self._needs_init)
        self._cache.push(self.flat.signals, self._outputs if fresh else None)
        return result

    return entry


class ComponentSlave(Fmi2Slave):
    """A block or system as an FMI 2.0 CS slave; subclasses define :meth:`build`."""

    author = "wetclutch-cosim"
    license = "MIT"
    version = "0.1.0"
    #: outputs reported as their mean over the step just taken
    averaged_outputs: ClassVar[tuple[str, ...]] = ()
    #: communication step of the DefaultExperiment [s]
    default_step: ClassVar[float] = 1e-4
    default_stop: ClassVar[float] = 1.5
    #: default relative tolerance of the internal integrator (fmu/tolerance.py: which one is used)
    default_rtol: ClassVar[float] = DEFAULT_RTOL

    #: the log category that announces the end of the simulation; the FMU's C front end
    #: then answers fmi2GetBooleanStatus(fmi2Terminated) with true
    TERMINATED_CATEGORY = "logTerminated"
    #: the C front end's value cache (replaced by the attached one in __init__)
    _cache: "_FrontEndCache | _NoCache" = _NO_CACHE
    log_categories = {**Fmi2Slave.log_categories,
                      TERMINATED_CATEGORY: "The model asks the master to end the simulation (fmi2Terminated)."}

    @staticmethod
    def build(parameters: dict[str, float]) -> Block | System:
        raise NotImplementedError

    @staticmethod
    def kernel(flat, averaged_slots: Sequence[int]):
        """A :class:`blocks.stepper.Kernel` (fused right-hand side, analytic Jacobian) for the
        flattened model, or None to integrate the flattened system itself (the default)."""
        return None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.model = self.build(self._parameter_set())
        self.flat = flatten(self.model, allow_external_inputs=True)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=self.default_stop, step_size=self.default_step,
                                                    tolerance=self.default_rtol if self.flat.n_states else None)
        self._t_start = 0.0
        self._mode = "instantiated"      # -> "initialization" -> "stepping"
        self._needs_init = True
        self._dirty = True
        self._outputs: list[float] = []
        self._kinds: dict[int, tuple] = {}
        #: batches of output value references read before -> their signal slots
        self._output_reads: dict[tuple, list[int]] = {}
        self._meta: dict[int, tuple] = {}
        self._rtol, self._rtol_bound = self.default_rtol, False   # bound: set by the host
        self._register_parameters()
        self._register_ports()
        # the values the finite checks of do_step look at (tuples, whatever their number)
        self._input_values = _values_getter(list(self.flat.external_inputs.values()))
        self._output_values = _values_getter(list(self._output_slots.values()))
        self.stepper = Stepper(self.flat, rtol=self._rtol, averaged=self._averaged_slots,
                               kernel=self.kernel(self.flat, self._averaged_slots))
        # last: from here the front end answers with these start values (no output known yet)
        self._cache = _FrontEndCache.attach(self)
        self._cache.push(self.flat.signals, None)

    def _parameter_set(self) -> dict[str, float]:
        """The nominal set packed in this FMU's resources (all FMUs of a process share one
        interpreter, so the imported ``blocks`` may come from another FMU's folder)."""
        packed = Path(self.resources or "") / "blocks" / "data" / "nominal.toml"
        return load_parameter_set(packed) if self.resources and packed.is_file() else nominal_parameters()

    # ------------------------------------------------------------ variables
    def _register(self, var: Real, kind: tuple, unit: str, rng: "_Range | None" = None) -> None:
        """Register ``var`` and remember what pythonfmu's Real cannot hold: kind, unit, range."""
        self.register_variable(var, nested=False)
        self._kinds[var.value_reference] = kind
        self._meta[var.value_reference] = (unit, rng)

    def _register_parameters(self) -> None:
        groups: dict[str, _ParameterGroup] = {}
        single_block = isinstance(self.model, Block)
        for leaf in self.flat.leaves:
            rel = leaf.path.split(".", 1)[1] if "." in leaf.path else ""
            for pname, spec in leaf.block.parameter_specs.items():
                name = spec.key or (pname if single_block else f"{rel}.{pname}")
                groups.setdefault(name, _ParameterGroup(name)).targets.append((leaf.block, pname))
        self._parameter_groups = groups
        for name, group in groups.items():
            specs = group.specs
            units = {s.unit.name for s in specs}
            if len(units) > 1:
                raise BlockError(f"{type(self).__name__}: parameter key '{name}' is declared with units "
                                 f"{', '.join(sorted(units))} by different blocks")
            tunable = all(s.tunable for s in specs)
            users = ", ".join(f"{b.name}.{p}" for b, p in group.targets)
            desc = (specs[0].description or name) + (f" (used by {users})" if len(group.targets) > 1 else "")
            var = Real(name, causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
                       description=desc, getter=group.value, setter=lambda v, g=group: self._set_parameter(g, v))
            self._register(var, ("parameter", group), specs[0].unit.name, _merged_range(specs))
        if self.flat.n_states:
            var = Real("solver_relative_tolerance", causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.fixed,
                       description="relative tolerance of the internal RODAS3 integrator [1]",
                       getter=lambda: self._rtol, setter=self._set_rtol)
            self._register(var, ("solver",), "1", _Range(*RANGE, None))

    def _register_ports(self) -> None:
        root = self.model
        for name, slot in self.flat.external_inputs.items():
            info = root.port_info(name, "input")
            spec = root.input_specs[name] if isinstance(root, Block) else _input_spec(root, name)
            var = Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                       description=info.description or name,
                       getter=lambda s=slot: self.flat.signals[s],
                       setter=lambda v, s=slot: self._set_input(s, v))
            self._register(var, ("input", slot), info.unit.name, _Range(spec.min, spec.max, spec.nominal))
        names = list(root.output_specs) if isinstance(root, Block) else list(root.exposed_outputs)
        unknown = [n for n in self.averaged_outputs if n not in names]
        if unknown:
            raise BlockError(f"{type(self).__name__}: averaged output(s) {', '.join(unknown)} are not outputs")
        self._output_slots: dict[str, int] = {}
        self._averaged_slots = []
        for name in names:
            path = f"{root.name}.{name}"
            slot = self.flat.signal_names.index(self.flat.aliases.get(path, path))
            self._output_slots[name] = slot
            spec = root.output_specs[name] if isinstance(root, Block) else _output_spec(root, name)
            averaged = name in self.averaged_outputs
            if averaged:
                self._averaged_slots.append(slot)
            extra = " Averaged over the communication step just taken." if averaged else ""
            var = Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                       initial=Fmi2Initial.calculated, description=(spec.description or name) + extra,
                       getter=lambda s=slot: self._output(s))
            self._register(var, ("output", slot), spec.unit.name, _Range(spec.min, spec.max, spec.nominal))

    # ------------------------------------------------------------ setters
    def _set_parameter(self, group: _ParameterGroup, value: float) -> None:
        if self._mode == "stepping" and not all(s.tunable for s in group.specs):
            raise BlockError(f"parameter '{group.name}' is fixed: it cannot change after initialization")
        group.apply(group.check(value))
        self._dirty = True
        if self._mode != "stepping":
            self._needs_init = True

    def _set_rtol(self, value: float) -> None:
        try:
            self._rtol = self.stepper.rtol = check_rtol(value)
        except ValueError as exc:
            raise BlockError(str(exc)) from None
        self._rtol_bound = True

    def _set_input(self, slot: int, value: float) -> None:
        self.flat.signals[slot] = float(value)
        self._dirty = True

    def _output(self, slot: int) -> float:
        self._refresh()
        return self._outputs[slot]

    def _refresh(self) -> None:
        if self._needs_init:
            self.stepper.initialize(self._t_start)
            self._needs_init = False
            self._dirty = True
        if self._dirty:
            self.stepper.sample(self.stepper.t)
            self._outputs = self.stepper.outputs()
            self._dirty = False

    # fast batch access: one refresh per call, no per-variable getter dispatch
    @_synced
    def get_real(self, vrs: Sequence[int]) -> list[float]:
        key = tuple(vrs)
        slots = self._output_reads.get(key)
        if slots is not None:          # outputs only, a request seen before (a master's batch)
            self._refresh()
            outputs = self._outputs
            return [outputs[s] for s in slots]
        if len(self._output_reads) < 64 and all(self._kinds.get(vr, ("",))[0] == "output" for vr in key):
            self._output_reads[key] = [self._kinds[vr][1] for vr in key]
        out = []
        refreshed = False
        for vr in vrs:
            kind = self._kinds[vr]
            if kind[0] == "output":
                if not refreshed:
                    self._refresh()
                    refreshed = True
                out.append(self._outputs[kind[1]])
            elif kind[0] == "input":
                out.append(self.flat.signals[kind[1]])
            else:
                out.append(float(self.vars[vr].getter()))
        return out

    @_synced
    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set inputs and parameters. A refused value (out of range, a fixed parameter
        after initialization, an output) is not applied and logged with status
        fmi2Error naming it; the call returns normally because pythonfmu turns a
        Python exception into fmi2Fatal and would withhold the message (the FMU's
        C front end reports the logged error as fmi2Error)."""
        signals = self.flat.signals
        for vr, value in zip(vrs, values):
            kind = self._kinds.get(vr)
            try:
                if kind is None:
                    raise BlockError(f"no Real variable with value reference {vr}")
                if kind[0] == "input":
                    signals[kind[1]] = float(value)
                elif kind[0] == "output":
                    raise BlockError(f"'{self.vars[vr].name}' is an output and cannot be set")
                else:
                    self.vars[vr].setter(value)
            except BlockError as exc:
                name = self.vars[vr].name if kind else f"value reference {vr}"
                self.log(f"{self.instance_name}: fmi2SetReal refused '{name}' = {value!r}: {exc}",
                         Fmi2Status.error)
        self._dirty = True

    # ------------------------------------------------------------ FMI life cycle
    @_synced
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._t_start = float(start_time)
        self._needs_init = True
        if tolerance is not None and self.flat.n_states and not self._rtol_bound:
            rtol, warning = experiment_rtol(tolerance)
            if warning:
                self.log(f"{self.instance_name}: {warning}", Fmi2Status.warning)
            self._rtol = self.stepper.rtol = self._rtol if rtol is None else rtol

    @_synced
    def enter_initialization_mode(self):
        self._mode = "initialization"
        self._needs_init = True

    @_synced
    def exit_initialization_mode(self):
        self._refresh()
        self._mode = "stepping"

    @_synced
    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self._needs_init:
                self._refresh()
            # no refresh of the outputs before the step otherwise: advance() samples the blocks
            # due at the start with the current inputs, and the outputs are computed after it
            if not math.isfinite(sum(self._input_values(self.flat.signals))):
                bad = [n for n, s in self.flat.external_inputs.items() if not math.isfinite(self.flat.signals[s])]
                if bad:
                    raise BlockError(f"input(s) {', '.join(bad)} not finite at t = {current_time:.9g} s")
            if abs(current_time - self.stepper.t) > 1e-9 * max(1.0, step_size):
                raise BlockError(f"doStep at t = {current_time:.12g} s, but the FMU is at "
                                 f"t = {self.stepper.t:.12g} s")
            if self.flat.finished(self.stepper.t):
                # fmi2Discard with fmi2Terminated: the run ends here (e.g. the shift is over)
                self.log(f"{self.instance_name}: the model has finished at t = {self.stepper.t:.9g} s",
                         Fmi2Status.ok, category=self.TERMINATED_CATEGORY)
                return False
            self.stepper.advance(step_size)
            self._dirty = True
            self._refresh()
            if not math.isfinite(sum(self._output_values(self._outputs))):
                bad = [n for n, s in self._output_slots.items() if not math.isfinite(self._outputs[s])]
                if bad:
                    raise BlockError(f"output(s) {', '.join(bad)} not finite after the step to "
                                     f"t = {self.stepper.t:.9g} s")
        except BlockError as exc:
            self.log(f"{self.instance_name}: {exc}", Fmi2Status.error)
            return False
        return True

    # ------------------------------------------------------------ state capture
    @_synced
    def _get_fmu_state(self) -> dict:
        return {"stepper": self.stepper.get_state(), "signals": list(self.flat.signals),
                "parameters": {name: g.value() for name, g in self._parameter_groups.items()},
                "rtol": self._rtol, "rtol_bound": self._rtol_bound, "mode": self._mode, "t_start": self._t_start,
                "needs_init": self._needs_init}

    @_synced
    def _set_fmu_state(self, state: dict) -> None:
        for name, value in state["parameters"].items():
            self._parameter_groups[name].apply(value)
        self._rtol = self.stepper.rtol = state["rtol"]
        self.flat.signals[:] = state["signals"]
        self.stepper.set_state(state["stepper"])
        self._mode, self._t_start, self._needs_init, self._rtol_bound = (state["mode"], state["t_start"],
                                                                        state["needs_init"], state["rtol_bound"])
        self._dirty = True

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        options = dict(model_options)
        options.setdefault("canGetAndSetFMUstate", "true")
        options.setdefault("canSerializeFMUstate", "true")
        root = super().to_xml(options)
        root.set("generationTool", f"{root.get('generationTool')} ({GENERATION_NOTE})")
        by_vr = {v.value_reference: v for v in self.vars.values()}
        units: dict[str, Any] = {}
        for sv in root.find("ModelVariables"):
            vr = int(sv.get("valueReference"))
            real = sv.find("Real")
            if real is None:
                continue
            sv.set("description", by_vr[vr].description or by_vr[vr].name)
            unit, rng = self._meta[vr]
            units[unit] = parse_unit(unit)
            real.set("unit", unit)
            if rng is not None:
                for attr, value in (("min", rng.min), ("max", rng.max), ("nominal", rng.nominal)):
                    if value is not None:
                        real.set(attr, repr(float(value)))  # round-trips exactly
        insert_unit_definitions(root, units)
        self._write_model_structure(root)
        return root

    def _write_model_structure(self, root: Element) -> None:
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        index = {v.value_reference: i + 1 for i, v in enumerate(self.vars.values())}
        input_index = {self.vars[vr].name: index[vr] for vr, k in self._kinds.items() if k[0] == "input"}
        params = sorted(index[vr] for vr, k in self._kinds.items() if k[0] in ("parameter", "solver"))
        outputs = SubElement(structure, "Outputs")
        initial = []
        for vr, kind in self._kinds.items():
            if kind[0] != "output":
                continue
            deps = sorted(input_index[n] for n in self.output_dependencies(self.vars[vr].name))
            SubElement(outputs, "Unknown", index=str(index[vr]), dependencies=" ".join(map(str, deps)))
            initial.append((index[vr], sorted(set(deps) | set(params))))
        unknowns = SubElement(structure, "InitialUnknowns")
        for idx, deps in initial:
            SubElement(unknowns, "Unknown", index=str(idx), dependencies=" ".join(map(str, deps)))

    def output_dependencies(self, output: str) -> set[str]:
        """Inputs the output depends on directly (none for a step average)."""
        if output in self.averaged_outputs:
            return set()
        return self.flat.external_dependencies(self._output_slots[output])


def _values_getter(slots: Sequence[int]):
    """``f(list) -> tuple`` of the items at ``slots`` (an empty tuple for none)."""
    if not slots:
        return lambda values: ()
    if len(slots) == 1:
        return lambda values, i=slots[0]: (values[i],)
    return operator.itemgetter(*slots)


class _Range:
    def __init__(self, min_, max_, nominal):
        self.min, self.max, self.nominal = min_, max_, nominal


def _merged_range(specs: Iterable) -> _Range:
    mins = [s.min for s in specs if s.min is not None]
    maxs = [s.max for s in specs if s.max is not None]
    noms = [s.nominal for s in specs if s.nominal is not None]
    return _Range(max(mins) if mins else None, min(maxs) if maxs else None, noms[0] if noms else None)


def _input_spec(system: System, name: str):
    child, port = system.exposed_inputs[name][0]
    node = system.children[child]
    return node.input_specs[port] if isinstance(node, Block) else _input_spec(node, port)


def _output_spec(system: System, name: str):
    child, port = system.exposed_outputs[name]
    node = system.children[child]
    return node.output_specs[port] if isinstance(node, Block) else _output_spec(node, port)
