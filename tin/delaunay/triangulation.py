"""The XY Delaunay triangulation: `triangulate()` and the `Triangulation` it returns.

Conventions
-----------
* Triangles are counter-clockwise (CCW) in the XY plane, as rows of three indices into
  the *input* rows (``Triangulation.points``).
* ``neighbors[t, k]`` is the triangle across the edge opposite vertex ``k`` of triangle
  ``t`` (that is, the edge ``triangles[t, k+1] -> triangles[t, k+2]``), or -1 on the hull.
* Exact XY duplicates are merged; the first input row of each group is kept and
  ``duplicates[i]`` gives the row kept for input row ``i`` (``duplicates[i] == i`` for kept
  rows). Rows that were merged away appear in no triangle.
* With ``segments`` the result is the constrained Delaunay triangulation (CDT): each
  segment is a chain of edges (``Triangulation.segments``), every other edge is locally
  Delaunay among the vertices visible across it. Crossing points of segments are new
  rows of ``points``, after the input rows (:mod:`tin.delaunay._constrain`).
"""

from __future__ import annotations

import numbers
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from tin.delaunay import _locate
from tin.delaunay._build import (
    MeshState,
    _check_size,
    _read_only,
    can_extend,
    delaunay,
    extend,
    first_non_finite_row,
)
from tin.delaunay._constrain import (
    add_constraints,
    canonical_rows,
    constrain_fresh,
    constrained_edges,
    extend_constrained,
)
from tin.delaunay._finish import hull_cycle
from tin.delaunay._grid import full_cells, new_grid, small_grid_cells
from tin.errors import DegenerateInputError
from tin.ordering import in_query_order

if TYPE_CHECKING:
    from tin.delaunay._build import Constrain
    from tin.delaunay.voronoi import VoronoiDiagram
    from tin.progress import ProgressCallback

__all__ = ["Triangulation", "locate_points", "triangulate"]

LOCATE_MODES = ("walk", "dag")
SEED_LIMIT = 2**63  # seeds are in [0, SEED_LIMIT): the BRIO hash takes them as uint64


def _as_seed(seed: object) -> int:
    """``seed`` (None means 0) as an int in [0, 2**63), or ValueError naming it."""
    if seed is None:
        return 0
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an integer or None, got {seed!r} ({type(seed).__name__})")
    value = int(seed)
    if not 0 <= value < SEED_LIMIT:
        raise ValueError(f"seed must be in [0, 2**63), got {value}")
    return value


