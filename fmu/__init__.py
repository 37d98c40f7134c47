"""FMI 2.0 Co-Simulation export of the component library (pythonfmu).

``adapter.py`` turns a block or system into a pythonfmu slave; each other
module here is the thin script pythonfmu builds into one component FMU.
``build_fmu.py`` at the repository root builds them all.
"""
