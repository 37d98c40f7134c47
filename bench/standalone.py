"""The downshift co-simulation on the pythonfmu FMUs against the standalone FMUs (issue 26, item 6:
at least 20x faster), side by side in one run, alternating.

    .venv/bin/python bench/standalone.py [--repeat 3] [--step 1e-4] [--standalone-dir DIR]

* **whole call**: :func:`wetclutch.cosimulation.run_downshift_cosim` (what ``wetclutch downshift
  --fmu-dir DIR`` runs: loading, initialization, the run with the compiled loop, the KPIs) with
  the pythonfmu FMUs of build/fmus and with the standalone FMUs (``build_fmu.py --standalone``,
  default build/fmus-standalone, built when stale at the optimization level of
  $WETCLUTCH_STANDALONE_OPT, default -O2), the two alternating ``--repeat`` times; minimum of each,
  in wall time and in the process's CPU time (``time.process_time``: the in-process FMUs included;
  the steady figure on a shared, loaded machine, where the wall time depends on how the load
  falls on each run);
* **cosim.run**: the master's part of that call (``RunResult.info["wall_time_s"]``: loading the
  FMUs, initialization, the run);
* **stepping loop**: the same, the loop alone (``Execution.step`` after ``prepare`` and
  ``initialize``, the compiled loop where it runs), per base step, in wall and CPU time; the
  whole call's CPU time less the loop's is its **fixed cost** (loading, initialization, the
  result table, the KPIs);
* **per-step split**: one loop of each through bench/fmu_cost.py's timing slaves (the master's
  Python loop: the compiled one does not run subclassed slaves): the time inside the FMUs'
  fmi2DoStep calls and in the slaves' input and output transfers (fmi2SetReal / fmi2GetReal with
  the binding's Python around them), summed over the five FMUs and the vendor vehicle, per base
  step, and the master's own cost = the wall time of that loop minus both. Each timed call
  includes ctypes' and the slave method's Python overhead (about a microsecond), which is most of
  a standalone FMU's doStep there; the compiled loop's time per step (the FMUs' C and the loop
  together) bounds what the standalone FMUs cost in the compiled loop.

The results of the two runs are compared too (the largest difference of a recorded column
relative to its range; tests/wetclutch/test_standalone_downshift.py asserts it <= 1e-9).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import common  # noqa: F401
import numpy as np
from common import machine, now, our_fmus, table


def whole_call(fmu_dir: Path, h: float):
    """(wall s, CPU s, the run) of one whole call."""
    from wetclutch.cosimulation import run_downshift_cosim
    t0, c0 = now(), time.process_time()
    run = run_downshift_cosim(step_size=h, fmu_dir=fmu_dir)
    return now() - t0, time.process_time() - c0, run


def execution(fmu_dir: Path, h: float, **options):
    """The downshift's Execution as the whole call makes it: the system file's settings, the
    scenario's parameters, the recorded columns."""
    from cosim.execution import Execution
    from wetclutch import overrides
    from wetclutch.cosimulation import component_parameters, load_system, record_list
    from wetclutch.signals import cosim_columns
    structure = load_system("downshift", fmu_dir)
    return Execution(structure, step_size=h, algorithm="jacobi", extrapolation="hold", feedthrough="refresh",
                     parameters=component_parameters(structure, overrides.resolved("downshift", None).cosim),
                     record=record_list(structure, cosim_columns("downshift")), **options)


def loop(fmu_dir: Path, h: float):
    """(wall s, CPU s of the stepping loop alone, base steps, engine)."""
    ex = execution(fmu_dir, h)
    ex.prepare()
    ex.initialize()
    t0, c0 = now(), time.process_time()
    ex.step(ex.n_steps)
    dt, cpu = now() - t0, time.process_time() - c0
    steps, engine = ex.k, ex.engine
    ex._finish()
    return dt, cpu, steps, engine


def split(fmu_dir: Path, h: float) -> tuple[float, float, float, int]:
    """(wall s, seconds in doStep, seconds in the inputs' and outputs' set/get, base steps) of the
    stepping loop of one run through bench/fmu_cost.py's timing slaves (the Python loop)."""
    import fmu_cost
    for record in (fmu_cost.TIMES, fmu_cost.CALLS, fmu_cost.STATS):
        record.clear()
    ex = execution(fmu_dir, h, slave_factory=lambda name, path, desc: fmu_cost.TimedSlave(name, path, desc))
    ex.prepare()
    ex.initialize()
    t0 = now()
    ex.step(ex.n_steps)
    wall = now() - t0
    steps = ex.k
    ex._finish()
    step = sum(t for (_, what), t in fmu_cost.TIMES.items() if what == "step")
    io = sum(t for (_, what), t in fmu_cost.TIMES.items() if what == "io")
    return wall, step, io, steps


