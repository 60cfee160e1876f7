"""Greedy insertion into a constrained Delaunay triangulation (issue 20 on issue 18).

The point kernel of :mod:`._greedy` (buckets per triangle, each triangle's worst point on
an indexed max-heap, re-bucketing over the star of each new vertex) on a mesh that
starts as the CDT of the constrained vertices and segments (and the hull's corners),
with ``S``, the per-corner constraints of :mod:`._constrain`, moved along by every split
and flip. Each point goes in with :func:`._constrain._cinsert_point`: a split, then
Lawson's flips around the new vertex that never flip a constrained edge. So the mesh is
always the constrained Delaunay triangulation of its vertices with the same segments,
and, as there, the triangles one insertion changes are exactly the new vertex's star
(every flip replaces an edge opposite it by one incident to it).

A point to insert is never on a constrained edge (a point exactly on a segment is a
constrained vertex, in the mesh from the start), so no segment is ever split here.
"""

# mypy: allow-untyped-defs
# (numba kernels: numba ignores annotations)
from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._constrain import _cinsert_point, _cwalk
from tin.delaunay._greedy import (
    ERR_LOCATE,
    STOP_ERROR,
    STOP_TRIANGLES,
    STOP_VERTICES,
    _heap_remove,
    _heap_set,
    _real,
)
from tin.delaunay._locate import ON_EDGE, ON_VERTEX, OUTSIDE, _classify, _locate_by_scan
from tin.delaunay._mesh import _grow_int32, _next, _prev, _tri
from tin.predicates import orient2d


@nb.njit(cache=True, inline="always")
def _gradient(lx, ly, lz, V, q):
    """The facet gradient (gx, gy) of slot q's plane in the local frame; NaN for a
    triangle that is flat in it (its corners collinear after rounding to the frame: a
    seam's crossing a unit in the last place off a square's side), whose points then
    get an infinite error (:func:`_error`) and are inserted first."""
    a = V[3 * q]
    b = V[3 * q + 1]
    d = V[3 * q + 2]
    ux = lx[b] - lx[a]
    uy = ly[b] - ly[a]
    uz = lz[b] - lz[a]
    wx = lx[d] - lx[a]
    wy = ly[d] - ly[a]
    wz = lz[d] - lz[a]
    det = ux * wy - wx * uy
    if det == 0.0:
        return np.nan, np.nan
    return (uz * wy - wz * uy) / det, (wz * ux - uz * wx) / det


@nb.njit(cache=True, inline="always")
def _error(lx, ly, lz, a, gx, gy, p):
    """|z - plane| of row ``p`` against the plane of gradient (gx, gy) through vertex
    ``a`` (local frame); infinite for a NaN plane (see :func:`_gradient`)."""
    e = abs(lz[p] - (lz[a] + gx * (lx[p] - lx[a]) + gy * (ly[p] - ly[a])))
    return e if e >= 0.0 else np.inf


