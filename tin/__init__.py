"""tin: exact, fast terrain modelling from elevation points.

    >>> import tin
    >>> tri = tin.triangulate(points_xy)      # Delaunay triangulation (exact)
"""
from tin.errors import DegenerateInputError
from tin.triangulation import Triangulation, triangulate

__version__ = "0.1.0"

__all__ = ["DegenerateInputError", "Triangulation", "triangulate", "__version__"]
