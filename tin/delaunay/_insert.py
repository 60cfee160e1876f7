"""Inserting the points: split the triangle found, then legalize by flipping.

Seed steps: *point g lies inside a triangle* - draw edges to its three vertices
(:func:`_split_triangle`, 1 -> 3); *g falls on an edge* - connect it to the opposite
vertices of the two triangles sharing the edge (:func:`_split_edge`, 2 -> 4); then
*legalize the edges recursively by flipping* (:func:`_legalize`, :func:`_flip`) until no
illegal edge is left (Lemma 1: every edge created is Delaunay). The loop of
:func:`_make_insert_loop` runs these steps for each point in turn, after locating it
(:mod:`._locate`), and keeps the history DAG up to date (:mod:`._dag`) in dag mode.

Corners and half-edges are those of :mod:`._mesh`: corner c is the half-edge
``V[c] -> V[_next(c)]`` and ``H[c]`` its twin. In the diagrams each corner's label sits
inside its triangle, beside the half-edge it names.

Speed (numba): the helpers the loop calls per point take arrays and return only integers.
Helpers numba inlines (``inline="always"``) are only the ones without array results, and
the locate step is spelled out in the loop (:func:`_make_insert_loop`) with direct calls:
an inlined ``_locate`` helper (or helpers returning the grown stack/DAG) cost 10-25 % in walk mode
through the reference counting of the arrays passed in and out.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._counters import C_CREATED, C_FLIPS
from tin.delaunay._dag import (
    DagArrays,
    _dag_flip,
    _dag_split_edge,
    _dag_split_triangle,
    _grow_dag,
    prefetch,
)
from tin.delaunay._grid import NO_FRAME, NO_GRID, _cell_xy
from tin.delaunay._locate import (
    INSIDE,
    ON_VERTEX,
    OUTSIDE,
    _classify,
    _descend_ahead,
    _locate_by_scan,
    _walk,
)
from tin.delaunay._mesh import _grow_int32, _link, _next, _prev, _tri, _write_triangle
from tin.delaunay._symbolic import _is_illegal

# Status codes returned by the insertion loop.
OK = 0
ERR_WALK = 1  # a walk and the exhaustive fallback both failed to locate a point
ERR_DAG = 2  # a DAG descent and the exhaustive fallback both failed to locate a point
LOOKAHEAD = 16  # dag mode: descents of this many points run interleaved (_descend_ahead)


@nb.njit(cache=True, inline="always")
def _split_triangle(V, H, t, r, n_slots, stack):
    r"""Split slot t = (a, b, c) at interior point r into (a, b, r), (b, c, r), (c, a, r)::

                    c                                    c
                   / \                                  /|\
                  /   \                                / | \
             e2  /     \  e1                      g0  /  |  \  f0
                /       \                            / g | f \
               /    t    \          ==>             /  _-r-_  \
              /           \                        / _-  t  -_ \
             a-------------b                      a-------------b
                   e0                                    e0

    Slot t keeps (a, b, r); new slots n_slots = f = (b, c, r), n_slots + 1 = g =
    (c, a, r). Writes the three corners opposite r (e0, f0, g0) to ``stack[0:3]``.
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
    stack[0] = e0
    stack[1] = f0
    stack[2] = g0


@nb.njit(cache=True, inline="always")
def _split_edge(V, H, e, r, n_slots, stack):
    r"""Split the edge of corner e (u -> v) at point r on it, and both triangles beside it::

                   v                                     v
                  /|\                                   /|\
                 / | \                                 / | \
            en  /  |  \  bp                       en  / e|t4 \  t4+2
               /  e|b  \                             /   |   \
              w    |    z         ==>               w----r----z
               \   |   /                             \   |   /
            ep  \  |  /  bn                     t3+2  \ t3|b /  bn
                 \ | /                                 \ | /
                  \|/                                   \|/
                   u                                     u

    e's slot (u, v, w) becomes (r, v, w) and the new slot n_slots = t3 = (u, r, w); the
    twin b's slot (v, u, z) becomes (r, u, z) and the new slot n_slots + 1 = t4 =
    (v, r, z). Writes the four corners opposite r (en, t3+2, bn, t4+2) to ``stack[0:4]``.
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
    stack[0] = en
    stack[1] = t3 + 2
    stack[2] = bn
    stack[3] = t4 + 2


@nb.njit(cache=True)
def _flip(V, H, a):
    r"""Flip the edge of corner a (u -> v, twin b) whose triangle has apex p = V[prev(a)]::

                   v                                     v
                  /|\                                   / \
             an  / | \  bp                         an  /   \  a
                /  |  \                               /     \
               p  a|b  q            ==>              p--ar---q
                \  |  /                               \--bp-/
             ar  \ | /  bn                         b   \   /  bn
                  \|/                                   \ /
                   u                                     u

    (u, v, p) + (v, u, q) become (q, v, p) in a's slot and (p, u, q) in b's slot. The new
    edges opposite p are a and next(b).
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


