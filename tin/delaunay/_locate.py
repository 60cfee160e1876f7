"""Point location: which triangle holds the next point, and where in it.

Seed step: *find the triangle containing the new point* - by descending the history DAG
D (:func:`_descend_ahead`, the seed's way, ``locate="dag"``) or by a visibility walk from the
last triangle touched (:func:`_walk`, ``locate="walk"``, fast in BRIO order). Either is
checked, and in the never-expected case that it fails, replaced by an exhaustive scan
(:func:`_locate_by_scan`); :func:`_classify` then tells the seed's two cases apart - inside the
triangle or on one of its edges - and a third one, a duplicate of a vertex.

:func:`locate_many` answers ``Triangulation.locate`` queries on the finished mesh.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._counters import C_FALLBACKS, C_STEPS
from tin.delaunay._dag import (
    CHILD0,
    CHILD1,
    CHILD2,
    NODE_SIZE,
    SEP_FROM,
    SEP_TO,
    SPLIT_POINT,
    TRI_A,
    TRI_B,
    TRI_C,
    prefetch,
)
from tin.delaunay._grid import _cell_xy, small_grid
from tin.delaunay._mesh import _next, _tri
from tin.delaunay._symbolic import _orient_symbolic, orient_sym, orient_sym_call
from tin.predicates import orient2d

# Where a point is with respect to a triangle (the ``kind`` of :func:`_classify`).
OUTSIDE = -1
INSIDE = 0  # strictly inside: split the triangle in three
ON_EDGE = 1  # on the edge of the corner returned: split both triangles beside it
ON_VERTEX = 2  # equal to the vertex at the corner returned: a duplicate


@nb.njit(cache=True)
def _classify(xy, V, t, r):
    """Where is point r with respect to triangle t?

    Returns (kind, corner): INSIDE; ON_EDGE of the edge named by corner; ON_VERTEX, equal
    to ``V[corner]``; or OUTSIDE.
    """
    base = 3 * t
    o0 = orient_sym_call(xy, V[base], V[base + 1], r)
    o1 = orient_sym_call(xy, V[base + 1], V[base + 2], r)
    o2 = orient_sym_call(xy, V[base + 2], V[base], r)
    if o0 < 0 or o1 < 0 or o2 < 0:
        return OUTSIDE, base
    z0 = o0 == 0
    z1 = o1 == 0
    z2 = o2 == 0
    nz = z0 + z1 + z2
    if nz == 0:
        return INSIDE, base
    if nz == 1:
        if z0:
            return ON_EDGE, base
        if z1:
            return ON_EDGE, base + 1
        return ON_EDGE, base + 2
    # two edges vanish: r is their shared vertex
    if z0 and z1:
        return ON_VERTEX, base + 1
    if z1 and z2:
        return ON_VERTEX, base + 2
    return ON_VERTEX, base


@nb.njit(cache=True)
def _walk(xy, V, H, t, r, limit, counters):
    """Visibility walk from slot t to the triangle containing point r.

    Crosses any edge that has r strictly on its far side, testing the edges in turn
    from the one after the entry edge. On a Delaunay triangulation this walk cannot
    cycle (Edelsbrunner); ``limit`` steps bound it anyway.

    Returns (slot, kind, corner) as :func:`_classify`; (-1, OUTSIDE, 0) past ``limit``.
    """
    came = -1
    steps = 0
    rx = xy[r, 0]
    ry = xy[r, 1]
    while steps < limit:
        steps += 1
        base = 3 * t
        # test the edges after the entry edge (whose far side is where we came from)
        k0 = 0 if came < 0 else came - base + 1
        n_edges = 3 if came < 0 else 2
        moved = False
        nz = 0
        zc = -1
        for i in range(n_edges):
            k = k0 + i
            if k >= 3:
                k -= 3
            c = base + k
            a = V[c]
            b = V[_next(c)]
            if a >= 0 and b >= 0:
                d = orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], rx, ry)
                o = 1 if d > 0.0 else (-1 if d < 0.0 else 0)
            else:
                o = _orient_symbolic(xy, a, b, r)
            if o < 0:
                h = H[c]
                if h < 0:
                    # cannot happen for points inside the outer triangle; let the caller
                    # fall back to an exhaustive search rather than guess
                    counters[C_STEPS] += steps
                    return -1, OUTSIDE, 0
                came = h
                t = _tri(h)
                moved = True
                break
            if o == 0:
                zc = c
                nz += 1
        if not moved:
            counters[C_STEPS] += steps
            if nz == 0:
                return t, INSIDE, base
            if nz == 1:
                return t, ON_EDGE, zc
            kind, c = _classify(xy, V, t, r)  # r equals a vertex (rare)
            return t, kind, c
    counters[C_STEPS] += steps
    return -1, OUTSIDE, 0


@nb.njit(cache=True, inline="always")
def _child(xy, nodes, k, r):
    """The child of the inner node whose record starts at ``nodes[k]`` that holds point r.

    One or two orientation tests: against the separator of a node split in two, or
    against the lines from the split point to the corners of a node split in three
    (see :mod:`._dag`).
    """
    c0 = nodes[k + CHILD0]
    c2 = nodes[k + CHILD2]
    if c2 < 0:
        if orient_sym(xy, nodes[k + SEP_FROM], nodes[k + SEP_TO], r) >= 0:
            return c0
        return nodes[k + CHILD1]
    centre = nodes[k + SPLIT_POINT]
    if orient_sym(xy, centre, nodes[k + TRI_B], r) <= 0:
        # right of centre -> b: sector (a, b) or (c, a)
        return c0 if orient_sym(xy, centre, nodes[k + TRI_A], r) >= 0 else c2
    if orient_sym(xy, centre, nodes[k + TRI_C], r) <= 0:
        return nodes[k + CHILD1]
    return c2


@nb.njit(cache=True)
def _descend_ahead(xy, nodes, node_slot, order, i, cur):
    """Descend the history DAG to the leaf holding point ``order[i]``; return its slot.

    The descents of the next points, ``order[i + 1 : i + L]`` (L = ``len(cur)``), run
    alongside: ``cur[j % L]`` is the node the descent of ``order[j]`` has reached (0,
    the root, for one not begun). Each round moves every descent not at a leaf one
    level down (:func:`_child`), until point i's is at a leaf. A descent that stopped
    at a leaf goes on from there once an insertion has split it: inner nodes never
    change, so its path, and the leaf it ends in, are those of a descent from the root
    made just before its point is inserted (the seed's descent, unchanged).

    Why: one descent is a chain of about 50 dependent loads at n = 10^6 (a node's
    record, then the points it tests), most of them cache misses; L independent chains
    let the CPU wait for L misses at once. A round first asks for the points each
    node tests (:func:`prefetch`), then makes the tests and asks for the record of
    each child reached, which the next round reads.
    """
    L = cur.shape[0]
    hi = min(i + L, order.shape[0])
    h = i % L
    while True:
        head = cur[h]
        if nodes[NODE_SIZE * head + CHILD0] < 0:
            return node_slot[head]
        q = h
        for _ in range(i, hi):  # the points each descent tests next
            k = NODE_SIZE * cur[q]
            if nodes[k + CHILD0] >= 0:
                prefetch(xy, nodes[k + SEP_FROM])
                if nodes[k + CHILD2] < 0:
                    prefetch(xy, nodes[k + SEP_TO])
                else:
                    prefetch(xy, nodes[k + TRI_A])
                    prefetch(xy, nodes[k + TRI_B])
                    prefetch(xy, nodes[k + TRI_C])
            q = q + 1 if q + 1 < L else 0
        q = h
        for j in range(i, hi):  # one level down, and the child's record asked for
            k = NODE_SIZE * cur[q]
            if nodes[k + CHILD0] >= 0:
                c = _child(xy, nodes, k, order[j])
                cur[q] = c
                prefetch(nodes, NODE_SIZE * c)
                prefetch(nodes, NODE_SIZE * c + NODE_SIZE - 1)  # a record may span 2 lines
            q = q + 1 if q + 1 < L else 0


@nb.njit(cache=True)
def _locate_by_scan(xy, V, n_slots, r, counters):
    """The exhaustive fallback after a walk or a DAG descent failed (never expected: the
    DAG's regions are exact, the walk cannot cycle): search rather than guess.

    Returns (slot, kind, corner) as :func:`_classify` for the first slot whose closed
    triangle holds r; slot -1 if none does. (Built on :func:`_classify`, which the walk
    compiles anyway: the fallback adds little to a cold compile.)
    """
    counters[C_FALLBACKS] += 1
    for t in range(n_slots):
        kind, c = _classify(xy, V, t, r)
        if kind != OUTSIDE:
            return t, kind, c
    return -1, OUTSIDE, 0


@nb.njit(cache=True)
def _locate_many(xy, tri, nbr, qx, qy, grid, frame):
    """Triangle of the finished mesh (``tri``, ``nbr``) holding each query point, or -1.

    A walk with a randomized choice of the edge to leave by. It starts from the last
    answer while the queries stay in one cell of ``grid`` (:mod:`._grid`) or go to a
    neighbouring one, and from the slot the grid holds for the query's cell when they
    jump further (an empty ``grid``: always from the last answer). Past its step bound
    the walk is replaced by an exhaustive search: it cannot loop forever.
    """
    m = tri.shape[0]
    out = np.full(qx.shape[0], -1, np.int64)
    t = 0
    rng = 2463534242
    limit = 4 * m + 64
    use_grid = grid.shape[0] > 0
    last_ix = -2
    last_iy = -2
    for i in range(qx.shape[0]):
        px = qx[i]
        py = qy[i]
        if not (np.isfinite(px) and np.isfinite(py)):
            continue
        if use_grid:
            ix, iy = _cell_xy(frame, px, py)
            if abs(ix - last_ix) > 1 or abs(iy - last_iy) > 1:
                g = grid[iy * int(frame[4]) + ix]
                if 0 <= g < m:  # a stale entry of insert()'s grid may be a symbolic slot
                    t = g
            last_ix = ix
            last_iy = iy
        came = -1
        steps = 0
        found = -1
        outside = False
        while steps <= limit:
            steps += 1
            rng ^= (rng << 13) & 0xFFFFFFFF
            rng ^= rng >> 17
            rng ^= (rng << 5) & 0xFFFFFFFF
            k0 = rng % 3
            moved = False
            for j in range(3):
                k = (k0 + j) % 3
                nb_ = nbr[t, k]
                if nb_ == came and nb_ >= 0:
                    continue
                a = tri[t, (k + 1) % 3]
                b = tri[t, (k + 2) % 3]
                if orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], px, py) < 0.0:
                    if nb_ < 0:
                        outside = True
                    else:
                        came = t
                        t = nb_
                        moved = True
                    break
            if outside or not moved:
                break
        if outside:
            continue
        if steps > limit:
            # exhaustive fallback (never expected on a Delaunay mesh)
            for s in range(m):
                a = tri[s, 0]
                b = tri[s, 1]
                c = tri[s, 2]
                if (
                    orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], px, py) >= 0.0
                    and orient2d(xy[b, 0], xy[b, 1], xy[c, 0], xy[c, 1], px, py) >= 0.0
                    and orient2d(xy[c, 0], xy[c, 1], xy[a, 0], xy[a, 1], px, py) >= 0.0
                ):
                    found = s
                    break
            out[i] = found
            continue
        out[i] = t
    return out


def locate_many(
    points: np.ndarray,
    triangles: np.ndarray,
    neighbors: np.ndarray,
    qx: np.ndarray,
    qy: np.ndarray,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Triangle holding each query point (qx[i], qy[i]), -1 outside the hull or if not
    finite; int64, one per query.

    ``start`` is a (grid, frame) of walk starts (:mod:`._grid`) over the slots of
    ``triangles``; without it, a grid sized to the call is made (:func:`small_grid`).
    """
    m = triangles.shape[0]
    if m == 0:
        return np.full(qx.shape[0], -1, np.int64)
    if start is None:
        corners = np.ascontiguousarray(triangles).reshape(-1)
        start = small_grid(points, corners, m, max(1, qx.shape[0]))
    grid, frame = start
    result: np.ndarray = _locate_many(points, triangles, neighbors, qx, qy, grid, frame)
    return result
