"""The downshift: co-simulation at 1e-4 s and 1e-3 s against the monolithic reference and
against libcosim running the same SSP, in one run.

    .venv/bin/python bench/downshift.py [--repeat 1] [--no-libcosim]

* monolithic: ``wetclutch.scenarios.run_downshift()``, what ``wetclutch downshift --engine
  monolithic`` runs (SciPy Radau at MODEL.md 13's tolerances, the fixed reference);
* ours: ``wetclutch.cosimulation.run_downshift_cosim(step_size=h)``, the default configuration
  (Jacobi, hold, feedthrough refresh; the whole call: loading, initialization, the run, the KPIs),
  and the stepping loop alone with feedthrough "none" (libcosim's exchange);
* libcosim: the same downshift SSP (its FMUs), Jacobi, no observer, to the end time of our run.

Also prints the friction work and shift duration of each run against the monolithic run.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import common  # noqa: F401
from common import best_of, machine, now, our_fmus, table


def monolithic():
    from wetclutch import scenarios
    t0 = now()
    run = scenarios.run_downshift()
    return now() - t0, run


def cosim_full(fmu_dir: Path, h: float, feedthrough: str = "refresh"):
    from wetclutch.cosimulation import run_downshift_cosim
    t0 = now()
    run = run_downshift_cosim(step_size=h, fmu_dir=fmu_dir, feedthrough=feedthrough)
    return now() - t0, run


def cosim_loop(fmu_dir: Path, h: float, feedthrough: str, end: float):
    """Our stepping loop alone (as libcosim is timed): after loading and initialization."""
    from cosim.execution import Execution
    from wetclutch.cosimulation import load_system
    ex = Execution(load_system("downshift", fmu_dir), step_size=h, stop_time=end, feedthrough=feedthrough,
                   record=["HydraulicUnit.piston_position"])
    ex.prepare()
    ex.initialize()
    t0 = now()
    ex.step(ex.n_steps)
    dt = now() - t0
    ex._finish()
    return dt, ex.k


def libcosim(fmu_dir: Path, h: float, end: float):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from wetclutch.cosimulation import load_system
    log_output_level(CosimLogLevel.ERROR)
    with tempfile.TemporaryDirectory(prefix="bench-ds-") as tmp:
        load_system("downshift", fmu_dir).write_ssd(Path(tmp) / "downshift")
        step_ns = int(round(h * 1e9))
        ex = CosimExecution.from_ssp_file(str(Path(tmp) / "downshift"), step_ns)
        ex.step(1)
        t0 = now()
        ex.simulate_until(int(round(end / h)) * step_ns)
        dt = now() - t0
        t_end = ex.status().current_time * 1e-9
        del ex
    return dt, t_end


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--steps", default="1e-4,1e-3")
    ap.add_argument("--no-libcosim", action="store_true")
    args = ap.parse_args(argv)
    print(machine())
    fmus = our_fmus()
    fmu_dir = next(iter(fmus.values())).parent
    t_mono, ref = best_of(args.repeat, monolithic)
    print(f"  monolithic {t_mono:.2f} s", file=sys.stderr)
    rows, acc = [], []
    for h in [float(s) for s in args.steps.split(",")]:
        t_full, run = best_of(args.repeat, lambda: cosim_full(fmu_dir, h))
        end = run.result.end_time
        t_loop_ref, _ = best_of(args.repeat, lambda: cosim_loop(fmu_dir, h, "refresh", end))
        t_loop_none, _ = best_of(args.repeat, lambda: cosim_loop(fmu_dir, h, "none", end))
        if args.no_libcosim:
            t_lib = float("nan")
        else:
            t_lib, _ = best_of(args.repeat, lambda: libcosim(fmu_dir, h, end))
        steps = round(end / h)
        rows.append([f"{h:g}", steps, t_mono, t_full, t_loop_ref, t_loop_none, t_lib,
                     t_mono / t_full, t_lib / t_loop_none])
        print(f"  h={h:g}: full {t_full:.2f} s, loop refresh {t_loop_ref:.2f}, none {t_loop_none:.2f}, "
              f"libcosim {t_lib:.2f}", file=sys.stderr)
        for key in ("friction_work_J", "shift_duration_s", "peak_jerk_filtered_m_s3"):
            acc.append([f"{h:g}", key, ref.kpis[key], run.kpis[key], run.kpis[key] / ref.kpis[key] - 1.0])
    print(table(["step s", "steps", "monolithic s", "cosim (whole call) s", "loop refresh s", "loop none s",
                 "libcosim loop s", "monolithic/cosim", "libcosim/ours (none)"], rows,
                "downshift wall time (target: monolithic/cosim >= 10 at 1e-4 s)"))
    print(table(["step s", "KPI", "monolithic", "cosim", "relative difference"], acc, "accuracy"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
