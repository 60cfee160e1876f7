"""Constrained Delaunay triangulation: forcing segments into a finished mesh.

Not a step of the seed: issue 18's constraints, inserted after the points into the mesh
of :mod:`._build` (p-1/p-2 triangles included): during a fresh build on its internal
numbering, where points close in the plane are close in memory
(:func:`constrain_fresh`), or into a finished mesh in input rows (:func:`add_constraints`,
when ``insert()`` rebuilds).

Constraints live in one int32 array ``S`` over corners, beside ``V`` and ``H``:
``S[c] >= 0`` marks half-edge c as constrained, and names the input segment it lies on
(both half-edges of an edge carry it). Every step that rewrites corners moves ``S``
along: :func:`_csplit_triangle`, :func:`_csplit_edge`, :func:`_cflip` here,
:func:`tin.delaunay._finish._swap_slots` for the partition.

A segment a-b goes in as a *piece* (a, b, segment id, bent) on a work stack
(:func:`_constrain_all`, segments in a Hilbert order of their first endpoints):

1. from a corner at a, turn around a to the triangle whose wedge holds b
   (:func:`_insert_piece`); an edge a-p along the ray a->b is marked and the piece goes
   on from p (a vertex p exactly on the segment splits it there);
2. walk along a->b collecting the crossed edges, the vertices left (L) and right (R) of
   the segment and the outer twins of the cavity's boundary edges; a vertex s exactly on
   a->b ends the piece at s (s->b is pushed);
3. re-triangulate the two pseudo-polygons (a, L, b) and (b, R, a) in place of the
   crossed triangles, each by the constrained Delaunay recursion of Anglada (1997) /
   Shewchuk & Brown (2015): the chain vertex whose circle through the base edge holds
   no other chain vertex forms the triangle, then recurse on both sides
   (:func:`_fill_polygon`). Every unconstrained edge stays locally Delaunay. A polygon
   that wraps around a vertex (the segment crosses its whole star) has the edge to it
   on its boundary twice; both sides are made and Lawson's flips finish the polygon;
4. a crossed edge that is itself constrained is a crossing: the intersection point of
   the two input segments (from their input endpoints in a canonical order, whatever
   pieces they are now in, so the same pair always gives the same point) is computed
   from exact orientation values and rounded to a double - within about an ulp of the
   exact point, not always the nearest double (:func:`_crossing_point`) - and inserted
   as a new point (or an existing vertex there is used); the four halves are pushed as
   *bent* pieces (their ends are off the segment's line by the rounding), which are cut
   at every vertex exactly on their input segment, so that such vertices are on its
   chain whatever the order of insertion. After crossings one Lawson pass over the mesh
   (:func:`_legalize_all`) restores local Delaunay: releasing the crossed edge p-q for
   p-X-q changes visibility slightly along it.

Points inserted into a constrained mesh (crossing points, ``insert()``) use
:func:`_cinsert_point`: a stochastic walk (a visibility walk may cycle in a non-Delaunay
triangulation), split, and Lawson's flips that never flip a constrained edge.

Ties: cocircular quadruples are broken by :func:`_inside_sos`, the same simulation of
simplicity as :func:`tin.delaunay._symbolic._cocircular_tie_is_illegal` (the
lexicographically highest point is lifted by the largest infinitesimal), so the CDT is
unique and does not depend on the order of the points or the segments.
"""

# mypy: allow-untyped-defs
# (the numba kernels: numba ignores annotations; the Python functions at the end are typed)
from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._build import (
    MeshState,
    _extension_order,
    _grow_rows,
    _location_failed,
    _reserve,
    refresh_grid,
)
from tin.delaunay._counters import C_CREATED, C_FLIPS
from tin.delaunay._finish import _fill_neighbors, _partition_real_first, _resolve_new_duplicates
from tin.delaunay._grid import NO_FRAME, NO_GRID, _cell_xy
from tin.delaunay._insert import ERR_WALK, _flip, _rename_vertex, _split_edge, _split_triangle
from tin.delaunay._locate import INSIDE, ON_VERTEX, OUTSIDE, _classify, _locate_by_scan
from tin.delaunay._mesh import _grow_int32, _link, _next, _prev, _tri
from tin.delaunay._symbolic import _is_illegal, _lex_less, orient_sym
from tin.ordering import query_order
from tin.predicates import incircle, orient2d, orient2d_exact

# statuses of the kernels
OK = 0
ERR_LOCATE = 1  # a walk failed to find a point (never expected)
ERR_WEDGE = 2  # no triangle around a vertex holds the segment's direction (never expected)
ERR_ABOVE = 3  # a crossing point rounded above p0: outside the outer triangle
ERR_LOOP = 4  # too many pieces: the crossings do not settle (never expected)

# results of _insert_piece
_DONE = 0  # the piece a-b is constrained
_GO_ON = 1  # a-s is constrained, s->b remains (s returned)
_CROSS = 2  # the walk met a constrained edge (its corner returned); nothing changed
_ROOM = 3  # the scratch arrays are too small; nothing changed
_NO_WEDGE = 4
_CUT = 5  # a vertex exactly on the input segment (not on the piece): cut there, re-walk

# constraint statistics (cstats)
S_DROPPED = 0  # input segments dropped: zero length (duplicate points) or repeated
S_SPLITS = 1  # times an input segment was cut at a vertex on it or at a crossing
S_CROSSINGS = 2  # crossing points (new rows, or an existing vertex met)
N_CSTATS = 3

# rows of the scratch array of _insert_piece
_EXT_V, _EXT_H, _EXT_O, _EXT_I, _EXT_N = 0, 1, 2, 3, 4  # one pseudo-polygon (see below)
_LV, _LH, _LO, _LI = 5, 6, 7, 8  # vertices left of the segment; boundary edges (below)
_RV, _RH, _RO, _RI = 9, 10, 11, 12  # and right of it
_SLOTS = 13  # the crossed triangles' slots
_TU, _TV, _TC = 14, 15, 16  # the task stack of _fill_polygon
_DI, _DH, _DN = 17, 18, 19  # deferred boundary edges (a polygon wrapping around a vertex)
_N_ROWS = 20
SMALL_CAVITY = 8  # crossed triangles up to which _in_cavity searches the list (no marks)
# a boundary edge of the cavity: its old inner half-edge (I), that half-edge's outer twin
# (H) and constraint (S), and the new inner half-edge made for it (N)


