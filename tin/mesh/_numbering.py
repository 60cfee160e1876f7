"""Vertex numbering of a TIN for memory locality."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["first_reference_order"]


@njit(cache=True)
def first_reference_order(triangles, n):
    """New number of each of ``n`` vertices: the order of first use in ``triangles``.

    Consecutive triangles of a Delaunay triangulation are mostly neighbours, so numbering
    vertices this way keeps the vertices of nearby triangles nearby in memory (the scan
    reads them far faster). Vertices used by no triangle get -1.
    """
    new = np.full(n, -1, dtype=np.int64)
    k = 0
    for t in range(triangles.shape[0]):
        for m in range(3):
            v = triangles[t, m]
            if new[v] < 0:
                new[v] = k
                k += 1
    return new
