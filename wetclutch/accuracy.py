"""Accuracy study: the co-simulated downshift against the monolithic reference.

For each communication step and master configuration (Jacobi with hold, Jacobi with linear
extrapolation, Gauss-Seidel), the KPI errors, the largest trajectory errors of motor speed,
chamber pressure and piston position, and the co-simulation's energy residual (the energy the
coupling creates or destroys; the monolithic run closes the balance to ~1e-8 J). Beside them the
variable-step master (``algorithm = "variable"``) at the step tolerances
:data:`VARIABLE_TOLERANCES`, and the cost of every row in FMU doSteps (all components, rejected
and estimating steps included) and wall time; a plot of the variable step over the shift with the
phases shaded (``variable_steps.png``).
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from cosim.errors import CosimError
from cosim.output.result_files import replacing, write_whole

from . import cosimulation, scenarios
from .signals import SIGNALS

DEFAULT_STEPS = (1e-3, 5e-4, 1e-4, 5e-5)
#: (algorithm, extrapolation, feedthrough); the first is the default of the downshift
CONFIGS = (("jacobi", "hold", "refresh"), ("jacobi", "hold", "none"), ("jacobi", "linear", "refresh"),
           ("gauss-seidel", "hold", "refresh"))
KPI_KEYS = ("shift_duration_s", "friction_work_J", "clutch_friction_work_J", "brake_friction_work_J",
            "peak_jerk_filtered_m_s3")
#: the signals whose largest error against the reference each row gives -> their label in the table
#: (their units: :data:`wetclutch.signals.SIGNALS`)
TRAJECTORIES = {"motor_speed": "motor speed", "chamber_pressure": "p_c", "piston_position": "x_c"}
#: step tolerances of the variable-step rows (dimensionless)
VARIABLE_TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)
#: the variable-step runs' base step [s]: the resolution of their step size
VARIABLE_RESOLUTION = 1e-5
#: their minimum communication step [s], chosen while the HydraulicUnit published the pack forces as
#: step means: with steps down to 1e-5 s the friction work and the filtered jerk kept errors of
#: -0.4 ... -0.9 % and +0.8 % at every tolerance (docs/accuracy.md, "Why smaller steps do not
#: converge"). Steps are doubled, so the accepted steps are at least half of it, 5e-5 s.
VARIABLE_MIN_STEP = 1e-4
#: the tolerance of the step-size plot
PLOT_TOLERANCE = 1e-3
#: the study's runs end with the KPI evaluation window (lock + end_after_lock): the KPIs are those of
#: the runs to the stop time, and the cost figures (doSteps, wall time) are those of the shift
END_AT_WINDOW = {"ShiftController.end_run": 1.0}


def trajectory_error(table, reference, name: str) -> float:
    """max |run - reference| of one signal over the time both cover (reference interpolated)."""
    t = np.asarray(table["time"])
    tr = np.asarray(reference["time"])
    m = t <= min(t[-1], tr[-1])
    return float(np.max(np.abs(np.asarray(table[name])[m] - np.interp(t[m], tr, reference[name]))))


def compare(run_kpis: dict, run_table, ref) -> dict:
    """The errors of one run against the reference ScenarioRun."""
    row = {}
    for key in KPI_KEYS:
        a, b = run_kpis.get(key), ref.kpis.get(key)
        row[f"{key}_rel_error"] = None if a is None or not b else (a - b) / abs(b)
    for name in TRAJECTORIES:
        row[f"max_error_{name}"] = trajectory_error(run_table, ref.table, name)
    row["energy_residual_J"] = run_kpis.get("energy_residual_J")
    return row


def run_study(steps: Sequence[float] = DEFAULT_STEPS, *, configs=CONFIGS, fmu_dir=None,
              out_dir: str | Path | None = None, log: Callable[[str], None] | None = None,
              variable_tolerances: Sequence[float] = VARIABLE_TOLERANCES) -> dict:
    """Run every (configuration, step) and the variable-step master at each tolerance; write
    accuracy.json and plots into ``out_dir``."""
    if log:
        log("monolithic reference")
    ref = scenarios.run_downshift()
    rows = []
    for algorithm, extrapolation, feedthrough in configs:
        for h in steps:
            if log:
                log(f"{algorithm} / {extrapolation} / feedthrough {feedthrough} at {h:g} s")
            t0 = time.perf_counter()
            try:
                run = cosimulation.run_downshift_cosim(END_AT_WINDOW, step_size=h, algorithm=algorithm,
                                                       feedthrough=feedthrough, extrapolation=extrapolation,
                                                       fmu_dir=fmu_dir)
                row = {"status": run.result.status, **compare(run.kpis, run.table, ref),
                       "do_steps": fixed_do_steps(run.result.info)}
            except (CosimError, ArithmeticError) as exc:  # a diverging configuration is a result of the study
                row = {"status": f"failed: {exc}"}
            row.update(algorithm=algorithm, extrapolation=extrapolation, feedthrough=feedthrough, step_size=h,
                       wall_time_s=time.perf_counter() - t0)
            rows.append(row)
    if variable_tolerances:
        rows += variable_rows(variable_tolerances, ref, fmu_dir, out_dir, log)
    study = {"reference": {k: ref.kpis.get(k) for k in KPI_KEYS + ("energy_residual_J",)},
             "reference_wall_time_s": ref.result.stats.wall_time_s, "rows": rows,
             "orders": energy_orders(rows)}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_whole(out / "accuracy.json", json.dumps(study, indent=2, default=float) + "\n")
        write_whole(out / "accuracy.md", format_table(study) + "\n")
        plot_study(study, out)
    return study


def fixed_do_steps(info: dict) -> int:
    """FMU doSteps of a fixed-step run: per component, its base steps over its step multiple."""
    return sum(info["steps"] // m for m in info["step_multiples"].values())


def variable_rows(tolerances: Sequence[float], ref, fmu_dir=None, out_dir: str | Path | None = None,
                  log: Callable[[str], None] | None = None) -> list[dict]:
    """The variable-step master at each step tolerance (base step :data:`VARIABLE_RESOLUTION`, minimum
    step :data:`VARIABLE_MIN_STEP`, accepted at the minimum step at a discontinuity); with
    ``out_dir`` the plot of the step size at :data:`PLOT_TOLERANCE` (``variable_steps.png``)."""
    import tempfile
    rows = []
    for tol in tolerances:
        if log:
            log(f"variable, step tolerance {tol:g}")
        row = {"algorithm": "variable", "extrapolation": "hold", "feedthrough": "refresh", "step_size": None,
               "step_tolerance": tol}
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="accuracy-variable-") as tmp:
            try:
                run = cosimulation.run_downshift_cosim(
                    END_AT_WINDOW, step_size=VARIABLE_RESOLUTION, algorithm="variable", fmu_dir=fmu_dir, output_dir=tmp,
                    algorithm_options={"step_tolerance": tol, "min_step": VARIABLE_MIN_STEP,
                                       "accept_at_min_step": "yes", "resolution": "base"})
                stats = json.loads((Path(tmp) / "run.json").read_text())["algorithm_statistics"]
                row.update(status=run.result.status, **compare(run.kpis, run.table, ref),
                           do_steps=stats["do_steps_total"], accepted_steps=stats["accepted_steps"],
                           rejected_steps=stats["rejected_steps"], events=stats["events"],
                           mean_step_s=(run.result.end_time - run.result.start_time) / max(stats["accepted_steps"], 1))
                if out_dir is not None and tol == PLOT_TOLERANCE:
                    Path(out_dir).mkdir(parents=True, exist_ok=True)
                    plot_steps({"time": run.result.time, "step_size": run.result["step_size"],
                                "phase": run.table["phase"]}, tol, Path(out_dir))
            except (CosimError, ArithmeticError) as exc:  # a failing tolerance is a result of the study
                row["status"] = f"failed: {exc}"
        row["wall_time_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def plot_steps(table: dict, tol: float, out: Path) -> Path:
    """The communication step over the shift (log scale) with the controller's phases shaded and
    explained as in every figure (:func:`wetclutch.report.shade_phases`); ``table``: ``time`` [s],
    ``step_size`` [s] (the step that ended at each row) and ``phase`` (codes of
    :data:`wetclutch.kpis.PHASES`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from .report import phase_key, shade_phases
    t, h, phase = (np.asarray(table[k]) for k in ("time", "step_size", "phase"))
    fig = Figure(figsize=(10, 4.5))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.09, right=0.97, top=0.86, bottom=0.24)
    ax = fig.subplots()
    codes = shade_phases(ax, t, phase)
    ax.step(t[1:], h[1:], where="pre", color="k", lw=0.8, label="accepted step")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("communication step [s]")
    ax.set_title(f"variable-step master, step tolerance {tol:g}: step size over the downshift", pad=16)
    ax.legend(fontsize=8, loc="lower right")
    phase_key(fig, codes, 0.01)
    path = out / "variable_steps.png"
    with replacing(path) as fh:          # whole, never through a link (cosim.output.result_files)
        fig.savefig(fh, format="png", dpi=110)
    return path


