"""The ``cosim`` command: ``cosim info FMU``, ``cosim validate SYSTEM``, ``cosim run SYSTEM``.

``SYSTEM`` is a ``.ssp`` archive, a folder holding ``SystemStructure.ssd``, an ``.ssd`` file, or a
lone ``.fmu``. Exit status (:data:`cosim.lifecycle.EXIT_STATUS_HELP`, shown by ``--help``, the same
for ``wetclutch``): 0 success, 1 a failed check or run (the message names component, variable and
time), 2 a usage error (one line ``cosim: error: ...``), 128 + the signal's number for a run
stopped by SIGINT (130), SIGTERM (143) or SIGHUP (129).
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from pathlib import Path

from .algorithm.registry import add_algorithm_options, algorithm_in_argv
from .cli_info import info_command
from .run_settings import libcosim_cannot_honour, resolve_run_settings, settings_text
from .lifecycle import EXIT_FAILURE, EXIT_STATUS_HELP, EXIT_USAGE, exit_code, run_command
from .fmi.me_limits import OPTIONS as ME_LIMIT_OPTIONS
from .native import ENGINES
from .run_options import add_run_options, execution_keywords, finite_float, given_on_command_line

__all__ = ["main", "build_parser", "TerminalProgress"]

EXPERIMENT_HELP = ("Each of start, stop, base step and tolerance is taken from the command line, else the "
                   "system file (DefaultExperiment, osp:FixedStepAlgorithm baseStepSize, the component's "
                   "tolerance annotation), else the FMUs' DefaultExperiment (the latest startTime, the earliest "
                   "stopTime, the smallest stepSize; each FMU's own tolerance), else start 0 s, the step FMPy would "
                   "sample at (500 to 1000 steps over the run) and the tolerance undefined; the run prints and "
                   "run.json records where each value came from. Without "
                   "connections (a lone FMU) every output is recorded. The run settings (algorithm, order, "
                   "extrapolation, feedthrough with its tolerance and sweeps, initialization and its bound, a "
                   "tolerance for all FMUs) come from the command line, else the system file's wc:RunSettings "
                   "annotation, else the master's defaults; run.json records each with its origin (settings), "
                   "and warns where plain exchange is used by default on outputs with direct feedthrough. "
                   "SIGINT, SIGTERM and SIGHUP stop the run "
                   "at the next base step with its results kept (run.json status interrupted, exit 128 + signal).")
ALLOW_EXTERNAL_HELP = ("let an .ssp archive's components load FMUs from outside the archive (refused by "
                       "default: the archive could run any FMU of this machine)")


#: the run options ``cosim validate`` takes (what its checks of the experiment need), as ``cosim run``
VALIDATE_OPTIONS = ("step_size", "start_time", "stop_time")


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line, ``cosim: error: ...``, exit status 2."""

    def error(self, message):
        self.exit(2, f"cosim: error: {message} (see '{self.prog} --help')\n")


def _timeout(text: str) -> float:
    """An argparse type: a time-out [s], positive and at most :data:`cosim.ssp.ssd_values.MAX_TIMEOUT`."""
    from .ssp.ssd_values import MAX_TIMEOUT
    x = finite_float(True)(text)
    if x > MAX_TIMEOUT:
        raise argparse.ArgumentTypeError(f"{text!r} is more than {MAX_TIMEOUT:g} s")
    return x


def _params(items) -> dict[str, str]:
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise SystemExit(f"cosim: error: --param {item!r}: expected COMPONENT.VARIABLE=VALUE")
        out[key.strip()] = value.strip()
    return out


