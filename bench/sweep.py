"""Speed-up of a cosim sweep with 1 and 2 Dask workers (a loopback LocalCluster).

    .venv/bin/python bench/sweep.py                       # 8 downshifts at 1e-3 s
    .venv/bin/python bench/sweep.py --runs 8 --step-size 1e-4
    .venv/bin/python bench/sweep.py --system oscillator   # the C oscillator (master/Dask overhead)

The same runs (a random design over the robustness factors, or over the oscillator's stiffness)
are done in a fresh results folder for each worker count; the sweep time excludes starting the
cluster, which is reported apart. The KPIs of the runs are checked to be identical across the
worker counts. Results: a table on stdout and build/bench/sweep.json.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from common import BUILD, ROOT  # noqa: F401  (sys.path)

import cosim_sweep as sw


def downshift_sweep(out: Path, runs: int, step: float):
    from wetclutch import robustness
    return robustness.study_sweep(out, design="random", samples=runs - 1, seed=3, step_size=step,
                                  fmu_dir=BUILD / "sweep-fmus")


def oscillator_sweep(out: Path, runs: int, step: float):
    import cfmu_build
    fmus = {"oscillator": cfmu_build.build_fmu("oscillator", BUILD / "cfmus")}
    cfmu_build.oscillator_system(fmus, base_step=step, stop_time=20.0).write_ssd(out / "osc")
    return sw.Sweep.from_dict({"system": str(out / "osc"), "kpi": "cosim_sweep:final_values",
                               "record": ["M1.x", "M2.x"], "run": {"step_size": step},
                               "design": {"kind": "random", "samples": runs, "seed": 3},
                               "factors": {"M1.k": {"distribution": "uniform", "low": 0.5, "high": 2.0}}})


def kpis_of(folder: Path) -> dict:
    rows = sw.ResultStore(folder).rows()
    return {r["run_id"]: {k: v for k, v in r.items() if k not in sw.BASE_COLUMNS} for r in rows}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", choices=("downshift", "oscillator"), default="downshift")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--step-size", type=float, default=None, help="default: 1e-3 (downshift), 1e-3 (oscillator)")
    ap.add_argument("--workers", type=lambda s: [int(x) for x in s.split(",")], default=[1, 2])
    args = ap.parse_args()
    step = args.step_size or 1e-3
    work = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        make = downshift_sweep if args.system == "downshift" else oscillator_sweep
        sweep = make(work, args.runs, step)
        n = len(sweep.tasks())
        results = []
        reference = None
        for w in args.workers:
            out = work / f"out-{w}"
            t0 = time.perf_counter()
            client, cluster = sw.make_client(workers=w)
            t_start = time.perf_counter() - t0
            try:
                t1 = time.perf_counter()
                rep = sw.run_sweep(sweep, out, client=client, progress=False)
                t_sweep = time.perf_counter() - t1
            finally:
                client.close()
                cluster.close()
            got = kpis_of(out)
            same = reference is None or got == reference
            reference = reference or got
            per_run = sum(r["wall_time_s"] for r in sw.ResultStore(out).rows()) / max(1, n)
            results.append({"workers": w, "runs": n, "ok": rep.ok, "failed": rep.failed, "cluster_start_s": t_start,
                            "sweep_s": t_sweep, "mean_run_s": per_run, "identical_kpis": same})
        base = results[0]["sweep_s"]
        print(f"{args.system}: {n} runs at {step:g} s on {os.cpu_count()} CPUs")
        print(f"{'workers':>7} {'sweep [s]':>10} {'speed-up':>9} {'run [s]':>8} {'start [s]':>9} {'ok':>4} "
              f"{'same KPIs':>9}")
        for r in results:
            r["speed_up"] = base / r["sweep_s"]
            print(f"{r['workers']:>7} {r['sweep_s']:>10.2f} {r['speed_up']:>9.2f} {r['mean_run_s']:>8.2f} "
                  f"{r['cluster_start_s']:>9.2f} {r['ok']:>4} {str(r['identical_kpis']):>9}")
        BUILD.mkdir(parents=True, exist_ok=True)
        (BUILD / "sweep.json").write_text(json.dumps({"system": args.system, "step_size": step, "cpus": os.cpu_count(),
                                                      "results": results}, indent=1) + "\n")
        return 0 if all(r["identical_kpis"] and r["failed"] == 0 for r in results) else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
