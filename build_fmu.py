"""Build the component FMUs (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_fmu.py [--interface cs|me|both] [--out DIR] [NAME ...]

Builds HydraulicUnit, Gearset, ShiftController, Motor and Vehicle, and the
vendor C FMU vehicle_kmh (fmu/vendor/) by default into build/fmus/, prints what
it built, and exits non-zero with a message on failure. ``--interface me``
builds Gearset, Motor and Vehicle as FMI 2.0 Model Exchange FMUs (default
folder build/fmus-me/), ``--interface both`` with both interfaces
(build/fmus-both/); the default ``cs`` is Co-Simulation. Each component FMU is
self-contained: it runs where Python 3 with numpy and scipy is installed,
without this project (see the README's import guide). A C compiler is needed.
Several builds into one folder may run at once: they take turns (a lock file
in the folder) and every FMU is moved into place whole.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fmu.build import INTERFACES, BuildError, all_names, build  # noqa: E402

DEFAULT_OUT = ROOT / "build" / "fmus"
#: the default folder of each interface (one interface per folder: fmu/build.py)
DEFAULT_OUTS = {"cs": DEFAULT_OUT, "me": ROOT / "build" / "fmus-me", "both": ROOT / "build" / "fmus-both"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="build_fmu.py", description=__doc__.split("\n\n")[0],
                                     epilog=f"FMUs: {', '.join(all_names())}")
    parser.add_argument("names", nargs="*", metavar="NAME", help="FMUs to build (default: all)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: build/fmus, build/fmus-me or build/fmus-both)")
    parser.add_argument("--interface", choices=INTERFACES, default="cs",
                        help="FMI 2.0 Co-Simulation (default), Model Exchange, or both in one FMU")
    args = parser.parse_args(argv)
    args.out = DEFAULT_OUTS[args.interface] if args.out is None else args.out
    try:
        for path in build(args.names, args.out, log=lambda m: print(f"build_fmu.py: {m}", file=sys.stderr),
                          interface=args.interface):
            print(f"built {path}")
    except BuildError as exc:
        print(f"build_fmu.py: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output folder cannot be made or written
        print(f"build_fmu.py: cannot build into {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
