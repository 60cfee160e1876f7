"""Progressive TIN densification (Axelsson 2000) on the incremental Delaunay kernel, in
one compiled call.

The mesh starts as the outer triangle p0 p-1 p-2 of :mod:`._build`; the ``fixed`` rows
go in first (a walk each), then every candidate sits in the bucket of the real triangle
that holds it (a linked list, as in :mod:`._greedy`: ``head[slot]``, ``nxt[point]``, and
``where[point]`` its slot). Each round tests the candidates of the triangles that changed
in the round before (all of them in the first): a candidate passes when its distance to
the triangle's plane is at most ``max_d`` and the angle between that plane and each line
to one of the triangle's vertices at most ``asin(sin_angle)``; each triangle picks the
passing candidate nearest its plane. The round's picks are then inserted one by one with
the split and legalize steps of a build (exact predicates); each insertion empties the
buckets of the new vertex's star and puts their points back in the star's triangles (the
angular test of :mod:`._greedy`), and marks those slots to be tested next round. A
triangle no insertion touched keeps its candidates, which failed against it already.

The last step walks to every query row (from the previous one) and gives its vertical
height above the facet that holds it and that facet's gradient.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from tin.delaunay._greedy import _insert_one, _real
from tin.delaunay._locate import ON_EDGE, ON_VERTEX, OUTSIDE, _walk
from tin.delaunay._mesh import _prev, _tri

ERR_LOCATE = -1  # a row was found in no triangle (never expected)


@nb.njit(cache=True, inline="always")
def _normal(xy, z, a, b, d):
    """Unit normal (nx, ny, nz) of the CCW triangle (a, b, d); nz <= 0 when degenerate."""
    ux = xy[b, 0] - xy[a, 0]
    uy = xy[b, 1] - xy[a, 1]
    uz = z[b] - z[a]
    wx = xy[d, 0] - xy[a, 0]
    wy = xy[d, 1] - xy[a, 1]
    wz = z[d] - z[a]
    nx_ = uy * wz - uz * wy
    ny_ = uz * wx - ux * wz
    nz_ = ux * wy - uy * wx
    norm = math.sqrt(nx_ * nx_ + ny_ * ny_ + nz_ * nz_)
    if norm == 0.0 or nz_ <= 0.0:
        return 0.0, 0.0, 0.0
    return nx_ / norm, ny_ / norm, nz_ / norm


@nb.njit(cache=True)
def _best_of(xy, z, V, head, nxt, out, s, max_d, sin_angle):
    """The candidate of slot s's bucket that passes the test nearest the plane, or -1
    (those marked ``out`` are no longer candidates)."""
    a = V[3 * s]
    b = V[3 * s + 1]
    d = V[3 * s + 2]
    nx_, ny_, nz_ = _normal(xy, z, a, b, d)
    if nz_ == 0.0:
        return -1
    ax = xy[a, 0]
    ay = xy[a, 1]
    az = z[a]
    best = -1
    best_d = np.inf
    p = head[s]
    while p >= 0:
        px = xy[p, 0]
        py = xy[p, 1]
        pz = z[p]
        if out[p]:
            p = nxt[p]
            continue
        dist = abs((px - ax) * nx_ + (py - ay) * ny_ + (pz - az) * nz_)
        if dist <= max_d and dist < best_d:
            ok = True
            for k in range(3):
                v = V[3 * s + k]
                ex = px - xy[v, 0]
                ey = py - xy[v, 1]
                ez = pz - z[v]
                r = math.sqrt(ex * ex + ey * ey + ez * ez)
                if r == 0.0 or dist > sin_angle * r:
                    ok = False
                    break
            if ok:
                best = p
                best_d = dist
        p = nxt[p]
    return best


@nb.njit(cache=True)
def densify(xy, z, fixed, cand, max_d, sin_angle, max_rounds, queries, V, H, dag):
    """Progressive densification of the mesh ``V``, ``H`` (outer triangle p0 p-1 p-2 in
    slot 0, p0 = ``fixed[0]``; room for 2 (len(fixed) + len(cand)) + 1 slots).

    ``xy`` (n, 2) and ``z`` (n,) hold every row (exact predicates run on xy); ``fixed``
    rows go in unconditionally (they must enclose every other row in their hull), then
    ``cand`` rows by rounds of the test (see the module), at most ``max_rounds``.
    ``queries`` are rows to measure against the final mesh.

    Returns (status, bad, kept, n_kept, rounds, n_rounds, n_slots, dz, grad): ``kept[:n_kept]``
    the vertices in insertion order (fixed ones first), ``rounds[:n_rounds]`` the number
    inserted per round; ``dz``, ``grad`` per query (NaN, 0 where no facet holds it).
    ``status`` 0, or ERR_LOCATE with ``bad`` the row that could not be placed. A
    candidate equal in XY to a vertex is dropped (``is_vertex``, no longer a candidate).
    """
    n = xy.shape[0]
    n_cap = V.shape[0] // 3
    head = np.full(n_cap, -1, np.int32)
    where = np.full(n, -1, np.int32)
    nxt = np.full(n, -1, np.int32)
    is_vertex = np.zeros(n, np.bool_)
    kept = np.empty(fixed.shape[0] + cand.shape[0], np.int32)
    rounds = np.zeros(max(max_rounds, 1), np.int64)
    dz = np.full(queries.shape[0], np.nan)
    grad = np.zeros(queries.shape[0])
    counters = np.zeros(4, np.int64)
    stack = np.empty(64, np.int32)
    n_slots = 1
    p0 = fixed[0]
    kept[0] = p0
    n_kept = 1
    is_vertex[p0] = True
    t = 0
    limit = 4 * V.shape[0] + 64
    # 1. the fixed rows
    for i in range(1, fixed.shape[0]):
        r = fixed[i]
        if is_vertex[r]:
            continue
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, rounds, 0, n_slots, dz, grad
        if kind == ON_VERTEX:
            continue
        n_slots, stack, _, _ = _insert_one(xy, V, H, t, kind, c, r, n_slots, stack, dag)
        is_vertex[r] = True
        kept[n_kept] = r
        n_kept += 1
    # 2. the candidates into the buckets of their triangles (a walk from the last one)
    for i in range(cand.shape[0]):
        r = cand[i]
        if is_vertex[r]:
            continue
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, rounds, 0, n_slots, dz, grad
        if kind == ON_VERTEX:  # at a vertex in XY: never a candidate
            continue
        s = t
        if not _real(V, s):  # on a hull edge, seen from the outside: the real twin
            if kind != ON_EDGE:
                return ERR_LOCATE, r, kept, n_kept, rounds, 0, n_slots, dz, grad
            s = _tri(H[c])
        nxt[r] = head[s]
        head[s] = r
        where[r] = s
    # 3. the rounds
    dirty = np.empty(n_cap, np.int32)  # slots to test next round (flag: is_dirty)
    is_dirty = np.zeros(n_cap, np.bool_)
    n_dirty = 0
    for s in range(n_slots):
        if head[s] >= 0:
            dirty[n_dirty] = s
            n_dirty += 1
            is_dirty[s] = True
    picks = np.empty(n_cap, np.int32)
    moved = np.empty(n, np.int32)  # the points taken out of rewritten slots this round
    n_rounds = 0
    while n_rounds < max_rounds:
        n_picks = 0
        for i in range(n_dirty):
            s = dirty[i]
            is_dirty[s] = False
            if head[s] < 0 or not _real(V, s):
                continue
            p = _best_of(xy, z, V, head, nxt, is_vertex, s, max_d, sin_angle)
            if p >= 0:
                picks[n_picks] = p
                n_picks += 1
        n_dirty = 0
        if n_picks == 0:
            break
        n_moved = 0
        n_new = 0
        for i in range(n_picks):
            r = picks[i]
            # where[r] is r's slot, or (r was moved out of it by an insertion of this
            # round) a slot of that insertion's star, next to r: a short walk
            t, kind, c = _walk(xy, V, H, where[r], r, limit, counters)
            if kind == OUTSIDE:
                return ERR_LOCATE, r, kept, n_kept, rounds, n_rounds, n_slots, dz, grad
            is_vertex[r] = True  # a vertex now, or no longer a candidate
            if kind == ON_VERTEX:
                # equal in XY to a pick of this round from the triangle across an edge
                # both lie on: dropped, and its slot's other candidates tested again
                q = where[r]
                if not is_dirty[q]:
                    is_dirty[q] = True
                    dirty[n_dirty] = q
                    n_dirty += 1
                continue
            kept[n_kept] = r
            n_kept += 1
            n_new += 1
            n_slots, stack, _, c0 = _insert_one(xy, V, H, t, kind, c, r, n_slots, stack, dag)
            # the star of r: its slots are all the insertion rewrote; their points are
            # put back once the round is over (each at most once a round)
            c = c0
            while True:
                q = _tri(c)
                p = head[q]
                while p >= 0:
                    if not is_vertex[p]:
                        moved[n_moved] = p
                        n_moved += 1
                        where[p] = q
                    p = nxt[p]
                head[q] = -1
                c = H[_prev(c)]
                if c == c0:
                    break
        if n_new > 0:  # a round of only dropped picks is not counted
            rounds[n_rounds] = n_new
            n_rounds += 1
        # the moved points into the buckets of their new triangles, to be tested next
        # round (a triangle no insertion touched keeps its candidates: they failed)
        for i in range(n_moved):
            p = moved[i]
            if is_vertex[p]:
                continue
            t, kind, c = _walk(xy, V, H, where[p], p, limit, counters)
            if kind == OUTSIDE:
                return ERR_LOCATE, p, kept, n_kept, rounds, n_rounds, n_slots, dz, grad
            if kind == ON_VERTEX:  # at a new vertex in XY: no longer a candidate
                continue
            s = t
            if not _real(V, s):
                if kind != ON_EDGE:
                    return ERR_LOCATE, p, kept, n_kept, rounds, n_rounds, n_slots, dz, grad
                s = _tri(H[c])
            nxt[p] = head[s]
            head[s] = p
            where[p] = s
            if not is_dirty[s]:
                is_dirty[s] = True
                dirty[n_dirty] = s
                n_dirty += 1
    # 4. the queries against the final mesh
    for i in range(queries.shape[0]):
        r = queries[i]
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if kind == OUTSIDE:
            return ERR_LOCATE, r, kept, n_kept, rounds, n_rounds, n_slots, dz, grad
        s = t
        if not _real(V, s):  # on a hull edge, seen from the outside: the real twin
            if kind != ON_EDGE or H[c] < 0:
                continue
            s = _tri(H[c])
        a = V[3 * s]
        nx_, ny_, nz_ = _normal(xy, z, a, V[3 * s + 1], V[3 * s + 2])
        if nz_ == 0.0:
            continue
        dz[i] = z[r] - (z[a] - ((xy[r, 0] - xy[a, 0]) * nx_ + (xy[r, 1] - xy[a, 1]) * ny_) / nz_)
        grad[i] = math.sqrt(nx_ * nx_ + ny_ * ny_) / nz_
    return 0, 0, kept, n_kept, rounds, n_rounds, n_slots, dz, grad
