"""Numba kernels that evaluate a TIN at query points whose triangle is already known.

All coordinates are local (relative to the TIN origin). A triangle index of -1 means the
point is outside the hull and gives NaN.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def linear(x, y, z, tri, gx, gy, where, qx, qy, out):
    """Elevation of the facet plane under each query point.

    The plane of triangle ``t`` is ``z[a] + gx[t] * (qx - x[a]) + gy[t] * (qy - y[a])``
    with ``a`` its first vertex: the same formula the rasterizer uses, so a plane
    ``z = a*x + b*y + c`` is reproduced to rounding error.
    """
    for k in range(where.shape[0]):
        t = where[k]
        if t < 0:
            out[k] = np.nan
            continue
        a = tri[t, 0]
        out[k] = z[a] + gx[t] * (qx[k] - x[a]) + gy[t] * (qy[k] - y[a])


@njit(cache=True)
def nearest(x, y, z, tri, adj_start, adj, where, qx, qy, out):
    """Elevation of the vertex nearest (in XY) to each query point inside the hull.

    Starts from the closest vertex of the containing triangle and walks the Delaunay graph
    to strictly closer neighbours. In a Delaunay triangulation a vertex with no closer
    neighbour is the nearest vertex overall, so the walk ends at the true nearest vertex
    (one of them, when several are equally near).
    """
    for k in range(where.shape[0]):
        t = where[k]
        if t < 0:
            out[k] = np.nan
            continue
        px = qx[k]
        py = qy[k]
        best = tri[t, 0]
        best_d = (x[best] - px) ** 2 + (y[best] - py) ** 2
        for m in range(1, 3):
            v = tri[t, m]
            d = (x[v] - px) ** 2 + (y[v] - py) ** 2
            if d < best_d:
                best, best_d = v, d
        improved = True
        while improved:
            improved = False
            for s in range(adj_start[best], adj_start[best + 1]):
                v = adj[s]
                d = (x[v] - px) ** 2 + (y[v] - py) ** 2
                if d < best_d:
                    best, best_d = v, d
                    improved = True
                    break
        out[k] = z[best]
