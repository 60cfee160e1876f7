"""Numba kernels of :mod:`tin.mesh.footprint`: the cells of a grid window whose centre a
kept triangle owns, by the parity of the kept region's boundary edges along each row.

Why the mask is exact
---------------------
The scan gives a centre ``c`` to the triangle that holds ``P = c + (eps, eps**2)``
(the symbolic perturbation of :mod:`tin.mesh.scan`): ``owner >= 0`` where that
triangle is kept. ``P`` lies on no line through two vertices, so "``P`` is in a kept
triangle" is the parity of the kept region's boundary edges (edges of a kept triangle
whose neighbour is missing or not kept) that a ray from ``P`` towards ``-x`` crosses.
At ``P``'s height ``cy + eps**2`` an edge is crossed when one end has ``y <= cy`` and
the other ``y > cy`` (exact comparisons), and the crossing lies left of ``P`` when
``orient2d(lower end, upper end, c) <= 0`` (0: ``c`` on the edge, ``P`` right of it).
Each row computes its crossings' ``x`` in floating point, with an error far below
:func:`_margin`; a cell farther than that from every crossing takes the parity from
their order, the others (a centre on or next to a boundary edge) the exact predicate.

The scan's second rule, a centre on a hull edge whose ``P`` leaves the hull
(``HULL_ONLY``): it is inside when a kept triangle gives it that cover and ``P`` is in
no triangle (the parity of the hull edges). Such centres lie exactly on a hull edge,
so only the cells next to the hull edges' crossings, or along a hull edge at a row's
height, are tested, with the scan's own :func:`tin.mesh.scan.cell_cover`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from tin.mesh.scan import HULL_ONLY, cell_centre, cell_cover, scan_edge
from tin.predicates import orient2d

__all__ = ["boundary_edges", "footprint_window"]

_KEPT = 1  # an edge of the kept region's boundary
_HULL = 2  # an edge of the convex hull (of any triangle)


@njit(cache=True)
def boundary_edges(tri, nbr, keep):
    """(e, 4) int64 rows ``(u, v, t, flags)``: the edge ``u -> v`` (CCW in triangle
    ``t``, opposite its vertex ``i``) for every edge on the kept region's boundary or on
    the hull; ``flags`` has :data:`_KEPT` and/or :data:`_HULL`."""
    m = tri.shape[0]
    count = 0
    for t in range(m):
        for i in range(3):
            o = nbr[t, i]
            if o < 0 or (keep[t] and not keep[o]):
                count += 1
    out = np.empty((count, 4), dtype=np.int64)
    e = 0
    for t in range(m):
        for i in range(3):
            o = nbr[t, i]
            hull = o < 0
            kept = keep[t] and (hull or not keep[o])
            if not (hull or kept):
                continue
            out[e, 0] = tri[t, (i + 1) % 3]
            out[e, 1] = tri[t, (i + 2) % 3]
            out[e, 2] = t
            out[e, 3] = (_KEPT if kept else 0) | (_HULL if hull else 0)
            e += 1
    return out


@njit(inline="always", cache=True)
def _row_span(y0, y1, top, yres, nrows_total):
    """Rows ``[i0, i1)`` of the grid (``nrows_total`` of them) that hold every row
    centre ``cy`` with ``y0 <= cy <= y1`` (maybe a few more: each row is checked
    exactly)."""
    u0 = (top - y1) / yres - 0.5
    u1 = (top - y0) / yres - 0.5
    u0 = min(max(u0 - 1e-6, -1.0), nrows_total + 1.0)
    u1 = min(max(u1 + 1e-6, -1.0), nrows_total + 1.0)
    i0 = max(int(math.ceil(u0)) - 1, 0)
    i1 = min(int(math.floor(u1)) + 2, nrows_total)
    return i0, max(i0, i1)


@njit(cache=True)
def _rows_of_edges(x, y, edges, top, yres, row0, row1):
    """CSR ``(start, ids)`` over the rows ``[row0, row1)``: the edges whose closed y
    range may hold the row's centre."""
    nrows = row1 - row0
    start = np.zeros(nrows + 1, dtype=np.int64)
    for e in range(edges.shape[0]):
        ya, yb = y[edges[e, 0]], y[edges[e, 1]]
        i0, i1 = _row_span(min(ya, yb), max(ya, yb), top, yres, row1)
        for i in range(max(i0, row0), i1):
            start[i - row0 + 1] += 1
    for i in range(nrows):
        start[i + 1] += start[i]
    ids = np.empty(start[nrows], dtype=np.int64)
    fill = start[:nrows].copy()
    for e in range(edges.shape[0]):
        ya, yb = y[edges[e, 0]], y[edges[e, 1]]
        i0, i1 = _row_span(min(ya, yb), max(ya, yb), top, yres, row1)
        for i in range(max(i0, row0), i1):
            ids[fill[i - row0]] = e
            fill[i - row0] += 1
    return start, ids


