"""The error of a sweep: a sweep file or a sweep request is wrong (the message says where)."""
from __future__ import annotations

__all__ = ["SweepError"]


class SweepError(ValueError):
    """A sweep file or a sweep request is wrong (the message says where)."""
