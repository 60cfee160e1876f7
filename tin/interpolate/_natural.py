"""Numba kernels of natural-neighbour interpolation (Sibson and Laplace) on a Delaunay mesh.

For a query point q inside triangle t0, the triangles whose circumcircles hold q strictly
(the Bowyer-Watson cavity, grown from t0) are the ones an insertion of q would destroy;
the vertices of the cavity's boundary are q's natural neighbours. Nothing of the mesh is
changed: the cavity is only marked, in a scratch array stamped with the query's index.

Sibson's coordinate of neighbour v is the area q's new Voronoi cell takes from v's cell,
a convex polygon summed by the shoelace formula (relative to q) edge by edge: each cavity
edge u-v gives the piece of their bisector between the circumcentres on its two sides (the
new triangle (q, u, v)'s on the cavity boundary), and q's new Voronoi edge with v closes
v's polygon. No circumcentre of a new triangle through an inner cavity edge is used, so a
query on such an edge (every cell centre on a grid line) is as well-conditioned as any.

Laplace's (non-Sibsonian) weight of neighbour v is the length of the Voronoi edge that q's
new cell shares with v's, divided by the distance |q - v|. That edge joins g(u, v) and
g(v, w), the circumcentres of the two new triangles on q-v, where (u -> v) and (v -> w)
are the cavity's boundary edges at v.

Speed: the circumcircle of every triangle (centre, squared radius) is computed once
(:func:`circumcircles`), so a cavity test is a distance comparison. It is decided
exactly (:func:`tin.predicates.incircle` on the vertices) whenever the comparison is
within 1e-6 of the radius, and always for slivers, whose circumcentre is ill-conditioned.
The rasterizer hands each cell centre its triangle from the exact scan, so no point
location is needed there.

The sums run in an order fixed by the geometry (the cavity grown from t0 through the
canonical rotation of :class:`tin.TIN`'s triangles, each inner edge taken from its
(x, y)-smaller end), not by triangle numbers: two meshes that share q's cavity give the
same bits.

Coordinates are the TIN's local ones. Circumcentres are computed relative to a vertex of
the triangle, and every area and length relative to q, so UTM-sized input keeps its
precision. Mesh convention (as :mod:`tin.delaunay.triangulation`): ``triangles`` CCW,
``neighbors[t, k]`` across the edge opposite corner ``k``, -1 on the hull.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tin.predicates import incircle

__all__ = ["circumcircles", "coordinates", "natural_values", "natural_window"]

SIBSON = 0
LAPLACE = 1

_MARGIN = 1e-6  # relative band of r**2 inside which a cavity test is decided exactly
_SLIVER = 1e-4  # twice the area below this times (|ab|**2 + |ac|**2): always exact


@numba.njit(inline="always", cache=True, error_model="numpy")
def _centre(ax, ay, bx, by):
    """Circumcentre of (origin, a, b), relative to the origin."""
    det = 2.0 * (ax * by - ay * bx)
    aa = ax * ax + ay * ay
    bb = bx * bx + by * by
    return (by * aa - ay * bb) / det, (ax * bb - bx * aa) / det


@numba.njit(parallel=True, cache=True, error_model="numpy")
def circumcircles(x, y, triangles):
    """``(m, 3)`` table of every triangle's circumcircle: centre x, centre y and squared
    radius; the radius is -1 for slivers, whose cavity tests are always exact."""
    m = triangles.shape[0]
    out = np.empty((m, 3))
    for t in numba.prange(m):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        bx, by = x[b] - x[a], y[b] - y[a]
        cx, cy = x[c] - x[a], y[c] - y[a]
        det = 2.0 * (bx * cy - by * cx)
        scale = bx * bx + by * by + cx * cx + cy * cy
        if abs(det) > _SLIVER * scale:
            ux, uy = _centre(bx, by, cx, cy)
            out[t, 0] = x[a] + ux
            out[t, 1] = y[a] + uy
            out[t, 2] = ux * ux + uy * uy
        else:
            out[t, 0] = out[t, 1] = 0.0
            out[t, 2] = -1.0
    return out


@numba.njit(inline="always", cache=True, error_model="numpy")
def _holds(x, y, triangles, circles, u, qx, qy):
    """Whether q is strictly inside the circumcircle of triangle u."""
    r2 = circles[u, 2]
    if r2 >= 0.0:
        dx = qx - circles[u, 0]
        dy = qy - circles[u, 1]
        d2 = dx * dx + dy * dy
        if d2 < r2 * (1.0 - _MARGIN):
            return True
        if d2 > r2 * (1.0 + _MARGIN):
            return False
    a, b, c = triangles[u, 0], triangles[u, 1], triangles[u, 2]
    return incircle(x[a], y[a], x[b], y[b], x[c], y[c], qx, qy) > 0.0


FULL = -1  # a scratch list is full: the caller doubles it and runs the query again
MARK = -2  # ``mark`` is not allocated yet: the caller allocates it and runs the query again


@numba.njit(inline="always", cache=True, error_model="numpy")
def _cavity(x, y, triangles, neighbors, circles, t0, qx, qy, mark, stamp, cavity):
    """Triangles whose circumcircle holds q strictly, from t0 (always in), into
    ``cavity`` (in the order of a breadth-first search from t0); their count, or FULL
    (or MARK when ``mark`` is empty: the caller allocates it). Members get
    ``mark[t] = stamp``."""
    if mark.shape[0] == 0:
        return MARK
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
            if _holds(x, y, triangles, circles, u, qx, qy):
                if n == cavity.shape[0]:
                    return FULL
                cavity[n] = u
                mark[u] = stamp
                n += 1
    return n


@numba.njit(inline="always", cache=True, error_model="numpy")
def _touch(v, nbrs, weight, count):
    """The slot of vertex v in this query's neighbour list (added with weight 0 if new)
    and the new count; FULL for both when the list is full. The list is short (about
    six neighbours), so a linear search keeps it in cache, unlike arrays per vertex."""
    for i in range(count):
        if nbrs[i] == v:
            return i, count
    if count == nbrs.shape[0]:
        return FULL, FULL
    nbrs[count] = v
    weight[count] = 0.0
    return count, count + 1


@numba.njit(inline="always", cache=True, error_model="numpy")
def _centre_of(x, y, triangles, circles, t, qx, qy):
    """Circumcentre of triangle t relative to q (from the table, or now for a sliver)."""
    if circles[t, 2] >= 0.0:
        return circles[t, 0] - qx, circles[t, 1] - qy
    a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
    ux, uy = _centre(x[b] - x[a], y[b] - y[a], x[c] - x[a], y[c] - y[a])
    return ux + (x[a] - qx), uy + (y[a] - qy)


@numba.njit(inline="always", cache=True, error_model="numpy")
def _weights(
    x,
    y,
    triangles,
    neighbors,
    circles,
    mark,
    nbrs,
    weight,
    g,
    n,
    cavity,
    qx,
    qy,
    method,
    stamp,
):
    """Sibson's (twice the stolen area) or Laplace's weight of every natural neighbour:
    the neighbours into ``nbrs``, their weights into ``weight`` (same slots; ``g`` per
    slot holds the boundary circumcentres into and out of the neighbour); their count,
    or FULL. Coordinates relative to q.

    Every cavity edge u -> v (CCW in its triangle t) is dual to a piece of the bisector
    of u and v: from t's circumcentre C_t to the circumcentre across it, or, on the
    cavity's boundary, to g(u, v), the circumcentre of the new triangle (q, u, v). The
    stolen polygon of v runs C_t -> (across) on that piece and u's the other way, and
    it closes along q's new Voronoi edge with v, from g(v, w) back to g(u, v). Sibson
    sums the shoelace terms of these pieces; Laplace only needs the closing edges."""
    count = 0
    for c in range(n):
        t = cavity[c]
        ctx, cty = _centre_of(x, y, triangles, circles, t, qx, qy)
        for k in range(3):
            s = neighbors[t, k]
            inner = s >= 0 and mark[s] == stamp
            u = triangles[t, (k + 1) % 3]
            v = triangles[t, (k + 2) % 3]
            if inner and (method == LAPLACE or x[u] > x[v] or (x[u] == x[v] and y[u] > y[v])):
                continue  # Laplace needs no inner edge; Sibson takes each once, in (x, y) order
            su, count = _touch(u, nbrs, weight, count)
            if count == FULL:
                return FULL
            sv, count = _touch(v, nbrs, weight, count)
            if count == FULL:
                return FULL
            if inner:
                px, py = _centre_of(x, y, triangles, circles, s, qx, qy)
            else:
                px, py = _centre(x[u] - qx, y[u] - qy, x[v] - qx, y[v] - qy)
                g[sv, 0] = px  # g(u, v): into v and out of u along the boundary
                g[sv, 1] = py
                g[su, 2] = px
                g[su, 3] = py
            if method == SIBSON:
                cross = ctx * py - cty * px
                weight[sv] += cross
                weight[su] -= cross
    for i in range(count):
        if method == SIBSON:
            weight[i] += g[i, 0] * g[i, 3] - g[i, 1] * g[i, 2]
        else:
            v = nbrs[i]
            ex, ey = g[i, 0] - g[i, 2], g[i, 1] - g[i, 3]
            dx, dy = x[v] - qx, y[v] - qy
            weight[i] = math.sqrt((ex * ex + ey * ey) / (dx * dx + dy * dy))
    return count


@numba.njit(inline="always", cache=True, error_model="numpy")
def _one_query(
    x, y, z, triangles, neighbors, circles, t0, qx, qy, method, stamp, mark, cavity, lists
):
    """Natural-neighbour value at (qx, qy) in triangle t0, and 0, or FULL when a
    scratch list was too short, or MARK when the cavity needs ``mark`` (the value is
    then to be recomputed, see :func:`_retry`). NaN on the hull boundary (the cell
    would be unbounded), left to the caller."""
    for k in range(3):
        v = triangles[t0, k]
        if x[v] == qx and y[v] == qy:
            return z[v], 0
    n = _cavity(x, y, triangles, neighbors, circles, t0, qx, qy, mark, stamp, cavity)
    if n < 0:
        return np.nan, n
    nbrs, weight, g = lists
    count = _weights(x, y, triangles, neighbors, circles, mark, nbrs, weight, g, n, cavity,
        qx, qy, method, stamp)  # fmt: skip
    if count == FULL:
        return np.nan, FULL
    total = 0.0
    value = 0.0
    for i in range(count):
        total += weight[i]
        value += weight[i] * z[nbrs[i]]
    if total > 0.0 and np.isfinite(total) and np.isfinite(value):
        return value / total, 0
    return np.nan, 0


@numba.njit(inline="always", cache=True, error_model="numpy")
def _retry(status, m, mark, cavity, lists):
    """Scratch for running a query again after ``status`` (FULL: longer lists; MARK: a
    ``mark`` array for m triangles). ``mark`` is always new: the failed run may have
    stamped triangles with the query's stamp, which the next run must not see."""
    if status == FULL:
        cavity = np.empty(2 * cavity.size, dtype=np.int64)
        lists = _lists(2 * lists[0].size)
    if status == MARK or mark.shape[0] > 0:
        mark = np.full(m, -1, dtype=np.int64)
    return mark, cavity, lists


