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
its right (above, for a horizontal edge). That triangle, when it exists, is the centre's
*owner* whatever the order the triangles are scanned in.

Centres on the convex hull boundary whose perturbed position leaves the hull count as
inside too, by a weaker rule: such a "hull-only" triangle writes a centre only if no
triangle has written it yet, and the owner by the perturbation rule always overwrites. So
every centre has exactly one owner, and only a centre exactly on a hull vertex, with more
than one hull-only triangle touching it, depends on the scan order (the first one wins).

A triangle left out by ``keep`` (``max_edge``) still claims the centres it owns by the
perturbation rule: it writes ``-2 - t`` as their owner and NaN as their value, so a
hull-only neighbour cannot fill them. Callers read ``owner >= 0`` as "has a value".

Windows
-------
The kernel fills a window ``[row_off, row_off + rows) x [col_off, col_off + cols)`` of a
grid whose outer edges are ``left`` and ``top``. Centres are always computed from the
grid's edges and the *grid* indices (:func:`cell_centre`), never from the window's own corner,
so a window's cells are bit-identical to the same cells of the whole grid.
"""

from __future__ import annotations

import math

from numba import njit, prange

from tin.mesh.gradients import plane_gradient
from tin.predicates import orient2d

# ---------------------------------------------------------------- coverage test
OUTSIDE = 0
INSIDE = 1  # inside, or on the edge and moved inside by the (+eps, +eps**2) perturbation
HULL_ONLY = 2  # on a hull edge, and the perturbation moves it out of the hull


@njit(inline="always", cache=True)
def scan_edge(x, y, a, b, on_hull):
    """Constants of the directed edge ``a -> b`` of a CCW triangle for :func:`_side`.

    The orientation is always evaluated in the canonical vertex order (lower index first)
    and multiplied by ``sign``, so both triangles of an edge compute the same number.
    ``tie_in`` says whether a point exactly on the edge's line is moved inside by the
    (+eps, +eps**2) perturbation; ``on_hull`` whether the edge is on the convex hull.
    (Written with min/max and selects rather than branches: the order is a coin toss.)
    """
    u = min(a, b)
    v = max(a, b)
    sign = 1.0 if a < b else -1.0
    dy = y[a] - y[b]
    tie = dy if dy != 0.0 else x[b] - x[a]
    return x[u], y[u], x[v], y[v], sign, tie > 0.0, on_hull


@njit(cache=True)
def _side(edge, cx, cy):
    """OUTSIDE, INSIDE or HULL_ONLY: where ``(cx, cy)`` lies against one edge.

    A plain call, not ``inline="always"``: numba then types and lowers it once, not once
    per edge of :func:`cell_cover` (0.6 s less of a cold compile, the same speed).
    """
    ux, uy, vx, vy, sign, tie_in, on_hull = edge
    s = sign * orient2d(ux, uy, vx, vy, cx, cy)
    if s > 0.0:
        return INSIDE
    if s < 0.0:
        return OUTSIDE
    if tie_in:
        return INSIDE
    return HULL_ONLY if on_hull else OUTSIDE


@njit(inline="always", cache=True)
def cell_cover(e0, e1, e2, cx, cy):
    """OUTSIDE, INSIDE (owner by the perturbation rule) or HULL_ONLY for a triangle."""
    s0 = _side(e0, cx, cy)
    if s0 == OUTSIDE:
        return OUTSIDE
    s1 = _side(e1, cx, cy)
    if s1 == OUTSIDE:
        return OUTSIDE
    s2 = _side(e2, cx, cy)
    if s2 == OUTSIDE:
        return OUTSIDE
    return max(s0, s1, s2)


# ---------------------------------------------------------------- candidate ranges
@njit(inline="always", cache=True)
def cell_centre(origin, k, step):
    """Centre coordinate of cell ``k`` along an axis; the one formula used everywhere."""
    return origin + (k + 0.5) * step


@njit(inline="always", cache=True)
def _index_range(lo, hi, origin, inv_step, k_lo, k_hi):
    """Cells ``[k0, k1)`` within ``[k_lo, k_hi)`` that hold every centre in ``[lo, hi]``
    (maybe one or two more).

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
    u0 = min(max(u0 - 1e-7, k_lo - 1.0), k_hi + 1.0)
    u1 = min(max(u1 + 1e-7, k_lo - 1.0), k_hi + 1.0)
    k0 = max(int(math.ceil(u0)), k_lo)
    k1 = min(int(math.floor(u1)) + 1, k_hi)
    return k0, max(k0, k1)


