"""`LiftedMesh`: the frozen 2.5D mesh that interpolation, analysis and tiling read.

A :class:`tin.TIN` is a facade over one of these. Everything below the facade —
:mod:`tin.interpolate`, :mod:`tin.analysis`, :mod:`tin.tiling` — takes a
``LiftedMesh`` and reads its public, read-only arrays; nobody reaches into a TIN.

Conventions
-----------
* Vertices are distinct XY positions; ``xy`` (v, 2) is in CRS units and ``z`` (v,) in z
  units. ``triangles`` (m, 3) int32 are counter-clockwise seen from above, each rotated
  to start at its lexicographically smallest vertex (by x, then y), and ``neighbors``
  (m, 3) int32 turn with them: ``neighbors[t, k]`` is across the edge opposite vertex
  ``k``, -1 on the hull. Vertices are numbered in order of first use by the triangles.
* ``local_x``, ``local_y`` and ``local_z`` are the same vertices in the mesh's
  :class:`~tin.mesh.frame.LocalFrame`: every kernel computes on them, so a triangle two
  meshes share (with one frame) gives the same bits in both.
* Every array is read-only. Derived arrays (gradients, edge lengths, adjacency and what
  callers add with :meth:`LiftedMesh.cached`) are computed once, on first use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from tin._slices import in_slices
from tin._threads import one_thread
from tin.mesh import scan as _scan_kernel
from tin.mesh._canonical import canonical_mesh
from tin.mesh.frame import LocalFrame, check_frame, local_frame
from tin.mesh.gradients import facet_gradients

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from tin.raster.grid import Grid

__all__ = ["LiftedMesh", "Queries"]


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only, C-contiguous view of ``a`` (a copy only if ``a`` is not contiguous)."""
    out = np.ascontiguousarray(a).view()
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Queries:
    """Query points ready for a kernel: ``x`` and ``y`` as given (float64 arrays of one
    shape), ``where`` the triangle holding each (flat int64, -1 outside the hull) and the
    flat queries in the mesh's local frame ``qx``, ``qy``."""

    x: np.ndarray
    y: np.ndarray
    where: np.ndarray
    qx: np.ndarray
    qy: np.ndarray


