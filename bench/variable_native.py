"""The variable-step master with its Jacobi steps compiled (``native``) or in Python, against
fixed-step Jacobi at 1e-4 s (compiled), on the downshift and on the split oscillator (issue 28 item 4).

    .venv/bin/python bench/variable_native.py [--repeat 3] [--tolerance 1e-3] [--resolution 1e-5]
        [--min-step 1e-4] [--oscillator-only] [--per-do-step]

The runs alternate (fixed, variable Python, variable native) ``--repeat`` times in one process;
each figure is the minimum wall time and the minimum CPU time of the process (``time.process_time``:
less sensitive than the wall time to the load of this shared machine) over the repeats, the range
over the repeats beside it, with the FMU doSteps of every component (rejected steps included). The
downshift's first variable-step run is what ``wetclutch downshift --algorithm variable`` runs: the
system file's settings and the algorithm's defaults (``--tolerance`` alone given to it); the others
use the accuracy study's settings (``wetclutch.accuracy``: base step 1e-5 s, minimum step 1e-4 s,
accepted at the minimum step) with the system file's feedthrough refresh; the oscillator (tests/cfmu_build.py,
C FMUs, 4 s) the variable step's defaults at a base step of 1e-4 s. ``--per-do-step``: instead, the CPU
time of one doStep of each pythonfmu component and its integrator's sub-steps per doStep, in fixed-step
downshifts at 1e-4, 5e-4 and 1e-3 s (what a longer step costs the FMUs).
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import common  # noqa: F401
from common import machine, our_fmus, table


def timed(fn):
    """(wall [s], CPU [s], result) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    r = fn()
    return time.perf_counter() - w, time.process_time() - c, r


