"""A component slave that is also an FMI 2.0 Model Exchange FMU: :class:`ModelExchangeSlave`.

pythonfmu has no Model Exchange; the FMU's C front end (``fmu/shim/fmi2_front.c``) exports the
Model Exchange functions, checks the state machine and calls the model through the function
:mod:`fmu.me_front_end` attaches. Everything else (variables, parameters, inputs and outputs
with their units, fmi2Get/SetReal, initialization, the FMU state) is the Co-Simulation slave's
(:class:`fmu.component_slave.ComponentSlave`), so an FMU with both interfaces has one model.

The host integrates the block's continuous states (the flattened model's, in their units):

* **states and derivatives**: ``fmi2SetTime`` [s] and ``fmi2SetContinuousStates`` set the
  stepper's time and states, ``fmi2GetDerivatives`` is the flattened model's dx/dt there (with
  the inputs as set), the outputs are evaluated there; a non-finite input or derivative is an
  fmi2Error naming it. Each state is also a local variable ``state.<name>`` with its
  derivative ``der(state.<name>)`` (``derivative=`` in the modelDescription);
* **nominals**: the states' scales of the block's own integrator (:class:`blocks.stepper.Stepper`:
  the declared nominal, else the size at which its absolute tolerance is 1e-6 relative);
* **events**: the block's event indicators (an event is a crossing from > 0 to <= 0, the
  block's convention; FMI hosts see any sign change and the iteration then finds nothing).
  ``fmi2NewDiscreteStates`` handles every indicator that crossed since the last completed
  step or event, as the Co-Simulation stepper does at a step start, and reports the continuous states changed whenever
  one was handled (the block's mode changed: the host must restart its solver);
  ``fmi2CompletedIntegratorStep`` asks for an event when one crossed that the host's root
  finder did not report (it stopped just before the crossing), and otherwise takes the
  indicators as the reference of the next crossing;
* **termination**: terminateSimulation when a block asks the run to end (``finished``).

No time events: the components exported this way (Vehicle, Gearset, Motor) have none, and
neither step averages nor sampled blocks (refused at construction: a Model Exchange FMU has no
communication step to average over or sample at).
"""
from __future__ import annotations

import contextlib
import math
from typing import ClassVar

from pythonfmu import Fmi2Causality, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial

from blocks import BlockError

from fmu import me_front_end, model_description
from fmu.component_slave import ComponentSlave
from fmu.variables import Range

#: FMI interface names (modelDescription elements)
MODEL_EXCHANGE, CO_SIMULATION = "ModelExchange", "CoSimulation"


def derivative_unit(unit: str) -> str:
    """The unit of d(value)/dt for a value in ``unit`` (one more 1/s): 'rad/s' -> 'rad/s.s'."""
    if unit in ("", "1"):
        return "1/s"
    return f"{unit}.s" if "/" in unit else f"{unit}/s"


