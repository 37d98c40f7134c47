"""Turn a block (or a system of blocks) into an FMI 2.0 Co-Simulation slave with pythonfmu:
the runtime slave, :class:`ComponentSlave`.

A component FMU is a thin subclass that says how to build its model and which outputs are
step averages::

    class HydraulicUnit(ComponentSlave):
        description = "..."
        averaged_outputs = ("clutch_normal_force", "brake_normal_force")

        @staticmethod
        def build(parameters):
            return hydraulic_unit("HydraulicUnit", parameters)

What the slave adds to pythonfmu (with the modules it uses):

* **Variables from the block's declarations** (:mod:`fmu.variables`): every parameter becomes
  an FMI parameter named by its nominal-set key (one FMI parameter for all blocks of the system
  that use the key), with unit, min/max and description, fixed or tunable as declared; the
  system's inputs and outputs become FMI inputs and outputs with units and descriptions.
* **Outputs recomputed on read**: after inputs were set, the next read evaluates the block
  again, so direct-feedthrough outputs are true (an initialization fixed point and
  Gauss-Seidel see the right values); a sampled block due at the current instant samples the
  new inputs (its outputs depend on its inputs at its sample instants).
* **Held outputs of a sampled block** (docs/import-guide.md, "Sampled components"): its outputs
  change only at its sample instants t_k = k T_s. The FMU's time is its communication point:
  inputs set at t_k are the inputs of the sample at t_k (set again there, t_k is sampled again
  from the memory before it, so the last inputs set before the doStep from t_k count: no
  computation delay, the dependencies the modelDescription declares); inputs set while the FMU
  is between two instants (a master stepping it at a shorter step) are held for the next
  doStep and never change the held outputs.
* **Integration** over each step by :class:`blocks.stepper.Stepper` (RODAS3 with located
  events) restarted from plain arrays, so the **whole state** (states, block memory, phase
  logic, references, stick/slip modes, step-size guess) is captured by ``fmi2GetFMUstate``
  and serialized as JSON, with the parameter values it was taken under (``fmi2SetFMUstate``
  applies those that differ from the current ones: none for a master's save and restore around
  a rejected step); the integrator's relative tolerance as :mod:`fmu.tolerance` says.
* **A complete modelDescription** (:mod:`fmu.model_description`), with
  ``DefaultExperiment`` (and the tolerance) and ``canGetAndSetFMUstate``/``canSerializeFMUstate``.
* **The value cache of the C front end** (:mod:`fmu.value_cache`): every entry point first
  takes the inputs stored there and afterwards writes its values back.
* **Errors as FMI statuses**: a parameter outside its range is refused at ``fmi2SetReal``
  (fmi2Error, the message names it); a NaN or infinite input, a step that does not fit a
  sampled block's period, or a failed integration make ``fmi2DoStep`` return fmi2Error with
  a log message.

Times are in s, values in the units of their variables.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from blocks import Block, BlockError, System, flatten, load_parameter_set, nominal_parameters
from blocks.stepper import Stepper

from fmu import model_description, own_code, sampling
from fmu.tolerance import DEFAULT_RTOL, RANGE, check_rtol, experiment_rtol
from fmu.valid_range import RangeWatch
from fmu.value_cache import FMI2_PLATFORM_DIR, FrontEndCache, values_getter
from fmu.variables import (ParameterGroup, Range, Variable, VariableTable, input_spec, merged_range, output_spec,
                           parameter_groups)

#: batches of output value references whose signal slots a slave remembers (a master's few batches)
OUTPUT_BATCHES = 64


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
    #: stop time of the DefaultExperiment [s]
    default_stop: ClassVar[float] = 1.5
    #: default relative tolerance of the internal integrator [1] (fmu/tolerance.py: which one is used)
    default_rtol: ClassVar[float] = DEFAULT_RTOL

    #: the log category that announces the end of the simulation; the FMU's C front end
    #: then answers fmi2GetBooleanStatus(fmi2Terminated) with true
    TERMINATED_CATEGORY = "logTerminated"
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

    def __init__(self, platform_dir: str = FMI2_PLATFORM_DIR, **kwargs):
        """pythonfmu's arguments; ``platform_dir``: the folder of the FMU's binaries, relative to
        its root, that holds the C front end whose value cache the slave attaches to (an FMI 3.0
        FMU's slave, :class:`fmu.fmi3.slave.ComponentFmi3`, gives its own). An FMU whose packages the
        process has imported from elsewhere, with other files, is refused (:mod:`fmu.own_code`)."""
        own_code.verify(kwargs.get("resources"), type(self), kwargs.get("instance_name", ""))
        super().__init__(**kwargs)
        self.model = self.build(self._parameter_set())
        self.flat = flatten(self.model, allow_external_inputs=True)
        # a sampled component steps at its period (fmu/sampling.py: what hosts need to choose a step)
        self.default_experiment = sampling.default_experiment(self.flat, self.default_step, self.default_stop,
                                                              self.default_rtol)
        self._t_start = 0.0
        self._mode = "instantiated"      # -> "initialization" -> "stepping"
        self._needs_init = True
        self._dirty = True
        self._outputs: list[float] = []
        #: every Real: kind, slot or parameter group, unit, range (fmu/variables.py)
        self.variables = VariableTable()
        #: batches of output value references read before -> their signal slots
        self._output_reads: dict[tuple, list[int]] = {}
        #: {FMI parameter name: value} as currently applied, shared by the FMU states taken under
        #: these values and never mutated (None: changed since, rebuilt when a state is taken)
        self._parameters: dict[str, float] | None = None
        self._rtol, self._rtol_bound = self.default_rtol, False   # bound: set by the host
        self._register_parameters()
        self._register_ports()
        # the values the finite checks of do_step look at (tuples, whatever their number)
        self._input_values = values_getter(list(self.flat.external_inputs.values()))
        self._output_values = values_getter(list(self._output_slots.values()))
        self._range_watch = RangeWatch({name: (slot, *self._output_range(name), self._output_unit(name))
                                        for name, slot in self._output_slots.items()})
        self.stepper = Stepper(self.flat, rtol=self._rtol, averaged=self._averaged_slots,
                               kernel=self.kernel(self.flat, self._averaged_slots))
        # last: from here the front end answers with these start values (no output known yet)
        self._cache = FrontEndCache.attach(self.resources, self.modelName, self.variables.slots("input"),
                                           self.variables.slots("output"), self._dependency_vrs(), platform_dir)
        self._cache.push(self.flat.signals, None)

    def _parameter_set(self) -> dict[str, float]:
        """The nominal set packed in this FMU's resources (all FMUs of a process share one
        interpreter, so the imported ``blocks`` may come from another FMU's folder)."""
        packed = Path(self.resources or "") / "blocks" / "data" / "nominal.toml"
        return load_parameter_set(packed) if self.resources and packed.is_file() else nominal_parameters()

    # ------------------------------------------------------------ variables
    def _register(self, var: Real, kind: str, target, unit: str, rng: Range | None) -> None:
        """Register ``var`` and enter what pythonfmu's Real cannot hold into the variable table."""
        self.register_variable(var, nested=False)
        self.variables[var.value_reference] = Variable(kind, target, unit, rng)

    def _register_parameters(self) -> None:
        groups = parameter_groups(self.flat, single_block=isinstance(self.model, Block))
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
            self._register(var, "parameter", group, specs[0].unit.name, merged_range(specs))
        if self.flat.n_states:
            var = Real("solver_relative_tolerance", causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.fixed,
                       description="relative tolerance of the internal RODAS3 integrator [1]",
                       getter=lambda: self._rtol, setter=self._set_rtol)
            self._register(var, "solver", None, "1", Range(*RANGE, None))

    def _register_ports(self) -> None:
        root = self.model
        for name, slot in self.flat.external_inputs.items():
            info = root.port_info(name, "input")
            spec = root.input_specs[name] if isinstance(root, Block) else input_spec(root, name)
            var = Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                       description=info.description or name,
                       getter=lambda s=slot: self.flat.signals[s],
                       setter=lambda v, s=slot: self._set_input(s, v))
            self._register(var, "input", slot, info.unit.name, Range(spec.min, spec.max, spec.nominal))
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
            spec = root.output_specs[name] if isinstance(root, Block) else output_spec(root, name)
            averaged = name in self.averaged_outputs
            if averaged:
                self._averaged_slots.append(slot)
            extra = " Averaged over the communication step just taken." if averaged else ""
            var = Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                       initial=Fmi2Initial.calculated, description=(spec.description or name) + extra,
                       getter=lambda s=slot: self._output(s))
            self._register(var, "output", slot, spec.unit.name, Range(spec.min, spec.max, spec.nominal))

    def _output_spec(self, name: str):
        root = self.model
        return root.output_specs[name] if isinstance(root, Block) else output_spec(root, name)

    def _output_range(self, name: str) -> tuple[float | None, float | None]:
        """(min, max) an output is declared with (None: open)."""
        spec = self._output_spec(name)
        return spec.min, spec.max

    def _output_unit(self, name: str) -> str:
        return self._output_spec(name).unit.name

    def output_dependencies(self, output: str) -> set[str]:
        """Inputs the output depends on directly (none for a step average)."""
        if output in self.averaged_outputs:
            return set()
        return self.flat.external_dependencies(self._output_slots[output])

    def _dependency_vrs(self) -> dict[int, set[int]]:
        """{output value reference: the value references of the inputs it depends on directly}."""
        input_vr = {self.vars[vr].name: vr for vr, _ in self.variables.slots("input")}
        return {vr: {input_vr[n] for n in self.output_dependencies(self.vars[vr].name)}
                for vr, _ in self.variables.slots("output")}

    # ------------------------------------------------------------ setters
    def _set_parameter(self, group: ParameterGroup, value: float) -> None:
        if self._mode == "stepping" and not all(s.tunable for s in group.specs):
            raise BlockError(f"parameter '{group.name}' is fixed: it cannot change after initialization")
        group.apply(group.check(value))
        self._parameters = None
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
        table = self.variables
        if len(self._output_reads) < OUTPUT_BATCHES and all(vr in table and table[vr].kind == "output" for vr in key):
            self._output_reads[key] = [table[vr].target for vr in key]
        out = []
        refreshed = False
        for vr in vrs:
            var = table[vr]
            if var.kind == "output":
                if not refreshed:
                    self._refresh()
                    refreshed = True
                out.append(self._outputs[var.target])
            elif var.kind == "input":
                out.append(self.flat.signals[var.target])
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
            var = self.variables.get(vr)
            try:
                if var is None:
                    raise BlockError(f"no Real variable with value reference {vr}")
                if var.kind == "input":
                    signals[var.target] = float(value)
                elif var.kind == "output":
                    raise BlockError(f"'{self.vars[vr].name}' is an output and cannot be set")
                else:
                    self.vars[vr].setter(value)
            except BlockError as exc:
                name = self.vars[vr].name if var else f"value reference {vr}"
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
                # fmi2Discard with fmi2Terminated: the run ends here (only when a block asks for
                # it, e.g. the ShiftController with end_run = 1 once the shift is over)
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
            for warning in self._range_watch.check(self._outputs, self.stepper.t):   # fmu/valid_range.py
                self.log(f"{self.instance_name}: {warning}", Fmi2Status.warning)
        except BlockError as exc:
            self.log(f"{self.instance_name}: {exc}", Fmi2Status.error)
            return False
        return True

    # ------------------------------------------------------------ state capture
    def _current_parameters(self) -> dict[str, float]:
        """The current parameter values: the same dict until a parameter is set (see ``_parameters``)."""
        if self._parameters is None:
            self._parameters = {name: g.value() for name, g in self._parameter_groups.items()}
        return self._parameters

    def _restore_parameters(self, saved: dict[str, float]) -> None:
        """Apply the parameter values of a state. Nothing to do for a state taken under the current
        values (the same dict: a master's save and restore around a rejected step); otherwise (a
        parameter set since, a deserialized state) each value that differs is applied, which
        recomputes the derived constants of its blocks as a full re-application would."""
        if saved is self._parameters:
            return
        current, self._parameters = self._current_parameters(), None
        for name, value in saved.items():
            if current[name] != value:
                self._parameter_groups[name].apply(value)
        self._parameters = saved

    @_synced
    def _get_fmu_state(self) -> dict:
        return {"stepper": self.stepper.get_state(), "signals": list(self.flat.signals),
                "parameters": self._current_parameters(),
                "rtol": self._rtol, "rtol_bound": self._rtol_bound, "mode": self._mode, "t_start": self._t_start,
                "needs_init": self._needs_init}

    @_synced
    def _set_fmu_state(self, state: dict) -> None:
        self._restore_parameters(state["parameters"])
        self._rtol = self.stepper.rtol = state["rtol"]
        self.flat.signals[:] = state["signals"]
        self.stepper.set_state(state["stepper"])
        self._mode, self._t_start, self._needs_init, self._rtol_bound = (state["mode"], state["t_start"],
                                                                        state["needs_init"], state["rtol_bound"])
        self._dirty = True

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        options = dict(model_options or {})
        options.setdefault("canGetAndSetFMUstate", "true")
        options.setdefault("canSerializeFMUstate", "true")
        root = model_description.complete(super().to_xml(options), self.vars, self.variables, self._dependency_vrs())
        return sampling.annotate_fmi2(root, sampling.sample_periods(self.flat))