@nb.njit(cache=True)
def _prefetch_beyond(V, H, leaf, a):
    """Ask for what testing (and flipping) the edge of corner a reads beyond it: the
    twin triangle's corners and twins and its DAG leaf (a hint: see :func:`prefetch`).

    In dag mode the points go in in random order, so the triangle beyond an edge is
    rarely in cache; asking for all the edges on the stack at once lets their misses
    overlap instead of waiting for one after the other. Not ``inline="always"``: numba
    would inline it into the walk loop's :func:`_legalize` before dropping the dag
    branches: about 2 s more of the main pipeline's cold compile (measured).
    """
    b = H[a]
    if b >= 0:
        prefetch(V, _prev(b))
        prefetch(H, _prev(b))
        prefetch(leaf, _tri(b))


@nb.njit(cache=True, inline="always")
def _legalize(xy, V, H, r, stack, sp, use_dag, dag, n_nodes):
    """Flip every illegal edge around the new point r, the seed's recursive LegalizeEdge.

    ``stack[0:sp]`` holds the edges opposite r left by the split; each flip replaces one
    by the two edges beyond it (an explicit stack instead of recursion). Returns (sp,
    n_nodes, flips): sp > 0 means it stopped because ``stack`` or the DAG had no room for
    one more flip - grow them and call again.
    """
    rx = xy[r, 0]
    ry = xy[r, 1]
    flips = 0
    node_room = dag[1].shape[0]
    if use_dag:
        for j in range(sp):
            _prefetch_beyond(V, H, dag[2], stack[j])
    while sp > 0:
        sp -= 1
        a = stack[sp]
        b = H[a]
        if b < 0:
            continue
        if not _is_illegal(xy, V[a], V[_next(a)], r, V[_prev(b)], rx, ry):
            continue
        # room is checked only before a flip (most edges tested are legal): if there is
        # none, leave a on the stack (unflipped) for the caller to grow and call again
        if sp + 2 > stack.shape[0] or (use_dag and n_nodes + 2 > node_room):
            return sp + 1, n_nodes, flips
        _flip(V, H, a)
        flips += 1
        if use_dag:
            n_nodes = _dag_flip(dag, n_nodes, V, a, b)
        stack[sp] = a
        stack[sp + 1] = _next(b)
        sp += 2
        if use_dag:
            _prefetch_beyond(V, H, dag[2], a)
            _prefetch_beyond(V, H, dag[2], _next(b))
    return sp, n_nodes, flips


@nb.njit(cache=True)
def _rename_vertex(V, H, c, r):
    """Rename the vertex at corner c to r (a point with the same XY) in all its corners.

    A duplicate's group keeps its first row; when ``insert()`` adds a batch whose rows
    meet in an order other than their own, the vertex already in the mesh takes the
    smaller row. Only the star of the vertex changes (O(degree)); the DAG keeps the old
    id, which has the same coordinates, and legality never compares real ids.
    """
    first = c
    while c >= 0:  # counter-clockwise around the vertex
        V[c] = r
        c = H[_prev(c)]
        if c == first:
            return
    c = H[first]  # hit the outer boundary (p0 only): go clockwise from the start too
    while c >= 0:
        c = _next(c)
        V[c] = r
        c = H[c]