class ModelExchangeSlave(ComponentSlave):
    """A component slave with the FMI 2.0 Model Exchange functions; a component FMU becomes one
    by deriving from it and its Co-Simulation class (``fmu/build.py`` writes that script)."""

    #: the interfaces of the modelDescription (Model Exchange, and Co-Simulation for "both")
    interfaces: ClassVar[tuple[str, ...]] = (MODEL_EXCHANGE,)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        name = type(self).__name__
        if self.averaged_outputs:
            raise BlockError(f"{name}: outputs averaged over a step ({', '.join(self.averaged_outputs)}) "
                             "have no Model Exchange form")
        if self.flat.sampled:
            raise BlockError(f"{name}: sampled blocks ({', '.join(lf.path for lf in self.flat.sampled)}) "
                             "have no Model Exchange form")
        self._register_states()
        self._me_function = me_front_end.attach(self.resources, self.modelName, self, self.instance_name,
                                                self.flat.n_states, self.flat.n_events)

    def _register_states(self) -> None:
        prefix = f"{self.flat.name}."
        names = [n[len(prefix):] if n.startswith(prefix) else n for n in self.flat.state_names()]
        specs = [spec for lf in self.flat.leaves for spec in lf.block.state_specs.values()]
        self._state_vrs: list[int] = []
        self._derivative_vrs: list[int] = []
        for i, (name, spec, scale) in enumerate(zip(names, specs, self.nominals())):
            unit = spec.unit.name
            desc = spec.description or name
            var = Real(name, causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                       initial=Fmi2Initial.calculated, description=f"continuous state: {desc}",
                       getter=lambda i=i: self._state_value(i))
            self._register(var, "state", i, unit, Range(None, None, scale))
            self._state_vrs.append(var.value_reference)
            der = Real(f"der({name})", causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
                       initial=Fmi2Initial.calculated, description=f"time derivative of {name}",
                       getter=lambda i=i: self.derivatives()[i])
            self._register(der, "derivative", i, derivative_unit(unit), None)
            self._derivative_vrs.append(der.value_reference)

    def _state_value(self, i: int) -> float:
        self._refresh()
        return self.stepper.x[i]

    # ------------------------------------------------------------ Model Exchange operations
    @contextlib.contextmanager
    def around(self):
        """Like every entry point: take the inputs the front end's value cache holds, and
        write the values back afterwards (not after an error)."""
        if self._cache.pull(self.flat.signals):
            self._dirty = True
        yield
        fresh = not (self._dirty or self._needs_init)
        self._cache.push(self.flat.signals, self._outputs if fresh else None)

    def set_time(self, t: float) -> None:
        self.stepper.t = float(t)
        self._dirty = True

    def set_states(self, x: list[float]) -> None:
        self.stepper.x = [float(v) for v in x]
        self._dirty = True

    def states(self) -> list[float]:
        self._refresh()
        return list(self.stepper.x)

    def nominals(self) -> list[float]:
        """The states' scales as the stepper computes them for its difference quotients (its
        private ``_scale``, recomputed here from public facts): the declared nominal, else
        1e6 x the absolute tolerance."""
        specs = [spec for lf in self.flat.leaves for spec in lf.block.state_specs.values()]
        return [float(spec.nominal) if spec.nominal else 1e6 * float(a) for spec, a in zip(specs, self.stepper.atol)]

    def derivatives(self) -> list[float]:
        self._refresh()
        t, x = self.stepper.t, self.stepper.x
        signals = self.flat.signals
        bad = [n for n, s in self.flat.external_inputs.items() if not math.isfinite(signals[s])]
        if bad:
            raise BlockError(f"input(s) {', '.join(bad)} not finite at t = {t:.9g} s")
        dx = self.flat.derivatives(t, x)
        bad = [self.vars[vr].name for vr, v in zip(self._derivative_vrs, dx) if not math.isfinite(v)]
        if bad:
            raise BlockError(f"derivative(s) {', '.join(bad)} not finite at t = {t:.9g} s")
        return dx

    def indicators(self) -> list[float]:
        self._refresh()
        return self.flat.event_indicators(self.stepper.t, self.stepper.x) if self.flat.n_events else []

    def enter_event_mode(self) -> None:
        self._refresh()

    def new_discrete_states(self) -> tuple[bool, bool]:
        """The event iteration: each indicator that crossed from > 0 to <= 0 since the reference
        is handled by its block, one at a time (the earliest index first, the others evaluated
        again at the state it leaves), as the Co-Simulation stepper does at a step start."""
        self._refresh()
        stepper, flat = self.stepper, self.flat
        changed = False
        if flat.n_events:
            t, x = stepper.t, stepper.x
            before = list(stepper.g_last)
            for _ in range(stepper.max_events):
                now = flat.event_indicators(t, x)
                crossed = [i for i, (a, b) in enumerate(zip(before, now)) if a > 0.0 >= b]
                if not crossed:
                    break
                x = flat.handle_event(t, x, crossed[0])
                before[crossed[0]] = 0.0
                changed = True
                stepper.stats.n_events += 1
            else:
                raise BlockError(f"more than {stepper.max_events} events at t = {t:.9g} s: the model chatters")
            stepper.x = x
            stepper.g_last = flat.event_indicators(t, x)
        self._dirty = self._dirty or changed
        return flat.finished(stepper.t), changed

    def enter_continuous_time_mode(self) -> None:
        pass

    def completed_step(self) -> tuple[bool, bool]:
        stepper = self.stepper
        if self.flat.n_events:
            g = self.indicators()
            if any(a > 0.0 >= b for a, b in zip(stepper.g_last, g)):
                return True, self.flat.finished(stepper.t)     # keep the reference: the event sees it
            stepper.g_last = g
        return False, self.flat.finished(stepper.t)

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options: dict[str, str] | None = None):
        root = super().to_xml(model_options)
        return model_description.add_model_exchange(root, self.vars, self._state_vrs, self._derivative_vrs,
                                                    self.flat.n_events, CO_SIMULATION in self.interfaces)
