"""A component as an FMI 3.0 Co-Simulation slave (pythonfmu3): :class:`ComponentFmi3`.

The FMI 3.0 slave does not model anything itself: it holds the component's FMI 2.0 slave (its
*twin*, a :class:`fmu.component_slave.ComponentSlave`) and forwards every call to it, so the two
FMUs compute with the same code on the same data and their outputs are bit-identical for the
same calls. The variables are the twin's (same names, value references, units, ranges, the
table of :mod:`fmu.variables`), declared as ``Float64``, plus the continuous states of the
twin's integrator and their derivatives as local variables (value references after the
twin's), read-only, and the independent variable ``time`` (last).

The calls arrive through pythonfmu3's library, behind the FMU's C front end
(``fmu/fmi3/front/fmi3_front.c``), whose value cache the twin attaches to (it is told the FMI
3.0 platform folder): fmi3SetFloat64 of inputs and fmi3GetFloat64 of up-to-date values are
answered there and do not reach this slave. ``fmi3EnterInitializationMode``: pythonfmu3 drops its start
time and tolerance, :meth:`enter_initialization_mode` asks the front end for them
(:mod:`fmu.fmi3.front_end`; without the front end the run starts at t = 0 s and the integrator
keeps ``solver_relative_tolerance``). ``fmi3DoStep`` returns the status of
:class:`pythonfmu3.fmi3slave.Fmi3StepResult`: fmi3Error with the log message when the twin
refused the step, fmi3Discard with ``terminateSimulation`` when the model has finished. A value
the twin refuses in ``fmi3SetFloat64`` is logged with status fmi3Error and not applied; the front
end makes the call return fmi3Error (pythonfmu3 alone returns fmi3OK: it turns a Python exception
into fmi3Fatal, so the slave does not raise).

Times are in s, values in the units of their variables.
"""
from __future__ import annotations

from typing import ClassVar, NamedTuple
from xml.etree.ElementTree import Element

from pythonfmu3 import Fmi3Slave
from pythonfmu3.enums import Fmi3Status
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.logmsg import LogMsg

from fmu import own_code
from fmu.component_slave import ComponentSlave
from fmu.fmi3 import front_end, model_description
from fmu.variables import Range

#: the result of a step that succeeded (immutable: one for all)
STEP_OK = Fmi3StepResult()


class Fmi3Variable(NamedTuple):
    """One Float64 of the FMI 3.0 FMU (the attributes of its modelDescription element)."""

    vr: int
    name: str
    causality: str        # parameter, input, output, local
    variability: str      # fixed, tunable, continuous
    initial: str | None   # exact, calculated (None: the FMI default)
    description: str
    unit: str | None
    range: Range | None
    start: float | None   # parameters and inputs
    derivative: int | None = None   # a state derivative: the value reference of its state


def derivative_unit(unit: str) -> str:
    """The unit of the time derivative of a quantity in ``unit``: ``J`` -> ``J/s``, ``rad/s`` -> ``rad/s.s``."""
    return f"{unit}.s" if "/" in unit else ("1/s" if unit == "1" else f"{unit}/s")


