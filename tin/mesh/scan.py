"""Numba kernels that rasterize a TIN by scanning each triangle's cells once.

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
every centre has exactly one owner; a centre exactly on a hull vertex, with more than
one hull-only triangle touching it, goes to the first of them in the mesh's triangle
order (the kernel writes hull-only centres in a second pass, in that order, so the
first pass may take the triangles in any order).

A triangle left out by ``keep`` (``max_edge``) still claims the centres it owns by the
perturbation rule: it writes ``-2 - t`` as their owner and NaN as their value, so a
hull-only neighbour cannot fill them. Callers read ``owner >= 0`` as "has a value".

Order and speed
---------------
The kernel reads the mesh as a :class:`ScanLayout`: its triangles in stripes of rows
(each from west to east) and its vertices renumbered for them (:func:`scan_layout`), so
the cells and vertices a triangle touches are near those of the triangle before (the
mesh's own order costs about 1.5 times as much at 10^6 points; :meth:`LiftedMesh.scan_layout
<tin.mesh.LiftedMesh.scan_layout>` makes it once per mesh). :func:`plain_layout` gives
the same kernel the mesh in its own order. Each candidate centre is
tested by three float filters and one branch (:func:`quick_cover`), the exact predicate
only where they cannot decide. The result is the same bits in any layout.

Windows
-------
The kernel fills a window ``[row_off, row_off + rows) x [col_off, col_off + cols)`` of a
grid whose outer edges are ``left`` and ``top``. Centres are always computed from the
grid's edges and the *grid* indices (:func:`cell_centre`), never from the window's own corner,
so a window's cells are bit-identical to the same cells of the whole grid.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from tin.mesh._numbering import first_reference_order
from tin.mesh.gradients import plane_gradient
from tin.predicates import orient2d, orient2d_filter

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


@njit(inline="always", cache=True)
def _side(edge, cx, cy):
    """OUTSIDE, INSIDE or HULL_ONLY: where ``(cx, cy)`` lies against one edge."""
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
def _fast_edge(a, b, xa, ya, xb, yb):
    """:func:`scan_edge`'s canonical end points and sign of the edge ``a -> b`` (whose
    coordinates are at hand), without the tie and hull flags."""
    lower = a < b
    ux, uy = (xa, ya) if lower else (xb, yb)
    vx, vy = (xb, yb) if lower else (xa, ya)
    return ux, uy, vx, vy, 1.0 if lower else -1.0


@njit(inline="always", cache=True)
def _outside_side(edge, cx, cy):
    """``(outside, certain)`` of one edge by orient2d's float filter: ``outside`` is
    only meaningful when ``certain``."""
    ux, uy, vx, vy, sign = edge
    det, certain = orient2d_filter(ux, uy, vx, vy, cx, cy)
    return sign * det < 0.0, certain


@njit(inline="always", cache=True)
def quick_cover(f0, f1, f2, cx, cy):
    """-1 if the centre is certainly OUTSIDE the triangle of the edges ``f0, f1, f2``
    (:func:`_fast_edge`), 1 if certainly INSIDE (strictly), 0 if :func:`cell_cover`
    must decide (a filter undecided: on an edge or very near it).

    The same answer as :func:`cell_cover` whenever it is not 0: a side the filter
    decides has orient2d's sign, and the cover is OUTSIDE as soon as one side is.
    Written with ``&`` and ``|``, so the three tests cost one branch."""
    o0, k0 = _outside_side(f0, cx, cy)
    o1, k1 = _outside_side(f1, cx, cy)
    o2, k2 = _outside_side(f2, cx, cy)
    if (o0 & k0) | (o1 & k1) | (o2 & k2):
        return -1
    return 1 if k0 & k1 & k2 else 0


class ScanLayout(NamedTuple):
    """The mesh as the scan reads it (:func:`scan_layout`): the triangles in stripes of
    rows, each stripe from west to east, and the vertices renumbered in order of first
    use by them, so the cells a triangle writes and the vertices it reads are near
    those of the triangles before it (the mesh's own order is that of the triangulation,
    far less local: the scan costs about 1.5 times as much in it at 10^6 points).

    ``x, y, z`` (n,) the vertices; ``tri`` (m, 3) int32 the triangles, each with its
    vertices in the mesh's order (so the same plane and the same first vertex);
    ``hull`` (m,) uint8, bit ``k`` set when edge ``k`` is on the hull; ``ids`` (m,) int32
    the mesh's number of each triangle; ``hull_rows`` the rows of ``tri`` with a hull
    edge, in the order of the mesh's numbers; ``stripes`` (s + 1,) int64, where each
    stripe's rows of ``tri`` start (and the end), and ``stripe_y`` (s, 2) the lowest and
    highest y of its triangles' vertices (a band of rows reads only the stripes that
    reach it)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    tri: np.ndarray
    hull: np.ndarray
    ids: np.ndarray
    hull_rows: np.ndarray
    stripes: np.ndarray
    stripe_y: np.ndarray


