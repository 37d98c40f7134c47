"""The documented ``wetclutch --engine monolithic`` commands (:mod:`documented_commands`): the monolithic
solver the first time a model's run is asked for, then the run from the tests' kept reference cache (the
default downshift's is the session's ``downshift_reference``), as a user's later runs take it."""
import pytest

from documented_commands import commands, documented_workdir, run_documented  # noqa: F401

pytestmark = pytest.mark.slow   # command lines of the README and the --help epilogs


@pytest.mark.parametrize("where,argv", commands("monolithic"))
def test_documented_command_runs(where, argv, workdir):
    run_documented(where, argv, workdir)
