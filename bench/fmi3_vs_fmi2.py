"""FMI 3.0 against FMI 2.0: the wall time per communication step of each component FMU run
standalone on its component-verification inputs (tests/fmu_runs.py: the recorded monolithic
inputs at 1e-4 s; per step: set the inputs, get every output, doStep), the FMI 2.0 FMU and its
FMI 3.0 twin in lockstep in the same process: at each step one FMU's calls then the other's
(the order alternates), each timed, so the machine's load falls on both alike. Both run behind
their C front end with the value cache (fmu/shim/value_cache.h); the outputs are checked
bit-identical. Two harnesses:

* ``fmpy``: FMPy's ``FMU2Slave.setReal/getReal/doStep`` against ``FMU3Slave.setFloat64/
  getFloat64/doStep``, what an FMPy user sees (FMPy's FMI 3.0 methods do more per call, and
  ctypes converts more arguments: doStep has eight);
* ``c``: the same calls made from C (bench/fmi3_vs_fmi2_lockstep.c, compiled into the build
  folder), no Python of the harness timed: the ratio is that of the FMUs themselves.

The FMUs are built into build/bench/fmi3_vs_fmi2/ (not the shared build/fmus, which another
process may rebuild from other sources meanwhile). Each figure is the minimum over --repeat runs.

``--locals``: instead, the FMI 3.0 FMU's reads of the variables only it has (the time, the
continuous states and their derivatives, which no value cache holds: every read enters Python),
at each step of the same run after the outputs: all of them in one fmi3GetFloat64, then the same
one per call, alternating which goes first; the CPU time (``time.process_time``: the FMU runs in
this process) of each, and the values checked bit-identical.

    .venv/bin/python bench/fmi3_vs_fmi2.py [--repeat 3] [--locals] [NAME ...]
"""
from __future__ import annotations

import argparse
import ctypes
import subprocess
import sys
import time
from pathlib import Path

import common
import numpy as np
from common import BUILD, machine, table

from fmu.build import COMPONENTS, ensure_built
from fmu.fmi3.build import ensure_built_fmi3
from fmu.shim import c_compiler
from wetclutch import scenarios

sys.path.insert(0, str(common.ROOT / "tests" / "fmu"))   # fmi3_runs: the FMI 3.0 runs of the tests
import fmu_runs as fr  # noqa: E402
from fmi3_runs import STEP, Fmi3Instance  # noqa: E402

FOLDER = BUILD / "fmi3_vs_fmi2"
HARNESS_SOURCE = Path(__file__).resolve().parent / "fmi3_vs_fmi2_lockstep.c"


class Lane(ctypes.Structure):
    """``Lane`` of the C harness: an instance and its set, get and doStep functions."""

    _fields_ = [("instance", ctypes.c_void_p), ("set", ctypes.c_void_p), ("get", ctypes.c_void_p),
                ("step", ctypes.c_void_p)]


def c_harness():
    """The C harness compiled into the build folder (again when its source is newer)."""
    out = FOLDER / "fmi3_vs_fmi2_lockstep.so"
    if not out.is_file() or out.stat().st_mtime < HARNESS_SOURCE.stat().st_mtime:
        FOLDER.mkdir(parents=True, exist_ok=True)
        subprocess.run([*c_compiler(), "-std=gnu11", "-O2", "-Wall", "-shared", "-fPIC", "-o", str(out),
                        str(HARNESS_SOURCE)], check=True)
    lib = ctypes.CDLL(str(out))
    fn = lib.lockstep
    fn.restype = ctypes.c_long
    fn.argtypes = [ctypes.POINTER(Lane), ctypes.POINTER(Lane), ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p,
                   ctypes.c_size_t, ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_void_p,
                   ctypes.c_void_p, ctypes.POINTER(ctypes.c_int64 * 2), ctypes.POINTER(ctypes.c_int),
                   ctypes.POINTER(ctypes.c_int)]
    return fn


