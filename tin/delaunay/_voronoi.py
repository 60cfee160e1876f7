"""Numba kernels of the Voronoi diagram: circumcentres, the walk around each site, clipping.

All coordinates here are *local* (the caller subtracts an origin first), so circumcentres
of UTM-sized input keep full float64 precision.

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

The steps (:func:`tin.delaunay.voronoi.voronoi_cells` runs them), each one pass, O(n):

1. :func:`bounding_box`, :func:`local_xy`: the local frame.
2. :func:`centroid_sums` and :func:`tin.ordering.query_order`: the triangles in
   a Hilbert order of their centroids. The build leaves the triangles around one vertex
   far apart in memory; in space order the walks around the sites stay in cache.
3. :func:`permute_mesh`: the mesh renumbered in that order, each triangle's vertices and
   neighbours side by side, with a byte of flags per triangle (its hull edges);
   :func:`circumcentres` (flagging centres not strictly inside the box);
   :func:`close_pairs` and :func:`merge_circles` give cocircular triangles one centre
   and flag them.
4. :func:`walk_order` (serial): each site's start triangle, in memory order, with its
   degree and the flags of its triangles gathered in the same scan of the corners.
5. :func:`cell_counts`: each cell's vertex count - its degree for an inner cell without
   cocircular triangles (nearly all), else from a walk or the clipping.
6. :func:`cell_vertices`: the walk around each site, writing the cell straight into the
   packed output in input coordinates; :func:`gather_rows` the sites' XY.

Random gathers (a vertex's coordinates, a site's XY) are loops of their own where that
was measured to pay: interleaved with a walk or with arithmetic, fewer of their cache
misses overlap and the pass costs up to twice as much.

The large arrays are allocated by the caller (:func:`tin._arrays.empty`, in numba's allocator, not
NumPy's) and filled here in place, so that they can be reused and none is a copy.
NumPy asks the kernel for huge pages for arrays of 4 MB and more; where the kernel then
compacts memory on the first touch (``transparent_hugepage/defrag = madvise``, as on the
benchmark machine), the first 100 MB array of a process was measured to cost 0.35-0.45 s
instead of 0.04 s, and the first call of the diagram 3 s instead of 0.7 s.
"""

from __future__ import annotations

import numba
import numpy as np

from tin.predicates import incircle, orient2d

__all__ = [
    "COCIRCULAR",
    "OUTSIDE",
    "areas",
    "bounding_box",
    "cell_counts",
    "cell_vertices",
    "centroid_sums",
    "circumcentres",
    "close_pairs",
    "gather_rows",
    "local_xy",
    "merge_circles",
    "permute_mesh",
    "walk_order",
]

COCIRCULAR = 8
"""Flag bit of a triangle that shares its circumcircle exactly with a neighbour."""
OUTSIDE = 16
"""Flag bit of a triangle whose circumcentre is not strictly inside the clip box."""
_HULL_EDGES = 7  # bits 0..2 of a triangle's flags: its edge k is on the hull
_SITE, _ON_HULL, _SEEN = 1, 2, 4  # bits of a vertex's state in walk_order
_DEGREE = 32  # a vertex's state counts its triangles from this bit up
_MIN_CHUNK = 1 << 16  # items per chunk of a chunked parallel pass