#: Height of a stripe of :func:`scan_layout`, in mean point spacings (a stripe of 4 m at
#: 10^6 points over 1000 x 1000 m); measured: 4 rows of 1 m cells per stripe cost 20 %
#: less than 1, and as little as an order along a Z curve.
STRIPE_SPACINGS = 4.0


@njit(cache=True)
def _hull_bits(nbr):
    """``hull`` and ``hull_rows`` of :class:`ScanLayout` in the mesh's own order."""
    m = nbr.shape[0]
    hull = np.zeros(m, dtype=np.uint8)
    n_hull = 0
    for t in range(m):
        for k in range(3):
            if nbr[t, k] < 0:
                hull[t] |= np.uint8(1 << k)
        if hull[t] != 0:
            n_hull += 1
    rows = np.empty(n_hull, dtype=np.int32)
    n_hull = 0
    for t in range(m):
        if hull[t] != 0:
            rows[n_hull] = t
            n_hull += 1
    return hull, rows


def plain_layout(x, y, z, tri, nbr):
    """The mesh in its own order as a :class:`ScanLayout` (one stripe, no copies but
    the hull flags): the kernel's result is the same bits as on :func:`scan_layout`'s,
    which costs about one scan to make."""
    x, y, z = (np.ascontiguousarray(a, dtype=np.float64) for a in (x, y, z))
    tri = np.ascontiguousarray(tri, dtype=np.int32)
    hull, hull_rows = _hull_bits(np.ascontiguousarray(nbr, dtype=np.int32))
    m = tri.shape[0]
    low, high = (float(y.min()), float(y.max())) if y.shape[0] else (0.0, 0.0)
    stripes = np.array([0, m], dtype=np.int64)
    stripe_y = np.array([[low, high]]) if m else np.zeros((0, 2))
    if not m:
        stripes = np.zeros(1, dtype=np.int64)
    ids = np.arange(m, dtype=np.int32)
    return ScanLayout(x, y, z, tri, hull, ids, hull_rows, stripes, stripe_y)


@njit(cache=True)
def _stripe_order(x, y, tri, height):
    """The triangles sorted by stripe (from the top, of ``height``, by the centroid) and,
    within one, by the centroid's x in quarters of a stripe, ties in the mesh's order
    (a counting sort by stripe, then one per stripe by column); and each triangle's
    stripe. (Sorting by stripe only was measured: natural neighbours then cost 10 %
    more than in the mesh's order, instead of 15 % less.)"""
    m = tri.shape[0]
    stripe = np.empty(m, dtype=np.int64)
    col = np.empty(m, dtype=np.int64)
    y_top, x_left = y.max(), x.min()
    limit = 1 << 22  # keys beyond (a strip 10^6 spacings long) share the last bucket
    n_stripes = n_cols = 1
    for t in range(m):
        a, b, c = tri[t, 0], tri[t, 1], tri[t, 2]
        s = int(min(max((y_top - (y[a] + y[b] + y[c]) / 3.0) / height, 0.0), limit))
        k = int(min(max(((x[a] + x[b] + x[c]) / 3.0 - x_left) / (0.25 * height), 0.0), limit))
        stripe[t], col[t] = s, k
        n_stripes, n_cols = max(n_stripes, s + 1), max(n_cols, k + 1)
    by_stripe, bounds = _counting_sort(stripe, n_stripes, np.arange(m))
    col_sorted = col[by_stripe]  # one gather: each stripe's columns then lie together
    order = np.empty(m, dtype=np.int64)
    for s in range(n_stripes):  # each stripe's triangles by column, in cache
        lo, hi = bounds[s], bounds[s + 1]
        part, _ = _counting_sort(col_sorted[lo:hi], n_cols, np.arange(hi - lo))
        order[lo:hi] = by_stripe[lo:hi][part]
    return order, stripe


