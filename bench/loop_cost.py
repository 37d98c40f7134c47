"""Per-step cost of the master's Python stepping loop and of the variable-step algorithm, for two
checkouts side by side (issue 27: the run's contract must not make the loop dearer, and the
variable-step algorithm must not pay per base step).

    .venv/bin/python bench/loop_cost.py [--before /work/main] [--repeat 3] [--rounds 2]

Each checkout runs in a child process of its own (its ``cosim`` first on ``sys.path``, no
bytecode written into it); the FMUs are the C test FMUs of this checkout, built once into
build/bench/; the two run alternately ``--rounds`` times (the shared machine's load drifts).
Figures, minimum of ``--repeat`` runs in each round:

* **Python loop**: a chain of 10 C gains (``native=False``), Jacobi and Gauss-Seidel; microseconds
  per base step of the stepping loop alone (``Execution.step(5000)`` after ``prepare`` and
  ``initialize``, as bench/master_overhead.py; the recorder writes one column in memory; the NaN
  check is on, as by default).
* **Variable step**: the split oscillator of tests/cfmu_build.py (C FMUs, 2 s, step tolerance
  1e-3, min step 2e-4 s, max step 0.02 s) with base steps of 1e-4 s and 1e-6 s: the accepted
  steps are nearly the same, the base steps 100 times more. Wall time per accepted step at each
  base step, and the cost per base step = the wall difference / the base-step difference (0: the
  algorithm does not pay per base step).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHAIN, LONG, H = 10, 5000, 1e-3


def child(root: str, fmus: dict, repeat: int) -> dict:
    """The figures of the checkout at ``root`` (run inside the child process)."""
    sys.path.insert(0, root)
    import tempfile
    import cosim
    from cosim.ssp.system_model import SystemStructure
    assert Path(cosim.__file__).resolve().is_relative_to(Path(root).resolve()), cosim.__file__
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench-loop-") as tmp:
        def chain(steps: int) -> Path:
            s = SystemStructure(name="chain", start_time=0.0, stop_time=steps * H, base_step=H)
            for i in range(1, CHAIN + 1):
                s.add_component(f"G{i}", fmus["gain"], parameters={"k": 1.0})
            for i in range(1, CHAIN):
                s.connect(f"G{i}.y", f"G{i + 1}.u")
            folder = Path(tmp) / f"chain{steps}"
            s.write_ssd(folder)
            return folder

        def wall(fn) -> float:
            best = float("inf")
            for _ in range(repeat):
                t0 = time.perf_counter()
                fn()
                best = min(best, time.perf_counter() - t0)
            return best

        from cosim.execution import Execution
        system = chain(LONG)

        def stepping(alg: str) -> float:
            """The wall time of the stepping loop alone: prepared and initialized first, finished after."""
            ex = Execution(system, algorithm=alg, native=False, record=[f"G{CHAIN}.y"])
            ex.prepare()
            ex.initialize()
            t0 = time.perf_counter()
            ex.step(LONG)
            dt = time.perf_counter() - t0
            ex.run()
            return dt

        for alg in ("jacobi", "gauss-seidel"):
            best = min(stepping(alg) for _ in range(repeat))
            out[f"python loop {alg}, us per base step"] = best / LONG * 1e6
        for h in (1e-4, 1e-6):
            s = SystemStructure(name="oscillator", start_time=0.0, stop_time=2.0, base_step=h)
            s.add_component("M1", fmus["oscillator"], parameters={"m": 1.0, "k": 1.0, "kc": 1.0, "x0": 1.0})
            s.add_component("M2", fmus["oscillator"], parameters={"m": 1.5, "k": 2.0, "kc": 1.0})
            s.connect("M1.x", "M2.x_in")
            s.connect("M2.x", "M1.x_in")
            folder = Path(tmp) / f"osc{h:g}"
            s.write_ssd(folder)
            opts = {"step_tolerance": 1e-3, "min_step": 2e-4, "max_step": 0.02}
            res = {}
            w = wall(lambda: res.setdefault("r", cosim.run(folder, algorithm="variable", algorithm_options=opts,
                                                           record=["M1.x"])))
            rows = len(res["r"].time)
            out[f"variable h={h:g}: wall s"] = w
            out[f"variable h={h:g}: rows"] = rows
            out[f"variable h={h:g}: us per accepted step"] = w / max(1, rows - 1) * 1e6
        a, b = out["variable h=0.0001: wall s"], out["variable h=1e-06: wall s"]
        out["variable: us per base step"] = (b - a) / (2.0 / 1e-6 - 2.0 / 1e-4) * 1e6
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", default="/work/main", help="the checkout measured as 'before'")
    ap.add_argument("--after", default=str(HERE.parent), help="the checkout measured as 'after'")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=2, help="before and after alternately, this many times")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--fmus", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, json.loads(args.fmus), args.repeat)))
        return 0
    import common
    from common import machine, table
    sys.path.insert(0, str(common.ROOT / "tests"))
    import cfmu_build
    fmus = {n: str(cfmu_build.build_fmu(n, common.BUILD / "cfmus")) if not (common.BUILD / "cfmus" / f"{n}.fmu")
            .is_file() else str(common.BUILD / "cfmus" / f"{n}.fmu") for n in ("gain", "oscillator")}
    print(machine())
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    figures: dict = {"before": {}, "after": {}}
    for _ in range(args.rounds):           # before and after alternately: the machine's load drifts
        for label, root in (("before", args.before), ("after", args.after)):
            p = subprocess.run([sys.executable, __file__, "--child", root, "--fmus", json.dumps(fmus),
                                "--repeat", str(args.repeat)], capture_output=True, text=True, env=env,
                               timeout=1800, cwd="/")
            if p.returncode:
                print(p.stderr, file=sys.stderr)
                return 1
            for k, v in json.loads(p.stdout.strip().splitlines()[-1]).items():
                figures[label][k] = min(v, figures[label].get(k, v))
    keys = list(figures["before"])
    print(table(["figure", f"before ({args.before})", f"after ({args.after})"],
                [[k, figures["before"][k], figures["after"][k]] for k in keys],
                f"per-step cost, min of {args.repeat} runs in each of {args.rounds} rounds"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