class ComponentFmi3(Fmi3Slave):
    """The FMI 3.0 CS slave of the component whose FMI 2.0 slave class is :attr:`twin`."""

    #: the component's FMI 2.0 slave class (set by the FMU script fmu/fmi3/build.py writes)
    twin: ClassVar[type[ComponentSlave]]

    def __init__(self, **kwargs):
        # the FMU script's module (pythonfmu3 takes the class from it) as the twin checks its packages
        own_code.verify(kwargs.get("resources"), type(self), kwargs.get("instance_name", ""))
        super().__init__(**kwargs)
        # the twin attaches to this FMU's front end (its value cache serves fmi3Get/SetFloat64)
        self.fmi2 = self.twin(instance_name=kwargs["instance_name"], resources=kwargs.get("resources"),
                              visible=kwargs.get("visible", False), platform_dir=front_end.PLATFORM_DIR)
        twin = self.fmi2
        for attr in ("author", "license", "version", "description"):
            setattr(self, attr, getattr(twin, attr) or getattr(type(twin), attr))
        self.default_experiment = twin.default_experiment
        self.log_categories = {name: text.replace("fmi2", "fmi3") for name, text in twin.log_categories.items()}
        self.log_categories[ComponentSlave.TERMINATED_CATEGORY] = (
            "The model asks the master to end the simulation (fmi3DoStep: terminateSimulation).")
        self._n_twin = len(twin.vars)
        #: the value reference of the twin's first output: reading it makes the outputs current
        self._first_output = next(vr for vr, v in twin.variables.items() if v.kind == "output")
        self.variables = self._twin_variables() + self._state_variables()
        #: the independent variable (FMI 3.0 requires one), last
        self.variables.append(Fmi3Variable(len(self.variables), "time", "independent", "continuous", None,
                                           "simulation time [s]", "s", None, None))
        self._drain()

    # ------------------------------------------------------------ variables
    def _twin_variables(self) -> list[Fmi3Variable]:
        twin, table = self.fmi2, self.fmi2.variables
        settable = [vr for vr, v in table.items() if v.kind != "output"]
        starts = dict(zip(settable, twin.get_real(settable)))
        out = []
        for vr, sv in twin.vars.items():
            var = table[vr]
            initial = {"output": "calculated", "input": None}.get(var.kind, "exact")
            out.append(Fmi3Variable(vr, sv.name, sv.causality.name, sv.variability.name, initial,
                                    sv.description or sv.name, var.unit, var.range, starts.get(vr)))
        return out

    def _state_variables(self) -> list[Fmi3Variable]:
        """The integrator's states, then their derivatives (value references after the twin's)."""
        flat = self.fmi2.flat
        names, units = flat.state_names(), flat.state_units()
        n, first = len(names), self._n_twin
        states = [Fmi3Variable(first + i, name, "local", "continuous", "calculated",
                               f"continuous state {name} of the internal integrator", unit, None, None)
                  for i, (name, unit) in enumerate(zip(names, units))]
        derivatives = [Fmi3Variable(first + n + i, f"der({name})", "local", "continuous", "calculated",
                                    f"time derivative of {name}", derivative_unit(unit), None, None, first + i)
                       for i, (name, unit) in enumerate(zip(names, units))]
        return states + derivatives

    def dependencies(self) -> dict[int, list[int]]:
        """{output value reference: the value references it depends on}: the inputs of the twin's
        ModelStructure and, unless it is a step average, every continuous state (conservative:
        the blocks do not declare which of their states an output is computed from)."""
        twin = self.fmi2
        inputs = {v.name: v.vr for v in self.variables if v.causality == "input"}
        states = [v.vr for v in self.variables if v.causality == "local" and v.derivative is None]
        return {v.vr: sorted({inputs[n] for n in twin.output_dependencies(v.name)}
                             | (set() if v.name in twin.averaged_outputs else set(states)))
                for v in self.variables if v.causality == "output"}

    # ------------------------------------------------------------ logging
    def _drain(self) -> list:
        """Move the twin's log messages into this slave's queue; return them (pythonfmu's)."""
        queue = self.fmi2.log_queue
        if not queue:
            return []
        messages = list(queue)
        del queue[:]
        for m in messages:
            self.log_queue.append(LogMsg(Fmi3Status(int(m.status)), m.category, m.msg, False))
        return messages

    # ------------------------------------------------------------ values
    def get_float64(self, vrs):
        """The values at ``vrs`` (a list: pythonfmu3 makes a new one for each call)."""
        twin = self.fmi2
        if vrs and max(vrs) < self._n_twin:     # the twin's variables only (a master's batch)
            values = twin.get_real(vrs)
        else:
            values = self._with_locals(vrs) if vrs else []
        if twin.log_queue:
            self._drain()
        return values

    def _with_locals(self, vrs) -> list[float]:
        """The values at ``vrs`` where some are the time, continuous states or derivatives: one read
        of the twin (its variables among ``vrs`` and the first output, which makes the outputs
        current), one copy of the state, the derivatives evaluated at most once."""
        twin, n_twin = self.fmi2, self._n_twin
        theirs = [vr for vr in vrs if vr < n_twin]
        twin_values = iter(twin.get_real([*theirs, self._first_output]))
        n = twin.flat.n_states
        t, x = twin.stepper.t, list(twin.stepper.x)
        derivatives = None
        values = []
        for vr in vrs:
            i = vr - n_twin
            if i < 0:
                values.append(next(twin_values))
            elif i < n:
                values.append(float(x[i]))
            elif i < 2 * n:
                if derivatives is None:
                    derivatives = self._derivatives(t, x)
                values.append(float(derivatives[i - n]))
            elif i == 2 * n:
                values.append(float(t))
            else:
                raise KeyError(f"no Float64 variable with value reference {vr}")
        return values

    def _derivatives(self, t: float, x: list[float]) -> list[float]:
        """dx/dt of the twin's model at (t [s], x), its signals left as they were (derivatives()
        evaluates the outputs into them)."""
        flat = self.fmi2.flat
        signals = list(flat.signals)
        try:
            return flat.derivatives(t, x)
        finally:
            flat.signals[:] = signals

    def set_float64(self, vrs, values):
        """Set the twin's variables at ``vrs`` (lists, as pythonfmu3 passes them); the time, the
        states and the derivatives are refused (logged with status fmi3Error, not applied)."""
        twin = self.fmi2
        if vrs and max(vrs) < self._n_twin:     # the twin's variables only (a master's inputs)
            twin.set_real(vrs, values)
        else:
            self._set_refusing_locals(list(vrs), list(values))
        if twin.log_queue:
            self._drain()

    def _set_refusing_locals(self, vrs: list[int], values: list[float]) -> None:
        """Log the read-only variables among ``vrs`` as refused; set the twin's others."""
        mine = [vr for vr in vrs if vr >= self._n_twin]
        if mine:
            names = ", ".join(self.variables[vr].name if vr < len(self.variables) else f"value reference {vr}"
                              for vr in mine)
            self.log(f"{self.instance_name}: fmi3SetFloat64 refused {names}: the time, the continuous states and their "
                     "derivatives are read-only", Fmi3Status.error)
        pairs = [(vr, v) for vr, v in zip(vrs, values) if vr < self._n_twin]
        if pairs:
            self.fmi2.set_real([vr for vr, _ in pairs], [v for _, v in pairs])

    # ------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        """Start time [s] and tolerance [1] of the run (pythonfmu3's binary does not call it)."""
        self.fmi2.setup_experiment(start_time, stop_time, tolerance)
        self._drain()

    def enter_initialization_mode(self):
        """With the C front end, its start time [s] and tolerance [1] first (:mod:`fmu.fmi3.front_end`)."""
        given = front_end.experiment(self.resources, self.modelName)
        if given is not None:
            self.fmi2.setup_experiment(given[0], None, given[1])
        self.fmi2.enter_initialization_mode()
        self._drain()

    def exit_initialization_mode(self):
        self.fmi2.exit_initialization_mode()
        self._drain()

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        twin = self.fmi2
        ok = twin.do_step(current_time, step_size)
        if ok and not twin.log_queue:           # the usual step: nothing to pass on
            return STEP_OK
        messages = self._drain()
        if ok:
            return STEP_OK
        if any(m.category == ComponentSlave.TERMINATED_CATEGORY for m in messages):
            return Fmi3StepResult(status=Fmi3Status.discard, terminateSimulation=True)
        return Fmi3StepResult(status=Fmi3Status.error)

    def terminate(self):
        self.fmi2.terminate()
        self._drain()

    # ------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> dict:
        state = self.fmi2._get_fmu_state()
        self._drain()
        return state

    def _set_fmu_state(self, state: dict) -> None:
        self.fmi2._set_fmu_state(state)
        self._drain()

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        return model_description.build(self)
