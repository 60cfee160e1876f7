"""Kernel: a TIN's mesh in canonical order, numbered for memory locality.

Each triangle is rotated to start at its lexicographically smallest vertex (by x, then
y, in input coordinates; vertices are distinct XY positions). The rotation keeps the CCW
order, and each triangle's neighbours turn with it (neighbour ``k`` stays across the
edge opposite vertex ``k``). It makes every formula that reads "the first vertex"
(:func:`tin.mesh.gradients.plane_gradient`, the scan's plane evaluation) depend on the
triangle only, never on how a triangulation happened to store it.

Vertices are numbered in order of first use by the triangles
(:func:`tin.mesh._numbering.first_reference_order`): consecutive triangles are mostly
neighbours, so the rotation, and every later pass, reads nearby memory.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tin.mesh._numbering import first_reference_order

__all__ = ["canonical_mesh"]


@njit(cache=True)
def _canonical(tri, nbr, points):  # type: ignore[no-untyped-def]
    new = first_reference_order(tri, points.shape[0])
    used = 0
    for v in range(new.shape[0]):
        used = max(used, new[v] + 1)
    rows = np.empty(used, dtype=np.int64)
    for v in range(new.shape[0]):
        if new[v] >= 0:
            rows[new[v]] = v
    xy = np.empty((used, 2), dtype=np.float64)
    for i in range(used):
        xy[i, 0], xy[i, 1] = points[rows[i], 0], points[rows[i], 1]
    out_tri = np.empty(tri.shape, dtype=np.int32)
    out_nbr = np.empty(nbr.shape, dtype=np.int32)
    for t in range(tri.shape[0]):
        first = 0
        v0 = new[tri[t, 0]]
        fx, fy = xy[v0, 0], xy[v0, 1]
        for k in range(1, 3):
            v = new[tri[t, k]]
            if xy[v, 0] < fx or (xy[v, 0] == fx and xy[v, 1] < fy):
                first, fx, fy = k, xy[v, 0], xy[v, 1]
        for j in range(3):
            out_tri[t, j] = new[tri[t, (first + j) % 3]]
            out_nbr[t, j] = nbr[t, (first + j) % 3]
    return out_tri, out_nbr, rows, xy


def canonical_mesh(
    triangles: np.ndarray, neighbors: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(triangles, neighbors, vertex_rows, xy)``: the mesh of a triangulation of
    ``points`` (n, 2) with its triangles (m, 3) and neighbours (m, 3) rotated and
    renumbered as the module notes say (int32), the input row of each new vertex and its
    XY (float64, CRS units)."""
    return _canonical(
        np.ascontiguousarray(triangles, dtype=np.int32),
        np.ascontiguousarray(neighbors, dtype=np.int32),
        np.ascontiguousarray(points, dtype=np.float64),
    )