@nb.njit(cache=True)
def greedy_cdt(xy, lx, ly, lz, points, V, H, S, n_slots, max_err, max_tri, max_vert, n_tri, n_vert):
    """Greedy insertion of rows ``points`` (in the order their walks should run: a
    spatial order) into the constrained mesh ``V``, ``H``, ``S`` (``n_slots`` slots in
    use, room for 2 more per point), whose vertices are other rows of ``xy``.

    ``lx``, ``ly``, ``lz``: every row in the local frame (errors are measured there; only
    the vertices of triangles that hold a point are read); ``max_err``: stop when no
    point is farther than this; ``max_tri``, ``max_vert`` (0: no limit): stop before the
    counts ``n_tri``, ``n_vert`` (what the caller counts of the starting mesh) would pass
    them. ``delta`` triangles per insertion: 2, or 1 on a hull edge.

    Returns (status, stop, kept, n_kept, n_slots, worst) as :func:`._greedy.greedy_insert`
    (``kept[:n_kept]``: the rows inserted, in order; the mesh is changed in place).
    """
    n = xy.shape[0]
    n_cap = V.shape[0] // 3
    head = np.full(n_cap, -1, np.int32)
    cand = np.full(n_cap, -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    is_vertex = np.zeros(n, np.bool_)
    kept = np.empty(max(points.shape[0], 1), np.int32)
    counters = np.zeros(8, np.int64)
    stack = np.empty(64, np.int32)
    n_kept = 0
    # 1. every point into the bucket of its triangle (a walk from the last one)
    t = 0
    for i in range(points.shape[0]):
        r = points[i]
        t, kind, c = _cwalk(xy, V, H, t, r, 4 * n_slots + 64)
        if t < 0:
            t, kind, c = _locate_by_scan(xy, V, n_slots, r, counters)
        if t < 0 or kind == OUTSIDE or kind == ON_VERTEX:
            return ERR_LOCATE, r, kept, n_kept, n_slots, 0.0
        s = t
        if not _real(V, s):  # on a hull edge, seen from the outside: the real twin
            if kind != ON_EDGE:
                return ERR_LOCATE, r, kept, n_kept, n_slots, 0.0
            s = _tri(H[c])
        nxt[r] = head[s]
        head[s] = r
    # 2. the candidate of every triangle, onto the heap
    he = np.empty(n_cap, np.float64)
    hs = np.empty(n_cap, np.int32)
    hpos = np.full(n_cap, -1, np.int32)
    size = 0
    for s in range(n_slots):
        if head[s] < 0 or not _real(V, s):
            continue
        gx, gy = _gradient(lx, ly, lz, V, s)
        a = V[3 * s]
        best = -1.0
        bp = -1
        p = head[s]
        while p >= 0:
            e = _error(lx, ly, lz, a, gx, gy, p)
            if e > best:
                best = e
                bp = p
            p = nxt[p]
        cand[s] = bp
        size = _heap_set(he, hs, hpos, size, s, best)
    # 3. the greedy loop
    star_c = np.empty(64, np.int32)
    sgx = np.empty(64, np.float64)
    sgy = np.empty(64, np.float64)
    sbest = np.empty(64, np.float64)
    buf = np.empty(max(n, 1), np.int32)
    stop = STOP_ERROR
    worst = 0.0
    while size > 0:
        err = he[0]
        s = hs[0]
        if err <= max_err:
            worst = err
            break
        r = cand[s]
        kind, c = _classify(xy, V, s, r)
        if kind == OUTSIDE or kind == ON_VERTEX:
            return ERR_LOCATE, r, kept, n_kept, n_slots, err
        delta = 2
        if kind == ON_EDGE and not _real(V, _tri(H[c])):
            delta = 1
        if max_vert > 0 and n_vert + 1 > max_vert:
            stop = STOP_VERTICES
            worst = err
            break
        if max_tri > 0 and n_tri + delta > max_tri:
            stop = STOP_TRIANGLES
            worst = err
            break
        is_vertex[r] = True
        kept[n_kept] = r
        n_kept += 1
        n_vert += 1
        n_tri += delta
        w, n_slots, t, _, stack = _cinsert_point(xy, V, H, S, n_slots, r, s, stack, counters)
        if w != r:
            return ERR_LOCATE, r, kept, n_kept, n_slots, err
        # slot t keeps r through the split and every flip that touches it
        c0 = -1
        for j in range(3):
            if V[3 * t + j] == r:
                c0 = 3 * t + j
        if c0 < 0:
            return ERR_LOCATE, r, kept, n_kept, n_slots, err
        # the star of r, counter-clockwise: exactly the slots the insertion rewrote
        k = 0
        c = c0
        while True:
            star_c = _grow_int32(star_c, k + 1)
            star_c[k] = c
            k += 1
            c = H[_prev(c)]
            if c == c0:
                break
        if sgx.shape[0] < k:
            sgx = np.empty(2 * k, np.float64)
            sgy = np.empty(2 * k, np.float64)
            sbest = np.empty(2 * k, np.float64)
        m = 0
        for j in range(k):
            q = _tri(star_c[j])
            p = head[q]
            while p >= 0:
                if not is_vertex[p]:
                    buf[m] = p
                    m += 1
                p = nxt[p]
            head[q] = -1
            cand[q] = -1
            sbest[j] = -1.0
            if _real(V, q):
                sgx[j], sgy[j] = _gradient(lx, ly, lz, V, q)
        rx = xy[r, 0]
        ry = xy[r, 1]
        j = 0
        for i in range(m):
            p = buf[i]
            px = xy[p, 0]
            py = xy[p, 1]
            found = -1
            for _step in range(k):
                cc = star_c[j]
                vi = V[_next(cc)]
                vj = V[_prev(cc)]
                if vi >= 0 and vj >= 0:
                    if (
                        orient2d(rx, ry, xy[vi, 0], xy[vi, 1], px, py) >= 0.0
                        and orient2d(rx, ry, xy[vj, 0], xy[vj, 1], px, py) <= 0.0
                    ):
                        found = j
                        break
                j += 1
                if j == k:
                    j = 0
            if found < 0:
                return ERR_LOCATE, p, kept, n_kept, n_slots, 0.0
            q = _tri(star_c[found])
            a = V[3 * q]
            e = _error(lx, ly, lz, a, sgx[found], sgy[found], p)
            nxt[p] = head[q]
            head[q] = p
            if e > sbest[found]:
                sbest[found] = e
                cand[q] = p
        for j in range(k):
            q = _tri(star_c[j])
            if cand[q] >= 0:
                size = _heap_set(he, hs, hpos, size, q, sbest[j])
            else:
                size = _heap_remove(he, hs, hpos, size, q)
    return 0, stop, kept, n_kept, n_slots, worst
