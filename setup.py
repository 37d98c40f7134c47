"""Compiled helpers of the pure-Python packages (everything else is declared in pyproject.toml).

Each extension is optional: it speeds up a hot loop that also exists in Python, and the
project installs and runs without a C compiler (slower). Only extensions whose sources
exist are declared.
"""
from pathlib import Path

from setuptools import Extension, setup

HERE = Path(__file__).resolve().parent

#: module name -> C sources, relative to this file
NATIVE = {
    "blocks.native._hydraulic": ["blocks/native/hydraulic.c"],
    "blocks.native._stepper": ["blocks/native/stepper.c"],
    "cosim.native._loop": ["cosim/native/loop.c"],
    "wetclutch.native._jerk": ["wetclutch/native/jerk.c"],
}
#: headers the sources include (a change rebuilds them)
HEADERS = {
    "blocks.native._hydraulic": ["blocks/native/rodas3.h"],
    "blocks.native._stepper": ["blocks/native/rodas3.h"],
}

#: flags of one extension beyond -O2 (the jerk filter must round as its Python loop: no FMAs)
FLAGS = {
    "wetclutch.native._jerk": ["-ffp-contract=off"],
}

setup(ext_modules=[Extension(name, sources, depends=HEADERS.get(name, []), optional=True,
                             extra_compile_args=["-O2", *FLAGS.get(name, [])])
                   for name, sources in NATIVE.items() if all((HERE / s).is_file() for s in sources)])
