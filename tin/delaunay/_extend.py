"""``insert()`` into a finished mesh: the insertion loop and the finishing steps, in one
compiled call.

Seed steps: the same as a fresh build (*locate*, *split*, *legalize*: :mod:`._insert`;
*discard the triangles touching p-1 and p-2*: :mod:`._finish`), run on a mesh that is
already finished, for the new points only. Each step does work in proportion to what
the new points change, never to the mesh size:

* the walk starts near the first point (:mod:`._grid`);
* only slots [m_old, n_slots) are partitioned: a real triangle stays real (a split of a
  real triangle or edge makes real triangles beside it, and a flip needs both triangles
  real or both touching p-1/p-2: an edge of a real triangle with p-1/p-2 beyond it is
  never illegal);
* only the new rows are resolved as duplicates;
* only the stars of the new vertices get new neighbour rows.

One compiled call instead of one per step: at about 10 µs per inserted point, the cost
of entering numba (about 1 µs a call, with this many arrays) matters.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tin.delaunay._finish import (
    _fill_neighbors,
    _partition_real_first,
    _resolve_new_duplicates,
    _update_neighbors,
)
from tin.delaunay._grid import grid_remember, grid_start
from tin.delaunay._insert import OK, _insert_all


@nb.njit(cache=True)
def _extend_all(
    xy,
    order,
    V,
    H,
    n_slots,
    m_old,
    use_dag,
    dag,
    n_nodes,
    dup_of,
    duplicates,
    n_old,
    counters,
    start,
    grid,
    frame,
    neighbors,
    scratch,
):
    """Insert the points ``order`` (rows [n_old, len(xy)) of ``xy``) into the finished
    mesh and finish it again.

    ``V``, ``H`` (room for two more slots per point), ``dag``, ``dup_of``, ``duplicates``
    and ``counters`` as in :func:`tin.delaunay._insert._insert_all`; ``m_old`` is the
    current m. ``grid`` / ``frame`` (:mod:`._grid`; an empty ``grid`` for none) choose
    where the walk starts. ``neighbors`` is the neighbour table to bring up to date
    (0 rows for none); ``scratch`` counters for the walks that find the stars.

    Returns (status, bad_point, n_slots, m, n_nodes, dag, start, merged): ``merged`` new
    rows were merged as duplicates. On a status other than OK the mesh is half-changed.
    """
    if grid.shape[0] > 0:
        start = grid_start(grid, frame, xy, order[0], start)
    status, bad, n_slots, n_nodes, dag, start = _insert_all(
        xy, order, V, H, n_slots, use_dag, dag, n_nodes, dup_of, counters, start
    )
    if status != OK:
        return status, bad, n_slots, m_old, n_nodes, dag, start, 0
    start = min(start, n_slots - 1)
    if grid.shape[0] > 0:
        grid_remember(grid, frame, xy, order[order.shape[0] - 1], start)
    no_flags = np.empty(0, np.int32)  # an unconstrained mesh
    m = _partition_real_first(V, H, m_old, n_slots, use_dag, dag, no_flags)
    merged = _resolve_new_duplicates(dup_of, duplicates, n_old, xy.shape[0])
    if neighbors.shape[0] > 0:
        if 16 * order.shape[0] >= m or not _update_neighbors(
            xy, V, H, m, m_old, neighbors, order, dup_of, start, scratch
        ):
            _fill_neighbors(H, m, neighbors)  # a large batch: all rows
    return status, bad, n_slots, m, n_nodes, dag, start, merged