def instance(path, version: int, names: list[str], first: list[float]):
    """An FMPy instance of the FMU, initialized at t = 0 with the inputs ``first``."""
    if version == 2:
        inst = fr.FmpyInstance(path, "bench")
        inst.initialize(0.0, dict(zip(names, first)))
    else:
        inst = Fmi3Instance(path)
        inst.fmu.enterInitializationMode(startTime=0.0)
        inst.fmu.setFloat64(inst.vrs(names), first)
        inst.fmu.exitInitializationMode()
    return inst


def fmpy_lane(inst, version: int, names: list[str], outputs: list[str], n: int):
    """(``call(k, inputs at t_k)``: set the inputs, get the outputs, step unless k = n; the rows read)."""
    fmu, rows = inst.fmu, []
    in_vrs, out_vrs = inst.vrs(names), inst.vrs(outputs)
    set_, get = (fmu.setReal, fmu.getReal) if version == 2 else (fmu.setFloat64, fmu.getFloat64)

    def call(k, row):
        set_(in_vrs, row)
        rows.append(get(out_vrs))
        if k < n:
            fmu.doStep(k * STEP, STEP)
    return call, rows


def lockstep(paths: dict[int, Path], harness: str, inputs: dict[str, np.ndarray], n: int,
             outputs: list[str]) -> tuple[dict[int, float], dict[int, np.ndarray]]:
    """({version: wall time of its calls [s]}, {version: outputs [n + 1, m]}) of the two FMUs
    run in lockstep on ``inputs`` by ``harness``."""
    names = list(inputs)
    steps = np.column_stack([np.asarray(inputs[i], dtype=float) for i in names])
    insts = {v: instance(paths[v], v, names, steps[0].tolist()) for v in (2, 3)}
    try:
        if harness == "c":
            return _c_lockstep(insts, names, steps, n, outputs)
        lanes = {v: fmpy_lane(insts[v], v, names, outputs, n) for v in (2, 3)}
        spent = {2: 0, 3: 0}
        clock = time.perf_counter_ns
        for k, row in enumerate(steps.tolist()):
            for v in ((2, 3) if k % 2 == 0 else (3, 2)):
                call = lanes[v][0]
                t0 = clock()
                call(k, row)
                spent[v] += clock() - t0
        return {v: t * 1e-9 for v, t in spent.items()}, {v: np.array(lanes[v][1]) for v in lanes}
    finally:
        for inst in insts.values():
            inst.free()


def _c_lockstep(insts, names, steps: np.ndarray, n: int, outputs: list[str]):
    lanes = {}
    for v, inst in insts.items():
        dll, prefix = inst.fmu.dll, ("fmi2", "Real") if v == 2 else ("fmi3", "Float64")
        lanes[v] = Lane(inst.fmu.component, *(ctypes.cast(getattr(dll, f"{prefix[0]}{f}"), ctypes.c_void_p)
                                             for f in (f"Set{prefix[1]}", f"Get{prefix[1]}", "DoStep")))
    in_vrs = np.array(insts[2].vrs(names), dtype=np.uint32)
    out_vrs = np.array(insts[2].vrs(outputs), dtype=np.uint32)
    assert list(in_vrs) == insts[3].vrs(names) and list(out_vrs) == insts[3].vrs(outputs)
    u = np.ascontiguousarray(steps, dtype=float)
    y = {v: np.zeros((n + 1, len(outputs))) for v in (2, 3)}
    spent, version, status = (ctypes.c_int64 * 2)(), ctypes.c_int(), ctypes.c_int()
    failed = c_harness()(lanes[2], lanes[3], in_vrs.ctypes.data, len(in_vrs), out_vrs.ctypes.data, len(out_vrs),
                         u.ctypes.data, n, STEP, y[2].ctypes.data, y[3].ctypes.data, ctypes.byref(spent),
                         ctypes.byref(version), ctypes.byref(status))
    if failed:
        raise RuntimeError(f"FMI {version.value}.0 FMU: status {status.value} at step {failed - 1}")
    return {2: spent[0] * 1e-9, 3: spent[1] * 1e-9}, y


