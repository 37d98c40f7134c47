"""A KPI of one's own, added as docs/architecture.md ("Add a KPI") says, without editing the package:
a function of the canonical table (the signals of :data:`wetclutch.signals.SIGNALS`, SI units), and
a sweep's KPI function that maps the master's table onto those signals and returns it beside every
downshift KPI. A sweep file names it ``kpi = "tests/plugins/toy_kpi.py:downshift_with_motor_power"``
(tests/wetclutch/test_kpi_checklist.py)."""
import numpy as np

from wetclutch import kpis, signals
from wetclutch.robustness import downshift_sweep_kpis


def mean_motor_power(table) -> dict:
    """``mean_motor_power_W``: the time average of the motor power T_m w_m [W] over the table
    (``motor_torque`` and ``motor_speed``, two signals the built-in KPIs do not combine)."""
    t = np.asarray(table["time"], dtype=float)
    power = np.asarray(table["motor_torque"], dtype=float) * np.asarray(table["motor_speed"], dtype=float)
    return {"mean_motor_power_W": float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)) / (t[-1] - t[0]))}


def downshift_with_motor_power(table) -> dict:
    """The sweep's KPI function: the downshift KPIs and the toy one, from the master's columns."""
    canonical = kpis.from_prefixed(table, signals.cosim_columns("downshift"))
    return {**downshift_sweep_kpis(table), **mean_motor_power(canonical)}