def _make_insert_loop(use_dag):
    """The insertion loop of one locate mode, compiled for it alone.

    ``use_dag`` is a constant of the closure, so numba drops the branches of the other
    mode before typing them: the walk loop never compiles the DAG descent or the DAG
    updates (and the DAG loop never compiles the walk). One signature each. The loop is
    written in the closure itself, not in an ``inline="always"`` helper taking
    ``use_dag``: numba copies an inlined function's IR block by block, each copy with the
    whole variable scope, which cost about 2 s of the main pipeline's cold compile
    (measured) for a body this size.
    """

    @nb.njit(cache=True)
    def insert_loop(
        xy, order, V, H, n_slots, dag, n_nodes, dup_of, counters, start, walk_from, grid, frame
    ):
        """Insert the points ``order`` one at a time: locate, split, legalize.

        ``V``, ``H`` (with room for two more slots per point), ``dag`` (see :mod:`._dag`;
        ``use_dag``, the factory's argument, says whether it is kept and used to locate)
        and ``counters`` are updated in place; a point equal to a vertex v is not
        inserted but recorded as ``dup_of[r] = v`` (or, if r < v, v is renamed r and
        ``dup_of[v] = r``: a group keeps its first row). The walk of walk mode starts
        from slot ``walk_from``; with a ``grid`` of walk starts (:mod:`._grid`; empty for
        none, as in a fresh build) a point whose cell is not the previous point's or next
        to it starts from its cell's slot instead, and each point's slot is recorded in
        its cell.

        Returns (status, bad_point, n_slots, n_nodes, dag, start, walk_from): ``dag`` may
        have been grown; ``start`` is the slot of the last point inserted (``start`` as
        given if none was: all duplicates), where a later ``insert()`` starts;
        ``walk_from`` is the slot the next walk of this run starts from (the last
        point's, duplicate or not). Calling the loop on consecutive slices of ``order``,
        each with the ``start`` and ``walk_from`` the previous one returned, gives the
        same mesh and counters as one call (the explicit stack is empty between points,
        the flips are summed per call).
        """
        stack = np.empty(64, np.int32)
        n_flips = 0
        t = walk_from
        use_grid = not use_dag and grid.shape[0] > 0
        if use_dag:  # (pruned from the walk loop, which compiles no more than before)
            ahead = np.zeros(LOOKAHEAD, np.int32)  # the nodes the next descents reached
            next_node = 0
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
            if use_dag:
                t = _descend_ahead(xy, dag[0], dag[1], order, i, ahead)
                ahead[i % LOOKAHEAD] = 0  # now point i + LOOKAHEAD's: it starts at the root
                # the node point i + 1's descent reached, most often its leaf already: ask
                # for its slot now and for the slot's corners after the split (hints only)
                next_node = ahead[(i + 1) % LOOKAHEAD]
                prefetch(dag[1], next_node)
                kind, c = _classify(xy, V, t, r)
            else:
                t, kind, c = _walk(xy, V, H, t, r, 4 * n_slots + 64, counters)
            if kind == OUTSIDE:
                t, kind, c = _locate_by_scan(xy, V, n_slots, r, counters)
                if t < 0:
                    return ERR_DAG if use_dag else ERR_WALK, r, n_slots, n_nodes, dag, start, t
            if use_grid:
                grid[cell] = t  # a slot at r (after the split too: it keeps a corner at r)
            if kind == ON_VERTEX:
                g = V[c]
                if r < g:  # only in an insert(): a new vertex meets an earlier row of the batch
                    _rename_vertex(V, H, c, r)
                    dup_of[g] = r
                else:
                    dup_of[r] = g
                continue
            if use_dag and n_nodes + 4 > dag[1].shape[0]:
                dag = _grow_dag(dag, n_nodes + 4)
            if kind == INSIDE:
                _split_triangle(V, H, t, r, n_slots, stack)
                sp = 3
                counters[C_CREATED] += 3
                if use_dag:
                    n_nodes = _dag_split_triangle(dag, n_nodes, V, t, r, n_slots)
            else:
                tb = _tri(H[c])  # the twin's slot, read before the split rewrites H[c]
                _split_edge(V, H, c, r, n_slots, stack)
                sp = 4
                counters[C_CREATED] += 4
                if use_dag:
                    n_nodes = _dag_split_edge(dag, n_nodes, V, t, tb, r, n_slots)
            n_slots += 2
            if use_dag:
                s_next = 3 * dag[1][next_node]
                prefetch(V, s_next)
                prefetch(V, s_next + 2)
                prefetch(H, s_next)
                prefetch(H, s_next + 2)
            while True:
                sp, n_nodes, flips = _legalize(xy, V, H, r, stack, sp, use_dag, dag, n_nodes)
                n_flips += flips
                if sp == 0:
                    break
                # no room for the next flip (rare): grow, carry on
                stack = _grow_int32(stack, sp + 1)
                if use_dag:
                    dag = _grow_dag(dag, n_nodes + 2)
            start = t
        counters[C_FLIPS] += n_flips
        counters[C_CREATED] += 2 * n_flips
        return OK, -1, n_slots, n_nodes, dag, start, t

    return insert_loop


_insert_walk = _make_insert_loop(False)
_insert_dag = _make_insert_loop(True)


def insert_points(
    xy: np.ndarray,
    order: np.ndarray,
    V: np.ndarray,
    H: np.ndarray,
    n_slots: int,
    use_dag: bool,
    dag: DagArrays,
    n_nodes: int,
    dup_of: np.ndarray,
    counters: np.ndarray,
    start: int,
    walk_from: int,
) -> tuple[int, int, int, int, DagArrays, int, int]:
    """The insertion loop (:func:`_make_insert_loop`) of a fresh build, called from
    Python: only the loop of ``use_dag``'s mode is compiled (the arguments and the
    result as there; no grid)."""
    loop = _insert_dag if use_dag else _insert_walk
    result: tuple[int, int, int, int, DagArrays, int, int] = loop(
        xy,
        order,
        V,
        H,
        n_slots,
        dag,
        n_nodes,
        dup_of,
        counters,
        start,
        walk_from,
        NO_GRID,
        NO_FRAME,
    )
    return result