def energy_orders(rows) -> dict:
    """Log-log slope of the energy residual against the step, per configuration."""
    out = {}
    rows = [r for r in rows if r.get("step_size") is not None]
    for config in {(r["algorithm"], r["extrapolation"], r["feedthrough"]) for r in rows}:
        pts = [(r["step_size"], r["energy_residual_J"]) for r in rows
               if (r["algorithm"], r["extrapolation"], r["feedthrough"]) == config and r.get("energy_residual_J")]
        if len(pts) >= 2:
            x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
            out["/".join(config)] = float(np.polyfit(x, y, 1)[0])
    return out


def _fmt(v, pct=False):
    if v is None:
        return "-"
    if pct:
        return f"{100 * v:+.2f} %"
    return f"{v:.3g}"


def format_table(study: dict) -> str:
    """The study as a Markdown table (a variable-step row names its step tolerance)."""
    errors = "".join(f"max {label} err [{SIGNALS[name].unit}] | " for name, label in TRAJECTORIES.items())
    head = ("| algorithm | extrapolation | feedthrough | step [s] | shift duration | friction work | clutch work | "
            f"brake work | jerk KPI | {errors}energy residual [J] | FMU doSteps | wall [s] |")
    lines = [head, "|" + "---|" * (12 + len(TRAJECTORIES))]
    for r in study["rows"]:
        step = f"{r['step_size']:g}" if r.get("step_size") is not None else f"TOL {r['step_tolerance']:g}"
        if not r["status"].startswith(("completed", "terminated")):
            lines.append(f"| {r['algorithm']} | {r['extrapolation']} | {r['feedthrough']} | {step} | "
                         f"{r['status']} |" + " |" * (7 + len(TRAJECTORIES)))
            continue
        lines.append(
            f"| {r['algorithm']} | {r['extrapolation']} | {r['feedthrough']} | {step} | "
            f"{_fmt(r['shift_duration_s_rel_error'], True)} | {_fmt(r['friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['clutch_friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['brake_friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['peak_jerk_filtered_m_s3_rel_error'], True)} | "
            + "".join(f"{_fmt(r[f'max_error_{name}'])} | " for name in TRAJECTORIES) +
            f"{_fmt(r['energy_residual_J'])} | {r.get('do_steps', '-')} | {r['wall_time_s']:.1f} |")
    orders = ", ".join(f"{k}: {v:.2f}" for k, v in sorted(study["orders"].items()))
    lines.append("")
    lines.append(f"Energy-residual order (log-log slope over the steps): {orders}")
    return "\n".join(lines)


