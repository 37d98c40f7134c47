"""Robustness of the sliding-mode downshift under model mismatch (docs/robustness.md).

The plant's parameters are varied per component in the co-simulation (the ``downshift`` system)
while the ShiftController keeps its nominal design model:

==============================  =======  ====================================
``HydraulicUnit.bulk_modulus``   +-20 %   oil temperature, entrained air
``HydraulicUnit.valve_flow_area`` +-20 %  valve wear, oil temperature (CdAd)
``Vehicle.road_load_torque``     +-20 %   grade, rolling resistance
``Vehicle.vehicle_mass``         +-10 %   payload
==============================  =======  ====================================

(The Gearset uses none of them.) The runs are a :mod:`cosim_sweep` (the sweep file is written
into the results folder, so ``cosim sweep DIR/robustness.toml`` runs it too); the KPI function of
the sweep is :func:`downshift_sweep_kpis`. :func:`analyse` gives the distributions of friction
work, peak filtered jerk (the primary KPI), shift duration and tracking error, and the
sensitivity of each to each factor: a least-squares fit ``kpi = b0 + sum_i b_i x_i`` over the ok
runs, with ``x_i`` the factor's deviation over its half-range (-1 .. +1), so ``b_i`` is the change
of the KPI from nominal to the factor's upper bound.
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from blocks import nominal_parameters
from cosim.output.result_files import replacing, write_whole
from cosim.lifecycle import EXIT_FAILURE, exit_code
from cosim.run_options import add_run_options

from . import kpis, signals, systems
from .cosimulation import DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION, DEFAULT_STEP

NOMINAL_FREE_TRAVEL = 4.0e-3
KPI_FUNCTION = "wetclutch.robustness:downshift_sweep_kpis"
#: plant parameter -> relative half-range of the study
FACTORS: dict[str, float] = {
    "HydraulicUnit.bulk_modulus": 0.20,
    "HydraulicUnit.valve_flow_area": 0.20,
    "Vehicle.road_load_torque": 0.20,
    "Vehicle.vehicle_mass": 0.10,
}
FACTOR_LABELS = {
    "HydraulicUnit.bulk_modulus": "bulk modulus",
    "HydraulicUnit.valve_flow_area": "valve flow coefficient",
    "Vehicle.road_load_torque": "road load",
    "Vehicle.vehicle_mass": "vehicle mass",
}
#: the KPIs of the study: key -> (label, unit)
STUDY_KPIS: dict[str, tuple[str, str]] = {
    "friction_work_J": ("friction work", "J"),
    "peak_jerk_filtered_m_s3": ("peak jerk, filtered (primary)", "m/s3"),
    "shift_duration_s": ("shift duration", "s"),
    "rms_error_c_rad_s": ("speed tracking error RMS, phase (c)", "rad/s"),
}
#: reported too
EXTRA_KPIS = ("rms_error_a_rad_s", "rms_error_b_position_m", "peak_jerk_with_lock_m_s3", "torque_hole_depth_Nm")
DESIGNS = ("random", "grid", "one-at-a-time")


def downshift_sweep_kpis(table: Mapping[str, Any]) -> dict:
    """The downshift KPIs (:func:`wetclutch.kpis.downshift_kpis`) of a co-simulation table with
    the master's column names (``Gearset.motor_speed``, ...; mapped by
    :func:`wetclutch.signals.cosim_columns` with :func:`wetclutch.kpis.from_prefixed`). The free travel is the table's
    ``HydraulicUnit.free_travel`` when recorded, else the nominal 4 mm; the evaluation window
    that of the nominal controller (lock + end_after_lock)."""
    if "HydraulicUnit.free_travel" in table:
        free_travel = float(np.asarray(table["HydraulicUnit.free_travel"])[0])
    else:
        free_travel = NOMINAL_FREE_TRAVEL
    controller = nominal_parameters()    # the sweeps keep the controller at nominal
    return kpis.downshift_kpis(kpis.from_prefixed(table, signals.cosim_columns("downshift")), free_travel=free_travel,
                               after_lock=controller["end_after_lock"], sample_period=controller["sample_period"])


def record_list() -> list[str]:
    """What the sweep records: every co-simulation column of the downshift's signals
    (:mod:`wetclutch.signals`) and the plant's free travel."""
    return signals.recorded(signals.cosim_columns("downshift")) + ["HydraulicUnit.free_travel"]


