"""Greedy insertion (Garland & Heckbert 1995) on the incremental Delaunay kernel.

The mesh starts as the outer triangle p0 p-1 p-2 of :mod:`._build`; the ``seeds`` (the
vertices of the convex hull) go in first, so the real triangles cover every point. Each
point not yet in the mesh sits in the bucket of the real triangle that holds it (a linked
list: ``head[slot]``, ``nxt[point]``), and each triangle's worst point (largest vertical
distance to the triangle's plane) is its candidate, kept in a binary max-heap with lazy
deletion (``ver[slot]`` changes when a slot is rewritten; stale entries are skipped).

Each step pops the worst candidate and inserts it with the same split and legalize steps
as a build (:mod:`._insert`: exact predicates, the same tie-breaks), so the mesh is always
the Delaunay triangulation of the vertices in it. The triangles a point changes are
exactly the star of the new vertex, so only the buckets of the star's slots are emptied
and their points put back in the star's triangles (an angular test around the new vertex,
exact orientations): the re-bucketing touches nothing else.

The error is computed for every point that is not a vertex, in the mesh's local frame,
against the triangle that holds it (a point on an edge is in one of its two triangles:
both planes agree there up to rounding). The largest of them when the loop stops is the
certified bound.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._insert import _legalize, _split_edge, _split_triangle
from tin.delaunay._locate import INSIDE, ON_EDGE, ON_VERTEX, OUTSIDE, _classify, _walk
from tin.delaunay._mesh import _grow_int32, _next, _prev, _tri
from tin.predicates import orient2d

# Why the loop stopped (``stop`` of :func:`greedy_insert`).
STOP_ERROR = 0  # every point is within max_error (or is a vertex)
STOP_TRIANGLES = 1  # one more vertex would pass max_triangles
STOP_VERTICES = 2  # one more vertex would pass max_vertices
ERR_LOCATE = -1  # internal: a point was found in no triangle (never expected)


@nb.njit(cache=True, inline="always")
def _real(V, s):
    return V[3 * s] >= 0 and V[3 * s + 1] >= 0 and V[3 * s + 2] >= 0


@nb.njit(cache=True)
def _heap_push(herr, hslot, hver, size, err, slot, ver):
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if herr[parent] >= err:
            break
        herr[i] = herr[parent]
        hslot[i] = hslot[parent]
        hver[i] = hver[parent]
        i = parent
    herr[i] = err
    hslot[i] = slot
    hver[i] = ver
    return size + 1


@nb.njit(cache=True)
def _heap_pop(herr, hslot, hver, size):
    """Remove the top (the caller read it); returns the new size."""
    size -= 1
    if size == 0:
        return 0
    err = herr[size]
    slot = hslot[size]
    ver = hver[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and herr[left + 1] > herr[left]:
            child = left + 1
        if herr[child] <= err:
            break
        herr[i] = herr[child]
        hslot[i] = hslot[child]
        hver[i] = hver[child]
        i = child
    herr[i] = err
    hslot[i] = slot
    hver[i] = ver
    return size


@nb.njit(cache=True)
def _grow_heap(herr, hslot, hver, need):
    if need <= herr.shape[0]:
        return herr, hslot, hver
    cap = max(need, 2 * herr.shape[0])
    e = np.empty(cap, np.float64)
    s = np.empty(cap, np.int32)
    v = np.empty(cap, np.int32)
    e[: herr.shape[0]] = herr
    s[: herr.shape[0]] = hslot
    v[: herr.shape[0]] = hver
    return e, s, v


@nb.njit(cache=True)
def _insert_one(xy, V, H, t, kind, c, r, n_slots, stack, dag):
    """Split slot t (INSIDE) or the edge of corner c (ON_EDGE) at r, then legalize.
    Returns (n_slots, stack, flips, a corner of r)."""
    if kind == INSIDE:
        _split_triangle(V, H, t, r, n_slots, stack)
        sp = 3
    else:
        _split_edge(V, H, c, r, n_slots, stack)
        sp = 4
    n_slots += 2
    flips = 0
    while True:
        sp, _, f = _legalize(xy, V, H, r, stack, sp, False, dag, 0)
        flips += f
        if sp == 0:
            break
        stack = _grow_int32(stack, sp + 1)
    # slot t keeps r through the split and every flip that touches it
    corner = -1
    for k in range(3):
        if V[3 * t + k] == r:
            corner = 3 * t + k
    return n_slots, stack, flips, corner


@nb.njit(cache=True)
def greedy_insert(xy, lx, ly, lz, seeds, p0, max_err, max_tri, max_vert, V, H, dag):
    """Greedy insertion into the mesh ``V``, ``H`` (the outer triangle p0 p-1 p-2 in slot
    0, room for 2n + 1 slots).

    ``xy`` (n, 2) are the points (exact predicates run on them), ``lx``, ``ly``, ``lz`` the
    same points in the local frame (errors are measured there); ``seeds`` are inserted
    first, unconditionally (p0 among them is skipped). ``max_err``: stop when no point is
    farther from the mesh than this (local z units); ``max_tri``, ``max_vert``: stop
    before the mesh would pass this many real triangles / vertices (0: no limit).

    Returns (status, stop, kept, n_kept, n_slots, n_tri, worst): ``kept[:n_kept]`` are the
    vertices in insertion order, ``worst`` the largest error of a point that is not a
    vertex (0.0 if there is none). ``status`` is 0, or ERR_LOCATE with ``stop`` the point
    that could not be placed.
    """
    n = xy.shape[0]
    head = np.full(V.shape[0] // 3, -1, np.int32)
    ver = np.zeros(V.shape[0] // 3, np.int32)
    cand = np.full(V.shape[0] // 3, -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    is_vertex = np.zeros(n, np.bool_)
    kept = np.empty(n, np.int32)
    counters = np.zeros(4, np.int64)
    stack = np.empty(64, np.int32)
    n_slots = 1
    n_kept = 0
    kept[n_kept] = p0
    n_kept += 1
    is_vertex[p0] = True
    t = 0
    limit = 4 * V.shape[0] + 64
    # 1. the seeds
    for i in range(seeds.shape[0]):
        r = seeds[i]
        if is_vertex[r]:
            continue
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, n_slots, 0, 0.0
        if kind == ON_VERTEX:
            continue
        n_slots, stack, _, _ = _insert_one(xy, V, H, t, kind, c, r, n_slots, stack, dag)
        is_vertex[r] = True
        kept[n_kept] = r
        n_kept += 1
    n_tri = 0
    for s in range(n_slots):
        if _real(V, s):
            n_tri += 1
    # 2. every other point into the bucket of its triangle (a walk from the last one)
    for r in range(n):
        if is_vertex[r]:
            continue
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, n_slots, n_tri, 0.0
        if kind == ON_VERTEX:  # a duplicate of a seed (not expected: vertices are distinct)
            is_vertex[r] = True
            continue
        s = t
        if not _real(V, s):  # on a hull edge, seen from the outside: the real twin
            if kind != ON_EDGE:
                return ERR_LOCATE, r, kept, n_kept, n_slots, n_tri, 0.0
            s = _tri(H[c])
        nxt[r] = head[s]
        head[s] = r
    # 3. the candidate of every triangle, onto the heap
    cap = max(64, 4 * n_slots)
    herr = np.empty(cap, np.float64)
    hslot = np.empty(cap, np.int32)
    hver = np.empty(cap, np.int32)
    size = 0
    for s in range(n_slots):
        if head[s] < 0 or not _real(V, s):
            continue
        a = V[3 * s]
        b = V[3 * s + 1]
        d = V[3 * s + 2]
        ax = lx[a]
        ay = ly[a]
        az = lz[a]
        ux = lx[b] - ax
        uy = ly[b] - ay
        uz = lz[b] - az
        wx = lx[d] - ax
        wy = ly[d] - ay
        wz = lz[d] - az
        det = ux * wy - wx * uy
        gx = (uz * wy - wz * uy) / det
        gy = (wz * ux - uz * wx) / det
        best = -1.0
        bp = -1
        p = head[s]
        while p >= 0:
            e = abs(lz[p] - (az + gx * (lx[p] - ax) + gy * (ly[p] - ay)))
            if e > best:
                best = e
                bp = p
            p = nxt[p]
        cand[s] = bp
        herr, hslot, hver = _grow_heap(herr, hslot, hver, size + 1)
        size = _heap_push(herr, hslot, hver, size, best, s, ver[s])
    # 4. the greedy loop
    star_c = np.empty(64, np.int32)
    sgx = np.empty(64, np.float64)
    sgy = np.empty(64, np.float64)
    sbest = np.empty(64, np.float64)
    buf = np.empty(n, np.int32)
    stop = STOP_ERROR
    worst = 0.0
    while size > 0:
        err = herr[0]
        s = hslot[0]
        v = hver[0]
        if v != ver[s]:
            size = _heap_pop(herr, hslot, hver, size)
            continue
        if err <= max_err:
            worst = err
            break
        r = cand[s]
        kind, c = _classify(xy, V, s, r)
        if kind == OUTSIDE or kind == ON_VERTEX:
            return ERR_LOCATE, r, kept, n_kept, n_slots, n_tri, err
        delta = 2
        if kind == ON_EDGE and not _real(V, _tri(H[c])):
            delta = 1
        if max_vert > 0 and n_kept + 1 > max_vert:
            stop = STOP_VERTICES
            worst = err
            break
        if max_tri > 0 and n_tri + delta > max_tri:
            stop = STOP_TRIANGLES
            worst = err
            break
        size = _heap_pop(herr, hslot, hver, size)
        # the points of the slots the insertion rewrites (the star of r afterwards) are
        # gathered first: the twin of an edge split and every flipped slot are in it
        is_vertex[r] = True
        kept[n_kept] = r
        n_kept += 1
        n_tri += delta
        n_slots, stack, _, c0 = _insert_one(xy, V, H, s, kind, c, r, n_slots, stack, dag)
        # the star of r, counter-clockwise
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
            ver[q] += 1
            cand[q] = -1
            sbest[j] = -1.0
            if _real(V, q):
                a = V[3 * q]
                b = V[3 * q + 1]
                d = V[3 * q + 2]
                ax = lx[a]
                ay = ly[a]
                ux = lx[b] - ax
                uy = ly[b] - ay
                uz = lz[b] - lz[a]
                wx = lx[d] - ax
                wy = ly[d] - ay
                wz = lz[d] - lz[a]
                det = ux * wy - wx * uy
                sgx[j] = (uz * wy - wz * uy) / det
                sgy[j] = (wz * ux - uz * wx) / det
        rx = xy[r, 0]
        ry = xy[r, 1]
        j = 0
        for i in range(m):
            p = buf[i]
            px = xy[p, 0]
            py = xy[p, 1]
            found = -1
            for step in range(k):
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
                return ERR_LOCATE, p, kept, n_kept, n_slots, n_tri, 0.0
            q = _tri(star_c[found])
            a = V[3 * q]
            e = abs(lz[p] - (lz[a] + sgx[found] * (lx[p] - lx[a]) + sgy[found] * (ly[p] - ly[a])))
            nxt[p] = head[q]
            head[q] = p
            if e > sbest[found]:
                sbest[found] = e
                cand[q] = p
        for j in range(k):
            q = _tri(star_c[j])
            if cand[q] >= 0:
                herr, hslot, hver = _grow_heap(herr, hslot, hver, size + 1)
                size = _heap_push(herr, hslot, hver, size, sbest[j], q, ver[q])
    return 0, stop, kept, n_kept, n_slots, n_tri, worst


@nb.njit(cache=True)
def convex_corners(xy, ring):
    """The vertices of the closed CCW polygon ``ring`` (rows of ``xy``) where it turns:
    those strictly left of the line from the previous to the next one (exact)."""
    h = ring.shape[0]
    out = np.empty(h, np.int32)
    k = 0
    for i in range(h):
        a = ring[i - 1 if i > 0 else h - 1]
        b = ring[i]
        c = ring[i + 1 if i + 1 < h else 0]
        if orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[c, 0], xy[c, 1]) > 0.0:
            out[k] = b
            k += 1
    return out[:k]


@nb.njit(cache=True)
def renumber_corners(V, n_corners, new_id):
    """Real vertex ids of ``V[:n_corners]`` mapped through ``new_id`` (in place)."""
    for i in range(n_corners):
        if V[i] >= 0:
            V[i] = new_id[V[i]]
