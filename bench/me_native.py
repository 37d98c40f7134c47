"""Systems with Model Exchange components: the Python loop against the compiled loop (issue 28 item 4,
cosim.native.python_slaves), side by side in one process.

    .venv/bin/python bench/me_native.py [--repeat 3] [--c-only]

* ``systems/downshift-me-vehicle``: the downshift with our Vehicle as an FMI 2.0 ME FMU (pythonfmu,
  integrated by the master's CVODE inside the algebraic loop with the Gearset), fixed-step Jacobi at
  1e-4 s with the feedthrough refresh (its system file's settings), 15000 base steps; beside it the
  CS downshift (``systems/downshift``) in the compiled loop, what the ME vehicle costs on top;
* a C system: H (ME harmonic, no inputs) -> G (CS gain) -> F (ME feedthrough) -> K (CS gain), the C
  test FMUs of tests/cfmus and tests/cfmus_me, 10 s at 1e-3 s (10000 base steps), tolerance 1e-6, fixed
  Jacobi with the refresh and the variable-step master (its defaults, rollback: the ME components'
  states through Python).

Per system three runs: the Python loop with CVODE's Python callbacks (what main ran), the Python loop
with the C callbacks (cosim.fmi.me_integrator.C_CALLBACKS), the compiled loop with the C callbacks
(the default now). The runs alternate ``--repeat`` times; each figure is the minimum wall time and
the minimum CPU time of the process (``time.process_time``) over the repeats, the range beside it;
ratios are of the minima, to main's run. The three runs of a system are checked to give the same rows
(bytes) and ME records before they are timed.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import common  # noqa: F401
from common import ROOT, machine, our_fmus, table


def timed(fn):
    """(wall [s], CPU [s], result) of ``fn()``."""
    w, c = time.perf_counter(), time.process_time()
    r = fn()
    return time.perf_counter() - w, time.process_time() - c, r


def side_by_side(runs: dict, repeat: int) -> dict:
    """{name: (wall times, CPU times)} of each ``runs[name]()``, alternating."""
    times = {name: ([], []) for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            wall, cpu, _ = timed(fn)
            times[name][0].append(wall)
            times[name][1].append(cpu)
    return times


def c_chain():
    import cfmu_build
    import cfmu_me_build
    from cosim.ssp.system_model import SystemStructure
    out = ROOT / "build" / "bench" / "me_native"
    cs = {"gain": out / "cs" / "gain.fmu"}
    me = {n: out / "me" / f"{n}.fmu" for n in ("harmonic", "feedthrough")}
    if not all(p.is_file() for p in [*cs.values(), *me.values()]):
        cs, me = cfmu_build.build_all(out / "cs"), cfmu_me_build.build_all(out / "me")

    def make():
        s = SystemStructure(name="chain", start_time=0.0, stop_time=10.0, base_step=1e-3)
        s.add_component("H", me["harmonic"])
        s.add_component("G", cs["gain"])
        s.add_component("F", me["feedthrough"])
        s.add_component("K", cs["gain"])
        s.connect("H.x", "G.u")
        s.connect("G.y", "F.u")
        s.connect("F.y", "K.u")
        return s
    return make


def runner(system, native: bool, c_callbacks: bool = True, **options):
    import cosim
    from cosim.fmi import me_integrator

    def go():
        me_integrator.C_CALLBACKS = c_callbacks
        r = cosim.run(system() if callable(system) else system, native=native, **options)
        assert r.status == "completed" and r.info["engine"] == ("native" if native else "python"), \
            r.info.get("engine_note")
        return r
    return go


def same(*runs) -> None:
    """The runs give the same rows (bytes) and ME records."""
    results = [r() for r in runs]
    for r in results[1:]:
        if r.table.data.tobytes() != results[0].table.data.tobytes() or \
                r.info.get("model_exchange") != results[0].info.get("model_exchange"):
            raise SystemExit("the runs' rows differ")


def three(name: str, system, **options) -> dict:
    """The three runs of a system (module docstring), checked to give the same rows."""
    runs = {f"{name}, Python loop, Python callbacks (main)": runner(system, False, False, **options),
            f"{name}, Python loop, C callbacks": runner(system, False, True, **options),
            f"{name}, compiled loop, C callbacks": runner(system, True, True, **options)}
    same(*runs.values())
    return runs


def groups(c_only: bool) -> dict:
    """{title: {run name: fn}}."""
    out = {}
    if not c_only:
        our_fmus()
        runs = three("ME vehicle", str(ROOT / "systems" / "downshift-me-vehicle"))
        runs["CS vehicle (systems/downshift), compiled loop"] = runner(str(ROOT / "systems" / "downshift"), True)
        out["systems/downshift-me-vehicle, Jacobi 1e-4 s with the refresh, 15000 base steps"] = runs
    make = c_chain()
    runs = three("fixed", make, tolerance=1e-6, feedthrough="refresh")
    runs.update(three("variable", make, tolerance=1e-6, feedthrough="refresh", algorithm="variable"))
    out["C chain H(ME) -> G(CS) -> F(ME) -> K(CS), 10 s at 1e-3 s, refresh, tolerance 1e-6"] = runs
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--c-only", action="store_true", help="only the C system (no pythonfmu FMUs built)")
    a = p.parse_args()
    print(machine())
    for title, runs in groups(a.c_only).items():
        times = side_by_side(runs, a.repeat)
        rows, base = [], None
        for name, (w, c) in times.items():
            if "(main)" in name:                          # the ratios: to the last run of main above
                base = name
            bw, bc = (min(x) for x in times[base])
            rows.append([name, f"{min(w):.3f} [{min(w):.2f}-{max(w):.2f}]", f"{min(w) / bw:.2f}",
                         f"{min(c):.3f} [{min(c):.2f}-{max(c):.2f}]", f"{min(c) / bc:.2f}"])
        print(table(["run", "wall [s]", "wall / main", "CPU [s]", "CPU / main"], rows,
                    f"{title}; minimum [range] of {a.repeat} alternating runs"))
    print(machine())


if __name__ == "__main__":
    Path(ROOT / "build" / "bench").mkdir(parents=True, exist_ok=True)
    main()