@numba.njit(inline="always", cache=True, error_model="numpy")
def _lists(size):
    """A query's neighbour list: vertex ids, their weights and their boundary
    circumcentres ``g`` (into, out of), ``size`` slots; doubled when a query needs more."""
    return np.empty(size, dtype=np.int64), np.empty(size), np.empty((size, 4))


@numba.njit(parallel=True, cache=True, error_model="numpy")
def natural_values(x, y, z, triangles, neighbors, circles, where, qx, qy, method, out, n_chunks):
    """Natural-neighbour value (``method`` SIBSON or LAPLACE) of z at each query, in
    ``n_chunks`` parallel runs of consecutive queries, each with its own scratch: a
    cavity stamp per triangle, and the cavity and neighbour lists.

    ``where[i]`` is the triangle holding query i, -1 outside (NaN). A query on a vertex
    gets its z; one on the hull boundary gets NaN and is left to the caller."""
    nq = qx.shape[0]
    for chunk in numba.prange(n_chunks):
        mark = np.empty(0, dtype=np.int64)  # allocated by the first large cavity
        cavity = np.empty(64, dtype=np.int64)
        lists = _lists(32)
        for i in range(chunk * nq // n_chunks, (chunk + 1) * nq // n_chunks):
            if where[i] < 0:
                out[i] = np.nan
                continue
            status = FULL
            while status != 0:
                out[i], status = _one_query(x, y, z, triangles, neighbors, circles, where[i],
                    qx[i], qy[i], method, i, mark, cavity, lists)  # fmt: skip
                if status != 0:
                    mark, cavity, lists = _retry(status, triangles.shape[0], mark, cavity, lists)
    return out


BLOCK_COLUMNS = 32
""":func:`natural_window` takes a band's cells in blocks of this many columns (all its
rows of one block, then the next block): the cavities of a cell and of the cell below
share triangles, which are then still in cache (raster order visits 1000 other cells
between the two on a 1000-column grid). Every cell's value is its own, so the order
does not change a bit."""


@numba.njit(parallel=True, cache=True, error_model="numpy")
def natural_window(x, y, z, triangles, neighbors, circles, owner, grid, method, out, n_bands):
    """Natural-neighbour values at the cell centres of a raster window, in raster order.

    ``owner[i, j] >= 0`` is the triangle holding the centre (from the exact scan of
    :mod:`tin.mesh.scan`); other cells are left as they are. ``grid`` is ``(left,
    top, xres, yres, row_off, col_off)`` in local units, centres computed as the scan
    does. Cells on the hull boundary get NaN. Bands of rows run in parallel."""
    left, top, xres, yres, row_off, col_off = grid
    rows, cols = owner.shape
    for band in numba.prange(n_bands):
        mark = np.empty(0, dtype=np.int64)  # allocated by the first large cavity
        cavity = np.empty(64, dtype=np.int64)
        lists = _lists(32)
        for j0 in range(0, cols, BLOCK_COLUMNS):
            for i in range(band * rows // n_bands, (band + 1) * rows // n_bands):
                cy = top + (i + row_off + 0.5) * -yres
                for j in range(j0, min(j0 + BLOCK_COLUMNS, cols)):
                    if owner[i, j] < 0:
                        continue
                    cx = left + (j + col_off + 0.5) * xres
                    status = FULL
                    while status != 0:
                        stamp = i * cols + j
                        out[i, j], status = _one_query(x, y, z, triangles, neighbors, circles,
                            owner[i, j], cx, cy, method, stamp, mark, cavity, lists)  # fmt: skip
                        if status != 0:
                            m = triangles.shape[0]
                            mark, cavity, lists = _retry(status, m, mark, cavity, lists)
    return out


@numba.njit(cache=True, error_model="numpy")
def coordinates(x, y, triangles, neighbors, circles, t0, qx, qy, method):
    """The natural neighbours of one query (vertex ids, in the order the cavity meets
    them) and their raw weights (twice Sibson's stolen areas, or Laplace's ratios).
    A query on a vertex has that vertex alone, with weight 1."""
    for k in range(3):
        v = triangles[t0, k]
        if x[v] == qx and y[v] == qy:
            return np.array([v], dtype=np.int64), np.ones(1)
    mark = np.full(triangles.shape[0], -1, dtype=np.int64)
    cavity = np.empty(64, dtype=np.int64)
    size = 32
    while True:
        nbrs, weight, g = _lists(size)
        n = _cavity(x, y, triangles, neighbors, circles, t0, qx, qy, mark, 0, cavity)
        count = FULL
        if n >= 0:
            count = _weights(x, y, triangles, neighbors, circles, mark, nbrs, weight, g, n,
                cavity, qx, qy, method, 0)  # fmt: skip
        if count != FULL:
            return nbrs[:count].copy(), weight[:count].copy()
        cavity = np.empty(2 * cavity.size, dtype=np.int64)
        size *= 2
        mark[:] = -1


@numba.njit(cache=True, error_model="numpy")
def _cell_cavity(x, y, triangles, neighbors, circles, t0, qx, qy, mark, stamp, cavity):
    """:func:`_cavity`, its buffer doubled until it fits; the count and the buffer.
    ``mark`` has a slot per triangle; a run cut short (FULL) leaves its stamps there,
    so they are cleared before the next."""
    while True:
        n = _cavity(x, y, triangles, neighbors, circles, t0, qx, qy, mark, stamp, cavity)
        if n >= 0:
            return n, cavity
        for c in range(cavity.shape[0]):
            mark[cavity[c]] = -1
        cavity = np.empty(2 * cavity.size, dtype=np.int64)


@numba.njit(cache=True, error_model="numpy")
def _support(x, y, triangles, neighbors, circles, owner, grid, good, hull_ok, used, ok, check):
    """The cell loop of :func:`support_triangles` (``check`` False: mark ``used``) and
    :func:`support_certified` (``check`` True: fill ``ok``)."""
    left, top, xres, yres, row_off, col_off = grid
    rows, cols = owner.shape
    mark = np.full(triangles.shape[0], -1, dtype=np.int64)
    cavity = np.empty(64, dtype=np.int64)
    for i in range(rows):
        cy = top + (i + row_off + 0.5) * -yres
        for j in range(cols):
            if owner[i, j] < 0:
                continue
            cx = left + (j + col_off + 0.5) * xres
            stamp = i * cols + j
            n, cavity = _cell_cavity(
                x, y, triangles, neighbors, circles, owner[i, j], cx, cy, mark, stamp, cavity
            )
            fine = True
            for c in range(n):
                t = cavity[c]
                if check:
                    fine = fine and good[t]
                else:
                    used[t] = True
                for k in range(3):
                    s = neighbors[t, k]
                    if not check:
                        if s >= 0:
                            used[s] = True
                    elif s < 0:
                        fine = fine and hull_ok[t, k]
                    elif mark[s] != stamp:
                        fine = fine and good[s]
            if check:
                ok[i, j] = fine


def support_triangles(x, y, triangles, neighbors, circles, owner, grid, used):
    """Mark in ``used`` (per triangle) what the natural-neighbour value of any raster
    cell with ``owner >= 0`` rests on: its cavity, and the triangles across the cavity's
    boundary. ``grid`` as :func:`natural_window`. For tiled runs, which certify these."""
    no_good, no_hull = np.zeros(0, dtype=np.bool_), np.zeros((0, 3), dtype=np.bool_)
    no_ok = np.zeros((0, 0), dtype=np.bool_)
    mesh = (x, y, triangles, neighbors, circles)
    _support(*mesh, owner, grid, no_good, no_hull, used, no_ok, False)
    return used


def support_certified(x, y, triangles, neighbors, circles, owner, grid, good, hull_ok, ok):
    """Per raster cell (``owner >= 0``; others are left): ``ok[i, j]`` when every triangle
    its value rests on (see :func:`support_triangles`) is ``good`` and every boundary edge
    of its cavity on the mesh's hull has ``hull_ok[t, k]``. Then the cavity, and so the
    value, is the same in any mesh that holds those triangles."""
    mesh = (x, y, triangles, neighbors, circles)
    _support(*mesh, owner, grid, good, hull_ok, np.zeros(0, dtype=np.bool_), ok, True)
    return ok