@njit(cache=True)
def _counting_sort(key, n_keys, items):
    """``items`` stably sorted by ``key[item]`` (integers in ``[0, n_keys)``), and where
    each key's items start (``n_keys + 1`` bounds)."""
    lo, hi = n_keys, 0
    for t in items:
        lo, hi = min(lo, key[t]), max(hi, key[t] + 1)
    bounds = np.zeros(n_keys + 1, dtype=np.int64)
    if lo >= hi:
        return items.copy(), bounds
    start = np.zeros(hi - lo + 1, dtype=np.int64)
    for t in items:
        start[key[t] - lo + 1] += 1
    for k in range(hi - lo):
        start[k + 1] += start[k]
    bounds[lo + 1 : hi + 1] = start[1:]
    bounds[hi + 1 :] = items.shape[0]
    out = np.empty(items.shape[0], dtype=np.int64)
    for t in items:
        out[start[key[t] - lo]] = t
        start[key[t] - lo] += 1
    return out, bounds


@njit(cache=True)
def _stripe_table(stripe, order, y, sorted_tri):
    """``stripes`` and ``stripe_y`` of :class:`ScanLayout` (``stripe`` of each triangle
    of the mesh, ``order`` the sorted one)."""
    m = order.shape[0]
    count = 0
    for p in range(m):
        if p == 0 or stripe[order[p]] != stripe[order[p - 1]]:
            count += 1
    stripes = np.empty(count + 1, dtype=np.int64)
    stripe_y = np.empty((count, 2))
    s = -1
    for p in range(m):
        if p == 0 or stripe[order[p]] != stripe[order[p - 1]]:
            s += 1
            stripes[s] = p
            stripe_y[s, 0], stripe_y[s, 1] = np.inf, -np.inf
        for k in range(3):
            v = y[sorted_tri[p, k]]
            stripe_y[s, 0] = min(stripe_y[s, 0], v)
            stripe_y[s, 1] = max(stripe_y[s, 1], v)
    stripes[count] = m
    return stripes, stripe_y


@njit(cache=True)
def _gather_layout(x, y, z, tri, nbr, order):
    """The arrays of :class:`ScanLayout` for the triangles in ``order``."""
    m = order.shape[0]
    ids = order.astype(np.int32)
    sorted_tri = np.empty((m, 3), dtype=np.int32)
    for p in range(m):
        for k in range(3):
            sorted_tri[p, k] = tri[order[p], k]
    new = first_reference_order(sorted_tri, x.shape[0])
    used = 0
    for v in range(new.shape[0]):
        used = max(used, new[v] + 1)
    nx, ny, nz = np.empty(used), np.empty(used), np.empty(used)
    for v in range(new.shape[0]):
        if new[v] >= 0:
            nx[new[v]], ny[new[v]], nz[new[v]] = x[v], y[v], z[v]
    hull = np.zeros(m, dtype=np.uint8)
    n_hull = 0
    for p in range(m):
        for k in range(3):
            sorted_tri[p, k] = new[sorted_tri[p, k]]
            if nbr[order[p], k] < 0:
                hull[p] |= np.uint8(1 << k)
        if hull[p] != 0:
            n_hull += 1
    position = np.empty(m, dtype=np.int32)
    for p in range(m):
        position[order[p]] = p
    hull_rows = np.empty(n_hull, dtype=np.int32)
    k = 0
    for t in range(m):  # the mesh's order
        if hull[position[t]] != 0:
            hull_rows[k] = position[t]
            k += 1
    return nx, ny, nz, sorted_tri, hull, ids, hull_rows


def scan_layout(x, y, z, tri, nbr):
    """The :class:`ScanLayout` of a mesh (local ``x, y, z``; ``tri, nbr`` (m, 3))."""
    x, y, z = (np.ascontiguousarray(a, dtype=np.float64) for a in (x, y, z))
    tri = np.ascontiguousarray(tri, dtype=np.int32)
    nbr = np.ascontiguousarray(nbr, dtype=np.int32)
    if tri.shape[0] == 0:
        empty = np.zeros(0, dtype=np.int32)
        none = (np.zeros(1, dtype=np.int64), np.zeros((0, 2)))
        return ScanLayout(x, y, z, tri, np.zeros(0, np.uint8), empty, empty, *none)
    area = float(np.ptp(x) * np.ptp(y)) if x.shape[0] else 0.0
    spacing = math.sqrt(area / max(int(x.shape[0]), 1))
    height = STRIPE_SPACINGS * spacing
    if not (math.isfinite(height) and height > 0.0):
        height = 1.0
    order, stripe = _stripe_order(x, y, tri, height)
    arrays = _gather_layout(x, y, z, tri, nbr, order)
    return ScanLayout(*arrays, *_stripe_table(stripe, order, arrays[1], arrays[3]))


@njit(inline="always", cache=True)
def _value(xa, ya, za, gx, gy, cx, cy):
    """The facet plane under the centre, from the triangle's first vertex."""
    return za + gx * (cx - xa) + gy * (cy - ya)


