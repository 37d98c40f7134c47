"""The documented ``wetclutch`` commands but the monolithic engine's: the co-simulations, with their
references from the session's reference cache or run into it (:mod:`documented_commands`)."""
import pytest

from documented_commands import commands, documented_workdir, run_documented  # noqa: F401

pytestmark = pytest.mark.slow   # command lines of the README and the --help epilogs


@pytest.mark.parametrize("where,argv", commands("wetclutch"))
def test_documented_command_runs(where, argv, workdir):
    run_documented(where, argv, workdir)