def study_sweep(output: str | Path, *, design: str = "random", samples: int = 50, seed: int = 1,
                step_size: float = DEFAULT_STEP, fmu_dir: str | Path | None = None,
                factors: Mapping[str, float] | None = None):
    """The robustness sweep (a :class:`cosim_sweep.Sweep`), its system written into ``output/system``
    with the FMU sources pointing at ``fmu_dir`` (built there if needed), and its sweep file
    written to ``output/robustness.toml``."""
    import cosim_sweep as sw
    from .cosimulation import ensure_fmus, load_system
    if design not in DESIGNS:
        raise ValueError(f"design must be one of {DESIGNS}")
    output = Path(output)
    fmus = ensure_fmus(fmu_dir or systems.FMU_DIR)
    structure = load_system("downshift", Path(next(iter(fmus.values()))).parent)
    system_dir = output / "system"
    structure.write_ssd(system_dir)
    factors = dict(factors or FACTORS)
    if design == "random":
        fac = {k: {"distribution": "uniform", "low": -r, "high": r, "relative": True} for k, r in factors.items()}
    elif design == "grid":
        fac = {k: {"values": [-r, 0.0, r], "relative": True} for k, r in factors.items()}
    else:
        fac = {k: {"values": [-r, r], "relative": True} for k, r in factors.items()}
    sweep = sw.Sweep.from_dict({
        "name": "downshift-robustness",
        "system": str((system_dir / "SystemStructure.ssd").resolve()),
        "kpi": KPI_FUNCTION,
        "record": record_list(),
        # the feedthrough refresh: the system file's run settings (wc:RunSettings)
        "run": {"step_size": float(step_size), "algorithm": DEFAULT_ALGORITHM, "extrapolation": DEFAULT_EXTRAPOLATION},
        "design": {"kind": design, "samples": int(samples) if design == "random" else 0, "seed": int(seed),
                   "centre": True},
        "factors": fac,
    })
    sw.write_sweep(sweep, output / "robustness.toml")
    return sweep


# ---------------------------------------------------------------------------- analysis
def _values(rows: list[dict], key: str) -> np.ndarray:
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])


