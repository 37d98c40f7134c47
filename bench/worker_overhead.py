"""Cost of running FMUs in worker processes (issue 8): the chain of C test FMUs in-process,
with one component isolated and with all isolated, in one run.

    .venv/bin/python bench/worker_overhead.py [--steps 20000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import time

from common import BUILD  # noqa: F401  (puts tests/ and the project on sys.path)

import cfmu_build
from cosim import run


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    fmus = cfmu_build.build_all(BUILD / "cfmus")
    h = 1e-4
    system = cfmu_build.chain_system(fmus, stop_time=args.steps * h, base_step=h)
    cases = [("in-process", None), ("G isolated", ["G"]), ("all isolated", "all")]
    best = {}
    for _ in range(args.repeat):
        for label, isolate in cases:
            t0 = time.perf_counter()
            run(system, record=["B.x"], record_every=args.steps, isolate=isolate)
            best[label] = min(best.get(label, float("inf")), time.perf_counter() - t0)
    base = best["in-process"]
    print(f"chain of 4 C FMUs, {args.steps} steps, best of {args.repeat} (wall time incl. worker start-up)")
    print(f"{'case':<14} {'us/step':>9} {'ratio':>7}")
    for label, _ in cases:
        print(f"{label:<14} {1e6 * best[label] / args.steps:9.1f} {best[label] / base:7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
