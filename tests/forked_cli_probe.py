"""A command for tests/test_forked_cli.py: ``python -m forked_cli_probe ACTION [ARG]`` does ACTION, so
that a real Python process and :func:`forked_cli.run` can be compared on it.

Actions: ``return N`` (main returns N), ``usage`` (argparse refuses an option: SystemExit 2),
``raise`` (an uncaught ValueError), ``interrupt`` (an uncaught KeyboardInterrupt), ``hang`` (sleeps),
``big N`` (N lines on stdout and stderr), ``env NAME`` (prints $NAME), ``cwd`` (prints the working
directory), ``stdin`` (prints what it reads from standard input), ``argv0`` (prints sys.argv[0]'s
last name part), ``atexit PATH`` (an exit handler that writes PATH), ``tmp`` (prints tempfile's
folder), ``unicode`` (text beyond ASCII on both streams).
"""
from __future__ import annotations

import argparse
import atexit
import os
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    action, arg = argv[0], (argv[1] if len(argv) > 1 else None)
    if action == "return":
        print("out", flush=False)
        print("err", file=sys.stderr)
        return int(arg)
    if action == "usage":
        argparse.ArgumentParser(prog="probe").parse_args(["--no-such-option"])
    if action == "raise":
        raise ValueError("the probe raised")
    if action == "interrupt":
        raise KeyboardInterrupt
    if action == "hang":
        time.sleep(600)
    if action == "big":
        for i in range(int(arg)):
            print(f"line {i} of stdout")
            print(f"line {i} of stderr", file=sys.stderr)
        return 0
    if action == "env":
        print(os.environ.get(arg, "<unset>"))
    elif action == "cwd":
        print(os.getcwd())
    elif action == "stdin":
        print(repr(sys.stdin.read()))
    elif action == "argv0":
        print(Path(sys.argv[0]).stem)
    elif action == "atexit":
        atexit.register(Path(arg).write_text, "written at exit\n")
    elif action == "tmp":
        print(tempfile.gettempdir())
    elif action == "unicode":
        print("Δp = 3 bar, ω → 0")
        print("µs ✓", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