def analyse(rows: list[dict], nominal: Mapping[str, float], factors: Mapping[str, float] | None = None) -> dict:
    """Statistics and sensitivities of the study KPIs over the ok runs (see the module docstring).

    ``rows``: the sweep's results (``ResultStore.rows()``); ``nominal``: the nominal value of each
    factor; ``factors``: its relative half-range."""
    factors = dict(factors or FACTORS)
    ok = [r for r in rows if r["status"] == "ok"]
    names = list(factors)
    x = (np.column_stack([(_values(ok, f) / nominal[f] - 1.0) / factors[f] for f in names]) if ok
         else np.zeros((0, len(names))))
    centre = [i for i in range(len(ok)) if np.all(np.abs(x[i]) < 1e-9)]
    out = {"runs": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
           "failures": [{"run_id": r["run_id"], "error": r["error"]} for r in rows if r["status"] != "ok"],
           "shift_completed": int(sum(bool(r.get("shift_completed")) for r in ok)),
           "tie_up": int(sum(bool(r.get("tie_up")) for r in ok)), "kpis": {}}
    for key in list(STUDY_KPIS) + list(EXTRA_KPIS):
        y = _values(ok, key)
        good = np.isfinite(y)
        entry: dict[str, Any] = {"n": int(good.sum())}
        if good.sum() == 0:
            out["kpis"][key] = entry
            continue
        yg = y[good]
        nom = float(y[centre[0]]) if centre and math.isfinite(y[centre[0]]) else None
        entry.update({"nominal": nom, "mean": float(np.mean(yg)),
                      "std": float(np.std(yg, ddof=1)) if yg.size > 1 else 0.0,
                      "min": float(np.min(yg)), "p05": float(np.percentile(yg, 5)), "median": float(np.median(yg)),
                      "p95": float(np.percentile(yg, 95)), "max": float(np.max(yg))})
        if good.sum() > len(names) + 1:
            a = np.column_stack([np.ones(good.sum()), x[good]])
            coef, *_ = np.linalg.lstsq(a, yg, rcond=None)
            fit = a @ coef
            ss = float(np.sum((yg - yg.mean()) ** 2))
            ref = nom if nom else float(coef[0])
            entry["fit_intercept"] = float(coef[0])
            entry["r2"] = 1.0 - float(np.sum((yg - fit) ** 2)) / ss if ss > 0 else 1.0
            entry["sensitivity"] = {f: float(b) for f, b in zip(names, coef[1:])}
            entry["sensitivity_percent"] = {f: 100.0 * float(b) / ref for f, b in zip(names, coef[1:])} if ref else None
            entry["most_sensitive_to"] = names[int(np.argmax(np.abs(coef[1:])))]
        out["kpis"][key] = entry
    shares = {f: 0.0 for f in names}
    n = 0
    for key in STUDY_KPIS:
        s = out["kpis"].get(key, {}).get("sensitivity")
        if s:
            total = sum(abs(v) for v in s.values()) or 1.0
            for f in names:
                shares[f] += abs(s[f]) / total
            n += 1
    out["overall_share"] = {f: v / n for f, v in shares.items()} if n else None
    out["most_sensitive_overall"] = max(shares, key=shares.get) if n else None
    return out


