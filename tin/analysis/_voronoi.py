"""Numba kernels of the Voronoi diagram: circumcentres, the walk around each site, clipping.

All coordinates here are *local* (the caller subtracts an origin and applies a power-of-two
scale first), so circumcentres of UTM-sized input keep full float64 precision.

Mesh convention (as :mod:`tin.delaunay.triangulation`): ``triangles[t]`` is CCW and
``neighbors[t, k]`` is the triangle across the edge opposite vertex ``k``, -1 on the hull.
In triangle ``t`` with ``v = triangles[t, k]``, the next triangle counter-clockwise around
``v`` is ``neighbors[t, (k + 1) % 3]`` (across edge ``v -> triangles[t, (k + 2) % 3]``)
and the previous one ``neighbors[t, (k + 2) % 3]``.

A cell is built one of two ways:

* *inner* cells (the site is not on the hull and every circumcentre around it lies
  strictly inside the clip box) are the circumcentres of the triangles around the site,
  in CCW order. Triangles whose circumcircles are the same circle (cocircular input such as
  grids, decided with the exact ``incircle`` on the input coordinates) share one
  representative circumcentre, and repeats of it are dropped: no zero-length edges.
* every other cell is the clip box cut by the perpendicular bisector of the site and
  each Delaunay neighbour (Sutherland-Hodgman on a convex polygon), which is the exact
  definition of the cell restricted to the box; it handles unbounded cells, collinear
  hull runs and cells that cross the box edge alike.
"""

from __future__ import annotations

import numba
import numpy as np

from tin.predicates import incircle, orient2d

__all__ = ["cell_counts", "circumcentres", "fill_cells", "site_starts"]

_MAX_SCRATCH = 4  # the box's corners: a clip adds at most one vertex per half-plane


@numba.njit(cache=True)
def _find(parent, t):
    root = t
    while parent[root] != root:
        root = parent[root]
    while parent[t] != root:  # path compression
        nxt = parent[t]
        parent[t] = root
        t = nxt
    return root


@numba.njit(cache=True)
def circumcentres(px, py, lx, ly, triangles, neighbors):
    """Circumcentre of every triangle (local coordinates) and its representative triangle.

    ``px, py`` are the input coordinates (for the exact cocircularity test), ``lx, ly``
    the local ones. ``rep[t]`` is the smallest triangle reachable from ``t`` through
    edges whose two triangles share a circumcircle exactly; ``cx[t], cy[t]`` is the
    representative's circumcentre, so cocircular triangles give bit-identical centres.
    """
    m = triangles.shape[0]
    cx = np.empty(m)
    cy = np.empty(m)
    parent = np.arange(m)
    for t in range(m):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        bx, by = lx[b] - lx[a], ly[b] - ly[a]
        qx, qy = lx[c] - lx[a], ly[c] - ly[a]
        # twice the signed area from the robust predicate: never 0 for a real triangle
        det = 2.0 * orient2d(lx[a], ly[a], lx[b], ly[b], lx[c], ly[c])
        bb = bx * bx + by * by
        qq = qx * qx + qy * qy
        cx[t] = lx[a] + (qy * bb - by * qq) / det
        cy[t] = ly[a] + (bx * qq - qx * bb) / det
        for k in range(3):
            u = neighbors[t, k]
            if u > t:
                d = triangles[u, 0] + triangles[u, 1] + triangles[u, 2]
                d -= triangles[t, (k + 1) % 3] + triangles[t, (k + 2) % 3]
                if incircle(px[a], py[a], px[b], py[b], px[c], py[c], px[d], py[d]) == 0.0:
                    ra, rb = _find(parent, t), _find(parent, u)
                    if ra < rb:
                        parent[rb] = ra
                    elif rb < ra:
                        parent[ra] = rb
    rep = np.empty(m, dtype=np.int64)
    for t in range(m):
        rep[t] = _find(parent, t)
    for t in range(m):
        r = rep[t]
        cx[t] = cx[r]
        cy[t] = cy[r]
    return cx, cy, rep


