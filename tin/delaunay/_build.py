"""The driver: build a triangulation from scratch, or extend one, then finish it.

Seed steps: *initialise* the triangulation with the outer triangle p0 p-1 p-2 and D with
its single leaf (:func:`_fresh_state`); choose the *random insertion order* - a seeded
random permutation in dag mode, BRIO (biased randomized insertion order, rounds along a
Hilbert curve) in walk mode (:mod:`tin.ordering`); *insert the points*
(:func:`tin.delaunay._insert.insert_points`); and *discard the triangles touching p-1 and
p-2* (:mod:`._finish`).

:func:`delaunay` builds from scratch (:func:`_build_fresh`): it renumbers the points in
insertion order first (so that points close in the plane are close in memory: the
BRIO/Hilbert order then keeps the coordinate reads cache-friendly) and maps the result
back to input rows at the end.

:func:`extend` continues inserting into the mesh of an existing
:class:`~tin.delaunay.triangulation.Triangulation` (``insert``), in input rows and in
place: the buffers of :class:`MeshState` have room to grow, and the finishing steps
redo only what the new points changed (:mod:`._extend`), so one point costs
O(1) expected. Possible as long as no new point is above p0 (:func:`can_extend`);
otherwise ``insert()`` rebuilds from scratch, O(n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from tin.delaunay._counters import C_CREATED, new_counters, stats_of
from tin.delaunay._dag import DagArrays, new_dag, no_dag
from tin.delaunay._extend import N_INTS, extend_points
from tin.delaunay._finish import (
    _fill_neighbors,
    _partition_real_first,
    _resolve_duplicates,
    _to_input_ids,
)
from tin.delaunay._grid import NO_FRAME, NO_GRID, new_grid
from tin.delaunay._insert import ERR_WALK, OK, insert_points
from tin.delaunay._symbolic import P_MINUS_1, P_MINUS_2, lex_max_row, no_row_above
from tin.ordering import brio_order, random_order

if TYPE_CHECKING:
    from collections.abc import Callable

    from tin.progress import ProgressCallback

    Constrain = Callable[["MeshState", np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

MAX_POINTS = (2**31 - 1) // 6 - 1  # corners (3 per slot, 2n+1 slots) fit in int32
MAX_DAG_POINTS = (2**31 - 1) // 16  # DAG node ids (about 9n expected) fit in int32
_NO_NEIGHBORS = np.empty((0, 3), np.int32)
_NO_ORDER = np.empty(0, np.int32)  # extend_points: the new rows in their own order
_NO_FLAGS = np.empty(0, np.int32)  # no per-corner constraints (an unconstrained mesh)
SPARE_DIVISOR = 4  # a fresh build has address space for n // 4 more points (_spare_rows)
FEW_ROWS = 8  # an insert() of this many rows or fewer checks them in Python
PROGRESS_STEPS = 64  # a build with a progress callback reports every 1/64 (1.6 %) of points
CONSTRAINT_STATS = ("segments_dropped", "segment_splits", "segment_crossings")  # cstats


@dataclass
class MeshState:
    """Everything needed to continue inserting into a finished triangulation.

    The arrays are buffers with room to grow (:func:`_reserve`); only their first rows
    are in use:

    * ``xy`` (rows [0, n_points)): the points, in input rows;
    * ``V``, ``H`` (corners of slots [0, n_slots)): the corner arrays of :mod:`._mesh`;
      slots [0, m) hold the real triangles, [m, n_slots) those touching p-1/p-2;
    * ``dup_of[row]``: the row it was merged into, or -1; ``duplicates[row]``: the row
      kept for it (``Triangulation.duplicates``); ``n_merged`` rows are merged;
    * ``neighbors`` (rows [0, m)): the neighbour table, or None until first asked for;
    * ``dag``: the history DAG (:mod:`._dag`, empty unless ``use_dag``) with ``n_nodes``
      nodes.

    ``p0``: input row of the outer triangle's real vertex; ``start``: slot the next walk
    starts from; ``grid``, ``grid_frame``: where the walk of a small ``insert()`` starts
    (:mod:`._grid`, built for ``grid_points`` points on first use; ``grid_spent``: the
    cells of the small grids ``locate()`` made while there was none); ``counters``: the
    kernel's (:mod:`._counters`), accumulated over the build and every insert;
    ``scratch``: counters of walks that are not reported; ``ints``: the integers an
    ``insert()`` gets back from its kernel (:mod:`._extend`); ``top``: p0's x and y,
    once asked for (p0 stays until a rebuild makes a new state).

    A constrained mesh (:mod:`._constrain`) also has ``seg_of``, the per-corner
    constraints (``S`` in the kernels; None for an unconstrained mesh), ``seg_xy``, the
    input segments' endpoints, and
    ``cstats``, its counters; its history DAG is no longer used (nor kept up to date).
    """

    xy: np.ndarray
    n_points: int
    V: np.ndarray
    H: np.ndarray
    n_slots: int
    m: int
    p0: int
    use_dag: bool
    dag: DagArrays
    n_nodes: int
    dup_of: np.ndarray
    duplicates: np.ndarray
    n_merged: int
    neighbors: np.ndarray | None
    start: int
    grid: np.ndarray | None = None
    grid_frame: np.ndarray | None = None
    grid_points: int = 0
    grid_spent: int = 0
    counters: np.ndarray = field(default_factory=new_counters)
    scratch: np.ndarray = field(default_factory=new_counters)
    ints: np.ndarray = field(default_factory=lambda: np.zeros(N_INTS, np.int64))
    top: tuple[float, float] | None = None
    seg_of: np.ndarray | None = None
    seg_xy: np.ndarray | None = None
    cstats: np.ndarray | None = None

    def stats(self) -> dict[str, int]:
        """``Triangulation.stats``: the counters (over the build and every insert since)
        and the number of rows merged as duplicates (and the constraint counters)."""
        stats = stats_of(self.counters, self.use_dag, self.n_nodes)
        stats["duplicates"] = self.n_merged
        if self.cstats is not None:
            for name, value in zip(CONSTRAINT_STATS, self.cstats, strict=True):
                stats[name] = int(value)
        return stats

    def points_view(self) -> np.ndarray:
        """(n, 2) float64 read-only view of the points in use."""
        return _read_only(self.xy[: self.n_points])

    def triangles_view(self) -> np.ndarray:
        """(m, 3) int32 read-only view of the real triangles."""
        return _read_only(self.V[: 3 * self.m].reshape(self.m, 3))

    def duplicates_view(self) -> np.ndarray:
        """(n,) int32 read-only view: the row kept for each row."""
        return _read_only(self.duplicates[: self.n_points])

    def neighbors_view(self) -> np.ndarray:
        """(m, 3) int32 read-only view of the neighbour table (filled on first use)."""
        if self.neighbors is None:
            self.neighbors = np.empty((self.V.shape[0] // 3, 3), np.int32)
            _fill_neighbors(self.H, self.m, self.neighbors)
        return _read_only(self.neighbors[: self.m])


def _read_only(view: np.ndarray) -> np.ndarray:
    view.flags.writeable = False
    return view


def _capacity(have: int, need: int) -> int:
    """``have`` if it is enough for ``need``, else grown geometrically (by half) so that a
    loop of small inserts copies the buffers O(log n) times, not once per insert."""
    return have if need <= have else max(need, have + have // 2 + 64)


def _grown(arr: np.ndarray, used: int, cap: int) -> np.ndarray:
    """``arr`` if it has ``cap`` rows or more, else a new buffer of ``cap`` rows (same
    dtype and trailing shape) holding ``arr[:used]``."""
    if arr.shape[0] >= cap:
        return arr
    out = np.empty((cap, *arr.shape[1:]), arr.dtype)
    out[:used] = arr[:used]
    return out


def first_non_finite_row(xy: np.ndarray) -> int:
    """Index of the first row of an (n, 2) array holding NaN or inf, or -1 (a few rows
    are checked in Python: cheaper than entering numba for them)."""
    if xy.shape[0] <= FEW_ROWS:
        for i, (x, y) in enumerate(xy.tolist()):
            if not (math.isfinite(x) and math.isfinite(y)):
                return i
        return -1
    row: int = _first_non_finite_row(xy)
    return row


@nb.njit(cache=True)
def _first_non_finite_row(xy: np.ndarray) -> int:
    """:func:`first_non_finite_row` in numba."""
    for i in range(xy.shape[0]):
        if not (np.isfinite(xy[i, 0]) and np.isfinite(xy[i, 1])):
            return i
    return -1


@nb.njit(cache=True)
def _gather_rows(xy: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """xy[rows] as a new C-contiguous (len(rows), 2) float64 array."""
    out = np.empty((rows.shape[0], 2), np.float64)
    for i in range(rows.shape[0]):
        out[i, 0] = xy[rows[i], 0]
        out[i, 1] = xy[rows[i], 1]
    return out


def _check_size(n: int, use_dag: bool) -> None:
    """Refuse point counts whose corners or DAG nodes would overflow int32."""
    if n > MAX_POINTS:
        raise ValueError(
            f"{n} points is more than the {MAX_POINTS} a triangulation can "
            "index with int32; split the input into tiles"
        )
    if use_dag and n > MAX_DAG_POINTS:
        raise ValueError(
            f"{n} points is more than the {MAX_DAG_POINTS} the history DAG can "
            "number with int32; use locate='walk'"
        )


def _insertion_order(xy: np.ndarray, rows: np.ndarray, use_dag: bool, seed: int) -> np.ndarray:
    """The seed's random insertion order of ``rows``: plain random for the DAG (its
    expected depth needs it), BRIO for the walk (short walks)."""
    return random_order(rows, seed) if use_dag else brio_order(xy, rows, seed)


def _spare_rows(n: int) -> int:
    """Rows of room a fresh build reserves for later inserts: ``n // SPARE_DIVISOR``.

    The buffers are made with ``np.empty`` and only the rows in use are written, so the
    room is address space, not memory, until an insert() uses it (no page of it is
    resident before); it spares the first inserts the copy of every buffer.
    """
    return min(n // SPARE_DIVISOR, MAX_POINTS - n) if n <= MAX_POINTS else 0


def _fresh_state(xy: np.ndarray, use_dag: bool) -> MeshState:
    """The outer triangle p0 p-1 p-2 alone, p0 numbered 0 (the first in insertion order).

    Room for 2n + 1 slots (each point adds two triangles, a flip none), and for
    :func:`_spare_rows` points more.
    """
    n = xy.shape[0]
    _check_size(n, use_dag)
    p0 = lex_max_row(xy)
    cap = 2 * (n + _spare_rows(n)) + 1
    V = np.empty(3 * cap, np.int32)
    H = np.empty(3 * cap, np.int32)  # every corner's twin is written when it is made
    V[0], V[1], V[2] = 0, P_MINUS_2, P_MINUS_1
    H[0], H[1], H[2] = -1, -1, -1
    dag = new_dag(n, cap, V[:3]) if use_dag else no_dag()
    n_nodes = 1 if use_dag else 0
    dup_of = np.full(n, -1, np.int32)
    empty = np.empty(0, np.int32)
    return MeshState(xy, n, V, H, 1, 0, p0, use_dag, dag, n_nodes, dup_of, empty, 0, None, 0)


def _reserve(state: MeshState, n_total: int) -> None:
    """Make room in an existing state for points up to ``n_total`` rows (amortized: the
    buffers grow geometrically, and not at all while there is room)."""
    _check_size(n_total, state.use_dag)
    slots = state.n_slots + 2 * (n_total - state.n_points)
    if 3 * slots > state.V.shape[0]:
        _grow_slots(state, _capacity(state.V.shape[0] // 3, slots))
    _grow_rows(state, n_total)


def _grow_slots(state: MeshState, slot_cap: int) -> None:
    """Move the per-slot buffers (V, H, the DAG's leaves, neighbours) to ``slot_cap``."""
    state.V = _grown(state.V, 3 * state.n_slots, 3 * slot_cap)
    state.H = _grown(state.H, 3 * state.n_slots, 3 * slot_cap)
    if state.seg_of is not None:
        state.seg_of = _grown(state.seg_of, 3 * state.n_slots, 3 * slot_cap)
    if state.use_dag and state.seg_of is None:  # a constrained mesh no longer uses its DAG
        nodes, node_slot, leaf = state.dag
        state.dag = (nodes, node_slot, _grown(leaf, state.n_slots, slot_cap))
    if state.neighbors is not None:
        state.neighbors = _grown(state.neighbors, state.m, slot_cap)


def _grow_rows(state: MeshState, n_total: int) -> None:
    """Give the per-point buffers (xy, dup_of, duplicates) room for ``n_total`` rows."""
    n = state.n_points
    if n_total > state.xy.shape[0]:
        state.xy = _grown(state.xy, n, _capacity(state.xy.shape[0], n_total))
    if n_total > state.dup_of.shape[0]:
        state.dup_of = _grown(state.dup_of, n, _capacity(state.dup_of.shape[0], n_total))
    if n_total > state.duplicates.shape[0]:
        cap = _capacity(state.duplicates.shape[0], n_total)
        state.duplicates = _grown(state.duplicates, n, cap)


def _location_failed(status: int, row: int) -> None:
    """Raise the internal error of a point location that failed for input row ``row``."""
    what = "walk" if status == ERR_WALK else "history DAG descent"
    raise RuntimeError(
        f"internal error: point location ({what}) failed for row {row}; please report this input"
    )


INSERT_SLICE = 1 << 17
"""Most points inserted by one call of the kernel, so that one call stays well under a
second: Python acts on a pending Ctrl-C or SIGTERM only between calls."""


def _insert_points(
    xy: np.ndarray,
    order: np.ndarray,
    state: MeshState,
    perm: np.ndarray | None,
    progress: ProgressCallback | None = None,
) -> None:
    """Insert the points ``order``: ids into ``xy``, id i being input row ``perm[i]``
    (or i itself if ``perm`` is None).

    ``progress(done, total)``, if given, is called after every slice of about
    1/:data:`PROGRESS_STEPS` of ``order``, with ``done`` the points of ``xy`` inserted so
    far (the ones before ``order`` included) and ``total`` all of them.

    Progress by slices, not by a counter the kernel writes: the loop is called once per
    slice, and everything it keeps from one point to the next is passed from one call to
    the next - the mesh arrays, ``n_slots``, the DAG, the counters (in place), ``start``
    and the slot the walk starts from - so the mesh and every counter are the same as
    one call's (the loop's explicit stack is empty between points, and it adds its
    flips to the counters per call). The kernel stays as it is, with no per-point test
    of a progress counter and no thread polling one (which would also need the loop to
    run without the GIL); the only cost is one call into numba per slice (about 3 µs
    measured, 64 of them). Without a callback the slices are of :data:`INSERT_SLICE`
    points (at most that many with one too), so that Ctrl-C is answered.
    """
    n = order.shape[0]
    total = xy.shape[0]
    before = total - n  # points of xy already in the mesh (p0 for a fresh build)
    step = max(n if progress is None else -(-n // PROGRESS_STEPS), 1)
    step = min(step, INSERT_SLICE)  # Ctrl-C is answered between slices (tin._slices)
    walk_from = state.start
    for lo in range(0, n, step):
        hi = min(lo + step, n)
        status, bad, n_slots, n_nodes, dag, start, walk_from = insert_points(
            xy,
            order[lo:hi],
            state.V,
            state.H,
            state.n_slots,
            state.use_dag,
            state.dag,
            state.n_nodes,
            state.dup_of,
            state.counters,
            state.start,
            walk_from,
        )
        if status != OK:
            _location_failed(status, bad if perm is None else int(perm[bad]))
        state.n_slots, state.n_nodes, state.dag, state.start = n_slots, n_nodes, dag, start
        if progress is not None:
            progress(before + hi, total)
    state.start = min(state.start, state.n_slots - 1)


def _finish(state: MeshState) -> MeshState:
    """Drop the triangles touching p-1/p-2, merge duplicates."""
    if state.seg_of is None:
        state.m = _partition_real_first(
            state.V, state.H, 0, state.n_slots, state.use_dag, state.dag, _NO_FLAGS
        )
    else:  # constrained: the DAG is not kept (its leaves do not know the new slots)
        state.m = _partition_real_first(
            state.V, state.H, 0, state.n_slots, False, state.dag, state.seg_of
        )
    nodes = state.dag[0]
    n = state.n_points
    state.duplicates = np.empty(state.dup_of.shape[0], np.int32)
    _resolve_duplicates(
        state.V, 3 * state.n_slots, state.dup_of[:n], nodes, state.n_nodes, state.duplicates
    )
    state.n_merged = int(np.count_nonzero(state.duplicates[:n] != np.arange(n)))
    return state


def _build_fresh(
    xy: np.ndarray,
    use_dag: bool,
    seed: int,
    progress: ProgressCallback | None = None,
    constrain: Constrain | None = None,
) -> MeshState:
    """Triangulate ``xy`` from the outer triangle up; ``progress(done, total)`` gets the
    points inserted so far (:func:`_insert_points`).

    ``constrain(state, work_xy, perm)``, if given, runs after the points are in, on the
    internal numbering (points close in the plane are close in memory there); it may
    add rows (crossing points) to ``work_xy`` and ``perm`` and returns both
    (:func:`tin.delaunay._constrain.constrain_fresh`).
    """
    n = xy.shape[0]
    if progress is not None:
        progress(0, n)  # the bar has its total while the insertion order is made
    state = _fresh_state(xy, use_dag)
    others = np.delete(np.arange(n, dtype=np.int32), state.p0)
    perm = np.concatenate(
        [np.array([state.p0], np.int32), _insertion_order(xy, others, use_dag, seed)]
    )
    del others
    work_xy = _gather_rows(xy, perm)  # internal id i is input row perm[i]
    state.counters[C_CREATED] = 1  # the outer triangle p0 p-1 p-2
    _insert_points(work_xy, np.arange(1, n, dtype=np.int32), state, perm, progress)
    if constrain is not None:
        work_xy, perm = constrain(state, work_xy, perm)
        if state.n_points > n:  # crossing points: rows n and up, in input rows too
            state.xy = np.concatenate([xy, work_xy[n : state.n_points]])
            n = state.n_points
    del work_xy
    dup_ext = np.empty(n + _spare_rows(n), np.int32)
    dup_ext[:n] = -1
    nodes = state.dag[0]
    _to_input_ids(state.V, 3 * state.n_slots, perm, state.dup_of, dup_ext, nodes, state.n_nodes)
    state.dup_of = dup_ext
    del perm
    return _finish(state)


def _extension_order(new_xy: np.ndarray, first: int, use_dag: bool, seed: int) -> np.ndarray:
    """The insertion order of the rows ``new_xy`` (rows ``first:`` of the points); the
    BRIO grid spans those rows only (its cost must not depend on the rows already
    triangulated)."""
    k = new_xy.shape[0]
    if k == 1:
        return np.array([first], np.int32)
    local = np.arange(k, dtype=np.int32)
    order = random_order(local, seed) if use_dag else brio_order(new_xy, local, seed)
    return order + np.int32(first)


def can_extend(state: MeshState, new_xy: np.ndarray) -> bool:
    """True if ``new_xy`` can be inserted into ``state`` in place: no point above p0.

    A few rows are compared in Python: cheaper than entering numba for them."""
    if state.top is None:
        state.top = tuple(state.xy[state.p0].tolist())
    x0, y0 = state.top
    if new_xy.shape[0] <= FEW_ROWS:
        for x, y in new_xy.tolist():  # a loop, not any() of a generator: half the time
            if y > y0 or (y == y0 and x > x0):
                return False
        return True
    return bool(no_row_above(new_xy, x0, y0))


def refresh_grid(state: MeshState, k: int) -> None:
    """Before an ``insert()`` of k points in walk mode: make the grid of walk starts
    (:mod:`._grid`) if there is none or the mesh has doubled since it was made, for a
    small call only (a batch of 1/16 of the mesh or more walks in BRIO order)."""
    if state.grid is not None and state.n_points <= 2 * state.grid_points:
        return
    if state.use_dag and state.seg_of is None:  # the DAG locates
        return
    if 16 * k < state.m:
        n_old = state.n_points
        state.grid, state.grid_frame = new_grid(state.xy[:n_old], state.V, state.m)
        state.grid_points = n_old


def extend(state: MeshState, new_xy: np.ndarray, seed: int) -> None:
    """Insert the rows ``new_xy`` into the finished mesh ``state``, in place.

    Needs :func:`can_extend`. Costs O(k) expected for k new points (plus the hull size,
    and an amortized copy when a buffer grows), not O(n): the finishing steps touch only
    what the insertion changed (:mod:`._extend`).
    """
    n_old = state.n_points
    k = new_xy.shape[0]
    refresh_grid(state, k)
    _reserve(state, n_old + k)
    # a few rows go in in their own order (each walk starts from the grid), more in BRIO
    order = _NO_ORDER if k <= FEW_ROWS else _extension_order(new_xy, n_old, state.use_dag, seed)
    ints = state.ints
    status, dag = extend_points(
        state.xy,
        new_xy,
        order,
        state.V,
        state.H,
        state.dup_of,
        state.duplicates,
        state.counters,
        state.scratch,
        NO_GRID if state.grid is None else state.grid,
        NO_FRAME if state.grid_frame is None else state.grid_frame,
        _NO_NEIGHBORS if state.neighbors is None else state.neighbors,
        ints,
        state.dag if state.use_dag else None,
        state.n_slots,
        state.m,
        state.n_nodes,
        state.start,
        n_old,
    )
    state.n_points = n_old + k
    n_slots, m, n_nodes, start, merged, bad = ints.tolist()
    if status != OK:
        _location_failed(status, bad)
    if dag is not None:
        state.dag = dag
    state.n_slots, state.m, state.n_nodes, state.start = n_slots, m, n_nodes, start
    state.n_merged += merged


def delaunay(
    xy: np.ndarray,
    use_dag: bool,
    seed: int,
    progress: ProgressCallback | None = None,
    constrain: Constrain | None = None,
) -> MeshState:
    """Triangulate ``xy`` from scratch (:func:`extend` inserts into an existing mesh);
    ``progress(done, total)`` gets the points inserted so far; ``constrain`` as in
    :func:`_build_fresh`."""
    return _build_fresh(xy, use_dag, seed, progress, constrain)
