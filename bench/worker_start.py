"""Starting isolated FMUs' workers: forked by the master's zygote (cosim/fmi/worker_zygote.py) against
plain ``python -P -m cosim.fmi.worker_server`` processes (the zygote switched off), in one run.

    .venv/bin/python bench/worker_start.py [--workers 8] [--repeat 3]

Each case runs in a fresh process that starts ``--workers`` WorkerSlaves of the vendor C FMU
(vehicle_kmh), instantiates and frees them, and ends its zygote: the figures are that process's
wall time for the workers and the CPU time (user + system) of it and everything it started (the
zygote and its workers included), the minimum of ``--repeat`` alternating runs.
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys

from common import BUILD, machine, table

from fmu.build import VENDOR_FMUS
from fmu.cfmu import compile_c_fmu

_CASE = """
import json, sys, time
from cosim.fmi import worker_zygote
from cosim.fmi.worker import WorkerSlave
if sys.argv[2] == "plain":
    worker_zygote.MAX_ZYGOTES = 0
t0 = time.perf_counter()
workers = [WorkerSlave(f"V{i}", sys.argv[1]) for i in range(int(sys.argv[3]))]
for w in workers:
    w.instantiate()
for w in workers:
    w.free()
wall = time.perf_counter() - t0
worker_zygote.shutdown()
print(json.dumps({"wall": wall}))
"""


def _case(fmu: str, mode: str, n: int) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", _CASE, fmu, mode, str(n)], capture_output=True, text=True,
                         check=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": json.loads(out.splitlines()[-1])["wall"], "cpu": cpu}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--workers", type=int, default=8)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    BUILD.mkdir(parents=True, exist_ok=True)
    fmu = str(compile_c_fmu(VENDOR_FMUS["vehicle_kmh"], BUILD / "vehicle_kmh.fmu"))
    best: dict[str, dict] = {}
    for _ in range(args.repeat):
        for mode in ("zygote", "plain"):
            got = _case(fmu, mode, args.workers)
            mine = best.setdefault(mode, dict(got))
            for k in got:
                mine[k] = min(mine[k], got[k])
    print(machine())
    print(f"{args.workers} isolated workers of vehicle_kmh.fmu (start, instantiate, free), best of {args.repeat}")
    z, plain = best["zygote"], best["plain"]
    print(table(["case", "wall [s]", "CPU [s]", "CPU per worker [s]"],
                [[mode, f"{b['wall']:.3f}", f"{b['cpu']:.3f}", f"{b['cpu'] / args.workers:.3f}"]
                 for mode, b in best.items()]))
    print(f"zygote / plain: wall {z['wall'] / plain['wall']:.2f}, CPU {z['cpu'] / plain['cpu']:.2f} "
          f"(the CPU includes each case's interpreter start and imports)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
