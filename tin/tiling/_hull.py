"""Convex hull corners of a large chunk of points, fast: an exact octagon prefilter.

Sorting every point of a chunk for the hull costs more than decoding it. The extreme
points in eight directions (the Akl-Toussaint heuristic; then 64 on what is left)
span a polygon; a point
strictly inside it (exact :func:`~tin.predicates.orient2d`, strictly left of every
edge, so winding at least once) lies strictly inside the hull and is no corner. Only
the points left are sorted (:func:`tin.tiling.certify.convex_hull`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from tin.predicates import orient2d

__all__ = ["hull_corners"]

_FINER = 256  # points left after the octagon above which a 64-gon filters again
_FINER_SIDES = 64


def hull_corners(xy: np.ndarray) -> np.ndarray:
    """The strict corners of the convex hull of the ``(n, 2)`` points ``xy``, CCW (both
    ends of a degenerate hull; none for no point), as an ``(m, 2)`` float64 array."""
    from tin.tiling.certify import convex_hull

    if len(xy) == 0:
        return np.empty((0, 2), dtype=np.float64)
    x = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
    y = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
    # Extremes in directions of increasing angle: E, NE, N, NW, W, SW, S, SE; then, on
    # what is left, in 64 directions (a boundary that is far from an octagon).
    octagon = np.array(
        [
            np.argmax(x),
            np.argmax(x + y),
            np.argmax(y),
            np.argmax(y - x),
            np.argmin(x),
            np.argmin(x + y),
            np.argmin(y),
            np.argmax(x - y),
        ],
        dtype=np.int64,
    )
    left = np.flatnonzero(_not_strictly_inside(x, y, octagon))
    x, y = x[left], y[left]
    if len(x) > _FINER:
        angles = np.linspace(0.0, 2 * np.pi, _FINER_SIDES, endpoint=False)
        polygon = np.argmax(np.outer(np.cos(angles), x) + np.outer(np.sin(angles), y), axis=1)
        left = np.flatnonzero(_not_strictly_inside(x, y, polygon.astype(np.int64)))
        x, y = x[left], y[left]
    corners = convex_hull(x, y)
    if len(corners) < 3:  # all on a line, or one point: the two extreme points
        order = np.lexsort((y, x))
        corners = np.unique(order[[0, -1]])
    return np.column_stack([x[corners], y[corners]])


@njit(cache=True)
def _not_strictly_inside(x, y, polygon):  # type: ignore[no-untyped-def]  # numba kernel
    """True for the points not strictly left of every edge of the closed ``polygon``
    (edges of zero length left out)."""
    n = x.shape[0]
    m = polygon.shape[0]
    out = np.ones(n, dtype=np.bool_)
    for i in range(n):
        inside = True
        edges = 0
        for k in range(m):
            a = polygon[k]
            b = polygon[k + 1] if k + 1 < m else polygon[0]
            if x[a] == x[b] and y[a] == y[b]:
                continue  # one point extreme in two directions: no edge
            edges += 1
            if orient2d(x[a], y[a], x[b], y[b], x[i], y[i]) <= 0.0:
                inside = False
                break
        out[i] = not (inside and edges > 0)
    return out
