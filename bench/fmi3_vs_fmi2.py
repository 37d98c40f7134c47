"""FMI 3.0 against FMI 2.0: the wall time per communication step of each component FMU run
standalone in FMPy on its component-verification inputs (tests/fmu_runs.py: the recorded
monolithic inputs at 1e-4 s; per step: set the inputs, get every output, doStep), FMI 2.0 FMU
(C front end with the value cache) and FMI 3.0 FMU (C front end, no value cache:
fmu/fmi3/front/fmi3_front.c), one after the other in the same process; the outputs are checked
bit-identical.

    .venv/bin/python bench/fmi3_vs_fmi2.py [--repeat 3] [NAME ...]
"""
from __future__ import annotations

import argparse

import common  # noqa: F401
import numpy as np
from common import BUILD, best_of, machine, now, our_fmus, table

import fmu_runs as fr
from test_fmu_fmi3 import run_fmi3

from fmu.build import COMPONENTS
from fmu.fmi3.build import ensure_built_fmi3
from wetclutch import scenarios


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", default=list(COMPONENTS))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    fmi2, fmi3 = our_fmus(), ensure_built_fmi3(BUILD / "fmus-fmi3")
    ref = scenarios.run_downshift()
    rows = []
    for name in args.names:
        n = fr.n_steps_of(ref, 1e-4)
        inputs = fr.recorded_inputs(ref, name, 1e-4, n)
        outputs = fr.output_names(fmi2[name])

        def run2():
            t0 = now()
            run = fr.run_fmpy(fmi2[name], inputs, 1e-4, n, outputs)
            return now() - t0, np.column_stack([run.outputs[o] for o in outputs])

        def run3():
            t0 = now()
            values, _ = run_fmi3(fmi3[name], inputs, n, outputs)
            return now() - t0, values

        t2, y2 = best_of(args.repeat, run2)
        t3, y3 = best_of(args.repeat, run3)
        assert np.array_equal(y2, y3), f"{name}: FMI 3.0 outputs differ from FMI 2.0"
        rows.append([name, n, f"{t2 / n * 1e6:.0f}", f"{t3 / n * 1e6:.0f}", f"{t3 / t2:.2f}"])
    print(machine())
    print(table(["FMU", "steps", "FMI 2.0 us/step", "FMI 3.0 us/step", "ratio"], rows,
                "standalone run in FMPy, component-verification inputs at 1e-4 s (outputs bit-identical)"))


if __name__ == "__main__":
    main()
