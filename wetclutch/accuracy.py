"""Accuracy study: the co-simulated downshift against the monolithic reference.

For each communication step and master configuration (Jacobi with hold, Jacobi with linear
extrapolation, Gauss-Seidel), the KPI errors, the largest trajectory errors of motor speed,
chamber pressure and piston position, and the co-simulation's energy residual (the energy the
coupling creates or destroys; the monolithic run closes the balance to ~1e-8 J).
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import cosimulation, scenarios

DEFAULT_STEPS = (1e-3, 5e-4, 1e-4, 5e-5)
#: (algorithm, extrapolation, feedthrough); the first is the default of the downshift
CONFIGS = (("jacobi", "hold", "refresh"), ("jacobi", "hold", "none"), ("jacobi", "linear", "refresh"),
           ("gauss-seidel", "hold", "refresh"))
KPI_KEYS = ("shift_duration_s", "friction_work_J", "clutch_friction_work_J", "brake_friction_work_J",
            "peak_jerk_filtered_m_s3")
TRAJECTORIES = {"motor_speed": "rad/s", "chamber_pressure": "Pa", "piston_position": "m"}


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
              out_dir: str | Path | None = None, log: Callable[[str], None] | None = None) -> dict:
    """Run every (configuration, step); write accuracy.json and plots into ``out_dir``."""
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
                run = cosimulation.run_downshift_cosim(step_size=h, algorithm=algorithm, feedthrough=feedthrough,
                                                       extrapolation=extrapolation, fmu_dir=fmu_dir)
                row = {"status": run.result.status, **compare(run.kpis, run.table, ref)}
            except Exception as exc:  # a diverging configuration is a result of the study
                row = {"status": f"failed: {exc}"}
            row.update(algorithm=algorithm, extrapolation=extrapolation, feedthrough=feedthrough, step_size=h,
                       wall_time_s=time.perf_counter() - t0)
            rows.append(row)
    study = {"reference": {k: ref.kpis.get(k) for k in KPI_KEYS + ("energy_residual_J",)},
             "reference_wall_time_s": ref.result.stats.wall_time_s, "rows": rows,
             "orders": energy_orders(rows)}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "accuracy.json").write_text(json.dumps(study, indent=2, default=float) + "\n")
        (out / "accuracy.md").write_text(format_table(study) + "\n")
        plot_study(study, out)
    return study


def energy_orders(rows) -> dict:
    """Log-log slope of the energy residual against the step, per configuration."""
    out = {}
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
    """The study as a Markdown table."""
    head = ("| algorithm | extrapolation | feedthrough | step [s] | shift duration | friction work | clutch work | "
            "brake work | jerk KPI | max motor speed err [rad/s] | max p_c err [Pa] | max x_c err [m] | "
            "energy residual [J] | wall [s] |")
    lines = [head, "|" + "---|" * 14]
    for r in study["rows"]:
        if not r["status"].startswith(("completed", "terminated")):
            lines.append(f"| {r['algorithm']} | {r['extrapolation']} | {r['feedthrough']} | {r['step_size']:g} | "
                         f"{r['status']} |" + " |" * 9)
            continue
        lines.append(
            f"| {r['algorithm']} | {r['extrapolation']} | {r['feedthrough']} | {r['step_size']:g} | "
            f"{_fmt(r['shift_duration_s_rel_error'], True)} | {_fmt(r['friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['clutch_friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['brake_friction_work_J_rel_error'], True)} | "
            f"{_fmt(r['peak_jerk_filtered_m_s3_rel_error'], True)} | {_fmt(r['max_error_motor_speed'])} | "
            f"{_fmt(r['max_error_chamber_pressure'])} | {_fmt(r['max_error_piston_position'])} | "
            f"{_fmt(r['energy_residual_J'])} | {r['wall_time_s']:.1f} |")
    orders = ", ".join(f"{k}: {v:.2f}" for k, v in sorted(study["orders"].items()))
    lines.append("")
    lines.append(f"Energy-residual order (log-log slope over the steps): {orders}")
    return "\n".join(lines)


def plot_study(study: dict, out: Path) -> Path:
    """Errors against the step (log-log), one line per configuration."""
    import matplotlib
    matplotlib.use("Agg")             # files only, whatever the display
    import matplotlib.pyplot as plt
    panels = [("energy_residual_J", "energy residual [J]"),
              ("max_error_motor_speed", "max motor speed error [rad/s]"),
              ("friction_work_J_rel_error", "|friction work error| [1]"),
              ("peak_jerk_filtered_m_s3_rel_error", "|jerk KPI error| [1]")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, (key, label) in zip(axes.flat, panels):
        for config in CONFIGS:
            pts = [(r["step_size"], abs(r[key])) for r in study["rows"]
                   if (r["algorithm"], r["extrapolation"], r["feedthrough"]) == config
                   and r.get(key) is not None and math.isfinite(r[key]) and r[key] != 0]
            if pts:
                ax.loglog(*zip(*pts), "o-", label=", ".join(config))
        ax.set_xlabel("communication step [s]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("co-simulated downshift against the monolithic reference")
    fig.tight_layout()
    path = out / "accuracy.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

