"""HydraulicUnit doStep with its sub-steps compiled (blocks/native/hydraulic.c) against the same
FMU class integrating in Python, in one process, on the same input sequence.

    .venv/bin/python bench/hydraulic_native.py [--steps 1e-4,1e-3] [--repeat 3] [--duty-csv FILE]

The FMU class runs in-process (``fmu.hydraulic_unit.HydraulicUnit``, no FMI layer), driven by
fmi2SetReal(duty) / fmi2DoStep / fmi2GetReal(all outputs) per step through the adapter's
``set_real``, ``do_step`` and ``get_real``. The default input sequence (duty 1 for 0.25 s, 0 for
0.3 s, 0.6 for 0.15 s) goes through every contact change of the piston (pack C lift-off, pack B
touch-down with two bounces, pack B lift-off, return onto pack C, lift-off again), with fewer
sub-steps per step than the downshift (long stretches at rest). ``--duty-csv`` replays the
column ``ShiftController.duty_cycle`` of a co-simulated run's ``timeseries.csv`` instead (e.g.
``wetclutch downshift --output DIR --fmu-dir ...``), held from each row to the next. "doStep us"
times do_step alone, "cycle us" set + doStep + get; each the minimum over ``--repeat`` runs,
the two paths alternating. The last column is the largest relative difference of any output
between the paths (0: bit-identical).
"""
from __future__ import annotations

import argparse
import csv
import sys
from bisect import bisect_right

import common  # noqa: F401
from common import machine, now, table

from blocks.library.hydraulic_fast import kernel_for
from fmu.hydraulic_unit import HydraulicUnit

#: (duty cycle [1], duration [s])
SEQUENCE = ((1.0, 0.25), (0.0, 0.3), (0.6, 0.15))
OUTPUTS = ("chamber_pressure", "supply_pressure", "piston_position", "piston_velocity",
           "clutch_normal_force", "brake_normal_force")


class Duty:
    """A piecewise-constant duty cycle [1]: ``values[i]`` from ``starts[i]`` [s] on, until ``end``."""

    def __init__(self, starts: list, values: list, end: float):
        self.starts, self.values, self.end = starts, values, end

    @classmethod
    def of_sequence(cls, sequence) -> "Duty":
        starts, t = [], 0.0
        for _, span in sequence:
            starts.append(t)
            t += span
        return cls(starts, [d for d, _ in sequence], t)

    @classmethod
    def of_csv(cls, path: str, column: str = "ShiftController.duty_cycle") -> "Duty":
        with open(path, newline="") as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
        if not rows or column not in rows[0]:
            raise SystemExit(f"{path} has no column {column}")
        starts = [float(r["time"]) for r in rows]
        return cls(starts, [float(r[column]) for r in rows], starts[-1])

    def at(self, t: float) -> float:
        return self.values[max(bisect_right(self.starts, t + 1e-12) - 1, 0)]


def run(native: bool, h: float, duty: Duty) -> dict:
    """One pass over ``duty`` with steps of h [s]: times [s], statistics, the outputs per step."""
    unit = HydraulicUnit(instance_name="bench", resources=None)
    unit.stepper.set_kernel(kernel_for(unit.flat, unit.stepper.averaged, native=native))
    if native and unit.stepper._native is None:
        raise SystemExit("blocks.native._hydraulic is not built: python setup.py build_ext --inplace")
    vr = {v.name: ref for ref, v in unit.vars.items()}
    vr_duty, outs = [vr["duty_cycle"]], [vr[n] for n in OUTPUTS]
    unit.setup_experiment(0.0)
    unit.enter_initialization_mode()
    unit.set_real(vr_duty, [duty.at(0.0)])
    unit.exit_initialization_mode()
    step_s = cycle_s = 0.0
    rows = []
    for k in range(round(duty.end / h)):
        value = duty.at(k * h)
        t0 = now()
        unit.set_real(vr_duty, [value])
        t1 = now()
        if not unit.do_step(unit.stepper.t, h):
            raise SystemExit(f"doStep failed at t = {unit.stepper.t:g} s")
        t2 = now()
        rows.append(unit.get_real(outs))
        t3 = now()
        step_s += t2 - t1
        cycle_s += t3 - t0
    return {"step_s": step_s, "cycle_s": cycle_s, "stats": unit.stepper.stats, "rows": rows}


def max_rel_diff(a: list, b: list) -> float:
    worst = 0.0
    for ra, rb in zip(a, b):
        for x, y in zip(ra, rb):
            if x != y:
                worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
    return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", default="1e-4,1e-3")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--duty-csv", help="timeseries.csv of a co-simulated run to replay")
    args = ap.parse_args(argv)
    duty = Duty.of_csv(args.duty_csv) if args.duty_csv else Duty.of_sequence(SEQUENCE)
    print(machine())
    rows = []
    for h in [float(s) for s in args.steps.split(",")]:
        best: dict = {}
        for _ in range(args.repeat):
            for native in (True, False):
                res = run(native, h, duty)
                old = best.get(native)
                best[native] = res if old is None else {**res, "step_s": min(old["step_s"], res["step_s"]),
                                                        "cycle_s": min(old["cycle_s"], res["cycle_s"])}
        diff = max_rel_diff(best[True]["rows"], best[False]["rows"])
        for native in (True, False):
            r = best[native]
            n = len(r["rows"])
            st = r["stats"]
            rows.append([f"{h:g}", "native" if native else "Python", n, r["step_s"] / n * 1e6,
                         r["cycle_s"] / n * 1e6, st.n_substeps / n, st.n_rhs / n, st.n_jacobians / n,
                         best[False]["step_s"] / r["step_s"], f"{diff:.3g}"])
        print(f"  h={h:g}: doStep {best[False]['step_s'] / best[True]['step_s']:.1f}x faster natively",
              file=sys.stderr)
    print(table(["step s", "path", "doSteps", "doStep us", "cycle us", "sub-steps/step", "RHS/step",
                 "Jacobians/step", "Python/this doStep", "max rel diff"], rows,
                f"HydraulicUnit in-process: compiled sub-steps vs Python, same inputs "
                f"({args.duty_csv or 'charging, drain, 60 % duty'})"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