@njit(cache=True)
def _scan_rows(
    x, y, z, tri, hull, ids, hull_rows, stripes, stripe_y, keep, grid, rows, cols, out_tri,
    out_z,
):  # fmt: skip
    """Rasterize the triangles of a :class:`ScanLayout` into the grid rows ``rows =
    (row0, row1)`` and columns ``cols = (col0, col1)``; ``grid`` is ``(left, top, xres,
    yres, row_off, col_off)``.

    The band's cells are set to -1 and NaN first (so the threads, not the caller, touch
    the memory first). Then every triangle of the stripes that reach the band's rows,
    in the layout's order, writes the centres it holds by the
    perturbation rule: each candidate of its bounding box is tested by
    :func:`quick_cover` (three float filters, one branch), and only the few it cannot
    decide by :func:`cell_cover` (the exact predicate, the tie rule). The plane's
    gradient is computed at the first centre a triangle holds (at 10^6 points on
    10^6 cells, half the triangles with a candidate hold none). Then the hull triangles,
    in the mesh's order, write their hull-only centres that no triangle holds: the rule
    of the module notes, whatever order the first pass took."""
    left, top, xres, yres, row_off, col_off = grid
    row0, row1 = rows
    col0, col1 = cols
    if row0 >= row1 or col0 >= col1:
        return
    out_tri[row0 - row_off : row1 - row_off, :] = -1
    out_z[row0 - row_off : row1 - row_off, :] = math.nan
    # a triangle with a centre of the band in its closed XY box reaches these y values
    cy_high, cy_low = cell_centre(top, row0, -yres), cell_centre(top, row1 - 1, -yres)
    for s in range(stripes.shape[0] - 1):
        if stripe_y[s, 0] > cy_high or stripe_y[s, 1] < cy_low:
            continue
        _scan_stripe(x, y, z, tri, hull, ids, keep, grid, rows, cols, out_tri, out_z,
            stripes[s], stripes[s + 1])  # fmt: skip
    _scan_hull(x, y, z, tri, hull, ids, hull_rows, keep, grid, rows, cols, out_tri, out_z)


@njit(inline="always", cache=True)
def _scan_stripe(x, y, z, tri, hull, ids, keep, grid, rows, cols, out_tri, out_z, p0, p1):
    """The first pass of :func:`_scan_rows` on the layout's rows ``[p0, p1)``."""
    left, top, xres, yres, row_off, col_off = grid
    row0, row1 = rows
    col0, col1 = cols
    inv_x, inv_y = 1.0 / xres, -1.0 / yres
    for p in range(p0, p1):
        a, b, c = tri[p, 0], tri[p, 1], tri[p, 2]
        ya, yb, yc = y[a], y[b], y[c]
        i0, i1 = _index_range(min(ya, yb, yc), max(ya, yb, yc), top, inv_y, row0, row1)
        if i0 >= i1:
            continue
        xa, xb, xc = x[a], x[b], x[c]
        j0, j1 = _index_range(min(xa, xb, xc), max(xa, xb, xc), left, inv_x, col0, col1)
        if j0 == j1:
            continue
        f0 = _fast_edge(b, c, xb, yb, xc, yc)
        f1 = _fast_edge(c, a, xc, yc, xa, ya)
        f2 = _fast_edge(a, b, xa, ya, xb, yb)
        za = z[a]
        gxt = gyt = math.nan
        graded = False
        for i in range(i0, i1):
            cy = cell_centre(top, i, -yres)
            for j in range(j0, j1):
                cx = cell_centre(left, j, xres)
                quick = quick_cover(f0, f1, f2, cx, cy)
                if quick < 0:
                    continue
                if quick == 0:
                    h = hull[p]
                    e0 = scan_edge(x, y, b, c, (h & 1) != 0)
                    e1 = scan_edge(x, y, c, a, (h & 2) != 0)
                    e2 = scan_edge(x, y, a, b, (h & 4) != 0)
                    if cell_cover(e0, e1, e2, cx, cy) != INSIDE:
                        continue  # outside, or hull-only: the second pass
                if not graded:
                    gxt, gyt = plane_gradient(xa, ya, za, xb, yb, z[b], xc, yc, z[c])
                    graded = True
                t = ids[p]
                if keep[t]:
                    out_tri[i - row_off, j - col_off] = t
                    out_z[i - row_off, j - col_off] = _value(xa, ya, za, gxt, gyt, cx, cy)
                else:
                    out_tri[i - row_off, j - col_off] = -2 - t
                    out_z[i - row_off, j - col_off] = math.nan


