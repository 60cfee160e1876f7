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

__all__ = ["cells", "circumcentres", "compact", "corners", "site_starts"]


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


@numba.njit(parallel=True, cache=True)
def _centres(lx, ly, triangles):
    """Circumcentre and squared circumradius of every triangle (local coordinates)."""
    m = triangles.shape[0]
    cx = np.empty(m)
    cy = np.empty(m)
    r2 = np.empty(m)
    for t in numba.prange(m):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        bx, by = lx[b] - lx[a], ly[b] - ly[a]
        qx, qy = lx[c] - lx[a], ly[c] - ly[a]
        # twice the signed area from the robust predicate: never 0 for a real triangle
        det = 2.0 * orient2d(lx[a], ly[a], lx[b], ly[b], lx[c], ly[c])
        bb = bx * bx + by * by
        qq = qx * qx + qy * qy
        ux = (qy * bb - by * qq) / det
        uy = (bx * qq - qx * bb) / det
        cx[t] = lx[a] + ux
        cy[t] = ly[a] + uy
        r2[t] = ux * ux + uy * uy
    return cx, cy, r2


@numba.njit(parallel=True, cache=True)
def _close_pairs(cx, cy, r2, neighbors):
    """Bit k of ``flags[t]``: the triangle across edge k (a later one) has a circumcentre
    within 1e-6 circumradii of t's - a candidate for the exact cocircularity test."""
    m = neighbors.shape[0]
    flags = np.zeros(m, dtype=np.uint8)
    for t in numba.prange(m):
        for k in range(3):
            u = neighbors[t, k]
            if u > t:
                dx, dy = cx[u] - cx[t], cy[u] - cy[t]
                if dx * dx + dy * dy <= 1e-12 * r2[t]:
                    flags[t] |= np.uint8(1 << k)
    return flags


@numba.njit(cache=True)
def _merge_circles(px, py, triangles, neighbors, flags, cx, cy):
    """Give triangles that share a circumcircle exactly one representative and centre."""
    m = triangles.shape[0]
    parent = np.arange(m)
    merged = False
    for t in range(m):
        if flags[t] == 0:
            continue
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        for k in range(3):
            if not (flags[t] >> k) & 1:
                continue
            u = neighbors[t, k]
            d = triangles[u, 0] + triangles[u, 1] + triangles[u, 2]
            d -= triangles[t, (k + 1) % 3] + triangles[t, (k + 2) % 3]
            if incircle(px[a], py[a], px[b], py[b], px[c], py[c], px[d], py[d]) == 0.0:
                ra, rb = _find(parent, t), _find(parent, u)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
                    merged = True
    if merged:
        for t in range(m):
            r = _find(parent, t)
            cx[t] = cx[r]
            cy[t] = cy[r]
    return parent


def circumcentres(px, py, lx, ly, triangles, neighbors):
    """Circumcentre of every triangle (local coordinates) and its representative triangle.

    ``px, py`` are the input coordinates (for the exact cocircularity test), ``lx, ly``
    the local ones. ``rep[t]`` is the smallest triangle reachable from ``t`` through
    edges whose two triangles share a circumcircle exactly (``incircle == 0`` on the
    input coordinates; tested only where the two computed centres are within 1e-6
    circumradii, which holds for any exactly cocircular pair short of triangles with
    angles near 1e-10 rad); ``cx[t], cy[t]`` is the representative's circumcentre, so
    cocircular triangles give bit-identical centres.
    """
    cx, cy, r2 = _centres(lx, ly, triangles)
    flags = _close_pairs(cx, cy, r2, neighbors)
    rep = _merge_circles(px, py, triangles, neighbors, flags, cx, cy)
    return cx, cy, rep


@numba.njit(parallel=True, cache=True)
def corners(triangles, neighbors):
    """``opposite[t, k] = 3 * u + j``: corner ``j`` of the triangle ``u`` across edge ``k``
    of ``t`` is the one facing ``t`` (-1 on the hull). Half-edge twins, to walk around a
    vertex without searching."""
    m = triangles.shape[0]
    opposite = np.full((m, 3), -1, dtype=np.int64)
    for t in numba.prange(m):
        for k in range(3):
            u = neighbors[t, k]
            if u >= 0:
                for j in range(3):
                    if neighbors[u, j] == t:
                        opposite[t, k] = 3 * u + j
    return opposite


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
def _next_ccw(opposite, t, k):
    """(triangle, corner) of the same vertex one step CCW, or (-1, -1) at the hull.

    The step crosses the edge opposite corner ``k + 1``; in the triangle beyond, the
    vertex is the corner after the one facing back."""
    h = opposite[t, (k + 1) % 3]
    if h < 0:
        return -1, -1
    return h // 3, (h % 3 + 1) % 3


