"""The numba core of the randomized incremental Delaunay triangulation.

Mesh representation (after mapbox/delaunator): two flat int32 arrays over *corners*.
Triangle ``t`` owns corners ``3t, 3t+1, 3t+2``; ``V[c]`` is the vertex at corner ``c``
and the triangle is counter-clockwise (CCW) in that order. Corner ``c`` also names the
half-edge from ``V[c]`` to ``V[next(c)]``; ``H[c]`` is the opposite half-edge in the
neighbouring triangle, or -1 on the outer boundary.

Outer triangle (de Berg et al., the seed's p0 p-1 p-2): p0 is the lexicographically
highest input point (largest y, then largest x); p-1 and p-2 are *symbolic* vertices,
stored as the indices -1 and -2. p-1 lies infinitely far to the right (slightly down),
p-2 infinitely farther to the left (slightly up), so that

* a real point b is left of the line a -> p-1 iff b is lexicographically larger than a;
* b is left of a -> p-2 iff b is lexicographically smaller than a;
* every real point is left of p-2 -> p-1;

and neither symbolic vertex lies in a circle through real points (p-2 not in one through
p-1 either). Legality of an edge with a symbolic vertex then depends only on indices
(de Berg's rule, edge i-j with opposite vertices k, l: legal iff min(k, l) < min(i, j)),
applied only where the quadrilateral is strictly convex (where it is not, the edge cannot
flip). Triangles touching p-1 or p-2 are dropped at the end; what remains is exactly the
Delaunay triangulation of the input, hull included.

Every topological decision uses the exact predicates of :mod:`tin.predicates`.
"""

from __future__ import annotations

from types import SimpleNamespace

import numba as nb
import numpy as np

from tin.delaunay.ordering import brio_order, random_order
from tin.predicates import incircle, orient2d

P_MINUS_1 = -1
P_MINUS_2 = -2

# Status codes returned by the insertion loop.
OK = 0
ERR_WALK = 1  # a walk and the exhaustive fallback both failed to locate a point
ERR_DAG = 2  # a DAG descent found no child containing the point

# One DAG node is LINK ints of ``node_child``: children at 0..2, the separator's two
# vertices at 3..4 and the node's triangle (its three vertices) at 5..7. One record of
# 32 bytes, so a descent reads one cache line per level.
LINK = 8
NODE_V = 5

# Indices into the int64 counters array.
C_CREATED, C_FLIPS, C_STEPS, C_NODES, C_DUPS, C_FALLBACKS = range(6)
N_COUNTERS = 6


# ----------------------------------------------------------------------------- corners
@nb.njit(cache=True, inline="always")
def _tri(c):
    """Triangle of corner c >= 0 (c // 3 without Python's floor-division sign fix-ups)."""
    return (c * 2863311531) >> 33


@nb.njit(cache=True, inline="always")
def _next(c):
    return c - 2 if c - 3 * _tri(c) == 2 else c + 1


@nb.njit(cache=True, inline="always")
def _prev(c):
    return c + 2 if c - 3 * _tri(c) == 0 else c - 1


# ----------------------------------------------------------------------------- predicates
@nb.njit(cache=True, inline="always")
def _lex_less(xy, a, b):
    """True if point a is lexicographically smaller than b (by y, then x)."""
    ya = xy[a, 1]
    yb = xy[b, 1]
    return ya < yb or (ya == yb and xy[a, 0] < xy[b, 0])


@nb.njit(cache=True, inline="always")
def orient_sym(xy, a, b, c):
    """Sign (+1 CCW, -1 CW, 0 collinear) of vertices a, b, c, symbolic ones included."""
    if a >= 0 and b >= 0 and c >= 0:
        o = orient2d(xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1], xy[c, 0], xy[c, 1])
        if o > 0.0:
            return 1
        if o < 0.0:
            return -1
        return 0
    return _orient_symbolic(xy, a, b, c)


@nb.njit(cache=True)
def _orient_symbolic(xy, a, b, c):
    """orient_sym when at least one of a, b, c is p-1 or p-2 (the rules above)."""
    n_sym = (a < 0) + (b < 0) + (c < 0)
    if n_sym == 1:
        # rotate (orientation is invariant under rotation) so the symbolic one is last
        if a < 0:
            a, b, c = b, c, a
        elif b < 0:
            a, b, c = c, a, b
        if xy[a, 0] == xy[b, 0] and xy[a, 1] == xy[b, 1]:
            return 0
        if c == P_MINUS_1:
            return 1 if _lex_less(xy, b, a) else -1
        return 1 if _lex_less(xy, a, b) else -1
    # two symbolic vertices: rotate so the real one is last -> (s, t, real)
    if a >= 0:
        s, t = b, c
    elif b >= 0:
        s, t = c, a
    else:
        s, t = a, b
    return 1 if (s == P_MINUS_2 and t == P_MINUS_1) else -1


