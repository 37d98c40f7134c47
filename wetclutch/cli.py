"""The ``wetclutch`` command: run the charging and downshift scenarios and report their KPIs.

    wetclutch downshift                      # co-simulation of the five FMUs (the main job)
    wetclutch downshift --engine monolithic  # the stiff SciPy reference
    wetclutch charging --set bulk_modulus=1.2e8
    wetclutch accuracy                       # co-simulation against the reference, by step
    wetclutch parameters

Each run writes into ``--output DIR`` (default ``results/<scenario>-<timestamp>/``) the
time series (``timeseries.csv``; the co-simulation also ``timeseries.parquet`` and the
master's ``run.json``), ``kpis.json`` (a ``kpis`` object and a ``run`` object with run time
and solver statistics) and PNG plots, and prints the KPI table. A co-simulated run also runs
the monolithic reference (unless ``--no-reference``) for the overlay figure and the table's
reference column; it is kept in ``build/cache/references/`` and taken from there while the
model, the parameters and the libraries are unchanged (``wetclutch.reference_cache``;
``--fresh-reference`` runs it anew).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
from pathlib import Path

import cosim
from blocks import BlockError, SimulationError, nominal_parameters
from blocks.parameters import NOMINAL_FILE

from . import accuracy, cosimulation, reference_cache, report, robustness, scenarios, systems

ENGINES = ("cosim", "monolithic")


def _parse_set(text: str) -> tuple[str, float]:
    name, eq, value = text.partition("=")
    if not eq or not name.strip():
        raise argparse.ArgumentTypeError(f"'{text}' is not of the form NAME=VALUE")
    try:
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': value '{value}' is not a number") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wetclutch",
        description="Wet-clutch shift study of a two-speed planetary EV transmission "
                    "(sliding-mode controlled 2->1 downshift, hydraulic charging test).",
        epilog="Parameters: NAME is a key of the nominal set (all blocks using it, see "
               "'wetclutch parameters') or BLOCK.NAME for one block only, e.g. "
               "--set controller.bulk_modulus=1e8 changes the controller's design model but "
               "not the plant.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, helptext in (("downshift", "the complete 2nd-to-1st downshift under the sliding-mode "
                                         "controller (MODEL.md sections 6-12)"),
                           ("charging", "the full-duty step test of the hydraulic unit from rest "
                                        "(MODEL.md section 11)")):
        p = sub.add_parser(name, help=helptext, description=helptext)
        p.add_argument("--engine", choices=ENGINES, default="cosim",
                       help="cosim: the FMUs through the co-simulation master (default); "
                            "monolithic: the stiff SciPy reference")
        p.add_argument("--output", "-o", type=Path, metavar="DIR",
                       help="results folder (default: results/<scenario>-<timestamp>/)")
        p.add_argument("--set", dest="overrides", action="append", type=_parse_set, default=[],
                       metavar="NAME=VALUE", help="override a parameter (SI units); repeatable")
        p.add_argument("--rtol", type=float, default=scenarios.REFERENCE_RTOL,
                       help="monolithic: relative tolerance of the solver (default: %(default)g, MODEL.md 13)")
        p.add_argument("--step-size", type=float, default=cosimulation.DEFAULT_STEP,
                       help="cosim: communication step [s] (default: %(default)g)")
        if name == "downshift":
            p.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), default=cosimulation.DEFAULT_ALGORITHM,
                           help="cosim: master algorithm (default: %(default)s)")
            p.add_argument("--extrapolation", choices=("hold", "linear"), default=cosimulation.DEFAULT_EXTRAPOLATION,
                           help="cosim: input extrapolation of Jacobi (default: %(default)s)")
            p.add_argument("--feedthrough", choices=("refresh", "none"), default=cosimulation.DEFAULT_FEEDTHROUGH,
                           help="cosim: refresh direct-feedthrough outputs at each communication point "
                                "(default: %(default)s; none: plain exchange, as libcosim)")
            p.add_argument("--order", type=lambda s: s.split(","), metavar="A,B,...",
                           help="cosim: Gauss-Seidel order of the components")
            p.add_argument("--system", default="downshift", choices=("downshift", "downshift-native-vehicle"),
                           help="cosim: the SSP system of systems/ (default: %(default)s)")
        p.add_argument("--fmu-dir", type=Path, default=systems.FMU_DIR, metavar="DIR",
                       help="cosim: where the FMUs are built and found (default: build/fmus)")
        p.add_argument("--no-reference", action="store_true",
                       help="cosim: do not run the monolithic reference (no overlay figure)")
        p.add_argument("--fresh-reference", action="store_true",
                       help="cosim: run the monolithic reference anew instead of taking it from "
                            "build/cache/references (kept there while the model, the parameters "
                            "and the libraries are unchanged)")
        p.add_argument("--quiet", "-q", action="store_true", help="print no progress, only the KPI table")
        p.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    sub.add_parser("parameters", help="list the nominal parameter set (SI units)",
                   description=f"List the nominal parameter set read from {NOMINAL_FILE}.")
    acc = sub.add_parser("accuracy", help="co-simulation against the monolithic reference by step, "
                                          "algorithm and extrapolation (docs/accuracy.md)",
                         description="Run the co-simulated downshift for each communication step, with "
                                     "Jacobi (hold and linear) and Gauss-Seidel, and compare its KPIs and "
                                     "trajectories with the monolithic reference.")
    acc.add_argument("--steps", type=lambda s: [float(v) for v in s.split(",")],
                     default=list(accuracy.DEFAULT_STEPS), metavar="H1,H2,...",
                     help="communication steps [s] (default: 1e-3,5e-4,1e-4,5e-5)")
    acc.add_argument("--output", "-o", type=Path, metavar="DIR",
                     help="results folder (default: results/accuracy-<timestamp>/)")
    acc.add_argument("--fmu-dir", type=Path, default=systems.FMU_DIR, metavar="DIR")
    acc.add_argument("--quiet", "-q", action="store_true")
    robustness.add_robustness_parser(sub)
    sysp = sub.add_parser("systems", help="write the SSP files of systems/ anew from wetclutch/systems.py")
    sysp.add_argument("--fmu-dir", type=Path, default=systems.FMU_DIR, metavar="DIR")
    return parser


class _Progress:
    """Prints 't = ... / ... s' to stderr at most every ``every`` seconds of wall time."""

    def __init__(self, label: str, every: float = 2.0):
        self.label, self.every, self.last = label, every, time.perf_counter()

    def __call__(self, t: float, stop: float) -> None:
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(f"[{self.label}] t = {t:.3f} / {stop:.3f} s", file=sys.stderr, flush=True)


def _write_outputs(folder: Path, result, kpi_values: dict, run_info: dict) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if result is not None and len(result):
        result.to_csv(folder / "timeseries.csv")
    payload = {"kpis": scenarios.finite_or_none(kpi_values), "run": run_info}
    (folder / "kpis.json").write_text(json.dumps(payload, indent=2) + "\n")


def run_scenario(args) -> int:
    if args.engine == "monolithic":
        return _run_monolithic(args)
    return _run_cosim(args)


def _folder(args, started) -> Path:
    return args.output or Path("results") / f"{args.command}-{started:%Y%m%d-%H%M%S}"


def _run_monolithic(args) -> int:
    started = _dt.datetime.now()
    folder = _folder(args, started)
    overrides = dict(args.overrides)
    progress = None if args.quiet else _Progress(args.command)
    run_info = {"scenario": args.command, "engine": args.engine, "started": started.isoformat(timespec="seconds"),
                "overrides": overrides, "rtol": args.rtol}
    if not args.quiet:
        print(f"[{args.command}] running on the {args.engine} engine; results in {folder}", file=sys.stderr)
    try:
        run = scenarios.SCENARIOS[args.command](overrides, rtol=args.rtol, progress=progress)
    except SimulationError as exc:
        run_info.update({"status": "failed", "error": str(exc)})
        if exc.result is not None:
            run_info["solver"] = exc.result.stats.as_dict()
        _write_outputs(folder, exc.result, {}, run_info)
        print(f"wetclutch {args.command}: simulation failed: {exc}\n"
              f"the results up to the failure are in {folder}", file=sys.stderr)
        return 1
    except BlockError as exc:
        print(f"wetclutch {args.command}: {exc}", file=sys.stderr)
        return 2
    run_info.update({"status": "ok", "wall_time_s": run.result.stats.wall_time_s,
                     "solver": run.result.stats.as_dict(), "n_samples": len(run.result)})
    _write_outputs(folder, run.result, run.kpis, run_info)
    if not args.no_plots:
        plot = report.plot_downshift if args.command == "downshift" else report.plot_charging
        plot(run.table, folder)
    print(report.format_kpi_table(run.kpis))
    print(f"\nrun time {run.result.stats.wall_time_s:.1f} s; results in {folder}")
    return 0


def _run_cosim(args) -> int:
    started = _dt.datetime.now()
    folder = _folder(args, started)
    overrides = dict(args.overrides)
    log = None if args.quiet else (lambda m: print(f"[{args.command}] {m}", file=sys.stderr, flush=True))
    progress = None if args.quiet else _CosimProgress(args.command)
    config = {"step_size": args.step_size}
    if args.command == "downshift":
        config.update(algorithm=args.algorithm, extrapolation=args.extrapolation, feedthrough=args.feedthrough,
                      order=args.order, system=args.system)
    run_info = {"scenario": args.command, "engine": "cosim", "started": started.isoformat(timespec="seconds"),
                "overrides": overrides, **config}
    if log:
        log(f"co-simulating ({', '.join(f'{k} {v}' for k, v in config.items() if v is not None)}); "
            f"results in {folder}")
    runner = cosimulation.run_downshift_cosim if args.command == "downshift" else cosimulation.run_charging_cosim
    wall0 = time.perf_counter()
    try:
        run = runner(overrides, fmu_dir=args.fmu_dir, output_dir=folder, progress=progress, log=log, **config)
    except BlockError as exc:
        print(f"wetclutch {args.command}: {exc}", file=sys.stderr)
        return 2
    except (cosim.CosimError, FileNotFoundError) as exc:
        run_info.update({"status": "failed", "error": str(exc)})
        _write_outputs(folder, None, {}, run_info)
        print(f"wetclutch {args.command}: co-simulation failed: {exc}\n"
              f"the results up to the failure are in {folder}", file=sys.stderr)
        return 1
    run_info.update({"status": "ok", "master_status": run.result.status, "end_time_s": run.result.end_time,
                     "wall_time_s": time.perf_counter() - wall0, "steps": run.result.steps,
                     "master": run.result.info})
    reference = None
    if not args.no_reference:
        reference, cached = reference_cache.load_or_run(args.command, overrides, fresh=args.fresh_reference,
                                                        log=log)
        run_info["reference_wall_time_s"] = reference.result.stats.wall_time_s
        run_info["reference_from_cache"] = cached
    _write_outputs(folder, None, run.kpis, run_info)
    if not args.no_plots:
        if args.command == "downshift":
            report.plot_downshift(run.table, folder, title="co-simulated downshift")
            if reference is not None:
                report.plot_overlay(run.table, reference.table, folder)
        else:
            report.plot_charging(run.table, folder)
    print(report.format_kpi_table(run.kpis, reference.kpis if reference else None))
    print(f"\nco-simulation {run_info['wall_time_s']:.1f} s ({run.result.status} at "
          f"t = {run.result.end_time:.4f} s); results in {folder}")
    return 0


class _CosimProgress(_Progress):
    """The master reports (fraction, time)."""

    def __call__(self, fraction: float, t: float) -> None:
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(f"[{self.label}] {100 * fraction:5.1f} %  t = {t:.3f} s", file=sys.stderr, flush=True)


def run_accuracy(args) -> int:
    started = _dt.datetime.now()
    folder = args.output or Path("results") / f"accuracy-{started:%Y%m%d-%H%M%S}"
    log = None if args.quiet else (lambda m: print(f"[accuracy] {m}", file=sys.stderr, flush=True))
    study = accuracy.run_study(args.steps, fmu_dir=args.fmu_dir, out_dir=folder, log=log)
    print(accuracy.format_table(study))
    print(f"\nresults in {folder}")
    return 0


def list_parameters() -> int:
    """Print each nominal key, its value and the file's comment (symbol, unit, source)."""
    comments = {}
    for line in NOMINAL_FILE.read_text().splitlines():
        key, eq, rest = line.partition("=")
        if eq and "#" in rest:
            comments[key.strip()] = rest.split("#", 1)[1].strip()
    for key, value in nominal_parameters().items():
        print(f"{key:<30} {value:<12.6g} {comments.get(key, '')}")
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "parameters":
        return list_parameters()
    if args.command == "accuracy":
        return run_accuracy(args)
    if args.command == "robustness":
        return robustness.run_robustness_command(args)
    if args.command == "systems":
        for path in systems.write_systems(fmu_dir=args.fmu_dir):
            print(f"wrote {path}")
        return 0
    return run_scenario(args)


if __name__ == "__main__":
    sys.exit(main())
