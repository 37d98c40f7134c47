"""FMU cost: per-doStep wall time of each of our five FMUs inside the co-simulated downshift,
at 1e-4 s and 1e-3 s, with the internal RODAS3 sub-steps and right-hand-side evaluations per
call, with the compiled integrators (``blocks.native``: the HydraulicUnit's own loop, the
generic RODAS3 driver for the others) and with everything in Python (``stepper.native =
False``, the same kernels), measured one after the other in the same process; the results of
both are bit-identical (checked).

    .venv/bin/python bench/fmu_cost.py [--steps 1e-4,1e-3] [--profile]

The FMUs run in-process (FMPy loads them; pythonfmu embeds this interpreter), so the inner
statistics are read from the FMUs' Python objects after the run. "doStep us" is the wall time
of the master's fmi2DoStep call (C front end + pythonfmu + the step); "get/set us" that of
fmi2SetReal and fmi2GetReal (with the feedthrough refresh, several per step).
``--profile`` prints a cProfile of the 1e-4 s run (the FMUs' Python code included).
"""
from __future__ import annotations

import argparse
import gc
import sys
from collections import defaultdict

import common  # noqa: F401
import numpy as np
from common import machine, now, our_fmus, table

from cosim.fmi.slave import FMUSlave

TIMES: dict = defaultdict(float)
CALLS: dict = defaultdict(int)
STATS: dict = {}
PYTHON_ONLY: list = [False]


def _inner(name):
    """The FMU's Python object (ours: a fmu.component_slave.ComponentSlave) by its instance name; only
    the type is looked at first (attribute access on arbitrary objects, e.g. a ctypes library,
    can crash). A freed slave of an earlier run in the same process may not be collected yet
    (reference cycles): collect first, so only live slaves are found."""
    gc.collect()
    for o in gc.get_objects():
        if any(c.__name__ == "ComponentSlave" for c in type(o).__mro__) and o.instance_name == name:
            return o
    return None


class TimedSlave(FMUSlave):
    def exit_initialization_mode(self):
        super().exit_initialization_mode()
        self._inner = _inner(self.name)
        if PYTHON_ONLY[0]:
            self._inner.stepper.native = False
        if self._inner is not None:
            self._stats0 = dict(self._inner.stepper.stats.as_dict())

    def do_step(self, t, h):
        t0 = now()
        ok = super().do_step(t, h)
        TIMES[(self.name, "step")] += now() - t0
        CALLS[(self.name, "step")] += 1
        return ok

    def write_inputs(self):
        t0 = now()
        super().write_inputs()
        TIMES[(self.name, "io")] += now() - t0
        CALLS[(self.name, "io")] += 1

    def read_outputs(self):
        t0 = now()
        super().read_outputs()
        TIMES[(self.name, "io")] += now() - t0
        CALLS[(self.name, "io")] += 1

    def free(self):
        if getattr(self, "_inner", None) is not None:
            s = self._inner.stepper.stats.as_dict()
            STATS[self.name] = {k: v - self._stats0.get(k, 0) for k, v in s.items()}
        super().free()


def run(fmu_dir, h, python_only=False):
    """The downshift through timing slaves (the master's Python loop: the compiled one does not
    run subclassed slaves); (wall s, result, {FMU: figures})."""
    from cosim.execution import Execution
    from wetclutch.cosimulation import DOWNSHIFT_COLUMNS, record_list, load_system
    for record in (TIMES, CALLS, STATS):
        record.clear()
    PYTHON_ONLY[0] = python_only
    structure = load_system("downshift", fmu_dir)
    ex = Execution(structure, step_size=h, feedthrough="refresh", record=record_list(structure, DOWNSHIFT_COLUMNS),
                   slave_factory=lambda name, path, desc: TimedSlave(name, path, desc))
    t0 = now()
    res = ex.run()
    wall = now() - t0
    out = {}
    for name in [c.name for c in structure.components]:
        n = CALLS[(name, "step")]
        st = STATS.get(name, {})
        out[name] = dict(calls=n, step_us=TIMES[(name, "step")] / n * 1e6,
                         io_us=TIMES[(name, "io")] / max(CALLS[(name, "io")], 1) * 1e6,
                         io_per_step=CALLS[(name, "io")] / n,
                         substeps=st.get("n_substeps", float("nan")) / n, rhs=st.get("n_rhs", float("nan")) / n,
                         jac=st.get("n_jacobians", float("nan")) / n)
    return wall, res, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default="1e-4,1e-3")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    print(machine())
    fmus = our_fmus()
    fmu_dir = next(iter(fmus.values())).parent
    rows = []
    for h in [float(s) for s in args.steps.split(",")]:
        wall, res, out = run(fmu_dir, h)
        wall_p, res_p, out_p = run(fmu_dir, h, python_only=True)
        same = all(np.array_equal(res[c], res_p[c], equal_nan=True) for c in res.columns)
        for name, o in out.items():
            p = out_p[name]
            rows.append([f"{h:g}", name, o["calls"], o["step_us"], p["step_us"], p["step_us"] / o["step_us"],
                         o["step_us"] * o["calls"] * 1e-6 / wall, o["substeps"], o["rhs"], o["jac"],
                         o["io_us"], o["io_per_step"]])
        print(f"  h={h:g}: run {wall:.2f} s compiled, {wall_p:.2f} s Python ({res.status}); "
              f"results bit-identical: {same}", file=sys.stderr)
    print(table(["step s", "FMU", "doSteps", "doStep us", "doStep us (Python)", "Python/compiled",
                 "share of run", "sub-steps/call", "RHS/call", "Jacobians/call", "get/set us",
                 "get/set per step"], rows,
                "per-doStep cost inside the co-simulated downshift (feedthrough refresh)"))
    if args.profile:
        import cProfile
        import pstats
        pr = cProfile.Profile()
        pr.enable()
        run(fmu_dir, 1e-4)
        pr.disable()
        pstats.Stats(pr).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
