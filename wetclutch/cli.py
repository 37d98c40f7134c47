"""The ``wetclutch`` command: run the charging and downshift scenarios and report their KPIs.

    wetclutch downshift                      # co-simulation of the five FMUs (the main job)
    wetclutch downshift --engine monolithic  # the stiff SciPy reference
    wetclutch charging --set bulk_modulus=1.2e8
    wetclutch accuracy                       # co-simulation against the reference, by step
    wetclutch parameters

Each run writes into ``--output DIR`` (claimed: refused when a file or holding an earlier run's
results, unless ``--overwrite``; default a new ``results/<scenario>-<timestamp>[-N]/``) the time
series (``timeseries.csv``, the header its first line, and ``timeseries.parquet``, units in its
field metadata), ``run.json`` (the master's, or the monolithic solver's; with the units),
``kpis.json`` (a ``kpis`` object and a ``run`` object with run time and solver statistics), PNG
plots and ``report.html`` (one self-contained page: the KPI table, the settings with their origins
and every recorded variable against time, with the reference's: :mod:`cosim.output.report_page`), and
prints the KPI table. A co-simulated run also runs the monolithic reference
(unless ``--no-reference``) for the overlay figure and the table's reference column; it is kept
in ``build/cache/references/`` and taken from there while the model, the parameters and the
libraries are unchanged (``wetclutch.reference_cache``; ``--fresh-reference`` runs it anew). A
monolithic run at the reference's tolerance (``--rtol`` at its default) is that reference: taken
from the same cache (said on stderr, and in ``kpis.json`` and ``run.json``: ``reference_cache``
``hit``; ``wall_time_s`` is the solver's wall time, for a hit the original solve's), else solved
and stored (``stored``); another ``--rtol`` is solved and not kept (``off``, as when the cache cannot
be used: said on stderr).
Usage errors (a bad value, an unknown ``--set`` name, an unusable output folder) are one line
on stderr and exit code 2, before anything runs. Ctrl-C (or SIGTERM, SIGHUP) in any phase (the FMU
build, the co-simulation, the monolithic run or reference, the KPIs and plots) ends the command with
one line and 128 + the signal (130 for Ctrl-C); what was finished stays in the folder and
``kpis.json`` says ``"status": "interrupted"`` with the ``signal`` and the phase
(``interrupted_during``); a monolithic run keeps its rows up to the interruption
(``timeseries.*``, ``run.json`` interrupted). A standard output closed by its reader
(``wetclutch parameters | head -1``) ends it quietly (:func:`cosim.lifecycle.run_command`).
A failed run exits 1, as ``cosim`` (``cosim.lifecycle.EXIT_STATUS_HELP``, in ``--help``).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import math
import signal
import sys
import time
from pathlib import Path

import cosim
from blocks import BlockError, ParameterError, SimulationError
from cosim.lifecycle import exit_code, run_command, signal_of
from blocks.parameters import NOMINAL_FILE, catalog
from cosim.algorithm.registry import add_algorithm_options, algorithm_in_argv, options_of
from cosim.lifecycle import EXIT_FAILURE, EXIT_STATUS_HELP, EXIT_USAGE
from cosim.run_options import add_run_options, execution_keywords
from cosim.output.outputs import claim_results_dir, new_results_dir, release_results_dir
from cosim.output.result_files import refresh_manifest
from fmu.build import BuildError

from . import accuracy, cosimulation, reference_cache, report, results, robustness, scenarios, signals, systems
from . import overrides as override_model

ENGINES = ("cosim", "monolithic")
#: the run options (cosim.run_options) ``downshift`` and ``charging`` take for the co-simulation:
#: the step; the others (times, recording, tolerances) are the system file's, which the KPIs need
RUN_OPTIONS = ("step_size",)

EXAMPLES = """\
examples:
  wetclutch downshift
  wetclutch downshift --set HydraulicUnit.bulk_modulus=1.2e8
  wetclutch downshift --set controller.bulk_modulus=1e8 --no-plots
  wetclutch downshift --engine monolithic --set hydraulics.chamber.bulk_modulus=1.2e8 --no-plots
  wetclutch charging --set bulk_modulus=1.2e8
  wetclutch parameters