@nb.njit(cache=True, inline="always")
def _is_illegal(xy, u, v, p, q, px, py):
    """Should edge u-v be flipped? Triangles (u, v, p) and (v, u, q) are CCW; p is real
    and (px, py) are its coordinates."""
    if u >= 0 and v >= 0:
        if q < 0:
            return False  # a symbolic vertex lies outside every real circle
        return incircle(xy[u, 0], xy[u, 1], xy[v, 0], xy[v, 1], px, py, xy[q, 0], xy[q, 1]) > 0.0
    return _is_illegal_symbolic(xy, u, v, p, q)


@nb.njit(cache=True)
def _is_illegal_symbolic(xy, u, v, p, q):
    """_is_illegal for an edge that touches p-1 or p-2."""
    # flippable only if the quadrilateral is strictly convex
    if orient_sym(xy, p, u, q) <= 0 or orient_sym(xy, p, q, v) <= 0:
        return False
    return min(p, q) > min(u, v)


# ----------------------------------------------------------------------------- growth
@nb.njit(cache=True)
def _grow_int32(arr, need):
    if need <= arr.shape[0]:
        return arr
    cap = max(need, 2 * arr.shape[0] + 16)
    out = np.empty(cap, np.int32)
    out[: arr.shape[0]] = arr
    return out


@nb.njit(cache=True)
def _grow_nodes(node_child, node_slot, need):
    """Grow the DAG node arrays to hold ``need`` nodes.

    Per node: ``LINK`` ints of ``node_child`` (see LINK) and, in ``node_slot``, the slot
    of the live triangle while the node is a leaf.
    """
    if need <= node_slot.shape[0]:
        return node_child, node_slot
    cap = max(need, 2 * node_slot.shape[0] + 16)
    nc = np.full(LINK * cap, -1, np.int32)
    ns = np.empty(cap, np.int32)
    k = node_slot.shape[0]
    nc[: LINK * k] = node_child
    ns[:k] = node_slot
    return nc, ns


# ----------------------------------------------------------------------------- state
@nb.njit(cache=True)
def _new_node(V, t, node_child, node_slot, leaf, n_nodes):
    """Record triangle slot t's current vertices as a new DAG leaf; return its id."""
    k = n_nodes
    for j in range(NODE_V):
        node_child[LINK * k + j] = -1
    node_child[LINK * k + NODE_V] = V[3 * t]
    node_child[LINK * k + NODE_V + 1] = V[3 * t + 1]
    node_child[LINK * k + NODE_V + 2] = V[3 * t + 2]
    node_slot[k] = t
    leaf[t] = k
    return k


# ----------------------------------------------------------------------------- location
@nb.njit(cache=True)
def _classify(xy, V, t, r):
    """Where is point r with respect to triangle t?

    Returns (kind, corner): kind 0 = strictly inside; 1 = on the edge named by corner;
    2 = equal to the vertex ``V[corner]``; -1 = not in the triangle at all.
    """
    base = 3 * t
    o0 = orient_sym(xy, V[base], V[base + 1], r)
    o1 = orient_sym(xy, V[base + 1], V[base + 2], r)
    o2 = orient_sym(xy, V[base + 2], V[base], r)
    if o0 < 0 or o1 < 0 or o2 < 0:
        return -1, base
    z0 = o0 == 0
    z1 = o1 == 0
    z2 = o2 == 0
    nz = z0 + z1 + z2
    if nz == 0:
        return 0, base
    if nz == 1:
        if z0:
            return 1, base
        if z1:
            return 1, base + 1
        return 1, base + 2
    # two edges vanish: r is their shared vertex
    if z0 and z1:
        return 2, base + 1
    if z1 and z2:
        return 2, base + 2
    return 2, base


@nb.njit(cache=True)
def _classify_at(xy, V, t, r):
    kind, c = _classify(xy, V, t, r)
    return t, kind, c


