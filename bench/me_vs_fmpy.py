"""A lone Model Exchange FMU integrated by our master against FMPy's own ME loop (issue 17).

    .venv/bin/python bench/me_vs_fmpy.py [--repeat 3] [--rtol 1e-6]

For each FMU (the C harmonic oscillator of tests/cfmus_me, x'' = -w^2 x, and our Vehicle built as
an ME FMU by ``fmu.build``, its input at its start value), the same relative tolerance (CVODE BDF,
atol = rtol x nominal in both), stop time and output grid:

* ours: ``cosim`` Execution of the one-component system (ME slave, CVODE through FMPy's binding,
  one communication step per output point), wall time of building it and ``run()``;
  right-hand-side evaluations from the slave's solver statistics (``run.json`` ``model_exchange``);
* FMPy: ``fmpy.simulate_fmu(..., fmi_type="ModelExchange", solver="CVode")``, wall time; its
  right-hand-side evaluations counted as its ``fmi2GetDerivatives`` calls, in a second run with
  ``fmi_call_logger`` (the logger's cost is not in the timed run);
* the largest difference of the outputs on the common grid, relative to each output's largest
  magnitude (at least 1: the acceptance measure of the ME tests, |a - b| / max(|b|, nominal)).

Ours integrates an FMU without inputs across the communication points (one internal CVODE step
at a time, the outputs from CVODE's interpolant, :mod:`cosim.fmi.me_integration`); FMPy's loop asks CVODE
for each output point (``CV_NORMAL``, which steps past the point and interpolates too). Ours
never steps past the stop time (``CVodeSetStopTime``), so the last steps differ: the results
agree to well within the tolerance (the last column), not bit for bit.

Every wall time is the minimum of ``--repeat`` runs, both measured in this process one after
the other (the machine is shared: compare the ratio).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import common

FMUS = {  # name: (stop time s, output interval s, outputs)
    "harmonic": (10.0, 0.01, ["x", "v", "amplitude"]),
    "Vehicle": (1.5, 1e-3, ["driveshaft_speed", "vehicle_speed", "kinetic_energy"]),
}


def build() -> dict[str, Path]:
    import cfmu_me_build
    from fmu.build import ensure_built
    common.BUILD.mkdir(parents=True, exist_ok=True)
    me = ensure_built(common.BUILD / "me", interface="me")
    return {"harmonic": cfmu_me_build.build_fmu("harmonic", common.BUILD), "Vehicle": me["Vehicle"]}


def ours(path: Path, stop: float, h: float, rtol: float, outputs: list[str]):
    from cosim.execution import Execution
    from cosim.ssp.system_model import SystemStructure
    t0 = time.perf_counter()
    s = SystemStructure(name="lone", start_time=0.0, stop_time=stop, base_step=h)
    s.add_component("M", path)
    ex = Execution(s, tolerance=rtol, record=[f"M.{o}" for o in outputs])
    res = ex.run()
    wall = time.perf_counter() - t0
    return wall, res, ex.slaves[0].record()["statistics"]["rhs_evaluations"]


def theirs(path: Path, stop: float, h: float, rtol: float, count: bool = False):
    import fmpy
    calls = [0]

    def logger(message: str):                  # one line per FMI call: "fmi2GetDerivatives(...)"
        if message.startswith("fmi2GetDerivatives"):
            calls[0] += 1
    t0 = time.perf_counter()
    res = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                            stop_time=stop, output_interval=h, fmi_call_logger=logger if count else None)
    return time.perf_counter() - t0, res, calls[0]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--rtol", type=float, default=1e-6)
    args = p.parse_args(argv)
    fmus = build()
    print(common.machine())
    rows = []
    for name, (stop, h, outputs) in FMUS.items():
        path = fmus[name]
        w_ours, w_fmpy = [], []
        for _ in range(args.repeat):
            w, res, rhs_ours = ours(path, stop, h, args.rtol, outputs)
            w_ours.append(w)
            w, ref, _ = theirs(path, stop, h, args.rtol)
            w_fmpy.append(w)
        _, _, rhs_fmpy = theirs(path, stop, h, args.rtol, count=True)
        n = min(len(res.time), len(ref["time"]))
        assert np.allclose(res.time[:n], ref["time"][:n], rtol=0, atol=1e-9), "different output grids"
        diff = max(float(np.max(np.abs(res[f"M.{o}"][:n] - ref[o][:n])) / max(np.max(np.abs(ref[o][:n])), 1.0))
                   for o in outputs)
        rows.append([name, f"{args.rtol:g}", f"{min(w_ours):.3f}", f"{min(w_fmpy):.3f}",
                     f"{min(w_ours) / min(w_fmpy):.2f}", rhs_ours, rhs_fmpy, f"{diff:.1e}"])
    print(common.table(["FMU", "rtol", "ours s", "FMPy s", "ours/FMPy", "ours RHS", "FMPy RHS", "max rel diff"],
                       rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
