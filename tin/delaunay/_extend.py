"""``insert()`` into a finished mesh: the insertion loop and the finishing steps, in one
compiled call.

Seed steps: the same as a fresh build (*locate*, *split*, *legalize*: :mod:`._insert`;
*discard the triangles touching p-1 and p-2*: :mod:`._finish`), run on a mesh that is
already finished, for the new points only. Each step does work in proportion to what
the new points change, never to the mesh size:

* each walk starts near its point, wherever the previous one was (:mod:`._grid`);
* only slots [m_old, n_slots) are partitioned: a real triangle stays real (a split of a
  real triangle or edge makes real triangles beside it, and a flip needs both triangles
  real or both touching p-1/p-2: an edge of a real triangle with p-1/p-2 beyond it is
  never illegal);
* only the new rows are resolved as duplicates;
* only the stars of the new vertices get new neighbour rows.

One compiled call instead of one per step, and a lean one: at a few µs per inserted
point, the cost of entering numba matters. It grows with the arguments (about 0.2 µs an
array, more for a tuple, and for boxing a tuple of results), so the walk mode's kernel
takes no DAG, and the integers go in and come back in one small array (``ints``, the
``I_*`` positions) instead of a tuple: 18 arguments and an 8-tuple took 10 µs a call
on a loaded machine, 12 arrays and an int 2-3 µs.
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
from tin.delaunay._insert import OK, _insert_dag, _insert_walk

# positions in ``ints``, the integers the kernel gives back
I_N_SLOTS = 0
I_M = 1
I_N_NODES = 2
I_START = 3  # the slot the next walk starts from
I_MERGED = 4  # new rows merged as duplicates
I_BAD = 5  # the point that could not be located (status not OK)
N_INTS = 6


def _make_extend(use_dag):
    """The kernel of ``insert()`` for one locate mode (compiled for it alone, like the
    insertion loops of :mod:`._insert`)."""
    loop = _insert_dag if use_dag else _insert_walk

    @nb.njit(cache=True)
    def extend_kernel(
        xy_buf,
        new_xy,
        order,
        V,
        H,
        dup_of,
        duplicates,
        counters,
        scratch,
        grid,
        frame,
        neighbors,
        ints,
        dag,
        n_slots,
        m_old,
        n_nodes,
        start,
        n_old,
    ):
        n = n_old + new_xy.shape[0]
        xy = xy_buf[:n]
        for i in range(new_xy.shape[0]):  # the new rows, written here: no numpy call for it
            xy[n_old + i, 0] = new_xy[i, 0]
            xy[n_old + i, 1] = new_xy[i, 1]
            dup_of[n_old + i] = -1
        if order.shape[0] == 0:  # a few rows: in their own order (each walk jumps)
            order = np.arange(n_old, n).astype(np.int32)
        status, bad, n_slots, n_nodes, dag, start, _ = loop(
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
            start,
            grid,
            frame,
        )
        ints[I_N_SLOTS] = n_slots
        ints[I_M] = m_old
        ints[I_N_NODES] = n_nodes
        ints[I_MERGED] = 0
        ints[I_BAD] = bad
        if status != OK:
            ints[I_START] = start
            return status, dag
        start = min(start, n_slots - 1)
        ints[I_START] = start
        no_flags = np.empty(0, np.int32)  # an unconstrained mesh
        m = _partition_real_first(V, H, m_old, n_slots, use_dag, dag, no_flags)
        ints[I_M] = m
        ints[I_MERGED] = _resolve_new_duplicates(dup_of, duplicates, n_old, n)
        if neighbors.shape[0] > 0:
            if 16 * order.shape[0] >= m or not _update_neighbors(
                xy, V, H, m, m_old, neighbors, order, dup_of, start, scratch, grid, frame
            ):
                _fill_neighbors(H, m, neighbors)  # a large batch: all rows
        return status, dag

    return extend_kernel


_extend_dag = _make_extend(True)
_extend_walk_kernel = _make_extend(False)


@nb.njit(cache=True)
def _extend_walk(
    xy_buf,
    new_xy,
    order,
    V,
    H,
    dup_of,
    duplicates,
    counters,
    scratch,
    grid,
    frame,
    nbr,
    ints,
    n_slots,
    m_old,
    start,
    n_old,
):
    """The walk mode's kernel with an empty DAG made inside, returning only the status:
    no DAG tuple to pass in or box on the way out."""
    empty = np.empty(0, np.int32)
    status, _ = _extend_walk_kernel(
        xy_buf,
        new_xy,
        order,
        V,
        H,
        dup_of,
        duplicates,
        counters,
        scratch,
        grid,
        frame,
        nbr,
        ints,
        (np.empty(0, np.int32), empty, empty),
        n_slots,
        m_old,
        0,
        start,
        n_old,
    )
    return status


def extend_points(
    xy_buf: np.ndarray,
    new_xy: np.ndarray,
    order: np.ndarray,
    V: np.ndarray,
    H: np.ndarray,
    dup_of: np.ndarray,
    duplicates: np.ndarray,
    counters: np.ndarray,
    scratch: np.ndarray,
    grid: np.ndarray,
    frame: np.ndarray,
    neighbors: np.ndarray,
    ints: np.ndarray,
    dag: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    n_slots: int,
    m: int,
    n_nodes: int,
    start: int,
    n_old: int,
) -> tuple[int, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """Insert the rows ``new_xy`` into the finished mesh as rows [n_old, n_old + k) of
    the point buffer ``xy_buf`` (n_old = ``ints[I_N_OLD]``; the buffer and ``dup_of``
    have room for them), in the insertion ``order`` (an empty one: in row order, for a
    few rows), and finish the mesh again; ``dag`` is the history DAG (None in walk mode).

    ``V``, ``H`` (room for two more slots per point), ``dag``, ``dup_of``,
    ``duplicates`` and ``counters`` as in :func:`tin.delaunay._insert._make_insert_loop`;
    ``grid`` / ``frame`` (:mod:`._grid`; an empty ``grid`` for none) choose where the
    walks start. ``neighbors`` is the neighbour table to bring up to date (0 rows for
    none); ``scratch`` counters for the walks that find the stars. ``n_slots``, ``m``,
    ``n_nodes`` and ``start`` are the mesh's; their new values, the count of new rows
    merged as duplicates and the point that could not be located come back in ``ints``
    (int64, ``N_INTS``: read it with one ``tolist()``).

    Returns (status, dag): ``dag`` may have been grown. On a status other than OK the
    mesh is half-changed.
    """
    args = (xy_buf, new_xy, order, V, H, dup_of, duplicates, counters, scratch, grid, frame)
    if dag is None:
        return int(_extend_walk(*args, neighbors, ints, n_slots, m, start, n_old)), None
    status, dag = _extend_dag(*args, neighbors, ints, dag, n_slots, m, n_nodes, start, n_old)
    return int(status), dag
