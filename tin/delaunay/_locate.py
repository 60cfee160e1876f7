"""Point location: which triangle holds the next point, and where in it.

Seed step: *find the triangle containing the new point* - by descending the history DAG
D (:func:`_descend`, the seed's way, ``locate="dag"``) or by a visibility walk from the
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
    PREFETCH_LINES,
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
from tin.delaunay._symbolic import _orient_symbolic, orient_sym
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
    o0 = orient_sym(xy, V[base], V[base + 1], r)
    o1 = orient_sym(xy, V[base + 1], V[base + 2], r)
    o2 = orient_sym(xy, V[base + 2], V[base], r)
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


@nb.njit(cache=True)
def _descend(xy, nodes, node_slot, r):
    """Descend the history DAG from the root to the leaf containing r; return its slot.

    One level costs one or two orientation tests: against the separator of a node split
    in two, or against the lines from the split point to the corners of a node split in
    three (see :mod:`._dag`). The children's records (and the lines after them) are
    prefetched before the tests: the descent is bound by memory latency (about 50
    levels at n = 10^6, each a cache miss), and this overlaps the next level's miss
    with this level's coordinate reads (15-26 % less CPU time for the descents of
    10^6 points, measured on the finished DAG).
    """
    node = 0
    while True:
        k = NODE_SIZE * node
        c0 = nodes[k + CHILD0]
        if c0 < 0:
            return node_slot[node]
        c1 = nodes[k + CHILD1]
        c2 = nodes[k + CHILD2]
        prefetch(nodes, NODE_SIZE * c1)
        for j in range(PREFETCH_LINES + 1):  # c0's line and the next ones (16 ints each)
            prefetch(nodes, NODE_SIZE * c0 + 16 * j)
        if c2 < 0:
            if orient_sym(xy, nodes[k + SEP_FROM], nodes[k + SEP_TO], r) >= 0:
                node = c0
            else:
                node = c1
        else:
            prefetch(nodes, NODE_SIZE * c2)
            centre = nodes[k + SPLIT_POINT]
            if orient_sym(xy, centre, nodes[k + TRI_B], r) <= 0:
                # right of centre -> b: sector (a, b) or (c, a)
                node = c0 if orient_sym(xy, centre, nodes[k + TRI_A], r) >= 0 else c2
            elif orient_sym(xy, centre, nodes[k + TRI_C], r) <= 0:
                node = c1
            else:
                node = c2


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
