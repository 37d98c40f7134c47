"""The master's base error type: every refusal and failure of ``cosim`` is a :class:`CosimError`.

Kept in a module of its own so that any module of the master (safety checks, slaves, results
folders) can raise it without importing the others.
"""
from __future__ import annotations

__all__ = ["CosimError"]


class CosimError(Exception):
    """Base class of the master's errors. ``component``, ``variable`` and ``time`` when known."""

    def __init__(self, message: str, component: str | None = None, variable: str | None = None,
                 time: float | None = None):
        super().__init__(message)
        self.message = message
        self.component = component
        self.variable = variable
        self.time = time

    def __str__(self) -> str:
        return self.message
