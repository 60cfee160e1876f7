"""The Voronoi diagram, the dual of the Delaunay triangulation (the seed's last part).

:func:`voronoi_cells` builds the cell of every distinct vertex of a mesh from its
triangles' circumcentres (numba, :mod:`tin.delaunay._voronoi`); :meth:`tin.Triangulation.
voronoi` is the public entry point.

Conventions
-----------
* The cell of site ``p`` is the set of points at least as close to ``p`` as to any other
  site, intersected with the clip box ``bounds = (left, bottom, right, top)``. Unbounded
  cells (sites on the convex hull) are therefore closed by the box. The default box is
  the sites' bounding box grown on every side by 10 % of its width and height.
* Cells are convex polygons, vertices counter-clockwise, the first vertex not repeated.
* Coordinates are in the input's units (CRS units). All geometry is computed in local
  coordinates (an integer origin subtracted, as for :class:`tin.TIN`), so UTM-sized input
  keeps full float64 precision in the circumcentres.
* Sites are the distinct XY positions: rows merged as duplicates by the triangulation
  have no cell of their own (their kept row's cell is theirs).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tin._arrays import empty
from tin.delaunay import _voronoi
from tin.raster.raster import BoundingBox

__all__ = ["VoronoiDiagram", "default_voronoi_bounds", "voronoi_cells"]

MARGIN = 0.1
"""Share of the sites' width and height added on each side of the default clip box."""


@dataclass(frozen=True)
class VoronoiDiagram:
    """Voronoi cells as flat arrays.

    Attributes
    ----------
    vertices : (k, 2) float64
        Cell vertices, CRS units; cell ``i`` is ``vertices[offsets[i]:offsets[i + 1]]``,
        counter-clockwise, not closed (first vertex not repeated). A cell wholly outside
        a user-given ``bounds`` has no vertices.
    offsets : (c + 1,) int64
        Start of each cell in ``vertices``.
    sites : (c,) int64
        Row of the input points (``Triangulation.points``) whose cell this is. Cells come
        in the mesh's space-filling (Hilbert) order, not in row order: nearby cells are
        near each other in the arrays; :meth:`site_cell` finds a row's cell.
    site_xy : (c, 2) float64
        XY of each site.
    bounds : BoundingBox
        The clip box (left, bottom, right, top).
    origin : (float, float)
        The local origin the geometry was computed in.
    """

    vertices: np.ndarray
    offsets: np.ndarray
    sites: np.ndarray
    site_xy: np.ndarray
    bounds: BoundingBox
    origin: tuple[float, float]
    _cell_of: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return int(self.sites.shape[0])

    def cell(self, i: int) -> np.ndarray:
        """(k, 2) vertices of cell ``i`` (CCW, not closed)."""
        return self.vertices[self.offsets[i] : self.offsets[i + 1]]

    def site_cell(self, row: int) -> np.ndarray:
        """(k, 2) vertices of the cell of input row ``row`` (KeyError if it has none: a
        duplicate merged into another row)."""
        if self._cell_of is None:
            lookup = np.full(int(self.sites.max()) + 1, -1, dtype=np.int64)
            lookup[self.sites] = np.arange(len(self))
            object.__setattr__(self, "_cell_of", lookup)
        assert self._cell_of is not None
        i = int(self._cell_of[row]) if 0 <= row < self._cell_of.size else -1
        if i < 0:
            raise KeyError(f"row {row} is not a site of this diagram")
        return self.cell(i)

    def areas(self) -> np.ndarray:
        """(c,) area of each clipped cell, squared CRS units (shoelace, local coordinates)."""
        return _voronoi.areas(self.vertices, self.offsets, *self.origin)

    def to_shapely(self) -> Any:
        """The cells as a NumPy object array of :class:`shapely.Polygon` (empty polygons for
        cells outside the box). Needs shapely 2 (the ``vector`` extra)."""
        import shapely

        counts = np.diff(self.offsets)
        out = np.empty(len(self), dtype=object)
        full = counts >= 3
        out[~full] = shapely.Polygon()
        if full.any():  # a cell has 0 or >= 3 vertices: the vertices are the full cells'
            index = np.repeat(np.arange(int(full.sum())), counts[full])
            out[full] = shapely.polygons(shapely.linearrings(self.vertices, indices=index))
        return out


def default_voronoi_bounds(xy: np.ndarray) -> BoundingBox:
    """The sites' bounding box grown on each side by :data:`MARGIN` of its extent."""
    left, bottom = xy.min(axis=0)
    right, top = xy.max(axis=0)
    dx, dy = (right - left) * MARGIN, (top - bottom) * MARGIN
    return BoundingBox(float(left - dx), float(bottom - dy), float(right + dx), float(top + dy))