@numba.njit(cache=True)
def site_starts(triangles, neighbors, n_vertices):
    """First triangle CCW around each vertex (-1 if unused) and whether it is on the hull.

    For a hull vertex the start is the triangle whose CW neighbour around the vertex is
    missing, so a CCW walk from it visits every triangle of the vertex once.
    """
    start = np.full(n_vertices, -1, dtype=np.int64)
    corner = np.zeros(n_vertices, dtype=np.int64)
    on_hull = np.zeros(n_vertices, dtype=np.bool_)
    for t in range(triangles.shape[0]):
        for k in range(3):
            v = triangles[t, k]
            if neighbors[t, (k + 2) % 3] < 0:
                start[v] = t
                corner[v] = k
                on_hull[v] = True
            elif start[v] < 0:
                start[v] = t
                corner[v] = k
    return start, corner, on_hull


@numba.njit(cache=True)
def _next_ccw(triangles, neighbors, t, k):
    """(triangle, corner) of the same vertex one step CCW, or (-1, -1) at the hull."""
    v = triangles[t, k]
    u = neighbors[t, (k + 1) % 3]
    if u < 0:
        return -1, -1
    for j in range(3):
        if triangles[u, j] == v:
            return u, j
    return -1, -1  # unreachable in a valid mesh


@numba.njit(cache=True)
def _inner_cell(triangles, neighbors, cx, cy, rep, box, t0, k0, out, n_out):
    """Write the circumcentre cell of a non-hull site into ``out`` from ``n_out``.

    Returns the new ``n_out``, or -1 if a circumcentre is not strictly inside ``box``
    (the caller then clips). ``out`` may be None-sized (shape (0, 2)) to only count.
    """
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    start = n_out
    last_rep = -1
    t, k = t0, k0
    while True:
        x, y = cx[t], cy[t]
        if not (left < x < right and bottom < y < top):
            return -1
        if rep[t] != last_rep:
            if out.shape[0] > 0:
                out[n_out, 0] = x
                out[n_out, 1] = y
            n_out += 1
            last_rep = rep[t]
        t, k = _next_ccw(triangles, neighbors, t, k)
        if t == t0 or t < 0:
            break
    if n_out - start > 1 and rep[t0] == last_rep:  # the walk came back to the first circle
        n_out -= 1
    return n_out


@numba.njit(cache=True)
def _clip(poly, n, ax, ay, nx, ny, work):
    """Keep the part of convex polygon ``poly[:n]`` where ``(p - a) . normal <= 0``.

    The result goes to ``work`` and its vertex count is returned; vertices that land within
    ``1e-14`` (relative to the polygon's size) of the previous one are merged, so a
    half-plane through an existing vertex adds no sliver edge.
    """
    count = 0
    for i in range(n):
        j = (i + 1) % n
        px, py = poly[i, 0], poly[i, 1]
        qx, qy = poly[j, 0], poly[j, 1]
        sp = (px - ax) * nx + (py - ay) * ny
        sq = (qx - ax) * nx + (qy - ay) * ny
        if sp <= 0.0:
            work[count, 0] = px
            work[count, 1] = py
            count += 1
        if (sp < 0.0 < sq) or (sq < 0.0 < sp):
            f = sp / (sp - sq)
            work[count, 0] = px + f * (qx - px)
            work[count, 1] = py + f * (qy - py)
            count += 1
    return _merge_close(work, count)


@numba.njit(cache=True)
def _merge_close(work, count):
    if count == 0:
        return 0
    size = 0.0
    for i in range(count):
        size = max(size, abs(work[i, 0] - work[0, 0]), abs(work[i, 1] - work[0, 1]))
    tol = 1e-14 * max(size, abs(work[0, 0]), abs(work[0, 1]))
    kept = 1
    for i in range(1, count):
        if abs(work[i, 0] - work[kept - 1, 0]) > tol or abs(work[i, 1] - work[kept - 1, 1]) > tol:
            work[kept, 0] = work[i, 0]
            work[kept, 1] = work[i, 1]
            kept += 1
    while kept > 1 and (
        abs(work[kept - 1, 0] - work[0, 0]) <= tol and abs(work[kept - 1, 1] - work[0, 1]) <= tol
    ):
        kept -= 1
    return kept if kept >= 3 else 0