def worst_difference(ours, theirs) -> float:
    worst = 0.0
    for column in theirs.result.columns:
        a, b = np.asarray(ours.result[column], float), np.asarray(theirs.result[column], float)
        scale = max(float(np.ptp(b)), float(np.max(np.abs(b))) * 1e-12, 1e-300)
        worst = max(worst, float(np.max(np.abs(a - b))) / scale if a.size else 0.0)
    return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--step", type=float, default=1e-4, help="the communication step [s] (default 1e-4)")
    ap.add_argument("--standalone-dir", type=Path, default=None,
                    help="the standalone FMUs (default build/fmus-standalone, built when stale)")
    args = ap.parse_args(argv)
    from fmu.standalone.build import DEFAULT_DIR, ensure_built_standalone
    print(machine())
    dirs = {"pythonfmu": next(iter(our_fmus().values())).parent,
            "standalone": next(iter(ensure_built_standalone(args.standalone_dir or DEFAULT_DIR,
                                                            log=lambda m: print(m, file=sys.stderr)).values())).parent}
    h = args.step
    best = {k: float("inf") for k in dirs}
    best_cpu = {k: float("inf") for k in dirs}
    best_run = {k: float("inf") for k in dirs}
    best_loop = {k: float("inf") for k in dirs}
    best_loop_cpu = {k: float("inf") for k in dirs}
    runs, info = {}, {}
    for r in range(args.repeat):                          # alternating: the shared machine's load drifts
        for kind, d in dirs.items():
            dt, cpu, runs[kind] = whole_call(d, h)
            best[kind] = min(best[kind], dt)
            best_cpu[kind] = min(best_cpu[kind], cpu)
            best_run[kind] = min(best_run[kind], runs[kind].result.info["wall_time_s"])
            dt_loop, cpu_loop, steps, engine = loop(d, h)
            best_loop[kind] = min(best_loop[kind], dt_loop)
            best_loop_cpu[kind] = min(best_loop_cpu[kind], cpu_loop)
            info[kind] = (steps, engine)
            print(f"  round {r + 1} {kind}: whole call {dt:.3f} s (CPU {cpu:.3f} s), loop {dt_loop:.3f} s "
                  f"(CPU {cpu_loop:.3f} s, {engine})", file=sys.stderr)
    rows = []
    for kind, d in dirs.items():
        wall, step, io, steps = split(d, h)
        rows.append([kind, info[kind][1], info[kind][0], best[kind], best_cpu[kind], best_run[kind], best_loop[kind],
                     best_loop_cpu[kind], best_cpu[kind] - best_loop_cpu[kind],
                     best_loop[kind] / info[kind][0] * 1e6, wall / steps * 1e6, step / steps * 1e6,
                     io / steps * 1e6, (wall - step - io) / steps * 1e6])
    print(table(["FMUs", "loop engine", "base steps", "whole call s", "whole call CPU s", "cosim.run s", "loop s",
                 "loop CPU s", "fixed CPU s", "loop us/step",
                 "Python loop us/step", "doStep us/step", "set/get us/step", "master us/step"], rows,
                f"downshift co-simulation at h = {h:g} s, minimum of {args.repeat} alternating runs"))
    print(f"\nstandalone speed-up: whole call {best['pythonfmu'] / best['standalone']:.1f}x "
          f"(CPU time {best_cpu['pythonfmu'] / best_cpu['standalone']:.1f}x), "
          f"cosim.run {best_run['pythonfmu'] / best_run['standalone']:.1f}x, "
          f"stepping loop {best_loop['pythonfmu'] / best_loop['standalone']:.1f}x "
          f"(CPU time {best_loop_cpu['pythonfmu'] / best_loop_cpu['standalone']:.1f}x), doStep in the Python loop "
          f"{rows[0][11] / rows[1][11]:.1f}x (issue 26 item 6 asks >= 20x)")
    print(f"largest difference of a recorded column, relative to its range: "
          f"{worst_difference(runs['standalone'], runs['pythonfmu']):.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
