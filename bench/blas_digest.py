"""Whether an OpenBLAS setting changes the monolithic reference's floats: the downshift (or the
charging test) solved in a fresh process under each setting, the sha256 of its table (the columns
of ``ScenarioRun.table`` in name order, their float64 bytes) and the process's CPU time.

    .venv/bin/python bench/blas_digest.py [--scenario downshift|charging]

The settings: the default (nothing set), ``OPENBLAS_THREAD_TIMEOUT=4`` (what tests/conftest.py sets
for the test session: idle threads sleep after 2^4 cycles instead of spinning 2^28) and
``OPENBLAS_NUM_THREADS=1``. A timeout keeps the threads, so it must keep the digest; the thread
count changes the order of OpenBLAS's sums (wetclutch.reference_cache keys its runs by it). On
25 Dec 2026 (2 vCPUs): downshift f6bb80150d0179dd for the default and the timeout, 3d127e34b3ff1bc9
for one thread.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys

_PROBE = """
import hashlib, resource, sys
import numpy as np
from wetclutch import scenarios
run = scenarios.SCENARIOS[sys.argv[1]]({})
h = hashlib.sha256()
for name in sorted(run.table):
    h.update(np.ascontiguousarray(run.table[name], dtype=float).tobytes())
r = resource.getrusage(resource.RUSAGE_SELF)
print(h.hexdigest()[:16], f"{r.ru_utime + r.ru_stime:.2f}")
"""
SETTINGS = {"default": {}, "OPENBLAS_THREAD_TIMEOUT=4": {"OPENBLAS_THREAD_TIMEOUT": "4"},
            "OPENBLAS_NUM_THREADS=1": {"OPENBLAS_NUM_THREADS": "1"}}
BLAS_VARIABLES = ("OPENBLAS_THREAD_TIMEOUT", "OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=("downshift", "charging"), default="downshift")
    args = parser.parse_args()
    base = {k: v for k, v in os.environ.items() if k not in BLAS_VARIABLES}
    print(f"| setting | sha256 of the {args.scenario} table | CPU s |\n|---|---|---|")
    for label, extra in SETTINGS.items():
        done = subprocess.run([sys.executable, "-c", _PROBE, args.scenario], env={**base, **extra},
                              capture_output=True, text=True)
        if done.returncode:
            print(f"{label}: failed\n{done.stderr[-2000:]}", file=sys.stderr)
            return 1
        digest, cpu = done.stdout.split()
        print(f"| {label} | {digest} | {cpu} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
