"""The main job's time around the co-simulation: ``wetclutch downshift`` end to end against the
co-simulation call inside it (issue 14 item 9).

    .venv/bin/python bench/startup.py [--repeat 3] [--profile]

* import: ``python -c "import wetclutch.cli"`` in a fresh process (and ``python -c pass``, the
  interpreter alone);
* end to end: ``wetclutch downshift --quiet [--no-plots] --output DIR`` in a fresh process, with
  the FMUs built and the monolithic reference in the cache (a first, uncounted run makes sure of
  both), the wall time of the process against the co-simulation call it reports in
  ``kpis.json`` (``run.wall_time_s``: the FMUs' freshness check, loading the SSP and the FMUs, the
  master's run and the KPIs); "beyond" is the difference, what the command costs around the
  call (imports, the cached reference, the result files, the plots and report.html, the table);
* ``--profile``: the modules that take the longest to import (``python -X importtime``), and the
  phases after the call timed in this process (the cached reference, each plot function, the
  page ``report.html``).

Every figure is the minimum of ``--repeat`` runs (the two commands alternated); beside the wall
times the CPU time of each process (user + system), which a shared machine's load moves much less:
the plots' and the page's cost is the default command's CPU time over ``--no-plots``'s. Targets:
``--no-plots`` at most 1.5 s beyond the call, the default command (plots) at most 3 s beyond it.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import common
from common import machine, now, table

PY = sys.executable
WETCLUTCH = str(Path(PY).with_name("wetclutch"))
TARGETS = {"--no-plots": 1.5, "default (plots)": 3.0}


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _timed(argv: list[str], cwd: Path) -> tuple[float, float]:
    """(wall time [s], CPU time, user + system [s]) of a process."""
    t0, c0 = now(), _cpu_children()
    subprocess.run(argv, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return now() - t0, _cpu_children() - c0


def _wall(argv: list[str], cwd: Path) -> float:
    return _timed(argv, cwd)[0]


def _command(out: Path, extra: list[str]) -> tuple[float, float, float]:
    """(wall time of the process [s], the co-simulation call it reports [s], the process's CPU time [s])."""
    wall, cpu = _timed([WETCLUTCH, "downshift", "--quiet", "--output", str(out), *extra], out.parent)
    call = json.loads((out / "kpis.json").read_text())["run"]["wall_time_s"]
    return wall, call, cpu


def _import_profile(top: int = 12) -> list[list]:
    """The ``top`` modules with the longest cumulative import time [s] under ``import wetclutch.cli``
    (name, depth in the import tree, seconds)."""
    err = subprocess.run([PY, "-X", "importtime", "-c", "import wetclutch.cli"], capture_output=True,
                         text=True, check=True).stderr
    rows = []
    for line in err.splitlines():
        parts = line.split("|")
        if len(parts) != 3 or not parts[1].strip().isdigit():
            continue                                   # the header line
        name = parts[2].rstrip()
        depth = (len(name) - len(name.lstrip()) - 1) // 2
        rows.append((int(parts[1]), depth, name.strip()))
    rows.sort(reverse=True)
    return [[name, depth, cum / 1e6] for cum, depth, name in rows[:top]]


def _phases(fmu_dir: Path, out: Path) -> list[list]:
    """The phases after the co-simulation call, in this process: the cached reference and the plots."""
    t0 = now()
    from wetclutch import cosimulation, reference_cache, report, signals
    t_import = now() - t0
    run = cosimulation.run_downshift_cosim(fmu_dir=fmu_dir)
    t0 = now()
    ref, cached = reference_cache.load_or_run("downshift", {})
    t_ref = now() - t0
    t0 = now()
    report.plot_downshift(run.table, out, title="co-simulated downshift", kpis=run.kpis)
    t_plots = now() - t0
    t0 = now()
    report.plot_overlay(run.table, ref.table, out)
    t_overlay = now() - t0
    t0 = now()
    page = report.write_page(out, "downshift (cosim)", report.format_kpi_table(run.kpis, ref.kpis),
                             reference_table=ref.table, columns=signals.cosim_columns("downshift"),
                             visible=[signals.SIGNALS["motor_speed"].cosim], series=run.result.table)
    t_page = now() - t0
    return [["import wetclutch.cosimulation, reference_cache, report", t_import],
            [f"reference_cache.load_or_run (from the cache: {cached})", t_ref],
            ["report.plot_downshift (7 files)", t_plots], ["report.plot_overlay", t_overlay],
            [f"report.write_page (report.html, {page.stat().st_size / 1e6:.1f} MB)", t_page]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="also the import profile and the phases")
    args = ap.parse_args()
    print(machine())
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        tmp = Path(tmp)
        # FMUs built, reference cached: not counted
        _command(tmp / "warm-up", ["--no-plots"])
        bare = min(_wall([PY, "-c", "pass"], tmp) for _ in range(args.repeat))
        imp = min(_wall([PY, "-c", "import wetclutch.cli"], tmp) for _ in range(args.repeat))
        print(table(["what", "s"], [["python -c pass", bare], ["python -c 'import wetclutch.cli'", imp]],
                    f"imports (fresh process, minimum of {args.repeat})"))
        rows, cpus = [], []
        labels = (("--no-plots", ["--no-plots"]), ("default (plots)", []))
        runs = {label: [] for label, _ in labels}
        for i in range(args.repeat):           # alternated, so that a change of the machine's load hits both
            for label, extra in labels:
                runs[label].append(_command(tmp / f"{label[:6].strip('-')}-{i}", extra))
        for label, _ in labels:
            wall, call = min(r[0] for r in runs[label]), min(r[1] for r in runs[label])
            beyond = min(r[0] - r[1] for r in runs[label])
            cpus.append(min(r[2] for r in runs[label]))
            rows.append([f"wetclutch downshift {label}", wall, call, beyond, cpus[-1], TARGETS[label],
                         "met" if beyond <= TARGETS[label] else "missed"])
        print(table(["command (cached reference)", "wall s", "cosim call s", "beyond s", "CPU s", "target s", ""],
                    rows, f"end to end (fresh process, minimum of {args.repeat})"))
        print(f"plots and report.html: {cpus[1] - cpus[0]:+.2f} s of CPU time over --no-plots "
              "(the measure that a loaded machine moves least)")
        if args.profile:
            print(table(["module", "depth", "cumulative s"], _import_profile(),
                        "import profile of wetclutch.cli (python -X importtime, one run)"))
            print(table(["phase", "s"], _phases(common.ROOT / "build" / "fmus", tmp / "phases"),
                        "after the co-simulation call, in process (one run)"))
    print(f"\nload average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
