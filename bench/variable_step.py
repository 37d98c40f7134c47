"""The variable-step master (``--algorithm variable``) against fixed-step Jacobi: accuracy and cost.

    .venv/bin/python bench/variable_step.py [--oscillator-only] [--tolerances 1e-2,1e-3]
        [--downshift-tolerances 1e-2,1e-3,1e-4,1e-5] [--resolution 1e-5] [--min-step 1e-4]
    .venv/bin/python bench/variable_step.py --defaults [--downshift-tolerances ...] [--min-steps 1e-3,6e-4]

* the split oscillator of tests/cfmu_build.py (4 s, base step 1e-4 s): max error of both positions
  against the analytic solution, accepted and rejected steps, FMU doSteps, wall time;
* the downshift (``run_downshift_cosim(algorithm="variable", step_size=RESOLUTION, ...)``, the
  system file's feedthrough refresh, ``accept_at_min_step = "yes"``, the minimum step of
  ``wetclutch.accuracy.VARIABLE_MIN_STEP`` and, for the first tolerance, the base step as minimum
  step too) against the tight monolithic run (below) and fixed-step
  Jacobi at 1e-4 and 5e-5 s: friction work, shift duration and filtered jerk relative to the
  monolithic run, total FMU doSteps (all components, rejected steps included) and wall time, in one
  process one after the other;
* with ``--defaults`` instead: the downshift as ``--algorithm variable --step-tolerance TOL`` runs it
  (the system file's settings, every other option the algorithm's default), ending at the KPI window
  (``wetclutch.accuracy.END_AT_WINDOW``; the grid follows the tolerance, each row names it), against the
  monolithic run and the fixed-step Jacobi run at the system's base step, and with ``--min-steps`` each
  tolerance again at each minimum step: the tables of docs/accuracy.md, "The default variable-step run,
  converging".

The monolithic run is the tight reference (``wetclutch.scenarios.TIGHT``: its own error is well below the
differences compared; the default reference's is not), kept in build/cache/references between runs.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import common  # noqa: F401
from common import machine, now, our_fmus, table

KPIS = (("friction_work_J", "friction work"), ("shift_duration_s", "shift duration"),
        ("peak_jerk_filtered_m_s3", "filtered jerk"))


def oscillator(tolerances: list[float]) -> str:
    import numpy as np
    import cfmu_build
    import cosim
    fmus = cfmu_build.build_all(Path(tempfile.mkdtemp(prefix="bench-vs-")) / "cfmus")
    rows = []
    for tol in tolerances:
        with tempfile.TemporaryDirectory(prefix="bench-vs-") as tmp:
            t0 = now()
            r = cosim.run(cfmu_build.oscillator_system(fmus, base_step=1e-4, stop_time=4.0), algorithm="variable",
                          algorithm_options={"step_tolerance": tol}, record=["M1.x", "M2.x"], output_dir=tmp)
            wall = now() - t0
            st = json.loads((Path(tmp) / "run.json").read_text())["algorithm_statistics"]
        exact = cfmu_build.oscillator_exact(r.time)
        err = max(np.max(np.abs(r["M1.x"] - exact[:, 0])), np.max(np.abs(r["M2.x"] - exact[:, 2])))
        rows.append([f"{tol:g}", f"{err:.3e}", st["accepted_steps"], st["rejected_steps"], st["do_steps_total"],
                     f"{wall:.2f}"])
    return table(["TOL", "max error", "accepted", "rejected", "doSteps", "wall [s]"], rows,
                 "split oscillator, 4 s, base step 1e-4 s")


def downshift(tolerances: list[float], resolution: float, min_step: float) -> str:
    from wetclutch.accuracy import fixed_do_steps
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = Path(next(iter(our_fmus().values()))).parent
    t0 = now()
    mono = tight_reference()
    rows = [["monolithic", "-", "-", "-", *[f"{mono[k]:.6g}" for k, _ in KPIS], "-", f"{now() - t0:.1f}"]]

    def rel(kp):
        return [f"{100 * (kp[k] - mono[k]) / mono[k]:+.2f} %" for k, _ in KPIS]
    for h in (1e-4, 5e-5):
        t0 = now()
        run = run_downshift_cosim(step_size=h, fmu_dir=fmu_dir)
        rows.append(["jacobi", f"{h:g}", "-", "-", *rel(run.kpis), fixed_do_steps(run.result.info),
                     f"{now() - t0:.1f}"])
    for tol, h_min in [(tolerances[0], resolution)] + [(tol, min_step) for tol in tolerances]:
        with tempfile.TemporaryDirectory(prefix="bench-vs-") as tmp:
            t0 = now()
            run = run_downshift_cosim(step_size=resolution, fmu_dir=fmu_dir, algorithm="variable", output_dir=tmp,
                                      algorithm_options={"step_tolerance": tol, "accept_at_min_step": "yes",
                                                         "min_step": h_min, "resolution": "base"})
            wall = now() - t0
            st = json.loads((Path(tmp) / "run.json").read_text())["algorithm_statistics"]
        rows.append([f"variable {tol:g}", f"{resolution:g}", f"{h_min:g}",
                     f"{st['accepted_steps']}/{st['rejected_steps']}", *rel(run.kpis), st["do_steps_total"],
                     f"{wall:.1f}"])
    return table(["run", "step / resolution [s]", "min step [s]", "accepted/rejected", *[n for _, n in KPIS],
                  "doSteps", "wall [s]"], rows, "downshift against the monolithic run")


def tight_reference() -> dict:
    """The KPIs of the tight monolithic downshift (``wetclutch.scenarios.TIGHT``; from the reference cache)."""
    from wetclutch import reference_cache
    return reference_cache.load_or_run("downshift", tight=True, log=print)[0].kpis


def downshift_defaults(tolerances: list[float], min_steps: list[float]) -> str:
    from wetclutch.accuracy import END_AT_WINDOW, fixed_do_steps
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = Path(next(iter(our_fmus().values()))).parent
    mono = tight_reference()
    t0 = now()
    fixed = run_downshift_cosim(END_AT_WINDOW, fmu_dir=fmu_dir)
    rows = [["jacobi (the system's)", *rel_to(fixed.kpis, mono), "-", fixed_do_steps(fixed.result.info),
             f"{now() - t0:.1f}"]]
    for tol, h_min in [(tol, None) for tol in tolerances] + [(tol, h) for tol in tolerances for h in min_steps]:
        with tempfile.TemporaryDirectory(prefix="bench-vs-") as tmp:
            t0, c0 = now(), time.process_time()
            options = {"step_tolerance": tol, **({"min_step": h_min} if h_min else {})}
            run = run_downshift_cosim(END_AT_WINDOW, fmu_dir=fmu_dir, algorithm="variable", output_dir=tmp,
                                      algorithm_options=options)
            wall, cpu = now() - t0, time.process_time() - c0
            st = json.loads((Path(tmp) / "run.json").read_text())["algorithm_statistics"]
        rows.append([f"variable {tol:g} (grid {run.result.info['base_step']:g} s, min step "
                     f"{'default' if h_min is None else f'{h_min:g} s'})", *rel_to(run.kpis, mono),
                     f"{st['accepted_steps']}/{st['rejected_steps']}", st["do_steps_total"], f"{wall:.1f} / {cpu:.1f}"])
    return table(["run", *[n for _, n in KPIS], "clutch work", "brake work", "accepted/rejected", "doSteps",
                  "wall / CPU [s]"], rows, "default variable-step downshift (the system's base step) against the tight "
                 "monolithic run")


def rel_to(kp: dict, mono: dict) -> list[str]:
    """The KPIs of :data:`KPIS` and the clutch and brake work relative to the monolithic run's."""
    keys = [k for k, _ in KPIS] + ["clutch_friction_work_J", "brake_friction_work_J"]
    return [f"{100 * (kp[k] - mono[k]) / mono[k]:+.4f} %" for k in keys]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--oscillator-only", action="store_true")
    p.add_argument("--defaults", action="store_true", help="only the default variable-step downshift (no option "
                   "but the tolerance) against the monolithic and the system's fixed-step run")
    p.add_argument("--tolerances", default="1e-2,1e-3,1e-4,1e-5")
    p.add_argument("--downshift-tolerances", default="1e-2,1e-3,1e-4,1e-5")
    p.add_argument("--resolution", type=float, default=1e-5, help="the downshift's base step [s]")
    p.add_argument("--min-steps", default="", help="with --defaults: each tolerance again at each of these "
                   "minimum steps [s] (comma-separated)")
    p.add_argument("--min-step", type=float, default=None,
                   help="the downshift's minimum step [s] (default wetclutch.accuracy.VARIABLE_MIN_STEP)")
    a = p.parse_args()
    print(machine())
    if a.defaults:
        print(downshift_defaults([float(x) for x in a.downshift_tolerances.split(",")],
                                 [float(x) for x in a.min_steps.split(",") if x]))
        return
    print(oscillator([float(x) for x in a.tolerances.split(",")]))
    if not a.oscillator_only:
        from wetclutch.accuracy import VARIABLE_MIN_STEP
        print(downshift([float(x) for x in a.downshift_tolerances.split(",")], a.resolution,
                        a.min_step or VARIABLE_MIN_STEP))


if __name__ == "__main__":
    main()