def _chunks(n: int) -> int:
    """Chunks for a parallel pass over n items: one per thread, fewer for small n."""
    return int(max(1, min(numba.get_num_threads(), n // _MIN_CHUNK)))


@numba.njit(parallel=True, cache=True)
def bounding_box(points, n_chunks):
    """(xmin, ymin, xmax, ymax) of the (n, 2) points (n >= 1), one pass in chunks."""
    n = points.shape[0]
    part = np.empty((n_chunks, 4))
    for c in numba.prange(n_chunks):
        lo, hi = c * n // n_chunks, (c + 1) * n // n_chunks
        xmin = xmax = points[lo, 0]
        ymin = ymax = points[lo, 1]
        for i in range(lo + 1, hi):
            x, y = points[i, 0], points[i, 1]
            xmin = min(xmin, x)
            xmax = max(xmax, x)
            ymin = min(ymin, y)
            ymax = max(ymax, y)
        part[c, 0], part[c, 1], part[c, 2], part[c, 3] = xmin, ymin, xmax, ymax
    return part[:, 0].min(), part[:, 1].min(), part[:, 2].max(), part[:, 3].max()


@numba.njit(parallel=True, cache=True)
def local_xy(points, ox, oy, lx, ly):
    """Fill ``lx, ly`` with the points' x and y minus the origin ``(ox, oy)``."""
    for i in numba.prange(points.shape[0]):
        lx[i] = points[i, 0] - ox
        ly[i] = points[i, 1] - oy


@numba.njit(parallel=True, cache=True)
def centroid_sums(lx, ly, triangles, gx, gy):
    """Fill ``gx, gy`` with three times each triangle's centroid (a sort key only).

    A pass of its own: fused with the Hilbert keys, the gathers of the vertices overlap
    less and the pass is 4x slower."""
    for t in numba.prange(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        gx[t] = lx[a] + lx[b] + lx[c]
        gy[t] = ly[a] + ly[b] + ly[c]


@numba.njit(parallel=True, cache=True)
def permute_mesh(triangles, neighbors, perm, new_id, mesh, flags):
    """Renumber the mesh so that new triangle ``i`` is old ``perm[i]``, in place.

    Fills ``mesh[i] = (a, b, c, n0, n1, n2)`` (int32: its vertices then its neighbours,
    side by side so that a step of a walk reads one record) and ``flags[i]`` (bit ``k``
    for a hull edge ``k``). ``new_id`` (int32, m) is scratch."""
    m = triangles.shape[0]
    for i in numba.prange(m):
        new_id[perm[i]] = i
    for i in numba.prange(m):
        old = perm[i]
        mask = 0
        for k in range(3):
            mesh[i, k] = triangles[old, k]
            u = neighbors[old, k]
            if u >= 0:
                mesh[i, 3 + k] = new_id[u]
            else:
                mesh[i, 3 + k] = -1
                mask |= 1 << k
        flags[i] = mask


@numba.njit(parallel=True, cache=True)
def circumcentres(lx, ly, triangles, box, centre, r2, flags):
    """Fill ``centre[t]`` and ``r2[t]`` with each triangle's circumcentre and squared
    circumradius (local coordinates), and set :data:`OUTSIDE` in ``flags[t]`` for a centre
    not strictly inside ``box``. The circumcentre is computed from vertex ``a =
    triangles[t, 0]`` with the robust ``orient2d`` as the determinant (never 0 for a real
    triangle). A pass of its own: inside :func:`permute_mesh` its gathers overlap less."""
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    for t in numba.prange(triangles.shape[0]):
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        bx, by = lx[b] - lx[a], ly[b] - ly[a]
        qx, qy = lx[c] - lx[a], ly[c] - ly[a]
        det = 2.0 * orient2d(lx[a], ly[a], lx[b], ly[b], lx[c], ly[c])
        bb = bx * bx + by * by
        qq = qx * qx + qy * qy
        ux = (qy * bb - by * qq) / det
        uy = (bx * qq - qx * bb) / det
        x = lx[a] + ux
        y = ly[a] + uy
        centre[t, 0] = x
        centre[t, 1] = y
        r2[t] = ux * ux + uy * uy
        if not (left < x < right and bottom < y < top):
            flags[t] |= OUTSIDE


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
def close_pairs(cx, cy, r2, neighbors):
    """Bit k of ``pairs[t]``: the triangle across edge k (a later one) has a circumcentre
    within 1e-6 circumradii of t's - a candidate for the exact cocircularity test.
    Branch-free (whether a neighbour is later is a coin toss the CPU cannot predict)."""
    m = neighbors.shape[0]
    pairs = np.empty(m, dtype=np.uint8)
    for t in numba.prange(m):
        x, y, tol = cx[t], cy[t], 1e-12 * r2[t]
        bits = np.int64(0)
        for k in range(3):
            u = neighbors[t, k]
            w = max(u, 0)
            dx, dy = cx[w] - x, cy[w] - y
            bits |= np.int64((u > t) & (dx * dx + dy * dy <= tol)) << k
        pairs[t] = bits
    return pairs


@numba.njit(cache=True)
def merge_circles(px, py, triangles, neighbors, pairs, cx, cy, flags):
    """Give triangles that share a circumcircle exactly one representative and centre.

    ``px, py`` are the input coordinates (for the exact cocircularity test). ``rep[t]`` is
    the smallest triangle reachable from ``t`` through edges whose two triangles share a
    circumcircle exactly (``incircle == 0``; tested only on the ``pairs`` of
    :func:`close_pairs`, whose computed centres are within 1e-6 circumradii, which holds
    for any exactly cocircular pair short of triangles with angles near 1e-10 rad);
    ``cx[t], cy[t]`` become the representative's circumcentre, so cocircular triangles
    give bit-identical centres, and both triangles of such an edge get the
    :data:`COCIRCULAR` flag. Returns ``(rep, merged)``; without any merge ``rep`` is empty
    (every triangle is its own representative)."""
    m = triangles.shape[0]
    any_pair = False
    for t in range(m):
        if pairs[t] != 0:
            any_pair = True
            break
    if not any_pair:
        return np.empty(0, np.int32), False
    parent = np.arange(m).astype(np.int32)
    merged = False
    for t in range(m):
        if pairs[t] == 0:
            continue
        a, b, c = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        for k in range(3):
            if not (pairs[t] >> k) & 1:
                continue
            u = neighbors[t, k]
            d = triangles[u, 0] + triangles[u, 1] + triangles[u, 2]
            d -= triangles[t, (k + 1) % 3] + triangles[t, (k + 2) % 3]
            if incircle(px[a], py[a], px[b], py[b], px[c], py[c], px[d], py[d]) == 0.0:
                flags[t] |= COCIRCULAR
                flags[u] |= COCIRCULAR
                ra, rb = _find(parent, t), _find(parent, u)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
                    merged = True
    if not merged:
        return np.empty(0, np.int32), False
    for t in range(m):
        r = _find(parent, t)
        cx[t] = cx[r]
        cy[t] = cy[r]
    return parent, True


@numba.njit(cache=True)
def walk_order(triangles, flags, sites, state, rows, first, corner):
    """Each site's start (triangle, corner), the sites in the mesh's memory order.

    A hull site starts at the triangle whose CW neighbour around it is missing (hull edge
    ``(k + 2) % 3`` in ``flags[t]``), so a CCW walk from it visits each of its triangles
    once; any other site at its first triangle in memory order. Sites are listed in the
    order of their start triangles: ``rows[j]`` (the site's row of the points), ``first[j]``
    and ``corner[j]`` are filled; returns their count (-1 if a hull site had two starts,
    which a triangulation of a convex region never has).

    The same scan fills ``state[v]`` (int32, zeroed, one per point): the number of
    triangles around ``v`` (from bit ``_DEGREE`` up), whether it is a site and on the
    hull, and the :data:`COCIRCULAR` and :data:`OUTSIDE` flags of any of its triangles
    (so a vertex may have up to 2**26 - 1 triangles)."""
    n = sites.shape[0]
    for i in range(n):
        state[sites[i]] = _SITE
    m = triangles.shape[0]
    for t in range(m):
        f = flags[t]
        if f & _HULL_EDGES:
            for k in range(3):
                if (f >> ((k + 2) % 3)) & 1:
                    state[triangles[t, k]] |= _ON_HULL
    j = 0
    for t in range(m):
        f = flags[t]
        gather = f & (COCIRCULAR | OUTSIDE)
        for k in range(3):
            v = triangles[t, k]
            s = state[v]
            state[v] = (s + _DEGREE) | gather
            kind = s & (_SITE | _ON_HULL | _SEEN)
            if kind == _SITE:  # an inner site, first seen
                state[v] |= _SEEN
            elif kind == _SITE | _ON_HULL:  # a hull site: only at its start
                if not (f >> ((k + 2) % 3)) & 1:
                    continue
            else:
                continue
            if j < n:
                rows[j], first[j], corner[j] = v, t, k
            j += 1
    return j if j <= n else -1


@numba.njit(cache=True, inline="always")
def _next_ccw(triangles, neighbors, t, k, v):
    """(triangle, corner) of vertex ``v`` (corner ``k`` of ``t``) one step CCW around it,
    or (-1, -1) at the hull: across the edge opposite corner ``k + 1``. The corner of
    ``v`` beyond is found without a branch (the CPU cannot predict it)."""
    u = neighbors[t, k + 1 if k < 2 else 0]
    if u < 0:
        return -1, -1
    j = np.int64(triangles[u, 1] == v) + 2 * np.int64(triangles[u, 2] == v)
    return np.int64(u), j


@numba.njit(cache=True)
def _inner_count(triangles, neighbors, cx, cy, rep, box, t0, k0):
    """Vertex count of the circumcentre cell of a non-hull site whose triangles share
    circles (``rep``), or -1 if a circumcentre is not strictly inside ``box`` (the cell
    is then clipped)."""
    left, bottom, right, top = box[0], box[1], box[2], box[3]
    v = triangles[t0, k0]
    n = 0
    last = -1
    t, k = t0, k0
    while True:
        x, y = cx[t], cy[t]
        if not (left < x < right and bottom < y < top):
            return -1
        if rep[t] != last:
            n += 1
            last = rep[t]
        t, k = _next_ccw(triangles, neighbors, t, k, v)
        if t == t0 or t < 0:
            break
    if n > 1 and rep[t0] == last:  # the walk came back to the first circle
        n -= 1
    return n


@numba.njit(cache=True)
def _inner_write(triangles, neighbors, cx, cy, t0, k0, out, at, count, ox, oy):
    """Write the inner cell of ``count`` vertices, one per triangle around the site, to
    ``out[at:]``, moved to input coordinates by ``(ox, oy)``."""
    v = triangles[t0, k0]
    t, k = t0, k0
    for n in range(count):
        out[at + n, 0] = cx[t] + ox
        out[at + n, 1] = cy[t] + oy
        t, k = _next_ccw(triangles, neighbors, t, k, v)


@numba.njit(cache=True)
def _shared_write(triangles, neighbors, cx, cy, rep, t0, k0, out, at, count, ox, oy):
    """:func:`_inner_write` for a cell whose triangles share circles: one vertex per run
    of triangles with the same representative (see :func:`_inner_count`)."""
    v = triangles[t0, k0]
    n = 0
    last = -1
    t, k = t0, k0
    while n < count:
        if rep[t] != last:
            out[at + n, 0] = cx[t] + ox
            out[at + n, 1] = cy[t] + oy
            n += 1
            last = rep[t]
        t, k = _next_ccw(triangles, neighbors, t, k, v)
        if t == t0 or t < 0:
            break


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
def _clipped_cell(lx, ly, triangles, neighbors, box, t0, k0):
    """The clip box cut by the bisector of the site and each Delaunay neighbour (CCW).

    Returns ``(poly, n)``: the cell is ``poly[:n]`` (local coordinates). Each cut adds at
    most one vertex to the 4 of the box, so degree + 5 rows are enough."""
    v = triangles[t0, k0]
    rows = 5
    t, k = t0, k0
    while True:
        rows += 1
        t, k = _next_ccw(triangles, neighbors, t, k, v)
        if t == t0 or t < 0:
            break
    poly = np.empty((rows, 2))
    work = np.empty((rows, 2))
    poly[0, 0], poly[0, 1] = box[0], box[1]
    poly[1, 0], poly[1, 1] = box[2], box[1]
    poly[2, 0], poly[2, 1] = box[2], box[3]
    poly[3, 0], poly[3, 1] = box[0], box[3]
    n = 4
    t, k = t0, k0
    while n > 0:
        # the vertex after v in each triangle around it, plus (for a hull site) the vertex
        # before v in the last one: every Delaunay neighbour of v
        n = _half_plane(lx, ly, v, triangles[t, (k + 1) % 3], poly, n, work)
        u, j = _next_ccw(triangles, neighbors, t, k, v)
        if u < 0:
            n = _half_plane(lx, ly, v, triangles[t, (k + 2) % 3], poly, n, work)
            break
        t, k = u, j
        if t == t0:
            break
    return poly, n


_INNER, _SHARED, _CLIPPED = 0, 1, 2  # how cell_vertices builds a cell


@numba.njit(parallel=True, cache=True)
def cell_counts(lx, ly, triangles, neighbors, cx, cy, rep, box, first, corner, rows, state,
                counts, kind):  # fmt: skip
    """Each cell's vertex count and kind (``_INNER``: one vertex per triangle around the
    site; ``_SHARED``: inner with cocircular triangles; ``_CLIPPED``: a hull site or a
    centre not strictly inside ``box``), into ``counts`` and ``kind``."""
    for j in numba.prange(first.shape[0]):
        s = state[rows[j]]
        if s & _ON_HULL:
            c = -1
        elif s & COCIRCULAR:  # the centres moved to their representative's: test them
            c = _inner_count(triangles, neighbors, cx, cy, rep, box, first[j], corner[j])
        elif s & OUTSIDE:
            c = -1
        else:
            counts[j] = s // _DEGREE
            kind[j] = _INNER
            continue
        if c >= 0:
            counts[j] = c
            kind[j] = _SHARED
        else:
            _, counts[j] = _clipped_cell(lx, ly, triangles, neighbors, box, first[j], corner[j])
            kind[j] = _CLIPPED


@numba.njit(parallel=True, cache=True)
def cell_vertices(lx, ly, triangles, neighbors, cx, cy, rep, box, first, corner, offsets, kind,
                  ox, oy, out):  # fmt: skip
    """Write each cell's vertices to ``out[offsets[j]:offsets[j + 1]]`` in input
    coordinates (local plus the origin ``(ox, oy)``)."""
    for j in numba.prange(first.shape[0]):
        at = offsets[j]
        count = offsets[j + 1] - at
        if count == 0:
            continue
        t0, k0 = first[j], corner[j]
        if kind[j] == _INNER:
            _inner_write(triangles, neighbors, cx, cy, t0, k0, out, at, count, ox, oy)
        elif kind[j] == _SHARED:
            _shared_write(triangles, neighbors, cx, cy, rep, t0, k0, out, at, count, ox, oy)
        else:
            poly, c = _clipped_cell(lx, ly, triangles, neighbors, box, t0, k0)
            for i in range(c):
                out[at + i, 0] = poly[i, 0] + ox
                out[at + i, 1] = poly[i, 1] + oy


@numba.njit(parallel=True, cache=True)
def gather_rows(points, rows, out):
    """``out[j] = points[rows[j]]``: a loop of its own, whose loads overlap (inside the
    walk of :func:`cell_vertices` the same gather cost twice as much)."""
    for j in numba.prange(rows.shape[0]):
        out[j, 0] = points[rows[j], 0]
        out[j, 1] = points[rows[j], 1]


@numba.njit(parallel=True, cache=True)
def areas(vertices, offsets, ox, oy):
    """Shoelace area of each cell ``vertices[offsets[i]:offsets[i + 1]]`` (open ring),
    computed in local coordinates (the origin ``(ox, oy)`` subtracted), summed in the
    order of the vertices."""
    n = offsets.shape[0] - 1
    out = np.zeros(n)
    for i in numba.prange(n):
        lo, hi = offsets[i], offsets[i + 1]
        s = 0.0
        for p in range(lo, hi):
            q = p + 1 if p + 1 < hi else lo
            x, y = vertices[p, 0] - ox, vertices[p, 1] - oy
            xn, yn = vertices[q, 0] - ox, vertices[q, 1] - oy
            s += x * yn - xn * y
        out[i] = 0.5 * s
    return out