def build_parser(algorithm: str | None = None) -> argparse.ArgumentParser:
    """The ``cosim`` parser; ``algorithm``: a plug-in named on the command line, whose own options
    are added to ``cosim run`` (the built-in algorithms' always are)."""
    p = _Parser(
        prog="cosim", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Co-simulation master for SSP 1.0 systems and lone FMUs (FMI 2.0 Co-Simulation and Model "
                    "Exchange, FMPy underneath; fixed-step and variable-step algorithms, plug-ins).",
        epilog="SYSTEM is a .ssp archive, a folder holding SystemStructure.ssd, a .ssd file or a lone\n"
               ".fmu. See docs/cosim.md.\n\n" + EXIT_STATUS_HELP)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    pi = sub.add_parser("info", help="describe an FMU (capabilities, default experiment, variables) or a system",
                        description="Describe an FMU: FMI version, capabilities, default experiment and its "
                                    "variables with causality, type, unit and start value; or a system (.ssp, "
                                    "folder, .ssd): its components and the run settings it carries.")
    pi.add_argument("fmu", help="the .fmu file, or a system")
    pi.add_argument("--json", action="store_true", help="print JSON")
    pi.add_argument("--causality", action="append",
                    help="only variables of this causality (repeatable: input, output, parameter, local ...)")

    pv = sub.add_parser("validate", help="check a system: files, connections, types, units, parameters",
                        description="Check a system without running it, with the checks `cosim run` makes "
                                    "before its first step: FMU files, connection endpoints, causality (output "
                                    "to input), types, units (a unit mismatch is reported with the "
                                    "ssc:LinearTransformation that fixes it), parameter bindings, the experiment "
                                    "(a base step and a stop time), step size hints and the sample periods the "
                                    "FMUs declare; an input left unconnected is a warning. Exit status 1 if "
                                    "there are errors.")
    pv.add_argument("system")
    add_run_options(pv, VALIDATE_OPTIONS)         # declared in cosim.run_options, as cosim run's
    pv.add_argument("--param", action="append", metavar="COMPONENT.VAR=VALUE", help="parameter override")
    pv.add_argument("--write-fixed", metavar="PATH",
                    help="write a copy of the system with every declared-unit conversion as an explicit "
                         "ssc:LinearTransformation (a folder, an .ssd file or an .ssp archive), e.g. for libcosim")
    pv.add_argument("--allow-external-sources", action="store_true", help=ALLOW_EXTERNAL_HELP)

    pr = sub.add_parser("run", help="run a system (or a lone FMU) and record its time series",
                        description="Run a system with a fixed base step and write timeseries.csv, "
                                    "timeseries.parquet, run.json and report.html into the output folder.",
                        epilog=EXPERIMENT_HELP)
    pr.add_argument("system")
    # the run's options with a flag (declared in cosim.run_options) and the algorithms' (registry)
    add_run_options(pr, ("step_size", "start_time", "stop_time", "tolerance", "me_max_step", *ME_LIMIT_OPTIONS))
    add_algorithm_options(pr, extra=algorithm)
    pr.add_argument("--param", action="append", metavar="COMPONENT.VAR=VALUE",
                    help="set a parameter or start value (repeatable; overrides the file's bindings)")
    pr.add_argument("--output", metavar="DIR",
                    help="results folder (default: a new results/<system>-<timestamp>[-N]/); a folder holding "
                         "an earlier run's results is refused unless --overwrite")
    pr.add_argument("--overwrite", action="store_true",
                    help="reuse an --output folder that holds an earlier run's results (they are removed first)")
    pr.add_argument("--record", action="append", metavar="COMPONENT.VAR",
                    help="variable to record (repeatable; COMPONENT.* for all its outputs, * for all "
                         "outputs; default: every connected output)")
    add_run_options(pr, ("record_every", "initialization", "init_max_iterations", "init_tolerance"))
    pr.add_argument("--isolate", metavar="all|none|COMPONENT,...",
                    help="run these components' FMUs each in its own worker process, so that a crash or a "
                         "hang ends the run with an error and the results up to it (default: the components "
                         "whose SSP annotation wc:Isolation says process=\"true\"; none: no isolation)")
    pr.add_argument("--interface", metavar="me|cs|any|COMPONENT=me|cs|any,...",
                    help="the FMI interface a component runs with (all components, or per component): me, "
                         "Model Exchange (integrated by the master, CVODE); cs, Co-Simulation; any: "
                         "Co-Simulation if the FMU has it (default: the SSP Component's implementation "
                         "attribute, else any)")
    pr.add_argument("--step-timeout", type=_timeout, metavar="SECONDS",
                    help="time-out of each FMI call of an isolated FMU (default: the annotation's timeout, "
                         "else 60 s)")
    pr.add_argument("--engine", choices=("auto", "native", "python"), default="auto",
                    help="the stepping loop: native, the compiled loop of cosim.native (same results bit for "
                         "bit, much less overhead per FMU step); python, the reference; auto (default): native "
                         "when the extension is built and the run allows it (in-process FMUs, hold "
                         "extrapolation), else python. run.json records the engine that ran")
    pr.add_argument("--allow-external-sources", action="store_true", help=ALLOW_EXTERNAL_HELP)
    add_run_options(pr, ("estimate_error",))
    pr.add_argument("--no-report", action="store_true",
                    help="write no report.html (the page of the run: settings with their origins, every recorded "
                         "variable plotted against time; self-contained, opens offline)")
    pr.add_argument("--no-progress", action="store_true", help="no progress bar")
    pr.add_argument("--verbose", "-v", action="store_true", help="print the order, step multiples and more")
    pr.add_argument("--quiet", "-q", action="store_true", help="only warnings and errors")
    add_plugin_commands(sub)
    return p


#: the entry-point group of further ``cosim`` subcommands: each is a function ``add(subparsers)``
#: adding its parser with ``set_defaults(func=<args -> exit status>)``. ``cosim sweep`` is one
#: (the sweep runner, :mod:`cosim_sweep`, an application of the master: the master never imports it)
COMMANDS_GROUP = "cosim.commands"


def add_plugin_commands(subparsers) -> None:
    """Add the subcommands of the installed distributions' :data:`COMMANDS_GROUP` entry points; one
    that cannot be loaded (a stale installation) is left out with a warning, the others work."""
    from importlib.metadata import entry_points
    for ep in sorted(entry_points(group=COMMANDS_GROUP), key=lambda e: e.name):
        try:
            add = ep.load()
        except Exception as e:      # noqa: BLE001 -- any failure of foreign code: the command goes on
            print(f"cosim: warning: the subcommand '{ep.name}' ({ep.value}) cannot be loaded: {e} (is the "
                  f"installation older than the code? pip install -e .)", file=sys.stderr)
            continue
        add(subparsers)


def main(argv=None) -> int:
    """The ``cosim`` command: its exit status (module docstring); Ctrl-C, SIGTERM or SIGHUP outside
    a run's stepping loop and a closed standard output end it in one line or quietly
    (:func:`cosim.lifecycle.run_command`)."""
    return run_command("cosim", lambda: _main(argv))


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(algorithm_in_argv(argv)).parse_args(argv)
    level = logging.WARNING if getattr(args, "quiet", False) else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    root = logging.getLogger("cosim")
    saved = root.handlers[:], root.level, root.propagate   # given back on return: a caller in process
    root.handlers[:] = [handler]                            # (a test, a notebook) keeps its own logging
    root.setLevel(level)
    root.propagate = False
    try:
        return _command(args)
    finally:
        root.handlers[:], root.level, root.propagate = saved


def _command(args) -> int:
    """The subcommand of ``args``: its exit status; the errors of the master as one line."""
    from .output.outputs import OutputDirError
    from .plugins import PluginError
    from .fmi.slave import CosimError
    try:
        if args.command == "info":
            return info_command(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "run":
            return _run(args)
        return args.func(args)        # a subcommand of an entry point (add_plugin_commands)
    except (OutputDirError, PluginError) as e:     # a usage error: the folder, an algorithm refused
        print(f"cosim: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except CosimError as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return EXIT_FAILURE
    except ValueError as e:               # a usage error: a bad value
        print(f"cosim: error: {e}", file=sys.stderr)
        return EXIT_USAGE


def _validate(args) -> int:
    from .ssp.ssp_read import read_ssp
    from .ssp.system_check import check_run
    system = read_ssp(args.system, validate=True, allow_external_sources=args.allow_external_sources)
    # the checks of `cosim run` before its first step (cosim.execution.Execution.prepare)
    rep, exp = check_run(system, _params(args.param), start=args.start_time, stop=args.stop_time,
                         step=args.step_size, given_by="command line")
    print(f"system '{system.name}' ({args.system}): {len(system.components)} components, "
          f"{len(system.connections)} connections")
    for c in system.components:
        d = rep.descriptions.get(c.name)
        m = rep.step_multiples.get(c.name)
        print(f"  component {c.name}: {c.source}" + (f" ({d.model_name})" if d else " (not loaded)")
              + (f", every {m} base step{'s' if m != 1 else ''}" if m else ""))
    if exp is not None:
        de = [f"{what} {_describe(value, exp.origins[key])}" for what, key, value in
              (("start", "start", exp.start), ("stop", "stop", exp.stop), ("base step", "step", exp.step))
              if value is not None]
        print(f"  experiment: {', '.join(de)}")
    print(f"  run settings: {settings_text(resolve_run_settings(system, {}))}")
    for link in rep.links:
        how = {"ssp": f"LinearTransformation from the file (factor={link.factor!r}, offset={link.offset!r})",
               "units": f"converted by declared units (factor={link.factor!r}, offset={link.offset!r})",
               None: "ok"}[link.origin]
        su = link.src.unit.name if link.src.unit else "-"
        du = link.dst.unit.name if link.dst.unit else "-"
        print(f"  connection {link.name} [{su} -> {du}]: {how}")
    for w in rep.warnings:
        print(f"warning: {w}")
    for n in rep.notes:
        print(f"note: {n}")
    for s in rep.suggestions:
        print(f"unit mismatch: {s}")
    for e in rep.errors:
        print(f"error: {e}")
    if args.write_fixed:
        if not rep.ok:
            print("cosim: not writing --write-fixed: the system has errors", file=sys.stderr)
        else:
            fixed = rep.fixed_system()
            target = Path(args.write_fixed)
            path = fixed.write_ssp(target) if target.suffix.lower() == ".ssp" else fixed.write_ssd(target)
            print(f"wrote {path} with {len(rep.suggestions)} explicit LinearTransformation(s)")
            cannot = libcosim_cannot_honour(fixed.run_settings)
            if cannot:
                print(f"libcosim cannot honour: {'; '.join(cannot)}")
    print("valid" if rep.ok else f"{len(rep.errors)} error(s)")
    return 0 if rep.ok else 1


class TerminalProgress:
    """A progress bar on stderr that shows up once a run has taken more than ``delay`` seconds."""

    def __init__(self, delay: float = 2.0, stream=None):
        self.start = time.perf_counter()
        self.delay = delay
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.shown = False
        self.last_decile = -1

    def __call__(self, fraction: float, t: float) -> None:
        elapsed = time.perf_counter() - self.start
        if elapsed < self.delay and not self.shown:
            return
        self.shown = True
        if self.tty:
            width = 30
            full = int(round(fraction * width))
            eta = elapsed / fraction - elapsed if fraction > 0 else 0.0
            self.stream.write(f"\r[{'#' * full}{'.' * (width - full)}] {fraction * 100:5.1f}%  t = {t:.6g} s  "
                              f"elapsed {elapsed:.0f} s, left ~{eta:.0f} s ")
            if fraction >= 1.0:
                self.stream.write("\n")
            self.stream.flush()
        else:
            decile = int(fraction * 10)
            if decile > self.last_decile:
                self.last_decile = decile
                self.stream.write(f"progress: {fraction * 100:.0f}% (t = {t:.6g} s, {elapsed:.1f} s)\n")
                self.stream.flush()


def _describe(value: float | None, origin: str, unit: str = " s") -> str:
    """``0.001 s (system file)``; a value of the last fallback without its origin."""
    shown = "not defined" if value is None else f"{value:g}{unit}"
    return shown if origin in ("master default", "not defined") else f"{shown} ({origin})"


def _summary(ex) -> None:
    """What the run will do (from its record): the experiment with where each value came from, the
    tolerances, the recorded variables."""
    rec = ex.record
    exp = rec.experiment
    grid = f" on a grid of {rec.base_step:g} s (the algorithm's)" if rec.base_step != exp.step else ""
    print(f"experiment: start {_describe(rec.start_time, exp.origins['start'])}, stop "
          f"{_describe(rec.stop_time, exp.origins['stop'])}, base step {_describe(exp.step, exp.origins['step'])}"
          f"{grid}, {rec.steps} steps")
    tols = rec.tolerances
    if len({v for v in tols.values()}) == 1:
        print(f"tolerance: {_describe(*next(iter(tols.values())), unit='')}")
    else:
        print("tolerance: " + ", ".join(f"{c} {_describe(*v, unit='')}" for c, v in tols.items()))
    print("settings: " + settings_text(rec.settings))      # (its accuracy warnings are logged once, on stderr)
    ts = ex.timeseries
    names = [f"{c}.{v.name}" for c, v in ts.record_vars]
    why = ("as asked" if ts.record_request else
           "every connected output" if rec.check.links else "every output: nothing is connected")
    shown = ", ".join(names[:12]) + (f" and {len(names) - 12} more" if len(names) > 12 else "")
    print(f"recording {len(names)} variable{'s' if len(names) != 1 else ''} ({why}): {shown or '-'}")


def _prepare(args, system, output: Path):
    """The Execution of ``cosim run``, prepared (checks done, slaves created), and its options."""
    from .execution import Execution
    from .algorithm import algorithm_class
    from .algorithm.registry import builtin_options
    from .fmi.interface_choice import apply_interfaces
    apply_interfaces(system, args.interface)
    cls = algorithm_class(args.algorithm, key="--algorithm") if args.algorithm else None
    builtin = builtin_options()
    keywords = execution_keywords()       # the run settings among the options (a plug-in's own: its options)
    own = {o.name: getattr(args, o.name) for o in (cls.options if cls else ()) if o.name not in keywords}
    settings = {name: getattr(args, name) for name in builtin if builtin[name].setting}   # the algorithms' settings
    options = dict(given_on_command_line(args), algorithm=args.algorithm, **settings,
                   parameters=_params(args.param), output_dir=output, record=args.record,
                   progress=None if args.no_progress else TerminalProgress(),
                   isolate=args.isolate, step_timeout=args.step_timeout, native=ENGINES[args.engine],
                   given_by="command line", algorithm_options={k: x for k, x in own.items() if x is not None})
    ex = Execution(system, **options)
    declared = {o.name for o in type(ex.algorithm).options}
    for name in builtin:
        if getattr(args, name, None) is not None and name not in declared:
            print(f"cosim: note: --{name.replace('_', '-')} does not apply to --algorithm {ex.algorithm.name}",
                  file=sys.stderr)
    ex.prepare()
    return ex, options


def _write_report(output: Path, result, name: str) -> None:
    """``report.html`` of the run (:mod:`cosim.output.report_page`); a page that cannot be written is a
    warning, not a failure of the run."""
    from .output.report_page import write_report
    from .output.result_files import refresh_manifest
    try:
        write_report(output, title=f"{name}: {result.status}", series=result.table)
        refresh_manifest(output)              # run.json's files name the page too (what --overwrite removes)
    except (OSError, ValueError) as e:          # a full disk; an unreadable run.json
        print(f"cosim: warning: report.html not written: {getattr(e, 'strerror', None) or e}", file=sys.stderr)


def _run(args) -> int:
    from .output.outputs import claim_results_dir, new_results_dir, release_results_dir
    from .ssp.ssp_read import read_ssp
    system = read_ssp(args.system, validate=True,      # schema problems are warnings, as in cosim validate
                      allow_external_sources=args.allow_external_sources)
    existed = bool(args.output) and Path(args.output).is_dir()
    output = (claim_results_dir(args.output, overwrite=args.overwrite) if args.output
              else new_results_dir("results", system.name))
    try:
        return _run_in(args, system, output, existed)
    finally:
        release_results_dir(output)       # the folder's lock (cosim.output.outputs), held from the claim


def _run_in(args, system, output: Path, existed: bool) -> int:
    """``cosim run`` in the claimed results folder ``output``."""
    from .output.outputs import remove_if_unused
    try:
        ex, options = _prepare(args, system, output)
    except BaseException:
        if not existed:
            remove_if_unused(output)       # nothing ran: no empty results folder is left behind
        raise
    if args.verbose:
        rec = ex.record
        order = rec.algorithm.report()["order"]
        print(f"algorithm: {rec.algorithm.describe()}, extrapolation {rec.settings.values['extrapolation']}, base "
              f"step {rec.base_step:g} s, {rec.steps} steps from {rec.start_time:g} s to {rec.grid.end:g} s")
        print(f"stepping loop: {rec.engine}" + (f" ({rec.engine_note})" if rec.engine_note else ""))
        if order:
            print(f"order: {', '.join(order)}")
        multiples = {k: v for k, v in rec.multiples.items() if v != 1}
        if multiples:
            print("step multiples: " + ", ".join(f"{k} x{v}" for k, v in multiples.items()))
        print(f"recording every {args.record_every} base step(s) into {output}")
        if rec.isolated:
            print("isolated (worker processes): "
                  + ", ".join(f"{k} (time-out {v:g} s)" for k, v in rec.isolated.items()))
        me = [k for k, v in rec.interfaces.items() if v == "ModelExchange"]
        if me:
            print("Model Exchange (integrated by the master with CVODE): " + ", ".join(me))
    if not args.quiet:
        _summary(ex)
    result = ex.run(raise_errors=False)
    if args.estimate_error and result.status in ("completed", "terminated"):
        from .algorithm.error_estimate import estimate_after, print_estimate
        print_estimate(estimate_after(ex, result, options), quiet=args.quiet)
    if not args.no_report:
        _write_report(output, result, system.name)
    if result.status == "interrupted":
        signame = result.info["signal"]
        print(f"cosim: interrupted by {signame} at t = {result.end_time:.9g} s ({result.steps} steps, "
              f"{result.info['rows']} rows); results up to it are in {output}", file=sys.stderr)
        return exit_code(signal.Signals[signame])
    if result.error is not None:
        print(f"cosim: error: {result.error}", file=sys.stderr)
        print(f"cosim: results up to t = {result.end_time:.9g} s are in {output}", file=sys.stderr)
        return 1
    word = "terminated by the FMU" if result.status == "terminated" else "completed"
    if not args.quiet:
        print(f"{word} at t = {result.end_time:.9g} s ({result.steps} steps, {result.info['rows']} rows, "
              f"{result.info['wall_time_s']:.2f} s); results in {output}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