"""
PARAMETERS_HELP = """\
parameters (--set NAME=VALUE, SI units, the same meaning in both engines):
  NAME            a key of the nominal set ('wetclutch parameters'): every block or
                  component that uses it, the controller's design model included
  COMPONENT.NAME  one component of the co-simulation: ShiftController, HydraulicUnit,
                  Gearset, Vehicle, Motor; the monolithic run sets the blocks that make it
  BLOCK.NAME      one block or subsystem of the monolithic model: controller, hydraulics,
                  hydraulics.chamber, ..., motor, driveline; the co-simulation sets the FMU
                  parameter that sets exactly those blocks
  HydraulicUnit.bulk_modulus (or hydraulics.bulk_modulus) changes the plant, not the
  controller's design model; controller.bulk_modulus (or ShiftController.bulk_modulus)
  changes the design model only; bulk_modulus changes both. A name is checked before
  anything runs (wetclutch/overrides.py).
"""


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line (exit 2), not the usage text and the error."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parse_set(text: str) -> tuple[str, float]:
    name, eq, value = text.partition("=")
    if not eq or not name.strip():
        raise argparse.ArgumentTypeError(f"'{text}' is not of the form NAME=VALUE")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': value '{value}' is not a number") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"'{text}': value '{value}' is not finite")
    return name.strip(), number


def _positive(text: str) -> float:
    """A finite number > 0 (a step size [s], a tolerance [1])."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"'{text}' must be a finite number > 0")
    return value


def _positives(text: str) -> list[float]:
    return [_positive(v) for v in text.split(",")]