# ---------------------------------------------------------------- mesh steps with S
@nb.njit(cache=True)
def _csplit_triangle(V, H, S, t, r, n_slots, stack):
    """:func:`tin.delaunay._insert._split_triangle`, moving the constraints along."""
    e0 = 3 * t
    o1 = S[e0 + 1]
    o2 = S[e0 + 2]
    _split_triangle(V, H, t, r, n_slots, stack)
    f0 = 3 * n_slots  # (b, c, r): f0 is the old edge b -> c
    g0 = f0 + 3  # (c, a, r): g0 is the old edge c -> a
    S[e0 + 1] = -1
    S[e0 + 2] = -1
    S[f0] = o1
    S[f0 + 1] = -1
    S[f0 + 2] = -1
    S[g0] = o2
    S[g0 + 1] = -1
    S[g0 + 2] = -1


@nb.njit(cache=True)
def _csplit_edge(V, H, S, e, r, n_slots, stack):
    """:func:`tin.delaunay._insert._split_edge`; a constrained edge splits into two
    constrained halves."""
    b = H[e]
    ep = _prev(e)
    bp = _prev(b)
    oe = S[e]
    ob = S[b]
    oep = S[ep]
    obp = S[bp]
    _split_edge(V, H, e, r, n_slots, stack)
    t3 = 3 * n_slots  # (u, r, w)
    t4 = t3 + 3  # (v, r, z)
    S[ep] = -1
    S[t3] = oe
    S[t3 + 1] = -1
    S[t3 + 2] = oep
    S[bp] = -1
    S[t4] = ob
    S[t4 + 1] = -1
    S[t4 + 2] = obp


@nb.njit(cache=True)
def _cflip(V, H, S, a):
    """:func:`tin.delaunay._insert._flip` of an unconstrained edge, moving the
    constraints of the two edges that change corners."""
    b = H[a]
    ar = _prev(a)
    bp = _prev(b)
    oar = S[ar]
    obp = S[bp]
    _flip(V, H, a)
    S[a] = obp
    S[b] = oar
    S[ar] = -1
    S[bp] = -1


@nb.njit(cache=True)
def _clegalize(xy, V, H, S, r, stack, sp, counters):
    """Lawson's flips around the new point r that never flip a constrained edge;
    returns the stack (grown if it had to be)."""
    rx = xy[r, 0]
    ry = xy[r, 1]
    flips = 0
    while sp > 0:
        sp -= 1
        a = stack[sp]
        b = H[a]
        if b < 0 or S[a] >= 0:
            continue
        if not _is_illegal(xy, V[a], V[_next(a)], r, V[_prev(b)], rx, ry):
            continue
        if sp + 2 > stack.shape[0]:
            stack = _grow_int32(stack, sp + 2)
        _cflip(V, H, S, a)
        flips += 1
        stack[sp] = a
        stack[sp + 1] = _next(b)
        sp += 2
    counters[C_FLIPS] += flips
    counters[C_CREATED] += 2 * flips
    return stack


@nb.njit(cache=True)
def _cwalk(xy, V, H, t, r, limit):
    """Stochastic walk from slot t to point r (terminates on any triangulation, with
    probability 1). Returns (slot, kind, corner) as :func:`._locate._classify`, or
    (-1, OUTSIDE, 0) past ``limit`` steps."""
    came = -1
    rng = np.uint32(2463534242)
    for _ in range(limit):
        rng ^= rng << np.uint32(13)
        rng ^= rng >> np.uint32(17)
        rng ^= rng << np.uint32(5)
        k0 = int(rng % np.uint32(3))
        base = 3 * t
        moved = False
        for j in range(3):
            k = k0 + j
            if k >= 3:
                k -= 3
            c = base + k
            if c == came:
                continue
            if orient_sym(xy, V[c], V[_next(c)], r) < 0:
                h = H[c]
                if h < 0:
                    return -1, OUTSIDE, 0
                came = h
                t = _tri(h)
                moved = True
                break
        if not moved:
            kind, c = _classify(xy, V, t, r)
            return t, kind, c
    return -1, OUTSIDE, 0


@nb.njit(cache=True)
def _cinsert_point(xy, V, H, S, n_slots, r, t, stack, counters):
    """Insert point r into the constrained mesh, walking from slot t.

    Returns (vertex, n_slots, slot, corner, stack): ``vertex`` is r, or the vertex r
    coincides with (r is then not inserted; ``corner`` is one of its corners), or -1 if
    the walk failed. ``V``, ``H``, ``S`` need room for two more slots.
    """
    t, kind, c = _cwalk(xy, V, H, t, r, 4 * n_slots + 64)
    if t < 0:  # past the step bound (never expected): search rather than guess
        t, kind, c = _locate_by_scan(xy, V, n_slots, r, counters)
    if t < 0:
        return -1, n_slots, 0, 0, stack
    if kind == ON_VERTEX:
        return V[c], n_slots, t, c, stack
    if kind == INSIDE:
        _csplit_triangle(V, H, S, t, r, n_slots, stack)
        sp = 3
        counters[C_CREATED] += 3
    else:
        _csplit_edge(V, H, S, c, r, n_slots, stack)
        sp = 4
        counters[C_CREATED] += 4
    stack = _clegalize(xy, V, H, S, r, stack, sp, counters)
    return r, n_slots + 2, t, c, stack


# ---------------------------------------------------------------- predicates
@nb.njit(cache=True)
def _inside_sos(xy, a, b, c, d):
    """Is d inside the circle through the CCW triangle (a, b, c), ties broken by the
    canonical perturbation (the lexicographically highest of the four points is lifted
    the most: see :func:`tin.delaunay._symbolic._cocircular_tie_is_illegal`)?"""
    v = incircle(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[c, 0], xy[c, 1], xy[d, 0], xy[d, 1])
    if v != 0.0:
        return v > 0.0
    top = a
    if _lex_less(xy, top, b):
        top = b
    if _lex_less(xy, top, c):
        top = c
    if _lex_less(xy, top, d):
        top = d
    # lifting a vertex T of the triangle raises the circle's plane at d by
    # eps * (barycentric coordinate of d for T): d is inside iff that is positive
    if top == d:
        return False
    if top == a:
        return orient_sym(xy, d, b, c) > 0
    if top == b:
        return orient_sym(xy, a, d, c) > 0
    return orient_sym(xy, a, b, d) > 0


@nb.njit(cache=True, inline="always")
def _on_ray(xy, a, b, p):
    """For p collinear with a -> b (and not a): is p on the side of b? (exact)"""
    if xy[a, 0] != xy[b, 0]:
        return (xy[p, 0] > xy[a, 0]) == (xy[b, 0] > xy[a, 0])
    return (xy[p, 1] > xy[a, 1]) == (xy[b, 1] > xy[a, 1])


@nb.njit(cache=True)
def _seg_less(seg_xy, i, j):
    """Canonical order of input segments: by their endpoint coordinates."""
    for k in range(4):
        if seg_xy[i, k] != seg_xy[j, k]:
            return seg_xy[i, k] < seg_xy[j, k]
    return i < j


