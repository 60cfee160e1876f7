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

import llvmlite.ir as llir
import numba as nb
import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic

from tin.delaunay._insert import _legalize, _split_edge, _split_triangle
from tin.delaunay._locate import INSIDE, ON_EDGE, ON_VERTEX, OUTSIDE, _classify, _walk
from tin.delaunay._mesh import _grow_int32, _next, _prev, _tri
from tin.predicates import orient2d


@intrinsic
def _prefetch(typingctx, arr, idx):
    """Hint the CPU to load the cache line of ``arr[idx]`` (``prefetcht0``; no effect on
    any result: a hint, never a fault)."""
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [args[1]], wraparound=False)
        i8p = llir.IntType(8).as_pointer()
        i32 = llir.IntType(32)
        fnty = llir.FunctionType(llir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0i8")
        # read, high locality, data cache
        args_ = [builder.bitcast(ptr, i8p), llir.Constant(i32, 0), llir.Constant(i32, 3)]
        builder.call(fn, [*args_, llir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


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
def _in_triangle(xc, yr, ncols, a, b, d, p):
    """Cell p in the closed CCW triangle of cells (a, b, d), their centres ``(xc[col],
    yr[row])``: exact, as :func:`._locate._classify`."""
    ax, ay = xc[a % ncols], yr[a // ncols]
    bx, by = xc[b % ncols], yr[b // ncols]
    dx, dy = xc[d % ncols], yr[d // ncols]
    px, py = xc[p % ncols], yr[p // ncols]
    return (
        orient2d(ax, ay, bx, by, px, py) >= 0.0
        and orient2d(bx, by, dx, dy, px, py) >= 0.0
        and orient2d(dx, dy, ax, ay, px, py) >= 0.0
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
def _raster_best(xc, yr, z, ncols, a, b, d, nodata):
    """The cell of triangle (a, b, d) (cell ids row * ncols + col) farthest from its
    plane, that distance, and whether it holds a nodata cell (z NaN, looked for only if
    ``nodata``); (-1, -1.0, hole) if it holds no valid cell but its vertices (a Delaunay
    triangle holds no other vertex, so they are the only ones skipped). Ties go to the
    smallest cell id (the first one in row order).

    The rows it covers are scanned; each row's run of columns comes from the edges in
    cell units, exactly (integer floor division). A cell on the line of an edge in cell
    units (at a run's end, or on a horizontal edge) is settled by the exact test on the
    cell centres (``xc`` per column, ``yr`` per row) instead, so a cell is scanned exactly when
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
    hole = False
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
            if _in_triangle(xc, yr, ncols, a, b, d, base + c0):
                break
            c0 += 1
        while c1 >= c0 and _on_line(x0, y0, x1, y1, x2, y2, c1, r64):
            if _in_triangle(xc, yr, ncols, a, b, d, base + c1):
                break
            c1 -= 1
        if c0 > c1:
            continue
        dzy = (row - ra) * gy
        for col in range(c0, c1 + 1):
            p = base + col
            if p == a or p == b or p == d:
                continue
            if flat and not _in_triangle(xc, yr, ncols, a, b, d, p):
                continue
            zp = z[p]
            if nodata and zp != zp:
                hole = True
                continue
            e = abs(zp - (za + gx * (col - ca) + dzy))
            if e > best:
                best = e
                bp = p
    return bp, best, hole


BLOCK = 8  # side of the blocks of :func:`block_stats` (cells)
BLOCK_MIN_AREA = 1024  # bounding boxes at least this large (cells) are scanned by blocks


@nb.njit(cache=True)
def block_stats(z, ncols, bs):
    """Per block of ``bs`` x ``bs`` cells (row-major blocks; the last ones may be
    smaller): (B0, bgx, bgy, rmin, rmax), a plane fitted to the block's z by least
    squares, ``B0`` its value at the block's centre, and the range of the residuals
    ``z - plane`` as computed in float64. A block with a NaN cell gets rmin = -inf and
    rmax = inf (it is always scanned). :func:`_scan_exact` bounds each block's errors
    from them."""
    nrows = z.shape[0] // ncols
    nbr = (nrows + bs - 1) // bs
    nbc = (ncols + bs - 1) // bs
    out = np.empty((nbr * nbc, 5), np.float64)
    for br in range(nbr):
        r0 = br * bs
        r1 = min(r0 + bs, nrows) - 1
        cy = 0.5 * (r0 + r1)
        for bc in range(nbc):
            c0 = bc * bs
            c1 = min(c0 + bs, ncols) - 1
            cx = 0.5 * (c0 + c1)
            sz = 0.0
            sxz = 0.0
            syz = 0.0
            sxx = 0.0
            syy = 0.0
            cnt = 0
            bad = False
            for row in range(r0, r1 + 1):
                for col in range(c0, c1 + 1):
                    v = z[row * ncols + col]
                    if v != v:
                        bad = True
                    dx = col - cx
                    dy = row - cy
                    sz += v
                    sxz += dx * v
                    syz += dy * v
                    sxx += dx * dx
                    syy += dy * dy
                    cnt += 1
            k = br * nbc + bc
            if bad:
                out[k, 0] = 0.0
                out[k, 1] = 0.0
                out[k, 2] = 0.0
                out[k, 3] = -np.inf
                out[k, 4] = np.inf
                continue
            b0 = sz / cnt
            bgx = sxz / sxx if sxx > 0.0 else 0.0
            bgy = syz / syy if syy > 0.0 else 0.0
            rmin = np.inf
            rmax = -np.inf
            for row in range(r0, r1 + 1):
                for col in range(c0, c1 + 1):
                    res = z[row * ncols + col] - (b0 + bgx * (col - cx) + bgy * (row - cy))
                    rmin = min(rmin, res)
                    rmax = max(rmax, res)
            out[k, 0] = b0
            out[k, 1] = bgx
            out[k, 2] = bgy
            out[k, 3] = rmin
            out[k, 4] = rmax
    return out


@nb.njit(cache=True, inline="always")
def _edge_start(sx, sy, ex, ey, row):
    """The stepping state of edge s -> e at ``row`` (see :func:`_scan_exact`): floor and
    remainder of ``num / |dy|``, their steps per row, ``|dy|`` (1 for a horizontal
    edge) and the sign of ``dy`` (0: the edge bounds no run)."""
    dy = ey - sy
    if dy == 0:
        return np.int64(0), np.int64(0), np.int64(0), np.int64(0), np.int64(1), np.int64(0)
    dd = abs(dy)
    dx = ex - sx
    num = dx * (row - sy)
    f = num // dd
    q = dx // dd
    return f, num - f * dd, q, dx - q * dd, dd, np.int64(1 if dy > 0 else -1)


@nb.njit(cache=True)
def _scan_exact(z, ncols, a, b, d, nodata, blk, zabs, runs, ubs):
    """:func:`_raster_best` for a grid whose cell centres are exactly ``(x0 + col * dx,
    y0 - row * dy)`` (``dx``, ``dy`` > 0): there the exact orientation of three centres
    has the sign of the integer one in cell units, so each row's run of columns, computed
    exactly in integers, is the set of cells :func:`._locate._classify` puts in the
    closed triangle, ends and horizontal edges included: no float test is needed. Same
    results, bit for bit: the same plane arithmetic, and the largest error with ties to
    the smallest cell id, as the row-order scan gives.

    A large triangle is scanned by blocks (:func:`block_stats`: ``blk``), the one with
    the largest upper bound first; a block whose bound (plus a rounding margin from
    ``zabs``, the largest ``|z|``) is below the best error found so far cannot hold the
    worst cell and is skipped. A small one is scanned row by row: one pass
    for the row's largest error, a second one only if it may beat the best so far.
    ``runs`` (nrows, 2) and ``ubs`` (n_blocks, 3) are scratch."""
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
    hole = False
    blocks = (rhi - rlo + 1) * (chi - clo + 1) >= BLOCK_MIN_AREA
    # each edge (s -> e) bounds the row's run: inside is (ex - sx) * (row - sy) >=
    # (ey - sy) * (col - sx), so col <= sx + floor(num / dy) if dy > 0 and col >= sx -
    # floor(num / -dy) if dy < 0, num = (ex - sx) * (row - sy); floor(num / |dy|) is
    # stepped from row to row exactly (quotient and remainder), without a division
    fa, ra_, qa, sa, da, ka = _edge_start(x0, y0, x1, y1, rlo)
    fb, rb_, qb, sb, db, kb = _edge_start(x1, y1, x2, y2, rlo)
    fc, rc_, qc, sc, dc_, kc = _edge_start(x2, y2, x0, y0, rlo)
    for row in range(rlo, rhi + 1):
        if row > rlo:
            fa += qa
            ra_ += sa
            if ra_ >= da:
                ra_ -= da
                fa += 1
            fb += qb
            rb_ += sb
            if rb_ >= db:
                rb_ -= db
                fb += 1
            fc += qc
            rc_ += sc
            if rc_ >= dc_:
                rc_ -= dc_
                fc += 1
        lo = clo
        hi = chi
        if ka > 0:
            hi = min(hi, x0 + fa)
        elif ka < 0:
            lo = max(lo, x0 - fa)
        if kb > 0:
            hi = min(hi, x1 + fb)
        elif kb < 0:
            lo = max(lo, x1 - fb)
        if kc > 0:
            hi = min(hi, x2 + fc)
        elif kc < 0:
            lo = max(lo, x2 - fc)
        if blocks:
            runs[row, 0] = lo
            runs[row, 1] = hi
            continue
        if lo > hi:
            continue
        base = row * ncols
        dzy = (row - ra) * gy
        if nodata or row == ra or row == rb or row == rd:
            for col in range(lo, hi + 1):
                p = base + col
                if p == a or p == b or p == d:
                    continue
                zp = z[p]
                if zp != zp:
                    hole = True
                    continue
                e = abs(zp - (za + gx * (col - ca) + dzy))
                if e > best:
                    best = e
                    bp = p
            continue
        m = -1.0
        for col in range(lo, hi + 1):
            e = abs(z[base + col] - (za + gx * (col - ca) + dzy))
            if e > m:
                m = e
        if m > best:
            for col in range(lo, hi + 1):
                if abs(z[base + col] - (za + gx * (col - ca) + dzy)) == m:
                    best = m
                    bp = base + col
                    break
    if not blocks:
        return bp, best, hole
    # the blocks the rows' runs touch, each with an upper bound of its errors
    bs = BLOCK
    nrows = runs.shape[0]
    nbc = (ncols + bs - 1) // bs
    nb_ = 0
    for br in range(rlo // bs, rhi // bs + 1):
        r0 = max(br * bs, rlo)
        r1 = min(br * bs + bs - 1, rhi)
        cmin = chi + 1
        cmax = clo - 1
        for row in range(r0, r1 + 1):
            if runs[row, 0] <= runs[row, 1]:
                cmin = min(cmin, runs[row, 0])
                cmax = max(cmax, runs[row, 1])
        if cmin > cmax:
            continue
        q0 = br * bs
        q1 = min(q0 + bs, nrows) - 1
        cy = 0.5 * (q0 + q1)
        hh = 0.5 * (q1 - q0)
        for bc in range(cmin // bs, cmax // bs + 1):
            k = br * nbc + bc
            c0 = bc * bs
            c1 = min(c0 + bs, ncols) - 1
            cx = 0.5 * (c0 + c1)
            hw = 0.5 * (c1 - c0)
            dc = blk[k, 0] - (za + gx * (cx - ca) + gy * (cy - ra))
            ub = max(blk[k, 4] + dc, -blk[k, 3] - dc)
            ub += abs(blk[k, 1] - gx) * hw + abs(blk[k, 2] - gy) * hh
            ubs[nb_, 0] = ub
            ubs[nb_, 1] = br
            ubs[nb_, 2] = bc
            nb_ += 1
    if nb_ == 0:
        return bp, best, hole
    margin = 1e-9 * (1.0 + zabs + abs(za) + (abs(gx) + abs(gy)) * (ncols + nrows))
    top = 0
    for i in range(1, nb_):
        if ubs[i, 0] > ubs[top, 0]:
            top = i
    for i in range(-1, nb_):
        o = top if i < 0 else i
        if (i >= 0 and o == top) or ubs[o, 0] + margin < best:
            continue  # a block whose errors are all below best (or the first one, done)
        blr = int(ubs[o, 1])
        u0 = int(ubs[o, 2]) * bs
        u1 = u0 + bs - 1
        for row in range(max(blr * bs, rlo), min(blr * bs + bs - 1, rhi) + 1):
            w0 = max(int(runs[row, 0]), u0)
            w1 = min(int(runs[row, 1]), u1)
            base = row * ncols
            dzy = (row - ra) * gy
            for col in range(w0, w1 + 1):
                p = base + col
                if p == a or p == b or p == d:
                    continue
                zp = z[p]
                if zp != zp:
                    hole = True
                    continue
                e = abs(zp - (za + gx * (col - ca) + dzy))
                if e > best or (e == best and p < bp):
                    best = e
                    bp = p
    return bp, best, hole


@nb.njit(cache=True)
def _scan_scratch(z, ncols, exact):
    """What :func:`_scan` needs besides the triangle: the block statistics, the largest
    ``|z|`` (NaN left out), the row runs and the block bounds (empty if not ``exact``)."""
    if not exact:
        return np.empty((0, 5)), 0.0, np.empty((0, 2), np.int64), np.empty((0, 3))
    zabs = 0.0
    for v in z:
        if abs(v) > zabs:
            zabs = abs(v)
    blk = block_stats(z, ncols, BLOCK)
    runs = np.empty((z.shape[0] // ncols, 2), np.int64)
    return blk, zabs, runs, np.empty((blk.shape[0], 3))


@nb.njit(cache=True)
def _scan(xc, yr, z, ncols, a, b, d, exact, nodata, blk, zabs, runs, ubs):
    """The scan of triangle (a, b, d): :func:`_scan_exact` or :func:`_raster_best`.
    Returns (cell, error, hole); a hole triangle that holds a valid cell gets error inf
    (it must be split before anything else)."""
    if exact:
        bp, best, hole = _scan_exact(z, ncols, a, b, d, nodata, blk, zabs, runs, ubs)
    else:
        bp, best, hole = _raster_best(xc, yr, z, ncols, a, b, d, nodata)
    if hole and bp >= 0:
        best = np.inf
    return bp, best, hole


@nb.njit(cache=True)
def triangles_over_nodata(xc, yr, z, ncols, tri, exact):
    """(m,) bool: the triangles (rows of cell ids, CCW; cell centres ``(xc[col],
    yr[row])``) that hold a nodata cell centre (z NaN) in their closure."""
    out = np.zeros(tri.shape[0], np.bool_)
    blk, zabs, runs, ubs = _scan_scratch(z, ncols, exact)
    for i in range(tri.shape[0]):
        _, _, hole = _scan(
            xc, yr, z, ncols, tri[i, 0], tri[i, 1], tri[i, 2], exact, True, blk, zabs, runs, ubs
        )
        out[i] = hole
    return out


@nb.njit(cache=True)
def _prefetch_cells(z, ncols, a, b, d):
    """Prefetch the cache lines of the bounding box of triangle (a, b, d) (cell ids) if
    it is small (under BLOCK_MIN_AREA cells): the scans of a star then wait for memory
    once, not triangle after triangle, row after row."""
    ra = a // ncols
    rb = b // ncols
    rd = d // ncols
    ca = a - ra * ncols
    cb = b - rb * ncols
    cd = d - rd * ncols
    rlo = min(ra, rb, rd)
    rhi = max(ra, rb, rd)
    clo = min(ca, cb, cd)
    chi = max(ca, cb, cd)
    if (rhi - rlo + 1) * (chi - clo + 1) >= BLOCK_MIN_AREA:
        return
    for row in range(rlo, rhi + 1):
        base = row * ncols
        for col in range(clo, chi + 1, 8):
            _prefetch(z, base + col)  # type: ignore[call-arg]  # typingctx is numba's
        _prefetch(z, base + chi)  # type: ignore[call-arg]  # typingctx is numba's


@nb.njit(cache=True)
def _grow_slots(cand, hpos, he, hs, need):
    """The per-slot arrays of :func:`greedy_grid` with room for ``need`` slots (copies,
    doubled, if they have less; new entries -1)."""
    if need <= cand.shape[0]:
        return cand, hpos, he, hs
    cap = max(need, 2 * cand.shape[0])
    c2 = np.full(cap, -1, np.int32)
    p2 = np.full(cap, -1, np.int32)
    e2 = np.empty(cap, np.float64)
    s2 = np.empty(cap, np.int32)
    for i in range(cand.shape[0]):
        c2[i] = cand[i]
        p2[i] = hpos[i]
        e2[i] = he[i]
        s2[i] = hs[i]
    return c2, p2, e2, s2


@nb.njit(cache=True)
def greedy_grid(xc, yr, z, ncols, corners, max_err, max_tri, max_vert, V, H, dag, exact, nodata):
    """:func:`greedy_insert` for the cells of a full grid: cell ids ``row * ncols +
    col``, centres ``(xc[col], yr[row])`` (exact predicates run on them; north up, so
    row grows down), ``z`` (flat, local units) their values. Instead of buckets, each new
    triangle is scanned over the cells it covers (:func:`_scan`: :func:`_scan_exact` if
    ``exact``, the centres being an exact affine image of the cell indices, else
    :func:`_raster_best`). Same results as there. ``corners`` (the corners of the convex
    hull of the valid cells) go in first; ``corners[0]`` must be the lexicographically
    highest valid cell (p0, vertex 0 in slot 0).

    While it runs, the mesh ``V`` numbers its vertices in insertion order (``kept[i]``
    is vertex i's cell), so the predicates read the centres of the vertices only, from
    a small array; on return ``V`` holds cell ids, as :func:`greedy_insert`'s.

    ``nodata``: z is NaN at some cells. They are never candidates, and a triangle that
    holds one in its closure and also a valid cell that is not its vertex is split first
    (error inf) at its worst valid cell, so when the loop stops on ``max_err`` every
    triangle over a nodata centre holds no valid cell but its vertices: dropping those
    (:func:`triangles_over_nodata`) leaves every valid cell in a kept triangle, within
    the bound returned."""
    status, stop, kept, n_kept, n_slots, n_tri, worst = _greedy_grid(
        xc, yr, z, ncols, corners, max_err, max_tri, max_vert, V, H, dag, exact, nodata
    )
    for i in range(3 * n_slots):
        if V[i] >= 0:
            V[i] = kept[V[i]]
    return status, stop, kept, n_kept, n_slots, n_tri, worst


@nb.njit(cache=True)
def _greedy_grid(xc, yr, z, ncols, corners, max_err, max_tri, max_vert, V, H, dag, exact, nodata):
    """:func:`greedy_grid` with the mesh in vertex numbers (``kept``, ``vxy``)."""
    n = z.shape[0]
    blk, zabs, runs, ubs = _scan_scratch(z, ncols, exact)
    cap = 2 * max(4 * corners.shape[0], 1024) + 1
    cand = np.full(cap, -1, np.int32)
    hpos = np.full(cap, -1, np.int32)
    he = np.empty(cap, np.float64)
    hs = np.empty(cap, np.int32)
    kept = np.empty(min(n, max(4 * corners.shape[0], 1024)), np.int32)
    vxy = np.empty((kept.shape[0], 2), np.float64)
    counters = np.zeros(4, np.int64)
    stack = np.empty(64, np.int32)
    n_slots = 1
    n_kept = 1
    kept[0] = corners[0]
    vxy[0, 0] = xc[corners[0] % ncols]
    vxy[0, 1] = yr[corners[0] // ncols]
    t = 0
    limit = 4 * V.shape[0] + 64
    for i in range(1, corners.shape[0]):
        r = corners[i]
        kept[n_kept] = r
        vxy[n_kept, 0] = xc[r % ncols]
        vxy[n_kept, 1] = yr[r // ncols]
        t, kind, c = _walk(vxy, V, H, t, n_kept, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, n_slots, 0, 0.0
        if kind == ON_VERTEX:
            continue
        n_slots, stack, _, _ = _insert_one(vxy, V, H, t, kind, c, n_kept, n_slots, stack, dag)
        n_kept += 1
    n_tri = 0
    size = 0
    for s in range(n_slots):
        if not _real(V, s):
            continue
        n_tri += 1
        a = kept[V[3 * s]]
        b = kept[V[3 * s + 1]]
        d = kept[V[3 * s + 2]]
        bp, best, _ = _scan(xc, yr, z, ncols, a, b, d, exact, nodata, blk, zabs, runs, ubs)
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
        if n_kept == kept.shape[0]:
            kept = _grow_int32(kept, n_kept + 1)
            v2 = np.empty((kept.shape[0], 2), np.float64)
            v2[:n_kept] = vxy[:n_kept]
            vxy = v2
        kept[n_kept] = r
        vxy[n_kept, 0] = xc[r % ncols]
        vxy[n_kept, 1] = yr[r // ncols]
        kind, c = _classify(vxy, V, s, n_kept)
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
        n_tri += delta
        n_slots, stack, _, c0 = _insert_one(vxy, V, H, s, kind, c, n_kept, n_slots, stack, dag)
        n_kept += 1
        cand, hpos, he, hs = _grow_slots(cand, hpos, he, hs, n_slots)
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
            if _real(V, q):
                _prefetch_cells(z, ncols, kept[V[3 * q]], kept[V[3 * q + 1]], kept[V[3 * q + 2]])
        for j in range(k):
            q = _tri(star_c[j])
            cand[q] = -1
            bp = -1
            if _real(V, q):
                a = kept[V[3 * q]]
                b = kept[V[3 * q + 1]]
                d = kept[V[3 * q + 2]]
                bp, best, _ = _scan(xc, yr, z, ncols, a, b, d, exact, nodata, blk, zabs, runs, ubs)
            if bp >= 0:
                cand[q] = bp
                size = _heap_set(he, hs, hpos, size, q, best)
            else:
                size = _heap_remove(he, hs, hpos, size, q)
    return 0, stop, kept, n_kept, n_slots, n_tri, worst
