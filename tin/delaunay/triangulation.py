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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tin.delaunay import _locate
from tin.delaunay._build import (
    MeshState,
    delaunay,
    first_non_finite_row,
    neighbors_of,
)
from tin.delaunay._finish import hull_cycle
from tin.delaunay.ordering import in_query_order
from tin.errors import DegenerateInputError

__all__ = ["Triangulation", "locate_points", "triangulate"]

LOCATE_MODES = ("walk", "dag")


def _as_xy(points: ArrayLike, what: str = "points") -> np.ndarray:
    """Validate ``points`` and return a C-contiguous (n, 2) float64 copy of its XY columns."""
    arr = np.asarray(points)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(f"{what} must have shape (n, 2) or (n, >=3); got {arr.shape}")
    try:
        xy = np.ascontiguousarray(arr[:, :2], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be numeric: {exc}") from None
    row = first_non_finite_row(xy) if xy.shape[0] else -1
    if row >= 0:
        raise ValueError(
            f"{what} row {row} is not finite: x={xy[row, 0]!r}, y={xy[row, 1]!r} "
            "(NaN and inf cannot be triangulated)"
        )
    return xy


def locate_points(
    points: np.ndarray, triangles: np.ndarray, neighbors: np.ndarray, x: ArrayLike, y: ArrayLike
) -> np.ndarray:
    """Triangle of a mesh holding each query point ``(x, y)``, -1 outside its hull.

    ``points`` (n, 2) float64, ``triangles`` (m, 3) CCW rows into ``points`` and their
    ``neighbors`` (m, 3) int32 describe any Delaunay mesh (a :class:`Triangulation`'s, or
    a TIN's own copy). ``x`` and ``y`` are array-likes of one shape (scalars allowed);
    the result has that shape. A point on an edge or vertex gets one of the triangles
    touching it (which one may depend on the other queries of the call). Any order of
    queries is fast: they are answered in a Hilbert order internally.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same shape, got {x.shape} and {y.shape}")
    # answered in a Hilbert order of the queries (each walk starts at the last answer),
    # then put back in the caller's order: any query order is fast
    flat = in_query_order(
        lambda qx, qy: _locate.locate_many(points, triangles, neighbors, qx, qy),
        np.ascontiguousarray(x.ravel()),
        np.ascontiguousarray(y.ravel()),
    )
    return flat.reshape(x.shape)


class Triangulation:
    """A Delaunay triangulation of points in the XY plane.

    Build one with :func:`triangulate`; add points later with :meth:`insert`.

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
    stats : dict
        Counters, accumulated over the build and every later :meth:`insert`:
        ``triangles_created`` (the seed's Lemma 2 quantity: the outer triangle, 3 per
        split, 4 per edge split, 2 per flip; triangles touching p-1/p-2 included),
        ``flips``, ``dag_nodes`` (dag mode), ``walk_steps`` (walk mode),
        ``locate_fallbacks`` (exhaustive searches after a walk hit its step bound or a
        DAG leaf did not hold the point; never expected, kept as a guard) and
        ``duplicates`` (input rows merged into an earlier row).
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
        self.points = points
        self.triangles = triangles
        self.duplicates = duplicates
        self.stats = stats
        self.locate_mode = locate_mode
        self.seed = seed
        self._state = state  # the kernel's mesh, kept for insert()
        self._hull: np.ndarray | None = None
        self._neighbors: np.ndarray | None = None

    # ------------------------------------------------------------------ derived
    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def neighbors(self) -> np.ndarray:
        if self._neighbors is None:
            if self._state is None:  # _build() takes the mesh over while an insert() runs
                raise RuntimeError("this Triangulation lost its mesh in a failed insert()")
            self._neighbors = neighbors_of(self._state)
        return self._neighbors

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
        Any order of queries is fast: they are answered in a Hilbert order internally.
        """
        return locate_points(self.points, self.triangles, self.neighbors, x, y)

    # ------------------------------------------------------------------ updates
    def insert(self, points: ArrayLike) -> np.ndarray:
        """Add points and keep the triangulation Delaunay; return their new row indices.

        The result equals ``triangulate`` of all rows so far (for points in general
        position). Points equal in XY to an existing row are merged into it.
        """
        new_xy = _as_xy(points)
        first = self.n_points
        rows = np.arange(first, first + new_xy.shape[0], dtype=np.int32)
        if new_xy.shape[0] == 0:
            return rows
        all_xy = np.concatenate([self.points, new_xy])
        built = _build(all_xy, self.locate_mode, self.seed, existing=self)
        self.__dict__.update(built.__dict__)
        return rows

    def __repr__(self) -> str:
        return (
            f"Triangulation(points={self.n_points}, triangles={self.n_triangles}, "
            f"hull={len(self.hull)}, duplicates_merged={self.stats.get('duplicates', 0)}, "
            f"locate={self.locate_mode!r})"
        )


def triangulate(
    points: ArrayLike, *, locate: str = "walk", seed: int | None = None
) -> Triangulation:
    """Delaunay triangulation of the XY of ``points`` (randomized incremental, exact).

    Parameters
    ----------
    points : array-like, shape (n, 2) or (n, >=3)
        Only the first two columns (x, y) are used, as float64.
    locate : {"walk", "dag"}
        Point location: ``"walk"`` (default) inserts in BRIO/Hilbert order and walks from
        the last triangle touched; ``"dag"`` inserts in a seeded random order and descends
        the history DAG of the seed algorithm.
    seed : int, optional
        Seed of the random insertion order (the result is deterministic for a given seed,
        also on cocircular input). ``None`` means 0.

    Raises
    ------
    ValueError
        If a row holds NaN or inf (the message names the first such row).
    tin.DegenerateInputError
        If there are fewer than 3 distinct points or all points are collinear.
    """
    if locate not in LOCATE_MODES:
        raise ValueError(f"locate must be one of {LOCATE_MODES}, got {locate!r}")
    xy = _as_xy(points)
    return _build(xy, locate, 0 if seed is None else int(seed))


def _build(
    xy: np.ndarray, locate: str, seed: int, existing: Triangulation | None = None
) -> Triangulation:
    n = xy.shape[0]
    if n < 3:
        raise DegenerateInputError(f"need at least 3 distinct points, got {n} point(s)")
    result = delaunay(xy, locate == "dag", seed, existing)
    if existing is not None:
        # the build continued from (and now owns) the existing mesh
        existing._state = None
    n_distinct = int(np.count_nonzero(result.duplicates == np.arange(n)))
    if result.triangles.shape[0] == 0:
        if n_distinct < 3:
            raise DegenerateInputError(
                f"need at least 3 distinct points, got {n_distinct} distinct of {n}"
            )
        raise DegenerateInputError(
            f"all {n_distinct} distinct points are collinear; no triangle can be formed"
        )
    stats = dict(result.stats)
    stats["duplicates"] = n - n_distinct
    return Triangulation(xy, result.triangles, result.duplicates, stats, locate, seed, result.state)
