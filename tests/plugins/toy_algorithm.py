"""A toy master algorithm in a file of its own (tests/cosim/test_algorithm_plugins.py): Jacobi that
records how the execution called it, with one option of its own. Named on the command line as
``--algorithm tests/plugins/toy_algorithm.py:Toy``, or as an entry point."""
from cosim.algorithm import Jacobi, Option


class Toy(Jacobi):
    """Jacobi, stepping exactly as it does; ``calls`` lists the calls of the last run."""

    name = "toy"
    options = Jacobi.options + (Option("toy_label", "text", "plain", "a label the toy records (text)"),)
    calls: list = []

    def setup(self, setup):
        Toy.calls = [("setup", self.option_values["toy_label"], setup.steps)]
        super().setup(setup)

    def initialize(self):
        Toy.calls.append(("initialize",))
        super().initialize()

    def do_step(self, k):
        Toy.calls.append(("do_step", k))
        return super().do_step(k)

    def finish(self):
        Toy.calls.append(("finish",))