def plot_study(study: dict, out: Path) -> Path:
    """Errors against the step (log-log), one line per fixed-step configuration, and the variable-step
    rows at their mean accepted step (each point labelled with its step tolerance)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    panels = [("energy_residual_J", "energy residual [J]"),
              ("max_error_motor_speed", f"max motor speed error [{SIGNALS['motor_speed'].unit}]"),
              ("friction_work_J_rel_error", "|friction work error| [1]"),
              ("peak_jerk_filtered_m_s3_rel_error", "|jerk KPI error| [1]")]
    fig = Figure(figsize=(10, 8))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)

    def usable(r, key):
        return r.get(key) is not None and math.isfinite(r[key]) and r[key] != 0

    variable = [r for r in study["rows"] if r["algorithm"] == "variable" and r.get("mean_step_s")]
    for ax, (key, label) in zip(axes.flat, panels):
        for config in CONFIGS:
            pts = [(r["step_size"], abs(r[key])) for r in study["rows"]
                   if (r["algorithm"], r["extrapolation"], r["feedthrough"]) == config and usable(r, key)]
            if pts:
                ax.loglog(*zip(*pts), "o-", label=", ".join(config))
        pts = [(r["mean_step_s"], abs(r[key]), r["step_tolerance"]) for r in variable if usable(r, key)]
        if pts:
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "s--", color="k", mfc="w",
                      label="variable step (mean step; TOL)")
            for x, y, tol in pts:
                ax.annotate(f"{tol:g}", (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
        ax.set_xlabel("communication step [s] (variable: mean accepted step)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    handles = {}
    for ax in axes.flat:                       # one legend for the four panels, below them
        handles.update(zip(*reversed(ax.get_legend_handles_labels())))
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("co-simulated downshift against the monolithic reference")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    path = out / "accuracy.png"
    with replacing(path) as fh:          # whole, never through a link (cosim.output.result_files)
        fig.savefig(fh, format="png", dpi=110)
    return path