# ---------------------------------------------------------------- the kernel
@njit(inline="always", cache=True)
def _write(t, kept, cover, value, i, j, out_tri, out_z):
    """Write one covered centre by the ownership rules of the module notes."""
    if cover == HULL_ONLY:
        if kept and out_tri[i, j] == -1:
            out_tri[i, j] = t
            out_z[i, j] = value
    elif kept:
        out_tri[i, j] = t
        out_z[i, j] = value
    else:
        out_tri[i, j] = -2 - t
        out_z[i, j] = math.nan


@njit(cache=True)
def _scan_rows(x, y, z, tri, nbr, keep, grid, row0, row1, col0, col1, out_tri, out_z):
    """Rasterize every triangle into the grid rows ``[row0, row1)`` and columns
    ``[col0, col1)``; ``grid`` is ``(left, top, xres, yres, row_off, col_off)``."""
    left, top, xres, yres, row_off, col_off = grid
    inv_x, inv_y = 1.0 / xres, -1.0 / yres
    for t in range(tri.shape[0]):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        ya, yb, yc = y[a], y[b], y[c]
        i0, i1 = _index_range(min(ya, yb, yc), max(ya, yb, yc), top, inv_y, row0, row1)
        if i0 >= i1:
            continue
        xa, xb, xc = x[a], x[b], x[c]
        j0, j1 = _index_range(min(xa, xb, xc), max(xa, xb, xc), left, inv_x, col0, col1)
        if j0 == j1:
            continue
        e0 = scan_edge(x, y, b, c, nbr[t, 0] < 0)
        e1 = scan_edge(x, y, c, a, nbr[t, 1] < 0)
        e2 = scan_edge(x, y, a, b, nbr[t, 2] < 0)
        za = z[a]
        gxt, gyt = plane_gradient(xa, ya, za, xb, yb, z[b], xc, yc, z[c])
        kept = keep[t]
        for i in range(i0, i1):
            cy = cell_centre(top, i, -yres)
            for j in range(j0, j1):
                cx = cell_centre(left, j, xres)
                cover = cell_cover(e0, e1, e2, cx, cy)
                if cover != OUTSIDE:
                    value = za + gxt * (cx - xa) + gyt * (cy - ya)
                    _write(t, kept, cover, value, i - row_off, j - col_off, out_tri, out_z)


@njit(parallel=True, cache=True)
def scan_window(
    x, y, z, tri, nbr, keep, left, top, xres, yres, row_off, col_off, out_tri, out_z, nbands
):
    """Write the owning triangle and the linear elevation of every covered cell centre of
    a window of the grid (see the module notes for the ownership rules).

    Parameters
    ----------
    x, y, z : (n,) float64
        Local vertex coordinates and elevations.
    tri, nbr : (m, 3) int32
        CCW triangles and their neighbours (-1 on the hull).
    keep : (m,) bool
        Triangles to rasterize; the others only claim their cells (owner ``-2 - t``).
    left, top, xres, yres : float
        Local outer edges of the whole grid and the (positive) cell sizes.
    row_off, col_off : int
        Grid row and column of the window's top-left cell.
    out_tri : (rows, cols) int32, the window, filled with -1 by the caller.
    out_z : (rows, cols) float64, the window, filled with NaN by the caller.
    nbands : int
        The window is split into this many bands of rows, rasterized in parallel. Each band
        visits the triangles in order and is written by one thread only, so the result is
        the same for any number of bands.
    """
    nrows, ncols = out_z.shape
    grid = (left, top, xres, yres, row_off, col_off)
    for band in prange(nbands):
        _scan_rows(
            x,
            y,
            z,
            tri,
            nbr,
            keep,
            grid,
            row_off + band * nrows // nbands,
            row_off + (band + 1) * nrows // nbands,
            col_off,
            col_off + ncols,
            out_tri,
            out_z,
        )


def scan_triangles(x, y, z, tri, nbr, keep, left, top, xres, yres, out_tri, out_z, nbands):
    """:func:`scan_window` on a whole grid (the window at row 0, column 0)."""
    scan_window(x, y, z, tri, nbr, keep, left, top, xres, yres, 0, 0, out_tri, out_z, nbands)
