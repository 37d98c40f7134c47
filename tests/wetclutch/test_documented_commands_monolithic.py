"""The documented ``wetclutch --engine monolithic`` commands: the monolithic solver, run every time
(:mod:`documented_commands`)."""
import pytest

from documented_commands import commands, documented_workdir, run_documented  # noqa: F401

pytestmark = pytest.mark.slow   # command lines of the README and the --help epilogs


@pytest.mark.parametrize("where,argv", commands("monolithic"))
def test_documented_command_runs(where, argv, workdir):
    run_documented(where, argv, workdir)
