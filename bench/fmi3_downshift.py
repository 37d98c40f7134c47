"""The FMI 3.0 downshift against the FMI 2.0 one in our master, side by side: the whole
co-simulation call (``wetclutch.cosimulation.run_downshift_cosim``: loading, initialization, the
run, the KPIs) of the systems ``downshift`` (FMI 2.0 FMUs) and ``downshift-fmi3`` (their FMI 3.0
twins), each with the compiled stepping loop and with the Python loop, at 1e-4 s. The runs
alternate (FMI 2.0, FMI 3.0, ...) so the machine's load falls on both alike; each figure is the
minimum over ``--repeat`` runs, and the results of the two loops are checked bit-identical. Wall
time and the process's CPU time are both given: on a loaded machine the CPU time (all threads of
this process, the in-process FMUs included) is the steadier figure.

    .venv/bin/python bench/fmi3_downshift.py [--repeat 3]
"""
from __future__ import annotations

import argparse
import sys
import time

import common  # noqa: F401
from common import machine, now, our_fmus, table

SYSTEMS = {"FMI 2.0": "downshift", "FMI 3.0": "downshift-fmi3"}


def cosim_call(fmu_dir, system: str, native: bool):
    """(wall time [s], CPU time [s], the run) of one co-simulation call."""
    from wetclutch.cosimulation import run_downshift_cosim
    t0, c0 = now(), time.process_time()
    run = run_downshift_cosim(fmu_dir=fmu_dir, system=system, native=native)
    return now() - t0, time.process_time() - c0, run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(machine())
    from wetclutch.cosimulation import ensure_fmus
    fmu_dir = next(iter(our_fmus().values())).parent
    ensure_fmus(fmu_dir, fmi3=True)
    best: dict[tuple[str, bool, str], float] = {}
    tables: dict[tuple[str, bool], bytes] = {}
    for _ in range(args.repeat):
        for native in (True, False):
            for label, system in SYSTEMS.items():
                wall, cpu, run = cosim_call(fmu_dir, system, native)
                assert run.result.info["engine"] == ("native" if native else "python"), run.result.info
                for key, value in (("wall", wall), ("cpu", cpu)):
                    best[label, native, key] = min(best.get((label, native, key), float("inf")), value)
                tables[label, native] = run.result.table.data.tobytes()
                print(f"  {label} {'compiled' if native else 'Python'} loop: {wall:.2f} s wall, {cpu:.2f} s CPU",
                      file=sys.stderr)
    for label in SYSTEMS:
        assert tables[label, True] == tables[label, False], f"{label}: the two loops' results differ"
    rows = []
    for loop, native in (("compiled", True), ("Python", False)):
        for key in ("wall", "cpu"):
            two, three = best["FMI 2.0", native, key], best["FMI 3.0", native, key]
            rows.append([loop, key, two, three, three / two])
    for key in ("wall", "cpu"):      # before issue 28: FMI 3.0 components ran in the Python loop only
        two, three = best["FMI 2.0", True, key], best["FMI 3.0", False, key]
        rows.append(["FMI 2.0 compiled, FMI 3.0 Python (before)", key, two, three, three / two])
    print(table(["stepping loop", "time", "FMI 2.0 call s", "FMI 3.0 call s", "FMI 3.0 / FMI 2.0"], rows,
                "downshift co-simulation call at 1e-4 s (target: FMI 3.0 / FMI 2.0 <= 1.2 with the compiled loop)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