@dataclass(frozen=True, eq=False)
class LiftedMesh:
    """A frozen 2.5D triangle mesh in canonical form (see the module notes).

    Build one with :meth:`from_triangulation`; the constructor takes arrays already in
    canonical form and keeps read-only views of them (no copies: the caller hands them
    over and must not change them).
    """

    xy: np.ndarray
    z: np.ndarray
    triangles: np.ndarray
    neighbors: np.ndarray
    frame: LocalFrame
    local_x: np.ndarray = field(init=False, repr=False)
    local_y: np.ndarray = field(init=False, repr=False)
    local_z: np.ndarray = field(init=False, repr=False)
    _memo: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        frame = check_frame(self.frame)
        xy = _frozen(np.asarray(self.xy, dtype=np.float64))
        z = _frozen(np.asarray(self.z, dtype=np.float64))
        s = frame.xy_scale
        for name, value in (
            ("frame", frame),
            ("xy", xy),
            ("z", z),
            ("triangles", _frozen(np.asarray(self.triangles, dtype=np.int32))),
            ("neighbors", _frozen(np.asarray(self.neighbors, dtype=np.int32))),
            ("local_x", _frozen((xy[:, 0] - frame.origin_x) * s)),
            ("local_y", _frozen((xy[:, 1] - frame.origin_y) * s)),
            ("local_z", _frozen(z * frame.z_scale)),
        ):
            object.__setattr__(self, name, value)

    @classmethod
    def from_triangulation(
        cls,
        triangles: np.ndarray,
        neighbors: np.ndarray,
        points: np.ndarray,
        z_of_row: np.ndarray,
        *,
        frame: LocalFrame | tuple[float, float, float, float] | None = None,
        origin: tuple[float, float] | None = None,
        frame_z: np.ndarray | None = None,
    ) -> tuple[LiftedMesh, np.ndarray]:
        """The canonical mesh of a triangulation and the input row of each vertex.

        ``triangles`` and ``neighbors`` (m, 3) index the rows of ``points`` (n, 2, CRS
        units); ``z_of_row`` (n,) is the z each row's vertex takes. The frame is
        ``frame`` if given, else :func:`~tin.mesh.frame.local_frame` of the vertices
        with ``frame_z`` (every input z; by default ``z_of_row``) and ``origin``.
        """
        if origin is not None and frame is not None:
            raise ValueError("give origin or frame, not both (a frame holds its origin)")
        tri, nbr, rows, xy = canonical_mesh(triangles, neighbors, points)
        if frame is None:
            frame = local_frame(xy, z_of_row if frame_z is None else frame_z, origin)
        return cls(xy, z_of_row[rows], tri, nbr, check_frame(frame)), rows

    # ---------------------------------------------------------------- sizes
    @property
    def n_vertices(self) -> int:
        return int(self.xy.shape[0])

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def cached(self, key: str, compute: Callable[[], Any]) -> Any:
        """``compute()``, once per mesh and ``key``: derived arrays (circumcircles, a
        KD-tree of the vertices) that several calls share. The value must not change."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    # ---------------------------------------------------------------- geometry
    def local_gradients(self) -> tuple[np.ndarray, np.ndarray]:
        """Facet gradients in the local (scaled) frame, ``(m,)`` each."""
        return self.cached(
            "local_gradients",
            lambda: facet_gradients(self.local_x, self.local_y, self.local_z, self.triangles),
        )

    def gradients(self) -> tuple[np.ndarray, np.ndarray]:
        """Facet gradients ``(dz/dx, dz/dy)`` in z units per XY unit, ``(m,)`` each."""
        gx, gy = self.local_gradients()
        ratio = self.frame.xy_scale / self.frame.z_scale
        return (gx, gy) if ratio == 1.0 else (gx * ratio, gy * ratio)

    def edge_lengths(self) -> np.ndarray:
        """(m, 3) XY length of the edge opposite each vertex of each triangle (CRS units)."""

        def compute() -> np.ndarray:
            t = self.triangles
            x, y = self.local_x, self.local_y
            out = np.empty(t.shape, dtype=np.float64)
            for k in range(3):
                a, b = t[:, (k + 1) % 3], t[:, (k + 2) % 3]
                out[:, k] = np.hypot(x[b] - x[a], y[b] - y[a])
            if self.frame.xy_scale != 1.0:
                out /= self.frame.xy_scale
            return out

        return self.cached("edge_lengths", compute)

    def keep(self, max_edge: float | None) -> np.ndarray:
        """(m,) bool: the triangles whose longest XY edge is at most ``max_edge`` (CRS
        units); all of them for None."""
        if max_edge is None:
            return np.ones(self.n_triangles, dtype=bool)
        return _keep_kernel(
            self.local_x, self.local_y, self.triangles, float(self.frame.xy_scale),
            float(max_edge),
        )  # fmt: skip

    def adjacency(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertex adjacency in CSR form ``(start, neighbours)``, int64."""

        def compute() -> tuple[np.ndarray, np.ndarray]:
            t, n = self.triangles, self.n_vertices
            a = np.concatenate([t[:, 0], t[:, 1], t[:, 2]])
            b = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
            src = np.concatenate([a, b]).astype(np.int64)  # both directions of every edge
            dst = np.concatenate([b, a]).astype(np.int64)
            key = np.unique(src * n + dst)
            src, dst = key // n, key % n
            start = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(np.bincount(src, minlength=n), out=start[1:])
            return start, np.ascontiguousarray(dst)

        return self.cached("adjacency", compute)

    # ---------------------------------------------------------------- queries
    def locate(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """Triangle holding each point ``(x, y)`` (CRS units), -1 outside the hull; the
        shape of ``x``. A point on an edge or vertex gets one of the triangles there."""
        from tin.delaunay import locate_points

        return locate_points(self.xy, self.triangles, self.neighbors, x, y)

    def queries(self, x: ArrayLike, y: ArrayLike, strict: bool) -> Queries:
        """What every interpolation starts from (see :class:`Queries`); with ``strict``,
        a ``ValueError`` naming the first query outside the hull."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        where = np.ascontiguousarray(self.locate(x, y).ravel(), dtype=np.int64)
        outside = where < 0
        if strict and outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"{int(outside.sum())} of {where.size} point(s) are outside the "
                f"TIN's convex hull, the first at index {k}: "
                f"x={float(x.ravel()[k])!r}, y={float(y.ravel()[k])!r}"
            )
        f = self.frame
        qx = np.ascontiguousarray((x.ravel() - f.origin_x) * f.xy_scale)
        qy = np.ascontiguousarray((y.ravel() - f.origin_y) * f.xy_scale)
        return Queries(x, y, where, qx, qy)

    # ---------------------------------------------------------------- the raster scan
    def scan(
        self, grid: Grid, window: tuple[int, int, int, int], keep: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The exact scan of ``window`` (row_off, col_off, rows, cols) of ``grid``: the
        triangle owning each cell centre (-1 for none, ``-2 - t`` for triangle ``t`` left
        out by ``keep``) and the linear elevation there (z units, NaN for none). See
        :mod:`tin.mesh.scan` for the ownership rule; a window's cells are bit-identical
        to the same cells of the whole grid."""
        row_off, col_off, nrows, ncols = window
        owner = np.full((nrows, ncols), -1, dtype=np.int32)
        elevation = np.full((nrows, ncols), np.nan)
        left, top, xres, yres = grid.local(self.frame)
        threads = numba.get_num_threads()

        def run(r0: int, r1: int) -> None:  # bands of rows of about 0.3 s: Ctrl-C is answered
            common = (
                self.local_x, self.local_y, self.local_z, self.triangles, self.neighbors,
                keep, left, top, xres, yres, row_off + r0, col_off, owner[r0:r1],
                elevation[r0:r1],
            )  # fmt: skip
            with one_thread((r1 - r0) * ncols <= _ONE_THREAD_CELLS):
                _scan_kernel.scan_window(*common, max(1, min(threads, r1 - r0)))

        # Each call tests every triangle's box, so slices are large: the first of 2**22
        # cells (a 2048 x 2048 window is one call, about 0.3 s at 10 M cells/s), the next
        # of about 0.3 s; a window of 2**18 cells cost 10 % more in two calls.
        in_slices(nrows, run, first=max(1, 2**22 // max(ncols, 1)), seconds=0.3)
        if self.frame.z_scale != 1.0:
            elevation /= self.frame.z_scale
        return owner, elevation


#: A scan of at most this many cells runs on the calling thread (:mod:`tin._threads`).
_ONE_THREAD_CELLS = 1 << 14


@numba.njit(cache=True)
def _keep_kernel(x, y, tri, scale, max_edge):  # type: ignore[no-untyped-def]
    """:meth:`LiftedMesh.keep` in one pass without the (m, 3) lengths: the same lengths
    (``hypot`` of the local differences, divided by ``scale`` unless it is 1), so the
    same triangles (a NaN length keeps none, as ``max`` then gives NaN).

    The squared local length decides first where it is below or above the squared limit
    by a relative 1e-9, far beyond its rounding and that of ``hypot`` and the division
    (a few units of 2**-53): those edges get the same answer as ``hypot`` would give
    them, which decides only the edges within that margin (and NaN ones)."""
    m = tri.shape[0]
    out = np.empty(m, dtype=np.bool_)
    limit = max_edge * scale
    lo, hi = -1.0, np.inf  # no shortcut unless the squared limit is a normal number
    if 1e-290 < limit * limit < 1e290:
        lo, hi = limit * limit * (1.0 - 1e-9), limit * limit * (1.0 + 1e-9)
    for t in range(m):
        ok = True
        for k in range(3):
            a, b = tri[t, (k + 1) % 3], tri[t, (k + 2) % 3]
            dx, dy = x[b] - x[a], y[b] - y[a]
            squared = dx * dx + dy * dy
            if squared < lo:
                continue
            if squared > hi:
                ok = False
                break
            length = np.hypot(dx, dy)
            if scale != 1.0:
                length = length / scale
            if not length <= max_edge:
                ok = False
                break
        out[t] = ok
    return out