@nb.njit(cache=True)
def _contains(xy, a, b, c, r):
    return (
        orient_sym(xy, a, b, r) >= 0
        and orient_sym(xy, b, c, r) >= 0
        and orient_sym(xy, c, a, r) >= 0
    )


@nb.njit(cache=True)
def _scan_for(xy, V, n_slots, r):
    """Exhaustive fallback: first live triangle slot containing r, or -1."""
    for t in range(n_slots):
        if _contains(xy, V[3 * t], V[3 * t + 1], V[3 * t + 2], r):
            return t
    return -1


@nb.njit(cache=True)
def _walk(xy, V, H, t, r, limit, counters):
    """Visibility walk from slot t to the triangle containing point r.

    Crosses any edge that has r strictly on its far side, testing the edges in turn
    from the one after the entry edge. On a Delaunay triangulation this walk cannot
    cycle (Edelsbrunner); ``limit`` steps bound it anyway.

    Returns (slot, kind, corner) as :func:`_classify`; slot is -1 past ``limit``.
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
                    return -1, 0, 0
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
                return t, 0, base
            if nz == 1:
                return t, 1, zc
            return _classify_at(xy, V, t, r)  # r equals a vertex (rare)
    counters[C_STEPS] += steps
    return -1, 0, 0


@nb.njit(cache=True)
def _descend(xy, node_child, node_slot, r):
    """Descend the history DAG from the root to the leaf containing r; return its slot.

    An inner node has two children split by the line through its separator (s, t) -
    child 0 on its left or on it, child 1 on its right - or three children around the
    point r' that split it: (a, b, r'), (b, c, r'), (c, a, r') for its vertices (a, b, c).
    Either way one level costs one or two orientation tests.
    """
    node = 0
    while True:
        k = LINK * node
        c0 = node_child[k]
        if c0 < 0:
            return node_slot[node]
        c2 = node_child[k + 2]
        if c2 < 0:
            if orient_sym(xy, node_child[k + 3], node_child[k + 4], r) >= 0:
                node = c0
            else:
                node = node_child[k + 1]
        else:
            centre = node_child[k + 3]
            if orient_sym(xy, centre, node_child[k + NODE_V + 1], r) <= 0:
                # right of centre -> b: sector (a, b) or (c, a)
                node = c0 if orient_sym(xy, centre, node_child[k + NODE_V], r) >= 0 else c2
            elif orient_sym(xy, centre, node_child[k + NODE_V + 2], r) <= 0:
                node = node_child[k + 1]
            else:
                node = c2


@nb.njit(cache=True, inline="always")
def _set_two_children(node_child, node, left, right, s, t):
    k = LINK * node
    node_child[k] = left
    node_child[k + 1] = right
    node_child[k + 3] = s
    node_child[k + 4] = t


# ----------------------------------------------------------------------------- updates
@nb.njit(cache=True)
def _link(H, a, b):
    H[a] = b
    if b >= 0:
        H[b] = a


@nb.njit(cache=True, inline="always")
def _write_triangle(V, c, a, b, d):
    """Slot of corner c (its first corner) holds the CCW triangle (a, b, d)."""
    V[c] = a
    V[c + 1] = b
    V[c + 2] = d


@nb.njit(cache=True)
def _split_triangle(V, H, t, r, n_slots):
    """Split slot t = (a, b, c) at interior point r into (a, b, r), (b, c, r), (c, a, r).

    Uses slots t, n_slots, n_slots + 1. Returns the three corners opposite r.
    """
    e0 = 3 * t
    e1 = e0 + 1
    e2 = e0 + 2
    a = V[e0]
    b = V[e1]
    c = V[e2]
    h1 = H[e1]
    h2 = H[e2]
    f0 = 3 * n_slots  # (b, c, r)
    g0 = f0 + 3  # (c, a, r)
    V[e2] = r
    _write_triangle(V, f0, b, c, r)
    _write_triangle(V, g0, c, a, r)
    _link(H, f0, h1)
    _link(H, g0, h2)
    _link(H, e1, f0 + 2)
    _link(H, e2, g0 + 1)
    _link(H, f0 + 1, g0 + 2)
    return e0, f0, g0


@nb.njit(cache=True)
def _split_edge(V, H, e, r, n_slots):
    """Split the edge of corner e (u -> v) at point r on it, and both triangles beside it.

    (u, v, w) becomes (r, v, w) + (u, r, w); the twin (v, u, z) becomes (r, u, z) +
    (v, r, z). Uses slots e//3, H[e]//3, n_slots, n_slots + 1. Returns the four corners
    opposite r.
    """
    b = H[e]
    en = _next(e)
    ep = _prev(e)
    bn = _next(b)
    bp = _prev(b)
    u = V[e]
    v = V[en]
    w = V[ep]
    z = V[bp]
    hep = H[ep]
    hbp = H[bp]
    t3 = 3 * n_slots  # (u, r, w)
    t4 = t3 + 3  # (v, r, z)
    V[e] = r
    V[b] = r
    _write_triangle(V, t3, u, r, w)
    _write_triangle(V, t4, v, r, z)
    _link(H, e, t4)
    _link(H, ep, t3 + 1)
    _link(H, t3, b)
    _link(H, t3 + 2, hep)
    _link(H, bp, t4 + 1)
    _link(H, t4 + 2, hbp)
    return en, t3 + 2, bn, t4 + 2


@nb.njit(cache=True)
def _flip(V, H, a):
    """Flip the edge of corner a; the triangle of a has apex p = V[prev(a)].

    (u, v, p) + (v, u, q) become (p, q, v) in a's slot and (p, u, q) in the twin's slot.
    Returns the twin corner b; the new edges opposite p are a and next(b).
    """
    b = H[a]
    ar = _prev(a)
    bp = _prev(b)
    p = V[ar]
    q = V[bp]
    har = H[ar]
    hbp = H[bp]
    V[a] = q
    V[b] = p
    _link(H, a, hbp)
    _link(H, b, har)
    _link(H, ar, bp)
    return b


# ----------------------------------------------------------------------------- insertion
@nb.njit(cache=True)
def _insert_all(
    xy,
    order,
    V,
    H,
    n_slots,
    dag,
    node_child,
    node_slot,
    leaf,
    n_nodes,
    dup_of,
    counters,
    start,
    seed,
):
    """Insert the points ``order`` one at a time; see the module docstring.

    Returns (status, bad_row, n_slots, n_nodes, node_child, node_slot, start).
    """
    stack = np.empty(64, np.int32)
    n_flips = 0
    t = start
    for i in range(order.shape[0]):
        r = order[i]
        rx = xy[r, 0]
        ry = xy[r, 1]
        # ---- locate
        if dag:
            t = _descend(xy, node_child, node_slot, r)
            kind, c = _classify(xy, V, t, r)
            if kind < 0:
                # never expected (the DAG's regions are exact); search rather than guess
                counters[C_FALLBACKS] += 1
                t = _scan_for(xy, V, n_slots, r)
                if t < 0:
                    return ERR_DAG, r, n_slots, n_nodes, node_child, node_slot, start
                kind, c = _classify(xy, V, t, r)
        else:
            t, kind, c = _walk(xy, V, H, t, r, 4 * n_slots + 64, counters)
            if t < 0:
                counters[C_FALLBACKS] += 1
                t = _scan_for(xy, V, n_slots, r)
                if t < 0:
                    return ERR_WALK, r, n_slots, n_nodes, node_child, node_slot, start
                kind, c = _classify(xy, V, t, r)
        if kind == 2:
            dup_of[r] = V[c]
            counters[C_DUPS] += 1
            continue
        # ---- split
        if dag:
            node_child, node_slot = _grow_nodes(node_child, node_slot, n_nodes + 4)
        if kind == 0:
            e0, f0, g0 = _split_triangle(V, H, t, r, n_slots)
            stack[0] = e0
            stack[1] = f0
            stack[2] = g0
            sp = 3
            counters[C_CREATED] += 3
            if dag:
                old = leaf[t]
                for k in range(3):
                    slot = t if k == 0 else n_slots + k - 1
                    nid = _new_node(V, slot, node_child, node_slot, leaf, n_nodes)
                    node_child[LINK * old + k] = nid
                    n_nodes += 1
                node_child[LINK * old + 3] = r
        else:
            tb = _tri(H[c])
            old_a = leaf[t] if dag else 0
            old_b = leaf[tb] if dag else 0
            c0, c1, c2, c3 = _split_edge(V, H, c, r, n_slots)
            stack[0] = c0
            stack[1] = c1
            stack[2] = c2
            stack[3] = c3
            sp = 4
            counters[C_CREATED] += 4
            if dag:
                na = _new_node(V, t, node_child, node_slot, leaf, n_nodes)
                n3 = _new_node(V, n_slots, node_child, node_slot, leaf, n_nodes + 1)
                nb_ = _new_node(V, tb, node_child, node_slot, leaf, n_nodes + 2)
                n4 = _new_node(V, n_slots + 1, node_child, node_slot, leaf, n_nodes + 3)
                # (r, v, w) lies right of r -> w, (r, u, z) right of r -> z
                _set_two_children(node_child, old_a, na, n3, V[3 * n_slots + 2], r)
                _set_two_children(node_child, old_b, nb_, n4, V[3 * n_slots + 5], r)
                n_nodes += 4
        n_slots += 2
        # ---- legalize (explicit stack instead of recursion)
        while sp > 0:
            sp -= 1
            a = stack[sp]
            b = H[a]
            if b < 0:
                continue
            if not _is_illegal(xy, V[a], V[_next(a)], r, V[_prev(b)], rx, ry):
                continue
            ta = _tri(a)
            tb = _tri(b)
            _flip(V, H, a)
            n_flips += 1
            if dag:
                node_child, node_slot = _grow_nodes(node_child, node_slot, n_nodes + 2)
                old_a = leaf[ta]
                old_b = leaf[tb]
                na = _new_node(V, ta, node_child, node_slot, leaf, n_nodes)
                nb_ = _new_node(V, tb, node_child, node_slot, leaf, n_nodes + 1)
                # (p, q, v) lies left of p -> q; after the flip V[b] = p and V[a] = q
                _set_two_children(node_child, old_a, na, nb_, V[b], V[a])
                _set_two_children(node_child, old_b, na, nb_, V[b], V[a])
                n_nodes += 2
            if sp + 2 > stack.shape[0]:
                stack = _grow_int32(stack, sp + 2)
            stack[sp] = a
            stack[sp + 1] = _next(b)
            sp += 2
        start = t
    counters[C_NODES] = n_nodes
    counters[C_FLIPS] += n_flips
    counters[C_CREATED] += 2 * n_flips
    return OK, -1, n_slots, n_nodes, node_child, node_slot, start


# ----------------------------------------------------------------------------- finishing
@nb.njit(cache=True, inline="always")
def _swapped_corner(h, i, j):
    """Corner h after slots i and j exchange contents."""
    if h < 0:
        return h
    t = _tri(h)
    if t == i:
        return h + 3 * (j - i)
    if t == j:
        return h + 3 * (i - j)
    return h


@nb.njit(cache=True)
def _swap_slots(V, H, i, j, leaf, dag):
    """Exchange the contents of triangle slots i and j, keeping all twin links valid."""
    if i == j:
        return
    # where each twin lives after the swap (a twin inside i or j moves with it)
    hi0 = _swapped_corner(H[3 * i], i, j)
    hi1 = _swapped_corner(H[3 * i + 1], i, j)
    hi2 = _swapped_corner(H[3 * i + 2], i, j)
    hj0 = _swapped_corner(H[3 * j], i, j)
    hj1 = _swapped_corner(H[3 * j + 1], i, j)
    hj2 = _swapped_corner(H[3 * j + 2], i, j)
    for k in range(3):
        vi = V[3 * i + k]
        V[3 * i + k] = V[3 * j + k]
        V[3 * j + k] = vi
    H[3 * j], H[3 * j + 1], H[3 * j + 2] = hi0, hi1, hi2
    H[3 * i], H[3 * i + 1], H[3 * i + 2] = hj0, hj1, hj2
    for k, h in ((0, hi0), (1, hi1), (2, hi2)):
        if h >= 0:
            H[h] = 3 * j + k
    for k, h in ((0, hj0), (1, hj1), (2, hj2)):
        if h >= 0:
            H[h] = 3 * i + k
    if dag:
        li = leaf[i]
        leaf[i] = leaf[j]
        leaf[j] = li


@nb.njit(cache=True)
def _partition_real_first(V, H, n_slots, leaf, dag, node_slot):
    """Move triangles with only real vertices to slots [0, m); return m.

    Triangles touching p-1 or p-2 are few (they wrap the hull), so this is one scan to
    count them and a few swaps to move them past the real ones.
    """
    n_sym = 0
    for t in range(n_slots):
        if V[3 * t] < 0 or V[3 * t + 1] < 0 or V[3 * t + 2] < 0:
            n_sym += 1
    m = n_slots - n_sym
    j = m  # next slot at or after m to inspect
    for i in range(m):
        if V[3 * i] >= 0 and V[3 * i + 1] >= 0 and V[3 * i + 2] >= 0:
            continue
        # slot i (symbolic) must go out; find a real slot beyond m to bring in
        while V[3 * j] < 0 or V[3 * j + 1] < 0 or V[3 * j + 2] < 0:
            j += 1
        _swap_slots(V, H, i, j, leaf, dag)
        j += 1
    if dag:
        for t in range(n_slots):
            node_slot[leaf[t]] = t
    return m


@nb.njit(cache=True)
def _renumber(V, n_corners, node_child, n_nodes, new_id):
    """Replace every real vertex id v in the mesh and the DAG by ``new_id[v]``."""
    for c in range(n_corners):
        v = V[c]
        if v >= 0:
            V[c] = new_id[v]
    for k in range(n_nodes):
        for j in range(3, LINK):
            v = node_child[LINK * k + j]
            if v >= 0:
                node_child[LINK * k + j] = new_id[v]


@nb.njit(cache=True)
def _resolve_duplicates(V, n_corners, dup_of, node_child, n_nodes):
    """Keep the first input row of each XY group; return duplicates[row] -> kept row.

    ``dup_of[r]`` is the vertex r was found equal to (or -1). The mesh corners (and DAG
    nodes) are renumbered to the kept rows, and ``dup_of`` is normalised to point at them.
    """
    n = dup_of.shape[0]
    keep = np.arange(n).astype(np.int32)
    for r in range(n):
        g = dup_of[r]
        if g >= 0 and r < keep[g]:
            keep[g] = r
    changed = False
    for r in range(n):
        if keep[r] != r:
            changed = True
            break
    if changed:
        _renumber(V, n_corners, node_child, n_nodes, keep)
    out = np.empty(n, np.int32)
    for r in range(n):
        g = dup_of[r]
        root = r if g < 0 else g
        out[r] = keep[root]
    # normalise: every merged row now points straight at the row kept (a mesh vertex)
    for r in range(n):
        dup_of[r] = -1 if out[r] == r else out[r]
    return out


@nb.njit(cache=True)
def _neighbors(H, m):
    """(m, 3) triangle across the edge opposite each vertex; -1 on the hull."""
    nb_ = np.empty((m, 3), np.int32)
    for t in range(m):
        for k in range(3):
            h = H[3 * t + (k + 1) % 3]
            s = h // 3 if h >= 0 else -1
            nb_[t, k] = s if s < m else -1
    return nb_


@nb.njit(cache=True)
def _hull_cycle(triangles, neighbors):
    """Hull vertices in CCW order, starting at the smallest index on the hull."""
    m = triangles.shape[0]
    n = 0
    for t in range(m):
        for k in range(3):
            n = max(n, triangles[t, k] + 1)
    nxt = np.full(n, -1, np.int32)
    count = 0
    first = n
    for t in range(m):
        for k in range(3):
            if neighbors[t, k] < 0:
                a = triangles[t, (k + 1) % 3]
                nxt[a] = triangles[t, (k + 2) % 3]
                count += 1
                first = min(first, a)
    out = np.empty(count, np.int32)
    v = first
    for i in range(count):
        out[i] = v
        v = nxt[v]
        if v < 0:
            return out[: i + 1]
    return out


def hull_cycle(triangles, neighbors):
    return _hull_cycle(triangles, neighbors)


# ----------------------------------------------------------------------------- queries
@nb.njit(cache=True)
def _locate_many(xy, tri, nbr, qx, qy):
    m = tri.shape[0]
    out = np.full(qx.shape[0], -1, np.int64)
    t = 0
    rng = 2463534242
    limit = 4 * m + 64
    for i in range(qx.shape[0]):
        px = qx[i]
        py = qy[i]
        if not (np.isfinite(px) and np.isfinite(py)):
            continue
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


def locate_many(points, triangles, neighbors, qx, qy):
    if triangles.shape[0] == 0:
        return np.full(qx.shape[0], -1, np.int64)
    return _locate_many(points, triangles, neighbors, qx, qy)


# ----------------------------------------------------------------------------- driver
class MeshState:
    """Everything needed to continue inserting into a finished triangulation."""

    def __init__(
        self, V, H, n_slots, m, p0, dag, node_child, node_slot, leaf, n_nodes, dup_of, start
    ):
        self.V, self.H, self.n_slots, self.m, self.p0 = V, H, n_slots, m, p0
        self.dag = dag
        self.node_child, self.node_slot, self.leaf = node_child, node_slot, leaf
        self.n_nodes, self.dup_of, self.start = n_nodes, dup_of, start


@nb.njit(cache=True)
def _gather_rows(xy, rows):
    out = np.empty((rows.shape[0], 2), np.float64)
    for i in range(rows.shape[0]):
        out[i, 0] = xy[rows[i], 0]
        out[i, 1] = xy[rows[i], 1]
    return out


@nb.njit(cache=True)
def first_non_finite_row(xy):
    """Index of the first row of an (n, 2) array holding NaN or inf, or -1."""
    for i in range(xy.shape[0]):
        if not (np.isfinite(xy[i, 0]) and np.isfinite(xy[i, 1])):
            return i
    return -1


def _lex_max_row(xy: np.ndarray) -> int:
    """Row of the lexicographically highest point (largest y, ties: largest x, first row)."""
    ymax = xy[:, 1].max()
    rows = np.flatnonzero(xy[:, 1] == ymax)
    return int(rows[np.argmax(xy[rows, 0])])


def _empty_dag():
    e = np.empty(0, np.int32)
    return e, e, e


MAX_POINTS = (2**31 - 1) // 6 - 1  # corners (3 per slot, 2n+1 slots) fit in int32
MAX_DAG_POINTS = (2**31 - 1) // 16  # DAG node ids (about 9n expected) fit in int32


def _fresh_state(xy, dag):
    n = xy.shape[0]
    if n > MAX_POINTS:
        raise ValueError(
            f"{n} points is more than the {MAX_POINTS} a triangulation can "
            "index with int32; split the input into tiles"
        )
    if dag and n > MAX_DAG_POINTS:
        raise ValueError(
            f"{n} points is more than the {MAX_DAG_POINTS} the history DAG can "
            "number with int32; use locate='walk'"
        )
    p0 = _lex_max_row(xy)
    cap = 2 * n + 1
    V = np.empty(3 * cap, np.int32)
    H = np.empty(3 * cap, np.int32)  # every corner's twin is written when it is made
    V[0], V[1], V[2] = p0, P_MINUS_2, P_MINUS_1
    H[0], H[1], H[2] = -1, -1, -1
    if dag:
        node_cap = 9 * n + 16
        node_child = np.full(LINK * node_cap, -1, np.int32)
        node_slot = np.empty(node_cap, np.int32)
        leaf = np.empty(cap, np.int32)
        node_child[NODE_V : NODE_V + 3] = V[:3]
        node_slot[0] = 0
        leaf[0] = 0
        n_nodes = 1
    else:
        node_child, node_slot, leaf = _empty_dag()
        n_nodes = 0
    dup_of = np.full(n, -1, np.int32)
    return MeshState(V, H, 1, 0, p0, dag, node_child, node_slot, leaf, n_nodes, dup_of, 0)


def _extend_state(state: MeshState, n_total: int):
    """Make room in an existing state for points up to ``n_total`` rows."""
    n_old = state.dup_of.shape[0]
    add = n_total - n_old
    if n_total > MAX_POINTS:
        raise ValueError(
            f"{n_total} points is more than the {MAX_POINTS} a triangulation "
            "can index with int32; split the input into tiles"
        )
    cap = state.n_slots + 2 * add
    V = np.empty(3 * cap, np.int32)
    H = np.full(3 * cap, -1, np.int32)
    V[: 3 * state.n_slots] = state.V[: 3 * state.n_slots]
    H[: 3 * state.n_slots] = state.H[: 3 * state.n_slots]
    state.V, state.H = V, H
    if state.dag:
        leaf = np.empty(cap, np.int32)
        leaf[: state.n_slots] = state.leaf[: state.n_slots]
        state.leaf = leaf
    state.dup_of = np.concatenate([state.dup_of, np.full(add, -1, np.int32)])


@nb.njit(cache=True)
def _to_input_ids(V, n_corners, perm, dup_int, dup_ext, node_child, n_nodes):
    """Map internal vertex ids (positions in insertion order) back to input rows."""
    _renumber(V, n_corners, node_child, n_nodes, perm)
    for r in range(dup_int.shape[0]):
        g = dup_int[r]
        if g >= 0:
            dup_ext[perm[r]] = perm[g]


def delaunay(xy: np.ndarray, dag: bool, seed: int, existing=None):
    """Build (or, with ``existing``, extend) the triangulation of ``xy``.

    A fresh build renumbers the points in insertion order first (so that points close in
    the plane are close in memory: the BRIO/Hilbert order then keeps the coordinate reads
    cache-friendly) and maps the result back to input rows at the end. An extension keeps
    input rows throughout.

    Returns a namespace with triangles (m, 3) int32 (a read-only view of the mesh),
    duplicates (n,) int32, stats (dict) and state (:class:`MeshState`).
    """
    n = xy.shape[0]
    state = getattr(existing, "_state", None)
    if state is not None and not _lex_less_py(xy, state.p0, n):
        state = None  # a new point is above p0: the outer triangle must be rebuilt
    counters = np.zeros(N_COUNTERS, np.int64)
    if state is None:
        n_old = 0
        state = _fresh_state(xy, dag)
        rows = np.delete(np.arange(n, dtype=np.int32), state.p0)
        order = random_order(rows, seed) if dag else brio_order(xy, rows, seed)
        del rows
        perm = np.concatenate([np.array([state.p0], np.int32), order])
        del order
        work_xy = _gather_rows(xy, perm)  # internal id i is input row perm[i]
        seq = np.arange(1, n, dtype=np.int32)
        state.V[0] = 0  # p0 is internal id 0
        if dag:
            state.node_child[NODE_V] = 0
        dup_int = state.dup_of
        counters[C_CREATED] = 1  # the outer triangle p0 p-1 p-2
    else:
        n_old = state.dup_of.shape[0]
        _extend_state(state, n)
        rows = np.arange(n_old, n, dtype=np.int32)
        seq = random_order(rows, seed) if dag else brio_order(xy, rows, seed)
        del rows
        perm = None
        work_xy = xy
        dup_int = state.dup_of
    status, bad, n_slots, n_nodes, node_child, node_slot, start = _insert_all(
        work_xy,
        seq,
        state.V,
        state.H,
        state.n_slots,
        dag,
        state.node_child,
        state.node_slot,
        state.leaf,
        state.n_nodes,
        dup_int,
        counters,
        state.start,
        seed,
    )
    del seq
    if status != OK:
        what = "walk" if status == ERR_WALK else "history DAG descent"
        row = bad if perm is None else int(perm[bad])
        raise RuntimeError(
            f"internal error: point location ({what}) failed for row {row}; "
            "please report this input"
        )
    state.n_slots, state.n_nodes = n_slots, n_nodes
    state.node_child, state.node_slot = node_child, node_slot
    if perm is not None:
        del work_xy
        dup_ext = np.full(n, -1, np.int32)
        _to_input_ids(state.V, 3 * n_slots, perm, dup_int, dup_ext, state.node_child, n_nodes)
        state.dup_of = dup_ext
        del perm
    m = _partition_real_first(state.V, state.H, n_slots, state.leaf, dag, state.node_slot)
    state.m = m
    state.start = 0 if dag else min(start, n_slots - 1)
    duplicates = _resolve_duplicates(state.V, 3 * n_slots, state.dup_of, state.node_child, n_nodes)
    triangles = state.V[: 3 * m].reshape(m, 3)
    triangles.flags.writeable = False
    stats = {"triangles_created": int(counters[C_CREATED]), "flips": int(counters[C_FLIPS])}
    stats["locate_fallbacks"] = int(counters[C_FALLBACKS])
    if dag:
        stats["dag_nodes"] = int(n_nodes)
    else:
        stats["walk_steps"] = int(counters[C_STEPS])
    if n_old:
        # counters accumulate over the build and every later insert()
        for k in ("triangles_created", "flips", "walk_steps", "locate_fallbacks"):
            if k in stats:
                stats[k] += existing.stats.get(k, 0)
    return SimpleNamespace(triangles=triangles, duplicates=duplicates, stats=stats, state=state)


def neighbors_of(state: MeshState) -> np.ndarray:
    nb_ = _neighbors(state.H, state.m)
    nb_.flags.writeable = False
    return nb_


def _lex_less_py(xy, p0, n):
    """True if every row of xy is lexicographically <= row p0 (p0 still bounds them)."""
    y0, x0 = xy[p0, 1], xy[p0, 0]
    ys, xs = xy[:, 1], xy[:, 0]
    return not bool(np.any((ys > y0) | ((ys == y0) & (xs > x0))))