def _check_bounds(bounds: Any) -> BoundingBox:
    try:
        box = BoundingBox(*(float(v) for v in bounds))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds must be (left, bottom, right, top): {exc}") from None
    if not all(np.isfinite(box)) or not (box.left < box.right and box.bottom < box.top):
        raise ValueError(f"bounds must be finite with left < right and bottom < top, got {box}")
    return box


def _space_order(
    lx: np.ndarray, ly: np.ndarray, triangles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A permutation (int32) of the triangles along a rank-space Hilbert curve of their
    centroids (:func:`tin.ordering.query_order`), and the two float64 buffers
    (one per triangle) the centroids were in, for reuse.

    A triangulation's triangles are numbered in the order the build happened to leave
    them, so the triangles around one vertex lie far apart in memory; the walks around
    the sites then miss the cache at every step. In space order they are near each other
    and the cells come out in a space-filling order. (Measured at 10^6 lidar points, one
    thread: the walks about 1.4x faster; the order itself, centroids and sort, costs
    about 0.13 s.)"""
    from tin.ordering import query_order

    gx = empty(triangles.shape[0])
    gy = empty(triangles.shape[0])
    _voronoi.centroid_sums(lx, ly, triangles, gx, gy)
    return query_order(gx, gy), gx, gy


def voronoi_cells(
    points: np.ndarray,
    triangles: np.ndarray,
    neighbors: np.ndarray,
    sites: np.ndarray,
    bounds: Any = None,
) -> VoronoiDiagram:
    """Voronoi cells of ``sites`` (rows of ``points``) from a Delaunay mesh.

    ``points`` (n, 2) float64, ``triangles`` (m, 3) CCW and ``neighbors`` (m, 3) as in
    :class:`tin.Triangulation`; ``sites`` are the rows that are distinct vertices of the
    mesh (each must appear in a triangle). ``bounds`` is the clip box, CRS units (see the
    module docstring for the default). The steps are listed in :mod:`tin.delaunay._voronoi`.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    sites = np.ascontiguousarray(sites, dtype=np.int64)
    triangles = np.ascontiguousarray(triangles)
    neighbors = np.ascontiguousarray(neighbors)
    if sites.size == 0:
        raise ValueError("no sites")
    n, m = points.shape[0], triangles.shape[0]
    # every row is at a site's XY, so the rows' box is the sites' box
    xmin, ymin, xmax, ymax = _voronoi.bounding_box(points, _voronoi._chunks(n))
    box = default_voronoi_bounds(np.array([[xmin, ymin], [xmax, ymax]]))
    box = box if bounds is None else _check_bounds(bounds)
    origin = (float(np.floor(xmin)), float(np.floor(ymin)))
    local_box = np.array(
        [box.left - origin[0], box.bottom - origin[1], box.right - origin[0], box.top - origin[1]]
    )
    # empty, not np.empty: see tin._arrays
    lx, ly = empty(n), empty(n)
    _voronoi.local_xy(points, *origin, lx, ly)
    perm, r2, scratch = _space_order(lx, ly, triangles)  # the centroids' buffers, reused
    new_id = scratch.view(np.int32)[:m]
    mesh = empty((m, 6), np.int32)  # per triangle: vertices, then neighbours
    centre = empty((m, 2))
    flags = empty(m, np.uint8)
    _voronoi.permute_mesh(triangles, neighbors, perm, new_id, mesh, flags)
    del perm, new_id, scratch
    tri, nbr, cx, cy = mesh[:, :3], mesh[:, 3:], centre[:, 0], centre[:, 1]
    _voronoi.circumcentres(lx, ly, tri, local_box, centre, r2, flags)
    pairs = _voronoi.close_pairs(cx, cy, r2, nbr)
    del r2
    rep, _ = _voronoi.merge_circles(points[:, 0], points[:, 1], tri, nbr, pairs, cx, cy, flags)
    del pairs
    state = empty(n, np.int32, zeroed=True)
    rows = empty(sites.size, np.int64)
    first = empty(sites.size, np.int32)
    corner = empty(sites.size, np.int8)
    if _voronoi.walk_order(tri, flags, sites, state, rows, first, corner) != sites.size:
        raise ValueError("every site must be a vertex of a triangle")
    walk = (lx, ly, tri, nbr, cx, cy, rep, local_box, first, corner)
    counts = empty(sites.size, np.int64)
    kind = empty(sites.size, np.uint8)
    _voronoi.cell_counts(*walk, rows, state, counts, kind)
    del state
    offsets = empty(sites.size + 1, np.int64)
    offsets[0] = 0
    np.cumsum(counts, out=offsets[1:])
    del counts
    vertices, site_xy = empty((int(offsets[-1]), 2)), empty((sites.size, 2))
    _voronoi.cell_vertices(*walk, offsets, kind, *origin, vertices)
    _voronoi.gather_rows(points, rows, site_xy)
    return VoronoiDiagram(vertices, offsets, rows, site_xy, box, origin)