@njit(inline="always", cache=True)
def _margin(xa, xb):
    """A bound (far above the rounding) of the error of :func:`_crossing_x` on an edge
    whose ends are at ``x = xa`` and ``xb`` (local units): about 3.5 ulp of
    ``|xa| + |xb|``, from the two differences, the quotient, the product and the sum."""
    return 64.0 * 2.220446049250313e-16 * (abs(xa) + abs(xb)) + 1e-300


@njit(inline="always", cache=True)
def _crossing_x(xl, yl, xu, yu, cy):
    """Where the edge from ``(xl, yl)`` to ``(xu, yu)`` (``yl <= cy <= yu``, ``yl < yu``)
    meets the line ``y = cy``, in floating point."""
    t = min(max((cy - yl) / (yu - yl), 0.0), 1.0)
    return xl + t * (xu - xl)


@njit(inline="always", cache=True)
def _left_of(x, y, u, v, cx, cy):
    """Whether the ray from ``P = (cx + eps, cy + eps**2)`` towards ``-x`` crosses the
    edge ``u v`` (exact): one end at ``y <= cy`` and the other above, and the edge left
    of ``P``."""
    yu, yv = y[u], y[v]
    if (yu <= cy) == (yv <= cy):
        return False
    lo, up = (u, v) if yu <= cy else (v, u)
    return orient2d(x[lo], y[lo], x[up], y[up], cx, cy) <= 0.0


@njit(cache=True)
def _parity(x, y, edges, ids, lo, hi, flag, cx, cy):
    """Whether ``P`` (of the centre ``(cx, cy)``) is inside the edges ``ids[lo:hi]``
    that carry ``flag``: the parity of those its ray crosses (exact)."""
    inside = False
    for s in range(lo, hi):
        e = ids[s]
        if edges[e, 3] & flag and _left_of(x, y, edges[e, 0], edges[e, 1], cx, cy):
            inside = not inside
    return inside


