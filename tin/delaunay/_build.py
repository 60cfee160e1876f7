"""The driver: build a triangulation from scratch, or extend one, then finish it.

Seed steps: *initialise* the triangulation with the outer triangle p0 p-1 p-2 and D with
its single leaf (:func:`_fresh_state`); choose the *random insertion order* - a seeded
random permutation in dag mode, BRIO (biased randomized insertion order, rounds along a
Hilbert curve) in walk mode (:mod:`tin.delaunay.ordering`); *insert the points*
(:func:`tin.delaunay._insert._insert_all`); and *discard the triangles touching p-1 and
p-2* (:mod:`._finish`).

:func:`delaunay` takes one of two paths:

* :func:`_build_fresh` renumbers the points in insertion order first (so that points close
  in the plane are close in memory: the BRIO/Hilbert order then keeps the coordinate reads
  cache-friendly) and maps the result back to input rows at the end;
* :func:`_build_extension` continues inserting into the mesh of an existing
  :class:`~tin.delaunay.triangulation.Triangulation` (``insert``), in input rows
  throughout; possible as long as no new point is above p0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba as nb
import numpy as np

from tin.delaunay._counters import C_CREATED, new_counters, stats_of
from tin.delaunay._dag import DagArrays, new_dag, no_dag
from tin.delaunay._finish import (
    _neighbors,
    _partition_real_first,
    _resolve_duplicates,
    _to_input_ids,
)
from tin.delaunay._insert import ERR_WALK, OK, _insert_all
from tin.delaunay._symbolic import P_MINUS_1, P_MINUS_2, lex_max_row, no_row_above
from tin.delaunay.ordering import brio_order, random_order

if TYPE_CHECKING:
    from tin.delaunay.triangulation import Triangulation

MAX_POINTS = (2**31 - 1) // 6 - 1  # corners (3 per slot, 2n+1 slots) fit in int32
MAX_DAG_POINTS = (2**31 - 1) // 16  # DAG node ids (about 9n expected) fit in int32


@dataclass
class MeshState:
    """Everything needed to continue inserting into a finished triangulation.

    ``V``, ``H``: the corner arrays of :mod:`._mesh` (slots [0, m) hold the real
    triangles, [m, n_slots) those touching p-1/p-2); ``p0``: input row of the outer
    triangle's real vertex; ``dag``: the history DAG (:mod:`._dag`, empty unless
    ``use_dag``) with ``n_nodes`` nodes; ``dup_of[row]``: the row it was merged into, or
    -1; ``start``: slot the next walk starts from.
    """

    V: np.ndarray
    H: np.ndarray
    n_slots: int
    m: int
    p0: int
    use_dag: bool
    dag: DagArrays
    n_nodes: int
    dup_of: np.ndarray
    start: int


@dataclass
class KernelResult:
    """What :func:`delaunay` returns: triangles (m, 3) int32 (a read-only view of the
    mesh), duplicates (n,) int32, stats and the state to extend later."""

    triangles: np.ndarray
    duplicates: np.ndarray
    stats: dict[str, int]
    state: MeshState


@nb.njit(cache=True)
def first_non_finite_row(xy: np.ndarray) -> int:
    """Index of the first row of an (n, 2) array holding NaN or inf, or -1."""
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


def _fresh_state(xy: np.ndarray, use_dag: bool) -> MeshState:
    """The outer triangle p0 p-1 p-2 alone, p0 numbered 0 (the first in insertion order).

    Room for 2n + 1 slots: each point adds two triangles (a flip none).
    """
    n = xy.shape[0]
    _check_size(n, use_dag)
    p0 = lex_max_row(xy)
    cap = 2 * n + 1
    V = np.empty(3 * cap, np.int32)
    H = np.empty(3 * cap, np.int32)  # every corner's twin is written when it is made
    V[0], V[1], V[2] = 0, P_MINUS_2, P_MINUS_1
    H[0], H[1], H[2] = -1, -1, -1
    dag = new_dag(n, cap, V[:3]) if use_dag else no_dag()
    n_nodes = 1 if use_dag else 0
    dup_of = np.full(n, -1, np.int32)
    return MeshState(V, H, 1, 0, p0, use_dag, dag, n_nodes, dup_of, 0)


def _extend_state(state: MeshState, n_total: int) -> None:
    """Make room in an existing state for points up to ``n_total`` rows."""
    n_old = state.dup_of.shape[0]
    add = n_total - n_old
    _check_size(n_total, False)
    cap = state.n_slots + 2 * add
    V = np.empty(3 * cap, np.int32)
    H = np.full(3 * cap, -1, np.int32)
    V[: 3 * state.n_slots] = state.V[: 3 * state.n_slots]
    H[: 3 * state.n_slots] = state.H[: 3 * state.n_slots]
    state.V, state.H = V, H
    if state.use_dag:
        nodes, node_slot, old_leaf = state.dag
        leaf = np.empty(cap, np.int32)
        leaf[: state.n_slots] = old_leaf[: state.n_slots]
        state.dag = (nodes, node_slot, leaf)
    state.dup_of = np.concatenate([state.dup_of, np.full(add, -1, np.int32)])


def _insert_points(
    xy: np.ndarray,
    order: np.ndarray,
    state: MeshState,
    counters: np.ndarray,
    perm: np.ndarray | None,
) -> None:
    """Insert the points ``order``: ids into ``xy``, id i being input row ``perm[i]``
    (or i itself if ``perm`` is None)."""
    status, bad, n_slots, n_nodes, dag, start = _insert_all(
        xy,
        order,
        state.V,
        state.H,
        state.n_slots,
        state.use_dag,
        state.dag,
        state.n_nodes,
        state.dup_of,
        counters,
        state.start,
    )
    if status != OK:
        what = "walk" if status == ERR_WALK else "history DAG descent"
        row = bad if perm is None else int(perm[bad])
        raise RuntimeError(
            f"internal error: point location ({what}) failed for row {row}; "
            "please report this input"
        )
    state.n_slots, state.n_nodes, state.dag = n_slots, n_nodes, dag
    state.start = 0 if state.use_dag else min(start, n_slots - 1)


def _finish(state: MeshState, counters: np.ndarray) -> KernelResult:
    """Drop the triangles touching p-1/p-2, merge duplicates, gather the stats."""
    m = _partition_real_first(state.V, state.H, state.n_slots, state.use_dag, state.dag)
    state.m = m
    nodes = state.dag[0]
    duplicates = _resolve_duplicates(state.V, 3 * state.n_slots, state.dup_of, nodes, state.n_nodes)
    triangles = state.V[: 3 * m].reshape(m, 3)
    triangles.flags.writeable = False
    stats = stats_of(counters, state.use_dag, state.n_nodes)
    return KernelResult(triangles, duplicates, stats, state)


def _build_fresh(xy: np.ndarray, use_dag: bool, seed: int) -> KernelResult:
    """Triangulate ``xy`` from the outer triangle up."""
    n = xy.shape[0]
    state = _fresh_state(xy, use_dag)
    others = np.delete(np.arange(n, dtype=np.int32), state.p0)
    perm = np.concatenate(
        [np.array([state.p0], np.int32), _insertion_order(xy, others, use_dag, seed)]
    )
    del others
    work_xy = _gather_rows(xy, perm)  # internal id i is input row perm[i]
    counters = new_counters()
    counters[C_CREATED] = 1  # the outer triangle p0 p-1 p-2
    _insert_points(work_xy, np.arange(1, n, dtype=np.int32), state, counters, perm)
    del work_xy
    dup_ext = np.full(n, -1, np.int32)
    nodes = state.dag[0]
    _to_input_ids(state.V, 3 * state.n_slots, perm, state.dup_of, dup_ext, nodes, state.n_nodes)
    state.dup_of = dup_ext
    del perm
    return _finish(state, counters)


def _build_extension(
    xy: np.ndarray, state: MeshState, seed: int, stats_so_far: dict[str, int]
) -> KernelResult:
    """Insert rows ``len(state.dup_of):`` of ``xy`` into the finished mesh ``state``."""
    n_old = state.dup_of.shape[0]
    n = xy.shape[0]
    _extend_state(state, n)
    rows = np.arange(n_old, n, dtype=np.int32)
    order = _insertion_order(xy, rows, state.use_dag, seed)
    del rows
    counters = new_counters()
    _insert_points(xy, order, state, counters, None)
    del order
    result = _finish(state, counters)
    # counters accumulate over the build and every later insert()
    for k in ("triangles_created", "flips", "walk_steps", "locate_fallbacks"):
        if k in result.stats:
            result.stats[k] += stats_so_far.get(k, 0)
    return result


def delaunay(
    xy: np.ndarray, use_dag: bool, seed: int, existing: Triangulation | None = None
) -> KernelResult:
    """Build (or, with ``existing``, extend) the triangulation of ``xy``.

    ``existing`` is the triangulation of the first rows of ``xy``; its mesh is extended
    (and taken over) unless a new point is above its p0, which needs a fresh build.
    """
    state: MeshState | None = getattr(existing, "_state", None)
    if existing is not None and state is not None and no_row_above(xy, state.p0):
        return _build_extension(xy, state, seed, existing.stats)
    return _build_fresh(xy, use_dag, seed)


def neighbors_of(state: MeshState) -> np.ndarray:
    """(m, 3) int32, read-only: the triangle across the edge opposite each vertex, -1 on
    the hull."""
    nb_: np.ndarray = _neighbors(state.H, state.m)
    nb_.flags.writeable = False
    return nb_
