"""The former module of the algorithms, kept as an import path: they live in :mod:`cosim.algorithm`."""
from .algorithm import (DEFAULT_REFRESH_SWEEPS, DEFAULT_REFRESH_TOLERANCE, Algorithm, Coupling, GaussSeidel,
                        Jacobi, feedback_count, gauss_seidel_order)
from .algorithm.base import EXTRAPOLATIONS
from .algorithm.registry import BUILTIN

ALGORITHMS = tuple(BUILTIN)

__all__ = ["Coupling", "Algorithm", "Jacobi", "GaussSeidel", "gauss_seidel_order", "feedback_count",
           "ALGORITHMS", "EXTRAPOLATIONS", "DEFAULT_REFRESH_TOLERANCE", "DEFAULT_REFRESH_SWEEPS"]
