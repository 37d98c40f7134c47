"""The ``cosim`` command: ``cosim info FMU``, ``cosim validate SYSTEM``, ``cosim run SYSTEM``.

``SYSTEM`` is a ``.ssp`` archive, a folder holding ``SystemStructure.ssd``, or an ``.ssd`` file.
Exit status: 0 success, 1 a failed check or run (the message names component, variable and time),
2 a usage error.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from datetime import datetime
from pathlib import Path

from .algorithms import DEFAULT_REFRESH_SWEEPS, DEFAULT_REFRESH_TOLERANCE
from .native import ENGINES

__all__ = ["main", "build_parser"]


def _params(items) -> dict[str, str]:
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise SystemExit(f"cosim: error: --param {item!r}: expected COMPONENT.VARIABLE=VALUE")
        out[key.strip()] = value.strip()
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="Fixed-step FMI 2.0 Co-Simulation master (FMPy underneath) for SSP 1.0 systems.",
        epilog="SYSTEM is a .ssp archive, a folder holding SystemStructure.ssd, or a .ssd file. "
               "See docs/cosim.md.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    pi = sub.add_parser("info", help="describe an FMU: capabilities, default experiment, variables",
                        description="Describe an FMU: FMI version, capabilities, default experiment and its "
                                    "variables with causality, type, unit and start value.")
    pi.add_argument("fmu", help="the .fmu file")
    pi.add_argument("--json", action="store_true", help="print JSON")
    pi.add_argument("--causality", action="append",
                    help="only variables of this causality (repeatable: input, output, parameter, local ...)")

    pv = sub.add_parser("validate", help="check a system: files, connections, types, units, parameters",
                        description="Check a system without running it: FMU files, connection endpoints, "
                                    "causality (output to input), types, units (a unit mismatch is reported "
                                    "with the ssc:LinearTransformation that fixes it), parameter bindings, "
                                    "step size hints. Exit status 1 if there are errors.")
    pv.add_argument("system")
    pv.add_argument("--step-size", type=float, help="base step [s] (default: the file's baseStepSize)")
    pv.add_argument("--param", action="append", metavar="COMPONENT.VAR=VALUE", help="parameter override")
    pv.add_argument("--write-fixed", metavar="PATH",
                    help="write a copy of the system with every declared-unit conversion as an explicit "
                         "ssc:LinearTransformation (a folder, an .ssd file or an .ssp archive), e.g. for libcosim")

    pr = sub.add_parser("run", help="run a system and record its time series",
                        description="Run a system with a fixed base step and write timeseries.csv, "
                                    "timeseries.parquet and run.json into the output folder.")
    pr.add_argument("system")
    pr.add_argument("--stop-time", type=float, help="stop time [s] (default: DefaultExperiment stopTime)")
    pr.add_argument("--start-time", type=float, help="start time [s] (default: DefaultExperiment startTime or 0)")
    pr.add_argument("--step-size", type=float, help="base step [s] (default: osp:FixedStepAlgorithm baseStepSize)")
    pr.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), default="jacobi",
                    help="co-simulation algorithm (default jacobi)")
    pr.add_argument("--order", metavar="A,B,...",
                    help="Gauss-Seidel order, every component once (default: topological order of the "
                         "connection graph with the fewest feedback connections, ties in file order)")
    pr.add_argument("--extrapolation", choices=("hold", "linear"), default="hold",
                    help="input extrapolation (default hold; linear: to the middle of the consumer's step)")
    pr.add_argument("--param", action="append", metavar="COMPONENT.VAR=VALUE",
                    help="set a parameter or start value (repeatable; overrides the file's bindings)")
    pr.add_argument("--output", metavar="DIR", help="results folder (default results/<system>-<timestamp>/)")
    pr.add_argument("--record", action="append", metavar="COMPONENT.VAR",
                    help="variable to record (repeatable; COMPONENT.* for all its outputs, * for all "
                         "outputs; default: every connected output)")
    pr.add_argument("--record-every", type=int, default=1, metavar="N", help="record every N base steps (default 1)")
    pr.add_argument("--feedthrough", choices=("none", "refresh"), default="none",
                    help="none: exchange the outputs of the last step, as libcosim does (default); "
                         "refresh: at each communication point re-read the outputs that depend directly "
                         "on inputs after setting those inputs, until consistent (sampled components then "
                         "see the values of their sample instant; algebraic loops are solved)")
    pr.add_argument("--feedthrough-tolerance", type=float, default=DEFAULT_REFRESH_TOLERANCE, metavar="TOL",
                    help="refresh: stop sweeping when no input changes by more than TOL (1 + |u|) "
                         f"(default {DEFAULT_REFRESH_TOLERANCE:g})")
    pr.add_argument("--feedthrough-sweeps", type=int, default=DEFAULT_REFRESH_SWEEPS, metavar="N",
                    help=f"refresh: at most N sweeps per communication point (default {DEFAULT_REFRESH_SWEEPS})")
    pr.add_argument("--initialization", choices=("fixed-point", "libcosim"), default="fixed-point",
                    help="fixed-point: propagate outputs to inputs until nothing changes (default); "
                         "libcosim: exactly as many passes as libcosim makes (for cross-checks)")
    pr.add_argument("--max-init-iterations", type=int, default=100, metavar="N",
                    help="bound of the initialization fixed-point iteration (default 100)")
    pr.add_argument("--isolate", metavar="all|none|COMPONENT,...",
                    help="run these components' FMUs each in its own worker process, so that a crash or a "
                         "hang ends the run with an error and the results up to it (default: the components "
                         "whose SSP annotation wc:Isolation says process=\"true\"; none: no isolation)")
    pr.add_argument("--step-timeout", type=float, metavar="SECONDS",
                    help="time-out of each FMI call of an isolated FMU (default: the annotation's timeout, "
                         "else 60 s)")
    pr.add_argument("--engine", choices=("auto", "native", "python"), default="auto",
                    help="the stepping loop: native, the compiled loop of cosim.native (same results bit for "
                         "bit, much less overhead per FMU step); python, the reference; auto (default): native "
                         "when the extension is built and the run allows it (in-process FMUs, hold "
                         "extrapolation), else python. run.json records the engine that ran")
    pr.add_argument("--no-progress", action="store_true", help="no progress bar")
    pr.add_argument("--verbose", "-v", action="store_true", help="print the order, step multiples and more")
    pr.add_argument("--quiet", "-q", action="store_true", help="only warnings and errors")
    from .sweep import add_sweep_parser
    add_sweep_parser(sub)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    level = logging.WARNING if getattr(args, "quiet", False) else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    root = logging.getLogger("cosim")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False
    from .slave import CosimError
    try:
        if args.command == "info":
            return _info(args)
        if args.command == "validate":
            return _validate(args)
        if args.command == "sweep":
            from .sweep import run_sweep_command
            return run_sweep_command(args)
        return _run(args)
    except CosimError as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return 1
    except ValueError as e:
        print(f"cosim: error: {e}", file=sys.stderr)
        return 2


def _info(args) -> int:
    from .slave import describe_fmu
    d = describe_fmu(args.fmu)
    variables = [v for v in d.variables.values() if not args.causality or v.causality in args.causality]
    if args.json:
        out = {"path": d.path, "model_name": d.model_name, "fmi_version": d.fmi_version, "guid": d.guid,
               "model_identifier": d.model_identifier, "generation_tool": d.generation_tool,
               "description": d.description,
               "default_experiment": {"start": d.default_start, "stop": d.default_stop, "step": d.default_step,
                                      "tolerance": d.default_tolerance},
               "capabilities": {"can_get_set_state": d.can_get_set_state,
                                "can_handle_variable_step": d.can_handle_variable_step,
                                "can_interpolate_inputs": d.can_interpolate_inputs,
                                "max_output_derivative_order": d.max_output_derivative_order,
                                "instantiate_once_per_process": d.instantiate_once_per_process},
               "variables": [{"name": v.name, "vr": v.vr, "type": v.type, "causality": v.causality,
                              "variability": v.variability, "initial": v.initial, "start": v.start,
                              "unit": v.unit.name if v.unit else None, "description": v.description,
                              "depends_on": list(v.depends_on) if v.depends_on is not None else None}
                             for v in variables]}
        print(json.dumps(out, indent=2))
        return 0
    print(f"{Path(d.path).name}: {d.model_name} (FMI {d.fmi_version} Co-Simulation, "
          f"model identifier {d.model_identifier})")
    if d.description:
        print(f"  {d.description}")
    print(f"  generated by: {d.generation_tool or '-'}    guid: {d.guid}")
    caps = [n for n, on in (("get/set state", d.can_get_set_state),
                            ("variable step", d.can_handle_variable_step),
                            ("interpolates inputs", d.can_interpolate_inputs),
                            ("once per process", d.instantiate_once_per_process)) if on]
    print(f"  capabilities: {', '.join(caps) or 'none'}; max output derivative order "
          f"{d.max_output_derivative_order}")
    de = [f"{k}={v:g}" for k, v in (("start", d.default_start), ("stop", d.default_stop),
                                     ("step", d.default_step), ("tolerance", d.default_tolerance)) if v is not None]
    print(f"  default experiment: {', '.join(de) or '-'}")
    rows = [("name", "causality", "variability", "type", "unit", "start", "description")]
    for v in variables:
        desc = v.description or ""
        if v.causality == "output" and v.depends_on:
            desc = (desc + " " if desc else "") + f"[depends on {', '.join(v.depends_on)}]"
        rows.append((v.name, v.causality, v.variability, v.type, v.unit.name if v.unit else "",
                     v.start if v.start is not None else "", desc))
    widths = [max(len(str(r[i])) for r in rows) for i in range(6)]
    print(f"  variables ({len(variables)}):")
    for r in rows:
        print("    " + "  ".join(str(x).ljust(w) for x, w in zip(r[:6], widths)) + "  " + str(r[6]))
    return 0


def _validate(args) -> int:
    from .system import check_system, read_ssp
    system = read_ssp(args.system, validate=True)
    rep = check_system(system, overrides=_params(args.param), base_step=args.step_size)
    print(f"system '{system.name}' ({args.system}): {len(system.components)} components, "
          f"{len(system.connections)} connections")
    for c in system.components:
        d = rep.descriptions.get(c.name)
        m = rep.step_multiples.get(c.name)
        print(f"  component {c.name}: {c.source}" + (f" ({d.model_name})" if d else " (not loaded)")
              + (f", every {m} base step{'s' if m != 1 else ''}" if m else ""))
    de = []
    if system.start_time is not None:
        de.append(f"start {system.start_time:g} s")
    if system.stop_time is not None:
        de.append(f"stop {system.stop_time:g} s")
    if rep.base_step is not None:
        de.append(f"base step {rep.base_step:g} s")
    print(f"  experiment: {', '.join(de) or 'none given'}")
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
    print("valid" if rep.ok else f"{len(rep.errors)} error(s)")
    return 0 if rep.ok else 1


class _Progress:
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


def _run(args) -> int:
    from .execution import Execution
    from .system import read_ssp
    system = read_ssp(args.system)
    output = Path(args.output) if args.output else \
        Path("results") / f"{system.name}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    order = [x.strip() for x in args.order.split(",") if x.strip()] if args.order else None
    if order and args.algorithm != "gauss-seidel":
        print("cosim: note: --order applies to --algorithm gauss-seidel only", file=sys.stderr)
    ex = Execution(system, step_size=args.step_size, start_time=args.start_time, stop_time=args.stop_time,
                   algorithm=args.algorithm, order=order, extrapolation=args.extrapolation,
                   parameters=_params(args.param), output_dir=output, record=args.record,
                   record_every=args.record_every, initialization=args.initialization,
                   feedthrough=args.feedthrough, feedthrough_tolerance=args.feedthrough_tolerance,
                   feedthrough_sweeps=args.feedthrough_sweeps,
                   init_max_iterations=args.max_init_iterations,
                   progress=None if args.no_progress else _Progress(),
                   isolate=args.isolate, step_timeout=args.step_timeout, native=ENGINES[args.engine])
    ex.prepare()
    if args.verbose:
        print(f"algorithm: {ex.algorithm.describe()}, extrapolation {args.extrapolation}, base step "
              f"{ex.h:g} s, {ex.n_steps} steps from {ex.t0:g} s to {ex.t0 + ex.n_steps * ex.h:g} s")
        print(f"stepping loop: {ex.engine}" + (f" ({ex.engine_note})" if ex.engine_note else ""))
        if args.algorithm == "gauss-seidel":
            print(f"order: {', '.join(ex.order)}")
        multiples = {k: v for k, v in ex.multiples.items() if v != 1}
        if multiples:
            print("step multiples: " + ", ".join(f"{k} x{v}" for k, v in multiples.items()))
        print(f"recording {len(ex.record_vars)} variables every {args.record_every} base step(s) into {output}")
        isolated = getattr(ex.slave_factory, "isolated", {})
        if isolated:
            print("isolated (worker processes): " + ", ".join(f"{k} (time-out {v:g} s)" for k, v in isolated.items()))
    result = ex.run(raise_errors=False)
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