def plot(rows: list[dict], summary: Mapping, nominal: Mapping[str, float], folder: str | Path,
         factors: Mapping[str, float] | None = None) -> list[Path]:
    """distributions.png (histograms), sensitivity.png (the fitted effects), scatter.png (KPI vs factor)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    factors = dict(factors or FACTORS)
    folder = Path(folder)
    ok = [r for r in rows if r["status"] == "ok"]
    keys = list(STUDY_KPIS)
    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, key in zip(axes.flat, keys):
        y = _values(ok, key)
        y = y[np.isfinite(y)]
        label, unit = STUDY_KPIS[key]
        ax.hist(y, bins=max(5, min(20, y.size // 3 or 5)), color="tab:blue", alpha=0.8)
        nom = summary["kpis"][key].get("nominal")
        if nom is not None:
            ax.axvline(nom, color="k", ls="--", label="nominal plant")
            ax.legend(fontsize=8)
        ax.set_xlabel(f"{label} [{unit}]")
        ax.set_ylabel("runs")
    fig.suptitle(f"Downshift under plant mismatch: {len(ok)} runs (controller at nominal)")
    fig.tight_layout()
    paths.append(folder / "distributions.png")
    with replacing(paths[-1]) as fh:     # whole, never through a link (cosim.output.result_files)
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    names = list(factors)
    for ax, key in zip(axes.flat, keys):
        s = summary["kpis"][key].get("sensitivity_percent") or {}
        vals = [s.get(f, 0.0) for f in names]
        ax.barh([f"{FACTOR_LABELS.get(f, f)} (+{100 * factors[f]:.0f} %)" for f in names], vals,
                color=["tab:red" if v > 0 else "tab:green" for v in vals])
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(STUDY_KPIS[key][0], fontsize=10)
        ax.set_xlabel("change at the upper bound [%]")
    fig.tight_layout()
    paths.append(folder / "sensitivity.png")
    with replacing(paths[-1]) as fh:     # whole, never through a link (cosim.output.result_files)
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(len(keys), len(names), figsize=(3 * len(names), 2.4 * len(keys)), squeeze=False)
    for i, key in enumerate(keys):
        y = _values(ok, key)
        for j, f in enumerate(names):
            ax = axes[i][j]
            ax.plot(100 * (_values(ok, f) / nominal[f] - 1.0), y, ".", ms=4)
            if i == len(keys) - 1:
                ax.set_xlabel(f"{FACTOR_LABELS.get(f, f)} [% of nominal]", fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{STUDY_KPIS[key][0].split(',')[0]} [{STUDY_KPIS[key][1]}]", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    paths.append(folder / "scatter.png")
    with replacing(paths[-1]) as fh:     # whole, never through a link (cosim.output.result_files)
        fig.savefig(fh, format="png", dpi=100)
    plt.close(fig)
    return paths


def report_markdown(summary: Mapping, factors: Mapping[str, float] | None = None) -> str:
    """The summary as Markdown tables."""
    factors = dict(factors or FACTORS)
    names = list(factors)
    lines = [f"{summary['ok']} of {summary['runs']} runs ok ({summary['failed']} failed); shift completed in "
             f"{summary['shift_completed']}, tie-up in {summary['tie_up']}.", "",
             "| KPI | nominal plant | mean | std | min | 5 % | median | 95 % | max |",
             "|---|---|---|---|---|---|---|---|---|"]

    def g(v):
        return "-" if v is None else f"{v:.4g}"
    for key in list(STUDY_KPIS) + list(EXTRA_KPIS):
        e = summary["kpis"].get(key, {})
        label = STUDY_KPIS.get(key, (key, ""))
        name = f"{label[0]} [{label[1]}] (`{key}`)" if key in STUDY_KPIS else f"`{key}`"
        stats = ("nominal", "mean", "std", "min", "p05", "median", "p95", "max")
        lines.append(f"| {name} | " + " | ".join(g(e.get(k)) for k in stats) + " |")
    lines += ["", "Change of each KPI from the nominal plant at the factor's upper bound, in % of the nominal "
                  "value (least-squares fit over the runs; R2 its coefficient of determination):", "",
              "| KPI | " + " | ".join(f"{FACTOR_LABELS.get(f, f)} +{100 * factors[f]:.0f} %" for f in names)
              + " | R2 | most sensitive to |",
              "|---|" + "---|" * (len(names) + 2)]
    for key in list(STUDY_KPIS) + list(EXTRA_KPIS):
        e = summary["kpis"].get(key, {})
        s = e.get("sensitivity_percent")
        if not s:
            continue
        lines.append(f"| `{key}` | " + " | ".join(f"{s[f]:+.2f}" for f in names) +
                     f" | {e['r2']:.3f} | {FACTOR_LABELS.get(e['most_sensitive_to'], e['most_sensitive_to'])} |")
    if summary.get("overall_share"):
        lines += ["", "Share of the fitted effects over the four study KPIs: " +
                  ", ".join(f"{FACTOR_LABELS.get(f, f)} {100 * v:.0f} %" for f, v in
                            sorted(summary["overall_share"].items(), key=lambda kv: -kv[1])) +
                  f"; most sensitive overall: **{FACTOR_LABELS.get(summary['most_sensitive_overall'])}**."]
    return "\n".join(lines) + "\n"


def nominal_values(sweep) -> dict[str, float]:
    from cosim.ssp.ssp_read import read_ssp
    system = read_ssp(sweep.system)
    return {f.name: sweep.nominal(f.name, system) for f in sweep.factors}


def analyse_folder(output: str | Path, sweep=None) -> dict:
    """Read ``output/results.parquet`` (and parts), analyse, plot; write summary.json and report.md."""
    import cosim_sweep as sw
    output = Path(output)
    if sweep is None:
        sweep = sw.read_sweep(output / "robustness.toml")
    factors = {f.name: (f.high if f.distribution else max(abs(v) for v in f.values)) for f in sweep.factors}
    nominal = nominal_values(sweep)
    wanted = {t["run_id"] for t in sweep.tasks()}
    rows = [r for r in sw.ResultStore(output).rows() if r["run_id"] in wanted]
    summary = analyse(rows, nominal, factors)
    summary["design"] = {"kind": sweep.design, "samples": sweep.samples, "seed": sweep.seed,
                         "step_size": sweep.run.get("step_size"), "factors": factors, "nominal": nominal}
    write_whole(output / "summary.json", json.dumps(summary, indent=1) + "\n")
    plot(rows, summary, nominal, output, factors)
    write_whole(output / "report.md", report_markdown(summary, factors))
    return summary


# ---------------------------------------------------------------------------- CLI
def add_robustness_parser(subparsers) -> argparse.ArgumentParser:
    """The ``robustness`` subcommand of ``wetclutch``."""
    p = subparsers.add_parser("robustness", help="the downshift under +-20 %% bulk modulus, valve flow, road load, "
                                                  "+-10 %% mass, controller at nominal (a cosim sweep)",
                              description="Robustness study of the sliding-mode downshift under plant mismatch "
                                          "(docs/robustness.md). Runs a cosim sweep (resumable) and writes "
                                          "report.md, summary.json and plots into the output folder.")
    p.add_argument("--design", choices=DESIGNS, default="random",
                   help="random: uniform samples in the ranges (default); grid: 3 levels of each factor (81 runs); "
                        "one-at-a-time: each factor at its bounds (9 runs); all with the nominal plant")
    p.add_argument("--samples", type=int, default=50, help="random: number of samples (default: %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="random: seed (default: %(default)s)")
    add_run_options(p, ("step_size",), defaults={"step_size": DEFAULT_STEP})     # declared in cosim.run_options
    p.add_argument("--output", "-o", type=Path, metavar="DIR",
                   help="results folder (default: results/robustness-<design>-<step>/; the same folder resumes)")
    p.add_argument("--fmu-dir", type=Path, help="where the FMUs are built (default: build/fmus)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", "-j", type=int, help="local worker processes (default: the CPU count)")
    p.add_argument("--analyse-only", action="store_true", help="only analyse the results already in the folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_robustness_command)
    return p


def run_robustness_command(args) -> int:
    import logging
    import cosim_sweep as sw
    logging.getLogger("distributed").setLevel(logging.WARNING)
    samples = args.samples if args.design == "random" else ""
    out = args.output or Path("results") / f"robustness-{args.design}{samples}-h{args.step_size:g}"
    out.mkdir(parents=True, exist_ok=True)
    if args.analyse_only:
        sweep = sw.read_sweep(out / "robustness.toml")
    else:
        sweep = study_sweep(out, design=args.design, samples=args.samples, seed=args.seed, step_size=args.step_size,
                            fmu_dir=args.fmu_dir)
        try:
            rep = sw.run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers,
                               progress=not args.no_progress)
        except KeyboardInterrupt as e:      # SIGINT; SIGTERM and SIGHUP too (SweepInterrupted): 128 + n
            print("wetclutch robustness: interrupted; run the same command to resume", file=sys.stderr)
            return getattr(e, "exit_status", exit_code(signal.SIGINT))
        except sw.SweepError as e:           # also: the sweep extra (Dask) is not installed
            print(f"wetclutch robustness: error: {e}", file=sys.stderr)
            return EXIT_FAILURE
        print(rep)
    summary = analyse_folder(out, sweep)
    print(report_markdown(summary, {f.name: (f.high if f.distribution else max(abs(v) for v in f.values))
                                    for f in sweep.factors}))
    print(f"wrote {out / 'report.md'}, {out / 'summary.json'}, distributions.png, sensitivity.png, scatter.png")
    return 0


def main(argv=None) -> int:
    """``python -m wetclutch.robustness ...`` (the same as ``wetclutch robustness``)."""
    import sys
    parser = argparse.ArgumentParser(prog="wetclutch")
    sub = parser.add_subparsers(dest="command", required=True)
    add_robustness_parser(sub)
    args = parser.parse_args(["robustness", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    import sys
    sys.exit(main())