@nb.njit(cache=True)
def _cross_param(ax, ay, bx, by, cx, cy, dx, dy):
    """Where a-b crosses c-d: (x, y, ok); ok is False unless c and d are strictly on
    either side of the line a-b (and a, b of c-d)."""
    d1 = orient2d_exact(cx, cy, dx, dy, ax, ay)
    d2 = orient2d_exact(cx, cy, dx, dy, bx, by)
    if d1 == 0.0 or d2 == 0.0 or (d1 > 0.0) == (d2 > 0.0):
        return 0.0, 0.0, False
    d3 = orient2d_exact(ax, ay, bx, by, cx, cy)
    d4 = orient2d_exact(ax, ay, bx, by, dx, dy)
    if d3 == 0.0 or d4 == 0.0 or (d3 > 0.0) == (d4 > 0.0):
        return 0.0, 0.0, False
    den = d1 - d2  # no cancellation: opposite signs
    t = d1 / den
    if t <= 0.5:  # from the nearer endpoint: the error scales with the distance
        return ax + t * (bx - ax), ay + t * (by - ay), True
    s = -d2 / den
    return bx + s * (ax - bx), by + s * (ay - by), True


@nb.njit(cache=True)
def _crossing_point(xy, seg_xy, o1, o2, a, b, p, q):
    """The crossing of input segments o1 and o2 (the piece a-b of o1 crosses the
    constrained edge p-q of o2), from their input endpoints in a canonical order (the
    same point whichever is inserted first); from the pieces themselves if the input
    segments do not cross properly (pieces bent by earlier rounded crossings)."""
    if _seg_less(seg_xy, o2, o1):
        o1, o2 = o2, o1
    x, y, ok = _cross_param(
        seg_xy[o1, 0],
        seg_xy[o1, 1],
        seg_xy[o1, 2],
        seg_xy[o1, 3],
        seg_xy[o2, 0],
        seg_xy[o2, 1],
        seg_xy[o2, 2],
        seg_xy[o2, 3],
    )
    if ok:
        return x, y
    if _lex_less(xy, b, a):
        a, b = b, a
    if _lex_less(xy, q, p):
        p, q = q, p
    if _lex_less(xy, p, a):  # the four are distinct points
        a, b, p, q = p, q, a, b
    x, y, ok = _cross_param(
        xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[p, 0], xy[p, 1], xy[q, 0], xy[q, 1]
    )
    return x, y


# ---------------------------------------------------------------- one piece
@nb.njit(cache=True)
def _mark(H, S, seg_xy, c, o):
    """Constrain the edge of corner c as part of segment o (an edge on two overlapping
    segments keeps the canonically smaller one, so the order of input does not matter)."""
    cur = S[c]
    if cur < 0 or _seg_less(seg_xy, o, cur):
        S[c] = o
        h = H[c]
        if h >= 0:
            S[h] = o


@nb.njit(cache=True)
def _fill_polygon(xy, V, H, S, vcorner, sc, k, slot_pos):
    """Triangulate one pseudo-polygon in place of crossed triangles.

    ``sc[_EXT_V, 0:k+2]`` are its vertices u0 .. u_{k+1}, u0 -> u_{k+1} being the
    segment, the polygon on its left, and the chain u1..uk in order. New triangles go
    into the slots ``sc[_SLOTS, slot_pos:]``; the new half-edge u_{j+1} -> u_j of each
    boundary edge j is written to ``sc[_EXT_N, j]`` (linked by the caller). Returns
    (corner of the segment u0 -> u_{k+1}, next slot_pos).

    Each task (i, j, parent) triangulates the part of the polygon left of u_i -> u_j,
    whose chain is u_{i+1}..u_{j-1}; ``parent`` is the half-edge u_j -> u_i of the
    triangle already made on the other side (-1 for the segment itself). A chain may
    hold a vertex twice (a cavity that wraps around a vertex, :func:`_retriangulate`):
    a candidate equal to u_i or u_j is skipped.
    """
    ext = sc[_EXT_V]
    seg_corner = -1
    sc[_TU, 0] = 0
    sc[_TV, 0] = k + 1
    sc[_TC, 0] = -1
    top = 1
    while top > 0:
        top -= 1
        i = sc[_TU, top]
        j = sc[_TV, top]
        pc = sc[_TC, top]
        if j == i + 1:  # a boundary edge of the cavity
            sc[_EXT_N, i] = pc
            continue
        u = ext[i]
        v = ext[j]
        w_at = -1
        for x in range(i + 1, j):
            cand = ext[x]
            if cand == u or cand == v:
                continue
            if w_at < 0 or _inside_sos(xy, u, v, ext[w_at], cand):
                w_at = x
        w = ext[w_at]
        base = 3 * sc[_SLOTS, slot_pos]
        slot_pos += 1
        V[base] = u
        V[base + 1] = v
        V[base + 2] = w
        vcorner[u] = base
        vcorner[v] = base + 1
        vcorner[w] = base + 2
        if pc < 0:
            seg_corner = base
        else:
            _link(H, base, pc)
            S[base] = -1
            S[pc] = -1
        sc[_TU, top] = i  # left of u -> w, attached to w -> u
        sc[_TV, top] = w_at
        sc[_TC, top] = base + 2
        sc[_TU, top + 1] = w_at  # left of w -> v, attached to v -> w
        sc[_TV, top + 1] = j
        sc[_TC, top + 1] = base + 1
        top += 2
    return seg_corner, slot_pos


@nb.njit(cache=True, inline="always")
def _in_cavity(sc, n_crossed, mark, stamp, t):
    """Is slot t one of the ``n_crossed`` crossed slots ``sc[_SLOTS]``? (A short list is
    searched; a long one is marked ``stamp`` in ``mark``: :func:`_insert_piece`.)"""
    if n_crossed > SMALL_CAVITY:
        return mark[t] == stamp
    for i in range(n_crossed):
        if sc[_SLOTS, i] == t:
            return True
    return False


@nb.njit(cache=True)
def _link_boundary(H, S, sc, k, n_crossed, mark, stamp, n_def):
    """Link the new boundary half-edges of one polygon (:func:`_fill_polygon`) to their
    outer twins. A twin inside the cavity (a wrapped vertex) is deferred: entry
    ``n_def`` of the ``_D*`` rows. Returns the new n_def."""
    for j in range(k + 1):
        pc = sc[_EXT_N, j]
        out = sc[_EXT_H, j]
        S[pc] = sc[_EXT_O, j]
        if out >= 0 and _in_cavity(sc, n_crossed, mark, stamp, _tri(out)):
            sc[_DI, n_def] = sc[_EXT_I, j]
            sc[_DH, n_def] = out
            sc[_DN, n_def] = pc
            n_def += 1
        else:
            _link(H, pc, out)
    return n_def