def local_reads(path: Path, inputs: dict[str, np.ndarray], n: int, outputs: list[str]) -> tuple[float, float, int]:
    """(CPU [s] of the batch reads, CPU [s] of the one-per-call reads, number of locals) over a run
    of ``n`` steps of the FMI 3.0 FMU at ``path`` (see ``--locals``)."""
    names = list(inputs)
    steps = np.column_stack([np.asarray(inputs[i], dtype=float) for i in names]).tolist()
    inst = instance(path, 3, names, steps[0])
    fmu, clock = inst.fmu, time.process_time
    in_vrs, out_vrs = inst.vrs(names), inst.vrs(outputs)
    local = [v.valueReference for v in inst.md.modelVariables if v.causality in ("local", "independent")]
    spent = {"batch": 0.0, "single": 0.0}
    try:
        for k, row in enumerate(steps):
            fmu.setFloat64(in_vrs, row)
            fmu.getFloat64(out_vrs)
            got = {}
            for how in (("batch", "single") if k % 2 == 0 else ("single", "batch")):
                t0 = clock()
                got[how] = fmu.getFloat64(local) if how == "batch" else [fmu.getFloat64([vr])[0] for vr in local]
                spent[how] += clock() - t0
            assert got["batch"] == got["single"], f"{path.name}: batch and single reads differ at step {k}"
            if k < n:
                fmu.doStep(k * STEP, STEP)
    finally:
        inst.free()
    return spent["batch"], spent["single"], len(local)


def main_locals(fmi3: dict[str, Path], ref, names: list[str], repeat: int) -> None:
    rows = []
    for name in names:
        n = fr.n_steps_of(ref, STEP)
        inputs = fr.recorded_inputs(ref, name, STEP, n)
        best = [float("inf"), float("inf")]
        for _ in range(repeat):
            batch, single, count = local_reads(fmi3[name], inputs, n, fr.output_names(fmi3[name]))
            best = [min(best[0], batch), min(best[1], single)]
        rows.append([name, n, count, f"{best[0] / n * 1e6:.1f}", f"{best[1] / n * 1e6:.1f}",
                     f"{best[0] / best[1]:.2f}"])
    print(machine())
    print(table(["FMU", "steps", "locals", "one call: CPU us/step", "one per variable: CPU us/step", "ratio"], rows,
                "FMI 3.0 FMUs in FMPy: the time, states and derivatives read at each step of the "
                "component-verification run (values bit-identical)"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", default=list(COMPONENTS))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--locals", action="store_true",
                        help="the FMI 3.0 FMUs' reads of the time, the states and their derivatives")
    args = parser.parse_args()
    fmi2, fmi3 = ensure_built(FOLDER / "fmi2"), ensure_built_fmi3(FOLDER / "fmi3")
    ref = scenarios.run_downshift()
    if args.locals:
        main_locals(fmi3, ref, args.names, args.repeat)
        return
    rows = []
    for name in args.names:
        n = fr.n_steps_of(ref, STEP)
        inputs = fr.recorded_inputs(ref, name, STEP, n)
        outputs = fr.output_names(fmi2[name])
        row = [name, n]
        for harness in ("fmpy", "c"):
            best = {2: float("inf"), 3: float("inf")}
            for _ in range(args.repeat):
                spent, y = lockstep({2: fmi2[name], 3: fmi3[name]}, harness, inputs, n, outputs)
                assert np.array_equal(y[2], y[3]), f"{name}: FMI 3.0 outputs differ from FMI 2.0 ({harness})"
                best = {v: min(best[v], spent[v]) for v in best}
            row += [f"{best[2] / n * 1e6:.1f}", f"{best[3] / n * 1e6:.1f}", f"{best[3] / best[2]:.2f}"]
        rows.append(row)
    print(machine())
    print(table(["FMU", "steps", "fmpy FMI 2.0 us/step", "fmpy FMI 3.0 us/step", "fmpy ratio",
                 "c FMI 2.0 us/step", "c FMI 3.0 us/step", "c ratio"], rows,
                "standalone runs in lockstep, component-verification inputs at 1e-4 s, both with the value "
                "cache (outputs bit-identical)"))


if __name__ == "__main__":
    main()
