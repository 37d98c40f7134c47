"""Every command line the project shows its users runs (issue 14 item 1): the commands, and how
one runs, for the three test modules that run them (``tests/wetclutch/test_documented_commands*.py``).

The lines come from where users read them, not from a list kept here: the code blocks of
README.md and the ``--help`` epilogs of ``wetclutch`` and ``cosim`` (every parser and
sub-parser), so a line added there is tested too. Each runs as a user runs it, as a process, in a
fresh working folder that looks like the clone (links to the clone's top-level entries, its own
``results/``), with the virtual environment's ``python``, ``wetclutch`` and ``cosim`` first on
``PATH``. How a line becomes a command:

* ``# ...`` comments are dropped, ``A && B`` are two commands;
* a synopsis' optional parts (``[--out DIR]``, ``[--workers 2 | --scheduler URL]``) are left
  out: the shortest form of the line runs;
* nothing else is changed (no extra ``--no-plots``, no shorter stop time): the longest lines are
  a default ``wetclutch downshift`` (about 3 s, plus its monolithic reference the first time, then
  taken from build/cache/references: :mod:`wetclutch.reference_cache`) and ``python build_fmu.py`` (all FMUs, 20-60 s);
* the environment setup (``python3 -m venv``, ``. .venv/bin/activate``, ``pip install``) and
  the test command (``python -m pytest``) are not run here: they are what CI (``.ci/run``) runs
  on a clean clone, and ``test_setup_lines_are_what_ci_runs`` checks that it does.

The commands are parted among three test modules by what they cost (:func:`part`), so that
pytest-xdist's workers (``--dist loadfile``: each module on one worker) run them side by side: in one
module they were the whole suite's longest module, 2-4 min on one worker while the other had
finished (issue 24 item 2).

The working folder's ``build/`` (what ``cosim info build/fmus/Gearset.fmu`` and the systems of
``systems/`` use, and ``wetclutch`` through ``WETCLUTCH_BUILD_DIR``) starts as a copy of the
session's FMUs: nothing is built or cached in the checkout.
"""
from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PROGRAMS = {"wetclutch", "cosim", "python", "python3", "pip", ".", "source"}


def _commands(line: str) -> list[list[str]]:
    """The commands of one shell line: comments dropped, split at ``&&``, optional ``[...]``
    synopsis parts left out."""
    try:
        tokens = shlex.split(line, comments=True)
    except ValueError:
        return []
    commands, current, depth = [], [], 0
    for tok in tokens:
        if tok == "&&":
            commands.append(current)
            current = []
            continue
        if depth or tok.startswith("["):
            depth += tok.count("[") - tok.count("]")
            continue
        current.append(tok)
    commands.append(current)
    return [c for c in commands if c and c[0] in PROGRAMS]


def readme_commands() -> list[tuple[str, list[str]]]:
    text = (ROOT / "README.md").read_text()
    out = []
    for block in re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.S | re.M):
        for line in block.splitlines():
            out += [("README.md", c) for c in _commands(line)]
    return out


def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def epilog_commands() -> list[tuple[str, list[str]]]:
    from cosim.cli import build_parser as cosim_parser
    from wetclutch.cli import build_parser as wetclutch_parser
    out = []
    for parser in (wetclutch_parser(), cosim_parser()):
        for p in _parsers(parser):
            for line in (p.epilog or "").splitlines():
                out += [(f"{p.prog} --help", c) for c in _commands(line.strip())]
    return out


def _is_setup(argv: list[str]) -> bool:
    """Environment setup and the test command: CI's part (module docstring)."""
    return (argv[0] in (".", "source", "pip") or argv[1:3] in (["-m", "venv"], ["-m", "pip"])
            or argv[1:3] == ["-m", "pytest"])


def _documented() -> tuple[list, list]:
    seen, run, setup = set(), [], []
    for where, argv in readme_commands() + epilog_commands():
        key = tuple(argv)
        if key in seen:
            continue
        seen.add(key)
        (setup if _is_setup(argv) else run).append(pytest.param(where, argv, id=shlex.join(argv)))
    return run, setup


RUN, SETUP = _documented()

#: the test modules that run the commands, by :func:`part`
PARTS = ("monolithic", "wetclutch", "other")


def part(argv: list[str]) -> str:
    """Which of :data:`PARTS` runs the command ``argv``: the monolithic ``wetclutch`` runs (the solver when
    the reference cache does not hold the run yet, 25-40 s each, else taken from there), the other
    ``wetclutch`` commands (the co-simulations and, when the reference cache does not hold them yet, their
    references: :mod:`wetclutch.reference_cache`), and the others (``build_fmu.py``, ``cosim``: 20-60 s
    together)."""
    if argv[0] == "wetclutch":
        return "monolithic" if "monolithic" in argv else "wetclutch"
    return "other"


def commands(name: str) -> list:
    """The parameters (where, argv) of the commands of the part ``name``."""
    return [p for p in RUN if part(p.values[1]) == name]


@pytest.fixture(scope="module", name="workdir")
def documented_workdir(tmp_path_factory, built_fmus):   # imported by the test modules: a folder for each
    """A folder that looks like the clone: links to its top-level entries, but its own results/,
    its own copy of systems/ (whose files refer to ../../build/fmus and write their sweeps' results
    beside them) and of build/ (the session's FMUs and reference cache), so that no command writes
    into the checkout (issue 24 item 1); the commands get ``WETCLUTCH_BUILD_DIR`` = that build/."""
    from wetclutch import systems
    work = tmp_path_factory.mktemp("user")
    for entry in ROOT.iterdir():
        if entry.name not in ("results", "build", "systems") and not entry.name.startswith("."):
            (work / entry.name).symlink_to(entry)
    shutil.copytree(ROOT / "systems", work / "systems")
    # without the files another worker may be writing at this moment (written as *.tmp, then renamed) and
    # its locks: a file listed, then renamed away, would fail the copy
    shutil.copytree(systems.BUILD_DIR, work / "build", symlinks=True,
                    ignore=shutil.ignore_patterns("*.tmp", ".*.lock"))
    return work


def run_documented(where: str, argv: list[str], workdir: Path) -> None:
    """Run ``argv`` (documented in ``where``) as a user does, in ``workdir``: it exits 0 with no traceback."""
    if argv[0] in ("python", "python3"):
        argv = [sys.executable] + argv[1:]
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
               WETCLUTCH_BUILD_DIR=str(workdir / "build"))
    proc = subprocess.run(argv, cwd=workdir, env=env, capture_output=True, text=True, timeout=900)
    tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-6:])
    assert proc.returncode == 0, f"{where}: `{shlex.join(argv)}` exited {proc.returncode}:\n{tail}"
    assert "Traceback" not in proc.stderr, tail