@nb.njit(cache=True)
def _lawson(xy, V, H, S, stack, sp):
    """Lawson's flips from the corners ``stack[0:sp]`` until every unconstrained edge
    is locally Delaunay (ties as in :func:`_inside_sos`); returns the stack."""
    while sp > 0:
        sp -= 1
        a = stack[sp]
        b = H[a]
        if b < 0 or S[a] >= 0:
            continue
        p = V[_prev(a)]
        if p < 0:
            continue
        if not _is_illegal(xy, V[a], V[_next(a)], p, V[_prev(b)], xy[p, 0], xy[p, 1]):
            continue
        if sp + 4 > stack.shape[0]:
            stack = _grow_int32(stack, sp + 4)
        _cflip(V, H, S, a)
        stack[sp] = a
        stack[sp + 1] = _next(a)
        stack[sp + 2] = b
        stack[sp + 3] = _next(b)
        sp += 4
    return stack


@nb.njit(cache=True)
def _copy_polygon(sc, first, n, rv, rh, ro, ri, backwards, last):
    """Fill the ``_EXT_*`` rows with one polygon: ``first``, the n chain vertices of
    row ``rv`` (forwards or backwards), ``last``; its n + 1 boundary edges likewise."""
    sc[_EXT_V, 0] = first
    for i in range(n):
        sc[_EXT_V, i + 1] = sc[rv, n - 1 - i] if backwards else sc[rv, i]
    sc[_EXT_V, n + 1] = last
    for i in range(n + 1):
        src = n - i if backwards else i
        sc[_EXT_H, i] = sc[rh, src]
        sc[_EXT_O, i] = sc[ro, src]
        sc[_EXT_I, i] = sc[ri, src]


@nb.njit(cache=True)
def _retriangulate(xy, V, H, S, vcorner, sc, n_left, n_right, a, b, o, seg_xy, mark, stamp, stack):
    """Replace the crossed triangles (their slots marked ``stamp`` in ``mark``) by the
    CDTs of the two pseudo-polygons left and right of the new constrained edge a-b
    (the walk's results in ``sc``); returns the flip stack.

    A polygon may wrap around a vertex (the segment passes close by it and crosses all
    the triangles of its star): an edge to it is then a boundary edge of the polygon
    twice, once each way, and both are made. The recursion does not make that polygon
    Delaunay, so Lawson's flips finish it (:func:`_lawson`).
    """
    # left: a, L in walk order, b; boundary edge j is L[j] -> L[j-1] as walked
    _copy_polygon(sc, a, n_left, _LV, _LH, _LO, _LI, False, b)
    left, slot_pos = _fill_polygon(xy, V, H, S, vcorner, sc, n_left, 0)
    n_crossed = n_left + n_right  # the crossed triangles (one per chain vertex)
    n_def = _link_boundary(H, S, sc, n_left, n_crossed, mark, stamp, 0)
    # right: b, R backwards, a
    _copy_polygon(sc, b, n_right, _RV, _RH, _RO, _RI, True, a)
    right, slot_pos = _fill_polygon(xy, V, H, S, vcorner, sc, n_right, slot_pos)
    n_def = _link_boundary(H, S, sc, n_right, n_crossed, mark, stamp, n_def)
    _link(H, left, right)
    S[left] = -1
    S[right] = -1
    _mark(H, S, seg_xy, left, o)
    if n_def == 0:
        return stack
    for d in range(n_def):  # both sides of an edge to a wrapped vertex: link them
        for d2 in range(n_def):
            if sc[_DI, d2] == sc[_DH, d]:
                _link(H, sc[_DN, d], sc[_DN, d2])
    stack = _grow_int32(stack, 3 * slot_pos)
    for i in range(slot_pos):
        for kk in range(3):
            stack[3 * i + kk] = 3 * sc[_SLOTS, i] + kk
    return _lawson(xy, V, H, S, stack, 3 * slot_pos)


@nb.njit(cache=True)
def _find_wedge(xy, V, H, c, a, b):
    """Turn around vertex a (from its corner c) to where the direction a -> b leaves.

    Returns (kind, corner): kind 0 - the triangle of corner c (a, p, q) has b strictly
    inside its angle at a; kind 1 - the edge of corner c (a -> p) runs along the ray a -> b
    (p == b, or p on the segment); kind -1 - not found (never expected).

    The answer is unique, so the turning direction is free: clockwise when b is right
    of a -> p in the first triangle, else counter-clockwise (fewer triangles visited;
    each is a cache miss in a large mesh). The outer boundary (p0 only) turns the
    search back from the start.
    """
    first = c
    backwards = False
    turned = False  # the search went back from the start at the outer boundary
    for step in range(1 << 20):
        p = V[_next(c)]
        if p == b:
            return 1, c
        op = orient_sym(xy, a, p, b)
        if op == 0 and p >= 0 and _on_ray(xy, a, b, p):
            return 1, c
        if op > 0 and orient_sym(xy, a, V[_prev(c)], b) < 0:
            return 0, c
        if step == 0 and op < 0:
            backwards = True
        if backwards:
            h = H[c]  # clockwise: the twin of a -> p, then its next corner (at a)
        else:
            h = H[_prev(c)]  # counter-clockwise
        if h < 0:
            if turned:
                return -1, first
            turned = True  # the outer boundary: go the other way from the start
            backwards = not backwards
            h = H[first] if backwards else H[_prev(first)]
            if h < 0:
                return -1, first
        c = _next(h) if backwards else h
        if c == first:
            return -1, first
    return -1, first


@nb.njit(cache=True)
def _on_input_line(xy, seg_xy, o, v):
    """Is vertex v exactly on input segment o, strictly between its endpoints? (Its
    endpoints are in lexicographic order, which is the order along it.)"""
    x = xy[v, 0]
    y = xy[v, 1]
    if x < seg_xy[o, 0] or (x == seg_xy[o, 0] and y <= seg_xy[o, 1]):
        return False
    if x > seg_xy[o, 2] or (x == seg_xy[o, 2] and y >= seg_xy[o, 3]):
        return False
    return orient2d(seg_xy[o, 0], seg_xy[o, 1], seg_xy[o, 2], seg_xy[o, 3], x, y) == 0.0


@nb.njit(cache=True, inline="always")
def _record(sc, rh, ro, ri, at, H, S, corner):
    """Record the cavity boundary half-edge ``corner`` at position ``at`` of a side."""
    sc[rh, at] = H[corner]
    sc[ro, at] = S[corner]
    sc[ri, at] = corner


