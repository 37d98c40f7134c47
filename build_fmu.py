"""Build the component FMUs (FMI 2.0 Co-Simulation by default) with pythonfmu.

    python build_fmu.py [--interface cs|me|both] [--fmi-version 2|3] [--standalone] [--out DIR] [NAME ...]

Builds HydraulicUnit, Gearset, ShiftController, Motor and Vehicle, and the
vendor C FMU vehicle_kmh (fmu/vendor/) by default into build/fmus/ (or
$WETCLUTCH_BUILD_DIR/fmus/ when that variable is set), prints what
it built, and exits non-zero with a message on failure. ``--interface me``
builds Gearset, Motor and Vehicle as FMI 2.0 Model Exchange FMUs (default
folder build/fmus/me/, where the systems look for them), ``--interface both`` with
both interfaces (build/fmus/both/); the default ``cs`` is Co-Simulation.
``--fmi-version 3`` builds the five components as FMI 3.0 Co-Simulation FMUs
(pythonfmu3 and the FMI 3.0 front end of fmu/fmi3/) into build/fmus/fmi3/. Each component FMU is
self-contained: it runs where Python 3 with numpy and scipy is installed,
without this project (see the README's import guide). A C compiler is needed.
``--standalone`` builds FMUs that need no Python at run time (fmu/standalone/: the components'
generated C in an FMI shell, with their sources; FMI 2.0 or 3.0, Co-Simulation or, with
``--interface me``, Model Exchange) into build/fmus-standalone/ (me/, fmi3/, fmi3/me/ as above),
with the binaries of ``--platforms`` (default ``native``: the host's only; ``all``: x86-64 Linux and
Windows, aarch64 Linux, x86-64 and aarch64 macOS, cross-compiled with the PyPI package ziglang; or a
comma-separated list of platform tuples). ``native`` is the default because the generated C of the
ShiftController and the HydraulicUnit is large: cross-compiling those two for the four other
platforms takes many minutes each (the other components take seconds).
Several builds into one folder may run at once: they take turns (a lock file
in the folder) and every FMU is moved into place whole.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fmu.build import INTERFACES, BuildError, all_names, build  # noqa: E402

#: build/fmus of the checkout, or $WETCLUTCH_BUILD_DIR/fmus (the variable of wetclutch.systems.BUILD_DIR_ENV)
DEFAULT_OUT = Path(os.environ.get("WETCLUTCH_BUILD_DIR") or ROOT / "build") / "fmus"
#: the default folder of each interface (one interface per folder: fmu/build.py)
DEFAULT_OUTS = {"cs": DEFAULT_OUT, "me": DEFAULT_OUT / "me", "both": DEFAULT_OUT / "both"}
#: the default folder of the FMI 3.0 builds
DEFAULT_OUT_FMI3 = DEFAULT_OUT / "fmi3"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="build_fmu.py", description=__doc__.split("\n\n")[0],
                                     epilog=f"FMUs: {', '.join(all_names())}")
    parser.add_argument("names", nargs="*", metavar="NAME", help="FMUs to build (default: all)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: build/fmus, build/fmus/me, build/fmus/both or "
                             "build/fmus/fmi3)")
    parser.add_argument("--interface", choices=INTERFACES, default="cs",
                        help="FMI 2.0 Co-Simulation (default), Model Exchange, or both in one FMU")
    parser.add_argument("--fmi-version", choices=("2", "3"), default="2",
                        help="FMI 2.0 (default) or FMI 3.0 Co-Simulation (the five components)")
    parser.add_argument("--standalone", action="store_true",
                        help="FMUs without Python: the generated C in an FMI shell, with its sources "
                             "(default folder build/fmus-standalone)")
    parser.add_argument("--platforms", default=None, metavar="LIST",
                        help="with --standalone: the binaries, 'native' (default: the host's), 'all' "
                             "(x86_64-linux, x86_64-windows, aarch64-linux, x86_64-darwin, aarch64-darwin; "
                             "slow for ShiftController and HydraulicUnit) or a comma-separated list")
    args = parser.parse_args(argv)
    if args.standalone:
        return _standalone(parser, args)
    if args.platforms is not None:
        parser.error("--platforms: with --standalone only (the pythonfmu FMUs run on x86-64 Linux)")
    if args.fmi_version == "3" and args.interface != "cs":
        parser.error("--fmi-version 3 builds Co-Simulation FMUs only (--interface cs)")
    if args.out is None:
        args.out = DEFAULT_OUT_FMI3 if args.fmi_version == "3" else DEFAULT_OUTS[args.interface]
    try:
        if args.fmi_version == "3":
            from fmu.build import COMPONENTS
            from fmu.fmi3.build import build_fmi3
            paths = [build_fmi3(name, args.out) for name in (args.names or COMPONENTS)]
        else:
            paths = build(args.names, args.out, log=lambda m: print(f"build_fmu.py: {m}", file=sys.stderr),
                          interface=args.interface)
        for path in paths:
            print(f"built {path}")
    except BuildError as exc:
        print(f"build_fmu.py: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output folder cannot be made or written
        print(f"build_fmu.py: cannot build into {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: the FMUs already moved into place are whole, the others untouched
        print(f"build_fmu.py: interrupted by SIGINT; the FMUs built so far are in {args.out}", file=sys.stderr)
        return 130
    return 0


def _standalone(parser, args) -> int:
    """``--standalone``: fmu.standalone.build."""
    from fmu.standalone.build import DEFAULT_DIR, build_standalone, folder, parse_platforms
    if args.interface == "both":
        parser.error("--standalone builds --interface cs or me (one interface per FMU)")
    version = int(args.fmi_version)
    out = args.out or folder(DEFAULT_DIR, args.interface, version)
    try:
        platforms = parse_platforms(args.platforms or "native")
        for path in build_standalone(args.names, out, args.interface, version,
                                     log=lambda m: print(f"build_fmu.py: {m}", file=sys.stderr),
                                     platforms=platforms):
            print(f"built {path}")
    except BuildError as exc:
        print(f"build_fmu.py: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"build_fmu.py: cannot build into {out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"build_fmu.py: interrupted by SIGINT; the FMUs built so far are in {out}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
