"""The ``wetclutch`` command: run the charging and downshift scenarios and report their KPIs.

    wetclutch downshift --engine monolithic --output results/ds
    wetclutch charging --set bulk_modulus=1.2e8
    wetclutch parameters

Each run writes ``timeseries.csv`` (time and every port and state, units in the
first comment line), ``kpis.json`` (a ``kpis`` object and a ``run`` object
with run time and solver statistics) and PNG plots into ``--output DIR``
(default ``results/<scenario>-<timestamp>/``), and prints the KPI table.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
from pathlib import Path

from blocks import BlockError, SimulationError, nominal_parameters
from blocks.parameters import NOMINAL_FILE

from . import report, scenarios

ENGINES = ("monolithic",)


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
        p.add_argument("--engine", choices=ENGINES, default="monolithic",
                       help="simulation engine (default: %(default)s, the stiff SciPy reference)")
        p.add_argument("--output", "-o", type=Path, metavar="DIR",
                       help="results folder (default: results/<scenario>-<timestamp>/)")
        p.add_argument("--set", dest="overrides", action="append", type=_parse_set, default=[],
                       metavar="NAME=VALUE", help="override a parameter (SI units); repeatable")
        p.add_argument("--rtol", type=float, default=scenarios.REFERENCE_RTOL,
                       help="relative tolerance of the solver (default: %(default)g, MODEL.md 13)")
        p.add_argument("--quiet", "-q", action="store_true", help="print no progress, only the KPI table")
        p.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    sub.add_parser("parameters", help="list the nominal parameter set (SI units)",
                   description=f"List the nominal parameter set read from {NOMINAL_FILE}.")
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
    started = _dt.datetime.now()
    folder = args.output or Path("results") / f"{args.command}-{started:%Y%m%d-%H%M%S}"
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
    return run_scenario(args)


if __name__ == "__main__":
    sys.exit(main())