@nb.njit(cache=True)
def _insert_piece(xy, V, H, S, vcorner, c, a, b, o, bent, sc, seg_xy, mark, stamp, stack):
    """Constrain the piece a -> b of segment o, from corner c at a (see the module doc);
    ``bent``: the piece ends at a crossing point, so it may not lie on the line of o.

    Returns (result, value, stack): _DONE; _GO_ON with the vertex s where a vertex on
    the segment cut it (a -> s is constrained); _CROSS with the corner of a constrained
    edge that crosses a -> b (nothing changed); _CUT with a vertex exactly on input
    segment o but not on the piece (a piece between crossing points, bent by their
    rounding: nothing changed, the caller cuts the piece there, so that every vertex
    on an input segment is on its chain whatever the order of insertion); _ROOM
    (nothing changed: grow ``sc``); _NO_WEDGE. The crossed slots are marked ``stamp``
    in ``mark`` when there are more than SMALL_CAVITY of them.
    """
    kind, c = _find_wedge(xy, V, H, c, a, b)
    if kind < 0:
        return _NO_WEDGE, 0, stack
    if kind == 1:  # along an existing edge a -> p
        _mark(H, S, seg_xy, c, o)
        p = V[_next(c)]
        return (_DONE, 0, stack) if p == b else (_GO_ON, p, stack)
    cap = sc.shape[1]
    if bent:
        for v in (V[_next(c)], V[_prev(c)]):
            if v >= 0 and _on_input_line(xy, seg_xy, o, v):
                return _CUT, v, stack
    sc[_RV, 0] = V[_next(c)]  # p, right of a -> b
    _record(sc, _RH, _RO, _RI, 0, H, S, c)  # a -> p
    sc[_LV, 0] = V[_prev(c)]  # q, left
    _record(sc, _LH, _LO, _LI, 0, H, S, _prev(c))  # q -> a
    sc[_SLOTS, 0] = _tri(c)
    n_left = 1
    n_right = 1
    n_slots = 1
    e = _next(c)  # the crossed edge p -> q
    while True:
        if S[e] >= 0:
            return _CROSS, e, stack
        if n_slots + 1 >= cap - 3 or n_left + 1 >= cap - 3 or n_right + 1 >= cap - 3:
            return _ROOM, 0, stack
        h = H[e]  # q -> p in the next triangle (q, p, s)
        s = V[_prev(h)]
        sc[_SLOTS, n_slots] = _tri(h)
        n_slots += 1
        if bent and s != b and s >= 0 and _on_input_line(xy, seg_xy, o, s):
            return _CUT, s, stack
        os_ = 0 if s == b else orient_sym(xy, a, b, s)
        if os_ == 0:  # s is b, or a vertex on the segment: the cavity closes at s
            _record(sc, _RH, _RO, _RI, n_right, H, S, _next(h))  # p -> s
            _record(sc, _LH, _LO, _LI, n_left, H, S, _prev(h))  # s -> q
            if n_slots > SMALL_CAVITY:  # else _in_cavity searches the list
                for i in range(n_slots):
                    mark[sc[_SLOTS, i]] = stamp
            stack = _retriangulate(
                xy, V, H, S, vcorner, sc, n_left, n_right, a, s, o, seg_xy, mark, stamp, stack
            )
            return (_DONE, 0, stack) if s == b else (_GO_ON, s, stack)
        if os_ > 0:  # s left: boundary s -> q; next crossed edge p -> s
            _record(sc, _LH, _LO, _LI, n_left, H, S, _prev(h))
            sc[_LV, n_left] = s
            n_left += 1
            e = _next(h)
        else:  # s right: boundary p -> s; next crossed edge s -> q
            _record(sc, _RH, _RO, _RI, n_right, H, S, _next(h))
            sc[_RV, n_right] = s
            n_right += 1
            e = _prev(h)


