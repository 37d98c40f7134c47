"""The cost of the own-code check at fmi2Instantiate (fmu/own_code.py): per call of
:func:`fmu.own_code.verify` and beside a whole fmi2Instantiate of the Vehicle FMU in FMPy.

    .venv/bin/python bench/own_code.py [--repeat 20]

In this process the project is imported (the case of our master's own process), each FMU folder
a fresh copy of the built Vehicle FMU unpacked by FMPy:

* first folder: the first check of the process, which reads the project's packages and the
  FMU's copies (SHA-256 of every file);
* each new folder: the FMU's copies read again (the project's contents are kept);
* the same folder again: the cached verdict;
* fmi2Instantiate + fmi2FreeInstance of the Vehicle FMU from a new folder, its check included,
  alternated with the same with the check switched off (``fmu.own_code.verify`` replaced).

Wall and CPU time (``time.process_time``), minimum over ``--repeat``.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import common
from common import machine, table


def timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    import fmu.vehicle
    from fmu import own_code
    verify = own_code.verify

    path = common.our_fmus()["Vehicle"]
    md = read_model_description(str(path))
    tmp = Path(tempfile.mkdtemp(prefix="own_code_bench_"))
    folders = iter(Path(extract(str(path), unzipdir=str(tmp / f"u{i}"))) for i in range(4 * args.repeat + 2))
    cls = fmu.vehicle.Vehicle
    try:
        resources = str(next(folders) / "resources")
        first = timed(lambda: verify(resources, cls, "v"))
        new, hit, inst, bare = [], [], [], []
        for _ in range(args.repeat):
            resources = str(next(folders) / "resources")
            new.append(timed(lambda: verify(resources, cls, "v")))
            hit.append(timed(lambda: verify(resources, cls, "v")))
            for times, check in ((inst, verify), (bare, lambda *a, **k: None)):
                folder = next(folders)

                def instantiate():
                    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Vehicle",
                                      instanceName="v")
                    slave.instantiate(loggingOn=False)
                    slave.freeInstance()
                own_code.verify = check
                try:
                    times.append(timed(instantiate))
                finally:
                    own_code.verify = verify
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = [["first folder of the process", *first], ["a new folder", *map(min, zip(*new))],
            ["the same folder again", *map(min, zip(*hit))],
            ["fmi2Instantiate + free, new folder", *map(min, zip(*inst))],
            ["the same without the check", *map(min, zip(*bare))]]
    print(table(["call", "wall [ms]", "CPU [ms]"], [[r[0], r[1] * 1e3, r[2] * 1e3] for r in rows],
                f"own-code check, {machine()}"))


if __name__ == "__main__":
    main()
