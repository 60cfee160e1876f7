"""Numba kernel that rasterizes a TIN by scanning each triangle's cells once.

Grid convention
---------------
Cell ``(i, j)`` (row ``i`` from the top, column ``j`` from the left) is sampled at its
centre ``(left + (j + 0.5) * xres, top - (i + 0.5) * yres)``. All coordinates handed to
the kernel are *local* (relative to the TIN origin), so they are small numbers.

Which triangle owns a cell centre
---------------------------------
Every triangle visits only the cell centres inside its XY bounding box and keeps those it
covers. The point-in-triangle test uses an exact orientation predicate (a floating-point
filter with an exact expansion fallback, :func:`tin.predicates.orient2d`), evaluated for
each edge in one canonical vertex order, so the two triangles that share an edge always
agree on which side a centre lies. A centre exactly *on* an interior edge or vertex is given
to exactly one triangle by a symbolic perturbation: the centre is treated as if moved an
infinitesimal step in +x (and an even smaller one in +y), so it goes to the triangle on
its right (above, for a horizontal edge). Centres on the convex hull boundary count as
inside. So every cell centre in the closed hull is written by exactly one triangle, except
a centre that sits exactly on a hull vertex, which may be written by two triangles with the
same elevation.
"""

from __future__ import annotations

import math

from numba import njit, prange

from tin.predicates import orient2d
from tin.surface.gradients import plane_gradient


# ---------------------------------------------------------------- coverage test
@njit(inline="always", cache=True)
def _edge(x, y, a, b, on_hull):
    """Constants of the directed edge ``a -> b`` of a CCW triangle for :func:`_inside`.

    The orientation is always evaluated in the canonical vertex order (lower index first)
    and multiplied by ``sign``, so both triangles of an edge compute the same number.
    ``zero_ok`` says whether a point exactly on the edge's line counts as inside: always on
    the hull; on an interior edge when the (+eps, +eps**2) perturbation moves it inward.
    (Written with min/max and selects rather than branches: the order is a coin toss.)
    """
    u = min(a, b)
    v = max(a, b)
    sign = 1.0 if a < b else -1.0
    dy = y[a] - y[b]
    tie = dy if dy != 0.0 else x[b] - x[a]
    return x[u], y[u], x[v], y[v], sign, on_hull or tie > 0.0


@njit(inline="always", cache=True)
def _inside(edge, cx, cy):
    ux, uy, vx, vy, sign, zero_ok = edge
    s = sign * orient2d(ux, uy, vx, vy, cx, cy)
    return s > 0.0 or (s == 0.0 and zero_ok)


# ---------------------------------------------------------------- candidate ranges
@njit(inline="always", cache=True)
def _centre(origin, k, step):
    """Centre coordinate of cell ``k`` along an axis; the one formula used everywhere."""
    return origin + (k + 0.5) * step


@njit(inline="always", cache=True)
def _index_range(lo, hi, origin, inv_step, n):
    """Cells ``[k0, k1)`` that hold every centre in ``[lo, hi]`` (maybe one or two more).

    In cell units the centre of cell ``k`` sits at ``k + 0.5``. A margin of 1e-7 cells,
    far above the rounding of this estimate, keeps the range conservative: a centre exactly
    on the bounding box (a vertex on a cell centre) is never missed, and the exact
    point-in-triangle test rejects the spare cells. ``inv_step`` may be negative (rows run
    from the top down).
    """
    u0 = (lo - origin) * inv_step - 0.5
    u1 = (hi - origin) * inv_step - 0.5
    if u0 > u1:
        u0, u1 = u1, u0
    # Clamp in floating point first so the integer conversion cannot overflow.
    u0 = min(max(u0 - 1e-7, -1.0), n + 1.0)
    u1 = min(max(u1 + 1e-7, -1.0), n + 1.0)
    k0 = max(int(math.ceil(u0)), 0)
    k1 = min(int(math.floor(u1)) + 1, n)
    return k0, max(k0, k1)


# ---------------------------------------------------------------- the kernel
@njit(cache=True)
def _scan_rows(x, y, z, tri, nbr, keep, left, top, xres, yres, row0, row1, out_tri, out_z):
    """Rasterize every kept triangle into the rows ``[row0, row1)`` of the grid."""
    ncols = out_z.shape[1]
    inv_x, inv_y = 1.0 / xres, -1.0 / yres
    for t in range(tri.shape[0]):
        if not keep[t]:
            continue
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        ya, yb, yc = y[a], y[b], y[c]
        i0, i1 = _index_range(min(ya, yb, yc), max(ya, yb, yc), top, inv_y, out_z.shape[0])
        i0, i1 = max(i0, row0), min(i1, row1)
        if i0 >= i1:
            continue
        xa, xb, xc = x[a], x[b], x[c]
        j0, j1 = _index_range(min(xa, xb, xc), max(xa, xb, xc), left, inv_x, ncols)
        if j0 == j1:
            continue
        e0 = _edge(x, y, b, c, nbr[t, 0] < 0)
        e1 = _edge(x, y, c, a, nbr[t, 1] < 0)
        e2 = _edge(x, y, a, b, nbr[t, 2] < 0)
        za = z[a]
        gxt, gyt = plane_gradient(xa, ya, za, xb, yb, z[b], xc, yc, z[c])
        for i in range(i0, i1):
            cy = _centre(top, i, -yres)
            for j in range(j0, j1):
                cx = _centre(left, j, xres)
                if _inside(e0, cx, cy) and _inside(e1, cx, cy) and _inside(e2, cx, cy):
                    out_tri[i, j] = t
                    out_z[i, j] = za + gxt * (cx - xa) + gyt * (cy - ya)


@njit(parallel=True, cache=True)
def scan_triangles(x, y, z, tri, nbr, keep, left, top, xres, yres, out_tri, out_z, nbands):
    """Write the owning triangle and the linear elevation of every covered cell centre.

    Parameters
    ----------
    x, y, z : (n,) float64
        Local vertex coordinates and elevations.
    tri, nbr : (m, 3) int32
        CCW triangles and their neighbours (-1 on the hull).
    keep : (m,) bool
        Triangles to rasterize; cells owned by the others are left untouched.
    left, top, xres, yres : float
        Local outer edges of the grid and the (positive) cell sizes.
    out_tri : (rows, cols) int32, filled with -1 by the caller.
    out_z : (rows, cols) float64, filled with NaN by the caller.
    nbands : int
        The grid is split into this many bands of rows, rasterized in parallel. Each band
        visits the triangles in order and is written by one thread only, so the result is
        the same for any number of bands.
    """
    nrows = out_z.shape[0]
    for band in prange(nbands):
        _scan_rows(
            x,
            y,
            z,
            tri,
            nbr,
            keep,
            left,
            top,
            xres,
            yres,
            band * nrows // nbands,
            (band + 1) * nrows // nbands,
            out_tri,
            out_z,
        )