def _as_xy(points: ArrayLike, what: str = "points") -> np.ndarray:
    """Validate ``points`` and return its XY columns as a C-contiguous (n, 2) float64 array
    (the input itself if it is one already, else a copy)."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(f"{what} must have shape (n, 2) or (n, >=3); got {arr.shape}")
    if arr.dtype.kind == "c":  # the cast below would drop the imaginary part with a warning
        raise ValueError(f"{what} must be real numbers; got complex values ({arr.dtype})")
    if arr.dtype == np.float64 and arr.shape[1] == 2 and arr.flags.c_contiguous:
        xy = arr  # as it is (the slice and cast below cost more than the rest for one row)
    else:
        try:
            xy = np.ascontiguousarray(arr[:, :2], dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{what} must be numeric: {exc}") from None
    row = first_non_finite_row(xy) if xy.shape[0] else -1
    if row >= 0:
        raise ValueError(
            f"{what} row {row} is not finite: x={float(xy[row, 0])!r}, y={float(xy[row, 1])!r} "
            "(NaN and inf cannot be triangulated)"
        )
    return xy


def _as_segments(segments: ArrayLike, n: int) -> np.ndarray:
    """Validate ``segments`` against ``n`` points: a (k, 2) int64 array of row pairs, or
    ValueError naming the problem (and the first row that has it)."""
    arr = np.asarray(segments)
    if arr.size == 0:
        return np.empty((0, 2), np.int64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"segments must have shape (k, 2) (pairs of point rows); got {arr.shape}")
    if arr.dtype.kind not in "iu":
        raise ValueError(f"segments must be integer row indices of points; got dtype {arr.dtype}")
    outside = np.flatnonzero(((arr < 0) | (arr >= n)).any(axis=1))
    if outside.size:
        row = int(outside[0])
        raise ValueError(
            f"segments row {row} = {arr[row].tolist()} has an index out of range for "
            f"{n} points (valid: 0 to {n - 1})"
        )
    same = np.flatnonzero(arr[:, 0] == arr[:, 1])
    if same.size:
        row = int(same[0])
        raise ValueError(
            f"segments row {row} = {arr[row].tolist()} joins point {int(arr[row, 0])} to itself"
        )
    return arr.astype(np.int64)


def locate_points(
    points: np.ndarray, triangles: np.ndarray, neighbors: np.ndarray, x: ArrayLike, y: ArrayLike
) -> np.ndarray:
    """Triangle of a mesh holding each query point ``(x, y)``, -1 outside its hull.

    ``points`` (n, 2) float64, ``triangles`` (m, 3) CCW rows into ``points`` and their
    ``neighbors`` (m, 3) int32 describe any Delaunay mesh (a :class:`Triangulation`'s, or
    a TIN's own copy). ``x`` and ``y`` are array-likes of one shape (scalars allowed);
    the result has that shape. A point on an edge or vertex gets one of the triangles
    touching it (which one may depend on the other queries of the call). Any order of
    queries is fast: they are answered in a Hilbert order internally, and a few points
    far apart start their walks from a coarse grid of triangles made for the call.
    """
    return _locate_points(points, triangles, neighbors, x, y, None)


def _query_arrays(x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``x`` and ``y`` as float64 arrays of one shape, or ValueError."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same shape, got {x.shape} and {y.shape}")
    return x, y


def _locate_points(
    points: np.ndarray,
    triangles: np.ndarray,
    neighbors: np.ndarray,
    x: ArrayLike,
    y: ArrayLike,
    start: tuple[np.ndarray, np.ndarray] | None,
) -> np.ndarray:
    """:func:`locate_points` with the walks started from ``start``, a (grid, frame) of
    slots of ``triangles`` (:mod:`._grid`; None: one sized to the call)."""
    x, y = _query_arrays(x, y)
    # answered in a Hilbert order of the queries (each walk starts at the last answer,
    # or at the grid's slot after a jump), then put back in the caller's order
    flat = in_query_order(
        lambda qx, qy: _locate.locate_many(points, triangles, neighbors, qx, qy, start),
        np.ascontiguousarray(x.ravel()),
        np.ascontiguousarray(y.ravel()),
    )
    return flat.reshape(x.shape)


class Triangulation:
    """A Delaunay triangulation of points in the XY plane.

    Build one with :func:`triangulate`; add points later with :meth:`insert`. The arrays
    below are read-only; ``insert()`` updates the mesh in place (see there for what an
    array read before it still holds).

    Attributes
    ----------
    points : (n, 2) float64
        XY of every input row (duplicates included).
    triangles : (m, 3) int32
        CCW vertex indices into ``points``.
    neighbors : (m, 3) int32
        Triangle across the edge opposite each vertex, -1 on the hull.
    hull : (h,) int32
        Vertices on the convex hull boundary in CCW order (collinear ones included).
    duplicates : (n,) int32
        Row kept for each input row.
    segments : (s, 2) int32
        The constrained edges (empty without ``segments``): each edge of the mesh that
        lies on an input segment, once, as rows (i, j) of ``points`` with i < j, sorted.
    stats : dict
        Counters, accumulated over the build and every later :meth:`insert`:
        ``triangles_created`` (the seed's Lemma 2 quantity: the outer triangle, 3 per
        split, 4 per edge split, 2 per flip; triangles touching p-1/p-2 included),
        ``flips``, ``dag_nodes`` (dag mode), ``walk_steps`` (walk mode),
        ``locate_fallbacks`` (exhaustive searches after a walk hit its step bound or a
        DAG leaf did not hold the point; never expected, kept as a guard) and
        ``duplicates`` (input rows merged into an earlier row). With ``segments``
        also ``segments_dropped`` (zero-length or repeated input segments),
        ``segment_splits`` (times a segment was cut at a vertex on it or at a
        crossing) and ``segment_crossings`` (crossing points of two segments).
    """

    def __init__(
        self,
        points: np.ndarray,
        triangles: np.ndarray,
        duplicates: np.ndarray,
        stats: dict[str, int],
        locate_mode: str,
        seed: int,
        state: MeshState | None,
    ) -> None:
        self._points: np.ndarray | None = points
        self._triangles: np.ndarray | None = triangles
        self._duplicates: np.ndarray | None = duplicates
        self._stats: dict[str, int] | None = stats
        self.locate_mode = locate_mode
        self.seed = seed
        self._state = state  # the kernel's mesh, kept for insert()
        self._hull: np.ndarray | None = None
        self._neighbors: np.ndarray | None = None
        self._segments: np.ndarray | None = None

    # ------------------------------------------------------------------ derived
    # The arrays are read-only views of the mesh's buffers, made on first use after each
    # insert() (an insert in a loop makes none it does not need).
    @property
    def points(self) -> np.ndarray:
        if self._points is None:
            self._points = self._mesh().points_view()
        return self._points

    @property
    def triangles(self) -> np.ndarray:
        if self._triangles is None:
            self._triangles = self._mesh().triangles_view()
        return self._triangles

    @property
    def duplicates(self) -> np.ndarray:
        if self._duplicates is None:
            self._duplicates = self._mesh().duplicates_view()
        return self._duplicates

    @property
    def stats(self) -> dict[str, int]:
        if self._stats is None:
            self._stats = self._mesh().stats()
        return self._stats

    @property
    def segments(self) -> np.ndarray:
        if self._segments is None:
            edges = constrained_edges(self._mesh())[:, :2]
            self._segments = _read_only(np.ascontiguousarray(edges))
        return self._segments

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def neighbors(self) -> np.ndarray:
        if self._neighbors is None:
            self._neighbors = self._mesh().neighbors_view()
        return self._neighbors

    def _mesh(self) -> MeshState:
        """The kernel's mesh; gone only after an insert() failed half-way."""
        if self._state is None:  # insert() holds the mesh while the kernel changes it
            raise RuntimeError("this Triangulation lost its mesh in a failed insert()")
        return self._state

    def _adopt(self, state: MeshState) -> None:
        """Show ``state``'s mesh: the public arrays become views of its buffers."""
        self._state = state
        self._points = self._triangles = self._duplicates = None
        self._stats = None
        self._hull = None
        self._neighbors = None
        self._segments = None

    @property
    def hull(self) -> np.ndarray:
        if self._hull is None:
            self._hull = hull_cycle(self.triangles, self.neighbors)
        return self._hull

    def edges(self) -> np.ndarray:
        """Unique undirected edges as an (e, 2) int32 array, each row sorted (i < j)."""
        t = self.triangles
        nb = self.neighbors
        idx = np.arange(t.shape[0], dtype=np.int64)
        rows = []
        for k in range(3):
            a = t[:, (k + 1) % 3]
            b = t[:, (k + 2) % 3]
            # Keep each interior edge once (from the lower triangle index) and every hull edge.
            keep = (nb[:, k] < 0) | (nb[:, k] > idx)
            rows.append(np.stack([np.minimum(a, b)[keep], np.maximum(a, b)[keep]], axis=1))
        return np.concatenate(rows).astype(np.int32)

    # ------------------------------------------------------------------ queries
    def locate(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Index of the triangle containing each query point, -1 outside the hull.

        ``x`` and ``y`` are array-likes of the same shape (scalars allowed); the result has
        that shape. A point on an edge or vertex gets one of the triangles touching it.
        Any order of queries is fast: they are answered in a Hilbert order internally,
        and a point far from the previous one starts its walk from a coarse grid of
        triangles (:mod:`tin.delaunay._grid`), so one point costs O(1) expected wherever
        it is.
        """
        x, y = _query_arrays(x, y)
        start = self._walk_starts(x.size)
        return _locate_points(self.points, self.triangles, self.neighbors, x, y, start)

    def _walk_starts(self, k: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The grid of walk starts for a locate() of k points: the mesh's own (the one
        insert() keeps), or None (one sized to the call). The mesh's grid is made once
        the small grids of earlier calls have cost as much as it does (ski rental: a
        lone locate() never pays for the full grid, many pay at most twice its cost)."""
        state = self._mesh()
        if state.grid is not None and state.grid_frame is not None:
            return state.grid, state.grid_frame
        full = full_cells(state.m)
        state.grid_spent += small_grid_cells(k, state.m)
        if state.grid_spent < full:
            return None
        state.grid, state.grid_frame = new_grid(state.xy[: state.n_points], state.V, state.m)
        state.grid_points = state.n_points
        return state.grid, state.grid_frame

    def voronoi(self, bounds: tuple[float, float, float, float] | None = None) -> VoronoiDiagram:
        """The Voronoi diagram of the distinct points, the dual of this triangulation.

        One convex cell per distinct XY position (the kept row of each duplicate group),
        built from the circumcentres of the triangles around it and clipped to ``bounds``
        ``(left, bottom, right, top)`` in CRS units; by default the points' bounding box
        grown by 10 % of its width and height on each side. Cells come in a space-filling
        order; ``sites[i]`` is the input row of cell ``i`` and ``site_cell(row)`` finds a
        row's cell. See :mod:`tin.delaunay.voronoi` for the conventions.

        With constraints (``segments``) it is still the ordinary, unconstrained Voronoi
        diagram of all rows of ``points`` (crossing points included): the constraints
        are ignored, and it is computed from a fresh unconstrained Delaunay
        triangulation of the points (O(n log n)); the constrained Voronoi diagram is not
        offered.
        """
        from tin.delaunay.voronoi import voronoi_cells

        if self._mesh().seg_of is not None:
            plain = triangulate(self.points, locate=self.locate_mode, seed=self.seed)
            return plain.voronoi(bounds)
        sites = np.flatnonzero(self.duplicates == np.arange(self.n_points))
        return voronoi_cells(self.points, self.triangles, self.neighbors, sites, bounds)

    # ------------------------------------------------------------------ updates
    def insert(self, points: ArrayLike) -> np.ndarray:
        """Add points and keep the triangulation Delaunay; return their new row indices.

        The result equals ``triangulate`` of all rows so far (for points in general
        position). Points equal in XY to an existing row are merged into it (the first
        row of a group is kept, as in :func:`triangulate`).

        The points go into the existing mesh in place: each is located by a walk (or
        the history DAG) and the triangles around it are split and flipped, so a call
        with k points costs O(k) expected, not O(n) - except when a new point lies above
        the highest point so far (larger y, or equal y and larger x): the outer triangle
        of the algorithm must then move and the whole triangulation is rebuilt, O(n).

        Arrays read before the call: ``points``, ``triangles``, ``neighbors`` and
        ``duplicates`` are read-only *views* of buffers that ``insert()`` updates in
        place. A view taken earlier keeps its old shape, and rows [0, n) of ``points``
        and ``duplicates`` keep their values; but the rows of an earlier ``triangles``
        or ``neighbors`` view may now hold triangles of the new mesh (or, when a buffer
        had to grow, still the old ones). Read the attributes again after an insert,
        or copy what must stay (a :class:`~tin.TIN` keeps its own copies). ``hull`` is
        a new array after every insert (recomputed from all triangles, O(n), when next
        read). If the kernel fails half-way (an internal error, never expected) the
        Triangulation is left unusable.

        With constraints, the constrained edges stay: a new point on one splits it into
        two constrained edges, and no flip removes one; the result is the CDT of all
        points and the constrained edges. (A constrained edge that ends at a crossing
        point is split only by a point exactly on that edge: the rounded crossing point
        puts it slightly off the input segment's line, so a point exactly on the input
        segment there is not on the edge; :func:`triangulate` of all points would
        split the segment at it.) The points are then located by a stochastic
        walk (never the history DAG), and a neighbour table already read is recomputed
        whole (O(n)).
        """
        new_xy = _as_xy(points)
        state = self._mesh()
        first = state.n_points
        rows = np.arange(first, first + new_xy.shape[0], dtype=np.int32)
        if new_xy.shape[0] == 0:
            return rows
        if can_extend(state, new_xy):
            _check_size(first + new_xy.shape[0], state.use_dag)  # before anything changes
            self._state = None  # until the kernel is done with the mesh
            if state.seg_of is None:
                extend(state, new_xy, self.seed)
            else:
                extend_constrained(state, new_xy, self.seed)
        else:  # a point above p0: rebuild around the new outer triangle
            rebuilt = _kernel_build(
                np.concatenate([self.points, new_xy]), self.locate_mode, self.seed
            )
            rebuilt.counters += state.counters  # the stats count all the work done
            if state.seg_of is not None:  # and put the constrained edges back
                assert state.seg_xy is not None and state.cstats is not None
                edges = constrained_edges(state)
                rebuilt.seg_xy = state.seg_xy
                self._state = None
                add_constraints(rebuilt, edges, np.arange(state.seg_xy.shape[0]))
                rebuilt.cstats += state.cstats
            state = rebuilt
        self._adopt(state)
        return rows

    def __repr__(self) -> str:
        return (
            f"Triangulation(points={self.n_points}, triangles={self.n_triangles}, "
            f"hull={len(self.hull)}, duplicates_merged={self.stats.get('duplicates', 0)}, "
            f"locate={self.locate_mode!r})"
        )


def triangulate(
    points: ArrayLike,
    segments: ArrayLike | None = None,
    *,
    locate: str = "walk",
    seed: int | None = None,
    progress: ProgressCallback | None = None,
) -> Triangulation:
    """Delaunay triangulation of the XY of ``points`` (randomized incremental, exact),
    constrained by ``segments`` if given.

    Parameters
    ----------
    points : array-like, shape (n, 2) or (n, >=3)
        Only the first two columns (x, y) are used, as float64.
    segments : array-like of int, shape (k, 2), optional
        Constraints: each row joins two rows of ``points``. The result is then the
        constrained Delaunay triangulation (exact predicates; cocircular ties broken
        by the same canonical rule, so it depends neither on the order of the points
        nor on that of the segments). Two segments that cross are split at their
        crossing point, computed from their input endpoints (exact orientation values,
        then rounded to a double within about an ulp of the exact point), which
        becomes a new row of ``Triangulation.points`` (rows n and up, in
        lexicographic order of x, then y); a segment through a point is
        split there; overlapping collinear segments are merged; segments of zero
        length (between duplicate points, which map to the row kept) or repeated are
        dropped (``stats["segments_dropped"]``). ``Triangulation.segments`` lists the
        constrained edges.
    locate : {"walk", "dag"}
        Point location: ``"walk"`` (default) inserts in BRIO/Hilbert order and walks from
        the last triangle touched; ``"dag"`` inserts in a uniformly random order and
        descends the history DAG, as the algorithm's source does (see docs/algorithm.md).
    seed : int, optional
        Seed of the random insertion order, an integer in [0, 2**63) (the result is
        deterministic for a given seed, also on cocircular input). ``None`` means 0.
    progress : callable, optional
        ``progress(done, total)`` (a :data:`tin.progress.ProgressCallback`): called with
        ``(0, n)`` first, then with the number of points inserted so far after every
        1/64 of them (1.6 %), ending with ``(n, n)`` (``n`` input rows, duplicates
        included). The triangulation is the same with or without it.

    Raises
    ------
    ValueError
        If a row holds NaN or inf (the message names the first such row), the points are
        complex or not numbers, or ``seed`` is not an integer in [0, 2**63); if
        ``segments`` is not a (k, 2) integer array, or a row of it has an index out of
        range or joins a point to itself (the message names the row). Nothing is built.
    tin.DegenerateInputError
        If there are fewer than 3 distinct points or all points are collinear.
    """
    if locate not in LOCATE_MODES:
        raise ValueError(f"locate must be one of {LOCATE_MODES}, got {locate!r}")
    seed_value = _as_seed(seed)
    xy = _as_xy(points)
    if segments is None:
        state = _kernel_build(xy, locate, seed_value, progress)
    else:
        pairs = _as_segments(segments, xy.shape[0])
        state = _kernel_build(
            xy,
            locate,
            seed_value,
            progress,
            lambda state, work_xy, perm: constrain_fresh(state, work_xy, perm, pairs),
        )
        canonical_rows(state, xy.shape[0])
    return Triangulation(
        state.points_view(),
        state.triangles_view(),
        state.duplicates_view(),
        state.stats(),
        locate,
        seed_value,
        state,
    )


def _kernel_build(
    xy: np.ndarray,
    locate: str,
    seed: int,
    progress: ProgressCallback | None = None,
    constrain: Constrain | None = None,
) -> MeshState:
    """Triangulate ``xy`` from scratch (constrained by ``constrain``, see
    :func:`tin.delaunay._build._build_fresh`), or raise DegenerateInputError."""
    n = xy.shape[0]
    if n < 3:
        raise DegenerateInputError(f"need at least 3 distinct points, got {n} point(s)")
    state = delaunay(xy, locate == "dag", seed, progress, constrain)
    if state.m == 0:
        n_distinct = n - state.n_merged
        if n_distinct < 3:
            raise DegenerateInputError(
                f"need at least 3 distinct points, got {n_distinct} distinct of {n}"
            )
        raise DegenerateInputError(
            f"all {n_distinct} distinct points are collinear; no triangle can be formed"
        )
    return state
