"""Fixtures of the FMU tests: the Model Exchange builds of our components (session-scoped,
from tests/fmu_me_runs.py), for every module of tests/fmu/."""
from fmu_me_runs import both_fmus, me_fmus  # noqa: F401