@numba.njit(cache=True)
def _clipped_cell(lx, ly, triangles, neighbors, box, t0, k0, poly, work):
    """The clip box cut by the bisector of the site and each Delaunay neighbour.

    ``poly`` and ``work`` are scratch arrays of at least ``4 + degree`` rows. Returns the
    vertex count; the vertices are in ``poly`` (CCW).
    """
    poly[0, 0], poly[0, 1] = box[0], box[1]
    poly[1, 0], poly[1, 1] = box[2], box[1]
    poly[2, 0], poly[2, 1] = box[2], box[3]
    poly[3, 0], poly[3, 1] = box[0], box[3]
    n = 4
    v = triangles[t0, k0]
    t, k = t0, k0
    while n > 0:
        # the vertex after v in each triangle around it, plus (for a hull site) the vertex
        # before v in the last one: every Delaunay neighbour of v
        n = _half_plane(lx, ly, v, triangles[t, (k + 1) % 3], poly, n, work)
        u, j = _next_ccw(triangles, neighbors, t, k)
        if u < 0:
            n = _half_plane(lx, ly, v, triangles[t, (k + 2) % 3], poly, n, work)
            break
        t, k = u, j
        if t == t0:
            break
    return n


@numba.njit(cache=True)
def _half_plane(lx, ly, v, w, poly, n, work):
    """Clip ``poly[:n]`` to the side of the v-w bisector that holds v (in place)."""
    if n == 0:
        return 0
    nx, ny = lx[w] - lx[v], ly[w] - ly[v]
    mx, my = 0.5 * (lx[v] + lx[w]), 0.5 * (ly[v] + ly[w])
    n = _clip(poly, n, mx, my, nx, ny, work)
    for i in range(n):
        poly[i, 0] = work[i, 0]
        poly[i, 1] = work[i, 1]
    return n


@numba.njit(cache=True)
def _degree(triangles, neighbors, t0, k0):
    count = 1
    t, k = t0, k0
    while True:
        t, k = _next_ccw(triangles, neighbors, t, k)
        if t < 0 or t == t0:
            break
        count += 1
    return count


@numba.njit(cache=True)
def _one_cell(lx, ly, triangles, neighbors, cx, cy, rep, box, t0, k0, hull, out, at):
    """Vertices of one cell: written to ``out[at:]`` (unless ``out`` is empty); the count."""
    if not hull:
        end = _inner_cell(triangles, neighbors, cx, cy, rep, box, t0, k0, out, at)
        if end >= 0:
            return end - at
    rows = _degree(triangles, neighbors, t0, k0) + 2 + _MAX_SCRATCH
    poly = np.empty((rows, 2))
    scratch = np.empty((rows, 2))
    n = _clipped_cell(lx, ly, triangles, neighbors, box, t0, k0, poly, scratch)
    if out.shape[0] > 0:
        for i in range(n):
            out[at + i, 0] = poly[i, 0]
            out[at + i, 1] = poly[i, 1]
    return n


@numba.njit(parallel=True, cache=True)
def cell_counts(lx, ly, triangles, neighbors, cx, cy, rep, box, sites, start, corner, on_hull):
    """Number of vertices of each site's clipped cell (0 for a cell outside the box)."""
    counts = np.zeros(sites.shape[0], dtype=np.int64)
    nothing = np.empty((0, 2))
    for i in numba.prange(sites.shape[0]):
        v = sites[i]
        counts[i] = _one_cell(
            lx, ly, triangles, neighbors, cx, cy, rep, box, start[v], corner[v], on_hull[v],
            nothing, 0,
        )  # fmt: skip
    return counts


@numba.njit(parallel=True, cache=True)
def fill_cells(
    lx, ly, triangles, neighbors, cx, cy, rep, box, sites, start, corner, on_hull, offsets
):
    """Cell vertices (CCW, local coordinates) of every site, at ``offsets``."""
    out = np.empty((offsets[-1], 2))
    for i in numba.prange(sites.shape[0]):
        v = sites[i]
        _one_cell(
            lx, ly, triangles, neighbors, cx, cy, rep, box, start[v], corner[v], on_hull[v],
            out, offsets[i],
        )  # fmt: skip
    return out