@njit(inline="always", cache=True)
def _scan_hull(x, y, z, tri, hull, ids, hull_rows, keep, grid, rows, cols, out_tri, out_z):
    """The second pass of :func:`_scan_rows`: hull-only centres, in the mesh's order."""
    left, top, xres, yres, row_off, col_off = grid
    row0, row1 = rows
    col0, col1 = cols
    inv_x, inv_y = 1.0 / xres, -1.0 / yres
    for q in range(hull_rows.shape[0]):
        p = hull_rows[q]
        t = ids[p]
        if not keep[t]:
            continue  # a triangle left out writes no hull-only centre
        a, b, c = tri[p, 0], tri[p, 1], tri[p, 2]
        ya, yb, yc = y[a], y[b], y[c]
        i0, i1 = _index_range(min(ya, yb, yc), max(ya, yb, yc), top, inv_y, row0, row1)
        xa, xb, xc = x[a], x[b], x[c]
        j0, j1 = _index_range(min(xa, xb, xc), max(xa, xb, xc), left, inv_x, col0, col1)
        h = hull[p]
        e0 = scan_edge(x, y, b, c, (h & 1) != 0)
        e1 = scan_edge(x, y, c, a, (h & 2) != 0)
        e2 = scan_edge(x, y, a, b, (h & 4) != 0)
        for i in range(i0, i1):
            cy = cell_centre(top, i, -yres)
            for j in range(j0, j1):
                if out_tri[i - row_off, j - col_off] != -1:
                    continue
                cx = cell_centre(left, j, xres)
                if cell_cover(e0, e1, e2, cx, cy) == HULL_ONLY:
                    gxt, gyt = plane_gradient(xa, ya, z[a], xb, yb, z[b], xc, yc, z[c])
                    out_tri[i - row_off, j - col_off] = t
                    out_z[i - row_off, j - col_off] = _value(xa, ya, z[a], gxt, gyt, cx, cy)


@njit(parallel=True, cache=True)
def scan_layout_window(
    x, y, z, tri, hull, ids, hull_rows, stripes, stripe_y, keep, left, top, xres, yres,
    row_off, col_off, out_tri, out_z, nbands,
):  # fmt: skip
    """Write the owning triangle and the linear elevation of every covered cell centre of
    a window of the grid (see the module notes for the ownership rules).

    Parameters
    ----------
    x, y, z, tri, hull, ids, hull_rows, stripes, stripe_y
        The mesh's :class:`ScanLayout` (local units).
    keep : (m,) bool
        Triangles to rasterize, by the mesh's numbers; the others only claim their
        cells (owner ``-2 - t``).
    left, top, xres, yres : float
        Local outer edges of the whole grid and the (positive) cell sizes.
    row_off, col_off : int
        Grid row and column of the window's top-left cell.
    out_tri : (rows, cols) int32, the window (all of it is written: -1 where no owner).
    out_z : (rows, cols) float64, the window (NaN where no value).
    nbands : int
        The window is split into this many bands of rows, rasterized in parallel. Each band
        is written by one thread only, so the result is the same for any number of bands.
    """
    nrows, ncols = out_z.shape
    grid = (left, top, xres, yres, row_off, col_off)
    for band in prange(nbands):
        rows = (row_off + band * nrows // nbands, row_off + (band + 1) * nrows // nbands)
        _scan_rows(x, y, z, tri, hull, ids, hull_rows, stripes, stripe_y, keep, grid, rows,
            (col_off, col_off + ncols), out_tri, out_z)  # fmt: skip


def scan_window(
    x, y, z, tri, nbr, keep, left, top, xres, yres, row_off, col_off, out_tri, out_z, nbands,
    plain=False,
):  # fmt: skip
    """:func:`scan_layout_window` on the mesh ``x, y, z`` (local), ``tri, nbr`` (m, 3),
    its layout (:func:`scan_layout`, or with ``plain`` :func:`plain_layout`) made for
    this call (:meth:`tin.mesh.LiftedMesh.scan` keeps one per mesh)."""
    layout = plain_layout(x, y, z, tri, nbr) if plain else scan_layout(x, y, z, tri, nbr)
    args = (*layout, keep, left, top, xres, yres, row_off, col_off, out_tri, out_z, nbands)
    scan_layout_window(*args)


def scan_triangles(x, y, z, tri, nbr, keep, left, top, xres, yres, out_tri, out_z, nbands):
    """:func:`scan_window` on a whole grid (the window at row 0, column 0)."""
    scan_window(x, y, z, tri, nbr, keep, left, top, xres, yres, 0, 0, out_tri, out_z, nbands)
