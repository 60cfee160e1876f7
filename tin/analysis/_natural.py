"""Numba kernel of Sibson's natural-neighbour interpolation on a Delaunay mesh.

For a query point q inside triangle t0, the triangles whose circumcircles hold q strictly
(the Bowyer-Watson cavity, found by exact ``incircle`` tests from t0) are the ones an
insertion of q would destroy; the vertices of the cavity's boundary are q's natural
neighbours. The Sibson coordinate of neighbour v is the area q's new Voronoi cell takes
from v's cell: the convex polygon ``g_prev, c_1, ..., c_j, g_next`` where ``g_prev`` and
``g_next`` are the circumcentres of the new triangles (q, u, v) and (q, v, w) on the two
boundary edges at v, and ``c_1..c_j`` the circumcentres of the cavity triangles around v,
in order. Nothing of the mesh is changed. All coordinates are taken relative to q.

Conventions (mesh as :mod:`tin.delaunay.triangulation`): ``triangles`` CCW,
``neighbors[t, k]`` across the edge opposite corner ``k``.
"""

from __future__ import annotations

import numba
import numpy as np

from tin.predicates import incircle

__all__ = ["natural_values"]


@numba.njit(cache=True)
def _centre(ax, ay, bx, by):
    """Circumcentre of (origin, a, b), relative to the origin."""
    det = 2.0 * (ax * by - ay * bx)
    aa = ax * ax + ay * ay
    bb = bx * bx + by * by
    return (by * aa - ay * bb) / det, (ax * bb - bx * aa) / det


@numba.njit(cache=True)
def _cavity(x, y, triangles, neighbors, t0, qx, qy, mark, stamp, cavity):
    """Triangles whose circumcircle holds q strictly, from t0 (always in); the count.

    ``cavity`` is grown (returned) when full; members get ``mark[t] = stamp``."""
    cavity[0] = t0
    mark[t0] = stamp
    n = 1
    i = 0
    while i < n:
        t = cavity[i]
        i += 1
        for k in range(3):
            u = neighbors[t, k]
            if u < 0 or mark[u] == stamp:
                continue
            a, b, c = triangles[u, 0], triangles[u, 1], triangles[u, 2]
            if incircle(x[a], y[a], x[b], y[b], x[c], y[c], qx, qy) > 0.0:
                if n == cavity.shape[0]:
                    bigger = np.empty(2 * n, dtype=np.int64)
                    bigger[:n] = cavity
                    cavity = bigger
                cavity[n] = u
                mark[u] = stamp
                n += 1
    return n, cavity


@numba.njit(cache=True)
def _stolen_area(x, y, triangles, neighbors, mark, stamp, t, j, qx, qy, cx, cy):
    """Area q's cell takes from the cell of v = triangles[t, j], where the cavity's
    boundary edge (u -> v) is edge ``(j + 1) % 3`` of cavity triangle t."""
    v = triangles[t, j]
    u = triangles[t, (j + 2) % 3]
    gx, gy = _centre(x[u] - qx, y[u] - qy, x[v] - qx, y[v] - qy)
    area = 0.0
    px, py = gx, gy  # shoelace over g_prev, c_1, ..., c_j, g_next
    while True:
        nx, ny = cx[t], cy[t]
        area += px * ny - nx * py
        px, py = nx, ny
        # clockwise around v: across the edge v -> triangles[t, j + 1]
        w = triangles[t, (j + 1) % 3]
        s = neighbors[t, (j + 2) % 3]
        if s < 0 or mark[s] != stamp:
            break
        t = s
        for k in range(3):
            if triangles[t, k] == v:
                j = k
    hx, hy = _centre(x[v] - qx, y[v] - qy, x[w] - qx, y[w] - qy)
    area += px * hy - hx * py
    area += hx * gy - gx * hy
    return 0.5 * abs(area)


@numba.njit(cache=True)
def _one_query(x, y, z, triangles, neighbors, t0, px, py, mark, stamp, cavity, cx, cy):
    """Sibson value at (px, py) in triangle t0 (NaN on the hull boundary); the cavity
    buffer (grown if it had to be)."""
    for k in range(3):
        v = triangles[t0, k]
        if x[v] == px and y[v] == py:
            return z[v], cavity
    n, cavity = _cavity(x, y, triangles, neighbors, t0, px, py, mark, stamp, cavity)
    for c in range(n):
        t = cavity[c]
        a, b, d = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        ux, uy = _centre(x[b] - x[a], y[b] - y[a], x[d] - x[a], y[d] - y[a])
        cx[t] = ux + (x[a] - px)
        cy[t] = uy + (y[a] - py)
    total = 0.0
    value = 0.0
    for c in range(n):
        t = cavity[c]
        for k in range(3):
            s = neighbors[t, k]
            if s >= 0 and mark[s] == stamp:
                continue
            # boundary edge (triangles[t, k+1] -> triangles[t, k+2]): its head is v
            j = (k + 2) % 3
            w = _stolen_area(x, y, triangles, neighbors, mark, stamp, t, j, px, py, cx, cy)
            total += w
            value += w * z[triangles[t, j]]
    if total > 0.0 and np.isfinite(total):
        return value / total, cavity
    return np.nan, cavity


@numba.njit(parallel=True, cache=True)
def natural_values(x, y, z, triangles, neighbors, where, qx, qy, out, n_chunks):
    """Sibson interpolation of z at each query (NaN where ``where < 0``), in ``n_chunks``
    parallel runs of consecutive queries (each with its own scratch arrays).

    A query on a vertex gets its z; one on the hull boundary (its cell would be
    unbounded) gets NaN and is left to the caller."""
    m = triangles.shape[0]
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        mark = np.full(m, -1, dtype=np.int64)
        cavity = np.empty(64, dtype=np.int64)
        cx = np.empty(m)
        cy = np.empty(m)
        for i in range(chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks):
            if where[i] < 0:
                out[i] = np.nan
                continue
            out[i], cavity = _one_query(
                x, y, z, triangles, neighbors, where[i], qx[i], qy[i], mark, i, cavity, cx, cy
            )
    return out
