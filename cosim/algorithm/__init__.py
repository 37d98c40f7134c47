"""Master algorithms: the :class:`Algorithm` interface (call order and ownership), Jacobi,
Gauss-Seidel, the master's arrays (:class:`Coupling`) and the registry of names and options.

``base`` (the interface, :class:`Step`, :class:`Option`, the fixed-step base), ``grid`` (the time
grid, :class:`~cosim.algorithm.grid.TimeGrid`), ``coupling`` (``Coupling``,
``Gather``, ``FeedthroughRefresh``), ``jacobi``, ``gauss_seidel``, ``ordering`` (the default
Gauss-Seidel order), ``registry`` (names, plug-ins, command-line options).
"""
from .base import Algorithm, AlgorithmSetup, FixedStepAlgorithm, Option, Step
from .coupling import DEFAULT_REFRESH_SWEEPS, DEFAULT_REFRESH_TOLERANCE, Coupling
from .gauss_seidel import GaussSeidel
from .jacobi import Jacobi
from .ordering import feedback_count, gauss_seidel_order
from .registry import BUILTIN, algorithm_class

__all__ = ["Algorithm", "AlgorithmSetup", "FixedStepAlgorithm", "Option", "Step", "Coupling", "Jacobi", "GaussSeidel",
           "gauss_seidel_order", "feedback_count", "BUILTIN", "algorithm_class", "DEFAULT_REFRESH_TOLERANCE",
           "DEFAULT_REFRESH_SWEEPS"]
