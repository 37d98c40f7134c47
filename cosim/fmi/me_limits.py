"""What a Model Exchange FMU may hand the master's solver, and how much work one communication step may take.

A hostile or broken ME FMU must not hang the run: every loop of the ME machinery
(:mod:`cosim.fmi.me_integration`, :mod:`cosim.fmi.me_integrator`) is bounded, and what the FMU returns is
checked where it enters. Each refusal is a :class:`cosim.errors.SlaveError` of one line naming
the component, the variable and the time [s]; the run stops there with its rows and ``run.json``
(status ``failed``).

The bounds (:class:`MELimits`), per component and per communication step, settable per run
(:data:`OPTIONS`: ``cosim.run(me_max_events=...)``, ``cosim run --me-max-events N``):

======================  ==========================  =========  =================================================
MELimits field          option / command line       default    what it bounds
======================  ==========================  =========  =================================================
event_iterations        me_max_event_iterations     100        NewDiscreteStates / UpdateDiscreteStates calls
                        ``--me-max-event-iterations``          of one event iteration
events_per_step         me_max_events               10 000     events (state, time, step, input) handled in one
                        ``--me-max-events``                    communication step (Zeno time events, chattering)
solver_steps_per_step   me_max_solver_steps         100 000    internal CVODE steps in one communication step
                        ``--me-max-solver-steps``              (steps shrinking toward zero, a fast oscillation)
======================  ==========================  =========  =================================================

Checked where they enter: derivatives and event indicators finite (in the solver's callbacks,
:meth:`cosim.fmi.me_integrator.Integrator.f` / ``g``); the nominals of the states positive and
finite (:func:`check_nominals`, before the solver is made: they scale its absolute tolerance);
``nextEventTime`` (:func:`next_event_time`): a number not before the event that set it, +inf meaning
"no time event"; the largest solver step (``me_max_step``) not so small that a communication
step would need more solver steps than the bound (:func:`check_max_step`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

from ..errors import SlaveError

__all__ = ["MELimits", "OPTIONS", "limits_from", "limit_names", "record", "next_event_time", "check_nominals",
           "check_max_step", "non_finite_message"]


@dataclass(frozen=True)
class MELimits:
    """Bounds of one ME component's work (module docstring); whole numbers >= 1."""

    event_iterations: int = 100
    events_per_step: int = 10_000
    solver_steps_per_step: int = 100_000


#: option name (cosim.run, Execution) -> (MELimits field, command-line flag, help)
OPTIONS: dict[str, tuple[str, str, str]] = {
    "me_max_event_iterations": ("event_iterations", "--me-max-event-iterations",
                                "most fmi2NewDiscreteStates / fmi3UpdateDiscreteStates calls of one event iteration "
                                "of a Model Exchange component (default 100)"),
    "me_max_events": ("events_per_step", "--me-max-events",
                      "most events a Model Exchange component may handle in one communication step "
                      "(default 10000; Zeno time events, a chattering event indicator)"),
    "me_max_solver_steps": ("solver_steps_per_step", "--me-max-solver-steps",
                            "most internal solver steps of a Model Exchange component in one communication step "
                            "(default 100000)"),
}


def limits_from(options: Mapping[str, Any], given_by: str = "caller") -> MELimits:
    """The :class:`MELimits` of the options given (None: the default); ValueError in one line for a
    value that is not a whole number >= 1, naming the option, or for an option not in :data:`OPTIONS`."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(unknown)} (the Model Exchange bounds are "
                        f"{', '.join(OPTIONS)})")
    values = {}
    for name, (key, flag, _) in OPTIONS.items():
        value = options.get(name)
        if value is None:
            continue
        try:
            n = float(value)
            ok = math.isfinite(n) and n == int(n) and n >= 1
        except (TypeError, ValueError):
            ok = False
        if not ok or isinstance(value, bool):
            where = flag if given_by == "command line" else f"{name} ({given_by})"
            raise ValueError(f"{where}: {value!r} must be a whole number of at least 1")
        values[key] = int(n)
    return MELimits(**values)


def limit_names() -> dict[str, str]:
    """``{MELimits field: command-line flag}``, for the messages that name the bound."""
    return {key: flag for key, flag, _ in OPTIONS.values()}


def record(limits: MELimits) -> dict[str, int]:
    """The limits as ``run.json`` records them (``model_exchange.<component>.limits``)."""
    return {f.name: getattr(limits, f.name) for f in fields(limits)}


def next_event_time(component: str, value: float | None, t: float) -> float | None:
    """The FMU's ``nextEventTime`` [s] set by the event iteration at ``t`` [s], checked: None if not
    defined or +inf (no time event); SlaveError if NaN, -inf or before ``t``."""
    if value is None or value == math.inf:
        return None
    if not value >= t - 1e-13 * max(1.0, abs(t)):
        what = "is not a number" if value != value else "is before the event that set it"
        raise SlaveError(f"component '{component}': the FMU's nextEventTime {value!r} s {what} "
                         f"(event iteration at t = {t:.9g} s); a time event must be at or after it", component)
    return float(value)


def check_nominals(component: str, states: Sequence[str], nominals: Sequence[float], t: float,
                   function: str) -> None:
    """SlaveError naming the first state whose nominal (from ``function`` at ``t`` [s]) is not a
    positive finite number: the solver's absolute tolerance is the relative one x the nominal."""
    for i, v in enumerate(nominals):
        if not (v > 0.0 and math.isfinite(v)):
            state = states[i] if i < len(states) else f"#{i}"
            raise SlaveError(f"component '{component}': the nominal of state '{state}' is {v!r} ({function} at "
                             f"t = {t:.9g} s); a nominal must be a positive finite number (the solver's "
                             f"absolute tolerance is the relative tolerance x the nominal)", component, state)


def non_finite_message(component: str, what: str, value: float, t: float, function: str) -> str:
    """One line: ``what`` (e.g. "the derivative of state 'x'") returned ``value`` at ``t`` [s]."""
    return (f"component '{component}': {what} is {value!r} at t = {t:.9g} s ({function}); the solver cannot "
            f"integrate a non-finite value")


def check_max_step(execution) -> None:
    """ValueError if the run's ``me_max_step`` [s] is so small that a Model Exchange component's
    communication step (the base step x its multiple) would take more solver steps than the bound
    (a :class:`cosim.execution.Execution` being prepared: its descriptions, step and multiples known)."""
    max_step, limits = execution.me_max_step, execution.me_limits
    if max_step is None:
        return
    given_by = execution.given_by
    where = "--me-max-step" if given_by == "command line" else f"me_max_step ({given_by})"
    for component, d in execution.check.descriptions.items():
        step = execution.h * execution.multiples.get(component, 1)
        need = step / max_step
        if d.interface == "ModelExchange" and need > limits.solver_steps_per_step:
            raise ValueError(f"{where} = {max_step:g} s: component '{component}' would take at least {need:.3g} "
                             f"solver steps in each communication step of {step:g} s, more than the limit of "
                             f"{limits.solver_steps_per_step} ({limit_names()['solver_steps_per_step']}); give a "
                             f"larger maximum step or raise the limit")