@numba.njit(cache=True)
def _inner_cell(opposite, cx, cy, rep, box, t0, k0, out, at):
    """Write the circumcentre cell of a non-hull site into ``out`` from ``at``.

    Returns the vertex count, or -1 if a circumcentre is not strictly inside ``box``
    (the caller then clips)."""
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    n = 0
    last_rep = -1
    t, k = t0, k0
    while True:
        x, y = cx[t], cy[t]
        if not (left < x < right and bottom < y < top):
            return -1
        if rep[t] != last_rep:
            out[at + n, 0] = x
            out[at + n, 1] = y
            n += 1
            last_rep = rep[t]
        t, k = _next_ccw(opposite, t, k)
        if t == t0 or t < 0:
            break
    if n > 1 and rep[t0] == last_rep:  # the walk came back to the first circle
        n -= 1
    return n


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
def _clipped_cell(lx, ly, triangles, opposite, box, t0, k0, rows, out, at):
    """The clip box cut by the bisector of the site and each Delaunay neighbour, written
    to ``out[at:]`` (CCW); returns the vertex count. ``rows`` bounds it (degree + 5)."""
    poly = np.empty((rows, 2))
    work = np.empty((rows, 2))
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
        u, j = _next_ccw(opposite, t, k)
        if u < 0:
            n = _half_plane(lx, ly, v, triangles[t, (k + 2) % 3], poly, n, work)
            break
        t, k = u, j
        if t == t0:
            break
    for i in range(n):
        out[at + i, 0] = poly[i, 0]
        out[at + i, 1] = poly[i, 1]
    return n


@numba.njit(parallel=True, cache=True)
def cells(lx, ly, triangles, opposite, cx, cy, rep, box, start, corner, on_hull, slots):
    """The cell of each site ``j`` (given by its start triangle and corner, in the mesh's
    memory order), CCW in local coordinates, written at ``slots[j]``: each slot has the
    site's triangle count + 5 rows, enough for either kind of cell. Returns the buffer and
    the vertex counts."""
    out = np.empty((slots[-1], 2))
    counts = np.zeros(start.shape[0], dtype=np.int64)
    for j in numba.prange(start.shape[0]):
        t0, k0 = start[j], corner[j]
        n = -1
        if not on_hull[j]:
            n = _inner_cell(opposite, cx, cy, rep, box, t0, k0, out, slots[j])
        if n < 0:
            rows = slots[j + 1] - slots[j]
            n = _clipped_cell(lx, ly, triangles, opposite, box, t0, k0, rows, out, slots[j])
        counts[j] = n
    return out, counts


@numba.njit(cache=True)
def walk_order(triangles, start, corner, on_hull, sites, n_points):
    """The sites in the mesh's memory order (by start triangle), for :func:`cells`.

    Returns, per visited site ``j``: its row (of the points), start triangle, corner and
    hull flag, and the row ``slots[j]`` of its slot (triangle count + 5 rows each)."""
    n = sites.shape[0]
    index = np.full(n_points, -1, dtype=np.int64)
    for i in range(n):
        index[sites[i]] = i
    around = np.zeros(n_points, dtype=np.int64)
    for t in range(triangles.shape[0]):
        for k in range(3):
            around[triangles[t, k]] += 1
    first = np.empty(n, dtype=np.int64)
    at = np.empty(n, dtype=np.int64)
    hull = np.empty(n, dtype=np.bool_)
    slots = np.zeros(n + 1, dtype=np.int64)
    rows = np.empty(n, dtype=np.int64)
    j = 0
    for t in range(triangles.shape[0]):
        for k in range(3):
            v = triangles[t, k]
            if start[v] == t and corner[v] == k and index[v] >= 0:
                first[j], at[j], hull[j] = t, k, on_hull[v]
                slots[j + 1] = slots[j] + around[v] + 5
                rows[j] = v
                j += 1
    return rows[:j], first[:j], at[:j], hull[:j], slots[: j + 1]


@numba.njit(parallel=True, cache=True)
def compact(out, slots, counts, ox, oy):
    """The cells' vertices packed (in visit order) and moved back to input coordinates by
    adding the origin ``(ox, oy)``; and the offsets."""
    n = counts.shape[0]
    offsets = np.zeros(n + 1, dtype=np.int64)
    for j in range(n):
        offsets[j + 1] = offsets[j] + counts[j]
    packed = np.empty((offsets[-1], 2))
    for j in numba.prange(n):
        for r in range(counts[j]):
            packed[offsets[j] + r, 0] = out[slots[j] + r, 0] + ox
            packed[offsets[j] + r, 1] = out[slots[j] + r, 1] + oy
    return packed, offsets


@numba.njit(parallel=True, cache=True)
def centroid_sums(lx, ly, triangles):
    """Three times each triangle's centroid (a sort key only)."""
    m = triangles.shape[0]
    gx = np.empty(m)
    gy = np.empty(m)
    for t in numba.prange(m):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        gx[t] = lx[a] + lx[b] + lx[c]
        gy[t] = ly[a] + ly[b] + ly[c]
    return gx, gy


@numba.njit(parallel=True, cache=True)
def permute_mesh(triangles, neighbors, perm):
    """Triangles renumbered so that new triangle ``i`` is old ``perm[i]`` (int64)."""
    m = triangles.shape[0]
    new_id = np.empty(m, dtype=np.int64)
    for i in numba.prange(m):
        new_id[perm[i]] = i
    tri = np.empty((m, 3), dtype=np.int64)
    nbr = np.empty((m, 3), dtype=np.int64)
    for i in numba.prange(m):
        old = perm[i]
        for k in range(3):
            tri[i, k] = triangles[old, k]
            u = neighbors[old, k]
            nbr[i, k] = new_id[u] if u >= 0 else -1
    return tri, nbr
