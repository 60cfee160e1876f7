"""Greedy insertion (Garland & Heckbert 1995) on the incremental Delaunay kernel.

The mesh starts as the outer triangle p0 p-1 p-2 of :mod:`._build`; the ``seeds`` (the
vertices of the convex hull) go in first, so the real triangles cover every point. Each
point not yet in the mesh sits in the bucket of the real triangle that holds it (a linked
list: ``head[slot]``, ``nxt[point]``), and each triangle's worst point (largest vertical
distance to the triangle's plane) is its candidate, kept in a binary max-heap with lazy
position index (a slot that a step rewrites is updated or taken out in place).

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


@nb.njit(cache=True, inline="always")
def _above(he, hs, i, j):
    """Heap order: larger error first, ties to the smaller slot (deterministic)."""
    return he[i] > he[j] or (he[i] == he[j] and hs[i] < hs[j])


@nb.njit(cache=True)
def _swap(he, hs, hpos, i, j):
    e = he[i]
    he[i] = he[j]
    he[j] = e
    s = hs[i]
    hs[i] = hs[j]
    hs[j] = s
    hpos[hs[i]] = i
    hpos[hs[j]] = j


@nb.njit(cache=True)
def _sift(he, hs, hpos, size, i):
    """Restore the heap order around position i (up, then down)."""
    while i > 0:
        parent = (i - 1) >> 1
        if not _above(he, hs, i, parent):
            break
        _swap(he, hs, hpos, i, parent)
        i = parent
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and _above(he, hs, left + 1, left):
            child = left + 1
        if not _above(he, hs, child, i):
            break
        _swap(he, hs, hpos, i, child)
        i = child


@nb.njit(cache=True)
def _heap_set(he, hs, hpos, size, slot, err):
    """Slot ``slot``'s candidate error becomes ``err`` (added if absent); the new size.

    An indexed max-heap of slots (``hpos[slot]`` its position, -1 if absent): a slot
    that a step rewrites is updated or removed in place, so the heap holds one entry
    per triangle with a candidate, never stale ones."""
    i = hpos[slot]
    if i < 0:
        i = size
        size += 1
        hs[i] = slot
        hpos[slot] = i
    he[i] = err
    _sift(he, hs, hpos, size, i)
    return size


@nb.njit(cache=True)
def _heap_remove(he, hs, hpos, size, slot):
    """Take slot ``slot`` out of the heap (if there); the new size."""
    i = hpos[slot]
    if i < 0:
        return size
    hpos[slot] = -1
    size -= 1
    if i < size:
        he[i] = he[size]
        hs[i] = hs[size]
        hpos[hs[i]] = i
        _sift(he, hs, hpos, size, i)
    return size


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
    n_cap = V.shape[0] // 3
    he = np.empty(n_cap, np.float64)
    hs = np.empty(n_cap, np.int32)
    hpos = np.full(n_cap, -1, np.int32)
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
        size = _heap_set(he, hs, hpos, size, s, best)
    # 4. the greedy loop
    star_c = np.empty(64, np.int32)
    sgx = np.empty(64, np.float64)
    sgy = np.empty(64, np.float64)
    sbest = np.empty(64, np.float64)
    buf = np.empty(n, np.int32)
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
                size = _heap_set(he, hs, hpos, size, q, sbest[j])
            else:
                size = _heap_remove(he, hs, hpos, size, q)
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


@nb.njit(cache=True, inline="always")
def _in_triangle(xy, a, b, d, p):
    """Point p in the closed CCW triangle (a, b, d): exact, as :func:`._locate._classify`."""
    px = xy[p, 0]
    py = xy[p, 1]
    return (
        orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], px, py) >= 0.0
        and orient2d(xy[b, 0], xy[b, 1], xy[d, 0], xy[d, 1], px, py) >= 0.0
        and orient2d(xy[d, 0], xy[d, 1], xy[a, 0], xy[a, 1], px, py) >= 0.0
    )


@nb.njit(cache=True, inline="always")
def _on_line(x0, y0, x1, y1, x2, y2, col, row):
    """True if cell (col, row) is on the line of an edge of the triangle (cell units,
    exact integer arithmetic)."""
    return (
        (x1 - x0) * (row - y0) == (y1 - y0) * (col - x0)
        or (x2 - x1) * (row - y1) == (y2 - y1) * (col - x1)
        or (x0 - x2) * (row - y2) == (y0 - y2) * (col - x2)
    )


@nb.njit(cache=True)
def _raster_best(xy, z, ncols, a, b, d):
    """The cell of triangle (a, b, d) (cell ids row * ncols + col) farthest from its
    plane, and that distance; (-1, -1.0) if it holds no cell but its vertices (a Delaunay
    triangle holds no other vertex, so they are the only ones skipped).

    The rows it covers are scanned; each row's run of columns comes from the edges in
    cell units, exactly (integer floor division). A cell on the line of an edge in cell
    units (at a run's end, or on a horizontal edge) is settled by the exact test on the
    cell centres ``xy`` instead, so a cell is scanned exactly when
    :func:`._locate._classify` puts it in the closed triangle (the centres may be
    rounded, and no longer quite on the line)."""
    ra = a // ncols
    ca = a - ra * ncols
    rb = b // ncols
    cb = b - rb * ncols
    rd = d // ncols
    cd = d - rd * ncols
    # (x, y) = (col, row) is a mirror image (row grows down): (a, d, b) is CCW there
    x0, y0 = np.int64(ca), np.int64(ra)
    x1, y1 = np.int64(cd), np.int64(rd)
    x2, y2 = np.int64(cb), np.int64(rb)
    za = z[a]
    ux = cb - ca
    uy = rb - ra
    uz = z[b] - za
    wx = cd - ca
    wy = rd - ra
    wz = z[d] - za
    det = float(ux * wy - wx * uy)
    gx = (uz * wy - wz * uy) / det
    gy = (wz * ux - uz * wx) / det
    rlo = min(ra, rb, rd)
    rhi = max(ra, rb, rd)
    clo = np.int64(min(ca, cb, cd))
    chi = np.int64(max(ca, cb, cd))
    best = -1.0
    bp = -1
    for row in range(rlo, rhi + 1):
        r64 = np.int64(row)
        lo = clo
        hi = chi
        flat = False
        for k in range(3):
            if k == 0:
                sx, sy, ex, ey = x0, y0, x1, y1
            elif k == 1:
                sx, sy, ex, ey = x1, y1, x2, y2
            else:
                sx, sy, ex, ey = x2, y2, x0, y0
            # inside: (ex - sx) * (row - sy) >= (ey - sy) * (col - sx)
            dy = ey - sy
            if dy == 0:
                if sy == r64:
                    flat = True
                continue
            num = (ex - sx) * (r64 - sy)
            if dy > 0:  # col - sx <= num / dy
                bound = sx + num // dy
                if bound < hi:
                    hi = bound
            else:  # col - sx >= num / dy
                bound = sx - (num // -dy)
                if bound > lo:
                    lo = bound
        c0 = lo
        c1 = hi
        base = row * ncols
        while c0 <= c1 and _on_line(x0, y0, x1, y1, x2, y2, c0, r64):
            if _in_triangle(xy, a, b, d, base + c0):
                break
            c0 += 1
        while c1 >= c0 and _on_line(x0, y0, x1, y1, x2, y2, c1, r64):
            if _in_triangle(xy, a, b, d, base + c1):
                break
            c1 -= 1
        if c0 > c1:
            continue
        dzy = (row - ra) * gy
        for col in range(c0, c1 + 1):
            p = base + col
            if p == a or p == b or p == d:
                continue
            if flat and not _in_triangle(xy, a, b, d, p):
                continue
            e = abs(z[p] - (za + gx * (col - ca) + dzy))
            if e > best:
                best = e
                bp = p
    return bp, best


@nb.njit(cache=True)
def greedy_grid(xy, z, ncols, corners, max_err, max_tri, max_vert, V, H, dag):
    """:func:`greedy_insert` for the cells of a full grid: cell ids ``row * ncols +
    col``, ``xy`` their centres (exact predicates run on them; north up, so row grows
    down), ``z`` (flat, local units) their values. Instead of buckets, each new triangle
    is scanned over the cells it covers (:func:`_raster_best`). Same results as there.
    ``corners[0]`` must be the lexicographically highest cell (p0, already in slot 0)."""
    n = xy.shape[0]
    cand = np.full(V.shape[0] // 3, -1, np.int32)
    kept = np.empty(min(n, max(4 * corners.shape[0], 1024)), np.int32)
    counters = np.zeros(4, np.int64)
    stack = np.empty(64, np.int32)
    n_slots = 1
    n_kept = 1
    kept[0] = corners[0]
    t = 0
    limit = 4 * V.shape[0] + 64
    for i in range(1, corners.shape[0]):
        r = corners[i]
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, n_slots, 0, 0.0
        if kind == ON_VERTEX:
            continue
        n_slots, stack, _, _ = _insert_one(xy, V, H, t, kind, c, r, n_slots, stack, dag)
        kept[n_kept] = r
        n_kept += 1
    n_tri = 0
    n_cap = V.shape[0] // 3
    he = np.empty(n_cap, np.float64)
    hs = np.empty(n_cap, np.int32)
    hpos = np.full(n_cap, -1, np.int32)
    size = 0
    for s in range(n_slots):
        if not _real(V, s):
            continue
        n_tri += 1
        bp, best = _raster_best(xy, z, ncols, V[3 * s], V[3 * s + 1], V[3 * s + 2])
        if bp >= 0:
            cand[s] = bp
            size = _heap_set(he, hs, hpos, size, s, best)
    star_c = np.empty(64, np.int32)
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
        kept = _grow_int32(kept, n_kept + 1)
        kept[n_kept] = r
        n_kept += 1
        n_tri += delta
        n_slots, stack, _, c0 = _insert_one(xy, V, H, s, kind, c, r, n_slots, stack, dag)
        k = 0
        c = c0
        while True:
            star_c = _grow_int32(star_c, k + 1)
            star_c[k] = c
            k += 1
            c = H[_prev(c)]
            if c == c0:
                break
        for j in range(k):
            q = _tri(star_c[j])
            cand[q] = -1
            bp = -1
            if _real(V, q):
                bp, best = _raster_best(xy, z, ncols, V[3 * q], V[3 * q + 1], V[3 * q + 2])
            if bp >= 0:
                cand[q] = bp
                size = _heap_set(he, hs, hpos, size, q, best)
            else:
                size = _heap_remove(he, hs, hpos, size, q)
    return 0, stop, kept, n_kept, n_slots, n_tri, worst
