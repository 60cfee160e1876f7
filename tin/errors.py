"""Exceptions raised by tin."""


class DegenerateInputError(ValueError):
    """The input cannot be triangulated: fewer than 3 distinct points, or all collinear."""