def build_parser(algorithm: str | None = None) -> argparse.ArgumentParser:
    """The ``wetclutch`` parser; ``downshift`` takes the master's algorithms and their options from
    the registry (:mod:`cosim.algorithm.registry`), with those of a plug-in ``algorithm``."""
    parser = _Parser(
        prog="wetclutch", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Wet-clutch shift study of a two-speed planetary EV transmission "
                    "(sliding-mode controlled 2->1 downshift, hydraulic charging test).",
        epilog=EXAMPLES + "\n" + PARAMETERS_HELP + "\n" + EXIT_STATUS_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, helptext in (("downshift", "the complete 2nd-to-1st downshift under the sliding-mode "
                                         "controller (MODEL.md sections 6-12)"),
                           ("charging", "the full-duty step test of the hydraulic unit from rest "
                                        "(MODEL.md section 11)")):
        p = sub.add_parser(name, help=helptext, description=helptext, epilog=PARAMETERS_HELP + "\n" + EXIT_STATUS_HELP,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--engine", choices=ENGINES, default="cosim",
                       help="cosim: the FMUs through the co-simulation master (default); "
                            "monolithic: the stiff SciPy reference")
        p.add_argument("--output", "-o", type=Path, metavar="DIR",
                       help="results folder, created (default: a new results/<scenario>-<timestamp>[-N]/); "
                            "refused when it is a file or holds an earlier run's results, unless --overwrite")
        p.add_argument("--overwrite", action="store_true",
                       help="with --output: remove an earlier run's result files from the folder first")
        p.add_argument("--set", dest="overrides", action="append", type=_parse_set, default=[],
                       metavar="NAME=VALUE", help="override a parameter (SI units); repeatable; NAME below")
        p.add_argument("--rtol", type=_positive, default=scenarios.REFERENCE_RTOL,
                       help="monolithic: relative tolerance of the solver (default: %(default)g, MODEL.md 13: "
                            "the reference, kept in build/cache/references; another value is solved, not kept)")
        # the co-simulation's flags: the run options (cosim.run_options) and the algorithms' (registry)
        add_run_options(p, RUN_OPTIONS, defaults={"step_size": cosimulation.DEFAULT_STEP}, prefix="cosim: ")
        if name == "downshift":
            add_algorithm_options(p, default=cosimulation.DEFAULT_ALGORITHM, extra=algorithm, prefix="cosim: ")
            p.add_argument("--system", default="downshift",
                           choices=[n for n in systems.NAMES if n.startswith("downshift")],
                           help="cosim: the SSP system of systems/ (default: %(default)s)")
        p.add_argument("--fmu-dir", type=Path, default=systems.FMU_DIR, metavar="DIR",
                       help="cosim: where the FMUs are built and found (default: build/fmus)")
        p.add_argument("--no-reference", action="store_true",
                       help="cosim: do not run the monolithic reference (no overlay figure)")
        p.add_argument("--fresh-reference", action="store_true",
                       help="solve the monolithic reference (cosim: the one compared with; monolithic: "
                            "the run itself) anew instead of taking it from build/cache/references, "
                            "and keep it there (kept while the model, the parameters and the libraries "
                            "are unchanged)")
        p.add_argument("--quiet", "-q", action="store_true", help="print no progress, only the KPI table")
        p.add_argument("--no-plots", action="store_true", help="write no PNG plots and no report.html")
    sub.add_parser("parameters", help="list the nominal parameter set (SI units)",
                   description=f"List the nominal parameter set read from {NOMINAL_FILE}.")
    acc = sub.add_parser("accuracy", help="co-simulation against the monolithic reference by step, "
                                          "algorithm and extrapolation (docs/accuracy.md)",
                         description="Run the co-simulated downshift for each communication step, with "
                                     "Jacobi (hold and linear) and Gauss-Seidel, and compare its KPIs and "
                                     "trajectories with the monolithic reference.")
    acc.add_argument("--steps", type=_positives,
                     default=list(accuracy.DEFAULT_STEPS), metavar="H1,H2,...",
                     help="communication steps [s] (default: 1e-3,5e-4,1e-4,5e-5)")
    acc.add_argument("--output", "-o", type=Path, metavar="DIR",
                     help="results folder (default: a new results/accuracy-<timestamp>[-N]/)")
    acc.add_argument("--overwrite", action="store_true",
                     help="with --output: remove an earlier run's result files from the folder first")
    acc.add_argument("--fmu-dir", type=Path, default=systems.FMU_DIR, metavar="DIR")
    acc.add_argument("--quiet", "-q", action="store_true")
    robustness.add_robustness_parser(sub)
    sysp = sub.add_parser("systems", help="write the SSP files of systems/ anew from wetclutch/systems.py")
    sysp.add_argument("--fmu-dir", type=Path, default=systems.CHECKOUT_FMU_DIR, metavar="DIR",
                      help="the FMU folder the files refer to, relative to each file (default: build/fmus)")
    return parser


class _Progress:
    """A progress callback ``(fraction, t)`` (the one signature of blocks.simulate and cosim.run)
    that prints the percentage and the time to stderr at most every ``every`` seconds of wall time."""

    def __init__(self, label: str, every: float = 2.0):
        self.label, self.every, self.last = label, every, time.perf_counter()

    def __call__(self, fraction: float, t: float) -> None:
        now = time.perf_counter()
        if now - self.last >= self.every:
            self.last = now
            print(f"[{self.label}] {100 * fraction:5.1f} %  t = {t:.3f} s", file=sys.stderr, flush=True)


def _usage_error(args, exc) -> int:
    print(f"wetclutch {args.command}: {exc}", file=sys.stderr)
    return EXIT_USAGE


def _interrupted(args, folder: Path, run_info: dict, kpi_values, phase: str, exc: BaseException, kept: str) -> int:
    """A stop signal (``exc``, a KeyboardInterrupt) during ``phase``: ``kpis.json`` marks the run
    interrupted (status, signal, phase) with the KPIs of what finished (``kept`` says what is in
    ``folder``); one line on stderr; 128 + the signal."""
    signum = signal_of(exc)
    name = signal.Signals(signum).name
    run_info.update(status="interrupted", signal=name, interrupted_during=phase)
    results.write_kpis(folder, kpi_values, run_info)
    print(f"wetclutch {args.command}: interrupted by {name} during {phase}; {kept} in {folder} "
          f"(kpis.json status interrupted)", file=sys.stderr, flush=True)
    return exit_code(signum)


def _resolve_overrides(args) -> "override_model.Overrides":
    """The ``--set`` overrides resolved once (:func:`wetclutch.overrides.resolve`), the value every
    later step takes; refused (ParameterError, one line) when an engine of this command cannot apply
    them, before anything runs: the co-simulation's names, and the monolithic model built with them
    (names, and the values' ranges as its blocks, of which the FMUs are made, check them)."""
    overrides = override_model.resolve(args.command, dict(args.overrides))
    if args.engine == "cosim":
        if overrides.refusal("cosim"):
            raise ParameterError(overrides.refusal("cosim"))
        if args.no_reference and overrides.refusal("monolithic"):
            return overrides    # a name of the co-simulation alone and no reference: the FMUs check the values
    scenarios.build(args.command, overrides)
    return overrides


def _claim_folder(args, started: _dt.datetime) -> Path:
    """The results folder: ``--output`` claimed (cosim.output.outputs.claim_results_dir), else a new
    ``results/<command>-<timestamp>[-N]``; OutputDirError (one line) when it cannot be."""
    if args.output is not None:
        return claim_results_dir(args.output, overwrite=args.overwrite)
    return new_results_dir(Path("results"), args.command, now=started)


def run_scenario(args) -> int:
    started = _dt.datetime.now()
    try:
        overrides = _resolve_overrides(args)
        folder = _claim_folder(args, started)
    except (BlockError, cosim.CosimError) as exc:
        return _usage_error(args, exc)
    run_info = {"scenario": args.command, "engine": args.engine, "started": started.isoformat(timespec="seconds"),
                "overrides": dict(overrides.given)}
    try:
        if args.engine == "monolithic":
            return _run_monolithic(args, overrides, folder, run_info)
        return _run_cosim(args, overrides, folder, run_info)
    finally:
        refresh_manifest(folder)          # run.json's files: the plots too (cosim.output.result_files)
        release_results_dir(folder)       # the folder's lock, held from the claim (cosim.output.outputs)


def _monolithic_run(args, overrides: "override_model.Overrides", run_info: dict, log, progress):
    """The monolithic run: at the reference's tolerance (``--rtol`` at its default) the reference cache's,
    solved and stored when it does not hold it or ``--fresh-reference`` (:mod:`wetclutch.reference_cache`);
    at another ``--rtol`` solved, the cache untouched (not the reference: nothing else would read it, and a
    tolerance study times the solver). ``run_info["reference_cache"]``: ``hit``, ``stored`` (solved now, kept)
    or ``off`` (solved, not kept); ``reference_cache_file``: the file that holds it."""
    if args.rtol != scenarios.REFERENCE_RTOL:
        run_info["reference_cache"] = "off"
        return scenarios.SCENARIOS[args.command](overrides, rtol=args.rtol, progress=progress)
    entry = reference_cache.load_or_run_entry(args.command, overrides, fresh=args.fresh_reference, log=log,
                                              progress=progress)
    run_info["reference_cache"] = "hit" if entry.cached else "stored" if entry.path is not None else "off"
    if entry.path is not None:
        run_info["reference_cache_file"] = str(entry.path)
    return entry.run


def _run_monolithic(args, overrides: "override_model.Overrides", folder: Path, run_info: dict) -> int:
    log = None if args.quiet else (lambda m: print(f"[{args.command}] {m}", file=sys.stderr, flush=True))
    progress = None if args.quiet else _Progress(args.command)
    run_info["rtol"] = args.rtol
    if log:
        log(f"running on the {args.engine} engine; results in {folder}")
    try:
        run = _monolithic_run(args, overrides, run_info, log, progress)
    except KeyboardInterrupt as exc:       # blocks.SimulationInterrupted: the rows so far
        partial = getattr(exc, "result", None)
        if partial is not None:
            run_info.update(status="interrupted", signal=signal.Signals(signal_of(exc)).name,
                            interrupted_during="the monolithic run", solver=partial.stats.as_dict())
            results.write_monolithic(folder, partial, run_info)
        kept = (f"the rows up to t = {partial.time[-1]:.4f} s are" if partial is not None and len(partial)
                else "nothing was simulated; the record is")
        return _interrupted(args, folder, run_info, {}, "the monolithic run", exc, kept)
    except SimulationError as exc:
        run_info.update({"status": "failed", "error": str(exc)})
        if exc.result is not None:
            run_info["solver"] = exc.result.stats.as_dict()
        results.write_monolithic(folder, exc.result, run_info)
        results.write_kpis(folder, {}, run_info)
        print(f"wetclutch {args.command}: simulation failed: {exc}\n"
              f"the results up to the failure are in {folder}", file=sys.stderr)
        return EXIT_FAILURE
    run_info.update({"status": "ok", "wall_time_s": run.result.stats.wall_time_s,
                     "solver": run.result.stats.as_dict(), "n_samples": len(run.result)})
    try:
        results.write_monolithic(folder, run.result, run_info)
    except cosim.CosimError as exc:           # RecordingError: disk full, I/O error
        print(f"wetclutch {args.command}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt as exc:
        return _interrupted(args, folder, run_info, run.kpis, "writing the results", exc,
                            "the KPIs (the time series may be partial) are")
    results.write_kpis(folder, run.kpis, run_info)
    if not args.no_plots:
        try:
            if args.command == "downshift":
                report.plot_downshift(run.table, folder, kpis=run.kpis)
            else:
                report.plot_charging(run.table, folder)
            _write_page(args, folder, report.format_kpi_table(run.kpis))
        except KeyboardInterrupt as exc:
            return _interrupted(args, folder, run_info, run.kpis, "the plots", exc, "the results and KPIs are")
    print(report.format_kpi_table(run.kpis))
    taken = " (the solve's; this run taken from the reference cache)" if run_info["reference_cache"] == "hit" else ""
    print(f"\nrun time {run.result.stats.wall_time_s:.1f} s{taken}; results in {folder}")
    return 0


def _write_page(args, folder: Path, kpi_text: str, reference=None, series=None) -> None:
    """``report.html`` beside the plots (:func:`wetclutch.report.write_page`): the KPI table, the run's
    settings and every recorded variable, a co-simulation's with the reference under it; a page that
    cannot be written is a warning."""
    columns = signals.cosim_columns(args.command)
    shown = [columns["motor_speed" if args.command == "downshift" else "chamber_pressure"]] \
        if args.engine == "cosim" else []
    try:
        report.write_page(folder, f"{args.command} ({args.engine})", kpi_text,
                          reference_table=reference.table if reference is not None else None,
                          columns=columns if args.engine == "cosim" else None, visible=shown, series=series)
    except (OSError, ValueError) as exc:        # a full disk; an unreadable run.json
        print(f"wetclutch {args.command}: warning: report.html not written: "
              f"{getattr(exc, 'strerror', None) or exc}", file=sys.stderr)


def _cosim_config(args) -> dict:
    """The keywords of the co-simulation runner from the command line: the run options of
    :data:`RUN_OPTIONS` and, for the downshift, the algorithm with its options as the registry
    declares them (cosim.algorithm.registry): the run settings as keywords (None: the system
    file's), an algorithm's own under ``algorithm_options``; and the system."""
    config = {name: getattr(args, name) for name in RUN_OPTIONS}
    if args.command != "downshift":
        return config
    from cosim.algorithm import BUILTIN, algorithm_class
    declared = options_of(list(BUILTIN.values()) + [algorithm_class(args.algorithm, key="--algorithm")])
    keywords = execution_keywords()       # the run settings among them (a plug-in's own: its options)
    config["algorithm"] = args.algorithm
    config.update({name: getattr(args, name) for name in declared if name in keywords})
    own = {name: getattr(args, name) for name in declared
           if name not in keywords and getattr(args, name, None) is not None}
    if own:
        config["algorithm_options"] = own
    return {**config, "system": args.system}


def _run_cosim(args, overrides: "override_model.Overrides", folder: Path, run_info: dict) -> int:
    log = None if args.quiet else (lambda m: print(f"[{args.command}] {m}", file=sys.stderr, flush=True))
    progress = None if args.quiet else _Progress(args.command)
    runner = cosimulation.run_downshift_cosim if args.command == "downshift" else cosimulation.run_charging_cosim
    try:
        config = _cosim_config(args)
    except (cosim.CosimError, ValueError) as exc:
        return _usage_error(args, exc)
    run_info.update(config)
    if log:
        log(f"co-simulating ({', '.join(f'{k} {v}' for k, v in config.items() if v is not None)}); "
            f"results in {folder}")
    wall0 = time.perf_counter()
    try:
        run = runner(overrides, fmu_dir=args.fmu_dir, output_dir=folder, progress=progress, log=log, **config)
    except BlockError as exc:
        return _usage_error(args, exc)
    except (cosim.CosimError, BuildError, FileNotFoundError) as exc:
        run_info.update({"status": "failed", "error": str(exc)})
        results.write_kpis(folder, {}, run_info)
        print(f"wetclutch {args.command}: co-simulation failed: {exc}\n"
              f"the results up to the failure are in {folder}", file=sys.stderr)
        return EXIT_FAILURE
    except cosim.RunInterrupted as exc:     # SIGINT, SIGTERM, SIGHUP: the master stopped and wrote its files
        name = exc.signal
        run_info.update({"status": "interrupted", "signal": name, "end_time_s": exc.result.end_time})
        results.write_kpis(folder, {}, run_info)
        print(f"wetclutch {args.command}: interrupted by {name} at t = {exc.result.end_time:.4f} s; "
              f"the results up to it are in {folder}", file=sys.stderr)
        return exit_code(signal.Signals[name])
    except KeyboardInterrupt as exc:        # in the FMU build, or a second signal in the master
        kept = ("the co-simulation's rows up to it are" if (folder / "run.json").is_file()
                else "nothing was simulated; the record is")
        return _interrupted(args, folder, run_info, {}, "the FMU build and the co-simulation", exc, kept)
    # the settings the run took (a setting not given is the system file's: None in config)
    run_info.update({k: v for k, v in run.config.items() if run_info.get(k) is None and v is not None})
    run_info.update({"status": "ok", "master_status": run.result.status, "end_time_s": run.result.end_time,
                     "wall_time_s": time.perf_counter() - wall0, "steps": run.result.steps,
                     "master": run.result.info})
    phase = ["the monolithic reference"]
    try:
        reference = _reference_kpis_and_plots(args, overrides, folder, run, run_info, log, phase)
    except KeyboardInterrupt as exc:
        return _interrupted(args, folder, run_info, run.kpis, phase[0], exc, "the co-simulation's results and KPIs are")
    print(report.format_kpi_table(run.kpis, reference.kpis if reference else None))
    stats = run.result.info.get("algorithm_statistics") or {}
    if "accepted_steps" in stats:          # the variable-step master's summary (run.json has the rest)
        print(f"\nvariable steps: {stats['accepted_steps']} accepted ({stats['min_step']:.3g} ... "
              f"{stats['max_step']:.3g} s), {stats['rejected_steps']} rejected, {stats['do_steps_total']} FMU doSteps, "
              f"{len(stats.get('events') or [])} events")
    print(f"\nco-simulation {run_info['wall_time_s']:.1f} s ({run.result.status} at "
          f"t = {run.result.end_time:.4f} s); results in {folder}")
    return 0


def _reference_kpis_and_plots(args, overrides, folder: Path, run, run_info: dict, log, phase: list[str]):
    """After the co-simulation: the monolithic reference (unless ``--no-reference``), ``kpis.json``
    and the plots; the reference run (or None). ``phase[0]`` names the phase in progress, for an
    interruption."""
    reference = None
    if not args.no_reference:
        reference, cached = reference_cache.load_or_run(args.command, overrides, fresh=args.fresh_reference,
                                                        log=log)
        run_info["reference_wall_time_s"] = reference.result.stats.wall_time_s
        run_info["reference_from_cache"] = cached
    phase[0] = "the plots"
    results.write_kpis(folder, run.kpis, run_info)
    if not args.no_plots:
        if args.command == "downshift":
            report.plot_downshift(run.table, folder, title="co-simulated downshift", kpis=run.kpis)
            if reference is not None:
                report.plot_overlay(run.table, reference.table, folder)
        else:
            report.plot_charging(run.table, folder, reference.table if reference is not None else None)
        _write_page(args, folder, report.format_kpi_table(run.kpis, reference.kpis if reference else None),
                    reference, run.result.table)
    return reference


def run_accuracy(args) -> int:
    started = _dt.datetime.now()
    try:
        folder = (claim_results_dir(args.output, overwrite=args.overwrite) if args.output is not None
                  else new_results_dir(Path("results"), "accuracy", now=started))
    except cosim.CosimError as exc:
        return _usage_error(args, exc)
    log = None if args.quiet else (lambda m: print(f"[accuracy] {m}", file=sys.stderr, flush=True))
    try:
        study = accuracy.run_study(args.steps, fmu_dir=args.fmu_dir, out_dir=folder, log=log)
    finally:
        release_results_dir(folder)       # the folder's lock, held from the claim (cosim.output.outputs)
    print(accuracy.format_table(study))
    print(f"\nresults in {folder}")
    return 0


def list_parameters() -> int:
    """Print each catalog key: value and unit (SI), physical range, symbol and source."""
    rows = [f"{'key':<30} {'value':<12} {'unit':<8} {'range':<22} {'symbol':<14} source"]
    for key, e in catalog().items():
        rows.append(f"{key:<30} {e.value:<12.6g} {e.unit:<8} {f'[{e.min:g}, {e.max:g}]':<22} {e.symbol:<14} {e.source}")
    print("\n".join(rows))      # wetclutch parameters | head: run_command ends it quietly
    return 0


def main(argv=None) -> int:
    """The ``wetclutch`` command (module docstring): its exit status is cosim's
    (cosim.lifecycle.EXIT_STATUS_HELP)."""
    return run_command("wetclutch", lambda: _main(argv))


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(algorithm_in_argv(argv)).parse_args(argv)
    return _command(args)


def _command(args) -> int:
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