# ---------------------------------------------------------------- the drivers
@nb.njit(cache=True)
def _grown_rows(xy, need):
    """``xy`` if it has ``need`` rows, else a copy with room to grow."""
    if need <= xy.shape[0]:
        return xy
    out = np.empty((max(need, xy.shape[0] + xy.shape[0] // 2 + 64), 2), np.float64)
    for i in range(xy.shape[0]):
        out[i, 0] = xy[i, 0]
        out[i, 1] = xy[i, 1]
    return out


@nb.njit(cache=True)
def _push(pieces, top, a, b, o):
    pieces = _grow_int32(pieces, 3 * top + 3)
    pieces[3 * top] = a
    pieces[3 * top + 1] = b
    pieces[3 * top + 2] = o
    return pieces, top + 1


@nb.njit(cache=True)
def _vertex_corners(V, n_slots, n_rows):
    """A corner at every vertex of the mesh (-1 for rows not in it)."""
    vcorner = np.full(n_rows, -1, np.int32)
    for c in range(3 * n_slots):
        v = V[c]
        if v >= 0:
            vcorner[v] = c
    return vcorner


@nb.njit(cache=True)
def _constrain_all(xy, n_points, V, H, S, n_slots, segs, seg_xy, counters, cstats, p0x, p0y):
    """Constrain the segments ``segs`` ((k, 3): rows a, b and the input segment id whose
    endpoints ``seg_xy`` holds) in the mesh; the module doc says how.

    ``xy`` (rows [0, n_points) in use), ``V``, ``H``, ``S`` are grown when a crossing
    point needs room. Returns (status, bad segment, xy, n_points, V, H, S, n_slots).
    """
    vcorner = _vertex_corners(V, n_slots, xy.shape[0])
    k = segs.shape[0]
    sc = np.empty((_N_ROWS, 64), np.int32)
    pieces = np.empty(48, np.int32)
    stack = np.empty(64, np.int32)
    mark = np.zeros(V.shape[0] // 3, np.int32)  # slots crossed by piece number `stamp`
    stamp = 0
    t_last = 0
    for i in range(k):  # in the caller's order (a Hilbert order: see _run_kernel)
        # a piece is (a, b, 2 * segment id + bent): bent if it ends at a crossing point
        pieces, top = _push(pieces, 0, segs[i, 0], segs[i, 1], 2 * segs[i, 2])
        budget = 16 * (n_points + k) + 1024  # a guard only: pieces never cycle
        while top > 0:
            top -= 1
            a = pieces[3 * top]
            b = pieces[3 * top + 1]
            code = pieces[3 * top + 2]
            o = code >> 1
            bent = (code & 1) == 1
            if a == b:
                continue
            budget -= 1
            if budget < 0:
                return ERR_LOOP, i, xy, n_points, V, H, S, n_slots
            c = vcorner[a]
            if c < 0 or V[c] != a:
                t, kind, c = _cwalk(xy, V, H, t_last, a, 4 * n_slots + 64)
                if t < 0 or kind != ON_VERTEX or V[c] != a:
                    return ERR_LOCATE, i, xy, n_points, V, H, S, n_slots
                vcorner[a] = c
            stamp += 1
            res, val, stack = _insert_piece(
                xy, V, H, S, vcorner, c, a, b, o, bent, sc, seg_xy, mark, stamp, stack
            )
            while res == _ROOM:
                sc = np.empty((_N_ROWS, 2 * sc.shape[1]), np.int32)
                res, val, stack = _insert_piece(
                    xy, V, H, S, vcorner, c, a, b, o, bent, sc, seg_xy, mark, stamp, stack
                )
            if res == _NO_WEDGE:
                return ERR_WEDGE, i, xy, n_points, V, H, S, n_slots
            if res == _GO_ON:
                cstats[S_SPLITS] += 1
                pieces, top = _push(pieces, top, val, b, code)
            elif res == _CUT:
                cstats[S_SPLITS] += 1
                pieces, top = _push(pieces, top, val, b, code)
                pieces, top = _push(pieces, top, a, val, code)
            elif res == _CROSS:
                e = val
                p = V[e]
                q = V[_next(e)]
                o2 = S[e]
                x, y = _crossing_point(xy, seg_xy, o, o2, a, b, p, q)
                if y > p0y or (y == p0y and x > p0x):
                    return ERR_ABOVE, i, xy, n_points, V, H, S, n_slots
                S[e] = -1  # p-q comes back as p-w and w-q
                S[H[e]] = -1
                xy = _grown_rows(xy, n_points + 1)
                if vcorner.shape[0] < xy.shape[0]:
                    vcorner = _grow_int32(vcorner, xy.shape[0])
                if 3 * (n_slots + 2) > V.shape[0]:
                    need = 3 * (n_slots + 2 + n_slots // 2)
                    V = _grow_int32(V, need)
                    H = _grow_int32(H, need)
                    S = _grow_int32(S, need)
                    old = mark.shape[0]
                    mark = _grow_int32(mark, V.shape[0] // 3)
                    mark[old:] = 0
                xy[n_points, 0] = x
                xy[n_points, 1] = y
                w, n_new, t_last, wc, stack = _cinsert_point(
                    xy, V, H, S, n_slots, n_points, _tri(e), stack, counters
                )
                if w < 0:
                    return ERR_LOCATE, i, xy, n_points, V, H, S, n_slots
                if w == n_points:
                    n_points += 1
                    n_slots = n_new
                vcorner[w] = wc if V[wc] == w else -1
                cstats[S_CROSSINGS] += 1
                cstats[S_SPLITS] += 2
                pieces, top = _push(pieces, top, w, b, 2 * o + 1)
                pieces, top = _push(pieces, top, a, w, 2 * o + 1)
                pieces, top = _push(pieces, top, w, q, 2 * o2 + 1)
                pieces, top = _push(pieces, top, p, w, 2 * o2 + 1)
    if cstats[S_CROSSINGS] > 0:
        stack = _legalize_all(xy, V, H, S, n_slots, stack)
    return OK, -1, xy, n_points, V, H, S, n_slots


@nb.njit(cache=True)
def _legalize_all(xy, V, H, S, n_slots, stack):
    """Lawson's flips over every unconstrained edge of the mesh (returns the stack).

    Needed after crossings: a constrained edge p-q is released while its crossing point
    X, rounded off the line p-q, goes in; p-X-q then blocks visibility slightly
    differently than p-q did, which can leave an edge not locally Delaunay anywhere
    along it. O(n), and only when there were crossings.
    """
    stack = _grow_int32(stack, 3 * n_slots)
    sp = 0
    for c in range(3 * n_slots):
        h = H[c]
        if h < 0 or S[c] >= 0 or V[c] < 0 or V[_next(c)] < 0 or V[_prev(c)] < 0:
            continue
        if c < h or V[_prev(h)] < 0:
            stack[sp] = c
            sp += 1
    return _lawson(xy, V, H, S, stack, sp)


@nb.njit(cache=True)
def _has_real_triangle(V, n_slots):
    """Does the mesh have a triangle without p-1 and p-2?"""
    for t in range(n_slots):
        if V[3 * t] >= 0 and V[3 * t + 1] >= 0 and V[3 * t + 2] >= 0:
            return True
    return False


@nb.njit(cache=True)
def _canonical_new_rows(xy, first, n_points, V, n_slots):
    """Renumber the crossing points (rows [first, n_points)) in lexicographic order of
    their coordinates (x, then y): their rows do not depend on the order of input."""
    k = n_points - first
    if k <= 0:
        return
    keys_x = xy[first:n_points, 0].copy()
    keys_y = xy[first:n_points, 1].copy()
    order = np.argsort(keys_y, kind="mergesort")
    order = order[np.argsort(keys_x[order], kind="mergesort")]
    new_id = np.empty(k, np.int32)
    for rank in range(k):
        new_id[order[rank]] = first + rank
    for rank in range(k):
        xy[first + rank, 0] = keys_x[order[rank]]
        xy[first + rank, 1] = keys_y[order[rank]]
    for c in range(3 * n_slots):
        v = V[c]
        if v >= first:
            V[c] = new_id[v - first]


@nb.njit(cache=True)
def _cinsert_all(xy, order, V, H, S, n_slots, dup_of, counters, start, grid, frame):
    """``insert()`` into a constrained mesh: the points ``order`` one at a time
    (:func:`_cinsert_point`); a duplicate is recorded in ``dup_of`` as in
    :func:`tin.delaunay._insert._make_insert_loop`, and the walks start as there (from
    the last point, or after a jump from the slot ``grid`` holds for the point's cell:
    :mod:`._grid`). ``V``, ``H``, ``S`` have room for two more slots per point.
    Returns (status, bad point, n_slots, start)."""
    stack = np.empty(64, np.int32)
    t = start
    use_grid = grid.shape[0] > 0
    last_ix = -2
    last_iy = -2
    cell = 0
    for i in range(order.shape[0]):
        r = order[i]
        if use_grid:
            ix, iy = _cell_xy(frame, xy[r, 0], xy[r, 1])
            cell = iy * int(frame[4]) + ix
            if (abs(ix - last_ix) > 1 or abs(iy - last_iy) > 1) and grid[cell] >= 0:
                t = grid[cell]
            last_ix = ix
            last_iy = iy
        w, n_slots, t, c, stack = _cinsert_point(xy, V, H, S, n_slots, r, t, stack, counters)
        if w < 0:
            return ERR_LOCATE, r, n_slots, start
        if use_grid:
            grid[cell] = t
        if w != r:
            if r < w:  # a new vertex met an earlier row of the batch
                _rename_vertex(V, H, c, r)
                dup_of[w] = r
            else:
                dup_of[r] = w
        start = t
    return OK, -1, n_slots, start


@nb.njit(cache=True)
def _constrained_edges(V, S, m):
    """The constrained edges of the real triangles [0, m) as (s, 3) int32 rows (u, v,
    segment id), u < v, each once, sorted."""
    count = 0
    for c in range(3 * m):
        if S[c] >= 0:
            count += 1
    keys = np.empty(count, np.int64)
    rows = np.empty((count, 3), np.int32)
    j = 0
    for c in range(3 * m):
        if S[c] >= 0:
            u = V[c]
            v = V[_next(c)]
            if u > v:
                u, v = v, u
            rows[j, 0] = u
            rows[j, 1] = v
            rows[j, 2] = S[c]
            keys[j] = (np.int64(u) << 32) | np.int64(v)
            j += 1
    order = np.argsort(keys, kind="mergesort")
    out = np.empty((count, 3), np.int32)
    n = 0
    last = np.int64(-1)
    for i in range(count):
        kk = keys[order[i]]
        if kk == last:
            continue
        last = kk
        out[n] = rows[order[i]]
        n += 1
    return out[:n]


@nb.njit(cache=True)
def _internal_vertices(perm, dup_of, pairs):
    """The mesh vertex of each endpoint of ``pairs`` (input rows) in a fresh build's
    internal numbering (id i is input row ``perm[i]``): the id of its row, or of the
    vertex that row met as a duplicate (``dup_of``). (k, 2) int64."""
    n = perm.shape[0]
    inverse = np.empty(n, np.int64)
    for i in range(n):
        inverse[perm[i]] = i
    out = np.empty((pairs.shape[0], 2), np.int64)
    for j in range(pairs.shape[0]):
        for e in range(2):
            v = inverse[pairs[j, e]]
            met = dup_of[v]
            out[j, e] = met if met >= 0 else v
    return out


@nb.njit(cache=True)
def _key_argsort(keys):
    """Stable argsort (int64) of non-negative int64 keys: counting-sort passes of 16 bits,
    as many as the largest key needs (O(n) each, at most 4: a shift of 64 bits is
    undefined, and on x86 it shifts by 0, so the loop stops at 64)."""
    n = keys.shape[0]
    perm = np.arange(n)
    top = np.int64(0)
    for i in range(n):
        top = max(top, keys[i])
    shift = np.int64(0)
    spare = np.empty(n, np.int64)
    count = np.empty(1 << 16, np.int64)
    while shift < 64 and (shift == 0 or (top >> shift) > 0):
        count[:] = 0
        for i in range(n):
            count[(keys[i] >> shift) & 0xFFFF] += 1
        total = np.int64(0)
        for d in range(1 << 16):
            c = count[d]
            count[d] = total
            total += c
        for i in range(n):
            p = perm[i]
            d = (keys[p] >> shift) & 0xFFFF
            spare[count[d]] = p
            count[d] += 1
        perm, spare = spare, perm
        shift += 16
    return perm


@nb.njit(cache=True)
def _distinct_kernel(vertex):
    """The distinct segments of ``vertex`` ((k, 2) int64 mesh vertices), zero-length
    ones dropped: ((s, 3) int32 rows (a, b, id), a < b, sorted by (a, b), id = row;
    the first row of ``vertex`` giving each, int64)."""
    k = vertex.shape[0]
    keys = np.empty(k, np.int64)
    rows = np.empty(k, np.int64)
    m = 0
    for i in range(k):
        a = vertex[i, 0]
        b = vertex[i, 1]
        if a != b:
            keys[m] = (min(a, b) << 32) | max(a, b)
            rows[m] = i
            m += 1
    keys = keys[:m]
    order = _key_argsort(keys)  # stable: the first row of a repeated segment comes first
    segs = np.empty((m, 3), np.int32)
    first = np.empty(m, np.int64)
    n = 0
    last = np.int64(-1)
    for j in range(m):
        r = order[j]
        key = keys[r]
        if key == last:
            continue
        last = key
        segs[n, 0] = key >> 32
        segs[n, 1] = key & 0xFFFFFFFF
        segs[n, 2] = n
        first[n] = rows[r]
        n += 1
    return segs[:n], first[:n]


@nb.njit(cache=True)
def _segment_xy(xy, segs):
    """:func:`segment_coordinates` in one pass."""
    out = np.empty((segs.shape[0], 4), np.float64)
    for i in range(segs.shape[0]):
        p = segs[i, 0]
        q = segs[i, 1]
        px = xy[p, 0]
        py = xy[p, 1]
        qx = xy[q, 0]
        qy = xy[q, 1]
        if qx < px or (qx == px and qy < py):
            px, py, qx, qy = qx, qy, px, py
        out[i, 0] = px
        out[i, 1] = py
        out[i, 2] = qx
        out[i, 3] = qy
    return out


# ---------------------------------------------------------------- from Python
_ERRORS = {
    ERR_LOCATE: "a point location failed",
    ERR_WEDGE: "no triangle around an endpoint holds the segment",
    ERR_LOOP: "the crossings did not settle",
}


def canonical_segments(state: MeshState, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The distinct segments of validated input ``pairs`` ((k, 2) rows of ``state``'s
    points, ``state`` finished): endpoints mapped to the row kept for their XY,
    zero-length and repeated ones dropped.

    Returns (segs, first_row, dropped): ``segs`` (s, 3) int32 rows (a, b, id) with a < b
    and id = its row in ``segs``; ``first_row[id]`` the first input row giving it.
    """
    return _distinct_segments(state.duplicates[: state.n_points][pairs], pairs.shape[0])


def segment_coordinates(xy: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(s, 4) float64: each segment's endpoints, the lexicographically smaller (x, then
    y) first - the canonical form its crossings are computed from."""
    result: np.ndarray = _segment_xy(xy, segs)
    return result


def _run_kernel(
    state: MeshState, xy: np.ndarray, segs: np.ndarray, first_row: np.ndarray, p0: int
) -> tuple[np.ndarray, int]:
    """:func:`_constrain_all` on ``state``'s mesh, whose vertex ids are rows of ``xy``;
    ``state.seg_xy`` holds the segments' endpoints. Updates the mesh arrays of
    ``state`` (``n_points`` too) and returns (xy, grown if crossing points needed room;
    first row past the crossing points). Raises RuntimeError on an internal error
    (the state is then half-changed: drop it); ``first_row[id]`` is the input row of
    segment id, for the message; ``p0`` the id of p0 in ``xy``'s numbering.
    """
    if state.seg_of is None:
        state.seg_of = np.full(state.V.shape[0], -1, np.int32)
        state.cstats = np.zeros(N_CSTATS, np.int64)
    assert state.seg_xy is not None and state.cstats is not None
    if not xy.flags.writeable:  # the caller's read-only array: crossing points go past
        xy = xy.copy()  # its rows, but numba needs a writeable type
    top = xy[p0]
    # in a Hilbert order of their first endpoints: the vertices and triangles each
    # segment reads are then near those of the one before, in the plane and in memory
    ends = xy[segs[:, 0]]
    segs = segs[query_order(np.ascontiguousarray(ends[:, 0]), np.ascontiguousarray(ends[:, 1]))]
    status, bad, xy, n_points, V, H, S, n_slots = _constrain_all(
        xy,
        state.n_points,
        state.V,
        state.H,
        state.seg_of,
        state.n_slots,
        segs,
        state.seg_xy,
        state.counters,
        state.cstats,
        float(top[0]),
        float(top[1]),
    )
    if status != OK:
        row = int(first_row[segs[bad, 2]])
        if status == ERR_ABOVE:
            raise RuntimeError(
                f"segments row {row}: a crossing point rounds to a point above the "
                "highest input point, which this triangulation cannot hold"
            )
        raise RuntimeError(
            f"internal error: {_ERRORS[status]} while inserting segments row {row}; "
            "please report this input"
        )
    state.V, state.H, state.seg_of, state.n_slots = V, H, S, n_slots
    state.n_points = n_points
    return xy, n_points


def constrain_fresh(
    state: MeshState, work_xy: np.ndarray, perm: np.ndarray, pairs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Constrain the validated input ``pairs`` during a fresh build, on its internal
    numbering (id i is input row ``perm[i]``; points close in the plane are close in
    memory there, which makes the walks cache-friendly).

    Endpoints are mapped to the mesh vertex of their XY (a duplicate to the vertex it
    met); zero-length and repeated segments are dropped (counted). Crossing points get
    ids n and up, which are also their input rows (``perm`` is extended by the
    identity). Returns (work_xy, perm).
    """
    n = perm.shape[0]
    if not _has_real_triangle(state.V, state.n_slots):
        return work_xy, perm  # collinear points: the build raises DegenerateInputError
    vertex = _internal_vertices(perm, state.dup_of, pairs)
    segs, first_row, dropped = _distinct_segments(vertex, pairs.shape[0])
    state.seg_xy = segment_coordinates(work_xy, segs)
    work_xy, n_points = _run_kernel(state, work_xy, segs, first_row, 0)  # p0 is id 0
    assert state.cstats is not None
    state.cstats[S_DROPPED] += dropped
    if n_points > n:
        perm = np.concatenate([perm, np.arange(n, n_points, dtype=perm.dtype)])
        dup_of = np.full(n_points, -1, np.int32)
        dup_of[:n] = state.dup_of[:n]
        state.dup_of = dup_of
    return work_xy, perm


def add_constraints(state: MeshState, segs: np.ndarray, first_row: np.ndarray) -> None:
    """Constrain ``segs`` ((s, 3) rows a, b, id into ``state.seg_xy``) in the finished
    mesh ``state`` (input rows), in place; crossing points become rows n_points and up.
    ``first_row[id]`` is the input row of segment id, for error messages."""
    first = state.n_points
    m_old = state.m
    state.xy, n_points = _run_kernel(state, state.xy, segs, first_row, state.p0)
    if n_points > first:
        _grow_rows(state, n_points)
        state.dup_of[first:n_points] = -1
        state.duplicates[first:n_points] = np.arange(first, n_points, dtype=np.int32)
        canonical_rows(state, first)
    assert state.seg_of is not None
    state.m = _partition_real_first(
        state.V, state.H, m_old, state.n_slots, False, state.dag, state.seg_of
    )
    state.start = min(state.start, state.n_slots - 1)
    state.neighbors = None


def canonical_rows(state: MeshState, first: int) -> None:
    """Put the crossing points (rows ``first`` and up of the finished ``state``) in
    lexicographic order of (x, y), so that their rows do not depend on the input order."""
    if state.n_points > first:
        _canonical_new_rows(state.xy, first, state.n_points, state.V, state.n_slots)


def _distinct_segments(vertex: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Segments between the mesh vertices ``vertex`` ((k, 2)), zero-length and repeated
    ones dropped: (segs, first_row, dropped) as in :func:`canonical_segments`."""
    segs, first = _distinct_kernel(np.ascontiguousarray(vertex, dtype=np.int64))
    return segs, first, int(k - segs.shape[0])


def extend_constrained(state: MeshState, new_xy: np.ndarray, seed: int) -> None:
    """``insert()`` of ``new_xy`` into the constrained mesh ``state``, in place (needs
    :func:`tin.delaunay._build.can_extend`). A point on a constrained edge splits it in
    two constrained edges; flips never remove one. The neighbour table, if made, is
    recomputed (O(n)); the rest costs O(k) expected."""
    assert state.seg_of is not None
    n_old = state.n_points
    n = n_old + new_xy.shape[0]
    refresh_grid(state, new_xy.shape[0])
    _reserve(state, n)
    state.xy[n_old:n] = new_xy
    state.dup_of[n_old:n] = -1
    state.n_points = n
    xy = state.xy[:n]
    order = _extension_order(new_xy, n_old, False, seed)
    status, bad, n_slots, start = _cinsert_all(
        xy,
        order,
        state.V,
        state.H,
        state.seg_of,
        state.n_slots,
        state.dup_of,
        state.counters,
        state.start,
        NO_GRID if state.grid is None else state.grid,
        NO_FRAME if state.grid_frame is None else state.grid_frame,
    )
    if status != OK:
        _location_failed(ERR_WALK, int(bad))
    state.n_slots = n_slots
    state.start = min(start, n_slots - 1)
    state.m = _partition_real_first(
        state.V, state.H, state.m, n_slots, False, state.dag, state.seg_of
    )
    state.n_merged += _resolve_new_duplicates(state.dup_of, state.duplicates, n_old, n)
    if state.neighbors is not None:
        _fill_neighbors(state.H, state.m, state.neighbors)


def constrained_edges(state: MeshState) -> np.ndarray:
    """(s, 3) int32 rows (u, v, segment id), u < v: the constrained edges, sorted."""
    if state.seg_of is None:
        return np.empty((0, 3), np.int32)
    result: np.ndarray = _constrained_edges(state.V, state.seg_of, state.m)
    return result