@njit(cache=True)
def _row(x, y, tri, nbr, edges, ids, lo, hi, cy, left, xres, col0, out, xs, es):
    """Fill ``out`` (one row, columns ``col0..``) with the footprint at height ``cy``."""
    ncols = out.shape[0]
    # crossings of the kept boundary, sorted by x (insertion: a row has few)
    nc, margin = 0, 0.0
    for s in range(lo, hi):
        e = ids[s]
        if not edges[e, 3] & _KEPT:
            continue
        u, v = edges[e, 0], edges[e, 1]
        yu, yv = y[u], y[v]
        if (yu <= cy) == (yv <= cy):
            continue
        lo_v, up_v = (u, v) if yu <= cy else (v, u)
        xc = _crossing_x(x[lo_v], y[lo_v], x[up_v], y[up_v], cy)
        margin = max(margin, _margin(x[u], x[v]))
        r = nc
        while r > 0 and xs[r - 1] > xc:
            xs[r] = xs[r - 1]
            es[r] = es[r - 1]
            r -= 1
        xs[r] = xc
        es[r] = e
        nc += 1
    a, b = 0, 0
    for j in range(ncols):
        cx = cell_centre(left, col0 + j, xres)
        while a < nc and xs[a] < cx - margin:
            a += 1
        while b < nc and xs[b] <= cx + margin:
            b += 1
        inside = (a & 1) == 1
        for s in range(a, b):  # next to a crossing: the exact test
            e = es[s]
            if _left_of(x, y, edges[e, 0], edges[e, 1], cx, cy):
                inside = not inside
        out[j] = inside
    # centres on a hull edge whose P leaves the hull: the scan's HULL_ONLY rule
    for s in range(lo, hi):
        e = ids[s]
        if edges[e, 3] != _KEPT | _HULL:
            continue
        u, v = edges[e, 0], edges[e, 1]
        yu, yv = y[u], y[v]
        if not (min(yu, yv) <= cy <= max(yu, yv)):
            continue
        if yu == yv:  # the edge along the row: every centre on it
            x0, x1 = min(x[u], x[v]), max(x[u], x[v])
        else:
            lo_v, up_v = (u, v) if yu < yv else (v, u)
            x0 = x1 = _crossing_x(x[lo_v], y[lo_v], x[up_v], y[up_v], cy)
        x0 -= _margin(x[u], x[v])
        x1 += _margin(x[u], x[v])
        u0 = min(max((x0 - left) / xres - 0.5, col0 - 2.0), col0 + ncols + 2.0)
        u1 = min(max((x1 - left) / xres - 0.5, col0 - 2.0), col0 + ncols + 2.0)
        j0 = max(int(math.floor(u0)) - 1 - col0, 0)
        j1 = min(int(math.ceil(u1)) + 2 - col0, ncols)
        if j0 >= j1:
            continue
        t = edges[e, 2]
        e0, e1, e2 = _tri_edges(x, y, tri, nbr, t)
        for j in range(j0, j1):
            if out[j]:
                continue
            cx = cell_centre(left, col0 + j, xres)
            if cell_cover(e0, e1, e2, cx, cy) == HULL_ONLY:
                out[j] = not _parity(x, y, edges, ids, lo, hi, _HULL, cx, cy)


@njit(inline="always", cache=True)
def _tri_edges(x, y, tri, nbr, t):
    """The scan's edge constants ``e0, e1, e2`` of triangle ``t``
    (:func:`tin.mesh.scan.scan_edge`, in the scan's order)."""
    a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
    return (
        scan_edge(x, y, b, c, nbr[t, 0] < 0),
        scan_edge(x, y, c, a, nbr[t, 1] < 0),
        scan_edge(x, y, a, b, nbr[t, 2] < 0),
    )


@njit(parallel=True, cache=True)
def footprint_window(x, y, tri, nbr, edges, left, top, xres, yres, row_off, col_off, out, nbands):
    """Fill ``out`` (rows, cols of a window at grid row ``row_off``, column ``col_off``;
    bool) with ``owner >= 0`` of the exact scan; ``edges`` from :func:`boundary_edges`,
    ``left, top, xres, yres`` the grid's local outer edges and (positive) cell sizes,
    as :func:`tin.mesh.scan.scan_window` takes them. ``nbands`` bands of rows run in
    parallel; the result does not depend on it."""
    nrows = out.shape[0]
    start, ids = _rows_of_edges(x, y, edges, top, yres, row_off, row_off + nrows)
    for band in prange(nbands):
        r0, r1 = band * nrows // nbands, (band + 1) * nrows // nbands
        most = 1
        for r in range(r0, r1):
            most = max(most, start[r + 1] - start[r])
        xs = np.empty(most)
        es = np.empty(most, dtype=np.int64)
        for r in range(r0, r1):
            cy = cell_centre(top, row_off + r, -yres)
            _row(x, y, tri, nbr, edges, ids, start[r], start[r + 1], cy, left, xres, col_off,
                 out[r], xs, es)  # fmt: skip