def side_by_side(runs: dict, repeat: int) -> dict:
    """{name: [wall times, CPU times, doSteps]} of each ``runs[name]() -> doSteps``, alternating."""
    times = {name: [[], [], None] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            wall, cpu, steps = timed(fn)
            t = times[name]
            t[0].append(wall)
            t[1].append(cpu)
            t[2] = steps
    return times


def downshift(repeat: int, tol: float, resolution: float, min_step: float) -> str:
    from wetclutch.accuracy import fixed_do_steps
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = Path(next(iter(our_fmus().values()))).parent
    opts = {"step_tolerance": tol, "accept_at_min_step": "yes", "min_step": min_step}

    def default():
        run = run_downshift_cosim(fmu_dir=fmu_dir, algorithm="variable", algorithm_options={"step_tolerance": tol},
                                  native=True)
        assert run.result.info["engine"] == "native"
        return run.result.info["algorithm_statistics"]["do_steps_total"]

    def fixed():
        return fixed_do_steps(run_downshift_cosim(step_size=1e-4, fmu_dir=fmu_dir).result.info)

    def variable(native):
        def go():
            run = run_downshift_cosim(step_size=resolution, fmu_dir=fmu_dir, algorithm="variable",
                                      algorithm_options=opts, native=native)
            assert run.result.info["engine"] == ("native" if native else "python")
            return run.result.info["algorithm_statistics"]["do_steps_total"]
        return go
    best = side_by_side({"jacobi 1e-4 s (native)": fixed, f"variable {tol:g}, defaults (native)": default,
                         f"variable {tol:g}, study (python)": variable(False),
                         f"variable {tol:g}, study (native)": variable(True)}, repeat)
    return _table(best, f"downshift, minimum [range] of {repeat} runs; variable defaults: the system file's "
                        f"base step, minimum step two base steps; study: base step {resolution:g} s, minimum step "
                        f"{min_step:g} s")


def oscillator(repeat: int, tol: float) -> str:
    import cfmu_build
    import cosim
    fmus = cfmu_build.build_all(Path(tempfile.mkdtemp(prefix="bench-vn-")) / "cfmus")

    def system():
        return cfmu_build.oscillator_system(fmus, base_step=1e-4, stop_time=4.0)

    def fixed():
        return 2 * cosim.run(system(), record=["M1.x"]).steps

    def variable(native):
        def go():
            r = cosim.run(system(), algorithm="variable", algorithm_options={"step_tolerance": tol}, native=native,
                          record=["M1.x"])
            return r.info["algorithm_statistics"]["do_steps_total"]
        return go
    best = side_by_side({"jacobi 1e-4 s (native)": fixed, f"variable {tol:g} (python)": variable(False),
                         f"variable {tol:g} (native)": variable(True)}, repeat)
    return _table(best, f"split oscillator (C FMUs), 4 s, minimum [range] of {repeat} runs")


def per_do_step(repeat: int) -> str:
    """The minimum over ``repeat`` rounds of each component's CPU time per doStep, by step size."""
    from fmu.component_slave import ComponentSlave
    from wetclutch.cosimulation import run_downshift_cosim
    fmu_dir = Path(next(iter(our_fmus().values()))).parent
    do_step = ComponentSlave.do_step
    calls: dict = {}

    def counted(self, t, h):    # the FMUs run in this interpreter: their slaves are this class
        stats, n0, c0 = self.stepper.stats, self.stepper.stats.n_substeps, time.process_time()
        ok = do_step(self, t, h)
        c = calls.setdefault((self.modelName, round(h, 9)), [0, 0.0, 0])
        c[0], c[1], c[2] = c[0] + 1, c[1] + time.process_time() - c0, c[2] + stats.n_substeps - n0
        return ok
    best: dict = {}
    ComponentSlave.do_step = counted
    try:
        for _ in range(repeat):
            for step in (1e-4, 5e-4, 1e-3):
                calls.clear()
                run_downshift_cosim(step_size=step, fmu_dir=fmu_dir)
                for key, (n, cpu, sub) in calls.items():
                    b = best.setdefault(key, [float("inf"), sub / n])
                    b[0] = min(b[0], 1e6 * cpu / n)
    finally:
        ComponentSlave.do_step = do_step
    rows = [[name, f"{h:g}", f"{us:.1f}", f"{sub:.2f}"] for (name, h), (us, sub) in sorted(best.items())]
    return table(["component", "step [s]", "CPU per doStep [us]", "sub-steps per doStep"], rows,
                 f"fixed-step downshifts, minimum of {repeat} rounds")


def _table(times: dict, title: str) -> str:
    """Per run the minimum [range] of its wall and CPU times and the ratios of the minima to the first run's."""
    w0, c0 = (min(x) for x in times[next(iter(times))][:2])
    rows = [[name, steps, f"{min(w):.3f} [{min(w):.2f}-{max(w):.2f}]", f"{min(w) / w0:.2f}",
             f"{min(c):.3f} [{min(c):.2f}-{max(c):.2f}]", f"{min(c) / c0:.2f}"]
            for name, (w, c, steps) in times.items()]
    return table(["run", "doSteps", "wall [s]", "wall / fixed", "CPU [s]", "CPU / fixed"], rows, title)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--tolerance", type=float, default=1e-3, help="the step tolerance (default: the algorithm's)")
    p.add_argument("--resolution", type=float, default=1e-5, help="the downshift's base step [s]")
    p.add_argument("--min-step", type=float, default=None,
                   help="the downshift's minimum step [s] (default wetclutch.accuracy.VARIABLE_MIN_STEP)")
    p.add_argument("--oscillator-only", action="store_true")
    p.add_argument("--per-do-step", action="store_true", help="the components' cost per doStep by step size")
    a = p.parse_args()
    print(machine())
    if a.per_do_step:
        print(per_do_step(a.repeat))
        return
    print(oscillator(a.repeat, a.tolerance))
    if not a.oscillator_only:
        from wetclutch.accuracy import VARIABLE_MIN_STEP
        print(downshift(a.repeat, a.tolerance, a.resolution, a.min_step or VARIABLE_MIN_STEP))
    print(machine())


if __name__ == "__main__":
    main()
