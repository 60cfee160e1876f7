"""Finishing a triangulation: drop the outer triangle, map ids back, merge duplicates.

Seed step: after the last insertion, *the triangles with p-1 or p-2 are discarded* -
:func:`_partition_real_first` moves the triangles with only real vertices to the front
slots, so that ``V[:3m]`` is the triangulation of the input. Then the vertex ids are
mapped back to input rows (:func:`_to_input_ids`), exact duplicates are merged into the
first row of their group (:func:`_resolve_duplicates`), and the neighbour table and the
convex hull are read off the half-edges (:func:`_fill_neighbors`, :func:`hull_cycle`).

After an ``insert()`` the same steps run on what the insertion changed only
(:func:`_partition_real_first` from the previous m, :func:`_resolve_new_duplicates`,
:func:`_update_neighbors`), so that one inserted point costs O(1) expected, not O(n).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._dag import FIRST_VERTEX_FIELD, NODE_SIZE
from tin.delaunay._grid import grid_start
from tin.delaunay._locate import ON_VERTEX, _walk
from tin.delaunay._mesh import _prev, _tri


@nb.njit(cache=True, inline="always")
def _is_real(V, t):
    """True if triangle slot t has no symbolic vertex."""
    return V[3 * t] >= 0 and V[3 * t + 1] >= 0 and V[3 * t + 2] >= 0


@nb.njit(cache=True)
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
def _swap_slots(V, H, i, j, leaf, use_dag, S):
    """Exchange the contents of triangle slots i and j, keeping all twin links valid.

    ``S`` is the per-corner constraint array of a constrained mesh (:mod:`._constrain`),
    swapped along with ``V``; an empty array for an unconstrained mesh.

    Loops rather than six spelled-out corners and an inlined :func:`_swapped_corner`
    (half the cold compile, the same writes): a twin inside slot i or j moves with it,
    and every twin then points back at the corner's new place (a twin inside i or j
    already does, twins being symmetric).
    """
    if i == j:
        return
    for k in range(3):
        ci = 3 * i + k
        cj = 3 * j + k
        hi = _swapped_corner(H[ci], i, j)
        H[ci] = _swapped_corner(H[cj], i, j)
        H[cj] = hi
        vi = V[ci]
        V[ci] = V[cj]
        V[cj] = vi
    if S.shape[0] > 0:
        for k in range(3):
            oi = S[3 * i + k]
            S[3 * i + k] = S[3 * j + k]
            S[3 * j + k] = oi
    for k in range(6):
        c = 3 * j + k if k < 3 else 3 * i + k - 3
        h = H[c]
        if h >= 0:
            H[h] = c
    if use_dag:
        li = leaf[i]
        leaf[i] = leaf[j]
        leaf[j] = li


@nb.njit(cache=True)
def _partition_real_first(V, H, lo, n_slots, use_dag, dag, S):
    """Move triangles with only real vertices to slots [0, m); return m.

    ``S``: the per-corner constraints of a constrained mesh, moved with the slots (an
    empty array for none).

    Slots [0, lo) must hold real triangles already (0 for a fresh build; the previous m
    after an ``insert()``: a real triangle stays real through splits and flips, see
    :mod:`tin.delaunay._extend`), so only [lo, n_slots) is scanned.
    Triangles touching p-1 or p-2 are few (they wrap the hull), so this is one scan to
    count them and a few swaps to move them past the real ones. The DAG's slot links
    follow the moves.
    """
    n_sym = 0
    for t in range(lo, n_slots):
        if not _is_real(V, t):
            n_sym += 1
    m = n_slots - n_sym
    leaf = dag[2]
    j = m  # next slot at or after m to inspect
    for i in range(lo, m):
        if _is_real(V, i):
            continue
        # slot i (symbolic) must go out; find a real slot beyond m to bring in
        while not _is_real(V, j):
            j += 1
        _swap_slots(V, H, i, j, leaf, use_dag, S)
        j += 1
    if use_dag:
        node_slot = dag[1]
        for t in range(lo, n_slots):
            node_slot[leaf[t]] = t
    return m


@nb.njit(cache=True)
def _renumber(V, n_corners, nodes, n_nodes, new_id):
    """Replace every real vertex id v in the mesh and the DAG by ``new_id[v]``."""
    for c in range(n_corners):
        v = V[c]
        if v >= 0:
            V[c] = new_id[v]
    for k in range(n_nodes):
        for j in range(FIRST_VERTEX_FIELD, NODE_SIZE):
            v = nodes[NODE_SIZE * k + j]
            if v >= 0:
                nodes[NODE_SIZE * k + j] = new_id[v]


@nb.njit(cache=True)
def _to_input_ids(V, n_corners, perm, dup_int, dup_ext, nodes, n_nodes):
    """Map internal vertex ids (positions in insertion order) back to input rows.

    Internal id i is input row ``perm[i]``; ``dup_int`` (internal ids) is translated into
    ``dup_ext`` (input rows).
    """
    _renumber(V, n_corners, nodes, n_nodes, perm)
    for r in range(dup_int.shape[0]):
        g = dup_int[r]
        if g >= 0:
            dup_ext[perm[r]] = perm[g]


@nb.njit(cache=True)
def _resolve_duplicates(V, n_corners, dup_of, nodes, n_nodes, out):
    """Keep the first input row of each XY group; write ``out[row]`` = the row kept.

    ``dup_of[r]`` is the vertex r was found equal to (or -1). The mesh corners (and DAG
    nodes) are renumbered to the kept rows, and ``dup_of`` is normalised to point at them.
    ``out`` has room for at least ``len(dup_of)`` rows.
    """
    n = dup_of.shape[0]
    keep = np.empty(n, np.int32)
    for r in range(n):  # np.arange would compile numba's arange for this alone
        keep[r] = r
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
        _renumber(V, n_corners, nodes, n_nodes, keep)
    for r in range(n):
        g = dup_of[r]
        root = r if g < 0 else g
        out[r] = keep[root]
    # normalise: every merged row now points straight at the row kept (a mesh vertex)
    for r in range(n):
        dup_of[r] = -1 if out[r] == r else out[r]


@nb.njit(cache=True)
def _resolve_new_duplicates(dup_of, duplicates, first, n):
    """``duplicates[r]`` for the rows [first, n) an ``insert()`` added; return how many
    of them were merged.

    Rows before ``first`` keep their entries: a kept row stays kept (every new row comes
    after it) and no old vertex is renamed. ``dup_of`` may hold chains (a vertex renamed
    to a smaller duplicate row, see :func:`tin.delaunay._insert._rename_vertex`); they
    are followed to the row kept and compressed, so ``dup_of`` points straight at it.
    """
    for r in range(first, n):
        root = r
        while dup_of[root] >= 0:
            root = dup_of[root]
        x = r
        while dup_of[x] >= 0:  # path compression
            nxt = dup_of[x]
            dup_of[x] = root
            x = nxt
        duplicates[r] = root
    merged = 0
    for r in range(first, n):
        if duplicates[r] != r:
            merged += 1
    return merged


@nb.njit(cache=True, inline="always")
def _neighbor_row(H, m, nbr, t):
    """Write row t of the neighbour table from the twins of slot t (if t is real, < m)."""
    if t < 0 or t >= m:
        return
    for k in range(3):
        h = H[3 * t + (k + 1) % 3]
        s = _tri(h) if h >= 0 else -1
        nbr[t, k] = s if s < m else -1


@nb.njit(cache=True)
def _fill_neighbors(H, m, nbr):
    """Rows [0, m) of ``nbr``: the triangle across the edge opposite each vertex, -1 on
    the hull."""
    for t in range(m):
        _neighbor_row(H, m, nbr, t)


@nb.njit(cache=True)
def _update_neighbors(xy, V, H, m, m_old, nbr, order, dup_of, start, counters, grid, frame):
    """Bring the neighbour table ``nbr`` (right for the mesh before an ``insert()``) up
    to date after the points ``order`` were inserted and the slots partitioned.

    Every slot an insertion rewrote holds, in the end, the point whose insertion wrote it
    last, and every other slot whose twins changed borders such a slot: so the rows to
    rewrite are the stars of the new vertices and their neighbours (plus the new rows
    [m_old, m)). Each star is found by a walk to its vertex from the last one, or from
    the slot ``grid`` (:mod:`._grid`, empty for none) holds for the vertex's cell.
    Returns False if a walk did not end at the vertex (never expected): recompute all
    rows then.
    """
    for t in range(m_old, m):
        _neighbor_row(H, m, nbr, t)
    t = start
    limit = 4 * (V.shape[0] // 3) + 64
    for i in range(order.shape[0]):
        r = order[i]
        if dup_of[r] >= 0:
            continue  # merged into another vertex: not in the mesh
        if grid.shape[0] > 0:
            t = grid_start(grid, frame, xy, r, t)
        t, kind, c = _walk(xy, V, H, t, r, limit, counters)
        if t < 0 or kind != ON_VERTEX or V[c] != r:
            return False
        first = c
        while True:
            s = _tri(c)
            _neighbor_row(H, m, nbr, s)
            for k in range(3):
                h = H[3 * s + k]
                if h >= 0:
                    _neighbor_row(H, m, nbr, _tri(h))
            c = H[_prev(c)]  # the next corner at r, counter-clockwise
            if c < 0:
                return False  # r on the outer boundary: only p0 is, never a new point
            if c == first:
                break
    return True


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


def hull_cycle(triangles: np.ndarray, neighbors: np.ndarray) -> np.ndarray:
    """Hull vertices (int32) in CCW order, starting at the smallest index on the hull."""
    result: np.ndarray = _hull_cycle(triangles, neighbors)
    return result
