"""Greedy insertion: the Delaunay triangulation of the fewest points that keep a surface
within a vertical tolerance (Garland & Heckbert 1995), on this package's own incremental
kernel (:mod:`tin.delaunay._greedy`).

:func:`greedy_triangulation` is the entry point of :meth:`tin.TIN.simplify` and
:meth:`tin.TIN.from_raster`: it takes the points, their elevations in a local frame and
the hull's corners, and returns a :class:`~tin.delaunay.Triangulation` of the points it
kept (in the order of their rows), the error it certifies and why it stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from tin.delaunay._build import MeshState, _check_size
from tin.delaunay._dag import no_dag
from tin.delaunay._finish import _partition_real_first, hull_cycle
from tin.delaunay._greedy import (
    ERR_LOCATE,
    STOP_ERROR,
    STOP_TRIANGLES,
    STOP_VERTICES,
    convex_corners,
    greedy_grid,
    greedy_insert,
    renumber_corners,
    triangles_over_nodata,
)
from tin.delaunay._symbolic import P_MINUS_1, P_MINUS_2, lex_max_row
from tin.delaunay.triangulation import Triangulation

__all__ = [
    "STOP_REASONS",
    "GreedyResult",
    "exact_grid_centres",
    "greedy_constrained",
    "greedy_grid_triangulation",
    "greedy_triangulation",
    "grid_triangles_over_nodata",
    "hull_corners",
    "mesh_hull_corners",
]

STOP_REASONS = {
    STOP_ERROR: "max_error",
    STOP_TRIANGLES: "max_triangles",
    STOP_VERTICES: "max_vertices",
}
"""What ``GreedyResult.stopped_by`` says: the tolerance was met, or a count limit came
first."""


class GreedyResult(NamedTuple):
    """What :func:`greedy_triangulation` returns.

    ``triangulation``: the Delaunay triangulation of ``xy[kept]`` (its row ``i`` is input
    row ``kept[i]``); ``kept``: the rows kept, sorted; ``order``: the same rows in the
    order they were inserted (the hull's corners first); ``error``: the largest vertical
    distance, in the units of ``z`` given, between any row not kept and the triangle that
    holds it (0.0 if every row is kept); ``stopped_by``: ``"max_error"``,
    ``"max_triangles"`` or ``"max_vertices"``."""

    triangulation: Triangulation
    kept: np.ndarray
    order: np.ndarray
    error: float
    stopped_by: str


def hull_corners(xy: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """The corners of the convex hull ``ring`` (a CCW cycle of rows of ``xy``, collinear
    vertices included): the vertices where it turns, found with exact orientations."""
    return np.asarray(convex_corners(xy, np.ascontiguousarray(ring, dtype=np.int32)))


def mesh_hull_corners(xy: np.ndarray, triangles: np.ndarray, neighbors: np.ndarray) -> np.ndarray:
    """:func:`hull_corners` of the hull of a finished mesh (``triangles`` into ``xy``)."""
    return hull_corners(xy, hull_cycle(triangles, neighbors))


def greedy_triangulation(
    xy: np.ndarray,
    local: tuple[np.ndarray, np.ndarray, np.ndarray],
    corners: np.ndarray,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
) -> GreedyResult:
    """Greedy insertion of the rows of ``xy`` (n, 2) float64, distinct points.

    ``local`` = (x, y, z) of the same rows in a local frame (where the vertical errors
    are measured, in the unit of that z); ``corners``: the rows at the corners of their
    convex hull (:func:`hull_corners`), inserted first; ``max_error`` in the unit of the
    local z; ``max_triangles``, ``max_vertices``: stop before passing them (checked by
    the caller against the hull's own counts). Deterministic: no random choice anywhere.
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    n = xy.shape[0]
    _check_size(n, False)
    lx, ly, lz = (np.ascontiguousarray(a, dtype=np.float64) for a in local)
    p0 = lex_max_row(xy)
    V, H = _fresh_mesh(n, p0, 2 * n + 1)
    status, stop, order, n_kept, n_slots, _, worst = greedy_insert(
        xy,
        lx,
        ly,
        lz,
        np.ascontiguousarray(corners, dtype=np.int32),
        p0,
        float(max_error),
        int(max_triangles or 0),
        int(max_vertices or 0),
        V,
        H,
        no_dag(),
    )
    return _result(n, lambda rows: xy[rows], p0, V, H, status, stop, order, n_kept, n_slots, worst)


def _result(
    n: int,
    xy_of: Callable[[np.ndarray], np.ndarray],
    p0: int,
    V: np.ndarray,
    H: np.ndarray,
    status: int,
    stop: int,
    order: np.ndarray,
    n_kept: int,
    n_slots: int,
    worst: float,
) -> GreedyResult:
    """The kernel's mesh as a Triangulation of the rows kept (renumbered in row order);
    ``n`` rows in all, ``xy_of(rows)`` their points."""
    if status == ERR_LOCATE:
        raise RuntimeError(
            f"internal error: greedy insertion could not place row {stop}; please report this input"
        )
    order = np.array(order[:n_kept])
    kept = np.sort(order)
    new_id = np.full(n, -1, np.int32)
    new_id[kept] = np.arange(kept.size, dtype=np.int32)
    renumber_corners(V, 3 * n_slots, new_id)
    k = kept.size
    sub_xy = np.ascontiguousarray(xy_of(kept), dtype=np.float64)
    state = MeshState(
        sub_xy,
        k,
        V,
        H,
        n_slots,
        0,
        int(new_id[p0]),
        False,
        no_dag(),
        0,
        np.full(k, -1, np.int32),
        np.arange(k, dtype=np.int32),
        0,
        None,
        0,
    )
    state.m = _partition_real_first(V, H, 0, n_slots, False, state.dag, np.empty(0, np.int32))
    tri = Triangulation(
        state.points_view(),
        state.triangles_view(),
        state.duplicates_view(),
        state.stats(),
        "walk",
        0,
        state,
    )
    return GreedyResult(tri, kept, order, float(worst), STOP_REASONS[int(stop)])


def _fresh_mesh(n: int, p0: int, slots: int) -> tuple[np.ndarray, np.ndarray]:
    """Corner arrays for ``slots`` slots, the outer triangle p0 p-1 p-2 in slot 0."""
    V = np.empty(3 * slots, np.int32)
    H = np.empty(3 * slots, np.int32)
    V[0], V[1], V[2] = p0, P_MINUS_2, P_MINUS_1
    H[0], H[1], H[2] = -1, -1, -1
    return V, H


def exact_grid_centres(x: np.ndarray, y: np.ndarray) -> bool:
    """True if the cell centres ``x`` (per column) and ``y`` (per row, north up) are
    exactly ``x[0] + col * dx`` and ``y[0] - row * dy`` with ``dx``, ``dy`` > 0 (checked
    in rational arithmetic): then the grid kernel decides which cells a triangle holds
    in integers (:func:`._greedy._scan_exact`), with the same answers as the exact
    predicates on the centres."""
    if x.size < 2 or y.size < 2:
        return False
    return _lattice(x, 1) and _lattice(y, -1)


def _lattice(v: np.ndarray, sign: int) -> bool:
    """True if the floats ``v`` are exactly ``v[0] + sign * i * step``, ``step`` > 0: in
    integers, each value an integer multiple of the smallest power of two among them
    (a float is m * 2**e, so the common denominator is the largest one)."""
    if not np.isfinite(v).all():
        return False
    ratios = [float(a).as_integer_ratio() for a in v]
    den = max(d for _, d in ratios)  # each a power of two: their lcm is the largest
    nums = [m * (den // d) for m, d in ratios]
    step = sign * (nums[1] - nums[0])
    if step <= 0:
        return False
    step *= sign
    return all(b - a == step for a, b in zip(nums, nums[1:], strict=False))


def greedy_grid_triangulation(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
    *,
    corners: np.ndarray | None = None,
    exact: bool = False,
) -> GreedyResult:
    """:func:`greedy_triangulation` of the cells of a north-up grid of ``ncols`` columns,
    scanned on the grid (no buckets, no full triangulation): the cell centres are
    ``(x[col], y[row])`` (row 0 at the top; ``x`` has ``ncols`` values), ``z`` (n,) their
    values in local units in row-major order, NaN at nodata cells; the rows of the
    result are the cells' ids ``row * ncols + col``. Starts from ``corners`` (the
    corners of the convex hull of the valid cells, the lexicographically highest first;
    default: the four corner cells of a grid without nodata). ``exact``: the centres
    are an exact affine image of the cell indices (:func:`exact_grid_centres`), so the
    scan runs in integers.

    With nodata, no triangle of the result holds a nodata cell centre in its closure
    when it stops on ``max_error`` (see :func:`._greedy.greedy_grid`); the triangles that
    do are still in it (drop them with :func:`grid_triangles_over_nodata`)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    z = np.ascontiguousarray(z, dtype=np.float64)
    n = z.shape[0]
    _check_size(n, False)
    ncols = x.shape[0]
    nrows = n // ncols
    if corners is None:
        # the top-right cell is the lexicographically highest (largest y, then x): p0
        corners = np.array([ncols - 1, 0, (nrows - 1) * ncols, n - 1], np.int32)
    corners = np.ascontiguousarray(corners, dtype=np.int32)
    p0 = int(corners[0])
    slots = 2 * (n if max_vertices is None else min(n, max_vertices)) + 1
    V, H = _fresh_mesh(n, 0, slots)  # vertex 0 (the kernel numbers vertices) is p0
    status, stop, order, n_kept, n_slots, _, worst = greedy_grid(
        x,
        y,
        z,
        ncols,
        corners,
        float(max_error),
        int(max_triangles or 0),
        int(max_vertices or 0),
        V,
        H,
        no_dag(),
        bool(exact),
        bool(np.isnan(z).any()),
    )
    return _result(
        n,
        lambda cells: np.column_stack([x[cells % ncols], y[cells // ncols]]),
        p0,
        V,
        H,
        status,
        stop,
        order,
        n_kept,
        n_slots,
        worst,
    )


def grid_triangles_over_nodata(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, triangles: np.ndarray, exact: bool = False
) -> np.ndarray:
    """(m,) bool: which ``triangles`` (rows of cell ids of a grid as in
    :func:`greedy_grid_triangulation`, CCW) hold a nodata cell centre (z NaN) in their
    closure, by the same scan as the grid kernel."""
    return np.asarray(
        triangles_over_nodata(
            np.ascontiguousarray(x, dtype=np.float64),
            np.ascontiguousarray(y, dtype=np.float64),
            np.ascontiguousarray(z, dtype=np.float64),
            x.shape[0],
            np.ascontiguousarray(triangles, dtype=np.int64),
            bool(exact),
        )
    )


def greedy_constrained(
    xy: np.ndarray,
    local: tuple[np.ndarray, np.ndarray, np.ndarray],
    seed: Triangulation,
    seeds: np.ndarray,
    max_error: float,
    max_triangles: int | None = None,
    max_vertices: int | None = None,
    counts: tuple[int, int] = (0, 0),
) -> GreedyResult:
    """Greedy insertion of the rows of ``xy`` (n, 2), distinct points, into ``seed``: the
    constrained Delaunay triangulation of ``xy[seeds]`` (``seeds`` sorted rows; the
    corners of the convex hull of ``xy`` among them) with its segments, which
    :func:`tin.triangulate` made. Every other row is a candidate; legalization never
    flips a constrained edge, so the result is the CDT of the rows kept with the same
    segments, in row order (``Triangulation.segments`` included).

    ``local``, ``max_error`` as in :func:`greedy_triangulation`; ``max_triangles`` and
    ``max_vertices`` stop before the counts ``counts`` = (triangles, vertices) of the
    seed, which the caller counts (e.g. only the triangles of a clipped region), plus 2
    triangles per insertion (1 on a hull edge) and 1 vertex, would pass them.
    """
    from tin.delaunay._greedy_cdt import greedy_cdt
    from tin.ordering import query_order

    xy = np.ascontiguousarray(xy, dtype=np.float64)
    n = xy.shape[0]
    seeds = np.asarray(seeds, dtype=np.int64)
    state = seed._mesh()
    if state.n_points != seeds.size:
        raise RuntimeError("internal error: the seed triangulation gained points")
    lx, ly, lz = (np.ascontiguousarray(a, dtype=np.float64) for a in local)
    is_seed = np.zeros(n, dtype=bool)
    is_seed[seeds] = True
    points = np.flatnonzero(~is_seed)
    points = points[query_order(np.ascontiguousarray(xy[points, 0]), xy[points, 1].copy())]
    points = points.astype(np.int32)
    used = 3 * state.n_slots
    cap = used + 6 * points.size + 3
    V = np.empty(cap, np.int32)
    H = np.empty(cap, np.int32)
    S = np.full(cap, -1, np.int32)
    old = state.V[:used]
    V[:used] = np.where(old >= 0, seeds[np.maximum(old, 0)], old)
    H[:used] = state.H[:used]
    if state.seg_of is not None:
        S[:used] = state.seg_of[:used]
    status, stop, inserted, n_new, n_slots, worst = greedy_cdt(
        xy,
        lx,
        ly,
        lz,
        points,
        V,
        H,
        S,
        state.n_slots,
        float(max_error),
        int(max_triangles or 0),
        int(max_vertices or 0),
        int(counts[0]),
        int(counts[1]),
    )
    if status == ERR_LOCATE:
        raise RuntimeError(
            f"internal error: greedy insertion could not place row {stop}; please report this input"
        )
    order = np.concatenate([seeds, np.asarray(inserted[:n_new], dtype=np.int64)])
    kept = np.sort(order)
    new_id = np.full(n, -1, np.int32)
    new_id[kept] = np.arange(kept.size, dtype=np.int32)
    renumber_corners(V, 3 * n_slots, new_id)
    k = kept.size
    mesh = MeshState(
        np.ascontiguousarray(xy[kept]),
        k,
        V,
        H,
        n_slots,
        0,
        int(new_id[seeds[state.p0]]),  # the outer triangle's real vertex
        False,
        no_dag(),
        0,
        np.full(k, -1, np.int32),
        np.arange(k, dtype=np.int32),
        0,
        None,
        0,
        seg_of=S,
        seg_xy=None if state.seg_xy is None else state.seg_xy.copy(),
        cstats=None if state.cstats is None else state.cstats.copy(),
    )
    mesh.m = _partition_real_first(V, H, 0, n_slots, False, mesh.dag, S)
    tri = Triangulation(
        mesh.points_view(),
        mesh.triangles_view(),
        mesh.duplicates_view(),
        mesh.stats(),
        "walk",
        0,
        mesh,
    )
    return GreedyResult(tri, kept, order, float(worst), STOP_REASONS[int(stop)])
