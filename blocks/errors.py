"""The error types of the block framework (a module of its own, so that :mod:`blocks.parameters`
and :mod:`blocks.core` both use them without importing each other)."""


class BlockError(ValueError):
    """Bad block definition or bad value, with a message naming block and variable."""


class ParameterError(BlockError):
    """A parameter value is unknown, non-finite or outside its declared range."""
