"""A toy master algorithm on a non-uniform grid, in a file of its own, made by following the
checklist "Add a master algorithm" of docs/architecture.md (tests/cosim/test_algorithm_plugins.py
runs it from the command line): Jacobi with hold whose communication steps grow by one base step
each, 1, 2, 3, ... base steps (cut at the stop). It declares what a non-uniform algorithm declares:
``uniform_grid = False`` (one row per point, a ``step_size`` column), its result file
(:meth:`ToyGrid.write_results`: ``toy_steps.txt``, written whole and named in run.json's manifest
by :func:`cosim.output.result_files.write_whole`), its statistics for run.json and the run that
``--estimate-error`` compares with (:meth:`ToyGrid.half_step_options`: at half the base step, the
same first step in seconds)."""
from pathlib import Path

from cosim.algorithm import Algorithm, Option, Step
from cosim.algorithm.coupling import Gather
from cosim.output.result_files import write_whole


class ToyGrid(Algorithm):
    """Steps of ``toy_first``, ``toy_first + 1``, ... base steps; ``calls`` lists the points it was
    called at in the last run."""

    name = "toy-grid"
    options = (Option("toy_first", "integer", 1, "the first communication step, in base steps (then one more "
                      "each step)", minimum=1, metavar="N"),)
    uniform_grid = False
    calls: list = []

    def __init__(self, **options):
        super().__init__(**options)
        self.taken: list[int] = []         # the steps taken [base steps]

    def setup(self, setup):
        super().setup(setup)
        self.c = setup.coupling
        self.n = setup.steps
        self.gather = Gather(setup.coupling, setup.coupling.io, setup.base_step, None)
        self.next = self.option_values["toy_first"]
        ToyGrid.calls = []

    def do_step(self, k):
        ToyGrid.calls.append(k)
        H = min(self.next, self.n - k)
        t, t1 = self.time(k), self.time(k + H)
        self.gather(t)
        for s in self.c.slaves:
            s.write_inputs()
            if not s.do_step(t, t1 - t):
                return Step(k, (s,))
        for s in self.c.slaves:
            s.read_outputs()
        self.taken.append(H)
        self.next += 1
        return Step(k + H)

    def statistics(self):
        return {"steps": len(self.taken), "largest_step_base_steps": max(self.taken, default=0)}

    def write_results(self, folder: Path) -> None:
        write_whole(Path(folder) / "toy_steps.txt", "".join(f"{h}\n" for h in self.taken))

    def half_step_options(self, folder: Path, stop_time: float) -> dict:
        # at half the base step the same first step in seconds is twice as many base steps
        return {"algorithm_options": {"toy_first": 2 * self.option_values["toy_first"]}}
