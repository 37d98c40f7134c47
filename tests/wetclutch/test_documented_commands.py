"""Every command line the project shows its users runs (issue 14 item 1): the extraction of the
lines from README.md and the ``--help`` epilogs, and the commands of neither ``wetclutch`` nor
the monolithic engine (``build_fmu.py``, ``cosim``); the others run in
test_documented_commands_wetclutch.py and test_documented_commands_monolithic.py, beside these on
another worker (:mod:`documented_commands`)."""
import re
import shlex

import pytest

from documented_commands import PARTS, ROOT, RUN, SETUP, commands, part, documented_workdir, run_documented  # noqa: F401

pytestmark = pytest.mark.slow   # every command line of the README and the --help epilogs


def test_the_sources_hold_commands():
    """The extraction finds the README's main job and the --help examples (a broken extraction
    would test nothing), and each of the three modules runs some of them."""
    lines = {p.id for p in RUN}
    assert "wetclutch downshift" in lines
    assert "wetclutch downshift --set HydraulicUnit.bulk_modulus=1.2e8" in lines
    assert "wetclutch downshift --set controller.bulk_modulus=1e8 --no-plots" in lines
    assert any(p.id.startswith("cosim run ") for p in RUN)
    assert {p.values[0] for p in RUN} >= {"README.md", "wetclutch --help"}
    assert {part(p.values[1]) for p in RUN} == set(PARTS)
    assert sum(len(commands(name)) for name in PARTS) == len(RUN)


def test_setup_lines_are_what_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    for param in SETUP:
        argv = param.values[1]
        if argv[1:3] == ["-m", "venv"]:
            assert "python3 -m venv" in ci
        elif argv[0] in (".", "source"):
            assert re.search(r"^\. .*bin/activate", ci, flags=re.M)
        elif "pytest" in argv:
            assert re.search(rf"^{re.escape(shlex.join(argv))}(\s+#.*)?$", ci, flags=re.M)   # exactly the README's
        else:
            assert "pip install" in ci and "-e" in argv and ".[test]" in argv


@pytest.mark.parametrize("where,argv", commands("other"))
def test_documented_command_runs(where, argv, workdir):
    run_documented(where, argv, workdir)
