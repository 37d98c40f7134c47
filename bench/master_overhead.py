"""Master overhead: chains of N trivial FMUs, our Jacobi and Gauss-Seidel (the compiled stepping
loop of cosim.native and the Python loop) against libcosim on the same SSP and against the bare
FMPy loop (set inputs, doStep, get outputs; no master logic).

    .venv/bin/python bench/master_overhead.py [--steps 10000] [--sizes 1,10,50] [--repeat 3]

Chain: G1.y -> G2.u -> ... -> GN.u (y = k u). Only the stepping loop is timed (after
instantiation and initialization), the same number of steps for every engine; ours records
the last output (one column) at every step and runs with its defaults, so the NaN/Inf check of
every output read at every step (on by default) is part of what is measured; libcosim has no
observer, the bare loop keeps nothing. Figures: microseconds per FMU step (wall / (steps * N)),
minimum of --repeat runs. Build the compiled loop first (python setup.py build_ext --inplace);
without it the native columns are not measured.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import common  # noqa: F401  (sys.path)
from common import best_of, c_gain, machine, now, py_gain, table

H = 1e-3


def chain_ssp(fmu: Path, n: int, steps: int, folder: Path) -> Path:
    from cosim.ssp.system_model import SystemStructure
    s = SystemStructure(name=f"chain{n}", start_time=0.0, stop_time=steps * H, base_step=H)
    for i in range(1, n + 1):
        s.add_component(f"G{i}", fmu, parameters={"k": 1.0})
    for i in range(1, n):
        s.connect(f"G{i}.y", f"G{i + 1}.u")
    s.write_ssd(folder)
    return folder


def ours(ssp: Path, n: int, steps: int, algorithm: str, native: bool):
    from cosim.execution import Execution
    ex = Execution(ssp, step_size=H, algorithm=algorithm, record=[f"G{n}.y"], native=native)
    ex.prepare()
    assert ex.engine == ("native" if native else "python")
    ex.initialize()
    t0 = now()
    ex.step(steps)
    dt = now() - t0
    assert ex.k == steps
    ex._finish()
    return dt, None


def libcosim(ssp: Path, n: int, steps: int):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(H * 1e9))
    ex = CosimExecution.from_ssp_file(str(ssp), step_ns)
    ex.step(1)                                  # instantiation and initialization
    t0 = now()
    ok = ex.simulate_until((steps + 1) * step_ns)
    dt = now() - t0
    assert ok and ex.status().current_time == (steps + 1) * step_ns
    del ex
    return dt, None


def bare_fmpy(fmu: Path, n: int, steps: int):
    """What a user writes with FMPy's FMU2Slave: per step and FMU setReal, doStep, getReal."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slaves = []
    for i in range(n):
        d = extract(str(fmu))
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"G{i + 1}")
        s.instantiate()
        s.setReal([vr["k"]], [1.0])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        slaves.append(s)
    u, y = [vr["u"]], [vr["y"]]
    values = [0.0] * n
    t0 = now()
    for k in range(steps):
        t = k * H
        for i, s in enumerate(slaves):
            if i:
                s.setReal(u, [values[i - 1]])
            s.doStep(t, H)
        for i, s in enumerate(slaves):
            values[i] = s.getReal(y)[0]
    dt = now() - t0
    for s in slaves:
        s.terminate()
        s.freeInstance()
    return dt, None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--sizes", default="1,10,50")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--kinds", default="c,python")
    ap.add_argument("--no-libcosim", action="store_true")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    print(machine())
    print(f"{args.steps} steps of {H:g} s; us per FMU step = wall / (steps * N), min of {args.repeat} runs")
    fmus = {"c": ("C gain", c_gain()), "python": ("pythonfmu gain", py_gain())}
    from cosim.native import extension
    native = extension()[0] is not None
    if not native:
        print(f"no compiled loop: {extension()[1]}", file=sys.stderr)
    nan = float("nan")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-chain-") as tmp:
        for kind in args.kinds.split(","):
            label, fmu = fmus[kind]
            for n in sizes:
                ssp = chain_ssp(fmu, n, args.steps, Path(tmp) / f"{kind}{n}")
                per = lambda dt: dt / (args.steps * n) * 1e6  # noqa: E731
                bare = per(best_of(args.repeat, lambda: bare_fmpy(fmu, n, args.steps))[0])
                ours_us = {}
                for alg in ("jacobi", "gauss-seidel"):
                    for engine in ((True, False) if native else (False,)):
                        ours_us[alg, engine] = per(best_of(args.repeat,
                                                           lambda: ours(ssp, n, args.steps, alg, engine))[0])
                jn, jp = ours_us.get(("jacobi", True), nan), ours_us["jacobi", False]
                gn, gp = ours_us.get(("gauss-seidel", True), nan), ours_us["gauss-seidel", False]
                if args.no_libcosim:
                    lib = nan
                else:
                    lib = per(best_of(args.repeat, lambda: libcosim(ssp, n, args.steps))[0])
                rows.append([label, n, jn, jp, gn, gp, bare, lib, jn / lib, gn / lib, jp / lib, jp / jn, jn / bare])
                print(f"  {label} N={n}: jacobi native {jn:.2f} / python {jp:.2f}, gauss-seidel native "
                      f"{gn:.2f} / python {gp:.2f}, bare {bare:.2f}, libcosim {lib:.2f} us", file=sys.stderr)
    print(table(["FMU", "N", "Jacobi native us", "Jacobi Python us", "GS native us", "GS Python us",
                 "bare FMPy us", "libcosim us", "Jac native/libcosim", "GS native/libcosim",
                 "Jac Python/libcosim", "Jac Python/native", "Jac native/bare"], rows,
                "master cost per FMU step, NaN/Inf check on (target: ours/libcosim < 1 at N = 10)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
